//! Projection via the logarithmic space Lν (Section 6.1, Algorithm 2).
//!
//! Variables: `l = Σ C_j l_j = log f_z` and the second complex dilatation
//! `ν = Σ C_j ν_j = conj(f_z̄) / f_z`, each on an orthonormal value basis. The convex problem (22):
//! `min E_l + λ_ν E_ν` with `E_l` the L1 energy (23) against `ln|g_z|` and the extracted
//! argument `θ`, and `E_ν = Σ |ν - ν_g|` (24) (ν_g clipped to the unit disk, [`reference_nu`]),
//! subject at every `p_i ∈ A` to (20):
//! `|ν| <= k`, `|ν| <= ln Σ - Re l` (the convexification (19) of the Σ bound), and
//! `σ e^{-Re l} + |ν| <= 1`. With `t_i >= |ν(p_i)|`: `t_i <= k`, `t_i + Re l(p_i) <= ln Σ`, and
//! the last is the exponential cone `(ln σ - Re l(p_i), 1, 1 - t_i) ∈ K_exp` (i.e.
//! `σ e^{-Re l} <= 1 - t_i`). Each `t_i` carries the objective weight `1e-9`, which pins it to
//! `|ν(p_i)|` where no bound is active: without it `t_i` ranges over an interval there, and the
//! interior-point end game crawls towards that interval's centre.
//!
//! Chords: a drag knows where `Re l(p_i)` was, the last value `c_i` a solve found at each sample.
//! Where every sample of the working set has one, the exponential cone is replaced by six chords
//! of `1 - σ e^{-x}` with nodes `ln σ`, `c_i ∓ 4w`, `c_i ∓ w`, `c_i`, `ln Σ` (`w = 1e-3`):
//! `t_i <=` each chord. The chords lie below the concave curve, so their solution meets the σ
//! bound exactly as the cone does, and the problem is an SOCP, which restarts. Where the chords
//! cost more than `1e-7` of the objective to first order (the binding chords' duals times their
//! distances below the curve, `chord_loss`), they are centred again at the new values and the
//! problem solved again; after three tries the cones are used. A projection whose last solve
//! was on the cones solves the chord problem once more, on the set the next drag will start
//! from, for its restart point alone (`leave_chord_restart`). The chord problem is kept between
//! drags as a [`crate::conic::EditableProblem`]: a drag on the same set rewrites only its
//! right-hand side and the chords' coefficients of `t_i` (`edit_chords`).
//!
//! `E_ν` is taken over a farthest-point subsample S of B, three samples per real degree of
//! freedom of ν and at most 500 (`INTERIOR_PER_DOF`, `INTERIOR_SUBSAMPLE_MAX`), each weighted by
//! the number of samples of B in its Voronoi cell, so that the energy keeps its scale and each
//! part of the domain its share. The experiments behind these choices are in docs/tuning.md.
//!
//! Then `f_z = e^{l}`, `conj(f_z̄) = ν e^{l}`; Φ and Ψ by Gauss-Legendre integration along the
//! spanning tree with `Φ(z0) = g(z0)`, `Ψ(z0) = 0`.

use super::{
    Discretization, Projection, ReferenceSamples, ReferenceZeros, SolveRecord, Solved, Space,
    project_with_resampling,
};
use crate::Complex64;
use crate::argument::ArgumentExtraction;
use crate::conic::{
    Cone, ConicProblem, ConicSolver, EditableProblem, Prepared, SolveStatus, Triplets,
};
use crate::distortion::Bounds;
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap};
use crate::reference::ReferenceMap;
use crate::spaces::l_psi::log_modulus;
use crate::spaces::working_set::WarmStart;

/// λ_ν of Eq. (22).
pub const LAMBDA_NU: f64 = 1.0;

/// The objective weight of each `t_i` (see the module text).
const T_WEIGHT: f64 = 1e-9;

/// Column offsets of the variable blocks of (22).
struct Layout {
    l: usize,
    nu: usize,
    u: usize,
    v: usize,
    t: usize,
    w: usize,
    total: usize,
}

/// Blocks for `na` samples of A (the L1 fit), `nw` of them with the bounds (20) imposed (`t`,
/// `e`) and `ns` interior samples.
fn layout(ml: usize, mn: usize, na: usize, nw: usize, ns: usize) -> Layout {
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
struct Data<'a> {
    disc: &'a Discretization,
    refs: &'a ReferenceSamples,
    theta: &'a [f64],
    bounds: &'a Bounds,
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
struct Rows {
    orthant: usize,
    soc_a: usize,
    soc_s: usize,
    exp0: usize,
    total: usize,
}

fn rows(na: usize, nw: usize, ns: usize, chords: bool) -> Rows {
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
fn bound_row(na: usize, k: usize) -> usize {
    4 * na + 2 * k
}

/// The first row of sample `k`'s chords, with `nw` bound samples.
fn chord_row(na: usize, nw: usize, k: usize) -> usize {
    4 * na + 2 * nw + CHORDS * k
}

/// The problem (22) with the bounds (20) imposed at the samples `set` of A (sorted); the L1 fit
/// `E_l` covers all of A.
fn problem_on(d: Data, set: &[usize], centres: Option<&[f64]>) -> ConicProblem {
    build_on(d, set, centres).0
}

/// [`problem_on`] with chords, kept for the drags that follow: its editable entries are the
/// chords' coefficients of `t_i` (see [`edit_chords`]).
fn chord_problem_on(d: Data, set: &[usize], centres: &[f64]) -> EditableProblem {
    let (problem, editable) = build_on(d, set, Some(centres));
    EditableProblem::new(problem, editable)
}

/// `kept` (a [`chord_problem_on`] on `set`) made the chord problem of new data: only `h` and the
/// chords' coefficients depend on the reference, the bounds and the centres.
fn edit_chords(kept: &mut EditableProblem, d: Data, set: &[usize], centres: &[f64]) {
    let (h, coefficients) = rhs_on(d, set, Some(centres));
    kept.h_mut().copy_from_slice(&h);
    for (w, v) in coefficients.into_iter().enumerate() {
        kept.set_entry(w, v);
    }
}

/// Lν's chord problem as kept between drags, with what it was built on: the working set and
/// the discretization's log-space bases (`LogSpaceBases::id`; besides the set, the problem's
/// fixed part depends only on them, |A|, |S| and |B|, which change only with them).
struct KeptChords {
    set: Vec<usize>,
    bases: u64,
    problem: EditableProblem,
}

/// The chord problem on `set` for the centres `c`: the kept one (taken from `kept`, which
/// clones of the discretization share, so that none copies it) edited where it is of the same
/// set and bases, else a new one. Editing rewrites all that depends on the data, so
/// whichever clone left it, the result is this problem ([`edit_chords`]). Put it back with
/// [`Prepared::put`] after the solve.
fn chord_problem(kept: &Prepared, d: Data, set: &[usize], c: &[f64]) -> Box<KeptChords> {
    let bases = d.disc.log_bases.id;
    match kept.take().and_then(|b| b.downcast::<KeptChords>().ok()) {
        Some(mut k) if k.set == set && k.bases == bases => {
            edit_chords(&mut k.problem, d, set, c);
            k
        }
        _ => Box::new(KeptChords {
            set: set.to_vec(),
            bases,
            problem: chord_problem_on(d, set, c),
        }),
    }
}

/// `h` of [`problem_on`], and with chords the coefficient of `t_i` in each chord row (`CHORDS`
/// per sample of `set`, in order): the chord through `(a, ρ(a))` with slope `s` reads
/// `t_i / s - Re l_i <= ρ(a) / s - a`.
fn rhs_on(d: Data, set: &[usize], centres: Option<&[f64]>) -> (Vec<f64>, Vec<f64>) {
    let Data {
        disc,
        refs,
        theta,
        bounds,
    } = d;
    let s_idx = &disc.interior_subsample;
    let (na, nw) = (disc.a.len(), set.len());
    let at = rows(na, nw, s_idx.len(), centres.is_some());
    let mut h = vec![0.0; at.total];
    super::l1_fit_rhs(&mut h, 0, &log_modulus(&refs.gz_a), theta);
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
fn build_on(d: Data, set: &[usize], centres: Option<&[f64]>) -> (ConicProblem, Vec<usize>) {
    let disc = d.disc;
    let lb = disc.l_basis();
    let (nb, s_re, s_im) = disc.nu_basis();
    let s_idx = &disc.interior_subsample;
    let (na, nw, ns) = (disc.a.len(), set.len(), s_idx.len());
    let lay = layout(lb.dim(), nb.dim(), na, nw, ns);

    let mut q = vec![0.0; lay.total];
    for v in &mut q[lay.u..lay.u + 2 * na] {
        *v = 1.0;
    }
    debug_assert_eq!(
        disc.interior_weights.len(),
        ns,
        "a weight per interior sample"
    );
    for (v, &weight) in q[lay.w..].iter_mut().zip(&disc.interior_weights) {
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
    super::push_l1_fit_rows(&mut g, 0, (lay.l, lay.u, lay.v), lb, na);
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

/// Chords per sample in place of the exponential cone, and the half-width of the window around
/// the centre inside which the chords are within `CHORD_HALF_WIDTH²/2 · σe^{-Re l}` of the curve.
const CHORDS: usize = 6;
/// Chord problems tried before the exponential cones, and the largest first-order cost of the
/// chords relative to the objective that a solution keeps (see [`chord_loss`]). 1e-7 is ten
/// times the interior-point method's default relative gap (and a tenth of its interactive one,
/// `Ipm::interactive`): a second round below it re-solves for no more than the first round's
/// own inaccuracy.
const CHORD_ROUNDS: usize = 3;
const CHORD_LOSS: f64 = 1e-7;
const CHORD_HALF_WIDTH: f64 = 1e-3;

/// `1 - σ e^{-x}`: how much room the σ bound leaves `|ν|` at `Re l = x`.
fn sigma_room(x: f64, bounds: &Bounds) -> f64 {
    1.0 - bounds.sigma * (-x).exp()
}

/// The chords at a sample, each as `(a, 1 - σe^{-a}, slope)` (the line through its left node
/// `a`): nodes `ln σ`, `c ∓ 4w`, `c ∓ w`, `c`, `ln Σ` (w the half-width), kept strictly inside
/// `[ln σ, ln Σ]` and increasing (`Re l` lies there wherever the bounds hold: `t + Re l <= ln Σ`
/// and `t <= 1 - σe^{-Re l}` with `t >= 0`).
fn chords(c: f64, bounds: &Bounds) -> [(f64, f64, f64); CHORDS] {
    let (lo, hi) = (bounds.sigma.ln(), bounds.big_sigma.ln());
    let w = CHORD_HALF_WIDTH;
    let gap = (hi - lo) * 1e-6;
    let mut nodes = [lo, c - 4.0 * w, c - w, c, c + w, c + 4.0 * w, hi];
    for k in 1..CHORDS {
        nodes[k] = nodes[k]
            .max(nodes[k - 1] + gap)
            .min(hi - (CHORDS - k) as f64 * gap);
    }
    std::array::from_fn(|k| {
        let (a, b) = (nodes[k], nodes[k + 1]);
        let (ra, rb) = (sigma_room(a, bounds), sigma_room(b, bounds));
        // Nodes that rounding (or σ = Σ) merged give the tangent at `a`: above the concave
        // curve, so it does not cut into the chords' region.
        let slope = if b - a > 1e-9 * (1.0 + a.abs()) {
            (rb - ra) / (b - a)
        } else {
            bounds.sigma * (-a).exp()
        };
        (a, ra, slope)
    })
}

/// The first-order cost of the chords against the exact σ bound at a solution of a chord
/// problem: `Σ_r z_r (ρ(x_k) - ℓ_r(x_k)) / slope_r` over the chord rows `r` that bind
/// (`t_k` within 1e-7 of the chord), with `ρ(x) = 1 - σe^{-x}` the curve, `ℓ_r` the chord,
/// `x_k = Re l(p_k)` and `z_r` the row's dual; `t0` is the column of `t_1`. Row `r` reads
/// `(t_k - ℓ_r(x_k)) / slope_r <= 0`, so raising the chord to the curve at `x_k` loosens it by
/// `(ρ - ℓ_r) / slope_r` and lowers the optimum by about `z_r` times that: what the cones would
/// gain over the chords.
fn chord_loss(
    sol: &crate::conic::ConicSolution,
    centres: &[f64],
    re_l: &[f64],
    t0: usize,
    na: usize,
    bounds: &Bounds,
) -> f64 {
    let nw = re_l.len();
    let mut loss = 0.0;
    for k in 0..nw {
        let (x, t) = (re_l[k], sol.x[t0 + k]);
        for (n, (a, room, slope)) in chords(centres[k], bounds).into_iter().enumerate() {
            let chord = room + slope * (x - a);
            if t >= chord - 1e-7 {
                let z = sol.z[chord_row(na, nw, k) + n].max(0.0);
                loss += z * (sigma_room(x, bounds) - chord).max(0.0) / slope;
            }
        }
    }
    loss
}

/// A set more than this many times its restart point's is solved from the default start
/// instead of [`grown_start`]: a point extended to that many new samples is far from its
/// problem, and a cold start is faster (docs/tuning.md).
const GROWN_START_MAX: f64 = 1.5;

/// A start for the chord problem on `set`, a working set grown from `old` (a strict subset), from
/// `p`, a point of the chord problem on `old` (its restart point): the shared variables and rows
/// as they were, each added sample's `t` just above `|ν|` there and its rows' slacks `h - G x`
/// (at least `√μ`, so that the point is interior; its residual is the constraint's violation),
/// their multipliers `μ / s` (`μ s⁻¹` on the second-order cone): centred at the point's `μ`.
/// `None` when `old` is not a strict subset of `set`, `set` is more than [`GROWN_START_MAX`]
/// times as large or `p` is not of its problem. Used where
/// a working set grows within a projection, and at a drag's first solve when the carried
/// restart point's set is a strict subset of the drag's (the set of the samples with a centre,
/// when the restart's does not cover the initial set). Without it, the solve after a working
/// set grew started from the default point (at cage 150 of the bench bend: 30 iterations after
/// the 12 of the solve that found the new samples).
fn grown_start(
    d: Data,
    old: &[usize],
    set: &[usize],
    p: &crate::conic::StartPoint,
    centres: &[f64],
) -> Option<crate::conic::StartPoint> {
    let disc = d.disc;
    let (lb, (nb, _, _)) = (disc.l_basis(), disc.nu_basis());
    let (na, ns, ml, mn) = (
        disc.a.len(),
        disc.interior_subsample.len(),
        lb.dim(),
        nb.dim(),
    );
    let (nw0, nw) = (old.len(), set.len());
    let (lay0, lay) = (layout(ml, mn, na, nw0, ns), layout(ml, mn, na, nw, ns));
    let (rows0, rows1) = (rows(na, nw0, ns, true), rows(na, nw, ns, true));
    if nw0 >= nw || p.x.len() != lay0.total || p.s.len() != rows0.total || p.z.len() != p.s.len() {
        return None;
    }
    if nw as f64 > GROWN_START_MAX * nw0 as f64 {
        return None;
    }
    // Each sample of `set`, its position in `old` (both sorted).
    let mut at_old = Vec::with_capacity(nw);
    let mut k0 = 0;
    for &i in set {
        if k0 < nw0 && old[k0] == i {
            at_old.push(Some(k0));
            k0 += 1;
        } else {
            at_old.push(None);
        }
    }
    if k0 < nw0 {
        return None;
    }
    let mu = p.s.iter().zip(&p.z).map(|(a, b)| a * b).sum::<f64>() / p.s.len() as f64;
    let floor = mu.max(1e-300).sqrt();
    let mut x = vec![0.0; lay.total];
    x[..lay.t].copy_from_slice(&p.x[..lay0.t]);
    x[lay.w..].copy_from_slice(&p.x[lay0.w..]);
    let (mut s, mut z) = (vec![0.0; rows1.total], vec![0.0; rows1.total]);
    // The L1 fit's rows and E_ν's cones are the same on both sets.
    s[..4 * na].copy_from_slice(&p.s[..4 * na]);
    z[..4 * na].copy_from_slice(&p.z[..4 * na]);
    s[rows1.soc_s..].copy_from_slice(&p.s[rows0.soc_s..]);
    z[rows1.soc_s..].copy_from_slice(&p.z[rows0.soc_s..]);
    let ln_big = d.bounds.big_sigma.ln();
    for (k, &i) in set.iter().enumerate() {
        let (b, ch, so) = (bound_row(na, k), chord_row(na, nw, k), rows1.soc_a + 3 * k);
        if let Some(k0) = at_old[k] {
            x[lay.t + k] = p.x[lay0.t + k0];
            let (b0, ch0, so0) = (
                bound_row(na, k0),
                chord_row(na, nw0, k0),
                rows0.soc_a + 3 * k0,
            );
            for (to, from, len) in [(b, b0, 2), (ch, ch0, CHORDS), (so, so0, 3)] {
                s[to..to + len].copy_from_slice(&p.s[from..from + len]);
                z[to..to + len].copy_from_slice(&p.z[from..from + len]);
            }
            continue;
        }
        let re_l: f64 = (0..ml).map(|j| lb.re[(i, j)] * x[lay.l + j]).sum();
        let nu_re: f64 = (0..mn).map(|j| nb.re[(i, j)] * x[lay.nu + j]).sum();
        let nu_im: f64 = (0..mn).map(|j| nb.im[(i, j)] * x[lay.nu + j]).sum();
        let t = nu_re.hypot(nu_im) + floor;
        x[lay.t + k] = t;
        // (t, ν) ∈ Q³, with z = μ s⁻¹ = μ (s₀, -s₁, -s₂) / (s₀² - s₁² - s₂²).
        let cone = [t, nu_re, nu_im];
        // t² - |ν|² with t = |ν| + √μ, without cancellation.
        let det = floor * (2.0 * nu_re.hypot(nu_im) + floor);
        for (n, v) in cone.iter().enumerate() {
            s[so + n] = *v;
            z[so + n] = mu * if n == 0 { *v } else { -*v } / det;
        }
        // t <= k, t + Re l <= ln Σ, and t below each chord: the slacks, floored.
        let mut slacks = vec![d.bounds.k - t, ln_big - t - re_l];
        for (a, room, slope) in chords(centres[k], d.bounds) {
            slacks.push((room + slope * (re_l - a) - t) / slope);
        }
        for (r, v) in (b..b + 2).chain(ch..ch + CHORDS).zip(slacks) {
            s[r] = v.max(floor);
            z[r] = mu / s[r];
        }
    }
    Some(crate::conic::StartPoint { x, s, z })
}

/// The centres (`known`: per sample of A, NaN where none) of the samples of `set`, if every one
/// has one.
fn known_centres(known: &[f64], set: &[usize]) -> Option<Vec<f64>> {
    set.iter()
        .map(|&i| known.get(i).copied().filter(|v| v.is_finite()))
        .collect()
}

/// `known` with the values `x` at `set`.
fn remember_centres(known: &mut Vec<f64>, set: &[usize], x: &[f64], na: usize) {
    known.resize(na, f64::NAN);
    for (&i, &v) in set.iter().zip(x) {
        known[i] = v;
    }
}

fn lb_dim(disc: &Discretization) -> usize {
    disc.l_basis().dim()
}

/// `ν_j` from a solution `x` of [`problem`].
pub fn nu_coefficients(disc: &Discretization, x: &[f64]) -> Vec<num_complex::Complex64> {
    let (nb, _, _) = disc.nu_basis();
    nb.coefficients(&x[lb_dim(disc)..lb_dim(disc) + nb.dim()])
}

/// `|ν(p_i)|` and the radius `min(k, ln Σ - Re l(p_i), 1 - σ e^{-Re l(p_i)})` the bounds (20)
/// allow it at every sample of A, for a solution `x` (only its ξ_l, ξ_ν are read).
/// `Re l` and `|ν|` at every sample of A for the variables `x` (products with the bases'
/// columns, not row by row).
fn re_l_and_abs_nu(disc: &Discretization, x: &[f64]) -> (nalgebra::DVector<f64>, Vec<f64>) {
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

fn nu_and_radius(disc: &Discretization, x: &[f64], bounds: &Bounds) -> (Vec<f64>, Vec<f64>) {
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

/// The initial working set of a solve: the samples where `|g_z|` comes within 10% of σ or Σ and
/// those where the bounds were active, replaced by the carried restart point's set where that
/// covers them (the drag restarts), else by the samples with a centre where those cover them
/// and are not too many more (the chords apply: [`super::working_set::adopt_set`]).
fn initial_set(
    refs: &ReferenceSamples,
    bounds: &Bounds,
    hint: &super::working_set::Carried,
    na: usize,
) -> Vec<bool> {
    let mut start = vec![false; na];
    for (i, gz) in refs.gz_a.iter().enumerate() {
        let r = gz.norm();
        start[i] = r < 1.1 * bounds.sigma || r > bounds.big_sigma / 1.1;
    }
    for &i in hint.active.iter() {
        if i < na {
            start[i] = true;
        }
    }
    let with_centre: Vec<usize> = (0..hint.centres.len().min(na))
        .filter(|&i| hint.centres[i].is_finite())
        .collect();
    let restart_set = hint.restart.as_ref().map(|(set, _)| set.as_slice());
    if !super::working_set::adopt_restart_set(&mut start, restart_set) && !with_centre.is_empty() {
        super::working_set::adopt_set(&mut start, Some(&with_centre));
    }
    start
}

/// The problem (22) on a working set of A (see [`super::working_set`]): the bounds (20) at the
/// samples where they may be active, checked at the rest; with none imposed the problem has no
/// exponential cone and the interior-point back end solves it alone. Starts from
/// [`initial_set`]; updates `hint`.
fn solve_problem(
    disc: &Discretization,
    refs: &ReferenceSamples,
    theta: &[f64],
    bounds: &Bounds,
    hint: &mut super::working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Vec<f64>, SolveStatus> {
    let data = Data {
        disc,
        refs,
        theta,
        bounds,
    };
    let na = disc.a.len();
    let start = initial_set(refs, bounds, hint, na);
    let (restart, centres, prepared, kept) = (
        &mut hint.restart,
        &mut hint.centres,
        &hint.prepared,
        &hint.kept,
    );
    let lb = disc.l_basis();
    let ml = lb.dim();
    let re_l_at = |x: &[f64], set: &[usize]| -> Vec<f64> {
        let all = &lb.re * nalgebra::DVector::from_column_slice(&x[..ml]);
        set.iter().map(|&i| all[i]).collect()
    };
    let solved = super::working_set::solve_on_working_set(
        na,
        start,
        |set| {
            // With a centre for every sample of the set (the last value of Re l there, from
            // this projection or the last): chords instead of exponential cones, re-centred
            // until what they cost against the curve is negligible.
            let mut current = known_centres(centres, set);
            // A re-centred round starts from the last round's iterate near relative gap 1e-4
            // (its problem differs only in the chords' offsets and slopes).
            let mut round_start: Option<crate::conic::StartPoint> = None;
            for _ in 0..CHORD_ROUNDS {
                let Some(c) = current.take() else { break };
                let prob = chord_problem(kept, data, set, &c);
                // From the last round's point; else, where the set is a strict superset of the
                // carried restart point's (it grew within this projection, or a drag took the
                // samples with a centre), from that point extended to the added samples (this
                // solve's restart point then carries on); else from the carried restart point.
                let from = round_start.take().map(|p| (p, false)).or_else(|| {
                    restart
                        .as_ref()
                        .and_then(|(old, p)| grown_start(data, old, set, p, &c))
                        .map(|p| (p, true))
                });
                let sol = match from {
                    Some((p, grown)) => {
                        let sol = super::timed_solve_from(
                            "lnu_chords",
                            solver,
                            &prob.problem,
                            Some(&p),
                            Some(prepared),
                            records,
                        );
                        if let Some(r) = sol.restart.as_ref().filter(|_| grown) {
                            *restart = Some((set.to_vec(), r.clone()));
                        }
                        sol
                    }
                    None => super::working_set::solve_restarted(
                        "lnu_chords",
                        solver,
                        &prob.problem,
                        set,
                        restart,
                        prepared,
                        records,
                    ),
                };
                kept.put(prob);
                round_start = sol.restart.clone();
                if !sol.status.is_usable() {
                    break;
                }
                let lay = layout(ml, disc.nu_basis().0.dim(), na, set.len(), 0);
                let x_now = re_l_at(&sol.x, set);
                // What the chords cost against the curve, to first order (`CHORD_LOSS`).
                let loss = chord_loss(&sol, &c, &x_now, lay.t, na, bounds);
                remember_centres(centres, set, &x_now, na);
                if loss <= CHORD_LOSS * sol.objective.abs().max(1.0) {
                    return Ok(sol.x);
                }
                current = Some(x_now);
            }
            let prob = problem_on(data, set, None);
            let sol = super::working_set::solve_restarted(
                "lnu_socp", solver, &prob, set, restart, prepared, records,
            );
            if !sol.status.is_usable() {
                return Err(sol.status);
            }
            remember_centres(centres, set, &re_l_at(&sol.x, set), na);
            Ok(sol.x)
        },
        |x, set| {
            let (abs_nu, radius) = nu_and_radius(disc, x, bounds);
            super::working_set::violations(&abs_nu, &radius, set, bounds.sigma)
        },
    )?;
    let (abs_nu, radius) = nu_and_radius(disc, &solved.value, bounds);
    hint.active = super::working_set::active(&abs_nu, &radius, &solved.working_set);
    hint.set = solved.working_set.clone();
    Ok(solved.value)
}

/// After a projection whose last solve was on the exponential cones (one from nothing, or a
/// drag whose working set took samples without a centre), the chord problem on the working set
/// the next drag starts from, around the solution, solved from the default start for its
/// restart point alone: the next drag then restarts from it instead of solving its chord
/// problem from the default start. The projection's map stays the cones'. Nothing to do where
/// the carried restart point is already one of the chord problem on that set or a sample of it
/// has no centre.
fn leave_chord_restart(
    d: Data,
    hint: &mut super::working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) {
    let (na, ns) = (d.disc.a.len(), d.disc.interior_subsample.len());
    let marks = initial_set(d.refs, d.bounds, hint, na);
    let set: Vec<usize> = (0..na).filter(|&i| marks[i]).collect();
    let set = set.as_slice();
    let chord_rows = rows(na, set.len(), ns, true).total;
    let has = hint
        .restart
        .as_ref()
        .is_some_and(|(s, p)| s.as_slice() == set && p.s.len() == chord_rows);
    let Some(c) = known_centres(&hint.centres, set).filter(|_| !has) else {
        return;
    };
    let prob = chord_problem(&hint.kept, d, set, &c);
    super::working_set::solve_restarted(
        "lnu_chords_restart",
        solver,
        &prob.problem,
        set,
        &mut hint.restart,
        &hint.prepared,
        records,
    );
    hint.kept.put(prob);
}

fn solve_once(
    disc: &Discretization,
    refs: &ReferenceSamples,
    arg: &ArgumentExtraction,
    bounds: &Bounds,
    warm: &mut WarmStart,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Solved, SolveStatus> {
    let x = solve_problem(
        disc,
        refs,
        &arg.theta,
        bounds,
        &mut warm.nu_active,
        solver,
        records,
    )?;
    let lb = disc.l_basis();
    let (nb, _, _) = disc.nu_basis();
    let (ml, mn) = (lb.dim(), nb.dim());
    let l = lb.coefficients(&x[..ml]);
    let nu = nb.coefficients(&x[ml..ml + mn]);
    // How often the convexified Σ bound (19) is active: |ν| = ln Σ - Re l up to 1e-6.
    let ln_big = bounds.big_sigma.ln();
    let (re_l, abs_nu) = re_l_and_abs_nu(disc, &x);
    let active = re_l
        .iter()
        .zip(&abs_nu)
        .filter(|&(l, a)| *a >= ln_big - l - 1e-6)
        .count();
    Ok(Solved {
        map: LogHarmonicMap {
            cage: disc.cage.vertices().to_vec(),
            l,
            anti: Antiholomorphic::Nu(nu),
        },
        phi_vertex: disc.tree.root,
        phi_value: refs.g_anchor,
        diagnostics: super::Diagnostics {
            zeros: arg.zeros.clone(),
            winding: Some(arg.winding),
            winding_at_samples: Some(arg.winding_at_samples),
            argument_adjusted: arg.adjusted,
            sigma_max_active: Some(active),
            ..Default::default()
        },
    })
}

/// Algorithm 2 with the certificate and resampling rounds.
pub fn project(
    disc: &mut Discretization,
    g: &dyn ReferenceMap,
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Projection {
    let zeros = ReferenceZeros::new(disc, g);
    let mut p = project_with_resampling(
        disc,
        g,
        bounds,
        Space::Lnu,
        |disc, refs, imposed, warm, records| {
            solve_once(
                disc,
                refs,
                &zeros.branch(disc, refs),
                imposed,
                warm,
                solver,
                records,
            )
        },
    );
    p.diagnostics.argument_ms = Some(zeros.ms);
    // The first drag after a projection that ended on the cones (the bench bend: 30 iterations
    // at cage 150 from the default start, 8 from the restart point left here).
    let on_cones = p.solves.last().is_some_and(|r| r.name == "lnu_socp");
    if p.result.is_some() && on_cones && disc.settings.prepare_drag {
        let started = std::time::Instant::now();
        let refs = ReferenceSamples::new(disc, g);
        let arg = zeros.branch(disc, &refs);
        let imposed = super::tightened(bounds, p.margin);
        let mut hint = std::mem::take(&mut disc.warm.nu_active);
        let data = Data {
            disc,
            refs: &refs,
            theta: &arg.theta,
            bounds: &imposed,
        };
        leave_chord_restart(data, &mut hint, solver, &mut p.solves);
        disc.warm.nu_active = hint;
        let ms = started.elapsed().as_secs_f64() * 1e3;
        p.timings.solve += ms;
        p.timings.total += ms;
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conic::Clarabel;
    use crate::ipm::Ipm;
    use crate::spaces::test_bend::bent;

    fn data<'a>(
        disc: &'a Discretization,
        refs: &'a ReferenceSamples,
        theta: &'a [f64],
        bounds: &'a Bounds,
    ) -> Data<'a> {
        Data {
            disc,
            refs,
            theta,
            bounds,
        }
    }

    /// The bounds of these tests: the 330° bend meets σ, and k at its ends.
    const BOUNDS: Bounds = Bounds {
        sigma: 0.2,
        big_sigma: 5.0,
        k: 0.7,
    };

    /// The continuous branch of `arg g_z` along A (the bends have no zeros of `g_z`).
    fn branch(refs: &ReferenceSamples) -> Vec<f64> {
        let mut theta = vec![refs.gz_a[0].arg()];
        for i in 1..refs.gz_a.len() {
            theta.push(theta[i - 1] + (refs.gz_a[i] / refs.gz_a[i - 1]).arg());
        }
        theta
    }

    #[test]
    fn the_working_set_solution_is_the_optimum_of_the_whole_problem() {
        let bounds = BOUNDS;
        for first in [90.0, 330.0] {
            let solvers: [&dyn ConicSolver; 2] = [&Clarabel::default(), &Ipm::default()];
            for solver in solvers {
                // Pass 0 from nothing (exponential cones); pass 1, the bend moved by 1° (a
                // drag), from pass 0's centres (chords).
                let mut hint = super::super::working_set::Carried::default();
                for pass in 0..2 {
                    let degrees = first + pass as f64;
                    let (mut disc, g) = bent(degrees);
                    disc.set_interior_subsample(100);
                    let refs = ReferenceSamples::new(&disc, &g);
                    let theta = branch(&refs);
                    let full = problem(&disc, &refs, &theta, &bounds);
                    let whole = Clarabel::default().solve(&full);
                    assert!(whole.status.is_usable());
                    let mut records = Vec::new();
                    let x = solve_problem(
                        &disc,
                        &refs,
                        &theta,
                        &bounds,
                        &mut hint,
                        solver,
                        &mut records,
                    )
                    .unwrap();
                    // The objective Σ(u + v) + λ_ν Σ weight_k w_k (and 1e-9 Σ t, negligible):
                    // read it off the working-set solution's u, v and w.
                    let (ml, mn) = (disc.l_basis().dim(), disc.nu_basis().0.dim());
                    let (na, ns) = (disc.a.len(), disc.interior_subsample.len());
                    let objective = x[ml + mn..ml + mn + 2 * na].iter().sum::<f64>()
                        + x[x.len() - ns..]
                            .iter()
                            .zip(&disc.interior_weights)
                            .map(|(w, weight)| LAMBDA_NU * weight * w)
                            .sum::<f64>();
                    let rel = (objective - whole.objective).abs() / whole.objective.abs().max(1.0);
                    // The bounds (20) hold at every sample, imposed or not.
                    let (abs_nu, radius) = nu_and_radius(&disc, &x, &bounds);
                    for (i, (a, r)) in abs_nu.iter().zip(&radius).enumerate() {
                        assert!(*a <= r + 1e-7, "{degrees}° sample {i}: |ν| {a} > {r}");
                    }
                    // The mild bend: one solve, and no sample where the bounds are active.
                    if first == 90.0 {
                        assert_eq!(records.len(), 1, "{records:?}");
                        assert!(hint.active.is_empty(), "{:?}", hint.active);
                    }
                    // The strong bend's second pass takes the chords.
                    if first == 330.0 && pass == 1 {
                        assert!(
                            records.iter().all(|r| r.name == "lnu_chords"),
                            "{records:?}"
                        );
                    }
                    assert!(rel < 1e-6, "{degrees}° pass {pass}: {rel:e} ({records:?})");
                }
            }
        }
    }

    /// E_ν's target: ν_g where `|ν_g| <= 1`, scaled onto the unit circle beyond, 0 where
    /// `g_z = 0`; and the problem's E_ν cones at S take exactly these values (their `h`), on a
    /// reference with `|ν_g| > 1` somewhere.
    #[test]
    fn reference_nu_is_clipped_to_the_unit_disk_as_the_problem_uses_it() {
        use crate::c;
        assert_eq!(reference_nu(c(2.0, 0.0), c(1.0, 0.0)), c(0.5, 0.0));
        assert!((reference_nu(c(1.0, 0.0), c(0.0, 3.0)) - c(0.0, 1.0)).norm() < 1e-15);
        assert_eq!(reference_nu(c(0.0, 0.0), c(1.0, 0.0)), c(0.0, 0.0));
        let (mut disc, mut g) = bent(300.0);
        disc.set_interior_subsample(100);
        for (p, z) in g.psi.iter_mut().zip(g.cage.iter()) {
            *p = *z * 1.5;
        }
        let refs = ReferenceSamples::new(&disc, &g);
        let targets: Vec<Complex64> = disc
            .interior_subsample
            .iter()
            .map(|&b| reference_nu(refs.gz_b[b], refs.conj_gzbar_b[b]))
            .collect();
        let raw_max = disc
            .interior_subsample
            .iter()
            .map(|&b| (refs.conj_gzbar_b[b] / refs.gz_b[b]).norm())
            .fold(0.0, f64::max);
        assert!(
            raw_max > 1.0,
            "the reference reverses orientation somewhere: {raw_max}"
        );
        let set: Vec<usize> = (0..disc.a.len()).collect();
        let theta = branch(&refs);
        let prob = problem_on(data(&disc, &refs, &theta, &BOUNDS), &set, None);
        let at = rows(disc.a.len(), set.len(), targets.len(), false);
        for (k, t) in targets.iter().enumerate() {
            let s = at.soc_s + 3 * k;
            assert_eq!((prob.h[s + 1], prob.h[s + 2]), (-t.re, -t.im), "sample {k}");
            assert!(t.norm() <= 1.0 + 1e-15);
        }
    }

    /// The chord problem kept from one drag and edited for the next (`edit_chords`) is the one
    /// built afresh for the new reference, centres and bounds, entry for entry.
    #[test]
    fn an_edited_chord_problem_is_the_one_built_afresh() {
        let bounds = BOUNDS;
        let (mut disc, g) = bent(330.0);
        disc.set_interior_subsample(100);
        let (_, moved) = bent(331.0);
        let set: Vec<usize> = (0..disc.a.len()).step_by(3).collect();
        let refs = ReferenceSamples::new(&disc, &g);
        let centres: Vec<f64> = set.iter().map(|&i| 0.1 + 1e-3 * i as f64).collect();
        let mut kept =
            chord_problem_on(data(&disc, &refs, &branch(&refs), &BOUNDS), &set, &centres);
        assert_eq!(kept.editable().len(), CHORDS * set.len());
        let refs = ReferenceSamples::new(&disc, &moved);
        let centres: Vec<f64> = centres.iter().map(|c| c - 0.02).collect();
        let other = Bounds {
            sigma: 0.3,
            ..bounds
        };
        let theta = branch(&refs);
        edit_chords(
            &mut kept,
            data(&disc, &refs, &theta, &other),
            &set,
            &centres,
        );
        let fresh = problem_on(data(&disc, &refs, &theta, &other), &set, Some(&centres));
        assert!(*kept.problem() == fresh);
    }

    /// A projection that ends on the exponential cones (the first at 330°) leaves the chord
    /// problem's restart point for the next drag (`leave_chord_restart`): the drag to 331°
    /// restarts and takes fewer iterations than the same drag without it, to the same map.
    #[test]
    fn a_projection_on_the_cones_leaves_the_next_drag_a_restart_point() {
        let (mut disc, g) = bent(330.0);
        disc.set_interior_subsample(100);
        let ipm = Ipm::default();
        let first = project(&mut disc, &g, &BOUNDS, &ipm);
        assert!(first.result.is_some());
        let names: Vec<&str> = first.solves.iter().map(|r| r.name).collect();
        assert_eq!(names.last(), Some(&"lnu_chords_restart"), "{names:?}");
        assert!(names.contains(&"lnu_socp"), "{names:?}");
        let (_, moved) = bent(331.0);
        let mut without = disc.clone();
        without.warm.nu_active.restart = None;
        let drag = project(&mut disc, &moved, &BOUNDS, &ipm);
        let cold = project(&mut without, &moved, &BOUNDS, &ipm);
        let (a, b) = (&drag.solves[0], &cold.solves[0]);
        assert_eq!((a.name, b.name), ("lnu_chords", "lnu_chords"));
        assert!(a.iterations < b.iterations, "{a:?} against {b:?}");
        let (fa, fb) = (drag.result.unwrap(), cold.result.unwrap());
        let scale = fb.map.l.iter().map(|v| v.norm()).fold(1.0, f64::max);
        for (u, v) in fa.map.l.iter().zip(&fb.map.l) {
            assert!((u - v).norm() <= 1e-4 * scale, "{u} against {v}");
        }
    }

    /// A solve's restart point on a working set, grown to a superset (`grown_start`): the
    /// shared variables and rows are kept, the point is interior, and a solve from it reaches the
    /// optimum of a solve from the default start in fewer iterations.
    #[test]
    fn a_point_grown_to_a_larger_working_set_starts_its_solve() {
        let (mut disc, g) = bent(330.0);
        disc.set_interior_subsample(100);
        let refs = ReferenceSamples::new(&disc, &g);
        let theta = branch(&refs);
        let d = data(&disc, &refs, &theta, &BOUNDS);
        let na = disc.a.len();
        let small: Vec<usize> = (0..na).step_by(4).collect();
        let big: Vec<usize> = (0..na).filter(|i| i % 4 == 0 || i % 7 == 3).collect();
        let centre = |set: &[usize]| -> Vec<f64> { set.iter().map(|_| -0.5).collect() };
        let ipm = Ipm::default();
        let first = ipm.solve(&problem_on(d, &small, Some(&centre(&small))));
        let p = first.restart.expect("a restart point");
        assert!(grown_start(d, &small, &small, &p, &centre(&small)).is_none());
        assert!(grown_start(d, &big, &small, &p, &centre(&small)).is_none());
        // A set more than GROWN_START_MAX times as large starts from the default start.
        let all: Vec<usize> = (0..na).collect();
        assert!(grown_start(d, &small, &all, &p, &centre(&all)).is_none());
        assert!(big.len() as f64 <= GROWN_START_MAX * small.len() as f64);
        let grown = grown_start(d, &small, &big, &p, &centre(&big)).expect("a grown point");
        let problem = problem_on(d, &big, Some(&centre(&big)));
        assert_eq!(
            (grown.x.len(), grown.s.len()),
            (problem.q.len(), problem.h.len())
        );
        let (ml, mn) = (disc.l_basis().dim(), disc.nu_basis().0.dim());
        assert_eq!(grown.x[..ml + mn + 2 * na], p.x[..ml + mn + 2 * na]);
        let (lay0, lay) = (
            layout(ml, mn, na, small.len(), 100),
            layout(ml, mn, na, big.len(), 100),
        );
        let (rows0, rows) = (
            rows(na, small.len(), 100, true),
            rows(na, big.len(), 100, true),
        );
        for u in [(&grown.s, &p.s), (&grown.z, &p.z)] {
            assert_eq!(u.0[..4 * na], u.1[..4 * na]);
            assert_eq!(u.0[rows.soc_s..], u.1[rows0.soc_s..]);
        }
        assert_eq!(grown.x[lay.w..], p.x[lay0.w..]);
        for (k0, i) in small.iter().enumerate() {
            let k = big.binary_search(i).unwrap();
            assert_eq!(grown.x[lay.t + k], p.x[lay0.t + k0]);
            for (at, at0, len) in [
                (bound_row(na, k), bound_row(na, k0), 2),
                (
                    chord_row(na, big.len(), k),
                    chord_row(na, small.len(), k0),
                    CHORDS,
                ),
                (rows.soc_a + 3 * k, rows0.soc_a + 3 * k0, 3),
            ] {
                assert_eq!(grown.s[at..at + len], p.s[at0..at0 + len]);
                assert_eq!(grown.z[at..at + len], p.z[at0..at0 + len]);
            }
        }
        // Interior: every orthant entry positive, every second-order block inside its cone.
        for u in [&grown.s, &grown.z] {
            assert!(u[..rows.orthant].iter().all(|&v| v > 0.0));
            for c in u[rows.orthant..].chunks(3) {
                assert!(c[0] > c[1].hypot(c[2]), "{c:?}");
            }
        }
        let cold = ipm.solve(&problem);
        let warm = ipm.solve_from(&problem, Some(&grown));
        assert!(cold.status.is_usable() && warm.status.is_usable());
        let rel = (warm.objective - cold.objective).abs() / cold.objective.abs().max(1.0);
        assert!(rel < 1e-6, "{rel:e}");
        assert!(
            warm.iterations < cold.iterations,
            "{} against {}",
            warm.iterations,
            cold.iterations
        );
    }

    /// A kept chord problem is edited for the next drag on the same discretization and set
    /// (its lineage goes on) and built anew for another set or another discretization.
    #[test]
    fn a_kept_chord_problem_is_reused_only_where_it_was_built() {
        let (mut disc, g) = bent(330.0);
        disc.set_interior_subsample(100);
        let refs = ReferenceSamples::new(&disc, &g);
        let theta = branch(&refs);
        let set: Vec<usize> = (0..disc.a.len()).step_by(4).collect();
        let centres = vec![0.1; set.len()];
        let kept = Prepared::default();
        let d = data(&disc, &refs, &theta, &BOUNDS);
        let lineage = |k: &KeptChords| k.problem.lineage();
        let first = chord_problem(&kept, d, &set, &centres);
        let first_lineage = lineage(&first);
        kept.put(first);
        let again = chord_problem(&kept, d, &set, &centres);
        assert_eq!(lineage(&again), first_lineage);
        kept.put(again);
        let other: Vec<usize> = set.iter().map(|i| i + 1).collect();
        let moved = chord_problem(&kept, d, &other, &centres);
        assert_ne!(lineage(&moved), first_lineage);
        kept.put(moved);
        let mut elsewhere = disc.clone();
        elsewhere.set_interior_subsample(80);
        let refs2 = ReferenceSamples::new(&elsewhere, &g);
        let d2 = data(&elsewhere, &refs2, &theta, &BOUNDS);
        let rebuilt = chord_problem(&kept, d2, &other, &centres);
        assert_eq!(
            *rebuilt.problem.problem(),
            problem_on(d2, &other, Some(&centres))
        );
    }

    /// The chords' first-order cost (`chord_loss`) against a second method: the difference of
    /// the chord problem's and the cone problem's optima, with the chords centred off the
    /// solution so that they sag by about 1e-6 where they bind.
    #[test]
    fn the_chord_loss_predicts_what_the_cones_gain() {
        let bounds = BOUNDS;
        let (mut disc, g) = bent(330.0);
        disc.set_interior_subsample(100);
        let refs = ReferenceSamples::new(&disc, &g);
        let theta = branch(&refs);
        let na = disc.a.len();
        let all: Vec<usize> = (0..na).collect();
        let cones =
            Clarabel::default().solve(&problem_on(data(&disc, &refs, &theta, &bounds), &all, None));
        assert!(cones.status.is_usable());
        let (ml, mn) = (disc.l_basis().dim(), disc.nu_basis().0.dim());
        let lb = disc.l_basis();
        let re_l = |x: &[f64]| -> Vec<f64> {
            (0..na)
                .map(|i| (0..ml).map(|j| lb.re[(i, j)] * x[j]).sum())
                .collect()
        };
        let t0 = layout(ml, mn, na, na, 0).t;
        for shift in [1.5e-3, 2.5e-3, -2.5e-3] {
            let centres: Vec<f64> = re_l(&cones.x).iter().map(|c| c + shift).collect();
            let prob = problem_on(data(&disc, &refs, &theta, &bounds), &all, Some(&centres));
            let chords = Clarabel::default().solve(&prob);
            assert!(chords.status.is_usable());
            let gained = chords.objective - cones.objective;
            let predicted = chord_loss(&chords, &centres, &re_l(&chords.x), t0, na, &bounds);
            assert!(gained > 1e-7 * cones.objective.abs(), "{gained:e}");
            assert!(
                predicted > 0.8 * gained && predicted < 1.25 * gained,
                "shift {shift:e}: gained {gained:e}, predicted {predicted:e}"
            );
        }
    }
}
