//! Minimisation of a sum of convex piecewise-linear functions of linear forms,
//! `F(x) = Σ_j φ_j(g_jᵀ x)`, by a long-step simplex that walks from vertex to vertex.
//!
//! This is what the LP (28) of Lψ is: its rows are `Re l(p_i)` and `Im l(p_i)` on the value
//! basis, and `φ_j` is the L1 term of Eq. (23) (plus an exact penalty for `ln σ <= Re l <= ln Σ`,
//! see [`crate::spaces::l_psi`]). A vertex is `m` linearly independent rows `S`, each held at one
//! of its kinks: `x = B⁻¹ p_S`. At a vertex, moving along the edge `d = ±B⁻¹e_k` frees row `k` and
//! keeps the others; its directional derivative is
//!
//! `F'(x; d) = ±(u_k + s_k^±)`, `u = B⁻ᵀ Σ_{j∉S} φ'_j(g_jᵀx) g_j`,
//!
//! with `s_k^±` the slopes of `φ_k` right and left of its kink, and `x` is optimal when no edge
//! descends (`-u_k ∈ [s_k^-, s_k^+] = ∂φ_k`, the subgradient condition). A pivot follows the most
//! descending edge (per unit length) to the minimum of `F` along it — past as many kinks as
//! lower `F`, a "long step" — and swaps the row whose kink is reached there into `S`.
//!
//! Why a simplex: in a drag only the kinks move (the reference's `ln |g_z|` and `θ`); the rows
//! (the basis at A) do not. The last optimal vertex — its rows, kinks and `B⁻¹` — is a vertex of
//! the next problem a few pivots from its optimum, a warm start that an interior-point method
//! cannot use. Degenerate vertices (more than `m` rows at kinks, e.g. a reference that the basis
//! fits exactly) are avoided by perturbing every kink by a deterministic `~1e-11` relative; the
//! returned `x` is the final vertex with the kinks unperturbed.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// A kink of `φ_j`: at `at` the slope grows by `jump > 0`. `label` names the kink across
/// problems with the same rows (a warm start keeps a row at the kink of the same label).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kink {
    pub at: f64,
    pub jump: f64,
    pub label: u8,
}

/// `F(x) = Σ_j φ_j(g_jᵀx)`: rows `g` (N × m, borrowed where they are precomputed, as Lψ's
/// are); `φ_j` has slope `base[j]` left of all its kinks, `kinks[start[j]..start[j + 1]]` (any
/// order).
#[derive(Debug, Clone)]
pub struct PiecewiseLinear<'a> {
    pub g: std::borrow::Cow<'a, DMatrix<f64>>,
    pub base: Vec<f64>,
    pub kinks: Vec<Kink>,
    pub start: Vec<usize>,
}

/// A vertex: the rows of `S`, the label of the kink each is held at, and `B⁻¹` (m × m).
#[derive(Debug, Clone)]
pub struct Vertex {
    rows: Vec<usize>,
    labels: Vec<u8>,
    binv: DMatrix<f64>,
    /// Product-form updates of `binv` since it was last computed afresh.
    updates: u32,
}

/// The optimum found and how.
#[derive(Debug, Clone)]
pub struct Solution {
    pub x: DVector<f64>,
    pub pivots: u32,
    /// The optimal vertex: the warm start of the next problem with the same rows.
    pub vertex: Vertex,
}

#[derive(Debug, Clone, Copy, Error, PartialEq, Eq)]
pub enum PiecewiseLinearError {
    #[error("the rows do not span R^m: no vertex exists")]
    RankDeficient,
    #[error("F decreases without bound along an edge")]
    Unbounded,
    #[error("no optimum after {0} pivots")]
    PivotLimit(u32),
}

/// Pivots between refactorisations of `B`.
const REFACTOR_EVERY: u32 = 50;
/// Relative size of the kinks' perturbation.
const PERTURBATION: f64 = 1e-11;

impl PiecewiseLinear<'_> {
    fn kinks_of(&self, j: usize) -> std::ops::Range<usize> {
        self.start[j]..self.start[j + 1]
    }

    /// `φ'_j` at `t`; a `t` at a kink (within rounding) counts as right of it.
    fn slope(&self, kinks: &[Kink], j: usize, t: f64) -> f64 {
        let mut s = self.base[j];
        for k in &kinks[self.kinks_of(j)] {
            if right_of(t, k.at) {
                s += k.jump;
            }
        }
        s
    }

    /// The minimiser from `warm` (a vertex of a problem with the same rows) or, without one,
    /// from the vertex of rows nearest their kinks at `start` (any point, e.g. a least-squares
    /// fit).
    pub fn minimise(
        &self,
        warm: Option<&Vertex>,
        start: &DVector<f64>,
        max_pivots: u32,
    ) -> Result<Solution, PiecewiseLinearError> {
        let (n, m) = self.g.shape();
        // Perturbed kinks, sorted within each row.
        let mut kinks = self.kinks.clone();
        for (i, k) in kinks.iter_mut().enumerate() {
            k.at += PERTURBATION * (1.0 + k.at.abs()) * unit_hash(i);
        }
        for j in 0..n {
            kinks[self.kinks_of(j)].sort_by(|a, b| a.at.total_cmp(&b.at));
        }
        let _flush = crate::denormals::FlushDenormals::new();
        // A vertex of a problem with other rows is not one of this problem; the caller keeps
        // vertices only while the rows stay (only their number and kinks are checked here).
        let fits = |w: &&Vertex| {
            w.rows.len() == m
                && w.binv.nrows() == m
                && w.rows.iter().zip(&w.labels).all(|(&r, &label)| {
                    r < n
                        && self.kinks[self.kinks_of(r)]
                            .iter()
                            .any(|k| k.label == label)
                })
        };
        let mut state = match warm.filter(fits) {
            Some(w) => State::from_vertex(self, &kinks, w)?,
            None => State::cold(self, &kinks, start)?,
        };
        // Directional derivatives are sums of slopes times |g_jᵀd|: the tolerance scales with
        // Σ‖g_j‖ and with the largest jump's rounding (an exact penalty's weight).
        let norm_sum: f64 = (0..n).map(|j| self.g.row(j).norm()).sum();
        let largest = self.kinks.iter().map(|k| k.jump).fold(1.0, f64::max);
        let tol = norm_sum.max(1e-300) * 1e-11f64.max(1e-14 * largest);
        let mut pivots = 0u32;
        // Whether v was recomputed from scratch since the last pivot.
        let mut fresh = true;
        loop {
            if state.updates >= REFACTOR_EVERY {
                state.refactor(self, &kinks)?;
            }
            if state.pivot(self, &kinks, tol)? {
                pivots += 1;
                fresh = false;
                if pivots >= max_pivots {
                    return Err(PiecewiseLinearError::PivotLimit(pivots));
                }
            } else if fresh {
                break;
            } else {
                // Optimal on the incrementally updated v: confirm on v afresh.
                state.place(self, &kinks);
                fresh = true;
            }
        }
        // The final vertex with the kinks as given.
        let p: DVector<f64> = DVector::from_iterator(
            m,
            (0..m).map(|i| {
                let (row, label) = (state.rows[i], kinks[state.kink[i]].label);
                self.kinks[self.kinks_of(row)]
                    .iter()
                    .find(|k| k.label == label)
                    .map_or(kinks[state.kink[i]].at, |k| k.at)
            }),
        );
        let x = &state.binv * p;
        Ok(Solution {
            x,
            pivots,
            vertex: Vertex {
                labels: state.kink.iter().map(|&k| kinks[k].label).collect(),
                rows: state.rows,
                binv: state.binv,
                updates: state.updates,
            },
        })
    }
}

/// `t` counts as right of a kink at `at` (on it included, within rounding).
fn right_of(t: f64, at: f64) -> bool {
    t >= at - 1e-13 * (1.0 + at.abs())
}

/// A deterministic number in [-1, 1] from an index (a 64-bit mix).
fn unit_hash(i: usize) -> f64 {
    let mut z = (i as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// The simplex's state at a vertex.
struct State {
    /// Rows of S and the (perturbed, sorted) kink index each is held at.
    rows: Vec<usize>,
    kink: Vec<usize>,
    /// Position of each row in S, or `usize::MAX`.
    pos: Vec<usize>,
    /// Column k is `B⁻¹ e_k`: the edge that frees row `rows[k]`.
    binv: DMatrix<f64>,
    x: DVector<f64>,
    /// `t = G x`.
    t: DVector<f64>,
    /// `φ'_j(t_j)` off S, 0 on S, and `v = Gᵀ s`.
    s: DVector<f64>,
    v: DVector<f64>,
    updates: u32,
}

impl State {
    fn with_rows(
        pl: &PiecewiseLinear,
        kinks: &[Kink],
        rows: Vec<usize>,
        kink: Vec<usize>,
        binv: Option<(DMatrix<f64>, u32)>,
    ) -> Result<Self, PiecewiseLinearError> {
        let (n, m) = pl.g.shape();
        let mut pos = vec![usize::MAX; n];
        for (i, &r) in rows.iter().enumerate() {
            pos[r] = i;
        }
        let mut s = State {
            rows,
            kink,
            pos,
            binv: DMatrix::zeros(m, m),
            x: DVector::zeros(m),
            t: DVector::zeros(n),
            s: DVector::zeros(n),
            v: DVector::zeros(m),
            updates: 0,
        };
        match binv {
            Some((binv, updates)) => {
                s.binv = binv;
                s.updates = updates;
                s.place(pl, kinks);
            }
            None => s.refactor(pl, kinks)?,
        }
        Ok(s)
    }

    /// The vertex `w` of a problem with the same rows, at the kinks of the same labels.
    fn from_vertex(
        pl: &PiecewiseLinear,
        kinks: &[Kink],
        w: &Vertex,
    ) -> Result<Self, PiecewiseLinearError> {
        let kink = w
            .rows
            .iter()
            .zip(&w.labels)
            .map(|(&r, &label)| {
                let range = pl.kinks_of(r);
                range
                    .clone()
                    .find(|&k| kinks[k].label == label)
                    .unwrap_or(range.start)
            })
            .collect();
        Self::with_rows(
            pl,
            kinks,
            w.rows.clone(),
            kink,
            Some((w.binv.clone(), w.updates)),
        )
    }

    /// Rows taken greedily by how near `start` puts them to a kink, skipping rows (nearly)
    /// dependent on those taken (Gram-Schmidt), each at its nearest kink.
    fn cold(
        pl: &PiecewiseLinear,
        kinks: &[Kink],
        start: &DVector<f64>,
    ) -> Result<Self, PiecewiseLinearError> {
        let (n, m) = pl.g.shape();
        let t = &*pl.g * start;
        let nearest = |j: usize| -> Option<(usize, f64)> {
            pl.kinks_of(j)
                .map(|k| (k, (kinks[k].at - t[j]).abs()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        let mut order: Vec<(usize, usize, f64)> = (0..n)
            .filter_map(|j| {
                let norm = pl.g.row(j).norm();
                let (k, dist) = nearest(j)?;
                (norm > 0.0).then_some((j, k, dist / norm))
            })
            .collect();
        order.sort_by(|a, b| a.2.total_cmp(&b.2));
        let mut q: Vec<DVector<f64>> = Vec::with_capacity(m);
        let (mut rows, mut kink) = (Vec::with_capacity(m), Vec::with_capacity(m));
        for threshold in [1e-2, 1e-8] {
            for &(j, k, _) in &order {
                if q.len() == m {
                    break;
                }
                if rows.contains(&j) {
                    continue;
                }
                let g = pl.g.row(j).transpose();
                let mut r = g.clone();
                for qi in &q {
                    let c = qi.dot(&r);
                    r.axpy(-c, qi, 1.0);
                }
                let norm = r.norm();
                if norm > threshold * g.norm() {
                    q.push(r / norm);
                    rows.push(j);
                    kink.push(k);
                }
            }
        }
        if rows.len() < m {
            return Err(PiecewiseLinearError::RankDeficient);
        }
        Self::with_rows(pl, kinks, rows, kink, None)
    }

    /// `B⁻¹` from the rows of S, then `x` and `t`.
    fn refactor(
        &mut self,
        pl: &PiecewiseLinear,
        kinks: &[Kink],
    ) -> Result<(), PiecewiseLinearError> {
        use faer::linalg::solvers::DenseSolveCore;
        let m = self.rows.len();
        let b = faer::Mat::<f64>::from_fn(m, m, |i, j| pl.g[(self.rows[i], j)]);
        let inv = faer::linalg::solvers::PartialPivLu::new(b.as_ref()).inverse();
        self.binv = DMatrix::from_fn(m, m, |i, j| inv[(i, j)]);
        if !self.binv.iter().all(|v| v.is_finite()) {
            return Err(PiecewiseLinearError::RankDeficient);
        }
        self.updates = 0;
        self.place(pl, kinks);
        Ok(())
    }

    /// `x = B⁻¹ p_S`, `t = G x`, the slopes `s` and `v = Gᵀ s`.
    fn place(&mut self, pl: &PiecewiseLinear, kinks: &[Kink]) {
        let p = DVector::from_iterator(self.rows.len(), self.kink.iter().map(|&k| kinks[k].at));
        self.x = &self.binv * p;
        matvec(&pl.g, self.x.as_slice(), self.t.as_mut_slice(), false);
        for j in 0..self.t.len() {
            self.s[j] = self.slope_off_s(pl, kinks, j);
        }
        matvec(&pl.g, self.s.as_slice(), self.v.as_mut_slice(), true);
    }

    fn slope_off_s(&self, pl: &PiecewiseLinear, kinks: &[Kink], j: usize) -> f64 {
        if self.pos[j] == usize::MAX {
            pl.slope(kinks, j, self.t[j])
        } else {
            0.0
        }
    }

    /// The slopes after a step, and `v` updated by the rows whose slope changed.
    fn update_slopes(&mut self, pl: &PiecewiseLinear, kinks: &[Kink]) {
        for j in 0..self.t.len() {
            let s = self.slope_off_s(pl, kinks, j);
            let delta = s - self.s[j];
            if delta != 0.0 {
                self.v.axpy(delta, &pl.g.row(j).transpose(), 1.0);
                self.s[j] = s;
            }
        }
    }

    /// One pivot; `false` when no edge descends (optimal).
    fn pivot(
        &mut self,
        pl: &PiecewiseLinear,
        kinks: &[Kink],
        tol: f64,
    ) -> Result<bool, PiecewiseLinearError> {
        let (n, m) = pl.g.shape();
        // u = B⁻ᵀ v, v = Σ_{j∉S} φ'_j g_j.
        let u = self.binv.tr_mul(&self.v);
        // The most descending edge per unit length.
        let mut best: Option<(usize, f64, f64, f64)> = None; // (position, sign, derivative, score)
        for k in 0..m {
            let row = self.rows[k];
            let range = pl.kinks_of(row);
            let kk = self.kink[k];
            let left = pl.base[row] + kinks[range.start..kk].iter().map(|q| q.jump).sum::<f64>();
            let right = left + kinks[kk].jump;
            let norm = self.binv.column(k).norm();
            for (sign, deriv) in [(1.0, u[k] + right), (-1.0, -u[k] - left)] {
                let score = deriv / norm;
                if score < -tol && best.is_none_or(|b| score < b.3) {
                    best = Some((k, sign, deriv, score));
                }
            }
        }
        let Some((k, sign, deriv, _)) = best else {
            return Ok(false);
        };
        let d = self.binv.column(k) * sign;
        let mut rho = DVector::zeros(n);
        matvec(&pl.g, d.as_slice(), rho.as_mut_slice(), false);
        // Candidates (α, slope increment, row, kink) along x + α d.
        let mut cand: Vec<(f64, f64, usize, usize)> = Vec::new();
        let leaving = self.rows[k];
        for j in 0..n {
            if j == leaving {
                let range = pl.kinks_of(j);
                let at = kinks[self.kink[k]].at;
                let others = if sign > 0.0 {
                    self.kink[k] + 1..range.end
                } else {
                    range.start..self.kink[k]
                };
                for q in others {
                    cand.push(((kinks[q].at - at).abs(), kinks[q].jump, j, q));
                }
                continue;
            }
            if self.pos[j] != usize::MAX {
                continue;
            }
            let r = rho[j];
            if r == 0.0 {
                continue;
            }
            for q in pl.kinks_of(j) {
                let ahead = if r > 0.0 {
                    !right_of(self.t[j], kinks[q].at)
                } else {
                    right_of(self.t[j], kinks[q].at)
                };
                if ahead {
                    let alpha = ((kinks[q].at - self.t[j]) / r).max(0.0);
                    cand.push((alpha, r.abs() * kinks[q].jump, j, q));
                }
            }
        }
        cand.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut slope = deriv;
        let mut enter = None;
        for (i, c) in cand.iter().enumerate() {
            slope += c.1;
            if slope >= 0.0 {
                enter = Some(i);
                break;
            }
        }
        let Some(mut e) = enter else {
            return Err(PiecewiseLinearError::Unbounded);
        };
        // Among kinks reached at (nearly) the same α, the row with the largest rate keeps B
        // best conditioned.
        let alpha = cand[e].0;
        let near = 1e-12 * (1.0 + alpha);
        let rate = |c: &(f64, f64, usize, usize)| {
            if c.2 == leaving { 1.0 } else { rho[c.2].abs() }
        };
        for (i, c) in cand.iter().enumerate() {
            if c.0 > alpha + near {
                break;
            }
            if c.0 >= alpha - near && rate(c) > rate(&cand[e]) {
                e = i;
            }
        }
        let (alpha, _, row, q) = cand[e];
        self.x.axpy(alpha, &d, 1.0);
        self.t.axpy(alpha, &rho, 1.0);
        self.t[row] = kinks[q].at;
        if row == leaving {
            self.kink[k] = q;
            self.update_slopes(pl, kinks);
            return Ok(true);
        }
        // Row `row` replaces row `leaving` at position k (product-form update of B⁻¹).
        let g = pl.g.row(row).transpose();
        let mut w = self.binv.tr_mul(&g);
        let pivot = w[k];
        let col = self.binv.column(k) / pivot;
        w[k] = 0.0;
        self.binv.ger(-1.0, &col, &w, 1.0);
        self.binv.set_column(k, &col);
        self.pos[leaving] = usize::MAX;
        self.pos[row] = k;
        self.rows[k] = row;
        self.kink[k] = q;
        self.updates += 1;
        self.update_slopes(pl, kinks);
        Ok(true)
    }
}

/// `out = A x` (or `Aᵀ x`) by faer's matrix product on nalgebra's column-major storage.
fn matvec(a: &DMatrix<f64>, x: &[f64], out: &mut [f64], transpose: bool) {
    let (rows, cols) = a.shape();
    let am = faer::MatRef::from_column_major_slice(a.as_slice(), rows, cols);
    let xm = faer::MatRef::from_column_major_slice(x, x.len(), 1);
    let dst = faer::MatMut::from_column_major_slice_mut(out, out.len(), 1);
    let (acc, par) = (faer::Accum::Replace, faer::Par::Seq);
    if transpose {
        faer::linalg::matmul::matmul(dst, acc, am.transpose(), xm, 1.0, par);
    } else {
        faer::linalg::matmul::matmul(dst, acc, am, xm, 1.0, par);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conic::{Clarabel, Cone, ConicProblem, ConicSolver, SolveStatus, Triplets};
    use rand::{Rng, SeedableRng};

    /// `φ_j(t) = base_j t + Σ jump (t - at)_+`, the form the LP below uses.
    fn value(pl: &PiecewiseLinear, x: &DVector<f64>) -> f64 {
        let t = &*pl.g * x;
        (0..t.len())
            .map(|j| {
                pl.base[j] * t[j]
                    + pl.kinks[pl.kinks_of(j)]
                        .iter()
                        .map(|k| k.jump * (t[j] - k.at).max(0.0))
                        .sum::<f64>()
            })
            .sum()
    }

    /// The same minimisation as an LP in epigraph form for clarabel: `φ_j` is the maximum of
    /// its affine pieces `s_i t + c_i`, so `min Σ u_j` s.t. `s_i g_jᵀx + c_i <= u_j`.
    fn as_lp(pl: &PiecewiseLinear) -> ConicProblem {
        let (n, m) = pl.g.shape();
        let mut rows = Vec::new(); // (row j, slope, intercept)
        for j in 0..n {
            let mut ks: Vec<Kink> = pl.kinks[pl.kinks_of(j)].to_vec();
            ks.sort_by(|a, b| a.at.total_cmp(&b.at));
            let (mut s, mut c) = (pl.base[j], 0.0);
            rows.push((j, s, c));
            for k in ks {
                s += k.jump;
                c -= k.jump * k.at;
                rows.push((j, s, c));
            }
        }
        let mut g = Triplets::new(rows.len(), m + n);
        let mut h = vec![0.0; rows.len()];
        for (r, &(j, s, c)) in rows.iter().enumerate() {
            for i in 0..m {
                g.push(r, i, s * pl.g[(j, i)]);
            }
            g.push(r, m + j, -1.0);
            h[r] = -c;
        }
        let mut q = vec![0.0; m + n];
        q[m..].fill(1.0);
        ConicProblem {
            p: Triplets::new(m + n, m + n),
            q,
            g,
            h,
            cones: vec![Cone::Nonnegative(rows.len())],
        }
    }

    /// Rows of L1 terms `|t - a|` and, every third row, a bounded one `|t - a| + M((t - hi)_+ +
    /// (lo - t)_+)` like Lψ's.
    fn random(seed: u64, n: usize, m: usize) -> PiecewiseLinear<'static> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let g = DMatrix::from_fn(n, m, |_, _| rng.random_range(-1.0..1.0));
        let (mut base, mut kinks, mut start) = (vec![], vec![], vec![]);
        for j in 0..n {
            start.push(kinks.len());
            let a = rng.random_range(-2.0..2.0);
            kinks.push(Kink {
                at: a,
                jump: 2.0,
                label: 0,
            });
            if j % 3 == 0 {
                let penalty = 50.0;
                base.push(-1.0 - penalty);
                for (at, label) in [(-0.5, 1), (0.7, 2)] {
                    kinks.push(Kink {
                        at,
                        jump: penalty,
                        label,
                    });
                }
            } else {
                base.push(-1.0);
            }
        }
        start.push(kinks.len());
        PiecewiseLinear {
            g: std::borrow::Cow::Owned(g),
            base,
            kinks,
            start,
        }
    }

    #[test]
    fn minimum_equals_clarabels_lp() {
        for seed in 0..20 {
            let (n, m) = (30 + 7 * seed as usize, 3 + seed as usize % 9);
            let pl = random(seed, n, m);
            let sol = pl
                .minimise(None, &DVector::zeros(m), 10_000)
                .expect("a minimiser");
            let lp = Clarabel::default().solve(&as_lp(&pl));
            assert_eq!(lp.status, SolveStatus::Solved);
            let (ours, theirs) = (value(&pl, &sol.x), lp.objective);
            assert!(
                (ours - theirs).abs() <= 1e-7 * (1.0 + theirs.abs()),
                "seed {seed}: {ours} vs clarabel {theirs}"
            );
        }
    }

    #[test]
    fn warm_start_takes_fewer_pivots_to_the_same_minimum() {
        let pl = random(7, 200, 12);
        let first = pl.minimise(None, &DVector::zeros(12), 10_000).unwrap();
        let mut moved = pl.clone();
        let mut rng = rand::rngs::StdRng::seed_from_u64(8);
        for k in moved.kinks.iter_mut().filter(|k| k.label == 0) {
            k.at += rng.random_range(-0.01..0.01);
        }
        let cold = moved.minimise(None, &DVector::zeros(12), 10_000).unwrap();
        let warm = moved
            .minimise(Some(&first.vertex), &DVector::zeros(12), 10_000)
            .unwrap();
        let (c, w) = (value(&moved, &cold.x), value(&moved, &warm.x));
        assert!((c - w).abs() <= 1e-9 * (1.0 + c.abs()), "{c} vs {w}");
        assert!(
            warm.pivots < cold.pivots / 3,
            "warm {} vs cold {} pivots",
            warm.pivots,
            cold.pivots
        );
    }

    #[test]
    fn exact_fit_is_found_despite_degeneracy() {
        // Every row at its kink at x*: the most degenerate vertex there is.
        let (n, m) = (60, 5);
        let mut pl = random(3, n, m);
        let truth = DVector::from_fn(m, |i, _| 0.1 * i as f64 - 0.2);
        let t = &*pl.g * &truth;
        for j in 0..n {
            for q in pl.kinks_of(j) {
                if pl.kinks[q].label == 0 {
                    pl.kinks[q].at = t[j];
                }
            }
        }
        // The bounded rows keep t inside their bounds for this x*.
        assert!((0..n).step_by(3).all(|j| t[j] > -0.5 && t[j] < 0.7));
        let sol = pl.minimise(None, &DVector::zeros(m), 10_000).unwrap();
        assert!((&sol.x - &truth).norm() < 1e-9, "{} vs {}", sol.x, truth);
        let f_star = value(&pl, &truth);
        assert!((value(&pl, &sol.x) - f_star).abs() < 1e-9);
    }

    #[test]
    fn rows_that_do_not_span_are_an_error() {
        let mut pl = random(1, 40, 4);
        pl.g.to_mut().column_mut(3).fill(0.0);
        assert_eq!(
            pl.minimise(None, &DVector::zeros(4), 1000).unwrap_err(),
            PiecewiseLinearError::RankDeficient
        );
    }
}
