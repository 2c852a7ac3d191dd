//! VTU frames of a coupled run (via `fem_kernel::vtk`): fluid (u m/s, p Pa, φ V, |E| V/m) on the
//! current fluid mesh, solid (displacement m, pressure Pa) on the deformed particle mesh.

use crate::adapters::fluid::FluidSide;
use crate::adapters::solid::SolidSide;
use fem_kernel::vtk::{p1_to_nodes, write_vtu, PointData};
use std::path::Path;

/// Writes `fluid_NNNNN.vtu` and `solid_NNNNN.vtu` into `dir/vtu/`; returns (collection name,
/// file name relative to `dir`) of each.
pub fn write_frames(
    fluid: &FluidSide,
    solid: &SolidSide,
    dir: &Path,
    index: usize,
) -> Result<Vec<(String, String)>, String> {
    let sub = dir.join("vtu");
    std::fs::create_dir_all(&sub).map_err(|e| format!("cannot create '{}': {e}", sub.display()))?;
    let mut files = Vec::new();
    {
        let f = fluid;
        let mesh = f.solver.mesh();
        let u = f.solver.velocity();
        let p = p1_to_nodes(mesh, &f.solver.pressure()).map_err(|e| e.to_string())?;
        let phi = f.solver.potential().map(|v| v.to_vec());
        let e = f.solver.electric_field_magnitude();
        let mut data = vec![
            PointData::Vector {
                name: "velocity_m_per_s",
                values: &u,
            },
            PointData::Scalar {
                name: "pressure_Pa",
                values: &p,
            },
        ];
        if let Some(phi) = &phi {
            data.push(PointData::Scalar {
                name: "potential_V",
                values: phi,
            });
        }
        if let Some(e) = &e {
            data.push(PointData::Scalar {
                name: "field_magnitude_V_per_m",
                values: e,
            });
        }
        let name = format!("vtu/fluid_{index:05}.vtu");
        write_vtu(dir.join(&name), mesh, &mesh.nodes, &data, &[])
            .map_err(|e| format!("{name}: {e}"))?;
        files.push(("fluid".to_string(), name));
    }
    {
        let s = solid;
        let d = s.model.displacement();
        let coords = fem_kernel::mesh::displaced(&s.mesh.nodes, &d);
        let mut data = vec![PointData::Vector {
            name: "displacement_m",
            values: &d,
        }];
        let pn = match s.model.pressure() {
            Some(p) if p.len() == s.mesh.n_vertices => {
                Some(p1_to_nodes(&s.mesh, &p).map_err(|e| e.to_string())?)
            }
            Some(p) if p.len() == s.mesh.n_nodes() => Some(p),
            _ => None,
        };
        if let Some(p) = &pn {
            data.push(PointData::Scalar {
                name: "pressure_Pa",
                values: p,
            });
        }
        let name = format!("vtu/solid_{index:05}.vtu");
        write_vtu(dir.join(&name), &s.mesh, &coords, &data, &[])
            .map_err(|e| format!("{name}: {e}"))?;
        files.push(("solid".to_string(), name));
    }
    Ok(files)
}
