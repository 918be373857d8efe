//! Where a solve of Lν's problem starts: its initial working set, a restart point grown to a
//! larger working set, and the chord restart point a projection leaves for the next drag.

use super::chords::*;
use super::problem::*;
use crate::conic::ConicSolver;
use crate::distortion::Bounds;
use crate::spaces::{ReferenceSamples, SolveRecord};

/// A set more than this many times its restart point's is solved from the default start
/// instead of [`grown_start`]: a point extended to that many new samples is far from its
/// problem, and a cold start is faster (docs/tuning.md).
pub(super) const GROWN_START_MAX: f64 = 1.5;

/// A start for the chord problem on `set`, a working set grown from `old` (a strict subset), from
/// `p`, a point of the chord problem on `old` (its restart point): the shared variables and rows
/// as they were, each added sample's `t` just above `|ν|` there and its rows' slacks `h - G x`
/// (at least `√μ`, so that the point is interior; its residual is the constraint's violation),
/// their multipliers `μ / s` (`μ s⁻¹` on the second-order cone): centred at the point's `μ`.
/// `None` when `old` is not a strict subset of `set`, `set` is more than [`GROWN_START_MAX`]
/// times as large or `p` is not of its problem. Used where
/// a working set grows within a projection, and at a drag's first solve when the carried
/// restart point's set is a strict subset of the drag's (the set of the samples with a centre,
/// when the restart's does not cover the initial set), so that the solve after a working set
/// grew need not start from the default point.
pub(super) fn grown_start(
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
        disc.interior_subsample().len(),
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

/// A sample starts in the working set when `|g_z|` is within this factor of σ or Σ: wider
/// starts more constraints at once, narrower leaves more for constraint generation to add.
const INITIAL_BAND: f64 = 1.1;

/// The initial working set of a solve: the samples where `|g_z|` comes within the factor
/// [`INITIAL_BAND`] of σ or Σ and
/// those where the bounds were active, replaced by the carried restart point's set where that
/// covers them (the drag restarts), else by the samples with a centre where those cover them
/// and are not too many more (the chords apply: [`crate::spaces::working_set::adopt_set`]).
pub(super) fn initial_set(
    refs: &ReferenceSamples,
    bounds: &Bounds,
    hint: &crate::spaces::working_set::Carried,
    na: usize,
) -> Vec<bool> {
    let mut start = vec![false; na];
    for (i, gz) in refs.gz_a.iter().enumerate() {
        let r = gz.norm();
        start[i] = r < INITIAL_BAND * bounds.sigma || r > bounds.big_sigma / INITIAL_BAND;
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
    if !crate::spaces::working_set::adopt_restart_set(&mut start, restart_set)
        && !with_centre.is_empty()
    {
        crate::spaces::working_set::adopt_set(&mut start, Some(&with_centre));
    }
    start
}

/// After a projection whose last solve was on the exponential cones (one from nothing, or a
/// drag whose working set took samples without a centre), the chord problem on the working set
/// the next drag starts from, around the solution, solved from the default start for its
/// restart point alone: the next drag then restarts from it instead of solving its chord
/// problem from the default start. The projection's map stays the cones'. Nothing to do where
/// the carried restart point is already one of the chord problem on that set or a sample of it
/// has no centre.
pub(super) fn leave_chord_restart(
    d: Data,
    hint: &mut crate::spaces::working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) {
    let (na, ns) = (d.disc.a.len(), d.disc.interior_subsample().len());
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
    crate::spaces::working_set::solve_restarted(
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
