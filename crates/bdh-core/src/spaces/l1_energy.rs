//! The rows of the L1 energy (23) that Lν and Lψ fit `l` by.

use super::*;
use crate::conic::Triplets;

/// Rows of the L1 energy (23), `E_l = Σ_A |Re l(p_i) - a_i| + |Im l(p_i) - θ_i|`, as
/// `±(Re l_i - a_i) <= u_i`, `±(Im l_i - θ_i) <= v_i`: four nonnegative-cone rows per sample from
/// `row0`, with ξ_l at column `xi0`, `u` at `u0` and `v` at `v0`.
#[allow(clippy::too_many_arguments)] // the columns of three variable blocks and the data
pub(crate) fn push_l1_fit(
    g: &mut Triplets,
    h: &mut [f64],
    row0: usize,
    columns: (usize, usize, usize),
    basis: &ValueBasis,
    a: &[f64],
    theta: &[f64],
) {
    push_l1_fit_rows(g, row0, columns, basis, a.len());
    l1_fit_rhs(h, row0, a, theta);
}

/// The entries of `G` of [`push_l1_fit`] for `na` samples.
pub(crate) fn push_l1_fit_rows(
    g: &mut Triplets,
    row0: usize,
    (xi0, u0, v0): (usize, usize, usize),
    basis: &ValueBasis,
    na: usize,
) {
    let m = basis.dim();
    for i in 0..na {
        let r = row0 + 4 * i;
        for j in 0..m {
            let (re, im) = (basis.re[(i, j)], basis.im[(i, j)]);
            g.push(r, xi0 + j, re);
            g.push(r + 1, xi0 + j, -re);
            g.push(r + 2, xi0 + j, im);
            g.push(r + 3, xi0 + j, -im);
        }
        g.push(r, u0 + i, -1.0);
        g.push(r + 1, u0 + i, -1.0);
        g.push(r + 2, v0 + i, -1.0);
        g.push(r + 3, v0 + i, -1.0);
    }
}

/// The right-hand side of [`push_l1_fit`].
pub(crate) fn l1_fit_rhs(h: &mut [f64], row0: usize, a: &[f64], theta: &[f64]) {
    for i in 0..a.len() {
        let r = row0 + 4 * i;
        h[r] = a[i];
        h[r + 1] = -a[i];
        h[r + 2] = theta[i];
        h[r + 3] = -theta[i];
    }
}
