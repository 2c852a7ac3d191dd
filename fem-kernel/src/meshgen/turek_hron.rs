//! The Turek–Hron FSI benchmark geometry (Turek & Hron 2006, "Proposal for numerical
//! benchmarking of fluid–structure interaction between an elastic object and laminar
//! incompressible flow"): conforming fluid and solid meshes and the flag's interface map.
//!
//! ```text
//!  (0,0.41) ───────────────────── walls ──────────────────────────── (2.5,0.41)
//!     │                                                                   │
//! inlet    ( cyl )▓▓▓▓▓▓▓▓▓▓▓▓▓▓▓▓▓▓▓▓ A                                outlet
//!     │                                                                   │
//!  (0,0) ──────────────────────── walls ──────────────────────────── (2.5,0)
//! ```
//!
//! Geometry (metres, the paper's Table 1 / Fig. 2): channel `[0, 2.5] × [0, 0.41]`;
//! cylinder centre `C = (0.2, 0.2)`, radius `r = 0.05` (slightly below the channel's mid
//! height 0.205, so the flow is not symmetric); elastic flag of length `l = 0.35` and
//! thickness `h = 0.02`, its lower right corner at `(0.6, 0.19)`, attached to the cylinder:
//! its left end is the arc of the cylinder between `y = 0.19` and `y = 0.21` (the top and
//! bottom faces are `0.6 − 0.2 − √(r² − (h/2)²) = 0.351` long); point `A = (0.6, 0.2)` is
//! the midpoint of the tip, `B = (0.15, 0.2)` the front of the cylinder.
//!
//! Fluid parts: `inlet` (x = 0), `outlet` (x = 2.5), `walls` (y = 0 and y = 0.41),
//! `cylinder` (the arc of the cylinder in contact with the fluid, no slip), `interface`
//! (the flag's bottom, tip and top faces). Solid parts: `clamped` (the arc the flag is
//! attached to), `bottom`, `tip`, `top`.
//!
//! The solid is a structured P2 mesh of the flag (`flag_cells × flag_layers` mapped
//! quadrilaterals, each split into two triangles; the left side follows the cylinder
//! exactly). The fluid is meshed by [`mesh_planar_domain`] around the hole "cylinder arc +
//! flag", whose flag part takes the solid's boundary vertices and edge nodes verbatim, so
//! every flag node of the fluid has a twin with bit-identical coordinates. The cylinder
//! arc's edge nodes lie on the circle (isoparametric P2).
//!
//! Interface order (docs/architecture.md, "The interface contract"): the flag's fluid-facing nodes counter-clockwise about
//! the flag, i.e. from the lower attachment point `(0.2 + √(r² − (h/2)²), 0.19)` along the
//! bottom face to `(0.6, 0.19)`, up the tip through A to `(0.6, 0.21)`, back along the top
//! face to the upper attachment point; vertex, edge node, vertex, … (an open chain:
//! `2·(2·flag_cells + flag_layers) + 1` nodes). The two attachment points are clamped in
//! the solid (zero motion) and belong to both the `cylinder` and `interface` parts of the
//! fluid.
//!
//! Element sizes: the flag's faces are cut into `flag_cells` equal pieces along x and
//! `flag_layers` across (the tip), the cylinder arc at `h_cylinder`; inside,
//! `h(x) = min(h_far, h_cylinder + growth·d_cyl(x), h_flag + growth·d_flag(x))` with the
//! distances to the cylinder and to the flag's rectangle, and `h_flag` the flag's face
//! spacing.

// `!(x > 0.0)` is deliberate: NaN must count as a failure.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::channel::InterfaceMap;
use super::curve::{discretise_chain, BoundarySegment, Curve, DiscreteChain};
use super::error::MeshError;
use super::planar::{mesh_planar_domain, DiscreteLoop, PlanarDomain, RefineOptions, SizeField};
use super::structured::mapped_patch;
use crate::mesh::TriMesh;
use std::f64::consts::PI;

/// Part names of the Turek–Hron fluid mesh (in this order in [`TriMesh::parts`]).
pub const TUREK_HRON_FLUID_PARTS: [&str; 5] = ["inlet", "outlet", "walls", "cylinder", "interface"];
const INLET: usize = 0;
const OUTLET: usize = 1;
const WALLS: usize = 2;
const CYLINDER: usize = 3;
const INTERFACE: usize = 4;

/// Geometry of the benchmark (m). [`TurekHronGeometry::standard`] is the paper's.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TurekHronGeometry {
    /// Channel length L (m), inlet at x = 0.
    pub channel_length: f64,
    /// Channel height H (m), walls at y = 0 and y = H.
    pub channel_height: f64,
    /// Cylinder centre (m).
    pub cylinder_centre: [f64; 2],
    /// Cylinder radius r (m).
    pub cylinder_radius: f64,
    /// Flag length l (m), from the cylinder's centre line position x_C + r to the tip.
    pub flag_length: f64,
    /// Flag thickness h (m), centred on the cylinder's y.
    pub flag_thickness: f64,
}

impl TurekHronGeometry {
    /// The paper's geometry: L = 2.5, H = 0.41, C = (0.2, 0.2), r = 0.05, l = 0.35,
    /// h = 0.02 (all m).
    pub fn standard() -> Self {
        TurekHronGeometry {
            channel_length: 2.5,
            channel_height: 0.41,
            cylinder_centre: [0.2, 0.2],
            cylinder_radius: 0.05,
            flag_length: 0.35,
            flag_thickness: 0.02,
        }
    }

    /// x of the flag's tip (m): `x_C + r + l` (0.6).
    pub fn tip_x(&self) -> f64 {
        self.cylinder_centre[0] + self.cylinder_radius + self.flag_length
    }

    /// Point A, the midpoint of the flag's tip (m): (0.6, 0.2).
    pub fn point_a(&self) -> [f64; 2] {
        [self.tip_x(), self.cylinder_centre[1]]
    }

    fn validate(&self) -> Result<(), MeshError> {
        let v = [
            self.channel_length,
            self.channel_height,
            self.cylinder_centre[0],
            self.cylinder_centre[1],
            self.cylinder_radius,
            self.flag_length,
            self.flag_thickness,
        ];
        let [cx, cy] = self.cylinder_centre;
        let r = self.cylinder_radius;
        let ok = v.iter().all(|x| x.is_finite())
            && self.channel_length > 0.0
            && self.channel_height > 0.0
            && r > 0.0
            && self.flag_length > 0.0
            && self.flag_thickness > 0.0
            && self.flag_thickness < 2.0 * r
            && cx - r > 0.0
            && cy - r > 0.0
            && cy + r < self.channel_height
            && self.tip_x() < self.channel_length;
        if ok {
            Ok(())
        } else {
            Err(MeshError::InvalidInput(format!(
                "TurekHronGeometry {self:?}: need positive finite sizes, flag_thickness < \
                 2·cylinder_radius, and the cylinder and flag strictly inside the channel"
            )))
        }
    }
}

/// Resolution of the Turek–Hron meshes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TurekHronSizing {
    /// Cells along the flag (its faces get this many edges).
    pub flag_cells: usize,
    /// Cells across the flag (edges on the tip); even, so that A is a vertex.
    pub flag_layers: usize,
    /// Edge length on the cylinder (m).
    pub h_cylinder: f64,
    /// Largest edge length (m).
    pub h_far: f64,
    /// Size gradient dh/dd away from the body (dimensionless).
    pub growth: f64,
}

impl TurekHronSizing {
    /// One knob: `flag_cells = 20·r`, `flag_layers = 2·round(4r/3)` (≥ 2), `h_cylinder = 0.008/r` m,
    /// `h_far = 0.04/r` m (at most 0.05), `growth = 0.15`. Resolution 1, 1.5, 2, 3, 4 give
    /// 4.9k, 9.1k, 14.8k, 29.5k and 50k P2 fluid nodes (measured).
    pub fn from_resolution(resolution: f64) -> Self {
        let r = resolution.max(0.25);
        TurekHronSizing {
            flag_cells: ((20.0 * r).round() as usize).max(4),
            flag_layers: 2 * ((4.0 * r / 3.0).round() as usize).max(1),
            h_cylinder: 0.008 / r,
            h_far: (0.04 / r).min(0.05),
            growth: 0.15,
        }
    }

    fn validate(&self) -> Result<(), MeshError> {
        if self.flag_cells == 0
            || self.flag_layers < 2
            || !self.flag_layers.is_multiple_of(2)
            || !(self.h_cylinder.is_finite() && self.h_cylinder > 0.0)
            || !(self.h_far.is_finite() && self.h_far >= self.h_cylinder)
            || !(self.growth.is_finite() && self.growth > 0.0)
        {
            return Err(MeshError::InvalidInput(format!(
                "TurekHronSizing {self:?}: need flag_cells ≥ 1, an even flag_layers ≥ 2, \
                 0 < h_cylinder ≤ h_far (m, finite) and growth > 0"
            )));
        }
        Ok(())
    }
}

/// Result of [`mesh_turek_hron`].
#[derive(Clone, Debug)]
pub struct TurekHronMesh {
    /// Fluid mesh, parts [`TUREK_HRON_FLUID_PARTS`].
    pub fluid: TriMesh,
    /// Solid (flag) mesh, parts `bottom`, `tip`, `top`, `clamped`.
    pub solid: TriMesh,
    /// Flag twins in interface order (see the module docs): `fluid_nodes[k]` and
    /// `solid_nodes[k]` have bit-identical coordinates.
    pub interface: InterfaceMap,
    /// Fluid nodes of the `cylinder` part without the two attachment points (which are the
    /// first and last entries of `interface.fluid_nodes`), counter-clockwise from the upper
    /// attachment point.
    pub cylinder_nodes: Vec<usize>,
    /// Solid node at point A.
    pub point_a_solid: usize,
    /// Fluid node at point A.
    pub point_a_fluid: usize,
}

/// The graded size field (see the module docs).
struct BodySize {
    geometry: TurekHronGeometry,
    h_flag: f64,
    sizing: TurekHronSizing,
}

impl SizeField for BodySize {
    fn size_at(&self, x: [f64; 2]) -> f64 {
        let g = &self.geometry;
        let [cx, cy] = g.cylinder_centre;
        let d_cyl = (((x[0] - cx).powi(2) + (x[1] - cy).powi(2)).sqrt() - g.cylinder_radius).abs();
        let (x0, x1) = (cx, g.tip_x());
        let (y0, y1) = (cy - 0.5 * g.flag_thickness, cy + 0.5 * g.flag_thickness);
        let dx = (x0 - x[0]).max(x[0] - x1).max(0.0);
        let dy = (y0 - x[1]).max(x[1] - y1).max(0.0);
        let d_flag = dx.hypot(dy);
        let s = &self.sizing;
        (s.h_cylinder + s.growth * d_cyl)
            .min(self.h_flag + s.growth * d_flag)
            .min(s.h_far)
    }
    fn max_size(&self) -> Option<f64> {
        Some(self.sizing.h_far)
    }
}

/// The structured flag mesh: `nx × ny` cells, left side on the cylinder.
fn flag_mesh(g: &TurekHronGeometry, nx: usize, ny: usize) -> Result<TriMesh, MeshError> {
    let [cx, cy] = g.cylinder_centre;
    let (r, h, x_end) = (g.cylinder_radius, g.flag_thickness, g.tip_x());
    mapped_patch(
        nx,
        ny,
        move |s, t| {
            let y = cy - 0.5 * h + h * t;
            let x_left = cx + (r * r - (y - cy) * (y - cy)).sqrt();
            [x_left + s * (x_end - x_left), y]
        },
        ["bottom", "tip", "top", "clamped"],
    )
    .map_err(MeshError::InvalidInput)
}

/// Mesh the Turek–Hron benchmark: fluid, flag and interface map (see the module docs).
pub fn mesh_turek_hron(
    geometry: &TurekHronGeometry,
    sizing: &TurekHronSizing,
) -> Result<TurekHronMesh, MeshError> {
    let t0 = std::time::Instant::now();
    geometry.validate()?;
    sizing.validate()?;
    let g = geometry;
    let solid = flag_mesh(g, sizing.flag_cells, sizing.flag_layers)?;
    let clamped = solid
        .part_id("clamped")
        .ok_or_else(|| MeshError::InvalidInput("flag mesh has no 'clamped' part".into()))?;
    // Flag chain from the solid's boundary edges (bottom → tip → top: CCW, stored in order).
    let mut solid_nodes = Vec::new();
    let mut flag = DiscreteChain::default();
    let mut last = None;
    for e in solid.boundary.iter().filter(|e| e.part != clamped) {
        solid_nodes.push(e.nodes[0]);
        solid_nodes.push(e.nodes[2]);
        flag.vertices.push(solid.nodes[e.nodes[0]]);
        flag.edge_nodes.push(solid.nodes[e.nodes[2]]);
        flag.edge_parts.push(INTERFACE);
        last = Some(e.nodes[1]);
    }
    let last = last.ok_or_else(|| MeshError::InvalidInput("flag mesh has no faces".into()))?;
    solid_nodes.push(last);
    flag.vertices.push(solid.nodes[last]);
    let p_bottom = flag.vertices[0];
    let p_top = *flag.vertices.last().expect("non-empty");

    let [cx, cy] = g.cylinder_centre;
    let (xl, yh) = (g.channel_length, g.channel_height);
    let h_flag = (g.tip_x() - p_top[0]) / sizing.flag_cells as f64;
    let size = BodySize {
        geometry: *g,
        h_flag,
        sizing: *sizing,
    };
    let line = |from: [f64; 2], to: [f64; 2], part: usize| BoundarySegment {
        curve: Curve::Line { from, to },
        part,
    };
    let outer = discretise_chain(
        &[
            line([0.0, 0.0], [xl, 0.0], WALLS),
            line([xl, 0.0], [xl, yh], OUTLET),
            line([xl, yh], [0.0, yh], WALLS),
            line([0.0, yh], [0.0, 0.0], INLET),
        ],
        &size,
    )?;
    // Cylinder arc, CCW from the upper attachment point to the lower one.
    let theta_top = (p_top[1] - cy).atan2(p_top[0] - cx);
    let theta_bottom = (p_bottom[1] - cy).atan2(p_bottom[0] - cx) + 2.0 * PI;
    let mut hole = discretise_chain(
        &[BoundarySegment {
            curve: Curve::Arc {
                centre: g.cylinder_centre,
                radius: g.cylinder_radius,
                start_angle: theta_top,
                end_angle: theta_bottom,
            },
            part: CYLINDER,
        }],
        &size,
    )?;
    let n_arc = hole.n_edges();
    // The arc's end points are the flag's corners, bit for bit.
    hole.vertices[0] = p_top;
    hole.vertices[n_arc] = p_bottom;
    hole.append(&flag, 0.0)?;
    let n_flag = flag.n_edges();
    let domain = PlanarDomain {
        parts: TUREK_HRON_FLUID_PARTS
            .iter()
            .map(|s| s.to_string())
            .collect(),
        loops: vec![
            DiscreteLoop::from_closed_chain(&outer)?,
            DiscreteLoop::from_closed_chain(&hole)?,
        ],
    };
    let m = mesh_planar_domain(&domain, &size, &RefineOptions::default())?;
    let ln = &m.loop_nodes[1];
    // ln = [P_top, e, v, …, P_bottom (index 2·n_arc), flag…, last flag edge node]; the
    // flag chain ends at P_top = ln[0].
    let mut fluid_nodes: Vec<usize> = ln[2 * n_arc..2 * (n_arc + n_flag)].to_vec();
    fluid_nodes.push(ln[0]);
    let cylinder_nodes: Vec<usize> = ln[1..2 * n_arc].to_vec();
    if fluid_nodes.len() != solid_nodes.len() {
        return Err(MeshError::InvalidInput(format!(
            "internal: {} fluid flag nodes but {} solid ones",
            fluid_nodes.len(),
            solid_nodes.len()
        )));
    }
    for (&f, &s) in fluid_nodes.iter().zip(&solid_nodes) {
        if m.mesh.nodes[f] != solid.nodes[s] {
            return Err(MeshError::InvalidInput(format!(
                "internal: fluid node {f} at {:?} is not at its solid twin {s} at {:?}",
                m.mesh.nodes[f], solid.nodes[s]
            )));
        }
    }
    let a = g.point_a();
    let nearest = |mesh: &TriMesh, list: &[usize]| -> usize {
        *list
            .iter()
            .min_by(|&&i, &&j| {
                let d = |k: usize| (mesh.nodes[k][0] - a[0]).hypot(mesh.nodes[k][1] - a[1]);
                d(i).total_cmp(&d(j))
            })
            .expect("non-empty interface")
    };
    let point_a_fluid = nearest(&m.mesh, &fluid_nodes);
    let point_a_solid = nearest(&solid, &solid_nodes);
    tracing::info!(
        fluid_nodes = m.mesh.n_nodes(),
        fluid_elements = m.mesh.n_elements(),
        solid_nodes = solid.n_nodes(),
        interface_nodes = fluid_nodes.len(),
        cylinder_nodes = cylinder_nodes.len(),
        seconds = t0.elapsed().as_secs_f64(),
        "meshed Turek–Hron benchmark"
    );
    Ok(TurekHronMesh {
        fluid: m.mesh,
        solid,
        interface: InterfaceMap {
            fluid_nodes,
            solid_nodes,
        },
        cylinder_nodes,
        point_a_solid,
        point_a_fluid,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p2_area(mesh: &TriMesh) -> f64 {
        let mut el = crate::element::P2Element::new(4);
        (0..mesh.n_elements())
            .map(|e| {
                el.reinit(&mesh.element_coords(e));
                el.jxw.iter().sum::<f64>()
            })
            .sum()
    }

    /// Exact areas: the flag is the rectangle [x_C, 0.6] × [0.19, 0.21] minus the circular
    /// segment of the cylinder inside it; the fluid is the channel minus disc and flag.
    #[test]
    fn turek_hron_meshes_conform_and_have_exact_areas() {
        let g = TurekHronGeometry::standard();
        let m = mesh_turek_hron(&g, &TurekHronSizing::from_resolution(1.0)).unwrap();
        let (r, h) = (0.05f64, 0.02f64);
        // circular segment of half-width h/2 to the right of x_C: ∫ √(r² − y²) dy, |y| ≤ h/2
        let a = 0.5 * h;
        let seg = a * (r * r - a * a).sqrt() + r * r * (a / r).asin();
        let flag_area = (0.6 - 0.2) * h - seg;
        let fluid_area = 2.5 * 0.41 - PI * r * r - flag_area;
        let (af, as_) = (p2_area(&m.fluid), p2_area(&m.solid));
        // the clamped end is an isoparametric P2 arc too (2 edges of 0.2 rad at this
        // resolution): measured relative error 2.6e-7
        assert!(
            (as_ - flag_area).abs() < 1e-6 * flag_area,
            "{as_} vs {flag_area}"
        );
        // isoparametric P2 arc: area error O(h⁴) of the curved edges
        assert!((af - fluid_area).abs() < 1e-7, "{af} vs {fluid_area}");
        for (&f, &s) in m.interface.fluid_nodes.iter().zip(&m.interface.solid_nodes) {
            assert_eq!(m.fluid.nodes[f], m.solid.nodes[s]);
        }
        assert_eq!(m.fluid.nodes[m.point_a_fluid], [0.6, 0.2]);
        assert_eq!(m.solid.nodes[m.point_a_solid], [0.6, 0.2]);
        // the interface part is exactly the flag nodes; the cylinder part adds the arc
        let iface = m.fluid.part_nodes(m.fluid.part_id("interface").unwrap());
        let mut want = m.interface.fluid_nodes.clone();
        want.sort_unstable();
        assert_eq!(iface, want);
        let cyl = m.fluid.part_nodes(m.fluid.part_id("cylinder").unwrap());
        assert_eq!(cyl.len(), m.cylinder_nodes.len() + 2);
        for &k in &cyl {
            let [x, y] = m.fluid.nodes[k];
            assert!(((x - 0.2).hypot(y - 0.2) - r).abs() < 1e-15);
        }
        // CCW about the flag: signed area of the interface chain closed by the clamped arc's
        // chord is positive
        let p: Vec<[f64; 2]> = m
            .interface
            .fluid_nodes
            .iter()
            .map(|&k| m.fluid.nodes[k])
            .collect();
        let n = p.len();
        let sa: f64 = (0..n)
            .map(|i| {
                let (a, b) = (p[i], p[(i + 1) % n]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum();
        assert!(sa > 0.0);
        assert!(mesh_turek_hron(
            &g,
            &TurekHronSizing {
                flag_layers: 3,
                ..TurekHronSizing::from_resolution(1.0)
            }
        )
        .is_err());
    }
}
