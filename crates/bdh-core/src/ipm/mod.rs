//! A primal-dual interior-point method for the conic problems of the spaces, built around their
//! structure: `min ½xᵀPx + qᵀx  s.t.  Gx + s = h,  s ∈ K` with `K` a product of nonnegative
//! orthants, second-order cones and exponential cones (the last by a nonsymmetric primal-dual
//! scaling, `ipm::exponential`); equality rows are passed to clarabel, see [`Ipm::fallback`].
//!
//! Method (Vandenberghe 2010, "The CVXOPT linear and quadratic cone program solvers"):
//! Nesterov-Todd scaling `W` with `W z = W⁻¹ s = λ`, Mehrotra predictor-corrector, and each
//! Newton step by the normal equations
//!
//! `(P + Gᵀ W⁻² G) dx = b_x + Gᵀ W⁻² (b_z - W c)`,  `dz = W⁻² (G dx - b_z + W c)`,  `ds = b_z - G dx`
//!
//! for `P dx + Gᵀ dz = b_x`, `G dx + ds = b_z`, `λ ∘ (W⁻¹ ds + W dz) = λ ∘ c`. For an SOC with
//! `s̄ = s/√(sᵀJs)`, `z̄ = z/√(zᵀJz)`, `γ = √((1 + z̄ᵀs̄)/2)`, `w̄ = (s̄ + J z̄)/(2γ)` and
//! `η = (sᵀJs / zᵀJz)^{1/4}`: `W = η [[w̄₀, w̄₁ᵀ], [w̄₁, I + w̄₁w̄₁ᵀ/(1 + w̄₀)]]`; `W⁻¹` is the same
//! with `1/η` and `-w̄₁`. For the orthant, `W = diag(√(s/z))`.
//!
//! The structure: in every space a few columns of G are dense (the coefficients ξ of the basis,
//! which every boundary sample sees) and the rest are local (the `r_i`, `t_i` of one sample).
//! Where each local column belongs to the rows of one sample, `ipm::clusters` eliminates them per
//! sample and the normal equations reduce to one dense product and one dense Cholesky on ξ.
//! Otherwise (the general path below) the
//! normal matrix is assembled as a sparse matrix whose dense block `Σ_b (W_b⁻¹G_b)ᵀ(W_b⁻¹G_b)`
//! restricted to the dense columns is one matrix product `RᵀR` over the stacked scaled rows; the
//! local pairs are scattered per cone. It is factored by faer's supernodal sparse Cholesky with
//! an AMD ordering computed once per problem (the pattern does not change between iterations):
//! the local variables are eliminated first and the dense block is a dense Cholesky at the end.
//!
//! Steps: with a linear objective (`P = 0`) and symmetric cones only, the primal `(x, s)` and
//! the dual `z` step apart, each to 99% of its own boundary (the residuals `Gx + s - h` and
//! `q + Gᵀz` are independent then); otherwise one step for both. On Lν's chord problems this
//! took a drag from 10-11 to 8-9 iterations.
//!
//! Between solves: the analysis of `G` (rows, clusters, distinct dense vectors), some 20 ms on
//! Lν's problem at |A| 300, is kept in a [`Prepared`] and reused when the next problem has the
//! same sizes, cones, `P`, pattern of `G` in the same entry order and the same values on the
//! dense columns (`Structure::refresh`); new values on local columns are written in where the
//! problem has sample clusters (on the general path any changed value means a new analysis).
//! For an [`EditableProblem`] of the lineage the kept analysis was made for, only its editable
//! entries are read (`Structure::rewrite`).
//!
//! Restarts: a solve from a restart point skips the default initial point, takes a first step
//! that only centres (σ = 1) and leaves the iterate after it as the next restart point, so that
//! a drag's restart points follow the drag at the carried μ; where that iterate is still far
//! from its own problem's feasible set (a restart whose first steps were short), the first
//! later iterate within relative residuals of 1e-3, down to a relative gap of 1e-5. A restart
//! whose first steps are shorter than 0.01 (1e-3 where it starts within a relative residual of
//! 0.02) is abandoned, retried from its point shifted into the cones' interior (abandoned in
//! turn at steps under 1e-3), and then solved from the default start.
//!
//! Infeasibility without a homogeneous embedding: at each iterate, `z` with `‖Gᵀz‖ ≤ ε |hᵀz|`,
//! `hᵀz < 0` certifies primal infeasibility, and `x` with `‖Px‖, ‖Gx + s‖ ≤ ε |qᵀx|`, `qᵀx < 0`
//! dual infeasibility (unboundedness); the iterates of an infeasible-start method diverge along
//! these certificates.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use faer::Side;
use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, SparseColMatRef, Triplet};
use nalgebra::DMatrix;

use crate::conic::{
    Clarabel, Cone, ConicProblem, ConicSolution, ConicSolver, EditableProblem, Prepared,
    SolveStatus, StartPoint,
};

mod clusters;
mod exponential;

/// Clarabel's reduced feasibility and gap tolerances, for `AlmostSolved`.
const REDUCED_FEAS: f64 = 1e-4;
const REDUCED_GAP: f64 = 5e-5;

/// Columns of G with more nonzeros than this are treated as dense.
const DENSE_COLUMN: usize = 16;

/// Iterative refinement of a Newton step stops at this residual of the KKT system, relative to
/// its right-hand side (after one solve the residual is near 1e-3 late in Lν's solves, after
/// two near 1e-8), with the dual part small enough (see [`CORRECTOR_ROUNDS`]), or when a round
/// no longer halves the residuals. Without exponential cones a residual up to the iterate's
/// relative gap is accepted as well: early in a solve a direction that exact gains nothing
/// (Lν's bench drags: 26 Newton solves a drag instead of 31 with this tolerance alone, the same
/// 10 iterations; H and Lψ drags take the same iterations). With exponential cones it cost
/// iterations (the first cage-150 Lν projection's cone solve 37 -> 72, against the rule of
/// [`CORRECTOR_ROUNDS`]).
const REFINE_TOL: f64 = 1e-8;
/// Solves of the predictor's (affine) Newton system: it sets only the step to the boundary and
/// the centring σ, which need no refinement (the same iteration counts on the bench drags).
const PREDICTOR_ROUNDS: usize = 1;
/// At most this many solves of the corrector's Newton system (the first and its refinements).
/// Refinement goes on until the system's residual meets [`REFINE_TOL`] and its first block,
/// what the step leaves in the dual residual, is below a tenth of the dual residual's
/// tolerance (or a hundredth of the dual residual now). With at most three solves and the
/// first test alone, the dual residual of late iterates could creep up once the gap had closed
/// (on a cage-150 Lν solve: 1.2e-8 at the iteration that met the gap, then 1e-7 to 6e-5 over
/// five more iterations, ending AlmostSolved); against that rule, the cone solve of the first
/// cage-150 Lν projection of the bench bend took 76 iterations instead of 37, its first drag 19
/// instead of 12, and the bench drags solved as often (31 solves a drag).
const CORRECTOR_ROUNDS: usize = 6;

/// The interior-point back end.
#[derive(Debug, Clone)]
pub struct Ipm {
    pub max_iter: u32,
    /// Absolute and relative duality gap tolerance.
    pub tol_gap: f64,
    /// Relative primal and dual residual tolerance.
    pub tol_feas: f64,
    /// Tolerance of the infeasibility certificates.
    pub tol_infeas: f64,
    /// When raised, the solve stops at the next iteration with `Cancelled`.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Print residuals and step lengths of every iteration to stderr.
    pub trace: bool,
    /// Used for problems with zero cones (equality rows), which this method does not handle,
    /// and (when `fallback_on_failure`) for problems it ends without a solution or a
    /// certificate of infeasibility on (`MaxIterations`, `NumericalError`).
    pub fallback: Clarabel,
    pub fallback_on_failure: bool,
    /// Eliminate the local variables per sample cluster (`ipm::clusters`) where the problem has
    /// that structure; `false` forces the general sparse path (for comparisons).
    pub local_elimination: bool,
    /// Solve the Lψ LP (28) by the warm-started simplex of [`crate::piecewise_linear`]
    /// ([`ConicSolver::vertex_lp`]); this IPM is its fallback.
    pub simplex_lp: bool,
}

impl Default for Ipm {
    fn default() -> Self {
        Self {
            max_iter: 100,
            tol_gap: 1e-8,
            tol_feas: 1e-8,
            tol_infeas: 1e-8,
            cancel: None,
            trace: false,
            fallback: Clarabel::default(),
            fallback_on_failure: true,
            local_elimination: true,
            simplex_lp: true,
        }
    }
}

/// The gap (absolute or relative) and relative residual tolerance of [`Ipm::interactive`],
/// against the default 1e-8 (clarabel's). The last iterations of a solve only take the gap
/// and residuals from about 1e-6 to 1e-8, and they need the most refinement of their Newton
/// steps (up to six solves). Drag series of the bench bend, 20 progressive drags after the
/// first, mean iterations at 1e-7 and at 1e-6: Lν at cage 50, 1° steps 10.3 -> 9.2, 2° steps
/// 12.8 -> 11.6; H, 1° steps 9.6 -> 7.3 (at 1e-8 Lν's 1° series took 11.2). The optimum moves
/// by less than 1e-5 relative (tested), less than the subsampling of `E_ν` moves it (+0.33% at
/// cage 50), and the certificate checks the bounds to 1e-4.
pub const INTERACTIVE_TOL: f64 = 1e-6;

impl Ipm {
    /// These settings with the interactive tolerances ([`INTERACTIVE_TOL`], also the
    /// fallback's): the editor's projections and the drag benches.
    pub fn interactive(mut self) -> Self {
        self.tol_gap = INTERACTIVE_TOL;
        self.tol_feas = INTERACTIVE_TOL;
        self.fallback.tol_gap = INTERACTIVE_TOL;
        self.fallback.tol_feas = INTERACTIVE_TOL;
        self
    }

    /// The same settings cancelled by `flag` (for this solver and its fallback).
    pub fn with_cancel(flag: Arc<AtomicBool>) -> Self {
        Self {
            cancel: Some(flag.clone()),
            fallback: Clarabel {
                cancel: Some(flag),
                ..Default::default()
            },
            ..Default::default()
        }
    }

    /// Whether the problem's cones are all handled here (otherwise the fallback solves it).
    pub fn handles(problem: &ConicProblem) -> bool {
        problem.cones.iter().all(|c| {
            matches!(
                c,
                Cone::Nonnegative(_) | Cone::SecondOrder(_) | Cone::Exponential
            )
        })
    }
}

/// One scaling block: a single orthant row, one second-order cone or one exponential cone.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Block {
    Orthant(usize),
    Soc { start: usize, dim: usize },
    Exp { start: usize },
}

impl Block {
    fn range(&self) -> std::ops::Range<usize> {
        match *self {
            Block::Orthant(i) => i..i + 1,
            Block::Soc { start, dim } => start..start + dim,
            Block::Exp { start } => start..start + 3,
        }
    }

    /// The barrier parameter: 1 for an orthant row and an SOC (in the Jordan-algebra
    /// normalisation `sᵀz = μ` on the central path), 3 for the exponential cone.
    fn degree(&self) -> f64 {
        match self {
            Block::Exp { .. } => 3.0,
            _ => 1.0,
        }
    }
}

/// The Nesterov-Todd scaling of one block.
#[derive(Debug, Clone)]
enum Scaling {
    /// `W = diag(d)`.
    Orthant(f64),
    /// `η` and `w̄`.
    Soc { eta: f64, w: Vec<f64> },
    /// The primal-dual scaling `H` of an exponential cone (see [`exponential`]).
    Exp(Box<exponential::ExpScaling>),
}

impl Scaling {
    /// `W u` (or `W⁻¹ u` when `inverse`), in place. For the exponential cone `W = L` with
    /// `LLᵀ = H`: what the normal matrix needs (`(W⁻¹)ᵀW⁻¹ = H⁻¹`); `W⁻²` and `W²` themselves are
    /// [`Scaling::inverse_squared`] and [`Scaling::squared`].
    fn apply(&self, u: &mut [f64], inverse: bool) {
        match self {
            Scaling::Exp(e) => {
                if inverse {
                    e.w_inverse(u)
                } else {
                    e.w(u)
                }
            }
            Scaling::Orthant(d) => u[0] *= if inverse { 1.0 / d } else { *d },
            Scaling::Soc { eta, w } => {
                let sign = if inverse { -1.0 } else { 1.0 };
                let scale = if inverse { 1.0 / eta } else { *eta };
                let w1u1: f64 = w[1..].iter().zip(&u[1..]).map(|(a, b)| a * b).sum();
                let u0 = u[0];
                let coef = sign * u0 + w1u1 / (1.0 + w[0]);
                u[0] = scale * (w[0] * u0 + sign * w1u1);
                for k in 1..u.len() {
                    u[k] = scale * (u[k] + coef * w[k]);
                }
            }
        }
    }
}

impl Scaling {
    /// `u ← W⁻² u` (`H⁻¹ u` for the exponential cone).
    fn inverse_squared(&self, u: &mut [f64]) {
        match self {
            Scaling::Exp(e) => e.h_solve(u),
            _ => {
                self.apply(u, true);
                self.apply(u, true);
            }
        }
    }

    /// `u ← W² u` (`H u` for the exponential cone).
    fn squared(&self, u: &mut [f64]) {
        match self {
            Scaling::Exp(e) => e.h_times(u),
            _ => {
                self.apply(u, false);
                self.apply(u, false);
            }
        }
    }
}

/// `u ∘ v` (Jordan product) on one block.
fn jordan(block: &Block, u: &[f64], v: &[f64], out: &mut [f64]) {
    match block {
        Block::Orthant(_) => out[0] = u[0] * v[0],
        // Not a Jordan algebra: the iteration never multiplies exponential blocks.
        Block::Exp { .. } => out.copy_from_slice(&[0.0; 3]),
        Block::Soc { .. } => {
            out[0] = u.iter().zip(v).map(|(a, b)| a * b).sum();
            for k in 1..u.len() {
                out[k] = u[0] * v[k] + v[0] * u[k];
            }
        }
    }
}

/// Solves `λ ∘ u = d` for `u` on one block.
fn jordan_divide(block: &Block, lambda: &[f64], d: &[f64], out: &mut [f64]) {
    match block {
        Block::Orthant(_) => out[0] = d[0] / lambda[0],
        Block::Exp { .. } => out.copy_from_slice(d),
        Block::Soc { .. } => {
            let l1d1: f64 = lambda[1..].iter().zip(&d[1..]).map(|(a, b)| a * b).sum();
            let det = lambda[0] * lambda[0] - lambda[1..].iter().map(|a| a * a).sum::<f64>();
            let u0 = (lambda[0] * d[0] - l1d1) / det;
            out[0] = u0;
            for k in 1..lambda.len() {
                out[k] = (d[k] - u0 * lambda[k]) / lambda[0];
            }
        }
    }
}

/// Largest `α` with `u + α du` in the block's cone (`u` interior), `f64::INFINITY` if unbounded.
fn max_step(block: &Block, u: &[f64], du: &[f64]) -> f64 {
    match block {
        // By backtracking in the iteration.
        Block::Exp { .. } => f64::INFINITY,
        Block::Orthant(_) => {
            if du[0] < 0.0 {
                -u[0] / du[0]
            } else {
                f64::INFINITY
            }
        }
        Block::Soc { .. } => {
            // f(α) = (u0 + α du0)² - |u1 + α du1|² = a α² + b α + c, c > 0.
            let a = du[0] * du[0] - du[1..].iter().map(|x| x * x).sum::<f64>();
            let b =
                2.0 * (u[0] * du[0] - u[1..].iter().zip(&du[1..]).map(|(x, y)| x * y).sum::<f64>());
            let c = (u[0] * u[0] - u[1..].iter().map(|x| x * x).sum::<f64>()).max(0.0);
            let disc = b * b - 4.0 * a * c;
            let mut best = f64::INFINITY;
            if a.abs() < 1e-14 * (b.abs() + c).max(1e-300) {
                if b < 0.0 {
                    best = -c / b;
                }
            } else if disc >= 0.0 {
                let sq = disc.sqrt();
                // Stable roots.
                let qq = -0.5 * (b + b.signum() * sq);
                for r in [qq / a, if qq != 0.0 { c / qq } else { f64::INFINITY }] {
                    if r > 0.0 {
                        best = best.min(r);
                    }
                }
            }
            // Leaving through the apex side: u0 + α du0 must stay positive.
            if du[0] < 0.0 {
                best = best.min(-u[0] / du[0]);
            }
            best
        }
    }
}

/// Whether a start point fits a problem: its sizes, `s` and `z` interior.
fn fits(st: &Structure, p: &StartPoint) -> bool {
    p.x.len() == st.n
        && p.s.len() == st.m
        && p.z.len() == st.m
        && st.blocks.iter().all(|b| {
            let r = b.range();
            interior(b, &p.s[r.clone()], false) && interior(b, &p.z[r], true)
        })
}

/// Whether `u` is in the interior of the block's cone (or of its dual, for the exponential cone:
/// the other cones are self-dual).
fn interior(block: &Block, u: &[f64], dual: bool) -> bool {
    match block {
        Block::Exp { .. } if dual => exponential::dual_interior(u),
        Block::Exp { .. } => exponential::primal_interior(u),
        _ => cone_violation(block, u) < 0.0,
    }
}

/// `inf{α : u + α e ∈ K}` on one block (negative when `u` is interior).
fn cone_violation(block: &Block, u: &[f64]) -> f64 {
    match block {
        Block::Orthant(_) => -u[0],
        Block::Soc { .. } => u[1..].iter().map(|x| x * x).sum::<f64>().sqrt() - u[0],
        // Started at the central point instead.
        Block::Exp { .. } => f64::NEG_INFINITY,
    }
}

/// The scaling point of `s`, `z` (both interior) and `λ = W z`; for the exponential cone the
/// primal-dual `H` (`None` if it is not positive definite).
fn nt_scaling(block: &Block, s: &[f64], z: &[f64], lambda: &mut [f64], mu: f64) -> Option<Scaling> {
    Some(match block {
        Block::Exp { .. } => {
            lambda.copy_from_slice(&[0.0; 3]);
            Scaling::Exp(Box::new(exponential::ExpScaling::new(s, z, mu)?))
        }
        Block::Orthant(_) => {
            let d = (s[0] / z[0]).sqrt();
            lambda[0] = (s[0] * z[0]).sqrt();
            Scaling::Orthant(d)
        }
        Block::Soc { dim, .. } => {
            let jnorm = |u: &[f64]| {
                (u[0] * u[0] - u[1..].iter().map(|x| x * x).sum::<f64>())
                    .max(1e-300)
                    .sqrt()
            };
            let (ns, nz) = (jnorm(s), jnorm(z));
            // s̄ = s / ‖s‖_J, z̄ = z / ‖z‖_J, γ = √((1 + s̄ᵀz̄) / 2).
            let dot: f64 = s.iter().zip(z).map(|(a, b)| a * b).sum::<f64>() / (ns * nz);
            let gamma = ((1.0 + dot) / 2.0).max(1e-300).sqrt();
            let mut w = vec![0.0; *dim];
            w[0] = (s[0] / ns + z[0] / nz) / (2.0 * gamma);
            for k in 1..*dim {
                w[k] = (s[k] / ns - z[k] / nz) / (2.0 * gamma);
            }
            let eta = (ns / nz).sqrt();
            let scaling = Scaling::Soc { eta, w };
            lambda.copy_from_slice(z);
            scaling.apply(lambda, false);
            scaling
        }
    })
}

/// The problem in the layout the iteration needs, and the normal matrix's fixed pattern.
struct Structure {
    n: usize,
    m: usize,
    blocks: Vec<Block>,
    /// Rows of G as flat CSR arrays (columns sorted), for the products with G and Gᵀ, and each entry's column
    /// position among its block's columns.
    row_ptr: Vec<usize>,
    col_idx: Vec<u32>,
    vals: Vec<f64>,
    local: Vec<u32>,
    /// Columns of each block (sorted, unique).
    block_cols: Vec<Vec<usize>>,
    /// Dense columns D and sparse (local) columns S, and each column's position in its set.
    dense: Vec<usize>,
    sparse: Vec<usize>,
    position: Vec<usize>,
    is_dense: Vec<bool>,
    /// Per block, the (local i, local j, value index) pairs of `M_SS` (lower triangle).
    block_pairs: Vec<Vec<(u32, u32, usize)>>,
    /// P's entries: (row, col, value) with row, col global.
    p_entries: Vec<(usize, usize, f64)>,
    /// The pattern of `M_SS` (lower) and its symbolic factorisation.
    pattern: Option<(SparseColMat<usize, f64>, SymbolicLlt<usize>)>,
    /// Value index of each diagonal entry of `M_SS`.
    diagonal: Vec<usize>,
    /// The dense block `Σ_b G_{b,D}ᵀ W_b⁻² G_{b,D}` as few rows of `R` as the structure allows.
    units: Vec<DenseUnit>,
    /// Rows of `R` (one per group, `|rows|` per cone unit).
    unit_rows: usize,
    /// The sample clusters, when the problem has that structure.
    clusters: Option<clusters::Clusters>,
    /// For each entry of the problem's `G` (in its order) its position in `vals`, when no two
    /// entries share a position ([`Structure::refresh`]).
    origin: Option<Vec<u32>>,
    /// The entries of the problem's `G` as given (kept only with `origin`).
    g_entries: Vec<(usize, usize, f64)>,
    /// The `local_elimination` it was built with.
    local_elimination: bool,
    /// The [`EditableProblem`] lineage whose fixed part this structure is of, where it was last
    /// made for one whose editable entries all lie on local columns of its clusters
    /// ([`Structure::rewrite`]).
    lineage: Option<u64>,
}

/// Rows of `R` with `RᵀR = Σ_b G_{b,D}ᵀ W_b⁻² G_{b,D}` (the dense block of the normal matrix).
#[derive(Debug, Clone)]
enum DenseUnit {
    /// Orthant blocks whose dense parts are multiples `c_b v` of one vector `v` (in the Lψ LP
    /// the four rows of `|Re l - a_i|` and the bounds `ln σ <= Re l <= ln Σ` share `v`): their sum
    /// `Σ_b (c_b / d_b)² v vᵀ` is one row. `members` holds `(block, c_b)`; `vector` is `v` over D.
    Group {
        members: Vec<(usize, f64)>,
        vector: Vec<f64>,
    },
    /// A cone whose rows `rows` (offsets in the block) carry dense entries `vectors` (one
    /// D-vector per row, concatenated): with `B = W⁻¹[:, rows]` and `BᵀB = LLᵀ`, the rows
    /// `Lᵀ vectors` — two rather than three for the SOCs of H, whose first row is local.
    Cone {
        block: usize,
        rows: Vec<usize>,
        vectors: Vec<f64>,
    },
}

/// The scaling blocks of `cones`, in order.
fn blocks_of(cones: &[Cone]) -> Result<Vec<Block>, String> {
    let mut blocks = Vec::new();
    let mut row = 0;
    for c in cones {
        match *c {
            Cone::Nonnegative(d) => blocks.extend((row..row + d).map(Block::Orthant)),
            Cone::SecondOrder(d) => blocks.push(Block::Soc { start: row, dim: d }),
            Cone::Exponential => blocks.push(Block::Exp { start: row }),
            _ => return Err("unsupported cone".into()),
        }
        row += c.dim();
    }
    Ok(blocks)
}

impl Structure {
    /// Makes this structure (of an earlier problem) that of `problem`, if it can: the same
    /// sizes, cones, `P` and pattern of `G` (entry by entry, in the same order), and the same
    /// values on the dense columns. Values on local columns may differ where the problem has
    /// sample clusters (Lν's chords move only the coefficients of `t_i`); they are written into
    /// the rows and the clusters. `false` leaves the structure unusable for `problem`.
    fn refresh(&mut self, problem: &ConicProblem) -> bool {
        self.lineage = None;
        let Some(origin) = &self.origin else {
            return false;
        };
        if problem.num_vars() != self.n
            || problem.h.len() != self.m
            || problem.g.entries.len() != self.g_entries.len()
            || problem.p.entries != self.p_entries
            || blocks_of(&problem.cones).ok().as_ref() != Some(&self.blocks)
        {
            return false;
        }
        // Entry by entry against the last problem's (one sequential pass).
        let mut changed = Vec::new();
        for (k, (new, old)) in problem.g.entries.iter().zip(&self.g_entries).enumerate() {
            if new.2.to_bits() != old.2.to_bits() || new.0 != old.0 || new.1 != old.1 {
                if new.0 != old.0 || new.1 != old.1 || self.is_dense[new.1] {
                    return false;
                }
                changed.push(k);
            }
        }
        if !changed.is_empty() {
            let Some(c) = self.clusters.as_mut() else {
                return false;
            };
            for k in changed {
                let (i, j, v) = problem.g.entries[k];
                self.vals[origin[k] as usize] = v;
                self.g_entries[k].2 = v;
                c.set_local(i, j, v);
            }
        }
        true
    }

    /// Makes this structure that of `problem`, which descends from the problem it was last made
    /// for ([`Self::adopt`]): only the editable entries are read, and those that changed are
    /// written into the rows and the clusters.
    fn rewrite(&mut self, problem: &EditableProblem) {
        let (Some(origin), Some(c)) = (&self.origin, self.clusters.as_mut()) else {
            return;
        };
        let entries = &problem.problem().g.entries;
        for &k in problem.editable() {
            let (i, j, v) = entries[k];
            if v.to_bits() != self.g_entries[k].2.to_bits() {
                self.vals[origin[k] as usize] = v;
                self.g_entries[k].2 = v;
                c.set_local(i, j, v);
            }
        }
    }

    /// Marks this structure, just made for `problem`, as that of its lineage when
    /// [`Self::rewrite`] can follow its edits: every editable entry has a position of its own
    /// and lies on a local column, and there are clusters to write it into (or nothing to edit).
    fn adopt(&mut self, problem: &EditableProblem) {
        let entries = &problem.problem().g.entries;
        let local = problem
            .editable()
            .iter()
            .all(|&k| k < entries.len() && !self.is_dense[entries[k].1]);
        let editable = problem.editable().is_empty() || self.clusters.is_some();
        self.lineage = (self.origin.is_some() && local && editable).then_some(problem.lineage());
    }

    /// The layout of `problem`; with `local_elimination`, by sample clusters where the problem
    /// has them.
    fn new(problem: &ConicProblem, local_elimination: bool) -> Result<Self, String> {
        let (n, m) = (problem.num_vars(), problem.h.len());
        let blocks = blocks_of(&problem.cones)?;
        let row = blocks.last().map_or(0, |b| b.range().end);
        if row != m {
            return Err(format!("the cones cover {row} rows but G has {m}"));
        }
        // Rows by a counting pass (the entries come in any order) that scatters them straight
        // into the CSR arrays, then each row sorted by column where it is not (Lν's cones
        // interleave their rows) and duplicates summed, compacting in place. (Through a
        // buffer of (column, value, entry) triples, 24 bytes an entry, the scatter and the rows
        // of the 3.4M entries of a cage-150 chord problem took 80 ms.)
        let mut row_ptr = vec![0usize; m + 1];
        for e in &problem.g.entries {
            row_ptr[e.0 + 1] += 1;
        }
        for i in 0..m {
            row_ptr[i + 1] += row_ptr[i];
        }
        let entries = problem.g.entries.len();
        let mut col_idx = vec![0u32; entries];
        let mut vals = vec![0.0f64; entries];
        // The entry (index into `problem.g.entries`) at each position.
        let mut entry_at = vec![0u32; entries];
        let mut origin = (entries < u32::MAX as usize).then(|| vec![0u32; entries]);
        {
            let mut slot = row_ptr.clone();
            for (k, &(i, j, v)) in problem.g.entries.iter().enumerate() {
                let p = slot[i];
                col_idx[p] = j as u32;
                vals[p] = v;
                entry_at[p] = k as u32;
                slot[i] += 1;
            }
        }
        let mut col_nnz = vec![0usize; n];
        let mut written = 0;
        let mut row_buffer: Vec<(u32, f64, u32)> = Vec::new();
        for i in 0..m {
            let (a, b) = (row_ptr[i], row_ptr[i + 1]);
            if !col_idx[a..b].is_sorted() {
                row_buffer.clear();
                row_buffer.extend((a..b).map(|e| (col_idx[e], vals[e], entry_at[e])));
                row_buffer.sort_unstable_by_key(|e| e.0);
                for (e, &(c, v, k)) in (a..b).zip(&row_buffer) {
                    (col_idx[e], vals[e], entry_at[e]) = (c, v, k);
                }
            }
            // Compaction: `written <= e`, so every entry is read before its place is reused.
            let row_start = written;
            for e in a..b {
                let (c, v, k) = (col_idx[e], vals[e], entry_at[e]);
                if written > row_start && col_idx[written - 1] == c {
                    vals[written - 1] += v;
                    origin = None;
                } else {
                    col_idx[written] = c;
                    vals[written] = v;
                    if let Some(o) = origin.as_mut() {
                        o[k as usize] = written as u32;
                    }
                    col_nnz[c as usize] += 1;
                    written += 1;
                }
            }
            row_ptr[i] = row_start;
        }
        row_ptr[m] = written;
        col_idx.truncate(written);
        vals.truncate(written);
        drop(entry_at);
        let row_cols = |r: usize| {
            col_idx[row_ptr[r]..row_ptr[r + 1]]
                .iter()
                .map(|&c| c as usize)
        };
        let is_dense: Vec<bool> = col_nnz.iter().map(|&c| c > DENSE_COLUMN).collect();
        let (mut dense, mut sparse, mut position) = (Vec::new(), Vec::new(), vec![0; n]);
        for j in 0..n {
            let set = if is_dense[j] { &mut dense } else { &mut sparse };
            position[j] = set.len();
            set.push(j);
        }
        let block_cols: Vec<Vec<usize>> = blocks
            .iter()
            .map(|b| match *b {
                // A row's columns are sorted and unique already.
                Block::Orthant(r) => row_cols(r).collect(),
                Block::Soc { .. } | Block::Exp { .. } => {
                    let mut cols: Vec<usize> = b.range().flat_map(row_cols).collect();
                    cols.sort_unstable();
                    cols.dedup();
                    cols
                }
            })
            .collect();
        let g_entries = if origin.is_some() {
            problem.g.entries.clone()
        } else {
            Vec::new()
        };
        if local_elimination {
            // The sample clusters need none of the general path's pattern.
            let mut st = Self {
                n,
                m,
                blocks,
                block_cols,
                dense,
                sparse,
                position,
                is_dense,
                block_pairs: Vec::new(),
                row_ptr,
                col_idx,
                local: Vec::new(),
                vals,
                p_entries: problem.p.entries.clone(),
                pattern: None,
                diagonal: Vec::new(),
                units: Vec::new(),
                unit_rows: 0,
                clusters: None,
                g_entries,
                origin,
                local_elimination,
                lineage: None,
            };
            if let Some(c) = clusters::Clusters::new(&st) {
                st.clusters = Some(c);
                return Ok(st);
            }
            // The general path, kept under the setting it was asked for.
            return Self::new(problem, false).map(|st| Self {
                local_elimination,
                ..st
            });
        }
        // The general path reads G row by row.
        let rows: Vec<Vec<(usize, f64)>> = (0..m)
            .map(|r| {
                (row_ptr[r]..row_ptr[r + 1])
                    .map(|e| (col_idx[e] as usize, vals[e]))
                    .collect()
            })
            .collect();
        // The pattern of M_SS (lower, in S positions): P, the sparse pairs of every block, the
        // diagonal.
        let ns = sparse.len();
        let mut pairs: Vec<(usize, usize)> = (0..ns).map(|k| (k, k)).collect();
        for &(i, j, _) in &problem.p.entries {
            if !is_dense[i] && !is_dense[j] {
                let (a, b) = (position[i], position[j]);
                pairs.push((a.max(b), a.min(b)));
            }
        }
        // The sparse columns of each block, as (local index, column): a block's pairs are
        // only among these (a block may see hundreds of dense columns).
        let block_sparse: Vec<Vec<(usize, usize)>> = block_cols
            .iter()
            .map(|cols| {
                cols.iter()
                    .enumerate()
                    .filter(|(_, c)| !is_dense[**c])
                    .map(|(a, &c)| (a, c))
                    .collect()
            })
            .collect();
        for sp in &block_sparse {
            for (k, &(_, ca)) in sp.iter().enumerate() {
                for &(_, cb) in &sp[..=k] {
                    let (pa, pb) = (position[ca], position[cb]);
                    pairs.push((pa.max(pb), pa.min(pb)));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let (pattern, block_pairs, diagonal) = if ns > 0 {
            let triplets: Vec<Triplet<usize, usize, f64>> = pairs
                .iter()
                .map(|&(i, j)| Triplet::new(i, j, 0.0))
                .collect();
            let pattern = SparseColMat::<usize, f64>::try_new_from_triplets(ns, ns, &triplets)
                .map_err(|e| format!("normal matrix pattern: {e:?}"))?;
            let index = |i: usize, j: usize| -> usize {
                let (i, j) = (i.max(j), i.min(j));
                let sym = pattern.symbolic();
                let start = sym.col_ptr()[j];
                let col = &sym.row_idx()[start..sym.col_ptr()[j + 1]];
                start + col.binary_search(&i).expect("pair in the pattern")
            };
            let block_pairs = block_sparse
                .iter()
                .map(|sp| {
                    let mut out = Vec::new();
                    for (k, &(a, ca)) in sp.iter().enumerate() {
                        for &(b, cb) in &sp[..=k] {
                            out.push((a as u32, b as u32, index(position[ca], position[cb])));
                        }
                    }
                    out
                })
                .collect();
            let diagonal = (0..ns).map(|k| index(k, k)).collect();
            let symbolic = SymbolicLlt::try_new(pattern.symbolic(), Side::Lower)
                .map_err(|e| format!("symbolic factorisation: {e:?}"))?;
            (Some((pattern, symbolic)), block_pairs, diagonal)
        } else {
            (None, vec![Vec::new(); blocks.len()], Vec::new())
        };
        let local: Vec<u32> = {
            let mut row_block = vec![0usize; m];
            for (b, block) in blocks.iter().enumerate() {
                for r in block.range() {
                    row_block[r] = b;
                }
            }
            rows.iter()
                .enumerate()
                .flat_map(|(i, r)| {
                    let cols = &block_cols[row_block[i]];
                    r.iter()
                        .map(move |e| cols.binary_search(&e.0).expect("column of the block") as u32)
                })
                .collect()
        };
        let (units, unit_rows) = dense_units(&blocks, &rows, &is_dense, &position, dense.len());
        Ok(Self {
            n,
            m,
            blocks,
            block_cols,
            dense,
            sparse,
            position,
            is_dense,
            block_pairs,
            row_ptr,
            col_idx,
            local,
            vals,
            p_entries: problem.p.entries.clone(),
            pattern,
            diagonal,
            units,
            unit_rows,
            clusters: None,
            g_entries,
            origin,
            local_elimination,
            lineage: None,
        })
    }

    fn gx(&self, x: &[f64]) -> Vec<f64> {
        if let Some(c) = &self.clusters {
            return c.gx(self, x);
        }
        (0..self.m)
            .map(|i| {
                let r = self.row_ptr[i]..self.row_ptr[i + 1];
                self.col_idx[r.clone()]
                    .iter()
                    .zip(&self.vals[r])
                    .map(|(&j, v)| v * x[j as usize])
                    .sum()
            })
            .collect()
    }

    /// `P x` from P's upper-triangle entries (by the clusters' dense block where there are
    /// clusters).
    fn p_times(&self, x: &[f64]) -> Vec<f64> {
        if let Some(c) = &self.clusters {
            return c.p_times(self, x);
        }
        let mut out = vec![0.0; x.len()];
        for &(i, j, v) in &self.p_entries {
            out[i] += v * x[j];
            if i != j {
                out[j] += v * x[i];
            }
        }
        out
    }

    fn gtz(&self, z: &[f64]) -> Vec<f64> {
        if let Some(c) = &self.clusters {
            return c.gtz(self, z);
        }
        let mut out = vec![0.0; self.n];
        for (i, &zi) in z.iter().enumerate().take(self.m) {
            if zi == 0.0 {
                continue;
            }
            let r = self.row_ptr[i]..self.row_ptr[i + 1];
            for (&j, v) in self.col_idx[r.clone()].iter().zip(&self.vals[r]) {
                out[j as usize] += v * zi;
            }
        }
        out
    }
}

/// The [`DenseUnit`]s of the blocks: orthant rows grouped by their dense part up to a factor
/// (exactly equal after division by the first entry), cones with the rows that carry dense
/// entries.
fn dense_units(
    blocks: &[Block],
    rows: &[Vec<(usize, f64)>],
    is_dense: &[bool],
    position: &[usize],
    nd: usize,
) -> (Vec<DenseUnit>, usize) {
    let mut units = Vec::new();
    let mut groups: std::collections::HashMap<Vec<(u32, u64)>, usize> =
        std::collections::HashMap::new();
    let dense_part = |r: usize| -> Vec<(usize, f64)> {
        rows[r]
            .iter()
            .filter(|e| is_dense[e.0] && e.1 != 0.0)
            .map(|e| (position[e.0], e.1))
            .collect()
    };
    let mut count = 0;
    for (b, block) in blocks.iter().enumerate() {
        match *block {
            Block::Orthant(r) => {
                let part = dense_part(r);
                let Some(&(_, c)) = part.first() else {
                    continue;
                };
                let key: Vec<(u32, u64)> = part
                    .iter()
                    .map(|&(p, v)| (p as u32, (v / c).to_bits()))
                    .collect();
                match groups.get(&key) {
                    Some(&u) => {
                        if let DenseUnit::Group { members, .. } = &mut units[u] {
                            members.push((b, c));
                        }
                    }
                    None => {
                        let mut vector = vec![0.0; nd];
                        for &(p, v) in &part {
                            vector[p] = v / c;
                        }
                        groups.insert(key, units.len());
                        units.push(DenseUnit::Group {
                            members: vec![(b, c)],
                            vector,
                        });
                        count += 1;
                    }
                }
            }
            Block::Soc { .. } | Block::Exp { .. } => {
                let (mut offsets, mut vectors) = (Vec::new(), Vec::new());
                for (k, r) in block.range().enumerate() {
                    let part = dense_part(r);
                    if part.is_empty() {
                        continue;
                    }
                    offsets.push(k);
                    let start = vectors.len();
                    vectors.resize(start + nd, 0.0);
                    for (p, v) in part {
                        vectors[start + p] = v;
                    }
                }
                if !offsets.is_empty() {
                    count += offsets.len();
                    units.push(DenseUnit::Cone {
                        block: b,
                        rows: offsets,
                        vectors,
                    });
                }
            }
        }
    }
    (units, count)
}

/// The triangular factor `R` (row-major, `k × k`, upper) of the QR factorisation of the `dim × k`
/// matrix `b` (columns concatenated), by Gram-Schmidt with one reorthogonalisation: `bᵀb = RᵀR`
/// without forming `bᵀb` (whose condition number is the square of `b`'s, which near the optimum
/// exceeds 1e16 for a cone's `W⁻¹`).
fn small_qr_r(b: &mut [f64], dim: usize, k: usize) -> Vec<f64> {
    let mut r = vec![0.0; k * k];
    for j in 0..k {
        for _ in 0..2 {
            for i in 0..j {
                let (head, tail) = b.split_at_mut(j * dim);
                let qi = &head[i * dim..(i + 1) * dim];
                let bj = &mut tail[..dim];
                let c = dot(qi, bj);
                r[i * k + j] += c;
                for (x, q) in bj.iter_mut().zip(qi) {
                    *x -= c * q;
                }
            }
        }
        let col = &mut b[j * dim..(j + 1) * dim];
        let norm = dot(col, col).sqrt();
        r[j * k + j] = norm;
        if norm > 0.0 {
            for x in col.iter_mut() {
                *x /= norm;
            }
        }
    }
    r
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm_inf(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The factored normal matrix `M = P + Gᵀ W⁻² G` of one iteration, in blocks over the dense
/// columns D and the local columns S: `M_SS` sparse (factored by faer), `M_DS` and `M_DD` dense,
/// and the Schur complement `M_DD - M_DS M_SS⁻¹ M_SD` factored by a dense Cholesky.
struct Normal<'a> {
    structure: &'a Structure,
    ss: Vec<f64>,
    ss_llt: Option<Llt<usize, f64>>,
    ds: DMatrix<f64>,
    dd: DMatrix<f64>,
    /// `M_SS⁻¹ M_SD`.
    z: DMatrix<f64>,
    /// The Schur complement's dense (blocked) Cholesky factor, by faer.
    schur: Option<DenseCholesky>,
}

impl<'a> Normal<'a> {
    /// Assembles and factors `M` for the scalings (the identity when `None`).
    fn new(structure: &'a Structure, scalings: Option<&[Scaling]>) -> Result<Self, String> {
        let st = structure;
        let (nd, ns) = (st.dense.len(), st.sparse.len());
        let mut ss = vec![0.0; st.pattern.as_ref().map_or(0, |p| p.0.compute_nnz())];
        let mut ds = DMatrix::<f64>::zeros(nd, ns);
        let mut dd = DMatrix::<f64>::zeros(nd, nd);
        let pos = &st.position;
        for &(i, j, v) in &st.p_entries {
            match (st.is_dense[i], st.is_dense[j]) {
                (true, true) => {
                    dd[(pos[i], pos[j])] += v;
                    if i != j {
                        dd[(pos[j], pos[i])] += v;
                    }
                }
                (true, false) => ds[(pos[i], pos[j])] += v,
                (false, true) => ds[(pos[j], pos[i])] += v,
                (false, false) => {
                    let sym = st.pattern.as_ref().expect("S nonempty").0.symbolic();
                    let (a, b) = (pos[i].max(pos[j]), pos[i].min(pos[j]));
                    let start = sym.col_ptr()[b];
                    let col = &sym.row_idx()[start..sym.col_ptr()[b + 1]];
                    ss[start + col.binary_search(&a).expect("in pattern")] += v;
                }
            }
        }
        // R: the rows of the dense units, so that Σ_b (W⁻¹G_b)ᵀ_D (W⁻¹G_b)_D = RᵀR.
        let dense_rows = st.unit_rows;
        let mut r = faer::Mat::<f64>::zeros(nd, dense_rows);
        fill_dense_rows(st, scalings, &mut r);
        let mut v = Vec::new();
        for (b, block) in st.blocks.iter().enumerate() {
            let cols = &st.block_cols[b];
            if cols.is_empty() {
                continue;
            }
            if cols.iter().all(|&c| st.is_dense[c]) {
                // Only dense columns: all of it is in the dense units.
                continue;
            }
            let range = block.range();
            let dim = range.len();
            // V = W⁻¹ G_b, dim × |cols|, column-major.
            v.clear();
            v.resize(dim * cols.len(), 0.0);
            for (k, row) in range.clone().enumerate() {
                for e in st.row_ptr[row]..st.row_ptr[row + 1] {
                    v[st.local[e] as usize * dim + k] = st.vals[e];
                }
            }
            if let Some(sc) = scalings {
                for c in 0..cols.len() {
                    sc[b].apply(&mut v[c * dim..(c + 1) * dim], true);
                }
            }
            for &(a, bb, idx) in &st.block_pairs[b] {
                let (a, bb) = (a as usize, bb as usize);
                ss[idx] += dot(&v[a * dim..(a + 1) * dim], &v[bb * dim..(bb + 1) * dim]);
            }
            if cols.iter().any(|&c| st.is_dense[c]) {
                // M_DS pairs of this block.
                for (c, &col) in cols.iter().enumerate() {
                    if st.is_dense[col] {
                        continue;
                    }
                    let vc = &v[c * dim..(c + 1) * dim];
                    for (c2, &col2) in cols.iter().enumerate() {
                        if st.is_dense[col2] {
                            ds[(pos[col2], pos[col])] += dot(vc, &v[c2 * dim..(c2 + 1) * dim]);
                        }
                    }
                }
            }
        }
        if nd > 0 && dense_rows > 0 {
            let gram = lower_gram(r.as_ref(), r.transpose());
            for a in 0..nd {
                for b in 0..=a {
                    dd[(a, b)] += gram[(a, b)];
                    if a != b {
                        dd[(b, a)] += gram[(a, b)];
                    }
                }
            }
        }
        // A small static regularisation relative to each diagonal entry, removed again by the
        // refinement in `solve`.
        let reg = |d: f64| d * 1e-12 + 1e-14;
        let ss_llt = match &st.pattern {
            Some((pattern, symbolic)) => {
                let mut regularised = ss.clone();
                for &k in &st.diagonal {
                    regularised[k] += reg(regularised[k].abs());
                }
                let mat = SparseColMatRef::new(pattern.symbolic(), &regularised);
                Some(
                    Llt::try_new_with_symbolic(symbolic.clone(), mat, Side::Lower)
                        .map_err(|e| format!("M_SS not positive definite: {e:?}"))?,
                )
            }
            None => None,
        };
        let mut z = DMatrix::<f64>::zeros(ns, nd);
        let mut schur_m = dd.clone();
        if let Some(llt) = &ss_llt
            && nd > 0
        {
            let mut zf = faer::Mat::<f64>::from_fn(ns, nd, |i, j| ds[(j, i)]);
            llt.solve_in_place_with_conj(faer::Conj::No, zf.as_mut());
            z = DMatrix::from_fn(ns, nd, |i, j| zf[(i, j)]);
            // M_DS Z over the columns of M_DS that are not zero (local variables that never
            // meet a dense column, such as the r_i of H, drop out).
            let live: Vec<usize> = (0..ns)
                .filter(|&c| (0..nd).any(|d| ds[(d, c)] != 0.0))
                .collect();
            let dsl = faer::Mat::<f64>::from_fn(nd, live.len(), |d, k| ds[(d, live[k])]);
            let zl = faer::Mat::<f64>::from_fn(live.len(), nd, |k, d| zf[(live[k], d)]);
            let prod = lower_gram(dsl.as_ref(), zl.as_ref());
            for a in 0..nd {
                for b in 0..=a {
                    schur_m[(a, b)] -= prod[(a, b)];
                    if a != b {
                        schur_m[(b, a)] -= prod[(a, b)];
                    }
                }
            }
        }
        for k in 0..nd {
            schur_m[(k, k)] += reg(dd[(k, k)].abs());
        }
        let schur = if nd > 0 {
            let m = faer::Mat::<f64>::from_fn(nd, nd, |i, j| schur_m[(i, j)]);
            Some(DenseCholesky::new(m)?)
        } else {
            None
        };
        Ok(Self {
            structure,
            ss,
            ss_llt,
            ds,
            dd,
            z,
            schur,
        })
    }

    /// `M x` with the exact (unregularised) blocks.
    fn times(&self, x: &[f64]) -> Vec<f64> {
        let st = self.structure;
        let xd = gather(x, &st.dense);
        let xs = gather(x, &st.sparse);
        let mut out = vec![0.0; x.len()];
        let yd = &self.dd * &xd + &self.ds * &xs;
        let mut ys = self.ds.tr_mul(&xd);
        if let Some((pattern, _)) = &st.pattern {
            let sym = pattern.symbolic();
            for j in 0..st.sparse.len() {
                for k in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
                    let i = sym.row_idx()[k];
                    ys[i] += self.ss[k] * xs[j];
                    if i != j {
                        ys[j] += self.ss[k] * xs[i];
                    }
                }
            }
        }
        for (k, &c) in st.dense.iter().enumerate() {
            out[c] = yd[k];
        }
        for (k, &c) in st.sparse.iter().enumerate() {
            out[c] = ys[k];
        }
        out
    }

    /// One solve with the regularised factors.
    fn raw(&self, b: &[f64]) -> Vec<f64> {
        let st = self.structure;
        let bd = gather(b, &st.dense);
        let mut xs = gather(b, &st.sparse);
        if let Some(llt) = &self.ss_llt {
            let mut col = faer::Mat::<f64>::from_fn(xs.len(), 1, |i, _| xs[i]);
            llt.solve_in_place_with_conj(faer::Conj::No, col.as_mut());
            for i in 0..xs.len() {
                xs[i] = col[(i, 0)];
            }
        }
        let mut out = vec![0.0; b.len()];
        if let Some(schur) = &self.schur {
            let mut xd = bd - &self.ds * &xs;
            schur.solve_in_place(xd.as_mut_slice());
            xs -= &self.z * &xd;
            for (k, &c) in st.dense.iter().enumerate() {
                out[c] = xd[k];
            }
        }
        for (k, &c) in st.sparse.iter().enumerate() {
            out[c] = xs[k];
        }
        out
    }

    /// Solves `M x = b` with up to three steps of iterative refinement.
    fn solve(&self, b: &[f64]) -> Vec<f64> {
        let mut x = self.raw(b);
        let bnorm = norm_inf(b).max(1e-300);
        for _ in 0..3 {
            let mx = self.times(&x);
            let res: Vec<f64> = b.iter().zip(&mx).map(|(a, c)| a - c).collect();
            if norm_inf(&res) <= 1e-14 * bnorm {
                break;
            }
            let dx = self.raw(&res);
            for (xi, d) in x.iter_mut().zip(dx) {
                *xi += d;
            }
        }
        x
    }
}

/// Writes the rows of the [`DenseUnit`]s, scaled by the blocks' `W⁻¹` (the identity when
/// `scalings` is `None`), into the columns of `r` (`nd × unit_rows`).
fn fill_dense_rows(st: &Structure, scalings: Option<&[Scaling]>, r: &mut faer::Mat<f64>) {
    let nd = st.dense.len();
    let mut next = 0;
    for unit in &st.units {
        match unit {
            DenseUnit::Group { members, vector } => {
                let weight: f64 = members
                    .iter()
                    .map(|&(b, c)| match scalings.map(|sc| &sc[b]) {
                        Some(Scaling::Orthant(d)) => (c / d) * (c / d),
                        _ => c * c,
                    })
                    .sum();
                let w = weight.sqrt();
                let col = r.col_mut(next);
                for (out, v) in col.iter_mut().zip(vector) {
                    *out = w * v;
                }
                next += 1;
            }
            DenseUnit::Cone {
                block,
                rows,
                vectors,
            } => {
                let dim = st.blocks[*block].range().len();
                let k = rows.len();
                // B = W⁻¹[:, rows] column by column and its QR factor: BᵀB = R̃ᵀR̃.
                let mut bcols = vec![0.0; dim * k];
                for (a, &row) in rows.iter().enumerate() {
                    let col = &mut bcols[a * dim..(a + 1) * dim];
                    col[row] = 1.0;
                    if let Some(sc) = scalings {
                        sc[*block].apply(col, true);
                    }
                }
                let rt = small_qr_r(&mut bcols, dim, k);
                // Row a of the output: Σ_{b >= a} R̃[a][b] vectors[b].
                for a in 0..k {
                    let mut col = r.col_mut(next + a);
                    for b in a..k {
                        let f = rt[a * k + b];
                        let vb = &vectors[b * nd..(b + 1) * nd];
                        for (p, v) in vb.iter().enumerate() {
                            if *v != 0.0 {
                                col[p] += f * v;
                            }
                        }
                    }
                }
                next += k;
            }
        }
    }
    debug_assert_eq!(next, st.unit_rows);
}

/// The factored normal matrix: by cluster elimination where the problem allows it, else by the
/// general split into a sparse local block and a dense Schur complement.
enum Factor<'a> {
    General(Normal<'a>),
    Clustered(clusters::Factored<'a>),
}

impl Factor<'_> {
    /// `dx` with `M dx = e1 + Gᵀu`, and `G dx`.
    fn reduced(&self, st: &Structure, e1: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        match self {
            Factor::Clustered(c) => c.reduced(e1, u),
            Factor::General(_) => {
                let gtu = st.gtz(u);
                let rhs: Vec<f64> = e1.iter().zip(&gtu).map(|(a, b)| a + b).collect();
                let dx = self.raw(&rhs);
                let gdx = st.gx(&dx);
                (dx, gdx)
            }
        }
    }
}

impl<'a> Factor<'a> {
    fn new(st: &'a Structure, scalings: Option<&[Scaling]>) -> Result<Self, String> {
        Ok(match &st.clusters {
            Some(c) => Factor::Clustered(clusters::Factored::new(st, c, scalings)?),
            None => Factor::General(Normal::new(st, scalings)?),
        })
    }

    /// One solve with the factors.
    fn raw(&self, b: &[f64]) -> Vec<f64> {
        match self {
            Factor::General(n) => n.raw(b),
            Factor::Clustered(c) => c.raw(b),
        }
    }

    /// `M x = b` with refinement, for the factors of the identity scaling (the initial point):
    /// `M = P + GᵀG`.
    fn solve_identity(&self, st: &Structure, b: &[f64]) -> Vec<f64> {
        match self {
            Factor::General(n) => n.solve(b),
            Factor::Clustered(c) => {
                let mut x = c.raw(b);
                let bnorm = norm_inf(b).max(1e-300);
                for _ in 0..3 {
                    let gtgx = st.gtz(&st.gx(&x));
                    let px = st.p_times(&x);
                    let res: Vec<f64> = (0..b.len()).map(|j| b[j] - px[j] - gtgx[j]).collect();
                    if norm_inf(&res) <= 1e-14 * bnorm {
                        break;
                    }
                    for (xi, d) in x.iter_mut().zip(c.raw(&res)) {
                        *xi += d;
                    }
                }
                x
            }
        }
    }
}

/// A dense Cholesky factor `M = LLᵀ` (faer's blocked factorisation), solved by plain
/// substitution: a right-hand side at a time, faer's blocked triangular solve spends more in
/// its kernels' setup than the `n²` flops.
struct DenseCholesky {
    /// `L` in the lower triangle (column-major; the upper triangle is not read).
    l: faer::Mat<f64>,
}

/// Cholesky factors of this order and more are computed by blocks, two threads sharing the
/// off-diagonal solve and the update of the second diagonal block (see
/// [`DenseCholesky::new`]).
const SPLIT_CHOLESKY: usize = 400;

/// `LLᵀ = A` in place on the lower triangle of `a`, by faer on one thread.
fn cholesky_in_place(a: faer::MatMut<'_, f64>) -> Result<(), String> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor;
    let mut buffer = MemBuffer::new(factor::cholesky_in_place_scratch::<f64>(
        a.nrows(),
        faer::Par::Seq,
        Default::default(),
    ));
    factor::cholesky_in_place(
        a,
        Default::default(),
        faer::Par::Seq,
        MemStack::new(&mut buffer),
        Default::default(),
    )
    .map(|_| ())
    .map_err(|e| format!("the Schur complement is not positive definite: {e:?}"))
}

impl DenseCholesky {
    /// Factors `M` (its lower triangle) in place. From order [`SPLIT_CHOLESKY`], by 2×2
    /// blocks: `L₁₁ = chol(M₁₁)`, `L₂₁ = M₂₁ L₁₁⁻ᵀ` (its rows in two halves, one per thread),
    /// `M₂₂ - L₂₁L₂₁ᵀ` (its rows split where the two parts take equal work), `L₂₂` of that.
    /// The blocks are the same whichever thread runs them, so the factor is too.
    fn new(mut m: faer::Mat<f64>) -> Result<Self, String> {
        let n = m.nrows();
        if n < SPLIT_CHOLESKY {
            cholesky_in_place(m.as_mut())?;
            return Ok(Self { l: m });
        }
        let h = n / 2;
        let rest = n - h;
        let (mut top, bottom) = m.as_mut().split_at_row_mut(h);
        cholesky_in_place(top.as_mut().submatrix_mut(0, 0, h, h))?;
        let l11 = top.as_ref().submatrix(0, 0, h, h);
        let (mut l21, mut m22) = bottom.split_at_col_mut(h);
        // L₁₁ L₂₁ᵀ = M₂₁ᵀ, the columns of L₂₁ᵀ (rows of L₂₁) in two halves.
        {
            let (first, second) = l21.as_mut().transpose_mut().split_at_col_mut(rest / 2);
            let solve = |x: faer::MatMut<'_, f64>| {
                faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                    l11,
                    x,
                    faer::Par::Seq,
                )
            };
            crate::parallel::join(true, || solve(first), || solve(second));
        }
        // M₂₂ ← M₂₂ - L₂₁L₂₁ᵀ on the lower triangle: rows 0..r of it (r²/2 products) on one
        // thread, the rest ((rest - r) r + (rest - r)²/2) on the other, r = rest/√2.
        {
            let l21 = l21.as_ref();
            let r = (rest as f64 / std::f64::consts::SQRT_2) as usize;
            let (upper, mut lower) = m22.as_mut().split_at_row_mut(r);
            let lower_triangle = |dst: faer::MatMut<'_, f64>, rows: faer::MatRef<'_, f64>| {
                add_lower_gram(dst, rows, rows.transpose(), -1.0)
            };
            crate::parallel::join(
                true,
                || lower_triangle(upper.submatrix_mut(0, 0, r, r), l21.subrows(0, r)),
                || {
                    let below = l21.subrows(r, rest - r);
                    let (left, right) = lower.as_mut().split_at_col_mut(r);
                    faer::linalg::matmul::matmul(
                        left,
                        faer::Accum::Add,
                        below,
                        l21.subrows(0, r).transpose(),
                        -1.0,
                        faer::Par::Seq,
                    );
                    lower_triangle(right.submatrix_mut(0, 0, rest - r, rest - r), below);
                },
            );
        }
        cholesky_in_place(m22)?;
        Ok(Self { l: m })
    }

    /// `x ← M⁻¹ x`: `L y = x` column by column, then `Lᵀ x = y` by dot products with the
    /// columns (both contiguous).
    fn solve_in_place(&self, x: &mut [f64]) {
        let n = self.l.nrows();
        for j in 0..n {
            let col = self.l.col_as_slice(j);
            x[j] /= col[j];
            let xj = x[j];
            for (xi, lij) in x[j + 1..].iter_mut().zip(&col[j + 1..]) {
                *xi -= lij * xj;
            }
        }
        for i in (0..n).rev() {
            let col = self.l.col_as_slice(i);
            let v = x[i] - dot(&col[i + 1..], &x[i + 1..]);
            x[i] = v / col[i];
        }
    }
}

/// `out += alpha A B` on the lower triangle (which the callers know to be symmetric), by faer.
fn add_lower_gram(
    out: faer::MatMut<'_, f64>,
    a: faer::MatRef<'_, f64>,
    b: faer::MatRef<'_, f64>,
    alpha: f64,
) {
    faer::linalg::matmul::triangular::matmul(
        out,
        faer::linalg::matmul::triangular::BlockStructure::TriangularLower,
        faer::Accum::Add,
        a,
        faer::linalg::matmul::triangular::BlockStructure::Rectangular,
        b,
        faer::linalg::matmul::triangular::BlockStructure::Rectangular,
        alpha,
        faer::Par::Seq,
    );
}

/// The lower triangle of `A B` (which the callers know to be symmetric), by faer.
pub(crate) fn lower_gram(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> faer::Mat<f64> {
    let mut out = faer::Mat::<f64>::zeros(a.nrows(), b.ncols());
    add_lower_gram(out.as_mut(), a, b, 1.0);
    out
}

/// The entries of `x` at `idx`.
fn gather(x: &[f64], idx: &[usize]) -> nalgebra::DVector<f64> {
    nalgebra::DVector::from_iterator(idx.len(), idx.iter().map(|&i| x[i]))
}

impl ConicSolver for Ipm {
    fn vertex_lp(&self) -> bool {
        self.simplex_lp
    }

    fn solve(&self, problem: &ConicProblem) -> ConicSolution {
        self.solve_from(problem, None)
    }

    fn solve_from(&self, problem: &ConicProblem, start: Option<&StartPoint>) -> ConicSolution {
        self.solve_prepared(problem, start, &Prepared::default())
    }

    fn solve_prepared(
        &self,
        problem: &ConicProblem,
        start: Option<&StartPoint>,
        prepared: &Prepared,
    ) -> ConicSolution {
        self.solve_kept(problem, None, start, prepared)
    }

    /// A kept problem of the lineage the kept structure was last made for is read only at its
    /// editable entries: at |A| 300 that skips a 2.8 ms pass over G per Lν drag, at cage 150
    /// 16 ms.
    fn solve_editable(
        &self,
        problem: &EditableProblem,
        start: Option<&StartPoint>,
        prepared: &Prepared,
    ) -> ConicSolution {
        self.solve_kept(problem.problem(), Some(problem), start, prepared)
    }
}

impl Ipm {
    /// A solve with the structure kept in `prepared` where it applies: rewritten at the
    /// editable entries for a problem of its lineage (`editable`), else refreshed against the
    /// whole of `G`, else built anew.
    fn solve_kept(
        &self,
        problem: &ConicProblem,
        editable: Option<&EditableProblem>,
        start: Option<&StartPoint>,
        prepared: &Prepared,
    ) -> ConicSolution {
        if !Ipm::handles(problem) {
            return self.fallback.solve(problem);
        }
        // On the crate's threads (see `parallel`).
        crate::parallel::install(|| {
            let _flush = crate::denormals::FlushDenormals::new();
            let clock = Instant::now();
            let n = problem.num_vars();
            let fail = |status, iterations| ConicSolution {
                status,
                x: vec![0.0; n],
                z: vec![],
                s: vec![],
                iterations,
                objective: f64::NAN,
                seconds: clock.elapsed().as_secs_f64(),
                backend: "ipm",
                restart: None,
                restarted: false,
            };
            // The last solve's structure where it applies (a drag), else a new one.
            let kept = prepared
                .take()
                .and_then(|b| b.downcast::<Structure>().ok())
                .filter(|st| st.local_elimination == self.local_elimination)
                .and_then(|mut st| {
                    let same = editable.is_some_and(|e| st.lineage == Some(e.lineage()));
                    match editable {
                        Some(e) if same => st.rewrite(e),
                        _ if !st.refresh(problem) => return None,
                        _ => {}
                    }
                    Some(st)
                });
            let mut st = match kept {
                Some(st) => *st,
                None => match Structure::new(problem, self.local_elimination) {
                    Ok(s) => s,
                    Err(_) => return fail(SolveStatus::NumericalError, 0),
                },
            };
            if let Some(e) = editable
                && st.lineage != Some(e.lineage())
            {
                st.adopt(e);
            }
            let start = start.filter(|p| fits(&st, p));
            // Iterations are counted from `first` (a failed restart's).
            let run = |start: Option<&StartPoint>, first: u32, from_shifted: bool| match iterate(
                self,
                problem,
                &st,
                start,
                from_shifted,
            ) {
                Ok(((status, x, s, z, iterations), restart)) => ConicSolution {
                    status,
                    objective: problem.objective(&x),
                    x,
                    z,
                    s,
                    iterations: first + iterations,
                    seconds: clock.elapsed().as_secs_f64(),
                    backend: "ipm",
                    restart,
                    restarted: start.is_some(),
                },
                Err(iterations) => fail(SolveStatus::NumericalError, first + iterations),
            };
            let failed = |s: &ConicSolution| {
                matches!(
                    s.status,
                    SolveStatus::MaxIterations | SolveStatus::NumericalError
                )
            };
            let mut own = run(start, 0, false);
            // A restart that fails is retried from its point moved into the cones' interior
            // (`shifted`), then from the default start, before the fallback.
            if let Some(p) = start.filter(|_| failed(&own)) {
                own = run(Some(&shifted(&st, p)), own.iterations, true);
            }
            if start.is_some() && failed(&own) {
                own = run(None, own.iterations, false);
            }
            prepared.put(Box::new(st));
            if self.fallback_on_failure && failed(&own) {
                let mut sol = self.fallback.solve(problem);
                sol.iterations += own.iterations;
                sol.seconds = clock.elapsed().as_secs_f64();
                sol.backend = "ipm+clarabel";
                return sol;
            }
            own
        })
    }
}

type Iterate = (SolveStatus, Vec<f64>, Vec<f64>, Vec<f64>, u32);
/// `(x, s, z)`.
type Point = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The predictor-corrector iteration from `start` (when it fits: the same sizes, `s` and `z`
/// interior) or the default start; `Err(iterations)` on a numerical failure. With the result,
/// the iterate [`RestartChoice`] keeps, to start later solves of problems of the same shape.
/// `from_shifted`: the start is an abandoned restart point moved into the cones' interior
/// ([`shifted`]).
fn iterate(
    settings: &Ipm,
    problem: &ConicProblem,
    st: &Structure,
    start: Option<&StartPoint>,
    from_shifted: bool,
) -> Result<(Iterate, Option<StartPoint>), u32> {
    let mut restart = None;
    let result = iterate_from(settings, problem, st, start, from_shifted, &mut restart)?;
    Ok((result, restart))
}

/// The relative gap at which an iterate is kept as the restart point of later solves: the
/// first iterate after the first step at this gap or below. A restarted solve's first step only
/// centres (σ = 1), so its point is normally the iterate right after that step: a point of its
/// own problem at the start's μ. Restart points then follow a drag instead of ageing, and do
/// not creep towards the optimum (on Lν's progressive 1° drags at |A| 300 the restarts had
/// taken 10, 12, 14, 17 iterations and then been abandoned, 26, as the first point aged; now
/// 10-13, with one restart in eight still abandoned). On the bench bend's drags (1° and 10°
/// steps) a restart at 1e-4 took the H and ψ solves from 9-14 to 2-7 iterations; at 1e-3 to
/// 5-8; at 1e-6 some solves took more than from cold.
const RESTART_GAP: f64 = 1e-4;
/// And at relative primal and dual residuals of at most this. A restart whose first steps
/// crawl (steps of 0.02-0.2 on Lν's chord problem) leaves the iterate after its first step,
/// which still carries most of the last drag's residual, and the next drag restarts with that
/// residual and its own: crawls came in runs. An iterate this close to its own problem's
/// feasible set is a point whose residual for the next problem is that drag's change alone.
/// Lν drags of the bench bend from 330°, mean iterations after the first (40 drags at cage 50
/// in steps of 0.5°, 0.75°, 1°, 1.5°, 2°, 2.5°, 3°; 25 at cage 150 in steps of 1° and 2°):
/// without it 9.9, 11.1, 11.5, 12.9, 14.1, 16.6, 17.2 and 11.5, 15.6; with it 9.5, 9.7, 10.1,
/// 12.7, 13.3, 17.2, 16.9 and 11.1, 15.2 (at 3e-3 and 5e-4 no better than without); with
/// [`RESTART_MIN_STEP_NEAR`] as well 9.2, 9.7, 10.1, 10.9, 11.8, 15.2, 16.1 and 10.3,
/// 15.1. H and Lψ drags take the same iterations either way.
const RESTART_RESIDUAL: f64 = 1e-3;
/// Below this relative gap the first iterate at [`RESTART_GAP`] stays the restart point, so
/// that restart points do not creep towards the optimum (a restart far below its problem's
/// central path crawls).
const RESTART_FLOOR: f64 = 1e-5;
/// Which iterate of a solve becomes its restart point: the first at [`RESTART_GAP`], replaced
/// once by the first within [`RESTART_RESIDUAL`] above [`RESTART_FLOOR`].
#[derive(Debug, Default)]
struct RestartChoice {
    /// Whether an iterate has been kept.
    kept: bool,
    /// Whether the choice is final (an iterate within the residual bound kept, or the floor
    /// passed).
    done: bool,
}

impl RestartChoice {
    /// Whether the iterate at relative gap `rel_gap` and relative residual `residual` (the
    /// larger of primal and dual) replaces the restart point kept so far.
    fn offer(&mut self, rel_gap: f64, residual: f64) -> bool {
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

/// A restart is abandoned when one of its first [`RESTART_TRIAL`] steps is shorter than this
/// (the crawl it guards against, a ψ step in the editor, took steps of 1e-7; at 0.05 a second
/// Lν drag gave up a restart at a step of 0.045 for a cold solve of 28 iterations instead of
/// 11), or than [`RESTART_MIN_STEP_NEAR`] where it starts near its problem or from a
/// [`shifted`] point.
const RESTART_MIN_STEP: f64 = 0.01;
/// A restart whose relative residual at its start is at most this is near its problem: its
/// first steps may be as short as [`RESTART_MIN_STEP_NEAR`]. Lν's drags start at 5e-3 to 1e-2,
/// and restarts with first steps of 1e-3 to 1e-2 mostly recover within a few iterations.
/// Farther restarts with such steps do not: the random problems' restarts far from their
/// problem took 26 iterations against 8 cold, and Lν's point grown to a larger working set
/// (3.3e-2) 35 against 19. A [`shifted`] point, whose dual residual the shift makes large
/// (0.33 where its point started at 9e-3), is held to the near threshold too: the editor's
/// tight-bounds nudge at cage 50, whose restart an L1 pair's flip blocked at a step of 4e-7,
/// then took 25 iterations instead of 31 (the shifted point had been abandoned at a step of
/// 5e-3 for a cold solve).
const RESTART_NEAR: f64 = 0.02;
/// The bench bend's 40-drag series (with [`RESTART_RESIDUAL`]) took 9.7, 10.1, 10.9, 13.3,
/// 16.9 iterations a drag in steps of 0.75°, 1°, 1.5°, 2°, 3° with the restarts near their
/// problem abandoned at 0.01 as the far ones are; at 1e-3 9.7, 10.1, 10.9, 11.8, 16.1 (at 3e-3
/// 9.7, 9.7, 11.5, 13.0, 16.0; at 1e-4 as at 1e-3 but 15.6 at 3°).
const RESTART_MIN_STEP_NEAR: f64 = 1e-3;
const RESTART_TRIAL: u32 = 3;

/// How far [`shifted`] moves an abandoned restart point, in units of `√μ`.
const RESTART_SHIFT: f64 = 10.0;

/// An abandoned restart point with `s` and `z` moved by `RESTART_SHIFT √μ` along each cone's
/// identity (`e` of the orthant, `(1, 0, …)` of a second-order cone), `x` kept: far enough
/// from the boundary that the first steps are long, near enough to keep what `x` knows. In
/// nudges of a cage vertex of the bench bend (Lν, bounds 0.7/1.3/0.2, the `drag_timing`
/// example) restarts were abandoned at steps of 9e-3 for cold solves of 25-29 iterations; from
/// the shifted point they take 17-19 (10√μ; √μ: no better than cold, 100√μ: 20-22). In the
/// editor's tight-bounds nudge at cage 50 its first step was 5e-3, short of the 0.01 asked of
/// other starts that far from their problem: it is abandoned only below 1e-3 (see
/// [`RESTART_NEAR`]).
fn shifted(st: &Structure, p: &StartPoint) -> StartPoint {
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

/// The default initial point of [`iterate_from`]; `Err(0)` when its factorisation fails.
fn initial_point(problem: &ConicProblem, st: &Structure) -> Result<Point, u32> {
    let (n, m) = (st.n, st.m);
    let (q, h) = (&problem.q, &problem.h);
    let normal = Factor::new(st, None).map_err(|_| 0u32)?;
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
    Ok((x, s, z))
}

fn iterate_from(
    settings: &Ipm,
    problem: &ConicProblem,
    st: &Structure,
    start: Option<&StartPoint>,
    from_shifted: bool,
    restart: &mut Option<StartPoint>,
) -> Result<Iterate, u32> {
    let (n, m) = (st.n, st.m);
    let q = &problem.q;
    let h = &problem.h;
    let degree: f64 = st.blocks.iter().map(Block::degree).sum();
    // Problems with exponential cones keep no restart point: on Lν's drags a restart took 55-100
    // iterations where a cold start takes 26-33 (the nonsymmetric scaling recentres slowly).
    let exponential = st.blocks.iter().any(|b| matches!(b, Block::Exp { .. }));
    let separable = !exponential && problem.p.entries.iter().all(|e| e.2 == 0.0);
    // The start when it fits, else the initial point: x minimises ½xᵀPx + qᵀx + ½|Gx - h|²,
    // s = h - Gx, z = Gx - h, each shifted into the cone.
    let start = start.filter(|p| fits(st, p));
    let restarted = start.is_some();
    let (mut x, mut s, mut z) = match start {
        Some(p) => (p.x.clone(), p.s.clone(), p.z.clone()),
        None => initial_point(problem, st)?,
    };
    let (hnorm, qnorm) = (norm_inf(h).max(1.0), norm_inf(q).max(1.0));
    let mut lambda = vec![0.0; m];
    let mut best: Option<(Vec<f64>, Vec<f64>, Vec<f64>)> = None;
    let mut stalled = 0;
    // The smallest relative gap seen, and since when it has not improved by 10%.
    let (mut best_gap, mut since_best) = (f64::INFINITY, 0u32);
    // `G x` and `Gᵀ z` carried from the last step (see its end).
    let mut carried: Option<(Vec<f64>, Vec<f64>)> = None;
    let mut choice = RestartChoice::default();
    // The start's relative residual (see RESTART_NEAR).
    let mut start_residual = f64::INFINITY;
    // On a numerical failure or the iteration cap: the last iterate within the reduced
    // tolerances, if any.
    let give_up = |best: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>, iteration: u32| match best {
        Some((x, s, z)) => Ok((SolveStatus::AlmostSolved, x, s, z, iteration)),
        None => Err(iteration),
    };
    for iteration in 0..settings.max_iter {
        if settings
            .cancel
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
        {
            return Ok((SolveStatus::Cancelled, x, s, z, iteration));
        }
        let px = st.p_times(&x);
        let was_carried = carried.is_some();
        let (mut gx, mut gtz) = carried.take().unwrap_or_else(|| (st.gx(&x), st.gtz(&z)));
        let xpx = dot(&x, &px);
        let pobj = 0.5 * xpx + dot(q, &x);
        let dobj = -0.5 * xpx - dot(h, &z);
        let gap = dot(&s, &z);
        let rel_gap = gap / pobj.abs().min(dobj.abs()).max(1.0);
        // The residuals and their relative sizes (as clarabel measures them: relative to the
        // terms they balance; with a constraint that has no interior, a bound met with equality
        // at the optimum, its multiplier grows without bound and ‖Gᵀz‖ with it).
        let residuals = |gx: &[f64], gtz: &[f64]| {
            let rx: Vec<f64> = (0..n).map(|j| px[j] + q[j] + gtz[j]).collect();
            let rz: Vec<f64> = (0..m).map(|i| gx[i] + s[i] - h[i]).collect();
            let pres = norm_inf(&rz) / hnorm.max(norm_inf(gx)).max(norm_inf(&s));
            let dres_scale = qnorm.max(norm_inf(&px)).max(norm_inf(gtz));
            let dres = norm_inf(&rx) / dres_scale;
            (rx, rz, pres, dres_scale, dres)
        };
        let (mut rx, mut rz, mut pres, mut dres_scale, mut dres) = residuals(&gx, &gtz);
        if iteration == 0 {
            start_residual = pres.max(dres);
        }
        let gap_met = gap <= settings.tol_gap || rel_gap <= settings.tol_gap;
        if was_carried && gap_met && pres <= settings.tol_feas && dres <= settings.tol_feas {
            // A solve ends on products computed afresh, not on carried ones.
            (gx, gtz) = (st.gx(&x), st.gtz(&z));
            (rx, rz, pres, dres_scale, dres) = residuals(&gx, &gtz);
        }
        if iteration > 0 && !exponential && choice.offer(rel_gap, pres.max(dres)) {
            *restart = Some(StartPoint {
                x: x.clone(),
                s: s.clone(),
                z: z.clone(),
            });
        }
        if settings.trace {
            eprintln!(
                "ipm {iteration}: pobj {pobj:.6e} dobj {dobj:.6e} gap {gap:.2e} pres {pres:.2e} dres {dres:.2e}"
            );
        }
        if pres <= settings.tol_feas
            && dres <= settings.tol_feas
            && (gap <= settings.tol_gap || rel_gap <= settings.tol_gap)
        {
            return Ok((SolveStatus::Solved, x, s, z, iteration));
        }
        // Clarabel's reduced tolerances: a usable iterate to return if the iteration stalls.
        let almost = pres <= REDUCED_FEAS
            && dres <= REDUCED_FEAS
            && (gap <= REDUCED_GAP || rel_gap <= REDUCED_GAP);
        if almost {
            // Once the gap is closed and only the dual residual creeps (the normal equations
            // losing accuracy as W⁻² spreads), more iterations do not help.
            // Three iterations in a row.
            if (gap <= settings.tol_gap || rel_gap <= settings.tol_gap) && pres <= settings.tol_feas
            {
                stalled += 1;
            } else {
                stalled = 0;
            }
            best = Some((x.clone(), s.clone(), z.clone()));
            // A gap that stops closing once the residuals are within tolerance (the end game of
            // the exponential cones' nonsymmetric scaling) ends the solve as well.
            if rel_gap < 0.9 * best_gap {
                (best_gap, since_best) = (rel_gap, 0);
            } else if pres <= settings.tol_feas && dres <= settings.tol_feas {
                since_best += 1;
            }
            if stalled >= 3 || since_best >= 5 {
                let (x, s, z) = best.take().expect("just set");
                return Ok((SolveStatus::AlmostSolved, x, s, z, iteration));
            }
        }
        // Infeasibility certificates.
        let htz = dot(h, &z);
        if htz < 0.0 && norm_inf(&gtz) <= settings.tol_infeas * -htz {
            return Ok((SolveStatus::PrimalInfeasible, x, s, z, iteration));
        }
        let qtx = dot(q, &x);
        if qtx < 0.0 {
            let gxs: Vec<f64> = (0..m).map(|i| gx[i] + s[i]).collect();
            if norm_inf(&px) <= settings.tol_infeas * -qtx
                && norm_inf(&gxs) <= settings.tol_infeas * -qtx
            {
                return Ok((SolveStatus::DualInfeasible, x, s, z, iteration));
            }
        }
        let mu = gap / degree;
        let Some(scalings) = st
            .blocks
            .iter()
            .map(|b| {
                let r = b.range();
                nt_scaling(b, &s[r.clone()], &z[r.clone()], &mut lambda[r], mu)
            })
            .collect::<Option<Vec<Scaling>>>()
        else {
            if settings.trace {
                eprintln!("ipm: an exponential cone's barrier Hessian failed");
            }
            return give_up(best, iteration);
        };
        let normal = match Factor::new(st, Some(&scalings)) {
            Ok(n) => n,
            Err(e) => {
                if settings.trace {
                    eprintln!("ipm: {e}");
                }
                return give_up(best, iteration);
            }
        };
        let bx: Vec<f64> = rx.iter().map(|v| -v).collect();
        let bz: Vec<f64> = rz.iter().map(|v| -v).collect();
        // [P Gᵀ; G -W²] [dx; dz] = [e1; e2] by M dx = e1 + Gᵀ W⁻² e2, dz = W⁻²(G dx - e2).
        let w_inv2 = |u: &mut [f64]| {
            for (k, b) in st.blocks.iter().enumerate() {
                let r = b.range();
                scalings[k].inverse_squared(&mut u[r]);
            }
        };
        // One solve of the reduced system for the right-hand side (e1, e2): (dx, dz, G dx).
        let reduced = |e1: &[f64], e2: &[f64]| {
            let mut u = e2.to_vec();
            w_inv2(&mut u);
            let (dx, gdx) = normal.reduced(st, e1, &u);
            let mut dz: Vec<f64> = (0..m).map(|i| gdx[i] - e2[i]).collect();
            w_inv2(&mut dz);
            (dx, dz, gdx)
        };
        // The Newton step for λ ∘ (W⁻¹ds + W dz) = d.
        let newton = |d: &[f64], rounds: usize| {
            let mut c = vec![0.0; m];
            let mut wc = vec![0.0; m];
            for (k, b) in st.blocks.iter().enumerate() {
                let r = b.range();
                jordan_divide(b, &lambda[r.clone()], &d[r.clone()], &mut c[r.clone()]);
                wc[r.clone()].copy_from_slice(&c[r.clone()]);
                match b {
                    // `ds + H dz = r`: the right-hand side is r itself.
                    Block::Exp { .. } => {}
                    _ => scalings[k].apply(&mut wc[r], false),
                }
            }
            // The 2×2 system [P Gᵀ; G -W²] [dx; dz] = [b_x; b_z - W c], by the normal
            // equations, with up to `rounds` solves in all on the whole system (the reduced
            // solve alone loses the dual residual once W⁻² spans many orders of magnitude; the
            // predictor takes one).
            let r2: Vec<f64> = (0..m).map(|i| bz[i] - wc[i]).collect();
            let (mut dx, mut dz) = (vec![0.0; n], vec![0.0; m]);
            let (mut e1, mut e2) = (bx.clone(), r2.clone());
            // G dx, summed over the refinement steps (for ds and the residuals).
            let mut gdx = vec![0.0; m];
            let scale = norm_inf(&bx).max(norm_inf(&r2)).max(1e-300);
            // The last round's residuals (first block, whole system).
            let mut last = (f64::INFINITY, f64::INFINITY);
            // Gᵀ dz of the final dz, where the refinement computed it.
            let mut gtdz_final = None;
            for round in 0..rounds {
                let (cx, cz, gcx) = reduced(&e1, &e2);
                for j in 0..n {
                    dx[j] += cx[j];
                }
                for i in 0..m {
                    dz[i] += cz[i];
                    gdx[i] += gcx[i];
                }
                gtdz_final = None;
                if round + 1 == rounds {
                    break;
                }
                // Residuals of the whole system, for the next step.
                let pdx = st.p_times(&dx);
                let gtdz = st.gtz(&dz);
                let mut w2dz = dz.clone();
                for (k, b) in st.blocks.iter().enumerate() {
                    let r = b.range();
                    scalings[k].squared(&mut w2dz[r]);
                }
                e1 = (0..n).map(|j| bx[j] - pdx[j] - gtdz[j]).collect();
                e2 = (0..m).map(|i| r2[i] - gdx[i] + w2dz[i]).collect();
                gtdz_final = Some(gtdz);
                // The whole system to REFINE_TOL, or early in a solve of symmetric cones to its
                // relative gap (see REFINE_TOL), and its first block (what the step leaves in
                // the dual residual) to a tenth of the tolerance on the dual residual or a
                // hundredth of the residual now.
                let whole = if exponential {
                    REFINE_TOL
                } else {
                    REFINE_TOL.max(rel_gap)
                };
                let dual_target = dres_scale * (0.1 * settings.tol_feas).max(0.01 * dres);
                let now = (norm_inf(&e1), norm_inf(&e1).max(norm_inf(&e2)));
                if now.0 <= dual_target && now.1 <= whole * scale {
                    break;
                }
                // Refinement that no longer halves either residual has reached what the
                // normal equations can give.
                if now.0 > 0.5 * last.0 && now.1 > 0.5 * last.1 {
                    break;
                }
                last = now;
            }
            let ds: Vec<f64> = (0..m).map(|i| bz[i] - gdx[i]).collect();
            (dx, ds, dz, gdx, gtdz_final)
        };
        // The steps to the boundary of the symmetric cones times `fraction`, at most 1: primal
        // (x, s) and dual (z) apart when the objective is linear and every cone symmetric (the
        // residuals `Gx + s - h` and `q + Gᵀz` then shrink independently, by `1 - α_p` and
        // `1 - α_d`), else one step shortened until every exponential block stays interior
        // (primal and dual).
        let step = |ds: &[f64], dz: &[f64], fraction: f64| {
            let (mut primal, mut dual) = (f64::INFINITY, f64::INFINITY);
            for b in &st.blocks {
                let r = b.range();
                primal = primal.min(max_step(b, &s[r.clone()], &ds[r.clone()]));
                dual = dual.min(max_step(b, &z[r.clone()], &dz[r]));
            }
            let (primal, dual) = ((fraction * primal).min(1.0), (fraction * dual).min(1.0));
            if separable {
                return (primal, dual);
            }
            let mut alpha = primal.min(dual);
            for b in &st.blocks {
                if let Block::Exp { .. } = b {
                    let r = b.range();
                    alpha = exponential::backtrack(
                        &s[r.clone()],
                        &ds[r.clone()],
                        &z[r.clone()],
                        &dz[r],
                        alpha,
                    );
                }
            }
            (alpha, alpha)
        };
        // Predictor.
        let mut ll = vec![0.0; m];
        for b in &st.blocks {
            let r = b.range();
            jordan(b, &lambda[r.clone()], &lambda[r.clone()], &mut ll[r]);
        }
        let mut d_aff: Vec<f64> = ll.iter().map(|v| -v).collect();
        for b in &st.blocks {
            if let Block::Exp { .. } = b {
                // ds + H dz = -s: the affine direction towards μ = 0.
                for i in b.range() {
                    d_aff[i] = -s[i];
                }
            }
        }
        let (_, mut ds_a, mut dz_a, ..) = newton(&d_aff, PREDICTOR_ROUNDS);
        let (alpha_pa, alpha_da) = step(&ds_a, &dz_a, 1.0);
        let gap_a: f64 = (0..m)
            .map(|i| (s[i] + alpha_pa * ds_a[i]) * (z[i] + alpha_da * dz_a[i]))
            .sum();
        // A restart's first step only centres (σ = 1): towards this problem's central path at
        // the start's μ, where the restart point of the next solve is taken.
        let sigma = if restarted && iteration == 0 {
            1.0
        } else {
            (gap_a / gap).clamp(0.0, 1.0).powi(3)
        };
        // Corrector: d = -λ∘λ - (W⁻¹ds_a)∘(W dz_a) + σμe.
        let mut d = vec![0.0; m];
        for (k, b) in st.blocks.iter().enumerate() {
            let r = b.range();
            if let Scaling::Exp(e) = &scalings[k] {
                // ds + H dz = -s - σμ∇f*(z).
                for (t, i) in r.enumerate() {
                    d[i] = -s[i] - sigma * mu * e.grad[t];
                }
                continue;
            }
            // (W⁻¹ds_a) ∘ (W dz_a), the affine directions scaled in place.
            scalings[k].apply(&mut ds_a[r.clone()], true);
            scalings[k].apply(&mut dz_a[r.clone()], false);
            jordan(b, &ds_a[r.clone()], &dz_a[r.clone()], &mut d[r.clone()]);
            for i in r.clone() {
                d[i] = -ll[i] - d[i];
            }
            d[r.start] += sigma * mu;
        }
        let (dx, ds, dz, gdx, gtdz) = newton(&d, CORRECTOR_ROUNDS);
        let (alpha_p, alpha_d) = step(&ds, &dz, 0.99);
        let alpha = alpha_p.min(alpha_d);
        if settings.trace {
            eprintln!(
                "    alpha_a {alpha_pa:.3e}/{alpha_da:.3e} sigma {sigma:.3e} alpha {alpha_p:.3e}/{alpha_d:.3e}"
            );
        }
        // A restart far from the new problem's central path shows in short steps at once (in
        // the editor, tight bounds moved the ψ step's radii so far that a restart crawled at
        // steps of 1e-7 for 50 iterations): start again from the default point.
        let min_step = if from_shifted || start_residual <= RESTART_NEAR {
            RESTART_MIN_STEP_NEAR
        } else {
            RESTART_MIN_STEP
        };
        if restarted && iteration < RESTART_TRIAL && alpha < min_step {
            if settings.trace {
                eprintln!("ipm: the restart point is abandoned (step {alpha:e})");
            }
            return Err(iteration + 1);
        }
        if !(alpha.is_finite() && alpha > 1e-12) {
            if settings.trace {
                eprintln!("ipm: step {alpha:e}");
            }
            return give_up(best, iteration);
        }
        for j in 0..n {
            x[j] += alpha_p * dx[j];
        }
        for i in 0..m {
            s[i] += alpha_p * ds[i];
            z[i] += alpha_d * dz[i];
        }
        // G x and Gᵀ z of the new iterate from the step's G dx and Gᵀ dz (two passes over G
        // fewer an iteration); from scratch where the refinement did not leave Gᵀ dz.
        carried = gtdz.map(|gtdz| {
            let (mut gx, mut gtz) = (gx, gtz);
            for i in 0..m {
                gx[i] += alpha_p * gdx[i];
            }
            for j in 0..n {
                gtz[j] += alpha_d * gtdz[j];
            }
            (gx, gtz)
        });
    }
    match best {
        Some((x, s, z)) => Ok((SolveStatus::AlmostSolved, x, s, z, settings.max_iter)),
        None => Ok((SolveStatus::MaxIterations, x, s, z, settings.max_iter)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conic::Triplets;
    use rand::seq::SliceRandom;
    use rand::{Rng, SeedableRng};

    /// A random objective: `P = AᵀA/10 + ridge I` (upper triangle) and `q` uniform in [-1, 1].
    fn random_objective(
        rng: &mut rand::rngs::StdRng,
        n: usize,
        ridge: f64,
    ) -> (Triplets, Vec<f64>) {
        let mut p = Triplets::new(n, n);
        let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let pp = a.tr_mul(&a) * 0.1 + DMatrix::identity(n, n) * ridge;
        for j in 0..n {
            for i in 0..=j {
                p.push(i, j, pp[(i, j)]);
            }
        }
        let q = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        (p, q)
    }

    /// A random feasible, bounded problem: P = AᵀA + I/10, rows of G in orthant and SOC blocks,
    /// h = G x0 + s0 with s0 interior.
    fn random_problem(seed: u64, n: usize, orthant: usize, socs: usize) -> ConicProblem {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let (p, q) = random_objective(&mut rng, n, 0.1);
        let m = orthant + 3 * socs;
        let mut g = Triplets::new(m, n);
        for i in 0..m {
            for j in 0..n {
                if rng.random_bool(0.5) {
                    g.push(i, j, rng.random_range(-1.0..1.0));
                }
            }
        }
        let x0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut gx = vec![0.0; m];
        for &(i, j, v) in &g.entries {
            gx[i] += v * x0[j];
        }
        let mut h = gx;
        for hi in h.iter_mut().take(orthant) {
            *hi += rng.random_range(0.1..1.0);
        }
        for k in 0..socs {
            h[orthant + 3 * k] += 2.0;
        }
        let mut cones = vec![Cone::Nonnegative(orthant)];
        cones.extend(std::iter::repeat_n(Cone::SecondOrder(3), socs));
        ConicProblem { p, q, g, h, cones }
    }

    /// The blocked factor (two threads, from order `SPLIT_CHOLESKY`: at it and above) is faer's
    /// own to rounding, solves `M x = b`, and is the same bits on the crate's threads or the
    /// caller's.
    #[test]
    fn a_large_cholesky_factor_by_blocks_is_the_factor() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(21);
        for n in [SPLIT_CHOLESKY, SPLIT_CHOLESKY + 101] {
            let a = faer::Mat::<f64>::from_fn(n, n + 7, |_, _| rng.random_range(-1.0..1.0));
            let mut m = lower_gram(a.as_ref(), a.transpose());
            for j in 0..n {
                m[(j, j)] += 1e-3;
            }
            let by_blocks = DenseCholesky::new(m.clone()).expect("positive definite");
            let on_pool = crate::parallel::install(|| DenseCholesky::new(m.clone()).unwrap());
            let mut whole = m.clone();
            cholesky_in_place(whole.as_mut()).unwrap();
            for j in 0..n {
                for i in j..n {
                    let (l, w) = (by_blocks.l[(i, j)], whole[(i, j)]);
                    assert!(
                        (l - w).abs() <= 1e-10 * (1.0 + w.abs()),
                        "({i}, {j}): {l} {w}"
                    );
                    assert_eq!(l.to_bits(), on_pool.l[(i, j)].to_bits());
                }
            }
            let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
            let mut x = b.clone();
            by_blocks.solve_in_place(&mut x);
            for i in 0..n {
                let mx: f64 = (0..n)
                    .map(|j| if i >= j { m[(i, j)] } else { m[(j, i)] } * x[j])
                    .sum();
                assert!(
                    (mx - b[i]).abs() < 1e-8 * (1.0 + b[i].abs()),
                    "{i}: {mx} {}",
                    b[i]
                );
            }
        }
    }

    /// G's rows from triplets in any order, with entries split in two: the same CSR (each row
    /// sorted, duplicates summed, the same dense columns) and the same optimum as from the
    /// triplets in row order; only the problem without duplicates keeps the entry-to-position
    /// map (`origin`) that restarts with rewritten values need.
    #[test]
    fn rows_of_g_come_sorted_and_summed_from_any_order() {
        let problem = random_problem(5, 6, 9, 3);
        let st = Structure::new(&problem, true).expect("a structure");
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let mut scrambled = problem.clone();
        // Each entry split into two parts at a random fraction, all parts shuffled (so that
        // a row's entries and an entry's parts come apart).
        let mut parts: Vec<(usize, usize, f64)> = problem
            .g
            .entries
            .iter()
            .flat_map(|&(i, j, v)| {
                let f = rng.random_range(0.2..0.8);
                [(i, j, f * v), (i, j, (1.0 - f) * v)]
            })
            .collect();
        parts.shuffle(&mut rng);
        scrambled.g.entries = parts;
        let sc = Structure::new(&scrambled, true).expect("a structure");
        assert_eq!(sc.row_ptr, st.row_ptr);
        assert_eq!(sc.col_idx, st.col_idx);
        assert_eq!((&sc.is_dense, &sc.dense), (&st.is_dense, &st.dense));
        for (a, b) in sc.vals.iter().zip(&st.vals) {
            assert!((a - b).abs() <= 1e-15 * b.abs().max(1.0), "{a} {b}");
        }
        for r in 0..sc.m {
            assert!(sc.col_idx[sc.row_ptr[r]..sc.row_ptr[r + 1]].is_sorted());
        }
        assert!(st.origin.is_some() && sc.origin.is_none());
        let origin = st.origin.as_ref().expect("origin");
        for (k, &(i, j, v)) in problem.g.entries.iter().enumerate() {
            let at = origin[k] as usize;
            assert!(st.row_ptr[i] <= at && at < st.row_ptr[i + 1]);
            assert_eq!((st.col_idx[at] as usize, st.vals[at]), (j, v));
        }
        let (a, b) = (
            Ipm::default().solve(&problem),
            Ipm::default().solve(&scrambled),
        );
        assert_eq!(
            (a.status, b.status),
            (SolveStatus::Solved, SolveStatus::Solved)
        );
        assert!(relative_difference(&a, &b) < 1e-8);
    }

    #[test]
    fn agrees_with_clarabel_on_random_problems() {
        for seed in 0..20 {
            let problem = random_problem(seed, 12, 10, 8);
            let a = Ipm::default().solve(&problem);
            let b = Clarabel::default().solve(&problem);
            assert_eq!(a.status, SolveStatus::Solved, "seed {seed}");
            assert!(b.status.is_usable());
            let rel = relative_difference(&a, &b);
            assert!(
                rel < 1e-6,
                "seed {seed}: {} vs {}",
                a.objective,
                b.objective
            );
            let k = problem.kkt_residuals(&a.x, &a.s, &a.z);
            assert!(
                k.stationarity < 1e-6 && k.primal < 1e-6,
                "seed {seed}: {k:?}"
            );
            assert!(
                k.cone < 1e-9 && k.complementarity < 1e-6,
                "seed {seed}: {k:?}"
            );
        }
    }

    #[test]
    fn a_restart_reaches_the_same_optimum_in_fewer_iterations() {
        let mut fewer = 0;
        for seed in 0..10 {
            let problem = random_problem(seed, 12, 10, 8);
            let first = Ipm::default().solve(&problem);
            let restart = first.restart.clone().expect("a restart point");
            // The next problem of a drag: q and h moved by 1%.
            let mut moved = problem.clone();
            let mut rng = rand::rngs::StdRng::seed_from_u64(100 + seed);
            for v in moved.q.iter_mut().chain(moved.h.iter_mut()) {
                *v += 0.01 * rng.random_range(-1.0..1.0);
            }
            let cold = Ipm::default().solve(&moved);
            let warm = Ipm::default().solve_from(&moved, Some(&restart));
            assert_eq!(warm.status, SolveStatus::Solved, "seed {seed}");
            assert!(!cold.restarted && warm.restarted, "seed {seed}");
            let rel = relative_difference(&warm, &cold);
            assert!(rel < 1e-7, "seed {seed}: {rel:e}");
            fewer += usize::from(warm.iterations < cold.iterations);
            // A start of another shape is ignored.
            let other = random_problem(seed, 12, 9, 8);
            let ignored = Ipm::default().solve_from(&other, Some(&restart));
            assert_eq!(ignored.iterations, Ipm::default().solve(&other).iterations);
            assert!(!ignored.restarted, "seed {seed}");
        }
        assert!(fewer >= 8, "fewer iterations in {fewer} of 10");
    }

    /// A drag of 20 steps, each solve restarted from the last one's restart point: the points
    /// do not creep towards the optimum (μ stays above a tenth of the first point's, and at
    /// most at the restart gap: a restart's first step only centres), every solve reaches the
    /// cold solve's optimum, and the chain takes no more iterations than restarting every step
    /// from the first point.
    #[test]
    fn restart_points_follow_a_drag_without_creeping_towards_the_optimum() {
        for seed in 0..6 {
            let mut problem = random_problem(seed, 12, 10, 8);
            let first = Ipm::default()
                .solve(&problem)
                .restart
                .expect("a restart point");
            let mu0 = dot(&first.s, &first.z);
            let mut rng = rand::rngs::StdRng::seed_from_u64(200 + seed);
            let (mut point, mut chained, mut from_first) = (first.clone(), 0, 0);
            for step in 0..20 {
                for v in problem.q.iter_mut().chain(problem.h.iter_mut()) {
                    *v += 0.005 * rng.random_range(-1.0..1.0);
                }
                let cold = Ipm::default().solve(&problem);
                let warm = Ipm::default().solve_from(&problem, Some(&point));
                assert!(warm.status.is_usable(), "seed {seed} step {step}");
                assert!(cold.status.is_usable(), "seed {seed} step {step}");
                assert!(warm.restarted, "seed {seed} step {step}");
                let rel = relative_difference(&warm, &cold);
                assert!(rel < 1e-7, "seed {seed} step {step}: {rel:e}");
                point = warm.restart.clone().expect("a restart point");
                let mu = dot(&point.s, &point.z);
                let at_most = RESTART_GAP * problem.objective(&point.x).abs().max(1.0);
                assert!(
                    mu > 0.1 * mu0 && mu <= 1.5 * at_most,
                    "seed {seed} step {step}: μ {mu:e} from {mu0:e}, at most {at_most:e}"
                );
                chained += warm.iterations;
                from_first += Ipm::default().solve_from(&problem, Some(&first)).iterations;
            }
            assert!(
                chained <= from_first,
                "seed {seed}: {chained} > {from_first}"
            );
        }
    }

    /// The restart point is the first iterate at the restart gap, replaced once by the first
    /// within the residual bound; none is taken below the floor once one is kept.
    #[test]
    fn the_restart_point_is_the_first_iterate_near_its_problem() {
        let offers = |iterates: &[(f64, f64)]| {
            let mut choice = RestartChoice::default();
            iterates
                .iter()
                .map(|&(gap, residual)| choice.offer(gap, residual))
                .collect::<Vec<_>>()
        };
        // Above the restart gap nothing; the first at the gap within the bound, kept.
        assert_eq!(
            offers(&[(1e-3, 0.1), (5e-5, 1e-4), (3e-5, 1e-5), (1e-7, 1e-8)]),
            [false, true, false, false]
        );
        // The first at the gap, replaced by the first later one within the bound.
        assert_eq!(
            offers(&[(5e-5, 5e-3), (2e-5, 2e-3), (1.5e-5, 5e-4), (1.2e-5, 1e-4)]),
            [true, false, true, false]
        );
        // Below the floor the first at the gap stays.
        assert_eq!(
            offers(&[(5e-5, 5e-3), (5e-6, 1e-4), (1e-6, 1e-6)]),
            [true, false, false]
        );
    }

    /// The random problem of `seed` (12 columns, 10 orthant rows, 8 cones) and the restart
    /// point its solve leaves.
    fn with_restart(seed: u64) -> (ConicProblem, StartPoint) {
        let problem = random_problem(seed, 12, 10, 8);
        let point = Ipm::default()
            .solve(&problem)
            .restart
            .expect("a restart point");
        (problem, point)
    }

    /// The shifted restart point stays in the cones' interior, further from their boundary:
    /// every orthant slack and dual grows by `RESTART_SHIFT √μ`, and so does each second-order
    /// block's margin `s_0 - |s_1..|`.
    #[test]
    fn a_shifted_restart_point_is_interior_and_further_from_the_boundary() {
        for seed in 0..10 {
            let (problem, point) = with_restart(seed);
            let st = Structure::new(&problem, true).expect("structure");
            let moved = shifted(&st, &point);
            assert!(fits(&st, &moved), "seed {seed}");
            let mu = dot(&point.s, &point.z) / point.s.len() as f64;
            let delta = RESTART_SHIFT * mu.sqrt();
            for b in &st.blocks {
                let r = b.range();
                let margin = |u: &[f64]| match b {
                    Block::Soc { .. } => u[0] - u[1..].iter().map(|v| v * v).sum::<f64>().sqrt(),
                    _ => u.iter().copied().fold(f64::INFINITY, f64::min),
                };
                for (a, c) in [(&point.s, &moved.s), (&point.z, &moved.z)] {
                    let gain = margin(&c[r.clone()]) - margin(&a[r.clone()]);
                    assert!((gain - delta).abs() <= 1e-12 * (1.0 + delta), "seed {seed}");
                }
            }
        }
    }

    /// A restart far from its problem is abandoned, retried from its shifted point and, that
    /// abandoned too, solved cold: at most twice [`RESTART_TRIAL`] iterations more than cold.
    #[test]
    fn a_restart_far_from_the_new_problem_costs_at_most_a_few_iterations() {
        for seed in 0..10 {
            let (problem, restart) = with_restart(seed);
            // Same shape, other data: q drawn afresh, h moved by G δ for a large δ (so that
            // x₀ + δ is as feasible as x₀ was).
            let mut other = problem.clone();
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            for v in other.q.iter_mut() {
                *v = rng.random_range(-1.0..1.0);
            }
            let delta: Vec<f64> = (0..12).map(|_| rng.random_range(-1.0..1.0)).collect();
            for &(i, j, v) in &problem.g.entries {
                other.h[i] += v * delta[j];
            }
            let cold = Ipm::default().solve(&other);
            let warm = Ipm::default().solve_from(&other, Some(&restart));
            assert_eq!(cold.status, SolveStatus::Solved, "seed {seed}");
            assert_eq!(warm.status, cold.status, "seed {seed}");
            let rel = relative_difference(&warm, &cold);
            assert!(rel < 1e-7, "seed {seed}: {rel:e}");
            assert!(
                warm.iterations <= cold.iterations + 2 * RESTART_TRIAL,
                "seed {seed}: {} iterations from the restart, {} cold",
                warm.iterations,
                cold.iterations
            );
        }
    }

    #[test]
    fn a_linear_program_with_structure_agrees_with_clarabel() {
        // min -Σ x subject to |x_j| <= 1 + j/10 written as two orthant rows each, and a dense
        // row Σ x <= 3 (columns are dense: each appears in more rows than the threshold only
        // through the dense row here, so both code paths run).
        let n = 30;
        let mut g = Triplets::new(2 * n + 1, n);
        let mut h = vec![0.0; 2 * n + 1];
        for j in 0..n {
            g.push(2 * j, j, 1.0);
            g.push(2 * j + 1, j, -1.0);
            h[2 * j] = 1.0 + j as f64 / 10.0;
            h[2 * j + 1] = 1.0 + j as f64 / 10.0;
            g.push(2 * n, j, 1.0);
        }
        h[2 * n] = 3.0;
        let problem = ConicProblem {
            p: Triplets::new(n, n),
            q: (0..n).map(|j| -1.0 - j as f64 / 100.0).collect(),
            g,
            h,
            cones: vec![Cone::Nonnegative(2 * n + 1)],
        };
        let a = Ipm::default().solve(&problem);
        let b = Clarabel::default().solve(&problem);
        assert_eq!(a.status, SolveStatus::Solved);
        assert!((a.objective - b.objective).abs() < 1e-6 * b.objective.abs());
    }

    /// A random problem with the structure of the spaces: `nd` dense columns seen by every
    /// sample, per sample two local columns (`r` with a P entry, `t` without), an L1-style
    /// pair `±(a·ξ) - t <= h`, an SOC `(t, b·ξ, c·ξ)`, and bound rows `±(a·ξ) <= h` without
    /// local columns.
    /// With `split`, the vectors of a third of the samples touch only the first half of the
    /// dense columns and those of another third only the second half (as Lν's L1 fit touches
    /// only ξ_l and E_ν only ξ_ν).
    fn clustered_problem(seed: u64, nd: usize, samples: usize, split: bool) -> ConicProblem {
        clustered_problem_with(seed, nd, samples, split, false)
    }

    /// [`clustered_problem`], with `cut` every sample's L1 vector on the first half of the dense
    /// columns and its SOC vectors on the second (as Lν's bound rows see `Re l_i` on ξ_l and
    /// `ν_i` on ξ_ν), the other way round for odd seeds (the vectors then come in the cluster's
    /// rows in another order than their hulls'), and a block of a local `u` on the L1 vector.
    fn clustered_problem_with(
        seed: u64,
        nd: usize,
        samples: usize,
        split: bool,
        cut: bool,
    ) -> ConicProblem {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let n = nd + if cut { 3 } else { 2 } * samples;
        let mut p = Triplets::new(n, n);
        let a = DMatrix::from_fn(nd, nd, |_, _| rng.random_range(-1.0..1.0));
        let pp = a.tr_mul(&a) * 0.1;
        for j in 0..nd {
            for i in 0..=j {
                p.push(i, j, pp[(i, j)]);
            }
        }
        let mut q: Vec<f64> = (0..nd).map(|_| rng.random_range(-1.0..1.0)).collect();
        for _ in 0..samples {
            q.push(rng.random_range(-1.0..1.0));
            q.push(1.0);
        }
        if cut {
            q.extend(std::iter::repeat_n(0.1, samples));
        }
        let (mut orth, mut socs) = (Vec::new(), Vec::new());
        for i in 0..samples {
            let (r, t) = (nd + 2 * i, nd + 2 * i + 1);
            p.push(r, r, 1.0);
            let support = match i % 3 {
                _ if !split => 0..nd,
                0 => 0..nd,
                1 => 0..nd / 2,
                _ => nd / 2..nd,
            };
            let (support_a, support_bc) = if cut && seed % 2 == 1 {
                // The SOC's vectors first by hull: a cut after two vectors.
                (nd / 2..nd, 0..nd / 2)
            } else if cut {
                (0..nd / 2, nd / 2..nd)
            } else {
                (support.clone(), support)
            };
            let mut vector = |support: &std::ops::Range<usize>| -> Vec<f64> {
                (0..nd)
                    .map(|j| {
                        let v = rng.random_range(-1.0..1.0);
                        if support.contains(&j) { v } else { 0.0 }
                    })
                    .collect()
            };
            let (va, vb, vc) = (vector(&support_a), vector(&support_bc), vector(&support_bc));
            let off = rng.random_range(-0.5..0.5);
            for sign in [1.0, -1.0] {
                let mut row: Vec<(usize, f64)> =
                    va.iter().enumerate().map(|(j, v)| (j, sign * v)).collect();
                row.push((t, -1.0));
                orth.push((row, sign * off));
                let bound: Vec<(usize, f64)> =
                    va.iter().enumerate().map(|(j, v)| (j, sign * v)).collect();
                orth.push((bound, 3.0));
            }
            orth.push((vec![(t, 1.0), (r, -0.7)], 0.0));
            if cut {
                // A block of its own local u: va·ξ + u <= 2, u >= 0 (it shares va with the
                // L1 pair, so it joins the sample's cluster).
                let u = nd + 2 * samples + i;
                let mut row: Vec<(usize, f64)> = va.iter().copied().enumerate().collect();
                row.push((u, 1.0));
                orth.push((row, 1.0));
                orth.push((vec![(u, -1.0)], -1.0));
            }
            let mut soc = vec![vec![(t, -1.0), (r, -0.2)]];
            soc.push(vb.iter().enumerate().map(|(j, v)| (j, -v)).collect());
            soc.push(vc.iter().enumerate().map(|(j, v)| (j, -v)).collect());
            socs.push(soc);
        }
        let m = orth.len() + 3 * socs.len();
        let mut g = Triplets::new(m, n);
        let mut h = vec![0.0; m];
        for (k, (row, hk)) in orth.iter().enumerate() {
            for &(j, v) in row {
                g.push(k, j, v);
            }
            h[k] = *hk + 1.0;
        }
        for (s, soc) in socs.iter().enumerate() {
            for (k, row) in soc.iter().enumerate() {
                for &(j, v) in row {
                    g.push(orth.len() + 3 * s + k, j, v);
                }
            }
            h[orth.len() + 3 * s] = 1.0;
        }
        let mut cones = vec![Cone::Nonnegative(orth.len())];
        cones.extend(std::iter::repeat_n(Cone::SecondOrder(3), socs.len()));
        ConicProblem { p, q, g, h, cones }
    }

    #[test]
    fn cluster_elimination_agrees_with_the_general_path_and_clarabel() {
        for seed in 0..20 {
            // Seeds from 10: vectors restricted to halves of the dense columns (products by
            // segments of equal support).
            let problem = clustered_problem(seed, 8, 30, seed >= 10);
            let st = Structure::new(&problem, true).expect("structure");
            let cl = st
                .clusters
                .as_ref()
                .expect("the problem has sample clusters");
            // One cluster per sample (the bound rows joined their sample's), three rows of R each.
            assert_eq!(cl.len(), 30, "seed {seed}");
            assert_eq!(cl.dense_rows(), 90, "seed {seed}");
            let segments = if seed >= 10 { (3, 3) } else { (1, 1) };
            assert_eq!(cl.segments(), segments, "seed {seed}");
            let a = Ipm::default().solve(&problem);
            let general = Ipm {
                local_elimination: false,
                ..Default::default()
            }
            .solve(&problem);
            let b = Clarabel::default().solve(&problem);
            assert_eq!(a.status, SolveStatus::Solved, "seed {seed}");
            assert_eq!(general.status, SolveStatus::Solved, "seed {seed}");
            assert!(b.status.is_usable(), "seed {seed}");
            for other in [&general, &b] {
                let rel = relative_difference(&a, other);
                assert!(
                    rel < 1e-6,
                    "seed {seed}: {} vs {}",
                    a.objective,
                    other.objective
                );
            }
            let k = problem.kkt_residuals(&a.x, &a.s, &a.z);
            assert!(
                k.stationarity < 1e-6 && k.primal < 1e-6 && k.complementarity < 1e-6,
                "seed {seed}: {k:?}"
            );
        }
    }

    #[test]
    fn the_fused_reduced_solve_is_the_three_products_in_turn() {
        for seed in 0..6 {
            let problem = clustered_problem(seed, 8, 30, seed >= 3);
            let st = Structure::new(&problem, true).expect("structure");
            assert!(st.clusters.is_some(), "seed {seed}");
            let normal = Factor::new(&st, None).expect("factors");
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            let e1: Vec<f64> = (0..st.n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let u: Vec<f64> = (0..st.m).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (dx, gdx) = normal.reduced(&st, &e1, &u);
            let gtu = st.gtz(&u);
            let rhs: Vec<f64> = e1.iter().zip(&gtu).map(|(a, b)| a + b).collect();
            let dx_apart = normal.raw(&rhs);
            let gdx_apart = st.gx(&dx_apart);
            for (a, b) in dx.iter().zip(&dx_apart).chain(gdx.iter().zip(&gdx_apart)) {
                assert!(
                    (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                    "seed {seed}: {a} vs {b}"
                );
            }
        }
    }

    /// `|a - b| / max(|b|, 1)` of two solutions' objectives.
    fn relative_difference(a: &ConicSolution, b: &ConicSolution) -> f64 {
        (a.objective - b.objective).abs() / b.objective.abs().max(1.0)
    }

    /// NT scalings of random interior points of `st`'s cones (symmetric cones only).
    fn interior_scalings(st: &Structure, rng: &mut rand::rngs::StdRng) -> Vec<Scaling> {
        let (s, z): (Vec<f64>, Vec<f64>) = st
            .blocks
            .iter()
            .flat_map(|b| {
                let r = b.range();
                let lead = r.len() as f64;
                r.map(move |i| (i, lead))
            })
            .map(|(i, lead)| {
                let first = st.blocks.iter().any(|b| b.range().start == i);
                let v = rng.random_range(0.1..0.4);
                if first { (lead, lead + v) } else { (v, -v) }
            })
            .unzip();
        let mut lambda = vec![0.0; st.m];
        st.blocks
            .iter()
            .map(|b| {
                let r = b.range();
                nt_scaling(b, &s[r.clone()], &z[r.clone()], &mut lambda[r], 1.0)
                    .expect("an interior point")
            })
            .collect()
    }

    #[test]
    fn the_normal_matrix_of_clusters_split_across_dense_columns_is_p_plus_gt_w2_g() {
        for seed in 0..6 {
            let nd = 10;
            let problem = clustered_problem_with(seed, nd, 25, false, true);
            let mut st = Structure::new(&problem, true).expect("structure");
            // One cluster a sample (the block of u joined through va), each split: a segment of
            // L1 rows with partners on the SOC's columns, and one of the SOC rows.
            let cl = st.clusters.as_ref().expect("clusters");
            assert_eq!((cl.len(), cl.dense_rows()), (25, 75), "seed {seed}");
            assert_eq!(cl.segments(), (2, 2), "seed {seed}");
            // After the L1 vector, or after the two of the SOC for odd seeds.
            let cut = if seed % 2 == 1 { 2 } else { 1 };
            assert!(cl.cuts().iter().all(|&k| k == cut), "seed {seed}");
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            let scalings = interior_scalings(&st, &mut rng);
            // M = P + Gᵀ W⁻² G from the problem's own triplets (not through the clusters), and
            // M x = b solved densely.
            let (n, rows) = (st.n, st.m);
            let mut g = DMatrix::<f64>::zeros(rows, n);
            for &(i, j, v) in &problem.g.entries {
                g[(i, j)] += v;
            }
            let mut w2g = g.clone();
            for j in 0..n {
                let mut col: Vec<f64> = w2g.column(j).iter().copied().collect();
                for (k, b) in st.blocks.iter().enumerate() {
                    let r = b.range();
                    scalings[k].apply(&mut col[r.clone()], true);
                    scalings[k].apply(&mut col[r], true);
                }
                w2g.set_column(j, &nalgebra::DVector::from_vec(col));
            }
            let mut m = g.transpose() * w2g;
            for &(i, j, v) in &problem.p.entries {
                m[(i, j)] += v;
                if i != j {
                    m[(j, i)] += v;
                }
            }
            let b: Vec<f64> = (0..st.n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let dense = m
                .clone()
                .lu()
                .solve(&nalgebra::DVector::from_vec(b.clone()))
                .expect("regular");
            for split in [false, true] {
                st.clusters.as_mut().expect("clusters").set_split(split);
                let x = Factor::new(&st, Some(&scalings)).expect("factors").raw(&b);
                for (a, d) in x.iter().zip(dense.iter()) {
                    assert!(
                        (a - d).abs() <= 1e-8 * (1.0 + d.abs()),
                        "seed {seed}: {a} vs {d}"
                    );
                }
            }
            // And a whole solve reaches clarabel's optimum.
            let (a, c) = (
                Ipm::default().solve(&problem),
                Clarabel::default().solve(&problem),
            );
            assert_eq!(a.status, SolveStatus::Solved, "seed {seed}");
            let rel = relative_difference(&a, &c);
            assert!(
                rel < 1e-6,
                "seed {seed}: {} vs {}",
                a.objective,
                c.objective
            );
        }
    }

    #[test]
    fn products_split_between_threads_give_the_same_bits() {
        for seed in 0..4 {
            let problem = clustered_problem(seed, 12, 41, seed >= 2);
            let mut st = Structure::new(&problem, true).expect("structure");
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            let scalings = interior_scalings(&st, &mut rng);
            let e1: Vec<f64> = (0..st.n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let u: Vec<f64> = (0..st.m).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut run = |split: bool| {
                st.clusters.as_mut().expect("clusters").set_split(split);
                let st = &st;
                crate::parallel::install(|| {
                    let normal = Factor::new(st, Some(&scalings)).expect("factors");
                    let (dx, gdx) = normal.reduced(st, &e1, &u);
                    (dx, gdx, st.gx(&e1), st.gtz(&u))
                })
            };
            let (apart, together) = (run(true), run(false));
            assert!(
                apart == together,
                "seed {seed}: a split product differs from the whole"
            );
        }
    }

    /// `problem` with the coefficient of every local column in its orthant rows scaled by
    /// `factor` (as Lν's chords move the coefficients of `t_i` between drags).
    fn with_local_coefficients_scaled(
        problem: &ConicProblem,
        nd: usize,
        factor: f64,
    ) -> ConicProblem {
        let mut moved = problem.clone();
        let orthant = match problem.cones[0] {
            Cone::Nonnegative(d) => d,
            _ => unreachable!(),
        };
        for e in &mut moved.g.entries {
            if e.1 >= nd && e.0 < orthant {
                e.2 *= factor;
            }
        }
        moved
    }

    #[test]
    fn a_kept_structure_is_refreshed_for_new_local_coefficients_and_refused_otherwise() {
        for seed in 0..6 {
            let problem = clustered_problem(seed, 8, 30, seed >= 3);
            let moved = with_local_coefficients_scaled(&problem, 8, 1.5);
            let mut st = Structure::new(&problem, true).expect("structure");
            assert!(
                st.refresh(&moved),
                "seed {seed}: only local coefficients moved"
            );
            // The refreshed structure is the one built afresh, entry for entry and cluster for
            // cluster, and a solve through it reaches the fresh solve's optimum.
            let fresh = Structure::new(&moved, true).expect("structure");
            assert_eq!(st.vals, fresh.vals, "seed {seed}");
            let local = |s: &Structure| s.clusters.as_ref().map(|c| c.local_coefficients());
            assert_eq!(local(&st), local(&fresh), "seed {seed}");
            assert!(local(&st).is_some(), "seed {seed}");
            let prepared = Prepared::default();
            let first = Ipm::default().solve_prepared(&problem, None, &prepared);
            let reused = Ipm::default().solve_prepared(&moved, None, &prepared);
            let cold = Ipm::default().solve(&moved);
            assert_eq!(first.status, SolveStatus::Solved, "seed {seed}");
            assert_eq!(reused.status, SolveStatus::Solved, "seed {seed}");
            assert_eq!(reused.iterations, cold.iterations, "seed {seed}");
            let rel = relative_difference(&reused, &cold);
            assert!(
                rel < 1e-12,
                "seed {seed}: {} vs {}",
                reused.objective,
                cold.objective
            );
            assert!(
                (moved.objective(&reused.x) - cold.objective).abs() < 1e-6,
                "seed {seed}"
            );
            // A dense value, the pattern, or the cones moved: the structure is refused.
            let mut dense = moved.clone();
            let e = dense
                .g
                .entries
                .iter()
                .position(|e| e.1 < 8)
                .expect("a dense entry");
            dense.g.entries[e].2 *= 1.0 + 1e-12;
            assert!(!st.refresh(&dense), "seed {seed}: a dense value moved");
            let mut pattern = moved.clone();
            pattern.g.entries.pop();
            assert!(!st.refresh(&pattern), "seed {seed}: an entry is gone");
            let mut swapped = moved.clone();
            swapped.g.entries.swap(0, 1);
            assert!(
                !st.refresh(&swapped),
                "seed {seed}: entries in another order"
            );
            let mut cones = moved.clone();
            if let Cone::Nonnegative(d) = cones.cones[0] {
                cones.cones[0] = Cone::Nonnegative(d - 3);
                cones.cones.insert(1, Cone::SecondOrder(3));
            }
            assert!(!st.refresh(&cones), "seed {seed}: other cones");
            let mut q = moved.clone();
            q.p.entries[0].2 += 1.0;
            assert!(!st.refresh(&q), "seed {seed}: another P");
        }
    }

    /// An [`EditableProblem`] whose editable entries are the local coefficients of the orthant
    /// rows: the second solve rewrites only those (the kept structure is of its lineage) and
    /// matches a solve from nothing; another lineage, or a plain problem, is compared whole;
    /// editable entries on a dense column keep the structure from following the lineage.
    #[test]
    fn an_editable_problem_is_followed_at_its_editable_entries() {
        let lineage_of = |prepared: &Prepared| {
            let st = prepared
                .take()
                .and_then(|b| b.downcast::<Structure>().ok())
                .expect("a kept structure");
            let lineage = st.lineage;
            prepared.put(st);
            lineage
        };
        for seed in 0..6 {
            let problem = clustered_problem(seed, 8, 30, seed >= 3);
            let orthant = match problem.cones[0] {
                Cone::Nonnegative(d) => d,
                _ => unreachable!(),
            };
            let editable: Vec<usize> = (0..problem.g.entries.len())
                .filter(|&k| problem.g.entries[k].1 >= 8 && problem.g.entries[k].0 < orthant)
                .collect();
            assert!(!editable.is_empty(), "seed {seed}");
            let mut kept = EditableProblem::new(problem.clone(), editable.clone());
            let prepared = Prepared::default();
            let first = Ipm::default().solve_editable(&kept, None, &prepared);
            assert_eq!(first.status, SolveStatus::Solved, "seed {seed}");
            assert_eq!(lineage_of(&prepared), Some(kept.lineage()), "seed {seed}");
            // Edits: the local coefficients by 1.5 and h by 1%.
            let moved = with_local_coefficients_scaled(&problem, 8, 1.5);
            for (w, &k) in editable.iter().enumerate() {
                kept.set_entry(w, moved.g.entries[k].2);
            }
            for v in kept.h_mut() {
                *v *= 1.01;
            }
            assert_eq!(kept.problem().g, moved.g, "seed {seed}");
            let edited = Ipm::default().solve_editable(&kept, None, &prepared);
            let cold = Ipm::default().solve(kept.problem());
            assert_eq!(edited.status, SolveStatus::Solved, "seed {seed}");
            assert_eq!(edited.iterations, cold.iterations, "seed {seed}");
            let rel = relative_difference(&edited, &cold);
            assert!(rel < 1e-12, "seed {seed}: {rel:e}");
            // The rewritten structure is the one built afresh.
            let st = prepared
                .take()
                .and_then(|b| b.downcast::<Structure>().ok())
                .expect("a kept structure");
            let fresh = Structure::new(kept.problem(), true).expect("structure");
            assert_eq!(st.vals, fresh.vals, "seed {seed}");
            let local = |s: &Structure| s.clusters.as_ref().map(|c| c.local_coefficients());
            assert_eq!(local(&st), local(&fresh), "seed {seed}");
            prepared.put(st);
            // A plain problem is compared whole and ends the lineage; another lineage too.
            let plain = Ipm::default().solve_prepared(&problem, None, &prepared);
            assert_eq!(plain.status, SolveStatus::Solved, "seed {seed}");
            assert_eq!(lineage_of(&prepared), None, "seed {seed}");
            let other = EditableProblem::new(problem.clone(), editable.clone());
            Ipm::default().solve_editable(&other, None, &prepared);
            assert_eq!(lineage_of(&prepared), Some(other.lineage()), "seed {seed}");
            // An editable entry on a dense column: the lineage is not followed.
            let dense = (0..problem.g.entries.len())
                .find(|&k| problem.g.entries[k].1 < 8)
                .expect("a dense entry");
            let wide = EditableProblem::new(problem.clone(), vec![dense]);
            Ipm::default().solve_editable(&wide, None, &prepared);
            assert_eq!(lineage_of(&prepared), None, "seed {seed}");
        }
    }

    #[test]
    fn the_exponential_cone_alone() {
        // min -x s.t. (x, 1, e) ∈ K_exp, i.e. e^x <= e: x = 1.
        let mut g = Triplets::new(3, 1);
        g.push(0, 0, -1.0);
        let problem = ConicProblem {
            p: Triplets::new(1, 1),
            q: vec![-1.0],
            g,
            h: vec![0.0, 1.0, std::f64::consts::E],
            cones: vec![Cone::Exponential],
        };
        let sol = Ipm {
            fallback_on_failure: false,
            ..Default::default()
        }
        .solve(&problem);
        assert_eq!(sol.status, SolveStatus::Solved);
        assert_eq!(sol.backend, "ipm");
        assert!((sol.x[0] - 1.0).abs() < 1e-6, "{}", sol.x[0]);
    }

    /// A random feasible, bounded problem with orthant rows, SOCs and exponential cones
    /// `(a·x + b, 1, c·x + d) ∈ K_exp` (the form of Lν's `σ e^{-Re l} <= e_i`).
    fn random_exp_problem(seed: u64, n: usize, orthant: usize, exps: usize) -> ConicProblem {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let (p, q) = random_objective(&mut rng, n, 0.05);
        let x0: Vec<f64> = (0..n).map(|_| rng.random_range(-0.5..0.5)).collect();
        let m = orthant + 3 * exps;
        let mut g = Triplets::new(m, n);
        let mut h = vec![0.0; m];
        for (i, hi) in h.iter_mut().enumerate().take(orthant) {
            let mut gx = 0.0;
            for (j, xj) in x0.iter().enumerate() {
                let v = rng.random_range(-1.0..1.0);
                g.push(i, j, v);
                gx += v * xj;
            }
            *hi = gx + rng.random_range(0.1..1.0);
        }
        for k in 0..exps {
            let r = orthant + 3 * k;
            // s0 = (x, 1, z) with e^x < z.
            let sx: f64 = rng.random_range(-1.0..0.5);
            let sz = sx.exp() + rng.random_range(0.2..1.0);
            let (mut gx0, mut gx2) = (0.0, 0.0);
            for (j, xj) in x0.iter().enumerate() {
                let (v0, v2) = (rng.random_range(-1.0..1.0), rng.random_range(-0.3..0.3));
                g.push(r, j, v0);
                g.push(r + 2, j, v2);
                gx0 += v0 * xj;
                gx2 += v2 * xj;
            }
            h[r] = gx0 + sx;
            h[r + 1] = 1.0;
            h[r + 2] = gx2 + sz;
        }
        let mut cones = vec![Cone::Nonnegative(orthant)];
        cones.extend(std::iter::repeat_n(Cone::Exponential, exps));
        ConicProblem { p, q, g, h, cones }
    }

    #[test]
    fn exponential_cones_agree_with_clarabel() {
        let mut solved = 0;
        for seed in 0..20 {
            let problem = random_exp_problem(seed, 8, 6, 10);
            let a = Ipm {
                fallback_on_failure: false,
                ..Default::default()
            }
            .solve(&problem);
            let b = Clarabel::default().solve(&problem);
            assert!(b.status.is_usable(), "seed {seed}: clarabel {:?}", b.status);
            // The nonsymmetric end game may stall just short of the tolerances; the answer is
            // then AlmostSolved, and still agrees.
            assert!(a.status.is_usable(), "seed {seed}: {:?}", a.status);
            solved += usize::from(a.status == SolveStatus::Solved);
            let rel = relative_difference(&a, &b);
            assert!(
                rel < 1e-6,
                "seed {seed}: {} vs {}",
                a.objective,
                b.objective
            );
            // s in K_exp (closed), x feasible.
            for k in 0..10 {
                let sb = &a.s[6 + 3 * k..9 + 3 * k];
                assert!(
                    sb[1] > 0.0 && sb[1] * (sb[0] / sb[1]).exp() <= sb[2] * (1.0 + 1e-7) + 1e-9
                );
            }
            let kkt = problem.kkt_residuals(&a.x, &a.s, &a.z);
            assert!(
                kkt.primal < 1e-6 && kkt.stationarity < 1e-6,
                "seed {seed}: {kkt:?}"
            );
        }
        assert!(solved >= 18, "{solved} of 20 reached the full tolerances");
    }

    #[test]
    fn infeasible_and_unbounded_problems_get_the_statuses_clarabel_gives() {
        // x <= -1 and x >= 1: primal infeasible.
        let mut g = Triplets::new(2, 1);
        g.push(0, 0, 1.0);
        g.push(1, 0, -1.0);
        let infeasible = ConicProblem {
            p: Triplets::new(1, 1),
            q: vec![1.0],
            g: g.clone(),
            h: vec![-1.0, -1.0],
            cones: vec![Cone::Nonnegative(2)],
        };
        // min -x subject to |(x, y)| <= t... here: min -x s.t. -x <= 0 only: unbounded.
        let mut g2 = Triplets::new(1, 1);
        g2.push(0, 0, -1.0);
        let unbounded = ConicProblem {
            p: Triplets::new(1, 1),
            q: vec![-1.0],
            g: g2,
            h: vec![0.0],
            cones: vec![Cone::Nonnegative(1)],
        };
        // An SOC version of infeasibility: |(x, 1)| <= -1 - x... t = -1 < 0 with x free:
        // (t, u) = (-1, x) in the cone is impossible.
        let mut g3 = Triplets::new(2, 1);
        g3.push(1, 0, -1.0);
        let soc_infeasible = ConicProblem {
            p: Triplets::new(1, 1),
            q: vec![0.0],
            g: g3,
            h: vec![-1.0, 0.0],
            cones: vec![Cone::SecondOrder(2)],
        };
        for (problem, expected) in [
            (&infeasible, SolveStatus::PrimalInfeasible),
            (&unbounded, SolveStatus::DualInfeasible),
            (&soc_infeasible, SolveStatus::PrimalInfeasible),
        ] {
            let a = Ipm::default().solve(problem);
            let b = Clarabel::default().solve(problem);
            assert_eq!(b.status, expected);
            assert_eq!(a.status, expected, "{problem:?}");
        }
    }

    #[test]
    fn scaling_maps_z_to_lambda_and_s_to_lambda() {
        let b = Block::Soc { start: 0, dim: 3 };
        let (s, z) = ([2.0, 0.5, -0.7], [1.5, -0.3, 0.9]);
        let mut lambda = [0.0; 3];
        let w = nt_scaling(&b, &s, &z, &mut lambda, 1.0).expect("an SOC scaling");
        let mut ws = s;
        w.apply(&mut ws, true);
        for k in 0..3 {
            assert!((ws[k] - lambda[k]).abs() < 1e-12, "{ws:?} vs {lambda:?}");
        }
        // λ ∘ (λ \ d) = d.
        let d = [0.3, -0.2, 0.8];
        let mut u = [0.0; 3];
        jordan_divide(&b, &lambda, &d, &mut u);
        let mut back = [0.0; 3];
        jordan(&b, &lambda, &u, &mut back);
        for k in 0..3 {
            assert!((back[k] - d[k]).abs() < 1e-12);
        }
        // The step to the boundary lands on it.
        let du = [-1.0, 0.4, 0.2];
        let a = max_step(&b, &s, &du);
        let e: Vec<f64> = (0..3).map(|k| s[k] + a * du[k]).collect();
        assert!((e[0] - (e[1] * e[1] + e[2] * e[2]).sqrt()).abs() < 1e-12);
    }
}
