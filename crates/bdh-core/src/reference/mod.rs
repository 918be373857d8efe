//! Reference maps g (Section 5.2): anything that reports `g(z)`, `g_z` and `g_z̄` at points of
//! the domain. The projections read `|g_z|` on the boundary samples A, `conj(g_z̄)` on the
//! interior samples B, and `g(z0)`, `Arg g_z(z0)` at the anchor.

use num_complex::Complex64;

use crate::argument::CauchyFunction;
use crate::cauchy::Order;
use crate::harmonic_map::{HarmonicMap, Wirtinger};

/// A map the projections can start from.
pub trait ReferenceMap: Send + Sync {
    /// `g(z)`.
    fn eval(&self, z: Complex64) -> Complex64;
    /// `(g_z, g_z̄)` at `z`.
    fn derivatives(&self, z: Complex64) -> Wirtinger;
    /// `g` at many points.
    fn eval_many(&self, points: &[Complex64]) -> Vec<Complex64> {
        points.iter().map(|&z| self.eval(z)).collect()
    }
    /// `(g_z, g_z̄)` at many points.
    fn derivatives_many(&self, points: &[Complex64]) -> Vec<Wirtinger> {
        points.iter().map(|&z| self.derivatives(z)).collect()
    }
    /// `g` and `(g_z, g_z̄)` at many points (one pass where the map can share the work).
    fn eval_and_derivatives_many(&self, points: &[Complex64]) -> (Vec<Complex64>, Vec<Wirtinger>) {
        (self.eval_many(points), self.derivatives_many(points))
    }
    /// `g_z` as a holomorphic function in Cauchy coordinates, when g is harmonic in them
    /// (argument extraction then uses it directly instead of the fit (30)).
    fn holomorphic_gz(&self) -> Option<CauchyFunction> {
        None
    }
    /// The map itself when it is a harmonic map in Cauchy coordinates (its derivatives at the
    /// samples are then products with matrices precomputed for its cage).
    fn as_harmonic(&self) -> Option<&HarmonicMap> {
        None
    }
}

/// A harmonic map in Cauchy coordinates of its own cage: closed-form `g_z = Φ'`, `g_z̄ = conj(Ψ')`.
impl ReferenceMap for HarmonicMap {
    fn eval(&self, z: Complex64) -> Complex64 {
        HarmonicMap::eval(self, z)
    }
    fn derivatives(&self, z: Complex64) -> Wirtinger {
        HarmonicMap::derivatives(self, z)
    }
    fn eval_many(&self, points: &[Complex64]) -> Vec<Complex64> {
        HarmonicMap::eval_many(self, points)
    }
    fn derivatives_many(&self, points: &[Complex64]) -> Vec<Wirtinger> {
        HarmonicMap::derivatives_many(self, points)
    }
    fn eval_and_derivatives_many(&self, points: &[Complex64]) -> (Vec<Complex64>, Vec<Wirtinger>) {
        HarmonicMap::eval_and_derivatives_many(self, points, true, true)
    }
    fn as_harmonic(&self) -> Option<&HarmonicMap> {
        Some(self)
    }
    fn holomorphic_gz(&self) -> Option<CauchyFunction> {
        Some(CauchyFunction {
            cage: self.cage.clone(),
            coeffs: self.phi.clone(),
            order: Order::First,
        })
    }
}

/// Appends `e` to the energies of an alternating (local/global) iteration and says whether it
/// has converged: the relative change from the previous energy is at most `tol`.
fn record_energy(energies: &mut Vec<f64>, e: f64, tol: f64) -> bool {
    let done = energies
        .last()
        .is_some_and(|&prev| (prev - e).abs() <= tol * prev.max(1e-300));
    energies.push(e);
    done
}

pub mod arap;
pub mod har_arap;
pub mod harmonic_coordinates;
pub mod laplacian;
pub mod p2p;
