//! Rigid-mode coarse-space correction for free-floating bodies.
//!
//! A particle with no support is held against its three rigid modes (two translations, one
//! rotation) only by its inertia, while the fluid resists them with viscous drag: the plain
//! Dirichlet–Neumann iteration has a gain of order `dt·R/M ≫ 1` on exactly those modes
//! (docs/architecture.md, "Coupling a free particle"). This acceleration treats them deliberately:
//!
//! - the coarse space `Φ` = the rigid modes of every 2D vector block (3 per block, about the
//!   current centroid, orthonormal), rebuilt each window from the interface coordinates;
//! - on the coarse coordinates `a = Φᵀ P x` a small multi-secant (Broyden-type) inverse
//!   Jacobian `G = G0 + (ΔX − G0 ΔR) ΔR⁺`, `G0 = −ω_c I`, learned from coarse differences of
//!   this **and past** windows (the rigid-mode response changes little from window to window),
//!   gives a Newton step `δa = −G a_r`;
//! - the remaining (deformation) part of the residual is relaxed with Aitken.
//!
//! Cost per iteration is O(n) with a q×q dense problem (q = 3 or 6), no n×m matrices.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::{
    decode_state, encode_state, Acceleration, AccelerationInfo, Preconditioner, PreconditionerKind,
    WindowContext,
};
use crate::error::CouplingError;
use crate::layout::BlockLayout;
use crate::linalg::{axpy, dot, norm, AppendOutcome, FilteredQr};

/// The three rigid modes of a set of 2D points `coords = [x0, y0, x1, y1, ...]` (m):
/// x-translation, y-translation and rotation about the centroid, orthonormalised
/// (Euclidean norm 1 over the flat vector).
pub fn rigid_modes(coords: &[f64]) -> [Vec<f64>; 3] {
    let n = coords.len() / 2;
    let (mut cx, mut cy) = (0.0, 0.0);
    for k in 0..n {
        cx += coords[2 * k];
        cy += coords[2 * k + 1];
    }
    cx /= n.max(1) as f64;
    cy /= n.max(1) as f64;
    let s = 1.0 / (n.max(1) as f64).sqrt();
    let mut tx = vec![0.0; 2 * n];
    let mut ty = vec![0.0; 2 * n];
    let mut rot = vec![0.0; 2 * n];
    for k in 0..n {
        tx[2 * k] = s;
        ty[2 * k + 1] = s;
        rot[2 * k] = -(coords[2 * k + 1] - cy);
        rot[2 * k + 1] = coords[2 * k] - cx;
    }
    // Rotation about the centroid is already orthogonal to both translations; normalise.
    let a = dot(&rot, &tx);
    axpy(-a, &tx, &mut rot);
    let b = dot(&rot, &ty);
    axpy(-b, &ty, &mut rot);
    let rn = norm(&rot);
    if rn > 0.0 {
        rot.iter_mut().for_each(|v| *v /= rn);
    }
    [tx, ty, rot]
}

/// Parameters of [`RigidModeCorrection`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RigidModeCorrectionConfig {
    /// Relaxation of coarse directions not yet learned (`ω_c`).
    pub coarse_relaxation: f64,
    /// Initial Aitken factor of the deformation part.
    pub initial_relaxation: f64,
    /// Cap on stored coarse difference pairs (kept across windows, oldest dropped).
    pub max_coarse_pairs: usize,
    /// Filter limit of the coarse least-squares problem.
    pub filter_limit: f64,
    /// Block scaling.
    pub preconditioner: PreconditionerKind,
}

impl Default for RigidModeCorrectionConfig {
    fn default() -> Self {
        Self {
            coarse_relaxation: 0.1,
            initial_relaxation: 0.5,
            max_coarse_pairs: 24,
            filter_limit: 1e-2,
            preconditioner: PreconditionerKind::ResidualSum,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Previous {
    coarse_x: Vec<f64>,
    coarse_r: Vec<f64>,
    fine_r: Vec<f64>,
}

/// Rigid-mode coarse-space Newton plus Aitken on the rest (see the module docs).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RigidModeCorrection {
    config: RigidModeCorrectionConfig,
    reference_coords: Vec<f64>,
    layout: Option<BlockLayout>,
    preconditioner: Preconditioner,
    basis: Vec<Vec<f64>>,
    pairs_dx: VecDeque<Vec<f64>>,
    pairs_dr: VecDeque<Vec<f64>>,
    previous: Option<Previous>,
    omega: f64,
}

impl RigidModeCorrection {
    /// `reference_coords`: interface node coordinates (m, flat `[x0, y0, ...]`) used for the
    /// rigid modes until a window context provides current ones.
    pub fn new(config: RigidModeCorrectionConfig, reference_coords: Vec<f64>) -> Self {
        let preconditioner = Preconditioner::new(config.preconditioner.clone());
        let omega = config.initial_relaxation;
        Self {
            config,
            reference_coords,
            layout: None,
            preconditioner,
            basis: Vec::new(),
            pairs_dx: VecDeque::new(),
            pairs_dr: VecDeque::new(),
            previous: None,
            omega,
        }
    }

    fn build_basis(&mut self, coords: &[f64]) {
        let Some(layout) = &self.layout else { return };
        self.basis.clear();
        for (b, block) in layout.blocks().iter().enumerate() {
            if !block.vector_2d || block.len != coords.len() {
                continue;
            }
            for mode in rigid_modes(coords) {
                let mut full = vec![0.0; layout.len()];
                full[layout.range(b)].copy_from_slice(&mode);
                self.basis.push(full);
            }
        }
    }

    /// Number of coarse directions (3 per 2D vector block).
    pub fn coarse_dimension(&self) -> usize {
        self.basis.len()
    }
}

impl Acceleration for RigidModeCorrection {
    fn name(&self) -> &'static str {
        "rigid-mode"
    }
    fn initialize(&mut self, layout: &BlockLayout) {
        self.preconditioner.initialize(layout);
        self.layout = Some(layout.clone());
        let coords = self.reference_coords.clone();
        self.build_basis(&coords);
        self.previous = None;
    }
    fn begin_window(&mut self, context: &WindowContext) {
        if let Some(c) = context.interface_coords {
            let c = c.to_vec();
            self.build_basis(&c);
        }
        self.previous = None;
    }
    fn accelerate(&mut self, x: &[f64], x_tilde: &[f64], x_next: &mut [f64]) -> AccelerationInfo {
        let layout = self
            .layout
            .clone()
            .expect("RigidModeCorrection::initialize must be called first");
        let r: Vec<f64> = x_tilde.iter().zip(x).map(|(a, b)| a - b).collect();
        let first = self.previous.is_none();
        self.preconditioner.observe(&layout, x_tilde, &r, first);
        let rs = self.preconditioner.scaled(&layout, &r);
        let xs = self.preconditioner.scaled(&layout, x);
        let coarse_r: Vec<f64> = self.basis.iter().map(|p| dot(p, &rs)).collect();
        let coarse_x: Vec<f64> = self.basis.iter().map(|p| dot(p, &xs)).collect();
        let mut fine_r = rs.clone();
        for (p, c) in self.basis.iter().zip(&coarse_r) {
            axpy(-c, p, &mut fine_r);
        }
        let mut filtered = 0;
        // Fine part: Aitken on the deformation residual.
        match &self.previous {
            None => {
                let mag = self.omega.abs().min(self.config.initial_relaxation);
                self.omega = self.omega.signum() * mag;
            }
            Some(prev) => {
                let dr: Vec<f64> = fine_r
                    .iter()
                    .zip(&prev.fine_r)
                    .map(|(a, b)| a - b)
                    .collect();
                let den = dot(&dr, &dr);
                if den > 0.0 {
                    let w = -self.omega * dot(&prev.fine_r, &dr) / den;
                    if w.is_finite() {
                        let mag = w.abs().clamp(1e-6, 10.0);
                        self.omega = if w < 0.0 { -mag } else { mag };
                    }
                }
                self.pairs_dx.push_back(
                    coarse_x
                        .iter()
                        .zip(&prev.coarse_x)
                        .map(|(a, b)| a - b)
                        .collect(),
                );
                self.pairs_dr.push_back(
                    coarse_r
                        .iter()
                        .zip(&prev.coarse_r)
                        .map(|(a, b)| a - b)
                        .collect(),
                );
                while self.pairs_dx.len() > self.config.max_coarse_pairs {
                    self.pairs_dx.pop_front();
                    self.pairs_dr.pop_front();
                    filtered += 1;
                }
            }
        }
        // Coarse part: δa = ω_c a_r − (ΔX + ω_c ΔR) β,  β = ΔR⁺ a_r (newest pairs first).
        let wc = self.config.coarse_relaxation;
        let mut delta_a: Vec<f64> = coarse_r.iter().map(|v| wc * v).collect();
        let mut qr = FilteredQr::new();
        let mut kept = Vec::new();
        for p in (0..self.pairs_dr.len()).rev() {
            if qr.append(p as u64, &self.pairs_dr[p], self.config.filter_limit)
                == AppendOutcome::Appended
            {
                kept.push(p);
            }
        }
        if !kept.is_empty() {
            let beta = qr.solve_least_squares(&coarse_r);
            for (b, &p) in beta.iter().zip(&kept) {
                for i in 0..delta_a.len() {
                    delta_a[i] -= b * (self.pairs_dx[p][i] + wc * self.pairs_dr[p][i]);
                }
            }
        }
        // Scaled update, then unscale.
        let mut step: Vec<f64> = fine_r.iter().map(|v| self.omega * v).collect();
        for (p, d) in self.basis.iter().zip(&delta_a) {
            axpy(*d, p, &mut step);
        }
        let weights = self.preconditioner.weights().to_vec();
        for b in 0..layout.n_blocks() {
            let inv = 1.0 / weights[b];
            for i in layout.range(b) {
                x_next[i] = x[i] + inv * step[i];
            }
        }
        self.previous = Some(Previous {
            coarse_x,
            coarse_r,
            fine_r,
        });
        AccelerationInfo {
            columns_used: kept.len(),
            columns_filtered: filtered,
            relaxation: Some(self.omega),
        }
    }
    fn converged_window(&mut self) {
        self.previous = None;
        self.preconditioner.window_completed();
    }
    fn discard_window(&mut self) {
        self.previous = None;
    }
    fn forget_earlier_windows(&mut self) -> usize {
        let dropped = self.pairs_dx.len();
        self.pairs_dx.clear();
        self.pairs_dr.clear();
        dropped
    }
    fn checkpoint(&self) -> Vec<u8> {
        encode_state(self)
    }
    fn restore_checkpoint(&mut self, bytes: &[u8]) -> Result<(), CouplingError> {
        *self = decode_state(bytes, "rigid-mode correction")?;
        Ok(())
    }
}
