//! Restart points: which iterate of a solve starts later solves of problems of the same shape,
//! when a restart is abandoned, and the shift that moves an abandoned point into the cones'
//! interior. The policy as a whole is told in the module doc of [`super`]; the experiments
//! behind each constant are in docs/tuning.md.

use super::cones::{Block, interior};
use super::dot;
use super::structure::Structure;
use crate::conic::StartPoint;

/// The relative gap at which an iterate becomes the restart point: the first iterate after the
/// first step at this gap or below. Higher keeps a point far from the optimum (longer
/// restarts), lower one too near its own problem's boundary (restarts that crawl).
pub(super) const RESTART_GAP: f64 = 1e-4;
/// A later iterate within these relative primal and dual residuals replaces that point, so
/// that the next restart carries only the next drag's change, not this solve's residual too.
pub(super) const RESTART_RESIDUAL: f64 = 1e-3;
/// Below this relative gap the point kept at [`RESTART_GAP`] stays, so that restart points do
/// not creep towards the optimum, where a restart crawls.
pub(super) const RESTART_FLOOR: f64 = 1e-5;

/// Which iterate of a solve becomes its restart point: the first at [`RESTART_GAP`], replaced
/// once by the first within [`RESTART_RESIDUAL`] above [`RESTART_FLOOR`].
#[derive(Debug, Default)]
pub(super) struct RestartChoice {
    /// Whether an iterate has been kept.
    kept: bool,
    /// Whether the choice is final (an iterate within the residual bound kept, or the floor
    /// passed).
    done: bool,
}

impl RestartChoice {
    /// Whether the iterate at relative gap `rel_gap` and relative residual `residual` (the
    /// larger of primal and dual) replaces the restart point kept so far.
    pub(super) fn offer(&mut self, rel_gap: f64, residual: f64) -> bool {
        if self.done || rel_gap > RESTART_GAP {
            return false;
        }
        let near = residual <= RESTART_RESIDUAL && rel_gap >= RESTART_FLOOR;
        let take = !self.kept || near;
        self.kept |= take;
        self.done = near || rel_gap < RESTART_FLOOR;
        take
    }
}

/// A restart is abandoned when one of its first [`RESTART_TRIAL`] steps is shorter than this:
/// such a start is far from its problem's central path and would crawl. Higher abandons
/// restarts that would have recovered.
pub(super) const RESTART_MIN_STEP: f64 = 0.01;
/// A restart whose relative residual at its start is at most this is near its problem, and so
/// is a [`shifted`] point: their first steps may be as short as [`RESTART_MIN_STEP_NEAR`].
pub(super) const RESTART_NEAR: f64 = 0.02;
/// The shortest first step a restart near its problem may take.
pub(super) const RESTART_MIN_STEP_NEAR: f64 = 1e-3;
/// The first steps of a restart held to the step thresholds.
pub(super) const RESTART_TRIAL: u32 = 3;
/// How far [`shifted`] moves an abandoned restart point, in units of `√μ`: far enough that the
/// first steps are long, near enough to keep what `x` knows.
pub(super) const RESTART_SHIFT: f64 = 10.0;

/// The shortest first step allowed of a restart whose relative residual at its start is
/// `start_residual` (from a [`shifted`] point when `from_shifted`).
pub(super) fn min_first_step(start_residual: f64, from_shifted: bool) -> f64 {
    if from_shifted || start_residual <= RESTART_NEAR {
        RESTART_MIN_STEP_NEAR
    } else {
        RESTART_MIN_STEP
    }
}

/// An abandoned restart point with `s` and `z` moved by `RESTART_SHIFT √μ` along each cone's
/// identity (`e` of the orthant, `(1, 0, …)` of a second-order cone), `x` kept.
pub(super) fn shifted(st: &Structure, p: &StartPoint) -> StartPoint {
    let mu = dot(&p.s, &p.z) / p.s.len().max(1) as f64;
    let delta = RESTART_SHIFT * mu.max(0.0).sqrt();
    let mut out = p.clone();
    for b in &st.blocks {
        let rows = match b {
            Block::Orthant(_) => b.range(),
            Block::Soc { .. } => b.range().start..b.range().start + 1,
            Block::Exp { .. } => continue,
        };
        for i in rows {
            out.s[i] += delta;
            out.z[i] += delta;
        }
    }
    out
}

/// Whether a start point fits a problem: its sizes, `s` and `z` interior.
pub(super) fn fits(st: &Structure, p: &StartPoint) -> bool {
    p.x.len() == st.n
        && p.s.len() == st.m
        && p.z.len() == st.m
        && st.blocks.iter().all(|b| {
            let r = b.range();
            interior(b, &p.s[r.clone()], false) && interior(b, &p.z[r], true)
        })
}
