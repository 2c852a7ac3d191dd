//! Scene files: what a coupled run simulates, in SI units, read from TOML.
//!
//! The built-in default ([`DEFAULT_SCENE_TOML`], printed by `ekfsi scene --template`) is the
//! seed's figure 7b setup and documents every field with its unit. Unknown keys are rejected
//! with the nearest valid name; [`Scene::validate`] (`validate.rs`, one function a section)
//! checks ranges, the effect "needs" rules (the vocabulary in the template,
//! `cases/scenes/default.toml`; the model in `docs/model.md`) and the particle's placement in
//! the channel. A Gmsh `mesh.file` is read and checked later, by the prepare step
//! (`system/prepare.rs`).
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
mod validate;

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

    /// Reads and parses a scene file (no validation); a relative `mesh.file` is resolved
    /// against the scene's folder. Errors: one line, prefixed by the file name.
    pub fn read(path: &Path) -> Result<Scene, Vec<String>> {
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
        Ok(scene)
    }

    /// Reads, parses and validates a scene file ([`Scene::read`], then [`Scene::validate`]:
    /// the values only; `system::prepare::load` also checks a `mesh.file`). Errors: one line
    /// each, prefixed by the file name.
    pub fn load(path: &Path) -> Result<Scene, Vec<String>> {
        let name = path.display().to_string();
        let scene = Scene::read(path)?;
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
