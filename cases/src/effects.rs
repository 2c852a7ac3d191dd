//! Effects: one vocabulary for scenes, solvers and reports (DESIGN.md §6), and the effect report
//! (dimensionless groups, what is on, warnings when an effect that is off would matter).

use crate::scene::Scene;
use serde::{Deserialize, Serialize};

/// An effect a scene can call for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// The potential solve.
    Electric,
    /// Smoluchowski slip on the particle (ζ_p).
    Electrophoresis,
    /// Smoluchowski slip on the walls (ζ_w).
    Electroosmosis,
    /// Maxwell stress σ_E·n in the interface traction.
    Dep,
    /// ρ_f ∂u/∂t.
    FluidInertia,
    /// Navier–Stokes convection.
    Convection,
    /// ρ_p ∂²w/∂t².
    SolidInertia,
    /// Moving walls at ±U_wall.
    ShearFlow,
    /// Imposed inflow profile or pressure drop.
    PressureFlow,
}

impl Effect {
    pub const ALL: [Effect; 9] = [
        Effect::Electric,
        Effect::Electrophoresis,
        Effect::Electroosmosis,
        Effect::Dep,
        Effect::FluidInertia,
        Effect::Convection,
        Effect::SolidInertia,
        Effect::ShearFlow,
        Effect::PressureFlow,
    ];

    /// Scene name.
    pub fn name(self) -> &'static str {
        match self {
            Effect::Electric => "electric",
            Effect::Electrophoresis => "electrophoresis",
            Effect::Electroosmosis => "electroosmosis",
            Effect::Dep => "dep",
            Effect::FluidInertia => "fluid_inertia",
            Effect::Convection => "convection",
            Effect::SolidInertia => "solid_inertia",
            Effect::ShearFlow => "shear_flow",
            Effect::PressureFlow => "pressure_flow",
        }
    }

    /// Effects this one needs (DESIGN.md §6).
    pub fn needs(self) -> &'static [Effect] {
        match self {
            Effect::Electrophoresis | Effect::Electroosmosis | Effect::Dep => &[Effect::Electric],
            Effect::Convection => &[Effect::FluidInertia],
            _ => &[],
        }
    }

    /// What it switches on, for reports.
    pub fn meaning(self) -> &'static str {
        match self {
            Effect::Electric => "potential solve",
            Effect::Electrophoresis => "Smoluchowski slip on the particle",
            Effect::Electroosmosis => "Smoluchowski slip on the walls",
            Effect::Dep => "Maxwell stress in the interface traction",
            Effect::FluidInertia => "fluid inertia rho_f du/dt",
            Effect::Convection => "Navier-Stokes convection",
            Effect::SolidInertia => "solid inertia rho_p d2w/dt2",
            Effect::ShearFlow => "moving walls (simple shear)",
            Effect::PressureFlow => "imposed inflow / pressure drop",
        }
    }
}

/// A set of effects.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EffectSet {
    bits: u16,
}

impl EffectSet {
    pub fn from_list(list: &[Effect]) -> Self {
        let mut s = EffectSet::default();
        for e in list {
            s.bits |= 1 << (*e as u16);
        }
        s
    }
    pub fn has(&self, e: Effect) -> bool {
        self.bits & (1 << (e as u16)) != 0
    }
}

/// Dimensionless groups and effect status of a scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EffectReport {
    /// Velocity scale U0, m/s (Smoluchowski ε|ζ|E/μ, or the wall speed / inflow velocity).
    pub velocity_scale: f64,
    /// What U0 is.
    pub velocity_scale_source: String,
    /// Particle radius a, m.
    pub radius: f64,
    /// Reynolds number ρ_f U0 a / μ.
    pub reynolds: f64,
    /// Elastic capillary number μU0/(a G0) (None for a rigid particle).
    pub capillary: Option<f64>,
    /// DEP-to-viscous stress ratio εE²a/(μU0) (None without a field).
    pub dep_ratio: Option<f64>,
    /// Confinement 2a/d.
    pub confinement: f64,
    /// Solid wave time √(ρ_p a²/G0), s.
    pub solid_wave_time: Option<f64>,
    /// Viscous time ρ_f a²/μ, s.
    pub viscous_time: f64,
    /// Effect name and whether it is on.
    pub effects: Vec<(String, bool)>,
    /// Warnings: effects that are off but would matter, or on but negligible.
    pub warnings: Vec<String>,
}

impl EffectReport {
    /// Computes the report for a (validated) scene.
    pub fn new(scene: &Scene) -> Self {
        let fx = scene.effect_set();
        let mu = scene.fluid.viscosity;
        let eps = scene.fluid.permittivity;
        let rho = scene.fluid.density;
        let e_field = if fx.has(Effect::Electric) {
            scene.field_strength()
        } else {
            0.0
        };
        let a = scene.particle_radius();
        let zp = scene.electrokinetics.zeta_particle.abs();
        let zw = scene.electrokinetics.zeta_wall.abs();
        let (u0, source) = if e_field > 0.0 && zp > 0.0 {
            (
                eps * zp * e_field / mu,
                "electrophoretic eps|zeta_p|E/mu".to_string(),
            )
        } else if e_field > 0.0 && zw > 0.0 {
            (
                eps * zw * e_field / mu,
                "electroosmotic eps|zeta_w|E/mu".to_string(),
            )
        } else if let Some(u) = scene.flow.wall_speed {
            (u.abs(), "shear wall speed".to_string())
        } else if let Some(u) = scene.flow.mean_inflow_velocity {
            (u.abs(), "mean inflow velocity".to_string())
        } else if let Some(dp) = scene.flow.pressure_drop {
            let d = scene.channel.height;
            (
                dp.abs() * d * d / (12.0 * mu * scene.channel.length),
                "Poiseuille mean velocity".to_string(),
            )
        } else {
            (0.0, "none (nothing drives the flow)".to_string())
        };
        let reynolds = rho * u0 * a / mu;
        let g0 = if scene.solid.model.is_deformable() {
            scene.solid.shear_modulus
        } else {
            None
        };
        let capillary = g0.filter(|g| *g > 0.0).map(|g| mu * u0 / (a * g));
        let dep_ratio = if e_field > 0.0 && u0 > 0.0 {
            Some(eps * e_field * e_field * a / (mu * u0))
        } else {
            None
        };
        let confinement = 2.0 * a / scene.channel.height;
        let solid_wave_time = g0
            .filter(|g| *g > 0.0)
            .map(|g| (scene.solid.density * a * a / g).sqrt());
        let viscous_time = rho * a * a / mu;
        let effects = Effect::ALL
            .iter()
            .map(|e| (e.name().to_string(), fx.has(*e)))
            .collect();

        let mut warnings = Vec::new();
        if reynolds > 0.1 && !fx.has(Effect::FluidInertia) {
            warnings.push(format!(
                "Re = {reynolds:.3} > 0.1 but \"fluid_inertia\" is off: inertia matters at this Re"
            ));
        }
        if reynolds > 1.0 && !fx.has(Effect::Convection) {
            warnings.push(format!("Re = {reynolds:.3} > 1 but \"convection\" is off"));
        }
        if let Some(r) = dep_ratio {
            if r > 0.01 && !fx.has(Effect::Dep) {
                warnings.push(format!("DEP/viscous = {r:.3} > 0.01 but \"dep\" is off: the Maxwell stress would change shape and speed"));
            }
        }
        if scene.electrokinetics.zeta_particle != 0.0
            && fx.has(Effect::Electric)
            && !fx.has(Effect::Electrophoresis)
        {
            warnings.push(
                "zeta_particle != 0 but \"electrophoresis\" is off: the particle slip is ignored"
                    .into(),
            );
        }
        if scene.electrokinetics.zeta_wall != 0.0
            && fx.has(Effect::Electric)
            && !fx.has(Effect::Electroosmosis)
        {
            warnings.push(
                "zeta_wall != 0 but \"electroosmosis\" is off: the wall slip is ignored".into(),
            );
        }
        if fx.has(Effect::Electroosmosis) && scene.electrokinetics.zeta_wall == 0.0 {
            warnings.push("\"electroosmosis\" is on with zeta_wall = 0: it does nothing".into());
        }
        if fx.has(Effect::Electrophoresis) && scene.electrokinetics.zeta_particle == 0.0 {
            warnings
                .push("\"electrophoresis\" is on with zeta_particle = 0: it does nothing".into());
        }
        if !scene.solid.model.is_deformable() {
            // A rigid model ignores deformation: warn only if a G0 would be given somewhere.
        } else if let Some(ca) = capillary {
            if ca < 1e-4 {
                warnings.push(format!("Ca = {ca:.2e} < 1e-4: the particle barely deforms; solid.model = \"rigid\" would be cheaper"));
            }
        }
        if confinement > 0.3 {
            warnings.push(format!(
                "confinement 2a/d = {confinement:.2}: walls strongly retard the particle"
            ));
        }
        if u0 == 0.0 {
            warnings.push(
                "nothing drives the flow (no field with a zeta potential, no shear, no inflow)"
                    .into(),
            );
        }
        EffectReport {
            velocity_scale: u0,
            velocity_scale_source: source,
            radius: a,
            reynolds,
            capillary,
            dep_ratio,
            confinement,
            solid_wave_time,
            viscous_time,
            effects,
            warnings,
        }
    }

    /// Human-readable multi-line report.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        s += &format!(
            "velocity scale U0 = {:.4e} m/s ({})\n",
            self.velocity_scale, self.velocity_scale_source
        );
        s += &format!("particle radius a = {:.4e} m\n", self.radius);
        s += &format!(
            "Reynolds         Re = rho U0 a / mu        = {:.3e}  (fluid_inertia, convection)\n",
            self.reynolds
        );
        match self.capillary {
            Some(c) => {
                s += &format!(
                    "capillary        Ca = mu U0 / (a G0)       = {c:.3e}  (deformability)\n"
                )
            }
            None => s += "capillary        Ca = -                       (rigid particle)\n",
        }
        match self.dep_ratio {
            Some(r) => {
                s += &format!("DEP/viscous      eps E^2 a / (mu U0)      = {r:.3e}  (dep)\n")
            }
            None => s += "DEP/viscous      -                           (no field)\n",
        }
        s += &format!(
            "confinement      2a/d                     = {:.3e}\n",
            self.confinement
        );
        if let Some(t) = self.solid_wave_time {
            s += &format!("solid wave time  sqrt(rho_p a^2/G0)       = {t:.3e} s\n");
        }
        s += &format!(
            "viscous time     rho_f a^2/mu             = {:.3e} s\n",
            self.viscous_time
        );
        let on: Vec<&str> = self
            .effects
            .iter()
            .filter(|e| e.1)
            .map(|e| e.0.as_str())
            .collect();
        let off: Vec<&str> = self
            .effects
            .iter()
            .filter(|e| !e.1)
            .map(|e| e.0.as_str())
            .collect();
        s += &format!(
            "effects on:  {}\n",
            if on.is_empty() {
                "-".into()
            } else {
                on.join(", ")
            }
        );
        s += &format!(
            "effects off: {}\n",
            if off.is_empty() {
                "-".into()
            } else {
                off.join(", ")
            }
        );
        for w in &self.warnings {
            s += &format!("warning: {w}\n");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fig7b_groups_match_design_scales() {
        let r = EffectReport::new(&Scene::default());
        // DESIGN.md §1: U0 = 354 um/s, Re ~ 4e-4.
        assert!(
            (r.velocity_scale - 354e-6).abs() < 1e-6,
            "{}",
            r.velocity_scale
        );
        assert!((r.reynolds - 3.54e-4).abs() < 1e-5);
        // DEP ratio = E a / |zeta_p| = 1e4 * 1e-6 / 0.05 = 0.2.
        assert!((r.dep_ratio.unwrap() - 0.2).abs() < 1e-12);
        // Ca = mu U0 / (a G0) = 1e-3 * 3.54e-4 / (1e-6 * 25) = 0.01416.
        assert!((r.capillary.unwrap() - 0.014160).abs() < 1e-5);
        assert!((r.confinement - 0.04).abs() < 1e-12);
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    }

    #[test]
    fn dep_off_warns() {
        let mut s = Scene::default();
        s.effects.retain(|e| *e != Effect::Dep);
        let r = EffectReport::new(&s);
        assert!(r.warnings.iter().any(|w| w.contains("\"dep\" is off")));
    }
}
