//! Synthetic participants: a linear model of the Dirichlet–Neumann coupling of a free-floating
//! particle in a viscous fluid (docs/architecture.md, "Coupling a free particle"), exact enough to show what each acceleration does
//! and cheap enough for tests, studies and benchmarks.
//!
//! Model, per unit depth, on `n` interface nodes of a circle of radius `a` (flat vectors of
//! length 2n, orthonormal modal basis Φ = 3 rigid modes + Fourier deformation modes):
//!
//! - solid: `M ẅ + K w = f`, `M = (m_total/n) I`, `K = Φ diag(k) Φᵀ` with `k = 0` on the rigid
//!   modes and `k_j = G0 (j² − 1)/(3n)` on deformation modes of wavenumber j ≥ 2 (the j = 0
//!   area mode is stiff: incompressibility), BDF1 in time: `v = (w − w_n)/dt`;
//! - fluid: `f = −C (v − u_slip)`, `C = Φ diag(c) Φᵀ + η Σ_k b_k b_kᵀ`, `c = R/n` on the
//!   translations (R = translational drag, N s/m²), a fraction of it on the rotation, and
//!   `C_def (1 + (j−2)/2)/n` on deformation modes; the random rank-4 term (η relative to
//!   `C_def/n`) couples the modes so that the fluid and solid bases differ; `u_slip` is a
//!   uniform electrophoretic slip (m/s).
//!
//! Plain Dirichlet–Neumann gain per mode: `c dt / (m + k dt²)`: `dt·R/M ≈ 43` on the
//! translations at dt = 1e-4 s with the seed's capsule (M = 2.3e-8 kg/m, R = 1e-2 N s/m²), and
//! `≈ C_def/(G0 dt) ≈ 2` on the first bending mode (G0 = 25 Pa, C_def = 5 μ).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use crate::acceleration::rigid_modes;
use crate::linalg::{axpy, dot, norm};
use crate::participant::{
    FluidParticipant, InterfaceMotion, MeshMoveReport, ParticipantError, SolidParticipant,
};

/// Parameters of the free-floating-body model (SI, per unit depth).
#[derive(Clone, Debug, PartialEq)]
pub struct FreeFloatingParams {
    /// Interface nodes.
    pub n_nodes: usize,
    /// Particle radius, m.
    pub radius: f64,
    /// Particle mass per unit depth, kg/m.
    pub mass: f64,
    /// Translational drag coefficient, N s/m².
    pub translational_drag: f64,
    /// Rotational-mode drag relative to the translational one (dimensionless).
    pub rotational_drag_ratio: f64,
    /// Viscous damping of the first deformation mode, N s/m² (≈ 5 μ).
    pub deformation_damping: f64,
    /// Shear modulus G0, Pa.
    pub shear_modulus: f64,
    /// Strength of the random mode-coupling part of the drag, relative to `deformation_damping`.
    pub mode_coupling: f64,
    /// Electrophoretic slip velocity imposed by the fluid, m/s.
    pub slip_velocity: [f64; 2],
    /// Seed of the mode-coupling vectors.
    pub seed: u64,
}

impl FreeFloatingParams {
    /// The seed's capsule (the numbers of docs/architecture.md, "Coupling a free particle") with `n_nodes` interface nodes.
    pub fn seed_capsule(n_nodes: usize) -> Self {
        Self {
            n_nodes,
            radius: 1e-6,
            mass: 2.3e-8,
            translational_drag: 1e-2,
            rotational_drag_ratio: 0.5,
            deformation_damping: 5e-3,
            shear_modulus: 25.0,
            mode_coupling: 0.2,
            slip_velocity: [3.54e-4, 0.0],
            seed: 2026,
        }
    }
}

/// The assembled model (dense, 2n × 2n).
#[derive(Clone, Debug)]
pub struct FreeFloatingModel {
    /// Parameters.
    pub params: FreeFloatingParams,
    /// Reference interface coordinates, m, flat.
    pub coords: Vec<f64>,
    /// Orthonormal modal basis (columns).
    pub basis: Vec<Vec<f64>>,
    /// Modal stiffness, N/m² (per unit depth, per orthonormal mode).
    pub stiffness: Vec<f64>,
    /// Node mass, kg/m.
    pub node_mass: f64,
    /// Fluid drag matrix C, row-major 2n × 2n, N s/m².
    pub drag: Vec<f64>,
    /// Number of rigid modes at the start of `basis` (3).
    pub n_rigid: usize,
}

fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E3779B97F4A7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

impl FreeFloatingModel {
    /// Assembles the model.
    pub fn new(params: FreeFloatingParams) -> Self {
        let n = params.n_nodes.max(4);
        let dim = 2 * n;
        let a = params.radius;
        let theta: Vec<f64> = (0..n)
            .map(|k| 2.0 * std::f64::consts::PI * k as f64 / n as f64)
            .collect();
        let coords: Vec<f64> = theta
            .iter()
            .flat_map(|t| [a * t.cos(), a * t.sin()])
            .collect();
        let mut basis: Vec<Vec<f64>> = rigid_modes(&coords).into_iter().collect();
        let mut wavenumber: Vec<i64> = vec![-1, -1, -1];
        let try_add = |basis: &mut Vec<Vec<f64>>, mut v: Vec<f64>| -> bool {
            let v0 = norm(&v);
            for _ in 0..2 {
                for b in basis.iter() {
                    let c = dot(b, &v);
                    axpy(-c, b, &mut v);
                }
            }
            let vn = norm(&v);
            if vn > 1e-8 * v0 {
                v.iter_mut().for_each(|x| *x /= vn);
                basis.push(v);
                true
            } else {
                false
            }
        };
        let mut j = 0usize;
        while basis.len() < dim && j <= n {
            for kind in 0..4 {
                let v: Vec<f64> = theta
                    .iter()
                    .flat_map(|&t| {
                        let (nx, ny) = (t.cos(), t.sin());
                        let s = if kind % 2 == 0 {
                            (j as f64 * t).cos()
                        } else {
                            (j as f64 * t).sin()
                        };
                        if kind < 2 {
                            [s * nx, s * ny]
                        } else {
                            [-s * ny, s * nx]
                        }
                    })
                    .collect();
                if basis.len() < dim && try_add(&mut basis, v) {
                    wavenumber.push(j as i64);
                }
            }
            j += 1;
        }
        for e in 0..dim {
            if basis.len() >= dim {
                break;
            }
            let mut v = vec![0.0; dim];
            v[e] = 1.0;
            if try_add(&mut basis, v) {
                wavenumber.push(n as i64);
            }
        }
        let g0 = params.shear_modulus;
        let nn = n as f64;
        let stiffness: Vec<f64> = wavenumber
            .iter()
            .map(|&j| match j {
                -1 => 0.0,
                0 => 100.0 * g0 / nn,
                1 => g0 / nn,
                j => g0 * ((j * j - 1) as f64) / 3.0 / nn,
            })
            .collect();
        let r = params.translational_drag / nn;
        let cdef = params.deformation_damping / nn;
        let modal_drag: Vec<f64> = wavenumber
            .iter()
            .enumerate()
            .map(|(i, &j)| match (i, j) {
                (0, _) | (1, _) => r,
                (2, _) => params.rotational_drag_ratio * r,
                (_, j) => cdef * (1.0 + 0.5 * ((j - 2).max(0) as f64)),
            })
            .collect();
        let mut drag = vec![0.0; dim * dim];
        for (m, phi) in basis.iter().enumerate() {
            for p in 0..dim {
                let s = modal_drag[m] * phi[p];
                for q in 0..dim {
                    drag[p * dim + q] += s * phi[q];
                }
            }
        }
        let mut state = params.seed;
        let eta = params.mode_coupling * cdef;
        for _ in 0..4 {
            let mut b: Vec<f64> = (0..dim).map(|_| splitmix(&mut state)).collect();
            let bn = norm(&b);
            b.iter_mut().for_each(|x| *x /= bn);
            for p in 0..dim {
                for q in 0..dim {
                    drag[p * dim + q] += eta * b[p] * b[q];
                }
            }
        }
        let node_mass = params.mass / nn;
        Self {
            params,
            coords,
            basis,
            stiffness,
            node_mass,
            drag,
            n_rigid: 3,
        }
    }

    /// Flat interface length 2n.
    pub fn dim(&self) -> usize {
        self.coords.len()
    }

    /// Plain DN gain `c dt/(m + k dt²)` of each modal direction, for reporting.
    pub fn modal_gains(&self, dt: f64) -> Vec<f64> {
        self.basis
            .iter()
            .zip(&self.stiffness)
            .map(|(phi, k)| {
                let cphi = self.apply_drag(phi);
                dot(phi, &cphi) * dt / (self.node_mass + k * dt * dt)
            })
            .collect()
    }

    /// `C v`.
    pub fn apply_drag(&self, v: &[f64]) -> Vec<f64> {
        let dim = self.dim();
        (0..dim)
            .map(|p| dot(&self.drag[p * dim..(p + 1) * dim], v))
            .collect()
    }

    /// Fluid forces for an interface velocity: `f = −C (v − u_slip)`, N/m.
    pub fn fluid_forces(&self, velocity: &[f64]) -> Vec<f64> {
        let rel: Vec<f64> = velocity
            .iter()
            .enumerate()
            .map(|(i, v)| v - self.params.slip_velocity[i % 2])
            .collect();
        self.apply_drag(&rel).into_iter().map(|x| -x).collect()
    }

    /// Solid BDF1 step: `(M/dt² + K) w = f + M (v_n/dt + w_n/dt²)`; returns (w, v).
    pub fn solid_step(
        &self,
        dt: f64,
        forces: &[f64],
        w_n: &[f64],
        v_n: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let m = self.node_mass;
        let rhs: Vec<f64> = (0..self.dim())
            .map(|i| forces[i] + m * (v_n[i] / dt + w_n[i] / (dt * dt)))
            .collect();
        let mut w = vec![0.0; self.dim()];
        for (phi, k) in self.basis.iter().zip(&self.stiffness) {
            let c = dot(phi, &rhs) / (m / (dt * dt) + k);
            axpy(c, phi, &mut w);
        }
        let v: Vec<f64> = w.iter().zip(w_n).map(|(a, b)| (a - b) / dt).collect();
        (w, v)
    }

    /// Solid BDF1 step with the Robin–Neumann interface condition: the diagonal interface
    /// damping `damping` (N s/m per entry) acting on the solid's own velocity
    /// `v = (w − w_n)/dt`, plus the Robin force `robin` (N/m):
    /// `(M/dt² + K + D/dt) w = f + robin + D w_n/dt + M (v_n/dt + w_n/dt²)`; returns (w, v).
    pub fn solid_step_robin(
        &self,
        dt: f64,
        forces: &[f64],
        robin: &[f64],
        damping: &[f64],
        w_n: &[f64],
        v_n: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let dim = self.dim();
        let m = self.node_mass;
        let mut a = vec![0.0; dim * dim];
        for (phi, k) in self.basis.iter().zip(&self.stiffness) {
            for p in 0..dim {
                for q in 0..dim {
                    a[p * dim + q] += k * phi[p] * phi[q];
                }
            }
        }
        for p in 0..dim {
            a[p * dim + p] += m / (dt * dt) + damping[p] / dt;
        }
        let mut w: Vec<f64> = (0..dim)
            .map(|i| {
                forces[i]
                    + robin[i]
                    + damping[i] * w_n[i] / dt
                    + m * (v_n[i] / dt + w_n[i] / (dt * dt))
            })
            .collect();
        dense_solve(&mut a, &mut w, dim);
        let v: Vec<f64> = w.iter().zip(w_n).map(|(a, b)| (a - b) / dt).collect();
        (w, v)
    }

    /// The monolithic (exactly coupled) BDF1 step, for verification:
    /// `(M/dt² + K + C/dt) w = C (u_slip + w_n/dt) + M (v_n/dt + w_n/dt²)`.
    pub fn monolithic_step(&self, dt: f64, w_n: &[f64], v_n: &[f64]) -> Vec<f64> {
        let dim = self.dim();
        let m = self.node_mass;
        let mut a = vec![0.0; dim * dim];
        for p in 0..dim {
            for q in 0..dim {
                a[p * dim + q] = self.drag[p * dim + q] / dt;
            }
            a[p * dim + p] += m / (dt * dt);
        }
        for (phi, k) in self.basis.iter().zip(&self.stiffness) {
            for p in 0..dim {
                for q in 0..dim {
                    a[p * dim + q] += k * phi[p] * phi[q];
                }
            }
        }
        let shifted: Vec<f64> = (0..dim)
            .map(|i| self.params.slip_velocity[i % 2] + w_n[i] / dt)
            .collect();
        let cs = self.apply_drag(&shifted);
        let mut b: Vec<f64> = (0..dim)
            .map(|i| cs[i] + m * (v_n[i] / dt + w_n[i] / (dt * dt)))
            .collect();
        dense_solve(&mut a, &mut b, dim);
        b
    }
}

/// Gaussian elimination with partial pivoting (small dense systems only).
fn dense_solve(a: &mut [f64], b: &mut [f64], n: usize) {
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap();
        if p != k {
            for c in 0..n {
                a.swap(k * n + c, p * n + c);
            }
            b.swap(k, p);
        }
        let piv = a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] / piv;
            if f != 0.0 {
                for c in k..n {
                    a[i * n + c] -= f * a[k * n + c];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = b[k];
        for c in k + 1..n {
            s -= a[k * n + c] * b[c];
        }
        b[k] = s / a[k * n + k];
    }
}

/// Fluid side of the synthetic model (stateless Stokes-like drag).
pub struct SyntheticFluid {
    model: Arc<FreeFloatingModel>,
    mesh_moves: Arc<AtomicUsize>,
}

impl SyntheticFluid {
    /// Fluid participant of `model`.
    pub fn new(model: Arc<FreeFloatingModel>) -> Self {
        Self {
            model,
            mesh_moves: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Counter of mesh-mover hook calls (shared handle: still readable after the participant
    /// moved to its thread).
    pub fn mesh_move_counter(&self) -> Arc<AtomicUsize> {
        self.mesh_moves.clone()
    }
}

impl FluidParticipant for SyntheticFluid {
    fn interface_len(&self) -> usize {
        self.model.dim()
    }
    fn begin_window(&mut self, _time: f64, _dt: f64) -> Result<(), ParticipantError> {
        Ok(())
    }
    fn restore(&mut self) -> Result<(), ParticipantError> {
        Ok(())
    }
    fn move_mesh(&mut self, _dt: f64, d: &[f64]) -> Result<MeshMoveReport, ParticipantError> {
        if d.len() != self.model.dim() {
            return Err(ParticipantError(format!(
                "interface displacement has {} entries, expected {}",
                d.len(),
                self.model.dim()
            )));
        }
        self.mesh_moves.fetch_add(1, Ordering::Relaxed);
        Ok(MeshMoveReport::default())
    }
    fn solve_flow(
        &mut self,
        _dt: f64,
        motion: &InterfaceMotion,
    ) -> Result<Vec<f64>, ParticipantError> {
        Ok(self.model.fluid_forces(&motion.velocity))
    }
    fn accept_window(&mut self) -> Result<(), ParticipantError> {
        Ok(())
    }
}

/// Solid side of the synthetic model (BDF1 mass–spring in the modal basis).
pub struct SyntheticSolid {
    model: Arc<FreeFloatingModel>,
    w_n: Vec<f64>,
    v_n: Vec<f64>,
    last: Option<(Vec<f64>, Vec<f64>)>,
    /// Robin–Neumann interface damping, N s/m per entry (empty: not set).
    damping: Vec<f64>,
}

impl SyntheticSolid {
    /// Solid participant of `model`, at rest.
    pub fn new(model: Arc<FreeFloatingModel>) -> Self {
        let d = model.dim();
        Self {
            model,
            w_n: vec![0.0; d],
            v_n: vec![0.0; d],
            last: None,
            damping: Vec::new(),
        }
    }
}

impl SolidParticipant for SyntheticSolid {
    fn interface_len(&self) -> usize {
        self.model.dim()
    }
    fn reference_interface_coords(&self) -> Vec<f64> {
        self.model.coords.clone()
    }
    fn interface_velocity(&self, dt: f64, d: &[f64]) -> Result<Vec<f64>, ParticipantError> {
        if d.len() != self.model.dim() {
            return Err(ParticipantError(format!(
                "interface displacement has {} entries, expected {}",
                d.len(),
                self.model.dim()
            )));
        }
        Ok(d.iter().zip(&self.w_n).map(|(a, b)| (a - b) / dt).collect())
    }
    fn begin_window(&mut self, _time: f64, _dt: f64) -> Result<(), ParticipantError> {
        self.last = None;
        Ok(())
    }
    fn restore(&mut self) -> Result<(), ParticipantError> {
        self.last = None;
        Ok(())
    }
    fn solve(&mut self, dt: f64, forces: &[f64]) -> Result<InterfaceMotion, ParticipantError> {
        if forces.len() != self.model.dim() {
            return Err(ParticipantError(format!(
                "interface forces have {} entries, expected {}",
                forces.len(),
                self.model.dim()
            )));
        }
        let (w, v) = self.model.solid_step(dt, forces, &self.w_n, &self.v_n);
        self.last = Some((w.clone(), v.clone()));
        Ok(InterfaceMotion {
            displacement: w,
            velocity: v,
        })
    }
    fn set_interface_damping(&mut self, damping: &[f64]) -> Result<(), ParticipantError> {
        if damping.len() != self.model.dim() {
            return Err(ParticipantError(format!(
                "interface damping has {} entries, expected {}",
                damping.len(),
                self.model.dim()
            )));
        }
        self.damping = damping.to_vec();
        Ok(())
    }
    fn solve_robin(
        &mut self,
        dt: f64,
        forces: &[f64],
        robin_forces: &[f64],
    ) -> Result<InterfaceMotion, ParticipantError> {
        let d = self.model.dim();
        if forces.len() != d || robin_forces.len() != d || self.damping.len() != d {
            return Err(ParticipantError(format!(
                "Robin solve: forces {}, Robin forces {}, damping {} entries, expected {d} each \
                 (set_interface_damping first)",
                forces.len(),
                robin_forces.len(),
                self.damping.len()
            )));
        }
        let (w, v) = self.model.solid_step_robin(
            dt,
            forces,
            robin_forces,
            &self.damping,
            &self.w_n,
            &self.v_n,
        );
        self.last = Some((w.clone(), v.clone()));
        Ok(InterfaceMotion {
            displacement: w,
            velocity: v,
        })
    }
    fn accept_window(&mut self) -> Result<(), ParticipantError> {
        let (w, v) = self.last.take().ok_or_else(|| {
            ParticipantError("accept_window before any solve in the window".into())
        })?;
        self.w_n = w;
        self.v_n = v;
        Ok(())
    }
}

/// A random dense linear fixed point `x = A x + b` with prescribed spectrum (for tests):
/// `A = Q diag(eigenvalues) Q⁻¹` with Q a random well-conditioned matrix (near-orthogonal
/// perturbation of the identity when `non_normality` is small).
pub struct LinearFixedPoint {
    /// Row-major n × n.
    pub a: Vec<f64>,
    /// Right-hand side.
    pub b: Vec<f64>,
    /// Dimension.
    pub n: usize,
}

impl LinearFixedPoint {
    /// Symmetric `A = Q diag(λ) Qᵀ` with Q orthogonal (random, from Gram–Schmidt).
    pub fn symmetric(eigenvalues: &[f64], seed: u64) -> Self {
        let n = eigenvalues.len();
        let mut state = seed;
        let mut q: Vec<Vec<f64>> = Vec::new();
        while q.len() < n {
            let mut v: Vec<f64> = (0..n).map(|_| splitmix(&mut state)).collect();
            for _ in 0..2 {
                for u in &q {
                    let c = dot(u, &v);
                    axpy(-c, u, &mut v);
                }
            }
            let vn = norm(&v);
            if vn > 1e-6 {
                v.iter_mut().for_each(|x| *x /= vn);
                q.push(v);
            }
        }
        let mut a = vec![0.0; n * n];
        for (k, u) in q.iter().enumerate() {
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] += eigenvalues[k] * u[i] * u[j];
                }
            }
        }
        let b: Vec<f64> = (0..n).map(|_| splitmix(&mut state)).collect();
        Self { a, b, n }
    }

    /// `A x + b`.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n)
            .map(|i| dot(&self.a[i * self.n..(i + 1) * self.n], x) + self.b[i])
            .collect()
    }

    /// The exact fixed point `(I − A)⁻¹ b`.
    pub fn solution(&self) -> Vec<f64> {
        let n = self.n;
        let mut m: Vec<f64> = (0..n * n)
            .map(|k| if k / n == k % n { 1.0 } else { 0.0 } - self.a[k])
            .collect();
        let mut b = self.b.clone();
        dense_solve(&mut m, &mut b, n);
        b
    }
}
