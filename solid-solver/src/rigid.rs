//! Rigid-body participant: 3 DOF (centroid displacement x, y and rotation θ) with
//! the same interface as the deformable solids.
//!
//! Mass `M = ρ ∫ dX` (kg/m), centroid `X_c`, polar moment `I = ρ ∫ |X − X_c|² dX`
//! (kg·m) are integrated over the reference P2 mesh. Interface nodal forces
//! `f_k` (N/m) give the resultant `F = Σ f_k + M g` and the torque about the
//! current centroid `T(θ) = Σ (R(θ) d_k) × f_k = cos θ Σ d_k × f_k − sin θ Σ d_k · f_k`
//! with `d_k = X_k − X_c`.
//!
//! Time integration ([`crate::kinematics`], the same integrators as the deformable solids):
//! `q = [x, y, θ]` is integrated with `a(q)`, `v(q)` of the chosen integrator; the torque is
//! evaluated at `θ_{n+1}`, so the step is a 3×3 Newton solve (exact in x, y, a
//! finite-difference column in θ) and a converged coupling step is fully implicit.
//!
//! Interface kinematics are node-wise: the interface velocity handed to the coupler is the
//! integrator's velocity of each interface node's displacement history (the same formula the
//! mesh mover applies to the fluid mesh nodes), not `v − ω × r` of the rigid state; the two
//! differ by O(Δt²) under rotation. So `interface_velocity` and `solve_step` agree exactly,
//! and the Robin damping acts on that same velocity. The whole-body `velocity()` and
//! `mean_velocity()` are those of the rigid state.
//!
//! With [`TimeIntegration::QuasiStatic`] (no inertia) a free rigid body is singular under a
//! Dirichlet–Neumann coupling; under Robin–Neumann the interface damping `C v` holds its
//! three modes and the step is well posed (`solve_step_robin` only).

use crate::config::SolidConfig;
use crate::kinematics::{History, TimeIntegration};
use crate::participant::{InterfaceKinematics, ParticleModel, SolidError};
use fem_kernel::element::P2Element;
use fem_kernel::mesh::TriMesh;
use nalgebra::{Matrix3, Vector3};
use tracing::debug;

pub(crate) mod state;

/// Accepted levels: the rigid coordinates `q = [x (m), y (m), θ (rad)]` and the interface
/// node displacements (m, flat, interface order), with their rates and past levels.
#[derive(Clone, Debug, Default, PartialEq)]
struct RigidState {
    time: f64,
    q: History,
    w: History,
}

/// A rigid particle (3 DOF).
pub struct RigidBody {
    mesh: TriMesh,
    interface_nodes: Vec<usize>,
    mass: f64,
    inertia: f64,
    reference_orientation: f64,
    area: f64,
    centroid_ref: [f64; 2],
    gravity: [f64; 2],
    integrator: TimeIntegration,
    accepted: RigidState,
    trial: RigidState,
    saved: RigidState,
    /// Robin–Neumann interface damping α (N s/m per unit depth) per interface node and
    /// component (empty: not set).
    damping: Vec<[f64; 2]>,
}

impl RigidBody {
    /// From the reference mesh (m), interface nodes (interface order) and a config
    /// (density, time integration, gravity are used; supports must be empty).
    pub fn new(
        mesh: TriMesh,
        interface_nodes: Vec<usize>,
        config: &SolidConfig,
    ) -> Result<Self, SolidError> {
        mesh.validate()
            .map_err(|e| SolidError::Config(format!("mesh: {e}")))?;
        if !config.supports.is_empty() {
            return Err(SolidError::Config(
                "supports: the rigid-body model is free-floating; remove the supports".into(),
            ));
        }
        if config.time_integration.is_dynamic()
            && !(config.density.is_finite() && config.density > 0.0)
        {
            return Err(SolidError::Config(format!(
                "density: the rigid body needs a positive density (kg/m³), got {}",
                config.density
            )));
        }
        for &k in &interface_nodes {
            if k >= mesh.n_nodes() {
                return Err(SolidError::Config(format!(
                    "interface_nodes: node {k} out of range ({} nodes)",
                    mesh.n_nodes()
                )));
            }
        }
        let mut el = P2Element::new(4);
        let (mut a, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for e in 0..mesh.n_elements() {
            el.reinit(&mesh.element_coords(e));
            for q in 0..el.n_q() {
                a += el.jxw[q];
                sx += el.jxw[q] * el.x[q][0];
                sy += el.jxw[q] * el.x[q][1];
            }
        }
        if !(a > 0.0) {
            return Err(SolidError::Config("mesh: zero or negative area".into()));
        }
        let c = [sx / a, sy / a];
        let (mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0);
        for e in 0..mesh.n_elements() {
            el.reinit(&mesh.element_coords(e));
            for q in 0..el.n_q() {
                let (dx, dy) = (el.x[q][0] - c[0], el.x[q][1] - c[1]);
                ixx += el.jxw[q] * dx * dx;
                iyy += el.jxw[q] * dy * dy;
                ixy += el.jxw[q] * dx * dy;
            }
        }
        let j = ixx + iyy;
        let reference_orientation = crate::participant::principal_axis_angle(ixx, iyy, ixy);
        let state = RigidState {
            time: 0.0,
            q: History::at_rest(3),
            w: History::at_rest(2 * interface_nodes.len()),
        };
        Ok(RigidBody {
            mesh,
            interface_nodes,
            reference_orientation,
            mass: config.density.max(0.0) * a,
            inertia: config.density.max(0.0) * j,
            area: a,
            centroid_ref: c,
            gravity: config.gravity,
            integrator: config.time_integration,
            accepted: state.clone(),
            trial: state.clone(),
            saved: state,
            damping: Vec::new(),
        })
    }

    /// Mass per unit depth (kg/m).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Polar moment of inertia about the centroid per unit depth (kg·m).
    pub fn moment_of_inertia(&self) -> f64 {
        self.inertia
    }

    /// Rotation angle θ (rad, counter-clockwise) of the current state.
    pub fn angle(&self) -> f64 {
        self.trial.q.u[2]
    }

    /// Resultant and the two torque sums `(F_x, F_y, Σ d×f, Σ d·f)` of interface nodal
    /// forces about the reference centroid (torque at θ: `cos θ Σ d×f − sin θ Σ d·f`).
    fn force_sums(&self, forces: &[[f64; 2]], what: &str) -> Result<[f64; 4], SolidError> {
        let mut s = [0.0; 4];
        for (&k, f) in self.interface_nodes.iter().zip(forces) {
            if !(f[0].is_finite() && f[1].is_finite()) {
                return Err(SolidError::NonFinite(format!("{what} at node {k}")));
            }
            let x = self.mesh.nodes[k];
            let d = [x[0] - self.centroid_ref[0], x[1] - self.centroid_ref[1]];
            s[0] += f[0];
            s[1] += f[1];
            s[2] += d[0] * f[1] - d[1] * f[0];
            s[3] += d[0] * f[0] + d[1] * f[1];
        }
        Ok(s)
    }

    /// The interface damping reduced to the rigid modes at rotation θ: `C = Tᵀ diag(α) T`
    /// with `T` the map from `[v_x, v_y, ω]` to the interface nodal velocities
    /// `(v_x − ω r_y, v_y + ω r_x)`, `r = R(θ)(X_k − X_c)` (units N s/m, N s, N s m).
    fn rigid_damping(&self, theta: f64) -> Matrix3<f64> {
        let (sn, cs) = theta.sin_cos();
        let mut c = Matrix3::zeros();
        for (&k, a) in self.interface_nodes.iter().zip(&self.damping) {
            let x = self.mesh.nodes[k];
            let d = [x[0] - self.centroid_ref[0], x[1] - self.centroid_ref[1]];
            let r = [cs * d[0] - sn * d[1], sn * d[0] + cs * d[1]];
            // rows of T for this node: x: [1, 0, −r_y], y: [0, 1, r_x]
            let tx = [1.0, 0.0, -r[1]];
            let ty = [0.0, 1.0, r[0]];
            for i in 0..3 {
                for j in 0..3 {
                    c[(i, j)] += a[0] * tx[i] * tx[j] + a[1] * ty[i] * ty[j];
                }
            }
        }
        c
    }

    /// One step: unknown `q_{n+1}` (3), residual
    /// `M a(q) − F(θ) − F_R(θ) + Σ_k T_k(θ)ᵀ α_k v_k(w_k(q))` with the integrator's
    /// `a(q)` and the node-wise interface velocity `v_k`; `f`, `fr` are the force sums of
    /// [`Self::force_sums`] (gravity included in `f`), `fr = 0` and no damping for the
    /// Dirichlet–Neumann step. Newton with the exact Jacobian in x, y (the residual is affine
    /// in them) and a finite-difference column in θ.
    fn solve_state(
        &self,
        dt: f64,
        f: [f64; 4],
        fr: [f64; 4],
        damped: bool,
    ) -> Result<RigidState, SolidError> {
        let mut n = self.accepted.clone();
        let torque = |s: &[f64; 4], th: f64| th.cos() * s[2] - th.sin() * s[3];
        if n.q.steps == 0 && self.integrator.needs_initial_acceleration() {
            // Initial state: its force is unknown to the solver, take the first step's
            // (a constant force is then integrated exactly) for a consistent a₀; the Robin
            // terms are not part of it.
            let t0 = torque(&f, n.q.u[2]);
            n.q.a = vec![f[0] / self.mass, f[1] / self.mass, t0 / self.inertia];
            let om = n.q.v[2];
            for (j, &k) in self.interface_nodes.iter().enumerate() {
                let r = self.arm(n.q.u[2], self.mesh.nodes[k]);
                n.w.a[2 * j] = n.q.a[0] - n.q.a[2] * r[1] - om * om * r[0];
                n.w.a[2 * j + 1] = n.q.a[1] + n.q.a[2] * r[0] - om * om * r[1];
            }
        }
        let m = [self.mass, self.mass, self.inertia];
        let qmap = self.integrator.step_map(dt, &n.q.as_ref());
        let wmap = self.integrator.step_map(dt, &n.w.as_ref());
        if !damped && qmap.da_du == 0.0 {
            return Err(SolidError::Config(
                "time_integration: a quasi-static free rigid body (no inertia) is singular under \
                 the Dirichlet–Neumann interface condition; use interface_condition = \
                 robin_neumann (its damping holds the rigid modes) or add solid inertia"
                    .into(),
            ));
        }
        let residual = |q: &[f64; 3]| -> [f64; 3] {
            let fe = [f[0], f[1], torque(&f, q[2])];
            let fre = [fr[0], fr[1], torque(&fr, q[2])];
            let mut r: [f64; 3] =
                std::array::from_fn(|i| m[i] * qmap.acceleration(i, q[i]) - fe[i] - fre[i]);
            if damped {
                for (j, (&k, a)) in self.interface_nodes.iter().zip(&self.damping).enumerate() {
                    let x = self.mesh.nodes[k];
                    let rr = self.arm(q[2], x);
                    let w = self.displacement_at(q, x);
                    let v = [wmap.velocity(2 * j, w[0]), wmap.velocity(2 * j + 1, w[1])];
                    let fd = [a[0] * v[0], a[1] * v[1]];
                    // Tᵀ: x row [1, 0, −r_y], y row [0, 1, r_x]
                    r[0] += fd[0];
                    r[1] += fd[1];
                    r[2] += -rr[1] * fd[0] + rr[0] * fd[1];
                }
            }
            r
        };
        let lg = (self.inertia / self.mass).sqrt();
        let lg = if lg.is_finite() && lg > 0.0 {
            lg
        } else {
            (self.area).sqrt()
        };
        // Predictor: constant-rate extrapolation.
        let mut q: [f64; 3] = std::array::from_fn(|i| n.q.u[i] + dt * n.q.v[i]);
        for it in 0..60 {
            let g = residual(&q);
            let c = if damped {
                self.rigid_damping(q[2])
            } else {
                Matrix3::zeros()
            };
            let mut jac = Matrix3::zeros();
            for i in 0..3 {
                for j in 0..2 {
                    jac[(i, j)] = c[(i, j)] * wmap.dv_du;
                }
                jac[(i, i)] += m[i] * qmap.da_du;
            }
            let h = 1e-7 * (1.0 + q[2].abs());
            let mut qh = q;
            qh[2] += h;
            let gh = residual(&qh);
            for i in 0..3 {
                jac[(i, 2)] = (gh[i] - g[i]) / h;
            }
            let mut step = solve3(&jac, [-g[0], -g[1], -g[2]]).ok_or_else(|| {
                SolidError::LinearSolve("singular rigid-body step Jacobian".into())
            })?;
            step[2] = step[2].clamp(-0.5, 0.5);
            for i in 0..3 {
                q[i] += step[i];
            }
            let size = ((step[0] / lg).powi(2) + (step[1] / lg).powi(2) + step[2].powi(2)).sqrt();
            if !size.is_finite() {
                break;
            }
            if size <= 1e-13 * (1.0 + (q[0].abs() + q[1].abs()) / lg + q[2].abs()) {
                debug!(iterations = it + 1, "rigid body step solved");
                let (v, a) = self.integrator.rates(dt, &n.q.as_ref(), &q);
                let w: Vec<f64> = self
                    .interface_nodes
                    .iter()
                    .flat_map(|&k| self.displacement_at(&q, self.mesh.nodes[k]))
                    .collect();
                let (vw, aw) = self.integrator.rates(dt, &n.w.as_ref(), &w);
                let mut st = n;
                st.time += dt;
                st.q.push(dt, q.to_vec(), v, a);
                st.w.push(dt, w, vw, aw);
                return Ok(st);
            }
        }
        Err(SolidError::NotConverged {
            iterations: 60,
            residual: f64::NAN,
            message: "rigid-body step (3×3 Newton); reduce dt or the interface damping".into(),
        })
    }

    /// `R(θ)(X − X_c)` (m).
    fn arm(&self, theta: f64, x_ref: [f64; 2]) -> [f64; 2] {
        let (s, c) = theta.sin_cos();
        let d = [
            x_ref[0] - self.centroid_ref[0],
            x_ref[1] - self.centroid_ref[1],
        ];
        [c * d[0] - s * d[1], s * d[0] + c * d[1]]
    }

    /// Displacement (m) of the material point `x_ref` at rigid coordinates `q`.
    fn displacement_at(&self, q: &[f64; 3], x_ref: [f64; 2]) -> [f64; 2] {
        let r = self.arm(q[2], x_ref);
        [
            self.centroid_ref[0] + q[0] + r[0] - x_ref[0],
            self.centroid_ref[1] + q[1] + r[1] - x_ref[1],
        ]
    }

    /// The interface motion of a solved state (node-wise kinematics).
    fn interface_motion(st: &RigidState) -> InterfaceKinematics {
        let pairs = |x: &[f64]| x.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        InterfaceKinematics {
            displacement: pairs(&st.w.u),
            velocity: pairs(&st.w.v),
        }
    }

    /// Displacement (m) and rigid-state velocity (m/s) of the material point `x_ref`.
    fn place(&self, st: &RigidState, x_ref: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let q = [st.q.u[0], st.q.u[1], st.q.u[2]];
        let rd = self.arm(q[2], x_ref);
        let v = [st.q.v[0] - st.q.v[2] * rd[1], st.q.v[1] + st.q.v[2] * rd[0]];
        (self.displacement_at(&q, x_ref), v)
    }
}

impl ParticleModel for RigidBody {
    fn model_name(&self) -> String {
        "rigid body".into()
    }
    fn interface_nodes(&self) -> &[usize] {
        &self.interface_nodes
    }
    fn reference_interface_coords(&self) -> Vec<[f64; 2]> {
        self.interface_nodes
            .iter()
            .map(|&k| self.mesh.nodes[k])
            .collect()
    }
    fn save_state(&mut self) {
        self.saved = self.accepted.clone();
    }
    fn restore_state(&mut self) {
        self.accepted = self.saved.clone();
    }
    fn solve_step(
        &mut self,
        dt: f64,
        interface_forces: &[[f64; 2]],
    ) -> Result<InterfaceKinematics, SolidError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SolidError::Config(format!(
                "dt: the time step must be positive and finite (s), got {dt}"
            )));
        }
        if interface_forces.len() != self.interface_nodes.len() {
            return Err(SolidError::Config(format!(
                "interface_forces: expected {} entries, got {}",
                self.interface_nodes.len(),
                interface_forces.len()
            )));
        }
        let mut f = self.force_sums(interface_forces, "interface force")?;
        f[0] += self.mass * self.gravity[0];
        f[1] += self.mass * self.gravity[1];
        let st = self.solve_state(dt, f, [0.0; 4], false)?;
        let m = Self::interface_motion(&st);
        self.trial = st;
        Ok(m)
    }
    fn set_interface_damping(&mut self, damping: &[[f64; 2]]) -> Result<(), SolidError> {
        crate::participant::check_damping(damping, self.interface_nodes.len())?;
        self.damping = damping.to_vec();
        Ok(())
    }
    fn solve_step_robin(
        &mut self,
        dt: f64,
        interface_forces: &[[f64; 2]],
        robin_forces: &[[f64; 2]],
    ) -> Result<InterfaceKinematics, SolidError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SolidError::Config(format!(
                "dt: the time step must be positive and finite (s), got {dt}"
            )));
        }
        let ni = self.interface_nodes.len();
        if interface_forces.len() != ni || robin_forces.len() != ni {
            return Err(SolidError::Config(format!(
                "interface_forces / robin_forces: expected {ni} entries each, got {} and {}",
                interface_forces.len(),
                robin_forces.len()
            )));
        }
        if self.damping.len() != ni {
            return Err(SolidError::Config(
                "robin_forces: the interface damping is not set; call set_interface_damping first"
                    .into(),
            ));
        }
        let mut f = self.force_sums(interface_forces, "interface force")?;
        f[0] += self.mass * self.gravity[0];
        f[1] += self.mass * self.gravity[1];
        let fr = self.force_sums(robin_forces, "Robin force")?;
        let st = self.solve_state(dt, f, fr, true)?;
        let m = Self::interface_motion(&st);
        self.trial = st;
        Ok(m)
    }
    fn interface_velocity(
        &self,
        dt: f64,
        interface_displacement: &[[f64; 2]],
    ) -> Result<Vec<[f64; 2]>, SolidError> {
        crate::participant::check_interface_input(
            dt,
            interface_displacement,
            self.interface_nodes.len(),
        )?;
        let w: Vec<f64> = interface_displacement.iter().flatten().copied().collect();
        let v = self.integrator.velocity(dt, &self.accepted.w.as_ref(), &w);
        Ok(v.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
    }
    fn time_integration(&self) -> TimeIntegration {
        self.integrator
    }
    fn accept_step(&mut self) {
        self.accepted = self.trial.clone();
    }
    fn export_state(&self) -> Option<crate::SolidModelState> {
        Some(state::export(self))
    }
    fn import_state(&mut self, s: crate::SolidModelState) -> Result<(), SolidError> {
        state::import(self, s)
    }
    fn time(&self) -> f64 {
        self.accepted.time
    }
    fn displacement(&self) -> Vec<[f64; 2]> {
        self.mesh
            .nodes
            .iter()
            .map(|&x| self.place(&self.trial, x).0)
            .collect()
    }
    fn velocity(&self) -> Vec<[f64; 2]> {
        self.mesh
            .nodes
            .iter()
            .map(|&x| self.place(&self.trial, x).1)
            .collect()
    }
    fn pressure(&self) -> Option<Vec<f64>> {
        None
    }
    fn area(&self) -> f64 {
        self.area
    }
    fn centroid(&self) -> [f64; 2] {
        [
            self.centroid_ref[0] + self.trial.q.u[0],
            self.centroid_ref[1] + self.trial.q.u[1],
        ]
    }
    fn mean_velocity(&self) -> [f64; 2] {
        [self.trial.q.v[0], self.trial.q.v[1]]
    }
    fn orientation(&self) -> f64 {
        let pi = std::f64::consts::PI;
        let mut th = (self.reference_orientation + self.trial.q.u[2]).rem_euclid(pi);
        if th > 0.5 * pi {
            th -= pi;
        }
        th
    }
}

/// Solves the 3×3 step system by LU with partial pivoting (`None` if the matrix is
/// singular or not finite, or the solution is not finite).
fn solve3(a: &Matrix3<f64>, b: [f64; 3]) -> Option<[f64; 3]> {
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    let x = a.lu().solve(&Vector3::from(b))?;
    x.iter().all(|v| v.is_finite()).then(|| x.into())
}
