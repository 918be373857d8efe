//! Dense Cholesky factors of the Schur complement `LLᵀ = M`, by faer, and by 2×2 blocks on the
//! pool's two threads for large orders; products `A B` of which only the lower triangle is needed.

use super::dot;

/// A dense Cholesky factor `M = LLᵀ` (faer's blocked factorisation), solved by plain
/// substitution: a right-hand side at a time, faer's blocked triangular solve spends more in
/// its kernels' setup than the `n²` flops.
pub(super) struct DenseCholesky {
    /// `L` in the lower triangle (column-major; the upper triangle is not read).
    pub(super) l: faer::Mat<f64>,
}

/// Cholesky factors of this order and more are computed by blocks, two threads sharing the
/// off-diagonal solve and the update of the second diagonal block (see
/// [`DenseCholesky::new`]).
pub(super) const SPLIT_CHOLESKY: usize = 400;

/// `LLᵀ = A` in place on the lower triangle of `a`, by faer on one thread.
pub(super) fn cholesky_in_place(a: faer::MatMut<'_, f64>) -> Result<(), String> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor;
    let mut buffer = MemBuffer::new(factor::cholesky_in_place_scratch::<f64>(
        a.nrows(),
        faer::Par::Seq,
        Default::default(),
    ));
    factor::cholesky_in_place(
        a,
        Default::default(),
        faer::Par::Seq,
        MemStack::new(&mut buffer),
        Default::default(),
    )
    .map(|_| ())
    .map_err(|e| format!("the Schur complement is not positive definite: {e:?}"))
}

impl DenseCholesky {
    /// Factors `M` (its lower triangle) in place. From order [`SPLIT_CHOLESKY`], by 2×2
    /// blocks: `L₁₁ = chol(M₁₁)`, `L₂₁ = M₂₁ L₁₁⁻ᵀ` (its rows in two halves, one per thread),
    /// `M₂₂ - L₂₁L₂₁ᵀ` (its rows split where the two parts take equal work), `L₂₂` of that.
    /// The blocks are the same whichever thread runs them, so the factor is too.
    pub(super) fn new(mut m: faer::Mat<f64>) -> Result<Self, String> {
        let n = m.nrows();
        if n < SPLIT_CHOLESKY {
            cholesky_in_place(m.as_mut())?;
            return Ok(Self { l: m });
        }
        let h = n / 2;
        let rest = n - h;
        let (mut top, bottom) = m.as_mut().split_at_row_mut(h);
        cholesky_in_place(top.as_mut().submatrix_mut(0, 0, h, h))?;
        let l11 = top.as_ref().submatrix(0, 0, h, h);
        let (mut l21, mut m22) = bottom.split_at_col_mut(h);
        // L₁₁ L₂₁ᵀ = M₂₁ᵀ, the columns of L₂₁ᵀ (rows of L₂₁) in two halves.
        {
            let (first, second) = l21.as_mut().transpose_mut().split_at_col_mut(rest / 2);
            let solve = |x: faer::MatMut<'_, f64>| {
                faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                    l11,
                    x,
                    faer::Par::Seq,
                )
            };
            crate::parallel::join(true, || solve(first), || solve(second));
        }
        // M₂₂ ← M₂₂ - L₂₁L₂₁ᵀ on the lower triangle: rows 0..r of it (r²/2 products) on one
        // thread, the rest ((rest - r) r + (rest - r)²/2) on the other, r = rest/√2.
        {
            let l21 = l21.as_ref();
            let r = (rest as f64 / std::f64::consts::SQRT_2) as usize;
            let (upper, mut lower) = m22.as_mut().split_at_row_mut(r);
            let lower_triangle = |dst: faer::MatMut<'_, f64>, rows: faer::MatRef<'_, f64>| {
                add_lower_gram(dst, rows, rows.transpose(), -1.0)
            };
            crate::parallel::join(
                true,
                || lower_triangle(upper.submatrix_mut(0, 0, r, r), l21.subrows(0, r)),
                || {
                    let below = l21.subrows(r, rest - r);
                    let (left, right) = lower.as_mut().split_at_col_mut(r);
                    faer::linalg::matmul::matmul(
                        left,
                        faer::Accum::Add,
                        below,
                        l21.subrows(0, r).transpose(),
                        -1.0,
                        faer::Par::Seq,
                    );
                    lower_triangle(right.submatrix_mut(0, 0, rest - r, rest - r), below);
                },
            );
        }
        cholesky_in_place(m22)?;
        Ok(Self { l: m })
    }

    /// `x ← M⁻¹ x`: `L y = x` column by column, then `Lᵀ x = y` by dot products with the
    /// columns (both contiguous).
    pub(super) fn solve_in_place(&self, x: &mut [f64]) {
        let n = self.l.nrows();
        for j in 0..n {
            let col = self.l.col_as_slice(j);
            x[j] /= col[j];
            let xj = x[j];
            for (xi, lij) in x[j + 1..].iter_mut().zip(&col[j + 1..]) {
                *xi -= lij * xj;
            }
        }
        for i in (0..n).rev() {
            let col = self.l.col_as_slice(i);
            let v = x[i] - dot(&col[i + 1..], &x[i + 1..]);
            x[i] = v / col[i];
        }
    }
}

/// `out += alpha A B` on the lower triangle (which the callers know to be symmetric), by faer.
pub(super) fn add_lower_gram(
    out: faer::MatMut<'_, f64>,
    a: faer::MatRef<'_, f64>,
    b: faer::MatRef<'_, f64>,
    alpha: f64,
) {
    faer::linalg::matmul::triangular::matmul(
        out,
        faer::linalg::matmul::triangular::BlockStructure::TriangularLower,
        faer::Accum::Add,
        a,
        faer::linalg::matmul::triangular::BlockStructure::Rectangular,
        b,
        faer::linalg::matmul::triangular::BlockStructure::Rectangular,
        alpha,
        faer::Par::Seq,
    );
}

/// The lower triangle of `A B` (which the callers know to be symmetric), by faer.
pub(crate) fn lower_gram(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> faer::Mat<f64> {
    let mut out = faer::Mat::<f64>::zeros(a.nrows(), b.ncols());
    add_lower_gram(out.as_mut(), a, b, 1.0);
    out
}
