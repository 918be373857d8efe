//! Planar harmonic maps `f = Φ + conj(Ψ)` with `Φ, Ψ` holomorphic in Cauchy coordinates
//! (Section 4, Eq. (8); Section 5.1, Eqs. (11)-(12)).
//!
//! Two forms:
//! - [`HarmonicMap`]: `Φ = Σ C_j φ_j`, `Ψ = Σ C_j ψ_j`. Then `f_z = Φ' = Σ C'_j φ_j` and
//!   `f_z̄ = conj(Ψ') = conj(Σ C'_j ψ_j)`.
//! - [`LogHarmonicMap`]: the form the projections return, `l = log Φ' = Σ C_j l_j` and
//!   `Ψ = Σ C_j ψ_j`, so `f_z = e^{l}` and `f_z̄ = conj(Ψ')`; `Φ` itself comes from integrating
//!   `e^{l}` along the mesh.

use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::cauchy::{self, Order};

/// `f = Σ C_j φ_j + conj(Σ C_j ψ_j)` on a cage `z_1..z_n`.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicMap {
    pub cage: Vec<Complex64>,
    pub phi: Vec<Complex64>,
    pub psi: Vec<Complex64>,
}

/// The Wirtinger derivatives `(f_z, f_z̄)` of a map at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wirtinger {
    pub fz: Complex64,
    pub fzbar: Complex64,
}

impl HarmonicMap {
    /// The identity `f(z) = z`: `φ_j = z_j`, `ψ_j = 0`.
    pub fn identity(cage: &[Complex64]) -> Self {
        Self {
            cage: cage.to_vec(),
            phi: cage.to_vec(),
            psi: vec![Complex64::new(0.0, 0.0); cage.len()],
        }
    }

    /// `f(z) = Φ(z) + conj(Ψ(z))`.
    pub fn eval(&self, z: Complex64) -> Complex64 {
        cauchy::eval(&self.cage, &self.phi, z, Order::Value)
            + cauchy::eval(&self.cage, &self.psi, z, Order::Value).conj()
    }

    /// `f_z = Φ'(z)`, `f_z̄ = conj(Ψ'(z))`.
    pub fn derivatives(&self, z: Complex64) -> Wirtinger {
        Wirtinger {
            fz: cauchy::eval(&self.cage, &self.phi, z, Order::First),
            fzbar: cauchy::eval(&self.cage, &self.psi, z, Order::First).conj(),
        }
    }

    /// `f` at many points, in one pass over the cage per point ([`cauchy::sums`]).
    pub fn eval_many(&self, points: &[Complex64]) -> Vec<Complex64> {
        self.eval_and_derivatives_many(points, true, false).0
    }

    /// `(f_z, f_z̄)` at many points ([`cauchy::sums`]).
    pub fn derivatives_many(&self, points: &[Complex64]) -> Vec<Wirtinger> {
        self.eval_and_derivatives_many(points, false, true).1
    }

    /// `f` (when `value`) and `(f_z, f_z̄)` (when `first`) at many points, one logarithm per
    /// cage edge and point serving all four sums; empty where not asked for.
    pub fn eval_and_derivatives_many(
        &self,
        points: &[Complex64],
        value: bool,
        first: bool,
    ) -> (Vec<Complex64>, Vec<Wirtinger>) {
        let (v, d) = cauchy::sums(&self.cage, &[&self.phi, &self.psi], points, value, first);
        let values = if value {
            v[0].iter().zip(&v[1]).map(|(a, b)| a + b.conj()).collect()
        } else {
            Vec::new()
        };
        let derivatives = if first {
            d[0].iter()
                .zip(&d[1])
                .map(|(&fz, p)| Wirtinger {
                    fz,
                    fzbar: p.conj(),
                })
                .collect()
        } else {
            Vec::new()
        };
        (values, derivatives)
    }
}

/// The second holomorphic function of a log-form map.
#[derive(Debug, Clone, PartialEq)]
pub enum Antiholomorphic {
    /// `Ψ = Σ C_j ψ_j` (spaces H and Lψ): `conj(f_z̄) = Ψ'`.
    Psi(Vec<Complex64>),
    /// The second complex dilatation `ν = Σ C_j ν_j` (space Lν): `conj(f_z̄) = ν e^{l}`, and
    /// `Ψ = ∫ ν e^{l}` is known only by integration.
    Nu(Vec<Complex64>),
}

/// `f_z = e^{l(z)}` with `l = Σ C_j l_j`, and `f_z̄` from [`Antiholomorphic`].
#[derive(Debug, Clone, PartialEq)]
pub struct LogHarmonicMap {
    pub cage: Vec<Complex64>,
    pub l: Vec<Complex64>,
    pub anti: Antiholomorphic,
}

impl LogHarmonicMap {
    /// `l(z) = log f_z(z)`.
    pub fn l(&self, z: Complex64) -> Complex64 {
        cauchy::eval(&self.cage, &self.l, z, Order::Value)
    }

    /// `Ψ(z)` in closed form, when the map carries ψ.
    pub fn psi(&self, z: Complex64) -> Option<Complex64> {
        match &self.anti {
            Antiholomorphic::Psi(psi) => Some(cauchy::eval(&self.cage, psi, z, Order::Value)),
            Antiholomorphic::Nu(_) => None,
        }
    }

    /// `f_z = e^{l}`, `f_z̄ = conj(Ψ')` or `conj(ν e^{l})`.
    pub fn derivatives(&self, z: Complex64) -> Wirtinger {
        let fz = self.l(z).exp();
        let conj_fzbar = match &self.anti {
            Antiholomorphic::Psi(psi) => cauchy::eval(&self.cage, psi, z, Order::First),
            Antiholomorphic::Nu(nu) => cauchy::eval(&self.cage, nu, z, Order::Value) * fz,
        };
        Wirtinger {
            fz,
            fzbar: conj_fzbar.conj(),
        }
    }

    /// `(f_z, f_z̄)` from the precomputed matrices `c` (values `C_j`) and `d` (`C'_j`) at the same
    /// points.
    pub fn derivatives_from(
        &self,
        c: &DMatrix<Complex64>,
        d: &DMatrix<Complex64>,
    ) -> Vec<Wirtinger> {
        let l = cauchy::apply(c, &self.l);
        let conj_fzbar: Vec<Complex64> = match &self.anti {
            Antiholomorphic::Psi(psi) => cauchy::apply(d, psi),
            Antiholomorphic::Nu(nu) => cauchy::apply(c, nu)
                .iter()
                .zip(l.iter())
                .map(|(n, l)| n * l.exp())
                .collect(),
        };
        l.iter()
            .zip(conj_fzbar)
            .map(|(l, p)| Wirtinger {
                fz: l.exp(),
                fzbar: p.conj(),
            })
            .collect()
    }

    /// `(f_z, f_z̄)` at many points.
    pub fn derivatives_many(&self, points: &[Complex64]) -> Vec<Wirtinger> {
        let (c, d) = cauchy::value_and_first(&self.cage, points);
        self.derivatives_from(&c, &d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;

    fn cage() -> Vec<Complex64> {
        (0..32)
            .map(|k| Complex64::from_polar(1.2, std::f64::consts::TAU * k as f64 / 32.0))
            .collect()
    }

    #[test]
    fn identity_map() {
        let f = HarmonicMap::identity(&cage());
        for z in [c(0.1, 0.2), c(-0.5, 0.7), c(0.0, -0.99)] {
            assert!((f.eval(z) - z).norm() < 1e-12);
            let d = f.derivatives(z);
            assert!((d.fz - 1.0).norm() < 1e-12 && d.fzbar.norm() < 1e-12);
        }
    }

    #[test]
    fn affine_harmonic_map() {
        // f(z) = a z + b conj(z) + t: φ_j = a z_j + t, ψ_j = conj(b) z_j.
        let (a, b, t) = (c(1.5, 0.3), c(0.2, -0.4), c(3.0, 1.0));
        let cg = cage();
        let f = HarmonicMap {
            phi: cg.iter().map(|z| a * z + t).collect(),
            psi: cg.iter().map(|z| b.conj() * z).collect(),
            cage: cg,
        };
        let pts = [c(0.1, 0.2), c(-0.5, 0.7), c(0.3, -0.6)];
        let many = f.eval_many(&pts);
        let dmany = f.derivatives_many(&pts);
        for (k, &z) in pts.iter().enumerate() {
            let expect = a * z + b * z.conj() + t;
            assert!((f.eval(z) - expect).norm() < 1e-11);
            assert!((many[k] - expect).norm() < 1e-11);
            let d = f.derivatives(z);
            assert!((d.fz - a).norm() < 1e-11 && (d.fzbar - b).norm() < 1e-11);
            assert!((dmany[k].fz - a).norm() < 1e-11 && (dmany[k].fzbar - b).norm() < 1e-11);
        }
    }

    #[test]
    fn wirtinger_derivatives_match_finite_differences() {
        // f_z = (f_x - i f_y)/2, f_z̄ = (f_x + i f_y)/2 for a generic harmonic map.
        let cg = cage();
        let f = HarmonicMap {
            phi: cg
                .iter()
                .enumerate()
                .map(|(k, z)| z + 0.1 * c((k as f64).sin(), 0.3))
                .collect(),
            psi: cg
                .iter()
                .enumerate()
                .map(|(k, _)| 0.05 * c((k as f64).cos(), -0.2))
                .collect(),
            cage: cg,
        };
        let h = 1e-5;
        for z in [c(0.1, 0.2), c(-0.5, 0.4)] {
            let fx = (f.eval(z + h) - f.eval(z - h)) / (2.0 * h);
            let fy = (f.eval(z + c(0.0, h)) - f.eval(z - c(0.0, h))) / (2.0 * h);
            let d = f.derivatives(z);
            assert!((d.fz - (fx - c(0.0, 1.0) * fy) / 2.0).norm() < 1e-7);
            assert!((d.fzbar - (fx + c(0.0, 1.0) * fy) / 2.0).norm() < 1e-7);
        }
    }

    #[test]
    fn log_form_matches_exponential() {
        // l = log(a) constant (l_j = log a), so f_z = a everywhere.
        let cg = cage();
        let a = c(0.8, 0.6) * 2.0;
        let g = LogHarmonicMap {
            l: vec![a.ln(); cg.len()],
            anti: Antiholomorphic::Psi(cg.iter().map(|z| c(0.1, 0.0) * z).collect()),
            cage: cg.clone(),
        };
        let z = c(0.3, 0.1);
        let d = g.derivatives(z);
        assert!((d.fz - a).norm() < 1e-12);
        assert!((d.fzbar - c(0.1, 0.0)).norm() < 1e-12);
        assert!((g.derivatives_many(&[z])[0].fz - a).norm() < 1e-12);
        assert!((g.psi(z).unwrap() - c(0.1, 0.0) * z).norm() < 1e-12);
        // The ν form: conj(f_z̄) = ν f_z.
        let nu = LogHarmonicMap {
            l: vec![a.ln(); cg.len()],
            anti: Antiholomorphic::Nu(vec![c(0.0, 0.3); cg.len()]),
            cage: cg,
        };
        let d = nu.derivatives(z);
        assert!((d.fzbar - (c(0.0, 0.3) * a).conj()).norm() < 1e-12);
        assert!((nu.derivatives_many(&[z])[0].fzbar - d.fzbar).norm() < 1e-12);
        assert!(nu.psi(z).is_none());
    }
}
