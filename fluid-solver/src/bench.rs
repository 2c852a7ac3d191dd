//! Stokes timing benchmark on the seed geometry (100 × 50 µm channel, 12 × 2 µm
//! capsule at 90°, meshes from `fem_kernel::meshgen`): set-up, assembly, the analysis
//! (ordering + symbolic, on a second thread during set-up and assembly unless told
//! otherwise), first factorisation, back-substitution, their wall time, and a
//! refactorisation on a moved mesh that reuses the symbolic analysis, sequential and
//! with two threads. Called by `benches/stokes.rs`.
//!
//! The peer, measured in the same run: DOLFINx P2–P1 + MUMPS on the same meshes
//! (written as Gmsh files, read by `dolfinx.io.gmsh`), through
//! `benches/peers/dolfinx_stokes.py` when a DOLFINx venv is found ([`peer_python`];
//! set-up in `benches/peers/README.md`). No number of an earlier day is printed.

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
    /// Solver set-up (sparsity pattern, scatter map, boundary tables), s.
    pub setup: f64,
    /// Matrix + rhs assembly, s.
    pub assemble: f64,
    /// Ordering + symbolic analysis, s: on a second thread during set-up and assembly
    /// when `background_analysis`, else within `factor`.
    pub analysis: f64,
    /// First factorisation on the solving thread (waiting for the background analysis,
    /// or the analysis itself, + numeric), s.
    pub factor: f64,
    /// Back-substitution incl. iterative refinement, s.
    pub solve: f64,
    /// Wall time from the solver's construction to the solution, s: set-up + assemble +
    /// factor + solve, the analysis overlapped when in the background.
    pub total: f64,
    /// Whether the analysis ran in the background
    /// ([`FluidSolverOptions::analyse_in_background`]).
    pub background_analysis: bool,
    /// Numeric refactorisation reusing the symbolic part (moved mesh), s.
    pub refactor: f64,
    /// Numeric refactorisation with `Parallelism::Rayon(2)`, s.
    pub refactor_parallel: f64,
    /// Process CPU time (user + system, /proc/self/stat, 10 ms ticks) of set-up +
    /// assemble + factor + solve, s: less sensitive than wall time to other jobs on
    /// the machine (NaN where /proc is unavailable).
    pub cpu_total: f64,
    /// Stored entries of the LDLᵀ factor.
    pub factor_nnz: usize,
    /// Pivots the signed LDLᵀ regularised (0: the factors are exact).
    pub regularized_pivots: usize,
    /// Refinement steps of the checked solve.
    pub refinement_steps: usize,
    /// DOLFINx + MUMPS on the same mesh in the same run, if the peer ran.
    pub dolfinx: Option<PeerRow>,
}

/// One DOLFINx row (medians, s): what `benches/peers/dolfinx_stokes.py` prints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeerRow {
    /// Unknowns of the peer's P2–P1 space (equal to ekfsi's on the same mesh).
    pub unknowns: usize,
    /// Function space, forms and boundary dofs (mesh reading excluded).
    pub setup: f64,
    /// Matrix + vector assembly with the boundary conditions.
    pub assemble: f64,
    /// MUMPS analysis + factorisation + solve.
    pub solve: f64,
    /// setup + assemble + solve.
    pub total: f64,
}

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
    seed_mesh_with(&MeshSizing::from_resolution(resolution, 1e-6), false)
}

/// [`seed_mesh`] with a given sizing, mirror-symmetric about the centreline or not.
pub fn seed_mesh_with(
    sizing: &MeshSizing,
    symmetric: bool,
) -> Result<(fem_kernel::mesh::TriMesh, Vec<usize>), String> {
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
        sizing,
        symmetric,
    )
    .map_err(|e| e.to_string())?;
    Ok((m.fluid, m.interface.fluid_nodes))
}

/// Steady Stokes on a seed mesh (no electrics), seed water.
pub fn seed_stokes_solver_on(
    mesh: fem_kernel::mesh::TriMesh,
    interface_nodes: Vec<usize>,
) -> Result<FluidSolver, String> {
    seed_stokes_solver_with(mesh, interface_nodes, FluidSolverOptions::default())
}

/// [`seed_stokes_solver_on`] with given solver options.
pub fn seed_stokes_solver_with(
    mesh: fem_kernel::mesh::TriMesh,
    interface_nodes: Vec<usize>,
    options: FluidSolverOptions,
) -> Result<FluidSolver, String> {
    FluidSolver::new(
        mesh,
        interface_nodes,
        FluidParams::seed_water(),
        FluidEffects::default(),
        FlowBoundaryConditions::seed_channel(),
        None,
        options,
    )
    .map_err(|e| e.to_string())
}

/// Build the seed Stokes problem at `resolution`.
pub fn seed_stokes_solver(resolution: f64) -> Result<FluidSolver, String> {
    let (m, i) = seed_mesh(resolution)?;
    seed_stokes_solver_on(m, i)
}

/// The Python of the DOLFINx venv: `$EKFSI_DOLFINX_VENV/bin/python`, else
/// `fluid-solver/benches/peers/.venv/bin/python`; None when it does not exist.
pub fn peer_python() -> Option<std::path::PathBuf> {
    let venv = std::env::var_os("EKFSI_DOLFINX_VENV")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/peers/.venv")
        });
    let py = venv.join("bin/python");
    py.exists().then_some(py)
}

/// The number after `"key":` in one JSON line of the peer script.
fn json_number(line: &str, key: &str) -> Option<f64> {
    let pat = format!("\"{key}\":");
    let rest = &line[line.find(&pat)? + pat.len()..];
    let end = rest.find([',', '}']).unwrap_or(rest.len());
    rest[..end].trim().parse().ok()
}

/// Run the DOLFINx peer on `meshes` (each written as a Gmsh 4.1 file in a temporary
/// folder), `repeats` solves each; one row per mesh. One process, one thread.
pub fn dolfinx_peer(
    python: &std::path::Path,
    meshes: &[fem_kernel::mesh::TriMesh],
    repeats: usize,
) -> Result<Vec<PeerRow>, String> {
    let dir = std::env::temp_dir().join(format!("ekfsi-stokes-peer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut paths = Vec::new();
    for (k, m) in meshes.iter().enumerate() {
        let p = dir.join(format!("seed_{k}.msh"));
        std::fs::write(&p, fem_kernel::gmsh::write_msh(m))
            .map_err(|e| format!("{}: {e}", p.display()))?;
        paths.push(p);
    }
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/peers/dolfinx_stokes.py");
    let out = std::process::Command::new(python)
        .arg(&script)
        .arg("--repeats")
        .arg(repeats.max(1).to_string())
        .args(&paths)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    let _ = std::fs::remove_dir_all(&dir);
    if !out.status.success() {
        return Err(format!(
            "DOLFINx peer failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<PeerRow> = text
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| -> Option<PeerRow> {
            Some(PeerRow {
                unknowns: json_number(l, "unknowns")? as usize,
                setup: json_number(l, "setup")?,
                assemble: json_number(l, "assemble")?,
                solve: json_number(l, "solve")?,
                total: json_number(l, "total")?,
            })
        })
        .collect::<Option<_>>()
        .ok_or("DOLFINx peer printed a line without setup/assemble/solve/total")?;
    if rows.len() != meshes.len() {
        return Err(format!(
            "DOLFINx peer returned {} rows for {} meshes",
            rows.len(),
            meshes.len()
        ));
    }
    Ok(rows)
}

/// Run the benchmark: `repeats` fresh solvers per resolution (medians); `pairing` sets
/// [`FluidSolverOptions::pair_constrained_pressures`], `background` its
/// `analyse_in_background`; with `peer` the DOLFINx script runs on the same meshes
/// afterwards.
pub fn stokes_benchmark(
    resolutions: &[f64],
    repeats: usize,
    pairing: bool,
    background: bool,
    peer: Option<&std::path::Path>,
) -> Result<Vec<StokesBenchRow>, String> {
    let options = FluidSolverOptions {
        pair_constrained_pressures: pairing,
        analyse_in_background: background,
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut meshes = Vec::new();
    for &res in resolutions {
        let (mut setup, mut asm, mut ana, mut fac, mut sol, mut wall) =
            (vec![], vec![], vec![], vec![], vec![], vec![]);
        let (mut refac, mut refac_par) = (vec![], vec![]);
        let mut unknowns = 0;
        let mut cpu = Vec::new();
        let (mut factor_nnz, mut regularized, mut steps) = (0, 0, 0);
        meshes.push(seed_mesh(res)?.0);
        for _ in 0..repeats.max(1) {
            let (mesh, iface) = seed_mesh(res)?;
            let cpu0 = process_cpu_seconds();
            let start = std::time::Instant::now();
            let mut s = seed_stokes_solver_with(mesh, iface, options.clone())?;
            setup.push(start.elapsed().as_secs_f64());
            unknowns = s.dofs().n_dofs();
            let n_if = s.interface_nodes().len();
            let v = vec![[1e-4, 0.0]; n_if];
            let t0 = s.timings();
            s.solve_flow(1e-4, &v).map_err(|e| e.to_string())?;
            wall.push(start.elapsed().as_secs_f64());
            let t1 = s.timings();
            let l1 = s.stokes_solver_timings();
            cpu.push(process_cpu_seconds() - cpu0);
            asm.push(t1.assembly - t0.assembly);
            ana.push(l1.symbolic);
            fac.push(t1.factorization - t0.factorization);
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
            let ls = s.stokes_solver();
            factor_nnz = ls.footprint().factor_nnz;
            regularized = ls.regularized_pivots().len();
            steps = s.stokes_solver().last_solve_report().refinement_steps;
            // the same refactorisation with two threads
            let fixed = s.constrained_dofs().to_vec();
            let mut par = crate::stokes::taylor_hood_solver(
                s.mesh(),
                &s.dofs(),
                &fixed,
                pairing,
                fem_kernel::linsolve::Parallelism::Rayon(2),
            );
            use fem_kernel::linsolve::LinearSolver;
            par.factorize(s.system_matrix())
                .map_err(|e| e.to_string())?;
            let t = std::time::Instant::now();
            par.factorize(s.system_matrix())
                .map_err(|e| e.to_string())?;
            refac_par.push(t.elapsed().as_secs_f64());
        }
        rows.push(StokesBenchRow {
            resolution: res,
            unknowns,
            setup: median(setup),
            assemble: median(asm),
            analysis: median(ana),
            factor: median(fac),
            solve: median(sol),
            total: median(wall),
            background_analysis: background,
            refactor: median(refac),
            refactor_parallel: median(refac_par),
            cpu_total: median(cpu),
            factor_nnz,
            regularized_pivots: regularized,
            refinement_steps: steps,
            dolfinx: None,
        });
    }
    if let Some(py) = peer {
        for (row, p) in rows.iter_mut().zip(dolfinx_peer(py, &meshes, repeats)?) {
            row.dolfinx = Some(p);
        }
    }
    Ok(rows)
}

/// Least-squares exponent `b` of `t ≈ c · nᵇ` over the rows (needs ≥ 2 rows).
pub fn growth_exponent(points: &[(usize, f64)]) -> f64 {
    let m = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), &(n, t)| {
        (a + (n as f64).ln(), b + t.ln())
    });
    let (mx, my) = (sx / m, sy / m);
    let (num, den) = points.iter().fold((0.0, 0.0), |(a, b), &(n, t)| {
        let dx = (n as f64).ln() - mx;
        (a + dx * (t.ln() - my), b + dx * dx)
    });
    num / den
}

/// The benchmark as a printable table: ekfsi's phases, the DOLFINx columns when the peer
/// ran, and the observed growth exponents of ekfsi's phases against the unknowns.
pub fn stokes_benchmark_table(rows: &[StokesBenchRow]) -> String {
    let mut s = String::from(
        "| unknowns | set-up s | assemble s | analysis s (ordering + symbolic) | factor s (wait or analysis, + numeric) | solve s | total s (wall) | refactor s (1 thread / 2) | CPU s of total | L entries | regularised pivots | refinement steps | DOLFINx set-up / assemble / solve s | DOLFINx total s | speed-up (total) |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let (dparts, dx, sp) = match r.dolfinx {
            Some(d) => (
                format!("{:.3} / {:.3} / {:.3}", d.setup, d.assemble, d.solve),
                format!("{:.3}", d.total),
                format!("{:.2}×", d.total / r.total),
            ),
            None => ("–".into(), "–".into(), "–".into()),
        };
        s.push_str(&format!(
            "| {} | {:.3} | {:.3} | {:.3}{} | {:.3} | {:.4} | {:.3} | {:.3} / {:.3} | {:.2} | {} | {} | {} | {} | {} | {} |\n",
            r.unknowns,
            r.setup,
            r.assemble,
            r.analysis,
            if r.background_analysis {
                " (2nd thread)"
            } else {
                ""
            },
            r.factor,
            r.solve,
            r.total,
            r.refactor,
            r.refactor_parallel,
            r.cpu_total,
            r.factor_nnz,
            r.regularized_pivots,
            r.refinement_steps,
            dparts,
            dx,
            sp
        ));
    }
    if rows.len() >= 2 {
        let e = |f: &dyn Fn(&StokesBenchRow) -> f64| {
            growth_exponent(&rows.iter().map(|r| (r.unknowns, f(r))).collect::<Vec<_>>())
        };
        s.push_str(&format!(
            "\nobserved exponent b of t ∝ nᵇ: set-up {:.2}, assemble {:.2}, analysis {:.2}, factor {:.2}, solve {:.2}, total {:.2}, refactor {:.2}, L entries {:.2}",
            e(&|r| r.setup),
            e(&|r| r.assemble),
            e(&|r| r.analysis),
            e(&|r| r.factor),
            e(&|r| r.solve),
            e(&|r| r.total),
            e(&|r| r.refactor),
            e(&|r| r.factor_nnz as f64),
        ));
        if rows.iter().all(|r| r.dolfinx.is_some()) {
            s.push_str(&format!(
                ", DOLFINx total {:.2}",
                e(&|r| r.dolfinx.map_or(f64::NAN, |d| d.total))
            ));
        }
        s.push('\n');
    }
    s
}
