//! Newton-iteration cost table (issue 4): the seed's capsule mesh and Cook's
//! membrane at three resolutions. Called by `benches/newton.rs` and available
//! to the CLI (`ekfsi bench`) as [`newton_table`].

use crate::config::{
    EdgeTraction, MaterialModel, NewtonSettings, SolidConfig, Support, TimeIntegration,
};
use crate::hyperelastic::HyperelasticSolid;
use crate::participant::ParticleModel;
use fem_kernel::mesh::TriMesh;
use fem_kernel::meshgen::channel::{
    mesh_channel_with_particle, ChannelSpec, MeshSizing, ParticleShape, ParticleSpec,
};
use fem_kernel::meshgen::structured::cooks_membrane;
use std::time::Instant;

/// One row of the table (medians over the repeats).
#[derive(Clone, Debug)]
pub struct NewtonBenchRow {
    /// Case name.
    pub case: String,
    /// Unknowns (displacement + pressure).
    pub dofs: usize,
    /// Newton iterations of one solve.
    pub iterations: usize,
    /// Median wall time per Newton iteration (s): total, assembly, factorisation, solve.
    pub per_iteration: f64,
    pub assembly: f64,
    pub factor: f64,
    pub solve: f64,
}

/// The seed's capsule particle mesh (12 × 2 µm, axis vertical, as in the
/// θ₀ = 90° scenes) at a meshgen resolution, and its interface nodes.
pub fn seed_capsule_mesh(resolution: f64) -> Result<(TriMesh, Vec<usize>), String> {
    let m = mesh_channel_with_particle(
        &ChannelSpec::centred(100e-6, 50e-6),
        Some(&ParticleSpec {
            shape: ParticleShape::Capsule {
                length: 12e-6,
                radius: 1e-6,
            },
            centre: [-20e-6, 0.0],
            angle: std::f64::consts::FRAC_PI_2,
        }),
        &MeshSizing::from_resolution(resolution, 1e-6),
        false,
    )
    .map_err(|e| e.to_string())?;
    Ok((
        m.solid.ok_or("meshgen returned no particle mesh")?,
        m.interface.solid_nodes,
    ))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn measure(
    case: String,
    solid: &mut HyperelasticSolid,
    repeats: usize,
    mut run: impl FnMut(&mut HyperelasticSolid),
) -> NewtonBenchRow {
    let n = solid.mesh().n_nodes();
    let (mut tot, mut asm, mut fac, mut sol) = (vec![], vec![], vec![], vec![]);
    let mut iterations = 0;
    for _ in 0..repeats {
        solid
            .set_state(&vec![[0.0; 2]; n], &vec![[0.0; 2]; n])
            .expect("reset");
        let t0 = Instant::now();
        run(solid);
        let wall = t0.elapsed().as_secs_f64();
        let st = solid.last_step_stats();
        let it = st.iterations.max(1);
        iterations = st.iterations;
        tot.push(wall / it as f64);
        asm.push(st.assembly_seconds / it as f64);
        fac.push(st.factor_seconds / it as f64);
        sol.push(st.solve_seconds / it as f64);
    }
    NewtonBenchRow {
        case,
        dofs: solid.n_dofs(),
        iterations,
        per_iteration: median(tot),
        assembly: median(asm),
        factor: median(fac),
        solve: median(sol),
    }
}

/// Rows: capsule (incompressible neo-Hookean, G0 = 25 Pa, Newmark, dt = 0.1 ms,
/// a squeezing interface load) at meshgen resolutions 4, 8, 16, and Cook's
/// membrane (nearly incompressible neo-Hookean, full 100 N load in one step)
/// at n = 8, 16, 32.
pub fn newton_rows(repeats: usize) -> Result<Vec<NewtonBenchRow>, String> {
    let mut rows = Vec::new();
    for res in [4.0, 8.0, 16.0] {
        let (mesh, iface) = seed_capsule_mesh(res)?;
        let c0 = [-20e-6, 0.0];
        let forces: Vec<[f64; 2]> = iface
            .iter()
            .map(|&k| [0.0, -3e-8 * (mesh.nodes[k][1] - c0[1]) / 6e-6])
            .collect();
        let mut cfg = SolidConfig::free_particle(
            MaterialModel::NeoHookean {
                shear_modulus: 25.0,
            },
            1000.0,
        );
        cfg.time_integration = TimeIntegration::NewmarkAverageAcceleration;
        let mut s = HyperelasticSolid::new(mesh, iface, cfg).map_err(|e| e.to_string())?;
        rows.push(measure(
            format!("seed capsule, resolution {res}"),
            &mut s,
            repeats,
            |s| {
                s.solve_step(1e-4, &forces).expect("capsule step");
            },
        ));
    }
    for n in [8, 16, 32] {
        let cfg = SolidConfig {
            material: MaterialModel::NeoHookeanNearlyIncompressible {
                shear_modulus: 80.1938e6,
                bulk_modulus: 400942e6,
            },
            density: 1.0,
            time_integration: TimeIntegration::QuasiStatic,
            supports: vec![Support::clamped("clamped")],
            gravity: [0.0, 0.0],
            tractions: vec![EdgeTraction {
                part: "load".into(),
                traction: [0.0, 100.0 / (0.016 * 0.001)],
            }],
            newton: NewtonSettings::default(),
            quadrature_degree: 4,
        };
        let mesh = cooks_membrane(n)?;
        let mut s = HyperelasticSolid::new(mesh, vec![], cfg).map_err(|e| e.to_string())?;
        rows.push(measure(
            format!("Cook's membrane, {n} x {n}"),
            &mut s,
            repeats,
            |s| {
                s.solve_static(&[]).expect("Cook solve");
            },
        ));
    }
    Ok(rows)
}

/// The table as text (medians over `repeats`).
pub fn newton_table(repeats: usize) -> Result<String, String> {
    let rows = newton_rows(repeats)?;
    let mut out = format!(
        "solid Newton iteration cost (median of {repeats}; ms per iteration)\n\
         | case | dofs | Newton its | total | assembly | factorise | solve |\n\
         |---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
            r.case,
            r.dofs,
            r.iterations,
            1e3 * r.per_iteration,
            1e3 * r.assembly,
            1e3 * r.factor,
            1e3 * r.solve
        ));
    }
    Ok(out)
}
