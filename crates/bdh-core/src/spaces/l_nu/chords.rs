//! Chords of `1 - σ e^{-x}` in place of the exponential cones of a drag's problem: the chords at
//! a sample, their first-order cost against the curve, the kept chord problem edited in place
//! from drag to drag, and the centres each sample's chords are placed around.

use super::problem::*;
use crate::conic::{EditableProblem, Prepared};
use crate::distortion::Bounds;

/// [`problem_on`] with chords, kept for the drags that follow: its editable entries are the
/// chords' coefficients of `t_i` (see [`edit_chords`]).
pub(super) fn chord_problem_on(d: Data, set: &[usize], centres: &[f64]) -> EditableProblem {
    let (problem, editable) = build_on(d, set, Some(centres));
    EditableProblem::new(problem, editable)
}

/// `kept` (a [`chord_problem_on`] on `set`) made the chord problem of new data: only `h` and the
/// chords' coefficients depend on the reference, the bounds and the centres.
pub(super) fn edit_chords(kept: &mut EditableProblem, d: Data, set: &[usize], centres: &[f64]) {
    let (h, coefficients) = rhs_on(d, set, Some(centres));
    kept.h_mut().copy_from_slice(&h);
    for (w, v) in coefficients.into_iter().enumerate() {
        kept.set_entry(w, v);
    }
}

/// Lν's chord problem as kept between drags, with what it was built on: the working set and
/// the discretization's log-space bases (`LogSpaceBases::id`; besides the set, the problem's
/// fixed part depends only on them, |A|, |S| and |B|, which change only with them).
pub(super) struct KeptChords {
    pub(super) set: Vec<usize>,
    pub(super) bases: u64,
    pub(super) problem: EditableProblem,
}

/// The chord problem on `set` for the centres `c`: the kept one (taken from `kept`, which
/// clones of the discretization share, so that none copies it) edited where it is of the same
/// set and bases, else a new one. Editing rewrites all that depends on the data, so
/// whichever clone left it, the result is this problem ([`edit_chords`]). Put it back with
/// [`Prepared::put`] after the solve.
pub(super) fn chord_problem(kept: &Prepared, d: Data, set: &[usize], c: &[f64]) -> Box<KeptChords> {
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

/// Chords per sample in place of the exponential cone, and the half-width of the window around
/// the centre inside which the chords are within `CHORD_HALF_WIDTH²/2 · σe^{-Re l}` of the curve.
pub(super) const CHORDS: usize = 6;
/// Chord problems tried before the exponential cones, and the largest first-order cost of the
/// chords relative to the objective that a solution keeps (see [`chord_loss`]). 1e-7 is ten
/// times the interior-point method's default relative gap (and a tenth of its interactive one,
/// `Ipm::interactive`): a second round below it re-solves for no more than the first round's
/// own inaccuracy.
pub(super) const CHORD_ROUNDS: usize = 3;
pub(super) const CHORD_LOSS: f64 = 1e-7;
pub(super) const CHORD_HALF_WIDTH: f64 = 1e-3;

/// `1 - σ e^{-x}`: how much room the σ bound leaves `|ν|` at `Re l = x`.
pub(super) fn sigma_room(x: f64, bounds: &Bounds) -> f64 {
    1.0 - bounds.sigma * (-x).exp()
}

/// The chords at a sample, each as `(a, 1 - σe^{-a}, slope)` (the line through its left node
/// `a`): nodes `ln σ`, `c ∓ 4w`, `c ∓ w`, `c`, `ln Σ` (w the half-width), kept strictly inside
/// `[ln σ, ln Σ]` and increasing (`Re l` lies there wherever the bounds hold: `t + Re l <= ln Σ`
/// and `t <= 1 - σe^{-Re l}` with `t >= 0`).
pub(super) fn chords(c: f64, bounds: &Bounds) -> [(f64, f64, f64); CHORDS] {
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
pub(super) fn chord_loss(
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

/// The centres (`known`: per sample of A, NaN where none) of the samples of `set`, if every one
/// has one.
pub(super) fn known_centres(known: &[f64], set: &[usize]) -> Option<Vec<f64>> {
    set.iter()
        .map(|&i| known.get(i).copied().filter(|v| v.is_finite()))
        .collect()
}

/// `known` with the values `x` at `set`.
pub(super) fn remember_centres(known: &mut Vec<f64>, set: &[usize], x: &[f64], na: usize) {
    known.resize(na, f64::NAN);
    for (&i, &v) in set.iter().zip(x) {
        known[i] = v;
    }
}
