//! The scene schema: every section and key of a scene file with its unit and default (the
//! serde structs; the commented template is `cases/scenes/default.toml`).

use crate::scene::effects::Effect;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A complete scene. Every physical value is SI.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// One-line title used in reports and pictures.
    #[serde(default)]
    pub title: String,
    /// What this scene reproduces.
    #[serde(default)]
    pub note: String,
    /// Effects the scene calls for (the vocabulary: `effects.rs`, the template).
    pub effects: Vec<Effect>,
    pub channel: Channel,
    pub particle: Particle,
    pub fluid: Fluid,
    #[serde(default)]
    pub electrokinetics: Electrokinetics,
    pub solid: Solid,
    #[serde(default)]
    pub flow: ImposedFlow,
    pub time: TimeStepping,
    #[serde(default)]
    pub coupling: Coupling,
    #[serde(default)]
    pub mesh: MeshSettings,
    #[serde(default)]
    pub output: Outputs,
}

/// Straight slit channel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// Channel (window) length L between inlet and outlet, m.
    pub length: f64,
    /// Wall-to-wall distance d, m.
    pub height: f64,
}

/// Particle shape family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParticleShape {
    /// Rectangle capped by two half-discs: tip-to-tip `length`, cap `radius`.
    Capsule,
    /// Disc of `radius`.
    Circle,
    /// Ellipse with `semi_axes` = [along the long axis, across it].
    Ellipse,
}

/// The particle's initial geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particle {
    pub shape: ParticleShape,
    /// Capsule tip-to-tip length L_p, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// Capsule cap radius a or circle radius, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Ellipse semi-axes [along the long axis, across it], m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub semi_axes: Option<[f64; 2]>,
    /// Initial centre of mass, m.
    pub centre: [f64; 2],
    /// Initial long-axis angle counter-clockwise from +x, degrees.
    #[serde(default)]
    pub angle_deg: f64,
}

/// Newtonian fluid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Density ρ_f, kg/m³.
    pub density: f64,
    /// Dynamic viscosity μ, Pa s.
    pub viscosity: f64,
    /// Permittivity ε_f, F/m.
    pub permittivity: f64,
}

/// Applied field and zeta potentials (thin-EDL Smoluchowski model).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Electrokinetics {
    /// Field strength E > 0, V/m; φ0 = E·L.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field_strength: Option<f64>,
    /// Potential on the outlet φ0, V (alternative to `field_strength`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub potential_difference: Option<f64>,
    /// Particle zeta potential ζ_p, V.
    #[serde(default)]
    pub zeta_particle: f64,
    /// Wall zeta potential ζ_w, V.
    #[serde(default)]
    pub zeta_wall: f64,
}

impl Electrokinetics {
    /// Field strength E (V/m) given the channel length L (m), from whichever of E or φ0 is set.
    pub fn field(&self, channel_length: f64) -> Option<f64> {
        self.field_strength
            .or_else(|| self.potential_difference.map(|phi0| phi0 / channel_length))
    }
}

/// Solid constitutive model (a choice, not an effect).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolidModel {
    /// Incompressible neo-Hookean, mixed u–p (Taylor–Hood), W = G0/2 (I_c − 3), J = 1.
    NeoHookean,
    /// Nearly incompressible neo-Hookean with bulk modulus κ.
    NeoHookeanNearlyIncompressible,
    /// Incompressible neo-Hookean (mixed u–p) plus a pointwise penalty κ_s/2 (J − 1)², κ_s =
    /// `jacobian_penalty`. The penalty vanishes wherever J = 1, so the physics is the
    /// neo-Hookean's; it removes the P2/P1 element mode (J oscillating inside elements while
    /// its element mean stays 1) that folds the capsule tip at 0.4 µm spacing at 30 kV/m
    /// (pointwise J in [0.29, 1.55] before the fold; README "Strong fields"), see
    /// `solid-solver/tests/surface_wrinkling.rs`: sawtooth at stretch 0.63 on every mesh without
    /// it, Biot's 0.544 with it. Fig. 7b: bend +0.45 %, U_p +0.04 % at 32 ms.
    NeoHookeanStabilized,
    /// Compressible St. Venant–Kirchhoff (G, ν).
    Svk,
    /// Linear elasticity (G, ν).
    Linear,
    /// Rigid body, 3 DOF (x, y, θ).
    Rigid,
}

impl SolidModel {
    pub fn name(self) -> &'static str {
        match self {
            SolidModel::NeoHookean => "neo_hookean",
            SolidModel::NeoHookeanNearlyIncompressible => "neo_hookean_nearly_incompressible",
            SolidModel::NeoHookeanStabilized => "neo_hookean_stabilized",
            SolidModel::Svk => "svk",
            SolidModel::Linear => "linear",
            SolidModel::Rigid => "rigid",
        }
    }
    pub fn is_deformable(self) -> bool {
        self != SolidModel::Rigid
    }
}

/// Time integrator of the solid (with the "solid_inertia" effect; without it the solid is
/// quasi-static). See `solid_solver::kinematics`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolidIntegrator {
    /// BDF2 on the first-order form (BDF1 start): L-stable, second order, no ringing of the
    /// fast velocity relaxation of a free particle; the same formula as the mesh velocity.
    #[default]
    Bdf2,
    /// Newmark average acceleration (β = 1/4, γ = 1/2): energy conserving (supported
    /// benchmarks such as Turek–Hron CSM3), rings on a free particle's fast modes.
    Newmark,
}

impl SolidIntegrator {
    pub fn name(self) -> &'static str {
        match self {
            SolidIntegrator::Bdf2 => "bdf2",
            SolidIntegrator::Newmark => "newmark",
        }
    }
}

/// The particle's material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solid {
    pub model: SolidModel,
    /// Shear modulus G0, Pa (every model but rigid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_modulus: Option<f64>,
    /// Bulk modulus κ, Pa (nearly incompressible neo-Hookean).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bulk_modulus: Option<f64>,
    /// Jacobian penalty κ_s, Pa (neo_hookean_stabilized only; default 10 G0, which removes
    /// the element mode with the same result as 40 G0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jacobian_penalty: Option<f64>,
    /// Poisson ratio ν (SVK, linear), dimensionless, in (−1, 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poisson_ratio: Option<f64>,
    /// Density ρ_p, kg/m³.
    pub density: f64,
    /// Time integrator with "solid_inertia": "bdf2" (default) | "newmark".
    #[serde(default)]
    pub integrator: SolidIntegrator,
}

/// Imposed flows (shear_flow, pressure_flow effects).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImposedFlow {
    /// Wall speed U_wall, m/s: the top wall moves at +U_wall, the bottom at −U_wall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_speed: Option<f64>,
    /// Mean velocity of a parabolic inflow, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_inflow_velocity: Option<f64>,
    /// Pressure drop inlet − outlet, Pa.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_drop: Option<f64>,
}

/// Time windows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeStepping {
    /// Time window dt, s.
    pub step: f64,
    /// End time, s.
    pub end: f64,
    /// Interval between output rows and frames, s (default: every window).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output_interval: Option<f64>,
    /// Smallest step allowed when a failed window is retried at half the step, s
    /// (default: step / 64).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_step: Option<f64>,
    /// Relative local error of the interface motion per window (dimensionless, in (0, 1)).
    /// When set, a step-size controller picks every window's dt in [min_step, max_step],
    /// starting from `step`, and rejects windows above it; unset: fixed `step`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Largest window with `tolerance`, s (default: `step`). Windows end at output times, so
    /// it cannot exceed `output_interval`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// Windows between checkpoints; 0 = never.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: usize,
}

fn default_checkpoint_every() -> usize {
    20
}

impl TimeStepping {
    pub fn output_interval(&self) -> f64 {
        self.output_interval.unwrap_or(self.step)
    }
    pub fn min_step(&self) -> f64 {
        self.min_step.unwrap_or(self.step / 64.0)
    }
    pub fn max_step(&self) -> f64 {
        self.max_step.unwrap_or(self.step)
    }
}

/// Coupling scheme (the coupler's type: one name for the concept).
pub use coupler::SchemeKind;

/// Acceleration of the fixed-point iteration (names and types: the coupler's
/// `acceleration/kind.rs`).
pub use coupler::AccelerationKind;

/// How the fluid mesh follows the interface inside a window (the coupler's type). `lagged`:
/// the window-start mesh for the whole window, first order in dt; `implicit`: mesh moved and
/// fluid operator refactorised every coupling iteration; `corrected` (default): two lagged
/// passes, the mesh placed at the first pass's converged interface, second order in dt like
/// `implicit`. Under `time.tolerance` `corrected` runs as `implicit`: the two passes leave a
/// geometric error the time-error estimate reads as a floor (`coupler/src/timestep.rs`).
pub use coupler::GeometryCoupling;

/// The solid's interface condition (the fluid always takes the interface velocity).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterfaceConditionKind {
    /// The solid takes the fluid's nodal forces. Free-floating particles make its plain
    /// iteration unstable on the rigid modes (gain ≈ dt·R/M ≫ 1).
    DirichletNeumann,
    /// The solid takes `σₛn + α vₛ = f + α v_k` (lumped interface damping α = α₀ × nodal
    /// boundary length, α₀ = `robin_coefficient`); same converged solution as
    /// Dirichlet–Neumann, a contractive plain iteration on the low modes.
    #[default]
    RobinNeumann,
}

/// The keyword `auto` of [`RobinCoefficient`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AutoKeyword {
    Auto,
}

/// `coupling.robin_coefficient`: the Robin damping per interface area α₀ (Pa s/m), or `auto`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RobinCoefficient {
    /// `"auto"`: see [`Scene::robin_coefficient`].
    Keyword(AutoKeyword),
    /// An explicit α₀, Pa s/m.
    Value(f64),
}

impl Default for RobinCoefficient {
    fn default() -> Self {
        RobinCoefficient::Keyword(AutoKeyword::Auto)
    }
}

/// Coupling settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Coupling {
    pub scheme: SchemeKind,
    pub acceleration: AccelerationKind,
    /// Relaxation of the first iteration (and of constant relaxation), in (0, 1].
    pub initial_relaxation: f64,
    /// IQN-ILS: most columns kept.
    pub max_used_iterations: usize,
    /// IQN-ILS: past windows whose columns are reused.
    pub time_windows_reused: usize,
    /// IQN-ILS: QR filter limit, dimensionless.
    pub filter_limit: f64,
    /// Convergence: ‖r‖/‖x‖ below this, dimensionless.
    pub relative_tolerance: f64,
    /// Convergence: ‖r‖ below this, m.
    pub absolute_tolerance: f64,
    /// Iterations per window; reaching it is a failure.
    pub max_iterations: usize,
    pub geometry: GeometryCoupling,
    /// Interface condition of the solid (Robin–Neumann by default).
    pub interface_condition: InterfaceConditionKind,
    /// Robin–Neumann damping per interface area α₀, Pa s/m, or `auto`
    /// ([`Scene::robin_coefficient`]).
    pub robin_coefficient: RobinCoefficient,
}

impl Default for Coupling {
    fn default() -> Self {
        Coupling {
            scheme: SchemeKind::SerialImplicit,
            acceleration: AccelerationKind::IqnIls,
            initial_relaxation: 0.1,
            max_used_iterations: 100,
            time_windows_reused: 10,
            filter_limit: 1e-2,
            relative_tolerance: 1e-4,
            absolute_tolerance: 1e-13,
            max_iterations: 60,
            geometry: GeometryCoupling::Corrected,
            interface_condition: InterfaceConditionKind::RobinNeumann,
            robin_coefficient: RobinCoefficient::default(),
        }
    }
}

/// Meshing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshSettings {
    /// Edge length along the particle boundary, m (default: radius / 6).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particle_spacing: Option<f64>,
    /// Edge length at walls and openings, m (default: height / 12).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub far_spacing: Option<f64>,
    /// Mirror-symmetric mesh about the channel centreline (for symmetric scenes).
    pub symmetric: bool,
    /// Remesh when the worst element quality (0..1) falls below this.
    pub remesh_min_quality: f64,
    /// Translate the window with the particle's mean x motion.
    pub follow_particle: bool,
    /// A Gmsh 4.1 ASCII mesh instead of the generator (path relative to the scene file): 2-D
    /// physical groups `fluid` and `particle`, 1-D groups `inlet`, `outlet`, `wall_bottom` +
    /// `wall_top` (or `walls`) and `interface`; order-1 or order-2 triangles, metres, channel
    /// centred at the origin. The file's channel box must match `[channel]`; the file's particle
    /// position wins over `particle.centre` (see [`crate::system::gmsh`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
}

impl Default for MeshSettings {
    fn default() -> Self {
        MeshSettings {
            particle_spacing: None,
            far_spacing: None,
            symmetric: false,
            remesh_min_quality: 0.25,
            follow_particle: true,
            file: None,
        }
    }
}

/// What to write.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Outputs {
    /// Default run folder (`--out` overrides).
    pub folder: PathBuf,
    /// Times at which outlines are drawn, s.
    pub outline_times: Vec<f64>,
    /// Times of the flow-field pictures, s.
    pub flow_field_times: Vec<f64>,
    /// Write VTU frames and PVD indices.
    pub vtu: bool,
    /// Write PNG pictures.
    pub pictures: bool,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            folder: PathBuf::from("ekfsi-run"),
            outline_times: Vec::new(),
            flow_field_times: Vec::new(),
            vtu: true,
            pictures: true,
        }
    }
}
