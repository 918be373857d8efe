//! The shared bench problem: the bar [0,6]x[0,1] with a hard bend ([`bdh_core::examples`]), at a
//! given cage size, number of boundary samples and mesh density.
#![allow(dead_code)]

use bdh_core::distortion::Bounds;
use bdh_core::examples;
use bdh_core::harmonic_map::HarmonicMap;
use bdh_core::spaces::{Discretization, ProjectionSettings};
use bdh_core::{Complex64, c};

/// The bar [0,6]x[0,1] bent by 330° through a Cauchy cage deformation, plus `conj(0.35 z)`:
/// σ_f drops to about 0.03 and k_f exceeds 0.9.
pub fn setup(cage_vertices: usize, samples: usize) -> (Discretization, HarmonicMap) {
    setup_with(cage_vertices, samples, 10_000)
}

/// [`setup`] on a mesh of about `triangles` triangles.
pub fn setup_with(
    cage_vertices: usize,
    samples: usize,
    triangles: usize,
) -> (Discretization, HarmonicMap) {
    let disc = examples::discretize(
        &examples::bar(),
        cage_vertices,
        triangles,
        vec![c(3.0, 0.5)],
        ProjectionSettings {
            boundary_samples: samples,
            ..Default::default()
        },
    );
    let g = bent_map(disc.cage.vertices(), 330.0);
    (disc, g)
}

/// The bar bent by `degrees` through a Cauchy cage deformation on `cage`, plus `conj(0.35 z)`.
pub fn bent_map(cage: &[Complex64], degrees: f64) -> HarmonicMap {
    examples::bent_bar(cage, degrees, 0.35)
}

pub const BOUNDS: Bounds = examples::PAPER_BOUNDS;
