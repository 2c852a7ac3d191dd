//! [`MeshMotion`]: the particle-following window, the harmonic extension, the
//! mesh velocity, the quality watch and remeshing with field transfer, combined.
//!
//! One time step, as the coupler drives it:
//!
//! ```text
//!   for each coupling iteration:  update(interface positions xΓ, Δt) -> MeshUpdate
//!        s   = x_c(xΓ) − x_c(0)                      window offset (FollowParticle)
//!        dΓ  = xΓ − X̂Γ − (s − ŝ) eₓ                  interface displacement in the window frame
//!        d   = HarmonicExtension(dΓ)                 one back-substitution per component
//!        x   = X̂ + d + (s − ŝ) eₓ,   xΓ exactly as given
//!        quality(x) < threshold or inverted  ->  remesh at x, transfer, new reference
//!            (remesh failed / disabled and x inverted  ->  untangle x in place: move
//!             interior nodes, fem_kernel::quality::repair_curved_elements; else error)
//!        w   = BDF(x, xⁿ, xⁿ⁻¹)                      mesh velocity
//!   accept_step()                                    push x into the history
//! ```
//!
//! `X̂`, `ŝ` are the reference mesh and the window offset at which it was generated.
//! Units: positions m, velocities m/s, times s.

use fem_kernel::mesh::TriMesh;
use serde::{Deserialize, Serialize};

use crate::error::MeshMotionError;
use crate::harmonic::{ExtensionBoundary, ExtensionParams, HarmonicExtension};
use crate::history::{MeshVelocityScheme, PositionHistory};
use crate::transfer::NodalTransfer;
use crate::window::{enclosed_area_centroid, ChannelWindow, WindowMode};
use fem_kernel::quality::{mesh_quality_at, MeshQuality};

mod state;
pub use state::MeshMotionState;

/// Regenerates the fluid mesh of a channel window around a fixed interface loop.
///
/// The returned mesh must contain every point of `interface_loop` as a node with
/// **bit-identical** coordinates; the returned list gives those nodes in the same
/// (interface) order. Vertices and edge nodes alternate in `interface_loop` as in
/// the old mesh (the kernel's mesher keeps the P2 interface edges as they are).
pub trait FluidRemesher: Send {
    /// Mesh `window` minus the region enclosed by `interface_loop` (m, interface
    /// order, counter-clockwise about the particle). Parts: the ones the
    /// [`MeshMotion`] was configured with (walls, openings, interface).
    fn remesh(
        &mut self,
        window: &ChannelWindow,
        interface_loop: &[[f64; 2]],
    ) -> Result<(TriMesh, Vec<usize>), String>;
}

/// When to remesh: after every update, if an element is inverted, or the smallest
/// angle or relative `det J` falls below its threshold. A threshold above 3/4 of
/// the fresh reference mesh's own value is lowered to that 3/4, so that a new mesh
/// whose quality is limited by the interface itself is not regenerated every step.
/// A failed remesh is an error only when the moved mesh is inverted and cannot be
/// untangled in place (interior nodes moved to repair the folded elements, same
/// topology); otherwise it is logged, reported in [`MeshUpdate::fallback`], and the moved
/// (or untangled) mesh is used.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QualityPolicy {
    /// Remesh when the smallest corner angle of the moved mesh falls below this (degrees).
    pub min_angle_deg: f64,
    /// Remesh when the smallest relative `det J` (kernel quality; 1 = straight element)
    /// falls below this (dimensionless; an inverted element is always below).
    pub min_relative_det_j: f64,
    /// Remeshing enabled; when false a quality drop is only logged and an inverted
    /// mesh is an error.
    pub remesh: bool,
}

impl Default for QualityPolicy {
    fn default() -> Self {
        QualityPolicy {
            min_angle_deg: 12.0,
            min_relative_det_j: 0.2,
            remesh: true,
        }
    }
}

/// Names of the boundary parts of the fluid mesh the mover needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartNames {
    /// Straight horizontal walls (nodes slide in x).
    pub walls: Vec<String>,
    /// Openings (move rigidly with the window).
    pub openings: Vec<String>,
    /// The particle interface.
    pub interface: String,
}

impl Default for PartNames {
    fn default() -> Self {
        PartNames {
            walls: vec!["wall_bottom".into(), "wall_top".into()],
            openings: vec!["inlet".into(), "outlet".into()],
            interface: "interface".into(),
        }
    }
}

/// Everything a [`MeshMotion`] is configured with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshMotionParams {
    /// Harmonic extension (stiffening exponent, parallelism).
    pub extension: ExtensionParams,
    /// Window mode.
    pub window: WindowMode,
    /// Mesh-velocity time scheme (match the fluid's BDF order).
    pub scheme: MeshVelocityScheme,
    /// Quality watch.
    pub quality: QualityPolicy,
    /// Boundary part names of the fluid mesh.
    pub parts: PartNames,
}

impl Default for MeshMotionParams {
    fn default() -> Self {
        MeshMotionParams {
            extension: ExtensionParams::default(),
            window: WindowMode::FollowParticle,
            scheme: MeshVelocityScheme::Bdf2,
            quality: QualityPolicy::default(),
            parts: PartNames::default(),
        }
    }
}

/// One remesh, as reported to the user and handed to the fluid solver.
#[derive(Clone, Debug)]
pub struct RemeshReport {
    /// Time at which the remesh happened (s): the end time of the step being computed.
    pub time: f64,
    /// Index of the step being computed (0-based count of accepted steps).
    pub step: usize,
    /// Quality of the moved old mesh that triggered the remesh.
    pub old_quality: MeshQuality,
    /// Quality of the new mesh.
    pub new_quality: MeshQuality,
    /// Element counts.
    pub old_elements: usize,
    /// Element count of the new mesh.
    pub new_elements: usize,
    /// Node count of the new mesh.
    pub new_nodes: usize,
    /// Window offset at the remesh (m).
    pub window_offset: f64,
    /// The new fluid mesh (its node coordinates are the current positions, m).
    pub mesh: TriMesh,
    /// The interface nodes of the new mesh, in interface order.
    pub interface_nodes: Vec<usize>,
    /// Interpolation from the old mesh (at its current positions) to the new nodes:
    /// apply it to every nodal field of the old mesh the next step needs (velocity
    /// history `uⁿ`, `uⁿ⁻¹` in m/s, …) with [`NodalTransfer::apply`]; P1 fields with
    /// [`NodalTransfer::apply_p1`] (its weights at the new vertices are the first
    /// `mesh.n_vertices` entries).
    pub transfer: NodalTransfer,
    /// Wall-clock seconds spent in the remesh (generation + transfer + refactorisation).
    pub seconds: f64,
}

/// Result of one [`MeshMotion::update`].
#[derive(Clone, Debug)]
pub struct MeshUpdate {
    /// Current coordinates of every fluid node (m), topology of the current mesh.
    pub coords: Vec<[f64; 2]>,
    /// ALE mesh velocity of every fluid node (m/s).
    pub mesh_velocity: Vec<[f64; 2]>,
    /// Window offset `s` (m): the whole window has moved by `s` in x since the start.
    pub window_offset: f64,
    /// Quality of the returned mesh.
    pub quality: MeshQuality,
    /// `Some` when the mesh was regenerated in this update (new topology).
    pub remeshed: Option<Box<RemeshReport>>,
    /// Wall-clock seconds per stage of this update.
    pub timings: UpdateTimings,
    /// `Some` when the mesh fell short of the quality policy and the update fell back instead
    /// of remeshing: a remesh failed (the moved mesh kept, or untangled in place), or an
    /// inverted or poor mesh was kept or untangled because remeshing is disabled. The caller
    /// reports it (coupling.csv, run summary); the warning is also logged.
    pub fallback: Option<MeshFallback>,
}

/// How a [`MeshMotion::update`] fell back when the moved mesh needed a remesh it did not get.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum MeshFallback {
    /// Remeshing failed (its error is kept); the moved mesh, valid but below the quality
    /// triggers, is used.
    RemeshFailedKeptMoved { error: String },
    /// Remeshing failed on an inverted moved mesh; the mesh was untangled in place (same
    /// topology, interior nodes moved).
    RemeshFailedUntangled { error: String },
    /// Remeshing is disabled and the moved mesh was inverted; untangled in place.
    UntangledWithoutRemesher,
    /// Remeshing is disabled and the moved mesh is below the quality triggers; kept.
    PoorWithoutRemesher,
}

impl MeshFallback {
    /// True when the mesh was untangled in place (node positions not from the extension).
    pub fn untangled(&self) -> bool {
        matches!(
            self,
            Self::RemeshFailedUntangled { .. } | Self::UntangledWithoutRemesher
        )
    }
}

/// Wall-clock seconds per stage of one [`MeshMotion::update`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateTimings {
    /// Harmonic extension (right-hand side + two back-substitutions).
    pub extension: f64,
    /// Quality measurement.
    pub quality: f64,
    /// Remeshing, transfer and refactorisation (0 when no remesh).
    pub remesh: f64,
    /// Whole update, including window, copies and mesh velocity.
    pub total: f64,
}

/// Moves the fluid mesh with the particle (see the module docs).
pub struct MeshMotion {
    params: MeshMotionParams,
    remesher: Option<Box<dyn FluidRemesher>>,
    /// Reference mesh (node coordinates = positions at which it was generated).
    reference: TriMesh,
    interface_nodes: Vec<usize>,
    boundary: ExtensionBoundary,
    extension: HarmonicExtension,
    /// Interface segments `[start, end, middle]` as interface indices, oriented
    /// counter-clockwise about the particle.
    interface_segments: Vec<[usize; 3]>,
    /// Channel window at offset 0 (m).
    channel: ChannelWindow,
    initial_centroid_x: f64,
    reference_offset: f64,
    window_offset: f64,
    history: PositionHistory,
    coords: Vec<[f64; 2]>,
    mesh_velocity: Vec<[f64; 2]>,
    displacement: Vec<[f64; 2]>,
    last_dt: f64,
    time: f64,
    step: usize,
    quality: MeshQuality,
    /// Quality of the reference mesh when it was generated.
    reference_quality: MeshQuality,
    reports: Vec<RemeshReportSummary>,
    timings: UpdateTimings,
}

/// The statistics of a [`RemeshReport`] without the mesh (kept for the whole run).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RemeshReportSummary {
    /// Time of the remesh (s).
    pub time: f64,
    /// Step index.
    pub step: usize,
    /// Quality before.
    pub old_quality: MeshQuality,
    /// Quality after.
    pub new_quality: MeshQuality,
    /// Elements before.
    pub old_elements: usize,
    /// Elements after.
    pub new_elements: usize,
    /// Window offset (m).
    pub window_offset: f64,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// The first pair of non-adjacent pieces of the interface polyline that cross, as text, or
/// `None`. The polyline runs start → middle → end over every segment (the P2 edge drawn
/// through its three nodes); O(n²) in the interface nodes, called only when the mesh is poor.
fn boundary_crossing(positions: &[[f64; 2]], segments: &[[usize; 3]]) -> Option<String> {
    let mut pieces: Vec<([f64; 2], [f64; 2])> = Vec::with_capacity(2 * segments.len());
    for &[a, b, m] in segments {
        pieces.push((positions[a], positions[m]));
        pieces.push((positions[m], positions[b]));
    }
    let n = pieces.len();
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    // Pieces that share a node meet with an orientation of exactly 0 there, so only proper
    // crossings count, whatever the order of the segments.
    for i in 0..n {
        for j in i + 1..n {
            let ((p1, p2), (q1, q2)) = (pieces[i], pieces[j]);
            let (d1, d2) = (orient(q1, q2, p1), orient(q1, q2, p2));
            let (d3, d4) = (orient(p1, p2, q1), orient(p1, p2, q2));
            if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
                return Some(format!(
                    "pieces {i} and {j} of its {n}-piece polyline cross near ({:.4e}, {:.4e}) m",
                    p1[0], p1[1]
                ));
            }
        }
    }
    None
}

fn interface_segments(
    mesh: &TriMesh,
    interface_nodes: &[usize],
    part: &str,
) -> Result<Vec<[usize; 3]>, MeshMotionError> {
    let p = mesh.require_part(part).map_err(MeshMotionError::BadMesh)?;
    let mut index = vec![usize::MAX; mesh.nodes.len()];
    for (k, &n) in interface_nodes.iter().enumerate() {
        if n >= mesh.nodes.len() {
            return Err(MeshMotionError::BadMesh(format!(
                "interface_nodes[{k}] = {n} is not a node of the fluid mesh ({} nodes)",
                mesh.nodes.len()
            )));
        }
        index[n] = k;
    }
    let mut segs = Vec::new();
    for e in mesh.part_edges(p) {
        let [a, b, m] = e.nodes.map(|n| index[n]);
        if a == usize::MAX || b == usize::MAX || m == usize::MAX {
            return Err(MeshMotionError::BadMesh(format!(
                "boundary part '{part}' has an edge with nodes {:?} missing from interface_nodes; \
                 pass every interface node (vertices and edge nodes) in interface order",
                e.nodes
            )));
        }
        // Fluid edges have the fluid on their left (clockwise about the particle):
        // reverse to run counter-clockwise about the particle.
        segs.push([b, a, m]);
    }
    if segs.is_empty() {
        return Err(MeshMotionError::BadMesh(format!(
            "boundary part '{part}' has no edges"
        )));
    }
    Ok(segs)
}

impl MeshMotion {
    /// Set up the mover on the initial fluid mesh (node coordinates in m) with its
    /// interface nodes in interface order. `remesher` is used when quality falls;
    /// `None` disables remeshing regardless of `params.quality.remesh`.
    pub fn new(
        mesh: TriMesh,
        interface_nodes: Vec<usize>,
        params: MeshMotionParams,
        remesher: Option<Box<dyn FluidRemesher>>,
    ) -> Result<Self, MeshMotionError> {
        mesh.validate()
            .map_err(|e| MeshMotionError::BadMesh(format!("initial fluid mesh: {e}")))?;
        if !(params.quality.min_angle_deg.is_finite() && params.quality.min_angle_deg < 60.0) {
            return Err(MeshMotionError::BadParameter(format!(
                "quality.min_angle_deg = {} must be finite and below 60 (e.g. 12)",
                params.quality.min_angle_deg
            )));
        }
        if !(params.quality.min_relative_det_j.is_finite()
            && params.quality.min_relative_det_j < 1.0)
        {
            return Err(MeshMotionError::BadParameter(format!(
                "quality.min_relative_det_j = {} must be finite and below 1 (e.g. 0.2)",
                params.quality.min_relative_det_j
            )));
        }
        let walls: Vec<&str> = params.parts.walls.iter().map(|s| s.as_str()).collect();
        let openings: Vec<&str> = params.parts.openings.iter().map(|s| s.as_str()).collect();
        let boundary = ExtensionBoundary::from_parts(&mesh, &interface_nodes, &walls, &openings)?;
        let segs = interface_segments(&mesh, &interface_nodes, &params.parts.interface)?;
        let mut wall_and_opening_nodes: Vec<[f64; 2]> = Vec::new();
        for &n in boundary.fixed_nodes.iter().chain(&boundary.sliding_nodes) {
            wall_and_opening_nodes.push(mesh.nodes[n]);
        }
        let channel = ChannelWindow::bounding(&wall_and_opening_nodes);
        let iface_pos: Vec<[f64; 2]> = interface_nodes.iter().map(|&n| mesh.nodes[n]).collect();
        let (area, c) = enclosed_area_centroid(&iface_pos, &segs);
        if !(area > 0.0) {
            return Err(MeshMotionError::BadMesh(format!(
                "the interface encloses a non-positive area {area:e}; the fluid mesh's interface edges must have the fluid on their left"
            )));
        }
        let extension = HarmonicExtension::new(&mesh, &boundary, params.extension)?;
        let quality = mesh_quality_at(&mesh, &mesh.nodes);
        let n = mesh.nodes.len();
        let remesher = if params.quality.remesh {
            remesher
        } else {
            None
        };
        Ok(MeshMotion {
            history: PositionHistory::new(mesh.nodes.clone()),
            coords: mesh.nodes.clone(),
            mesh_velocity: vec![[0.0; 2]; n],
            displacement: vec![[0.0; 2]; n],
            params,
            remesher,
            reference: mesh,
            interface_nodes,
            boundary,
            extension,
            interface_segments: segs,
            channel,
            initial_centroid_x: c[0],
            reference_offset: 0.0,
            window_offset: 0.0,
            last_dt: 0.0,
            time: 0.0,
            step: 0,
            quality,
            reference_quality: quality,
            reports: Vec::new(),
            timings: UpdateTimings::default(),
        })
    }

    /// [`MeshMotion::new`] with the kernel mesher as remesher at `sizing` (pass the
    /// sizing the initial mesh was generated with, so remeshed meshes match it).
    pub fn with_kernel_remesher(
        mesh: TriMesh,
        interface_nodes: Vec<usize>,
        sizing: fem_kernel::meshgen::channel::MeshSizing,
        params: MeshMotionParams,
    ) -> Result<Self, MeshMotionError> {
        Self::new(
            mesh,
            interface_nodes,
            params,
            Some(Box::new(crate::remesh::KernelRemesher::new(sizing))),
        )
    }

    /// Area (m²) and centroid (m) of the particle enclosed by `interface_positions`
    /// (interface order).
    pub fn particle_area_centroid(&self, interface_positions: &[[f64; 2]]) -> (f64, [f64; 2]) {
        enclosed_area_centroid(interface_positions, &self.interface_segments)
    }

    /// Move the mesh to the interface positions `interface_positions` (m, interface
    /// order) reached after a step `dt` (s) from the last accepted state. May be
    /// called several times per step (coupling iterations); [`Self::accept_step`]
    /// commits the last one.
    pub fn update(
        &mut self,
        interface_positions: &[[f64; 2]],
        dt: f64,
    ) -> Result<MeshUpdate, MeshMotionError> {
        self.update_impl(interface_positions, dt, false)
    }

    /// As [`Self::update`], but regenerate the mesh whatever its quality (needs a
    /// remesher; errors otherwise). For a scene that wants a fresh mesh at a given
    /// time, and for tests of the transfer.
    pub fn update_and_remesh(
        &mut self,
        interface_positions: &[[f64; 2]],
        dt: f64,
    ) -> Result<MeshUpdate, MeshMotionError> {
        if self.remesher.is_none() {
            return Err(MeshMotionError::BadParameter(
                "update_and_remesh needs a remesher: construct the MeshMotion with one and quality.remesh = true".into(),
            ));
        }
        self.update_impl(interface_positions, dt, true)
    }

    fn update_impl(
        &mut self,
        interface_positions: &[[f64; 2]],
        dt: f64,
        force_remesh: bool,
    ) -> Result<MeshUpdate, MeshMotionError> {
        let t0 = std::time::Instant::now();
        let ni = self.interface_nodes.len();
        if interface_positions.len() != ni {
            return Err(MeshMotionError::InterfaceLength {
                expected: ni,
                got: interface_positions.len(),
            });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(MeshMotionError::BadParameter(format!(
                "dt = {dt} s must be finite and positive"
            )));
        }
        if let Some(k) = interface_positions
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(MeshMotionError::NonFinite(format!(
                "interface position {k}"
            )));
        }
        let (area, c) = self.particle_area_centroid(interface_positions);
        if !(area > 0.0) {
            return Err(MeshMotionError::BadMesh(format!(
                "the interface positions enclose a non-positive area {area:e}: the particle has folded or the order is wrong"
            )));
        }
        self.window_offset = match self.params.window {
            WindowMode::FollowParticle => c[0] - self.initial_centroid_x,
            WindowMode::Fixed => 0.0,
        };
        let shift = self.window_offset - self.reference_offset;
        let d_iface: Vec<[f64; 2]> = self
            .interface_nodes
            .iter()
            .zip(interface_positions)
            .map(|(&n, p)| {
                [
                    p[0] - self.reference.nodes[n][0] - shift,
                    p[1] - self.reference.nodes[n][1],
                ]
            })
            .collect();
        let t_ext = std::time::Instant::now();
        self.extension.extend(&d_iface, &mut self.displacement)?;
        let seconds_extension = t_ext.elapsed().as_secs_f64();
        // Walls: d_y = 0 exactly; openings: d = 0 exactly.
        for &n in &self.boundary.sliding_nodes {
            self.displacement[n][1] = 0.0;
        }
        for &n in &self.boundary.fixed_nodes {
            self.displacement[n] = [0.0, 0.0];
        }
        for ((x, x0), d) in self
            .coords
            .iter_mut()
            .zip(&self.reference.nodes)
            .zip(&self.displacement)
        {
            *x = [x0[0] + d[0] + shift, x0[1] + d[1]];
        }
        for (&n, p) in self.interface_nodes.iter().zip(interface_positions) {
            self.coords[n] = *p;
        }
        let t_q = std::time::Instant::now();
        self.quality = mesh_quality_at(&self.reference, &self.coords);
        let seconds_quality = t_q.elapsed().as_secs_f64();
        let t_move = t0.elapsed().as_secs_f64();
        let policy = self.params.quality;
        // Triggers: the policy's thresholds, lowered to 3/4 of the fresh reference
        // mesh's own quality when that is already below them (e.g. small input angles
        // at a deformed interface), so a fresh mesh does not trigger a remesh at once.
        let angle_trigger = policy
            .min_angle_deg
            .min(0.75 * self.reference_quality.min_angle_deg);
        let det_trigger = policy
            .min_relative_det_j
            .min(0.75 * self.reference_quality.min_relative_det_j);
        let poor = force_remesh
            || self.quality.n_inverted > 0
            || self.quality.min_angle_deg < angle_trigger
            || self.quality.min_relative_det_j < det_trigger;
        let mut remeshed = None;
        let mut fallback = None;
        let t_r = std::time::Instant::now();
        if poor {
            // A boundary that crosses itself can be neither remeshed nor untangled (and the
            // untangling search would only wander): fail the update, so the window fails.
            if let Some(detail) = boundary_crossing(interface_positions, &self.interface_segments) {
                return Err(MeshMotionError::InterfaceCrossesItself(detail));
            }
            let inverted = self.quality.n_inverted > 0;
            if self.remesher.is_some() {
                match self.remesh(interface_positions, dt) {
                    Ok(r) => remeshed = Some(Box::new(r)),
                    // A failed remesh leaves the state untouched: carry on with the
                    // moved (valid, if poor) mesh, fail only when it is inverted.
                    Err(e) if !inverted && !force_remesh => {
                        tracing::warn!(
                            error = %e,
                            min_angle_deg = self.quality.min_angle_deg,
                            "remeshing failed; continuing with the moved mesh"
                        );
                        fallback = Some(MeshFallback::RemeshFailedKeptMoved {
                            error: e.to_string(),
                        });
                    }
                    // Inverted and not remeshable: last resort, untangle the moved mesh
                    // in place (same topology, interior nodes only).
                    Err(e) if !force_remesh && self.untangle(det_trigger) => {
                        tracing::warn!(
                            error = %e,
                            min_relative_det_j = self.quality.min_relative_det_j,
                            "remeshing failed; continuing with the moved mesh, untangled"
                        );
                        fallback = Some(MeshFallback::RemeshFailedUntangled {
                            error: e.to_string(),
                        });
                    }
                    Err(e) => return Err(e),
                }
            } else if inverted && !self.untangle(det_trigger) {
                return Err(MeshMotionError::Inverted {
                    n_inverted: self.quality.n_inverted,
                    detail: format!("min relative det J {:.3e}", self.quality.min_relative_det_j),
                });
            } else if inverted {
                tracing::warn!(
                    min_relative_det_j = self.quality.min_relative_det_j,
                    "moved mesh was inverted; untangled in place (remeshing is disabled)"
                );
                fallback = Some(MeshFallback::UntangledWithoutRemesher);
            } else {
                tracing::warn!(
                    min_angle_deg = self.quality.min_angle_deg,
                    "mesh quality below the remesh threshold and remeshing is disabled"
                );
                fallback = Some(MeshFallback::PoorWithoutRemesher);
            }
        }
        let seconds_remesh = t_r.elapsed().as_secs_f64();
        self.history.velocity(
            self.params.scheme,
            &self.coords,
            dt,
            &mut self.mesh_velocity,
        );
        self.last_dt = dt;
        self.timings = UpdateTimings {
            extension: seconds_extension,
            quality: seconds_quality,
            remesh: seconds_remesh,
            total: t0.elapsed().as_secs_f64(),
        };
        tracing::debug!(
            window_offset = self.window_offset,
            min_angle_deg = self.quality.min_angle_deg,
            min_relative_det_j = self.quality.min_relative_det_j,
            seconds_move = t_move,
            seconds_total = t0.elapsed().as_secs_f64(),
            "mesh update"
        );
        Ok(MeshUpdate {
            coords: self.coords.clone(),
            mesh_velocity: self.mesh_velocity.clone(),
            window_offset: self.window_offset,
            quality: self.quality,
            remeshed,
            timings: self.timings,
            fallback,
        })
    }

    /// Move the interior nodes of the current (moved) mesh to repair its inverted and
    /// poor elements ([`fem_kernel::quality::repair_curved_elements`] with `target`;
    /// interface, wall and opening nodes stay). Keeps the result and returns true
    /// when no element is inverted afterwards; otherwise leaves the mesh as it was.
    fn untangle(&mut self, target: f64) -> bool {
        let mut m = self.reference.clone();
        m.nodes.clone_from(&self.coords);
        let r = fem_kernel::quality::repair_curved_elements(&mut m, target.max(1e-3));
        let q = mesh_quality_at(&m, &m.nodes);
        tracing::debug!(
            poor_before = r.n_poor_before,
            poor_after = r.n_poor_after,
            worst_before = r.worst_before,
            worst_after = r.worst_after,
            n_inverted = q.n_inverted,
            "untangling the moved mesh"
        );
        if q.n_inverted == 0 {
            self.coords = m.nodes;
            self.quality = q;
            true
        } else {
            false
        }
    }

    fn remesh(
        &mut self,
        interface_positions: &[[f64; 2]],
        dt: f64,
    ) -> Result<RemeshReport, MeshMotionError> {
        let t0 = std::time::Instant::now();
        let window = self.channel.shifted(self.window_offset);
        let remesher = self
            .remesher
            .as_mut()
            .expect("remesh called with a remesher");
        let (mesh, new_iface) = remesher
            .remesh(&window, interface_positions)
            .map_err(MeshMotionError::Remesh)?;
        mesh.validate()
            .map_err(|e| MeshMotionError::Remesh(format!("the new mesh is invalid: {e}")))?;
        if new_iface.len() != interface_positions.len() {
            return Err(MeshMotionError::Remesh(format!(
                "the remesher returned {} interface nodes, expected {}",
                new_iface.len(),
                interface_positions.len()
            )));
        }
        for (k, (&n, p)) in new_iface.iter().zip(interface_positions).enumerate() {
            if n >= mesh.nodes.len() || mesh.nodes[n] != *p {
                return Err(MeshMotionError::Remesh(format!(
                    "interface node {k} was not kept exactly by the remesher (node {n}); constrained vertices must be preserved"
                )));
            }
        }
        let new_quality = mesh_quality_at(&mesh, &mesh.nodes);
        if new_quality.n_inverted > 0 {
            return Err(MeshMotionError::Remesh(format!(
                "the new mesh has {} inverted elements",
                new_quality.n_inverted
            )));
        }
        // Interpolation old (at current positions) -> new nodes.
        let transfer = NodalTransfer::new(&self.reference, &self.coords, &mesh.nodes)?;
        // Position history of the new nodes: where each new node's point was at the
        // accepted levels, through the old mesh motion (consistent with the velocity
        // history the fluid transfers with the same weights).
        let mut levels = Vec::with_capacity(self.history.levels.len());
        for lvl in &self.history.levels {
            let mut x = transfer.apply(lvl)?;
            for (&n_new, &n_old) in new_iface.iter().zip(&self.interface_nodes) {
                x[n_new] = lvl[n_old];
            }
            levels.push(x);
        }
        let walls: Vec<&str> = self.params.parts.walls.iter().map(|s| s.as_str()).collect();
        let openings: Vec<&str> = self
            .params
            .parts
            .openings
            .iter()
            .map(|s| s.as_str())
            .collect();
        let boundary = ExtensionBoundary::from_parts(&mesh, &new_iface, &walls, &openings)?;
        let segs = interface_segments(&mesh, &new_iface, &self.params.parts.interface)?;
        let extension = HarmonicExtension::new(&mesh, &boundary, self.params.extension)?;
        let old_quality = self.quality;
        let old_elements = self.reference.elements.len();
        // Commit.
        let n = mesh.nodes.len();
        self.coords = mesh.nodes.clone();
        self.mesh_velocity = vec![[0.0; 2]; n];
        self.displacement = vec![[0.0; 2]; n];
        self.history = PositionHistory {
            levels,
            previous_dt: self.history.previous_dt,
            steps: self.history.steps,
        };
        self.reference = mesh.clone();
        self.interface_nodes = new_iface.clone();
        self.boundary = boundary;
        self.extension = extension;
        self.interface_segments = segs;
        self.reference_offset = self.window_offset;
        self.quality = new_quality;
        self.reference_quality = new_quality;
        let seconds = t0.elapsed().as_secs_f64();
        let report = RemeshReport {
            time: self.time + dt,
            step: self.step,
            old_quality,
            new_quality,
            old_elements,
            new_elements: mesh.elements.len(),
            new_nodes: n,
            window_offset: self.window_offset,
            mesh,
            interface_nodes: new_iface,
            transfer,
            seconds,
        };
        tracing::info!(
            time = report.time,
            step = report.step,
            old_min_angle_deg = old_quality.min_angle_deg,
            new_min_angle_deg = new_quality.min_angle_deg,
            old_elements,
            new_elements = report.new_elements,
            n_outside = report.transfer.n_outside,
            seconds,
            "fluid mesh regenerated"
        );
        self.reports.push(RemeshReportSummary {
            time: report.time,
            step: report.step,
            old_quality,
            new_quality,
            old_elements,
            new_elements: report.new_elements,
            window_offset: report.window_offset,
            seconds,
        });
        Ok(report)
    }

    /// Geometric-conservation-law defect of the last update, dimensionless:
    /// `max_e |Ȧ_e − ∫_{Ω_e} ∇·w dx| · dt / A_e`, where `Ȧ_e` is the BDF derivative
    /// (same scheme and coefficients as the mesh velocity) of the exact P2 element
    /// areas over the accepted levels and the current one, and the divergence is
    /// integrated on the current configuration. Zero for rigid translations; for a
    /// time scheme that satisfies the discrete GCL it would be zero for every motion.
    /// `None` before the first update of a step.
    pub fn gcl_defect(&self) -> Option<f64> {
        if !(self.last_dt > 0.0) {
            return None;
        }
        let dt = self.last_dt;
        let (a, c) = self.history.bdf_coefficients(self.params.scheme, dt);
        let a_new = crate::geometry::element_areas(&self.reference, &self.coords);
        let a_n = crate::geometry::element_areas(&self.reference, &self.history.levels[0]);
        let a_m = if c != 0.0 {
            crate::geometry::element_areas(&self.reference, &self.history.levels[1])
        } else {
            a_n.clone()
        };
        let div = crate::geometry::element_divergence_integrals(
            &self.reference,
            &self.coords,
            &self.mesh_velocity,
        );
        let mut worst: f64 = 0.0;
        for e in 0..a_new.len() {
            let rate = a * (a_new[e] - a_n[e]) + c * (a_m[e] - a_n[e]);
            worst = worst.max((rate - div[e]).abs() * dt / a_new[e]);
        }
        Some(worst)
    }

    /// Commit the last [`Self::update`]: its coordinates become level `xⁿ` of the
    /// history and the time advances by its `dt`. Errors if no update happened.
    pub fn accept_step(&mut self) -> Result<(), MeshMotionError> {
        if !(self.last_dt > 0.0) {
            return Err(MeshMotionError::BadParameter(
                "accept_step called without a preceding update(…, dt)".into(),
            ));
        }
        self.history.push(self.coords.clone(), self.last_dt);
        self.time += self.last_dt;
        self.step += 1;
        self.last_dt = 0.0;
        Ok(())
    }

    /// The current reference mesh (node coordinates at its generation, m).
    pub fn reference_mesh(&self) -> &TriMesh {
        &self.reference
    }

    /// The current mesh at the last update's positions (clone of the topology).
    pub fn current_mesh(&self) -> TriMesh {
        let mut m = self.reference.clone();
        m.nodes.clone_from(&self.coords);
        m
    }

    /// Current node coordinates (m).
    pub fn coords(&self) -> &[[f64; 2]] {
        &self.coords
    }

    /// Current mesh velocity (m/s).
    pub fn mesh_velocity(&self) -> &[[f64; 2]] {
        &self.mesh_velocity
    }

    /// Interface nodes of the current mesh, interface order.
    pub fn interface_nodes(&self) -> &[usize] {
        &self.interface_nodes
    }

    /// Window offset `s` (m) of the last update.
    pub fn window_offset(&self) -> f64 {
        self.window_offset
    }

    /// Channel window at the last update (m).
    pub fn window(&self) -> ChannelWindow {
        self.channel.shifted(self.window_offset)
    }

    /// Quality of the current mesh.
    pub fn quality(&self) -> MeshQuality {
        self.quality
    }

    /// Accepted time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Every remesh so far.
    pub fn remesh_history(&self) -> &[RemeshReportSummary] {
        &self.reports
    }

    /// The extension operator of the current reference mesh.
    pub fn extension(&self) -> &HarmonicExtension {
        &self.extension
    }

    /// Parameters.
    pub fn params(&self) -> &MeshMotionParams {
        &self.params
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn a_square_does_not_cross_itself_a_bow_tie_does() {
        // [start, end, middle] over the points of a unit square with edge midpoints.
        let square = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.0],
            [1.0, 0.5],
            [0.5, 1.0],
            [0.0, 0.5],
        ];
        let segs = [[0, 1, 4], [1, 2, 5], [2, 3, 6], [3, 0, 7]];
        assert_eq!(super::boundary_crossing(&square, &segs), None);
        // Swap two corners: the loop 0 → 1 → 3 → 2 → 0 is a bow tie.
        let mut bow = square;
        bow.swap(2, 3);
        bow[5] = [0.5, 0.5];
        bow[7] = [0.5, 0.5 + 1e-3];
        let crossing = super::boundary_crossing(&bow, &segs).expect("a bow tie crosses itself");
        assert!(crossing.contains("cross"), "{crossing}");
    }

    /// The coupler runs participants on their own threads.
    #[test]
    fn mesh_motion_is_send() {
        fn assert_send<T: Send>() {}
        assert_send::<super::MeshMotion>();
        assert_send::<super::MeshUpdate>();
    }
}
