//! The time-window driver with a synthetic stepper (a capsule translating at a prescribed
//! velocity: its centroid after time t is x0 + U t exactly), so the driver's own rules are
//! tested without the solvers: output rows at exact output times, retry at dt/2 down to
//! `time.min_step` then a clear failure, step growing back after a retry, refusal to write a
//! non-finite value, checkpoint + resume equality. The synthetic stepper is a
//! `CoupledStepper` (what the loop drives) and a `ParticleStepper` (what the capsule probe reads).

use cases::outputs::files::FolderMode;
use cases::run::capsule::{run, ParticleStepper};
use cases::run::runner::{
    drive, CoupledStepper, FailureKind, Observation, Probe, RunError, RunOptions, Schedule,
    WindowFailure, WindowReport,
};
use cases::scene::geometry::initial_outline;
use cases::scene::Scene;

/// Rigid translation at `velocity` (m/s). Windows longer than `max_dt` fail (as a coupling
/// that does not converge at large steps); from `poison_after` on, positions become NaN.
struct Translating {
    reference: Vec<[f64; 2]>,
    t: f64,
    velocity: [f64; 2],
    max_dt: f64,
    poison_after: f64,
    attempts: Vec<f64>,
}

impl Translating {
    fn new(scene: &Scene, velocity: [f64; 2], max_dt: f64) -> Self {
        Translating {
            reference: initial_outline(scene, 64),
            t: 0.0,
            velocity,
            max_dt,
            poison_after: f64::INFINITY,
            attempts: Vec::new(),
        }
    }
}

impl CoupledStepper for Translating {
    fn step_window(&mut self, _t: f64, dt: f64) -> Result<WindowReport, WindowFailure> {
        self.attempts.push(dt);
        if dt > self.max_dt * (1.0 + 1e-12) {
            return Err(WindowFailure {
                reason: format!("synthetic: dt = {dt:e} s above {:e} s", self.max_dt),
                kind: FailureKind::RetrySmaller,
            });
        }
        self.t += dt;
        Ok(WindowReport {
            iterations: 3,
            residual_norms: vec![vec![1e-13]],
            relative_residuals: vec![vec![Some(1e-7)]],
            ..Default::default()
        })
    }
    fn save_checkpoint(&self) -> Result<Vec<u8>, String> {
        Ok(self.t.to_le_bytes().to_vec())
    }
    fn load_checkpoint(&mut self, bytes: &[u8]) -> Result<(), String> {
        self.t = f64::from_le_bytes(bytes.try_into().map_err(|_| "bad checkpoint")?);
        Ok(())
    }
}

impl ParticleStepper for Translating {
    fn particle_boundary(&self) -> Vec<[f64; 2]> {
        let bad = self.t > self.poison_after;
        self.reference
            .iter()
            .map(|p| {
                if bad {
                    [f64::NAN, p[1]]
                } else {
                    [
                        p[0] + self.velocity[0] * self.t,
                        p[1] + self.velocity[1] * self.t,
                    ]
                }
            })
            .collect()
    }
    fn mean_velocity(&self) -> [f64; 2] {
        self.velocity
    }
    fn boundary_velocity(&self) -> Option<Vec<[f64; 2]>> {
        Some(vec![self.velocity; self.reference.len()])
    }
}

fn scene(step: f64, end: f64, out_every: f64, min_step: f64) -> Scene {
    let mut s = Scene::default();
    s.time.step = step;
    s.time.end = end;
    s.time.output_interval = Some(out_every);
    s.time.min_step = Some(min_step);
    s.time.checkpoint_every = 3;
    s.output.outline_times = vec![0.0, end];
    s.output.flow_field_times = vec![];
    s.output.vtu = false;
    assert!(s.validate().is_empty(), "{:?}", s.validate());
    s
}

fn dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ekfsi-runner-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn opts(out: &std::path::Path, mode: FolderMode) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        mode,
        quiet: true,
        stop_after_checkpoints: None,
    }
}

#[test]
fn rows_at_output_times_with_exact_translation() {
    let s = scene(1e-4, 1e-3, 2.5e-4, 1e-5);
    let out = dir("rows");
    let mut st = Translating::new(&s, [3e-4, 0.0], 1.0);
    let sum = run(&s, &mut st, &opts(&out, FolderMode::New)).unwrap();
    // 0.25 ms is not a multiple of 0.1 ms: windows are clipped to land on output times.
    let t = cases::outputs::files::read_csv(&out.join("series.csv")).unwrap();
    let times = t.column("t").unwrap();
    assert_eq!(times.len(), 5);
    for (k, tt) in times.iter().enumerate() {
        assert!((tt - 2.5e-4 * k as f64).abs() < 1e-15, "{times:?}");
    }
    // Centroid = x0 + U t (polygon centroid of a translated polygon is exact to rounding).
    let xc = t.column("xc").unwrap();
    for (x, tt) in xc.iter().zip(&times) {
        assert!((x - (-20e-6 + 3e-4 * tt)).abs() < 1e-17, "{x} at {tt}");
    }
    assert!(t
        .column("theta_deg")
        .unwrap()
        .iter()
        .all(|a| (a - 90.0).abs() < 1e-9));
    assert!(t.column("bend").unwrap().iter().all(|b| b.abs() < 1e-12));
    // interface.csv: every boundary node at every output time, in one order, at x0 + U t
    // with the stepper's velocity.
    let i = cases::outputs::files::read_csv(&out.join("interface.csv")).unwrap();
    let (it, node, x, vx) = (
        i.column("t").unwrap(),
        i.column("node").unwrap(),
        i.column("x").unwrap(),
        i.column("vx").unwrap(),
    );
    assert_eq!(it.len(), 5 * st.reference.len());
    for k in 0..it.len() {
        let n = k % st.reference.len();
        assert_eq!(node[k], n as f64);
        assert!((it[k] - times[k / st.reference.len()]).abs() < 1e-15);
        assert!((x[k] - (st.reference[n][0] + 3e-4 * it[k])).abs() < 1e-17);
        assert_eq!(vx[k], 3e-4);
    }
    assert!(sum.windows >= 10 && sum.retried_windows == 0);
    assert!(
        !out.join("checkpoint.bin").exists(),
        "a finished run keeps no checkpoint"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn failed_windows_are_halved_then_grow_back() {
    // Windows above 0.3e-4 s fail: 1e-4 → 5e-5 → 2.5e-5 succeeds, then the step doubles back
    // (5e-5 fails again, ...): the run finishes with retries counted.
    let s = scene(1e-4, 4e-4, 1e-4, 1e-5);
    let out = dir("halve");
    let mut st = Translating::new(&s, [3e-4, 0.0], 0.3e-4);
    let sum = run(&s, &mut st, &opts(&out, FolderMode::New)).unwrap();
    assert!((sum.t_end - 4e-4).abs() < 1e-15);
    assert!(sum.retried_windows > 0);
    assert_eq!(&st.attempts[..3], &[1e-4, 5e-5, 2.5e-5]);
    assert!((st.t - 4e-4).abs() < 1e-15);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn failure_below_the_floor_stops_with_a_report_and_outputs() {
    let s = scene(1e-4, 4e-4, 1e-4, 2e-5);
    let out = dir("floor");
    let mut st = Translating::new(&s, [3e-4, 0.0], 1e-5);
    match run(&s, &mut st, &opts(&out, FolderMode::New)) {
        Err(RunError::Failed(m)) => {
            assert!(
                m.contains("t = 0.000000e0 s") && m.contains("min_step") && m.contains("synthetic"),
                "{m}"
            );
        }
        other => panic!("expected a failure, got {other:?}"),
    }
    // 1e-4, 5e-5, 2.5e-5 tried; 1.25e-5 would be below the 2e-5 floor.
    assert_eq!(st.attempts, vec![1e-4, 5e-5, 2.5e-5]);
    assert!(out.join("series.csv").exists() && out.join("coupling.csv").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn non_finite_values_are_never_written() {
    let s = scene(1e-4, 4e-4, 1e-4, 1e-5);
    let out = dir("nan");
    let mut st = Translating::new(&s, [3e-4, 0.0], 1.0);
    st.poison_after = 2.5e-4;
    match run(&s, &mut st, &opts(&out, FolderMode::New)) {
        Err(RunError::Failed(m)) => assert!(m.contains("non-finite"), "{m}"),
        other => panic!("expected a failure, got {other:?}"),
    }
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap_or_default();
    assert!(
        !text.to_lowercase().contains("nan") && !text.contains("inf"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn stopped_after_checkpoint_and_resumed_equals_uninterrupted() {
    let s = scene(1e-4, 1e-3, 1e-4, 1e-5);
    let full = dir("full");
    run(
        &s,
        &mut Translating::new(&s, [3e-4, 1e-5], 1.0),
        &opts(&full, FolderMode::New),
    )
    .unwrap();
    let part = dir("part");
    let mut o = opts(&part, FolderMode::New);
    o.stop_after_checkpoints = Some(2);
    assert!(matches!(
        run(&s, &mut Translating::new(&s, [3e-4, 1e-5], 1.0), &o),
        Err(RunError::Interrupted)
    ));
    run(
        &s,
        &mut Translating::new(&s, [3e-4, 1e-5], 1.0),
        &opts(&part, FolderMode::Resume),
    )
    .unwrap();
    assert_eq!(
        std::fs::read_to_string(full.join("series.csv")).unwrap(),
        std::fs::read_to_string(part.join("series.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read_to_string(full.join("outlines.csv")).unwrap(),
        std::fs::read_to_string(part.join("outlines.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read_to_string(full.join("interface.csv")).unwrap(),
        std::fs::read_to_string(part.join("interface.csv")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&part);
}

/// A probe that records what the loop shows it (time of the stepper, window, report or not).
struct Seen(Vec<(f64, usize, bool)>);

impl Probe<Translating> for Seen {
    fn observe(&mut self, st: &mut Translating, at: &Observation<'_>) -> Result<(), RunError> {
        // The loop's time is the stepper's, up to the rounding of the sums of the steps (the
        // loop's own is set to the end time exactly at the end).
        assert!(
            (st.t - at.t).abs() < 1e-15,
            "stepper at {}, loop at {}",
            st.t,
            at.t
        );
        self.0.push((at.t, at.window, at.report.is_some()));
        Ok(())
    }
    fn save(&self) -> Result<Vec<u8>, String> {
        Err("no checkpoint".into())
    }
    fn load(&mut self, _bytes: &[u8]) -> Result<(), String> {
        Err("no checkpoint".into())
    }
}

/// The loop as the Turek–Hron benchmark uses it (`turek_hron.rs`): no run folder, a probe of
/// its own, whole steps. Every window is exactly the step (bit for bit, the last one too), the
/// probe sees the start and every accepted window, and a failure is not retried when the
/// minimum step is the step.
#[test]
fn a_probe_of_its_own_sees_every_whole_step_without_a_run_folder() {
    let s = scene(1e-4, 1e-3, 1e-4, 1e-4);
    let dt = 0.7e-4;
    let schedule = Schedule {
        end: 7.0 * dt,
        step: dt,
        min_step: dt,
        output_times: Vec::new(),
        checkpoint_every: 0,
        control: None,
        whole_steps: true,
        input: String::new(),
    };
    let mut st = Translating::new(&s, [3e-4, 0.0], 1.0);
    let mut seen = Seen(Vec::new());
    let sum = drive(&schedule, &mut st, &mut seen, None).unwrap();
    assert_eq!(sum.windows, 7);
    assert_eq!(st.attempts, vec![dt; 7]);
    assert_eq!(seen.0.len(), 8, "{:?}", seen.0);
    assert_eq!(seen.0[0], (0.0, 0, false));
    for (k, o) in seen.0.iter().enumerate().skip(1) {
        assert_eq!((o.1, o.2), (k, true));
    }
    assert_eq!(sum.out, std::path::PathBuf::new());
    // A window above the stepper's limit fails; min_step = step: no retry, one attempt.
    let mut st = Translating::new(&s, [3e-4, 0.0], 0.5 * dt);
    let mut seen = Seen(Vec::new());
    match drive(&schedule, &mut st, &mut seen, None) {
        Err(RunError::Failed(m)) => assert!(m.contains("synthetic"), "{m}"),
        other => panic!("expected a failure, got {other:?}"),
    }
    assert_eq!(st.attempts, vec![dt]);
    assert_eq!(seen.0.len(), 1);
}
