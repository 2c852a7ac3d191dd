//! The real participants in separate OS processes (issue 15): `ekfsi serve fluid|solid SCENE
//! --listen 127.0.0.1:0` and `ekfsi run SCENE --fluid-at|--solid-at ADDR`, over TCP with the
//! messages of `docs/protocol.md`.
//! - 20 windows of the default scene with the solid in a second process, then with the fluid
//!   in a second process: the checkpoint after window 20 (the coupler's interface history,
//!   its quasi-Newton state and both participants' states) is byte-identical to the threaded
//!   run's, and so are `series.csv`, the VTU frames and every non-wall-clock column of
//!   `coupling.csv`.
//! - The solid process killed (SIGKILL) mid-run: `ekfsi run` exits 1 with one error line naming
//!   the peer, the window and the stage; its folder holds the checkpoint of the last window
//!   boundary, and `--resume` (solid in this process) ends equal to the uninterrupted run.
//! - Bad input, each exit 2 with one `error:` line naming the cause and the run folder left as
//!   it was: an unreachable address, a port in use, a participant of another protocol version,
//!   a participant of another scene (which refuses and exits 2 too), a coupler of another
//!   protocol version.

mod common;

use common::*;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The default scene (`ekfsi scene --template`), `windows` windows of its 2e-4 s.
fn default_scene(windows: usize, vtu: bool) -> String {
    let t = template();
    assert!(t.contains("step = 2e-4") && t.contains("checkpoint_every = 20"));
    let end = windows as f64 * 2e-4;
    let t = set_line(&t, "end", &format!("end = {end:e}"));
    let t = set_line(
        &t,
        "outline_times",
        &format!("outline_times = [0.0, {end:e}]"),
    );
    let t = set_line(&t, "flow_field_times", "flow_field_times = []");
    set_line(&t, "vtu", &format!("vtu = {vtu}"))
}

/// A server process and its stderr (collected by a thread).
struct Server {
    child: Child,
    addr: String,
    stderr: mpsc::Receiver<String>,
}

impl Server {
    fn start(dir: &Path, role: &str, scene: &str) -> Server {
        let mut child = Command::new(EKFSI)
            .args(["serve", role, scene, "--listen", "127.0.0.1:0"])
            .current_dir(dir)
            .env_remove("RUST_LOG")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let err = child.stderr.take().unwrap();
        let (addr_tx, addr_rx) = mpsc::channel();
        let (all_tx, all_rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut text = String::new();
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if let Some(rest) = line.strip_prefix("listening on ") {
                    let a = rest.split(": ").next().unwrap().to_string();
                    let _ = addr_tx.send(a);
                }
                text.push_str(&line);
                text.push('\n');
            }
            let _ = all_tx.send(text);
        });
        let addr = match addr_rx.recv_timeout(Duration::from_secs(120)) {
            Ok(a) => a,
            Err(e) => panic!(
                "the server printed no `listening on` line ({e}): {}",
                all_rx
                    .recv_timeout(Duration::from_secs(10))
                    .unwrap_or_default()
            ),
        };
        Server {
            child,
            addr,
            stderr: all_rx,
        }
    }

    /// Waits for the exit; (code, stderr).
    fn finish(mut self) -> (Option<i32>, String) {
        let t0 = Instant::now();
        loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                let err = self
                    .stderr
                    .recv_timeout(Duration::from_secs(10))
                    .unwrap_or_default();
                return (st.code(), err);
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "server did not exit"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

fn run(dir: &Path, args: &[&str], stop_after_checkpoints: Option<usize>) -> Output {
    let mut c = Command::new(EKFSI);
    c.args(args).current_dir(dir).env_remove("RUST_LOG");
    if let Some(n) = stop_after_checkpoints {
        c.env("EKFSI_STOP_AFTER_CHECKPOINTS", n.to_string());
    }
    c.output().unwrap()
}

fn error_lines(err: &str) -> Vec<&str> {
    err.lines().filter(|l| l.starts_with("error:")).collect()
}

fn stepper_state(dir: &Path, scene: &Path, folder: &str) -> Vec<u8> {
    let s = cases::scene::Scene::load(&dir.join(scene)).unwrap();
    let b = cases::run::runner::checkpoint_stepper_bytes(&s, &dir.join(folder)).unwrap();
    cases::run::stepper::checkpoint_without_wall_clock(&b).unwrap()
}

#[test]
fn solid_then_fluid_in_a_second_process_are_bit_identical_to_threads() {
    let dir = scratch("serve20");
    // 24 windows, stopped right after the checkpoint of window 20.
    std::fs::write(dir.join("s.toml"), default_scene(24, true)).unwrap();
    let o = run(&dir, &["run", "s.toml", "--out", "thr", "--quiet"], Some(1));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("stopped after a checkpoint"));
    let reference = stepper_state(&dir, Path::new("s.toml"), "thr");
    // Rows at t = 0, 1, 2, 3, 4 ms: stopped after window 20.
    let series = std::fs::read_to_string(dir.join("thr/series.csv")).unwrap();
    assert_eq!(series.lines().count(), 1 + 5, "{series}");

    for role in ["solid", "fluid"] {
        let server = Server::start(&dir, role, "s.toml");
        let out = format!("{role}_remote");
        let flag = format!("--{role}-at");
        let t0 = Instant::now();
        let o = run(
            &dir,
            &[
                "run",
                "s.toml",
                "--out",
                &out,
                "--quiet",
                &flag,
                &server.addr,
            ],
            Some(1),
        );
        eprintln!(
            "{role} in a second process: 20 windows in {:.1} s",
            t0.elapsed().as_secs_f64()
        );
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let (code, err) = server.finish();
        assert_eq!(code, Some(0), "the {role} server: {err}");
        assert!(err.contains("serving the coupler at"), "{err}");
        assert!(
            stepper_state(&dir, Path::new("s.toml"), &out) == reference,
            "{role} remote: the interface history or a participant state differs from the threaded run"
        );
        let (a, b) = (dir.join("thr"), dir.join(&out));
        assert!(
            std::fs::read(a.join("series.csv")).unwrap()
                == std::fs::read(b.join("series.csv")).unwrap()
        );
        // No final outputs after a stop at a checkpoint: coupling.csv is in the checkpoint;
        // the VTU frames (read from the local copy of the remote side) are on disk.
        let vtu_a = files(&a.join("vtu"));
        let vtu_b = files(&b.join("vtu"));
        assert!(!vtu_a.is_empty());
        assert!(vtu_a == vtu_b, "{role} remote: VTU frames differ");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killed_solid_process_stops_the_run_with_a_named_error_and_the_checkpoint_resumes() {
    let dir = scratch("servekill");
    std::fs::write(dir.join("s.toml"), default_scene(40, false)).unwrap();
    let o = run(&dir, &["run", "s.toml", "--out", "thr", "--quiet"], None);
    assert!(o.status.success(), "{}", stderr(&o));

    let mut server = Server::start(&dir, "solid", "s.toml");
    let mut child = Command::new(EKFSI)
        .args([
            "run",
            "s.toml",
            "--out",
            "lost",
            "--quiet",
            "--solid-at",
            &server.addr,
        ])
        .current_dir(&dir)
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let log = dir.join("lost/ekfsi.log");
    let t0 = Instant::now();
    // After the first checkpoint (window 20) and two more windows: mid-run.
    while std::fs::read_to_string(&log)
        .map(|s| s.matches("coupling window converged").count())
        .unwrap_or(0)
        < 22
    {
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        assert!(t0.elapsed() < Duration::from_secs(600));
        std::thread::sleep(Duration::from_millis(10));
    }
    server.child.kill().unwrap();
    let _ = server.child.wait();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(1), "{err}");
    let lines = error_lines(&err);
    assert_eq!(lines.len(), 1, "{err}");
    let l = lines[0];
    assert!(
        l.contains("lost the solid at 127.0.0.1:")
            && l.contains(" in window ")
            && l.contains(", stage ")
            && l.contains("--resume"),
        "{l}"
    );
    let r = dir.join("lost");
    assert!(r.join("checkpoint.bin").exists());
    let summary = std::fs::read_to_string(r.join("run_summary.toml")).unwrap();
    assert!(summary.contains("failed"), "{summary}");
    // Resumed with the solid in this process.
    let o = run(
        &dir,
        &["run", "s.toml", "--out", "lost", "--quiet", "--resume"],
        None,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::read(dir.join("thr/series.csv")).unwrap()
            == std::fs::read(r.join("series.csv")).unwrap(),
        "series.csv after the resume differs from the uninterrupted run"
    );
    assert_eq!(
        coupling_without_times(&dir.join("thr/coupling.csv")),
        coupling_without_times(&r.join("coupling.csv"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fake participant answering the handshake with protocol version 99.
fn fake_participant() -> (String, std::thread::JoinHandle<Vec<u8>>) {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap().to_string();
    let h = std::thread::spawn(move || {
        let (mut s, _) = l.accept().unwrap();
        let mut hello = [0u8; 21];
        s.read_exact(&mut hello).unwrap();
        let mut w = Vec::new();
        w.extend_from_slice(b"EKFSIWIR");
        w.extend_from_slice(&99u32.to_le_bytes());
        w.extend_from_slice(&hello[12..20]);
        w.push(0);
        w.extend_from_slice(&0u32.to_le_bytes());
        let _ = s.write_all(&w);
        hello.to_vec()
    });
    (addr, h)
}

#[test]
fn bad_addresses_and_peers_exit_2_with_one_line_and_leave_the_folder() {
    let dir = scratch("servebad");
    std::fs::write(dir.join("s.toml"), default_scene(4, false)).unwrap();
    std::fs::write(dir.join("other.toml"), default_scene(3, false)).unwrap();
    // An existing run folder whose results must stay as they are.
    let old = dir.join("old");
    std::fs::create_dir_all(&old).unwrap();
    std::fs::write(old.join("scene.resolved.toml"), "title = \"old\"\n").unwrap();
    std::fs::write(old.join("series.csv"), "t\n0\n").unwrap();
    let before = files(&old);
    let refused = |args: &[&str], needle: &str| {
        let o = run(&dir, args, None);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        let lines = error_lines(&err);
        assert_eq!(lines.len(), 1, "{args:?}: {err}");
        assert!(lines[0].contains(needle), "{args:?}: {err}");
        assert!(files(&old) == before, "{args:?} touched the run folder");
        lines[0].to_string()
    };

    // Nobody listens on that port.
    let free = TcpListener::bind("127.0.0.1:0").unwrap();
    let nobody = free.local_addr().unwrap().to_string();
    drop(free);
    let run_args = |flag: &'static str, addr: &str| -> Vec<String> {
        [
            "run", "s.toml", "--out", "old", "--force", "--quiet", flag, addr,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let a = run_args("--solid-at", &nobody);
    let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
    refused(&a, "unreachable");
    let a = run_args("--fluid-at", "no-such-host.invalid:1");
    let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
    refused(&a, "fluid participant at no-such-host.invalid:1");

    // A port in use.
    let busy = TcpListener::bind("127.0.0.1:0").unwrap();
    let busy_addr = busy.local_addr().unwrap().to_string();
    refused(
        &["serve", "solid", "s.toml", "--listen", &busy_addr],
        "cannot listen on",
    );
    drop(busy);

    // A participant of another protocol version.
    let (fake, h) = fake_participant();
    let a = run_args("--solid-at", &fake);
    let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
    refused(&a, "protocol version 99");
    let hello = h.join().unwrap();
    assert_eq!(&hello[..8], b"EKFSIWIR");
    assert_eq!(u32::from_le_bytes(hello[8..12].try_into().unwrap()), 1);
    assert_eq!(hello[20], 1, "role byte of the solid");

    // A participant of another scene refuses, and exits 2 itself.
    let server = Server::start(&dir, "solid", "other.toml");
    let a = run_args("--solid-at", &server.addr);
    let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
    refused(&a, "another scene");
    let (code, err) = server.finish();
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(error_lines(&err).len(), 1, "{err}");
    assert!(error_lines(&err)[0].contains("another scene"), "{err}");

    // A participant serving the fluid, asked for the solid.
    let server = Server::start(&dir, "fluid", "s.toml");
    let a = run_args("--solid-at", &server.addr);
    let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
    refused(&a, "serves the fluid");
    assert_eq!(server.finish().0, Some(2));

    // A coupler of another protocol version, to a real participant.
    let server = Server::start(&dir, "solid", "s.toml");
    let mut s = TcpStream::connect(&server.addr).unwrap();
    let mut hello = Vec::new();
    hello.extend_from_slice(b"EKFSIWIR");
    hello.extend_from_slice(&7u32.to_le_bytes());
    hello.extend_from_slice(&0u64.to_le_bytes());
    hello.push(1);
    s.write_all(&hello).unwrap();
    let mut answer = Vec::new();
    s.read_to_end(&mut answer).unwrap();
    assert_eq!(&answer[..8], b"EKFSIWIR");
    assert_eq!(answer[20], 1, "refused");
    let reason = String::from_utf8_lossy(&answer[25..]).to_string();
    assert!(reason.contains("protocol version 7"), "{reason}");
    let (code, err) = server.finish();
    assert_eq!(code, Some(2), "{err}");
    assert!(
        error_lines(&err).len() == 1 && err.contains("protocol version 7"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
