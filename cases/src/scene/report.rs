//! The effect report of a scene: its dimensionless groups (Re, Ca, the DEP ratio, 2a/d), the
//! drive of the particle, what is on, and warnings when an effect that is off would matter.

use crate::scene::effects::Effect;
use crate::scene::Scene;
use serde::Serialize;

/// One thing that drives the flow or loads the particle, with its velocity scale and its
/// capillary number (drive stress over the shear modulus).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Drive {
    /// "electrophoresis", "electroosmosis", "dep", "shear", "inflow", "pressure".
    pub name: String,
    /// Velocity scale, m/s.
    pub velocity: f64,
    /// How the velocity scale is formed (e.g. "ε|ζₚ|E/μ").
    pub velocity_formula: String,
    /// Capillary number of this drive (None for a rigid particle).
    pub capillary: Option<f64>,
    /// How the capillary number is formed (e.g. "μγ̇/G₀").
    pub capillary_formula: String,
}

/// Dimensionless groups and effect status of a scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EffectReport {
    /// Velocity scale U0, m/s: that of the strongest drive (largest velocity scale).
    pub velocity_scale: f64,
    /// What U0 is (the drive's name and formula).
    pub velocity_scale_source: String,
    /// The velocity the fluid solver is nondimensionalised with, m/s (first of: the
    /// electrophoretic, electroosmotic, wall, inflow, Poiseuille velocity; 0 when none).
    pub solver_velocity_scale: f64,
    /// Every drive present in the scene (field with ζ, field alone for DEP, shear, inflow).
    pub drives: Vec<Drive>,
    /// Particle radius a, m.
    pub radius: f64,
    /// Reynolds number ρ_f U0 a / μ.
    pub reynolds: f64,
    /// Largest capillary number over the drives (None for a rigid particle or no drive).
    pub capillary: Option<f64>,
    /// DEP-to-viscous stress ratio εE²a/(μU) against the strongest non-DEP drive (None
    /// without a field or when DEP is the only drive).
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
        let d = scene.channel.height;
        let zp = scene.electrokinetics.zeta_particle.abs();
        let zw = scene.electrokinetics.zeta_wall.abs();
        let g0 = if scene.solid.model.is_deformable() {
            scene.solid.shear_modulus.filter(|g| *g > 0.0)
        } else {
            None
        };
        let poiseuille = scene
            .flow
            .pressure_drop
            .map(|dp| dp.abs() * d * d / (12.0 * mu * scene.channel.length));

        // Drives: a velocity scale and the stress it puts on the particle, over G0.
        let mut drives = Vec::new();
        let mut drive = |name: &str, u: f64, uf: &str, stress: f64, cf: &str| {
            drives.push(Drive {
                name: name.into(),
                velocity: u,
                velocity_formula: uf.into(),
                capillary: g0.map(|g| stress / g),
                capillary_formula: cf.into(),
            })
        };
        if e_field > 0.0 && zp > 0.0 && fx.has(Effect::Electrophoresis) {
            let u = eps * zp * e_field / mu;
            drive("electrophoresis", u, "ε|ζₚ|E/μ", mu * u / a, "μU/(aG₀)");
        }
        if e_field > 0.0 && zw > 0.0 && fx.has(Effect::Electroosmosis) {
            let u = eps * zw * e_field / mu;
            drive("electroosmosis", u, "ε|ζ_w|E/μ", mu * u / a, "μU/(aG₀)");
        }
        if e_field > 0.0 && fx.has(Effect::Dep) {
            // The Maxwell stress εE² moves and deforms the particle by itself: U ~ εE²a/μ.
            drive(
                "dep",
                eps * e_field * e_field * a / mu,
                "εE²a/μ",
                eps * e_field * e_field,
                "εE²/G₀",
            );
        }
        if fx.has(Effect::ShearFlow) {
            if let Some(uw) = scene.flow.wall_speed.filter(|u| *u != 0.0) {
                // Walls at ±U over the height d: γ̇ = 2U/d; the particle sees γ̇a.
                let gdot = 2.0 * uw.abs() / d;
                drive("shear", gdot * a, "γ̇a, γ̇ = 2U/d", mu * gdot, "μγ̇/G₀");
            }
        }
        if fx.has(Effect::PressureFlow) {
            if let Some(u) = scene.flow.mean_inflow_velocity.filter(|u| *u != 0.0) {
                drive(
                    "inflow",
                    u.abs(),
                    "mean inflow velocity",
                    mu * u.abs() / a,
                    "μU/(aG₀)",
                );
            } else if let Some(u) = poiseuille.filter(|u| *u > 0.0) {
                drive("pressure", u, "Δp d²/(12μL)", mu * u / a, "μU/(aG₀)");
            }
        }
        let strongest = drives
            .iter()
            .max_by(|x, y| x.velocity.total_cmp(&y.velocity));
        let (u0, source) = match strongest {
            Some(dr) => (dr.velocity, format!("{} {}", dr.name, dr.velocity_formula)),
            None => (0.0, "none (nothing drives the flow)".to_string()),
        };
        // The solver's scale keeps its historical order so that results do not change.
        let solver_velocity_scale = if e_field > 0.0 && zp > 0.0 {
            eps * zp * e_field / mu
        } else if e_field > 0.0 && zw > 0.0 {
            eps * zw * e_field / mu
        } else if let Some(u) = scene.flow.wall_speed {
            u.abs()
        } else if let Some(u) = scene.flow.mean_inflow_velocity {
            u.abs()
        } else {
            poiseuille.unwrap_or(0.0)
        };
        let reynolds = rho * u0 * a / mu;
        let capillary = drives
            .iter()
            .filter_map(|dr| dr.capillary)
            .fold(None, |m: Option<f64>, c| Some(m.map_or(c, |m| m.max(c))));
        let other = drives
            .iter()
            .filter(|dr| dr.name != "dep")
            .map(|dr| dr.velocity)
            .fold(0.0, f64::max);
        let dep_ratio =
            (e_field > 0.0 && other > 0.0).then(|| eps * e_field * e_field * a / (mu * other));
        let confinement = 2.0 * a / d;
        let solid_wave_time = g0.map(|g| (scene.solid.density * a * a / g).sqrt());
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
        if e_field > 0.0 && !fx.has(Effect::Dep) {
            match dep_ratio {
                Some(r) if r > 0.01 => warnings.push(format!("DEP/viscous = {r:.3} > 0.01 but \"dep\" is off: the Maxwell stress would change shape and speed")),
                None if drives.is_empty() => warnings.push("a field is applied but \"dep\" is off and no ζ slip is on: the Maxwell stress would be the only drive".into()),
                _ => {}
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
        if let Some(ca) = capillary {
            // Every drive's capillary number is small: only then is a rigid model as good.
            if ca < 1e-4 {
                warnings.push(format!("largest capillary number {ca:.2e} < 1e-4 (every drive): the particle barely deforms; solid.model = \"rigid\" would be cheaper"));
            }
        }
        if confinement > 0.3 {
            warnings.push(format!(
                "confinement 2a/d = {confinement:.2}: walls strongly retard the particle"
            ));
        }
        if drives.is_empty() {
            warnings.push("nothing drives the flow (no field, no shear, no inflow)".into());
        }
        EffectReport {
            velocity_scale: u0,
            velocity_scale_source: source,
            solver_velocity_scale,
            drives,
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

    /// The drive called `name`, if present.
    pub fn drive(&self, name: &str) -> Option<&Drive> {
        self.drives.iter().find(|d| d.name == name)
    }

    /// Human-readable multi-line report.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        s += &format!(
            "velocity scale U0 = {:.4e} m/s ({})\n",
            self.velocity_scale, self.velocity_scale_source
        );
        for d in &self.drives {
            s += &format!(
                "drive {:<16} U = {:<16} = {:.3e} m/s   Ca = {:<9} = {}\n",
                d.name,
                d.velocity_formula,
                d.velocity,
                d.capillary_formula,
                d.capillary
                    .map(|c| format!("{c:.3e}"))
                    .unwrap_or_else(|| "- (rigid particle)".into())
            );
        }
        s += &format!("particle radius a = {:.4e} m\n", self.radius);
        s += &format!(
            "Reynolds         Re = ρ U0 a / μ          = {:.3e}  (fluid_inertia, convection)\n",
            self.reynolds
        );
        match self.capillary {
            Some(c) => {
                s += &format!(
                    "capillary        Ca = max over drives     = {c:.3e}  (deformability)\n"
                )
            }
            None => {
                s += "capillary        Ca = -                     (rigid particle or no drive)\n"
            }
        }
        match self.dep_ratio {
            Some(r) => {
                s += &format!("DEP/viscous      εE²a / (μU)             = {r:.3e}  (dep)\n")
            }
            None => s += "DEP/viscous      -                          (no field, or DEP is the only drive)\n",
        }
        s += &format!(
            "confinement      2a/d                     = {:.3e}\n",
            self.confinement
        );
        if let Some(t) = self.solid_wave_time {
            s += &format!("solid wave time  √(ρₚa²/G0)               = {t:.3e} s\n");
        }
        s += &format!(
            "viscous time     ρ a²/μ                   = {:.3e} s\n",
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
        // The default scene: U0 = ε ζ_p E / μ = 7.08e-10 · 0.05 · 1e4 / 1e-3 = 354 µm/s,
        // Re = ρ U0 a / μ ≈ 4e-4.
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

    /// A DEP-only scene (ζₚ = 0, E = 20 kV/m) with a soft disk: the Maxwell stress is the
    /// drive (U = εE²a/μ), its capillary number εE²/G₀ is reported, and nothing suggests a
    /// rigid particle or says that nothing drives the flow.
    #[test]
    fn dep_alone_drives_and_a_soft_disk_is_not_called_rigid() {
        let mut s = Scene::default();
        s.particle.shape = crate::scene::ParticleShape::Circle;
        s.electrokinetics.zeta_particle = 0.0;
        s.electrokinetics.field_strength = Some(20e3);
        s.electrokinetics.potential_difference = None;
        s.effects.retain(|e| *e != Effect::Electrophoresis);
        let r = EffectReport::new(&s);
        let eps = s.fluid.permittivity;
        let dep = r.drive("dep").expect("DEP is a drive");
        assert!((dep.velocity - eps * 4e8 * 1e-6 / 1e-3).abs() < 1e-12);
        assert_eq!(r.velocity_scale, dep.velocity);
        assert!(
            r.velocity_scale_source.starts_with("dep"),
            "{}",
            r.velocity_scale_source
        );
        // εE²/G0 = 7.08e-10 × 4e8 / 25 = 0.0113.
        let ca = dep.capillary.unwrap();
        assert!((ca - eps * 4e8 / 25.0).abs() < 1e-12, "{ca}");
        assert_eq!(r.capillary, Some(ca));
        let text = r.to_text();
        assert!(text.contains("εE²/G₀"), "{text}");
        assert!(!text.contains("nothing drives"), "{text}");
        assert!(!text.contains("rigid\" would be cheaper"), "{text}");
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    }

    /// The shear scene of seed fig. 2 (Ca = 0.05) reports the shear capillary number μγ̇/G₀
    /// with γ̇ = 2U/d, not μU/(aG₀) from the wall speed.
    #[test]
    fn shear_scene_reports_the_shear_capillary_number() {
        let s = crate::scene::library::by_name("fig2_ca0.05")
            .unwrap()
            .parse()
            .unwrap();
        let r = EffectReport::new(&s);
        let sh = r.drive("shear").expect("shear is a drive");
        let gdot = 2.0 * s.flow.wall_speed.unwrap() / s.channel.height;
        let ca = sh.capillary.unwrap();
        assert!((ca - s.fluid.viscosity * gdot / s.solid.shear_modulus.unwrap()).abs() < 1e-15);
        assert!((ca - 0.05).abs() < 1e-12, "{ca}");
        assert_eq!(sh.capillary_formula, "μγ̇/G₀");
        assert!((r.velocity_scale - gdot * s.particle_radius()).abs() < 1e-18);
    }

    /// Electrophoresis: U0 = ε|ζₚ|E/μ and Ca = μU0/(aG0); an electroosmotic scene uses ζ_w.
    #[test]
    fn electrokinetic_drives_use_their_zeta() {
        let r = EffectReport::new(&Scene::default());
        let ep = r.drive("electrophoresis").unwrap();
        assert!((ep.velocity - 354e-6).abs() < 1e-6);
        assert!((ep.capillary.unwrap() - 0.014160).abs() < 1e-5);
        let s = crate::scene::library::by_name("fig12_eof_d50")
            .unwrap()
            .parse()
            .unwrap();
        let r = EffectReport::new(&s);
        let eo = r
            .drive("electroosmosis")
            .expect("wall slip drives the flow");
        let u = s.fluid.permittivity * s.electrokinetics.zeta_wall.abs() * s.field_strength()
            / s.fluid.viscosity;
        assert!((eo.velocity - u).abs() < 1e-15);
        assert!(r.drive("electrophoresis").is_none());
        assert!(!r.to_text().contains("nothing drives"));
    }
}
