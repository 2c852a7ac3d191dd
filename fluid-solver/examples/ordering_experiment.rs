//! Experiment: fill-reducing orderings for the Taylor–Hood Stokes matrix.
use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymmetricOrdering,
};
use faer::sparse::SymbolicSparseColMat;
use faer::{Par, Side};

fn main() {
    let res: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(11.9);
    let mut s = fluid_solver::bench::seed_stokes_solver(res).unwrap();
    let n_if = s.interface_nodes().len();
    s.solve_flow(1e-4, &vec![[1e-4, 0.0]; n_if]).unwrap();
    let a = s.system_matrix().clone();
    let n = a.n();
    let mesh = s.mesh().clone();
    let dofs = s.dofs();
    println!("n = {n}, nnz = {}", a.pattern().nnz());
    let signs: Vec<i8> = dofs.ldlt_signs();
    let relax_sets: [&[(usize, f64)]; 3] = [
        &[(4, 1.0), (16, 0.8), (48, 0.1), (usize::MAX, 0.05)],
        &[(8, 1.0), (32, 0.8), (96, 0.2), (usize::MAX, 0.1)],
        &[(16, 1.0), (64, 0.6), (256, 0.3), (usize::MAX, 0.15)],
    ];
    let relax_idx: usize = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(0);
    let run = |name: &str, ord: SymmetricOrdering<'_, usize>| {
        let t = Instant::now();
        let params = CholeskySymbolicParams {
            supernodal_params: faer::sparse::linalg::SymbolicSupernodalParams {
                relax: Some(relax_sets[relax_idx]),
            },
            ..Default::default()
        };
        let sym =
            factorize_symbolic_cholesky(a.as_faer().symbolic(), Side::Lower, ord, params).unwrap();
        let ts = t.elapsed().as_secs_f64();
        let mut l = vec![0.0; sym.len_val()];
        let mut buf =
            MemBuffer::new(sym.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()));
        let t = Instant::now();
        let reg = LdltRegularization {
            dynamic_regularization_signs: Some(&signs),
            dynamic_regularization_delta: 1e-12,
            dynamic_regularization_epsilon: 1e-16,
        };
        sym.factorize_numeric_ldlt::<f64>(
            &mut l,
            a.as_faer(),
            Side::Lower,
            reg,
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .unwrap();
        let tn = t.elapsed().as_secs_f64();
        println!(
            "{name:20} symbolic {ts:.3} s  numeric {tn:.3} s  L nnz {}",
            sym.len_val()
        );
        let par = Par::rayon(2);
        let mut buf =
            MemBuffer::new(sym.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()));
        let t = Instant::now();
        let reg = LdltRegularization {
            dynamic_regularization_signs: Some(&signs),
            dynamic_regularization_delta: 1e-12,
            dynamic_regularization_epsilon: 1e-16,
        };
        sym.factorize_numeric_ldlt::<f64>(
            &mut l,
            a.as_faer(),
            Side::Lower,
            reg,
            par,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .unwrap();
        println!(
            "{name:20} numeric rayon(2) {:.3} s",
            t.elapsed().as_secs_f64()
        );
    };
    if relax_idx == 0 {
        run("amd (dof graph)", SymmetricOrdering::Amd);
    }
    // node-graph AMD: one supervariable per node (vertex: ux, uy, p; edge node: ux, uy)
    let t = Instant::now();
    let nn = mesh.n_nodes();
    let mut cols: Vec<Vec<usize>> = vec![Vec::new(); nn];
    for el in &mesh.elements {
        for &i in el {
            for &j in el {
                if i != j {
                    cols[j].push(i);
                }
            }
        }
    }
    let mut cp = vec![0usize];
    let mut ri = Vec::new();
    for c in cols.iter_mut() {
        c.sort_unstable();
        c.dedup();
        ri.extend_from_slice(c);
        cp.push(ri.len());
    }
    let g = SymbolicSparseColMat::new_checked(nn, nn, cp, None, ri);
    let mut perm = vec![0usize; nn];
    let mut pinv = vec![0usize; nn];
    let mut buf = MemBuffer::new(faer::sparse::linalg::amd::order_scratch::<usize>(
        nn,
        g.compute_nnz(),
    ));
    faer::sparse::linalg::amd::order(
        &mut perm,
        &mut pinv,
        g.as_ref(),
        Default::default(),
        MemStack::new(&mut buf),
    )
    .unwrap();
    let mut fwd = Vec::with_capacity(n);
    for &k in &perm {
        fwd.push(dofs.velocity(k, 0));
        fwd.push(dofs.velocity(k, 1));
        if k < dofs.n_vertices {
            fwd.push(dofs.pressure(k));
        }
    }
    let mut inv = vec![0usize; n];
    for (i, &f) in fwd.iter().enumerate() {
        inv[f] = i;
    }
    println!("node-graph AMD ordering {:.3} s", t.elapsed().as_secs_f64());
    run(
        "amd (node graph)",
        SymmetricOrdering::Custom(PermRef::new_checked(&fwd, &inv, n)),
    );
    for leaf in [0usize; 0] {
        let t = Instant::now();
        let order = nd(&mesh.nodes, &cols, leaf);
        let mut fwd = Vec::with_capacity(n);
        for &k in &order {
            fwd.push(dofs.velocity(k, 0));
            fwd.push(dofs.velocity(k, 1));
            if k < dofs.n_vertices {
                fwd.push(dofs.pressure(k));
            }
        }
        let mut inv = vec![0usize; n];
        for (i, &f) in fwd.iter().enumerate() {
            inv[f] = i;
        }
        println!(
            "geometric ND leaf {leaf} ordering {:.3} s",
            t.elapsed().as_secs_f64()
        );
        run(
            "nd (node graph)",
            SymmetricOrdering::Custom(PermRef::new_checked(&fwd, &inv, n)),
        );
    }
}

fn nd(x: &[[f64; 2]], adj: &[Vec<usize>], leaf: usize) -> Vec<usize> {
    let n = x.len();
    let mut side = vec![0u8; n];
    let mut out = Vec::with_capacity(n);
    let all: Vec<usize> = (0..n).collect();
    rec(x, adj, all, leaf, &mut side, &mut out);
    out
}

fn rec(
    x: &[[f64; 2]],
    adj: &[Vec<usize>],
    set: Vec<usize>,
    leaf: usize,
    side: &mut [u8],
    out: &mut Vec<usize>,
) {
    if set.len() <= leaf {
        out.extend(set);
        return;
    }
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for &k in &set {
        for c in 0..2 {
            lo[c] = lo[c].min(x[k][c]);
            hi[c] = hi[c].max(x[k][c]);
        }
    }
    let c = if hi[0] - lo[0] >= hi[1] - lo[1] { 0 } else { 1 };
    let mut v: Vec<f64> = set.iter().map(|&k| x[k][c]).collect();
    let mid = v.len() / 2;
    v.select_nth_unstable_by(mid, |a, b| a.partial_cmp(b).unwrap());
    let m = v[mid];
    // mark: 1 = A, 2 = B
    for &k in &set {
        side[k] = if x[k][c] < m { 1 } else { 2 };
    }
    let mut a = Vec::new();
    let mut b = Vec::new();
    let mut sep = Vec::new();
    for &k in &set {
        if side[k] == 1 {
            if adj[k].iter().any(|&j| side[j] == 2) {
                sep.push(k);
            } else {
                a.push(k);
            }
        } else {
            b.push(k);
        }
    }
    for &k in &set {
        side[k] = 0;
    }
    if a.is_empty() || b.is_empty() {
        out.extend(set);
        return;
    }
    rec(x, adj, a, leaf, side, out);
    rec(x, adj, b, leaf, side, out);
    out.extend(sep);
}
