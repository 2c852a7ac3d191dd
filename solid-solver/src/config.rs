//! Scene-facing configuration of a solid participant (SI units throughout).

use crate::material::{
    LinearElastic, Material, NeoHookean, StVenantKirchhoff, StabilizedNeoHookean, Volumetric,
};
use serde::{Deserialize, Serialize};

/// The particle model: a choice, not an effect (docs/model.md §10).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum MaterialModel {
    /// Incompressible neo-Hookean, `W = G/2 (I_c − 3)`, `J = 1` (mixed P2–P1). G in Pa.
    NeoHookean { shear_modulus: f64 },
    /// Incompressible neo-Hookean (mixed P2–P1) plus the pointwise Jacobian penalty
    /// `κ_s/2 (J − 1)²` ([`crate::material::StabilizedNeoHookean`]): G and κ_s in Pa. The
    /// penalty vanishes on incompressible fields; it suppresses the element-scale mode in
    /// which the discrete J oscillates inside the elements (tests/surface_wrinkling.rs).
    NeoHookeanStabilized {
        shear_modulus: f64,
        jacobian_penalty: f64,
    },
    /// Nearly incompressible neo-Hookean with bulk modulus κ (Pa), mixed P2–P1.
    NeoHookeanNearlyIncompressible {
        shear_modulus: f64,
        bulk_modulus: f64,
    },
    /// Compressible St. Venant–Kirchhoff: μ (Pa), Poisson's ratio ν (−).
    StVenantKirchhoff {
        shear_modulus: f64,
        poisson_ratio: f64,
    },
    /// Linear elasticity: μ (Pa), ν (−).
    LinearElastic {
        shear_modulus: f64,
        poisson_ratio: f64,
    },
    /// Rigid body (3 DOF), see [`crate::rigid::RigidBody`].
    Rigid,
}

impl MaterialModel {
    /// The constitutive law, or `None` for `Rigid`. Errors name the bad field.
    pub fn law(&self) -> Result<Option<Box<dyn Material>>, String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "material: {name} must be a positive finite number (Pa), got {v}"
                ))
            }
        };
        let nu = |v: f64| {
            if v.is_finite() && v > -1.0 && v < 0.5 {
                Ok(())
            } else {
                Err(format!(
                    "material: poisson_ratio must lie in (−1, 0.5), got {v}; for ν → 0.5 use a \
                     neo-Hookean mixed model"
                ))
            }
        };
        Ok(match *self {
            MaterialModel::NeoHookean { shear_modulus } => {
                pos("shear_modulus", shear_modulus)?;
                Some(Box::new(NeoHookean {
                    shear_modulus,
                    volumetric: Volumetric::Incompressible,
                }))
            }
            MaterialModel::NeoHookeanStabilized {
                shear_modulus,
                jacobian_penalty,
            } => {
                pos("shear_modulus", shear_modulus)?;
                if !(jacobian_penalty.is_finite() && jacobian_penalty >= 0.0) {
                    return Err(format!(
                        "material: jacobian_penalty must be a finite number ≥ 0 (Pa), got \
                         {jacobian_penalty}; a few times shear_modulus is typical"
                    ));
                }
                Some(Box::new(StabilizedNeoHookean {
                    shear_modulus,
                    jacobian_penalty,
                }))
            }
            MaterialModel::NeoHookeanNearlyIncompressible {
                shear_modulus,
                bulk_modulus,
            } => {
                pos("shear_modulus", shear_modulus)?;
                pos("bulk_modulus", bulk_modulus)?;
                Some(Box::new(NeoHookean {
                    shear_modulus,
                    volumetric: Volumetric::Penalty { bulk_modulus },
                }))
            }
            MaterialModel::StVenantKirchhoff {
                shear_modulus,
                poisson_ratio,
            } => {
                pos("shear_modulus", shear_modulus)?;
                nu(poisson_ratio)?;
                Some(Box::new(StVenantKirchhoff::from_shear_poisson(
                    shear_modulus,
                    poisson_ratio,
                )))
            }
            MaterialModel::LinearElastic {
                shear_modulus,
                poisson_ratio,
            } => {
                pos("shear_modulus", shear_modulus)?;
                nu(poisson_ratio)?;
                Some(Box::new(LinearElastic::from_shear_poisson(
                    shear_modulus,
                    poisson_ratio,
                )))
            }
            MaterialModel::Rigid => None,
        })
    }
}

pub use crate::kinematics::TimeIntegration;

/// Zero displacement of some components on a named boundary part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Support {
    /// Boundary part name (e.g. "clamped").
    pub part: String,
    /// Fix the x component.
    pub fix_x: bool,
    /// Fix the y component.
    pub fix_y: bool,
}

impl Support {
    /// Both components fixed.
    pub fn clamped(part: &str) -> Self {
        Support {
            part: part.to_string(),
            fix_x: true,
            fix_y: true,
        }
    }
}

/// A dead-load traction (Pa, force per reference length per unit depth) on a part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EdgeTraction {
    /// Boundary part name.
    pub part: String,
    /// Traction vector (Pa) per unit reference length.
    pub traction: [f64; 2],
}

/// Newton settings (tolerances on the nondimensional residual, see
/// [`crate::hyperelastic`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NewtonSettings {
    /// Iteration limit per step.
    pub max_iterations: usize,
    /// Converged when `|r| ≤ rel_tol · max(|r₀|, |f_ext|)` ...
    pub rel_tol: f64,
    /// ... or `|r| ≤ abs_tol`.
    pub abs_tol: f64,
    /// Backtracking halvings allowed per iteration.
    pub max_line_search: usize,
    /// Line-search acceptance: ≤ 1 requires a decrease of the residual norm;
    /// > 1 accepts any admissible step that grows it by less than this factor
    /// (slender bodies under large rotation need ~1e4, see [`crate::hyperelastic`]).
    pub max_residual_growth: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            max_iterations: 30,
            rel_tol: 1e-10,
            abs_tol: 1e-13,
            max_line_search: 12,
            max_residual_growth: 1.0,
        }
    }
}

/// Everything a scene says about its particle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolidConfig {
    /// Constitutive model (or `Rigid`).
    pub material: MaterialModel,
    /// Density ρ_p (kg/m³).
    pub density: f64,
    /// Time integration ([`crate::kinematics`]).
    pub time_integration: TimeIntegration,
    /// Dirichlet supports (empty: free-floating body).
    pub supports: Vec<Support>,
    /// Gravity (m/s²), body force ρ g.
    pub gravity: [f64; 2],
    /// Dead-load edge tractions.
    pub tractions: Vec<EdgeTraction>,
    /// Newton settings.
    pub newton: NewtonSettings,
    /// Triangle quadrature degree (4 is exact for the P2 mass matrix on straight elements).
    pub quadrature_degree: usize,
}

impl SolidConfig {
    /// A free-floating particle (no supports, no body load) with BDF2 (L-stable, see
    /// [`crate::kinematics`]).
    pub fn free_particle(material: MaterialModel, density: f64) -> Self {
        SolidConfig {
            material,
            density,
            time_integration: TimeIntegration::Bdf2,
            supports: Vec::new(),
            gravity: [0.0, 0.0],
            tractions: Vec::new(),
            newton: NewtonSettings::default(),
            quadrature_degree: 4,
        }
    }
}
