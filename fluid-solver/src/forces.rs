//! Forces exerted BY the fluid ON the particle, per interface node (N/m, per unit depth).
//!
//! * hydrodynamic: variationally consistent nodal forces, minus the residual of
//!   the fluid momentum weak form at the interface velocity dofs computed with the
//!   unconstrained operator (includes pressure, viscous and inertial parts);
//! * electric: the Maxwell stress σ_E = ε(EE − ½|E|²I) contracted with the normal
//!   pointing out of the particle, integrated against the P2 edge traces,
//!   `F_k = ∫_Γ σ_E·n_p N_k ds`. Γ is insulating, so only the tangential part of
//!   E_h = −∇φ_h enters: σ_E·n_p = −½ε|E_t|² n_p (the weakly imposed E·n = 0 is
//!   enforced exactly in the traction).

use serde::{Deserialize, Serialize};

use fem_kernel::element::EdgeSample;
use fem_kernel::mesh::TriMesh;
use fem_kernel::quadrature::LineQuadrature;

use crate::potential::{edge_reference_point, p2_grads_at};

/// Nodal interface forces in the coupler's interface order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InterfaceForces {
    /// Current positions of the interface nodes, m.
    pub positions: Vec<[f64; 2]>,
    /// Hydrodynamic (pressure + viscous + inertial) nodal forces, N/m.
    pub hydrodynamic: Vec<[f64; 2]>,
    /// Maxwell-stress (DEP) nodal forces, N/m (zeros when `dep` is off).
    pub electric: Vec<[f64; 2]>,
}

impl InterfaceForces {
    /// Hydrodynamic + electric, N/m per node.
    pub fn total(&self) -> Vec<[f64; 2]> {
        self.hydrodynamic
            .iter()
            .zip(&self.electric)
            .map(|(h, e)| [h[0] + e[0], h[1] + e[1]])
            .collect()
    }

    /// Flat `[x0, y0, x1, y1, …]` total forces (coupler layout), N/m.
    pub fn total_flat(&self) -> Vec<f64> {
        self.total().into_iter().flatten().collect()
    }

    fn sum(v: &[[f64; 2]]) -> [f64; 2] {
        v.iter().fold([0.0; 2], |a, f| [a[0] + f[0], a[1] + f[1]])
    }

    fn moment(&self, v: &[[f64; 2]], point: [f64; 2]) -> f64 {
        self.positions
            .iter()
            .zip(v)
            .map(|(x, f)| (x[0] - point[0]) * f[1] - (x[1] - point[1]) * f[0])
            .sum()
    }

    /// Net hydrodynamic force, N/m.
    pub fn net_hydrodynamic(&self) -> [f64; 2] {
        Self::sum(&self.hydrodynamic)
    }
    /// Net electric (Maxwell) force, N/m.
    pub fn net_electric(&self) -> [f64; 2] {
        Self::sum(&self.electric)
    }
    /// Net total force, N/m.
    pub fn net_force(&self) -> [f64; 2] {
        let (h, e) = (self.net_hydrodynamic(), self.net_electric());
        [h[0] + e[0], h[1] + e[1]]
    }
    /// Hydrodynamic torque about `point` (m), N m/m (counter-clockwise positive).
    pub fn hydrodynamic_torque(&self, point: [f64; 2]) -> f64 {
        self.moment(&self.hydrodynamic, point)
    }
    /// Electric torque about `point`, N m/m.
    pub fn electric_torque(&self, point: [f64; 2]) -> f64 {
        self.moment(&self.electric, point)
    }
    /// Total torque about `point`, N m/m.
    pub fn torque(&self, point: [f64; 2]) -> f64 {
        self.hydrodynamic_torque(point) + self.electric_torque(point)
    }
}

/// Maxwell nodal forces on the interface part, in SI (N/m).
///
/// `coords` nondimensional (length `a` m), `phi` in V; `slot[node]` maps a fluid
/// node to its interface index (usize::MAX elsewhere). Returns one force per slot.
pub(crate) fn maxwell_nodal_forces(
    mesh: &TriMesh,
    coords: &[[f64; 2]],
    phi: &[f64],
    interface_part: usize,
    slot: &[usize],
    n_iface: usize,
    permittivity: f64,
    a: f64,
) -> Vec<[f64; 2]> {
    let rule = LineQuadrature::gauss(5);
    let mut out = vec![[0.0; 2]; n_iface];
    for edge in mesh.part_edges(interface_part) {
        let el = &mesh.elements[edge.element];
        let c: [[f64; 2]; 6] = std::array::from_fn(|i| coords[el[i]]);
        let xs = [
            coords[edge.nodes[0]],
            coords[edge.nodes[1]],
            coords[edge.nodes[2]],
        ];
        let samp = EdgeSample::new(xs, &rule);
        for (q, &s) in rule.points.iter().enumerate() {
            let dn = p2_grads_at(&c, edge_reference_point(edge.local_edge, s));
            let mut e = [0.0; 2];
            for i in 0..6 {
                e[0] -= phi[el[i]] * dn[i][0] / a;
                e[1] -= phi[el[i]] * dn[i][1] / a;
            }
            // normal out of the particle = minus the fluid's outward normal
            let n = [-samp.normal[q][0], -samp.normal[q][1]];
            // Γ is insulating (seed eq. 4): E·n = 0 holds only weakly for φ_h, so the
            // discrete normal component (pure discretisation error) is removed and
            // σ_E·n = −½ε|E_t|² n.
            let en_h = e[0] * n[0] + e[1] * n[1];
            let e = [e[0] - en_h * n[0], e[1] - en_h * n[1]];
            let e2 = e[0] * e[0] + e[1] * e[1];
            let en = 0.0;
            let t = [
                permittivity * (en * e[0] - 0.5 * e2 * n[0]),
                permittivity * (en * e[1] - 0.5 * e2 * n[1]),
            ];
            let ds = samp.jxw[q] * a;
            for k in 0..3 {
                let sl = slot[edge.nodes[k]];
                if sl != usize::MAX {
                    out[sl][0] += t[0] * samp.n[q][k] * ds;
                    out[sl][1] += t[1] * samp.n[q][k] * ds;
                }
            }
        }
    }
    out
}
