//! Coupled runs of the synthetic free-floating-body Dirichlet–Neumann model
//! (`coupler::synthetic`, docs/architecture.md, "Coupling a free particle"): seed capsule mass 2.3e-8 kg/m, drag 1e-2 N s/m²,
//! G0 = 25 Pa, electrophoretic slip 354 µm/s. Reference: the monolithic BDF1 step of the same
//! linear model (`FreeFloatingModel::monolithic_step`); the coupled solution must match it to
//! the coupling tolerance.

use std::sync::atomic::Ordering;
use std::sync::Arc;

use coupler::acceleration::{
    Acceleration, Aitken, AitkenConfig, ConstantRelaxation, IqnIls, IqnIlsConfig,
    RigidModeCorrection, RigidModeCorrectionConfig,
};
use coupler::linalg::norm;
use coupler::synthetic::{FreeFloatingModel, FreeFloatingParams, SyntheticFluid, SyntheticSolid};
use coupler::transport::ParticipantLink;
use coupler::CouplingError;
use coupler::{Coupler, CouplingConfig, GeometryCoupling, SchemeKind};

fn model() -> Arc<FreeFloatingModel> {
    Arc::new(FreeFloatingModel::new(FreeFloatingParams::seed_capsule(32)))
}

fn coupler_with(
    m: &Arc<FreeFloatingModel>,
    scheme: SchemeKind,
    acc: Box<dyn Acceleration>,
    threaded: bool,
) -> Coupler {
    let config = CouplingConfig {
        scheme,
        max_iterations: 60,
        ..Default::default()
    };
    let (f, s) = if threaded {
        (
            ParticipantLink::spawn_fluid(SyntheticFluid::new(m.clone())),
            ParticipantLink::spawn_solid(SyntheticSolid::new(m.clone())),
        )
    } else {
        (
            ParticipantLink::inline_fluid(SyntheticFluid::new(m.clone())),
            ParticipantLink::inline_solid(SyntheticSolid::new(m.clone())),
        )
    };
    Coupler::new(config, f, s, acc).expect("valid coupler")
}

/// Runs `windows` windows; returns iterations per window (Err on the first failure).
fn run(c: &mut Coupler, dt: f64, windows: usize) -> Result<Vec<usize>, CouplingError> {
    (0..windows)
        .map(|_| c.advance(dt).map(|r| r.iterations))
        .collect()
}

/// Monolithic reference trajectory: displacement after `windows` steps.
fn monolithic(m: &FreeFloatingModel, dt: f64, windows: usize) -> Vec<f64> {
    let mut w = vec![0.0; m.dim()];
    let mut v = vec![0.0; m.dim()];
    for _ in 0..windows {
        let wn = m.monolithic_step(dt, &w, &v);
        v = wn.iter().zip(&w).map(|(a, b)| (a - b) / dt).collect();
        w = wn;
    }
    w
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm(&d) / norm(b)
}

#[test]
fn plain_dn_gains_match_design_estimates() {
    // docs/architecture.md, "Coupling a free particle": rigid modes ≈ dt R/M ≈ 43 at 0.1 ms; first bending mode ≈ C/(dt K) ≈ 2.
    let m = model();
    let g = m.modal_gains(1e-4);
    assert!(
        (g[0] - 1e-2 * 1e-4 / 2.3e-8).abs() < 0.5,
        "translation gain {}",
        g[0]
    );
    let max_def = g[3..].iter().cloned().fold(0.0, f64::max);
    assert!(
        max_def > 1.0 && max_def < 3.0,
        "largest deformation gain {max_def}"
    );
}

#[test]
fn iqn_ils_converges_every_window_and_matches_monolithic() {
    let m = model();
    let dt = 1e-4;
    let mut c = coupler_with(
        &m,
        SchemeKind::SerialImplicit,
        Box::new(IqnIls::new(IqnIlsConfig::default())),
        true,
    );
    let its = run(&mut c, dt, 20).expect("IQN-ILS must converge every window");
    println!("IQN-ILS iterations per window: {its:?}");
    let reference = monolithic(&m, dt, 20);
    // Coupling tolerance 1e-6 of the window increment, accumulated over 20 windows.
    assert!(rel_diff(&c.state().displacement, &reference) < 1e-5);
    // Reuse: after the first windows the learned rigid modes make windows cheap.
    let late: f64 = its[10..].iter().sum::<usize>() as f64 / 10.0;
    assert!(
        late < its[0] as f64,
        "reuse must cut iterations: first {} late mean {late}",
        its[0]
    );
    // The particle moves at roughly the slip velocity (drag-dominated): sanity of the model.
    let mean_x: f64 = c.state().displacement.iter().step_by(2).sum::<f64>() / 32.0;
    let u = mean_x / (20.0 * dt);
    assert!(u > 0.5 * 3.54e-4 && u < 1.01 * 3.54e-4, "mean velocity {u}");
}

#[test]
fn constant_relaxation_fails_and_reports_not_converged() {
    let m = model();
    let mut c = coupler_with(
        &m,
        SchemeKind::SerialImplicit,
        Box::new(ConstantRelaxation::new(0.5)),
        false,
    );
    match c.advance(1e-4) {
        // Stops early on divergence (residual > 1e8 × the first one) or at the cap.
        Err(CouplingError::NotConverged {
            iterations,
            residual_norms,
            ..
        }) => {
            assert!(iterations <= 60);
            println!(
                "constant 0.5: stopped after {iterations} iterations, residual {residual_norms:?}"
            );
        }
        other => panic!("constant relaxation 0.5 with rigid gain 43 must fail, got {other:?}"),
    }
    assert_eq!(c.window(), 0, "a failed window is not advanced");
    assert_eq!(c.time(), 0.0);
}

#[test]
fn rigid_mode_correction_converges_where_plain_aitken_struggles() {
    let m = model();
    let dt = 1e-4;
    let rm = RigidModeCorrection::new(RigidModeCorrectionConfig::default(), m.coords.clone());
    let mut c = coupler_with(&m, SchemeKind::SerialImplicit, Box::new(rm), false);
    let its = run(&mut c, dt, 10).expect("rigid-mode correction must converge");
    println!("rigid-mode correction iterations: {its:?}");
    assert!(rel_diff(&c.state().displacement, &monolithic(&m, dt, 10)) < 1e-5);
    let mut a = coupler_with(
        &m,
        SchemeKind::SerialImplicit,
        Box::new(Aitken::new(AitkenConfig::default())),
        false,
    );
    let aitken = run(&mut a, dt, 10);
    println!("Aitken: {aitken:?}");
    if let Ok(ait) = aitken {
        assert!(
            ait.iter().sum::<usize>() > its.iter().sum::<usize>(),
            "the deliberate rigid-mode treatment must beat Aitken"
        );
    }
}

#[test]
fn serial_and_parallel_reach_the_same_fixed_point() {
    let m = model();
    let dt = 1e-4;
    let mut serial = coupler_with(
        &m,
        SchemeKind::SerialImplicit,
        Box::new(IqnIls::new(IqnIlsConfig::default())),
        true,
    );
    let mut parallel = coupler_with(
        &m,
        SchemeKind::ParallelImplicit,
        Box::new(IqnIls::new(IqnIlsConfig::default())),
        true,
    );
    let mut s_its = run(&mut serial, dt, 1).unwrap();
    // Force scale: the first window (the particle accelerates; later the net forces decay
    // towards zero at terminal velocity, so a relative comparison would be meaningless).
    let force_scale = norm(&serial.state().forces);
    s_its.extend(run(&mut serial, dt, 7).unwrap());
    let p_its = run(&mut parallel, dt, 8).unwrap();
    println!("serial {s_its:?} parallel {p_its:?}");
    let reference = monolithic(&m, dt, 8);
    assert!(rel_diff(&serial.state().displacement, &reference) < 1e-5);
    assert!(rel_diff(&parallel.state().displacement, &reference) < 1e-5);
    assert!(rel_diff(&parallel.state().displacement, &serial.state().displacement) < 1e-5);
    let df: Vec<f64> = parallel
        .state()
        .forces
        .iter()
        .zip(&serial.state().forces)
        .map(|(a, b)| a - b)
        .collect();
    assert!(
        norm(&df) < 1e-4 * force_scale,
        "force difference {:e} vs scale {force_scale:e}",
        norm(&df)
    );
}

#[test]
fn geometry_coupling_calls_mesh_hook_per_iteration_or_per_window() {
    let m = model();
    for (geometry, per_iteration) in [
        (GeometryCoupling::Implicit, true),
        (GeometryCoupling::Lagged, false),
    ] {
        let fluid = SyntheticFluid::new(m.clone());
        let counter = fluid.mesh_move_counter();
        let config = CouplingConfig {
            geometry,
            ..Default::default()
        };
        let mut c = Coupler::new(
            config,
            ParticipantLink::spawn_fluid(fluid),
            ParticipantLink::spawn_solid(SyntheticSolid::new(m.clone())),
            Box::new(IqnIls::new(IqnIlsConfig::default())),
        )
        .unwrap();
        let its: usize = run(&mut c, 1e-4, 3).unwrap().iter().sum();
        let calls = counter.load(Ordering::Relaxed);
        if per_iteration {
            assert_eq!(calls, its);
        } else {
            assert_eq!(calls, 3);
        }
    }
}

#[test]
fn failed_window_restores_participants_and_can_be_retried() {
    // A cap of 3 iterations cannot converge the first window (rigid gain 430 at dt = 1 ms):
    // the caller sees NotConverged, the window is not advanced, and the participants are back
    // at t = 0, so a retry (with a larger cap, or a smaller dt) gives the monolithic step from rest.
    let m = model();
    let config = CouplingConfig {
        max_iterations: 3,
        ..Default::default()
    };
    let mut c = Coupler::new(
        config,
        ParticipantLink::inline_fluid(SyntheticFluid::new(m.clone())),
        ParticipantLink::inline_solid(SyntheticSolid::new(m.clone())),
        Box::new(IqnIls::new(IqnIlsConfig::default())),
    )
    .unwrap();
    assert!(matches!(
        c.advance(1e-3),
        Err(CouplingError::NotConverged { iterations: 3, .. })
    ));
    assert_eq!((c.window(), c.time()), (0, 0.0));
    assert!(!c.last_report().unwrap().converged);
    c.set_max_iterations(60).unwrap();
    c.advance(5e-4).expect("retry with half the step");
    assert!(rel_diff(&c.state().displacement, &monolithic(&m, 5e-4, 1)) < 1e-5);
}

#[test]
fn coupler_checkpoint_round_trips_and_rejects_other_acceleration() {
    let m = model();
    let mut c = coupler_with(
        &m,
        SchemeKind::SerialImplicit,
        Box::new(IqnIls::new(IqnIlsConfig::default())),
        false,
    );
    run(&mut c, 1e-4, 3).unwrap();
    let bytes = c.checkpoint().to_bytes();
    let back = coupler::CouplerCheckpoint::from_bytes(&bytes).unwrap();
    assert_eq!(back.to_bytes(), bytes);
    assert_eq!(
        (
            back.window,
            back.history.last().unwrap().1.displacement.clone()
        ),
        (3, c.state().displacement.clone())
    );
    assert!(!back.acceleration_state.is_empty());
    // Restoring into the same coupler continues identically to a run without the round trip.
    let mut twin = coupler_with(
        &m,
        SchemeKind::SerialImplicit,
        Box::new(IqnIls::new(IqnIlsConfig::default())),
        false,
    );
    run(&mut twin, 1e-4, 3).unwrap();
    c.restore_checkpoint(&back).unwrap();
    let a = c.advance(1e-4).unwrap();
    let b = twin.advance(1e-4).unwrap();
    assert_eq!(a.residual_norms, b.residual_norms);
    // A checkpoint of another acceleration type is an error naming both.
    let mut other = coupler_with(
        &m,
        SchemeKind::SerialImplicit,
        Box::new(Aitken::new(AitkenConfig::default())),
        false,
    );
    assert!(matches!(
        other.restore_checkpoint(&back),
        Err(CouplingError::Checkpoint(_))
    ));
    assert!(coupler::CouplerCheckpoint::from_bytes(&[0xff, 0x01]).is_err());
}

#[test]
fn explicit_scheme_is_first_order_for_a_heavy_particle() {
    // A particle 1000× heavier: plain DN gains < 0.05 at dt ≤ 1e-4 s, so the explicit
    // (one-pass, lagged) scheme is stable; its error against the monolithic solution at
    // t = 2 ms must drop about by half when dt halves (first order in time).
    let mut p = FreeFloatingParams::seed_capsule(16);
    p.mass *= 1e3;
    let m = Arc::new(FreeFloatingModel::new(p));
    let err = |dt: f64| {
        let windows = (2e-3 / dt).round() as usize;
        let mut c = coupler_with(
            &m,
            SchemeKind::Explicit,
            Box::new(ConstantRelaxation::new(1.0)),
            false,
        );
        let its = run(&mut c, dt, windows).unwrap();
        assert!(its.iter().all(|&i| i == 1), "explicit: one pass per window");
        rel_diff(&c.state().displacement, &monolithic(&m, dt, windows))
    };
    let (e1, e2) = (err(1e-4), err(5e-5));
    println!("explicit errors: dt=1e-4 {e1:.3e}, dt=5e-5 {e2:.3e}");
    assert!(
        e1 < 0.1 && e2 < e1,
        "explicit must converge to the monolithic solution as dt → 0"
    );
    let rate = (e1 / e2).log2();
    assert!(rate > 0.7 && rate < 1.5, "observed order {rate}");
}

#[test]
fn repeatability_probe_is_zero_for_deterministic_participants_and_flags_stateful_ones() {
    use coupler::participant::{FluidParticipant, InterfaceMotion, ParticipantError};
    // A fluid that forgets to restore: each solve adds a drifting offset (1 % of the force).
    struct Leaky(SyntheticFluid, f64);
    impl FluidParticipant for Leaky {
        fn interface_len(&self) -> usize {
            self.0.interface_len()
        }
        fn begin_window(&mut self, t: f64, dt: f64) -> Result<(), ParticipantError> {
            self.0.begin_window(t, dt)
        }
        fn restore(&mut self) -> Result<(), ParticipantError> {
            Ok(())
        }
        fn solve_flow(
            &mut self,
            dt: f64,
            m: &InterfaceMotion,
        ) -> Result<Vec<f64>, ParticipantError> {
            self.1 += 0.01;
            Ok(self
                .0
                .solve_flow(dt, m)?
                .into_iter()
                .map(|f| f * (1.0 + self.1))
                .collect())
        }
        fn accept_window(&mut self) -> Result<(), ParticipantError> {
            Ok(())
        }
    }
    let m = model();
    let config = CouplingConfig {
        repeatability_probe: true,
        ..Default::default()
    };
    let mut good = Coupler::new(
        config.clone(),
        ParticipantLink::inline_fluid(SyntheticFluid::new(m.clone())),
        ParticipantLink::inline_solid(SyntheticSolid::new(m.clone())),
        Box::new(IqnIls::new(IqnIlsConfig::default())),
    )
    .unwrap();
    let r = good.advance(1e-4).unwrap();
    assert_eq!(r.repeatability, Some(0.0));
    let mut leaky = Coupler::new(
        config,
        ParticipantLink::inline_fluid(Leaky(SyntheticFluid::new(m.clone()), 0.0)),
        ParticipantLink::inline_solid(SyntheticSolid::new(m.clone())),
        Box::new(IqnIls::new(IqnIlsConfig::default())),
    )
    .unwrap();
    let r = leaky.advance(1e-4);
    let rep = leaky.last_report().unwrap().repeatability.unwrap();
    println!(
        "leaky fluid: repeatability {rep:e}, outcome ok = {}",
        r.is_ok()
    );
    assert!(
        rep > 1e-3,
        "a 1 % drift between identical evaluations must show"
    );
}

#[test]
fn participant_panic_on_its_thread_becomes_an_error() {
    use coupler::participant::{InterfaceMotion, ParticipantError, SolidParticipant};
    struct Panicky(SyntheticSolid);
    impl SolidParticipant for Panicky {
        fn interface_len(&self) -> usize {
            self.0.interface_len()
        }
        fn reference_interface_coords(&self) -> Vec<f64> {
            self.0.reference_interface_coords()
        }
        fn interface_velocity(&self, dt: f64, d: &[f64]) -> Result<Vec<f64>, ParticipantError> {
            self.0.interface_velocity(dt, d)
        }
        fn begin_window(&mut self, t: f64, dt: f64) -> Result<(), ParticipantError> {
            self.0.begin_window(t, dt)
        }
        fn restore(&mut self) -> Result<(), ParticipantError> {
            self.0.restore()
        }
        fn solve(&mut self, _dt: f64, _f: &[f64]) -> Result<InterfaceMotion, ParticipantError> {
            panic!("tangent assembly index out of bounds")
        }
        fn accept_window(&mut self) -> Result<(), ParticipantError> {
            self.0.accept_window()
        }
    }
    let m = model();
    let mut c = Coupler::new(
        CouplingConfig::default(),
        ParticipantLink::spawn_fluid(SyntheticFluid::new(m.clone())),
        ParticipantLink::spawn_solid(Panicky(SyntheticSolid::new(m.clone()))),
        Box::new(IqnIls::new(IqnIlsConfig::default())),
    )
    .unwrap();
    match c.advance(1e-4) {
        Err(CouplingError::Participant {
            participant,
            message,
        }) => {
            assert_eq!(participant, "solid");
            assert!(
                message.contains("panicked") && message.contains("tangent assembly"),
                "{message}"
            );
        }
        other => panic!("expected a participant error, got {other:?}"),
    }
}

#[test]
fn rigid_mode_split_of_the_unlearned_step_matches_monolithic_and_costs_no_more() {
    // The unlearned IQN-ILS step relaxes the rigid-mode part (DN gain ≈ 43 here) with 0.05 and
    // the deformation part (gains ≲ 2) with 0.5. Against one factor 0.5 for both
    // (the rigid modes then grow ×21 per unlearned step) and one factor 0.1 (the deformation
    // modes then converge at ≈ 0.9 per step), the split must converge to the same monolithic
    // solution at about the same cost: this 32-node model has too few modes to separate the
    // variants (measured totals 28 / 27 / 29 over 8 windows); the gain shows on the real
    // capsule (348 interface nodes: 18.3 → 8.35 iterations per window, see IqnIlsConfig).
    let m = model();
    let dt = 1e-4;
    let windows = 8;
    let reference = monolithic(&m, dt, windows);
    let mut totals = Vec::new();
    for (label, config) in [
        (
            "split 0.05 / 0.5",
            IqnIlsConfig {
                rigid_mode_relaxation: Some(0.05),
                unlearned_relaxation: 0.5,
                ..Default::default()
            },
        ),
        (
            "one factor 0.5",
            IqnIlsConfig {
                unlearned_relaxation: 0.5,
                ..Default::default()
            },
        ),
        ("one factor 0.1 (default)", IqnIlsConfig::default()),
    ] {
        let mut c = coupler_with(
            &m,
            SchemeKind::SerialImplicit,
            Box::new(IqnIls::new(config)),
            false,
        );
        match run(&mut c, dt, windows) {
            Ok(its) => {
                println!("{label}: iterations {its:?}");
                assert!(
                    rel_diff(&c.state().displacement, &reference) < 1e-5,
                    "{label}: differs from the monolithic solution"
                );
                totals.push(its.iter().sum::<usize>());
            }
            Err(e) => {
                println!("{label}: failed ({e})");
                totals.push(usize::MAX);
            }
        }
    }
    assert!(
        totals[0] != usize::MAX,
        "the split must converge every window"
    );
    let best = totals.iter().copied().min().unwrap();
    assert!(
        totals[0] <= best + best / 10 + 1,
        "total iterations split / 0.5 / 0.1: {totals:?}"
    );
}

/// Under time error control the mesh follows every iteration (`Coupler::new`,
/// `coupler/src/timestep.rs` "Floors"): corrected geometry runs as implicit (one pass per
/// window), lagged is refused with a message naming the field.
#[test]
fn time_error_control_runs_corrected_as_implicit_and_refuses_lagged() {
    let m = model();
    let make = |geometry: GeometryCoupling| {
        let config = CouplingConfig {
            scheme: SchemeKind::SerialImplicit,
            max_iterations: 60,
            geometry,
            time_error: Some(coupler::TimeErrorControl::new(1e-2, 2, 1e-7, 1e-3)),
            ..Default::default()
        };
        Coupler::new(
            config,
            ParticipantLink::inline_fluid(SyntheticFluid::new(m.clone())),
            ParticipantLink::inline_solid(SyntheticSolid::new(m.clone())),
            Box::new(IqnIls::new(IqnIlsConfig::default())),
        )
    };
    match make(GeometryCoupling::Lagged) {
        Err(CouplingError::Config(msg)) => assert!(msg.contains("`geometry`"), "{msg}"),
        Err(e) => panic!("lagged under time error control: {e}"),
        Ok(_) => panic!("lagged under time error control was accepted"),
    }
    let mut c = make(GeometryCoupling::Corrected).expect("corrected under time error control");
    let r = c.advance(1e-5).expect("one window");
    assert_eq!(
        r.geometry_passes, 1,
        "corrected ran {} passes",
        r.geometry_passes
    );
}
