//! Shapes, references and discretizations shared by the projection tests: the scenes of
//! [`bdh_core::examples`], a 2k-triangle discretization, both back ends and the `bdh` runner.
#![allow(dead_code)] // each test file uses a different subset

use bdh_core::Complex64;
use bdh_core::polygon::Polygon;
use bdh_core::spaces::{Discretization, ProjectionSettings};

#[allow(unused_imports)] // each test file uses a different subset
pub use bdh_core::examples::{PAPER_BOUNDS, bar, bent_bar, disk, square_with_a_zero};

/// A discretization on a 2k-triangle mesh with `extra` as exact vertices, rooted at the first.
pub fn discretize(
    poly: &Polygon,
    cage_vertices: usize,
    samples: usize,
    extra: Vec<Complex64>,
) -> Discretization {
    bdh_core::examples::discretize(
        poly,
        cage_vertices,
        2000,
        extra,
        ProjectionSettings {
            boundary_samples: samples,
            ..Default::default()
        },
    )
}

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
