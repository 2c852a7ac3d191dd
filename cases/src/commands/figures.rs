//! `ekfsi figure N`: reproduce seed figure N (2–12) from the shipped scenes: run every member
//! (two at a time where cores allow, or as a SLURM job array: `cases/src/commands/batch.rs`) into
//! `figureN/<member>/`, then draw the figure's picture `figureN/figN.png` from the members that
//! finished and a summary `figureN/figure.csv` with every member's status.
//!
//! | fig | picture |
//! |---|---|
//! | 2 | stretch ratio D vs Ca = μγ̇/G0 (final value of each member) |
//! | 3 | U_p/(εζ_pE/μ) vs 2a/d |
//! | 6 | steady U_p/U0 (centroid over the last 5 ms) vs E (kV/m), with DEP (solid, circles) and without (dashed, squares) |
//! | 4 | outlines at the seed's times in a 3 × 2 grid: G₀ = 25, 50, 500 Pa down, with DEP (a–c) and without (d–f) across; θ(t) of every member (`fig4_angle.png`) |
//! | 7 | outlines at 0, 4, 8, 16, 24, 32 ms, four panels (a–d) G₀ = 12.5, 25 (the default scene), 50, 100 Pa |
//! | 10 | outlines of the members, plus θ(t) of every member (`fig10_angle.png`) |
//! | 5, 8, 11, 12 | one channel panel per member with its outlines at the output times |
//! | 9 | the flow-field pictures at 1, 2, 4, 12 ms (copied from the member folder) |

use crate::commands::batch::{EngineOptions, FigureInfo, Kind, Manifest};
use crate::commands::members::{last_row_cells, MemberState, MemberStatus, LAST_ROW_COLUMNS};
use crate::error::CommandError;
use crate::outputs::files::{atomic_write, read_csv};
use crate::scene::library::{figure_scenes, ShippedScene};
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// Final row of a member's series.csv.
fn last_row(dir: &Path) -> Option<Vec<f64>> {
    read_csv(&dir.join("series.csv")).ok()?.rows.last().cloned()
}

/// Runs figure `n` (local engine) or submits its members (slurm).
pub fn figure(
    n: u32,
    out: Option<PathBuf>,
    force: bool,
    end: Option<f64>,
    eng: &EngineOptions,
) -> Result<(), CommandError> {
    let fail = |m: String| Err(CommandError::input(m));
    if !(2..=12).contains(&n) {
        return fail(format!("figure {n}: the seed's figures 2..=12 are available (figure 1 is the sketch of the geometry)"));
    }
    let shipped: Vec<ShippedScene> = figure_scenes(n);
    let mut members: Vec<(String, Scene)> = Vec::new();
    for s in &shipped {
        match s.parse() {
            Ok(mut sc) => {
                if let Some(e) = end {
                    if !(e > 0.0 && e.is_finite()) {
                        return fail(format!(
                            "--end = {e} must be > 0 (s), the simulated time of every member"
                        ));
                    }
                    truncate(&mut sc, e);
                }
                if let Some(i) = crate::system::prepare::issues(&sc).first() {
                    return fail(format!("{}.toml: {i}", s.name));
                }
                members.push((s.name.to_string(), sc));
            }
            Err(e) => return fail(e),
        }
    }
    let out = out.unwrap_or_else(|| PathBuf::from(format!("figure{n}")));
    let manifest = Manifest {
        kind: Kind::Figure,
        engine: eng.engine,
        title: format!("seed figure {n}"),
        members: Vec::new(),
        sweep: None,
        figure: Some(FigureInfo { number: n }),
        study: None,
        submissions: Vec::new(),
    };
    crate::commands::batch::start(manifest, &members, &out, force, eng, finish_batch)
}

/// The figure's tables and pictures for [`crate::commands::batch`] ([`crate::commands::batch::WriteTables`]).
pub fn finish_batch(
    dir: &Path,
    m: &Manifest,
    scenes: &[Scene],
    st: &[MemberStatus],
) -> Result<(), String> {
    let n = m
        .figure
        .as_ref()
        .ok_or("batch.toml of a figure has no [figure] table")?
        .number;
    let named: Vec<(String, Scene)> = m
        .members
        .iter()
        .cloned()
        .zip(scenes.iter().cloned())
        .collect();
    finish(n, dir, &named, st)
}

/// Writes `figure.csv` (one row per member: its status, last series row, title, time reached
/// and why it is not ok) and draws the figure from the members that finished.
pub fn finish(
    n: u32,
    out: &Path,
    members: &[(String, Scene)],
    status: &[MemberStatus],
) -> Result<(), String> {
    let mut columns = vec!["member", "status"];
    columns.extend(LAST_ROW_COLUMNS);
    columns.extend(["title", "t_reached", "reason"]);
    let mut csv = crate::outputs::files::header_line(&columns);
    for ((name, sc), st) in members.iter().zip(status) {
        let shown = matches!(st.state, MemberState::Ok | MemberState::Failed);
        let last = shown.then(|| last_row(&out.join(name))).flatten();
        let cells = last_row_cells(last.as_deref());
        let (state, reached, reason) = st.csv_cells();
        csv += &format!(
            "{name},{state},{cells},\"{}\",{reached},{reason}\n",
            sc.title
        );
    }
    atomic_write(&out.join("figure.csv"), csv.as_bytes())?;
    draw(n, members, status, out).map_err(|e| format!("figure {n}: {e}"))?;
    println!(
        "figure {n}: picture {} and summary {}",
        out.join(format!("fig{n}.png")).display(),
        out.join("figure.csv").display()
    );
    Ok(())
}

/// The seed's steady averaged particle velocity in x (its eq. 13 once the particle has
/// reached equilibrium): the centroid's mean velocity over the last 5 ms of the member's
/// series.csv (over all of it when the run is shorter), m/s.
fn steady_velocity(dir: &Path) -> Option<f64> {
    let t = read_csv(&dir.join("series.csv")).ok()?;
    let (tt, xc) = (t.column("t")?, t.column("xc")?);
    let t1 = *tt.last()?;
    let k0 = tt.iter().position(|&x| x >= t1 - 5e-3 - 1e-12)?;
    let k1 = tt.len() - 1;
    (k1 > k0).then(|| (xc[k1] - xc[k0]) / (tt[k1] - tt[k0]))
}

fn u0(sc: &Scene) -> f64 {
    sc.fluid.permittivity * sc.electrokinetics.zeta_particle.abs() * sc.field_strength()
        / sc.fluid.viscosity
}

/// Every outline of a member (from its outlines.csv): (time s, points m), in time order.
fn member_outlines(dir: &Path) -> Vec<(f64, Vec<[f64; 2]>)> {
    let Ok(text) = std::fs::read_to_string(dir.join("outlines.csv")) else {
        return Vec::new();
    };
    let mut by: Vec<(usize, f64, Vec<[f64; 2]>)> = Vec::new();
    for l in text.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        let parsed = (|| -> Option<(usize, f64, [f64; 2])> {
            if c.len() != 4 {
                return None;
            }
            Some((
                c[0].parse().ok()?,
                c[1].parse().ok()?,
                [c[2].parse().ok()?, c[3].parse().ok()?],
            ))
        })();
        let Some((k, t, p)) = parsed else { continue };
        match by.last_mut() {
            Some((kk, _, v)) if *kk == k => v.push(p),
            _ => by.push((k, t, vec![p])),
        }
    }
    by.into_iter().map(|(_, t, v)| (t, v)).collect()
}

/// What distinguishes the members of a figure, written as a paper would: the parameters
/// (G₀, E, ζₚ, ζ_w, d, θ₀, DEP) whose values differ among `all`, for member `sc`.
fn member_label(sc: &Scene, all: &[&Scene]) -> String {
    use crate::scene::effects::Effect;
    let dep = |s: &Scene| s.effect_set().has(Effect::Dep);
    let g = |s: &Scene| s.solid.shear_modulus.unwrap_or(f64::INFINITY);
    let differs = |f: &dyn Fn(&Scene) -> f64| {
        all.iter()
            .any(|o| (f(o) - f(sc)).abs() > 1e-12 * f(sc).abs().max(1e-30))
    };
    let t = crate::outputs::plots::style::tick_label;
    let mut parts = Vec::new();
    if differs(&|s| g(s)) {
        parts.push(match sc.solid.shear_modulus {
            Some(g) => format!("G₀ = {} Pa", t(g)),
            None => "rigid".into(),
        });
    }
    if differs(&|s| s.field_strength()) {
        parts.push(format!("E = {} kV/m", t(sc.field_strength() / 1e3)));
    }
    if differs(&|s| s.electrokinetics.zeta_particle) {
        parts.push(format!(
            "ζₚ = {} mV",
            t(sc.electrokinetics.zeta_particle * 1e3)
        ));
    }
    if differs(&|s| s.electrokinetics.zeta_wall) {
        parts.push(format!(
            "ζ_w = {} mV",
            t(sc.electrokinetics.zeta_wall * 1e3)
        ));
    }
    if differs(&|s| s.channel.height) {
        parts.push(format!("d = {} µm", t(sc.channel.height * 1e6)));
    }
    if differs(&|s| s.particle.angle_deg) {
        parts.push(format!("θ₀ = {}°", t(sc.particle.angle_deg)));
    }
    if all.iter().any(|o| dep(o) != dep(sc)) {
        parts.push(if dep(sc) { "with DEP" } else { "without DEP" }.into());
    }
    parts.join(", ")
}

/// The order of the panels and their letters, as the seed lays the figure out: fig. 4 has
/// G₀ down the rows and with/without DEP across (letters down the columns, a–c with DEP,
/// d–f without); other outline figures go in order of G₀, E, |ζₚ|, then d descending.
fn panel_order(n: u32, members: &[(String, Scene)]) -> (Vec<usize>, usize) {
    use crate::scene::effects::Effect;
    let mut idx: Vec<usize> = (0..members.len()).collect();
    let key = |s: &Scene| {
        (
            !s.effect_set().has(Effect::Dep),
            s.electrokinetics.zeta_wall != 0.0,
            s.solid.shear_modulus.unwrap_or(f64::INFINITY),
            s.field_strength(),
            -s.electrokinetics.zeta_particle.abs(),
            -s.channel.height,
        )
    };
    let cmp = |a: &usize, b: &usize| {
        let (ka, kb) = (key(&members[*a].1), key(&members[*b].1));
        ka.partial_cmp(&kb).unwrap_or(std::cmp::Ordering::Equal)
    };
    match n {
        4 => {
            // Rows by G0, DEP column first.
            idx.sort_by(|a, b| {
                let (sa, sb) = (&members[*a].1, &members[*b].1);
                let ga = sa.solid.shear_modulus.unwrap_or(f64::INFINITY);
                let gb = sb.solid.shear_modulus.unwrap_or(f64::INFINITY);
                ga.total_cmp(&gb).then(cmp(a, b))
            });
            (idx, 2)
        }
        12 => {
            idx.sort_by(cmp);
            (idx, 2)
        }
        _ => {
            idx.sort_by(cmp);
            (idx, if members.len() > 3 { 2 } else { 1 })
        }
    }
}

/// Letters of the panels in grid order: row-major, except fig. 4 (column-major, as the seed).
fn letters(n: u32, count: usize, columns: usize) -> Vec<char> {
    let rows = count.div_ceil(columns.max(1));
    (0..count)
        .map(|k| {
            let j = if n == 4 {
                (k % columns) * rows + k / columns
            } else {
                k
            };
            (b'a' + j as u8) as char
        })
        .collect()
}

/// Names of members not drawn (failed, truncated, missing), for the picture's note.
fn not_drawn_note(all: &[(String, Scene)], status: &[MemberStatus]) -> Vec<String> {
    let names: Vec<&str> = all
        .iter()
        .zip(status)
        .filter(|(_, st)| !st.is_ok())
        .map(|((m, _), _)| m.as_str())
        .collect();
    if names.is_empty() {
        Vec::new()
    } else {
        vec![format!(
            "not drawn (not finished, see figure.csv): {}",
            names.join(", ")
        )]
    }
}

/// Draws figure `n` into `out` as `figN.png` + `figN.svg` in the seed figure's layout, with
/// the one style sheet of [`crate::outputs::plots`]. A member that is not ok (failed, truncated,
/// missing) is never drawn as data: its panel says "not drawn", its point is left out, and
/// the picture names it (figure.csv says why).
fn draw(
    n: u32,
    all: &[(String, Scene)],
    status: &[MemberStatus],
    out: &Path,
) -> Result<(), String> {
    use crate::outputs::plots::{
        self, Axis, Chart, Figure, LabelledOutline, Marker, OutlineView, Panel, Series,
    };
    if !status.iter().any(|s| s.is_ok()) {
        return Err("no member finished; nothing to draw".into());
    }
    let png = out.join(format!("fig{n}.png"));
    let notes = not_drawn_note(all, status);
    let ok: Vec<(String, Scene, Option<Vec<f64>>)> = all
        .iter()
        .zip(status)
        .filter(|(_, st)| st.is_ok())
        .map(|((m, sc), _)| (m.clone(), sc.clone(), last_row(&out.join(m))))
        .collect();
    let col = |r: &[f64], name: &str| -> Option<f64> {
        crate::run::capsule::SERIES_HEADER
            .iter()
            .position(|c| *c == name)
            .and_then(|j| r.get(j).copied())
    };
    let chart = |title: &str, x: Axis, y: Axis, series: Vec<Series>| {
        plots::curves_picture(
            &png,
            &Chart {
                title: title.into(),
                x,
                y,
                y2: None,
                series,
                notes: notes.clone(),
            },
        )
    };
    match n {
        2 => {
            let mut pts: Vec<[f64; 2]> = ok
                .iter()
                .filter_map(|(_, sc, r)| {
                    let gdot = 2.0 * sc.flow.wall_speed? / sc.channel.height;
                    Some([
                        sc.fluid.viscosity * gdot / sc.solid.shear_modulus?,
                        col(r.as_ref()?, "stretch_D")?,
                    ])
                })
                .collect();
            pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
            chart(
                "Fig. 2: circular particle in simple shear",
                Axis::linear("Ca = μγ̇/G₀ (–)"),
                Axis::linear("D = (D₁ − D₂)/(D₁ + D₂) (–)"),
                vec![Series::line_markers("ekfsi", pts, Marker::Circle)],
            )
        }
        3 => {
            let mut pts: Vec<[f64; 2]> = ok
                .iter()
                .filter_map(|(_, sc, r)| {
                    Some([
                        2.0 * sc.particle_radius() / sc.channel.height,
                        col(r.as_ref()?, "up")? / u0(sc),
                    ])
                })
                .collect();
            pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
            chart(
                "Fig. 3: nearly rigid circle on the centreline, ζ_w/ζₚ = 0.375",
                Axis::linear("2a/d (–)"),
                Axis::linear("Uₚ/(εζₚE/μ) (–)"),
                vec![Series::line_markers(
                    "ekfsi, deformable",
                    pts,
                    Marker::Circle,
                )],
            )
        }
        6 => {
            let mut dep = Vec::new();
            let mut nodep = Vec::new();
            for (m, sc, _) in &ok {
                let Some(up) = steady_velocity(&out.join(m)) else {
                    continue;
                };
                let p = [sc.field_strength() / 1e3, up / u0(sc)];
                if sc.effect_set().has(crate::scene::effects::Effect::Dep) {
                    dep.push(p)
                } else {
                    nodep.push(p)
                }
            }
            dep.sort_by(|a, b| a[0].total_cmp(&b[0]));
            nodep.sort_by(|a, b| a[0].total_cmp(&b[0]));
            // Every member's field on the axis, drawn or not, so a missing point shows as a gap.
            let e_max = all
                .iter()
                .map(|m| m.1.field_strength() / 1e3)
                .fold(0.0, f64::max);
            let ys: Vec<f64> = dep.iter().chain(&nodep).map(|p| p[1]).collect();
            let (lo, hi) = ys
                .iter()
                .fold((f64::MAX, f64::MIN), |a, &y| (a.0.min(y), a.1.max(y)));
            let mut notes = notes.clone();
            if hi > lo && (hi - lo) < 0.05 * hi.abs() {
                notes.push(format!(
                    "Uₚ/U₀ axis zoomed: every value lies within {:.2} % of the largest",
                    100.0 * (hi - lo) / hi.abs()
                ));
            }
            plots::curves_picture(
                &png,
                &Chart {
                    title:
                        "Fig. 6: steady particle velocity against the field, G₀ = 25 Pa, θ₀ = 90°"
                            .into(),
                    x: Axis::linear("E (kV/m)").range(0.0, 1.07 * e_max),
                    y: Axis::linear("Uₚ/U₀ (–)"),
                    y2: None,
                    series: vec![
                        Series::line_markers("with DEP", dep, Marker::Circle),
                        Series::line_markers("without DEP", nodep, Marker::Square).dashed(),
                    ],
                    notes,
                },
            )
        }
        9 => {
            let (m, _, _) = &ok[0];
            let dir = out.join(m);
            let mut copied = 0;
            for e in std::fs::read_dir(&dir).map_err(|e| e.to_string())? {
                let p = e.map_err(|e| e.to_string())?.path();
                let name = p
                    .file_name()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_default();
                if name.starts_with("flow_t") && (name.ends_with(".png") || name.ends_with(".svg"))
                {
                    std::fs::copy(&p, out.join(format!("fig9_{name}")))
                        .map_err(|e| e.to_string())?;
                    copied += 1;
                }
            }
            if copied == 0 {
                return Err("no flow pictures were written".into());
            }
            for ext in ["png", "svg"] {
                std::fs::copy(
                    dir.join(format!("outlines.{ext}")),
                    out.join(format!("fig9.{ext}")),
                )
                .map_err(|e| e.to_string())?;
            }
            Ok(())
        }
        _ => {
            // One channel view per member with its outlines at the output times, in the
            // seed's panel layout; the same time has the same colour in every panel.
            let scenes: Vec<&Scene> = all.iter().map(|m| &m.1).collect();
            let (order, columns) = panel_order(n, all);
            let letters = letters(n, order.len(), columns);
            let mut times: Vec<f64> = Vec::new();
            let mut data: Vec<Option<Vec<(f64, Vec<[f64; 2]>)>>> = Vec::new();
            for &i in &order {
                let (m, _) = &all[i];
                if status[i].is_ok() {
                    let o = member_outlines(&out.join(m));
                    for (t, _) in &o {
                        if !times
                            .iter()
                            .any(|x| (x - t).abs() <= 1e-9 * t.abs().max(1e-6))
                        {
                            times.push(*t);
                        }
                    }
                    data.push(Some(o));
                } else {
                    data.push(None);
                }
            }
            times.sort_by(|a, b| a.total_cmp(b));
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for o in data.iter().flatten() {
                for (_, pts) in o {
                    for p in pts {
                        lo = lo.min(p[0]);
                        hi = hi.max(p[0]);
                    }
                }
            }
            if lo > hi {
                return Err("no member produced outlines".into());
            }
            let hmax = all.iter().map(|m| m.1.channel.height).fold(0.0, f64::max);
            let mut panels = Vec::new();
            for ((&i, d), letter) in order.iter().zip(&data).zip(&letters) {
                let (m, sc) = &all[i];
                let title = format!("({letter}) {}", member_label(sc, &scenes));
                panels.push(match d {
                    None => Panel::Missing {
                        title,
                        why: format!("{m} did not finish"),
                    },
                    Some(o) => {
                        let colours = o
                            .iter()
                            .map(|(t, _)| {
                                times
                                    .iter()
                                    .position(|x| (x - t).abs() <= 1e-9 * t.abs().max(1e-6))
                                    .unwrap_or(0)
                            })
                            .collect();
                        Panel::Outlines(OutlineView {
                            title,
                            outlines: o
                                .iter()
                                .map(|(t, p)| LabelledOutline {
                                    label: plots::time_label(*t),
                                    points: p.clone(),
                                })
                                .collect(),
                            x_range: [lo - 2e-6, hi + 2e-6],
                            height: sc.channel.height.max(0.0).max(if n == 12 {
                                0.0
                            } else {
                                hmax
                            }),
                            colours,
                            notes: Vec::new(),
                            crop: n != 12,
                        })
                    }
                });
            }
            let first = &all[order[0]].1;
            let mut fig_notes = notes.clone();
            let cropped = panels
                .iter()
                .any(|p| matches!(p, Panel::Outlines(v) if v.crops()));
            if cropped {
                fig_notes.push(format!(
                    "equal scales; the channel walls at y = ±{} µm lie outside the views",
                    crate::outputs::plots::style::tick_label(0.5 * hmax * 1e6)
                ));
            }
            let fig = Figure {
                title: format!(
                    "Fig. {n}: particle outlines, {}",
                    common_label(first, &scenes)
                ),
                panels,
                columns,
                panel_size: (620, 330),
                shared_legend: true,
                notes: fig_notes,
            };
            plots::draw_figure(&png, &fig)?;
            if n == 4 || n == 10 {
                let series: Vec<Series> = ok
                    .iter()
                    .filter_map(|(name, sc, _)| {
                        let t = read_csv(&out.join(name).join("series.csv")).ok()?;
                        let (tt, th) = (t.column("t")?, t.column("theta_deg")?);
                        let dep = sc.effect_set().has(crate::scene::effects::Effect::Dep);
                        let s = Series::line(
                            &member_label(sc, &scenes),
                            tt.iter().zip(th).map(|(a, b)| [a * 1e3, b]).collect(),
                        );
                        Some(if dep { s } else { s.dashed() })
                    })
                    .collect();
                plots::curves_picture(
                    &out.join(format!("fig{n}_angle.png")),
                    &Chart {
                        title: format!("Fig. {n}: long-axis angle"),
                        x: Axis::linear("t (ms)"),
                        y: Axis::linear("θ (°)"),
                        y2: None,
                        series,
                        notes,
                    },
                )?;
            }
            Ok(())
        }
    }
}

/// The parameters every member of a figure shares, for its title (E, ζₚ, θ₀, G₀, d).
fn common_label(sc: &Scene, all: &[&Scene]) -> String {
    let same = |f: &dyn Fn(&Scene) -> f64| {
        all.iter()
            .all(|o| (f(o) - f(sc)).abs() <= 1e-12 * f(sc).abs().max(1e-30))
    };
    let t = crate::outputs::plots::style::tick_label;
    let mut parts = Vec::new();
    if same(&|s| s.field_strength()) && sc.field_strength() > 0.0 {
        parts.push(format!("E = {} kV/m", t(sc.field_strength() / 1e3)));
    }
    if same(&|s| s.electrokinetics.zeta_particle) {
        parts.push(format!(
            "ζₚ = {} mV",
            t(sc.electrokinetics.zeta_particle * 1e3)
        ));
    }
    if same(&|s| s.particle.angle_deg) {
        parts.push(format!("θ₀ = {}°", t(sc.particle.angle_deg)));
    }
    if same(&|s| s.solid.shear_modulus.unwrap_or(f64::INFINITY)) {
        if let Some(g) = sc.solid.shear_modulus {
            parts.push(format!("G₀ = {} Pa", t(g)));
        }
    }
    if same(&|s| s.channel.height) {
        parts.push(format!("d = {} µm", t(sc.channel.height * 1e6)));
    }
    parts.join(", ")
}

/// Shortens a scene to end at `end` (s): output interval and picture times clipped to it.
pub fn truncate(sc: &mut Scene, end: f64) {
    if end >= sc.time.end {
        return;
    }
    sc.time.end = end;
    sc.time.step = sc.time.step.min(end);
    if let Some(o) = sc.time.output_interval {
        sc.time.output_interval = Some(o.min(end));
    }
    if let Some(m) = sc.time.min_step {
        sc.time.min_step = Some(m.min(sc.time.step));
    }
    sc.output.outline_times.retain(|t| *t < end);
    sc.output.outline_times.push(end);
    let had_flow = !sc.output.flow_field_times.is_empty();
    sc.output.flow_field_times.retain(|t| *t <= end);
    if had_flow && sc.output.flow_field_times.is_empty() {
        sc.output.flow_field_times.push(end);
    }
}
