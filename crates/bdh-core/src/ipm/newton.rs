//! The Newton step of the predictor-corrector method: for a right-hand side `d` of the
//! linearised centring condition,
//!
//! `P dx + Gᵀ dz = b_x`,  `G dx + ds = b_z`,  `λ ∘ (W⁻¹ ds + W dz) = d`
//!
//! by the normal equations `(P + Gᵀ W⁻² G) dx = b_x + Gᵀ W⁻² (b_z - W c)`,
//! `dz = W⁻² (G dx - b_z + W c)`, `ds = b_z - G dx` with `λ ∘ c = d` (Vandenberghe 2010, §5.3),
//! refined on the whole 2×2 system; the step lengths to the cones' boundary; and Mehrotra's
//! predictor-corrector pair of steps.

use super::cones::{Block, Scaling, jordan, jordan_divide, max_step};
use super::exponential;
use super::norm_inf;
use super::normal::Factor;
use super::structure::Structure;

/// Iterative refinement of a Newton step stops at this residual of the KKT system, relative to
/// its right-hand side, or (without exponential cones) at the iterate's relative gap when that
/// is larger: early in a solve an exact direction gains nothing over a rough one.
pub(super) const REFINE_TOL: f64 = 1e-8;
/// Solves of the predictor's (affine) Newton system: it sets only the step to the boundary and
/// the centring σ, which need no refinement.
pub(super) const PREDICTOR_ROUNDS: usize = 1;
/// At most this many solves of the corrector's Newton system (the first and its refinements):
/// enough that late iterates keep their dual residual once the gap has closed.
pub(super) const CORRECTOR_ROUNDS: usize = 6;

/// Where the refinement of a Newton step may stop: the whole system's residual relative to its
/// right-hand side, and the absolute residual of its first block (what the step leaves in the
/// dual residual).
#[derive(Debug, Clone, Copy)]
pub(super) struct RefineTarget {
    whole: f64,
    dual: f64,
}

impl RefineTarget {
    /// [`REFINE_TOL`] (or the relative gap, without exponential cones), and a tenth of the dual
    /// residual's tolerance or a hundredth of the dual residual now, in the residual's scale.
    pub(super) fn new(
        exponential: bool,
        rel_gap: f64,
        tol_feas: f64,
        dres: f64,
        dres_scale: f64,
    ) -> Self {
        Self {
            whole: if exponential {
                REFINE_TOL
            } else {
                REFINE_TOL.max(rel_gap)
            },
            dual: dres_scale * (0.1 * tol_feas).max(0.01 * dres),
        }
    }
}

/// A Newton direction, with `G dx` (for `ds` and the next residuals) and `Gᵀ dz` where the
/// refinement computed it for the final `dz`.
pub(super) struct Direction {
    pub(super) dx: Vec<f64>,
    pub(super) ds: Vec<f64>,
    pub(super) dz: Vec<f64>,
    pub(super) gdx: Vec<f64>,
    pub(super) gtdz: Option<Vec<f64>>,
}

/// The Newton system of one iterate: its scalings, `λ`, the factored normal matrix and the
/// residual right-hand sides `b_x = -(Px + q + Gᵀz)`, `b_z = -(Gx + s - h)`.
pub(super) struct NewtonSystem<'a> {
    st: &'a Structure,
    scalings: &'a [Scaling],
    lambda: &'a [f64],
    normal: &'a Factor<'a>,
    bx: Vec<f64>,
    bz: Vec<f64>,
    target: RefineTarget,
}

impl<'a> NewtonSystem<'a> {
    /// The system at an iterate with residuals `r_x`, `r_z`.
    pub(super) fn new(
        st: &'a Structure,
        scalings: &'a [Scaling],
        lambda: &'a [f64],
        normal: &'a Factor<'a>,
        rx: &[f64],
        rz: &[f64],
        target: RefineTarget,
    ) -> Self {
        Self {
            st,
            scalings,
            lambda,
            normal,
            bx: rx.iter().map(|v| -v).collect(),
            bz: rz.iter().map(|v| -v).collect(),
            target,
        }
    }

    /// `u ← W⁻² u`, block by block.
    fn w_inv2(&self, u: &mut [f64]) {
        for (k, b) in self.st.blocks.iter().enumerate() {
            self.scalings[k].inverse_squared(&mut u[b.range()]);
        }
    }

    /// One solve of `[P Gᵀ; G -W²] [dx; dz] = [e1; e2]` by `M dx = e1 + Gᵀ W⁻² e2`,
    /// `dz = W⁻²(G dx - e2)`: `(dx, dz, G dx)`.
    fn reduced(&self, e1: &[f64], e2: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut u = e2.to_vec();
        self.w_inv2(&mut u);
        let (dx, gdx) = self.normal.reduced(self.st, e1, &u);
        let mut dz: Vec<f64> = (0..e2.len()).map(|i| gdx[i] - e2[i]).collect();
        self.w_inv2(&mut dz);
        (dx, dz, gdx)
    }

    /// The Newton step for `λ ∘ (W⁻¹ds + W dz) = d`, with up to `rounds` solves in all on the
    /// whole system: the reduced solve alone loses the dual residual once `W⁻²` spans many
    /// orders of magnitude. A round that halves neither residual ends the refinement.
    pub(super) fn solve(&self, d: &[f64], rounds: usize) -> Direction {
        let st = self.st;
        let (n, m) = (st.n, st.m);
        let mut c = vec![0.0; m];
        let mut wc = vec![0.0; m];
        for (k, b) in st.blocks.iter().enumerate() {
            let r = b.range();
            jordan_divide(b, &self.lambda[r.clone()], &d[r.clone()], &mut c[r.clone()]);
            wc[r.clone()].copy_from_slice(&c[r.clone()]);
            match b {
                // `ds + H dz = r`: the right-hand side is r itself.
                Block::Exp { .. } => {}
                _ => self.scalings[k].apply(&mut wc[r], false),
            }
        }
        let (bx, bz) = (&self.bx, &self.bz);
        let r2: Vec<f64> = (0..m).map(|i| bz[i] - wc[i]).collect();
        let (mut dx, mut dz) = (vec![0.0; n], vec![0.0; m]);
        let (mut e1, mut e2) = (bx.clone(), r2.clone());
        // G dx, summed over the refinement steps.
        let mut gdx = vec![0.0; m];
        let scale = norm_inf(bx).max(norm_inf(&r2)).max(1e-300);
        // The last round's residuals (first block, whole system).
        let mut last = (f64::INFINITY, f64::INFINITY);
        let mut gtdz_final = None;
        for round in 0..rounds {
            let (cx, cz, gcx) = self.reduced(&e1, &e2);
            for j in 0..n {
                dx[j] += cx[j];
            }
            for i in 0..m {
                dz[i] += cz[i];
                gdx[i] += gcx[i];
            }
            gtdz_final = None;
            if round + 1 == rounds {
                break;
            }
            // Residuals of the whole system, for the next round.
            let pdx = st.p_times(&dx);
            let gtdz = st.gtz(&dz);
            let mut w2dz = dz.clone();
            for (k, b) in st.blocks.iter().enumerate() {
                self.scalings[k].squared(&mut w2dz[b.range()]);
            }
            e1 = (0..n).map(|j| bx[j] - pdx[j] - gtdz[j]).collect();
            e2 = (0..m).map(|i| r2[i] - gdx[i] + w2dz[i]).collect();
            gtdz_final = Some(gtdz);
            let now = (norm_inf(&e1), norm_inf(&e1).max(norm_inf(&e2)));
            if now.0 <= self.target.dual && now.1 <= self.target.whole * scale {
                break;
            }
            if now.0 > 0.5 * last.0 && now.1 > 0.5 * last.1 {
                break;
            }
            last = now;
        }
        let ds: Vec<f64> = (0..m).map(|i| bz[i] - gdx[i]).collect();
        Direction {
            dx,
            ds,
            dz,
            gdx,
            gtdz: gtdz_final,
        }
    }

    /// Mehrotra's pair of steps from `(s, z)` at `μ = gap / degree`: the affine predictor
    /// towards `μ = 0` sets `σ = (gap_a / gap)³`, and the corrector
    /// `d = -λ∘λ - (W⁻¹ds_a)∘(W dz_a) + σμe` (for an exponential cone `ds + H dz = -s - σμ∇f*(z)`)
    /// is the step. `centre_only` (a restart's first step) takes `σ = 1`. Returns the
    /// corrector's direction and its primal and dual step lengths, kept a little short of the
    /// cones' boundary so that the iterate stays interior.
    pub(super) fn predictor_corrector(
        &self,
        s: &[f64],
        z: &[f64],
        (mu, gap): (f64, f64),
        centre_only: bool,
        separable: bool,
        trace: bool,
    ) -> (Direction, f64, f64) {
        let st = self.st;
        let m = st.m;
        let lambda = self.lambda;
        let mut ll = vec![0.0; m];
        for b in &st.blocks {
            let r = b.range();
            jordan(b, &lambda[r.clone()], &lambda[r.clone()], &mut ll[r]);
        }
        let mut d_aff: Vec<f64> = ll.iter().map(|v| -v).collect();
        for b in &st.blocks {
            if let Block::Exp { .. } = b {
                // ds + H dz = -s: the affine direction towards μ = 0.
                for i in b.range() {
                    d_aff[i] = -s[i];
                }
            }
        }
        let Direction {
            ds: mut ds_a,
            dz: mut dz_a,
            ..
        } = self.solve(&d_aff, PREDICTOR_ROUNDS);
        let (alpha_pa, alpha_da) = step_length(st, s, z, &ds_a, &dz_a, 1.0, separable);
        let gap_a: f64 = (0..m)
            .map(|i| (s[i] + alpha_pa * ds_a[i]) * (z[i] + alpha_da * dz_a[i]))
            .sum();
        let sigma = if centre_only {
            1.0
        } else {
            (gap_a / gap).clamp(0.0, 1.0).powi(3)
        };
        let mut d = vec![0.0; m];
        for (k, b) in st.blocks.iter().enumerate() {
            let r = b.range();
            if let Scaling::Exp(e) = &self.scalings[k] {
                for (t, i) in r.enumerate() {
                    d[i] = -s[i] - sigma * mu * e.grad[t];
                }
                continue;
            }
            // (W⁻¹ds_a) ∘ (W dz_a), the affine directions scaled in place.
            self.scalings[k].apply(&mut ds_a[r.clone()], true);
            self.scalings[k].apply(&mut dz_a[r.clone()], false);
            jordan(b, &ds_a[r.clone()], &dz_a[r.clone()], &mut d[r.clone()]);
            for i in r.clone() {
                d[i] = -ll[i] - d[i];
            }
            d[r.start] += sigma * mu;
        }
        let direction = self.solve(&d, CORRECTOR_ROUNDS);
        let (alpha_p, alpha_d) =
            step_length(st, s, z, &direction.ds, &direction.dz, 0.99, separable);
        if trace {
            eprintln!(
                "    alpha_a {alpha_pa:.3e}/{alpha_da:.3e} sigma {sigma:.3e} alpha {alpha_p:.3e}/{alpha_d:.3e}"
            );
        }
        (direction, alpha_p, alpha_d)
    }
}

/// The steps to the boundary of the symmetric cones times `fraction`, at most 1: primal
/// `(x, s)` and dual `z` apart when `separable` (a linear objective and symmetric cones only:
/// the residuals `Gx + s - h` and `q + Gᵀz` then shrink independently, by `1 - α_p` and
/// `1 - α_d`), else one step, shortened until every exponential block stays interior.
pub(super) fn step_length(
    st: &Structure,
    s: &[f64],
    z: &[f64],
    ds: &[f64],
    dz: &[f64],
    fraction: f64,
    separable: bool,
) -> (f64, f64) {
    let (mut primal, mut dual) = (f64::INFINITY, f64::INFINITY);
    for b in &st.blocks {
        let r = b.range();
        primal = primal.min(max_step(b, &s[r.clone()], &ds[r.clone()]));
        dual = dual.min(max_step(b, &z[r.clone()], &dz[r]));
    }
    let (primal, dual) = ((fraction * primal).min(1.0), (fraction * dual).min(1.0));
    if separable {
        return (primal, dual);
    }
    let mut alpha = primal.min(dual);
    for b in &st.blocks {
        if let Block::Exp { .. } = b {
            let r = b.range();
            alpha =
                exponential::backtrack(&s[r.clone()], &ds[r.clone()], &z[r.clone()], &dz[r], alpha);
        }
    }
    (alpha, alpha)
}
