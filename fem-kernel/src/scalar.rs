//! The one P2 scalar diffusion assembler every solver uses (electric potential,
//! harmonic mesh extension, Poisson verification).
//!
//! Scalar P2 dofs are the mesh nodes (vertices first, then edge nodes), so dof
//! `i` is node `i`. [`ScalarAssembler`] holds the sparsity pattern and scatter
//! map of one mesh topology and refills values for any node coordinates of that
//! topology (a moved mesh) without allocating:
//!
//! | term | method | weak form |
//! |---|---|---|
//! | diffusion | [`ScalarAssembler::add_diffusion`] | `∫ k(x) ∇u·∇v dx` |
//! | mass | [`ScalarAssembler::add_mass`] | `∫ c(x) u v dx` |
//! | load | [`ScalarAssembler::add_load`] | `∫ f(x) v dx` |
//! | Neumann flux | [`ScalarAssembler::add_neumann`] | `∫_part g(x, n) v ds` |
//!
//! Coefficients are closures `(element, x) -> value`, so a per-element value is
//! `|e, _| k[e]` and a per-point value is `|_, x| k(x)`. [`ScalarDirichlet`]
//! collects Dirichlet data on named parts, and [`ScalarProblem`] bundles
//! assembler, matrix, right-hand side, Dirichlet data and a Cholesky solver
//! (refactorised only when the matrix changed).
//!
//! Units: whatever the caller's are; the assembler is unit-agnostic (a
//! diffusion coefficient in S/m with coordinates in m gives a matrix in S per
//! unit depth, and so on).

use crate::element::{EdgeSample, P2Element};
use crate::linsolve::{LinearSolveError, LinearSolver, Parallelism, SparseSolver};
use crate::mesh::{BoundaryEdge, Tri6, TriMesh};
use crate::quadrature::LineQuadrature;
use crate::sparse::{CscMatrix, ScatterMap, SparsityPattern};
use std::sync::Arc;

/// Why a scalar assembly or solve failed.
#[derive(Clone, Debug, PartialEq)]
pub enum ScalarError {
    /// A boundary part name is not in the mesh.
    UnknownPart(String),
    /// Array lengths disagree with the mesh.
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// An element has a non-positive Jacobian determinant at a quadrature point.
    InvertedElement { element: usize, min_det_j: f64 },
    /// A coefficient, load or boundary value is NaN or infinite.
    NonFinite { what: &'static str, index: usize },
    /// The linear solve failed.
    Solve(LinearSolveError),
}

impl std::fmt::Display for ScalarError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScalarError::UnknownPart(msg) => write!(f, "{msg}"),
            ScalarError::Dimension {
                what,
                expected,
                got,
            } => write!(
                f,
                "{what} has length {got} but the mesh needs {expected}: pass one value per node of the same mesh topology"
            ),
            ScalarError::InvertedElement { element, min_det_j } => write!(
                f,
                "element {element} is inverted (min det J = {min_det_j:e}); the mesh motion folded it: remesh or reduce the step"
            ),
            ScalarError::NonFinite { what, index } => write!(
                f,
                "{what} is not finite at index {index}; check the coefficient/data functions"
            ),
            ScalarError::Solve(e) => write!(f, "scalar solve: {e}"),
        }
    }
}

impl std::error::Error for ScalarError {}

impl From<LinearSolveError> for ScalarError {
    fn from(e: LinearSolveError) -> Self {
        ScalarError::Solve(e)
    }
}

/// Pattern, scatter map and element tabulation for P2 scalar fields on one mesh topology.
#[derive(Clone, Debug)]
pub struct ScalarAssembler {
    elements: Vec<Tri6>,
    boundary: Vec<BoundaryEdge>,
    parts: Vec<String>,
    n_nodes: usize,
    pattern: Arc<SparsityPattern>,
    scatter: ScatterMap,
    element: P2Element,
    line: LineQuadrature,
    local: [f64; 36],
}

impl ScalarAssembler {
    /// Build the pattern of a P2 scalar operator on `mesh` with a triangle rule
    /// exact to `quad_degree` (4 is exact for constant-coefficient stiffness and
    /// mass on affine elements; use 6 or more on curved elements or with
    /// variable coefficients). Boundary integrals use a 4-point Gauss rule.
    pub fn new(mesh: &TriMesh, quad_degree: usize) -> Self {
        let n = mesh.n_nodes();
        let pattern = Arc::new(SparsityPattern::from_cliques(
            n,
            mesh.elements.iter().map(|c| c.as_slice()),
        ));
        let scatter = pattern.scatter_map(mesh.elements.iter().map(|c| c.as_slice()));
        ScalarAssembler {
            elements: mesh.elements.clone(),
            boundary: mesh.boundary.clone(),
            parts: mesh.parts.clone(),
            n_nodes: n,
            pattern,
            scatter,
            element: P2Element::new(quad_degree),
            line: LineQuadrature::gauss(4),
            local: [0.0; 36],
        }
    }

    /// Number of scalar dofs (= mesh nodes).
    pub fn n_dofs(&self) -> usize {
        self.n_nodes
    }

    /// The shared sparsity pattern (pass to [`CscMatrix::zeros`]).
    pub fn pattern(&self) -> &Arc<SparsityPattern> {
        &self.pattern
    }

    /// Element → matrix-entry positions (row-major 6×6 per element).
    pub fn scatter(&self) -> &ScatterMap {
        &self.scatter
    }

    /// An all-zero matrix over this pattern.
    pub fn new_matrix(&self) -> CscMatrix {
        CscMatrix::zeros(self.pattern.clone())
    }

    /// Id of a named boundary part.
    pub fn part_id(&self, name: &str) -> Result<usize, ScalarError> {
        self.parts.iter().position(|p| p == name).ok_or_else(|| {
            ScalarError::UnknownPart(format!(
                "mesh has no boundary part named '{name}'; parts present: {:?}",
                self.parts
            ))
        })
    }

    fn check_coords(&self, coords: &[[f64; 2]]) -> Result<(), ScalarError> {
        if coords.len() != self.n_nodes {
            return Err(ScalarError::Dimension {
                what: "node coordinates",
                expected: self.n_nodes,
                got: coords.len(),
            });
        }
        Ok(())
    }

    fn check_matrix(&self, a: &CscMatrix) -> Result<(), ScalarError> {
        if !Arc::ptr_eq(a.pattern(), &self.pattern) && **a.pattern() != *self.pattern {
            return Err(ScalarError::Dimension {
                what: "matrix pattern (create it with ScalarAssembler::new_matrix)",
                expected: self.pattern.nnz(),
                got: a.pattern().nnz(),
            });
        }
        Ok(())
    }

    fn reinit(&mut self, coords: &[[f64; 2]], e: usize) -> Result<(), ScalarError> {
        let c = &self.elements[e];
        let x: [[f64; 2]; 6] = std::array::from_fn(|i| coords[c[i]]);
        let min_det = self.element.reinit(&x);
        if !(min_det > 0.0) {
            return Err(ScalarError::InvertedElement {
                element: e,
                min_det_j: min_det,
            });
        }
        Ok(())
    }

    /// `a += ∫ k(x) ∇u·∇v dx` on the mesh with node coordinates `coords`;
    /// `k(element, x)` is evaluated at every quadrature point.
    pub fn add_diffusion(
        &mut self,
        coords: &[[f64; 2]],
        mut k: impl FnMut(usize, [f64; 2]) -> f64,
        a: &mut CscMatrix,
    ) -> Result<(), ScalarError> {
        self.check_coords(coords)?;
        self.check_matrix(a)?;
        for e in 0..self.elements.len() {
            self.reinit(coords, e)?;
            let el = &self.element;
            let local = &mut self.local;
            local.iter_mut().for_each(|v| *v = 0.0);
            for q in 0..el.n_q() {
                let kq = k(e, el.x[q]);
                if !kq.is_finite() {
                    return Err(ScalarError::NonFinite {
                        what: "diffusion coefficient (element index)",
                        index: e,
                    });
                }
                let w = kq * el.jxw[q];
                let g = &el.dn[q];
                for i in 0..6 {
                    let (gix, giy) = (w * g[i][0], w * g[i][1]);
                    for j in i..6 {
                        local[i * 6 + j] += gix * g[j][0] + giy * g[j][1];
                    }
                }
            }
            symmetrize(local);
            a.add_local(&self.scatter, e, local);
        }
        Ok(())
    }

    /// `a += ∫ c(x) u v dx`; `c(element, x)` at every quadrature point.
    pub fn add_mass(
        &mut self,
        coords: &[[f64; 2]],
        mut c: impl FnMut(usize, [f64; 2]) -> f64,
        a: &mut CscMatrix,
    ) -> Result<(), ScalarError> {
        self.check_coords(coords)?;
        self.check_matrix(a)?;
        for e in 0..self.elements.len() {
            self.reinit(coords, e)?;
            let el = &self.element;
            let local = &mut self.local;
            local.iter_mut().for_each(|v| *v = 0.0);
            for q in 0..el.n_q() {
                let cq = c(e, el.x[q]);
                if !cq.is_finite() {
                    return Err(ScalarError::NonFinite {
                        what: "mass coefficient (element index)",
                        index: e,
                    });
                }
                let w = cq * el.jxw[q];
                let n = &el.n[q];
                for i in 0..6 {
                    for j in i..6 {
                        local[i * 6 + j] += w * n[i] * n[j];
                    }
                }
            }
            symmetrize(local);
            a.add_local(&self.scatter, e, local);
        }
        Ok(())
    }

    /// `rhs += ∫ f(x) v dx`; `f(element, x)` at every quadrature point.
    pub fn add_load(
        &mut self,
        coords: &[[f64; 2]],
        mut f: impl FnMut(usize, [f64; 2]) -> f64,
        rhs: &mut [f64],
    ) -> Result<(), ScalarError> {
        self.check_coords(coords)?;
        check_len("right-hand side", rhs.len(), self.n_nodes)?;
        for e in 0..self.elements.len() {
            self.reinit(coords, e)?;
            let el = &self.element;
            let c = &self.elements[e];
            for q in 0..el.n_q() {
                let fq = f(e, el.x[q]);
                if !fq.is_finite() {
                    return Err(ScalarError::NonFinite {
                        what: "load (element index)",
                        index: e,
                    });
                }
                let w = fq * el.jxw[q];
                for i in 0..6 {
                    rhs[c[i]] += w * el.n[q][i];
                }
            }
        }
        Ok(())
    }

    /// `rhs += ∫_part g(x, n) v ds` over the boundary part named `part`, where
    /// `n` is the outward unit normal of the (isoparametric, quadratic) edge at `x`.
    pub fn add_neumann(
        &mut self,
        coords: &[[f64; 2]],
        part: &str,
        mut g: impl FnMut([f64; 2], [f64; 2]) -> f64,
        rhs: &mut [f64],
    ) -> Result<(), ScalarError> {
        self.check_coords(coords)?;
        check_len("right-hand side", rhs.len(), self.n_nodes)?;
        let pid = self.part_id(part)?;
        for (k, b) in self.boundary.iter().enumerate() {
            if b.part != pid {
                continue;
            }
            let sample = EdgeSample::new(
                [coords[b.nodes[0]], coords[b.nodes[1]], coords[b.nodes[2]]],
                &self.line,
            );
            for q in 0..sample.x.len() {
                let gq = g(sample.x[q], sample.normal[q]);
                if !gq.is_finite() {
                    return Err(ScalarError::NonFinite {
                        what: "Neumann flux (boundary edge index)",
                        index: k,
                    });
                }
                let w = gq * sample.jxw[q];
                for i in 0..3 {
                    rhs[b.nodes[i]] += w * sample.n[q][i];
                }
            }
        }
        Ok(())
    }

    /// Area of the mesh with node coordinates `coords` (isoparametric, exact for
    /// the quadratic element maps).
    pub fn area(&mut self, coords: &[[f64; 2]]) -> Result<f64, ScalarError> {
        self.check_coords(coords)?;
        let mut area = 0.0;
        for e in 0..self.elements.len() {
            self.reinit(coords, e)?;
            area += self.element.jxw.iter().sum::<f64>();
        }
        Ok(area)
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), ScalarError> {
    if got != expected {
        return Err(ScalarError::Dimension {
            what,
            expected,
            got,
        });
    }
    Ok(())
}

/// Copy the upper triangle of a row-major 6×6 block to the lower one.
#[inline]
fn symmetrize(local: &mut [f64; 36]) {
    for i in 0..6 {
        for j in 0..i {
            local[i * 6 + j] = local[j * 6 + i];
        }
    }
}

/// Dirichlet data for a P2 scalar field: which nodes are fixed and to what.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarDirichlet {
    /// `fixed[i]`: node `i` carries a Dirichlet value.
    pub fixed: Vec<bool>,
    /// Prescribed value of node `i` (ignored where `!fixed[i]`).
    pub values: Vec<f64>,
}

impl ScalarDirichlet {
    /// No node fixed, for a field with `n` nodes.
    pub fn new(n: usize) -> Self {
        ScalarDirichlet {
            fixed: vec![false; n],
            values: vec![0.0; n],
        }
    }

    /// Fix every node (vertices and edge nodes) of the part named `part` to
    /// `g(x)` at the node coordinates `coords`. A later part overrides an
    /// earlier one at shared corner nodes.
    pub fn set_part(
        &mut self,
        mesh: &TriMesh,
        coords: &[[f64; 2]],
        part: &str,
        mut g: impl FnMut([f64; 2]) -> f64,
    ) -> Result<(), ScalarError> {
        check_len("Dirichlet node flags", self.fixed.len(), mesh.n_nodes())?;
        check_len("node coordinates", coords.len(), mesh.n_nodes())?;
        let pid = mesh.require_part(part).map_err(ScalarError::UnknownPart)?;
        for b in mesh.part_edges(pid) {
            for &i in &b.nodes {
                let v = g(coords[i]);
                if !v.is_finite() {
                    return Err(ScalarError::NonFinite {
                        what: "Dirichlet value (node index)",
                        index: i,
                    });
                }
                self.fixed[i] = true;
                self.values[i] = v;
            }
        }
        Ok(())
    }

    /// Number of fixed nodes.
    pub fn n_fixed(&self) -> usize {
        self.fixed.iter().filter(|&&f| f).count()
    }
}

/// Zero fixed rows and columns of `a`, keeping the diagonal (1 where it was 0);
/// allocation-free version of [`CscMatrix::apply_dirichlet`]'s matrix part.
fn eliminate_matrix(a: &mut CscMatrix, fixed: &[bool]) {
    let p = a.pattern().clone();
    let (cp, ri) = (p.col_ptr(), p.row_idx());
    for j in 0..p.n() {
        for k in cp[j]..cp[j + 1] {
            let i = ri[k];
            if i == j {
                if fixed[j] && a.values[k] == 0.0 {
                    a.values[k] = 1.0;
                }
            } else if fixed[i] || fixed[j] {
                a.values[k] = 0.0;
            }
        }
    }
}

/// Right-hand side of the eliminated system: `rhs[i] -= Σ_{j fixed} a_ij g_j` on
/// free rows (`a` the matrix before elimination), `rhs[j] = d_j g_j` on fixed
/// rows (`d` the diagonal of the eliminated matrix).
fn lift_rhs(original: &CscMatrix, eliminated: &CscMatrix, dir: &ScalarDirichlet, rhs: &mut [f64]) {
    let p = original.pattern();
    let (cp, ri) = (p.col_ptr(), p.row_idx());
    for j in 0..p.n() {
        if !dir.fixed[j] {
            continue;
        }
        let g = dir.values[j];
        for k in cp[j]..cp[j + 1] {
            let i = ri[k];
            if i == j {
                rhs[j] = eliminated.values[k] * g;
            } else if !dir.fixed[i] {
                rhs[i] -= original.values[k] * g;
            }
        }
    }
}

/// A P2 scalar boundary-value problem: matrix and right-hand side refilled in
/// place on a (moved) mesh of fixed topology, Dirichlet data, and a Cholesky
/// solver whose symbolic analysis is done once and whose numeric factorisation
/// is redone only when the matrix or the set of fixed nodes changed.
///
/// Typical use: `assemble_diffusion` (→ matrix + load), optionally
/// `add_neumann`, set `dirichlet`, then `solve`.
pub struct ScalarProblem {
    /// Pattern, scatter and tabulation.
    pub assembler: ScalarAssembler,
    /// The assembled operator before Dirichlet elimination.
    pub matrix: CscMatrix,
    /// The assembled right-hand side before Dirichlet lifting.
    pub rhs: Vec<f64>,
    /// Dirichlet data (set directly or with [`ScalarDirichlet::set_part`]).
    pub dirichlet: ScalarDirichlet,
    /// The last solution (one value per node).
    pub solution: Vec<f64>,
    system: CscMatrix,
    system_rhs: Vec<f64>,
    solver: SparseSolver,
    factorized_fixed: Vec<bool>,
    matrix_changed: bool,
}

impl ScalarProblem {
    /// A problem on `mesh` (topology fixed from now on) with a triangle rule exact
    /// to `quad_degree` and a Cholesky solver with parallelism `par`.
    pub fn new(mesh: &TriMesh, quad_degree: usize, par: Parallelism) -> Self {
        let assembler = ScalarAssembler::new(mesh, quad_degree);
        let n = assembler.n_dofs();
        ScalarProblem {
            matrix: assembler.new_matrix(),
            system: assembler.new_matrix(),
            assembler,
            rhs: vec![0.0; n],
            dirichlet: ScalarDirichlet::new(n),
            solution: vec![0.0; n],
            system_rhs: vec![0.0; n],
            solver: SparseSolver::cholesky(par),
            factorized_fixed: vec![false; n],
            matrix_changed: true,
        }
    }

    /// Refill `matrix = ∫ k ∇u·∇v` and `rhs = ∫ f v` for node coordinates `coords`
    /// (no allocation).
    pub fn assemble_diffusion(
        &mut self,
        coords: &[[f64; 2]],
        k: impl FnMut(usize, [f64; 2]) -> f64,
        f: impl FnMut(usize, [f64; 2]) -> f64,
    ) -> Result<(), ScalarError> {
        self.matrix.set_zero();
        self.rhs.iter_mut().for_each(|v| *v = 0.0);
        self.matrix_changed = true;
        self.assembler.add_diffusion(coords, k, &mut self.matrix)?;
        self.assembler.add_load(coords, f, &mut self.rhs)
    }

    /// `rhs += ∫_part g(x, n) v ds`.
    pub fn add_neumann(
        &mut self,
        coords: &[[f64; 2]],
        part: &str,
        g: impl FnMut([f64; 2], [f64; 2]) -> f64,
    ) -> Result<(), ScalarError> {
        self.assembler.add_neumann(coords, part, g, &mut self.rhs)
    }

    /// Mark the matrix as changed after editing [`ScalarProblem::matrix`] directly.
    pub fn matrix_modified(&mut self) {
        self.matrix_changed = true;
    }

    /// Solve with the current matrix, right-hand side and Dirichlet data. The
    /// factorisation is reused when neither the matrix nor the fixed set changed.
    pub fn solve(&mut self) -> Result<&[f64], ScalarError> {
        if self.matrix_changed || self.factorized_fixed != self.dirichlet.fixed {
            self.system.values.copy_from_slice(&self.matrix.values);
            eliminate_matrix(&mut self.system, &self.dirichlet.fixed);
            self.solver.factorize(&self.system)?;
            self.factorized_fixed.copy_from_slice(&self.dirichlet.fixed);
            self.matrix_changed = false;
        }
        self.system_rhs.copy_from_slice(&self.rhs);
        lift_rhs(
            &self.matrix,
            &self.system,
            &self.dirichlet,
            &mut self.system_rhs,
        );
        self.solver
            .solve_in_place(&self.system, &mut self.system_rhs)?;
        self.solution.copy_from_slice(&self.system_rhs);
        Ok(&self.solution)
    }

    /// The linear solver (timings, footprint).
    pub fn solver(&self) -> &SparseSolver {
        &self.solver
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit square split into 2 P2 triangles with parts bottom/right/top/left.
    fn square(nx: usize) -> TriMesh {
        crate::scalar::test_mesh::unit_square(nx)
    }

    #[test]
    fn stiffness_annihilates_constants_and_mass_sums_to_area() {
        let mesh = square(4);
        let mut asm = ScalarAssembler::new(&mesh, 4);
        let mut k = asm.new_matrix();
        asm.add_diffusion(&mesh.nodes, |_, _| 2.5, &mut k).unwrap();
        let ones = vec![1.0; mesh.n_nodes()];
        let mut y = vec![0.0; mesh.n_nodes()];
        k.mul_vec(&ones, &mut y);
        assert!(y.iter().all(|v| v.abs() < 1e-12));
        // u = x: ∫ 2.5 ∇x·∇x = 2.5 · area.
        let xs: Vec<f64> = mesh.nodes.iter().map(|p| p[0]).collect();
        k.mul_vec(&xs, &mut y);
        let e: f64 = xs.iter().zip(&y).map(|(a, b)| a * b).sum();
        assert!((e - 2.5).abs() < 1e-12);
        let mut m = asm.new_matrix();
        asm.add_mass(&mesh.nodes, |_, _| 1.0, &mut m).unwrap();
        m.mul_vec(&ones, &mut y);
        assert!((y.iter().sum::<f64>() - 1.0).abs() < 1e-13);
        let mut l = vec![0.0; mesh.n_nodes()];
        asm.add_load(&mesh.nodes, |_, x| x[0] * x[1], &mut l)
            .unwrap();
        assert!((l.iter().sum::<f64>() - 0.25).abs() < 1e-13);
        // ∫_right 1 ds = 1 and ∫_right n_x ds = 1.
        let mut g = vec![0.0; mesh.n_nodes()];
        asm.add_neumann(&mesh.nodes, "right", |_, n| n[0], &mut g)
            .unwrap();
        assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-13);
        assert!(matches!(
            asm.add_neumann(&mesh.nodes, "nope", |_, _| 1.0, &mut g),
            Err(ScalarError::UnknownPart(_))
        ));
        assert!(matches!(
            asm.add_load(&mesh.nodes, |_, _| f64::NAN, &mut l),
            Err(ScalarError::NonFinite { .. })
        ));
    }

    /// A quadratic solution is reproduced exactly (P2 contains it), with mixed
    /// Dirichlet/Neumann data, and refactorisation happens only when needed.
    #[test]
    fn quadratic_solution_exact_and_factorisation_reused() {
        let mesh = square(3);
        let u = |x: [f64; 2]| 1.0 + x[0] * x[0] - 0.5 * x[1] * x[1] + x[0] * x[1];
        // -Δu = -(2 - 1) = -1.
        let mut prob = ScalarProblem::new(&mesh, 4, Parallelism::Sequential);
        prob.assemble_diffusion(&mesh.nodes, |_, _| 1.0, |_, _| -1.0)
            .unwrap();
        // ∂u/∂n on right (n = +x): 2x + y.
        prob.add_neumann(&mesh.nodes, "right", |x, n| {
            (2.0 * x[0] + x[1]) * n[0] + (-x[1] + x[0]) * n[1]
        })
        .unwrap();
        for part in ["bottom", "top", "left"] {
            prob.dirichlet
                .set_part(&mesh, &mesh.nodes, part, u)
                .unwrap();
        }
        let sol = prob.solve().unwrap().to_vec();
        for (i, p) in mesh.nodes.iter().enumerate() {
            assert!((sol[i] - u(*p)).abs() < 1e-12, "node {i}");
        }
        // Shift the Dirichlet data by a constant: same matrix, no refactorisation.
        for v in prob.dirichlet.values.iter_mut() {
            *v += 3.0;
        }
        let sol2 = prob.solve().unwrap().to_vec();
        for (i, p) in mesh.nodes.iter().enumerate() {
            assert!((sol2[i] - u(*p) - 3.0).abs() < 1e-12, "node {i}");
        }
        assert_eq!(prob.solver().timings().n_numeric, 1);
        // Moved (sheared) mesh: refill, refactor numerically, same symbolic.
        let moved: Vec<[f64; 2]> = mesh
            .nodes
            .iter()
            .map(|p| [p[0] + 0.2 * p[1], p[1]])
            .collect();
        prob.assemble_diffusion(&moved, |_, _| 1.0, |_, _| -1.0)
            .unwrap();
        prob.dirichlet = ScalarDirichlet::new(mesh.n_nodes());
        for part in ["bottom", "top", "left", "right"] {
            prob.dirichlet.set_part(&mesh, &moved, part, u).unwrap();
        }
        let sol3 = prob.solve().unwrap().to_vec();
        for (i, p) in moved.iter().enumerate() {
            assert!((sol3[i] - u(*p)).abs() < 1e-12, "moved node {i}");
        }
        let t = prob.solver().timings();
        assert_eq!((t.n_symbolic, t.n_numeric), (1, 2));
    }
}

/// Small meshes built directly from [`TriMesh`], for unit tests and examples.
pub mod test_mesh {
    use crate::mesh::{BoundaryEdge, TriMesh};
    use std::collections::HashMap;

    /// Build a P2 mesh from vertex coordinates and CCW corner triples; edge
    /// nodes at the straight-edge midpoints, boundary edges found as edges with
    /// one element, assigned to parts by `classify(midpoint) -> part index`.
    pub fn from_p1(
        vertices: Vec<[f64; 2]>,
        triangles: &[[usize; 3]],
        parts: Vec<String>,
        classify: impl Fn([f64; 2]) -> usize,
    ) -> TriMesh {
        let nv = vertices.len();
        let mut nodes = vertices;
        let mut edge_node: HashMap<(usize, usize), usize> = HashMap::new();
        let mut edge_count: HashMap<(usize, usize), (usize, usize, usize)> = HashMap::new();
        let mut elements = Vec::with_capacity(triangles.len());
        for (e, t) in triangles.iter().enumerate() {
            let mut c = [t[0], t[1], t[2], 0, 0, 0];
            for (k, &(a, b)) in crate::mesh::EDGE_CORNERS.iter().enumerate() {
                let key = (t[a].min(t[b]), t[a].max(t[b]));
                let id = *edge_node.entry(key).or_insert_with(|| {
                    let (p, q) = (nodes[t[a]], nodes[t[b]]);
                    nodes.push([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
                    nodes.len() - 1
                });
                c[3 + k] = id;
                let ent = edge_count.entry(key).or_insert((0, e, k));
                ent.0 += 1;
            }
            elements.push(c);
        }
        let mut boundary = Vec::new();
        let mut keys: Vec<_> = edge_count.iter().filter(|(_, v)| v.0 == 1).collect();
        keys.sort();
        for (_, &(_, e, k)) in keys {
            let c: [usize; 6] = elements[e];
            let (a, b) = crate::mesh::EDGE_CORNERS[k];
            let mid = nodes[c[3 + k]];
            boundary.push(BoundaryEdge {
                nodes: [c[a], c[b], c[3 + k]],
                part: classify(mid),
                element: e,
                local_edge: k,
            });
        }
        let _ = nv;
        TriMesh {
            nodes,
            n_vertices: nv,
            elements,
            boundary,
            parts,
        }
    }

    /// Unit square `[0,1]²`, `nx × nx` cells each split in two, parts
    /// `bottom`, `right`, `top`, `left`.
    pub fn unit_square(nx: usize) -> TriMesh {
        let h = 1.0 / nx as f64;
        let mut v = Vec::new();
        for j in 0..=nx {
            for i in 0..=nx {
                v.push([i as f64 * h, j as f64 * h]);
            }
        }
        let id = |i: usize, j: usize| j * (nx + 1) + i;
        let mut t = Vec::new();
        for j in 0..nx {
            for i in 0..nx {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let parts = ["bottom", "right", "top", "left"]
            .map(String::from)
            .to_vec();
        from_p1(v, &t, parts, |m| {
            if m[1] < 1e-12 {
                0
            } else if m[0] > 1.0 - 1e-12 {
                1
            } else if m[1] > 1.0 - 1e-12 {
                2
            } else {
                3
            }
        })
    }
}
