//! Scene files: what a coupled run simulates, in SI units, read from TOML.
//!
//! The built-in default ([`DEFAULT_SCENE_TOML`], printed by `ekfsi scene --template`) is the
//! seed's figure 7b setup and documents every field with its unit. Unknown keys are rejected
//! with the nearest valid name; [`Scene::validate`] checks ranges, the effect "needs" rules
//! (the vocabulary in the template, `cases/scenes/default.toml`; the model in `docs/model.md`)
//! and the particle's placement in the channel.
//!
//! Coordinates: origin at the channel centre, x along the channel (inlet at x = −L/2, outlet at
//! x = +L/2), y across it (walls at y = ±d/2).

pub mod advice;
pub mod diagnostics;
pub mod effects;
pub mod geometry;
pub mod library;
pub mod report;
pub mod schema;

pub use diagnostics::{edit_distance, nearest, SceneIssue};
pub use schema::*;

use crate::scene::effects::{Effect, EffectSet};
use diagnostics::describe_parse_error;
use std::path::Path;

/// The default scene (seed fig. 7b), commented: also the template printed by `ekfsi scene --template`.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../scenes/default.toml");

impl Default for Scene {
    fn default() -> Self {
        Scene::from_toml_str(DEFAULT_SCENE_TOML).expect("the built-in default scene parses")
    }
}

impl Scene {
    /// Parses a scene (no range validation). Errors are one line naming the field.
    pub fn from_toml_str(text: &str) -> Result<Scene, String> {
        toml::from_str::<Scene>(text).map_err(|e| describe_parse_error(text, &e))
    }

    /// Reads, parses and validates a scene file; a relative `mesh.file` is resolved against
    /// the scene's folder. Errors: one line each, prefixed by the file name.
    pub fn load(path: &Path) -> Result<Scene, Vec<String>> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| vec![format!("{name}: cannot read the scene file: {e}")])?;
        let mut scene = Scene::from_toml_str(&text).map_err(|m| vec![format!("{name}: {m}")])?;
        if let Some(f) = &scene.mesh.file {
            if f.is_relative() {
                if let Some(dir) = path.parent() {
                    scene.mesh.file = Some(dir.join(f));
                }
            }
        }
        let issues = scene.validate();
        if issues.is_empty() {
            Ok(scene)
        } else {
            Err(issues.iter().map(|i| format!("{name}: {i}")).collect())
        }
    }

    /// The active effects.
    pub fn effect_set(&self) -> EffectSet {
        EffectSet::from_list(&self.effects)
    }

    /// Field strength E, V/m (0 if no field is given).
    pub fn field_strength(&self) -> f64 {
        self.electrokinetics
            .field(self.channel.length)
            .unwrap_or(0.0)
    }

    /// The particle's characteristic radius a, m: cap radius, circle radius, or the ellipse's
    /// minor semi-axis.
    pub fn particle_radius(&self) -> f64 {
        match self.particle.shape {
            ParticleShape::Capsule | ParticleShape::Circle => self.particle.radius.unwrap_or(0.0),
            ParticleShape::Ellipse => self
                .particle
                .semi_axes
                .map(|s| s[0].min(s[1]))
                .unwrap_or(0.0),
        }
    }

    /// The Robin–Neumann damping per interface area α₀ (Pa s/m) the coupling uses:
    /// `coupling.robin_coefficient`, or for `auto` `α₀ = μ / a` (μ the fluid viscosity,
    /// a = [`Scene::particle_radius`], the capsule's cap radius).
    ///
    /// Why: the plain Robin–Neumann iteration has the gain `1 − R/α₀` on a mode whose fluid
    /// resistance per area is R (when the damping dominates the solid's operator, i.e. on the
    /// rigid and long-wave modes of a soft free particle), so it contracts for every
    /// `α₀ > R/2` and vanishes at `α₀ = R`. The low modes of a particle of thickness 2a have
    /// R ≈ μ × (wavenumber) with wavelengths of the particle's size: μ/a is their scale and sits
    /// at the top of their range (measured on the seed capsule at θ0 = 90°,
    /// `cargo run --release -p cases --example coupling_probe -- resistance`: translation
    /// across the long axis 0.26 μ/a, along it 0.30 μ/a, rotation 0.66 μ/a, the first bending
    /// mode 1.12 μ/a per area; the plain RN gains on these modes are then 0.74, 0.70, 0.34 and
    /// −0.12), and erring high is safe (gain → 1 from below) while erring low below R/2 is
    /// not (gain < −1).
    pub fn robin_coefficient(&self) -> f64 {
        match self.coupling.robin_coefficient {
            RobinCoefficient::Value(v) => v,
            RobinCoefficient::Keyword(AutoKeyword::Auto) => {
                self.fluid.viscosity / self.particle_radius()
            }
        }
    }

    /// Particle long-axis length, m (capsule L_p, circle diameter, ellipse major axis).
    pub fn particle_length(&self) -> f64 {
        match self.particle.shape {
            ParticleShape::Capsule => self.particle.length.unwrap_or(0.0),
            ParticleShape::Circle => 2.0 * self.particle.radius.unwrap_or(0.0),
            ParticleShape::Ellipse => {
                2.0 * self
                    .particle
                    .semi_axes
                    .map(|s| s[0].max(s[1]))
                    .unwrap_or(0.0)
            }
        }
    }

    /// Particle spacing along the boundary, m.
    pub fn particle_spacing(&self) -> f64 {
        self.mesh
            .particle_spacing
            .unwrap_or(self.particle_radius() / 6.0)
    }

    /// Far-field spacing, m.
    pub fn far_spacing(&self) -> f64 {
        self.mesh.far_spacing.unwrap_or(self.channel.height / 12.0)
    }

    /// Checks ranges, effect needs and placement. Empty when the scene is runnable.
    pub fn validate(&self) -> Vec<SceneIssue> {
        let mut out = Vec::new();
        macro_rules! bad {
            ($field:expr, $message:expr $(,)?) => {
                out.push(SceneIssue {
                    field: $field.to_string(),
                    message: $message,
                })
            };
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;

        // Channel.
        if !positive(self.channel.length) {
            bad!(
                "channel.length",
                format!("= {} must be a finite length > 0 (m)", self.channel.length)
            );
        }
        if !positive(self.channel.height) {
            bad!(
                "channel.height",
                format!("= {} must be a finite height > 0 (m)", self.channel.height)
            );
        }

        // Particle sizes.
        let p = &self.particle;
        match p.shape {
            ParticleShape::Capsule => {
                match p.radius {
                    None => bad!(
                        "particle.radius",
                        "is missing; a capsule needs its cap radius (m)".into()
                    ),
                    Some(r) if !positive(r) => {
                        bad!("particle.radius", format!("= {r} must be > 0 (m)"))
                    }
                    _ => {}
                }
                match (p.length, p.radius) {
                    (None, _) => bad!("particle.length", "is missing; a capsule needs its tip-to-tip length (m)".into()),
                    (Some(l), Some(r)) if !(l.is_finite() && l > 2.0 * r) => bad!(
                        "particle.length",
                        format!("= {l} must exceed the cap diameter 2*radius = {} (m); use shape = \"circle\" for a disc", 2.0 * r),
                    ),
                    _ => {}
                }
                if p.semi_axes.is_some() {
                    bad!(
                        "particle.semi_axes",
                        "is for shape = \"ellipse\" only; remove it or change the shape".into()
                    );
                }
            }
            ParticleShape::Circle => {
                match p.radius {
                    None => bad!(
                        "particle.radius",
                        "is missing; a circle needs its radius (m)".into()
                    ),
                    Some(r) if !positive(r) => {
                        bad!("particle.radius", format!("= {r} must be > 0 (m)"))
                    }
                    _ => {}
                }
                if p.length.is_some() {
                    bad!(
                        "particle.length",
                        "is for shape = \"capsule\" only; a circle has only a radius".into()
                    );
                }
                if p.semi_axes.is_some() {
                    bad!(
                        "particle.semi_axes",
                        "is for shape = \"ellipse\" only; remove it or change the shape".into()
                    );
                }
            }
            ParticleShape::Ellipse => {
                match p.semi_axes {
                    None => bad!(
                        "particle.semi_axes",
                        "is missing; an ellipse needs [along, across] semi-axes (m)".into()
                    ),
                    Some(s) if !(positive(s[0]) && positive(s[1])) => {
                        bad!(
                            "particle.semi_axes",
                            format!("= {s:?} must both be > 0 (m)")
                        )
                    }
                    _ => {}
                }
                if p.length.is_some() || p.radius.is_some() {
                    bad!(
                        "particle.length",
                        "length/radius are not used by shape = \"ellipse\"; give semi_axes only"
                            .into()
                    );
                }
            }
        }
        if !(p.centre[0].is_finite() && p.centre[1].is_finite()) {
            bad!(
                "particle.centre",
                format!("= {:?} must be finite (m)", p.centre)
            );
        }
        if !p.angle_deg.is_finite() {
            bad!(
                "particle.angle_deg",
                "must be a finite angle in degrees".into()
            );
        }

        // Placement: the outline must lie inside the channel with clearance.
        let sizes_ok = out
            .iter()
            .all(|i| !i.field.starts_with("particle.") && !i.field.starts_with("channel."));
        if sizes_ok {
            let outline = crate::scene::geometry::initial_outline(self, 256);
            let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for q in &outline {
                xmin = xmin.min(q[0]);
                xmax = xmax.max(q[0]);
                ymin = ymin.min(q[1]);
                ymax = ymax.max(q[1]);
            }
            let a = self.particle_radius();
            let clearance = 0.1 * a;
            let (hl, hh) = (0.5 * self.channel.length, 0.5 * self.channel.height);
            if xmin <= -hl || xmax >= hl {
                bad!(
                    "particle.centre",
                    format!(
                        "places the particle (x from {xmin:.3e} to {xmax:.3e} m) outside the channel; x must stay within (-{hl:.3e}, {hl:.3e}) m"
                    ),
                );
            }
            let gap = (hh - ymax).min(ymin + hh);
            if gap < clearance {
                bad!(
                    "particle.centre",
                    format!(
                        "places the particle {} the wall (gap {gap:.3e} m); keep a gap of at least 0.1 radius = {clearance:.3e} m (y from {ymin:.3e} to {ymax:.3e}, walls at +/-{hh:.3e} m)",
                        if gap < 0.0 { "through" } else { "touching" }
                    ),
                );
            } else if xmin - (-hl) < clearance || hl - xmax < clearance {
                bad!("particle.centre", format!("places the particle touching an opening; keep at least {clearance:.3e} m from x = +/-{hl:.3e} m"));
            }
        }

        // Fluid.
        let f = &self.fluid;
        if !positive(f.density) {
            bad!(
                "fluid.density",
                format!("= {} must be > 0 (kg/m^3)", f.density)
            );
        }
        if !positive(f.viscosity) {
            bad!(
                "fluid.viscosity",
                format!("= {} must be > 0 (Pa s)", f.viscosity)
            );
        }
        if !positive(f.permittivity) {
            bad!(
                "fluid.permittivity",
                format!("= {} must be > 0 (F/m)", f.permittivity)
            );
        }

        // Effects and their needs.
        let fx = self.effect_set();
        let mut seen = Vec::new();
        for e in &self.effects {
            if seen.contains(e) {
                bad!(
                    "effects",
                    format!("lists \"{}\" twice; list each effect once", e.name())
                );
            }
            seen.push(*e);
        }
        for e in &self.effects {
            for need in e.needs() {
                if !fx.has(*need) {
                    bad!(
                        "effects",
                        format!(
                            "\"{}\" needs \"{}\"; add \"{}\" to effects or remove \"{}\"",
                            e.name(),
                            need.name(),
                            need.name(),
                            e.name()
                        ),
                    );
                }
            }
        }
        if !fx.has(Effect::SolidInertia)
            && self.coupling.interface_condition != InterfaceConditionKind::RobinNeumann
        {
            bad!(
                "coupling.interface_condition",
                format!("a free particle without \"solid_inertia\" (solid.model = \"{}\") is singular on its rigid modes under coupling.interface_condition = \"dirichlet_neumann\"; set coupling.interface_condition = \"robin_neumann\" (its damping holds the rigid modes) or add \"solid_inertia\"", self.solid.model.name()),
            );
        }
        if !fx.has(Effect::SolidInertia) && self.solid.integrator == SolidIntegrator::Newmark {
            bad!(
                "solid.integrator",
                "= \"newmark\" needs the \"solid_inertia\" effect (without inertia the solid is quasi-static); add \"solid_inertia\" or remove solid.integrator".into(),
            );
        }

        // Electrokinetics.
        let ek = &self.electrokinetics;
        if fx.has(Effect::Electric) {
            match (ek.field_strength, ek.potential_difference) {
                (None, None) => bad!("electrokinetics.field_strength", "is missing; the \"electric\" effect needs field_strength (V/m) or potential_difference (V)".into()),
                (Some(_), Some(_)) => bad!("electrokinetics.potential_difference", "and field_strength are both given; give one (phi0 = E * channel.length)".into()),
                (Some(e), None) if !positive(e) => bad!("electrokinetics.field_strength", format!("= {e} must be > 0 (V/m); the field points from inlet to outlet")),
                (None, Some(v)) if !(v.is_finite() && v != 0.0) => bad!("electrokinetics.potential_difference", format!("= {v} must be finite and nonzero (V)")),
                _ => {}
            }
        }
        if !ek.zeta_particle.is_finite() || ek.zeta_particle.abs() > 0.5 {
            bad!("electrokinetics.zeta_particle", format!("= {} must be finite with |zeta| <= 0.5 V (thin-EDL model; typical -10e-3..-50e-3)", ek.zeta_particle));
        }
        if !ek.zeta_wall.is_finite() || ek.zeta_wall.abs() > 0.5 {
            bad!(
                "electrokinetics.zeta_wall",
                format!("= {} must be finite with |zeta| <= 0.5 V", ek.zeta_wall)
            );
        }

        // Solid.
        let s = &self.solid;
        if !positive(s.density) {
            bad!(
                "solid.density",
                format!("= {} must be > 0 (kg/m^3)", s.density)
            );
        }
        if s.model.is_deformable() {
            match s.shear_modulus {
                None => bad!(
                    "solid.shear_modulus",
                    format!(
                        "is missing; solid.model = \"{}\" needs G0 > 0 (Pa)",
                        s.model.name()
                    )
                ),
                Some(g) if !positive(g) => bad!(
                    "solid.shear_modulus",
                    format!("= {g} must be > 0 (Pa); the seed uses 12.5..500")
                ),
                _ => {}
            }
        } else if s.shear_modulus.is_some() {
            bad!(
                "solid.shear_modulus",
                "is not used by solid.model = \"rigid\"; remove it or choose a deformable model"
                    .into()
            );
        }
        match s.model {
            SolidModel::NeoHookeanNearlyIncompressible => match s.bulk_modulus {
                None => bad!(
                    "solid.bulk_modulus",
                    "is missing; neo_hookean_nearly_incompressible needs kappa > 0 (Pa)".into()
                ),
                Some(k) if !positive(k) => {
                    bad!("solid.bulk_modulus", format!("= {k} must be > 0 (Pa)"))
                }
                _ => {}
            },
            SolidModel::NeoHookeanStabilized => match s.jacobian_penalty {
                Some(k) if !positive(k) => bad!(
                    "solid.jacobian_penalty",
                    format!("= {k} must be > 0 (Pa); 10 G0 is the measured choice")
                ),
                _ => {}
            },
            SolidModel::Svk | SolidModel::Linear => match s.poisson_ratio {
                None => bad!(
                    "solid.poisson_ratio",
                    format!(
                        "is missing; solid.model = \"{}\" needs nu in (-1, 0.5)",
                        s.model.name()
                    )
                ),
                Some(nu) if !(nu > -1.0 && nu < 0.5) => bad!(
                    "solid.poisson_ratio",
                    format!("= {nu} must lie in (-1, 0.5)")
                ),
                _ => {}
            },
            _ => {}
        }
        if s.bulk_modulus.is_some() && s.model != SolidModel::NeoHookeanNearlyIncompressible {
            bad!(
                "solid.bulk_modulus",
                format!(
                    "is not used by solid.model = \"{}\"; remove it",
                    s.model.name()
                )
            );
        }
        if s.jacobian_penalty.is_some() && s.model != SolidModel::NeoHookeanStabilized {
            bad!(
                "solid.jacobian_penalty",
                format!(
                    "is not used by solid.model = \"{}\" (neo_hookean_stabilized only); remove it",
                    s.model.name()
                )
            );
        }
        if s.poisson_ratio.is_some() && !matches!(s.model, SolidModel::Svk | SolidModel::Linear) {
            bad!(
                "solid.poisson_ratio",
                format!(
                    "is not used by solid.model = \"{}\" (svk and linear only); remove it",
                    s.model.name()
                )
            );
        }

        // Imposed flows.
        let fl = &self.flow;
        if fx.has(Effect::ShearFlow) {
            match fl.wall_speed {
                None => bad!(
                    "flow.wall_speed",
                    "is missing; the \"shear_flow\" effect needs the wall speed (m/s)".into()
                ),
                Some(u) if !(u.is_finite() && u != 0.0) => bad!(
                    "flow.wall_speed",
                    format!("= {u} must be finite and nonzero (m/s)")
                ),
                _ => {}
            }
        } else if fl.wall_speed.is_some() {
            bad!(
                "flow.wall_speed",
                "is set but \"shear_flow\" is not in effects; add it or remove the value".into()
            );
        }
        if fx.has(Effect::PressureFlow) {
            match (fl.mean_inflow_velocity, fl.pressure_drop) {
                (None, None) => bad!("flow.mean_inflow_velocity", "is missing; \"pressure_flow\" needs mean_inflow_velocity (m/s) or pressure_drop (Pa)".into()),
                (Some(_), Some(_)) => bad!("flow.pressure_drop", "and mean_inflow_velocity are both given; give one".into()),
                (Some(u), None) if !u.is_finite() => bad!("flow.mean_inflow_velocity", "must be finite (m/s)".into()),
                (None, Some(dp)) if !dp.is_finite() => bad!("flow.pressure_drop", "must be finite (Pa)".into()),
                _ => {}
            }
        } else if fl.mean_inflow_velocity.is_some() || fl.pressure_drop.is_some() {
            bad!("flow.mean_inflow_velocity", "an inflow or pressure drop is set but \"pressure_flow\" is not in effects; add it or remove the value".into());
        }

        // Time.
        let t = &self.time;
        if !positive(t.step) {
            bad!(
                "time.step",
                format!(
                    "= {} must be > 0 (s); 1e-4..1e-3 suits the seed's cases",
                    t.step
                )
            );
        }
        if !positive(t.end) {
            bad!("time.end", format!("= {} must be > 0 (s)", t.end));
        } else if positive(t.step) && t.step > t.end {
            bad!(
                "time.step",
                format!("= {} is longer than time.end = {} (s)", t.step, t.end)
            );
        }
        if let Some(o) = t.output_interval {
            if !positive(o) {
                bad!("time.output_interval", format!("= {o} must be > 0 (s)"));
            } else if positive(t.step) && o < t.step * (1.0 - 1e-9) {
                bad!("time.output_interval", format!("= {o} is shorter than time.step = {} (s); outputs are written at window ends", t.step));
            }
        }
        if let Some(m) = t.min_step {
            if !positive(m) || (positive(t.step) && m > t.step) {
                bad!(
                    "time.min_step",
                    format!("= {m} must be > 0 and <= time.step (s)")
                );
            }
        }
        if let Some(tol) = t.tolerance {
            if !(tol > 0.0 && tol < 1.0) {
                bad!(
                    "time.tolerance",
                    format!(
                        "= {tol} must lie in (0, 1) (relative local error per window, e.g. 1e-3)"
                    )
                );
            } else if self.coupling.relative_tolerance > 0.1 * tol {
                bad!(
                    "coupling.relative_tolerance",
                    format!(
                        "= {} must be at most time.tolerance / 10 = {:.1e}: otherwise the time-error estimate measures the coupling error; lower it",
                        self.coupling.relative_tolerance,
                        0.1 * tol
                    )
                );
            }
        }
        if let Some(m) = t.max_step {
            if t.tolerance.is_none() {
                bad!(
                    "time.max_step",
                    "is set but time.tolerance is not; the step changes only under error control: set time.tolerance or remove max_step".into()
                );
            } else if !positive(m) || (positive(t.step) && m < t.step) || m < t.min_step() {
                bad!(
                    "time.max_step",
                    format!(
                        "= {m} must be >= time.step = {} and >= time.min_step = {:.3e} (s)",
                        t.step,
                        t.min_step()
                    )
                );
            } else if m > t.output_interval() * (1.0 + 1e-9) {
                bad!(
                    "time.max_step",
                    format!(
                        "= {m} exceeds time.output_interval = {} (s): windows end at every output time, so none could be longer; raise output_interval or lower max_step",
                        t.output_interval()
                    )
                );
            }
        }

        // Coupling.
        let c = &self.coupling;
        if !(c.initial_relaxation > 0.0 && c.initial_relaxation <= 1.0) {
            bad!(
                "coupling.initial_relaxation",
                format!("= {} must lie in (0, 1]", c.initial_relaxation)
            );
        }
        if !(c.relative_tolerance > 0.0 && c.relative_tolerance < 1.0) {
            bad!(
                "coupling.relative_tolerance",
                format!("= {} must lie in (0, 1)", c.relative_tolerance)
            );
        }
        // An absolute tolerance of the particle's size would pass every window on its first
        // iteration: the interface residual is a displacement (m), so it must be far below a.
        let a_tol = 0.01 * self.particle_radius();
        if !(c.absolute_tolerance >= 0.0 && c.absolute_tolerance.is_finite()) {
            bad!(
                "coupling.absolute_tolerance",
                format!("= {} must be >= 0 (m)", c.absolute_tolerance)
            );
        } else if a_tol > 0.0 && c.absolute_tolerance >= a_tol {
            bad!(
                "coupling.absolute_tolerance",
                format!(
                    "= {:e} m must lie in [0, {:e}) m (below 1 % of the particle radius a = {:e} m; the default is 1e-13): a larger one passes every window on its first iteration",
                    c.absolute_tolerance,
                    a_tol,
                    self.particle_radius()
                )
            );
        }
        if c.max_iterations == 0 {
            bad!("coupling.max_iterations", "= 0 must be >= 1".into());
        }
        if !(c.filter_limit > 0.0 && c.filter_limit < 1.0) {
            bad!(
                "coupling.filter_limit",
                format!("= {} must lie in (0, 1)", c.filter_limit)
            );
        }
        if let RobinCoefficient::Value(v) = c.robin_coefficient {
            if !(v.is_finite() && v > 0.0) {
                bad!(
                    "coupling.robin_coefficient",
                    format!("= {v} must be > 0 (Pa s/m) or \"auto\" (μ / particle radius)")
                );
            }
        }
        if c.acceleration == AccelerationKind::IqnIls && c.max_used_iterations == 0 {
            bad!(
                "coupling.max_used_iterations",
                "= 0 leaves IQN-ILS no columns; use >= 1".into()
            );
        }

        // Mesh.
        let m = &self.mesh;
        let a = self.particle_radius();
        if let Some(h) = m.particle_spacing {
            if !positive(h) || (a > 0.0 && h > a) {
                bad!(
                    "mesh.particle_spacing",
                    format!("= {h} must be > 0 and <= the particle radius {a:.3e} (m)")
                );
            }
        }
        if let Some(h) = m.far_spacing {
            if !positive(h) || h > 0.5 * self.channel.height {
                bad!(
                    "mesh.far_spacing",
                    format!("= {h} must be > 0 and <= half the channel height (m)")
                );
            } else if h < self.particle_spacing() {
                bad!(
                    "mesh.far_spacing",
                    format!(
                        "= {h} must be >= mesh.particle_spacing = {:.3e} (m)",
                        self.particle_spacing()
                    )
                );
            }
        }
        if !(m.remesh_min_quality >= 0.0 && m.remesh_min_quality < 1.0) {
            bad!(
                "mesh.remesh_min_quality",
                format!("= {} must lie in [0, 1)", m.remesh_min_quality)
            );
        }
        if let Some(file) = &m.file {
            // The whole file is read here: missing groups, non-coinciding interface nodes, a
            // particle touching a wall or a channel box that disagrees with [channel] are
            // input errors (exit code 2). The file's geometry wins over particle.centre.
            if let Err(e) = crate::system::gmsh::check_scene_file(
                file,
                self.channel.length,
                self.channel.height,
                p.centre,
            ) {
                bad!("mesh.file", e);
            }
        }
        if m.symmetric
            && (p.centre[1].abs() > 1e-15 || (p.angle_deg.rem_euclid(90.0)).abs() > 1e-12)
        {
            bad!("mesh.symmetric", format!("needs a particle on the centreline (centre y = 0) at 0 or 90 deg; this one has y = {}, angle {} deg", p.centre[1], p.angle_deg));
        }

        // Outputs.
        for (name, list) in [
            ("output.outline_times", &self.output.outline_times),
            ("output.flow_field_times", &self.output.flow_field_times),
        ] {
            for &tt in list {
                if !(tt.is_finite() && tt >= 0.0 && tt <= t.end * (1.0 + 1e-9)) {
                    bad!(
                        name,
                        format!(
                            "contains {tt}; times must lie in [0, time.end = {}] (s)",
                            t.end
                        )
                    );
                }
            }
        }
        for (name, list) in [
            ("output.outline_times", &self.output.outline_times),
            ("output.flow_field_times", &self.output.flow_field_times),
        ] {
            if list.windows(2).any(|w| !(w[1] > w[0])) {
                bad!(name, format!("= {list:?} must be strictly increasing (s)"));
            }
        }
        if self.output.folder.as_os_str().is_empty() {
            bad!("output.folder", "must not be empty".into());
        }
        out
    }

    /// Sets a dotted key (e.g. `solid.shear_modulus`) from a TOML literal (or bare string) and
    /// re-parses; used by `ekfsi sweep --vary`.
    pub fn with_value(&self, key: &str, literal: &str) -> Result<Scene, String> {
        let mut doc = toml::Value::try_from(self).map_err(|e| e.to_string())?;
        let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {literal}")) {
            Ok(t) => t["v"].clone(),
            Err(_) => toml::Value::String(literal.to_string()),
        };
        let parts: Vec<&str> = key.split('.').collect();
        let mut cur = &mut doc;
        for (i, part) in parts.iter().enumerate() {
            let table = cur
                .as_table_mut()
                .ok_or_else(|| format!("`{key}`: `{}` is not a table", parts[..i].join(".")))?;
            if i + 1 == parts.len() {
                table.insert(part.to_string(), value.clone());
                break;
            }
            cur = table
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(Default::default()));
        }
        let text = toml::to_string(&doc).map_err(|e| e.to_string())?;
        Scene::from_toml_str(&text).map_err(|m| format!("--vary {key}={literal}: {m}"))
    }

    /// The scene as TOML (the "resolved scene" written into every run folder).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# could not serialise: {e}\n"))
    }

    /// The scene's hash: that of its resolved TOML ([`scene_hash`]), in `checkpoint.bin` and
    /// in the handshake of a participant served in another process.
    pub fn hash(&self) -> u64 {
        scene_hash(&self.to_toml())
    }
}

/// FNV-1a 64 of `text` (stable across platforms and Rust versions, unlike `DefaultHasher`).
pub fn fnv1a64(text: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in text {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Hash of a resolved scene (its TOML as [`Scene::to_toml`] writes it).
pub fn scene_hash(scene_toml: &str) -> u64 {
    fnv1a64(scene_toml.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_is_fig7b_and_valid() {
        let s = Scene::default();
        assert_eq!(s.particle.shape, ParticleShape::Capsule);
        assert_eq!(s.particle.length, Some(12e-6));
        assert_eq!(s.particle.radius, Some(1e-6));
        assert_eq!(s.particle.centre, [-20e-6, 0.0]);
        assert_eq!(s.particle.angle_deg, 90.0);
        assert_eq!(s.electrokinetics.field_strength, Some(10e3));
        assert_eq!(s.electrokinetics.zeta_particle, -50e-3);
        assert_eq!(s.channel.height, 50e-6);
        assert_eq!(s.channel.length, 100e-6);
        assert_eq!(s.solid.shear_modulus, Some(25.0));
        assert_eq!(s.time.end, 32e-3);
        assert!(s.effect_set().has(Effect::Dep));
        assert!(s.validate().is_empty(), "{:?}", s.validate());
    }

    #[test]
    fn resolved_scene_round_trips() {
        let s = Scene::default();
        let back = Scene::from_toml_str(&s.to_toml()).unwrap();
        assert_eq!(s, back);
    }

    #[test]
    fn unknown_key_names_nearest() {
        let text = DEFAULT_SCENE_TOML.replace("viscosity = 1e-3", "viscosty = 1e-3");
        let e = Scene::from_toml_str(&text).unwrap_err();
        assert!(
            e.contains("`fluid.viscosty`") && e.contains("did you mean `fluid.viscosity`"),
            "{e}"
        );
    }

    #[test]
    fn with_value_sets_dotted_key() {
        let s = Scene::default()
            .with_value("solid.shear_modulus", "50")
            .unwrap();
        assert_eq!(s.solid.shear_modulus, Some(50.0));
        let s = Scene::default().with_value("solid.model", "rigid");
        assert!(s.is_ok());
        assert!(Scene::default()
            .with_value("solid.shear_modulu", "5")
            .is_err());
    }

    /// `ekfsi scene --template` prints [`DEFAULT_SCENE_TOML`]: it must name every key the
    /// resolved default has, in its section, set or commented out.
    #[test]
    fn template_names_every_key_of_the_resolved_default() {
        let resolved: toml::Table = toml::from_str(&Scene::default().to_toml()).unwrap();
        let mut section = String::new();
        let mut named: Vec<(String, String)> = Vec::new();
        for line in DEFAULT_SCENE_TOML.lines() {
            let l = line.trim();
            if let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
                section = h.to_string();
            } else if let Some((k, _)) = l.trim_start_matches('#').split_once('=') {
                let k = k.trim();
                if !k.is_empty() && !k.contains(' ') {
                    named.push((section.clone(), k.to_string()));
                }
            }
        }
        for (key, value) in &resolved {
            let entries: Vec<(String, String)> = match value.as_table() {
                Some(t) => t.keys().map(|k| (key.clone(), k.clone())).collect(),
                None => vec![(String::new(), key.clone())],
            };
            for e in entries {
                assert!(
                    named.contains(&e),
                    "the template does not name `{}.{}`",
                    e.0,
                    e.1
                );
            }
        }
    }

    #[test]
    fn every_acceleration_name_is_a_scene_value() {
        for k in AccelerationKind::ALL {
            let s = Scene::default()
                .with_value("coupling.acceleration", k.name())
                .unwrap();
            assert_eq!(s.coupling.acceleration, k);
        }
    }

    #[test]
    fn edit_distance_basics() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(
            nearest("viscosty", &["density", "viscosity"]),
            Some("viscosity")
        );
    }
}
