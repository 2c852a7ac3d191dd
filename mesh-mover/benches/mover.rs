//! Benchmark: one mesh update vs one Stokes-sized solve on the same mesh.
//!
//! Goal (issue 5): one `MeshMotion::update` (window + harmonic extension
//! back-substitution + quality watch + BDF mesh velocity) costs < 10 % of one
//! Taylor–Hood Stokes solve on the same fluid mesh. The Stokes cost is the fluid
//! solver's own (`fluid_solver::FluidSolver`, steady Stokes, seed water): what it
//! does every time the mesh moves — refill the P2–P1 saddle-point matrix on the
//! moved mesh, refactorise it (symbolic analysis reused) and solve.
//!
//! Mesh: the seed's channel (100 µm × 50 µm) around the 12 µm × 2 µm capsule at
//! 90°, kernel mesher at resolution 4 and 8 (`MeshSizing::from_resolution`).
//! Prints the median of 7 repetitions.
//!
//! Run: `cargo bench -p mesh-mover --bench mover`.

use std::time::Instant;

use mesh_mover::{MeshMotion, MeshMotionParams};

#[path = "../tests/common/mod.rs"]
mod common;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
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

    // --- Stokes on the same (moved) mesh, by the fluid solver ---
    let mut fluid = fluid_solver::bench::seed_stokes_solver_on(mesh.clone(), iface.clone())
        .expect("fluid solver");
    let zero_velocity = vec![[0.0; 2]; mesh.nodes.len()];
    let interface_velocity = vec![[0.0; 2]; iface.len()];
    let mut t_asm = Vec::new();
    let mut t_fac = Vec::new();
    let mut t_sol = Vec::new();
    for r in 0..reps {
        // A slightly different moved mesh each time, so the operator is refilled
        // and refactorised as in a coupled run.
        let eps = 1e-12 * (r + 1) as f64;
        let moved: Vec<[f64; 2]> = coords.iter().map(|x| [x[0] + eps, x[1]]).collect();
        let before = fluid.timings();
        let t = Instant::now();
        fluid
            .set_mesh_motion(&moved, &zero_velocity)
            .expect("fluid mesh motion");
        fluid
            .solve_flow(1e-4, &interface_velocity)
            .expect("Stokes solve");
        let total = t.elapsed().as_secs_f64();
        let after = fluid.timings();
        let fac = after.factorization - before.factorization;
        let sol = after.solve - before.solve;
        t_fac.push(fac);
        t_sol.push(sol);
        t_asm.push(total - fac - sol);
    }
    let n_dofs = fluid.dofs().n_dofs();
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
    println!(
        "| Stokes assemble + boundary data ({n_dofs} dofs) | {:.2} |",
        1e3 * asm
    );
    println!("| Stokes refactorise (signed LDLᵀ) | {:.2} |", 1e3 * fac);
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
