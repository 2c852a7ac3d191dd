//! Scene validation, one function a TOML section (`[channel]`, `[particle]` and its
//! placement, `[fluid]`, `effects`, `[electrokinetics]`, `[solid]`, `[flow]`, `[time]`,
//! `[coupling]`, `[mesh]`, `[output]`), each issue one line naming the field. What needs a
//! file (a Gmsh `mesh.file`) is checked later, in the prepare step (`system/prepare.rs`).

use super::*;

/// One issue of `field`.
macro_rules! bad {
    ($out:expr, $field:expr, $message:expr $(,)?) => {
        $out.push(SceneIssue {
            field: $field.to_string(),
            message: $message,
        })
    };
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

impl Scene {
    /// Checks ranges, effect needs and placement, one function a section, in the file's
    /// order. No file is read: a `mesh.file` is checked in the prepare step
    /// (`system/prepare.rs`). Empty when the scene's values are runnable.
    pub fn validate(&self) -> Vec<SceneIssue> {
        let mut out = Vec::new();
        self.check_channel(&mut out);
        self.check_particle(&mut out);
        self.check_placement(&mut out);
        self.check_fluid(&mut out);
        self.check_effects(&mut out);
        self.check_electrokinetics(&mut out);
        self.check_solid(&mut out);
        self.check_flow(&mut out);
        self.check_time(&mut out);
        self.check_coupling(&mut out);
        self.check_mesh(&mut out);
        self.check_output(&mut out);
        out
    }

    /// `[channel]`: channel..
    fn check_channel(&self, out: &mut Vec<SceneIssue>) {
        if !positive(self.channel.length) {
            bad!(
                out,
                "channel.length",
                format!("= {} must be a finite length > 0 (m)", self.channel.length)
            );
        }
        if !positive(self.channel.height) {
            bad!(
                out,
                "channel.height",
                format!("= {} must be a finite height > 0 (m)", self.channel.height)
            );
        }
    }

    /// `[particle]`: shape, sizes and angle.
    fn check_particle(&self, out: &mut Vec<SceneIssue>) {
        let p = &self.particle;
        match p.shape {
            ParticleShape::Capsule => {
                match p.radius {
                    None => bad!(
                        out,
                        "particle.radius",
                        "is missing; a capsule needs its cap radius (m)".into()
                    ),
                    Some(r) if !positive(r) => {
                        bad!(out, "particle.radius", format!("= {r} must be > 0 (m)"))
                    }
                    _ => {}
                }
                match (p.length, p.radius) {
                    (None, _) => bad!(out, "particle.length", "is missing; a capsule needs its tip-to-tip length (m)".into()),
                    (Some(l), Some(r)) if !(l.is_finite() && l > 2.0 * r) => bad!(
                out,
                        "particle.length",
                        format!("= {l} must exceed the cap diameter 2*radius = {} (m); use shape = \"circle\" for a disc", 2.0 * r),
                    ),
                    _ => {}
                }
                if p.semi_axes.is_some() {
                    bad!(
                        out,
                        "particle.semi_axes",
                        "is for shape = \"ellipse\" only; remove it or change the shape".into()
                    );
                }
            }
            ParticleShape::Circle => {
                match p.radius {
                    None => bad!(
                        out,
                        "particle.radius",
                        "is missing; a circle needs its radius (m)".into()
                    ),
                    Some(r) if !positive(r) => {
                        bad!(out, "particle.radius", format!("= {r} must be > 0 (m)"))
                    }
                    _ => {}
                }
                if p.length.is_some() {
                    bad!(
                        out,
                        "particle.length",
                        "is for shape = \"capsule\" only; a circle has only a radius".into()
                    );
                }
                if p.semi_axes.is_some() {
                    bad!(
                        out,
                        "particle.semi_axes",
                        "is for shape = \"ellipse\" only; remove it or change the shape".into()
                    );
                }
            }
            ParticleShape::Ellipse => {
                match p.semi_axes {
                    None => bad!(
                        out,
                        "particle.semi_axes",
                        "is missing; an ellipse needs [along, across] semi-axes (m)".into()
                    ),
                    Some(s) if !(positive(s[0]) && positive(s[1])) => {
                        bad!(
                            out,
                            "particle.semi_axes",
                            format!("= {s:?} must both be > 0 (m)")
                        )
                    }
                    _ => {}
                }
                if p.length.is_some() || p.radius.is_some() {
                    bad!(
                        out,
                        "particle.length",
                        "length/radius are not used by shape = \"ellipse\"; give semi_axes only"
                            .into()
                    );
                }
            }
        }
        if !(p.centre[0].is_finite() && p.centre[1].is_finite()) {
            bad!(
                out,
                "particle.centre",
                format!("= {:?} must be finite (m)", p.centre)
            );
        }
        if !p.angle_deg.is_finite() {
            bad!(
                out,
                "particle.angle_deg",
                "must be a finite angle in degrees".into()
            );
        }
    }

    /// Placement: the particle's outline at t = 0 must lie inside the channel with clearance
    /// (checked only when the channel and particle sizes are valid).
    fn check_placement(&self, out: &mut Vec<SceneIssue>) {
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
                out,
                    "particle.centre",
                    format!(
                        "places the particle (x from {xmin:.3e} to {xmax:.3e} m) outside the channel; x must stay within (-{hl:.3e}, {hl:.3e}) m"
                    ),
                );
            }
            let gap = (hh - ymax).min(ymin + hh);
            if gap < clearance {
                bad!(
                out,
                    "particle.centre",
                    format!(
                        "places the particle {} the wall (gap {gap:.3e} m); keep a gap of at least 0.1 radius = {clearance:.3e} m (y from {ymin:.3e} to {ymax:.3e}, walls at +/-{hh:.3e} m)",
                        if gap < 0.0 { "through" } else { "touching" }
                    ),
                );
            } else if xmin - (-hl) < clearance || hl - xmax < clearance {
                bad!(out, "particle.centre", format!("places the particle touching an opening; keep at least {clearance:.3e} m from x = +/-{hl:.3e} m"));
            }
        }
    }

    /// `[fluid]`: fluid..
    fn check_fluid(&self, out: &mut Vec<SceneIssue>) {
        let f = &self.fluid;
        if !positive(f.density) {
            bad!(
                out,
                "fluid.density",
                format!("= {} must be > 0 (kg/m^3)", f.density)
            );
        }
        if !positive(f.viscosity) {
            bad!(
                out,
                "fluid.viscosity",
                format!("= {} must be > 0 (Pa s)", f.viscosity)
            );
        }
        if !positive(f.permittivity) {
            bad!(
                out,
                "fluid.permittivity",
                format!("= {} must be > 0 (F/m)", f.permittivity)
            );
        }
    }

    /// `effects`: each listed once, with the effects each needs.
    fn check_effects(&self, out: &mut Vec<SceneIssue>) {
        let fx = self.effect_set();
        let mut seen = Vec::new();
        for e in &self.effects {
            if seen.contains(e) {
                bad!(
                    out,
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
                        out,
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
                out,
                "coupling.interface_condition",
                format!("a free particle without \"solid_inertia\" (solid.model = \"{}\") is singular on its rigid modes under coupling.interface_condition = \"dirichlet_neumann\"; set coupling.interface_condition = \"robin_neumann\" (its damping holds the rigid modes) or add \"solid_inertia\"", self.solid.model.name()),
            );
        }
        if !fx.has(Effect::SolidInertia) && self.solid.integrator == SolidIntegrator::Newmark {
            bad!(
                out,
                "solid.integrator",
                "= \"newmark\" needs the \"solid_inertia\" effect (without inertia the solid is quasi-static); add \"solid_inertia\" or remove solid.integrator".into(),
            );
        }
    }

    /// `[electrokinetics]`: electrokinetics..
    fn check_electrokinetics(&self, out: &mut Vec<SceneIssue>) {
        let fx = self.effect_set();
        let ek = &self.electrokinetics;
        if fx.has(Effect::Electric) {
            match (ek.field_strength, ek.potential_difference) {
                (None, None) => bad!(out, "electrokinetics.field_strength", "is missing; the \"electric\" effect needs field_strength (V/m) or potential_difference (V)".into()),
                (Some(_), Some(_)) => bad!(out, "electrokinetics.potential_difference", "and field_strength are both given; give one (phi0 = E * channel.length)".into()),
                (Some(e), None) if !positive(e) => bad!(out, "electrokinetics.field_strength", format!("= {e} must be > 0 (V/m); the field points from inlet to outlet")),
                (None, Some(v)) if !(v.is_finite() && v != 0.0) => bad!(out, "electrokinetics.potential_difference", format!("= {v} must be finite and nonzero (V)")),
                _ => {}
            }
        }
        if !ek.zeta_particle.is_finite() || ek.zeta_particle.abs() > 0.5 {
            bad!(out, "electrokinetics.zeta_particle", format!("= {} must be finite with |zeta| <= 0.5 V (thin-EDL model; typical -10e-3..-50e-3)", ek.zeta_particle));
        }
        if !ek.zeta_wall.is_finite() || ek.zeta_wall.abs() > 0.5 {
            bad!(
                out,
                "electrokinetics.zeta_wall",
                format!("= {} must be finite with |zeta| <= 0.5 V", ek.zeta_wall)
            );
        }
    }

    /// `[solid]`: solid..
    fn check_solid(&self, out: &mut Vec<SceneIssue>) {
        let s = &self.solid;
        if !positive(s.density) {
            bad!(
                out,
                "solid.density",
                format!("= {} must be > 0 (kg/m^3)", s.density)
            );
        }
        if s.model.is_deformable() {
            match s.shear_modulus {
                None => bad!(
                    out,
                    "solid.shear_modulus",
                    format!(
                        "is missing; solid.model = \"{}\" needs G0 > 0 (Pa)",
                        s.model.name()
                    )
                ),
                Some(g) if !positive(g) => bad!(
                    out,
                    "solid.shear_modulus",
                    format!("= {g} must be > 0 (Pa); the seed uses 12.5..500")
                ),
                _ => {}
            }
        } else if s.shear_modulus.is_some() {
            bad!(
                out,
                "solid.shear_modulus",
                "is not used by solid.model = \"rigid\"; remove it or choose a deformable model"
                    .into()
            );
        }
        match s.model {
            SolidModel::NeoHookeanNearlyIncompressible => match s.bulk_modulus {
                None => bad!(
                    out,
                    "solid.bulk_modulus",
                    "is missing; neo_hookean_nearly_incompressible needs kappa > 0 (Pa)".into()
                ),
                Some(k) if !positive(k) => {
                    bad!(out, "solid.bulk_modulus", format!("= {k} must be > 0 (Pa)"))
                }
                _ => {}
            },
            SolidModel::NeoHookeanStabilized => match s.jacobian_penalty {
                Some(k) if !positive(k) => bad!(
                    out,
                    "solid.jacobian_penalty",
                    format!("= {k} must be > 0 (Pa); 10 G0 is the measured choice")
                ),
                _ => {}
            },
            SolidModel::Svk | SolidModel::Linear => match s.poisson_ratio {
                None => bad!(
                    out,
                    "solid.poisson_ratio",
                    format!(
                        "is missing; solid.model = \"{}\" needs nu in (-1, 0.5)",
                        s.model.name()
                    )
                ),
                Some(nu) if !(nu > -1.0 && nu < 0.5) => bad!(
                    out,
                    "solid.poisson_ratio",
                    format!("= {nu} must lie in (-1, 0.5)")
                ),
                _ => {}
            },
            _ => {}
        }
        if s.bulk_modulus.is_some() && s.model != SolidModel::NeoHookeanNearlyIncompressible {
            bad!(
                out,
                "solid.bulk_modulus",
                format!(
                    "is not used by solid.model = \"{}\"; remove it",
                    s.model.name()
                )
            );
        }
        if s.jacobian_penalty.is_some() && s.model != SolidModel::NeoHookeanStabilized {
            bad!(
                out,
                "solid.jacobian_penalty",
                format!(
                    "is not used by solid.model = \"{}\" (neo_hookean_stabilized only); remove it",
                    s.model.name()
                )
            );
        }
        if s.poisson_ratio.is_some() && !matches!(s.model, SolidModel::Svk | SolidModel::Linear) {
            bad!(
                out,
                "solid.poisson_ratio",
                format!(
                    "is not used by solid.model = \"{}\" (svk and linear only); remove it",
                    s.model.name()
                )
            );
        }
    }

    /// `[flow]`: the imposed flows each effect needs, and no value without its effect.
    fn check_flow(&self, out: &mut Vec<SceneIssue>) {
        let fx = self.effect_set();
        let fl = &self.flow;
        if fx.has(Effect::ShearFlow) {
            match fl.wall_speed {
                None => bad!(
                    out,
                    "flow.wall_speed",
                    "is missing; the \"shear_flow\" effect needs the wall speed (m/s)".into()
                ),
                Some(u) if !(u.is_finite() && u != 0.0) => bad!(
                    out,
                    "flow.wall_speed",
                    format!("= {u} must be finite and nonzero (m/s)")
                ),
                _ => {}
            }
        } else if fl.wall_speed.is_some() {
            bad!(
                out,
                "flow.wall_speed",
                "is set but \"shear_flow\" is not in effects; add it or remove the value".into()
            );
        }
        if fx.has(Effect::PressureFlow) {
            match (fl.mean_inflow_velocity, fl.pressure_drop) {
                (None, None) => bad!(out, "flow.mean_inflow_velocity", "is missing; \"pressure_flow\" needs mean_inflow_velocity (m/s) or pressure_drop (Pa)".into()),
                (Some(_), Some(_)) => bad!(out, "flow.pressure_drop", "and mean_inflow_velocity are both given; give one".into()),
                (Some(u), None) if !u.is_finite() => bad!(out, "flow.mean_inflow_velocity", "must be finite (m/s)".into()),
                (None, Some(dp)) if !dp.is_finite() => bad!(out, "flow.pressure_drop", "must be finite (Pa)".into()),
                _ => {}
            }
        } else if fl.mean_inflow_velocity.is_some() || fl.pressure_drop.is_some() {
            bad!(out, "flow.mean_inflow_velocity", "an inflow or pressure drop is set but \"pressure_flow\" is not in effects; add it or remove the value".into());
        }
    }

    /// `[time]`: time..
    fn check_time(&self, out: &mut Vec<SceneIssue>) {
        let t = &self.time;
        if !positive(t.step) {
            bad!(
                out,
                "time.step",
                format!(
                    "= {} must be > 0 (s); 1e-4..1e-3 suits the seed's cases",
                    t.step
                )
            );
        }
        if !positive(t.end) {
            bad!(out, "time.end", format!("= {} must be > 0 (s)", t.end));
        } else if positive(t.step) && t.step > t.end {
            bad!(
                out,
                "time.step",
                format!("= {} is longer than time.end = {} (s)", t.step, t.end)
            );
        }
        if let Some(o) = t.output_interval {
            if !positive(o) {
                bad!(
                    out,
                    "time.output_interval",
                    format!("= {o} must be > 0 (s)")
                );
            } else if positive(t.step) && o < t.step * (1.0 - 1e-9) {
                bad!(out, "time.output_interval", format!("= {o} is shorter than time.step = {} (s); outputs are written at window ends", t.step));
            }
        }
        if let Some(m) = t.min_step {
            if !positive(m) || (positive(t.step) && m > t.step) {
                bad!(
                    out,
                    "time.min_step",
                    format!("= {m} must be > 0 and <= time.step (s)")
                );
            }
        }
        if let Some(tol) = t.tolerance {
            if !(tol > 0.0 && tol < 1.0) {
                bad!(
                    out,
                    "time.tolerance",
                    format!(
                        "= {tol} must lie in (0, 1) (relative local error per window, e.g. 1e-3)"
                    )
                );
            } else if self.coupling.geometry == GeometryCoupling::Lagged {
                bad!(
                    out,
                    "coupling.geometry",
                    format!(
                        "= \"lagged\" with time.tolerance = {tol}: the lagged mesh makes every window first order, so the BDF2 error estimate does not hold; use \"implicit\" or \"corrected\" (which runs as implicit under time.tolerance)"
                    )
                );
            } else if self.coupling.relative_tolerance > 0.1 * tol {
                bad!(
                out,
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
                out,
                    "time.max_step",
                    "is set but time.tolerance is not; the step changes only under error control: set time.tolerance or remove max_step".into()
                );
            } else if !positive(m) || (positive(t.step) && m < t.step) || m < t.min_step() {
                bad!(
                    out,
                    "time.max_step",
                    format!(
                        "= {m} must be >= time.step = {} and >= time.min_step = {:.3e} (s)",
                        t.step,
                        t.min_step()
                    )
                );
            } else if m > t.output_interval() * (1.0 + 1e-9) {
                bad!(
                out,
                    "time.max_step",
                    format!(
                        "= {m} exceeds time.output_interval = {} (s): windows end at every output time, so none could be longer; raise output_interval or lower max_step",
                        t.output_interval()
                    )
                );
            }
        }
    }

    /// `[coupling]`: coupling..
    fn check_coupling(&self, out: &mut Vec<SceneIssue>) {
        let c = &self.coupling;
        if !(c.initial_relaxation > 0.0 && c.initial_relaxation <= 1.0) {
            bad!(
                out,
                "coupling.initial_relaxation",
                format!("= {} must lie in (0, 1]", c.initial_relaxation)
            );
        }
        if !(c.relative_tolerance > 0.0 && c.relative_tolerance < 1.0) {
            bad!(
                out,
                "coupling.relative_tolerance",
                format!("= {} must lie in (0, 1)", c.relative_tolerance)
            );
        }
        // An absolute tolerance of the particle's size would pass every window on its first
        // iteration: the interface residual is a displacement (m), so it must be far below a.
        let a_tol = 0.01 * self.particle_radius();
        if !(c.absolute_tolerance >= 0.0 && c.absolute_tolerance.is_finite()) {
            bad!(
                out,
                "coupling.absolute_tolerance",
                format!("= {} must be >= 0 (m)", c.absolute_tolerance)
            );
        } else if a_tol > 0.0 && c.absolute_tolerance >= a_tol {
            bad!(
                out,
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
            bad!(out, "coupling.max_iterations", "= 0 must be >= 1".into());
        }
        if !(c.filter_limit > 0.0 && c.filter_limit < 1.0) {
            bad!(
                out,
                "coupling.filter_limit",
                format!("= {} must lie in (0, 1)", c.filter_limit)
            );
        }
        if let RobinCoefficient::Value(v) = c.robin_coefficient {
            if !(v.is_finite() && v > 0.0) {
                bad!(
                    out,
                    "coupling.robin_coefficient",
                    format!("= {v} must be > 0 (Pa s/m) or \"auto\" (μ / particle radius)")
                );
            }
        }
        if c.acceleration == AccelerationKind::IqnIls && c.max_used_iterations == 0 {
            bad!(
                out,
                "coupling.max_used_iterations",
                "= 0 leaves IQN-ILS no columns; use >= 1".into()
            );
        }
    }

    /// `[mesh]`: spacings, remesh quality, symmetry (a `mesh.file` is read in the prepare step).
    fn check_mesh(&self, out: &mut Vec<SceneIssue>) {
        let p = &self.particle;
        let m = &self.mesh;
        let a = self.particle_radius();
        if let Some(h) = m.particle_spacing {
            if !positive(h) || (a > 0.0 && h > a) {
                bad!(
                    out,
                    "mesh.particle_spacing",
                    format!("= {h} must be > 0 and <= the particle radius {a:.3e} (m)")
                );
            }
        }
        if let Some(h) = m.far_spacing {
            if !positive(h) || h > 0.5 * self.channel.height {
                bad!(
                    out,
                    "mesh.far_spacing",
                    format!("= {h} must be > 0 and <= half the channel height (m)")
                );
            } else if h < self.particle_spacing() {
                bad!(
                    out,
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
                out,
                "mesh.remesh_min_quality",
                format!("= {} must lie in [0, 1)", m.remesh_min_quality)
            );
        }
        if m.symmetric
            && (p.centre[1].abs() > 1e-15 || (p.angle_deg.rem_euclid(90.0)).abs() > 1e-12)
        {
            bad!(out, "mesh.symmetric", format!("needs a particle on the centreline (centre y = 0) at 0 or 90 deg; this one has y = {}, angle {} deg", p.centre[1], p.angle_deg));
        }
    }

    /// `[output]`: picture and outline times, the folder.
    fn check_output(&self, out: &mut Vec<SceneIssue>) {
        let t = &self.time;
        for (name, list) in [
            ("output.outline_times", &self.output.outline_times),
            ("output.flow_field_times", &self.output.flow_field_times),
        ] {
            for &tt in list {
                if !(tt.is_finite() && tt >= 0.0 && tt <= t.end * (1.0 + 1e-9)) {
                    bad!(
                        out,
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
                bad!(
                    out,
                    name,
                    format!("= {list:?} must be strictly increasing (s)")
                );
            }
        }
        if self.output.folder.as_os_str().is_empty() {
            bad!(out, "output.folder", "must not be empty".into());
        }
    }
}
