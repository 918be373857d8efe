//! The predictor-corrector iteration as named steps: the default initial point, the residuals
//! of an iterate, the termination test, the Nesterov-Todd scalings and the Newton step, until
//! a [`Termination`] or a [`Breakdown`].

use std::sync::atomic::Ordering;

use super::cones::{Block, Scaling, cone_violation, nt_scaling};
use super::exponential;
use super::newton::{Direction, NewtonSystem, RefineTarget};
use super::normal::Factor;
use super::restart::{RESTART_TRIAL, RestartChoice, fits, min_first_step};
use super::settings::Ipm;
use super::structure::Structure;
use super::{dot, norm_inf};
use crate::conic::{ConicProblem, SolveStatus, StartPoint};

/// Clarabel's reduced feasibility and gap tolerances, for `AlmostSolved`.
pub(super) const REDUCED_FEAS: f64 = 1e-4;
pub(super) const REDUCED_GAP: f64 = 5e-5;

/// An iterate: primal `x`, slack `s` and dual `z`.
#[derive(Debug, Clone)]
pub(super) struct Point {
    pub(super) x: Vec<f64>,
    pub(super) s: Vec<f64>,
    pub(super) z: Vec<f64>,
}

impl Point {
    fn of(p: &StartPoint) -> Self {
        Self {
            x: p.x.clone(),
            s: p.s.clone(),
            z: p.z.clone(),
        }
    }

    /// Steps by `alpha = (α_p, α_d)` along `dir` (`x` and `s` by `α_p`, `z` by `α_d`), and
    /// returns `G x` and `Gᵀ z` of the new iterate from `products` of the old and the step's
    /// `G dx` and `Gᵀ dz` (two passes over `G` fewer an iteration), where the refinement left
    /// `Gᵀ dz`.
    fn advance(
        &mut self,
        dir: Direction,
        (alpha_p, alpha_d): (f64, f64),
        products: (Vec<f64>, Vec<f64>),
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        axpy(&mut self.x, alpha_p, &dir.dx);
        axpy(&mut self.s, alpha_p, &dir.ds);
        axpy(&mut self.z, alpha_d, &dir.dz);
        dir.gtdz.map(|gtdz| {
            let (mut gx, mut gtz) = products;
            axpy(&mut gx, alpha_p, &dir.gdx);
            axpy(&mut gtz, alpha_d, &gtdz);
            (gx, gtz)
        })
    }

    fn start_point(&self) -> StartPoint {
        StartPoint {
            x: self.x.clone(),
            s: self.s.clone(),
            z: self.z.clone(),
        }
    }
}

/// How an iteration ended: its status and iterate, the iterations it took, and the iterate
/// [`RestartChoice`] kept to start later solves of problems of the same shape.
#[derive(Debug)]
pub(super) struct Solution {
    pub(super) status: SolveStatus,
    pub(super) point: Point,
    pub(super) iterations: u32,
    pub(super) restart: Option<StartPoint>,
}

/// An iteration that ended without a usable iterate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Breakdown {
    /// A restart's first steps were too short ([`super::restart::RESTART_MIN_STEP`]).
    RestartAbandoned { iterations: u32 },
    /// A factorisation, a scaling or a step failed before any iterate met the reduced
    /// tolerances.
    Numerical { iterations: u32 },
}

impl Breakdown {
    pub(super) fn iterations(self) -> u32 {
        match self {
            Breakdown::RestartAbandoned { iterations } | Breakdown::Numerical { iterations } => {
                iterations
            }
        }
    }
}

/// The iteration ended with `status` at `point`.
fn ended(
    status: SolveStatus,
    point: Point,
    iterations: u32,
    restart: Option<StartPoint>,
) -> Result<Solution, Breakdown> {
    Ok(Solution {
        status,
        point,
        iterations,
        restart,
    })
}

/// Why the iteration stops at an iterate.
#[derive(Debug)]
pub(super) enum Termination {
    /// Residuals and gap within the tolerances.
    Solved,
    /// Within the reduced tolerances, and the gap or the dual residual no longer improves: the
    /// best such iterate.
    Stalled(Point),
    /// `z` with `‖Gᵀz‖ ≤ ε |hᵀz|`, `hᵀz < 0`.
    PrimalInfeasible,
    /// `x` with `‖Px‖, ‖Gx + s‖ ≤ ε |qᵀx|`, `qᵀx < 0`.
    DualInfeasible,
}

impl Termination {
    /// The status of a solve that ends here, and the iterate it returns (`p`, or the best
    /// iterate where it stalled).
    fn status(self, p: Point) -> (SolveStatus, Point) {
        match self {
            Termination::Solved => (SolveStatus::Solved, p),
            Termination::Stalled(best) => (SolveStatus::AlmostSolved, best),
            Termination::PrimalInfeasible => (SolveStatus::PrimalInfeasible, p),
            Termination::DualInfeasible => (SolveStatus::DualInfeasible, p),
        }
    }
}

/// The problem's data as the iteration reads it.
struct Data<'a> {
    q: &'a [f64],
    h: &'a [f64],
    /// `Σ` of the blocks' barrier degrees: `μ = sᵀz / degree`.
    degree: f64,
    exponential: bool,
    /// A linear objective and symmetric cones only: primal and dual step apart.
    separable: bool,
    hnorm: f64,
    qnorm: f64,
}

impl<'a> Data<'a> {
    fn new(problem: &'a ConicProblem, st: &Structure) -> Self {
        let exponential = st.blocks.iter().any(|b| matches!(b, Block::Exp { .. }));
        Self {
            q: &problem.q,
            h: &problem.h,
            degree: st.blocks.iter().map(Block::degree).sum(),
            exponential,
            separable: !exponential && problem.p.entries.iter().all(|e| e.2 == 0.0),
            hnorm: norm_inf(&problem.h).max(1.0),
            qnorm: norm_inf(&problem.q).max(1.0),
        }
    }
}

/// The residuals `r_x = Px + q + Gᵀz` and `r_z = Gx + s - h` of an iterate, and their sizes
/// relative to the terms they balance (as clarabel measures them: with a bound met with
/// equality at the optimum, its multiplier grows without bound and `‖Gᵀz‖` with it).
struct Residuals {
    rx: Vec<f64>,
    rz: Vec<f64>,
    pres: f64,
    dres_scale: f64,
    dres: f64,
}

impl Residuals {
    fn of(data: &Data, p: &Point, px: &[f64], gx: &[f64], gtz: &[f64]) -> Self {
        let rx: Vec<f64> = (0..px.len()).map(|j| px[j] + data.q[j] + gtz[j]).collect();
        let rz: Vec<f64> = (0..gx.len()).map(|i| gx[i] + p.s[i] - data.h[i]).collect();
        let pres = norm_inf(&rz) / data.hnorm.max(norm_inf(gx)).max(norm_inf(&p.s));
        let dres_scale = data.qnorm.max(norm_inf(px)).max(norm_inf(gtz));
        let dres = norm_inf(&rx) / dres_scale;
        Self {
            rx,
            rz,
            pres,
            dres_scale,
            dres,
        }
    }

    fn within(&self, tol: f64) -> bool {
        self.pres <= tol && self.dres <= tol
    }
}

/// The gap and objectives of an iterate.
#[derive(Debug, Clone, Copy)]
struct Gap {
    gap: f64,
    rel_gap: f64,
    pobj: f64,
    dobj: f64,
}

impl Gap {
    fn met(&self, tol: f64) -> bool {
        self.gap <= tol || self.rel_gap <= tol
    }
}

impl Gap {
    fn of(data: &Data, p: &Point, px: &[f64]) -> Self {
        let xpx = dot(&p.x, px);
        let (pobj, dobj) = (
            0.5 * xpx + dot(data.q, &p.x),
            -0.5 * xpx - dot(data.h, &p.z),
        );
        let gap = dot(&p.s, &p.z);
        Self {
            gap,
            rel_gap: gap / pobj.abs().min(dobj.abs()).max(1.0),
            pobj,
            dobj,
        }
    }
}

/// An iterate's products `P x`, `G x` and `Gᵀ z`, its gap and its residuals.
struct Measures {
    px: Vec<f64>,
    gx: Vec<f64>,
    gtz: Vec<f64>,
    gap: Gap,
    res: Residuals,
}

impl Measures {
    /// With `G x` and `Gᵀ z` carried from the last step where given (two passes over `G` fewer
    /// an iteration); an iterate that meets the tolerances on carried products is measured
    /// again on fresh ones, so that a solve ends on products computed afresh.
    fn of(
        settings: &Ipm,
        st: &Structure,
        data: &Data,
        p: &Point,
        carried: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Self {
        let was_carried = carried.is_some();
        let px = st.p_times(&p.x);
        let (gx, gtz) = carried.unwrap_or_else(|| (st.gx(&p.x), st.gtz(&p.z)));
        let gap = Gap::of(data, p, &px);
        let res = Residuals::of(data, p, &px, &gx, &gtz);
        if was_carried && gap.met(settings.tol_gap) && res.within(settings.tol_feas) {
            return Self::of(settings, st, data, p, None);
        }
        Self {
            px,
            gx,
            gtz,
            gap,
            res,
        }
    }
}

/// What the termination test remembers between iterations: the best iterate within the
/// reduced tolerances, and how long the iteration has stalled.
#[derive(Debug)]
struct Progress {
    best: Option<Point>,
    /// Iterations in a row with the gap met and only the dual residual left.
    stalled: u32,
    /// The smallest relative gap seen, and how many iterations since it last fell by a tenth
    /// (the stall test's measure of progress).
    best_gap: f64,
    since_best: u32,
}

impl Progress {
    fn new() -> Self {
        Self {
            best: None,
            stalled: 0,
            best_gap: f64::INFINITY,
            since_best: 0,
        }
    }

    /// Whether the iteration ends at `p`: solved; stalled within the reduced tolerances (three
    /// iterations with the gap met and only the dual residual creeping, as the normal equations
    /// lose accuracy once `W⁻²` spreads, or five with the residuals met and the gap no longer
    /// closing, the end game of the exponential cones' nonsymmetric scaling); or a certificate
    /// of infeasibility.
    fn check_termination(
        &mut self,
        settings: &Ipm,
        data: &Data,
        p: &Point,
        gap: Gap,
        res: &Residuals,
        (px, gx, gtz): (&[f64], &[f64], &[f64]),
    ) -> Option<Termination> {
        if res.within(settings.tol_feas) && gap.met(settings.tol_gap) {
            return Some(Termination::Solved);
        }
        if res.within(REDUCED_FEAS) && gap.met(REDUCED_GAP) {
            if gap.met(settings.tol_gap) && res.pres <= settings.tol_feas {
                self.stalled += 1;
            } else {
                self.stalled = 0;
            }
            self.best = Some(p.clone());
            if gap.rel_gap < 0.9 * self.best_gap {
                (self.best_gap, self.since_best) = (gap.rel_gap, 0);
            } else if res.within(settings.tol_feas) {
                self.since_best += 1;
            }
            if self.stalled >= 3 || self.since_best >= 5 {
                return Some(Termination::Stalled(self.best.take().expect("just set")));
            }
        }
        let htz = dot(data.h, &p.z);
        if htz < 0.0 && norm_inf(gtz) <= settings.tol_infeas * -htz {
            return Some(Termination::PrimalInfeasible);
        }
        let qtx = dot(data.q, &p.x);
        if qtx < 0.0 {
            let gxs: Vec<f64> = (0..gx.len()).map(|i| gx[i] + p.s[i]).collect();
            if norm_inf(px) <= settings.tol_infeas * -qtx
                && norm_inf(&gxs) <= settings.tol_infeas * -qtx
            {
                return Some(Termination::DualInfeasible);
            }
        }
        None
    }

    /// On a numerical failure at `iterations`: the best iterate within the reduced tolerances
    /// as `AlmostSolved`, if there is one.
    fn give_up(self, iterations: u32, restart: Option<StartPoint>) -> Result<Solution, Breakdown> {
        match self.best {
            Some(point) => Ok(Solution {
                status: SolveStatus::AlmostSolved,
                point,
                iterations,
                restart,
            }),
            None => Err(Breakdown::Numerical { iterations }),
        }
    }
}

/// The default initial point: `x` minimises `½xᵀPx + qᵀx + ½|Gx - h|²`, `s = h - Gx`,
/// `z = Gx - h`, each shifted into the cone (exponential blocks at their central point).
pub(super) fn initial_point(problem: &ConicProblem, st: &Structure) -> Result<Point, String> {
    let (n, m) = (st.n, st.m);
    let (q, h) = (&problem.q, &problem.h);
    let normal = Factor::new(st, None)?;
    let gth = st.gtz(h);
    let b: Vec<f64> = (0..n).map(|j| gth[j] - q[j]).collect();
    let x = normal.solve_identity(st, &b);
    let gx = st.gx(&x);
    let mut s: Vec<f64> = (0..m).map(|i| h[i] - gx[i]).collect();
    let mut z: Vec<f64> = s.iter().map(|v| -v).collect();
    for u in [&mut s, &mut z] {
        let alpha = st
            .blocks
            .iter()
            .map(|b| cone_violation(b, &u[b.range()]))
            .fold(f64::NEG_INFINITY, f64::max);
        if alpha >= -1e-8 {
            for b in &st.blocks {
                u[b.range().start] += 1.0 + alpha;
            }
        }
        for b in &st.blocks {
            if let Block::Exp { start } = *b {
                u[start..start + 3].copy_from_slice(&exponential::START);
            }
        }
    }
    Ok(Point { x, s, z })
}

/// The Nesterov-Todd scalings of every block at `p` with `λ` written into `lambda`; `None`
/// where an exponential cone's barrier Hessian is not positive definite.
fn scale(st: &Structure, p: &Point, lambda: &mut [f64], mu: f64) -> Option<Vec<Scaling>> {
    st.blocks
        .iter()
        .map(|b| {
            let r = b.range();
            nt_scaling(b, &p.s[r.clone()], &p.z[r.clone()], &mut lambda[r], mu)
        })
        .collect()
}

/// `u += alpha du`.
fn axpy(u: &mut [f64], alpha: f64, du: &[f64]) {
    for (a, b) in u.iter_mut().zip(du) {
        *a += alpha * b;
    }
}

/// The predictor-corrector iteration from `start` (when it [`fits`]: the same sizes, `s` and
/// `z` interior) or the [`initial_point`]. `from_shifted`: the start is an abandoned restart
/// point moved into the cones' interior ([`super::restart::shifted`]), held to the near
/// threshold of the restart's first steps. Problems with exponential cones keep no restart
/// point (their nonsymmetric scaling recentres slowly).
pub(super) fn iterate(
    settings: &Ipm,
    problem: &ConicProblem,
    st: &Structure,
    start: Option<&StartPoint>,
    from_shifted: bool,
) -> Result<Solution, Breakdown> {
    let data = Data::new(problem, st);
    let start = start.filter(|p| fits(st, p));
    let restarted = start.is_some();
    let mut point = match start {
        Some(p) => Point::of(p),
        None => initial_point(problem, st).map_err(|_| Breakdown::Numerical { iterations: 0 })?,
    };
    let mut lambda = vec![0.0; st.m];
    let mut progress = Progress::new();
    // `G x` and `Gᵀ z` carried from the last step (see its end).
    let mut carried: Option<(Vec<f64>, Vec<f64>)> = None;
    let mut choice = RestartChoice::default();
    let mut restart = None;
    // The start's relative residual (see `min_first_step`).
    let mut start_residual = f64::INFINITY;
    for iteration in 0..settings.max_iter {
        if settings
            .cancel
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
        {
            return ended(SolveStatus::Cancelled, point, iteration, restart);
        }
        let Measures {
            px,
            gx,
            gtz,
            gap,
            res,
        } = Measures::of(settings, st, &data, &point, carried.take());
        if iteration == 0 {
            start_residual = res.pres.max(res.dres);
        }
        if iteration > 0 && !data.exponential && choice.offer(gap.rel_gap, res.pres.max(res.dres)) {
            restart = Some(point.start_point());
        }
        if settings.trace {
            eprintln!(
                "ipm {iteration}: pobj {:.6e} dobj {:.6e} gap {:.2e} pres {:.2e} dres {:.2e}",
                gap.pobj, gap.dobj, gap.gap, res.pres, res.dres
            );
        }
        let products = (px.as_slice(), gx.as_slice(), gtz.as_slice());
        if let Some(end) = progress.check_termination(settings, &data, &point, gap, &res, products)
        {
            let (status, point) = end.status(point);
            return ended(status, point, iteration, restart);
        }
        let mu = gap.gap / data.degree;
        let Some(scalings) = scale(st, &point, &mut lambda, mu) else {
            if settings.trace {
                eprintln!("ipm: an exponential cone's barrier Hessian failed");
            }
            return progress.give_up(iteration, restart);
        };
        let normal = match Factor::new(st, Some(&scalings)) {
            Ok(n) => n,
            Err(e) => {
                if settings.trace {
                    eprintln!("ipm: {e}");
                }
                return progress.give_up(iteration, restart);
            }
        };
        let target = RefineTarget::new(
            data.exponential,
            gap.rel_gap,
            settings.tol_feas,
            res.dres,
            res.dres_scale,
        );
        let system = NewtonSystem::new(st, &scalings, &lambda, &normal, &res.rx, &res.rz, target);
        // A restart's first step only centres: towards this problem's central path at the
        // start's μ, where the restart point of the next solve is taken.
        let (dir, alpha_p, alpha_d) = system.predictor_corrector(
            &point.s,
            &point.z,
            (mu, gap.gap),
            restarted && iteration == 0,
            data.separable,
            settings.trace,
        );
        let alpha = alpha_p.min(alpha_d);
        if restarted
            && iteration < RESTART_TRIAL
            && alpha < min_first_step(start_residual, from_shifted)
        {
            if settings.trace {
                eprintln!("ipm: the restart point is abandoned (step {alpha:e})");
            }
            return Err(Breakdown::RestartAbandoned {
                iterations: iteration + 1,
            });
        }
        if !(alpha.is_finite() && alpha > 1e-12) {
            if settings.trace {
                eprintln!("ipm: step {alpha:e}");
            }
            return progress.give_up(iteration, restart);
        }
        carried = point.advance(dir, (alpha_p, alpha_d), (gx, gtz));
    }
    let status = if progress.best.is_some() {
        SolveStatus::AlmostSolved
    } else {
        SolveStatus::MaxIterations
    };
    let point = progress.best.unwrap_or(point);
    ended(status, point, settings.max_iter, restart)
}
