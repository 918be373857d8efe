//! The products of the clustered problem: `G x`, `Gᵀ z` and `P x` by the clusters' local
//! blocks and the distinct dense vectors `V`, segment by segment of `V`'s supports.

use super::Clusters;
use super::factor::{column, column_mut, halves};
use crate::ipm::structure::Structure;

impl Clusters {
    /// The block of the sorted `V` that a segment touches.
    fn v_segment(
        &self,
        rows: &std::ops::Range<usize>,
        cols: &std::ops::Range<usize>,
    ) -> faer::MatRef<'_, f64> {
        self.v_sorted
            .as_ref()
            .submatrix(rows.start, cols.start, rows.len(), cols.len())
    }

    /// `V x_D` (one value per distinct vector), by segments of equal support, each segment's
    /// rows in two halves (one per thread).
    pub(super) fn v_times(&self, xd: &[f64]) -> Vec<f64> {
        let mut sorted = vec![0.0; self.dense_rows];
        let mut rest = sorted.as_mut_slice();
        let mut parts: [Vec<(usize, &mut [f64])>; 2] = [Vec::new(), Vec::new()];
        for (s, (rows, _)) in self.v_support.segments.iter().enumerate() {
            let (segment, tail) = std::mem::take(&mut rest).split_at_mut(rows.len());
            rest = tail;
            let (a, b) = segment.split_at_mut(rows.len() / 2);
            parts[0].push((s, a));
            parts[1].push((s, b));
        }
        let [p0, p1] = parts;
        let product = |part: usize, outs: Vec<(usize, &mut [f64])>| {
            for (s, out) in outs {
                let (rows, cols) = &self.v_support.segments[s];
                let (lo, hi) = halves(rows.len(), part);
                if lo == hi || cols.is_empty() {
                    out.fill(0.0);
                    continue;
                }
                let block = self.v_segment(&(rows.start + lo..rows.start + hi), cols);
                faer::linalg::matmul::matmul(
                    column_mut(out),
                    faer::Accum::Replace,
                    block,
                    column(&xd[cols.clone()]),
                    1.0,
                    faer::Par::Seq,
                );
            }
        };
        crate::parallel::join(self.split.products, || product(0, p0), || product(1, p1));
        let mut out = vec![0.0; self.dense_rows];
        for (k, &g) in self.v_order.iter().enumerate() {
            out[g] = sorted[k];
        }
        out
    }

    /// `Vᵀ w` (`nd` values), by segments of equal support, each segment's rows in two halves
    /// (one per thread, their sums added).
    pub(super) fn vt_times(&self, w: &[f64], nd: usize) -> Vec<f64> {
        let sorted: Vec<f64> = self.v_order.iter().map(|&g| w[g]).collect();
        let product = |part: usize| {
            let mut out = vec![0.0; nd];
            for (rows, cols) in &self.v_support.segments {
                let (lo, hi) = halves(rows.len(), part);
                if lo == hi || cols.is_empty() {
                    continue;
                }
                let rows = rows.start + lo..rows.start + hi;
                faer::linalg::matmul::matmul(
                    column_mut(&mut out[cols.clone()]),
                    faer::Accum::Add,
                    self.v_segment(&rows, cols).transpose(),
                    column(&sorted[rows.clone()]),
                    1.0,
                    faer::Par::Seq,
                );
            }
            out
        };
        let (mut out, other) =
            crate::parallel::join(self.split.products, || product(0), || product(1));
        for (o, v) in out.iter_mut().zip(other) {
            *o += v;
        }
        out
    }

    /// `P x`: one dense product on the dense columns and the local diagonal.
    pub(in crate::ipm) fn p_times(&self, st: &Structure, x: &[f64]) -> Vec<f64> {
        let nd = st.dense.len();
        let xd: Vec<f64> = st.dense.iter().map(|&c| x[c]).collect();
        let mut yd = vec![0.0; nd];
        if nd > 0 {
            faer::linalg::matmul::matmul(
                faer::MatMut::from_column_major_slice_mut(&mut yd, nd, 1),
                faer::Accum::Replace,
                self.p_dense.as_ref(),
                faer::MatRef::from_column_major_slice(&xd, nd, 1),
                1.0,
                faer::Par::Seq,
            );
        }
        let mut out = vec![0.0; x.len()];
        for (k, &c) in st.dense.iter().enumerate() {
            out[c] = yd[k];
        }
        for &(c, v) in &self.p_local {
            out[c] += v * x[c];
        }
        out
    }

    /// `G x`, the dense columns through `V x_D` (one product) and `E`.
    pub(in crate::ipm) fn gx(&self, st: &Structure, x: &[f64]) -> Vec<f64> {
        let xd: Vec<f64> = st.dense.iter().map(|&c| x[c]).collect();
        self.g_from(st, x, &self.v_times(&xd))
    }

    /// `G x` from `x`'s local values and `vx = V x_D`.
    pub(super) fn g_from(&self, st: &Structure, x: &[f64], vx: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; st.m];
        for cl in &self.list {
            let (p, q, d) = (cl.p(), cl.q(), cl.d());
            for (k, &r) in cl.rows.iter().enumerate() {
                out[r] = (0..q)
                    .map(|l| cl.g_s[l * p + k] * x[cl.locals[l]])
                    .sum::<f64>()
                    + (0..d).map(|g| cl.e[g * p + k] * vx[cl.v0 + g]).sum::<f64>();
            }
        }
        out
    }

    /// `Gᵀ z`, the dense columns through `Vᵀ (Eᵀ z)` (one product).
    pub(in crate::ipm) fn gtz(&self, st: &Structure, z: &[f64]) -> Vec<f64> {
        let (mut out, w) = self.gt_local(st, z);
        for (k, vw) in self.vt_times(&w, st.dense.len()).into_iter().enumerate() {
            out[st.dense[k]] += vw;
        }
        out
    }

    /// `Gᵀ z` on the local columns (zero on the dense ones), and the weights `Eᵀ z` of the
    /// distinct vectors (`Vᵀ` of them is `Gᵀ z` on the dense columns).
    pub(super) fn gt_local(&self, st: &Structure, z: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut out = vec![0.0; st.n];
        let mut w = vec![0.0; self.dense_rows];
        for cl in &self.list {
            let (p, q, d) = (cl.p(), cl.q(), cl.d());
            for l in 0..q {
                out[cl.locals[l]] += cl
                    .rows
                    .iter()
                    .enumerate()
                    .map(|(k, &r)| cl.g_s[l * p + k] * z[r])
                    .sum::<f64>();
            }
            for g in 0..d {
                w[cl.v0 + g] = cl
                    .rows
                    .iter()
                    .enumerate()
                    .map(|(k, &r)| cl.e[g * p + k] * z[r])
                    .sum();
            }
        }
        (out, w)
    }
}
