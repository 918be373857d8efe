//! The loop the spaces share: solve on the current samples, integrate, certify, add the violated
//! dense samples to A and solve again; and the timed solves it records.

use std::time::Instant;

use num_complex::Complex64;

use super::*;
use crate::conic::{ConicProblem, ConicSolver, SolveStatus};
use crate::distortion::Bounds;
use crate::harmonic_map::LogHarmonicMap;
use crate::reference::ReferenceMap;
use working_set::WarmStart;

/// Dense samples within this many of a violated one along the boundary join it in A.
pub(crate) const RESAMPLE_REACH: usize = 2;

/// The dense samples a resampling round adds to A, at most `cap` (half of A's size: the
/// samples a round adds are carried into every later drag): each violated one with its neighbours within `reach` (cyclically among the `uniform` evenly spaced ones, which come first; the polygon's corners
/// after them stand alone) where that fits, so that a few spots of violation are refined
/// around them; else the violated ones alone, spread evenly.
pub(crate) fn resampled(
    violated: &[usize],
    uniform: usize,
    cap: usize,
    reach: usize,
) -> Vec<usize> {
    if violated.len() * (2 * reach + 1) <= cap {
        let mut picked: Vec<usize> = violated
            .iter()
            .flat_map(|&i| {
                let reach = if i < uniform { reach } else { 0 };
                (0..=2 * reach).map(move |d| {
                    if reach == 0 {
                        i
                    } else {
                        (i + uniform + d - reach) % uniform
                    }
                })
            })
            .collect();
        picked.sort_unstable();
        picked.dedup();
        return picked;
    }
    let step = violated.len().div_ceil(cap);
    violated.iter().copied().step_by(step).collect()
}

pub(crate) fn relative_excess(v: &crate::certificate::Violation) -> f64 {
    match v.quantity {
        "sigma_min" => (v.bound - v.value) / v.bound,
        "sigma_max" => (v.value - v.bound) / v.bound,
        "k_max" => (v.value - v.bound) / v.bound.max(crate::distortion::K_TOLERANCE_FLOOR),
        _ => 0.0,
    }
}

pub(crate) fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The loop shared by the spaces: solve on the current samples with the bounds tightened by
/// [`ProjectionSettings::initial_margin`] (or the margin a drag carries, if larger), integrate,
/// certify; while the dense check fails, add (up to |A|/2 of) the violated dense samples to A,
/// tighten the bounds imposed at the samples by a margin of 1.5× the larger of the margin and
/// the worst relative excess seen so far (see [`tightened`]), and solve again, at most `max_resampling_rounds` times. The certificate always
/// measures against the user's bounds.
pub(crate) fn project_with_resampling(
    disc: &mut Discretization,
    carried: &mut WarmStart,
    g: &dyn ReferenceMap,
    bounds: &Bounds,
    space: Space,
    mut solve_once: impl FnMut(
        &Discretization,
        &ReferenceSamples,
        &Bounds,
        &mut WarmStart,
        &mut Vec<SolveRecord>,
    ) -> Result<Solved, SolveStatus>,
) -> Projection {
    // Samples added by earlier projections stay (a drag needs them again) until A has grown to
    // twice its size.
    if disc.a.len() > 2 * disc.settings.boundary_samples.max(1) {
        disc.reset_samples();
    }
    let mut warm = std::mem::take(carried).for_projection(space, bounds, disc.samples_id);
    let mut margin = warm.margin.max(disc.settings.initial_margin);
    let mut diagnostics = Diagnostics::default();
    let mut round_log = Vec::new();
    let start = Instant::now();
    let mut timings = Timings::default();
    let mut records = Vec::new();
    let mut rounds = 0;
    let t = Instant::now();
    let mut refs = ReferenceSamples::new(disc, g);
    timings.reference += ms(t);
    let result = loop {
        let t = Instant::now();
        let imposed = tightened(bounds, margin);
        let attempt = solve_once(disc, &refs, &imposed, &mut warm, &mut records);
        timings.solve += ms(t);
        let Ok(solved) = attempt else { break None };
        diagnostics = solved.diagnostics;
        let projected = finish(
            disc,
            solved.map,
            solved.phi_vertex,
            solved.phi_value,
            bounds,
            &mut timings,
        );
        let cert = &projected.certificate;
        round_log.push(Round {
            samples: disc.a.len(),
            excess: cert.worst.as_ref().map_or(0.0, relative_excess),
            proof: cert.proof.as_ref().map(|p| p.status),
        });
        // Violated dense samples, and the ends of the segments the proof left open.
        let mut open = cert.violated_dense.clone();
        if let Some(p) = &cert.proof {
            open.extend(&p.unresolved_points);
            open.sort_unstable();
            open.dedup();
        }
        if (cert.bounds_hold
            && cert
                .proof
                .as_ref()
                .is_none_or(|p| p.unresolved_points.is_empty()))
            || rounds >= disc.settings.max_resampling_rounds
            || open.is_empty()
        {
            break Some(projected);
        }
        let uniform = disc.dense.len() - disc.polygon.len();
        // The first round adds violated samples alone; later ones, whose violations the
        // last round's samples left, refine around them.
        let reach = if rounds == 0 { 0 } else { RESAMPLE_REACH };
        let cap = (disc.a.len() / 2).max(1);
        let picked = resampled(&open, uniform, cap, reach);
        let mut new: Vec<(f64, Complex64)> = picked
            .iter()
            .map(|&i| (disc.dense_arclength[i], disc.dense[i]))
            .collect();
        // The points between dense samples where the proof found a violation.
        if let Some(p) = &cert.proof {
            let perimeter = disc.polygon.perimeter();
            new.extend(p.violating_points.iter().take(cap).map(|&(i, m)| {
                let s = disc.dense_arclength[i] + (m - disc.dense[i]).norm();
                (s % perimeter, m)
            }));
        }
        let Some(from) = disc.insert_samples(&new) else {
            break Some(projected);
        };
        warm.samples_inserted(&from, disc.samples_id);
        let excess = cert.worst.as_ref().map_or(0.0, relative_excess);
        margin = (1.5 * margin.max(excess)).min(0.05);
        let t = Instant::now();
        refs.samples_inserted(disc, g);
        timings.reference += ms(t);
        rounds += 1;
    };
    timings.total = ms(start);
    warm.margin = margin;
    *carried = warm;
    Projection {
        margin,
        diagnostics,
        rounds: round_log,
        space,
        status: overall_status(&records),
        solves: records,
        result,
        resampling_rounds: rounds,
        timings,
    }
}

/// Runs one conic solve and records it.
pub(crate) fn timed_solve(
    name: &'static str,
    solver: &dyn ConicSolver,
    problem: &ConicProblem,
    records: &mut Vec<SolveRecord>,
) -> crate::conic::ConicSolution {
    timed_solve_from(name, solver, problem, None, None, records)
}

/// A problem as a space hands it to a solve: built for it, or kept between solves (Lν's chord
/// problem, edited per drag).
#[derive(Clone, Copy)]
pub(crate) enum Posed<'a> {
    Built(&'a ConicProblem),
    Kept(&'a crate::conic::EditableProblem),
}

impl<'a> From<&'a ConicProblem> for Posed<'a> {
    fn from(p: &'a ConicProblem) -> Self {
        Posed::Built(p)
    }
}

impl<'a> From<&'a crate::conic::EditableProblem> for Posed<'a> {
    fn from(p: &'a crate::conic::EditableProblem) -> Self {
        Posed::Kept(p)
    }
}

/// [`timed_solve`] from a restart point.
pub(crate) fn timed_solve_from<'a>(
    name: &'static str,
    solver: &dyn ConicSolver,
    problem: impl Into<Posed<'a>>,
    start: Option<&crate::conic::StartPoint>,
    prepared: Option<&crate::conic::Prepared>,
    records: &mut Vec<SolveRecord>,
) -> crate::conic::ConicSolution {
    let start_time = Instant::now();
    let sol = match (problem.into(), prepared) {
        (Posed::Built(b), Some(p)) => solver.solve_prepared(b, start, p),
        (Posed::Built(b), None) => solver.solve_from(b, start),
        (Posed::Kept(e), Some(p)) => solver.solve_editable(e, start, p),
        (Posed::Kept(e), None) => solver.solve_from(e.problem(), start),
    };
    records.push(SolveRecord {
        name,
        status: sol.status,
        iterations: sol.iterations,
        ms: start_time.elapsed().as_secs_f64() * 1e3,
        backend: sol.backend,
    });
    sol
}

/// A projected map with its deformed mesh (`Φ(vertex) = value`) and certificate.
pub(crate) fn finish(
    disc: &Discretization,
    map: LogHarmonicMap,
    vertex: u32,
    value: Complex64,
    bounds: &Bounds,
    timings: &mut Timings,
) -> ProjectedMap {
    let t = Instant::now();
    let vertices = disc.integrate(&map, vertex, value);
    timings.integrate += t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let certificate = disc.certify(&map, &vertices, bounds);
    timings.certificate += t.elapsed().as_secs_f64() * 1e3;
    ProjectedMap {
        map,
        vertices,
        certificate,
    }
}

/// The worst of the statuses of `records`.
pub(crate) fn overall_status(records: &[SolveRecord]) -> SolveStatus {
    records
        .iter()
        .fold(SolveStatus::Solved, |acc, r| worse(acc, r.status))
}
