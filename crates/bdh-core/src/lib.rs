//! # bdh-core
//!
//! The mathematics of Levi & Weber, "On the Convexity and Feasibility of the Bounded Distortion
//! Harmonic Mapping Problem" (SIGGRAPH 2016): planar harmonic maps `f = Φ + conj(Ψ)` on a simply
//! connected polygon, expressed in Cauchy coordinates of a cage slightly offset outside it, and
//! their distortion.
//!
//! One module per concept of the paper:
//!
//! - [`polygon`]: the domain boundary P (parsed, validated, counterclockwise).
//! - [`cage`]: the Cauchy cage P̂, an outward offset of P (Section 5.1).
//! - [`mesh`]: the constrained Delaunay triangulation M of P, its adjacency and spanning tree.
//! - [`samples`]: the boundary samples A and interior samples B (Section 5.1).
//! - [`cauchy`]: Cauchy coordinates `C_j`, `C'_j`, `C''_j` (Eqs. (11)-(12)).
//! - [`harmonic_map`]: `f = Φ + conj(Ψ)` from coefficients `φ, ψ`, or from `l = log Φ'` and `ψ`
//!   or `ν`.
//! - [`distortion`]: `k_f, σ_f, Σ_f, τ_f` (Eqs. (4)-(5), Definition 1) and piecewise-linear checks.
//! - [`reference`](mod@reference): reference maps g (harmonic, Cauchy cage, point-to-point, ARAP, PL maps).
//! - [`argument`]: argument extraction (Section 6.3, Algorithm 4).
//! - [`conic`]: the solver-neutral conic problem and the clarabel back end.
//! - [`ipm`]: the structure-exploiting interior-point back end for the spaces' conic problems.
//! - [`piecewise_linear`]: sums of convex piecewise-linear functions (the LP (28)) by a warm-startable simplex.
//! - [`integration`]: Gauss-Lobatto integration of `Φ'` along the spanning tree.
//! - [`certificate`]: distortion measured where the bounds were not imposed.
//! - [`proof`]: the bounds proved on the boundary between samples (with Chen-Weber Theorem 4,
//!   everywhere).
//! - [`spaces`]: the projections via H, Lν and Lψ (Algorithms 1-3) and their precomputation.
//! - [`limits`]: the largest input a setup takes on.
//! - [`scene`]: the scene format `bdh-scene/1`.
//! - [`corpus`]: seeded random scenes for evaluation.
//! - [`examples`]: the test and bench scenes (the bent bar, the disk, the square with a zero).
//! - [`export`]: the exported mesh, refined where a triangle misses the bounds.
//! - [`obj`]: Wavefront OBJ output of meshes and their deformations.
//! - [`map_file`]: the `bdh-map/1` file of a projected map.
//!
//! Points of the plane are complex numbers `z = x + iy` ([`num_complex::Complex64`]) throughout.

pub mod argument;
pub mod baselines;
pub mod cage;
pub mod cauchy;
pub mod certificate;
pub mod conic;
pub mod corpus;
mod denormals;
pub mod distortion;
pub mod examples;
pub mod export;
pub mod harmonic_map;
pub mod integration;
pub mod ipm;
pub mod limits;
pub mod map_file;
pub mod mesh;
pub mod obj;
mod parallel;
pub mod piecewise_linear;
pub mod polygon;
pub mod proof;
pub mod reference;
pub mod samples;
pub mod scene;
pub mod spaces;

pub use num_complex::Complex64;

/// Shorthand for `Complex64::new(x, y)`.
#[inline]
pub fn c(x: f64, y: f64) -> Complex64 {
    Complex64::new(x, y)
}

/// `cross(a, b) = Im(conj(a) b)`: the z component of the 2D cross product.
#[inline]
pub(crate) fn cross(a: Complex64, b: Complex64) -> f64 {
    a.re * b.im - a.im * b.re
}

/// `dot(a, b) = Re(conj(a) b)`.
#[inline]
pub(crate) fn dot(a: Complex64, b: Complex64) -> f64 {
    a.re * b.re + a.im * b.im
}
