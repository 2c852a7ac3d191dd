//! Interrupt-safe runs (issue 15): `ekfsi run` sent SIGINT (or SIGTERM) mid-run stops at the
//! next window boundary, exits 130, leaves a checkpoint, a valid `.pvd` index of every frame
//! written, `series.csv` up to the interrupted window, `ekfsi.log`, and `--resume` finishes.
//! `ekfsi benchmark fsi3` with a run folder, sent SIGINT, exits 130 too, with its checkpoint.

mod common;

use common::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn wait_for(path: &Path, child: &mut std::process::Child, limit: Duration) {
    let t0 = Instant::now();
    while !path.exists() {
        if let Ok(Some(st)) = child.try_wait() {
            panic!("ekfsi exited ({st}) before {} appeared", path.display());
        }
        assert!(t0.elapsed() < limit, "{} did not appear", path.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(pid: u32, name: &str) {
    let st = Command::new("kill")
        .args([&format!("-{name}"), &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

/// `ekfsi ARGS` started in `dir` (no RUST_LOG, stdout and stderr piped), to be signalled.
fn spawn_ekfsi(args: &[&str], dir: &Path) -> std::process::Child {
    Command::new(EKFSI)
        .args(args)
        .current_dir(dir)
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The `file="…"` entries of a PVD index, in order.
fn pvd_files(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.trim_end().ends_with("</VTKFile>"),
        "incomplete PVD:\n{text}"
    );
    text.lines()
        .filter_map(|l| {
            let i = l.find("file=\"")? + 6;
            Some(l[i..i + l[i..].find('"')?].to_string())
        })
        .collect()
}

fn interrupted_run(sig: &str, name: &str) {
    let dir = scratch(name);
    // 30 windows of 2e-4 s, a frame per window, a checkpoint every 25 windows (not reached
    // before the signal: the signal's own checkpoint is the one resumed).
    std::fs::write(dir.join("s.toml"), quick_scene(false, 30, 25)).unwrap();
    let mut child = spawn_ekfsi(&["run", "s.toml", "--out", "r", "--quiet"], &dir);
    wait_for(
        &dir.join("r/vtu/fluid_00003.vtu"),
        &mut child,
        Duration::from_secs(300),
    );
    // The PVD index is current while the run goes on.
    assert!(pvd_files(&dir.join("r/fluid.pvd")).len() >= 3);
    let t_signal = Instant::now();
    signal(child.id(), sig);
    let out = child.wait_with_output().unwrap();
    let stopped_in = t_signal.elapsed();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains(sig) && err.contains("--resume"), "{err}");
    let r = dir.join("r");
    assert!(r.join("checkpoint.bin").exists());
    // series.csv and coupling.csv up to the interrupted window; one frame per series row.
    let series = std::fs::read_to_string(r.join("series.csv")).unwrap();
    let rows = series.lines().count() - 1;
    let coupling = std::fs::read_to_string(r.join("coupling.csv")).unwrap();
    let windows = coupling.lines().count() - 1;
    assert!(
        windows >= 3 && windows < 30,
        "{windows} windows: {stopped_in:?}"
    );
    assert_eq!(
        rows,
        windows + 1,
        "series rows at t = 0 and after every window"
    );
    let fluid = pvd_files(&r.join("fluid.pvd"));
    let solid = pvd_files(&r.join("solid.pvd"));
    assert_eq!((fluid.len(), solid.len()), (rows, rows));
    for f in fluid.iter().chain(&solid) {
        assert!(r.join(f).exists(), "{f} listed but missing");
    }
    let log = std::fs::read_to_string(r.join("ekfsi.log")).unwrap();
    assert!(
        log.contains("coupled system built") && log.contains(sig),
        "ekfsi.log:\n{log}"
    );
    let summary = std::fs::read_to_string(r.join("run_summary.toml")).unwrap();
    assert!(
        summary.contains("interrupted") && summary.contains("130"),
        "{summary}"
    );
    // --resume finishes the run: every window, a row and a frame per window.
    let o = ekfsi(
        &["run", "s.toml", "--out", "r", "--quiet", "--resume"],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let series = std::fs::read_to_string(r.join("series.csv")).unwrap();
    assert_eq!(series.lines().count() - 1, 31);
    assert_eq!(pvd_files(&r.join("fluid.pvd")).len(), 31);
    let log = std::fs::read_to_string(r.join("ekfsi.log")).unwrap();
    assert!(log.contains("resumed from checkpoint"), "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigint_stops_at_a_window_boundary_with_checkpoint_and_outputs() {
    interrupted_run("INT", "sigint");
}

#[test]
fn sigterm_stops_like_sigint() {
    interrupted_run("TERM", "sigterm");
}

/// `ekfsi benchmark fsi3 --out DIR` (coarsest mesh, 1 s = 200 windows, far more than the few
/// before the signal) sent SIGINT after its first progress line (window 10): it stops at a window boundary with
/// `checkpoint.bin` and exits 130 naming the signal and `--resume`, as `ekfsi run` does (it
/// exited 1, "the run stopped early", before), and its `ekfsi.log` holds the set-up.
#[test]
fn benchmark_sigint_exits_130_with_a_checkpoint() {
    let dir = scratch("benchmark-sigint");
    let mut child = spawn_ekfsi(
        &[
            "benchmark",
            "fsi3",
            "--resolution",
            "1",
            "--end",
            "1.0",
            "--out",
            "b",
        ],
        &dir,
    );
    // The progress lines on stderr: the first comes after window 10.
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        use std::io::BufRead;
        let mut lines = Vec::new();
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if line.starts_with("t = ") {
                let _ = tx.send(());
            }
            lines.push(line);
        }
        lines
    });
    rx.recv_timeout(Duration::from_secs(300))
        .expect("a progress line within 300 s");
    signal(child.id(), "INT");
    let out = child.wait_with_output().unwrap();
    let lines = reader.join().unwrap();
    let err = lines.join("\n");
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("INT") && err.contains("--resume"), "{err}");
    assert!(dir.join("b/checkpoint.bin").exists());
    assert!(
        !lines.iter().any(|l| l.contains("(200/200)")),
        "stopped before the end: {lines:?}"
    );
    // The run folder's log holds the set-up and the stop, as `ekfsi run`'s does.
    let log = std::fs::read_to_string(dir.join("b/ekfsi.log")).expect("b/ekfsi.log");
    assert!(log.contains("meshed Turek–Hron benchmark"), "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}
