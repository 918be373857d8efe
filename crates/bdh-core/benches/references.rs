//! Benches of the references on the bar at 10k triangles: ARAP factorisation, one local/global
//! iteration, a full solve after a drag warm-started from the previous solution; P2P system and
//! solve, harmonic ARAP system, cold solve and warm drag, harmonic coordinates (all cage 50).

use std::hint::black_box;

use bdh_core::cage::{Cage, CageParams};
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::reference::arap::Arap;
use bdh_core::reference::har_arap::HarArap;
use bdh_core::reference::harmonic_coordinates::HarmonicCoordinates;
use bdh_core::reference::p2p::P2pSystem;
use bdh_core::samples::BoundarySamples;
use bdh_core::{Complex64, c};
use criterion::{Criterion, criterion_group, criterion_main};

fn references(cr: &mut Criterion) {
    let poly = bdh_core::examples::bar();
    let sources = vec![c(0.5, 0.5), c(5.5, 0.5), c(3.0, 0.5)];
    let mesh = Mesh::build(
        &poly,
        &MeshParams {
            extra_vertices: sources.clone(),
            ..Default::default()
        },
    )
    .unwrap();
    let handles = mesh.extra_vertices().to_vec();
    let targets = vec![c(0.5, 0.5), c(3.5, 3.0), c(2.5, 1.2)];
    let moved = vec![c(0.5, 0.5), c(3.6, 3.1), c(2.5, 1.2)];
    let mut group = cr.benchmark_group("references");
    group.sample_size(10);
    eprintln!(
        "mesh: {} triangles, {} vertices",
        mesh.triangles().len(),
        mesh.vertices().len()
    );
    group.bench_function("arap_factor_10k", |b| {
        b.iter(|| Arap::new(black_box(mesh.vertices()), mesh.triangles(), &handles).unwrap())
    });
    let arap = Arap::new(mesh.vertices(), mesh.triangles(), &handles).unwrap();
    let previous = arap.solve(&targets, None, 200, 1e-6);
    eprintln!(
        "arap from the similarity start: {} iterations",
        previous.energies.len()
    );
    group.bench_function("arap_one_iteration_10k", |b| {
        b.iter(|| arap.solve(black_box(&targets), Some(&previous.positions), 1, 0.0))
    });
    let after = arap.solve(&moved, Some(&previous.positions), 200, 1e-6);
    eprintln!(
        "arap after a drag, warm start: {} iterations",
        after.energies.len()
    );
    group.bench_function("arap_drag_warm_10k", |b| {
        b.iter(|| arap.solve(black_box(&moved), Some(&previous.positions), 200, 1e-6))
    });
    let cage = Cage::offset(
        &poly,
        &CageParams {
            min_vertices: 50,
            ..Default::default()
        },
    )
    .unwrap();
    let a = BoundarySamples::uniform(&poly, 400).points;
    group.bench_function("p2p_system_cage50", |b| {
        b.iter(|| {
            P2pSystem::new(
                cage.vertices(),
                black_box(&a),
                poly.perimeter() / 400.0,
                &sources,
                poly.diameter(),
            )
        })
    });
    let sys = P2pSystem::new(
        cage.vertices(),
        &a,
        poly.perimeter() / 400.0,
        &sources,
        poly.diameter(),
    );
    group.bench_function("p2p_solve_cage50", |b| {
        b.iter(|| sys.solve(black_box(&targets)))
    });
    let areas = mesh.areas();
    let barycenters = mesh.barycenters();
    let har = |sources: &[Complex64]| {
        HarArap::new(
            cage.vertices(),
            &barycenters,
            &areas,
            sources,
            poly.area(),
            poly.diameter(),
        )
        .unwrap()
    };
    group.bench_function("har_arap_system_cage50_10k", |b| {
        b.iter(|| har(black_box(&sources)))
    });
    let system = har(&sources);
    let cold = system.solve(&targets, None, 200, 1e-6);
    eprintln!(
        "har_arap from the identity: {} iterations",
        cold.energies.len()
    );
    group.bench_function("har_arap_solve_cage50_10k", |b| {
        b.iter(|| system.solve(black_box(&targets), None, 200, 1e-6))
    });
    let warm = system.solve(&moved, Some(&cold.map), 200, 1e-6);
    eprintln!(
        "har_arap after a drag, warm start: {} iterations",
        warm.energies.len()
    );
    group.bench_function("har_arap_drag_warm_cage50_10k", |b| {
        b.iter(|| system.solve(black_box(&moved), Some(&cold.map), 200, 1e-6))
    });
    group.bench_function("harmonic_coordinates_cage50_10k", |b| {
        b.iter(|| HarmonicCoordinates::new(black_box(cage.vertices()), 10_000).unwrap())
    });
    let hc = HarmonicCoordinates::new(cage.vertices(), 10_000).unwrap();
    let mut cage_targets = cage.vertices().to_vec();
    cage_targets[0] += c(0.5, 0.5);
    group.bench_function("harmonic_coordinates_deform_cage50_10k", |b| {
        b.iter(|| hc.deform(black_box(&cage_targets)))
    });
    group.finish();
}

criterion_group!(benches, references);
criterion_main!(benches);
