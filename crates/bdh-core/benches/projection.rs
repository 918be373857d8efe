//! Benches of the H projection (Algorithm 1) on a bar with a hard bend: the SOCP (13) alone and
//! the whole projection (reference evaluation → SOCP → (15) → ψ step → integration → certificate,
//! with resampling rounds), at (cage 50, |A| 300) and (cage 150, |A| 1000), 10k triangles.

use std::hint::black_box;

use bdh_core::cage::{Cage, CageParams};
use bdh_core::conic::{Clarabel, ConicSolver};
use bdh_core::distortion::Bounds;
use bdh_core::harmonic_map::HarmonicMap;
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::polygon::Polygon;
use bdh_core::spaces::{Discretization, ProjectionSettings, ReferenceSamples, h};
use bdh_core::{Complex64, c};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

/// The bar [0,6]x[0,1] bent by 330° through a Cauchy cage deformation, plus `conj(0.35 z)`:
/// σ_f drops to about 0.03 and k_f exceeds 0.9.
pub fn setup(cage_vertices: usize, samples: usize) -> (Discretization, HarmonicMap) {
    let poly = Polygon::new(&[[0.0, 0.0], [6.0, 0.0], [6.0, 1.0], [0.0, 1.0]]).unwrap();
    let cage = Cage::offset(
        &poly,
        &CageParams {
            min_vertices: cage_vertices,
            ..Default::default()
        },
    )
    .unwrap();
    let theta = 330f64.to_radians();
    let radius = 6.0 / theta;
    let bend = |z: Complex64| {
        c(0.0, radius)
            + (radius - z.im)
                * Complex64::from_polar(1.0, z.re / 6.0 * theta - std::f64::consts::FRAC_PI_2)
    };
    let g = HarmonicMap {
        cage: cage.vertices().to_vec(),
        phi: cage.vertices().iter().map(|&z| bend(z)).collect(),
        psi: cage.vertices().iter().map(|&z| 0.35 * z).collect(),
    };
    let mesh = Mesh::build(
        &poly,
        &MeshParams {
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

const BOUNDS: Bounds = Bounds {
    sigma: 0.2,
    big_sigma: 5.0,
    k: 0.7,
};

fn h_projection(c: &mut Criterion) {
    let mut group = c.benchmark_group("h");
    group.sample_size(10);
    for (cage, samples) in [(50, 300), (150, 1000)] {
        let (disc, g) = setup(cage, samples);
        let refs = ReferenceSamples::new(&disc, &g);
        let problem = h::socp_problem(&disc, &refs, &BOUNDS);
        let sol = Clarabel::default().solve(&problem);
        let mut d = disc.clone();
        let p = h::project(&mut d, &g, &BOUNDS, &Clarabel::default());
        eprintln!(
            "h cage {cage} |A| {samples}: socp {} iterations {:.1} ms; projection {:?}, {} rounds, {:?}, solves {:?}",
            sol.iterations,
            sol.seconds * 1e3,
            p.status,
            p.resampling_rounds,
            p.timings,
            p.solves
                .iter()
                .map(|s| (s.name, s.iterations, s.ms as u32))
                .collect::<Vec<_>>()
        );
        group.bench_function(format!("socp_cage{cage}_a{samples}"), |b| {
            b.iter(|| Clarabel::default().solve(black_box(&problem)))
        });
        group.bench_function(format!("projection_cage{cage}_a{samples}"), |b| {
            b.iter_batched(
                || disc.clone(),
                |mut d| h::project(&mut d, &g, &BOUNDS, &Clarabel::default()),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, h_projection);
criterion_main!(benches);
