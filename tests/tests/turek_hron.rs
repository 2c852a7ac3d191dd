//! Turek–Hron FSI1 (Turek & Hron 2006): steady flag behind a cylinder at Re = 20, the whole
//! partitioned chain (mesh generator, Navier–Stokes ALE, SVK solid, harmonic extension,
//! serial-implicit coupler with IQN-ILS) against the published values
//! u(A) = (0.0227e-3, 0.8209e-3) m, drag 14.295 N/m, lift 0.7638 N/m.
//!
//! Mesh study (`fsi1_mesh_study`, release, 2-core machine, one steady coupled window of 6
//! serial-implicit IQN-ILS iterations each; errors against the reference):
//!
//! | resolution | fluid nodes | flag cells | u_x(A) | u_y(A) | drag | lift | flag's lift (N/m) | s |
//! |---|---|---|---|---|---|---|---|---|
//! | 1.5 | 9 087 | 30 × 4 | −0.35 % | +0.13 % | −0.031 % | +0.56 % | 0.4180 | 6 |
//! | 2 | 14 836 | 40 × 6 | −0.40 % | +2.02 % | −0.013 % | +0.38 % | 0.4177 | 12 |
//! | 2.5 | 21 598 | 50 × 6 | −0.04 % | −1.80 % | −0.015 % | +0.13 % | 0.4150 | 17 |
//! | 3 | 29 480 | 60 × 8 | −0.04 % | −1.67 % | −0.015 % | +0.12 % | 0.4149 | 31 |
//! | 4 | 50 141 | 80 × 10 | +0.09 % | −2.61 % | −0.010 % | +0.05 % | 0.4142 | 69 |
//! | fluid as 3, flag 120 × 8 | 34 088 | 120 × 8 | −0.14 % | −0.16 % | −0.012 % | +0.14 % | 0.4156 | 51 |
//!
//! Drag, lift and u_x(A) converge to well within 1 %, and so does the flag's share of the
//! lift (0.418 → 0.414 N/m). u_y(A) does not settle below ±3 % on these meshes although
//! the flag's lift changes by < 1 %: it depends on how that load is distributed, above all
//! near the tip, whose two re-entrant corners carry singular pressures (a tip couple from
//! the x-forces of the two corners, ΔF_x·h/2, of 0.01 N/m alone moves u_y(A) by 0.7 %).
//! Refining the faces along the flag raises u_y(A) (60 → 120 cells: −1.7 % → −0.2 %),
//! refining across the tip lowers it (30 × 4 → 30 × 8 at resolution 1.5: −3.2 %). The flag
//! alone is mesh-converged to 0.6 % (`flag_traction_mesh_study`: u_y(A) under a uniform
//! 0.5 Pa top traction is −8.453e-4 m at 30 × 4 and −8.506e-4 m at 120 × 8), so the scatter
//! is the fluid's load distribution. The CI test therefore asserts u_y(A) within 3 % (the
//! measured mesh scatter), the rest within 1 % (drag 0.1 %).

use cases::turek_hron::{reference, TurekHronCase, TurekHronOptions, TurekHronRun};
use fem_kernel::meshgen::TurekHronSizing;

fn rel(got: f64, want: f64) -> f64 {
    (got / want - 1.0).abs()
}

#[test]
fn fsi1_steady_against_turek_hron() {
    let mut run = TurekHronRun::new(TurekHronOptions {
        resolution: 2.5,
        ..TurekHronOptions::new(TurekHronCase::Fsi1)
    })
    .unwrap();
    let s = run.step(1.0).unwrap();
    let u = reference::FSI1_DISPLACEMENT_A;
    eprintln!(
        "FSI1 (resolution 2.5, {} fluid nodes): u(A) = ({:.4e}, {:.4e}) m, drag {:.4}, lift {:.4} N/m, {} coupling iterations",
        run.sizes().0, s.displacement_a[0], s.displacement_a[1], s.drag, s.lift, s.iterations
    );
    // the fluid mesh follows the flag: the fluid node at A moved with the solid's A
    {
        let f = run.fluid.lock().unwrap();
        let x = f.solver.mesh().nodes[run.mesh.point_a_fluid];
        let x0 = run.mesh.fluid.nodes[run.mesh.point_a_fluid];
        for c in 0..2 {
            assert!(
                (x[c] - x0[c] - s.displacement_a[c]).abs() < 1e-6 * u[1],
                "fluid A moved by {:?}, solid A by {:?}",
                [x[0] - x0[0], x[1] - x0[1]],
                s.displacement_a
            );
        }
    }
    // measured −0.015 %, converged to 0.01 % (module docs)
    assert!(rel(s.drag, reference::FSI1_DRAG) < 1e-3, "drag {}", s.drag);
    // measured +0.13 %
    assert!(rel(s.lift, reference::FSI1_LIFT) < 1e-2, "lift {}", s.lift);
    // measured −0.04 %
    assert!(
        rel(s.displacement_a[0], u[0]) < 1e-2,
        "u_x(A) {}",
        s.displacement_a[0]
    );
    // measured −1.8 %; 3 % = the mesh scatter of u_y(A) (module docs), not 1 %
    assert!(
        rel(s.displacement_a[1], u[1]) < 3e-2,
        "u_y(A) {}",
        s.displacement_a[1]
    );
    run.coupler.shutdown();
}

#[test]
#[ignore = "mesh study, prints a table"]
fn fsi1_mesh_study() {
    let base = |r: f64| TurekHronSizing::from_resolution(r);
    let mut rows = Vec::new();
    for (name, sz) in [
        ("r1.5", base(1.5)),
        ("r2", base(2.0)),
        ("r2.5", base(2.5)),
        ("r3", base(3.0)),
        ("r4", base(4.0)),
        (
            "fluid r3, flag 120x8",
            TurekHronSizing {
                flag_cells: 120,
                flag_layers: 8,
                ..base(3.0)
            },
        ),
    ] {
        let r = cases::turek_hron::solve_fsi1_with(TurekHronOptions {
            sizing: Some(sz),
            ..TurekHronOptions::new(TurekHronCase::Fsi1)
        })
        .unwrap();
        let s = r.sample;
        let line = format!(
            "{name:24} fluid {:6} solid {:5}: ux {:.4e} ({:+.2}%) uy {:.4e} ({:+.2}%) drag {:.4} ({:+.3}%) lift {:.4} ({:+.2}%) flag lift {:.4} it {} {:.1}s",
            r.fluid_nodes, r.solid_nodes,
            s.displacement_a[0], 100.0 * (s.displacement_a[0] / reference::FSI1_DISPLACEMENT_A[0] - 1.0),
            s.displacement_a[1], 100.0 * (s.displacement_a[1] / reference::FSI1_DISPLACEMENT_A[1] - 1.0),
            s.drag, 100.0 * (s.drag / reference::FSI1_DRAG - 1.0),
            s.lift, 100.0 * (s.lift / reference::FSI1_LIFT - 1.0),
            s.flag_force[1], s.iterations, r.seconds
        );
        eprintln!("{line}");
        rows.push(line);
    }
}

#[test]
#[ignore = "solid-only mesh study of the flag under a uniform traction, prints a table"]
fn flag_traction_mesh_study() {
    use fem_kernel::meshgen::{mesh_turek_hron, TurekHronGeometry};
    use solid_solver::*;
    for (nx, ny) in [(30, 4), (30, 8), (60, 6), (80, 10), (120, 8)] {
        let sz = TurekHronSizing {
            flag_cells: nx,
            flag_layers: ny,
            ..TurekHronSizing::from_resolution(1.0)
        };
        let m = mesh_turek_hron(&TurekHronGeometry::standard(), &sz).unwrap();
        let cfg = SolidConfig {
            material: MaterialModel::StVenantKirchhoff {
                shear_modulus: 0.5e6,
                poisson_ratio: 0.4,
            },
            density: 1000.0,
            time_integration: TimeIntegration::QuasiStatic,
            supports: vec![Support::clamped("clamped")],
            gravity: [0.0, 0.0],
            tractions: vec![],
            newton: NewtonSettings {
                max_residual_growth: 1e5,
                ..NewtonSettings::default()
            },
            quadrature_degree: 4,
        };
        // nodal forces of a uniform downward traction 0.5 Pa on the top face (P2: 1/6, 2/3, 1/6)
        let iface = m.interface.solid_nodes.clone();
        let top = m.solid.part_id("top").unwrap();
        let mut f = vec![[0.0; 2]; iface.len()];
        let slot = |k: usize| iface.iter().position(|&n| n == k).unwrap();
        for e in m.solid.part_edges(top) {
            let (p, q) = (m.solid.nodes[e.nodes[0]], m.solid.nodes[e.nodes[1]]);
            let l = (q[0] - p[0]).hypot(q[1] - p[1]);
            f[slot(e.nodes[0])][1] -= 0.5 * l / 6.0;
            f[slot(e.nodes[1])][1] -= 0.5 * l / 6.0;
            f[slot(e.nodes[2])][1] -= 0.5 * l * 2.0 / 3.0;
        }
        let mut s = HyperelasticSolid::new(m.solid.clone(), iface, cfg).unwrap();
        s.solve_static(&f).unwrap();
        let u = s.displacement()[m.point_a_solid];
        eprintln!("flag {nx:3} x {ny:2}: u(A) = ({:.6e}, {:.6e})", u[0], u[1]);
    }
}

/// FSI3 (Re = 200, periodic) on the coarse mesh (resolution 1: 4 855 fluid nodes, flag
/// 20 × 2), dt = 5 ms, inflow ramp of 2 s. Measured (`ekfsi benchmark fsi3 --resolution 1`,
/// last full periods before t = 6.9 s; the oscillation is periodic from t ≈ 4.8 s; about
/// 35 min on the shared 2-core machine, 6.9 coupling iterations per window in the periodic
/// state, 4.8 over the run):
///
/// | quantity | computed | reference (Turek & Hron 2006) |
/// |---|---|---|
/// | u_y(A) (mm) | 1.52 ± 33.09 at 5.357 Hz | 1.48 ± 34.38 at 5.3 Hz |
/// | u_x(A) (mm) | −2.64 ± 2.44 at 10.71 Hz | −2.69 ± 2.53 at 10.9 Hz |
/// | drag (N/m) | 442.2 ± 23.3 at 10.71 Hz | 457.3 ± 22.66 at 10.9 Hz |
/// | lift (N/m) | 21.6 ± 164.4 at 5.36 Hz | 2.22 ± 149.78 at 5.3 Hz |
///
/// The tolerances below are those of this coarse mesh (amplitude −3.8 %, frequency +1.1 %,
/// mean drag −3.3 %), not the benchmark's precision. At resolution 1.5 (9 087 fluid nodes,
/// flag 30 × 4; `--end 5.5`, 45 min, periodic from t ≈ 4.5 s, 7.6 coupling iterations per
/// window there, 4.7 over the run) the last three periods give u_y(A) = 1.63 ± 34.47 mm at
/// 5.406 Hz, u_x(A) = −2.82 ± 2.61 mm at 10.81 Hz, drag 457.2 ± 25.7 N/m at 10.81 Hz, lift
/// −3.4 ± 165.2 N/m at 5.40 Hz: the amplitude of u_y(A) within 0.3 % and the mean drag
/// within 0.02 % of the paper, the frequency 2 % high (dt = 5 ms: 37 steps per period;
/// BDF2/Newmark shift the period by O(dt²)), the force amplitudes 10–13 % high.
#[test]
#[ignore = "FSI3 to t = 6.5 s: about 30 minutes"]
fn fsi3_periodic_oscillation_coarse() {
    let options = TurekHronOptions {
        resolution: 1.0,
        end_time: 6.5,
        // measured with Newmark (the default then; BDF2 since, see `fsi3_against_the_paper`)
        solid_integrator: solid_solver::TimeIntegration::NewmarkAverageAcceleration,
        ..TurekHronOptions::new(TurekHronCase::Fsi3)
    };
    let s = cases::turek_hron::run_unsteady(options, None, false).unwrap();
    assert!(s.failure.is_none(), "{:?}", s.failure);
    let (m, a, f) = reference::FSI3_UY_A;
    let uy = s.uy_a.expect("u_y(A) oscillates");
    eprintln!(
        "FSI3 u_y(A): {uy:?}, drag {:?}, lift {:?}, {:.2} it/window",
        s.drag, s.lift, s.mean_iterations
    );
    assert!(
        (uy.frequency - f).abs() < 0.03 * f,
        "frequency {}",
        uy.frequency
    );
    assert!(
        (uy.amplitude - a).abs() < 0.06 * a,
        "amplitude {}",
        uy.amplitude
    );
    // the mean is 4 % of the amplitude: compare it on the amplitude's scale
    assert!((uy.mean - m).abs() < 0.02 * a, "mean {}", uy.mean);
    let drag = s.drag.expect("drag oscillates");
    assert!(
        (drag.mean - reference::FSI3_DRAG.0).abs() < 0.05 * reference::FSI3_DRAG.0,
        "drag {drag:?}"
    );
}

/// The benchmark's checkpoint (`ekfsi benchmark --checkpoint-every N --keep-checkpoints`, then
/// `--from FILE`): a run started from another run's checkpoint at the same dt ends bit for bit
/// where the uninterrupted run does (series.csv identical: the solvers' states, the coupler's
/// quasi-Newton history and the samples so far are in the checkpoint, nothing is replayed);
/// started at another dt it goes on with windows of that dt from the checkpoint's time, and
/// with the other solid integrator (Newmark) it goes on too, and to a tighter coupling
/// tolerance with more iterations; a checkpoint of another mesh is refused. FSI3 start-up
/// on the coarsest mesh (resolution 1), a few seconds.
#[test]
fn fsi3_checkpoint_resumes_bit_for_bit_and_at_another_dt() {
    use cases::outputs::files::FolderMode;
    use cases::turek_hron::{run_unsteady_in, BenchmarkFolder};
    let root = std::env::temp_dir().join(format!("ekfsi-fsi3-ck-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let opts = |dt: f64, end: f64, resolution: f64| TurekHronOptions {
        resolution,
        dt,
        end_time: end,
        ..TurekHronOptions::new(TurekHronCase::Fsi3)
    };
    let folder = |name: &str, from: Option<std::path::PathBuf>, every: usize| BenchmarkFolder {
        out: root.join(name),
        mode: FolderMode::New,
        from,
        checkpoint_every: every,
        keep_checkpoints: every > 0,
    };
    let straight =
        run_unsteady_in(opts(5e-3, 0.04, 1.0), Some(&folder("a", None, 4)), true).unwrap();
    assert!(straight.failure.is_none(), "{:?}", straight.failure);
    assert_eq!(straight.samples.len(), 8);
    let ck = root.join("a").join("checkpoint_t0.0200.bin");
    assert!(ck.is_file(), "no kept checkpoint at t = 0.02 s");
    let resumed = run_unsteady_in(
        opts(5e-3, 0.04, 1.0),
        Some(&folder("b", Some(ck.clone()), 0)),
        true,
    )
    .unwrap();
    assert_eq!(resumed.samples, straight.samples);
    let series = |d: &str| std::fs::read_to_string(root.join(d).join("series.csv")).unwrap();
    assert_eq!(series("b"), series("a"));
    // another dt from the same state: 4 windows of 2.5 ms after t = 0.02 s
    let finer = run_unsteady_in(
        opts(2.5e-3, 0.03, 1.0),
        Some(&folder("c", Some(ck.clone()), 0)),
        true,
    )
    .unwrap();
    assert!(finer.failure.is_none(), "{:?}", finer.failure);
    let t: Vec<f64> = finer.samples.iter().map(|s| s.time).collect();
    assert_eq!(t.len(), 8, "{t:?}");
    assert_eq!(&finer.samples[..4], &straight.samples[..4]);
    for (k, w) in t.windows(2).enumerate().skip(3) {
        assert!((w[1] - w[0] - 2.5e-3).abs() < 1e-12, "window {k}: {t:?}");
    }
    let summary = std::fs::read_to_string(root.join("c").join("summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 5, "{summary}");
    // the other solid integrator from the same state (Newmark from BDF2's levels)
    let other = run_unsteady_in(
        TurekHronOptions {
            solid_integrator: solid_solver::TimeIntegration::NewmarkAverageAcceleration,
            ..opts(5e-3, 0.03, 1.0)
        },
        Some(&folder("e", Some(ck.clone()), 0)),
        true,
    )
    .unwrap();
    assert!(other.failure.is_none(), "{:?}", other.failure);
    assert_eq!(other.samples.len(), 6);
    assert_eq!(&other.samples[..4], &straight.samples[..4]);
    assert_ne!(other.samples[5], straight.samples[5]);
    // a tighter coupling tolerance from the same state (how it is solved, not what)
    let tighter = run_unsteady_in(
        TurekHronOptions {
            coupling_tolerance: 1e-6,
            ..opts(5e-3, 0.03, 1.0)
        },
        Some(&folder("f", Some(ck.clone()), 0)),
        true,
    )
    .unwrap();
    assert!(tighter.failure.is_none(), "{:?}", tighter.failure);
    assert_eq!(&tighter.samples[..4], &straight.samples[..4]);
    assert!(tighter.samples[4].iterations > straight.samples[4].iterations);
    // a checkpoint of another mesh is refused (no window runs)
    let e =
        run_unsteady_in(opts(5e-3, 0.03, 1.5), Some(&folder("d", Some(ck), 0)), true).unwrap_err();
    assert!(e.contains("resolution"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

/// FSI3 against the paper (Turek & Hron 2006; `cases::turek_hron::reference`): resolution 1.5
/// (9 087 fluid nodes, flag 30 × 4 P2 cells), solid BDF2 (the default, see
/// `TurekHronOptions::new`), dt = 5 ms, inflow ramp 2 s, to t = 6 s; mean = ½(max + min),
/// amplitude = ½(max − min) and frequency over the last full periods (3 of u_y(A) and lift,
/// 6 half-periods of drag).
///
/// Measured (`ekfsi benchmark fsi3 --end 6 --solid-integrator bdf2`, 24 Dec, 743 s wall /
/// 696 s user at load 3–4; the same settings as this test, which reproduced every digit: 879 s
/// wall / 858 s user at load 1–2 on main ab1f786):
///
/// | quantity | computed | paper | amplitude | frequency | mean |
/// |---|---|---|---|---|---|
/// | u_y(A) (mm) | 1.684 ± 34.317 at 5.390 Hz | 1.48 ± 34.38 at 5.3 | −0.18 % | +1.70 % | +0.6 % of the amplitude |
/// | u_x(A) (mm) | −2.803 ± 2.590 at 10.78 Hz | −2.69 ± 2.53 at 10.9 | +2.4 % | −1.1 % | −4.5 % of the amplitude |
/// | drag (N/m) | 456.88 ± 24.83 at 10.78 Hz | 457.3 ± 22.66 at 10.9 | +9.6 % | −1.1 % | −0.09 % |
/// | lift (N/m) | −4.33 ± 156.68 at 5.392 Hz | 2.22 ± 149.78 at 5.3 | +4.6 % | +1.7 % | −4.4 % of the amplitude |
///
/// **This misses issue 13's target** (amplitudes within 2 %, frequencies within 1 %): only
/// the u_y(A) amplitude and the drag mean are within it. The bounds below are the measured
/// errors rounded up, i.e. this mesh's accuracy, not the benchmark's; and that drag and u_x(A)
/// oscillate at twice the lift's frequency (one limit cycle). What is left is neither the
/// step nor the mesh: from this run's state at t = 5 s, dt = 2.5 ms at coupling tolerance 1e-5
/// gives u_y(A) ±34.51 mm at 5.423 Hz, drag ±24.90, lift ±156.9 N/m (amplitudes +0.4 to
/// +0.6 %, frequency +0.6 %), and resolutions 2, 2.5 and 3 agree to 0.3–2 % (README
/// "Turek–Hron FSI3 against the paper").
#[test]
#[ignore = "FSI3 to t = 6 s at resolution 1.5: about 15 minutes on 2 cores"]
fn fsi3_against_the_paper() {
    let options = TurekHronOptions {
        resolution: 1.5,
        dt: 5e-3,
        end_time: 6.0,
        solid_integrator: solid_solver::TimeIntegration::Bdf2,
        ..TurekHronOptions::new(TurekHronCase::Fsi3)
    };
    let s = cases::turek_hron::run_unsteady(options, None, false).unwrap();
    assert!(s.failure.is_none(), "{:?}", s.failure);
    eprintln!(
        "FSI3: u_y(A) {:?}\n u_x(A) {:?}\n drag {:?}\n lift {:?}\n {:.2} it/window",
        s.uy_a, s.ux_a, s.drag, s.lift, s.mean_iterations
    );
    let rel = |got: f64, want: f64| got / want - 1.0;
    let check = |name: &str,
                 o: Option<cases::turek_hron::Oscillation>,
                 r: (f64, f64, f64),
                 bounds: [f64; 3]| {
        let o = o.unwrap_or_else(|| panic!("{name}: no full period"));
        // [mean on the amplitude's scale, amplitude, frequency], relative
        let err = [
            (o.mean - r.0) / r.1,
            rel(o.amplitude, r.1),
            rel(o.frequency, r.2),
        ];
        for ((e, b), what) in err
            .iter()
            .zip(bounds)
            .zip(["mean", "amplitude", "frequency"])
        {
            assert!(
                e.abs() < b,
                "{name} {what}: {:+.2} % (bound {:.1} %), {o:?}",
                100.0 * e,
                100.0 * b
            );
        }
    };
    // measured: mean +0.6 % of the amplitude, amplitude −0.18 %, frequency +1.70 %
    check("u_y(A)", s.uy_a, reference::FSI3_UY_A, [0.01, 0.005, 0.02]);
    // measured: mean −1.8 % of the amplitude (−0.09 % of the mean), amplitude +9.6 %,
    // frequency −1.1 %
    check("drag", s.drag, reference::FSI3_DRAG, [0.025, 0.11, 0.015]);
    // measured: mean −4.4 % of the amplitude, amplitude +4.6 %, frequency +1.7 %
    check("lift", s.lift, reference::FSI3_LIFT, [0.05, 0.055, 0.02]);
    // the drag mean on its own scale: measured −0.09 %
    let drag = s.drag.unwrap();
    assert!(
        rel(drag.mean, reference::FSI3_DRAG.0).abs() < 2.5e-3,
        "drag mean {drag:?}"
    );
    // One limit cycle: drag and u_x(A) oscillate at twice the lift's frequency (measured
    // 1.9990 and 1.9993 times it). The paper's 10.9 and 5.3 Hz (ratio 2.057) cannot both
    // be met to 1 %.
    let lift = s.lift.unwrap();
    for (name, o) in [("drag", drag), ("u_x(A)", s.ux_a.unwrap())] {
        let ratio = o.frequency / lift.frequency;
        assert!(
            (ratio - 2.0).abs() < 0.01,
            "{name} at {ratio:.4} × the lift frequency"
        );
    }
}
