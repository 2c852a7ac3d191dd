//! Coupling study on the synthetic free-floating-body model: mean coupling iterations per
//! window for each acceleration and time step (the gains of docs/architecture.md, "Coupling a free particle", measured). Callable
//! from the CLI (`ekfsi bench`) and printed by `coupler/benches/acceleration.rs`.

use std::sync::Arc;

use crate::acceleration::{Acceleration, AccelerationChoice, AccelerationKind, IqnIlsConfig};
use crate::scheme::{CouplingConfig, SchemeKind};
use crate::synthetic::{FreeFloatingModel, FreeFloatingParams, SyntheticFluid, SyntheticSolid};
use crate::transport::ParticipantLink;
use crate::window::Coupler;

/// One row of the study.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyRow {
    /// Acceleration label.
    pub acceleration: String,
    /// Scheme.
    pub scheme: SchemeKind,
    /// Time step, s.
    pub dt: f64,
    /// Largest plain Dirichlet–Neumann gain (rigid modes), dimensionless.
    pub rigid_gain: f64,
    /// Largest deformation-mode gain.
    pub deformation_gain: f64,
    /// Windows that converged before the first failure.
    pub windows_converged: usize,
    /// Windows attempted.
    pub windows: usize,
    /// Mean iterations per converged window.
    pub mean_iterations: f64,
    /// Mean iterations over the second half of the run (reuse effect).
    pub mean_iterations_late: f64,
}

/// Labels of the accelerations the study compares.
pub const STUDY_ACCELERATIONS: [&str; 8] = [
    "constant-0.5",
    "constant-opt",
    "aitken",
    "iqn-ils-no-reuse",
    "iqn-ils",
    "iqn-ils-relaxed",
    "iqn-imvj",
    "rigid-mode",
];

/// The acceleration of a study label: a kind ([`AccelerationKind`], built in
/// [`AccelerationChoice::build`]) with the study's settings.
fn make(label: &str, model: &FreeFloatingModel, dt: f64) -> Box<dyn Acceleration> {
    let choice = match label {
        "constant-0.5" => AccelerationChoice::Constant { relaxation: 0.5 },
        // The best constant factor for gains in [g_min, g_max] of a negative-real spectrum:
        // ω = 2 / (2 + g_min + g_max) (contraction (g_max − g_min)/(2 + g_max + g_min)).
        "constant-opt" => {
            let g = model.modal_gains(dt);
            let gmax = g.iter().cloned().fold(0.0, f64::max);
            let gmin = g.iter().cloned().fold(f64::INFINITY, f64::min);
            AccelerationChoice::Constant {
                relaxation: 2.0 / (2.0 + gmin + gmax),
            }
        }
        "iqn-ils-no-reuse" => AccelerationChoice::IqnIls(IqnIlsConfig {
            time_windows_reused: 0,
            ..Default::default()
        }),
        "iqn-ils-relaxed" => AccelerationChoice::IqnIls(IqnIlsConfig {
            unlearned_relaxation: 0.1,
            ..Default::default()
        }),
        "rigid-mode" => AccelerationKind::RigidModes.defaults(),
        other => other
            .parse::<AccelerationKind>()
            .unwrap_or(AccelerationKind::RigidModes)
            .defaults(),
    };
    choice.build(model.coords.clone())
}

/// Runs `windows` windows for every acceleration in `labels` and every `dt`, with
/// `max_iterations` per window (a window that fails ends that run).
pub fn free_floating_study(
    n_nodes: usize,
    dts: &[f64],
    labels: &[&str],
    scheme: SchemeKind,
    windows: usize,
    max_iterations: usize,
) -> Vec<StudyRow> {
    let model = Arc::new(FreeFloatingModel::new(FreeFloatingParams::seed_capsule(
        n_nodes,
    )));
    let mut rows = Vec::new();
    for &dt in dts {
        let g = model.modal_gains(dt);
        let rigid_gain = g[..model.n_rigid].iter().cloned().fold(0.0, f64::max);
        let deformation_gain = g[model.n_rigid..].iter().cloned().fold(0.0, f64::max);
        for &label in labels {
            let config = CouplingConfig {
                scheme,
                max_iterations,
                ..Default::default()
            };
            let coupler = Coupler::new(
                config,
                ParticipantLink::inline_fluid(SyntheticFluid::new(model.clone())),
                ParticipantLink::inline_solid(SyntheticSolid::new(model.clone())),
                make(label, &model, dt),
            );
            let Ok(mut c) = coupler else { continue };
            let mut its = Vec::new();
            for _ in 0..windows {
                match c.advance(dt) {
                    Ok(r) => its.push(r.iterations),
                    Err(_) => break,
                }
            }
            let mean = |v: &[usize]| {
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<usize>() as f64 / v.len() as f64
                }
            };
            rows.push(StudyRow {
                acceleration: label.to_string(),
                scheme,
                dt,
                rigid_gain,
                deformation_gain,
                windows_converged: its.len(),
                windows,
                mean_iterations: mean(&its),
                mean_iterations_late: if its.len() == windows {
                    mean(&its[windows / 2..])
                } else {
                    f64::NAN
                },
            });
        }
    }
    rows
}

/// The study as a printable table.
pub fn format_study(rows: &[StudyRow]) -> String {
    let mut s = String::from(
        "| scheme | dt (s) | rigid gain | deform. gain | acceleration | windows ok | mean it/window | mean it (2nd half) |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {:?} | {:.0e} | {:.1} | {:.2} | {} | {}/{} | {:.1} | {:.1} |\n",
            r.scheme,
            r.dt,
            r.rigid_gain,
            r.deformation_gain,
            r.acceleration,
            r.windows_converged,
            r.windows,
            r.mean_iterations,
            r.mean_iterations_late
        );
    }
    s
}
