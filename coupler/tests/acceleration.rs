//! Accelerations on synthetic linear fixed points `x = A x + b`.
//!
//! Reference: Degroote, Bathe & Vierendeels (2009) IQN-ILS; Haelterman et al. (2016): on a
//! linear problem IQN-ILS is equivalent to GMRES and terminates in at most n + 1 evaluations
//! (n = dimension) in exact arithmetic. Tolerances are relative residuals ‖H(x) − x‖/‖H(x)‖.

use coupler::acceleration::{
    iterate_fixed_point, Acceleration, Aitken, AitkenConfig, ConstantRelaxation, IqnIls,
    IqnIlsConfig, IqnImvj, IqnImvjConfig, PreconditionerKind, WindowContext,
};
use coupler::linalg::norm;
use coupler::synthetic::LinearFixedPoint;
use coupler::BlockLayout;

/// Eigenvalues evenly spread in [lo, hi].
fn spread(n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect()
}

fn ils(reused: usize, limit: f64) -> IqnIls {
    IqnIls::new(IqnIlsConfig {
        time_windows_reused: reused,
        filter_limit: limit,
        preconditioner: PreconditionerKind::Identity,
        ..Default::default()
    })
}

fn error_to_solution(p: &LinearFixedPoint, x: &[f64]) -> f64 {
    let s = p.solution();
    let e: Vec<f64> = x.iter().zip(&s).map(|(a, b)| a - b).collect();
    norm(&e) / norm(&s)
}

#[test]
fn spectral_radius_above_one_diverges_plain_converges_with_aitken_and_iqn_ils() {
    let n = 20;
    let p = LinearFixedPoint::symmetric(&spread(n, -1.6, 0.5), 11);
    let layout = BlockLayout::single(n);
    let x0 = vec![0.0; n];
    let mut h = |x: &[f64]| p.apply(x);

    let mut plain = ConstantRelaxation::new(1.0);
    plain.initialize(&layout);
    let out = iterate_fixed_point(&mut h, &x0, &mut plain, 1e-10, 200);
    assert!(
        !out.converged,
        "plain iteration with spectral radius 1.6 must not converge"
    );
    assert!(
        out.residual_history.last().unwrap() > &(10.0 * out.residual_history[0]),
        "and must grow"
    );

    let mut aitken = Aitken::new(AitkenConfig {
        preconditioner: PreconditionerKind::Identity,
        ..Default::default()
    });
    aitken.initialize(&layout);
    let out = iterate_fixed_point(&mut h, &x0, &mut aitken, 1e-10, 200);
    assert!(
        out.converged,
        "Aitken must converge (residuals {:?})",
        &out.residual_history[..10]
    );
    assert!(error_to_solution(&p, &out.x) < 1e-8);

    let mut qn = ils(0, 1e-2);
    qn.initialize(&layout);
    let out = iterate_fixed_point(&mut h, &x0, &mut qn, 1e-10, 200);
    assert!(out.converged);
    assert!(error_to_solution(&p, &out.x) < 1e-8);

    let mut imvj = IqnImvj::new(IqnImvjConfig {
        preconditioner: PreconditionerKind::Identity,
        ..Default::default()
    });
    imvj.initialize(&layout);
    let out = iterate_fixed_point(&mut h, &x0, &mut imvj, 1e-10, 200);
    assert!(out.converged);
    assert!(error_to_solution(&p, &out.x) < 1e-8);
}

#[test]
fn iqn_ils_terminates_within_n_plus_one_iterations_on_linear_problem() {
    // A non-trivial spectrum (no clustering that would help) and a tolerance near round-off:
    // the GMRES equivalence gives the exact fixed point after at most n + 1 evaluations of H.
    for &n in &[5usize, 12, 30] {
        let p = LinearFixedPoint::symmetric(&spread(n, -3.0, 0.9), 100 + n as u64);
        let layout = BlockLayout::single(n);
        // Filter limit small: the theorem is about exact arithmetic without dropped columns.
        // Standard IQN-ILS (plain step on the unlearned complement, as preCICE): the theorem
        // does not cover the relaxed-complement variant (default 0.1), checked separately below.
        let mut qn = IqnIls::new(IqnIlsConfig {
            time_windows_reused: 0,
            filter_limit: 1e-12,
            preconditioner: PreconditionerKind::Identity,
            unlearned_relaxation: 1.0,
            ..Default::default()
        });
        qn.initialize(&layout);
        let mut h = |x: &[f64]| p.apply(x);
        let out = iterate_fixed_point(&mut h, &vec![0.0; n], &mut qn, 1e-9, 3 * n);
        assert!(
            out.converged,
            "n = {n}: not converged, residuals {:?}",
            out.residual_history
        );
        println!("n = {n}: residuals {:?}", out.residual_history);
        // Counting: evaluation 1 is followed by a relaxation step, evaluations 2..n+1 add the n
        // columns; the update after evaluation n+1 is exact, evaluation n+2 only confirms it.
        assert!(
            out.iterations <= n + 2,
            "n = {n}: exact iterate needed {} evaluations > n + 1",
            out.iterations - 1
        );
        assert!(error_to_solution(&p, &out.x) < 1e-7);
    }
}

#[test]
fn relaxed_complement_iqn_ils_still_converges_fast_on_linear_problem() {
    // The default (unlearned_relaxation = 0.1) trades the exact n + 1 termination for damped
    // first iterations; on the same problems it must still converge within 2n evaluations.
    for &n in &[5usize, 12, 30] {
        let p = LinearFixedPoint::symmetric(&spread(n, -3.0, 0.9), 100 + n as u64);
        let mut qn = ils(0, 1e-12);
        qn.initialize(&BlockLayout::single(n));
        let mut h = |x: &[f64]| p.apply(x);
        let out = iterate_fixed_point(&mut h, &vec![0.0; n], &mut qn, 1e-9, 4 * n);
        println!(
            "n = {n}: relaxed complement needed {} evaluations",
            out.iterations
        );
        assert!(
            out.converged && out.iterations <= 2 * n,
            "n = {n}: {} evaluations",
            out.iterations
        );
        assert!(error_to_solution(&p, &out.x) < 1e-7);
    }
}

/// Runs `windows` windows of x = A x + b_w with b drifting slowly; returns iterations per window.
fn drifting_windows(
    acc: &mut dyn Acceleration,
    p: &LinearFixedPoint,
    windows: usize,
) -> Vec<usize> {
    let n = p.n;
    acc.initialize(&BlockLayout::single(n));
    let mut x0 = vec![0.0; n];
    let mut its = Vec::new();
    for w in 0..windows {
        let drift = 1.0 + 0.02 * w as f64;
        let b: Vec<f64> =
            p.b.iter()
                .enumerate()
                .map(|(i, v)| v * drift + 0.01 * w as f64 * (i as f64).sin())
                .collect();
        acc.begin_window(&WindowContext {
            window: w as u64,
            time: 0.0,
            dt: 1.0,
            interface_coords: None,
        });
        let mut h = |x: &[f64]| {
            let mut y = p.apply(x);
            for i in 0..n {
                y[i] += b[i] - p.b[i];
            }
            y
        };
        let out = iterate_fixed_point(&mut h, &x0, acc, 1e-8, 200);
        assert!(out.converged, "window {w} did not converge");
        its.push(out.iterations);
        x0 = out.x;
    }
    its
}

#[test]
fn reuse_of_past_windows_cuts_iterations() {
    let n = 40;
    let p = LinearFixedPoint::symmetric(&spread(n, -2.5, 0.8), 5);
    let without = drifting_windows(&mut ils(0, 1e-2), &p, 12);
    let with = drifting_windows(&mut ils(10, 1e-2), &p, 12);
    let mean = |v: &[usize]| v[2..].iter().sum::<usize>() as f64 / (v.len() - 2) as f64;
    println!("iterations without reuse {without:?}, with reuse {with:?}");
    assert!(
        mean(&with) < 0.5 * mean(&without),
        "reuse {:.1} vs none {:.1}",
        mean(&with),
        mean(&without)
    );
    // IMVJ carries the Jacobian instead of the columns: it must also beat no reuse.
    let mut imvj = IqnImvj::new(IqnImvjConfig {
        preconditioner: PreconditionerKind::Identity,
        ..Default::default()
    });
    let imvj_its = drifting_windows(&mut imvj, &p, 12);
    println!("iterations IMVJ {imvj_its:?}");
    assert!(mean(&imvj_its) < 0.5 * mean(&without));
}

#[test]
fn filter_keeps_least_squares_well_conditioned_when_columns_repeat() {
    // The same window solved again and again (x0 perturbed by 1e-9), each window starting with
    // a relaxation step (`force_initial_relaxation`): with reuse, every new window's columns
    // (nearly) repeat stored ones. The QR filter must drop them so the
    // least-squares problem stays well conditioned; without it, R becomes near singular.
    let n = 16;
    let p = LinearFixedPoint::symmetric(&spread(n, -2.0, 0.7), 9);
    let run = |limit: f64| -> (f64, bool) {
        let mut qn = IqnIls::new(IqnIlsConfig {
            time_windows_reused: 10,
            filter_limit: limit,
            preconditioner: PreconditionerKind::Identity,
            force_initial_relaxation: true,
            ..Default::default()
        });
        qn.initialize(&BlockLayout::single(n));
        let mut worst: f64 = 1.0; // smallest orthogonal fraction seen
        let mut all = true;
        for w in 0..6 {
            qn.begin_window(&WindowContext {
                window: w,
                time: 0.0,
                dt: 1.0,
                interface_coords: None,
            });
            let x0: Vec<f64> = (0..n)
                .map(|i| 1e-9 * ((i + w as usize) as f64).cos())
                .collect();
            let h = |x: &[f64]| p.apply(x);
            // Track the conditioning after every step.
            let mut x = x0.clone();
            let mut xn = vec![0.0; n];
            let mut converged = false;
            for _ in 0..60 {
                let xt = h(&x);
                let r: Vec<f64> = xt.iter().zip(&x).map(|(a, b)| a - b).collect();
                if norm(&r) <= 1e-8 * norm(&xt) {
                    converged = true;
                    qn.converged_window();
                    break;
                }
                qn.accelerate(&x, &xt, &mut xn);
                worst = worst.min(qn.min_orthogonal_fraction());
                std::mem::swap(&mut x, &mut xn);
            }
            all &= converged;
        }
        (worst, all)
    };
    let (frac_filtered, ok_filtered) = run(1e-2);
    let (frac_unfiltered, _) = run(1e-15);
    println!("smallest orthogonal fraction: filtered {frac_filtered:.3e}, unfiltered {frac_unfiltered:.3e}");
    assert!(ok_filtered, "with the filter every window converges");
    // Invariant of the QR2/QR3 filter: every kept column keeps at least `limit` of its norm
    // orthogonal to the columns before it, so the column-normalised V has a bounded condition.
    assert!(
        frac_filtered >= 1e-2 * (1.0 - 1e-12),
        "filtered fraction {frac_filtered:e} below the limit"
    );
    assert!(
        frac_unfiltered < 1e-4,
        "the test must exercise near-dependence (unfiltered {frac_unfiltered:e})"
    );
}

#[test]
fn checkpoint_restores_quasi_newton_history_exactly() {
    let n = 10;
    let p = LinearFixedPoint::symmetric(&spread(n, -2.0, 0.5), 3);
    let layout = BlockLayout::single(n);
    let mut qn = ils(10, 1e-2);
    qn.initialize(&layout);
    let mut h = |x: &[f64]| p.apply(x);
    let out = iterate_fixed_point(&mut h, &vec![0.0; n], &mut qn, 1e-10, 50);
    assert!(out.converged);
    let bytes = qn.checkpoint();
    let mut restored = ils(10, 1e-2);
    restored.initialize(&layout);
    restored.restore_checkpoint(&bytes).unwrap();
    assert_eq!(restored.columns(), qn.columns());
    assert!(
        restored.columns() > 0,
        "history must survive the checkpoint"
    );
    let x = vec![0.3; n];
    let xt = p.apply(&x);
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    qn.accelerate(&x, &xt, &mut a);
    restored.accelerate(&x, &xt, &mut b);
    assert_eq!(a, b, "restored acceleration must take the identical step");
    assert!(
        restored.restore_checkpoint(&[1, 2, 3]).is_err(),
        "garbage must be an error, not a panic"
    );
}
