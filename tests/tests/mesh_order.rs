//! Mesh order of the coupled fluid + electric solution for a rigid particle (issue 13: why the
//! default scene's `ekfsi study --refine mesh` shows an order below 2). The default scene with
//! a rigid particle, DEP off (electrophoresis only), 1 ms (5 windows of 2e-4 s), at particle
//! spacings 4·h, 2·h, h (far spacing ×2, ×√2, ×1, as `ekfsi study --refine mesh` does), h and
//! the far spacing as shipped (0.15 µm, 4 µm). U_p = (xc(1 ms) − xc(0)) / 1 ms.
//!
//! Asserted:
//! - a circle (radius 3 µm, a smooth boundary) converges with an observed order ≥ 2, the P2
//!   velocity's promise;
//! - the seed's capsule (12 × 2 µm) converges, with an observed order ≥ 1, and its two
//!   differences are at most 1e-2 and 5e-3 of U_p.
//!
//! Why the capsule is slower (README, "What accuracy costs in time"): its outline is a
//! rectangle with two half-discs, so the curvature jumps from 0 to 1/a at the four junctions
//! (the boundary is C¹, not C²). The Smoluchowski slip velocity along the surface is then
//! less smooth there and the flow near the junctions is not in H³. Measured here (load 8–10,
//! 14 s): U_p circle 3.4963187e-4 / 3.4955158e-4 / 3.4954371e-4 m/s (order 3.35), capsule
//! 3.4741430e-4 / 3.4648927e-4 / 3.4615795e-4 m/s (order 1.48; differences 3.6e-3 and 9.6e-4
//! of U_p). Over 4 ms with `ekfsi run` on the same ladder an ellipse with the capsule's 6:1
//! axes gives order 4.15, the capsule 1.49 (README).

mod common;

use cases::commands::study::{observed_order, quick, run_watched};
use cases::scene::library::by_name;
use cases::scene::Scene;

/// The default scene's TOML with each `key = …` line whose `section.key` (top-level keys
/// without a section) is in `set` replaced (the value `None` removes the line).
fn edited(set: &[(&str, Option<&str>)]) -> String {
    let base = by_name("default").expect("default scene").toml;
    let mut out = String::new();
    let mut section = String::new();
    let mut skip_array = false;
    for line in base.lines() {
        if skip_array {
            skip_array = !line.trim_start().starts_with(']');
            continue;
        }
        let t = line.trim_start();
        if t.starts_with('[') && !t.contains('=') {
            section = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
        let key = t.split('=').next().unwrap_or("").trim();
        let name = if section.is_empty() {
            key.to_string()
        } else {
            format!("{section}.{key}")
        };
        match set.iter().find(|(k, _)| *k == name) {
            Some((_, value)) => {
                if let Some(v) = value {
                    out += &format!("{key} = {v}\n");
                }
                // A multi-line array: drop its continuation lines.
                let value_part = t.split_once('=').map_or("", |(_, v)| v);
                skip_array = value_part.contains('[') && !value_part.contains(']');
            }
            None => {
                out += line;
                out.push('\n');
            }
        }
    }
    out
}

fn rigid(shape: &[(&str, Option<&str>)]) -> Scene {
    let mut set: Vec<(&str, Option<&str>)> = vec![
        (
            "effects",
            Some(r#"["electric", "electrophoresis", "solid_inertia"]"#),
        ),
        ("solid.model", Some(r#""rigid""#)),
        ("solid.shear_modulus", None),
    ];
    set.extend_from_slice(shape);
    let s = Scene::from_toml_str(&edited(&set)).unwrap_or_else(|e| panic!("{e}"));
    quick(&s, 1e-3, 1e-3)
}

/// U_p (m/s) at particle spacings 4h, 2h, h.
fn ladder(label: &str, s: &Scene) -> [f64; 3] {
    let (h, far) = (s.particle_spacing(), s.far_spacing());
    let mut u = [0.0; 3];
    for (k, f) in [4.0f64, 2.0, 1.0].into_iter().enumerate() {
        let mut l = s.clone();
        l.mesh.particle_spacing = Some(h * f);
        l.mesh.far_spacing = Some(far * f.sqrt());
        let dir = common::scratch_dir("mesh-order", &format!("{label}{k}"));
        let r = run_watched(&l, &dir, &[]).unwrap_or_else(|e| panic!("{label}{k}: {e}"));
        let xc = r.col("xc");
        let t = r.col("t");
        u[k] = (xc[xc.len() - 1] - xc[0]) / (t[t.len() - 1] - t[0]);
        eprintln!(
            "{label}: particle spacing {:.3e} m, U_p {:.7e} m/s, {} windows, {} failed",
            h * f,
            u[k],
            r.watch.windows,
            r.watch.failed_attempts
        );
        assert_eq!(r.watch.failed_attempts, 0, "{label}{k}: retried windows");
        let _ = std::fs::remove_dir_all(&dir);
    }
    u
}

#[test]
fn a_circle_converges_at_second_order_the_capsule_at_least_first() {
    let circle = rigid(&[
        ("particle.shape", Some(r#""circle""#)),
        ("particle.length", None),
        ("particle.radius", Some("3e-6")),
    ]);
    let capsule = rigid(&[]);
    let uc = ladder("circle", &circle);
    let uk = ladder("capsule", &capsule);
    let pc = observed_order(uc[0], uc[1], uc[2], 2.0);
    let pk = observed_order(uk[0], uk[1], uk[2], 2.0);
    eprintln!("observed order of U_p: circle {pc:?}, capsule {pk:?}");
    assert!(
        pc.is_some_and(|p| p >= 2.0),
        "circle: order {pc:?} ({uc:?})"
    );
    assert!(
        pk.is_some_and(|p| p >= 1.0),
        "capsule: order {pk:?} ({uk:?})"
    );
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(
        rel(uk[0], uk[2]) <= 1e-2 && rel(uk[1], uk[2]) <= 5e-3,
        "capsule: {uk:?}"
    );
}
