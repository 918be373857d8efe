//! Working sets over the boundary samples, and what one projection leaves for the next.
//!
//! The ψ problems of the spaces — the SOCP (13) of H and the ψ step (29) — impose their bounds
//! sample by sample, and each sample's constraints involve, besides the shared coefficients ξ,
//! only its own variables (`r_i`, `t_i` in (13), none in (29)). Where the bounds are far from
//! active a sample's constraints do not change the optimum, so the problem is solved on a
//! *working set* `W ⊂ A` and checked on the rest (constraint generation): for `i ∉ W` the sample's
//! own variables take their unconstrained optimum (`r_i = |g_z(p_i)|` in (13)), and if the
//! constraints hold there, the KKT conditions of the full problem hold with zero multipliers at
//! `i` — the solution is that of the full problem, exactly. Samples that fail are added and the
//! problem solved again; when `W` would cover most of A, A is used whole.
//!
//! `W` starts from the samples that were active in the previous projection on the same
//! discretization (the previous drag), plus those the unconstrained optimum violates or nearly
//! violates. [`WarmStart`] carries that, and the margin the bounds were last tightened by, from
//! one projection to the next.

use super::{SolveRecord, Space};
use crate::conic::{ConicSolution, ConicSolver, Prepared, SolveStatus, StartPoint};
use crate::distortion::Bounds;

/// A sample outside `W` with `|Ψ'| > NEAR · radius` joins `W`.
const NEAR: f64 = 0.9;
/// Samples outside `W` are accepted when `|Ψ'| <= radius + SLACK · σ`.
const SLACK: f64 = 1e-9;
/// When `W` would hold more than this fraction of A, the problem is solved on all of A.
const WHOLE: f64 = 0.6;
/// Rounds of adding samples before A is used whole.
const MAX_ROUNDS: usize = 4;

/// What a projection leaves for the next one of a drag, owned by whoever drags (the editor's
/// worker, a bench): the margin the bounds imposed at A were tightened by at the end, and the
/// samples where the ψ problems' constraints were active. Used only when the space and the
/// bounds are the same and on the discretization's samples it was left on
/// ([`super::Discretization::samples_id`]); dropped when those change, but for each problem's
/// working set where a resampling round inserts samples (`samples_inserted`). A new one
/// (`WarmStart::default()`) makes a projection from nothing.
#[derive(Debug, Clone, Default)]
pub struct WarmStart {
    key: Option<(Space, [u64; 3])>,
    /// The [`super::Discretization::samples_id`] of the samples this state describes.
    samples: u64,
    /// The relative margin the last projection ended with.
    pub margin: f64,
    /// What (13) (H), the ψ step (29) and Lν's problem (22) carry to the next projection.
    pub(crate) h_active: Carried,
    pub(crate) psi_active: Carried,
    pub(crate) nu_active: Carried,
    /// H's log fit (15) with its bounds: its restart point and analysis (its set is all of A).
    pub(crate) log_fit: Carried,
    /// The last optimal vertex of the Lψ LP (28) and its exact-penalty weight.
    pub(crate) lp_vertex: Option<crate::piecewise_linear::Vertex>,
    pub(crate) lp_penalty: f64,
}

impl WarmStart {
    /// The state for a projection in `space` with `bounds` on the samples `samples` (a
    /// [`super::Discretization::samples_id`]): this one if it was left by the same space and
    /// bounds, without what depends on the samples if they changed since; else a fresh one.
    pub(crate) fn for_projection(mut self, space: Space, bounds: &Bounds, samples: u64) -> Self {
        let key = Some((
            space,
            [
                bounds.sigma.to_bits(),
                bounds.big_sigma.to_bits(),
                bounds.k.to_bits(),
            ],
        ));
        if self.key != key {
            return Self {
                key,
                samples,
                ..Default::default()
            };
        }
        if self.samples != samples {
            self.samples_changed();
            self.samples = samples;
        }
        self
    }

    /// A grew by samples inserted along the boundary (`from[j]`: the old index of the new
    /// sample `j`, `None` for an added one), as a resampling round does. The next round's
    /// initial working sets start from what the last round found: each problem's last working
    /// set, moved to its samples' new indices, and the added samples (which lie where the
    /// certificate found the bounds violated); a problem that kept no set, its active samples.
    /// Restart points, analyses, Lν's chord centres and the LP's vertex are of the old A and
    /// go. Lν's projections then solve once per round instead of growing their set in each
    /// (docs/tuning.md).
    /// `samples` is the new A's [`super::Discretization::samples_id`].
    pub(crate) fn samples_inserted(&mut self, from: &[Option<usize>], samples: u64) {
        self.samples = samples;
        let mut to = vec![usize::MAX; from.len()];
        for (j, f) in from.iter().enumerate() {
            if let Some(i) = *f
                && i < to.len()
            {
                to[i] = j;
            }
        }
        for carried in [
            &mut self.h_active,
            &mut self.psi_active,
            &mut self.nu_active,
        ] {
            let moved = |list: &[usize]| -> Vec<usize> {
                list.iter()
                    .filter_map(|&i| to.get(i).copied().filter(|&j| j != usize::MAX))
                    .collect()
            };
            // The initial sets take `active` as the samples to start from.
            let start = if carried.set.is_empty() {
                moved(&carried.active)
            } else {
                let mut start = moved(&carried.set);
                start.extend((0..from.len()).filter(|&j| from[j].is_none()));
                start.sort_unstable();
                start
            };
            *carried = Carried {
                active: start,
                ..Carried::default()
            };
        }
        self.log_fit = Carried::default();
        self.lp_vertex = None;
    }

    /// Forgets the active samples (A changed).
    pub(crate) fn samples_changed(&mut self) {
        self.h_active = Carried::default();
        self.psi_active = Carried::default();
        self.nu_active = Carried::default();
        self.log_fit = Carried::default();
        self.lp_vertex = None;
    }
}

/// What one working-set problem carries from one projection to the next: the samples where its
/// constraints were active, and the interior-point method's restart point
/// ([`crate::conic::ConicSolution::restart`]) on the working set it was solved on last.
#[derive(Debug, Clone, Default)]
pub(crate) struct Carried {
    pub active: Vec<usize>,
    pub restart: Option<(Vec<usize>, StartPoint)>,
    /// Per sample of A, the last value a solve found there (NaN where none; Lν: `Re l(p_i)`,
    /// the centres of its chords).
    pub centres: Vec<f64>,
    /// What the back end keeps between solves of this problem ([`Prepared`]).
    pub prepared: Prepared,
    /// Lν's chord problem as last solved, with its working set: a drag on the same set edits
    /// it (right-hand side and chord slopes) instead of building it again. Shared by clones,
    /// like `prepared`: a solve takes it and puts it back.
    pub kept: Prepared,
    /// The working set of the last solve (a resampling round starts from it, see
    /// [`WarmStart::samples_inserted`]).
    pub set: Vec<usize>,
}

/// The initial working set `start`, replaced by the set of the carried restart point when that
/// contains `start`, whatever its size: a superset is as good a working set, and on it the
/// restart applies, which saves most iterations (docs/tuning.md). Sets shrink when a solve from the default start (a start the set does not cover, or
/// an abandoned restart) leaves a new restart point. Whether the set was taken (also when it
/// equals `start`).
pub(crate) fn adopt_restart_set(start: &mut [bool], carried: Option<&[usize]>) -> bool {
    adopt_within(start, carried, usize::MAX)
}

/// [`adopt_restart_set`] for a set without a restart point (Lν's chord centres), taken only when
/// it is at most twice as large as `start` and 16 samples more.
pub(crate) fn adopt_set(start: &mut [bool], carried: Option<&[usize]>) -> bool {
    let count = start.iter().filter(|&&s| s).count();
    adopt_within(start, carried, 2 * count + 16)
}

fn adopt_within(start: &mut [bool], carried: Option<&[usize]>, limit: usize) -> bool {
    let Some(set) = carried else { return false };
    if set.iter().any(|&i| i >= start.len()) || set.len() > limit {
        return false;
    }
    let mut marks = vec![false; start.len()];
    for &i in set {
        marks[i] = true;
    }
    let covers = start.iter().zip(&marks).all(|(&s, &m)| !s || m);
    if covers {
        start.copy_from_slice(&marks);
    }
    covers
}

/// A solve of `problem` on working set `set` from the restart point `carried` holds for that
/// set (if any), which then holds the new solve's.
pub(crate) fn solve_restarted<'a>(
    name: &'static str,
    solver: &dyn ConicSolver,
    problem: impl Into<super::Posed<'a>>,
    set: &[usize],
    carried: &mut Option<(Vec<usize>, StartPoint)>,
    prepared: &Prepared,
    records: &mut Vec<SolveRecord>,
) -> ConicSolution {
    let start = carried
        .as_ref()
        .filter(|(s, _)| s.as_slice() == set)
        .map(|(_, p)| p);
    let sol = super::timed_solve_from(name, solver, problem, start, Some(prepared), records);
    // Every solve leaves a point of its own problem (a restarted one normally right after its
    // centring step).
    if let Some(p) = sol.restart.as_ref() {
        *carried = Some((set.to_vec(), p.clone()));
    }
    sol
}

/// The result of a working-set solve: the value, the final working set.
pub(crate) struct Solved<T> {
    pub value: T,
    pub working_set: Vec<usize>,
}

/// Constraint generation over `na` samples. `start` marks the initial working set; `solve`
/// solves on a (sorted) working set; `outside` returns, for a solution, the samples not in the
/// set given that violate their constraints (by more than the tolerance) and those that come
/// near them. Rounds add both, up to [`MAX_ROUNDS`], after which (or when the set grows past
/// [`WHOLE`]) all samples are used.
pub(crate) fn solve_on_working_set<T>(
    na: usize,
    mut start: Vec<bool>,
    mut solve: impl FnMut(&[usize]) -> Result<T, SolveStatus>,
    outside: impl Fn(&T, &[bool]) -> (Vec<usize>, Vec<usize>),
) -> Result<Solved<T>, SolveStatus> {
    let mut whole = false;
    let mut round = 0;
    loop {
        let count = start.iter().filter(|&&w| w).count();
        if count as f64 > WHOLE * na as f64 || round >= MAX_ROUNDS {
            whole = true;
        }
        let set: Vec<usize> = if whole {
            (0..na).collect()
        } else {
            (0..na).filter(|&i| start[i]).collect()
        };
        let value = solve(&set)?;
        if whole {
            return Ok(Solved {
                value,
                working_set: set,
            });
        }
        let (violated, near) = outside(&value, &start);
        if violated.is_empty() {
            return Ok(Solved {
                value,
                working_set: set,
            });
        }
        for i in violated.into_iter().chain(near) {
            start[i] = true;
        }
        round += 1;
    }
}

/// For per-sample values `|Ψ'(p_i)|` and radii: the samples outside `set` that violate
/// `|Ψ'| <= radius` (beyond `SLACK · σ`) and those above `NEAR · radius`.
pub(crate) fn violations(
    abs_psi: &[f64],
    radius: &[f64],
    set: &[bool],
    sigma: f64,
) -> (Vec<usize>, Vec<usize>) {
    let (mut violated, mut near) = (Vec::new(), Vec::new());
    for i in 0..abs_psi.len() {
        if set[i] {
            continue;
        }
        if abs_psi[i] > radius[i] + SLACK * sigma {
            violated.push(i);
        } else if abs_psi[i] > NEAR * radius[i] {
            near.push(i);
        }
    }
    (violated, near)
}

/// The initial working set: `hint` (the previous projection's active samples) and the samples
/// where the unconstrained `|Ψ'|` comes near or past the radius.
pub(crate) fn initial_set(abs_psi: &[f64], radius: &[f64], hint: &[usize]) -> Vec<bool> {
    let mut set: Vec<bool> = abs_psi
        .iter()
        .zip(radius)
        .map(|(&a, &r)| a > NEAR * r)
        .collect();
    for &i in hint {
        if i < set.len() {
            set[i] = true;
        }
    }
    set
}

/// The samples of `set` whose constraint is (nearly) active: `|Ψ'| >= 0.99 radius`.
pub(crate) fn active(abs_psi: &[f64], radius: &[f64], set: &[usize]) -> Vec<usize> {
    set.iter()
        .copied()
        .filter(|&i| abs_psi[i] >= 0.99 * radius[i])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inserted samples: the active samples keep their samples (or, where a problem kept its
    /// working set, that set and the added samples start the next round); the rest of what was
    /// carried (of the old A) goes.
    #[test]
    fn active_samples_follow_their_samples_when_samples_are_inserted() {
        let mut warm = WarmStart::default();
        let point = StartPoint {
            x: vec![1.0],
            s: vec![1.0],
            z: vec![1.0],
        };
        warm.nu_active = Carried {
            active: vec![0, 2, 3],
            centres: vec![0.1, 0.2, 0.3, 0.4],
            restart: Some((vec![0, 2], point)),
            ..Carried::default()
        };
        warm.h_active.active = vec![1];
        warm.psi_active = Carried {
            active: vec![3],
            set: vec![1, 3],
            ..Carried::default()
        };
        // Old samples 0..4 at new places 0, 2, 3, 5; new samples at 1 and 4.
        warm.samples_inserted(&[Some(0), None, Some(1), Some(2), None, Some(3)], 7);
        assert_eq!(warm.samples, 7);
        assert_eq!(warm.nu_active.active, vec![0, 3, 5]);
        assert_eq!(warm.h_active.active, vec![2]);
        // A kept working set, moved, with the added samples.
        assert_eq!(warm.psi_active.active, vec![1, 2, 4, 5]);
        assert!(warm.psi_active.set.is_empty());
        assert!(warm.nu_active.restart.is_none() && warm.nu_active.centres.is_empty());
    }

    #[test]
    fn a_carried_set_is_taken_when_it_covers_the_start_and_fits_the_limit() {
        let start = |marks: &[usize]| {
            let mut s = vec![false; 60];
            for &i in marks {
                s[i] = true;
            }
            s
        };
        let small: Vec<usize> = (0..4).collect();
        let cover: Vec<usize> = (0..24).collect();
        let large: Vec<usize> = (0..25).collect();
        // Equal sets count as taken.
        let mut s = start(&small);
        assert!(adopt_set(&mut s, Some(&small)));
        assert_eq!(s, start(&small));
        // Up to twice the start and 16 more (24 here), not 25.
        assert!(!adopt_set(&mut s, Some(&large)));
        assert_eq!(s, start(&small));
        assert!(adopt_set(&mut s, Some(&cover)));
        assert_eq!(s, start(&cover));
        // A restart's set is taken whatever its size.
        let mut s = start(&small);
        assert!(adopt_restart_set(&mut s, Some(&large)));
        assert_eq!(s, start(&large));
        // A set that misses a sample of the start is never taken.
        let mut s = start(&[1, 35]);
        assert!(!adopt_set(&mut s, Some(&large)));
        assert!(!adopt_restart_set(&mut s, Some(&large)));
        assert_eq!(s, start(&[1, 35]));
        assert!(!adopt_set(&mut s, None));
    }

    #[test]
    fn the_loop_adds_violated_samples_until_none_are_left() {
        // A toy problem: the "solution" on a set S violates every sample i ∉ S with i < 5.
        let mut solved_on = Vec::new();
        let out = solve_on_working_set(
            20,
            vec![false; 20],
            |set| {
                solved_on.push(set.to_vec());
                Ok(set.to_vec())
            },
            |set: &Vec<usize>, marks| {
                let violated = (0..5).filter(|i| !marks[*i] && !set.contains(i)).collect();
                (violated, vec![])
            },
        )
        .unwrap();
        assert_eq!(out.working_set, vec![0, 1, 2, 3, 4]);
        assert_eq!(solved_on.len(), 2);
    }

    #[test]
    fn a_large_set_is_solved_whole() {
        let out = solve_on_working_set(
            10,
            (0..10).map(|i| i < 7).collect(),
            |set| Ok(set.len()),
            |_, _| (vec![9], vec![]),
        )
        .unwrap();
        assert_eq!(out.value, 10);
    }

    #[test]
    fn warm_state_is_kept_only_for_the_same_space_and_bounds() {
        let b = Bounds {
            sigma: 0.2,
            big_sigma: 5.0,
            k: 0.7,
        };
        let mut w = WarmStart::default().for_projection(Space::H, &b, 1);
        w.margin = 0.01;
        w.h_active.active = vec![3];
        let same = w.clone().for_projection(Space::H, &b, 1);
        assert_eq!(same.margin, 0.01);
        assert_eq!(same.h_active.active, vec![3]);
        // Other samples keep the margin and drop what is of the samples.
        let resampled = w.clone().for_projection(Space::H, &b, 2);
        assert_eq!(resampled.margin, 0.01);
        assert!(resampled.h_active.active.is_empty());
        let other = w.clone().for_projection(Space::Lpsi, &b, 1);
        assert_eq!(other.margin, 0.0);
        let tighter = w.for_projection(Space::H, &Bounds { k: 0.5, ..b }, 1);
        assert!(tighter.h_active.active.is_empty());
    }
}
