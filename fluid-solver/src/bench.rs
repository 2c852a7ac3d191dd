//! Stokes timing benchmark on the seed geometry (100 × 50 µm channel, 12 × 2 µm
//! capsule at 90°, meshes from `fem_kernel::meshgen`): assembly, first
//! factorisation (symbolic + numeric), back-substitution, and a refactorisation on
//! a moved mesh that reuses the symbolic analysis, against DOLFINx + MUMPS on the
//! same machine (assemble + factor + solve: 0.23 / 0.87 / 3.92 s at ~21k / 84k /
//! 306k unknowns). Called by `benches/stokes.rs` and usable from `ekfsi bench`.
//!
//! Measured 14 Dec 2026 with one other job on the 2 cores (medians of 5), total =
//! set-up + assemble + factor + solve: 21.7k 0.090 s (2.6×), 84.7k 0.458 s (1.9×),
//! 306k 2.22 s (1.8×); refactorisation 0.028 / 0.161 / 0.87 s. On a quieter
//! machine (load ≈ 1.6, set-up not counted) assemble + factor + solve was
//! 0.076 / 0.380 / 1.55 s. The ≥ 3× goal is not met at 84k and 306k: the
//! numeric LDLᵀ (faer supernodal, AMD fill ≈ 40M entries at 306k) dominates;
//! the set-up is bounded by `PatternBuilder` (0.35 s at 306k).

use fem_kernel::meshgen::channel::{
    mesh_channel_with_particle, ChannelSpec, MeshSizing, ParticleShape, ParticleSpec,
};

use crate::params::{FlowBoundaryConditions, FluidEffects, FluidParams, FluidSolverOptions};
use crate::solver::FluidSolver;

/// One row of the table (seconds are medians over the repeats).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StokesBenchRow {
    /// Mesh resolution knob passed to `MeshSizing::from_resolution`.
    pub resolution: f64,
    /// Taylor–Hood unknowns (2·nodes + vertices).
    pub unknowns: usize,
    /// Solver set-up without the ordering (sparsity pattern, scatter map, boundary
    /// tables), s.
    pub setup: f64,
    /// Matrix + rhs assembly, s.
    pub assemble: f64,
    /// First factorisation incl. symbolic analysis, s.
    pub factor: f64,
    /// Back-substitution incl. iterative refinement, s.
    pub solve: f64,
    /// Numeric refactorisation reusing the symbolic part (moved mesh), s.
    pub refactor: f64,
    /// Process CPU time (user + system, /proc/self/stat, 10 ms ticks) of set-up +
    /// assemble + factor + solve, s: less sensitive than wall time to other jobs on
    /// the machine (NaN where /proc is unavailable).
    pub cpu_total: f64,
    /// DOLFINx + MUMPS reference (assemble + factor + solve), s, if known for this size.
    pub dolfinx: Option<f64>,
}

impl StokesBenchRow {
    /// Set-up + assemble + factor + solve, s.
    pub fn total(&self) -> f64 {
        self.setup + self.assemble + self.factor + self.solve
    }
}

/// DOLFINx + MUMPS on this machine, (unknowns, seconds).
pub const DOLFINX_MUMPS: [(usize, f64); 3] = [(21_000, 0.23), (84_000, 0.87), (306_000, 3.92)];

/// Mesh resolutions giving ≈ 21k, 84k, 306k Taylor–Hood unknowns on the seed geometry.
pub const RESOLUTIONS: [f64; 3] = [2.84, 6.2, 12.2];

/// User + system CPU seconds of this process (Linux /proc), NaN elsewhere.
pub fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // fields after the parenthesised command name; utime, stime are fields 14, 15
    let Some(rest) = stat.rsplit_once(')').map(|r| r.1) else {
        return f64::NAN;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    match (
        f.get(11).and_then(|v| v.parse::<f64>().ok()),
        f.get(12).and_then(|v| v.parse::<f64>().ok()),
    ) {
        (Some(u), Some(s)) => (u + s) / 100.0,
        _ => f64::NAN,
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// The seed fluid mesh (100 × 50 µm channel, 12 × 2 µm capsule at 90° centred at
/// (−20, 0) µm) at `resolution`, with its interface nodes.
pub fn seed_mesh(resolution: f64) -> Result<(fem_kernel::mesh::TriMesh, Vec<usize>), String> {
    let a = 1e-6;
    let particle = ParticleSpec {
        shape: ParticleShape::Capsule {
            length: 12.0 * a,
            radius: a,
        },
        centre: [-20.0 * a, 0.0],
        angle: std::f64::consts::FRAC_PI_2,
    };
    let m = mesh_channel_with_particle(
        &ChannelSpec::centred(100.0 * a, 50.0 * a),
        Some(&particle),
        &MeshSizing::from_resolution(resolution, a),
        false,
    )
    .map_err(|e| e.to_string())?;
    Ok((m.fluid, m.interface.fluid_nodes))
}

/// Steady Stokes on a seed mesh (no electrics), seed water.
pub fn seed_stokes_solver_on(
    mesh: fem_kernel::mesh::TriMesh,
    interface_nodes: Vec<usize>,
) -> Result<FluidSolver, String> {
    FluidSolver::new(
        mesh,
        interface_nodes,
        FluidParams::seed_water(),
        FluidEffects::default(),
        FlowBoundaryConditions::seed_channel(),
        None,
        FluidSolverOptions::default(),
    )
    .map_err(|e| e.to_string())
}

/// Build the seed Stokes problem at `resolution`.
pub fn seed_stokes_solver(resolution: f64) -> Result<FluidSolver, String> {
    let (m, i) = seed_mesh(resolution)?;
    seed_stokes_solver_on(m, i)
}

/// Run the benchmark: `repeats` fresh solvers per resolution (medians).
pub fn stokes_benchmark(
    resolutions: &[f64],
    repeats: usize,
) -> Result<Vec<StokesBenchRow>, String> {
    let mut rows = Vec::new();
    for &res in resolutions {
        let (mut setup, mut asm, mut fac, mut sol, mut refac) =
            (vec![], vec![], vec![], vec![], vec![]);
        let mut unknowns = 0;
        let mut cpu = Vec::new();
        for _ in 0..repeats.max(1) {
            let (mesh, iface) = seed_mesh(res)?;
            let cpu0 = process_cpu_seconds();
            let start = std::time::Instant::now();
            let mut s = seed_stokes_solver_on(mesh, iface)?;
            let t_new = start.elapsed().as_secs_f64();
            setup.push(t_new - s.stokes_solver_timings().symbolic);
            unknowns = s.dofs().n_dofs();
            let n_if = s.interface_nodes().len();
            let v = vec![[1e-4, 0.0]; n_if];
            let t0 = s.timings();
            s.solve_flow(1e-4, &v).map_err(|e| e.to_string())?;
            let t1 = s.timings();
            let l1 = s.stokes_solver_timings();
            cpu.push(process_cpu_seconds() - cpu0);
            asm.push(t1.assembly - t0.assembly);
            // ordering (done at set-up) + symbolic + numeric
            fac.push(l1.symbolic + l1.numeric);
            sol.push(t1.solve - t0.solve);
            // moved mesh (tiny rigid shift of the interior is enough to change values)
            let mut x = s.mesh().nodes.clone();
            for p in x.iter_mut() {
                p[0] *= 1.0 + 1e-9;
            }
            let w = vec![[0.0; 2]; x.len()];
            s.set_mesh_motion(&x, &w).map_err(|e| e.to_string())?;
            let l2 = s.stokes_solver_timings();
            s.solve_flow(1e-4, &v).map_err(|e| e.to_string())?;
            let l3 = s.stokes_solver_timings();
            if l3.n_symbolic != l2.n_symbolic {
                return Err("refactorisation redid the symbolic analysis".into());
            }
            refac.push(l3.numeric - l2.numeric);
        }
        let dolfinx = DOLFINX_MUMPS
            .iter()
            .find(|(n, _)| (*n as f64 / unknowns as f64 - 1.0).abs() < 0.25)
            .map(|r| r.1);
        rows.push(StokesBenchRow {
            resolution: res,
            unknowns,
            setup: median(setup),
            assemble: median(asm),
            factor: median(fac),
            solve: median(sol),
            refactor: median(refac),
            cpu_total: median(cpu),
            dolfinx,
        });
    }
    Ok(rows)
}

/// The benchmark as a printable table.
pub fn stokes_benchmark_table(rows: &[StokesBenchRow]) -> String {
    let mut s = String::from(
        "| unknowns | set-up s | assemble s | factor s (ordering+symbolic+numeric) | solve s | total s | refactor s (numeric only) | CPU s of total | DOLFINx+MUMPS s | speed-up (wall) | speed-up (CPU) |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let (dx, sp, spc) = match r.dolfinx {
            Some(d) => (
                format!("{d:.2}"),
                format!("{:.1}×", d / r.total()),
                format!("{:.1}×", d / r.cpu_total),
            ),
            None => ("–".into(), "–".into(), "–".into()),
        };
        s.push_str(&format!(
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} | {} | {} | {} |\n",
            r.unknowns,
            r.setup,
            r.assemble,
            r.factor,
            r.solve,
            r.total(),
            r.refactor,
            r.cpu_total,
            dx,
            sp,
            spc
        ));
    }
    s
}
