//! Benches of the foundations: meshing each shape of `../shared/cages/` at 10k triangles
//! (`mesh_10k`), and the C' matrix of a 150-vertex cage at 1000 points (`cauchy_d1_150x1000`).

use std::hint::black_box;
use std::path::PathBuf;

use bdh_core::cage::{Cage, CageParams};
use bdh_core::cauchy::{self, Order};
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::polygon::Polygon;
use bdh_core::samples::BoundarySamples;
use criterion::{Criterion, criterion_group, criterion_main};

fn shared_shapes() -> Vec<(String, Polygon)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/cages");
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(&dir) {
        for e in entries.flatten() {
            let obj = e.path().join("cage.obj");
            if let Ok(p) = Polygon::from_file(&obj) {
                out.push((e.file_name().to_string_lossy().into_owned(), p));
            }
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

fn mesh_10k(c: &mut Criterion) {
    let mut group = c.benchmark_group("mesh_10k");
    group.sample_size(10);
    for (name, poly) in shared_shapes() {
        let mesh = Mesh::build(&poly, &MeshParams::default()).unwrap();
        eprintln!(
            "mesh_10k/{name}: {} triangles, {} vertices",
            mesh.triangles().len(),
            mesh.vertices().len()
        );
        group.bench_function(&name, |b| {
            b.iter(|| Mesh::build(black_box(&poly), &MeshParams::default()).unwrap())
        });
    }
    group.finish();
}

fn cauchy_d1(c: &mut Criterion) {
    let poly = bdh_core::examples::bar();
    let cage = Cage::offset(
        &poly,
        &CageParams {
            min_vertices: 150,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(cage.len(), 150);
    let a = BoundarySamples::uniform(&poly, 1000);
    c.bench_function("cauchy_d1_150x1000", |b| {
        b.iter(|| {
            cauchy::matrix(
                black_box(cage.vertices()),
                black_box(&a.points),
                Order::First,
            )
        })
    });
}

criterion_group!(benches, mesh_10k, cauchy_d1);
criterion_main!(benches);
