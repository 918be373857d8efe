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
    Discretization, Projection, ReferenceSamples, SolveRecord, Solved, Space, project_log_space,
};
use crate::argument::ArgumentExtraction;
use crate::conic::{ConicSolver, SolveStatus};
use crate::distortion::Bounds;
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap};
use crate::reference::ReferenceMap;
use crate::spaces::working_set::WarmStart;

mod chords;
mod problem;
mod restart;
#[cfg(test)]
mod tests;

use chords::*;
use problem::*;
use restart::*;

pub use problem::{LAMBDA_NU, nu_coefficients, problem, reference_nu};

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
    let solved = super::working_set::solve_on_working_set(
        na,
        start,
        |set| solve_on_set(data, set, hint, solver, records),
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

/// `Re l` at the samples `set` of A for the variables `x`.
fn re_l_at(disc: &Discretization, x: &[f64], set: &[usize]) -> Vec<f64> {
    let lb = disc.l_basis();
    let all = &lb.re * nalgebra::DVector::from_column_slice(&x[..lb.dim()]);
    set.iter().map(|&i| all[i]).collect()
}

/// The problem on the working set `set`: by chords where every sample of it has a centre (the
/// last value of `Re l` there, from this projection or the last) and they cost little against
/// the curve ([`chord_rounds`]), else on the exponential cones.
fn solve_on_set(
    d: Data,
    set: &[usize],
    hint: &mut super::working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Vec<f64>, SolveStatus> {
    if let Some(x) = chord_rounds(d, set, hint, solver, records) {
        return Ok(x);
    }
    let prob = problem_on(d, set, None);
    let sol = super::working_set::solve_restarted(
        "lnu_socp",
        solver,
        &prob,
        set,
        &mut hint.restart,
        &hint.prepared,
        records,
    );
    if !sol.status.is_usable() {
        return Err(sol.status);
    }
    let na = d.disc.a.len();
    remember_centres(&mut hint.centres, set, &re_l_at(d.disc, &sol.x, set), na);
    Ok(sol.x)
}

/// Up to [`CHORD_ROUNDS`] chord problems on `set`, each centred at the last round's `Re l` and
/// started from its iterate near relative gap 1e-4 (the problems differ only in the chords'
/// offsets and slopes): the solution whose chords cost at most [`CHORD_LOSS`] of the objective
/// to first order, or `None` (no centres, a failed solve, or still too costly).
fn chord_rounds(
    d: Data,
    set: &[usize],
    hint: &mut super::working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Option<Vec<f64>> {
    let na = d.disc.a.len();
    let mut current = known_centres(&hint.centres, set);
    let mut round_start: Option<crate::conic::StartPoint> = None;
    for _ in 0..CHORD_ROUNDS {
        let c = current.take()?;
        let prob = chord_problem(&hint.kept, d, set, &c);
        // From the last round's point; else, where the set is a strict superset of the carried
        // restart point's (it grew within this projection, or a drag took the samples with a
        // centre), from that point extended to the added samples (this solve's restart point
        // then carries on); else from the carried restart point.
        let from = round_start.take().map(|p| (p, false)).or_else(|| {
            hint.restart
                .as_ref()
                .and_then(|(old, p)| grown_start(d, old, set, p, &c))
                .map(|p| (p, true))
        });
        let sol = match from {
            Some((p, grown)) => {
                let sol = super::timed_solve_from(
                    "lnu_chords",
                    solver,
                    &prob.problem,
                    Some(&p),
                    Some(&hint.prepared),
                    records,
                );
                if let Some(r) = sol.restart.as_ref().filter(|_| grown) {
                    hint.restart = Some((set.to_vec(), r.clone()));
                }
                sol
            }
            None => super::working_set::solve_restarted(
                "lnu_chords",
                solver,
                &prob.problem,
                set,
                &mut hint.restart,
                &hint.prepared,
                records,
            ),
        };
        hint.kept.put(prob);
        round_start = sol.restart.clone();
        if !sol.status.is_usable() {
            return None;
        }
        let lay = layout(
            d.disc.l_basis().dim(),
            d.disc.nu_basis().0.dim(),
            na,
            set.len(),
            0,
        );
        let x_now = re_l_at(d.disc, &sol.x, set);
        let loss = chord_loss(&sol, &c, &x_now, lay.t, na, d.bounds);
        remember_centres(&mut hint.centres, set, &x_now, na);
        if loss <= CHORD_LOSS * sol.objective.abs().max(1.0) {
            return Some(sol.x);
        }
        current = Some(x_now);
    }
    None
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

/// Algorithm 2 with the certificate and resampling rounds; `warm` as in
/// [`super::h::project`].
pub fn project(
    disc: &mut Discretization,
    warm: &mut WarmStart,
    g: &dyn ReferenceMap,
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Projection {
    let (mut p, zeros) = project_log_space(
        disc,
        warm,
        g,
        bounds,
        Space::Lnu,
        |disc, refs, arg, imposed, warm, records| {
            solve_once(disc, refs, arg, imposed, warm, solver, records)
        },
    );
    // The first drag after a projection that ended on the cones restarts from the point left
    // here.
    let on_cones = p.solves.last().is_some_and(|r| r.name == "lnu_socp");
    if p.result.is_some() && on_cones && disc.settings.prepare_drag {
        let started = std::time::Instant::now();
        let refs = ReferenceSamples::new(disc, g);
        let arg = zeros.branch(disc, &refs);
        let imposed = super::tightened(bounds, p.margin);
        let mut hint = std::mem::take(&mut warm.nu_active);
        let data = Data {
            disc,
            refs: &refs,
            theta: &arg.theta,
            bounds: &imposed,
        };
        leave_chord_restart(data, &mut hint, solver, &mut p.solves);
        warm.nu_active = hint;
        let ms = started.elapsed().as_secs_f64() * 1e3;
        p.timings.solve += ms;
        p.timings.total += ms;
    }
    p
}
