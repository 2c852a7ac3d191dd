//! The one place that maps an acceleration's name to its type: [`AccelerationKind`] (the
//! names, as the scene's `coupling.acceleration` writes them) and [`AccelerationChoice`] (a
//! kind with its settings, built into a boxed [`Acceleration`]).

use serde::{Deserialize, Serialize};

use super::{
    Acceleration, Aitken, AitkenConfig, ConstantRelaxation, IqnIls, IqnIlsConfig, IqnImvj,
    IqnImvjConfig, RigidModeCorrection, RigidModeCorrectionConfig,
};

/// The accelerations of the coupling fixed point, by name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelerationKind {
    /// Constant under-relaxation by `initial_relaxation`.
    Constant,
    /// Aitken's dynamic relaxation starting from `initial_relaxation`.
    Aitken,
    /// Interface quasi-Newton, inverse least squares (columns reused across windows).
    #[default]
    IqnIls,
    /// Interface quasi-Newton, inverse multi-vector Jacobian.
    IqnImvj,
    /// Rigid-mode coarse-space Newton plus Aitken on the deformation (free-floating bodies).
    RigidModes,
}

impl AccelerationKind {
    /// Every kind, in the order of the docs.
    pub const ALL: [AccelerationKind; 5] = [
        AccelerationKind::Constant,
        AccelerationKind::Aitken,
        AccelerationKind::IqnIls,
        AccelerationKind::IqnImvj,
        AccelerationKind::RigidModes,
    ];

    /// The name a scene writes (`coupling.acceleration = "iqn_ils"`).
    pub fn name(self) -> &'static str {
        match self {
            AccelerationKind::Constant => "constant",
            AccelerationKind::Aitken => "aitken",
            AccelerationKind::IqnIls => "iqn_ils",
            AccelerationKind::IqnImvj => "iqn_imvj",
            AccelerationKind::RigidModes => "rigid_modes",
        }
    }

    /// This kind with its type's default settings (constant relaxation: 0.5).
    pub fn defaults(self) -> AccelerationChoice {
        match self {
            AccelerationKind::Constant => AccelerationChoice::Constant { relaxation: 0.5 },
            AccelerationKind::Aitken => AccelerationChoice::Aitken(AitkenConfig::default()),
            AccelerationKind::IqnIls => AccelerationChoice::IqnIls(IqnIlsConfig::default()),
            AccelerationKind::IqnImvj => AccelerationChoice::IqnImvj(IqnImvjConfig::default()),
            AccelerationKind::RigidModes => {
                AccelerationChoice::RigidModes(RigidModeCorrectionConfig::default())
            }
        }
    }
}

impl std::fmt::Display for AccelerationKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for AccelerationKind {
    type Err = String;

    /// A kind from its name; `-` may stand for `_` (`iqn-ils`).
    fn from_str(s: &str) -> Result<Self, String> {
        let n = s.trim().replace('-', "_");
        AccelerationKind::ALL
            .into_iter()
            .find(|k| k.name() == n)
            .ok_or_else(|| {
                let names: Vec<&str> = AccelerationKind::ALL.iter().map(|k| k.name()).collect();
                format!(
                    "unknown acceleration '{s}': expected one of {}",
                    names.join(", ")
                )
            })
    }
}

/// An acceleration with its settings, before it is built.
#[derive(Clone, Debug)]
pub enum AccelerationChoice {
    /// Constant under-relaxation by `relaxation`.
    Constant {
        relaxation: f64,
    },
    Aitken(AitkenConfig),
    IqnIls(IqnIlsConfig),
    IqnImvj(IqnImvjConfig),
    RigidModes(RigidModeCorrectionConfig),
}

impl AccelerationChoice {
    /// Which kind this is.
    pub fn kind(&self) -> AccelerationKind {
        match self {
            AccelerationChoice::Constant { .. } => AccelerationKind::Constant,
            AccelerationChoice::Aitken(_) => AccelerationKind::Aitken,
            AccelerationChoice::IqnIls(_) => AccelerationKind::IqnIls,
            AccelerationChoice::IqnImvj(_) => AccelerationKind::IqnImvj,
            AccelerationChoice::RigidModes(_) => AccelerationKind::RigidModes,
        }
    }

    /// Sets the first iteration's relaxation factor (every kind has one).
    pub fn with_initial_relaxation(mut self, omega: f64) -> Self {
        match &mut self {
            AccelerationChoice::Constant { relaxation } => *relaxation = omega,
            AccelerationChoice::Aitken(c) => c.initial_relaxation = omega,
            AccelerationChoice::IqnIls(c) => c.initial_relaxation = omega,
            AccelerationChoice::IqnImvj(c) => c.initial_relaxation = omega,
            AccelerationChoice::RigidModes(c) => c.initial_relaxation = omega,
        }
        self
    }

    /// The acceleration. `reference_coords` (flat interface coordinates, m) is used by the
    /// rigid-mode correction only.
    pub fn build(self, reference_coords: Vec<f64>) -> Box<dyn Acceleration> {
        match self {
            AccelerationChoice::Constant { relaxation } => {
                Box::new(ConstantRelaxation::new(relaxation))
            }
            AccelerationChoice::Aitken(c) => Box::new(Aitken::new(c)),
            AccelerationChoice::IqnIls(c) => Box::new(IqnIls::new(c)),
            AccelerationChoice::IqnImvj(c) => Box::new(IqnImvj::new(c)),
            AccelerationChoice::RigidModes(c) => {
                Box::new(RigidModeCorrection::new(c, reference_coords))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back() {
        for k in AccelerationKind::ALL {
            assert_eq!(k.name().parse::<AccelerationKind>(), Ok(k));
            assert_eq!(
                k.name().replace('_', "-").parse::<AccelerationKind>(),
                Ok(k)
            );
            assert_eq!(k.defaults().kind(), k);
        }
        let e = "iqn".parse::<AccelerationKind>().unwrap_err();
        assert!(e.contains("iqn_ils") && e.contains("rigid_modes"), "{e}");
    }
}
