//! Harmonic ARAP, the `"har_arap"` reference: the as-rigid-as-possible energy over the harmonic
//! maps `f = Φ + conj(Ψ)` of the Cauchy basis, without distortion bounds (the paper's
//! "unconstrained har-ARAP", Section 7; a simplified Chen & Weber 2015).
//!
//! With `Φ = Σ C_j φ_j`, `Ψ = Σ C_j ψ_j`, `f_z = Φ'` and `f_z̄ = conj(Ψ')`, the Frobenius distance
//! of the Jacobian to a rotation `r` (a unit complex number) is `‖J - R‖² = 2(|f_z - r|² + |f_z̄|²)`.
//! Over interior samples `p_s` with quadrature weights `w_s` (the mesh's barycenters and triangle
//! areas) and soft positional constraints `f(c_i) ≈ t_i`:
//!
//! `E(φ, ψ, r) = Σ_s w_s (|Φ'(p_s) - r_s|² + |Ψ'(p_s)|²) + λ Σ_i |f(c_i) - t_i|² + ε (|φ - z|² + |ψ|²)`
//!
//! Local step: `r_s = Φ'(p_s) / |Φ'(p_s)|`. Global step: with `χ = conj(ψ)` the map is
//! complex-linear, `f(c) = C(c) φ + conj(C(c)) χ`, and `|Ψ'| = |conj(C') χ|`, so the step is one
//! complex least-squares problem in `(φ, χ)` whose `2n × 2n` normal matrix depends only on the
//! cage, the samples and the handle sources: it is factored once (Cholesky) and every iteration
//! and drag only forms a right-hand side. Each step lowers `E`, so the energy decreases
//! monotonically.
//!
//! `λ = HANDLE_WEIGHT · area / diam²` makes a handle missed by 0.3% of the diameter cost about as
//! much as a unit strain over the whole shape; `ε = 1e-10 · tr(M) / 2n` picks, among maps the data
//! leave free (constants are invisible to `C'`), the one closest to the identity. With every
//! target at its source the identity has `E = 0` and is the minimiser.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::cauchy::{self, Order};
use crate::harmonic_map::HarmonicMap;

/// The handle weight factor in `λ = HANDLE_WEIGHT · area / diam²`.
pub const HANDLE_WEIGHT: f64 = 1e5;

/// What harmonic ARAP needs that depends only on the cage, the samples and the handle sources.
pub struct HarArap {
    cage: Vec<Complex64>,
    /// `C'_j(p_s)`: samples × n.
    d: DMatrix<Complex64>,
    weights: Vec<f64>,
    /// `C_j(c_i)`: handles × n.
    c_handles: DMatrix<Complex64>,
    lambda: f64,
    epsilon: f64,
    cholesky: nalgebra::Cholesky<Complex64, nalgebra::Dyn>,
}

/// The result of [`HarArap::solve`].
#[derive(Debug, Clone)]
pub struct HarArapSolution {
    pub map: HarmonicMap,
    /// `E` after each iteration (with the rotations of that iterate).
    pub energies: Vec<f64>,
}

impl HarArap {
    /// Precomputes for `cage`, interior `samples` with quadrature `weights`, handle `sources`,
    /// and the shape's `area` and `diameter` (which set `λ`).
    pub fn new(
        cage: &[Complex64],
        samples: &[Complex64],
        weights: &[f64],
        sources: &[Complex64],
        area: f64,
        diameter: f64,
    ) -> Result<Self, String> {
        if samples.len() != weights.len() {
            return Err("har_arap: one weight per sample".into());
        }
        if sources.is_empty() {
            return Err("har_arap: needs at least one handle".into());
        }
        let n = cage.len();
        let d = cauchy::matrix(cage, samples, Order::First);
        let c_handles = cauchy::matrix(cage, sources, Order::Value);
        let lambda = HANDLE_WEIGHT * area / (diameter * diameter).max(1e-300);
        // G = Dᴴ W D by real products: with D = X + iY (rows scaled by √w),
        // DᴴD = (XᵀX + YᵀY) + i(XᵀY - YᵀX).
        let x = DMatrix::from_fn(samples.len(), n, |s, j| d[(s, j)].re * weights[s].sqrt());
        let y = DMatrix::from_fn(samples.len(), n, |s, j| d[(s, j)].im * weights[s].sqrt());
        let (xx, yy, xy) = (x.tr_mul(&x), y.tr_mul(&y), x.tr_mul(&y));
        let gram = DMatrix::from_fn(n, n, |i, j| {
            Complex64::new(xx[(i, j)] + yy[(i, j)], xy[(i, j)] - xy[(j, i)])
        });
        let hh = c_handles.adjoint() * &c_handles;
        let hc = c_handles.adjoint() * c_handles.map(|c| c.conj());
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            for j in 0..n {
                let l = Complex64::new(lambda, 0.0);
                m[(i, j)] = gram[(i, j)] + l * hh[(i, j)];
                m[(n + i, n + j)] = gram[(i, j)].conj() + l * hh[(i, j)].conj();
                m[(i, n + j)] = l * hc[(i, j)];
                m[(n + i, j)] = l * hc[(j, i)].conj();
            }
        }
        let trace: f64 = (0..2 * n).map(|i| m[(i, i)].re).sum();
        let epsilon = 1e-10 * trace / (2 * n) as f64;
        for i in 0..2 * n {
            m[(i, i)] += Complex64::new(epsilon, 0.0);
        }
        let cholesky = m
            .cholesky()
            .ok_or_else(|| "har_arap: the normal matrix could not be factored".to_string())?;
        Ok(Self {
            cage: cage.to_vec(),
            d,
            weights: weights.to_vec(),
            c_handles,
            lambda,
            epsilon,
            cholesky,
        })
    }

    /// `Φ'` at the samples.
    fn phi_prime(&self, phi: &DVector<Complex64>) -> DVector<Complex64> {
        &self.d * phi
    }

    /// `E(φ, χ, r)` with the best rotations `r = Φ'/|Φ'|` (`χ = conj(ψ)`); `fz` is `Φ'` at the
    /// samples for this φ.
    fn energy(
        &self,
        phi: &DVector<Complex64>,
        fz: &DVector<Complex64>,
        chi: &DVector<Complex64>,
        t: &[Complex64],
    ) -> f64 {
        let psi_prime = &self.d * chi.map(|c| c.conj());
        let mut e = 0.0;
        for s in 0..self.weights.len() {
            let r = rotation(fz[s]);
            e += self.weights[s] * ((fz[s] - r).norm_sqr() + psi_prime[s].norm_sqr());
        }
        let at_handles = &self.c_handles * phi + self.c_handles.map(|c| c.conj()) * chi;
        for (f, t) in at_handles.iter().zip(t) {
            e += self.lambda * (f - t).norm_sqr();
        }
        for (j, z) in self.cage.iter().enumerate() {
            e += self.epsilon * ((phi[j] - z).norm_sqr() + chi[j].norm_sqr());
        }
        e
    }

    /// Alternates local and global steps from `initial` (default: the identity) until the
    /// relative energy change is below `tol` or `max_iter` iterations.
    pub fn solve(
        &self,
        targets: &[Complex64],
        initial: Option<&HarmonicMap>,
        max_iter: usize,
        tol: f64,
    ) -> HarArapSolution {
        let n = self.cage.len();
        let (mut phi, mut chi) = match initial {
            Some(m) if m.phi.len() == n => (
                DVector::from_column_slice(&m.phi),
                DVector::from_iterator(n, m.psi.iter().map(|p| p.conj())),
            ),
            _ => (DVector::from_column_slice(&self.cage), DVector::zeros(n)),
        };
        let t = DVector::from_column_slice(targets);
        // The handle part of the right-hand side: λ [Cᴴ t; Cᵀ t] + ε [z; 0].
        let mut fixed = DVector::zeros(2 * n);
        let top = self.c_handles.adjoint() * &t;
        let bottom = self.c_handles.transpose() * &t;
        for j in 0..n {
            fixed[j] = top[j] * self.lambda + self.cage[j] * self.epsilon;
            fixed[n + j] = bottom[j] * self.lambda;
        }
        let mut energies = Vec::new();
        // Φ' of the current φ: the next local step's input and the energy's, computed once.
        let mut fz = self.phi_prime(&phi);
        for _ in 0..max_iter {
            let wr = DVector::from_iterator(
                fz.len(),
                fz.iter().zip(&self.weights).map(|(&f, &w)| rotation(f) * w),
            );
            let mut rhs = fixed.clone();
            let dr = self.d.ad_mul(&wr);
            for j in 0..n {
                rhs[j] += dr[j];
            }
            let sol = self.cholesky.solve(&rhs);
            phi = sol.rows(0, n).into_owned();
            chi = sol.rows(n, n).into_owned();
            fz = self.phi_prime(&phi);
            let e = self.energy(&phi, &fz, &chi, targets);
            if super::record_energy(&mut energies, e, tol) {
                break;
            }
        }
        HarArapSolution {
            map: HarmonicMap {
                cage: self.cage.clone(),
                phi: phi.iter().copied().collect(),
                psi: chi.iter().map(|c| c.conj()).collect(),
            },
            energies,
        }
    }
}

/// `r = f / |f|`, the identity where `f` vanishes.
fn rotation(f: Complex64) -> Complex64 {
    let n = f.norm();
    if n > 0.0 {
        f / n
    } else {
        Complex64::new(1.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use crate::cage::{Cage, CageParams};
    use crate::mesh::{Mesh, MeshParams};
    use crate::polygon::Polygon;
    use crate::reference::ReferenceMap;

    fn setup(sources: &[Complex64]) -> (Polygon, HarArap) {
        let p = crate::examples::bar();
        let cage = Cage::offset(
            &p,
            &CageParams {
                min_vertices: 40,
                ..Default::default()
            },
        )
        .unwrap();
        let mesh = Mesh::build(
            &p,
            &MeshParams {
                triangles: 1500,
                ..Default::default()
            },
        )
        .unwrap();
        let h = HarArap::new(
            cage.vertices(),
            &mesh.barycenters(),
            &mesh.areas(),
            sources,
            p.area(),
            p.diameter(),
        )
        .unwrap();
        (p, h)
    }

    #[test]
    fn untouched_handles_give_the_identity() {
        let sources = [c(0.5, 0.5), c(5.5, 0.5)];
        let (_, h) = setup(&sources);
        let sol = h.solve(&sources, None, 20, 1e-12);
        for z in [c(1.0, 0.3), c(4.0, 0.9), c(5.9, 0.05)] {
            assert!((ReferenceMap::eval(&sol.map, z) - z).norm() < 1e-9);
            let w = ReferenceMap::derivatives(&sol.map, z);
            assert!((w.fz - 1.0).norm() < 1e-9 && w.fzbar.norm() < 1e-9);
        }
        assert!(
            sol.energies.iter().all(|&e| e < 1e-12),
            "{:?}",
            sol.energies
        );
    }

    #[test]
    fn rigid_handle_motion_is_reproduced_and_the_energy_decreases() {
        let sources = [c(0.5, 0.5), c(5.5, 0.5), c(3.0, 0.2)];
        let (_, h) = setup(&sources);
        let motion = |z: Complex64| Complex64::from_polar(1.0, 0.7) * z + c(1.0, 2.0);
        let targets: Vec<Complex64> = sources.iter().map(|&z| motion(z)).collect();
        let sol = h.solve(&targets, None, 300, 0.0);
        for z in [c(1.0, 0.3), c(4.0, 0.9)] {
            let err = (ReferenceMap::eval(&sol.map, z) - motion(z)).norm();
            assert!(err < 1e-4, "rigid motion not reproduced: {err}");
        }
        for w in sol.energies.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-9) + 1e-15, "{} -> {}", w[0], w[1]);
        }
    }

    #[test]
    fn a_bend_meets_the_handles_and_is_harmonic_not_holomorphic() {
        let sources = [c(0.5, 0.5), c(5.5, 0.5), c(3.0, 0.5)];
        let targets = [c(0.5, 0.5), c(4.5, 2.5), c(3.0, 1.0)];
        let (p, h) = setup(&sources);
        let sol = h.solve(&targets, None, 100, 1e-8);
        assert!(sol.energies.len() > 2);
        for w in sol.energies.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-9), "{} -> {}", w[0], w[1]);
        }
        for (s, t) in sources.iter().zip(&targets) {
            let err = (ReferenceMap::eval(&sol.map, *s) - t).norm();
            assert!(err < 0.01 * p.diameter(), "handle error {err}");
        }
        // f_z̄ = conj(Ψ') is not identically zero: the map uses its antiholomorphic part.
        let w = ReferenceMap::derivatives(&sol.map, c(3.0, 0.5));
        assert!(w.fzbar.norm() > 1e-6);
    }
}
