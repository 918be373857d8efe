//! The exponential cone `K = cl{(x, y, z) : y e^{x/y} <= z, y > 0}` in the interior-point method,
//! by the primal-dual scaling of Dahl & Andersen (2022, "A primal-dual interior-point algorithm
//! for nonsymmetric exponential-cone optimization"), as clarabel does it.
//!
//! The dual cone is `K* = cl{(u, v, w) : u < 0, -u e^{v/u - 1} <= w}` with the barrier
//! `f*(z) = -log(v - u - u log(-w/u)) - log(-u) - log w` (parameter 3); the primal barrier `f` is
//! its conjugate, whose gradient takes the Wright ω function. The central path is
//! `s = -μ ∇f*(z)`, linearised with a scaling `H` (symmetric positive definite, `H z = s`):
//!
//! `ds + H dz = -s - σμ ∇f*(z)`.
//!
//! In the normal equations the block plays `W²`: `Gᵀ H⁻¹ G` through the factor `L⁻¹` of
//! `H = LLᵀ`. `H` is the rank-three primal-dual update `s sᵀ/⟨s,z⟩ + δs δsᵀ/⟨δs,δz⟩ + t a aᵀ`
//! with `δs = s + μ ∇f*(z)`, `δz = z + μ ∇f(s)`, `a ⊥ z, ∇f(s)`, or `μ∇²f*(z)` near the central
//! path. Steps keep `s ∈ int K` and `z ∈ int K*` by backtracking.

/// The starting point for `s` and `z` (interior to both cones).
pub(super) const START: [f64; 3] = [
    -1.051_383_945_322_714,
    0.556_409_619_469_370,
    1.258_967_884_768_947,
];

/// Whether `s` is in the interior of K.
pub(super) fn primal_interior(s: &[f64]) -> bool {
    s[1] > 0.0 && s[2] > 0.0 && s[1] * (s[2] / s[1]).ln() - s[0] > 0.0
}

/// Whether `z` is in the interior of K*: `u < 0`, `w > 0`, `v - u - u log(-w/u) > 0`.
pub(super) fn dual_interior(z: &[f64]) -> bool {
    z[0] < 0.0 && z[2] > 0.0 && z[1] - z[0] - z[0] * (-z[2] / z[0]).ln() > 0.0
}

/// `ω(a)`: the `w > 0` with `w + log w = a` (Newton's method from an asymptotic start).
fn wright_omega(a: f64) -> f64 {
    let mut w = if a > 1.0 {
        a - a.ln()
    } else {
        (0.5 * (a - 1.0)).exp()
    };
    for _ in 0..50 {
        let g = w + w.ln() - a;
        let step = g / (1.0 + 1.0 / w);
        let next = (w - step).max(0.5 * w);
        if (next - w).abs() <= 1e-15 * w {
            w = next;
            break;
        }
        w = next;
    }
    w
}

/// `∇f(s)` of the primal barrier (the conjugate of `f*`), by `ω = ω(1 - x/y - log(y/z))`.
fn primal_gradient(s: &[f64]) -> [f64; 3] {
    let (x, y, z) = (s[0], s[1], s[2]);
    let w = wright_omega(1.0 - x / y - (y / z).ln());
    let g0 = 1.0 / ((w - 1.0) * y);
    [
        g0,
        g0 + g0 * (w * y / z).ln() - 1.0 / y,
        w / ((1.0 - w) * z),
    ]
}

/// `∇f*(z)` and `∇²f*(z)` (row-major) of the dual barrier.
fn dual_gradient_hessian(z: &[f64]) -> ([f64; 3], [f64; 9]) {
    let (u, v, w) = (z[0], z[1], z[2]);
    let l = (-w / u).ln();
    let r = v - u - u * l;
    let c = 1.0 / r;
    let grad = [c * l - 1.0 / u, -c, (c * u - 1.0) / w];
    let (h00, h01, h11) = (
        (r * r - u * r + l * l * u * u) / (r * u * u * r),
        -l / (r * r),
        1.0 / (r * r),
    );
    let (h02, h12, h22) = (
        (v - u) / (r * r * w),
        -u / (r * r * w),
        (r * r - u * r + u * u) / (r * r * w * w),
    );
    (grad, [h00, h01, h02, h01, h11, h12, h02, h12, h22])
}

fn dot3(a: &[f64], b: &[f64]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The scaling of one exponential cone in one iteration.
#[derive(Debug, Clone)]
pub(super) struct ExpScaling {
    /// `H` and its lower Cholesky factor `L` (row-major 3 × 3).
    h: [f64; 9],
    l: [f64; 9],
    /// `∇f*(z)`.
    pub grad: [f64; 3],
}

impl ExpScaling {
    /// At interior `s`, `z` with the current `μ`; `None` when `H` is not numerically positive
    /// definite.
    pub(super) fn new(s: &[f64], z: &[f64], mu: f64) -> Option<Self> {
        if !(primal_interior(s) && dual_interior(z)) {
            return None;
        }
        let (grad, h_dual) = dual_gradient_hessian(z);
        let dual_scaling = |m: f64| -> [f64; 9] {
            let mut h = h_dual;
            for v in &mut h {
                *v *= m;
            }
            h
        };
        let zt = primal_gradient(s);
        let dot_sz = dot3(s, z);
        let mu_local = dot_sz / 3.0;
        let mu_t = dot3(&grad, &zt) / 3.0;
        let ds: Vec<f64> = (0..3).map(|i| s[i] + mu_local * grad[i]).collect();
        let dz: Vec<f64> = (0..3).map(|i| z[i] + mu_local * zt[i]).collect();
        let dot_dsdz = dot3(&ds, &dz);
        let hz_t: Vec<f64> = (0..3)
            .map(|i| dot3(&h_dual[3 * i..3 * i + 3], &zt))
            .collect();
        let de1 = mu_local * mu_t - 1.0;
        let de2 = dot3(&zt, &hz_t) - 3.0 * mu_t * mu_t;
        let h = if de1.abs() > f64::EPSILON.sqrt()
            && de2.abs() > f64::EPSILON
            && dot_sz > 0.0
            && dot_dsdz > 0.0
        {
            // t = μ ‖∇²f* - ∇f*∇f*ᵀ/3 - q qᵀ/de2‖_F with q = μ̃∇f* - ∇²f*∇f(s).
            let q: Vec<f64> = (0..3).map(|i| mu_t * grad[i] - hz_t[i]).collect();
            let mut fro = 0.0;
            for i in 0..3 {
                for j in 0..3 {
                    let e = h_dual[3 * i + j] - grad[i] * grad[j] / 3.0 - q[i] * q[j] / de2;
                    fro += e * e;
                }
            }
            let t = mu_local * fro.sqrt();
            // The axis orthogonal to z and ∇f(s).
            let mut a = [
                z[1] * zt[2] - z[2] * zt[1],
                z[2] * zt[0] - z[0] * zt[2],
                z[0] * zt[1] - z[1] * zt[0],
            ];
            let na = dot3(&a, &a).sqrt();
            if na > 0.0 {
                for v in &mut a {
                    *v /= na;
                }
            }
            let mut h = [0.0; 9];
            for i in 0..3 {
                for j in 0..3 {
                    h[3 * i + j] =
                        s[i] * s[j] / dot_sz + ds[i] * ds[j] / dot_dsdz + t * a[i] * a[j];
                }
            }
            h
        } else {
            dual_scaling(mu)
        };
        // Near the optimum H is very ill-conditioned; a ridge relative to its trace, as small as
        // factors (the refinement of each Newton step on the whole system absorbs it).
        let trace = h[0] + h[4] + h[8];
        for ridge in [0.0, 1e-14, 1e-12, 1e-10, 1e-8] {
            let mut hr = h;
            for k in 0..3 {
                hr[4 * k] += ridge * trace;
            }
            if let Some(l) = cholesky3(&hr) {
                return Some(Self { h: hr, l, grad });
            }
        }
        None
    }

    /// `u ← L⁻¹ u` (in place of `W⁻¹`: `(L⁻¹)ᵀL⁻¹ = H⁻¹`).
    pub(super) fn w_inverse(&self, u: &mut [f64]) {
        let l = &self.l;
        for i in 0..3 {
            let v = u[i] - (0..i).map(|k| l[3 * i + k] * u[k]).sum::<f64>();
            u[i] = v / l[3 * i + i];
        }
    }

    /// `u ← L u`.
    pub(super) fn w(&self, u: &mut [f64]) {
        let l = &self.l;
        let v = [u[0], u[1], u[2]];
        for i in 0..3 {
            u[i] = (0..=i).map(|k| l[3 * i + k] * v[k]).sum();
        }
    }

    /// `u ← H u` (`W²`).
    pub(super) fn h_times(&self, u: &mut [f64]) {
        let v = [u[0], u[1], u[2]];
        for (ui, row) in u.iter_mut().zip(self.h.chunks(3)) {
            *ui = dot3(row, &v);
        }
    }

    /// `u ← H⁻¹ u` (`W⁻²`).
    pub(super) fn h_solve(&self, u: &mut [f64]) {
        self.w_inverse(u);
        let l = &self.l;
        for i in (0..3).rev() {
            let v = u[i] - (i + 1..3).map(|k| l[3 * k + i] * u[k]).sum::<f64>();
            u[i] = v / l[3 * i + i];
        }
    }
}

/// The lower Cholesky factor of a symmetric 3 × 3 matrix, if positive definite.
fn cholesky3(h: &[f64; 9]) -> Option<[f64; 9]> {
    let mut l = [0.0; 9];
    for i in 0..3 {
        for j in 0..=i {
            let mut v = h[3 * i + j];
            for k in 0..j {
                v -= l[3 * i + k] * l[3 * j + k];
            }
            if i == j {
                if v.is_nan() || v <= 0.0 || v.is_infinite() {
                    return None;
                }
                l[3 * i + i] = v.sqrt();
            } else {
                l[3 * i + j] = v / l[3 * j + j];
            }
        }
    }
    Some(l)
}

/// The largest `α <= alpha` (shrunk by 0.95 at a time) that keeps `s + α ds` in int K and
/// `z + α dz` in int K*.
pub(super) fn backtrack(s: &[f64], ds: &[f64], z: &[f64], dz: &[f64], mut alpha: f64) -> f64 {
    for _ in 0..400 {
        let sp: Vec<f64> = (0..3).map(|k| s[k] + alpha * ds[k]).collect();
        let zp: Vec<f64> = (0..3).map(|k| z[k] + alpha * dz[k]).collect();
        if primal_interior(&sp) && dual_interior(&zp) {
            return alpha;
        }
        alpha *= 0.95;
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn omega_solves_its_equation() {
        for a in [1e-6, 0.3, 1.0, 2.5, 10.0, 1e3, 1e6] {
            let w = wright_omega(a);
            assert!((w + w.ln() - a).abs() <= 1e-12 * a.max(1.0), "{a}: {w}");
        }
    }

    #[test]
    fn barriers_are_conjugate_and_their_derivatives_check() {
        // Conjugacy: z = -∇f(s) gives -∇f*(z) = s.
        let s = [0.2, 0.7, 1.9];
        assert!(primal_interior(&s));
        let g = primal_gradient(&s);
        let z = [-g[0], -g[1], -g[2]];
        assert!(dual_interior(&z));
        let (gz, _) = dual_gradient_hessian(&z);
        for k in 0..3 {
            assert!((gz[k] + s[k]).abs() < 1e-9, "{gz:?} vs {s:?}");
        }
        // Logarithmic homogeneity: ⟨s, ∇f(s)⟩ = ⟨z, ∇f*(z)⟩ = -3.
        assert!((dot3(&s, &g) + 3.0).abs() < 1e-9);
        assert!((dot3(&z, &gz) + 3.0).abs() < 1e-9);
        // ∇²f* by finite differences of ∇f*.
        let (_, h) = dual_gradient_hessian(&z);
        let e = 1e-6;
        for k in 0..3 {
            let (mut a, mut b) = (z, z);
            a[k] += e;
            b[k] -= e;
            let (ga, gb) = (dual_gradient_hessian(&a).0, dual_gradient_hessian(&b).0);
            for j in 0..3 {
                let fd = (ga[j] - gb[j]) / (2.0 * e);
                assert!((fd - h[3 * j + k]).abs() < 1e-5 * h[3 * j + k].abs().max(1.0));
            }
        }
    }

    #[test]
    fn the_scaling_maps_z_to_s_and_its_factor_is_consistent() {
        let s = [0.2, 0.7, 1.9];
        let z = [-0.8, 0.4, 1.3];
        assert!(primal_interior(&s) && dual_interior(&z));
        let sc = ExpScaling::new(&s, &z, dot3(&s, &z) / 3.0).unwrap();
        let mut hz = z;
        sc.h_times(&mut hz);
        for k in 0..3 {
            assert!((hz[k] - s[k]).abs() < 1e-9, "H z = {hz:?}, s = {s:?}");
        }
        let u = [0.3, -1.2, 0.5];
        let mut v = u;
        sc.h_times(&mut v);
        sc.h_solve(&mut v);
        let mut w = u;
        sc.w(&mut w);
        sc.w_inverse(&mut w);
        for k in 0..3 {
            assert!((v[k] - u[k]).abs() < 1e-12 && (w[k] - u[k]).abs() < 1e-12);
        }
    }
}
