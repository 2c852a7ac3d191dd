//! Helpers shared by the `ekfsi` binary tests (`cli.rs`, `slurm.rs`, `serve.rs`, `resume.rs`,
//! `checkpoint.rs`, ...): a scratch folder, running the binary, a small quick scene made from
//! `ekfsi scene --template`, and comparisons of run folders.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const EKFSI: &str = env!("CARGO_BIN_EXE_ekfsi");

pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ekfsi-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn ekfsi(args: &[&str], dir: &Path) -> Output {
    Command::new(EKFSI)
        .args(args)
        .current_dir(dir)
        .env_remove("RUST_LOG")
        .output()
        .expect("running ekfsi")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

pub fn template() -> String {
    let o = Command::new(EKFSI)
        .args(["scene", "--template"])
        .output()
        .unwrap();
    assert!(o.status.success());
    String::from_utf8(o.stdout).unwrap()
}

/// Replaces the first line starting with `key =` (after optional spaces) by `line`.
pub fn set_line(text: &str, key: &str, line: &str) -> String {
    let mut done = false;
    text.lines()
        .map(|l| {
            if !done && l.trim_start().starts_with(&format!("{key} =")) {
                done = true;
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// A small, quick scene: coarse mesh, a few windows.
pub fn quick_scene(model_rigid: bool, windows: usize, checkpoint_every: usize) -> String {
    let mut t = template();
    t = set_line(&t, "particle_spacing", "particle_spacing = 0.4e-6");
    t = set_line(&t, "far_spacing", "far_spacing = 6e-6");
    t = set_line(&t, "step", "step = 2e-4");
    t = set_line(&t, "end", &format!("end = {}e-4", 2 * windows));
    t = set_line(&t, "output_interval", "output_interval = 2e-4");
    t = set_line(
        &t,
        "checkpoint_every",
        &format!("checkpoint_every = {checkpoint_every}"),
    );
    t = set_line(&t, "outline_times", "outline_times = [0.0, 4e-4]");
    t = set_line(&t, "flow_field_times", "flow_field_times = [4e-4]");
    if model_rigid {
        t = set_line(&t, "model", "model = \"rigid\"");
        t = set_line(&t, "shear_modulus", "");
    }
    t
}

/// `coupling.csv` without its wall-clock columns (`*_s`).
pub fn coupling_without_times(p: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    // Header cells are `name [unit]`: drop the stage wall times (`*_s`) by name.
    let keep: Vec<usize> = (0..header.len())
        .filter(|&k| !cases::outputs::files::column_name(header[k]).ends_with("_s"))
        .collect();
    assert!(keep.len() >= 8, "{header:?}");
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&k| c[k]).collect::<Vec<_>>().join(",")
        })
        .collect()
}

/// Every file below `dir` by its path relative to `dir`, with its bytes.
pub fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                m.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    m
}
