//! The shared bench problem: the bar [0,6]x[0,1] with a hard bend, at a given cage size, number
//! of boundary samples and mesh density.
#![allow(dead_code)]

use bdh_core::cage::{Cage, CageParams};
use bdh_core::distortion::Bounds;
use bdh_core::harmonic_map::HarmonicMap;
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::polygon::Polygon;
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
    let poly = Polygon::new(&[[0.0, 0.0], [6.0, 0.0], [6.0, 1.0], [0.0, 1.0]]).unwrap();
    let cage = Cage::offset(
        &poly,
        &CageParams {
            min_vertices: cage_vertices,
            ..Default::default()
        },
    )
    .unwrap();
    let g = bent_map(cage.vertices(), 330.0);
    let mesh = Mesh::build(
        &poly,
        &MeshParams {
            triangles,
            extra_vertices: vec![c(3.0, 0.5)],
            ..Default::default()
        },
    )
    .unwrap();
    let root = mesh.extra_vertices()[0];
    let disc = Discretization::new(
        poly,
        cage,
        mesh,
        root,
        ProjectionSettings {
            boundary_samples: samples,
            ..Default::default()
        },
    );
    (disc, g)
}

/// The bar bent by `degrees` through a Cauchy cage deformation on `cage`, plus `conj(0.35 z)`.
pub fn bent_map(cage: &[Complex64], degrees: f64) -> HarmonicMap {
    let theta = degrees.to_radians();
    let radius = 6.0 / theta;
    let bend = |z: Complex64| {
        c(0.0, radius)
            + (radius - z.im)
                * Complex64::from_polar(1.0, z.re / 6.0 * theta - std::f64::consts::FRAC_PI_2)
    };
    HarmonicMap {
        cage: cage.to_vec(),
        phi: cage.iter().map(|&z| bend(z)).collect(),
        psi: cage.iter().map(|&z| 0.35 * z).collect(),
    }
}

pub const BOUNDS: Bounds = Bounds {
    sigma: 0.2,
    big_sigma: 5.0,
    k: 0.7,
};
