//! Warnings about coupling settings that are valid but known to diverge: `ekfsi check` prints
//! them, and `ekfsi run` prints them before the first window.
//!
//! The estimate is the partitioned iteration's gain on the particle's low modes (README,
//! "Coupling the free capsule"). For a mode of mass M (kg/m: the particle's mass per unit
//! depth), fluid resistance R and Robin damping α (both N s/m², per unit depth), the solid's
//! velocity answers a change δv_k of the fluid's interface velocity by
//!
//! ```text
//! g = (α − R) / (α + c M / dt)      (c = 3/2 for BDF2, 2 for Newmark, M = 0 quasi-static)
//! ```
//!
//! so Dirichlet–Neumann (α = 0) has g = −R dt/(c M). Explicit coupling repeats this map once
//! per window, so it grows when |g| ≥ 1; constant relaxation ω iterates x ↦ x + ω (g − 1)(x −
//! x*), which diverges when |1 − ω (1 − g)| ≥ 1. R = r μ/a × perimeter with the resistance per
//! area r measured on the seed capsule (`cases/examples/coupling_probe.rs resistance`:
//! translation 0.28, rotation 0.66, first bending mode 1.12, in units of μ/a); for other shapes
//! it is an estimate of the right size.

use crate::scene::{InterfaceConditionKind, ParticleShape, Scene, SchemeKind, SolidIntegrator};
use coupler::AccelerationKind;
use std::f64::consts::PI;

/// Fluid resistance per interface area of the seed capsule's low modes, in units of μ/a
/// (measured; see the module docs): (mode, r).
pub const MODE_RESISTANCE: [(&str, f64); 3] = [
    ("translation", 0.28),
    ("rotation", 0.66),
    ("first bending", 1.12),
];

/// Cross-section area (m², per unit depth) and perimeter (m) of the scene's particle.
pub fn particle_area_perimeter(scene: &Scene) -> (f64, f64) {
    let p = &scene.particle;
    match p.shape {
        ParticleShape::Capsule => {
            let a = p.radius.unwrap_or(0.0);
            let straight = (p.length.unwrap_or(0.0) - 2.0 * a).max(0.0);
            (
                2.0 * a * straight + PI * a * a,
                2.0 * straight + 2.0 * PI * a,
            )
        }
        ParticleShape::Circle => {
            let r = p.radius.unwrap_or(0.0);
            (PI * r * r, 2.0 * PI * r)
        }
        ParticleShape::Ellipse => {
            let [a, b] = p.semi_axes.unwrap_or([0.0, 0.0]);
            // Ramanujan's second approximation of the perimeter.
            let h = ((a - b) / (a + b)).powi(2);
            let perimeter = PI * (a + b) * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt()));
            (PI * a * b, perimeter)
        }
    }
}

/// The gain g of the partitioned iteration on each low mode (module docs), in the order of
/// [`MODE_RESISTANCE`]; the bending mode only for a deformable particle.
pub fn mode_gains(scene: &Scene) -> Vec<(&'static str, f64)> {
    let (area, perimeter) = particle_area_perimeter(scene);
    let mu_over_a = scene.fluid.viscosity / scene.particle_radius();
    let alpha = match scene.coupling.interface_condition {
        InterfaceConditionKind::DirichletNeumann => 0.0,
        InterfaceConditionKind::RobinNeumann => scene.robin_coefficient() * perimeter,
    };
    let inertia = if scene
        .effect_set()
        .has(crate::scene::effects::Effect::SolidInertia)
    {
        let c = match scene.solid.integrator {
            SolidIntegrator::Bdf2 => 1.5,
            SolidIntegrator::Newmark => 2.0,
        };
        c * scene.solid.density * area / scene.time.step
    } else {
        0.0
    };
    MODE_RESISTANCE
        .iter()
        .filter(|(mode, _)| *mode != "first bending" || scene.solid.model.is_deformable())
        .map(|&(mode, r)| {
            let resistance = r * mu_over_a * perimeter;
            (mode, (alpha - resistance) / (alpha + inertia))
        })
        .collect()
}

/// The warnings for `scene`, one line each (empty when none applies).
pub fn coupling_warnings(scene: &Scene) -> Vec<String> {
    let gains = mode_gains(scene);
    let mut out = Vec::new();
    let condition = match scene.coupling.interface_condition {
        InterfaceConditionKind::DirichletNeumann => "dirichlet_neumann",
        InterfaceConditionKind::RobinNeumann => "robin_neumann",
    };
    if scene.coupling.scheme == SchemeKind::Explicit {
        if let Some((mode, g)) = gains
            .iter()
            .copied()
            .filter(|(_, g)| g.is_finite())
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .filter(|(_, g)| g.abs() >= 1.0)
        {
            out.push(format!(
                "coupling.scheme = \"explicit\" with {condition}: the estimated partitioned gain \
                 on the particle's {mode} mode is {g:.3} (|g| ≥ 1), so its error grows every \
                 window; use scheme = \"serial_implicit\""
            ));
        } else if scene.solid.model.is_deformable() {
            out.push(format!(
                "coupling.scheme = \"explicit\" on a deformable free particle: the {condition} \
                 gain is below 1 on the low modes, but not on modes shorter than the first \
                 bending mode (fluid resistance above 2α); on the default scene explicit \
                 coupling folds the particle at 1.6 ms; use scheme = \"serial_implicit\""
            ));
        }
    }
    if scene.coupling.acceleration == AccelerationKind::Constant
        && scene.coupling.scheme != SchemeKind::Explicit
    {
        let w = scene.coupling.initial_relaxation;
        if let Some((mode, g, f)) = gains
            .iter()
            .map(|&(mode, g)| (mode, g, (1.0 - w * (1.0 - g)).abs()))
            .filter(|(_, _, f)| f.is_finite())
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .filter(|(_, _, f)| *f >= 1.0)
        {
            let limit = 2.0 / (1.0 - g);
            out.push(format!(
                "coupling.acceleration = \"constant\" with initial_relaxation = {w}: the \
                 relaxed iteration multiplies the {mode} mode's error by {f:.3} (≥ 1) per \
                 iteration (gain {g:.3}); use initial_relaxation < {limit:.3e}, or \
                 acceleration = \"aitken\" / \"iqn_ils\""
            ));
        } else if scene.solid.model.is_deformable() {
            out.push(format!(
                "coupling.acceleration = \"constant\" on a deformable free particle: the low \
                 modes contract, but the short bending modes do not (in the README's coupling \
                 table constant relaxation failed every window at dt = 1e-4 and 1e-5 s); use \
                 acceleration = \"iqn_ils\""
            ));
        }
    }
    out
}
