//! The glue of argument extraction (Algorithm 4) for a projection: `Γ ≈ g_z`, its zeros over the
//! mesh, and the branch of `arg Γ` at the samples.

use std::time::Instant;

use nalgebra::DVector;
use num_complex::Complex64;

use super::*;
use crate::cauchy::{self, Order};
use crate::conic::SolveStatus;
use crate::distortion::Bounds;
use crate::reference::ReferenceMap;
use working_set::WarmStart;

/// `Γ ≈ g_z` for argument extraction: the reference's own holomorphic `g_z` when it has one,
/// else the least-squares fit (30) on A in the orthonormal value basis
/// (`ξ = (reᵀ Re g_z + imᵀ Im g_z) / |A|`).
pub(crate) fn gamma_of(
    disc: &Discretization,
    g: &dyn ReferenceMap,
) -> crate::argument::CauchyFunction {
    if let Some(f) = g.holomorphic_gz() {
        return f;
    }
    let gz_a: Vec<Complex64> = g.derivatives_many(&disc.a).iter().map(|w| w.fz).collect();
    let basis = disc.l_basis();
    let re = DVector::from_iterator(gz_a.len(), gz_a.iter().map(|z| z.re));
    let im = DVector::from_iterator(gz_a.len(), gz_a.iter().map(|z| z.im));
    let xi = (basis.re.transpose() * re + basis.im.transpose() * im) / gz_a.len() as f64;
    crate::argument::CauchyFunction {
        cage: disc.cage.vertices().to_vec(),
        coeffs: basis.coefficients(xi.as_slice()),
        order: Order::Value,
    }
}

/// The first half of Algorithm 4 for a projection, which does not depend on A: `Γ ≈ g_z` and its
/// zeros over the mesh, found once before the resampling rounds.
pub(crate) struct ReferenceZeros {
    pub(crate) gamma: crate::argument::CauchyFunction,
    pub(crate) zeros: Vec<Complex64>,
    pub(crate) integrated: usize,
    /// Time spent finding the zeros.
    pub ms: f64,
}

impl ReferenceZeros {
    pub(crate) fn new(disc: &Discretization, g: &dyn ReferenceMap) -> Self {
        let gamma = gamma_of(disc, g);
        let started = Instant::now();
        // The precomputed matrices and skip test are for the discretization's own cage.
        let own_cage = gamma.cage.as_slice() == disc.cage.vertices();
        // No turn of Γ along the boundary: by the argument principle no zero inside, and the
        // search over the mesh is skipped.
        let gamma_a = gamma_at_samples(&gamma, disc);
        let winding = crate::argument::boundary_winding(&gamma, &disc.a, &disc.a_gaps(), &gamma_a);
        let (zeros, integrated) = match gamma.order {
            _ if winding == Some(0) => (Vec::new(), 0),
            Order::Value | Order::First if own_cage => {
                crate::argument::find_zeros_with(&gamma, &disc.mesh, &disc.skip_test(gamma.order))
            }
            _ => crate::argument::find_zeros(&gamma, &disc.mesh),
        };
        Self {
            gamma,
            zeros,
            integrated,
            ms: ms(started),
        }
    }

    /// The second half on the current samples: the branch θ.
    pub(crate) fn branch(
        &self,
        disc: &Discretization,
        refs: &ReferenceSamples,
    ) -> crate::argument::ArgumentExtraction {
        crate::argument::branch(
            &self.gamma,
            self.zeros.clone(),
            self.integrated,
            &disc.a,
            &gamma_at_samples(&self.gamma, disc),
            &disc.a_gaps(),
            &refs.gz_a,
        )
    }
}

/// `Γ` at the discretization's samples A: by its Cauchy matrices where `Γ` is on its cage (a
/// product), else point by point.
pub(crate) fn gamma_at_samples(
    gamma: &crate::argument::CauchyFunction,
    disc: &Discretization,
) -> Vec<Complex64> {
    let own_cage = gamma.cage.as_slice() == disc.cage.vertices();
    match gamma.order {
        Order::Value if own_cage => cauchy::apply(&disc.c_a, &gamma.coeffs),
        Order::First if own_cage => cauchy::apply(&disc.d_a, &gamma.coeffs),
        _ => disc.a.iter().map(|&p| gamma.eval(p)).collect(),
    }
}

/// The resampling loop of a log space (Lν, Lψ): the zeros of `Γ ≈ g_z` found once, before the
/// rounds, and each round's `solve` handed the branch of `arg Γ` at that round's samples. The
/// zeros are returned for what the space does after the loop.
pub(crate) fn project_log_space(
    disc: &mut Discretization,
    carried: &mut WarmStart,
    g: &dyn ReferenceMap,
    bounds: &Bounds,
    space: Space,
    mut solve: impl FnMut(
        &Discretization,
        &ReferenceSamples,
        &crate::argument::ArgumentExtraction,
        &Bounds,
        &mut WarmStart,
        &mut Vec<SolveRecord>,
    ) -> Result<Solved, SolveStatus>,
) -> (Projection, ReferenceZeros) {
    let zeros = ReferenceZeros::new(disc, g);
    let mut p = project_with_resampling(
        disc,
        carried,
        g,
        bounds,
        space,
        |disc, refs, imposed, warm, records| {
            solve(
                disc,
                refs,
                &zeros.branch(disc, refs),
                imposed,
                warm,
                records,
            )
        },
    );
    p.diagnostics.argument_ms = Some(zeros.ms);
    (p, zeros)
}
