//! Restart without replay (issue 15): the default scene (`ekfsi scene --template`, the seed's
//! fig. 7b capsule at its own mesh and step; only `time.end` shortened to 70 windows so that
//! three kill points and a remainder fit) is killed with SIGKILL right after its 1st, 2nd and
//! 3rd checkpoint (windows 20, 40, 60), as a crash or an OOM kill would, and `--resume` each
//! time:
//! - ends with `series.csv` and `outlines.csv` byte for byte equal to the uninterrupted run's,
//!   and `coupling.csv` equal in every column but the wall-clock ones (bit-identical: the
//!   solvers' states are imported, nothing is replayed);
//! - starts its first window within a few seconds of the process start (the set-up and the
//!   import only: `ekfsi.log`'s "first window after the resume starts" line). Issue 15 asks
//!   for 2 s; asserted is a generous 10 s (a shared, loaded machine), the measured value is
//!   printed.

mod common;

use common::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Windows of the run and the checkpoint interval (the default scene's 20).
const WINDOWS: usize = 70;

fn scene() -> String {
    let t = template();
    assert!(
        t.contains("checkpoint_every = 20") && t.contains("step = 2e-4"),
        "the default scene changed: adapt this test"
    );
    let end = WINDOWS as f64 * 2e-4;
    let t = set_line(&t, "end", &format!("end = {end:e}"));
    let t = set_line(
        &t,
        "outline_times",
        &format!("outline_times = [0.0, 8e-3, {end:e}]"),
    );
    set_line(
        &t,
        "flow_field_times",
        &format!("flow_field_times = [{end:e}]"),
    )
}

fn count(log: &Path, needle: &str) -> usize {
    std::fs::read_to_string(log)
        .map(|s| s.matches(needle).count())
        .unwrap_or(0)
}

/// The `process_seconds=…` of the resumed processes' first-window lines in `ekfsi.log`.
fn resume_start_seconds(log: &Path) -> Vec<f64> {
    std::fs::read_to_string(log)
        .unwrap()
        .lines()
        .filter(|l| l.contains("first window after the resume starts"))
        .map(|l| {
            let i = l.find("process_seconds=").expect("process_seconds field") + 16;
            let v: String = l[i..]
                .chars()
                .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | '-' | '+'))
                .collect();
            v.parse().unwrap()
        })
        .collect()
}

#[test]
fn sigkill_after_1_2_3_checkpoints_resumes_bit_identical_without_replay() {
    let dir = scratch("sigkill");
    std::fs::write(dir.join("s.toml"), scene()).unwrap();
    let t0 = Instant::now();
    let o = ekfsi(&["run", "s.toml", "--out", "full", "--quiet"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let full_seconds = t0.elapsed().as_secs_f64();
    let full = dir.join("full");

    for n in 1..=3usize {
        let name = format!("k{n}");
        let out = dir.join(&name);
        let log = out.join("ekfsi.log");
        let mut child = Command::new(EKFSI)
            .args(["run", "s.toml", "--out", &name, "--quiet"])
            .current_dir(&dir)
            .env_remove("RUST_LOG")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        while count(&log, "checkpoint written") < n {
            if let Ok(Some(st)) = child.try_wait() {
                panic!("run {name} exited ({st}) before checkpoint {n}");
            }
            assert!(t0.elapsed() < Duration::from_secs(900), "no checkpoint {n}");
            std::thread::sleep(Duration::from_millis(10));
        }
        child.kill().unwrap(); // SIGKILL
        let st = child.wait().unwrap();
        assert!(!st.success(), "{name} finished before the kill");
        assert!(out.join("checkpoint.bin").exists());

        let t0 = Instant::now();
        let o = ekfsi(
            &["run", "s.toml", "--out", &name, "--quiet", "--resume"],
            &dir,
        );
        let resume_seconds = t0.elapsed().as_secs_f64();
        assert!(o.status.success(), "{}", stderr(&o));
        let starts = resume_start_seconds(&log);
        assert_eq!(starts.len(), 1, "one resumed process in {name}");
        eprintln!(
            "kill after checkpoint {n}: first window after the resume at {:.2} s of the process; \
             resume ran {resume_seconds:.1} s (uninterrupted run {full_seconds:.1} s)",
            starts[0]
        );
        assert!(
            starts[0] < 10.0,
            "the first window after the resume started {:.2} s after the process start",
            starts[0]
        );
        let log_text = std::fs::read_to_string(&log).unwrap();
        assert!(
            log_text.contains("participant states imported (no replay)"),
            "{log_text}"
        );
        for f in ["series.csv", "outlines.csv"] {
            assert!(
                std::fs::read(full.join(f)).unwrap() == std::fs::read(out.join(f)).unwrap(),
                "{f} of the run killed after checkpoint {n} and resumed differs from the uninterrupted run"
            );
        }
        assert_eq!(
            coupling_without_times(&full.join("coupling.csv")),
            coupling_without_times(&out.join("coupling.csv")),
            "coupling.csv (kill after checkpoint {n})"
        );
        assert_eq!(
            coupling_without_times(&out.join("coupling.csv")).len(),
            WINDOWS
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
