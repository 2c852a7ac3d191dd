//! Electric potential φ: P2 Laplace ∇²φ = 0 on the current fluid mesh (seed eqs. 1–4),
//! Dirichlet values (V) on named parts, insulating (n·∇φ = 0) elsewhere; E = −∇φ.
//!
//! Coordinates are nondimensional inside (length a); φ stays in volts, so a
//! gradient computed here in V per unit a is divided by a to give V/m.

use fem_kernel::element::{edge_p2_derivs, p2_jacobian, p2_ref_grads, P2_REF_NODES};
use fem_kernel::linsolve::{LinearSolver, Parallelism};
use fem_kernel::mesh::{TriMesh, EDGE_CORNERS};
use fem_kernel::scalar::ScalarProblem;

use crate::error::FluidError;
use crate::params::ElectricBoundaryConditions;

/// Physical gradients of the six P2 basis functions at reference point `xi` of an
/// element with node coordinates `coords`.
pub fn p2_grads_at(coords: &[[f64; 2]; 6], xi: [f64; 2]) -> [[f64; 2]; 6] {
    let rd = p2_ref_grads(xi);
    let j = p2_jacobian(coords, &rd);
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let inv = 1.0 / det;
    std::array::from_fn(|i| {
        let d = rd[i];
        [
            inv * (j[1][1] * d[0] - j[0][1] * d[1]),
            inv * (-j[1][0] * d[0] + j[0][0] * d[1]),
        ]
    })
}

/// Reference coordinates of the point at parameter `s ∈ [0,1]` along local edge `k`
/// (from corner `EDGE_CORNERS[k].0` to `.1`).
pub fn edge_reference_point(local_edge: usize, s: f64) -> [f64; 2] {
    let (a, b) = EDGE_CORNERS[local_edge];
    let (pa, pb) = (P2_REF_NODES[a], P2_REF_NODES[b]);
    [(1.0 - s) * pa[0] + s * pb[0], (1.0 - s) * pa[1] + s * pb[1]]
}

/// The potential problem on one mesh topology, over the kernel's
/// [`fem_kernel::scalar::ScalarProblem`] (P2 Laplace, Cholesky with the
/// symbolic factorisation kept for the topology's life).
pub struct PotentialSolver {
    problem: ScalarProblem,
    bc: ElectricBoundaryConditions,
    /// Nodal potential, V.
    pub phi: Vec<f64>,
}

fn scalar_err(e: fem_kernel::scalar::ScalarError) -> FluidError {
    FluidError::InvalidMesh(format!("potential problem: {e}"))
}

impl PotentialSolver {
    /// Set up for a mesh and boundary conditions. Errors when a named part is
    /// missing or no part carries a potential (φ would be undetermined).
    pub fn new(
        mesh: &TriMesh,
        bc: &ElectricBoundaryConditions,
        par: Parallelism,
    ) -> Result<Self, FluidError> {
        let mut s = PotentialSolver {
            problem: ScalarProblem::new(mesh, 2, par),
            bc: bc.clone(),
            phi: vec![0.0; mesh.n_nodes()],
        };
        s.set_boundary(mesh, bc)?;
        Ok(s)
    }

    /// Replace the Dirichlet data (e.g. a new outlet potential φ0 = E·L).
    pub fn set_boundary(
        &mut self,
        mesh: &TriMesh,
        bc: &ElectricBoundaryConditions,
    ) -> Result<(), FluidError> {
        if bc.fixed.is_empty() {
            return Err(FluidError::InvalidParameter {
                field: "electric_bc.fixed",
                message:
                    "no part carries a potential; give at least one (e.g. inlet 0 V, outlet φ0)"
                        .into(),
            });
        }
        for (name, v) in &bc.fixed {
            if !v.is_finite() {
                return Err(FluidError::InvalidParameter {
                    field: "electric_bc.fixed",
                    message: format!("potential on part '{name}' is {v}"),
                });
            }
            mesh.require_part(name).map_err(FluidError::InvalidMesh)?;
        }
        self.bc = bc.clone();
        Ok(())
    }

    /// Assemble on `coords` (nondimensional, same topology as at construction) and solve.
    pub fn solve(&mut self, mesh: &TriMesh, coords: &[[f64; 2]]) -> Result<(), FluidError> {
        self.problem
            .assemble_diffusion(coords, |_, _| 1.0, |_, _| 0.0)
            .map_err(scalar_err)?;
        self.problem
            .dirichlet
            .fixed
            .iter_mut()
            .for_each(|f| *f = false);
        for (name, v) in &self.bc.fixed {
            self.problem
                .dirichlet
                .set_part(mesh, coords, name, |_| *v)
                .map_err(scalar_err)?;
        }
        let phi = self.problem.solve().map_err(scalar_err)?;
        if phi.iter().any(|v| !v.is_finite()) {
            return Err(FluidError::NonFinite { field: "potential" });
        }
        self.phi.copy_from_slice(phi);
        Ok(())
    }

    /// Accumulated linear-solver timings.
    pub fn timings(&self) -> fem_kernel::linsolve::SolveTimings {
        self.problem.solver().timings()
    }
}

/// Tangential potential gradient (I − nn)∇φ at every node of `part`, from the
/// derivative of the quadratic trace of φ along each edge, averaged over the
/// edges of that part meeting at a vertex. Returned in V per unit of the
/// coordinates given. Output: `(node, gradient)` sorted by node.
pub fn tangential_gradient_on_part(
    mesh: &TriMesh,
    coords: &[[f64; 2]],
    phi: &[f64],
    part: usize,
) -> Vec<(usize, [f64; 2])> {
    let mut acc: std::collections::BTreeMap<usize, ([f64; 2], usize)> = Default::default();
    for e in mesh.part_edges(part) {
        let x = [coords[e.nodes[0]], coords[e.nodes[1]], coords[e.nodes[2]]];
        let ph = [phi[e.nodes[0]], phi[e.nodes[1]], phi[e.nodes[2]]];
        for (slot, s) in [(0usize, 0.0), (1, 1.0), (2, 0.5)] {
            let d = edge_p2_derivs(s);
            let mut t = [0.0; 2];
            let mut dphi = 0.0;
            for k in 0..3 {
                t[0] += d[k] * x[k][0];
                t[1] += d[k] * x[k][1];
                dphi += d[k] * ph[k];
            }
            let len2 = t[0] * t[0] + t[1] * t[1];
            // (dφ/ds)/|x'|² · x' = (dφ/dl) t̂
            let g = [dphi * t[0] / len2, dphi * t[1] / len2];
            let ent = acc.entry(e.nodes[slot]).or_insert(([0.0; 2], 0));
            ent.0[0] += g[0];
            ent.0[1] += g[1];
            ent.1 += 1;
        }
    }
    acc.into_iter()
        .map(|(k, (g, c))| (k, [g[0] / c as f64, g[1] / c as f64]))
        .collect()
}

/// Nodal ∇φ recovered by averaging the element gradients at each node over the
/// elements sharing it (V per unit of the coordinates given).
pub fn recovered_gradient(mesh: &TriMesh, coords: &[[f64; 2]], phi: &[f64]) -> Vec<[f64; 2]> {
    let n = mesh.n_nodes();
    let mut g = vec![[0.0; 2]; n];
    let mut cnt = vec![0u32; n];
    for el in &mesh.elements {
        let c: [[f64; 2]; 6] = std::array::from_fn(|i| coords[el[i]]);
        for (a, &xi) in P2_REF_NODES.iter().enumerate() {
            let dn = p2_grads_at(&c, xi);
            let mut gx = [0.0; 2];
            for i in 0..6 {
                gx[0] += phi[el[i]] * dn[i][0];
                gx[1] += phi[el[i]] * dn[i][1];
            }
            g[el[a]][0] += gx[0];
            g[el[a]][1] += gx[1];
            cnt[el[a]] += 1;
        }
    }
    for (v, c) in g.iter_mut().zip(&cnt) {
        if *c > 0 {
            v[0] /= *c as f64;
            v[1] /= *c as f64;
        }
    }
    g
}
