//! The solver-neutral conic interface the spaces use, and its clarabel back end.
//!
//! A problem is `min ½ xᵀPx + qᵀx  s.t.  Gx + s = h,  s ∈ K` with `K` a product of cones in the
//! order given. The spaces build a [`ConicProblem`] and hand it to any [`ConicSolver`]; how a solve
//! ended is data ([`SolveStatus`]), never a panic.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// One cone of `K`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cone {
    /// `{0}ⁿ`: equality rows.
    Zero(usize),
    /// `ℝⁿ₊`.
    Nonnegative(usize),
    /// `{(t, x) ∈ ℝⁿ : |x| <= t}`.
    SecondOrder(usize),
    /// `cl{(x, y, z) : y e^{x/y} <= z, y > 0}`.
    Exponential,
}

impl Cone {
    /// Number of rows of `G` the cone takes.
    pub fn dim(&self) -> usize {
        match *self {
            Cone::Zero(n) | Cone::Nonnegative(n) | Cone::SecondOrder(n) => n,
            Cone::Exponential => 3,
        }
    }
}

/// A sparse matrix as (row, column, value) triplets; repeated entries add up.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Triplets {
    pub rows: usize,
    pub cols: usize,
    pub entries: Vec<(usize, usize, f64)>,
}

impl Triplets {
    /// An empty `rows × cols` matrix.
    pub fn new(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            entries: Vec::new(),
        }
    }

    /// Adds `value` at `(row, col)`; zeros are skipped.
    pub fn push(&mut self, row: usize, col: usize, value: f64) {
        debug_assert!(row < self.rows && col < self.cols);
        if value != 0.0 {
            self.entries.push((row, col, value));
        }
    }

    fn to_csc(&self) -> CscMatrix<f64> {
        let (i, (j, v)): (Vec<usize>, (Vec<usize>, Vec<f64>)) =
            self.entries.iter().map(|&(i, j, v)| (i, (j, v))).unzip();
        CscMatrix::new_from_triplets(self.rows, self.cols, i, j, v)
    }
}

/// `min ½ xᵀPx + qᵀx  s.t.  Gx + s = h,  s ∈ K`. `p` holds the upper triangle of P.
#[derive(Debug, Clone, PartialEq)]
pub struct ConicProblem {
    pub p: Triplets,
    pub q: Vec<f64>,
    pub g: Triplets,
    pub h: Vec<f64>,
    pub cones: Vec<Cone>,
}

impl ConicProblem {
    /// Number of variables.
    pub fn num_vars(&self) -> usize {
        self.q.len()
    }

    /// Objective `½ xᵀPx + qᵀx` at `x` (P from its upper triangle).
    pub fn objective(&self, x: &[f64]) -> f64 {
        let mut quad = 0.0;
        for &(i, j, v) in &self.p.entries {
            quad += if i == j {
                0.5 * v * x[i] * x[i]
            } else {
                v * x[i] * x[j]
            };
        }
        quad + self.q.iter().zip(x).map(|(a, b)| a * b).sum::<f64>()
    }
}

/// Residuals of the KKT conditions of a solution, an optimality check independent of the solver:
/// for a convex problem, `(x, s, z)` is optimal when `Px + q + Gᵀz = 0` (stationarity),
/// `Gx + s = h` (primal feasibility), `s ∈ K`, `z ∈ K*` (K is self-dual except for the exponential
/// cone) and `sᵀz = 0` (complementarity).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktResiduals {
    /// `‖Px + q + Gᵀz‖∞`.
    pub stationarity: f64,
    /// `‖Gx + s - h‖∞`.
    pub primal: f64,
    /// Largest violation of `s ∈ K` and `z ∈ K` over the symmetric cones.
    pub cone: f64,
    /// `|sᵀz|`.
    pub complementarity: f64,
}

impl ConicProblem {
    /// KKT residuals of `(x, s, z)` (see [`KktResiduals`]).
    pub fn kkt_residuals(&self, x: &[f64], s: &[f64], z: &[f64]) -> KktResiduals {
        let mut grad = self.q.clone();
        for &(i, j, v) in &self.p.entries {
            grad[i] += v * x[j];
            if i != j {
                grad[j] += v * x[i];
            }
        }
        let mut gx = vec![0.0; self.h.len()];
        for &(i, j, v) in &self.g.entries {
            grad[j] += v * z[i];
            gx[i] += v * x[j];
        }
        let primal = (0..self.h.len())
            .map(|i| (gx[i] + s[i] - self.h[i]).abs())
            .fold(0.0, f64::max);
        let mut cone = 0.0f64;
        let mut row = 0;
        for c in &self.cones {
            let d = c.dim();
            for v in [&s[row..row + d], &z[row..row + d]] {
                let viol = match c {
                    Cone::Zero(_) => 0.0,
                    Cone::Nonnegative(_) => v.iter().map(|&a| (-a).max(0.0)).fold(0.0, f64::max),
                    Cone::SecondOrder(_) => {
                        (v[1..].iter().map(|a| a * a).sum::<f64>().sqrt() - v[0]).max(0.0)
                    }
                    Cone::Exponential => 0.0,
                };
                cone = cone.max(viol);
            }
            row += d;
        }
        KktResiduals {
            stationarity: grad.iter().map(|g| g.abs()).fold(0.0, f64::max),
            primal,
            cone,
            complementarity: s.iter().zip(z).map(|(a, b)| a * b).sum::<f64>().abs(),
        }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    Solved,
    AlmostSolved,
    PrimalInfeasible,
    DualInfeasible,
    MaxIterations,
    NumericalError,
    Cancelled,
    Other,
}

impl SolveStatus {
    /// `Solved` or `AlmostSolved`: the solution may be used.
    pub fn is_usable(&self) -> bool {
        matches!(self, SolveStatus::Solved | SolveStatus::AlmostSolved)
    }

    /// A short lowercase name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            SolveStatus::Solved => "solved",
            SolveStatus::AlmostSolved => "almost_solved",
            SolveStatus::PrimalInfeasible => "primal_infeasible",
            SolveStatus::DualInfeasible => "dual_infeasible",
            SolveStatus::MaxIterations => "max_iterations",
            SolveStatus::NumericalError => "numerical_error",
            SolveStatus::Cancelled => "cancelled",
            SolveStatus::Other => "other",
        }
    }
}

/// The outcome of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct ConicSolution {
    pub status: SolveStatus,
    /// Primal solution (meaningful when the status is usable).
    pub x: Vec<f64>,
    /// Dual variables of the rows of `G`.
    pub z: Vec<f64>,
    /// Slacks `s = h - Gx`.
    pub s: Vec<f64>,
    pub iterations: u32,
    pub objective: f64,
    pub seconds: f64,
    /// The back end that produced it ("clarabel", "ipm", or "ipm+clarabel" after a fallback).
    pub backend: &'static str,
    /// A well-centred iterate from part-way through the solve, to start the next solve of a
    /// problem of the same shape (a drag) with [`ConicSolver::solve_from`]; `None` where the
    /// back end cannot use one. A caller keeps the newest: it is of the newest problem.
    pub restart: Option<StartPoint>,
    /// Whether the solve started from the given start point (then `restart` is its first
    /// iterate after the opening centring step at relative gap 1e-4 or below, normally the
    /// one right after that step, at the start's μ).
    pub restarted: bool,
}

/// An interior point `(x, s, z)`: `s` in the cones' interior, `z` in their duals'.
#[derive(Debug, Clone, PartialEq)]
pub struct StartPoint {
    pub x: Vec<f64>,
    pub s: Vec<f64>,
    pub z: Vec<f64>,
}

/// A problem kept between solves of one family (a drag's) that changes only in `h`, `q` and the
/// values of a fixed list of entries of `G` (its *editable* entries); the pattern of `G`, its
/// other values, `P` and the cones stay as built. A back end that keeps an analysis of `G` in a
/// [`Prepared`] can then rewrite the editable entries instead of comparing the whole of `G`
/// with the last problem's: every problem of one *lineage* (a construction, and its clones and
/// edits) has the same fixed part, which the type guarantees by giving no other access.
#[derive(Debug, Clone)]
pub struct EditableProblem {
    problem: ConicProblem,
    lineage: u64,
    editable: Vec<usize>,
}

impl EditableProblem {
    /// `problem` with the entries `editable` (indices into `problem.g.entries`) open to
    /// [`Self::set_entry`]. Indices past the entries are dropped.
    pub fn new(problem: ConicProblem, mut editable: Vec<usize>) -> Self {
        static LINEAGES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        editable.retain(|&k| k < problem.g.entries.len());
        Self {
            problem,
            lineage: LINEAGES.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            editable,
        }
    }

    pub fn problem(&self) -> &ConicProblem {
        &self.problem
    }

    /// Which construction this problem descends from (by clones and edits).
    pub fn lineage(&self) -> u64 {
        self.lineage
    }

    /// The editable entries, as indices into `problem().g.entries`.
    pub fn editable(&self) -> &[usize] {
        &self.editable
    }

    /// Sets the value of the `which`-th editable entry (ignored past the last).
    pub fn set_entry(&mut self, which: usize, value: f64) {
        if let Some(&k) = self.editable.get(which) {
            self.problem.g.entries[k].2 = value;
        }
    }

    pub fn h_mut(&mut self) -> &mut [f64] {
        &mut self.problem.h
    }

    pub fn q_mut(&mut self) -> &mut [f64] {
        &mut self.problem.q
    }
}

/// What a back end keeps from one solve for the next solve of a problem of the same family (a
/// drag's): opaque to callers, shared by clones. The interior-point back end keeps its analysis
/// of `G` there (row layout, sample clusters, distinct dense vectors), which it reuses when the
/// next problem has the same pattern and the same values on its dense columns (and, without
/// sample clusters, the same values everywhere).
#[derive(Clone, Default)]
pub struct Prepared(std::sync::Arc<std::sync::Mutex<Option<Box<dyn std::any::Any + Send>>>>);

impl Prepared {
    /// Takes what is kept (none while another solve holds it).
    pub fn take(&self) -> Option<Box<dyn std::any::Any + Send>> {
        self.0.lock().ok().and_then(|mut k| k.take())
    }

    /// Keeps `value` for the next solve.
    pub fn put(&self, value: Box<dyn std::any::Any + Send>) {
        if let Ok(mut k) = self.0.lock() {
            *k = Some(value);
        }
    }
}

impl std::fmt::Debug for Prepared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Prepared")
    }
}

/// A back end that solves [`ConicProblem`]s.
pub trait ConicSolver {
    fn solve(&self, problem: &ConicProblem) -> ConicSolution;

    /// [`Self::solve`] from `start` (the [`ConicSolution::restart`] of a problem of the same
    /// shape) where the back end can use it; a start that does not fit is ignored.
    fn solve_from(&self, problem: &ConicProblem, start: Option<&StartPoint>) -> ConicSolution {
        let _ = start;
        self.solve(problem)
    }

    /// [`Self::solve_from`], keeping in `prepared` what the next solve of a problem of the same
    /// family can reuse.
    fn solve_prepared(
        &self,
        problem: &ConicProblem,
        start: Option<&StartPoint>,
        prepared: &Prepared,
    ) -> ConicSolution {
        let _ = prepared;
        self.solve_from(problem, start)
    }

    /// [`Self::solve_prepared`] for a problem kept between solves: a back end may rely on
    /// everything but its editable entries, `h` and `q` being as in the last solve of its
    /// lineage with `prepared`.
    fn solve_editable(
        &self,
        problem: &EditableProblem,
        start: Option<&StartPoint>,
        prepared: &Prepared,
    ) -> ConicSolution {
        self.solve_prepared(problem.problem(), start, prepared)
    }

    /// Whether the Lψ LP (28) may be solved as a piecewise-linear minimisation by
    /// [`crate::piecewise_linear`] (warm-started between drags) instead of by this solver.
    fn vertex_lp(&self) -> bool {
        false
    }
}

/// Clarabel 0.11 with presolve off (our problems have no redundant rows) and its default
/// accuracy: gap and feasibility tolerances 1e-8.
#[derive(Debug, Clone)]
pub struct Clarabel {
    /// When set and raised, the solve stops at the next iteration with `Cancelled` (clarabel's
    /// termination callback), e.g. because a newer request has arrived.
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    pub max_iter: u32,
    pub tol_gap: f64,
    pub tol_feas: f64,
    pub equilibrate: bool,
    pub iterative_refinement: bool,
}

impl Default for Clarabel {
    fn default() -> Self {
        Self {
            cancel: None,
            max_iter: 200,
            tol_gap: 1e-8,
            tol_feas: 1e-8,
            equilibrate: true,
            iterative_refinement: true,
        }
    }
}

impl ConicSolver for Clarabel {
    fn solve(&self, problem: &ConicProblem) -> ConicSolution {
        let n = problem.num_vars();
        let failed = |status| ConicSolution {
            status,
            x: vec![0.0; n],
            z: vec![],
            s: vec![],
            iterations: 0,
            objective: f64::NAN,
            seconds: 0.0,
            backend: "clarabel",
            restart: None,
            restarted: false,
        };
        let cones: Vec<SupportedConeT<f64>> = problem
            .cones
            .iter()
            .map(|c| match *c {
                Cone::Zero(k) => SupportedConeT::ZeroConeT(k),
                Cone::Nonnegative(k) => SupportedConeT::NonnegativeConeT(k),
                Cone::SecondOrder(k) => SupportedConeT::SecondOrderConeT(k),
                Cone::Exponential => SupportedConeT::ExponentialConeT(),
            })
            .collect();
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(self.max_iter)
            .tol_gap_abs(self.tol_gap)
            .tol_gap_rel(self.tol_gap)
            .tol_feas(self.tol_feas)
            .equilibrate_enable(self.equilibrate)
            .iterative_refinement_enable(self.iterative_refinement)
            .presolve_enable(false)
            .build()
            .expect("valid clarabel settings");
        let p = problem.p.to_csc();
        let g = problem.g.to_csc();
        let Ok(mut solver) = DefaultSolver::new(&p, &problem.q, &g, &problem.h, &cones, settings)
        else {
            return failed(SolveStatus::NumericalError);
        };
        if let Some(flag) = &self.cancel {
            let flag = flag.clone();
            solver
                .set_termination_callback(move |_| flag.load(std::sync::atomic::Ordering::Relaxed));
        }
        solver.solve();
        let sol = &solver.solution;
        ConicSolution {
            status: match sol.status {
                SolverStatus::Solved => SolveStatus::Solved,
                SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    SolveStatus::PrimalInfeasible
                }
                SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                    SolveStatus::DualInfeasible
                }
                SolverStatus::MaxIterations | SolverStatus::MaxTime => SolveStatus::MaxIterations,
                SolverStatus::NumericalError | SolverStatus::InsufficientProgress => {
                    SolveStatus::NumericalError
                }
                SolverStatus::CallbackTerminated => SolveStatus::Cancelled,
                SolverStatus::Unsolved => SolveStatus::Other,
            },
            x: sol.x.clone(),
            z: sol.z.clone(),
            s: sol.s.clone(),
            iterations: sol.iterations,
            objective: sol.obj_val,
            seconds: sol.solve_time,
            backend: "clarabel",
            restart: None,
            restarted: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min (x - 3)² + (y - 4)² s.t. |(x, y)| <= 1: the projection of (3, 4) on the unit disk.
    fn disk_projection() -> ConicProblem {
        let mut p = Triplets::new(2, 2);
        p.push(0, 0, 2.0);
        p.push(1, 1, 2.0);
        let mut g = Triplets::new(3, 2);
        g.push(1, 0, -1.0);
        g.push(2, 1, -1.0);
        ConicProblem {
            p,
            q: vec![-6.0, -8.0],
            g,
            h: vec![1.0, 0.0, 0.0],
            cones: vec![Cone::SecondOrder(3)],
        }
    }

    #[test]
    fn socp_projection_onto_disk() {
        let sol = Clarabel::default().solve(&disk_projection());
        assert_eq!(sol.status, SolveStatus::Solved);
        assert!((sol.x[0] - 0.6).abs() < 1e-7 && (sol.x[1] - 0.8).abs() < 1e-7);
        // ½xᵀPx + qᵀx = |x|² - 6x - 8y = 1 - 10 = -9 at the optimum.
        assert!((sol.objective + 9.0).abs() < 1e-6);
        assert!((disk_projection().objective(&sol.x) + 9.0).abs() < 1e-6);
    }

    #[test]
    fn kkt_residuals_vanish_at_the_optimum_only() {
        let prob = disk_projection();
        let sol = Clarabel::default().solve(&prob);
        let r = prob.kkt_residuals(&sol.x, &sol.s, &sol.z);
        assert!(
            r.stationarity < 1e-6 && r.primal < 1e-9 && r.cone < 1e-9,
            "{r:?}"
        );
        assert!(r.complementarity < 1e-6, "{r:?}");
        // A feasible but suboptimal point with the same duals fails stationarity.
        let x = [0.0, 1.0];
        let s = [1.0, 0.0, 1.0];
        let r = prob.kkt_residuals(&x, &s, &sol.z);
        assert!(r.stationarity > 0.1, "{r:?}");
    }

    #[test]
    fn lp_with_equality() {
        // min x + 2y s.t. x + y = 1, x, y >= 0 -> (1, 0).
        let mut g = Triplets::new(3, 2);
        g.push(0, 0, 1.0);
        g.push(0, 1, 1.0);
        g.push(1, 0, -1.0);
        g.push(2, 1, -1.0);
        let prob = ConicProblem {
            p: Triplets::new(2, 2),
            q: vec![1.0, 2.0],
            g,
            h: vec![1.0, 0.0, 0.0],
            cones: vec![Cone::Zero(1), Cone::Nonnegative(2)],
        };
        let sol = Clarabel::default().solve(&prob);
        assert_eq!(sol.status, SolveStatus::Solved);
        assert!((sol.x[0] - 1.0).abs() < 1e-7 && sol.x[1].abs() < 1e-7);
    }

    #[test]
    fn infeasible_and_unbounded_are_statuses() {
        // x >= 1 and x <= 0.
        let mut g = Triplets::new(2, 1);
        g.push(0, 0, -1.0);
        g.push(1, 0, 1.0);
        let infeasible = ConicProblem {
            p: Triplets::new(1, 1),
            q: vec![1.0],
            g,
            h: vec![-1.0, 0.0],
            cones: vec![Cone::Nonnegative(2)],
        };
        assert_eq!(
            Clarabel::default().solve(&infeasible).status,
            SolveStatus::PrimalInfeasible
        );
        // min -x s.t. x >= 0.
        let mut g = Triplets::new(1, 1);
        g.push(0, 0, -1.0);
        let unbounded = ConicProblem {
            p: Triplets::new(1, 1),
            q: vec![-1.0],
            g,
            h: vec![0.0],
            cones: vec![Cone::Nonnegative(1)],
        };
        assert_eq!(
            Clarabel::default().solve(&unbounded).status,
            SolveStatus::DualInfeasible
        );
    }

    #[test]
    fn exponential_cone() {
        // max y s.t. (x=1... ) : min -x s.t. (x, 1, e) ∈ K_exp, i.e. e^{x} <= e -> x = 1.
        let mut g = Triplets::new(3, 1);
        g.push(0, 0, -1.0);
        let prob = ConicProblem {
            p: Triplets::new(1, 1),
            q: vec![-1.0],
            g,
            h: vec![0.0, 1.0, std::f64::consts::E],
            cones: vec![Cone::Exponential],
        };
        let sol = Clarabel::default().solve(&prob);
        assert_eq!(sol.status, SolveStatus::Solved);
        assert!((sol.x[0] - 1.0).abs() < 1e-6, "{}", sol.x[0]);
    }
}
