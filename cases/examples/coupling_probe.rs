//! Coupling diagnostics on the real seed run (the cases wiring of fluid, mesh motion and
//! solid): per-window iterations, residual history, stage times, repeatability.
//!
//! `cargo run --release -p cases --example coupling_probe -- [scene.toml] [windows] [key=value ...]`
//! (no scene: the built-in default, seed fig. 7b). `probe=1` turns the repeatability probe on.
//! Scene keys override with dotted names, e.g. `coupling.interface_condition=dirichlet_neumann`
//! or `coupling.robin_coefficient=500`.
//!
//! Two other modes:
//! - `coupling_probe -- resistance [key=value ...]`: the fluid's resistance per interface
//!   area of the particle's low modes (translations, rotation, bending), from two Stokes solves
//!   per mode: `R(v) = −Δf·v / Σ ℓ_k |v_k|²` (N/m forces f, lumped lengths ℓ), in Pa s/m and
//!   in units of μ/a — what `coupling.robin_coefficient = "auto"` estimates.
//! - `coupling_probe -- study [max_windows] [models=neo_hookean,rigid] [dts=1e-3,1e-4,1e-5]
//!   [accs=constant,aitken,iqn_ils,iqn_ils_no_reuse] [conds=dirichlet_neumann,robin_neumann]
//!   [sim=2e-3]`: mean coupling iterations per window (and the first failure) for every
//!   combination, `sim` simulated seconds (at most `max_windows` windows, default 20) each,
//!   as a markdown table. Constant relaxation and Aitken's first factor are 0.5 here;
//!   IQN-ILS is the scene's (what `cases::fsi::acceleration` builds).
//!
//! What this probe measured for the unlearned IQN-ILS step
//! (`cases::fsi::iqn_ils_unlearned_relaxation`), with the deformation modes'
//! Dirichlet–Neumann gain μ/(G0·dt):
//! - Dirichlet–Neumann, fig. 7b (1e-3/(25 · 2e-4) = 0.2): only the rigid modes (gain ≈ dt·ξ/M,
//!   ~40) need a small factor; deformation 0.5, rigid modes 0.05 took 9.1 coupling iterations
//!   per window instead of 18.3 (coupler README). At small dt the deformation gain is large
//!   (≈ 40 at dt = 1 µs) and 0.5 fails there: 0.1.
//! - Robin–Neumann (gain 1 − R/α₀ ∈ [−0.1, 0.75] on the rigid and long-wave modes of the seed
//!   capsule, no rigid-mode split): fig. 7b at dt = 2e-4 s (gain 0.2) 0.5 took 9, 7, 7, 7, 6,
//!   ... 3 iterations in windows 0, 1, ... 19; G0 = 12.5 Pa at 30 kV/m, dt = 6.25e-5 s
//!   (gain 1.3) 0.5 ran 40 windows at 12.3 per window where 0.1 failed in window 30 (0.39
//!   failed in window 23: this hard case is sensitive); at dt = 1e-5 s (gain 4) the short
//!   bending modes, whose resistance μk exceeds α₀, have RN gains ≈ −2μ/(G0·dt) as in DN: 0.5
//!   took 37, 24, 19, ... and 0.1 took 29, 17, 10, ...

use cases::scene::Scene;
use std::io::Write;
use std::time::Instant;

fn flat_lengths(reference: &[f64]) -> Vec<f64> {
    coupler::lumped_interface_lengths(reference)
}

/// Fluid resistance per area of a few low modes of the particle (see the module docs).
fn resistance(scene: &Scene) {
    let built = cases::fsi::build(scene).expect("build");
    let reference = built.coupler.reference_coords().to_vec();
    let n = reference.len() / 2;
    let ell = flat_lengths(&reference);
    let (mut cx, mut cy, mut p) = (0.0, 0.0, 0.0);
    for k in 0..n {
        cx += ell[k] * reference[2 * k];
        cy += ell[k] * reference[2 * k + 1];
        p += ell[k];
    }
    let (cx, cy) = (cx / p, cy / p);
    let u0 = 1e-4;
    let theta = scene.particle.angle_deg.to_radians();
    let (ax, ay) = (theta.cos(), theta.sin());
    let half = 0.5 * scene.particle_length();
    let modes: Vec<(&str, Vec<[f64; 2]>)> = vec![
        ("translation x", vec![[u0, 0.0]; n]),
        ("translation y", vec![[0.0, u0]; n]),
        (
            "rotation",
            (0..n)
                .map(|k| {
                    let (dx, dy) = (reference[2 * k] - cx, reference[2 * k + 1] - cy);
                    [-u0 * dy / half, u0 * dx / half]
                })
                .collect(),
        ),
        (
            "bending (normal to the long axis, ∝ s² − 1/3)",
            (0..n)
                .map(|k| {
                    let (dx, dy) = (reference[2 * k] - cx, reference[2 * k + 1] - cy);
                    let s = (dx * ax + dy * ay) / half;
                    let a = u0 * (s * s - 1.0 / 3.0);
                    [-a * ay, a * ax]
                })
                .collect(),
        ),
    ];
    let mut f = built.fluid.lock().unwrap();
    f.solver.solve_potential().expect("potential");
    let dt = scene.time.step;
    let f0 = f
        .solver
        .solve_flow(dt, &vec![[0.0; 2]; n])
        .expect("flow")
        .total_flat();
    let mu_a = scene.fluid.viscosity / scene.particle_radius();
    println!("| mode | R per area (Pa s/m) | R / (μ/a) |\n|---|---|---|");
    for (name, v) in &modes {
        let f1 = f.solver.solve_flow(dt, v).expect("flow").total_flat();
        let (mut work, mut norm) = (0.0, 0.0);
        for k in 0..n {
            for c in 0..2 {
                work -= (f1[2 * k + c] - f0[2 * k + c]) * v[k][c];
                norm += ell[k] * v[k][c] * v[k][c];
            }
        }
        let r = work / norm;
        println!("| {name} | {r:.1} | {:.3} |", r / mu_a);
    }
    println!(
        "perimeter {:.3e} m, μ/a = {mu_a:.1} Pa s/m, robin_coefficient of the scene {:.1} Pa s/m",
        p,
        scene.robin_coefficient()
    );
}

struct StudyCell {
    windows_ok: usize,
    windows: usize,
    mean: f64,
    failure: Option<String>,
    wall: f64,
}

fn study_run(scene: &Scene, acc: &str, windows: usize) -> StudyCell {
    let t0 = Instant::now();
    let mut s = scene.clone();
    if acc == "iqn_ils_no_reuse" {
        s.coupling.time_windows_reused = 0;
    }
    let mut built = cases::fsi::build(&s).expect("build");
    // Constant relaxation and Aitken start at 0.5; the other kinds are the scene's.
    let relaxed = match acc {
        "constant" | "aitken" => acc.parse::<coupler::AccelerationKind>().ok().map(|k| {
            k.defaults()
                .with_initial_relaxation(0.5)
                .build(built.coupler.reference_coords().to_vec())
        }),
        _ => None,
    };
    if let Some(a) = relaxed {
        built.coupler.replace_acceleration(a);
    }
    let mut its = Vec::new();
    let mut failure = None;
    for _ in 0..windows {
        match built.coupler.advance(s.time.step) {
            Ok(r) => its.push(r.iterations),
            Err(e) => {
                let msg = e.to_string();
                let short: String = msg.chars().take(90).collect();
                failure = Some(format!("window {}: {short}", its.len()));
                break;
            }
        }
    }
    built.coupler.shutdown();
    StudyCell {
        windows_ok: its.len(),
        windows,
        mean: its.iter().sum::<usize>() as f64 / its.len().max(1) as f64,
        failure,
        wall: t0.elapsed().as_secs_f64(),
    }
}

fn study(base: &Scene, args: &[String]) {
    let mut max_windows = 20usize;
    let mut models = vec!["neo_hookean".to_string(), "rigid".to_string()];
    let mut dts: Vec<f64> = vec![1e-3, 1e-4, 1e-5];
    let mut accs: Vec<String> = ["constant", "aitken", "iqn_ils", "iqn_ils_no_reuse"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut conds = vec!["dirichlet_neumann".to_string(), "robin_neumann".to_string()];
    let mut sim: f64 = 2e-3;
    let mut overrides = Vec::new();
    let list = |v: &str| v.split(',').map(|s| s.to_string()).collect::<Vec<_>>();
    for a in args {
        if let Ok(n) = a.parse::<usize>() {
            max_windows = n;
        } else if let Some((k, v)) = a.split_once('=') {
            match k {
                "models" => models = list(v),
                "dts" => dts = v.split(',').map(|x| x.parse().expect("dt")).collect(),
                "accs" => accs = list(v),
                "conds" => conds = list(v),
                "sim" => sim = v.parse().expect("sim"),
                _ => overrides.push((k.to_string(), v.to_string())),
            }
        }
    }
    println!(
        "| model | dt (s) | condition | acceleration | windows ok | mean it/window | first failure | wall (s) |\n|---|---|---|---|---|---|---|---|"
    );
    for model in &models {
        for &dt in &dts {
            for cond in &conds {
                for acc in &accs {
                    let mut s = base
                        .with_value("solid.model", &format!("\"{model}\""))
                        .and_then(|s| s.with_value("time.step", &format!("{dt:e}")))
                        .and_then(|s| {
                            s.with_value("coupling.interface_condition", &format!("\"{cond}\""))
                        })
                        .expect("study overrides");
                    for (k, v) in &overrides {
                        s = s.with_value(k, v).expect("override");
                    }
                    let windows = (((sim / dt) - 1e-9).ceil() as usize).clamp(1, max_windows);
                    let c = study_run(&s, acc, windows);
                    println!(
                        "| {model} | {dt:.0e} | {cond} | {acc} | {}/{} | {:.2} | {} | {:.1} |",
                        c.windows_ok,
                        c.windows,
                        c.mean,
                        c.failure.unwrap_or_else(|| "–".into()),
                        c.wall
                    );
                    std::io::stdout().flush().ok();
                }
            }
        }
    }
}

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(mode) = args.first().filter(|a| *a == "resistance" || *a == "study") {
        let mut scene = Scene::from_toml_str(include_str!("../scenes/default.toml")).unwrap();
        let rest: Vec<String> = args[1..].to_vec();
        if mode == "resistance" {
            for a in &rest {
                if let Some((k, v)) = a.split_once('=') {
                    scene = scene.with_value(k, v).expect("override");
                }
            }
            resistance(&scene);
        } else {
            study(&scene, &rest);
        }
        return;
    }
    let mut scene = match args.first().filter(|a| a.ends_with(".toml")) {
        Some(p) => Scene::load(std::path::Path::new(p)).expect("scene"),
        None => Scene::from_toml_str(include_str!("../scenes/default.toml")).unwrap(),
    };
    let mut windows = usize::MAX;
    let mut probe = false;
    let mut extrap = None;
    let mut ils = coupler::acceleration::IqnIlsConfig::default();
    let mut imvj: Option<coupler::acceleration::IqnImvjConfig> = None;
    for a in &args {
        if let Ok(n) = a.parse::<usize>() {
            windows = n;
        } else if let Some((k, v)) = a.split_once('=') {
            let f = || v.parse::<f64>().expect("number");
            if k == "probe" {
                probe = v == "1";
            } else if k == "extrap" {
                extrap = Some(f() as usize);
            } else if k == "omega_u" {
                ils.unlearned_relaxation = f();
            } else if k == "omega_r" {
                ils.rigid_mode_relaxation = Some(f());
            } else if k == "kappa" {
                ils.max_step_ratio = Some(f());
            } else if k == "omega0" {
                ils.initial_relaxation = f();
            } else if k == "reuse" {
                ils.time_windows_reused = f() as usize;
            } else if k == "cols" {
                ils.max_used_iterations = f() as usize;
            } else if k == "filter" {
                ils.filter_limit = f();
            } else if k == "imvj" {
                imvj = Some(coupler::acceleration::IqnImvjConfig {
                    max_chunks: f() as usize,
                    ..Default::default()
                });
            } else {
                scene = scene.with_value(k, v).expect("override");
            }
        }
    }
    let t0 = Instant::now();
    let mut built = cases::fsi::build(&scene).expect("build");
    built.coupler.set_repeatability_probe(probe);
    let extrap_after: usize = std::env::var("EXTRAP_AFTER")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let reference = built.coupler.reference_coords().to_vec();
    if let Some(c) = imvj {
        built
            .coupler
            .replace_acceleration(coupler::AccelerationChoice::IqnImvj(c).build(reference));
    } else if args.iter().any(|a| {
        a.contains("omega")
            || a.starts_with("kappa")
            || a.starts_with("reuse")
            || a.starts_with("cols")
            || a.starts_with("filter")
    }) {
        println!("acceleration: {ils:?}");
        built
            .coupler
            .replace_acceleration(coupler::AccelerationChoice::IqnIls(ils).build(reference));
    }
    println!(
        "build {:.2} s: fluid nodes {}, solid nodes {}, interface nodes {}",
        t0.elapsed().as_secs_f64(),
        built.fluid_nodes,
        built.solid_nodes,
        built.interface_nodes
    );
    let dt = scene.time.step;
    let end = scene.time.end;
    let n_windows = ((end / dt) - 1e-9).ceil() as usize;
    let t_run = Instant::now();
    let (mut iters, mut solid_s, mut fluid_s, mut wall_s) = (0usize, 0.0, 0.0, 0.0);
    let mut done = 0;
    println!("window  t(ms)  it  fluid_s  solid_s  wall_s  repeat  residual history");
    for w in 0..n_windows.min(windows) {
        if let (Some(o), true) = (extrap, w == extrap_after) {
            built
                .coupler
                .set_extrapolation_order(o)
                .expect("extrapolation order");
        }
        match built.coupler.advance(dt) {
            Ok(r) => {
                iters += r.iterations;
                solid_s += r.seconds.get(coupler::Stage::Solid);
                fluid_s += r.seconds.get(coupler::Stage::Fluid);
                wall_s += r.seconds.wall;
                done += 1;
                let hist: Vec<String> = r
                    .relative_residuals
                    .iter()
                    .map(|v| v[0].map_or("-".into(), |x| format!("{x:.1e}")))
                    .collect();
                println!(
                    "{w:4} {:7.3} {:3} {:8.3} {:8.3} {:7.3} {:>8} {}",
                    r.time * 1e3,
                    r.iterations,
                    r.seconds.get(coupler::Stage::Fluid),
                    r.seconds.get(coupler::Stage::Solid),
                    r.seconds.wall,
                    r.repeatability.map_or("-".into(), |x| format!("{x:.1e}")),
                    hist.join(" ")
                );
            }
            Err(e) => {
                println!("window {w} failed: {e}");
                break;
            }
        }
    }
    println!(
        "{done} windows in {:.1} s: mean iterations {:.2}, fluid {:.1} s, solid {:.1} s, coupler wall {:.1} s",
        t_run.elapsed().as_secs_f64(),
        iters as f64 / done.max(1) as f64,
        fluid_s,
        solid_s,
        wall_s
    );
    let s = built.solid.lock().unwrap();
    {
        // Shape diagnostics: bounding box of the boundary and the closest approach of two
        // boundary nodes that are far apart along the boundary (self-contact of a curled C).
        let d = s.model.displacement();
        let nodes = s.model.interface_nodes().to_vec();
        let x: Vec<[f64; 2]> = s
            .model
            .reference_interface_coords()
            .iter()
            .zip(&nodes)
            .map(|(x, &k)| [x[0] + d[k][0], x[1] + d[k][1]])
            .collect();
        let n = x.len();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &x {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let mut closest = f64::INFINITY;
        for i in 0..n {
            for j in i + 1..n {
                let sep = (j - i).min(n + i - j);
                if sep > n / 8 {
                    let dd = ((x[i][0] - x[j][0]).powi(2) + (x[i][1] - x[j][1]).powi(2)).sqrt();
                    closest = closest.min(dd);
                }
            }
        }
        println!(
            "boundary box x [{:.3e}, {:.3e}] y [{:.3e}, {:.3e}] m, closest approach of distant boundary nodes {closest:.3e} m, orientation {:.2} deg",
            lo[0],
            hi[0],
            lo[1],
            hi[1],
            s.model.orientation().to_degrees()
        );
    }
    let c = s.model.centroid();
    let v = s.model.mean_velocity();
    println!(
        "final centroid ({:.4e}, {:.4e}) m, mean velocity ({:.4e}, {:.4e}) m/s, area {:.6e} m2",
        c[0],
        c[1],
        v[0],
        v[1],
        s.model.area()
    );
}
