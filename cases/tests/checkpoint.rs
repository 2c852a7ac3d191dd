//! `checkpoint.bin` header (issue 15): `--resume` with a garbage file, a checkpoint of another
//! format version, or one of another scene exits 2 with one line saying what differs, and
//! leaves every file of the run folder as it was.

mod common;

use common::*;
use std::path::Path;
use std::process::Command;

fn copy(from: &Path, to: &Path) {
    for (rel, bytes) in files(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

/// `--resume` of `folder` with `scene`: exit 2, one stderr line containing `needle`, and the
/// folder unchanged.
fn refused(dir: &Path, scene: &str, folder: &str, needle: &str) {
    let before = files(&dir.join(folder));
    let o = ekfsi(&["run", scene, "--out", folder, "--quiet", "--resume"], dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].contains(needle), "{err}");
    assert!(
        before == files(&dir.join(folder)),
        "the refused resume changed '{folder}'"
    );
}

#[test]
fn mismatched_checkpoints_exit_2_naming_the_difference() {
    let dir = scratch("ckhdr");
    std::fs::write(dir.join("s.toml"), quick_scene(true, 3, 1)).unwrap();
    let o = Command::new(EKFSI)
        .args(["run", "s.toml", "--out", "part", "--quiet"])
        .current_dir(&dir)
        .env("EKFSI_STOP_AFTER_CHECKPOINTS", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let ck = std::fs::read(dir.join("part/checkpoint.bin")).unwrap();
    assert_eq!(&ck[..8], b"EKFSICKP");

    // Another scene: its hash differs, and the message names the first differing key.
    let other = set_line(&quick_scene(true, 3, 1), "end", "end = 7e-4");
    std::fs::write(dir.join("other.toml"), other).unwrap();
    refused(&dir, "other.toml", "part", "scene differs");
    refused(&dir, "other.toml", "part", "end = 0.0007");

    // Another format version.
    copy(&dir.join("part"), &dir.join("v9"));
    let mut v = ck.clone();
    v[8..12].copy_from_slice(&9u32.to_le_bytes());
    std::fs::write(dir.join("v9/checkpoint.bin"), v).unwrap();
    refused(&dir, "s.toml", "v9", "format version 9");

    // Garbage, and a truncated checkpoint.
    copy(&dir.join("part"), &dir.join("junk"));
    std::fs::write(dir.join("junk/checkpoint.bin"), b"not a checkpoint at all").unwrap();
    refused(&dir, "s.toml", "junk", "not an ekfsi checkpoint");
    copy(&dir.join("part"), &dir.join("cut"));
    std::fs::write(dir.join("cut/checkpoint.bin"), &ck[..ck.len() / 2]).unwrap();
    refused(&dir, "s.toml", "cut", "damaged");

    // The right scene resumes.
    let o = ekfsi(
        &["run", "s.toml", "--out", "part", "--quiet", "--resume"],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
