//! Constitutive laws at a quadrature point, plane strain, total Lagrangian.
//!
//! Every law implements [`Material`]: given the in-plane deformation gradient
//! `F` (2×2, `F33 = 1`), it returns the first Piola–Kirchhoff stress `P = ∂W/∂F`
//! (Pa) and the material tangent `A = ∂P/∂F` (Pa). One assembler
//! ([`crate::hyperelastic`]) serves every law.
//!
//! Incompressibility is not part of `P`: a law declares its [`Volumetric`]
//! treatment and the assembler adds the mixed pressure term `−p J F⁻ᵀ`
//! (Taylor–Hood P2–P1, `p` a P1 field, Pa) with
//! * `Incompressible`: the constraint `J = 1` (`p` a Lagrange multiplier),
//! * `Penalty { bulk_modulus: κ }`: the perturbed Lagrangian `J − 1 + p/κ = 0`,
//!   equivalent to the volumetric energy `κ/2 (J − 1)²`.
//!
//! Index conventions: `P[(i, J)]`, tangent flattened as `A[(2i+J, 2k+L)] = ∂P_iJ/∂F_kL`.
//! The tensors are nalgebra's fixed-size matrices ([`Mat2`], [`Tangent`]).

use nalgebra::{Matrix2, Matrix4};
use serde::{Deserialize, Serialize};

/// 2×2 tensor (F, P, S, σ): `m[(i, j)]`.
pub type Mat2 = Matrix2<f64>;
/// Fourth-order tangent `∂P_iJ/∂F_kL` flattened to the 4×4 matrix `[(2i+J, 2k+L)]`.
pub type Tangent = Matrix4<f64>;

/// How the volumetric response is treated by the assembler.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Volumetric {
    /// Pure displacement formulation (the law's `P` is complete).
    Displacement,
    /// Exact incompressibility `J = 1` through a P1 pressure multiplier.
    Incompressible,
    /// Mixed nearly incompressible: `J − 1 + p/κ = 0`, κ (Pa) the bulk modulus.
    Penalty {
        /// Bulk modulus κ (Pa).
        bulk_modulus: f64,
    },
}

/// A constitutive law at one quadrature point.
pub trait Material: Send + Sync + std::fmt::Debug {
    /// Short name for logs.
    fn name(&self) -> &'static str;
    /// First Piola–Kirchhoff stress `P` (Pa) and tangent `∂P/∂F` (Pa) at `F`
    /// (without the mixed pressure term, see module docs).
    fn stress_and_tangent(&self, f: &Mat2) -> (Mat2, Tangent);
    /// Strain energy density `W(F)` (J/m³) without the mixed pressure term.
    fn energy_density(&self, f: &Mat2) -> f64;
    /// Volumetric treatment.
    fn volumetric(&self) -> Volumetric;
    /// Representative stiffness (Pa) used to nondimensionalise stresses.
    fn reference_modulus(&self) -> f64;
}

/// Cofactor `cof F = J F⁻ᵀ` of a 2×2 matrix (defined for singular `F` too, unlike
/// `J · F.try_inverse()ᵀ`).
#[inline]
pub fn cofactor(f: &Mat2) -> Mat2 {
    Mat2::new(f[(1, 1)], -f[(1, 0)], -f[(0, 1)], f[(0, 0)])
}

/// `F⁻ᵀ`, NaN where `det F = 0` (the assembler rejects such states as non-finite).
#[inline]
fn inverse_transpose(f: &Mat2) -> Mat2 {
    f.try_inverse()
        .map_or_else(|| Mat2::repeat(f64::NAN), |inv| inv.transpose())
}

/// `∂(cof F)_iJ / ∂F_kL` (constant in 2D), flattened like [`Tangent`] (rows as written).
pub const COFACTOR_DERIVATIVE: Tangent = Matrix4::new(
    0.0, 0.0, 0.0, 1.0, //
    0.0, 0.0, -1.0, 0.0, //
    0.0, -1.0, 0.0, 0.0, //
    1.0, 0.0, 0.0, 0.0,
);

#[inline]
fn delta(i: usize, j: usize) -> f64 {
    if i == j {
        1.0
    } else {
        0.0
    }
}

/// Neo-Hookean solid, plane strain: `W = G/2 (I_c − 3) − G ln J` with
/// `I_c = C11 + C22 + 1`, plus the volumetric treatment `volumetric`.
///
/// With `Incompressible` this is the seed's eq. (10) `W = G0/2 (I_c − 3)` on
/// `J = 1` (the `−G ln J` term vanishes there and only shifts the multiplier so
/// that `p = 0` in the stress-free state: `σ = G (b − I) − p I`).
/// With `Penalty { κ }` it is the standard nearly incompressible law
/// `G/2 (I_c − 3) − G ln J + κ/2 (J − 1)²`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NeoHookean {
    /// Shear modulus G (Pa).
    pub shear_modulus: f64,
    /// Incompressible or penalty (a `Displacement` choice is rejected by the solver).
    pub volumetric: Volumetric,
}

impl Material for NeoHookean {
    fn name(&self) -> &'static str {
        match self.volumetric {
            Volumetric::Incompressible => "neo-Hookean (incompressible, mixed u-p)",
            _ => "neo-Hookean (nearly incompressible, mixed u-p)",
        }
    }
    fn stress_and_tangent(&self, f: &Mat2) -> (Mat2, Tangent) {
        let g = self.shear_modulus;
        let finv_t = inverse_transpose(f);
        let p = (f - finv_t) * g;
        let a = Tangent::from_fn(|r, c| {
            let (i, jj, k, l) = (r / 2, r % 2, c / 2, c % 2);
            g * (delta(i, k) * delta(jj, l) + finv_t[(i, l)] * finv_t[(k, jj)])
        });
        (p, a)
    }
    fn energy_density(&self, f: &Mat2) -> f64 {
        let g = self.shear_modulus;
        let ic =
            f[(0, 0)].powi(2) + f[(0, 1)].powi(2) + f[(1, 0)].powi(2) + f[(1, 1)].powi(2) + 1.0;
        0.5 * g * (ic - 3.0) - g * f.determinant().ln()
    }
    fn volumetric(&self) -> Volumetric {
        self.volumetric
    }
    fn reference_modulus(&self) -> f64 {
        self.shear_modulus
    }
}

/// Incompressible neo-Hookean (mixed u–p, `J = 1` in the weak P1 sense) with a pointwise
/// Jacobian penalty: `W = G/2 (I_c − 3) − G ln J + κ_s/2 (J − 1)²`.
///
/// The P1 pressure enforces `∫ q (J − 1) = 0` for every P1 `q` only, so the discrete `J`
/// can oscillate inside the elements at no cost from the constraint; the penalty charges
/// those oscillations. It vanishes on every exactly incompressible field, so it does not
/// change the continuum problem (a consistent stabilisation), and the discrete solution
/// approaches the unstabilised one as the mesh is refined. `κ_s` (Pa) is a few G.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StabilizedNeoHookean {
    /// Shear modulus G (Pa).
    pub shear_modulus: f64,
    /// Penalty modulus κ_s (Pa) on the pointwise `J − 1`.
    pub jacobian_penalty: f64,
}

impl Material for StabilizedNeoHookean {
    fn name(&self) -> &'static str {
        "neo-Hookean (incompressible, mixed u-p, Jacobian-penalty stabilised)"
    }
    fn stress_and_tangent(&self, f: &Mat2) -> (Mat2, Tangent) {
        let base = NeoHookean {
            shear_modulus: self.shear_modulus,
            volumetric: Volumetric::Incompressible,
        };
        let (mut p, mut a) = base.stress_and_tangent(f);
        let k = self.jacobian_penalty;
        let jm1 = f.determinant() - 1.0;
        let c = cofactor(f);
        p += c * (k * jm1);
        a += Tangent::from_fn(|r, s| {
            let (i, jj, m, l) = (r / 2, r % 2, s / 2, s % 2);
            k * (c[(i, jj)] * c[(m, l)] + jm1 * COFACTOR_DERIVATIVE[(r, s)])
        });
        (p, a)
    }
    fn energy_density(&self, f: &Mat2) -> f64 {
        let base = NeoHookean {
            shear_modulus: self.shear_modulus,
            volumetric: Volumetric::Incompressible,
        };
        base.energy_density(f) + 0.5 * self.jacobian_penalty * (f.determinant() - 1.0).powi(2)
    }
    fn volumetric(&self) -> Volumetric {
        Volumetric::Incompressible
    }
    fn reference_modulus(&self) -> f64 {
        self.shear_modulus
    }
}

/// St. Venant–Kirchhoff, plane strain: `S = λ tr(E) I + 2μ E`, `E = ½(FᵀF − I)`,
/// `P = F S`, `W = λ/2 (tr E)² + μ E:E`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StVenantKirchhoff {
    /// Shear modulus μ (Pa).
    pub shear_modulus: f64,
    /// Lamé's first parameter λ (Pa).
    pub lame_lambda: f64,
}

impl StVenantKirchhoff {
    /// From μ (Pa) and Poisson's ratio ν: `λ = 2μν/(1 − 2ν)`.
    pub fn from_shear_poisson(shear_modulus: f64, poisson_ratio: f64) -> Self {
        StVenantKirchhoff {
            shear_modulus,
            lame_lambda: 2.0 * shear_modulus * poisson_ratio / (1.0 - 2.0 * poisson_ratio),
        }
    }
    fn green_and_pk2(&self, f: &Mat2) -> (Mat2, Mat2) {
        let (mu, la) = (self.shear_modulus, self.lame_lambda);
        let e = (f.tr_mul(f) - Mat2::identity()) * 0.5;
        let s = Mat2::identity() * (la * e.trace()) + e * (2.0 * mu);
        (e, s)
    }
}

impl Material for StVenantKirchhoff {
    fn name(&self) -> &'static str {
        "St. Venant-Kirchhoff"
    }
    fn stress_and_tangent(&self, f: &Mat2) -> (Mat2, Tangent) {
        let (mu, la) = (self.shear_modulus, self.lame_lambda);
        let (_, s) = self.green_and_pk2(f);
        let p = f * s;
        // A_iJkL = δ_ik S_JL + F_iM C_MJNL F_kN, C_MJNL = λ δ_MJ δ_NL + μ(δ_MN δ_JL + δ_ML δ_JN)
        let a = Tangent::from_fn(|r, c| {
            let (i, jj, k, l) = (r / 2, r % 2, c / 2, c % 2);
            let mut v = delta(i, k) * s[(jj, l)];
            // λ (F_iJ)(F_kL) + μ (F_iN F_kN δ_JL) + μ (F_iL F_kJ)
            v += la * f[(i, jj)] * f[(k, l)];
            v += mu * (f[(i, 0)] * f[(k, 0)] + f[(i, 1)] * f[(k, 1)]) * delta(jj, l);
            v += mu * f[(i, l)] * f[(k, jj)];
            v
        });
        (p, a)
    }
    fn energy_density(&self, f: &Mat2) -> f64 {
        let (e, _) = self.green_and_pk2(f);
        let tr = e.trace();
        let ee = e[(0, 0)].powi(2) + 2.0 * e[(0, 1)].powi(2) + e[(1, 1)].powi(2);
        0.5 * self.lame_lambda * tr * tr + self.shear_modulus * ee
    }
    fn volumetric(&self) -> Volumetric {
        Volumetric::Displacement
    }
    fn reference_modulus(&self) -> f64 {
        self.shear_modulus
    }
}

/// Linear (small-strain) elasticity, plane strain: `σ = λ tr(ε) I + 2μ ε` with
/// `ε = sym(F − I)`; geometrically linear (not objective under finite rotation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearElastic {
    /// Shear modulus μ (Pa).
    pub shear_modulus: f64,
    /// Lamé's first parameter λ (Pa).
    pub lame_lambda: f64,
}

impl LinearElastic {
    /// From μ (Pa) and Poisson's ratio ν.
    pub fn from_shear_poisson(shear_modulus: f64, poisson_ratio: f64) -> Self {
        LinearElastic {
            shear_modulus,
            lame_lambda: 2.0 * shear_modulus * poisson_ratio / (1.0 - 2.0 * poisson_ratio),
        }
    }
}

impl Material for LinearElastic {
    fn name(&self) -> &'static str {
        "linear elastic"
    }
    fn stress_and_tangent(&self, f: &Mat2) -> (Mat2, Tangent) {
        let (mu, la) = (self.shear_modulus, self.lame_lambda);
        let eps = |a: usize, b: usize| 0.5 * (f[(a, b)] + f[(b, a)]) - delta(a, b);
        let tr = eps(0, 0) + eps(1, 1);
        let p = Mat2::from_fn(|i, jj| la * tr * delta(i, jj) + 2.0 * mu * eps(i, jj));
        let a = Tangent::from_fn(|r, c| {
            let (i, jj, k, l) = (r / 2, r % 2, c / 2, c % 2);
            la * delta(i, jj) * delta(k, l)
                + mu * (delta(i, k) * delta(jj, l) + delta(i, l) * delta(jj, k))
        });
        (p, a)
    }
    fn energy_density(&self, f: &Mat2) -> f64 {
        let (p, _) = self.stress_and_tangent(f);
        let eps = |a: usize, b: usize| 0.5 * (f[(a, b)] + f[(b, a)]) - delta(a, b);
        0.5 * (p[(0, 0)] * eps(0, 0) + 2.0 * p[(0, 1)] * eps(0, 1) + p[(1, 1)] * eps(1, 1))
    }
    fn volumetric(&self) -> Volumetric {
        Volumetric::Displacement
    }
    fn reference_modulus(&self) -> f64 {
        self.shear_modulus
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_tangent(m: &dyn Material) {
        let f = Mat2::new(1.2, 0.3, -0.15, 0.9);
        let (p0, a) = m.stress_and_tangent(&f);
        let h = 1e-6;
        for k in 0..2 {
            for l in 0..2 {
                let mut fp = f;
                let mut fm = f;
                fp[(k, l)] += h;
                fm[(k, l)] -= h;
                let (pp, _) = m.stress_and_tangent(&fp);
                let (pm, _) = m.stress_and_tangent(&fm);
                let dw = (m.energy_density(&fp) - m.energy_density(&fm)) / (2.0 * h);
                let scale = m.reference_modulus();
                assert!(
                    (dw - p0[(k, l)]).abs() < 1e-6 * scale,
                    "{}: P != dW/dF",
                    m.name()
                );
                for i in 0..2 {
                    for j in 0..2 {
                        let fd = (pp[(i, j)] - pm[(i, j)]) / (2.0 * h);
                        assert!(
                            (fd - a[(2 * i + j, 2 * k + l)]).abs() < 1e-6 * scale,
                            "{}: A[{i}{j}{k}{l}] = {} vs fd {fd}",
                            m.name(),
                            a[(2 * i + j, 2 * k + l)]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn stresses_are_energy_derivatives_and_tangents_are_consistent() {
        check_tangent(&NeoHookean {
            shear_modulus: 3.0,
            volumetric: Volumetric::Incompressible,
        });
        check_tangent(&StVenantKirchhoff::from_shear_poisson(2.0, 0.4));
        check_tangent(&LinearElastic::from_shear_poisson(2.0, 0.3));
        check_tangent(&StabilizedNeoHookean {
            shear_modulus: 3.0,
            jacobian_penalty: 12.0,
        });
    }

    /// The Jacobian penalty is zero on isochoric states: same stress as the plain law.
    #[test]
    fn jacobian_penalty_vanishes_when_incompressible() {
        let plain = NeoHookean {
            shear_modulus: 3.0,
            volumetric: Volumetric::Incompressible,
        };
        let stab = StabilizedNeoHookean {
            shear_modulus: 3.0,
            jacobian_penalty: 50.0,
        };
        let f = Mat2::new(1.3, 0.4, 0.1, (1.0 + 0.4 * 0.1) / 1.3); // det F = 1
        assert!((f.determinant() - 1.0).abs() < 1e-15);
        let (p0, _) = plain.stress_and_tangent(&f);
        let (p1, _) = stab.stress_and_tangent(&f);
        for i in 0..2 {
            for j in 0..2 {
                assert!((p0[(i, j)] - p1[(i, j)]).abs() < 1e-12);
            }
        }
        assert!((plain.energy_density(&f) - stab.energy_density(&f)).abs() < 1e-12);
    }

    #[test]
    fn cofactor_derivative_matches() {
        let f = Mat2::new(1.2, 0.3, -0.15, 0.9);
        let c = cofactor(&f);
        for k in 0..2 {
            for l in 0..2 {
                let mut fp = f;
                fp[(k, l)] += 1.0;
                let cp = cofactor(&fp);
                for i in 0..2 {
                    for j in 0..2 {
                        assert!(
                            (cp[(i, j)] - c[(i, j)] - COFACTOR_DERIVATIVE[(2 * i + j, 2 * k + l)])
                                .abs()
                                < 1e-14
                        );
                    }
                }
            }
        }
        assert!((f.determinant() - (1.2 * 0.9 + 0.3 * 0.15)).abs() < 1e-15);
        // the cofactor is J F⁻ᵀ
        let inv_t = f.try_inverse().unwrap().transpose() * f.determinant();
        assert!((inv_t - c).abs().max() < 1e-15);
    }
}
