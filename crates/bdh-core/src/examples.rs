//! The test and bench scenes the project measures itself on: the bar `[0, 6] × [0, 1]` bent along
//! an arc by a Cauchy cage deformation plus a shear `conj(a z)` (the bench bend, 330° with
//! `a = 0.35`: σ_f drops to about 0.03 and k_f exceeds 0.9), the unit disk, and the square with a
//! zero of `g_z` of the paper's supplementary Figure 1. One definition for the unit tests, the
//! integration tests, the benches and the editor's tests.

use crate::cage::{Cage, CageParams};
use crate::distortion::Bounds;
use crate::harmonic_map::HarmonicMap;
use crate::mesh::{Mesh, MeshParams};
use crate::polygon::Polygon;
use crate::spaces::{Discretization, ProjectionSettings};
use crate::{Complex64, c};

/// The bounds the paper uses throughout: σ = 0.2, Σ = 5, k = 0.7.
pub const PAPER_BOUNDS: Bounds = Bounds {
    sigma: 0.2,
    big_sigma: 5.0,
    k: 0.7,
};

/// The bar `[0, 6] × [0, 1]`.
pub fn bar() -> Polygon {
    Polygon::new(&[[0.0, 0.0], [6.0, 0.0], [6.0, 1.0], [0.0, 1.0]]).expect("a valid bar")
}

/// The regular `n`-gon inscribed in the unit circle.
pub fn disk(n: usize) -> Polygon {
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            [t.cos(), t.sin()]
        })
        .collect();
    Polygon::new(&pts).expect("a valid polygon")
}

/// The bend of the bar along an arc of `degrees`: the bar's axis `y = 0` onto the arc of radius
/// `6/θ` about `i 6/θ`, each point at distance `y` from it moved inwards by `y`.
pub fn bend(z: Complex64, degrees: f64) -> Complex64 {
    let theta = degrees.to_radians();
    let radius = 6.0 / theta;
    c(0.0, radius)
        + (radius - z.im)
            * Complex64::from_polar(1.0, z.re / 6.0 * theta - std::f64::consts::FRAC_PI_2)
}

/// The Cauchy cage deformation of `cage` by [`bend`], plus the anti-holomorphic part
/// `conj(shear · z)`.
pub fn bent_bar(cage: &[Complex64], degrees: f64, shear: f64) -> HarmonicMap {
    HarmonicMap {
        cage: cage.to_vec(),
        phi: cage.iter().map(|&z| bend(z, degrees)).collect(),
        psi: cage.iter().map(|&z| shear * z).collect(),
    }
}

/// `g = (z - 0.05)²` in Cauchy coordinates of `cage`: `g_z = 2(z - 0.05)` vanishes at 0.05.
pub fn square_with_a_zero(cage: &[Complex64]) -> HarmonicMap {
    HarmonicMap {
        phi: cage.iter().map(|z| (z - 0.05) * (z - 0.05)).collect(),
        psi: vec![c(0.0, 0.0); cage.len()],
        cage: cage.to_vec(),
    }
}

/// A discretization of `poly` on an offset cage of at least `cage_vertices` vertices and a mesh
/// of about `triangles` triangles with `extra` as exact vertices, rooted at the first of them.
pub fn discretize(
    poly: &Polygon,
    cage_vertices: usize,
    triangles: usize,
    extra: Vec<Complex64>,
    settings: ProjectionSettings,
) -> Discretization {
    let cage = Cage::offset(
        poly,
        &CageParams {
            min_vertices: cage_vertices,
            ..Default::default()
        },
    )
    .expect("an offset cage");
    let mesh = Mesh::build(
        poly,
        &MeshParams {
            triangles,
            extra_vertices: extra,
            ..Default::default()
        },
    )
    .expect("a mesh");
    let root = mesh.extra_vertices()[0];
    Discretization::new(poly.clone(), cage, mesh, root, settings)
}

/// The bar discretized with `settings` (rooted at its centre `3 + 0.5i`) and bent by `degrees`
/// with shear 0.35.
pub fn bent_bar_scene(
    cage_vertices: usize,
    triangles: usize,
    degrees: f64,
    settings: ProjectionSettings,
) -> (Discretization, HarmonicMap) {
    let disc = discretize(
        &bar(),
        cage_vertices,
        triangles,
        vec![c(3.0, 0.5)],
        settings,
    );
    let g = bent_bar(disc.cage.vertices(), degrees, 0.35);
    (disc, g)
}
