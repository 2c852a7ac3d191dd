//! VTU (VTK XML UnstructuredGrid, ASCII) output of P2 meshes and fields, and a
//! PVD time-series index that ParaView opens.
//!
//! * Cells are `VTK_QUADRATIC_TRIANGLE` (type 22) whose node order
//!   `[v0, v1, v2, m01, m12, m20]` is exactly [`crate::mesh::Tri6`].
//! * Points are written in 3D with `z = 0`; 2-vectors get a zero third component.
//! * Point data: named scalars and 2-vectors, one value per mesh node (P1
//!   vertex fields can be lifted with [`p1_to_nodes`]). Cell data: named scalars.
//! * Every file is written to a temporary sibling and renamed into place, so a
//!   reader (or a crash) never sees a half-written file.
//! * Non-finite values are refused (the error names the field and index) rather
//!   than written as text ParaView may not parse.
//!
//! Units are the caller's: coordinates as stored in the mesh (SI metres in
//! scenes), fields in the units their names should state (e.g. `"velocity_m_per_s"`).

use crate::mesh::TriMesh;
use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

/// VTK cell type id of the 6-node quadratic triangle.
pub const VTK_QUADRATIC_TRIANGLE: u8 = 22;

/// One named point-data array (one entry per mesh node).
#[derive(Clone, Copy, Debug)]
pub enum PointData<'a> {
    /// A scalar per node.
    Scalar { name: &'a str, values: &'a [f64] },
    /// A 2-vector per node (written with z = 0).
    Vector {
        name: &'a str,
        values: &'a [[f64; 2]],
    },
}

impl PointData<'_> {
    fn name(&self) -> &str {
        match self {
            PointData::Scalar { name, .. } | PointData::Vector { name, .. } => name,
        }
    }
    fn len(&self) -> usize {
        match self {
            PointData::Scalar { values, .. } => values.len(),
            PointData::Vector { values, .. } => values.len(),
        }
    }
}

/// One named cell-data scalar array (one entry per element).
#[derive(Clone, Copy, Debug)]
pub struct CellData<'a> {
    /// Array name.
    pub name: &'a str,
    /// One value per element.
    pub values: &'a [f64],
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn push_values(out: &mut String, name: &str, vals: impl Iterator<Item = f64>) -> io::Result<()> {
    for (k, v) in vals.enumerate() {
        if !v.is_finite() {
            return Err(invalid(format!(
                "VTU field '{name}' has a non-finite value ({v}) at entry {k}; fix the field before writing"
            )));
        }
        if k % 6 == 0 {
            out.push_str("\n          ");
        } else {
            out.push(' ');
        }
        // `{}` prints the shortest representation that parses back exactly.
        write!(out, "{v}").expect("writing to a String cannot fail");
    }
    out.push('\n');
    Ok(())
}

/// The VTU document for `mesh` with node coordinates `coords` (pass
/// `&mesh.nodes` for the stored ones, or moved coordinates of the same topology).
pub fn vtu_string(
    mesh: &TriMesh,
    coords: &[[f64; 2]],
    point_data: &[PointData<'_>],
    cell_data: &[CellData<'_>],
) -> io::Result<String> {
    let (np, nc) = (mesh.n_nodes(), mesh.n_elements());
    if coords.len() != np {
        return Err(invalid(format!(
            "VTU coordinates have {} entries but the mesh has {np} nodes",
            coords.len()
        )));
    }
    for d in point_data {
        if d.len() != np {
            return Err(invalid(format!(
                "VTU point field '{}' has {} values but the mesh has {np} nodes (lift P1 fields with vtk::p1_to_nodes)",
                d.name(),
                d.len()
            )));
        }
    }
    for d in cell_data {
        if d.values.len() != nc {
            return Err(invalid(format!(
                "VTU cell field '{}' has {} values but the mesh has {nc} elements",
                d.name,
                d.values.len()
            )));
        }
    }
    let mut s = String::with_capacity(64 * (np + nc) * (2 + point_data.len()));
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    s.push_str("  <UnstructuredGrid>\n");
    writeln!(
        s,
        "    <Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">"
    )
    .unwrap();

    s.push_str("      <PointData>\n");
    for d in point_data {
        match d {
            PointData::Scalar { name, values } => {
                writeln!(
                    s,
                    "        <DataArray type=\"Float64\" Name=\"{}\" format=\"ascii\">",
                    xml_escape(name)
                )
                .unwrap();
                push_values(&mut s, name, values.iter().copied())?;
            }
            PointData::Vector { name, values } => {
                writeln!(
                    s,
                    "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"3\" format=\"ascii\">",
                    xml_escape(name)
                )
                .unwrap();
                push_values(&mut s, name, values.iter().flat_map(|v| [v[0], v[1], 0.0]))?;
            }
        }
        s.push_str("        </DataArray>\n");
    }
    s.push_str("      </PointData>\n");

    s.push_str("      <CellData>\n");
    for d in cell_data {
        writeln!(
            s,
            "        <DataArray type=\"Float64\" Name=\"{}\" format=\"ascii\">",
            xml_escape(d.name)
        )
        .unwrap();
        push_values(&mut s, d.name, d.values.iter().copied())?;
        s.push_str("        </DataArray>\n");
    }
    s.push_str("      </CellData>\n");

    s.push_str("      <Points>\n");
    s.push_str("        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">");
    push_values(
        &mut s,
        "coordinates",
        coords.iter().flat_map(|p| [p[0], p[1], 0.0]),
    )?;
    s.push_str("        </DataArray>\n      </Points>\n");

    s.push_str("      <Cells>\n");
    s.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    for (e, c) in mesh.elements.iter().enumerate() {
        if e % 2 == 0 {
            s.push_str("\n          ");
        } else {
            s.push_str("  ");
        }
        writeln_inline(&mut s, c);
    }
    s.push_str("\n        </DataArray>\n");
    s.push_str("        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    for e in 0..nc {
        if e % 12 == 0 {
            s.push_str("\n          ");
        } else {
            s.push(' ');
        }
        write!(s, "{}", 6 * (e + 1)).unwrap();
    }
    s.push_str("\n        </DataArray>\n");
    s.push_str("        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">");
    for e in 0..nc {
        if e % 24 == 0 {
            s.push_str("\n          ");
        } else {
            s.push(' ');
        }
        write!(s, "{VTK_QUADRATIC_TRIANGLE}").unwrap();
    }
    s.push_str("\n        </DataArray>\n");
    s.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    Ok(s)
}

fn writeln_inline(s: &mut String, c: &[usize; 6]) {
    write!(s, "{} {} {} {} {} {}", c[0], c[1], c[2], c[3], c[4], c[5]).unwrap();
}

fn xml_escape(name: &str) -> String {
    name.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Write `contents` to `path` atomically (temporary sibling + rename).
pub fn write_atomic(path: &Path, contents: &str) -> io::Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| invalid(format!("output path '{}' has no file name", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// Write a VTU file (see [`vtu_string`]) atomically.
pub fn write_vtu(
    path: impl AsRef<Path>,
    mesh: &TriMesh,
    coords: &[[f64; 2]],
    point_data: &[PointData<'_>],
    cell_data: &[CellData<'_>],
) -> io::Result<()> {
    let s = vtu_string(mesh, coords, point_data, cell_data)?;
    write_atomic(path.as_ref(), &s)
}

/// A P1 (vertex) field lifted to all P2 nodes by linear interpolation along
/// edges (edge node = mean of its two corners), for point-data output.
pub fn p1_to_nodes(mesh: &TriMesh, vertex_values: &[f64]) -> io::Result<Vec<f64>> {
    if vertex_values.len() != mesh.n_vertices {
        return Err(invalid(format!(
            "P1 field has {} values but the mesh has {} vertices",
            vertex_values.len(),
            mesh.n_vertices
        )));
    }
    let mut out = vec![0.0; mesh.n_nodes()];
    out[..mesh.n_vertices].copy_from_slice(vertex_values);
    for c in &mesh.elements {
        for (k, &(a, b)) in crate::mesh::EDGE_CORNERS.iter().enumerate() {
            out[c[3 + k]] = 0.5 * (vertex_values[c[a]] + vertex_values[c[b]]);
        }
    }
    Ok(out)
}

/// A PVD (ParaView Data) collection: a list of `(time, file)` entries, rewritten
/// atomically on every [`PvdWriter::add`] so the index is always valid.
#[derive(Clone, Debug)]
pub struct PvdWriter {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdWriter {
    /// A new, empty collection at `path` (written on the first `add`).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        PvdWriter {
            path: path.into(),
            entries: Vec::new(),
        }
    }

    /// The PVD path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Entries so far: `(time in s, file path relative to the PVD's directory)`.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Append `(time, file)` (`file` relative to the PVD's directory, e.g.
    /// `"fluid_000012.vtu"`) and rewrite the index.
    pub fn add(&mut self, time: f64, file: impl Into<String>) -> io::Result<()> {
        if !time.is_finite() {
            return Err(invalid(format!("PVD time {time} is not finite")));
        }
        self.entries.push((time, file.into()));
        write_atomic(&self.path, &self.to_xml())
    }

    /// The PVD document.
    pub fn to_xml(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, f) in &self.entries {
            writeln!(
                s,
                "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{}\"/>",
                xml_escape(f)
            )
            .unwrap();
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::test_mesh::unit_square;

    /// Text of the `<DataArray ... Name="name" ...>` body, parsed as numbers.
    fn array(doc: &str, name: &str) -> Vec<f64> {
        let key = format!("Name=\"{name}\"");
        let start = doc.find(&key).expect("array present");
        let body_start = start + doc[start..].find('>').unwrap() + 1;
        let body_end = body_start + doc[body_start..].find("</DataArray>").unwrap();
        doc[body_start..body_end]
            .split_whitespace()
            .map(|t| t.parse::<f64>().unwrap())
            .collect()
    }

    #[test]
    fn vtu_round_trip_structure_and_values() {
        let mesh = unit_square(2);
        let (np, nc) = (mesh.n_nodes(), mesh.n_elements());
        let phi: Vec<f64> = mesh.nodes.iter().map(|p| p[0] * 0.1 + 1.0 / 3.0).collect();
        let vel: Vec<[f64; 2]> = mesh.nodes.iter().map(|p| [p[1], -p[0]]).collect();
        let area: Vec<f64> = (0..nc).map(|e| mesh.corner_signed_area(e)).collect();
        let pressure = p1_to_nodes(&mesh, &vec![2.0; mesh.n_vertices]).unwrap();
        let dir = std::env::temp_dir().join(format!("ekfsi_vtk_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.vtu");
        write_vtu(
            &path,
            &mesh,
            &mesh.nodes,
            &[
                PointData::Scalar {
                    name: "phi_V",
                    values: &phi,
                },
                PointData::Vector {
                    name: "u_m_per_s",
                    values: &vel,
                },
                PointData::Scalar {
                    name: "p_Pa",
                    values: &pressure,
                },
            ],
            &[CellData {
                name: "area_m2",
                values: &area,
            }],
        )
        .unwrap();
        let doc = std::fs::read_to_string(&path).unwrap();
        assert!(doc.contains(&format!("NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\"")));
        assert_eq!(array(&doc, "phi_V"), phi);
        let v = array(&doc, "u_m_per_s");
        assert_eq!(v.len(), 3 * np);
        for (k, w) in vel.iter().enumerate() {
            assert_eq!([v[3 * k], v[3 * k + 1], v[3 * k + 2]], [w[0], w[1], 0.0]);
        }
        assert!(array(&doc, "p_Pa").iter().all(|&p| p == 2.0));
        assert_eq!(array(&doc, "area_m2"), area);
        let conn = array(&doc, "connectivity");
        let expect: Vec<f64> = mesh.elements.iter().flatten().map(|&k| k as f64).collect();
        assert_eq!(conn, expect);
        let offs = array(&doc, "offsets");
        assert_eq!(offs.last().copied(), Some(6.0 * nc as f64));
        let types = array(&doc, "types");
        assert_eq!(types.len(), nc);
        assert!(types.iter().all(|&t| t == 22.0));
        // Points: 3 components, z = 0.
        let pstart = doc.find("<Points>").unwrap();
        let body = &doc[pstart..];
        let b0 = body.find("format=\"ascii\">").unwrap() + "format=\"ascii\">".len();
        let b1 = body.find("</DataArray>").unwrap();
        let pts: Vec<f64> = body[b0..b1]
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect();
        assert_eq!(pts.len(), 3 * np);
        assert!(pts
            .chunks(3)
            .zip(&mesh.nodes)
            .all(|(c, p)| c == [p[0], p[1], 0.0]));
        // No temporary file left behind.
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty());

        // Bad input is an error naming the field.
        let short = vec![0.0; 3];
        let err = vtu_string(
            &mesh,
            &mesh.nodes,
            &[PointData::Scalar {
                name: "phi_V",
                values: &short,
            }],
            &[],
        )
        .unwrap_err();
        assert!(err.to_string().contains("phi_V"));
        let mut nan = phi.clone();
        nan[4] = f64::NAN;
        let err = vtu_string(
            &mesh,
            &mesh.nodes,
            &[PointData::Scalar {
                name: "phi_V",
                values: &nan,
            }],
            &[],
        )
        .unwrap_err();
        assert!(err.to_string().contains("phi_V") && err.to_string().contains("entry 4"));

        // PVD: entries accumulate, file always complete.
        let mut pvd = PvdWriter::new(dir.join("series.pvd"));
        pvd.add(0.0, "a.vtu").unwrap();
        pvd.add(2.5e-3, "b.vtu").unwrap();
        let p = std::fs::read_to_string(dir.join("series.pvd")).unwrap();
        assert_eq!(p.matches("<DataSet").count(), 2);
        assert!(p.contains("timestep=\"0.0025\"") && p.contains("file=\"b.vtu\""));
        assert!(p.trim_end().ends_with("</VTKFile>"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
