//! Benchmark: one mesh update vs one Stokes-sized solve on the same mesh.
//!
//! Goal (issue 5): one `MeshMotion::update` (window + harmonic extension
//! back-substitution + quality watch + BDF mesh velocity) costs < 10 % of one
//! Taylor–Hood Stokes solve on the same fluid mesh. The Stokes cost is measured
//! here as what the fluid solver has to do every time the mesh moves: assemble
//! the P2–P1 saddle-point matrix on the moved mesh, factorise it with the kernel's
//! `SparseSolver::signed_ldlt` (+1 velocity / −1 pressure dofs; symbolic analysis
//! reused) and solve once with iterative refinement.
//!
//! Mesh: the seed's channel (100 µm × 50 µm) around the 12 µm × 2 µm capsule at
//! 90°, kernel mesher at resolution 4 and 8 (`MeshSizing::from_resolution`).
//! Prints the median of 7 repetitions.
//!
//! Run: `cargo bench -p mesh-mover --bench mover`.

use std::sync::Arc;
use std::time::Instant;

use fem_kernel::element::P2Element;
use fem_kernel::linsolve::{LinearSolver, Parallelism, SparseSolver};
use fem_kernel::mesh::TriMesh;
use fem_kernel::sparse::{CscMatrix, ScatterMap, SparsityPattern};
use mesh_mover::{MeshMotion, MeshMotionParams};

#[path = "../tests/common/mod.rs"]
mod common;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Taylor–Hood Stokes operator on `mesh` at `coords`: dofs
/// `[u_x (n nodes), u_y (n nodes), p (n_vertices)]`,
/// `A = [[μK, 0, Bxᵀ], [0, μK, Byᵀ], [Bx, By, 0]]`, `B = −∫ q ∇·u`.
struct Stokes {
    pattern: Arc<SparsityPattern>,
    scatter: ScatterMap,
    n: usize,
    nv: usize,
}

impl Stokes {
    fn new(mesh: &TriMesh) -> Self {
        let n = mesh.nodes.len();
        let nv = mesh.n_vertices;
        let cliques: Vec<Vec<usize>> = mesh
            .elements
            .iter()
            .map(|c| {
                let mut d: Vec<usize> = c.to_vec();
                d.extend(c.iter().map(|k| n + k));
                d.extend(c[..3].iter().map(|k| 2 * n + k));
                d
            })
            .collect();
        let pattern = Arc::new(SparsityPattern::from_cliques(
            2 * n + nv,
            cliques.iter().map(|c| c.as_slice()),
        ));
        let scatter = pattern.scatter_map(cliques.iter().map(|c| c.as_slice()));
        Stokes {
            pattern,
            scatter,
            n,
            nv,
        }
    }

    fn assemble(&self, mesh: &TriMesh, coords: &[[f64; 2]], a: &mut CscMatrix) {
        let scatter = &self.scatter;
        a.set_zero();
        let mut el = P2Element::new(2);
        let mut local = [0.0; 15 * 15];
        for (e, c) in mesh.elements.iter().enumerate() {
            let x: [[f64; 2]; 6] = std::array::from_fn(|i| coords[c[i]]);
            el.reinit(&x);
            local.iter_mut().for_each(|v| *v = 0.0);
            for q in 0..el.n_q() {
                let w = el.jxw[q];
                for i in 0..6 {
                    for j in 0..6 {
                        let k =
                            w * (el.dn[q][i][0] * el.dn[q][j][0] + el.dn[q][i][1] * el.dn[q][j][1]);
                        local[i * 15 + j] += k;
                        local[(6 + i) * 15 + 6 + j] += k;
                    }
                    for p in 0..3 {
                        let bx = -w * el.l[q][p] * el.dn[q][i][0];
                        let by = -w * el.l[q][p] * el.dn[q][i][1];
                        local[(12 + p) * 15 + i] += bx;
                        local[i * 15 + 12 + p] += bx;
                        local[(12 + p) * 15 + 6 + i] += by;
                        local[(6 + i) * 15 + 12 + p] += by;
                    }
                }
            }
            a.add_local(scatter, e, &local);
        }
        // Dirichlet: every boundary velocity node fixed (walls, openings, interface).
        let mut fixed = vec![false; a.n()];
        for b in &mesh.boundary {
            for &k in &b.nodes {
                fixed[k] = true;
                fixed[self.n + k] = true;
            }
        }
        // Pin one pressure (enclosed flow).
        fixed[2 * self.n] = true;
        let mut rhs = vec![0.0; a.n()];
        a.apply_dirichlet(&fixed, &vec![0.0; a.n()], &mut rhs);
    }

    fn signs(&self) -> Vec<i8> {
        let mut s = vec![1i8; 2 * self.n + self.nv];
        s[2 * self.n..].iter_mut().for_each(|v| *v = -1);
        s
    }
}

fn main() {
    for resolution in [4.0, 8.0] {
        run(resolution);
    }
}

fn run(resolution: f64) {
    let reps = 7;
    let (mesh, iface) = common::seed_capsule_mesh_at(90.0, resolution).expect("seed capsule mesh");
    println!(
        "\nresolution {resolution}: mesh {} elements, {} nodes ({} vertices), {} interface nodes",
        mesh.elements.len(),
        mesh.nodes.len(),
        mesh.n_vertices,
        iface.len()
    );
    let x_iface: Vec<[f64; 2]> = iface.iter().map(|&k| mesh.nodes[k]).collect();

    // --- mesh update ---
    let t = Instant::now();
    let mut params = MeshMotionParams::default();
    params.quality.remesh = false;
    let mut motion =
        MeshMotion::new(mesh.clone(), iface.clone(), params, None).expect("mesh motion");
    let t_setup = t.elapsed().as_secs_f64();
    let (t_setup_asm, t_setup_fac) = motion.extension().setup_seconds();
    let dt = 1e-4;
    let mut t_update = Vec::new();
    let mut t_ext = Vec::new();
    let mut t_qual = Vec::new();
    for r in 0..reps {
        // A small rotation + translation, different each repetition.
        let th = 1e-3 * (r + 1) as f64;
        let c = common::centroid(&x_iface);
        let pos: Vec<[f64; 2]> = x_iface
            .iter()
            .map(|p| {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                [
                    c[0] + th.cos() * dx - th.sin() * dy + 0.1e-6,
                    c[1] + th.sin() * dx + th.cos() * dy,
                ]
            })
            .collect();
        let t = Instant::now();
        let up = motion.update(&pos, dt).expect("update");
        t_update.push(t.elapsed().as_secs_f64());
        t_ext.push(up.timings.extension);
        t_qual.push(up.timings.quality);
        assert!(up.quality.n_inverted == 0);
    }
    let coords = motion.coords().to_vec();

    // --- forced remeshes (generation + transfer + refactorisation) ---
    let mut remesh_motion = MeshMotion::with_kernel_remesher(
        mesh.clone(),
        iface.clone(),
        fem_kernel::meshgen::channel::MeshSizing::from_resolution(resolution, 1e-6),
        MeshMotionParams::default(),
    )
    .expect("mesh motion with remesher");
    let mut t_remesh = Vec::new();
    for _ in 0..3 {
        let up = remesh_motion
            .update_and_remesh(&x_iface, dt)
            .expect("remesh");
        t_remesh.push(up.timings.remesh);
    }

    // --- Stokes on the same (moved) mesh ---
    let stokes = Stokes::new(&mesh);
    let mut a = CscMatrix::zeros(stokes.pattern.clone());
    let mut solver = SparseSolver::signed_ldlt(stokes.signs(), Parallelism::Sequential);
    let mut t_asm = Vec::new();
    let mut t_fac = Vec::new();
    let mut t_sol = Vec::new();
    let mut rhs0 = vec![0.0; a.n()];
    for (i, v) in rhs0.iter_mut().enumerate().take(2 * stokes.n) {
        *v = ((i * 7919) % 13) as f64 - 6.0;
    }
    for _ in 0..reps {
        let t = Instant::now();
        stokes.assemble(&mesh, &coords, &mut a);
        t_asm.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        solver.factorize(&a).expect("Stokes factorisation");
        t_fac.push(t.elapsed().as_secs_f64());
        let mut rhs = rhs0.clone();
        let t = Instant::now();
        solver.solve_in_place(&a, &mut rhs).expect("Stokes solve");
        t_sol.push(t.elapsed().as_secs_f64());
    }
    let (u, asm, fac, sol) = (
        median(t_update),
        median(t_asm),
        median(t_fac),
        median(t_sol),
    );
    let stokes_total = asm + fac + sol;
    println!("| stage | median (ms) |");
    println!("|---|---|");
    println!(
        "| mesh mover setup (assemble + 2 Cholesky, once per reference mesh) | {:.2} |",
        1e3 * t_setup
    );
    println!(
        "| … of which extension assembly {:.2} ms, 2 Cholesky factorisations {:.2} ms | |",
        1e3 * t_setup_asm,
        1e3 * t_setup_fac
    );
    println!(
        "| mesh update (extension + quality + mesh velocity) | {:.2} |",
        1e3 * u
    );
    println!(
        "| … of which harmonic extension (2 back-substitutions) | {:.2} |",
        1e3 * median(t_ext)
    );
    println!("| … of which quality watch | {:.2} |", 1e3 * median(t_qual));
    println!("| Stokes assemble ({} dofs) | {:.2} |", a.n(), 1e3 * asm);
    println!("| Stokes signed LDLᵀ factorise | {:.2} |", 1e3 * fac);
    println!("| Stokes solve (+ refinement) | {:.2} |", 1e3 * sol);
    println!("| Stokes total | {:.2} |", 1e3 * stokes_total);
    println!(
        "| ratio update / Stokes | {:.1} % (goal < 10 %) |",
        100.0 * u / stokes_total
    );
    println!(
        "| ratio update / Stokes factor+solve only | {:.1} % |",
        100.0 * u / (fac + sol)
    );
    println!(
        "| one remesh (mesher + transfer + extension refactorisation) | {:.2} |",
        1e3 * median(t_remesh)
    );
}
