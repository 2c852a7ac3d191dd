//! A straight channel, optionally with one particle: conforming fluid and solid
//! meshes and the interface map between them.
//!
//! ```text
//!  (x_min,y_max)            wall_top                 (x_max,y_max)
//!       +-----------------------------------------------+
//!       |                                               |
//! inlet |            .-----------.  interface           | outlet
//!       |           (      ·      )   (particle, hole   |
//!       |            '-----------'     of the fluid)    |
//!       +-----------------------------------------------+
//!  (x_min,y_min)           wall_bottom               (x_max,y_min)
//! ```
//!
//! Fluid parts: `inlet` (x = x_min), `outlet` (x = x_max), `wall_bottom`
//! (y = y_min), `wall_top` (y = y_max), `interface` (particle boundary; only when
//! there is a particle). Solid part: `interface` (its whole boundary).
//!
//! The particle boundary is discretised ONCE; the fluid hole and the solid outer
//! boundary use the same vertices and the same (on-curve) edge nodes, so every
//! interface node has a twin with bit-identical coordinates. [`InterfaceMap`] lists
//! the twins counter-clockwise about the particle centre, alternating vertex,
//! edge node, vertex, …
//!
//! All lengths in metres (or any consistent unit), angles in radians.

// `!(x > 0.0)` is deliberate throughout: NaN must count as a failure.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::curve::{discretise_chain, BoundarySegment, Curve, DiscreteChain};
use super::error::MeshError;
use super::mirror::{reflect_about_horizontal, MirroredMesh};
use super::planar::{mesh_planar_domain, DiscreteLoop, PlanarDomain, RefineOptions, SizeField};
use crate::mesh::TriMesh;
use std::f64::consts::{FRAC_PI_2, PI};

/// Part names of the fluid mesh (in this order in [`TriMesh::parts`]).
pub const FLUID_PARTS: [&str; 5] = ["inlet", "outlet", "wall_bottom", "wall_top", "interface"];
const INLET: usize = 0;
const OUTLET: usize = 1;
const WALL_BOTTOM: usize = 2;
const WALL_TOP: usize = 3;
const INTERFACE: usize = 4;

/// The channel rectangle `[x_min, x_max] × [y_min, y_max]` (m); walls at
/// `y = y_min` and `y = y_max`, inlet at `x = x_min`, outlet at `x = x_max`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChannelSpec {
    /// Inlet position (m).
    pub x_min: f64,
    /// Outlet position (m).
    pub x_max: f64,
    /// Bottom wall (m).
    pub y_min: f64,
    /// Top wall (m).
    pub y_max: f64,
}

impl ChannelSpec {
    /// Channel of length `length` and height `height` (m) centred at the origin.
    pub fn centred(length: f64, height: f64) -> Self {
        ChannelSpec {
            x_min: -0.5 * length,
            x_max: 0.5 * length,
            y_min: -0.5 * height,
            y_max: 0.5 * height,
        }
    }

    /// Height of the centre line `(y_min + y_max)/2` (m).
    pub fn centre_y(&self) -> f64 {
        0.5 * (self.y_min + self.y_max)
    }

    /// Area (m²).
    pub fn area(&self) -> f64 {
        (self.x_max - self.x_min) * (self.y_max - self.y_min)
    }

    fn validate(&self) -> Result<(), MeshError> {
        let v = [self.x_min, self.x_max, self.y_min, self.y_max];
        if v.iter().any(|x| !x.is_finite()) || self.x_max <= self.x_min || self.y_max <= self.y_min
        {
            return Err(MeshError::InvalidInput(format!(
                "ChannelSpec {self:?}: need finite x_min < x_max and y_min < y_max"
            )));
        }
        Ok(())
    }
}

/// Shape of the particle in its own frame (axis along the particle's angle).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ParticleShape {
    /// A rectangle capped by two half-discs: `length` tip to tip (m), `radius` of
    /// the caps (m); `length ≥ 2 radius` (equality is a circle).
    Capsule {
        /// Tip-to-tip length L_p (m).
        length: f64,
        /// Cap radius a (m).
        radius: f64,
    },
    /// A disc of `radius` (m).
    Circle {
        /// Radius (m).
        radius: f64,
    },
    /// An ellipse with semi-axes `[along the axis, across]` (m).
    Ellipse {
        /// `[a, b]`: a along the particle axis, b across (m).
        semi_axes: [f64; 2],
    },
}

/// A particle: shape, centre (m) and angle of its axis (rad, CCW from +x).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticleSpec {
    /// Shape and size.
    pub shape: ParticleShape,
    /// Centre (m).
    pub centre: [f64; 2],
    /// Axis angle (rad, CCW from +x).
    pub angle: f64,
}

impl ParticleSpec {
    /// Smallest half-dimension (m): the capsule's radius, the circle's radius,
    /// the ellipse's smaller semi-axis. The natural length for [`MeshSizing::from_resolution`].
    pub fn length_scale(&self) -> f64 {
        match self.shape {
            ParticleShape::Capsule { radius, .. } => radius,
            ParticleShape::Circle { radius } => radius,
            ParticleShape::Ellipse { semi_axes } => semi_axes[0].min(semi_axes[1]),
        }
    }

    /// Exact area (m²).
    pub fn area(&self) -> f64 {
        match self.shape {
            ParticleShape::Capsule { length, radius } => {
                PI * radius * radius + (length - 2.0 * radius) * 2.0 * radius
            }
            ParticleShape::Circle { radius } => PI * radius * radius,
            ParticleShape::Ellipse { semi_axes } => PI * semi_axes[0] * semi_axes[1],
        }
    }

    fn validate(&self) -> Result<(), MeshError> {
        let ok_c = self.centre.iter().all(|v| v.is_finite()) && self.angle.is_finite();
        let ok_s = match self.shape {
            ParticleShape::Capsule { length, radius } => {
                radius.is_finite() && length.is_finite() && radius > 0.0 && length >= 2.0 * radius
            }
            ParticleShape::Circle { radius } => radius.is_finite() && radius > 0.0,
            ParticleShape::Ellipse { semi_axes } => {
                semi_axes.iter().all(|v| v.is_finite() && *v > 0.0)
            }
        };
        if ok_c && ok_s {
            Ok(())
        } else {
            Err(MeshError::InvalidInput(format!(
                "ParticleSpec {self:?}: need a finite centre and angle, positive sizes, and a \
                 capsule length ≥ 2·radius"
            )))
        }
    }

    /// Distance (m) from `x` to the particle boundary (exact for capsule and circle,
    /// to ~1e-4·size for the ellipse).
    pub fn boundary_distance(&self, x: [f64; 2]) -> f64 {
        let (c, s) = (self.angle.cos(), self.angle.sin());
        let d = [x[0] - self.centre[0], x[1] - self.centre[1]];
        // local frame: u along the axis
        let u = c * d[0] + s * d[1];
        let v = -s * d[0] + c * d[1];
        match self.shape {
            ParticleShape::Circle { radius } => ((u * u + v * v).sqrt() - radius).abs(),
            ParticleShape::Capsule { length, radius } => {
                let half = 0.5 * length - radius;
                let uc = u.clamp(-half, half);
                (((u - uc).powi(2) + v * v).sqrt() - radius).abs()
            }
            ParticleShape::Ellipse { semi_axes } => ellipse_distance(semi_axes, u, v),
        }
    }

    /// Is the particle mirror-symmetric about the horizontal line `y = y_c`?
    fn symmetric_about(&self, y_c: f64) -> bool {
        let scale = self.length_scale().max(self.centre[1].abs()).max(y_c.abs());
        if (self.centre[1] - y_c).abs() > 1e-12 * scale {
            return false;
        }
        match self.shape {
            ParticleShape::Circle { .. } => true,
            _ => {
                let q = self.angle / FRAC_PI_2;
                (q - q.round()).abs() < 1e-12
            }
        }
    }

    /// The whole boundary, counter-clockwise, as a closed chain of exact curves.
    fn boundary_segments(&self) -> Vec<BoundarySegment> {
        let c0 = self.centre;
        let th = self.angle;
        let seg = |curve| BoundarySegment {
            curve,
            part: INTERFACE,
        };
        match self.shape {
            ParticleShape::Circle { radius } => vec![seg(Curve::Arc {
                centre: c0,
                radius,
                start_angle: th,
                end_angle: th + 2.0 * PI,
            })],
            ParticleShape::Ellipse { semi_axes } => vec![seg(Curve::EllipseArc {
                centre: c0,
                semi_axes,
                rotation: th,
                start_param: 0.0,
                end_param: 2.0 * PI,
            })],
            ParticleShape::Capsule { length, radius } => {
                let half = 0.5 * length - radius;
                if half <= 1e-12 * radius {
                    return vec![seg(Curve::Arc {
                        centre: c0,
                        radius,
                        start_angle: th,
                        end_angle: th + 2.0 * PI,
                    })];
                }
                let e = [th.cos(), th.sin()];
                let cr = [c0[0] + half * e[0], c0[1] + half * e[1]];
                let cl = [c0[0] - half * e[0], c0[1] - half * e[1]];
                let right = Curve::Arc {
                    centre: cr,
                    radius,
                    start_angle: th - FRAC_PI_2,
                    end_angle: th + FRAC_PI_2,
                };
                let left = Curve::Arc {
                    centre: cl,
                    radius,
                    start_angle: th + FRAC_PI_2,
                    end_angle: th + 3.0 * FRAC_PI_2,
                };
                vec![
                    seg(right),
                    seg(Curve::Line {
                        from: right.end(),
                        to: left.start(),
                    }),
                    seg(left),
                    seg(Curve::Line {
                        from: left.end(),
                        to: right.start(),
                    }),
                ]
            }
        }
    }

    /// For a particle symmetric about its horizontal centre line: the upper half of
    /// the boundary, counter-clockwise from the right crossing R to the left crossing L.
    fn upper_half_segments(&self) -> Vec<BoundarySegment> {
        let c0 = self.centre;
        let seg = |curve| BoundarySegment {
            curve,
            part: INTERFACE,
        };
        let vertical = {
            let q = (self.angle / FRAC_PI_2).round() as i64;
            q.rem_euclid(2) == 1
        };
        match self.shape {
            ParticleShape::Circle { radius } => vec![seg(Curve::Arc {
                centre: c0,
                radius,
                start_angle: 0.0,
                end_angle: PI,
            })],
            ParticleShape::Ellipse { semi_axes } => {
                let ax = if vertical {
                    [semi_axes[1], semi_axes[0]]
                } else {
                    semi_axes
                };
                vec![seg(Curve::EllipseArc {
                    centre: c0,
                    semi_axes: ax,
                    rotation: 0.0,
                    start_param: 0.0,
                    end_param: PI,
                })]
            }
            ParticleShape::Capsule { length, radius } => {
                let half = 0.5 * length - radius;
                if half <= 1e-12 * radius {
                    return vec![seg(Curve::Arc {
                        centre: c0,
                        radius,
                        start_angle: 0.0,
                        end_angle: PI,
                    })];
                }
                if vertical {
                    let top = Curve::Arc {
                        centre: [c0[0], c0[1] + half],
                        radius,
                        start_angle: 0.0,
                        end_angle: PI,
                    };
                    vec![
                        seg(Curve::Line {
                            from: [c0[0] + radius, c0[1]],
                            to: top.start(),
                        }),
                        seg(top),
                        seg(Curve::Line {
                            from: top.end(),
                            to: [c0[0] - radius, c0[1]],
                        }),
                    ]
                } else {
                    let right = Curve::Arc {
                        centre: [c0[0] + half, c0[1]],
                        radius,
                        start_angle: 0.0,
                        end_angle: FRAC_PI_2,
                    };
                    let left = Curve::Arc {
                        centre: [c0[0] - half, c0[1]],
                        radius,
                        start_angle: FRAC_PI_2,
                        end_angle: PI,
                    };
                    vec![
                        seg(right),
                        seg(Curve::Line {
                            from: right.end(),
                            to: left.start(),
                        }),
                        seg(left),
                    ]
                }
            }
        }
    }
}

/// Distance from (u, v) to the ellipse u²/a² + v²/b² = 1 (Newton on the
/// eccentric anomaly after a coarse scan).
fn ellipse_distance(ab: [f64; 2], u: f64, v: f64) -> f64 {
    let (a, b) = (ab[0], ab[1]);
    let f = |t: f64| ((a * t.cos() - u).powi(2) + (b * t.sin() - v).powi(2)).sqrt();
    let mut best_t = 0.0;
    let mut best = f64::INFINITY;
    for k in 0..32 {
        let t = 2.0 * PI * k as f64 / 32.0;
        let d = f(t);
        if d < best {
            best = d;
            best_t = t;
        }
    }
    // Newton on g(t) = d/dt ½|p(t) − x|².
    let mut t = best_t;
    for _ in 0..8 {
        let (c, s) = (t.cos(), t.sin());
        let g = (a * c - u) * (-a * s) + (b * s - v) * (b * c);
        let dg = a * a * s * s + b * b * c * c - (a * c - u) * a * c - (b * s - v) * b * s;
        if dg.abs() < 1e-300 {
            break;
        }
        let step = (g / dg).clamp(-0.2, 0.2);
        t -= step;
    }
    f(t).min(best)
}

/// Element sizes (m) of the channel meshes: `h(x) = min(h_far, h_interface + growth · d(x))`,
/// `d` the distance to the particle boundary.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeshSizing {
    /// Edge length on the particle boundary (m).
    pub h_interface: f64,
    /// Largest edge length, far from the particle (m); also the size of a channel
    /// without particle.
    pub h_far: f64,
    /// Size gradient `dh/dd` (dimensionless; 0.2 grows the size by 20 % per element).
    pub growth: f64,
}

impl MeshSizing {
    /// One knob: `h_interface = length_scale / resolution`, `h_far = 5·h_interface`,
    /// `growth = 0.15`. With `length_scale` = the capsule radius (see
    /// [`ParticleSpec::length_scale`]), resolution 4, 8, 16 give about 17k, 61k and 229k P2
    /// fluid nodes for the seed geometry (100×50 µm channel, 12×2 µm capsule), and
    /// 4.5, 9, 18 about 20k, 80k, 300k (the node count grows like resolution²).
    pub fn from_resolution(resolution: f64, length_scale: f64) -> Self {
        let h = length_scale / resolution;
        MeshSizing {
            h_interface: h,
            h_far: 5.0 * h,
            growth: 0.15,
        }
    }

    fn validate(&self) -> Result<(), MeshError> {
        if !(self.h_interface.is_finite()
            && self.h_far.is_finite()
            && self.growth.is_finite()
            && self.h_interface > 0.0
            && self.h_far >= self.h_interface
            && self.growth > 0.0)
        {
            return Err(MeshError::InvalidInput(format!(
                "MeshSizing {self:?}: need 0 < h_interface ≤ h_far (finite) and growth > 0"
            )));
        }
        Ok(())
    }
}

/// The graded size field around a boundary described by a distance function.
struct GradedSize<'a> {
    sizing: MeshSizing,
    distance: &'a dyn Fn([f64; 2]) -> f64,
}

impl SizeField for GradedSize<'_> {
    fn size_at(&self, x: [f64; 2]) -> f64 {
        (self.sizing.h_interface + self.sizing.growth * (self.distance)(x)).min(self.sizing.h_far)
    }
    fn max_size(&self) -> Option<f64> {
        Some(self.sizing.h_far)
    }
}

/// Twin node lists of the particle boundary: `fluid_nodes[k]` and `solid_nodes[k]`
/// are the same point, listed counter-clockwise about the particle centre,
/// alternating vertex, edge node, vertex, edge node, … (a closed loop: the edge
/// node `2i+1` lies between vertices `2i` and `2i+2 mod n`).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InterfaceMap {
    /// Fluid-mesh node ids.
    pub fluid_nodes: Vec<usize>,
    /// Solid-mesh node ids.
    pub solid_nodes: Vec<usize>,
}

impl InterfaceMap {
    /// Number of interface nodes.
    pub fn len(&self) -> usize {
        self.fluid_nodes.len()
    }
    /// True when there is no interface (channel without particle).
    pub fn is_empty(&self) -> bool {
        self.fluid_nodes.is_empty()
    }
}

/// Result of [`mesh_channel_with_particle`].
#[derive(Clone, Debug)]
pub struct ChannelParticleMesh {
    /// The fluid mesh (channel minus particle), parts [`FLUID_PARTS`].
    pub fluid: TriMesh,
    /// The particle mesh (part `interface`), `None` without particle.
    pub solid: Option<TriMesh>,
    /// Fluid ↔ solid twins along the particle boundary (empty without particle).
    pub interface: InterfaceMap,
}

fn line(from: [f64; 2], to: [f64; 2], part: usize) -> BoundarySegment {
    BoundarySegment {
        curve: Curve::Line { from, to },
        part,
    }
}

fn parts_list(with_interface: bool, with_symmetry: bool) -> Vec<String> {
    let mut p: Vec<String> = FLUID_PARTS[..if with_interface { 5 } else { 4 }]
        .iter()
        .map(|s| s.to_string())
        .collect();
    if with_symmetry {
        p.push("symmetry".into());
    }
    p
}

/// Check that the discretised particle lies strictly inside the channel.
fn check_inside(channel: &ChannelSpec, pts: &[[f64; 2]]) -> Result<(), MeshError> {
    for p in pts {
        if !(p[0] > channel.x_min
            && p[0] < channel.x_max
            && p[1] > channel.y_min
            && p[1] < channel.y_max)
        {
            return Err(MeshError::InvalidInput(format!(
                "particle boundary point {p:?} is not strictly inside the channel {channel:?}: \
                 move the particle (ParticleSpec::centre) or enlarge the channel"
            )));
        }
    }
    Ok(())
}

/// Mesh a channel, optionally with a particle: fluid mesh, particle mesh and the
/// interface map (see the module docs). With `symmetric = true` the upper half
/// (y ≥ centre line) is meshed and reflected, so the meshes are exactly
/// mirror-symmetric; this is an error unless the particle is centred on the
/// channel's centre line with its axis at a multiple of 90° (circles at any angle).
pub fn mesh_channel_with_particle(
    channel: &ChannelSpec,
    particle: Option<&ParticleSpec>,
    sizing: &MeshSizing,
    symmetric: bool,
) -> Result<ChannelParticleMesh, MeshError> {
    let t0 = std::time::Instant::now();
    channel.validate()?;
    sizing.validate()?;
    if let Some(p) = particle {
        p.validate()?;
        if symmetric && !p.symmetric_about(channel.centre_y()) {
            return Err(MeshError::NotSymmetric(format!(
                "particle centre y = {} (channel centre line y = {}) and angle {} rad: a \
                 symmetric mesh needs the centre on the centre line and the angle a multiple \
                 of π/2; set symmetric = false",
                p.centre[1],
                channel.centre_y(),
                p.angle
            )));
        }
    }
    let opts = RefineOptions::default();
    let far = |_x: [f64; 2]| f64::INFINITY;
    let dist_fn: Box<dyn Fn([f64; 2]) -> f64> = match particle {
        Some(p) => {
            let p = *p;
            Box::new(move |x| p.boundary_distance(x))
        }
        None => Box::new(far),
    };
    let size = GradedSize {
        sizing: *sizing,
        distance: &*dist_fn,
    };
    let (xa, xb, ya, yb) = (channel.x_min, channel.x_max, channel.y_min, channel.y_max);
    let out = if !symmetric {
        let outer = discretise_chain(
            &[
                line([xa, ya], [xb, ya], WALL_BOTTOM),
                line([xb, ya], [xb, yb], OUTLET),
                line([xb, yb], [xa, yb], WALL_TOP),
                line([xa, yb], [xa, ya], INLET),
            ],
            &size,
        )?;
        let mut domain = PlanarDomain {
            parts: parts_list(particle.is_some(), false),
            loops: vec![DiscreteLoop::from_closed_chain(&outer)?],
        };
        match particle {
            None => {
                let m = mesh_planar_domain(&domain, &size, &opts)?;
                ChannelParticleMesh {
                    fluid: m.mesh,
                    solid: None,
                    interface: InterfaceMap::default(),
                }
            }
            Some(p) => {
                let chain = discretise_chain(&p.boundary_segments(), &size)?;
                check_inside(channel, &chain.vertices)?;
                let hole = DiscreteLoop::from_closed_chain(&chain)?;
                domain.loops.push(hole.clone());
                let fm = mesh_planar_domain(&domain, &size, &opts)?;
                let solid_domain = PlanarDomain {
                    parts: vec!["interface".into()],
                    loops: vec![DiscreteLoop {
                        edge_parts: vec![0; hole.edge_parts.len()],
                        ..hole
                    }],
                };
                let sm = mesh_planar_domain(&solid_domain, &size, &opts)?;
                ChannelParticleMesh {
                    fluid: fm.mesh,
                    solid: Some(sm.mesh),
                    interface: InterfaceMap {
                        fluid_nodes: fm.loop_nodes[1].clone(),
                        solid_nodes: sm.loop_nodes[0].clone(),
                    },
                }
            }
        }
    } else {
        mesh_symmetric(channel, particle, &size, &opts)?
    };
    tracing::info!(
        fluid_nodes = out.fluid.n_nodes(),
        fluid_vertices = out.fluid.n_vertices,
        fluid_elements = out.fluid.n_elements(),
        solid_nodes = out.solid.as_ref().map_or(0, |s| s.n_nodes()),
        solid_elements = out.solid.as_ref().map_or(0, |s| s.n_elements()),
        interface_nodes = out.interface.len(),
        symmetric,
        seconds = t0.elapsed().as_secs_f64(),
        "meshed channel with particle"
    );
    Ok(out)
}

fn mesh_symmetric(
    channel: &ChannelSpec,
    particle: Option<&ParticleSpec>,
    size: &dyn SizeField,
    opts: &RefineOptions,
) -> Result<ChannelParticleMesh, MeshError> {
    let (xa, xb, yb) = (channel.x_min, channel.x_max, channel.y_max);
    let yc = channel.centre_y();
    let parts = parts_list(particle.is_some(), true);
    let sym = parts.len() - 1;
    // reflected copies: wall_top ↔ wall_bottom, everything else keeps its part
    let lower_parts: Vec<usize> = (0..parts.len())
        .map(|p| match p {
            WALL_TOP => WALL_BOTTOM,
            WALL_BOTTOM => WALL_TOP,
            p => p,
        })
        .collect();
    let top_and_sides = discretise_chain(
        &[
            line([xb, yc], [xb, yb], OUTLET),
            line([xb, yb], [xa, yb], WALL_TOP),
            line([xa, yb], [xa, yc], INLET),
        ],
        size,
    )?;
    match particle {
        None => {
            let mut chain = discretise_chain(&[line([xa, yc], [xb, yc], sym)], size)?;
            chain.append(&top_and_sides, 0.0)?;
            let half = mesh_planar_domain(
                &PlanarDomain {
                    parts,
                    loops: vec![DiscreteLoop::from_closed_chain(&chain)?],
                },
                size,
                opts,
            )?;
            let full = reflect_about_horizontal(&half.mesh, yc, sym, &lower_parts)?;
            Ok(ChannelParticleMesh {
                fluid: full.mesh,
                solid: None,
                interface: InterfaceMap::default(),
            })
        }
        Some(p) => {
            // Upper half of the particle boundary, R → L (CCW), with exact seam points.
            let mut upper = discretise_chain(&p.upper_half_segments(), size)?;
            let last = upper.vertices.len() - 1;
            upper.vertices[0][1] = yc;
            upper.vertices[last][1] = yc;
            check_inside(channel, &upper.vertices)?;
            let (r, l) = (upper.vertices[0], upper.vertices[last]);
            let n_up = upper.n_edges();
            let (full_f, upper_f) = symmetric_fluid_from_upper(channel, &upper, size, opts)?;
            // Solid upper half: particle R → L (part 0 = interface), centre line L → R (part 1).
            let mut sl = DiscreteChain {
                edge_parts: vec![0; n_up],
                ..upper.clone()
            };
            let mut seam = discretise_chain(&[line(l, r, 1)], size)?;
            seam.edge_parts.iter_mut().for_each(|q| *q = 1);
            sl.append(&seam, 0.0)?;
            let half_s = mesh_planar_domain(
                &PlanarDomain {
                    parts: vec!["interface".into(), "symmetry".into()],
                    loops: vec![DiscreteLoop::from_closed_chain(&sl)?],
                },
                size,
                opts,
            )?;
            let full_s = reflect_about_horizontal(&half_s.mesh, yc, 1, &[0, 1])?;
            let ls = &half_s.loop_nodes[0];
            let upper_s: Vec<usize> = ls[..=2 * n_up].to_vec();
            let interface = InterfaceMap {
                fluid_nodes: full_loop(&upper_f, &full_f),
                solid_nodes: full_loop(&upper_s, &full_s),
            };
            Ok(ChannelParticleMesh {
                fluid: full_f.mesh,
                solid: Some(full_s.mesh),
                interface,
            })
        }
    }
}

/// Full CCW interface loop from the upper-half list R → L (half-mesh ids): the
/// upper nodes, then the mirror images of the upper list reversed, without the
/// seam points L and R.
fn full_loop(upper: &[usize], m: &MirroredMesh) -> Vec<usize> {
    let mut v: Vec<usize> = upper.iter().map(|&k| m.upper_of[k]).collect();
    let n = upper.len();
    v.extend(upper[1..n - 1].iter().rev().map(|&k| m.lower_of[k]));
    v
}

/// Mesh the fluid's upper half around the upper particle chain `upper` (R → L,
/// CCW about the particle, end points exactly on the centre line) and reflect.
/// Returns the mirrored mesh and the half-mesh ids of the chain's nodes R → L.
fn symmetric_fluid_from_upper(
    channel: &ChannelSpec,
    upper: &DiscreteChain,
    size: &dyn SizeField,
    opts: &RefineOptions,
) -> Result<(MirroredMesh, Vec<usize>), MeshError> {
    let (xa, xb, yb) = (channel.x_min, channel.x_max, channel.y_max);
    let yc = channel.centre_y();
    let parts = parts_list(true, true);
    let sym = parts.len() - 1;
    let lower_parts: Vec<usize> = (0..parts.len())
        .map(|p| match p {
            WALL_TOP => WALL_BOTTOM,
            WALL_BOTTOM => WALL_TOP,
            p => p,
        })
        .collect();
    let last = upper.vertices.len() - 1;
    let (r, l) = (upper.vertices[0], upper.vertices[last]);
    if r[1] != yc || l[1] != yc || !(r[0] > l[0]) {
        return Err(MeshError::NotSymmetric(format!(
            "upper particle chain must run from the right centre-line point to the left one \
             (got {r:?} → {l:?}, centre line y = {yc})"
        )));
    }
    let n_up = upper.n_edges();
    // Centre line x_min → L, particle L → R, centre line R → x_max, outlet, top wall, inlet.
    let mut fl = discretise_chain(&[line([xa, yc], l, sym)], size)?;
    let n_left = fl.n_edges();
    fl.append(&upper.reversed(), 0.0)?;
    fl.append(&discretise_chain(&[line(r, [xb, yc], sym)], size)?, 0.0)?;
    fl.append(
        &discretise_chain(
            &[
                line([xb, yc], [xb, yb], OUTLET),
                line([xb, yb], [xa, yb], WALL_TOP),
                line([xa, yb], [xa, yc], INLET),
            ],
            size,
        )?,
        0.0,
    )?;
    let half = mesh_planar_domain(
        &PlanarDomain {
            parts,
            loops: vec![DiscreteLoop::from_closed_chain(&fl)?],
        },
        size,
        opts,
    )?;
    // The particle piece is loop vertices n_left ..= n_left + n_up, L → R.
    let lf = &half.loop_nodes[0];
    let mut upper_ids: Vec<usize> = lf[2 * n_left..=2 * (n_left + n_up)].to_vec();
    upper_ids.reverse();
    let full = reflect_about_horizontal(&half.mesh, yc, sym, &lower_parts)?;
    Ok((full, upper_ids))
}

/// As [`mesh_fluid_around_interface`], for a particle that is mirror-symmetric about
/// the channel's centre line: the fluid's upper half is meshed and reflected, so the
/// remeshed fluid is exactly symmetric.
///
/// The loop must have exactly two vertices within `symmetry_tolerance` (m) of the
/// centre line and pair up, node by node, with its mirror image within the same
/// tolerance. Nodes of the upper half are kept bit-exactly, except that the two
/// seam vertices get `y` = centre line exactly; the lower half's nodes are replaced
/// by the exact mirror images of their upper twins (each moves by at most
/// `symmetry_tolerance`). Use the returned mesh's coordinates of the returned ids
/// as the new interface positions.
pub fn mesh_fluid_around_interface_symmetric(
    channel: &ChannelSpec,
    interface_nodes: &[[f64; 2]],
    sizing: &MeshSizing,
    symmetry_tolerance: f64,
) -> Result<(TriMesh, Vec<usize>), MeshError> {
    let t0 = std::time::Instant::now();
    channel.validate()?;
    sizing.validate()?;
    let n = interface_nodes.len();
    if n < 8 || n % 4 != 0 {
        return Err(MeshError::InvalidInput(format!(
            "interface_nodes has {n} entries: a symmetric P2 loop has a multiple of 4 (≥ 8)"
        )));
    }
    if !(symmetry_tolerance.is_finite() && symmetry_tolerance >= 0.0) {
        return Err(MeshError::InvalidInput(format!(
            "symmetry_tolerance = {symmetry_tolerance}: give a finite length ≥ 0 (m)"
        )));
    }
    let yc = channel.centre_y();
    let tol = symmetry_tolerance;
    let seam: Vec<usize> = (0..n)
        .step_by(2)
        .filter(|&k| (interface_nodes[k][1] - yc).abs() <= tol)
        .collect();
    if seam.len() != 2 {
        return Err(MeshError::NotSymmetric(format!(
            "{} interface vertices lie within {tol:e} m of the centre line y = {yc}: need \
             exactly two (where the boundary crosses it)",
            seam.len()
        )));
    }
    let (i_r, i_l) = if interface_nodes[seam[0]][0] > interface_nodes[seam[1]][0] {
        (seam[0], seam[1])
    } else {
        (seam[1], seam[0])
    };
    if (i_l + n - i_r) % n != n / 2 {
        return Err(MeshError::NotSymmetric(
            "the two centre-line vertices do not split the loop into halves of equal length".into(),
        ));
    }
    let at = |j: isize| interface_nodes[((i_r as isize + j).rem_euclid(n as isize)) as usize];
    let half_n = (n / 2) as isize;
    let mut worst: f64 = 0.0;
    for j in 0..=half_n {
        let (u, w) = (at(j), at(-j));
        worst = worst
            .max((u[0] - w[0]).abs())
            .max((u[1] + w[1] - 2.0 * yc).abs());
    }
    if worst > tol {
        return Err(MeshError::NotSymmetric(format!(
            "the interface loop deviates from its mirror image by {worst:e} m > \
             symmetry_tolerance = {tol:e} m"
        )));
    }
    // Upper chain R → L (CCW), exact seam points.
    let mut upper = DiscreteChain::default();
    for j in 0..=half_n {
        let mut q = at(j);
        if j == 0 || j == half_n {
            q[1] = yc;
        }
        if j % 2 == 0 {
            upper.vertices.push(q);
        } else {
            upper.edge_nodes.push(q);
            upper.edge_parts.push(INTERFACE);
        }
    }
    if upper.vertices.iter().any(|q| q[1] < yc)
        || upper.vertices[1..upper.vertices.len() - 1]
            .iter()
            .any(|q| q[1] <= yc)
    {
        return Err(MeshError::NotSymmetric(
            "going counter-clockwise from the right centre-line vertex, the loop must stay \
             above the centre line until the left one"
                .into(),
        ));
    }
    check_inside(channel, interface_nodes)?;
    let mut full_pts = upper.vertices.clone();
    full_pts.extend(upper.vertices.iter().rev().map(|q| [q[0], 2.0 * yc - q[1]]));
    let dist = PolylineDistance::new(&full_pts);
    let dist_fn = |x: [f64; 2]| dist.distance(x, sizing);
    let size = GradedSize {
        sizing: *sizing,
        distance: &dist_fn,
    };
    let (full, upper_ids) =
        symmetric_fluid_from_upper(channel, &upper, &size, &RefineOptions::default())?;
    let ccw = full_loop(&upper_ids, &full); // starts at R
    let ids: Vec<usize> = (0..n).map(|k| ccw[(k + n - i_r) % n]).collect();
    tracing::info!(
        fluid_nodes = full.mesh.n_nodes(),
        fluid_elements = full.mesh.n_elements(),
        interface_nodes = n,
        max_symmetry_correction = worst,
        seconds = t0.elapsed().as_secs_f64(),
        "remeshed symmetric fluid around interface"
    );
    Ok((full.mesh, ids))
}

/// Remesh the fluid around a given (deformed) particle boundary: `interface_nodes`
/// is a closed P2 loop `[v0, m0, v1, m1, …]` (m), counter-clockwise about the
/// particle; its vertices become constrained mesh vertices and its edge nodes the
/// edge nodes of those boundary edges, both kept bit-exactly (not re-placed on any
/// curve). The channel walls are rediscretised at `sizing`, graded with the
/// distance to the given boundary.
///
/// Returns the fluid mesh (parts [`FLUID_PARTS`]) and the fluid node ids of the
/// given nodes, in the given order.
pub fn mesh_fluid_around_interface(
    channel: &ChannelSpec,
    interface_nodes: &[[f64; 2]],
    sizing: &MeshSizing,
) -> Result<(TriMesh, Vec<usize>), MeshError> {
    mesh_fluid_around_interface_with(channel, interface_nodes, sizing, &RefineOptions::default())
}

/// As [`mesh_fluid_around_interface`] with explicit refinement options (e.g. the
/// repair of elements on strongly curved interface edges,
/// [`RefineOptions::repair_min_relative_det_j`], switched off or set to another target).
pub fn mesh_fluid_around_interface_with(
    channel: &ChannelSpec,
    interface_nodes: &[[f64; 2]],
    sizing: &MeshSizing,
    options: &RefineOptions,
) -> Result<(TriMesh, Vec<usize>), MeshError> {
    let t0 = std::time::Instant::now();
    channel.validate()?;
    sizing.validate()?;
    let n = interface_nodes.len();
    if n < 6 || n % 2 != 0 {
        return Err(MeshError::InvalidInput(format!(
            "interface_nodes has {n} entries: need an even number ≥ 6 \
             (vertex, edge node, vertex, edge node, …)"
        )));
    }
    let hole = DiscreteLoop {
        vertices: interface_nodes.iter().step_by(2).copied().collect(),
        edge_nodes: interface_nodes.iter().skip(1).step_by(2).copied().collect(),
        edge_parts: vec![INTERFACE; n / 2],
    };
    if interface_nodes
        .iter()
        .any(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(MeshError::InvalidInput(
            "interface_nodes contains a non-finite coordinate".into(),
        ));
    }
    if hole.signed_area() <= 0.0 {
        return Err(MeshError::InvalidInput(format!(
            "interface_nodes enclose signed area {:.3e} ≤ 0: list them counter-clockwise",
            hole.signed_area()
        )));
    }
    check_inside(channel, interface_nodes)?;
    let dist = PolylineDistance::new(interface_nodes);
    let dist_fn = |x: [f64; 2]| dist.distance(x, sizing);
    let size = GradedSize {
        sizing: *sizing,
        distance: &dist_fn,
    };
    let (xa, xb, ya, yb) = (channel.x_min, channel.x_max, channel.y_min, channel.y_max);
    let outer = discretise_chain(
        &[
            line([xa, ya], [xb, ya], WALL_BOTTOM),
            line([xb, ya], [xb, yb], OUTLET),
            line([xb, yb], [xa, yb], WALL_TOP),
            line([xa, yb], [xa, ya], INLET),
        ],
        &size,
    )?;
    let domain = PlanarDomain {
        parts: parts_list(true, false),
        loops: vec![DiscreteLoop::from_closed_chain(&outer)?, hole],
    };
    let m = mesh_planar_domain(&domain, &size, options)?;
    tracing::info!(
        fluid_nodes = m.mesh.n_nodes(),
        fluid_elements = m.mesh.n_elements(),
        interface_nodes = n,
        seconds = t0.elapsed().as_secs_f64(),
        "remeshed fluid around interface"
    );
    let ids = m.loop_nodes[1].clone();
    Ok((m.mesh, ids))
}

/// Distance to a closed polyline, with a bounding-circle shortcut: points farther
/// than the distance at which the size field saturates skip the segment loop.
struct PolylineDistance {
    pts: Vec<[f64; 2]>,
    centre: [f64; 2],
    radius: f64,
}

impl PolylineDistance {
    fn new(pts: &[[f64; 2]]) -> Self {
        let n = pts.len() as f64;
        let centre = [
            pts.iter().map(|p| p[0]).sum::<f64>() / n,
            pts.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        let radius = pts
            .iter()
            .map(|p| super::curve::dist(*p, centre))
            .fold(0.0, f64::max);
        PolylineDistance {
            pts: pts.to_vec(),
            centre,
            radius,
        }
    }

    fn distance(&self, x: [f64; 2], sizing: &MeshSizing) -> f64 {
        let lower = super::curve::dist(x, self.centre) - self.radius;
        let saturate = (sizing.h_far - sizing.h_interface) / sizing.growth;
        if lower > saturate {
            return lower;
        }
        let n = self.pts.len();
        let mut best = f64::INFINITY;
        for i in 0..n {
            let (a, b) = (self.pts[i], self.pts[(i + 1) % n]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let l2 = d[0] * d[0] + d[1] * d[1];
            let t = if l2 > 0.0 {
                (((x[0] - a[0]) * d[0] + (x[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = [a[0] + t * d[0] - x[0], a[1] + t * d[1] - x[1]];
            best = best.min(q[0] * q[0] + q[1] * q[1]);
        }
        best.sqrt()
    }
}
