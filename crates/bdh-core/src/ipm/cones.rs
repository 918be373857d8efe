//! The cones of `K` as scaling blocks, their Jordan algebra and the Nesterov-Todd scaling
//! `W` with `W z = W⁻¹ s = λ` (Vandenberghe 2010, §4). For an SOC with `s̄ = s/√(sᵀJs)`,
//! `z̄ = z/√(zᵀJz)`, `γ = √((1 + z̄ᵀs̄)/2)`, `w̄ = (s̄ + J z̄)/(2γ)` and `η = (sᵀJs / zᵀJz)^{1/4}`:
//! `W = η [[w̄₀, w̄₁ᵀ], [w̄₁, I + w̄₁w̄₁ᵀ/(1 + w̄₀)]]`; `W⁻¹` is the same with `1/η` and `-w̄₁`. For
//! the orthant, `W = diag(√(s/z))`; exponential cones take the primal-dual scaling of
//! [`super::exponential`].

use super::exponential;

/// One scaling block: a single orthant row, one second-order cone or one exponential cone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Block {
    Orthant(usize),
    Soc { start: usize, dim: usize },
    Exp { start: usize },
}

impl Block {
    pub(super) fn range(&self) -> std::ops::Range<usize> {
        match *self {
            Block::Orthant(i) => i..i + 1,
            Block::Soc { start, dim } => start..start + dim,
            Block::Exp { start } => start..start + 3,
        }
    }

    /// The barrier parameter: 1 for an orthant row and an SOC (in the Jordan-algebra
    /// normalisation `sᵀz = μ` on the central path), 3 for the exponential cone.
    pub(super) fn degree(&self) -> f64 {
        match self {
            Block::Exp { .. } => 3.0,
            _ => 1.0,
        }
    }
}

/// The Nesterov-Todd scaling of one block.
#[derive(Debug, Clone)]
pub(super) enum Scaling {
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
    pub(super) fn apply(&self, u: &mut [f64], inverse: bool) {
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
    pub(super) fn inverse_squared(&self, u: &mut [f64]) {
        match self {
            Scaling::Exp(e) => e.h_solve(u),
            _ => {
                self.apply(u, true);
                self.apply(u, true);
            }
        }
    }

    /// `u ← W² u` (`H u` for the exponential cone).
    pub(super) fn squared(&self, u: &mut [f64]) {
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
pub(super) fn jordan(block: &Block, u: &[f64], v: &[f64], out: &mut [f64]) {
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
pub(super) fn jordan_divide(block: &Block, lambda: &[f64], d: &[f64], out: &mut [f64]) {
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
pub(super) fn max_step(block: &Block, u: &[f64], du: &[f64]) -> f64 {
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

/// Whether `u` is in the interior of the block's cone (or of its dual, for the exponential cone:
/// the other cones are self-dual).
pub(super) fn interior(block: &Block, u: &[f64], dual: bool) -> bool {
    match block {
        Block::Exp { .. } if dual => exponential::dual_interior(u),
        Block::Exp { .. } => exponential::primal_interior(u),
        _ => cone_violation(block, u) < 0.0,
    }
}

/// `inf{α : u + α e ∈ K}` on one block (negative when `u` is interior).
pub(super) fn cone_violation(block: &Block, u: &[f64]) -> f64 {
    match block {
        Block::Orthant(_) => -u[0],
        Block::Soc { .. } => u[1..].iter().map(|x| x * x).sum::<f64>().sqrt() - u[0],
        // Started at the central point instead.
        Block::Exp { .. } => f64::NEG_INFINITY,
    }
}

/// The scaling point of `s`, `z` (both interior) and `λ = W z`; for the exponential cone the
/// primal-dual `H` (`None` if it is not positive definite).
pub(super) fn nt_scaling(
    block: &Block,
    s: &[f64],
    z: &[f64],
    lambda: &mut [f64],
    mu: f64,
) -> Option<Scaling> {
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
