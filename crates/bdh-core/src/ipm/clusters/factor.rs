//! One iteration's factor of the normal matrix by clusters: each cluster's QR factor of its
//! scaled rows, the rows of `R` they give, the dense product `RᵀR` and its Cholesky factor, and
//! the solves with them (see the parent module for the formulas).

use super::{Clusters, GRAM_CHUNK, RowRef};
use crate::ipm::cones::Scaling;
use crate::ipm::dot;
use crate::ipm::structure::Structure;

/// Part `part` (0 or 1) of `0..n` split in two halves.
pub(super) fn halves(n: usize, part: usize) -> (usize, usize) {
    if part == 0 { (0, n / 2) } else { (n / 2, n) }
}

/// The Householder QR factor `R` (`cols × cols`, upper, row-major) of the `rows × cols`
/// column-major `a` (overwritten), written into `r` (zero on entry). Rows of `R` past `rows`
/// are zero.
fn householder_r(a: &mut [f64], rows: usize, cols: usize, r: &mut [f64]) {
    for j in 0..cols.min(rows) {
        let norm = a[j * rows + j..(j + 1) * rows]
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        if norm > 0.0 {
            let x0 = a[j * rows + j];
            let alpha = if x0 > 0.0 { -norm } else { norm };
            // v = x - α e₁, stored in place of the column below the diagonal.
            a[j * rows + j] -= alpha;
            let vv: f64 = a[j * rows + j..(j + 1) * rows].iter().map(|x| x * x).sum();
            if vv > 0.0 {
                for c in j + 1..cols {
                    let (left, right) = a.split_at_mut(c * rows);
                    let v = &left[j * rows + j..(j + 1) * rows];
                    let col = &mut right[j..rows];
                    let f = 2.0 * dot(v, col) / vv;
                    for (x, vi) in col.iter_mut().zip(v) {
                        *x -= f * vi;
                    }
                }
            }
            r[j * cols + j] = alpha;
        }
        for c in j + 1..cols {
            r[j * cols + c] = a[c * rows + j];
        }
    }
}

/// One cluster's factor in one iteration: `R` of its QR (`(q + d)²`, upper, row-major; where the
/// cluster has a cut, `T` in `R₂`'s place, see [`GramSegment`]), whose
/// first `q` rows are `[R₁₁ R₁₂]`.
struct ClusterFactor<'f> {
    r: &'f [f64],
    q: usize,
    d: usize,
}

impl ClusterFactor<'_> {
    fn r11(&self, i: usize, j: usize) -> f64 {
        self.r[i * (self.q + self.d) + j]
    }
    fn r12(&self, i: usize, g: usize) -> f64 {
        self.r[i * (self.q + self.d) + self.q + g]
    }
}

/// The factored normal matrix of one iteration.
pub(in crate::ipm) struct Factored<'a> {
    st: &'a Structure,
    clusters: &'a Clusters,
    /// The clusters' factors `R`, flat (see [`Clusters`]' `f_at`).
    factors: Vec<f64>,
    schur: crate::ipm::cholesky::DenseCholesky,
}

impl<'a> Factored<'a> {
    /// Factors `M = P + Gᵀ W⁻² G` for the scalings (the identity when `None`).
    pub(in crate::ipm) fn new(
        st: &'a Structure,
        clusters: &'a Clusters,
        scalings: Option<&[Scaling]>,
    ) -> Result<Self, String> {
        let nd = st.dense.len();
        // Per cluster, the QR factor of its scaled rows; the clusters in two halves, one per
        // thread (each factor has its own place in `factors`).
        let nc = clusters.list.len();
        let mut factors = vec![0.0; clusters.f_at[nc]];
        let half = nc / 2;
        let (first, second) = factors.split_at_mut(clusters.f_at[half]);
        let (r1, r2) = crate::parallel::join(
            clusters.split.rows,
            || clusters.factor_range(st, scalings, 0..half, first),
            || clusters.factor_range(st, scalings, half..nc, second),
        );
        r1?;
        r2?;
        // RᵀR by segments of R's rows, each added on the columns it touches (lower triangles),
        // the rows written [`GRAM_CHUNK`] at a time just before their product: the rows of each
        // segment in two halves, one per thread (the sum is the same whichever runs them).
        let factors_ref = &factors;
        let gram = |part: usize| {
            let mut m = faer::Mat::<f64>::zeros(nd, nd);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for seg in &clusters.gram {
                let (lo, hi) = halves(seg.rows.len(), part);
                let w = seg.cols.len();
                for start in (lo..hi).step_by(GRAM_CHUNK) {
                    let end = (start + GRAM_CHUNK).min(hi);
                    a.resize(w * (end - start), 0.0);
                    clusters.write_rows(factors_ref, &seg.rows[start..end], &seg.cols, &mut a);
                    let am = faer::MatRef::from_column_major_slice(&a, w, end - start);
                    crate::ipm::cholesky::add_lower_gram(
                        m.as_mut()
                            .submatrix_mut(seg.cols.start, seg.cols.start, w, w),
                        am,
                        am.transpose(),
                        1.0,
                    );
                    if let Some((cols2, rows2)) = &seg.cross {
                        let w2 = cols2.len();
                        b.resize(w2 * (end - start), 0.0);
                        clusters.write_rows(factors_ref, &rows2[start..end], cols2, &mut b);
                        let bm = faer::MatRef::from_column_major_slice(&b, w2, end - start);
                        faer::linalg::matmul::matmul(
                            m.as_mut().submatrix_mut(cols2.start, seg.cols.start, w2, w),
                            faer::Accum::Add,
                            bm,
                            am.transpose(),
                            1.0,
                            faer::Par::Seq,
                        );
                    }
                }
            }
            m
        };
        let (mut m, other) = crate::parallel::join(clusters.split.gram, || gram(0), || gram(1));
        for j in 0..nd {
            for i in j..nd {
                m[(i, j)] += other[(i, j)] + clusters.p_dense[(i, j)];
            }
            let dj = m[(j, j)];
            m[(j, j)] += dj.abs() * 1e-12 + 1e-14;
        }
        let schur = crate::ipm::cholesky::DenseCholesky::new(m)?;
        Ok(Self {
            st,
            clusters,
            factors,
            schur,
        })
    }

    /// Cluster `c`'s factor.
    fn factor(&self, c: usize) -> ClusterFactor<'_> {
        let cl = &self.clusters.list[c];
        let at = &self.clusters.f_at;
        ClusterFactor {
            r: &self.factors[at[c]..at[c + 1]],
            q: cl.q(),
            d: cl.d(),
        }
    }

    /// The reduced Newton system `M dx = e1 + Gᵀu` (`u = W⁻² e2`), with `G dx`: the products
    /// `Gᵀu`, `M⁻¹` and `G dx` share their passes over `V` (one `Vᵀ`, one `V`) where applied
    /// one after the other they take four.
    pub(in crate::ipm) fn reduced(&self, e1: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (st, cs) = (self.st, self.clusters);
        // Per cluster: b_S = e1_S + G_Sᵀu; the weights Eᵀu of its vectors, so that
        // b_D = e1_D + Vᵀ(Eᵀu).
        let (gtu_local, etu) = cs.gt_local(st, u);
        let mut b_s = vec![0.0; cs.y_at[cs.list.len()]];
        for (c, cl) in cs.list.iter().enumerate() {
            for (l, &col) in cl.locals.iter().enumerate() {
                b_s[cs.y_at[c] + l] = e1[col] + gtu_local[col];
            }
        }
        let b_d: Vec<f64> = st.dense.iter().map(|&c| e1[c]).collect();
        let (dx, vx) = self.solve_parts(b_s, b_d, Some(etu));
        let gdx = cs.g_from(st, &dx, &vx);
        (dx, gdx)
    }

    /// One solve of `M x = b` with the factors.
    pub(in crate::ipm) fn raw(&self, b: &[f64]) -> Vec<f64> {
        let (st, cs) = (self.st, self.clusters);
        let mut b_s = vec![0.0; cs.y_at[cs.list.len()]];
        for (c, cl) in cs.list.iter().enumerate() {
            for (l, &col) in cl.locals.iter().enumerate() {
                b_s[cs.y_at[c] + l] = b[col];
            }
        }
        let b_d: Vec<f64> = st.dense.iter().map(|&c| b[c]).collect();
        self.solve_parts(b_s, b_d, None).0
    }

    /// `M x = b` from `b`'s local parts (flat, by cluster) and dense part, with `Vᵀ extra` added
    /// to the dense part (`extra` one weight per distinct vector); `x` and `V x_D`.
    fn solve_parts(
        &self,
        mut y: Vec<f64>,
        b_d: Vec<f64>,
        extra: Option<Vec<f64>>,
    ) -> (Vec<f64>, Vec<f64>) {
        let (st, cs) = (self.st, self.clusters);
        let nd = st.dense.len();
        // y = R₁₁⁻ᵀ b_S per cluster; b_D - Vᵀ(R₁₂ᵀ y) (+ Vᵀ extra) for the Schur complement.
        let mut w = extra.unwrap_or_else(|| vec![0.0; cs.dense_rows]);
        for (c, cl) in cs.list.iter().enumerate() {
            let f = self.factor(c);
            let (q, d) = (f.q, f.d);
            let y = &mut y[cs.y_at[c]..cs.y_at[c] + q];
            for i in 0..q {
                let v = y[i] - (0..i).map(|k| f.r11(k, i) * y[k]).sum::<f64>();
                y[i] = v / f.r11(i, i);
            }
            for g in 0..d {
                w[cl.v0 + g] -= (0..q).map(|i| f.r12(i, g) * y[i]).sum::<f64>();
            }
        }
        let mut xd = b_d;
        for (x, vw) in xd.iter_mut().zip(cs.vt_times(&w, nd)) {
            *x += vw;
        }
        self.schur.solve_in_place(&mut xd);
        let vx = cs.v_times(&xd);
        let mut out = vec![0.0; st.n];
        for (k, &c) in st.dense.iter().enumerate() {
            out[c] = xd[k];
        }
        for (c, cl) in cs.list.iter().enumerate() {
            let f = self.factor(c);
            let (q, d) = (f.q, f.d);
            let y = &mut y[cs.y_at[c]..cs.y_at[c] + q];
            for (i, yi) in y.iter_mut().enumerate() {
                *yi -= (0..d).map(|g| f.r12(i, g) * vx[cl.v0 + g]).sum::<f64>();
            }
            // x_S = R₁₁⁻¹ y (back substitution).
            for i in (0..q).rev() {
                let v = y[i] - (i + 1..q).map(|k| f.r11(i, k) * y[k]).sum::<f64>();
                y[i] = v / f.r11(i, i);
            }
            for (i, &col) in cl.locals.iter().enumerate() {
                out[col] = y[i];
            }
        }
        (out, vx)
    }
}

impl Clusters {
    /// The QR factors of the clusters `range` for the scalings, into `out` (their part of
    /// `Factored::factors`, from `f_at[range.start]`).
    fn factor_range(
        &self,
        st: &Structure,
        scalings: Option<&[Scaling]>,
        range: std::ops::Range<usize>,
        out: &mut [f64],
    ) -> Result<(), String> {
        let base = self.f_at[range.start];
        let (mut a, mut t) = (Vec::new(), Vec::new());
        for ci in range {
            let cl = &self.list[ci];
            let (p, q, d) = (cl.p(), cl.q(), cl.d());
            let rows = p + q;
            let cols = q + d;
            // [W⁻¹G_S  W⁻¹E; diag √P  0], column-major.
            a.clear();
            a.resize(rows * cols, 0.0);
            for c in 0..q {
                a[c * rows..c * rows + p].copy_from_slice(&cl.g_s[c * p..(c + 1) * p]);
                a[c * rows + p + c] = cl.p_sqrt[c];
            }
            for g in 0..d {
                a[(q + g) * rows..(q + g) * rows + p].copy_from_slice(&cl.e[g * p..(g + 1) * p]);
            }
            if let Some(sc) = scalings {
                for c in 0..cols {
                    let mut off = c * rows;
                    for &b in &cl.blocks {
                        let len = st.blocks[b].range().len();
                        sc[b].apply(&mut a[off..off + len], true);
                        off += len;
                    }
                }
            }
            let r = &mut out[self.f_at[ci] - base..self.f_at[ci + 1] - base];
            householder_r(&mut a, rows, cols, r);
            if (0..q).any(|i| r[i * cols + i].abs() <= 1e-150) {
                return Err("a local variable is not determined".into());
            }
            if cl.cut < d {
                // [R₁₂; R₂] (R₂₂'s columns of the second group) to its triangular factor T, in
                // R₂'s place (see GramSegment).
                let (k, d2) = (cl.cut, d - cl.cut);
                a.clear();
                a.extend(
                    (0..d2)
                        .flat_map(|j| (0..d).map(move |i| (i, j)))
                        .map(|(i, j)| r[(q + i) * cols + q + k + j]),
                );
                t.clear();
                t.resize(d2 * d2, 0.0);
                householder_r(&mut a, d, d2, &mut t);
                for i in 0..d2 {
                    for j in 0..d2 {
                        r[(q + k + i) * cols + q + k + j] = t[i * d2 + j];
                    }
                }
            }
        }
        Ok(())
    }

    /// The rows `rows` of `R` on the columns `cols` from the clusters' factors, into `out`
    /// (row after row, `cols.len()` entries each).
    fn write_rows(
        &self,
        factors: &[f64],
        rows: &[RowRef],
        cols: &std::ops::Range<usize>,
        out: &mut [f64],
    ) {
        let nd = self.v.len() / self.dense_rows.max(1);
        for (row, out) in rows.iter().zip(out.chunks_exact_mut(cols.len())) {
            let cl = &self.list[row.cluster as usize];
            let (q, d) = (cl.q(), cl.d());
            let r = &factors[self.f_at[row.cluster as usize]..];
            let t = row.t as usize;
            let mut written = false;
            for g in row.g0 as usize..row.g1 as usize {
                let f = r[(q + t) * (q + d) + q + g];
                if f == 0.0 {
                    continue;
                }
                let v = &self.v[(cl.v0 + g) * nd..(cl.v0 + g + 1) * nd][cols.clone()];
                if written {
                    for (x, vi) in out.iter_mut().zip(v) {
                        *x += f * vi;
                    }
                } else {
                    for (x, vi) in out.iter_mut().zip(v) {
                        *x = f * vi;
                    }
                    written = true;
                }
            }
            if !written {
                out.fill(0.0);
            }
        }
    }
}

/// A slice as a one-column faer matrix.
pub(super) fn column(v: &[f64]) -> faer::MatRef<'_, f64> {
    faer::MatRef::from_column_major_slice(v, v.len(), 1)
}

pub(super) fn column_mut(v: &mut [f64]) -> faer::MatMut<'_, f64> {
    let n = v.len();
    faer::MatMut::from_column_major_slice_mut(v, n, 1)
}
