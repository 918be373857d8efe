//! The distortion quantities a picture colours by, their ranges against the bounds, and their
//! values from `(f_z, f_z̄)`: `k_f = |f_z̄|/|f_z|`, `σ_f = |f_z| − |f_z̄|`, `Σ_f = |f_z| + |f_z̄|`
//! and `τ_f = max(Σ_f, 1/σ_f)` (Eqs. (4)-(5)).

use bdh_core::distortion::{Bounds, PointDistortion};
use bdh_core::harmonic_map::Wirtinger;

/// The quantity the colormap shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Tau,
    K,
    Sigma,
    BigSigma,
}

impl Quantity {
    pub const ALL: [Quantity; 4] = [
        Quantity::Tau,
        Quantity::K,
        Quantity::Sigma,
        Quantity::BigSigma,
    ];

    pub fn label(&self) -> &'static str {
        match self {
            Quantity::Tau => "τ_f = max(Σ_f, 1/σ_f)",
            Quantity::K => "k_f",
            Quantity::Sigma => "σ_f",
            Quantity::BigSigma => "Σ_f",
        }
    }

    /// The colormap's range: from the undistorted value (or 0) to past the bound, so that a
    /// value beyond its bound shows in the upper part of the map.
    pub fn range(&self, b: &Bounds) -> [f32; 2] {
        match self {
            Quantity::Tau => [1.0, b.big_sigma.max(1.0 / b.sigma) as f32],
            Quantity::K => [0.0, 1.0],
            Quantity::Sigma => [0.0, 1.0f32.max(b.sigma as f32 * 2.0)],
            Quantity::BigSigma => [0.0, b.big_sigma as f32],
        }
    }

    /// The bound on this quantity, with its name, as a legend marks it.
    pub fn bound(&self, b: &Bounds) -> (f32, String) {
        match self {
            Quantity::Tau => (
                b.big_sigma.max(1.0 / b.sigma) as f32,
                format!("max(Σ, 1/σ) = {:.3}", b.big_sigma.max(1.0 / b.sigma)),
            ),
            Quantity::K => (b.k as f32, format!("k = {}", b.k)),
            Quantity::Sigma => (b.sigma as f32, format!("σ = {}", b.sigma)),
            Quantity::BigSigma => (b.big_sigma as f32, format!("Σ = {}", b.big_sigma)),
        }
    }

    /// This quantity's values in `d`.
    pub fn values<'a>(&self, d: &'a Distortions) -> &'a [f32] {
        match self {
            Quantity::Tau => &d.tau,
            Quantity::K => &d.k,
            Quantity::Sigma => &d.sigma,
            Quantity::BigSigma => &d.big_sigma,
        }
    }
}

/// τ, k, σ and Σ at a set of points or triangles, for the colormap (where the map does not
/// preserve orientation: τ infinite, σ 0).
#[derive(Debug, Clone, Default)]
pub struct Distortions {
    pub tau: Vec<f32>,
    pub k: Vec<f32>,
    pub sigma: Vec<f32>,
    pub big_sigma: Vec<f32>,
}

impl Distortions {
    pub fn of(derivatives: &[Wirtinger]) -> Self {
        let mut out = Self::default();
        for w in derivatives {
            let d = PointDistortion::new(*w);
            let preserving = d.orientation_preserving;
            out.tau.push(if preserving {
                d.tau as f32
            } else {
                f32::INFINITY
            });
            out.k.push(d.k.min(1e3) as f32);
            out.sigma
                .push(if preserving { d.sigma as f32 } else { 0.0 });
            out.big_sigma.push(d.big_sigma as f32);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bdh_core::Complex64;

    /// f = 2z + 0.5 z̄: f_z = 2, f_z̄ = 0.5, so k = 1/4, σ = 1.5, Σ = 2.5, τ = 2.5; f = z̄ reverses
    /// orientation.
    #[test]
    fn distortions_in_closed_form() {
        let w = |a: f64, b: f64| Wirtinger {
            fz: Complex64::new(a, 0.0),
            fzbar: Complex64::new(0.0, b),
        };
        let d = Distortions::of(&[w(2.0, 0.5), w(0.0, 1.0)]);
        assert_eq!(d.k[0], 0.25);
        assert_eq!((d.sigma[0], d.big_sigma[0], d.tau[0]), (1.5, 2.5, 2.5));
        assert_eq!((d.tau[1], d.sigma[1]), (f32::INFINITY, 0.0));
        let b = Bounds {
            sigma: 0.2,
            big_sigma: 3.0,
            k: 0.5,
        };
        assert_eq!(Quantity::Tau.range(&b), [1.0, 5.0]);
        assert_eq!(Quantity::K.bound(&b).0, 0.5);
    }
}
