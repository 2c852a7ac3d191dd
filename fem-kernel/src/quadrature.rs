//! Quadrature on the reference triangle `{(ξ, η) : ξ, η ≥ 0, ξ + η ≤ 1}` (area ½)
//! and on the reference segment `[0, 1]`.
//!
//! Triangle rules are the symmetric rules of Dunavant (1985, IJNME 21:1129),
//! weights scaled so that they sum to the reference area ½. Segment rules are
//! Gauss–Legendre mapped to `[0, 1]`, weights summing to 1.

/// A quadrature rule on the reference triangle.
#[derive(Clone, Debug)]
pub struct TriQuadrature {
    /// Reference coordinates `(ξ, η)` of the points.
    pub points: Vec<[f64; 2]>,
    /// Weights; they sum to ½ (the reference area).
    pub weights: Vec<f64>,
    /// Polynomial degree integrated exactly.
    pub degree: usize,
}

impl TriQuadrature {
    /// The cheapest tabulated rule exact for polynomials of total degree `degree`
    /// (supported up to 8). Panics above 8: that is a programming error.
    pub fn exact_to(degree: usize) -> Self {
        // (barycentric orbit generator, barycentric weight) lists.
        let (orbits, deg): (&[(Orbit, f64)], usize) = match degree {
            0 | 1 => (&[(Orbit::Centroid, 1.0)], 1),
            2 => (&[(Orbit::S21(1.0 / 6.0), 1.0 / 3.0)], 2),
            3 | 4 => (
                &[
                    (Orbit::S21(0.445_948_490_915_965), 0.223_381_589_678_011),
                    (Orbit::S21(0.091_576_213_509_771), 0.109_951_743_655_322),
                ],
                4,
            ),
            5 => (
                &[
                    (Orbit::Centroid, 0.225),
                    (Orbit::S21(0.470_142_064_105_115), 0.132_394_152_788_506),
                    (Orbit::S21(0.101_286_507_323_456), 0.125_939_180_544_827),
                ],
                5,
            ),
            6 => (
                &[
                    (Orbit::S21(0.249_286_745_170_910), 0.116_786_275_726_379),
                    (Orbit::S21(0.063_089_014_491_502), 0.050_844_906_370_207),
                    (
                        Orbit::S111(0.053_145_049_844_817, 0.310_352_451_033_784),
                        0.082_851_075_618_374,
                    ),
                ],
                6,
            ),
            7 | 8 => (
                &[
                    (Orbit::Centroid, 0.144_315_607_677_787),
                    (Orbit::S21(0.459_292_588_292_723), 0.095_091_634_267_285),
                    (Orbit::S21(0.170_569_307_751_760), 0.103_217_370_534_718),
                    (Orbit::S21(0.050_547_228_317_031), 0.032_458_497_623_198),
                    (
                        Orbit::S111(0.008_394_777_409_958, 0.263_112_829_634_638),
                        0.027_230_314_174_435,
                    ),
                ],
                8,
            ),
            d => panic!("no triangle quadrature tabulated for degree {d} (max 8)"),
        };
        let mut points = Vec::new();
        let mut weights = Vec::new();
        for &(orbit, w) in orbits {
            for l in orbit.barycentric_points() {
                points.push([l[1], l[2]]);
                weights.push(0.5 * w);
            }
        }
        TriQuadrature {
            points,
            weights,
            degree: deg,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when the rule has no points (never for tabulated rules).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

#[derive(Clone, Copy)]
enum Orbit {
    Centroid,
    /// (a, a, 1 − 2a) and its 3 permutations.
    S21(f64),
    /// (a, b, 1 − a − b) and its 6 permutations.
    S111(f64, f64),
}

impl Orbit {
    fn barycentric_points(self) -> Vec<[f64; 3]> {
        match self {
            Orbit::Centroid => vec![[1.0 / 3.0; 3]],
            Orbit::S21(a) => {
                let b = 1.0 - 2.0 * a;
                vec![[a, a, b], [a, b, a], [b, a, a]]
            }
            Orbit::S111(a, b) => {
                let c = 1.0 - a - b;
                vec![
                    [a, b, c],
                    [a, c, b],
                    [b, a, c],
                    [b, c, a],
                    [c, a, b],
                    [c, b, a],
                ]
            }
        }
    }
}

/// Gauss–Legendre rule on the reference segment `[0, 1]`.
#[derive(Clone, Debug)]
pub struct LineQuadrature {
    /// Points `s ∈ (0, 1)`.
    pub points: Vec<f64>,
    /// Weights summing to 1.
    pub weights: Vec<f64>,
    /// Polynomial degree integrated exactly (`2n − 1`).
    pub degree: usize,
}

impl LineQuadrature {
    /// The `n`-point Gauss–Legendre rule (1 ≤ n ≤ 5), exact to degree `2n − 1`.
    pub fn gauss(n: usize) -> Self {
        let (x, w): (&[f64], &[f64]) = match n {
            1 => (&[0.0], &[2.0]),
            2 => (
                &[-0.577_350_269_189_625_8, 0.577_350_269_189_625_8],
                &[1.0, 1.0],
            ),
            3 => (
                &[-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4],
                &[5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0],
            ),
            4 => (
                &[
                    -0.861_136_311_594_052_6,
                    -0.339_981_043_584_856_3,
                    0.339_981_043_584_856_3,
                    0.861_136_311_594_052_6,
                ],
                &[
                    0.347_854_845_137_453_9,
                    0.652_145_154_862_546_1,
                    0.652_145_154_862_546_1,
                    0.347_854_845_137_453_9,
                ],
            ),
            5 => (
                &[
                    -0.906_179_845_938_664,
                    -0.538_469_310_105_683_1,
                    0.0,
                    0.538_469_310_105_683_1,
                    0.906_179_845_938_664,
                ],
                &[
                    0.236_926_885_056_189_1,
                    0.478_628_670_499_366_5,
                    0.568_888_888_888_888_9,
                    0.478_628_670_499_366_5,
                    0.236_926_885_056_189_1,
                ],
            ),
            _ => panic!("Gauss–Legendre tabulated for 1..=5 points, asked {n}"),
        };
        LineQuadrature {
            points: x.iter().map(|t| 0.5 * (t + 1.0)).collect(),
            weights: w.iter().map(|w| 0.5 * w).collect(),
            degree: 2 * n - 1,
        }
    }

    /// The cheapest Gauss rule exact to `degree`.
    pub fn exact_to(degree: usize) -> Self {
        Self::gauss(degree / 2 + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn factorial(n: usize) -> f64 {
        (1..=n).map(|k| k as f64).product()
    }

    /// ∫_T ξ^i η^j = i! j! / (i + j + 2)! on the reference triangle.
    #[test]
    fn triangle_rules_exact_to_their_degree() {
        for deg in 1..=8 {
            let q = TriQuadrature::exact_to(deg);
            assert!((q.weights.iter().sum::<f64>() - 0.5).abs() < 1e-14);
            for i in 0..=q.degree {
                for j in 0..=(q.degree - i) {
                    let exact = factorial(i) * factorial(j) / factorial(i + j + 2);
                    let num: f64 = q
                        .points
                        .iter()
                        .zip(&q.weights)
                        .map(|(p, w)| w * p[0].powi(i as i32) * p[1].powi(j as i32))
                        .sum();
                    assert!(
                        (num - exact).abs() < 1e-13 * exact.max(1e-3),
                        "deg {deg}: x^{i} y^{j}: {num} vs {exact}"
                    );
                }
            }
            // and not exact one degree higher (so the stated degree is honest)
            let d1 = q.degree + 1;
            let worst = (0..=d1)
                .map(|i| {
                    let j = d1 - i;
                    let exact = factorial(i) * factorial(j) / factorial(i + j + 2);
                    let num: f64 = q
                        .points
                        .iter()
                        .zip(&q.weights)
                        .map(|(p, w)| w * p[0].powi(i as i32) * p[1].powi(j as i32))
                        .sum();
                    (num - exact).abs() / exact
                })
                .fold(0.0, f64::max);
            assert!(
                worst > 1e-10,
                "rule of degree {} is exact to {}",
                q.degree,
                d1
            );
        }
    }

    #[test]
    fn line_rules_exact_to_their_degree() {
        for n in 1..=5 {
            let q = LineQuadrature::gauss(n);
            for k in 0..=q.degree {
                let num: f64 = q
                    .points
                    .iter()
                    .zip(&q.weights)
                    .map(|(s, w)| w * s.powi(k as i32))
                    .sum();
                assert!((num - 1.0 / (k as f64 + 1.0)).abs() < 1e-14, "n {n} k {k}");
            }
        }
    }
}
