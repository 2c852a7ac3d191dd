//! The `ekfsi` binary end to end: shipped scenes pass `check`; each bad-input class gives its
//! one-line message and exit code 2 with nothing written; `--force` / `--resume` semantics; a
//! short coupled run writes every listed output and a `run_summary.toml` saying how it ended
//! (finished, failed with the time reached and the reason, interrupted); a run stopped after its
//! first checkpoint and resumed ends with the same `series.csv` as an uninterrupted run (to
//! 1e-10); a sweep or figure with a failed member lists it in its summary and exits 1, and a
//! failed figure member is left out of the picture.

mod common;

use cases::commands::members::{RunStatus, RunSummaryFile};
use common::*;
use std::path::Path;
use std::process::Command;

fn run_summary(dir: &Path) -> RunSummaryFile {
    RunSummaryFile::read(dir)
        .unwrap_or_else(|| panic!("no run_summary.toml in {}", dir.display()))
        .unwrap()
}

/// A quick rigid scene whose first window cannot converge (one coupling iteration allowed, no
/// smaller step to retry at): `ekfsi run` fails at t = 0.
fn failing_scene() -> String {
    let t = set_line(
        &quick_scene(true, 2, 0),
        "max_iterations",
        "max_iterations = 1",
    );
    set_line(&t, "min_step", "min_step = 2e-4")
}

#[test]
fn every_shipped_scene_passes_check() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().map(|x| x == "toml").unwrap_or(false) {
            let o = ekfsi(&["check", p.to_str().unwrap()], &dir);
            assert!(o.status.success(), "{}: {}", p.display(), stderr(&o));
            assert!(String::from_utf8_lossy(&o.stdout).contains("Reynolds"));
            n += 1;
        }
    }
    // One per member of seed figures 2–12 plus the default.
    assert!(n >= 40, "only {n} scenes");
}

#[test]
fn bad_input_table_exit_2_nothing_written() {
    let dir = scratch("bad");
    let t = template();
    std::fs::write(dir.join("garbage.msh"), "hello\n").unwrap();
    let fluid_block = "[fluid]\ndensity = 1000.0        # kg/m^3, rho_f\nviscosity = 1e-3        # Pa s, mu\npermittivity = 7.08e-10 # F/m, epsilon_f\n";
    assert!(t.contains(fluid_block), "template layout changed");
    // (class, scene text, expected fragments of the message)
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "unknown key",
            t.replace("viscosity = 1e-3", "viscosty = 1e-3"),
            vec![
                "unknown key `fluid.viscosty`",
                "did you mean `fluid.viscosity`",
            ],
        ),
        (
            "unknown top-level key",
            t.replace("effects = [", "efects = ["),
            vec!["`efects`", "did you mean `effects`"],
        ),
        (
            "unknown effect",
            t.replace("\"dep\", \"solid_inertia\"]", "\"dpe\", \"solid_inertia\"]"),
            vec!["\"dpe\"", "did you mean \"dep\""],
        ),
        (
            "unknown solid model",
            t.replace("model = \"neo_hookean\"", "model = \"neohookean\""),
            vec!["solid.model", "did you mean \"neo_hookean\""],
        ),
        (
            "missing field",
            set_line(&t, "shear_modulus", ""),
            vec!["`solid.shear_modulus` is missing"],
        ),
        (
            "missing section",
            t.replace(fluid_block, ""),
            vec!["`fluid` is missing"],
        ),
        (
            "wrong type",
            set_line(&t, "step", "step = \"fast\""),
            vec!["time.step"],
        ),
        (
            "G0 <= 0",
            set_line(&t, "shear_modulus", "shear_modulus = -5.0"),
            vec!["`solid.shear_modulus`", "> 0"],
        ),
        (
            "dt <= 0",
            set_line(&t, "step", "step = 0.0"),
            vec!["`time.step`", "> 0"],
        ),
        (
            "particle outside the channel",
            set_line(&t, "centre", "centre = [-60e-6, 0.0]"),
            vec!["`particle.centre`", "outside the channel"],
        ),
        (
            "particle touching a wall",
            set_line(
                &set_line(&t, "centre", "centre = [-20e-6, 18.95e-6]"),
                "symmetric",
                "symmetric = false",
            ),
            vec!["`particle.centre`", "wall"],
        ),
        (
            "DEP without electric",
            set_line(&t, "effects", "effects = [\"dep\", \"solid_inertia\"]"),
            vec!["\"dep\" needs \"electric\""],
        ),
        (
            "inertialess free particle under Dirichlet–Neumann",
            set_line(
                &set_line(
                    &t,
                    "effects",
                    "effects = [\"electric\", \"electrophoresis\", \"dep\"]",
                ),
                "interface_condition",
                "interface_condition = \"dirichlet_neumann\"",
            ),
            vec![
                "`coupling.interface_condition`",
                "solid_inertia",
                "robin_neumann",
            ],
        ),
        (
            "Newmark without solid inertia",
            set_line(
                &set_line(
                    &t,
                    "effects",
                    "effects = [\"electric\", \"electrophoresis\", \"dep\"]",
                ),
                "integrator",
                "integrator = \"newmark\"",
            ),
            vec!["`solid.integrator`", "solid_inertia"],
        ),
        (
            "removed integrator",
            set_line(&t, "integrator", "integrator = \"generalized_alpha\""),
            vec!["generalized_alpha", "bdf2"],
        ),
        (
            "time tolerance <= 0",
            set_line(&t, "step", "step = 2e-4\ntolerance = -1e-3"),
            vec!["`time.tolerance`", "(0, 1)"],
        ),
        (
            "max_step below min_step and step",
            set_line(&t, "step", "step = 2e-4\ntolerance = 1e-2\nmax_step = 1e-6"),
            vec!["`time.max_step`", ">= time.step", "time.min_step"],
        ),
        (
            "max_step without tolerance",
            set_line(&t, "step", "step = 2e-4\nmax_step = 1e-3"),
            vec!["`time.max_step`", "time.tolerance is not"],
        ),
        (
            "coupling tolerance too loose for the time tolerance",
            set_line(&t, "step", "step = 2e-4\ntolerance = 5e-4"),
            vec!["`coupling.relative_tolerance`", "time.tolerance / 10"],
        ),
        (
            "lagged geometry under the time tolerance",
            set_line(
                &set_line(&t, "step", "step = 2e-4\ntolerance = 1e-2"),
                "geometry",
                "geometry = \"lagged\"",
            ),
            vec!["`coupling.geometry`", "first order"],
        ),
        (
            "unreadable mesh file",
            t.replace("# file = \"particle.msh\"", "file = \"no-such.msh\""),
            vec!["`mesh.file`", "cannot read"],
        ),
        (
            "mesh file not gmsh",
            t.replace("# file = \"particle.msh\"", "file = \"garbage.msh\""),
            vec!["`mesh.file`", "not a Gmsh mesh"],
        ),
        (
            "bad relaxation",
            set_line(&t, "initial_relaxation", "initial_relaxation = 1.5"),
            vec!["`coupling.initial_relaxation`"],
        ),
        (
            "absurd absolute tolerance",
            set_line(&t, "absolute_tolerance", "absolute_tolerance = 1e308"),
            vec!["`coupling.absolute_tolerance`", "must lie in [0, 1e-8) m"],
        ),
        (
            "absolute tolerance of the particle size",
            set_line(&t, "absolute_tolerance", "absolute_tolerance = 1e-6"),
            vec!["`coupling.absolute_tolerance`", "first iteration"],
        ),
        (
            "relative tolerance of one",
            set_line(&t, "relative_tolerance", "relative_tolerance = 1.0"),
            vec!["`coupling.relative_tolerance`", "(0, 1)"],
        ),
        (
            "symmetric off-axis",
            set_line(&t, "angle_deg", "angle_deg = 60.0"),
            vec!["`mesh.symmetric`"],
        ),
    ];
    for (class, text, fragments) in &cases {
        let scene = dir.join("bad.toml");
        std::fs::write(&scene, text).unwrap();
        for args in [
            vec!["check", "bad.toml"],
            vec!["run", "bad.toml", "--out", "never"],
        ] {
            let o = ekfsi(&args, &dir);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{class}: {args:?}: {e}");
            for f in fragments {
                assert!(e.contains(f), "{class}: message lacks {f:?}: {e}");
            }
            assert!(!e.contains("panicked"), "{class}: {e}");
            let first = e.lines().next().unwrap_or("");
            assert!(first.starts_with("error: "), "{class}: {e}");
            assert!(
                !dir.join("never").exists(),
                "{class}: output written on bad input"
            );
        }
    }
    // Unreadable scene path.
    let o = ekfsi(&["check", "missing.toml"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot read the scene file"));
    // Bad flags and values of other subcommands.
    std::fs::write(dir.join("ok.toml"), &t).unwrap();
    let o = ekfsi(
        &[
            "sweep",
            "ok.toml",
            "--vary",
            "solid.shear_modulu=1,2",
            "--out",
            "sw",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("did you mean `solid.shear_modulus`"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("sw").exists());
    let o = ekfsi(
        &[
            "sweep",
            "ok.toml",
            "--vary",
            "solid.shear_modulus=1,-2",
            "--out",
            "sw",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("solid.shear_modulus"));
    assert!(!dir.join("sw").exists());
    let o = ekfsi(&["figure", "13"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("2..=12"), "{}", stderr(&o));
    let o = ekfsi(&["run", "--frobnicate"], &dir);
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn force_and_resume_semantics_on_folders() {
    let dir = scratch("force");
    std::fs::write(dir.join("s.toml"), quick_scene(true, 2, 0)).unwrap();
    // A folder that is not a run folder: refused even with --force, untouched.
    std::fs::create_dir_all(dir.join("mine")).unwrap();
    std::fs::write(dir.join("mine/notes.txt"), "keep me").unwrap();
    for args in [
        vec!["run", "s.toml", "--out", "mine"],
        vec!["run", "s.toml", "--out", "mine", "--force"],
    ] {
        let o = ekfsi(&args, &dir);
        assert_eq!(o.status.code(), Some(2), "{args:?} {}", stderr(&o));
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("mine/notes.txt")).unwrap(),
        "keep me"
    );
    // --resume without a checkpoint.
    let o = ekfsi(&["run", "s.toml", "--out", "mine", "--resume"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("checkpoint"));
    // --force with --resume is a usage error.
    let o = ekfsi(
        &["run", "s.toml", "--out", "x", "--resume", "--force"],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

fn assert_same_series(a: &Path, b: &Path) {
    let read = |p: &Path| -> Vec<Vec<f64>> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect())
            .collect()
    };
    let (ra, rb) = (read(a), read(b));
    assert_eq!(ra.len(), rb.len(), "row counts differ");
    for (x, y) in ra.iter().zip(&rb) {
        for (u, v) in x.iter().zip(y) {
            let scale = u.abs().max(v.abs()).max(1e-30);
            assert!((u - v).abs() <= 1e-10 * scale, "series differ: {u} vs {v}");
        }
    }
}

/// A short coupled run (neo-Hookean particle, coarse mesh, 3 windows) writes every listed
/// output; running it again into the same folder needs --force, which clears stale files.
#[test]
fn short_coupled_run_writes_every_output() {
    let dir = scratch("run");
    std::fs::write(dir.join("s.toml"), quick_scene(false, 3, 0)).unwrap();
    let o = ekfsi(&["run", "s.toml", "--out", "r", "--quiet"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = dir.join("r");
    let rs = run_summary(&r);
    assert_eq!(rs.status, RunStatus::Finished);
    assert_eq!(
        (rs.exit_code, rs.windows, rs.retried_windows),
        (0, Some(3), Some(0))
    );
    assert!(
        (rs.t_end_s - 6e-4).abs() < 1e-15 && rs.end_requested_s == 6e-4,
        "{rs:?}"
    );
    assert!(rs.reason.is_empty() && rs.wall_seconds > 0.0, "{rs:?}");
    for f in [
        "run_summary.toml",
        "scene.resolved.toml",
        "series.csv",
        "coupling.csv",
        "fluid.pvd",
        "solid.pvd",
        "outlines.png",
        "velocity.png",
        "angle_bend.png",
        "flow_t0.400ms.png",
        "efield_t0.400ms.png",
        "outlines.csv",
        "vtu/fluid_00000.vtu",
        "vtu/solid_00003.vtu",
    ] {
        assert!(r.join(f).exists(), "missing {f}");
    }
    // Every picture is a decodable PNG with a complete SVG twin.
    let mut pictures = 0;
    for e in std::fs::read_dir(&r).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "png") {
            let (w, h) = cases::outputs::plots::check_picture(&p).unwrap();
            assert!(w >= 600 && h >= 300, "{}: {w} x {h}", p.display());
            pictures += 1;
        }
    }
    assert_eq!(pictures, 5);
    let series = std::fs::read_to_string(r.join("series.csv")).unwrap();
    assert!(
        series.starts_with("t [s],xc [m],yc [m],up [m/s],vp [m/s],theta_deg [deg],bend [-],stretch_D [-],iters [-],residual [-]"),
        "{series}"
    );
    assert_eq!(series.lines().count(), 1 + 4, "{series}");
    let last: Vec<f64> = series
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert!(last.iter().all(|v| v.is_finite()));
    // Moves toward +x (zeta_p < 0), stays on the centreline, stands at 90 deg.
    assert!(last[1] > -20e-6, "xc = {}", last[1]);
    assert!(
        last[2].abs() < 1e-9 && (last[5] - 90.0).abs() < 1e-3,
        "{last:?}"
    );
    // The resolved scene is a valid scene.
    let o = ekfsi(&["check", "r/scene.resolved.toml"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    // Same folder again: refused without --force; --force clears stale files.
    let o = ekfsi(&["run", "s.toml", "--out", "r", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--force"));
    std::fs::write(r.join("stale.txt"), "old").unwrap();
    let o = ekfsi(&["run", "s.toml", "--out", "r", "--quiet", "--force"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!r.join("stale.txt").exists());
    assert!(r.join("series.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run stopped right after its first checkpoint (as a killed process leaves its folder:
/// no final outputs) and resumed with --resume ends with the same series.csv as an
/// uninterrupted run, to 1e-10.
#[test]
fn killed_after_first_checkpoint_and_resumed_matches() {
    let dir = scratch("resume");
    std::fs::write(dir.join("s.toml"), quick_scene(false, 4, 2)).unwrap();
    let o = ekfsi(&["run", "s.toml", "--out", "full", "--quiet"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = Command::new(EKFSI)
        .args(["run", "s.toml", "--out", "part", "--quiet"])
        .current_dir(&dir)
        .env("EKFSI_STOP_AFTER_CHECKPOINTS", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(dir.join("part/checkpoint.bin").exists());
    assert!(
        !dir.join("part/coupling.csv").exists(),
        "a stopped run must not have final outputs"
    );
    let rs = run_summary(&dir.join("part"));
    assert_eq!((rs.status, rs.exit_code), (RunStatus::Interrupted, 1));
    // The series row written with the checkpoint after window 2 (of 2e-4 s each).
    assert!((rs.t_end_s - 4e-4).abs() < 1e-15, "{rs:?}");
    let o = ekfsi(
        &["run", "s.toml", "--out", "part", "--quiet", "--resume"],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let rs = run_summary(&dir.join("part"));
    assert_eq!(
        (rs.status, rs.windows, rs.t_end_s),
        (RunStatus::Finished, Some(4), 8e-4)
    );
    assert_same_series(&dir.join("full/series.csv"), &dir.join("part/series.csv"));
    // A different scene cannot resume this folder.
    std::fs::write(dir.join("other.toml"), quick_scene(false, 5, 2)).unwrap();
    let o = Command::new(EKFSI)
        .args(["run", "other.toml", "--out", "part2", "--quiet"])
        .current_dir(&dir)
        .env("EKFSI_STOP_AFTER_CHECKPOINTS", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let o = ekfsi(
        &["run", "s.toml", "--out", "part2", "--quiet", "--resume"],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("scene differs"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ekfsi sweep` runs one member per value (rigid particle, two values) and writes a summary
/// whose rows follow the values; a faster-moving member comes from the stronger field.
#[test]
fn sweep_writes_member_folders_and_summary() {
    let dir = scratch("sweep");
    std::fs::write(dir.join("s.toml"), quick_scene(true, 2, 0)).unwrap();
    let o = ekfsi(
        &[
            "sweep",
            "s.toml",
            "--vary",
            "electrokinetics.field_strength=5e3,10e3",
            "--out",
            "sw",
            "--quiet",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = std::fs::read_to_string(dir.join("sw/summary.csv")).unwrap();
    let rows: Vec<Vec<String>> = summary
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|s| s.to_string()).collect())
        .collect();
    assert_eq!(rows.len(), 2, "{summary}");
    assert!(rows.iter().all(|r| r[1] == "ok"), "{summary}");
    for f in [
        "field_strength=5e3/series.csv",
        "field_strength=10e3/series.csv",
    ] {
        assert!(dir.join("sw").join(f).exists(), "missing {f}");
    }
    // Smoluchowski: the rigid particle's speed scales with E (up column), ratio ~2.
    let up: Vec<f64> = rows.iter().map(|r| r[5].parse().unwrap()).collect();
    assert!(up[1] / up[0] > 1.8 && up[1] / up[0] < 2.2, "{up:?}");
    // Existing sweep folder without --force.
    let o = ekfsi(
        &[
            "sweep",
            "s.toml",
            "--vary",
            "electrokinetics.field_strength=5e3",
            "--out",
            "sw",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ekfsi figure 3 --end` (a preview of seed fig. 3: nearly rigid circles at three
/// confinements) runs its members and writes the picture and summary.
#[test]
fn figure_preview_writes_picture() {
    let dir = scratch("figure");
    let o = ekfsi(
        &["figure", "3", "--end", "2e-4", "--out", "f3", "--quiet"],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("f3/fig3.png").exists());
    let csv = std::fs::read_to_string(dir.join("f3/figure.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.contains(",ok,")), "{csv}");
    let all_ok = std::fs::read(dir.join("f3/fig3.png")).unwrap();
    // The last member marked failed (its folder keeps all its data): figure.csv says so, the
    // command exits 1, and the picture is the one drawn without that member at all.
    let last = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .to_string();
    let member = dir.join("f3").join(&last);
    let text = std::fs::read_to_string(member.join("run_summary.toml")).unwrap();
    let failed = text
        .replace("status = \"finished\"", "status = \"failed\"")
        .replace("exit_code = 0", "exit_code = 1")
        .replace("reason = \"\"", "reason = \"solid Newton failed (test)\"");
    std::fs::write(member.join("run_summary.toml"), failed).unwrap();
    let o = ekfsi(&["collect", "f3"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("f3/figure.csv")).unwrap();
    let row = csv.lines().last().unwrap();
    assert!(row.starts_with(&format!("{last},failed,")), "{csv}");
    assert!(
        row.ends_with(",0.0002,\"exit 1 at t = 2.0000e-4 s: solid Newton failed (test)\""),
        "{csv}"
    );
    let without_failed = std::fs::read(dir.join("f3/fig3.png")).unwrap();
    assert_ne!(without_failed, all_ok, "the failed member was drawn");
    std::fs::rename(&member, dir.join("moved")).unwrap();
    let o = ekfsi(&["collect", "f3"], &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(std::fs::read_to_string(dir.join("f3/figure.csv"))
        .unwrap()
        .lines()
        .last()
        .unwrap()
        .starts_with(&format!("{last},missing,")));
    assert_eq!(
        std::fs::read(dir.join("f3/fig3.png")).unwrap(),
        without_failed
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run that fails leaves its run summary: failed, exit 1, the time it reached (t = 0 here:
/// no window converged) and the runner's reason in one line; `--force` may overwrite that folder.
#[test]
fn failed_run_leaves_a_run_summary() {
    let dir = scratch("failed");
    std::fs::write(dir.join("s.toml"), failing_scene()).unwrap();
    let o = ekfsi(&["run", "s.toml", "--out", "r", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let rs = run_summary(&dir.join("r"));
    assert_eq!(rs.status, RunStatus::Failed);
    assert_eq!((rs.exit_code, rs.windows, rs.t_end_s), (1, Some(0), 0.0));
    assert_eq!(rs.end_requested_s, 4e-4);
    assert!(
        rs.reason.contains("coupling did not converge"),
        "{}",
        rs.reason
    );
    assert_eq!(rs.reason.lines().count(), 1);
    let o = ekfsi(&["run", "s.toml", "--out", "r", "--quiet", "--force"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    // Bad input (an existing folder without --force) writes no summary.
    std::fs::remove_file(dir.join("r/run_summary.toml")).unwrap();
    let o = ekfsi(&["run", "s.toml", "--out", "r", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(!dir.join("r/run_summary.toml").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep with a member that fails: the summary keeps it (status failed, time reached, reason
/// naming the cause), the other member is ok, and the command exits 1.
#[test]
fn sweep_with_a_failed_member_exits_1_and_lists_it() {
    let dir = scratch("sweep-failed");
    std::fs::write(dir.join("s.toml"), failing_scene()).unwrap();
    let o = ekfsi(
        &[
            "sweep",
            "s.toml",
            "--vary",
            "coupling.max_iterations=60,1",
            "--out",
            "sw",
            "--quiet",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("member max_iterations=1: failed: exit 1 at t = 0.0000e0 s"),
        "{}",
        stderr(&o)
    );
    let summary = std::fs::read_to_string(dir.join("sw/summary.csv")).unwrap();
    let lines: Vec<&str> = summary.lines().collect();
    assert!(
        lines[0].ends_with(",folder [-],t_reached [s],reason [-]"),
        "{summary}"
    );
    assert!(lines[1].starts_with("60,ok,0.0004,"), "{summary}");
    assert!(
        lines[1].ends_with(",max_iterations=60,0.0004,"),
        "{summary}"
    );
    assert!(lines[2].starts_with("1,failed,0.0,"), "{summary}");
    assert!(
        lines[2].contains(
            ",max_iterations=1,0.0,\"exit 1 at t = 0.0000e0 s: window at t = 0.000000e0 s failed"
        ),
        "{summary}"
    );
    assert!(lines[2].contains("coupling did not converge"), "{summary}");
    // collect reads the same from the folders.
    let o = ekfsi(&["collect", "sw"], &dir);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        std::fs::read_to_string(dir.join("sw/summary.csv")).unwrap(),
        summary
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A valid, tiny field (1e-9 V/m): the interface residual's reference norm is zero, so no
/// relative residual exists; the run still reaches its end, and no table holds inf or NaN.
#[test]
fn tiny_field_runs_to_its_end() {
    let dir = scratch("tiny-field");
    let t = set_line(
        &quick_scene(false, 2, 0),
        "field_strength",
        "field_strength = 1e-9",
    );
    std::fs::write(dir.join("s.toml"), t).unwrap();
    let o = ekfsi(&["run", "s.toml", "--out", "r", "--quiet"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let rs = run_summary(&dir.join("r"));
    assert_eq!(rs.status, RunStatus::Finished);
    assert!((rs.t_end_s - 4e-4).abs() < 1e-15, "{rs:?}");
    for f in ["series.csv", "coupling.csv"] {
        let text = std::fs::read_to_string(dir.join("r").join(f)).unwrap();
        let low = text.to_lowercase();
        assert!(!low.contains("inf") && !low.contains("nan"), "{f}: {text}");
    }
    // coupling.csv states which residuals are absolute (zero reference norm).
    let c = cases::outputs::files::read_csv(&dir.join("r").join("coupling.csv")).unwrap();
    let abs = c
        .column("residual_absolute")
        .expect("a residual_absolute column");
    assert!(abs.iter().all(|v| *v == 0.0 || *v == 1.0), "{abs:?}");
    assert!(
        abs.contains(&1.0),
        "no window reports an absolute residual: {abs:?}"
    );
    assert!(c.column("residual").unwrap().iter().all(|r| r.is_finite()));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ekfsi check` as a new user runs it. A DEP-only scene (ζₚ = 0, E = 20 kV/m) with a soft disk
/// (G₀ = 25 Pa): the Maxwell stress is the drive (U = εE²a/μ = 2.83e-4 m/s) and its capillary
/// number εE²/G₀ = 7.08e-10 · 4e8 / 25 = 1.13e-2 is reported; nothing says that nothing drives
/// the flow or that the disk could be rigid. The shear scene of seed fig. 2 (Ca = 0.05)
/// reports μγ̇/G₀ = 0.05, not μU/(aG₀) from the wall speed (0.75).
#[test]
fn effect_report_names_the_drive_of_dep_only_and_shear_scenes() {
    let dir = scratch("effects");
    let mut t = template();
    t = set_line(
        &t,
        "effects",
        r#"effects = ["electric", "dep", "solid_inertia"]"#,
    );
    t = set_line(&t, "shape", r#"shape = "circle""#);
    // A circle has only a radius: drop the capsule's tip-to-tip length.
    t = t
        .lines()
        .filter(|l| !l.starts_with("length = 12e-6"))
        .collect::<Vec<_>>()
        .join("\n");
    t = set_line(&t, "zeta_particle", "zeta_particle = 0.0");
    t = set_line(&t, "field_strength", "field_strength = 20e3");
    std::fs::write(dir.join("dep.toml"), t).unwrap();
    let o = ekfsi(&["check", "dep.toml"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("(dep εE²a/μ)"), "{text}");
    let dep = text
        .lines()
        .find(|l| l.starts_with("drive dep"))
        .expect("a DEP drive line");
    assert!(
        dep.contains("Ca = εE²/G₀") && dep.contains("= 1.133e-2"),
        "{dep}"
    );
    assert!(!text.contains("nothing drives"), "{text}");
    assert!(!text.contains("rigid\" would be cheaper"), "{text}");
    assert!(!text.contains("warning"), "{text}");

    let o = ekfsi(&["scene", "--show", "fig2_ca0.05"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(dir.join("shear.toml"), &o.stdout).unwrap();
    let o = ekfsi(&["check", "shear.toml"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let shear = text
        .lines()
        .find(|l| l.starts_with("drive shear"))
        .expect("a shear drive line");
    assert!(
        shear.contains("Ca = μγ̇/G₀") && shear.contains("= 5.000e-2"),
        "{shear}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ekfsi scene` prints the default scene as a run resolves it (every key with its value, no
/// comments); `ekfsi scene --template` the commented template (units, the effects vocabulary).
#[test]
fn scene_prints_the_default_and_template_the_commented_one() {
    let dir = scratch("scene-template");
    let plain = ekfsi(&["scene"], &dir);
    assert!(plain.status.success(), "{}", stderr(&plain));
    let plain = String::from_utf8_lossy(&plain.stdout).to_string();
    assert!(
        !plain.lines().any(|l| l.trim_start().starts_with('#')),
        "{plain}"
    );
    let back = cases::scene::Scene::from_toml_str(&plain).unwrap();
    assert_eq!(back, cases::scene::Scene::default());
    let t = ekfsi(&["scene", "--template"], &dir);
    assert!(t.status.success(), "{}", stderr(&t));
    let t = String::from_utf8_lossy(&t.stdout).to_string();
    assert_eq!(t, cases::scene::DEFAULT_SCENE_TOML);
    assert!(
        t.contains("#   electrophoresis") && t.contains("# m, channel"),
        "{t}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ekfsi check` warns about coupling settings that diverge on a free particle (estimates:
/// `cases/src/scene/advice.rs`): explicit Dirichlet–Neumann (estimated gain −42 on translation and
/// −170 on the first bending mode at the default dt), explicit Robin–Neumann on a deformable
/// particle, constant relaxation 0.1 under Dirichlet–Neumann (error factor
/// |1 − 0.1 (1 + 170)| ≈ 16 per iteration) and under Robin–Neumann on a
/// deformable particle (measured to fail, README coupling table); the default scene gets none.
#[test]
fn check_warns_about_diverging_coupling_settings() {
    let dir = scratch("advice");
    let t = template();
    let cases: [(&str, String, &[&str]); 5] = [
        ("default", t.clone(), &[]),
        (
            "explicit_dn",
            set_line(
                &set_line(&t, "scheme", "scheme = \"explicit\""),
                "interface_condition",
                "interface_condition = \"dirichlet_neumann\"",
            ),
            &[
                "coupling.scheme = \"explicit\" with dirichlet_neumann",
                "|g| ≥ 1",
            ],
        ),
        (
            "explicit_rn",
            set_line(&t, "scheme", "scheme = \"explicit\""),
            &["deformable free particle", "serial_implicit"],
        ),
        (
            "constant_dn",
            set_line(
                &set_line(&t, "acceleration", "acceleration = \"constant\""),
                "interface_condition",
                "interface_condition = \"dirichlet_neumann\"",
            ),
            &[
                "coupling.acceleration = \"constant\"",
                "initial_relaxation <",
            ],
        ),
        (
            "constant_rn",
            set_line(&t, "acceleration", "acceleration = \"constant\""),
            &["constant\" on a deformable free particle", "iqn_ils"],
        ),
    ];
    for (name, text, expected) in cases {
        let file = format!("{name}.toml");
        std::fs::write(dir.join(&file), text).unwrap();
        let o = ekfsi(&["check", &file], &dir);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        let coupling_warnings: Vec<&str> = out
            .lines()
            .filter(|l| l.starts_with("warning: coupling."))
            .collect();
        if expected.is_empty() {
            assert!(coupling_warnings.is_empty(), "{name}: {out}");
        }
        for e in expected {
            assert!(out.contains(e), "{name}: expected {e:?} in\n{out}");
        }
    }
}
