//! Point-to-point Cauchy-Green coordinates (Weber et al. 2009), the `"p2p"` reference: the
//! holomorphic map `g = Σ C_j φ_j` on the scene's cage that best meets the positional constraints
//! `g(c_i) ≈ f_i`, regularised by the smoothness of g along the boundary:
//!
//! `min_φ Σ_i |Σ_j C_j(c_i) φ_j - f_i|² + μ Σ_{p ∈ A} |g''(p)|² h + ε Σ_j |φ_j - z_j|²`
//!
//! with `h` the spacing of the boundary samples and `μ = 1e-5 · diam³` (so both terms are areas:
//! `|g''|² h μ` has units of length²), and a small `ε = 1e-7 · (1 + ‖C_handlesᴴ C_handles‖)` that
//! picks the map closest to the identity among those the data leave free (affine maps have
//! `g'' = 0`, so one handle fixes only the translation). It is solved for the displacement
//! `δ = φ - z` (the identity has `C(c_i) z = c_i` and `g'' = 0`): the normal equations
//! `(C_hᴴC_h + μ h D₂ᴴD₂ + ε) δ = C_hᴴ (f - c)`, Hermitian positive definite, by Cholesky. With every
//! target at its source the right-hand side vanishes and g is exactly the identity.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::cauchy::{self, Order};
use crate::harmonic_map::HarmonicMap;

/// The smoothness weight factor α in `μ = α · diam³`.
pub const SMOOTHNESS: f64 = 1e-5;

/// What the fit needs that depends only on the cage, the boundary samples and the handle sources.
#[derive(Debug, Clone)]
pub struct P2pSystem {
    cage: Vec<Complex64>,
    /// `C_j(c_i)`: handles × n.
    c_handles: DMatrix<Complex64>,
    /// The handle sources `c_i`.
    sources: Vec<Complex64>,
    /// `Aᴴ A` of the whole quadratic form (n × n), factored once.
    cholesky: Option<nalgebra::Cholesky<Complex64, nalgebra::Dyn>>,
}

impl P2pSystem {
    /// Precomputes for `cage`, boundary samples `a` (spacing `h`), handle `sources`, `diameter`.
    pub fn new(
        cage: &[Complex64],
        a: &[Complex64],
        h: f64,
        sources: &[Complex64],
        diameter: f64,
    ) -> Self {
        let c_handles = cauchy::matrix(cage, sources, Order::Value);
        let d2 = cauchy::matrix(cage, a, Order::Second);
        let mu = SMOOTHNESS * diameter.powi(3) * h;
        let hh = c_handles.adjoint() * &c_handles;
        let epsilon = 1e-7 * (1.0 + hh.norm());
        let mut m = hh + d2.adjoint() * &d2 * Complex64::new(mu, 0.0);
        for j in 0..cage.len() {
            m[(j, j)] += Complex64::new(epsilon, 0.0);
        }
        Self {
            cage: cage.to_vec(),
            c_handles,
            sources: sources.to_vec(),
            cholesky: m.cholesky(),
        }
    }

    /// The map meeting `targets` (one per source) as well as the energy allows; `None` if the
    /// system could not be factored (it is positive definite by construction; this is a guard).
    pub fn solve(&self, targets: &[Complex64]) -> Option<HarmonicMap> {
        let chol = self.cholesky.as_ref()?;
        let moved: Vec<Complex64> = targets
            .iter()
            .zip(&self.sources)
            .map(|(f, c)| f - c)
            .collect();
        let rhs = self.c_handles.adjoint() * DVector::from_column_slice(&moved);
        let delta = chol.solve(&rhs);
        Some(HarmonicMap {
            cage: self.cage.clone(),
            phi: self
                .cage
                .iter()
                .zip(delta.iter())
                .map(|(z, d)| z + d)
                .collect(),
            psi: vec![Complex64::new(0.0, 0.0); self.cage.len()],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cage::{Cage, CageParams};
    use crate::polygon::Polygon;
    use crate::reference::ReferenceMap;
    use crate::samples::BoundarySamples;

    fn bar() -> (Polygon, Cage, Vec<Complex64>) {
        let p = crate::examples::bar();
        let cage = Cage::offset(
            &p,
            &CageParams {
                min_vertices: 60,
                ..Default::default()
            },
        )
        .unwrap();
        let a = BoundarySamples::uniform(&p, 400).points;
        (p, cage, a)
    }

    #[test]
    fn untouched_handles_give_the_identity() {
        let (p, cage, a) = bar();
        let sources = [crate::c(0.5, 0.5), crate::c(5.5, 0.5), crate::c(3.0, 0.2)];
        let sys = P2pSystem::new(
            cage.vertices(),
            &a,
            p.perimeter() / 400.0,
            &sources,
            p.diameter(),
        );
        let g = sys.solve(&sources).unwrap();
        for z in [crate::c(1.0, 0.3), crate::c(4.0, 0.9)] {
            assert!((ReferenceMap::eval(&g, z) - z).norm() < 1e-9);
            let w = ReferenceMap::derivatives(&g, z);
            assert!((w.fz - 1.0).norm() < 1e-9 && w.fzbar.norm() < 1e-12);
        }
    }

    #[test]
    fn few_handles_are_met_and_the_map_is_holomorphic() {
        let (p, cage, a) = bar();
        let sources = [crate::c(0.5, 0.5), crate::c(5.5, 0.5), crate::c(3.0, 0.5)];
        let targets = [crate::c(0.5, 0.5), crate::c(4.5, 2.5), crate::c(3.0, 1.2)];
        let sys = P2pSystem::new(
            cage.vertices(),
            &a,
            p.perimeter() / 400.0,
            &sources,
            p.diameter(),
        );
        let g = sys.solve(&targets).unwrap();
        for (s, t) in sources.iter().zip(&targets) {
            let err = (ReferenceMap::eval(&g, *s) - t).norm();
            assert!(err < 0.01 * p.diameter(), "handle error {err}");
        }
        assert!(
            ReferenceMap::derivatives(&g, crate::c(2.0, 0.5))
                .fzbar
                .norm()
                < 1e-12
        );
    }
}
