//! Verification of the harmonic extension operator against an exact solution.
//!
//! Reference: an annulus a ≤ r ≤ b whose inner circle rotates by a small angle δ
//! (interface displacement δ(−y, x)) and whose outer circle is fixed. With k = 1
//! (stiffening exponent χ = 0) each Cartesian component of d solves Laplace's
//! equation; d = f(r) e_θ with f'' + f'/r − f/r² = 0, f(a) = δa, f(b) = 0:
//! f(r) = A (r − b²/r), A = δ a²/(a² − b²).
//! P2 isoparametric elements on a quasi-uniform mesh: the nodal max error must
//! fall at least like h^2.5 (expected h³) when h is halved.

use fem_kernel::meshgen::planar::{
    mesh_planar_domain, DiscreteLoop, PlanarDomain, RefineOptions, UniformSize,
};
use mesh_mover::{ExtensionBoundary, ExtensionParams, HarmonicExtension};

fn circle_loop(r: f64, n: usize, part: usize) -> DiscreteLoop {
    let p = |t: f64| [r * t.cos(), r * t.sin()];
    let dt = std::f64::consts::TAU / n as f64;
    DiscreteLoop {
        vertices: (0..n).map(|i| p(i as f64 * dt)).collect(),
        edge_nodes: (0..n).map(|i| p((i as f64 + 0.5) * dt)).collect(),
        edge_parts: vec![part; n],
    }
}

/// Max nodal error of the extension on an annulus meshed at size h.
fn annulus_error(h: f64) -> (f64, usize) {
    let (a, b, delta) = (1.0, 3.0, 1e-3);
    let n_in = (std::f64::consts::TAU * a / h).ceil() as usize;
    let n_out = (std::f64::consts::TAU * b / h).ceil() as usize;
    let domain = PlanarDomain {
        parts: vec!["inner".into(), "outer".into()],
        loops: vec![circle_loop(b, n_out, 1), circle_loop(a, n_in, 0)],
    };
    let pm = mesh_planar_domain(&domain, &UniformSize(h), &RefineOptions::default()).unwrap();
    let mesh = pm.mesh;
    let inner = pm.loop_nodes[1].clone();
    let outer = mesh.part_nodes(mesh.part_id("outer").unwrap());
    let boundary = ExtensionBoundary {
        interface_nodes: inner.clone(),
        fixed_nodes: outer,
        sliding_nodes: vec![],
    };
    let params = ExtensionParams {
        stiffening_exponent: 0.0,
        ..Default::default()
    };
    let mut ext = HarmonicExtension::new(&mesh, &boundary, params).unwrap();
    let d_iface: Vec<[f64; 2]> = inner
        .iter()
        .map(|&k| [-delta * mesh.nodes[k][1], delta * mesh.nodes[k][0]])
        .collect();
    let mut d = vec![[0.0; 2]; mesh.nodes.len()];
    ext.extend(&d_iface, &mut d).unwrap();
    let big_a = delta * a * a / (a * a - b * b);
    let mut err: f64 = 0.0;
    for (x, dk) in mesh.nodes.iter().zip(&d) {
        let r = x[0].hypot(x[1]);
        let f = big_a * (r - b * b / r);
        let exact = [-f * x[1] / r, f * x[0] / r];
        err = err
            .max((dk[0] - exact[0]).abs())
            .max((dk[1] - exact[1]).abs());
    }
    (err / (delta * a), mesh.nodes.len())
}

#[test]
fn rotating_inner_circle_of_an_annulus_converges_at_p2_rate() {
    let levels: Vec<(f64, f64, usize)> = [0.2, 0.1, 0.05]
        .iter()
        .map(|&h| {
            let (e, n) = annulus_error(h);
            (h, e, n)
        })
        .collect();
    for w in levels.windows(2) {
        let rate = (w[0].1 / w[1].1).log2();
        println!("annulus: h = {} -> {}: nodes {} -> {}, rel. max error {:.3e} -> {:.3e}, rate {rate:.2}", w[0].0, w[1].0, w[0].2, w[1].2, w[0].1, w[1].1);
    }
    let (e_fine, e_coarse) = (levels[2].1, levels[0].1);
    // Rate over two halvings (averages out the unstructured meshes' irregularity).
    let rate = 0.5 * (e_coarse / e_fine).log2();
    assert!(e_fine < 2e-5, "relative max error {e_fine:e} at h = 0.05");
    assert!(rate > 2.5, "observed rate {rate:.2}, expected ≈ 3 for P2");
}

/// The stiffening factors are (A_max/A_e)^χ: ≥ 1, equal to 1 on the largest element.
#[test]
fn stiffening_factors_follow_the_element_areas() {
    let domain = PlanarDomain {
        parts: vec!["inner".into(), "outer".into()],
        loops: vec![circle_loop(3.0, 60, 1), circle_loop(1.0, 30, 0)],
    };
    let size = |x: [f64; 2]| 0.1 + 0.2 * (x[0].hypot(x[1]) - 1.0);
    let pm = mesh_planar_domain(&domain, &size, &RefineOptions::default()).unwrap();
    let mesh = pm.mesh;
    let boundary = ExtensionBoundary {
        interface_nodes: pm.loop_nodes[1].clone(),
        fixed_nodes: mesh.part_nodes(mesh.part_id("outer").unwrap()),
        sliding_nodes: vec![],
    };
    let ext = HarmonicExtension::new(
        &mesh,
        &boundary,
        ExtensionParams {
            stiffening_exponent: 1.5,
            ..Default::default()
        },
    )
    .unwrap();
    let areas: Vec<f64> = (0..mesh.n_elements())
        .map(|e| mesh.corner_signed_area(e))
        .collect();
    let a_max = areas.iter().cloned().fold(0.0, f64::max);
    for (k, a) in ext.stiffness().iter().zip(&areas) {
        assert!((k - (a_max / a).powf(1.5)).abs() < 1e-12 * k);
        assert!(*k >= 1.0);
    }
    let k_max = ext.stiffness().iter().cloned().fold(0.0, f64::max);
    assert!(
        k_max > 10.0,
        "graded mesh: small elements near the hole are much stiffer ({k_max})"
    );
}
