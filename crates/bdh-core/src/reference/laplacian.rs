//! The cotangent Laplacian of a triangle mesh and its sparse Cholesky factorisation, shared by
//! the mesh-based references ([`super::arap`], [`super::harmonic_coordinates`]).
//!
//! For a triangle with corners `a, b, c`, the edge opposite corner `a` has weight
//! `w = ½ cot α = ½ ((b - a)·(c - a)) / |(b - a) × (c - a)|`; an interior edge's weight is the
//! sum over its two triangles, `½ (cot α + cot β)`, which is nonnegative on a Delaunay mesh.
//! `(L x)_a = Σ_b w_ab (x_a - x_b)`, and `L` reproduces linear functions exactly (Pinkall &
//! Polthier 1993): `(L x)_a = 0` at every interior vertex for `x` affine in position.
//!
//! The factorisation is faer's sparse `LLᵀ` with its fill-reducing (AMD) ordering.

use faer::Side;
use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// `½ cot` of each corner's angle, i.e. the weight of the edge opposite corner `k` of each
/// triangle (corner `k` is opposite edge `(k + 1, k + 2)`).
pub fn corner_weights(vertices: &[Complex64], triangles: &[[u32; 3]]) -> Vec<[f64; 3]> {
    triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| vertices[i as usize]);
            std::array::from_fn(|k| {
                let (u, v) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                0.5 * crate::dot(u, v) / crate::cross(u, v).abs().max(1e-300)
            })
        })
        .collect()
}

/// A sparse symmetric positive definite matrix, factored once and solved many times.
pub struct SparseCholesky {
    llt: Llt<usize, f64>,
    n: usize,
}

impl SparseCholesky {
    /// Factors the `n × n` matrix given by `(row, col, value)` entries (duplicates summed; both
    /// triangles may be given, only the lower one is read).
    pub fn factor(n: usize, entries: &[(usize, usize, f64)]) -> Result<Self, String> {
        let _flush = crate::denormals::FlushDenormals::new();
        let triplets: Vec<Triplet<usize, usize, f64>> = entries
            .iter()
            .filter(|&&(i, j, _)| i >= j)
            .map(|&(i, j, v)| Triplet::new(i, j, v))
            .collect();
        let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
            .map_err(|e| format!("sparse matrix: {e:?}"))?;
        let symbolic = SymbolicLlt::try_new(matrix.symbolic(), Side::Lower)
            .map_err(|e| format!("symbolic Cholesky: {e:?}"))?;
        let llt = Llt::try_new_with_symbolic(symbolic, matrix.as_ref(), Side::Lower)
            .map_err(|e| format!("the matrix is not positive definite: {e:?}"))?;
        Ok(Self { llt, n })
    }

    /// Solves `M X = B` for every column of `rhs`.
    pub fn solve(&self, rhs: &DMatrix<f64>) -> DMatrix<f64> {
        assert_eq!(rhs.nrows(), self.n, "right-hand side has the wrong size");
        let _flush = crate::denormals::FlushDenormals::new();
        let mut x = faer::Mat::<f64>::from_fn(rhs.nrows(), rhs.ncols(), |i, j| rhs[(i, j)]);
        self.llt
            .solve_in_place_with_conj(faer::Conj::No, x.as_mut());
        DMatrix::from_fn(rhs.nrows(), rhs.ncols(), |i, j| x[(i, j)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_and_solves_a_path_laplacian() {
        // Tridiagonal 2 -1 (Dirichlet path): M x = 1 has the closed form x_i = (i+1)(n-i)/2.
        let n = 50;
        let mut entries = Vec::new();
        for i in 0..n {
            entries.push((i, i, 2.0));
            if i + 1 < n {
                entries.push((i + 1, i, -1.0));
                entries.push((i, i + 1, -1.0));
            }
        }
        let chol = SparseCholesky::factor(n, &entries).unwrap();
        let x = chol.solve(&DMatrix::from_element(n, 1, 1.0));
        for i in 0..n {
            let exact = ((i + 1) * (n - i)) as f64 / 2.0;
            assert!((x[(i, 0)] - exact).abs() < 1e-9 * exact);
        }
        // Indefinite input is an error, not a panic.
        let bad = [(0, 0, 1.0), (1, 1, -1.0)];
        assert!(SparseCholesky::factor(2, &bad).is_err());
    }

    #[test]
    fn cotangent_weights_of_a_right_triangle() {
        let v = [crate::c(0.0, 0.0), crate::c(1.0, 0.0), crate::c(0.0, 1.0)];
        let w = corner_weights(&v, &[[0, 1, 2]]);
        // Right angle at corner 0: cot 90° = 0; 45° at the others: ½ cot 45° = ½.
        assert!(w[0][0].abs() < 1e-15);
        assert!((w[0][1] - 0.5).abs() < 1e-15 && (w[0][2] - 0.5).abs() < 1e-15);
    }
}
