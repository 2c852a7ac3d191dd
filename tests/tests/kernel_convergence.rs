//! P2 Poisson convergence on the channel-minus-capsule mesh (issue 2).
//!
//! Manufactured solution `u = sin(a x + c) cos(b y) + x²y/10` on a channel
//! `8 × 4` minus a tilted capsule (length 3, cap radius 0.75), three meshes
//! with the target edge length halved each time (≈ 4× the nodes). Lengths are
//! dimensionless here (the kernel is unit-agnostic).
//!
//! 1. Dirichlet on every boundary, isoparametric P2 (edge nodes on the curved
//!    caps): optimal rates, L2 ≥ 2.8 and H1 ≥ 1.8.
//! 2. Dirichlet on the channel, Neumann `g = ∇u·n` (exact normal of the true
//!    capsule) on the particle boundary:
//!    * isoparametric: still optimal (L2 ≥ 2.8, H1 ≥ 1.8);
//!    * subparametric (curved-boundary edge nodes moved to the chord midpoints,
//!      straight-sided elements): the O(h²) geometry error of the boundary
//!      shows, the L2 rate drops to ≈ 2 (asserted < 2.5) and the L2 error on
//!      the finest mesh is several times larger.
//!
//! (With Dirichlet data taken from the smooth extension of `u` the straight-sided
//! mesh does not show a geometry error, since the discrete problem is then an
//! exact Poisson problem on the polygonal domain; the table prints it for the
//! record.)

use fem_kernel::linsolve::Parallelism;
use fem_kernel::mesh::TriMesh;
use fem_kernel::meshgen::{
    mesh_channel_with_particle, ChannelSpec, MeshSizing, ParticleShape, ParticleSpec,
};
use fem_kernel::norms::{h1_seminorm_error_p2, l2_error_p2, observed_rates};
use fem_kernel::scalar::ScalarProblem;

const A: f64 = 0.6;
const B: f64 = 0.8;
const C: f64 = 0.3;

fn u_exact(x: [f64; 2]) -> f64 {
    (A * x[0] + C).sin() * (B * x[1]).cos() + x[0] * x[0] * x[1] / 10.0
}

fn grad_exact(x: [f64; 2]) -> [f64; 2] {
    [
        A * (A * x[0] + C).cos() * (B * x[1]).cos() + 2.0 * x[0] * x[1] / 10.0,
        -B * (A * x[0] + C).sin() * (B * x[1]).sin() + x[0] * x[0] / 10.0,
    ]
}

/// `f = −Δu`.
fn source(x: [f64; 2]) -> f64 {
    (A * A + B * B) * (A * x[0] + C).sin() * (B * x[1]).cos() - 2.0 * x[1] / 10.0
}

const CAPSULE_LENGTH: f64 = 3.0;
const CAPSULE_RADIUS: f64 = 0.75;
const CENTRE: [f64; 2] = [0.3, 0.1];
const ANGLE: f64 = 0.3;

/// Outward normal of the fluid domain on the true capsule boundary nearest to
/// `x` (it points into the particle).
fn capsule_normal(x: [f64; 2]) -> [f64; 2] {
    let (c, s) = (ANGLE.cos(), ANGLE.sin());
    let d = [x[0] - CENTRE[0], x[1] - CENTRE[1]];
    let half = 0.5 * CAPSULE_LENGTH - CAPSULE_RADIUS;
    let t = (c * d[0] + s * d[1]).clamp(-half, half);
    let r = [d[0] - t * c, d[1] - t * s];
    let len = (r[0] * r[0] + r[1] * r[1]).sqrt();
    [-r[0] / len, -r[1] / len]
}

fn mesh(h: f64) -> TriMesh {
    let channel = ChannelSpec::centred(8.0, 4.0);
    let particle = ParticleSpec {
        shape: ParticleShape::Capsule {
            length: CAPSULE_LENGTH,
            radius: CAPSULE_RADIUS,
        },
        centre: CENTRE,
        angle: ANGLE,
    };
    let sizing = MeshSizing {
        h_interface: h,
        h_far: 2.0 * h,
        growth: 0.2,
    };
    mesh_channel_with_particle(&channel, Some(&particle), &sizing, false)
        .expect("channel-with-capsule mesh")
        .fluid
}

/// Move the edge nodes of the `interface` part to the midpoints of their chords.
fn straight_sided(mesh: &TriMesh) -> TriMesh {
    let mut m = mesh.clone();
    let pid = m.part_id("interface").expect("interface part");
    for b in mesh.part_edges(pid) {
        let (p, q) = (mesh.nodes[b.nodes[0]], mesh.nodes[b.nodes[1]]);
        m.nodes[b.nodes[2]] = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
    }
    m
}

const CHANNEL_PARTS: [&str; 4] = ["inlet", "outlet", "wall_bottom", "wall_top"];

/// Solve and return (L2 error, H1-seminorm error).
fn solve(mesh: &TriMesh, neumann_on_particle: bool) -> (f64, f64) {
    let mut prob = ScalarProblem::new(mesh, 6, Parallelism::Sequential);
    prob.assemble_diffusion(&mesh.nodes, |_, _| 1.0, |_, x| source(x))
        .unwrap();
    let mut dirichlet_parts: Vec<&str> = CHANNEL_PARTS.to_vec();
    if neumann_on_particle {
        prob.add_neumann(&mesh.nodes, "interface", |x, _n_mesh| {
            let g = grad_exact(x);
            let n = capsule_normal(x);
            g[0] * n[0] + g[1] * n[1]
        })
        .unwrap();
    } else {
        dirichlet_parts.push("interface");
    }
    for part in dirichlet_parts {
        prob.dirichlet
            .set_part(mesh, &mesh.nodes, part, u_exact)
            .unwrap();
    }
    let u = prob.solve().unwrap().to_vec();
    (
        l2_error_p2(mesh, &u, u_exact).unwrap(),
        h1_seminorm_error_p2(mesh, &u, grad_exact).unwrap(),
    )
}

struct Study {
    name: &'static str,
    h: Vec<f64>,
    l2: Vec<f64>,
    h1: Vec<f64>,
}

impl Study {
    fn rates(&self) -> (Vec<f64>, Vec<f64>) {
        (
            observed_rates(&self.h, &self.l2),
            observed_rates(&self.h, &self.h1),
        )
    }
    fn print(&self, nodes: &[usize]) {
        let (rl, rh) = self.rates();
        println!("\n{}", self.name);
        println!(
            "{:>8} {:>10} {:>12} {:>7} {:>12} {:>7}",
            "nodes", "h_eff", "L2 error", "rate", "H1 error", "rate"
        );
        for k in 0..self.h.len() {
            let (a, b) = if k == 0 {
                ("-".to_string(), "-".to_string())
            } else {
                (format!("{:.2}", rl[k - 1]), format!("{:.2}", rh[k - 1]))
            };
            println!(
                "{:>8} {:>10.4} {:>12.3e} {:>7} {:>12.3e} {:>7}",
                nodes[k], self.h[k], self.l2[k], a, self.h1[k], b
            );
        }
    }
}

#[test]
fn p2_poisson_on_channel_minus_capsule_converges_and_needs_curved_boundary() {
    let hs = [0.2, 0.1, 0.05];
    let meshes: Vec<TriMesh> = hs.iter().map(|&h| mesh(h)).collect();
    let nodes: Vec<usize> = meshes.iter().map(|m| m.n_nodes()).collect();
    // Effective mesh size from the node count (the meshes are unstructured).
    let h_eff: Vec<f64> = nodes.iter().map(|&n| 1.0 / (n as f64).sqrt()).collect();
    let mut studies = Vec::new();
    for (name, neumann, straight) in [
        ("Dirichlet everywhere, isoparametric", false, false),
        ("Dirichlet everywhere, straight-sided", false, true),
        ("Neumann on the particle, isoparametric", true, false),
        ("Neumann on the particle, straight-sided", true, true),
    ] {
        let mut s = Study {
            name,
            h: h_eff.clone(),
            l2: vec![],
            h1: vec![],
        };
        for m in &meshes {
            let m = if straight {
                straight_sided(m)
            } else {
                m.clone()
            };
            let (l2, h1) = solve(&m, neumann);
            s.l2.push(l2);
            s.h1.push(h1);
        }
        s.print(&nodes);
        studies.push(s);
    }
    let last = |v: &[f64]| *v.last().unwrap();
    // Optimal rates on the isoparametric meshes (P2: 3 in L2, 2 in H1).
    for s in [&studies[0], &studies[2]] {
        let (rl, rh) = s.rates();
        assert!(last(&rl) >= 2.8, "{}: L2 rate {rl:?} < 2.8", s.name);
        assert!(last(&rh) >= 1.8, "{}: H1 rate {rh:?} < 1.8", s.name);
    }
    // Straight-sided Neumann boundary: the geometry error takes over.
    let (rl_iso, _) = studies[2].rates();
    let (rl_str, _) = studies[3].rates();
    assert!(
        last(&rl_str) < 2.5,
        "straight-sided Neumann L2 rate {rl_str:?} should drop below 2.5"
    );
    assert!(last(&rl_iso) - last(&rl_str) > 0.4);
    assert!(
        last(&studies[3].l2) > 3.0 * last(&studies[2].l2),
        "straight-sided error {:e} should be clearly larger than isoparametric {:e}",
        last(&studies[3].l2),
        last(&studies[2].l2)
    );
}

/// Timing probe, not a physics test: the kernel's signed LDLᵀ on the fluid
/// solver's real seed Stokes matrix with the dof-graph AMD and with the
/// node-grouped AMD ordering. Run with
/// `cargo test --release -p ekfsi-tests --test kernel_convergence probe -- --ignored --nocapture`.
#[test]
#[ignore]
fn probe_kernel_signed_ldlt_on_seed_stokes() {
    use fem_kernel::linsolve::{FillOrdering, LinearSolver, SparseSolver};
    for res in [6.0, 11.9] {
        let mut s = fluid_solver::bench::seed_stokes_solver(res).unwrap();
        let n_if = s.interface_nodes().len();
        s.solve_flow(1e-4, &vec![[1e-4, 0.0]; n_if]).unwrap();
        let a = s.system_matrix().clone();
        let dofs = s.dofs();
        let signs = dofs.ldlt_signs();
        let two_n = 2 * dofs.n_nodes;
        let groups: Vec<usize> = (0..a.n())
            .map(|i| if i < two_n { i / 2 } else { i - two_n })
            .collect();
        let b: Vec<f64> = (0..a.n()).map(|i| ((i % 17) as f64 - 8.0) * 1e-3).collect();
        for (name, ord) in [
            ("dof AMD", FillOrdering::Amd),
            (
                "node-grouped AMD",
                FillOrdering::GroupedAmd {
                    group_of_dof: groups.clone(),
                },
            ),
        ] {
            let mut solver = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential)
                .with_ordering(ord);
            solver.factorize(&a).unwrap();
            let first = solver.timings();
            let mut refac = Vec::new();
            let mut solve = Vec::new();
            for _ in 0..3 {
                let t = std::time::Instant::now();
                solver.factorize(&a).unwrap();
                refac.push(t.elapsed().as_secs_f64());
                let mut x = b.clone();
                let t = std::time::Instant::now();
                solver.solve_in_place(&a, &mut x).unwrap();
                solve.push(t.elapsed().as_secs_f64());
            }
            refac.sort_by(|p, q| p.partial_cmp(q).unwrap());
            solve.sort_by(|p, q| p.partial_cmp(q).unwrap());
            println!(
                "n = {:>7} {name:>17}: symbolic {:.3} s, first numeric {:.3} s, refactor {:.3} s, solve {:.3} s, L nnz {}, {:?}",
                a.n(),
                first.symbolic,
                first.numeric,
                refac[1],
                solve[1],
                solver.footprint().factor_nnz,
                solver.last_solve_report()
            );
        }
    }
}
