//! Shapes, references and discretizations shared by the projection tests.
#![allow(dead_code)] // each test file uses a different subset

use bdh_core::cage::{Cage, CageParams};
use bdh_core::harmonic_map::HarmonicMap;
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::polygon::Polygon;
use bdh_core::spaces::{Discretization, ProjectionSettings};
use bdh_core::{Complex64, c};

/// The bar [0, 6] x [0, 1].
pub fn bar() -> Polygon {
    Polygon::new(&[[0.0, 0.0], [6.0, 0.0], [6.0, 1.0], [0.0, 1.0]]).unwrap()
}

/// The regular `n`-gon inscribed in the unit circle.
pub fn disk(n: usize) -> Polygon {
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            [t.cos(), t.sin()]
        })
        .collect();
    Polygon::new(&pts).unwrap()
}

/// A discretization on a 2k-triangle mesh with `extra` as exact vertices, rooted at the first.
pub fn discretize(
    poly: &Polygon,
    cage_vertices: usize,
    samples: usize,
    extra: Vec<Complex64>,
) -> Discretization {
    let cage = Cage::offset(
        poly,
        &CageParams {
            min_vertices: cage_vertices,
            ..Default::default()
        },
    )
    .unwrap();
    let mesh = Mesh::build(
        poly,
        &MeshParams {
            triangles: 2000,
            extra_vertices: extra,
            ..Default::default()
        },
    )
    .unwrap();
    let root = mesh.extra_vertices()[0];
    Discretization::new(
        poly.clone(),
        cage,
        mesh,
        root,
        ProjectionSettings {
            boundary_samples: samples,
            ..Default::default()
        },
    )
}

/// A Cauchy cage deformation bending the bar along an arc of `degrees`, plus the
/// anti-holomorphic part `conj(psi_scale · z)`.
pub fn bent_bar(cage: &[Complex64], degrees: f64, psi_scale: f64) -> HarmonicMap {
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
        psi: cage.iter().map(|&z| psi_scale * z).collect(),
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

/// The bounds the paper uses throughout: σ = 0.2, Σ = 5, k = 0.7.
pub const PAPER_BOUNDS: bdh_core::distortion::Bounds = bdh_core::distortion::Bounds {
    sigma: 0.2,
    big_sigma: 5.0,
    k: 0.7,
};

/// Both conic back ends: the structure-exploiting interior-point method and clarabel, the
/// reference. Every space's tests run on each.
pub fn solvers() -> Vec<(&'static str, Box<dyn bdh_core::conic::ConicSolver>)> {
    vec![
        ("ipm", Box::new(bdh_core::ipm::Ipm::default())),
        ("clarabel", Box::new(bdh_core::conic::Clarabel::default())),
    ]
}

/// Runs the `bdh` command with `args` from the repository root.
pub fn bdh(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_bdh"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("bdh runs")
}
