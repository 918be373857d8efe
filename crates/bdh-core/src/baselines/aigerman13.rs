//! Aigerman & Lipman 2013, "Injective and bounded distortion mappings in 3D", in the plane:
//! the reference's Jacobians projected onto the bounded-distortion set by successive convex
//! programs, each minimising the energy (32) within the convex piece of the set around the
//! current Jacobians (Lipman's convexified constraints with frames from their rotations, the
//! programs of [`super::lipman12`]), from the reference, until the map stops changing (300 at
//! most). Where the reference's rotations cannot all be kept, the first program is empty and
//! the result is the reference, reported infeasible.

use super::{BaselineInput, BaselineResult, Method};
use crate::conic::ConicSolver;

/// Runs the method on `input` with `solver` for each program.
pub fn project(
    input: &BaselineInput<'_>,
    solver: &dyn ConicSolver,
    mesh_tolerance: f64,
) -> BaselineResult {
    super::lipman12::iterate(Method::Aigerman13, input, solver, mesh_tolerance)
}
