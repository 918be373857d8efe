//! `Mesh::sanity_check` over every shape and scene we have: the shapes of `assets/`, the scenes of
//! `assets/scenes` and `../shared/cages` with their handles, corpus scenes, handles near the
//! boundary and inputs whose vertices are collinear but for rounding.

use std::path::{Path, PathBuf};

use bdh_core::c;
use bdh_core::corpus;
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::polygon::Polygon;
use bdh_core::scene::Scene;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn assert_sane(name: &str, polygon: &Polygon, params: &MeshParams) -> Mesh {
    let mesh = Mesh::build(polygon, params).unwrap_or_else(|e| panic!("{name}: {e}"));
    let sanity = mesh.sanity_check(polygon, params);
    assert!(sanity.is_sane(), "{name}: {sanity}");
    assert!(
        sanity.quality.min_unforced_angle_deg >= params.min_angle_deg - 1e-6,
        "{name}: {sanity}"
    );
    mesh
}

/// Scene files: `assets/scenes/*.json` and `../shared/cages/*/scene.json` where present.
fn scene_files() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(root().join("assets/scenes"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    if let Ok(dirs) = std::fs::read_dir(root().join("../shared/cages")) {
        out.extend(
            dirs.flatten()
                .map(|e| e.path().join("scene.json"))
                .filter(|p| p.is_file()),
        );
    }
    out.sort();
    out
}

#[test]
fn every_shape_of_ours_meshes_sanely() {
    let dir = root().join("assets/shapes");
    let mut count = 0;
    for path in std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.path()) {
        let name = path.display().to_string();
        let polygon = Polygon::from_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        for triangles in [300, 10_000] {
            let params = MeshParams {
                triangles,
                ..Default::default()
            };
            assert_sane(&name, &polygon, &params);
        }
        count += 1;
    }
    assert_eq!(count, 5, "the five shapes of assets/shapes");
}

#[test]
fn every_scene_meshes_sanely_with_its_handles() {
    let files = scene_files();
    assert!(files.len() >= 8, "{files:?}");
    for path in files {
        let name = path.display().to_string();
        let scene = Scene::from_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let polygon = scene
            .polygon(path.parent().unwrap_or(Path::new(".")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let params = scene
            .mesh_params(&polygon)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let mesh = assert_sane(&name, &polygon, &params);
        assert_eq!(mesh.extra_vertices().len(), params.extra_vertices.len());
    }
}

#[test]
fn corpus_scenes_mesh_sanely() {
    let library = corpus::library(&[root().join("assets/shapes")]);
    for case in corpus::generate(7, 40, &library) {
        let polygon = case
            .scene
            .polygon(Path::new("."))
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let mut params = case
            .scene
            .mesh_params(&polygon)
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        params.triangles = params.triangles.min(3000);
        assert_sane(&case.name, &polygon, &params);
    }
}

#[test]
fn handles_near_the_boundary_mesh_sanely() {
    let square = Polygon::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]).unwrap();
    for gap in [1e-2, 1e-4, 1e-7, 0.0] {
        let params = MeshParams {
            triangles: 2000,
            extra_vertices: vec![
                c(0.5, gap),
                c(1.0 - gap, 0.3),
                c(0.25, 1.0 - gap),
                c(gap, gap),
            ],
            ..Default::default()
        };
        let mesh = assert_sane(
            &format!("square, handles {gap} from the boundary"),
            &square,
            &params,
        );
        for (k, &v) in mesh.extra_vertices().iter().enumerate() {
            assert_eq!(mesh.vertices()[v as usize], params.extra_vertices[k]);
        }
    }
}

#[test]
fn vertices_collinear_but_for_rounding_mesh_sanely() {
    // A 30 × 5 bar with every side subdivided into unit steps whose points are off the line
    // by rounding (as shapes exported from other tools are): they are dropped as collinear.
    let mut points = Vec::new();
    let wobble = |k: usize| if k.is_multiple_of(2) { 1e-15 } else { -2e-15 };
    for k in 0..30 {
        points.push([k as f64, wobble(k)]);
    }
    for k in 0..5 {
        points.push([30.0 + wobble(k), k as f64]);
    }
    for k in 0..30 {
        points.push([(30 - k) as f64, 5.0 + wobble(k)]);
    }
    for k in 0..5 {
        points.push([wobble(k), (5 - k) as f64]);
    }
    let polygon = Polygon::new(&points).unwrap();
    assert_eq!(polygon.len(), 4, "the rounding's turns are not corners");
    let params = MeshParams {
        triangles: 10_000,
        extra_vertices: vec![c(0.5, 2.5), c(15.0, 0.5), c(29.5, 4.5)],
        ..Default::default()
    };
    let mesh = assert_sane("bar with rounded collinear points", &polygon, &params);
    let sanity = mesh.sanity_check(&polygon, &params);
    assert!(sanity.quality.edge_ratio < 3.0, "{sanity}");
}

#[test]
fn sanity_check_reports_a_broken_mesh() {
    // The check is not vacuous: a mesh of another polygon, checked against this one, fails.
    let square = Polygon::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]).unwrap();
    let wide = Polygon::new(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]).unwrap();
    let params = MeshParams {
        triangles: 200,
        ..Default::default()
    };
    let mesh = Mesh::build(&wide, &params).unwrap();
    let sanity = mesh.sanity_check(&square, &params);
    assert!(!sanity.is_sane());
    let text = sanity.to_string();
    assert!(text.contains("area") || text.contains("boundary"), "{text}");
    // Asking for angles no refinement gave is a defect too.
    let strict = MeshParams {
        min_angle_deg: 40.0,
        ..params
    };
    assert!(!mesh.sanity_check(&wide, &strict).is_sane());
}
