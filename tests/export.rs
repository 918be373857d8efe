//! What is exported is what was certified: on a star pulled by its cage under conformal bounds
//! (k = 0), a 2k-triangle mesh misses k by far in every space; the exported mesh is refined until
//! every triangle holds the bounds within the mesh tolerance, checked here by an affine
//! computation of our own on every triangle.

use std::path::{Path, PathBuf};

use bdh_core::Complex64;
use bdh_core::export::{self, ExportSettings, MeshCertificate};
use bdh_core::ipm::Ipm;
use bdh_core::scene::{MeshSpec, Scene};
use bdh_core::spaces::{self, ProjectionSettings, Space};

/// σ, Σ and k of the affine map sending triangle `src` to `dst`, from its real 2×2 Jacobian
/// `J = W E⁻¹` (edge vectors `E` of the source, `W` of the image) and `det J`.
fn affine(src: [Complex64; 3], dst: [Complex64; 3]) -> (f64, f64, f64, f64) {
    let (e1, e2) = (src[1] - src[0], src[2] - src[0]);
    let (w1, w2) = (dst[1] - dst[0], dst[2] - dst[0]);
    let det_e = e1.re * e2.im - e1.im * e2.re;
    let j00 = (w1.re * e2.im - w2.re * e1.im) / det_e;
    let j01 = (w2.re * e1.re - w1.re * e2.re) / det_e;
    let j10 = (w1.im * e2.im - w2.im * e1.im) / det_e;
    let j11 = (w2.im * e1.re - w1.im * e2.re) / det_e;
    // Singular values of a 2×2 matrix from its trace and Frobenius norm.
    let fro2 = j00 * j00 + j01 * j01 + j10 * j10 + j11 * j11;
    let det = j00 * j11 - j01 * j10;
    let root = (fro2 * fro2 - 4.0 * det * det).max(0.0).sqrt();
    let big = ((fro2 + root) / 2.0).sqrt();
    let small = ((fro2 - root) / 2.0).max(0.0).sqrt();
    (small, big, (big - small) / (big + small), det)
}

/// Asserts that every triangle of `out` keeps its orientation and the bounds within `tol` (by
/// [`affine`]); returns the source mesh's area.
fn assert_every_triangle_holds(
    out: &export::ExportedMesh,
    bounds: &bdh_core::distortion::Bounds,
    tol: f64,
    case: &dyn std::fmt::Debug,
) -> f64 {
    let mut area = 0.0;
    for t in &out.triangles {
        let src = t.map(|i| out.source[i as usize]);
        let dst = t.map(|i| out.deformed[i as usize]);
        area += 0.5 * ((src[1] - src[0]).conj() * (src[2] - src[0])).im;
        let (small, big, k, det) = affine(src, dst);
        assert!(det > 0.0, "{case:?}: a flipped triangle");
        assert!(small >= bounds.sigma * (1.0 - tol), "{case:?}: σ {small}");
        assert!(big <= bounds.big_sigma * (1.0 + tol), "{case:?}: Σ {big}");
        assert!(k <= bounds.k + tol, "{case:?}: k {k}");
    }
    area
}

#[test]
fn the_exported_mesh_holds_conformal_bounds_in_every_space() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/star_cage_pull.json");
    let mut scene = Scene::from_file(&path).unwrap();
    scene.mesh = Some(MeshSpec { triangles: 2000 });
    scene.bounds.k = 0.0;
    let settings = ExportSettings::default();
    for space in [Space::H, Space::Lpsi, Space::Lnu] {
        scene.space = space;
        let mut setup = scene
            .setup(
                path.parent().unwrap_or(Path::new(".")),
                ProjectionSettings::one_shot(),
            )
            .unwrap();
        let bounds = setup.bounds;
        let handles = scene.positional_constraints(&setup.handle_vertices);
        let p = spaces::project(
            space,
            &mut setup.discretization,
            setup.reference.as_ref(),
            &handles,
            &bounds,
            &Ipm::default(),
        )
        .unwrap();
        let r = p.result.as_ref().unwrap();
        assert!(
            r.certificate.bounds_hold,
            "{space:?}: {}",
            r.certificate.describe()
        );
        let mesh = &setup.discretization.mesh;
        let before = MeshCertificate::new(
            mesh.vertices(),
            &r.vertices,
            mesh.triangles(),
            &bounds,
            0.02,
        );
        assert!(
            !before.holds && before.triangles.k_max > 0.04,
            "{space:?}: the unrefined mesh should miss k = 0: {}",
            before.describe()
        );
        let out = export::export(&r.map, mesh, &r.vertices, &bounds, true, &settings);
        assert!(
            out.certificate.holds,
            "{space:?}: {}",
            out.certificate.describe()
        );
        assert!(out.added_vertices > 0 && !out.budget_spent);
        let area = assert_every_triangle_holds(&out, &bounds, settings.tolerance, &space);
        let polygon = &setup.discretization.polygon;
        assert!((area - polygon.area()).abs() < 1e-9 * polygon.area());
        // The old vertices keep their images; the new ones lie inside the polygon.
        assert_eq!(&out.deformed[..r.vertices.len()], &r.vertices[..]);
        for z in &out.source[mesh.vertices().len()..] {
            assert!(polygon.contains(*z) || polygon.distance_to_boundary(*z) < 1e-12);
        }
        eprintln!(
            "{space:?}: k_max {:.3} -> {:.3}, {} vertices added in {} rounds",
            before.triangles.k_max, out.certificate.triangles.k_max, out.added_vertices, out.rounds
        );
    }
}

/// Two cases of `bdh corpus generate --seed 1` (0344 and 0406, blobs under a harmonic-ARAP
/// reference in Lν, their scenes kept in `tests/scenes/`): the smooth maps are certified and
/// proved, and the exported meshes, which missed the bounds after 12 rounds of splitting (each
/// round fixed its failing triangles and the re-triangulation left a few new ones beside
/// them), hold them on every triangle by our own affine computation.
#[test]
fn meshes_that_need_many_rounds_of_splitting_hold_the_bounds() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/scenes");
    let settings = ExportSettings::default();
    for name in ["corpus_seed1_0344.json", "corpus_seed1_0406.json"] {
        let scene = Scene::from_file(&dir.join(name)).unwrap();
        let mut setup = scene.setup(&dir, ProjectionSettings::one_shot()).unwrap();
        let bounds = setup.bounds;
        let handles = scene.positional_constraints(&setup.handle_vertices);
        let p = spaces::project(
            scene.space,
            &mut setup.discretization,
            setup.reference.as_ref(),
            &handles,
            &bounds,
            &Ipm::default(),
        )
        .unwrap();
        let r = p.result.as_ref().unwrap();
        assert!(
            r.certificate.bounds_hold,
            "{name}: {}",
            r.certificate.describe()
        );
        let mesh = &setup.discretization.mesh;
        let out = export::export(&r.map, mesh, &r.vertices, &bounds, true, &settings);
        assert!(
            out.certificate.holds,
            "{name}: {}",
            out.certificate.describe()
        );
        assert_every_triangle_holds(&out, &bounds, settings.tolerance, &name);
        eprintln!(
            "{name}: {} vertices added in {} rounds",
            out.added_vertices, out.rounds
        );
    }
}
