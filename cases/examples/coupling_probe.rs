//! Coupling diagnostics on the real seed run (the cases wiring of fluid, mesh motion and
//! solid): per-window iterations, residual history, stage times, repeatability.
//!
//! `cargo run --release -p cases --example coupling_probe -- [scene.toml] [windows] [key=value ...]`
//! (no scene: the built-in default, seed fig. 7b). `probe=1` turns the repeatability probe on.

use cases::scene::Scene;
use std::time::Instant;

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let args: Vec<String> = std::env::args().skip(1).collect();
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
    if let Some(c) = imvj {
        built
            .coupler
            .replace_acceleration(Box::new(coupler::acceleration::IqnImvj::new(c)));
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
            .replace_acceleration(Box::new(coupler::acceleration::IqnIls::new(ils)));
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
                solid_s += r.seconds.solid;
                fluid_s += r.seconds.fluid;
                wall_s += r.seconds.wall;
                done += 1;
                let hist: Vec<String> = r
                    .relative_residuals
                    .iter()
                    .map(|v| format!("{:.1e}", v[0]))
                    .collect();
                println!(
                    "{w:4} {:7.3} {:3} {:8.3} {:8.3} {:7.3} {:>8} {}",
                    r.time * 1e3,
                    r.iterations,
                    r.seconds.fluid,
                    r.seconds.solid,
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
