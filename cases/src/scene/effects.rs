//! Effects: one vocabulary for scenes, solvers and reports (listed with their meaning in the
//! scene template, `cases/scenes/default.toml`). What a scene's effects amount to (the
//! dimensionless groups, warnings) is the effect report, `report.rs`.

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

    /// Effects this one needs (e.g. electrophoresis needs the potential solve).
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
