//! Kovalsky, Galun & Lipman 2015, "Large-scale bounded distortion mappings": alternating
//! projection between the bounded-distortion set, per triangle in closed form
//! ([`super::project_bounded_distortion`], which also holds the isometric bounds σ and Σ as
//! Levi & Weber's Section 7 adds them), and the piecewise-linear maps, by the least-squares
//! fit `min_u Σ_j a_j (|f_z(u) − P_j|² + |f_z̄(u) − Q_j|²) + λ Σ_i |u(c_i) − f_i|²` whose normal
//! matrix (half the cotangent stiffness matrix, plus the constraints) is factored once. It starts
//! at the reference, over-relaxes each step after the first ([`RELAXATION`]), and stops when a
//! fitted iterate has every triangle in the set and the constraints met within the tolerance,
//! or at the iteration cap.

use std::time::Instant;

use nalgebra::DMatrix;
use num_complex::Complex64;

use super::{
    BaselineInput, BaselineResult, BaselineStatus, Method, PlWirtinger, project_bounded_distortion,
};
use crate::reference::laplacian::SparseCholesky;

/// Relative weight of the positional constraints (and of the anchor) against the Jacobian fit,
/// per unit of the shape's area: large, so that they hold nearly exactly.
const CONSTRAINT_WEIGHT: f64 = 1e4;

/// The iteration stops when every triangle's Jacobian is within this relative Frobenius
/// distance of its projection.
pub const TOLERANCE: f64 = 1e-4;

/// Over-relaxation of the alternating projection's step (1 is the plain step); it stands in
/// for Kovalsky et al.'s own accelerator, which is not reproduced here.
pub const RELAXATION: f64 = 1.8;

/// Runs the method on `input` (at most [`Method::max_iterations`] steps).
pub fn project(input: &BaselineInput<'_>, mesh_tolerance: f64) -> Result<BaselineResult, String> {
    let start = Instant::now();
    let mesh = input.mesh;
    let n = mesh.vertices().len();
    let w = PlWirtinger::new(mesh);
    let total_area: f64 = w.area.iter().sum();
    let weight = CONSTRAINT_WEIGHT * total_area;
    let mut entries = w.fit_matrix(mesh);
    let pinned = input.pinned();
    for &(v, _) in &pinned {
        entries.push((v, v, weight));
    }
    let factor = SparseCholesky::factor(n, &entries)?;
    let mut u = input.reference.to_vec();
    let (lo, hi) = crate::polygon::bounding_box(mesh.vertices());
    let diameter = (hi - lo).norm();
    let mut status = BaselineStatus::IterationLimit;
    let mut iterations = 0;
    let mut last = f64::INFINITY;
    for _ in 0..Method::Kovalsky15.max_iterations() {
        // Project each triangle's Jacobian; measure how far the iterate is from the set.
        let mut worst: f64 = 0.0;
        let targets: Vec<(Complex64, Complex64)> = (0..mesh.triangles().len())
            .map(|j| {
                let (a, b) = w.at(mesh, j, &u);
                let (pa, pb) = project_bounded_distortion(a, b, input.bounds);
                let scale = (a.norm_sqr() + b.norm_sqr()).sqrt().max(input.bounds.sigma);
                worst = worst.max(((pa - a).norm_sqr() + (pb - b).norm_sqr()).sqrt() / scale);
                (pa, pb)
            })
            .collect();
        // Only a fitted iterate is a piecewise-linear map that meets the constraints: the
        // reference itself is not one.
        let pinned_error = pinned
            .iter()
            .map(|&(v, t)| (u[v] - t).norm())
            .fold(0.0, f64::max);
        if iterations > 0 && worst <= TOLERANCE && pinned_error <= TOLERANCE * diameter {
            status = BaselineStatus::Converged;
            break;
        }
        let r = w.fit_vector(mesh, &targets);
        let mut rhs = DMatrix::from_fn(n, 2, |i, c| if c == 0 { r[i].re } else { r[i].im });
        for &(v, target) in &pinned {
            rhs[(v, 0)] += weight * target.re;
            rhs[(v, 1)] += weight * target.im;
        }
        let x = factor.solve(&rhs);
        // Over-relaxed: the step from u to the fit is stretched by ω while the distance to the
        // set falls, and taken plainly for one step after it rose, and for the first (from the
        // reference, which need not meet the constraints, to the first fit).
        let omega = if iterations > 0 && worst < last {
            RELAXATION
        } else {
            1.0
        };
        last = worst;
        for (i, ui) in u.iter_mut().enumerate() {
            let fit = Complex64::new(x[(i, 0)], x[(i, 1)]);
            *ui += omega * (fit - *ui);
        }
        iterations += 1;
    }
    Ok(BaselineResult::measured(
        Method::Kovalsky15,
        status,
        mesh,
        u,
        None,
        iterations,
        start,
        input.bounds,
        mesh_tolerance,
    ))
}
