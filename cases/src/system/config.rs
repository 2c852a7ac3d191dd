//! Scene → solver inputs: what each solver and the coupler are given for a scene (mesh
//! sizing, fluid parameters, effects and boundary conditions, the solid model and its
//! integrator, the interface condition, the acceleration, the window-size control).

use crate::scene::effects::Effect;
use crate::scene::report::EffectReport;
use crate::scene::{InterfaceConditionKind, ParticleShape, Scene, SolidIntegrator, SolidModel};
use fem_kernel::meshgen::{self, MeshSizing, ParticleSpec};
use fluid_solver::{
    FlowBoundaryConditions, FluidBoundaryKind, FluidEffects, FluidParams, InflowProfile,
};
use solid_solver::{MaterialModel, SolidConfig, TimeIntegration};

/// Mesh sizing of a scene.
pub fn sizing(scene: &Scene) -> MeshSizing {
    MeshSizing {
        h_interface: scene.particle_spacing(),
        h_far: scene.far_spacing().max(scene.particle_spacing()),
        growth: 0.15,
    }
}

pub(crate) fn particle_spec(scene: &Scene) -> ParticleSpec {
    let p = &scene.particle;
    let shape = match p.shape {
        ParticleShape::Capsule => meshgen::ParticleShape::Capsule {
            length: p.length.unwrap_or(0.0),
            radius: p.radius.unwrap_or(0.0),
        },
        ParticleShape::Circle => meshgen::ParticleShape::Circle {
            radius: p.radius.unwrap_or(0.0),
        },
        ParticleShape::Ellipse => meshgen::ParticleShape::Ellipse {
            semi_axes: p.semi_axes.unwrap_or([0.0, 0.0]),
        },
    };
    ParticleSpec {
        shape,
        centre: p.centre,
        angle: p.angle_deg.to_radians(),
    }
}

/// Fluid parameters of a scene (SI).
pub fn fluid_params(scene: &Scene) -> FluidParams {
    let r = EffectReport::new(scene);
    FluidParams {
        density: scene.fluid.density,
        viscosity: scene.fluid.viscosity,
        permittivity: scene.fluid.permittivity,
        zeta_particle: scene.electrokinetics.zeta_particle,
        zeta_wall: scene.electrokinetics.zeta_wall,
        length_scale: scene.particle_radius(),
        velocity_scale: if r.solver_velocity_scale > 0.0 {
            r.solver_velocity_scale
        } else {
            1e-4
        },
    }
}

/// Fluid effects of a scene.
pub fn fluid_effects(scene: &Scene) -> FluidEffects {
    let fx = scene.effect_set();
    FluidEffects {
        electric: fx.has(Effect::Electric),
        electrophoresis: fx.has(Effect::Electrophoresis),
        electroosmosis: fx.has(Effect::Electroosmosis),
        dep: fx.has(Effect::Dep),
        fluid_inertia: fx.has(Effect::FluidInertia),
        convection: fx.has(Effect::Convection),
        shear_flow: fx.has(Effect::ShearFlow),
        pressure_flow: fx.has(Effect::PressureFlow),
    }
}

/// Flow boundary conditions of a scene.
pub fn flow_bc(scene: &Scene) -> FlowBoundaryConditions {
    let fx = scene.effect_set();
    let mut bc = FlowBoundaryConditions::seed_channel();
    if fx.has(Effect::ShearFlow) {
        let u = scene.flow.wall_speed.unwrap_or(0.0);
        bc = bc
            .with(
                "wall_top",
                FluidBoundaryKind::MovingWall { velocity: [u, 0.0] },
            )
            .with(
                "wall_bottom",
                FluidBoundaryKind::MovingWall {
                    velocity: [-u, 0.0],
                },
            );
    }
    if fx.has(Effect::PressureFlow) {
        if let Some(u) = scene.flow.mean_inflow_velocity {
            bc = bc.with(
                "inlet",
                FluidBoundaryKind::Inflow(InflowProfile::Parabolic {
                    max_velocity: 1.5 * u,
                }),
            );
        } else if let Some(dp) = scene.flow.pressure_drop {
            bc = bc.with("inlet", FluidBoundaryKind::NormalFlow { pressure: dp });
        }
    }
    bc
}

/// The solid's Newton tolerance (relative to its load, see
/// [`solid_solver::NewtonSettings::rel_tol`]) tied to the coupling tolerance:
/// `10⁻⁴ × coupling.relative_tolerance`, within [1e-10, 1e-6].
///
/// The coupling residual is a displacement measured against the window increment; the solid's
/// displacement error after Newton is about its residual through the step operator, and the
/// response of that operator to the whole load is at most of the order of the window increment.
/// So a solid solved to 10⁻⁴ of the coupling tolerance changes the converged interface by
/// ≲ 10⁻⁴ of what the coupling accepts, while the outer convergence check stays on the true
/// (evaluated) residual. Measured on fig. 7b (dt = 2e-4 s, 20 windows, 91 solid solves;
/// coupling 1e-4 → solid 1e-8 instead of the solver's default 1e-10): chord steps per solve
/// 5.5 → 4.2 (7.8 before the slow-chord refactorisation rule), same iterations per window,
/// same centroid and mean velocity to 5 digits. 10⁻³ (solid 1e-7, 3.7 chord steps) also worked
/// there, but the G0 = 12.5 Pa / 30 kV/m hard case, which is sensitive to any perturbation
/// near t = 1.7 ms, then accepted a state with an inverted solid element.
pub fn solid_newton_tolerance(scene: &Scene) -> f64 {
    (1e-4 * scene.coupling.relative_tolerance).clamp(1e-10, 1e-6)
}

pub(crate) fn solid_config(scene: &Scene) -> SolidConfig {
    let s = &scene.solid;
    let g = s.shear_modulus.unwrap_or(0.0);
    let material = match s.model {
        SolidModel::NeoHookean => MaterialModel::NeoHookean { shear_modulus: g },
        SolidModel::NeoHookeanNearlyIncompressible => {
            MaterialModel::NeoHookeanNearlyIncompressible {
                shear_modulus: g,
                bulk_modulus: s.bulk_modulus.unwrap_or(0.0),
            }
        }
        SolidModel::NeoHookeanStabilized => MaterialModel::NeoHookeanStabilized {
            shear_modulus: g,
            jacobian_penalty: s.jacobian_penalty.unwrap_or(10.0 * g),
        },
        SolidModel::Svk => MaterialModel::StVenantKirchhoff {
            shear_modulus: g,
            poisson_ratio: s.poisson_ratio.unwrap_or(0.0),
        },
        SolidModel::Linear => MaterialModel::LinearElastic {
            shear_modulus: g,
            poisson_ratio: s.poisson_ratio.unwrap_or(0.0),
        },
        SolidModel::Rigid => MaterialModel::Rigid,
    };
    let mut c = SolidConfig::free_particle(material, s.density);
    c.newton.rel_tol = solid_newton_tolerance(scene);
    c.time_integration = solid_time_integration(scene);
    c
}

/// The solid's time integrator of a scene: quasi-static without the "solid_inertia" effect
/// (scene validation admits that only under the Robin–Neumann interface condition), else
/// `solid.integrator`.
pub fn solid_time_integration(scene: &Scene) -> TimeIntegration {
    if !scene.effect_set().has(Effect::SolidInertia) {
        return TimeIntegration::QuasiStatic;
    }
    match scene.solid.integrator {
        SolidIntegrator::Bdf2 => TimeIntegration::Bdf2,
        SolidIntegrator::Newmark => TimeIntegration::NewmarkAverageAcceleration,
    }
}

/// The coupler's interface condition of a scene (Robin damping α₀ from
/// [`Scene::robin_coefficient`]).
pub fn interface_condition(scene: &Scene) -> coupler::InterfaceCondition {
    match scene.coupling.interface_condition {
        InterfaceConditionKind::DirichletNeumann => coupler::InterfaceCondition::DirichletNeumann,
        InterfaceConditionKind::RobinNeumann => coupler::InterfaceCondition::RobinNeumann {
            damping: coupler::InterfaceDamping::PerArea(scene.robin_coefficient()),
        },
    }
}

/// The acceleration a scene asks for (public so that studies can swap accelerations on one
/// built system with [`coupler::Coupler::replace_acceleration`]); the name → type mapping is
/// the coupler's ([`coupler::AccelerationChoice::build`]).
pub fn acceleration(scene: &Scene, reference: Vec<f64>) -> Box<dyn coupler::Acceleration> {
    use coupler::AccelerationChoice;
    let c = &scene.coupling;
    let mut choice = c
        .acceleration
        .defaults()
        .with_initial_relaxation(c.initial_relaxation);
    match &mut choice {
        AccelerationChoice::IqnIls(cfg) => {
            let u = iqn_ils_unlearned_relaxation(scene);
            cfg.max_used_iterations = c.max_used_iterations;
            cfg.time_windows_reused = c.time_windows_reused;
            cfg.filter_limit = c.filter_limit;
            cfg.unlearned_relaxation = u.complement;
            cfg.rigid_mode_relaxation = u.rigid_modes;
        }
        AccelerationChoice::RigidModes(cfg) => {
            cfg.initial_relaxation = c.initial_relaxation.max(0.1);
        }
        _ => {}
    }
    choice.build(reference)
}

/// The unlearned IQN-ILS step of a scene (on the whole complement, and on the rigid modes
/// when they get their own): from the deformation modes' Dirichlet–Neumann gain μ/(G0·dt),
/// the viscous relaxation time of the soft capsule over the window. Under Dirichlet–Neumann,
/// when that gain is ≤ 0.5 only the rigid modes (gain ≈ dt·ξ/M) need a small factor:
/// (0.5, 0.05); else 0.1 on everything. Under Robin–Neumann the damping already makes the
/// plain iteration contract on the rigid and long-wave modes, so no rigid-mode split: 0.5
/// while the gain is ≤ 2, else 0.1. The measurements behind these thresholds are in the
/// header of `cases/examples/coupling_probe.rs`.
pub fn iqn_ils_unlearned_relaxation(scene: &Scene) -> UnlearnedRelaxation {
    let deformation_gain = match (scene.solid.model.is_deformable(), scene.solid.shear_modulus) {
        (true, Some(g)) if g > 0.0 => scene.fluid.viscosity / (g * scene.time.step),
        _ => f64::INFINITY,
    };
    let robin = scene.coupling.interface_condition == InterfaceConditionKind::RobinNeumann;
    let (complement, rigid_modes) = match (robin, deformation_gain) {
        (true, g) if g <= 2.0 => (0.5, None),
        (true, _) => (0.1, None),
        (false, g) if g <= 0.5 => (0.5, Some(0.05)),
        (false, _) => (0.1, None),
    };
    UnlearnedRelaxation {
        complement,
        rigid_modes,
    }
}

/// The unlearned IQN-ILS step factors of a scene ([`iqn_ils_unlearned_relaxation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnlearnedRelaxation {
    /// On the complement of the columns' span (`IqnIlsConfig::unlearned_relaxation`).
    pub complement: f64,
    /// On the rigid modes, when they get their own (`IqnIlsConfig::rigid_mode_relaxation`).
    pub rigid_modes: Option<f64>,
}

/// The coupler's window-size control from `time.tolerance` (`None`: fixed step). The solid
/// and fluid integrators are second order (BDF2; Newmark average acceleration).
pub fn time_error_control(scene: &Scene) -> Option<coupler::TimeErrorControl> {
    let t = &scene.time;
    t.tolerance
        .map(|tol| coupler::TimeErrorControl::new(tol, 2, t.min_step(), t.max_step()))
}
