//! A projection from nothing, as opening a scene, toggling the space or changing a bound costs
//! it: `Scene::setup` (mesh, cage, discretization, reference) and the whole projection with its
//! resampling rounds and certificate, through H, Lψ and Lν with the default interior-point back
//! end. The scene is a 6 × 1 bar turned 270° with stretch `e^{0.3x}` and shear `|f_z̄| = 0.5`
//! by a harmonic reference on a cage of its own, at (cage 50, |A| 300) and (cage 150, |A| 1000),
//! 10k triangles, with the paper's bounds. Each configuration prints its stages once.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use bdh_core::cage::{Cage, CageParams};
use bdh_core::ipm::Ipm;
use bdh_core::polygon::Polygon;
use bdh_core::scene::{
    BoundsSpec, CageSpec, FORMAT, MeshSpec, ReferenceSpec, SamplesSpec, Scene, ShapeSpec,
};
use bdh_core::spaces::{self, ProjectionSettings, Space};
use bdh_core::{Complex64, c};
use criterion::{Criterion, criterion_group, criterion_main};

/// The bar scene at `cage` vertices and `samples` boundary samples, projected through `space`.
fn scene(cage: usize, samples: usize, space: Space) -> Scene {
    let points = [[0.0, 0.0], [6.0, 0.0], [6.0, 1.0], [0.0, 1.0]];
    let polygon = Polygon::new(&points).unwrap();
    let own = Cage::offset(
        &polygon,
        &CageParams {
            min_vertices: 120,
            ..Default::default()
        },
    )
    .unwrap();
    let w = c(0.3, 270f64.to_radians()) / 6.0;
    let pair = |z: Complex64| [z.re, z.im];
    Scene {
        format: FORMAT.to_owned(),
        name: format!("bar_c{cage}_a{samples}"),
        shape: ShapeSpec {
            points: Some(points.to_vec()),
            file: None,
        },
        cage: Some(CageSpec {
            offset: None,
            min_vertices: Some(cage),
            points: None,
        }),
        mesh: Some(MeshSpec { triangles: 10_000 }),
        reference: ReferenceSpec::Harmonic {
            cage: own.vertices().iter().map(|&z| pair(z)).collect(),
            phi: own
                .vertices()
                .iter()
                .map(|&z| pair(((w * z).exp() - 1.0) / w))
                .collect(),
            psi: own.vertices().iter().map(|&z| pair(0.5 * z)).collect(),
        },
        handles: vec![],
        bounds: BoundsSpec {
            sigma_min: 0.2,
            sigma_max: 5.0,
            k: 0.7,
        },
        space,
        samples: Some(SamplesSpec { boundary: samples }),
        anchor: None,
        texture: None,
    }
}

/// Setup and projection of `scene`; the projection, and the setup's milliseconds.
fn run(scene: &Scene) -> (spaces::Projection, f64) {
    let t = Instant::now();
    let mut setup = scene
        .setup(Path::new("."), ProjectionSettings::one_shot())
        .unwrap();
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let p = spaces::project(
        scene.space,
        &mut setup.discretization,
        setup.reference.as_ref(),
        &[],
        &setup.bounds,
        &Ipm::default(),
    )
    .unwrap();
    (p, setup_ms)
}

fn from_nothing(c: &mut Criterion) {
    let mut group = c.benchmark_group("from_nothing");
    group.sample_size(10);
    for (cage, samples) in [(50, 300), (150, 1000)] {
        for space in [Space::H, Space::Lpsi, Space::Lnu] {
            let scene = scene(cage, samples, space);
            let mut printed = false;
            group.bench_function(format!("{}_cage{cage}_a{samples}", space.name()), |b| {
                // The stages once, only for the benches the filter runs.
                if !std::mem::replace(&mut printed, true) {
                        let (p, setup_ms) = run(&scene);
                        let t = p.timings;
                        eprintln!(
                            "{} cage {cage} |A| {samples}: setup {setup_ms:.0} ms, reference {:.0}, solve {:.0}, integrate {:.0}, certificate {:.0}, projection {:.0} ms; {} rounds {:?}, certified {}, solves {:?}",
                            space.name(),
                            t.reference,
                            t.solve,
                            t.integrate,
                            t.certificate,
                            t.total,
                            p.resampling_rounds,
                        p.rounds
                            .iter()
                            .map(|r| (r.samples, r.excess, r.proof))
                            .collect::<Vec<_>>(),
                            p.result.as_ref().is_some_and(|r| r.certificate.bounds_hold),
                            p.solves
                                .iter()
                                .map(|s| (s.name, s.backend, s.iterations))
                                .collect::<Vec<_>>()
                        );
                }
                b.iter(|| run(black_box(&scene)))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, from_nothing);
criterion_main!(benches);
