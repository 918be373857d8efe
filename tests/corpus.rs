//! The random-scene corpus (`bdh_core::corpus`) in CI: a few dozen cases, drawn with the
//! project's own shapes in the library, each with its smooth map certified at every sample
//! (dense boundary, vertices), its exported mesh within the bounds up to the mesh tolerance
//! (refined where needed), no fallback to clarabel and no failed solve. Meshes are capped at
//! 3000 triangles to keep the test short; shapes, references, bounds, spaces, cages and |A|
//! are the corpus's.

use std::path::Path;

use bdh_core::corpus;
use bdh_core::export::{self, ExportSettings};
use bdh_core::ipm::Ipm;
use bdh_core::scene::MeshSpec;
use bdh_core::spaces::{self, ProjectionSettings};

#[test]
fn corpus_cases_are_certified_without_fallbacks() {
    let ipm = Ipm::default();
    let mut failures = Vec::new();
    let shapes = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/shapes");
    let library = corpus::library(&[shapes]);
    assert_eq!(library.len(), 5, "the shapes of assets/shapes");
    for case in corpus::generate(2026, 30, &library) {
        let mut scene = case.scene;
        let triangles = scene.mesh.as_ref().map_or(3000, |m| m.triangles.min(3000));
        scene.mesh = Some(MeshSpec { triangles });
        let mut setup = scene
            .setup(Path::new("."), ProjectionSettings::one_shot())
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let handles = scene.positional_constraints(&setup.handle_vertices);
        let p = spaces::project(
            scene.space,
            &mut setup.discretization,
            setup.reference.as_ref(),
            &handles,
            &setup.bounds,
            &ipm,
        )
        .expect("every corpus case names a space");
        let outcome = match &p.result {
            None => format!("no result ({})", p.status.name()),
            Some(r) if r.certificate.worst.is_some() => r.certificate.describe(),
            Some(_) if p.fallbacks() > 0 || p.failed_solves() > 0 => {
                format!(
                    "{} fallbacks, {} failed solves",
                    p.fallbacks(),
                    p.failed_solves()
                )
            }
            Some(r) => {
                let mesh = &setup.discretization.mesh;
                let out = export::export(
                    &r.map,
                    mesh,
                    &r.vertices,
                    &setup.bounds,
                    true,
                    &ExportSettings::default(),
                );
                if out.certificate.holds {
                    if out.added_vertices > 0 {
                        eprintln!(
                            "{}: mesh refined by {} vertices",
                            case.name, out.added_vertices
                        );
                    }
                    continue;
                }
                out.certificate.describe()
            }
        };
        failures.push(format!("{}: {outcome}", case.name));
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
