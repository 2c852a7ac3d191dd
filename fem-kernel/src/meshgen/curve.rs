//! Exact boundary curves and their discretisation at a size field.
//!
//! A boundary is a chain of [`BoundarySegment`]s, each an exact [`Curve`]
//! parametrised on `t ∈ [0, 1]` and labelled with a part. Discretising a chain
//! places vertices by equidistributing `∫ ds / h(x(s))` and puts every P2 edge
//! node ON the curve at the parameter midpoint of its edge, so the P2 boundary
//! is isoparametric (second-order accurate geometry).

use super::error::MeshError;
use super::planar::SizeField;
use crate::mesh::PartId;

/// `(cos θ, sin θ)`, exact at multiples of π/2 (so that arcs that start or end
/// on an axis give points exactly on that axis).
pub fn cos_sin_exact(theta: f64) -> (f64, f64) {
    let q = theta / std::f64::consts::FRAC_PI_2;
    let k = q.round();
    if (q - k).abs() < 1e-14 {
        match (k as i64).rem_euclid(4) {
            0 => (1.0, 0.0),
            1 => (0.0, 1.0),
            2 => (-1.0, 0.0),
            _ => (0.0, -1.0),
        }
    } else {
        (theta.cos(), theta.sin())
    }
}

/// An exact planar curve, parametrised on `t ∈ [0, 1]`. Lengths in the caller's unit (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Curve {
    /// Straight segment `from → to`.
    Line {
        /// Start point.
        from: [f64; 2],
        /// End point.
        to: [f64; 2],
    },
    /// Circular arc `centre + radius (cos θ, sin θ)`, θ from `start_angle` to
    /// `end_angle` (radians; counter-clockwise if `end_angle > start_angle`).
    Arc {
        /// Centre.
        centre: [f64; 2],
        /// Radius (> 0).
        radius: f64,
        /// Angle at t = 0 (rad).
        start_angle: f64,
        /// Angle at t = 1 (rad).
        end_angle: f64,
    },
    /// Elliptic arc `centre + R(rotation) (a cos τ, b sin τ)`, τ from `start_param`
    /// to `end_param` (radians, eccentric anomaly).
    EllipseArc {
        /// Centre.
        centre: [f64; 2],
        /// Semi-axes `[a, b]` along the rotated x and y axes.
        semi_axes: [f64; 2],
        /// Rotation of the a-axis from +x (rad, CCW).
        rotation: f64,
        /// τ at t = 0.
        start_param: f64,
        /// τ at t = 1.
        end_param: f64,
    },
}

impl Curve {
    /// Point at parameter `t ∈ [0, 1]`.
    pub fn point(&self, t: f64) -> [f64; 2] {
        match *self {
            Curve::Line { from, to } => {
                if t == 1.0 {
                    to
                } else {
                    [
                        from[0] + t * (to[0] - from[0]),
                        from[1] + t * (to[1] - from[1]),
                    ]
                }
            }
            Curve::Arc {
                centre,
                radius,
                start_angle,
                end_angle,
            } => {
                let th = if t == 1.0 {
                    end_angle
                } else {
                    start_angle + t * (end_angle - start_angle)
                };
                let (c, s) = cos_sin_exact(th);
                [centre[0] + radius * c, centre[1] + radius * s]
            }
            Curve::EllipseArc {
                centre,
                semi_axes,
                rotation,
                start_param,
                end_param,
            } => {
                let tau = if t == 1.0 {
                    end_param
                } else {
                    start_param + t * (end_param - start_param)
                };
                let (c, s) = cos_sin_exact(tau);
                let (u, v) = (semi_axes[0] * c, semi_axes[1] * s);
                let (cr, sr) = cos_sin_exact(rotation);
                [centre[0] + cr * u - sr * v, centre[1] + sr * u + cr * v]
            }
        }
    }

    /// Start point (`t = 0`).
    pub fn start(&self) -> [f64; 2] {
        self.point(0.0)
    }

    /// End point (`t = 1`).
    pub fn end(&self) -> [f64; 2] {
        self.point(1.0)
    }

    /// Minimum number of edges needed to resolve the curvature (arcs: at most
    /// 22.5° per edge), independent of the size field.
    fn min_edges(&self) -> usize {
        let span = match *self {
            Curve::Line { .. } => return 1,
            Curve::Arc {
                start_angle,
                end_angle,
                ..
            } => (end_angle - start_angle).abs(),
            Curve::EllipseArc {
                start_param,
                end_param,
                semi_axes,
                ..
            } => {
                let ecc = semi_axes[0].max(semi_axes[1]) / semi_axes[0].min(semi_axes[1]);
                (end_param - start_param).abs() * ecc.max(1.0)
            }
        };
        ((span / (std::f64::consts::PI / 8.0)).ceil() as usize).max(1)
    }

    /// Check that the curve's data are finite and non-degenerate.
    pub fn validate(&self) -> Result<(), MeshError> {
        let ok = match *self {
            Curve::Line { from, to } => from.iter().chain(&to).all(|v| v.is_finite()) && from != to,
            Curve::Arc {
                centre,
                radius,
                start_angle,
                end_angle,
            } => {
                centre.iter().all(|v| v.is_finite())
                    && radius.is_finite()
                    && radius > 0.0
                    && start_angle.is_finite()
                    && end_angle.is_finite()
                    && start_angle != end_angle
            }
            Curve::EllipseArc {
                centre,
                semi_axes,
                rotation,
                start_param,
                end_param,
            } => {
                centre.iter().all(|v| v.is_finite())
                    && semi_axes.iter().all(|v| v.is_finite() && *v > 0.0)
                    && rotation.is_finite()
                    && start_param.is_finite()
                    && end_param.is_finite()
                    && start_param != end_param
            }
        };
        if ok {
            Ok(())
        } else {
            Err(MeshError::InvalidInput(format!(
                "boundary curve {self:?} is degenerate or not finite: give finite coordinates, \
                 positive radii and a non-empty parameter range"
            )))
        }
    }
}

/// One labelled piece of a boundary chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundarySegment {
    /// The exact curve.
    pub curve: Curve,
    /// The boundary part its edges belong to (index into the domain's part names).
    pub part: PartId,
}

/// A discretised open chain: `vertices.len() = edge_nodes.len() + 1`; edge `i` runs
/// `vertices[i] → vertices[i+1]` with P2 node `edge_nodes[i]` and part `edge_parts[i]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiscreteChain {
    /// Chain vertices in order (first and last included).
    pub vertices: Vec<[f64; 2]>,
    /// P2 node of each edge.
    pub edge_nodes: Vec<[f64; 2]>,
    /// Part of each edge.
    pub edge_parts: Vec<PartId>,
}

impl DiscreteChain {
    /// Number of edges.
    pub fn n_edges(&self) -> usize {
        self.edge_nodes.len()
    }

    /// The same chain traversed backwards.
    pub fn reversed(&self) -> DiscreteChain {
        let mut c = self.clone();
        c.vertices.reverse();
        c.edge_nodes.reverse();
        c.edge_parts.reverse();
        c
    }

    /// The chain mapped point-wise by `f` (e.g. a reflection).
    pub fn mapped(&self, f: impl Fn([f64; 2]) -> [f64; 2]) -> DiscreteChain {
        DiscreteChain {
            vertices: self.vertices.iter().map(|&p| f(p)).collect(),
            edge_nodes: self.edge_nodes.iter().map(|&p| f(p)).collect(),
            edge_parts: self.edge_parts.clone(),
        }
    }

    /// Append `other`, whose first vertex must coincide with this chain's last
    /// (within `tol`); the shared vertex is kept from `self`.
    pub fn append(&mut self, other: &DiscreteChain, tol: f64) -> Result<(), MeshError> {
        if let (Some(a), Some(b)) = (self.vertices.last(), other.vertices.first()) {
            if dist(*a, *b) > tol {
                return Err(MeshError::InvalidInput(format!(
                    "boundary chain is not continuous: piece ends at {a:?} but the next starts \
                     at {b:?}; make consecutive segments share their end points"
                )));
            }
            self.vertices.extend_from_slice(&other.vertices[1..]);
        } else {
            self.vertices.extend_from_slice(&other.vertices);
        }
        self.edge_nodes.extend_from_slice(&other.edge_nodes);
        self.edge_parts.extend_from_slice(&other.edge_parts);
        Ok(())
    }
}

pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Parameters `0 = t_0 < … < t_n = 1` equidistributing `∫ |x'(t)| / h(x(t)) dt`.
fn equidistributed_parameters(curve: &Curve, size: &dyn SizeField) -> Result<Vec<f64>, MeshError> {
    const SAMPLES: usize = 4096;
    let mut cum = Vec::with_capacity(SAMPLES + 1);
    cum.push(0.0);
    let mut prev = curve.point(0.0);
    let mut h_prev = size.size_at(prev);
    let mut total = 0.0;
    for k in 1..=SAMPLES {
        let t = k as f64 / SAMPLES as f64;
        let p = curve.point(t);
        let h = size.size_at(p);
        if !(h.is_finite() && h > 0.0) {
            return Err(MeshError::InvalidInput(format!(
                "size field returned {h} at {p:?}: it must be finite and positive everywhere"
            )));
        }
        total += dist(prev, p) * 0.5 * (1.0 / h + 1.0 / h_prev);
        cum.push(total);
        prev = p;
        h_prev = h;
    }
    let n = (total.round() as usize).max(curve.min_edges()).max(1);
    if n > 10_000_000 {
        return Err(MeshError::InvalidInput(format!(
            "boundary curve {curve:?} would get {n} edges: the size field is far too small"
        )));
    }
    let mut ts = Vec::with_capacity(n + 1);
    ts.push(0.0);
    let mut k = 0;
    for j in 1..n {
        let target = total * j as f64 / n as f64;
        while cum[k + 1] < target {
            k += 1;
        }
        let span = cum[k + 1] - cum[k];
        let frac = if span > 0.0 {
            (target - cum[k]) / span
        } else {
            0.0
        };
        ts.push((k as f64 + frac) / SAMPLES as f64);
    }
    ts.push(1.0);
    Ok(ts)
}

/// Discretise one segment at the size field (vertices include both ends).
pub fn discretise_segment(
    seg: &BoundarySegment,
    size: &dyn SizeField,
) -> Result<DiscreteChain, MeshError> {
    seg.curve.validate()?;
    let ts = equidistributed_parameters(&seg.curve, size)?;
    let n = ts.len() - 1;
    Ok(DiscreteChain {
        vertices: ts.iter().map(|&t| seg.curve.point(t)).collect(),
        edge_nodes: (0..n)
            .map(|i| seg.curve.point(0.5 * (ts[i] + ts[i + 1])))
            .collect(),
        edge_parts: vec![seg.part; n],
    })
}

/// Discretise a chain of segments; consecutive segments must share end points
/// (within `1e-12` of the chain's extent), the shared vertex is the earlier
/// segment's end.
pub fn discretise_chain(
    segments: &[BoundarySegment],
    size: &dyn SizeField,
) -> Result<DiscreteChain, MeshError> {
    let mut out = DiscreteChain::default();
    let mut extent: f64 = 0.0;
    for s in segments {
        let (a, b) = (s.curve.start(), s.curve.end());
        extent = extent
            .max(a[0].abs())
            .max(a[1].abs())
            .max(b[0].abs())
            .max(b[1].abs());
    }
    let tol = 1e-12 * extent.max(f64::MIN_POSITIVE);
    for s in segments {
        let piece = discretise_segment(s, size)?;
        out.append(&piece, tol)?;
    }
    Ok(out)
}
