//! Benchmark: cost of one acceleration step per coupling iteration for 1k, 10k and 100k
//! interface values (IQN-ILS with 10 / 50 columns, IQN-IMVJ, Aitken, rigid-mode), plus the
//! free-floating coupling study (iterations per window vs dt and acceleration).
//!
//! Run: `cargo bench -p coupler --bench acceleration`. Medians over repetitions.

use std::time::Instant;

use coupler::acceleration::{
    Acceleration, Aitken, AitkenConfig, IqnIls, IqnIlsConfig, IqnImvj, IqnImvjConfig,
    RigidModeCorrection, RigidModeCorrectionConfig, WindowContext,
};
use coupler::layout::{BlockKind, BlockLayout, DataBlock};
use coupler::scheme::SchemeKind;
use coupler::study::{format_study, free_floating_study, STUDY_ACCELERATIONS};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// A contracting linear map evaluated in O(n): x ↦ 0.5·(shifted x) − 0.3 x + b, cheap enough
/// that the timing is the acceleration's.
fn h(x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for i in 0..n {
        let j = (i + 7) % n;
        out[i] = -1.4 * x[i] + 0.3 * x[j] + 1e-3 * (i as f64).sin();
    }
}

/// Median seconds per `accelerate` call with `columns` columns in the history.
fn time_acceleration(
    make: &dyn Fn(usize) -> Box<dyn Acceleration>,
    n: usize,
    columns: usize,
    reps: usize,
) -> f64 {
    let layout = BlockLayout::new(vec![DataBlock {
        kind: BlockKind::Displacement,
        len: n,
        vector_2d: true,
    }]);
    let coords: Vec<f64> = (0..n / 2)
        .flat_map(|k| {
            let t = k as f64 * 2.0 * std::f64::consts::PI / (n / 2) as f64;
            [t.cos(), t.sin()]
        })
        .collect();
    let mut acc = make(n);
    acc.initialize(&layout);
    acc.begin_window(&WindowContext {
        window: 0,
        time: 0.0,
        dt: 1.0,
        interface_coords: Some(&coords),
    });
    let mut x = vec![0.0; n];
    let mut xt = vec![0.0; n];
    let mut xn = vec![0.0; n];
    // Fill the history with `columns` iterations.
    for _ in 0..columns {
        h(&x, &mut xt);
        acc.accelerate(&x, &xt, &mut xn);
        std::mem::swap(&mut x, &mut xn);
    }
    let mut samples = Vec::with_capacity(reps);
    for _ in 0..reps {
        h(&x, &mut xt);
        let t0 = Instant::now();
        acc.accelerate(&x, &xt, &mut xn);
        samples.push(t0.elapsed().as_secs_f64());
        std::mem::swap(&mut x, &mut xn);
        // Keep the column count steady: a capped history drops the oldest column per step.
    }
    median(samples)
}

fn main() {
    println!("## Acceleration cost per coupling iteration (median seconds per accelerate call)\n");
    println!("| interface values | aitken | rigid-mode | iqn-ils 10 cols | iqn-ils 50 cols | iqn-imvj 10 cols |");
    println!("|---|---|---|---|---|---|");
    for &n in &[1_000usize, 10_000, 100_000] {
        let reps = if n >= 100_000 { 11 } else { 31 };
        let aitken = time_acceleration(
            &|_| Box::new(Aitken::new(AitkenConfig::default())),
            n,
            5,
            reps,
        );
        let rigid = time_acceleration(
            &|n| {
                let coords: Vec<f64> = (0..n / 2)
                    .flat_map(|k| {
                        let t = k as f64 * 2.0 * std::f64::consts::PI / (n / 2) as f64;
                        [t.cos(), t.sin()]
                    })
                    .collect();
                Box::new(RigidModeCorrection::new(
                    RigidModeCorrectionConfig::default(),
                    coords,
                ))
            },
            n,
            5,
            reps,
        );
        let ils = |cols: usize| {
            time_acceleration(
                &move |_| {
                    Box::new(IqnIls::new(IqnIlsConfig {
                        max_used_iterations: cols,
                        filter_limit: 1e-8,
                        ..Default::default()
                    }))
                },
                n,
                cols + 1,
                reps,
            )
        };
        let ils10 = ils(10);
        let ils50 = ils(50);
        let imvj = time_acceleration(
            &|_| {
                Box::new(IqnImvj::new(IqnImvjConfig {
                    max_used_iterations: 10,
                    filter_limit: 1e-8,
                    ..Default::default()
                }))
            },
            n,
            11,
            reps,
        );
        println!("| {n} | {aitken:.2e} | {rigid:.2e} | {ils10:.2e} | {ils50:.2e} | {imvj:.2e} |");
    }
    println!(
        "\n## Free-floating synthetic DN model (32 nodes, seed capsule): iterations per window\n"
    );
    let rows = free_floating_study(
        32,
        &[1e-3, 1e-4, 1e-5],
        &STUDY_ACCELERATIONS,
        SchemeKind::SerialImplicit,
        30,
        100,
    );
    println!("{}", format_study(&rows));
    let rows = free_floating_study(
        32,
        &[1e-3, 1e-4, 1e-5],
        &["aitken", "iqn-ils-no-reuse", "iqn-ils", "iqn-imvj"],
        SchemeKind::ParallelImplicit,
        30,
        100,
    );
    println!("{}", format_study(&rows));
}
