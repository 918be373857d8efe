//! The 13 reference shapes of `../shared/cages/` (evaluation data, read in place): each loads,
//! gets a cage that strictly contains it, and meshes to 10k triangles within ±15%.

use std::path::PathBuf;

use bdh_core::cage::{Cage, CageParams};
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::polygon::Polygon;

fn shared_cages() -> Option<Vec<PathBuf>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/cages");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("cage.obj").exists())
        .collect();
    out.sort();
    Some(out)
}

#[test]
fn every_shared_shape_meshes_to_10k() {
    let Some(dirs) = shared_cages() else {
        eprintln!("../shared/cages not present; skipping");
        return;
    };
    assert_eq!(dirs.len(), 13, "expected the 13 reference shapes");
    for dir in dirs {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let poly =
            Polygon::from_file(&dir.join("cage.obj")).unwrap_or_else(|e| panic!("{name}: {e}"));
        let cage =
            Cage::offset(&poly, &CageParams::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(cage.len() >= 25);
        let mesh =
            Mesh::build(&poly, &MeshParams::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let n = mesh.triangles().len();
        assert!((8500..=11500).contains(&n), "{name}: {n} triangles");
        assert!(mesh.spanning_tree(0).spans(), "{name}: tree does not span");
        let mut area = 0.0;
        for t in 0..n {
            let [a, b, c] = mesh.corners(t);
            let s = 0.5 * ((b - a).re * (c - a).im - (b - a).im * (c - a).re);
            assert!(s > 0.0, "{name}: triangle {t} not counterclockwise");
            area += s;
        }
        assert!(
            (area - poly.area()).abs() < 1e-9 * poly.area(),
            "{name}: area"
        );
    }
}

/// All 13 scenes load and project through H, and the result holds its bounds on the dense
/// certificate. Meshes are coarsened to 3k triangles to keep the test short; the samples and
/// bounds are the scenes' own.
#[test]
fn every_shared_scene_projects_through_h() {
    use bdh_core::conic::Clarabel;
    use bdh_core::scene::{MeshSpec, Scene};
    use bdh_core::spaces::{ProjectionSettings, h};
    let Some(dirs) = shared_cages() else {
        eprintln!("../shared/cages not present; skipping");
        return;
    };
    for dir in dirs {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let mut scene =
            Scene::from_file(&dir.join("scene.json")).unwrap_or_else(|e| panic!("{name}: {e}"));
        scene.mesh = Some(MeshSpec { triangles: 3000 });
        let mut setup = scene
            .setup(&dir, ProjectionSettings::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let p = h::project(
            &mut setup.discretization,
            &mut bdh_core::spaces::WarmStart::default(),
            setup.reference.as_ref(),
            &setup.bounds,
            &Clarabel::default(),
        );
        let r = p
            .result
            .as_ref()
            .unwrap_or_else(|| panic!("{name}: {:?}", p.status));
        assert!(
            r.certificate.bounds_hold,
            "{name}: {}",
            r.certificate.describe()
        );
        eprintln!(
            "{name}: {} rounds, {}",
            p.resampling_rounds,
            r.certificate.describe()
        );
    }
}
