//! Kernel benchmark: P2 Laplace on the seed geometry (100 × 50 µm channel minus
//! the 12 × 2 µm capsule at (−20 µm, 0), 60°) at ≈ 20k, 80k and 300k unknowns.
//!
//! Rows per size: mesh generation, pattern build (pattern + scatter map),
//! assembly refill (stiffness + load, in place), Dirichlet elimination, Cholesky
//! symbolic analysis, first numeric factorisation, refactorisation (same
//! pattern, new values), solve; and the memory of the factorisation: factor
//! values + indices + faer scratch from the solver's footprint, and the peak
//! resident-memory growth (VmHWM) of one factorise + solve measured in a child
//! process per factorisation kind and size. LU and signed-LDLᵀ rows on the same
//! matrix show what the other factorisations cost. Medians over `REPEATS`
//! (≥ 3) runs. Run: `cargo bench -p fem-kernel --bench kernel`.
//!
//! The Taylor–Hood Stokes rows belong to the fluid solver's benchmark.

use fem_kernel::linsolve::{LinearSolver, Parallelism, SparseSolver};
use fem_kernel::meshgen::{
    mesh_channel_with_particle, ChannelSpec, MeshSizing, ParticleShape, ParticleSpec,
};
use fem_kernel::scalar::{ScalarAssembler, ScalarDirichlet};
use std::time::Instant;

const REPEATS: usize = 3;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn time<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let r = f();
    (r, t.elapsed().as_secs_f64())
}

fn vm_hwm_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

struct Row {
    label: String,
    cols: Vec<String>,
}

fn seed_geometry() -> (ChannelSpec, ParticleSpec) {
    (
        ChannelSpec::centred(100e-6, 50e-6),
        ParticleSpec {
            shape: ParticleShape::Capsule {
                length: 12e-6,
                radius: 1e-6,
            },
            centre: [-20e-6, 0.0],
            angle: 60f64.to_radians(),
        },
    )
}

/// Child-process mode (`EKFSI_KERNEL_BENCH_CHILD=<kind>:<resolution>`): build the
/// Laplace system, then print the growth of VmHWM (peak resident memory, KiB)
/// caused by one symbolic + numeric factorisation of `kind`.
fn child(spec: &str) {
    let (kind, res) = spec.split_once(':').expect("kind:resolution");
    let res: f64 = res.parse().expect("resolution");
    let (channel, particle) = seed_geometry();
    let sizing = MeshSizing::from_resolution(res, particle.length_scale());
    let mesh = mesh_channel_with_particle(&channel, Some(&particle), &sizing, false)
        .expect("mesh")
        .fluid;
    let n = mesh.n_nodes();
    let mut asm = ScalarAssembler::new(&mesh, 4);
    let mut a = asm.new_matrix();
    asm.add_diffusion(&mesh.nodes, |_, _| 1.0, &mut a).unwrap();
    let mut dir = ScalarDirichlet::new(n);
    for part in ["inlet", "outlet", "wall_bottom", "wall_top"] {
        dir.set_part(&mesh, &mesh.nodes, part, |_| 0.0).unwrap();
    }
    let mut rhs = vec![1.0; n];
    a.apply_dirichlet(&dir.fixed, &dir.values, &mut rhs);
    drop(mesh);
    drop(asm);
    let mut s = match kind {
        "cholesky" => SparseSolver::cholesky(Parallelism::Sequential),
        "ldlt" => SparseSolver::signed_ldlt(vec![1; n], Parallelism::Sequential),
        _ => SparseSolver::lu(Parallelism::Sequential),
    };
    let before = vm_hwm_kib().unwrap_or(0);
    s.factorize(&a).unwrap();
    s.solve_in_place(&a, &mut rhs).unwrap();
    let after = vm_hwm_kib().unwrap_or(0);
    println!("HWM_DELTA_KIB {}", after.saturating_sub(before));
}

/// Peak-memory growth (MiB) of one factorisation, measured in a child process.
fn child_peak_mib(kind: &str, res: f64) -> Option<f64> {
    let exe = std::env::current_exe().ok()?;
    let out = std::process::Command::new(exe)
        .env("EKFSI_KERNEL_BENCH_CHILD", format!("{kind}:{res}"))
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with("HWM_DELTA_KIB"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn main() {
    if let Ok(spec) = std::env::var("EKFSI_KERNEL_BENCH_CHILD") {
        child(&spec);
        return;
    }
    // `cargo bench` passes `--bench`; an optional argument `quick` runs only the smallest size.
    let quick = std::env::args().any(|a| a == "quick");
    let (channel, particle) = seed_geometry();
    let resolutions: &[f64] = if quick { &[4.5] } else { &[4.5, 9.0, 18.0] };
    let mut header = vec!["".to_string()];
    let mut rows: Vec<Row> = Vec::new();
    let push = |rows: &mut Vec<Row>, label: &str, col: usize, v: String| {
        if let Some(r) = rows.iter_mut().find(|r| r.label == label) {
            if r.cols.len() <= col {
                r.cols.resize(col + 1, String::new());
            }
            r.cols[col] = v;
        } else {
            let mut cols = vec![String::new(); col + 1];
            cols[col] = v;
            rows.push(Row {
                label: label.to_string(),
                cols,
            });
        }
    };
    for (col, &res) in resolutions.iter().enumerate() {
        let sizing = MeshSizing::from_resolution(res, particle.length_scale());
        let mut t_mesh = Vec::new();
        let mut mesh = None;
        for _ in 0..REPEATS {
            let (m, t) =
                time(|| mesh_channel_with_particle(&channel, Some(&particle), &sizing, false));
            t_mesh.push(t);
            mesh = Some(m.expect("mesh generation").fluid);
        }
        let mesh = mesh.unwrap();
        let n = mesh.n_nodes();
        header.push(format!("{n} dofs"));
        push(&mut rows, "elements", col, format!("{}", mesh.n_elements()));
        push(
            &mut rows,
            "mesh generation [s]",
            col,
            format!("{:.4}", median(t_mesh)),
        );

        let mut t_pat = Vec::new();
        let mut asm = None;
        for _ in 0..REPEATS {
            let (a, t) = time(|| ScalarAssembler::new(&mesh, 4));
            t_pat.push(t);
            asm = Some(a);
        }
        let mut asm = asm.unwrap();
        push(
            &mut rows,
            "pattern + scatter build [s]",
            col,
            format!("{:.4}", median(t_pat)),
        );
        push(
            &mut rows,
            "matrix nnz",
            col,
            format!("{}", asm.pattern().nnz()),
        );

        let mut a = asm.new_matrix();
        let mut rhs = vec![0.0; n];
        let mut t_asm = Vec::new();
        for _ in 0..REPEATS {
            let ((), t) = time(|| {
                a.set_zero();
                rhs.iter_mut().for_each(|v| *v = 0.0);
                asm.add_diffusion(&mesh.nodes, |_, _| 1.0, &mut a).unwrap();
                asm.add_load(&mesh.nodes, |_, x| 1e10 * x[0].sin(), &mut rhs)
                    .unwrap();
            });
            t_asm.push(t);
        }
        push(
            &mut rows,
            "assembly refill (K + f) [s]",
            col,
            format!("{:.4}", median(t_asm)),
        );

        let mut dir = ScalarDirichlet::new(n);
        for part in ["inlet", "outlet", "wall_bottom", "wall_top"] {
            dir.set_part(&mesh, &mesh.nodes, part, |x| x[1] * 1e4)
                .unwrap();
        }
        let base = a.clone();
        let (_, t_dir) = time(|| a.apply_dirichlet(&dir.fixed, &dir.values, &mut rhs));
        push(
            &mut rows,
            "Dirichlet elimination [s]",
            col,
            format!("{:.4}", t_dir),
        );

        // Cholesky: symbolic + first numeric (fresh solver), refactor, solve.
        let mut sym = Vec::new();
        let mut first = Vec::new();
        let mut refac = Vec::new();
        let mut solve = Vec::new();
        let mut footprint = None;
        let hwm0 = vm_hwm_kib();
        for _ in 0..REPEATS {
            let mut s = SparseSolver::cholesky(Parallelism::Sequential);
            s.factorize(&a).unwrap();
            let t = s.timings();
            sym.push(t.symbolic);
            first.push(t.numeric);
            // Refactor with new values (scaled matrix) on the same pattern.
            let mut a2 = a.clone();
            a2.values.iter_mut().for_each(|v| *v *= 1.5);
            let ((), tr) = time(|| s.factorize(&a2).unwrap());
            refac.push(tr);
            let mut x = rhs.clone();
            let ((), ts) = time(|| s.solve_in_place(&a2, &mut x).unwrap());
            solve.push(ts);
            assert_eq!(s.timings().n_symbolic, 1);
            footprint = Some(s.footprint());
        }
        let hwm1 = vm_hwm_kib();
        let fp = footprint.unwrap();
        push(
            &mut rows,
            "Cholesky symbolic [s]",
            col,
            format!("{:.4}", median(sym)),
        );
        push(
            &mut rows,
            "Cholesky numeric, first [s]",
            col,
            format!("{:.4}", median(first)),
        );
        push(
            &mut rows,
            "Cholesky refactor [s]",
            col,
            format!("{:.4}", median(refac)),
        );
        push(
            &mut rows,
            "Cholesky solve [s]",
            col,
            format!("{:.4}", median(solve)),
        );
        push(
            &mut rows,
            "Cholesky L nnz",
            col,
            format!("{}", fp.factor_nnz),
        );
        push(
            &mut rows,
            "Cholesky memory: L values + scratch [MiB]",
            col,
            format!("{:.1}", fp.approx_bytes() as f64 / 1048576.0),
        );
        let _ = (hwm0, hwm1);
        for (kind, label) in [
            ("cholesky", "Cholesky peak memory, child VmHWM Δ [MiB]"),
            ("ldlt", "LDLᵀ peak memory, child VmHWM Δ [MiB]"),
            ("lu", "LU peak memory, child VmHWM Δ [MiB]"),
        ] {
            let v = child_peak_mib(kind, res).map_or("n/a".to_string(), |m| format!("{m:.0}"));
            push(&mut rows, label, col, v);
        }

        // Signed LDLᵀ on the same SPD matrix (all signs +1): the saddle-point path's cost.
        let mut ldlt_num = Vec::new();
        let mut ldlt_solve = Vec::new();
        for _ in 0..REPEATS {
            let mut s = SparseSolver::signed_ldlt(vec![1; n], Parallelism::Sequential);
            s.factorize(&a).unwrap();
            let ((), tr) = time(|| s.factorize(&a).unwrap());
            ldlt_num.push(tr);
            let mut x = rhs.clone();
            let ((), ts) = time(|| s.solve_in_place(&a, &mut x).unwrap());
            ldlt_solve.push(ts);
        }
        push(
            &mut rows,
            "signed LDLᵀ refactor [s]",
            col,
            format!("{:.4}", median(ldlt_num)),
        );
        push(
            &mut rows,
            "signed LDLᵀ solve + refinement [s]",
            col,
            format!("{:.4}", median(ldlt_solve)),
        );

        // LU (nonsymmetric path), fewer repeats at the largest size would still be < 2 min.
        let mut lu_first = Vec::new();
        let mut lu_refac = Vec::new();
        let mut lu_solve = Vec::new();
        let hwm2 = vm_hwm_kib();
        for _ in 0..REPEATS {
            let mut s = SparseSolver::lu(Parallelism::Sequential);
            s.factorize(&a).unwrap();
            let t = s.timings();
            lu_first.push(t.symbolic + t.numeric);
            let ((), tr) = time(|| s.factorize(&a).unwrap());
            lu_refac.push(tr);
            let mut x = rhs.clone();
            let ((), ts) = time(|| s.solve_in_place(&a, &mut x).unwrap());
            lu_solve.push(ts);
            let mut r = vec![0.0; n];
            a.mul_vec(&x, &mut r);
            let res: f64 = r
                .iter()
                .zip(&rhs)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
                / rhs.iter().map(|b| b * b).sum::<f64>().sqrt();
            assert!(res < 1e-10, "LU residual {res:e}");
        }
        let hwm3 = vm_hwm_kib();
        push(
            &mut rows,
            "LU symbolic + numeric, first [s]",
            col,
            format!("{:.4}", median(lu_first)),
        );
        push(
            &mut rows,
            "LU refactor [s]",
            col,
            format!("{:.4}", median(lu_refac)),
        );
        push(
            &mut rows,
            "LU solve [s]",
            col,
            format!("{:.4}", median(lu_solve)),
        );
        let _ = (hwm2, hwm3);
        drop(base);
    }
    println!("\nP2 Laplace on the seed channel-minus-capsule mesh, faer 0.24 sequential, medians of {REPEATS}");
    let w0 = rows
        .iter()
        .map(|r| r.label.chars().count())
        .max()
        .unwrap_or(10)
        .max(10);
    print!("{:<w0$}", header[0]);
    for h in &header[1..] {
        print!(" | {h:>16}");
    }
    println!();
    println!("{}", "-".repeat(w0 + 19 * (header.len() - 1)));
    for r in &rows {
        print!("{:<w0$}", r.label);
        for c in &r.cols {
            print!(" | {c:>16}");
        }
        println!();
    }
}
