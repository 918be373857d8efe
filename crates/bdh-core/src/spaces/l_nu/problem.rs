//! The convex problem (22) of Lν: its variable layout, rows (L1 fit (23), `E_ν` (24), the bounds
//! (20) by second-order and exponential cones), right-hand side, and the maps from a solution
//! back to `Re l`, `ν` and the bounds' radii at the samples.

use super::chords::*;
use crate::Complex64;
use crate::conic::{Cone, ConicProblem, Triplets};
use crate::distortion::Bounds;
use crate::spaces::l_psi::log_modulus;
use crate::spaces::{Discretization, ReferenceSamples};

/// λ_ν of Eq. (22).
pub const LAMBDA_NU: f64 = 1.0;

/// The objective weight of each `t_i` (see the module text).
pub(super) const T_WEIGHT: f64 = 1e-9;

/// Column offsets of the variable blocks of (22).
pub(super) struct Layout {
    pub(super) l: usize,
    pub(super) nu: usize,
    pub(super) u: usize,
    pub(super) v: usize,
    pub(super) t: usize,
    pub(super) w: usize,
    pub(super) total: usize,
}

/// Blocks for `na` samples of A (the L1 fit), `nw` of them with the bounds (20) imposed (`t`,
/// `e`) and `ns` interior samples.
pub(super) fn layout(ml: usize, mn: usize, na: usize, nw: usize, ns: usize) -> Layout {
    let l = 0;
    let nu = ml;
    let u = nu + mn;
    let v = u + na;
    let t = v + na;
    let w = t + nw;
    Layout {
        l,
        nu,
        u,
        v,
        t,
        w,
        total: w + ns,
    }
}

/// What the problem (22) is posed on: the discretization, the reference at its samples, the
/// extracted argument θ at A and the bounds.
#[derive(Clone, Copy)]
pub(super) struct Data<'a> {
    pub(super) disc: &'a Discretization,
    pub(super) refs: &'a ReferenceSamples,
    pub(super) theta: &'a [f64],
    pub(super) bounds: &'a Bounds,
}

/// The problem (22) on the current samples.
pub fn problem(
    disc: &Discretization,
    refs: &ReferenceSamples,
    theta: &[f64],
    bounds: &Bounds,
) -> ConicProblem {
    let all: Vec<usize> = (0..disc.a.len()).collect();
    problem_on(
        Data {
            disc,
            refs,
            theta,
            bounds,
        },
        &all,
        None,
    )
}

/// The rows of (22) on `nw` bound samples: `4|A| + 2|W|` nonnegative (+ `CHORDS |W|` with
/// chords), `3|W|` SOC (t, ν), `3|S|` SOC (w, ν - ν_g), `3|W|` exponential (none with chords).
pub(super) struct Rows {
    pub(super) orthant: usize,
    pub(super) soc_a: usize,
    pub(super) soc_s: usize,
    pub(super) exp0: usize,
    pub(super) total: usize,
}

pub(super) fn rows(na: usize, nw: usize, ns: usize, chords: bool) -> Rows {
    let chord_rows = if chords { CHORDS * nw } else { 0 };
    let orthant = 4 * na + 2 * nw + chord_rows;
    let (soc_a, soc_s) = (orthant, orthant + 3 * nw);
    let exp0 = soc_s + 3 * ns;
    Rows {
        orthant,
        soc_a,
        soc_s,
        exp0,
        total: exp0 + if chords { 0 } else { 3 * nw },
    }
}

/// The first of sample `k`'s two bound rows (`t_k <= k`, `t_k + Re l_k <= ln Σ`).
pub(super) fn bound_row(na: usize, k: usize) -> usize {
    4 * na + 2 * k
}

/// The first row of sample `k`'s chords, with `nw` bound samples.
pub(super) fn chord_row(na: usize, nw: usize, k: usize) -> usize {
    4 * na + 2 * nw + CHORDS * k
}

/// The problem (22) with the bounds (20) imposed at the samples `set` of A (sorted); the L1 fit
/// `E_l` covers all of A.
pub(super) fn problem_on(d: Data, set: &[usize], centres: Option<&[f64]>) -> ConicProblem {
    build_on(d, set, centres).0
}

/// `h` of [`problem_on`], and with chords the coefficient of `t_i` in each chord row (`CHORDS`
/// per sample of `set`, in order): the chord through `(a, ρ(a))` with slope `s` reads
/// `t_i / s - Re l_i <= ρ(a) / s - a`.
pub(super) fn rhs_on(d: Data, set: &[usize], centres: Option<&[f64]>) -> (Vec<f64>, Vec<f64>) {
    let Data {
        disc,
        refs,
        theta,
        bounds,
    } = d;
    let s_idx = disc.interior_subsample();
    let (na, nw) = (disc.a.len(), set.len());
    let at = rows(na, nw, s_idx.len(), centres.is_some());
    let mut h = vec![0.0; at.total];
    crate::spaces::l1_fit_rhs(&mut h, 0, &log_modulus(&refs.gz_a), theta);
    let ln_big = bounds.big_sigma.ln();
    let mut coefficients = Vec::with_capacity(if centres.is_some() { CHORDS * nw } else { 0 });
    for k in 0..nw {
        let r = bound_row(na, k);
        h[r] = bounds.k;
        h[r + 1] = ln_big;
        if let Some(c) = centres {
            for (n, (a, room, slope)) in chords(c[k], bounds).into_iter().enumerate() {
                h[chord_row(na, nw, k) + n] = room / slope - a;
                coefficients.push(1.0 / slope);
            }
        } else {
            let x = at.exp0 + 3 * k;
            h[x] = bounds.sigma.ln();
            h[x + 1] = 1.0;
            h[x + 2] = 1.0;
        }
    }
    for (k, &b) in s_idx.iter().enumerate() {
        let nu_g = reference_nu(refs.gz_b[b], refs.conj_gzbar_b[b]);
        let s = at.soc_s + 3 * k;
        h[s + 1] = -nu_g.re;
        h[s + 2] = -nu_g.im;
    }
    (h, coefficients)
}

/// The target of `E_ν` (24) at an interior sample: the reference's second complex dilatation
/// `ν_g = conj(g_z̄) / g_z`, scaled back onto the unit circle where `|ν_g| > 1` (there g reverses
/// orientation, and every map of Lν has `|ν| <= k < 1`, so only the direction is meaningful) and
/// 0 where `g_z = 0` (ν_g is undefined there).
pub fn reference_nu(gz: Complex64, conj_gzbar: Complex64) -> Complex64 {
    if gz.norm() == 0.0 {
        return Complex64::new(0.0, 0.0);
    }
    let nu = conj_gzbar / gz;
    if nu.norm() > 1.0 { nu / nu.norm() } else { nu }
}

/// [`problem_on`] and the indices (into `G`'s entries) of the chords' coefficients of `t_i`.
pub(super) fn build_on(
    d: Data,
    set: &[usize],
    centres: Option<&[f64]>,
) -> (ConicProblem, Vec<usize>) {
    let disc = d.disc;
    let lb = disc.l_basis();
    let (nb, s_re, s_im) = disc.nu_basis();
    let s_idx = disc.interior_subsample();
    let (na, nw, ns) = (disc.a.len(), set.len(), s_idx.len());
    let lay = layout(lb.dim(), nb.dim(), na, nw, ns);

    let mut q = vec![0.0; lay.total];
    for v in &mut q[lay.u..lay.u + 2 * na] {
        *v = 1.0;
    }
    debug_assert_eq!(
        disc.interior_weights().len(),
        ns,
        "a weight per interior sample"
    );
    for (v, &weight) in q[lay.w..].iter_mut().zip(disc.interior_weights()) {
        *v = LAMBDA_NU * weight;
    }
    for v in &mut q[lay.t..lay.w] {
        *v = T_WEIGHT;
    }
    let at = rows(na, nw, ns, centres.is_some());
    let (h, coefficients) = rhs_on(d, set, centres);
    let mut g = Triplets::new(at.total, lay.total);
    let (ml, mn) = (lb.dim(), nb.dim());
    g.entries.reserve(
        4 * na * (ml + 1) + nw * (3 + ml + 2 * mn + (CHORDS + 1) * (ml + 1)) + ns * (1 + 2 * mn),
    );
    let mut editable = Vec::with_capacity(coefficients.len());
    crate::spaces::push_l1_fit_rows(&mut g, 0, (lay.l, lay.u, lay.v), lb, na);
    for (k, &i) in set.iter().enumerate() {
        let r = bound_row(na, k);
        // t_i <= k
        g.push(r, lay.t + k, 1.0);
        // t_i + Re l_i <= ln Σ
        g.push(r + 1, lay.t + k, 1.0);
        for j in 0..lb.dim() {
            g.push(r + 1, lay.l + j, lb.re[(i, j)]);
        }
        // (t_i, Re ν_i, Im ν_i) ∈ Q³
        let s = at.soc_a + 3 * k;
        g.push(s, lay.t + k, -1.0);
        for j in 0..nb.dim() {
            g.push(s + 1, lay.nu + j, -nb.re[(i, j)]);
            g.push(s + 2, lay.nu + j, -nb.im[(i, j)]);
        }
        if centres.is_some() {
            // t_i <= the chords of 1 - σ e^{-Re l_i} around c_k: below the curve, so the σ
            // bound holds wherever they do. Each as t_i / slope - Re l_i <= ..., so that its
            // dense part is exactly -Re l_i's and joins the sample's other rows in one vector.
            for n in 0..CHORDS {
                let r = chord_row(na, nw, k) + n;
                editable.push(g.entries.len());
                g.push(r, lay.t + k, coefficients[CHORDS * k + n]);
                for j in 0..lb.dim() {
                    g.push(r, lay.l + j, -lb.re[(i, j)]);
                }
            }
            continue;
        }
        // (ln σ - Re l_i, 1, 1 - t_i) ∈ K_exp: σ e^{-Re l_i} <= 1 - t_i
        let x = at.exp0 + 3 * k;
        for j in 0..lb.dim() {
            g.push(x, lay.l + j, lb.re[(i, j)]);
        }
        g.push(x + 2, lay.t + k, 1.0);
    }
    for k in 0..ns {
        let s = at.soc_s + 3 * k;
        g.push(s, lay.w + k, -1.0);
        for j in 0..nb.dim() {
            g.push(s + 1, lay.nu + j, -s_re[(k, j)]);
            g.push(s + 2, lay.nu + j, -s_im[(k, j)]);
        }
    }
    let mut cones = vec![Cone::Nonnegative(at.orthant)];
    cones.extend(std::iter::repeat_n(Cone::SecondOrder(3), nw + ns));
    if centres.is_none() {
        cones.extend(std::iter::repeat_n(Cone::Exponential, nw));
    }
    let problem = ConicProblem {
        p: Triplets::new(lay.total, lay.total),
        q,
        g,
        h,
        cones,
    };
    (problem, editable)
}

pub(super) fn lb_dim(disc: &Discretization) -> usize {
    disc.l_basis().dim()
}

/// `ν_j` from a solution `x` of [`problem`].
pub fn nu_coefficients(disc: &Discretization, x: &[f64]) -> Vec<num_complex::Complex64> {
    let (nb, _, _) = disc.nu_basis();
    nb.coefficients(&x[lb_dim(disc)..lb_dim(disc) + nb.dim()])
}

/// `Re l` and `|ν|` at every sample of A for the variables `x` (products with the bases'
/// columns, not row by row).
pub(super) fn re_l_and_abs_nu(
    disc: &Discretization,
    x: &[f64],
) -> (nalgebra::DVector<f64>, Vec<f64>) {
    let lb = disc.l_basis();
    let (nb, _, _) = disc.nu_basis();
    let (ml, mn) = (lb.dim(), nb.dim());
    let xl = nalgebra::DVector::from_column_slice(&x[..ml]);
    let xn = nalgebra::DVector::from_column_slice(&x[ml..ml + mn]);
    let (nu_re, nu_im) = (&nb.re * &xn, &nb.im * &xn);
    let abs_nu = nu_re
        .iter()
        .zip(nu_im.iter())
        .map(|(a, b)| a.hypot(*b))
        .collect();
    (&lb.re * &xl, abs_nu)
}

/// `|ν(p_i)|` and the radius `min(k, ln Σ - Re l(p_i), 1 - σ e^{-Re l(p_i)})` the bounds (20)
/// allow it at every sample of A, for a solution `x` (only its ξ_l, ξ_ν are read).
pub(super) fn nu_and_radius(
    disc: &Discretization,
    x: &[f64],
    bounds: &Bounds,
) -> (Vec<f64>, Vec<f64>) {
    let (re_l, abs_nu) = re_l_and_abs_nu(disc, x);
    let ln_big = bounds.big_sigma.ln();
    let radius = re_l
        .iter()
        .map(|&l| {
            bounds
                .k
                .min(ln_big - l)
                .min(1.0 - bounds.sigma * (-l).exp())
        })
        .collect();
    (abs_nu, radius)
}
