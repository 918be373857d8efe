//! `bdh project`: scene → projection → exported mesh → OBJ files, the `bdh-map/1` file and a JSON
//! report; a spinner on stderr when it is a terminal. Exit 0 when the projection's bounds hold
//! and are proved, 1 when they do not hold or the proof refutes them, 3 when the solver gave no
//! map, 4 when the proof leaves segments open.

use std::path::Path;
use std::time::Instant;

use bdh_core::Complex64;
use bdh_core::certificate::Certificate;
use bdh_core::conic::Clarabel;
use bdh_core::export::ExportedMesh;
use bdh_core::harmonic_map::Wirtinger;
use bdh_core::scene::{Scene, SceneSetup};
use bdh_core::spaces::{self, Projection, ProjectionSettings, Space};

use crate::{Failure, ProjectArgs, SceneArgs, SolverArg, SpaceArg, bad_input};

/// `bdh project`.
pub(crate) fn project(args: &ProjectArgs) -> Result<(), Failure> {
    let total = Instant::now();
    let scene = load_scene(&args.input, args.choice.space)?;
    let base = args.input.scene.parent().unwrap_or(Path::new("."));
    let texture = texture_size(&scene, base)?;
    let run = Run::compute(&args.input, &scene)?;
    let out = Outcome::of(&args.input, &scene, &run, texture)?;
    write_outputs(args, &scene, &run, &out)?;
    if let Some(path) = &args.report {
        let report = report_json(&scene, &run, &out, total.elapsed().as_secs_f64() * 1e3);
        std::fs::write(
            path,
            serde_json::to_string_pretty(&report).expect("report serializes"),
        )
        .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))?;
    }
    print_summary(&scene, &run, &out);
    exit_status(&out)
}

/// The scene file with the command line's overrides.
pub(crate) fn load_scene(args: &SceneArgs, space: Option<SpaceArg>) -> Result<Scene, Failure> {
    let mut scene = Scene::from_file(&args.scene)
        .map_err(|e| bad_input(format!("{}: {e}", args.scene.display())))?;
    if let Some(space) = space {
        scene.space = match space {
            SpaceArg::None => Space::None,
            SpaceArg::H => Space::H,
            SpaceArg::Lnu => Space::Lnu,
            SpaceArg::Lpsi => Space::Lpsi,
        };
    }
    if let Some(v) = args.sigma_min {
        scene.bounds.sigma_min = v;
    }
    if let Some(v) = args.sigma_max {
        scene.bounds.sigma_max = v;
    }
    if let Some(v) = args.k {
        scene.bounds.k = v;
    }
    if let Some(n) = args.boundary_samples {
        scene.samples = Some(bdh_core::scene::SamplesSpec { boundary: n });
    }
    if let Some(n) = args.triangles {
        scene.mesh = Some(bdh_core::scene::MeshSpec { triangles: n });
    }
    Ok(scene)
}

/// The size of the scene's texture image in pixels, read before anything is computed (a
/// missing or unreadable image is an error that names it).
pub(crate) fn texture_size(scene: &Scene, base: &Path) -> Result<Option<(u32, u32)>, Failure> {
    let Some(t) = &scene.texture else {
        return Ok(None);
    };
    let path = t.path(base);
    image::image_dimensions(&path)
        .map(Some)
        .map_err(|e| bad_input(format!("texture: cannot read {}: {e}", path.display())))
}

/// The scene set up and projected, with the reference's certificate.
pub(crate) struct Run {
    pub(crate) name: String,
    pub(crate) space: Space,
    pub(crate) setup: SceneSetup,
    pub(crate) setup_ms: f64,
    /// |A| as set up (raised to the per-cage-vertex minimum where asked for fewer) and as asked.
    samples: usize,
    requested: usize,
    pub(crate) reference_cert: Certificate,
    reference_vertices: Vec<Complex64>,
    /// `(g_z, g_z̄)` at the mesh vertices.
    pub(crate) reference_derivatives: Vec<Wirtinger>,
    pub(crate) reference_cert_ms: f64,
    pub(crate) projection: Option<Projection>,
}

impl Run {
    /// Sets up the scene and projects it, the reference's certificate computed beside the
    /// projection on a thread of its own (on a copy of the discretization as it was before the
    /// projection added samples).
    pub(crate) fn compute(args: &SceneArgs, scene: &Scene) -> Result<Self, Failure> {
        let base = args.scene.parent().unwrap_or(Path::new("."));
        let bar = progress("meshing and precomputing");
        let t = Instant::now();
        let mut setup = scene
            .setup(base, ProjectionSettings::one_shot())
            .map_err(|e| bad_input(format!("{}: {e}", args.scene.display())))?;
        let setup_ms = t.elapsed().as_secs_f64() * 1e3;
        let samples = setup.discretization.a.len();
        let requested = scene
            .samples
            .as_ref()
            .map_or(ProjectionSettings::default().boundary_samples, |s| {
                s.boundary
            });
        if let Some(b) = &bar {
            b.set_message(format!("projecting via {}", scene.space.name()));
        }
        let (ipm, clarabel) = (bdh_core::ipm::Ipm::default(), Clarabel::default());
        let solver: &dyn bdh_core::conic::ConicSolver = match args.solver {
            SolverArg::Ipm => &ipm,
            SolverArg::Clarabel => &clarabel,
        };
        let handles = scene.positional_constraints(&setup.handle_vertices);
        let (disc, g, bounds) = (
            &mut setup.discretization,
            setup.reference.as_ref(),
            &setup.bounds,
        );
        let before = disc.clone();
        let ((reference, reference_cert_ms), projection) = std::thread::scope(|s| {
            let certify = s.spawn(|| {
                let t = Instant::now();
                let c = before.certify_reference(g, bounds);
                (c, t.elapsed().as_secs_f64() * 1e3)
            });
            let projection = spaces::project(scene.space, disc, g, &handles, bounds, solver);
            (
                certify.join().expect("the reference certificate"),
                projection,
            )
        });
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        let name = if scene.name.is_empty() {
            args.scene.display().to_string()
        } else {
            scene.name.clone()
        };
        Ok(Self {
            name,
            space: scene.space,
            setup,
            setup_ms,
            samples,
            requested,
            reference_cert: reference.certificate,
            reference_vertices: reference.vertices,
            reference_derivatives: reference.derivatives,
            reference_cert_ms,
            projection,
        })
    }
}

/// What leaves the tool: the result's certificate and status, and the exported mesh with the
/// reference and texture coordinates on its vertices.
pub(crate) struct Outcome {
    pub(crate) certificate: Certificate,
    pub(crate) status: String,
    pub(crate) exported: ExportedMesh,
    reference_vertices: Vec<Complex64>,
    /// Texture coordinates of the exported mesh's vertices.
    pub(crate) tc: Vec<[f64; 2]>,
}

impl Outcome {
    /// The projection's result (the reference itself for `Space::None`); exit 3 when the solver
    /// gave no map. The mesh is measured, and refined where the smooth map holds and a triangle
    /// misses.
    pub(crate) fn of(
        args: &SceneArgs,
        scene: &Scene,
        run: &Run,
        texture: Option<(u32, u32)>,
    ) -> Result<Self, Failure> {
        let mesh = &run.setup.discretization.mesh;
        let result = run.projection.as_ref().and_then(|p| p.result.as_ref());
        let (certificate, status) = match &run.projection {
            None => (run.reference_cert.clone(), "reference".to_owned()),
            Some(p) => match &p.result {
                Some(r) => (r.certificate.clone(), p.status.name().to_owned()),
                None => {
                    eprintln!(
                        "error: the {} solver ended with status {}",
                        p.space.name(),
                        p.status.name()
                    );
                    return Err(Failure {
                        code: 3,
                        message: String::new(),
                    });
                }
            },
        };
        let export_settings = bdh_core::export::ExportSettings {
            tolerance: args.mesh_tolerance,
            ..Default::default()
        };
        let bounds = &run.setup.bounds;
        let exported = match result {
            Some(r) => bdh_core::export::export(
                &r.map,
                mesh,
                &r.vertices,
                bounds,
                r.certificate.bounds_hold,
                &export_settings,
            ),
            None => ExportedMesh {
                source: mesh.vertices().to_vec(),
                deformed: run.reference_vertices.clone(),
                triangles: mesh.triangles().to_vec(),
                certificate: bdh_core::export::MeshCertificate::new(
                    mesh.vertices(),
                    &run.reference_vertices,
                    mesh.triangles(),
                    bounds,
                    args.mesh_tolerance,
                ),
                added_vertices: 0,
                rounds: 0,
                budget_spent: false,
                ms: 0.0,
            },
        };
        // `vt` by the scene's texture convention, else the bounding box.
        let bbox = run.setup.discretization.polygon.bounding_box();
        let uv = scene.texture.as_ref().map(|t| t.uv).unwrap_or_default();
        let tc = uv.coordinates(&exported.source, bbox, texture.unwrap_or((1, 1)));
        let mut reference_vertices = run.reference_vertices.clone();
        if exported.added_vertices > 0 {
            let added = &exported.source[mesh.vertices().len()..];
            reference_vertices.extend(run.setup.reference.eval_many(added));
        }
        Ok(Self {
            certificate,
            status,
            exported,
            reference_vertices,
            tc,
        })
    }
}

/// The OBJ files and the map file the command line asks for.
fn write_outputs(
    args: &ProjectArgs,
    scene: &Scene,
    run: &Run,
    out: &Outcome,
) -> Result<(), Failure> {
    let (name, exported, tc) = (&run.name, &out.exported, &out.tc);
    let triangles = &exported.triangles;
    if let Some(path) = &args.out {
        let comment = format!("bdh project {name}: space {}", scene.space.name());
        write_mesh(path, &comment, &exported.deformed, tc, triangles)?;
    }
    let result = run.projection.as_ref().and_then(|p| p.result.as_ref());
    if let (Some(path), Some(r)) = (&args.map_out, result) {
        let disc = &run.setup.discretization;
        let root = disc.tree.root as usize;
        let file = bdh_core::map_file::MapFile::new(
            scene.space.name(),
            &r.map,
            disc.mesh.vertices()[root],
            r.vertices[root],
            disc.polygon.vertices(),
        );
        std::fs::write(path, file.to_json())
            .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))?;
    }
    if let Some(path) = &args.reference_out {
        let comment = format!("bdh project {name}: reference");
        write_mesh(path, &comment, &out.reference_vertices, tc, triangles)?;
    }
    if let Some(path) = &args.source_out {
        let comment = format!("bdh project {name}: source");
        write_mesh(path, &comment, &exported.source, tc, triangles)?;
    }
    Ok(())
}

/// The JSON report: sizes, the time per stage, every solve with its back end, the rounds, the
/// argument extraction, and the certificates of the reference, the result and the mesh.
fn report_json(scene: &Scene, run: &Run, out: &Outcome, total_ms: f64) -> serde_json::Value {
    let (name, setup, projection) = (&run.name, &run.setup, &run.projection);
    let (disc, exported) = (&setup.discretization, &out.exported);
    let mesh = &disc.mesh;
    let (requested, disc_a0, setup_ms) = (run.requested, run.samples, run.setup_ms);
    let reference_cert_ms = run.reference_cert_ms;
    let (reference_cert, certificate, status) =
        (&run.reference_cert, &out.certificate, &out.status);
    let timings = projection.as_ref().map(|p| p.timings).unwrap_or_default();
    serde_json::json!({
        "scene": name,
        "space": scene.space.name(),
        "reference_kind": scene.reference.kind(),
        "bounds": {"sigma_min": setup.bounds.sigma, "sigma_max": setup.bounds.big_sigma, "k": setup.bounds.k},
        "sizes": {
            "cage_vertices": disc.cage_len(),
            "boundary_samples_requested": requested,
            "boundary_samples": disc_a0,
            "boundary_samples_final": disc.a.len(),
            "dense_boundary_samples": disc.dense.len(),
            "interior_samples": disc.b.len(),
            "quadrature_nodes": disc.quadrature_nodes(),
            "mesh_vertices": mesh.vertices().len(),
            "mesh_triangles": mesh.triangles().len(),
        },
        "timings_ms": {
            "setup": setup_ms,
            "reference_certificate": reference_cert_ms,
            "reference": timings.reference,
            "solve": timings.solve,
            "integrate": timings.integrate,
            "certificate": timings.certificate,
            "projection": timings.total,
            "total": total_ms,
        },
        "solver": {
            "backend": projection.as_ref().map_or("none", |p| p.backend()),
            "backends": projection.as_ref().map_or(serde_json::json!({}), |p| {
                p.backends().into_iter().map(|(b, c)| (b.to_owned(), serde_json::json!(c))).collect::<serde_json::Map<_, _>>().into()
            }),
            "fallbacks": projection.as_ref().map_or(0, |p| p.fallbacks()),
            "status": status,
            "iterations": projection.as_ref().map_or(0, |p| p.iterations()),
            "solves": projection.as_ref().map_or(vec![], |p| p.solves.iter().map(|s| serde_json::json!({
                "name": s.name, "status": s.status.name(), "iterations": s.iterations, "ms": s.ms, "backend": s.backend,
            })).collect()),
        },
        "resampling_rounds": projection.as_ref().map_or(0, |p| p.resampling_rounds),
        "margin": projection.as_ref().map_or(0.0, |p| p.margin),
        "rounds": projection.as_ref().map_or(vec![], |p| p.rounds.iter().map(|r| serde_json::json!({
            "boundary_samples": r.samples, "worst_relative_excess": r.excess,
            "proof": r.proof.map(|s| s.name()),
        })).collect()),
        "anchor": [disc.anchor.re, disc.anchor.im],
        "zeros": projection.as_ref().map(|p| p.diagnostics.zeros.iter().map(|z| [z.re, z.im]).collect::<Vec<_>>()),
        "winding_number": projection.as_ref().and_then(|p| p.diagnostics.winding),
        "winding_number_at_samples": projection.as_ref().and_then(|p| p.diagnostics.winding_at_samples),
        "argument_adjusted": projection.as_ref().map(|p| p.diagnostics.argument_adjusted),
        "argument_ms": projection.as_ref().and_then(|p| p.diagnostics.argument_ms),
        "sigma_max_constraint_active": projection.as_ref().and_then(|p| p.diagnostics.sigma_max_active),
        "handle_errors": projection.as_ref().map(|p| p.diagnostics.handle_errors.clone()),
        "reference_handle_errors": scene.handles.iter().map(|h| {
            (setup.reference.eval(Complex64::new(h.source[0], h.source[1])) - Complex64::new(h.target[0], h.target[1])).norm()
        }).collect::<Vec<_>>(),
        "reference_certificate": certificate_json(reference_cert),
        "certificate": certificate_json(certificate),
        "mesh": mesh_json(exported),
    })
}

/// The summary on stdout: sizes, the reference's and the result's certificates, the solves, the
/// time per stage, argument extraction, the handles and the exported mesh.
fn print_summary(scene: &Scene, run: &Run, out: &Outcome) {
    let (name, disc, projection) = (&run.name, &run.setup.discretization, &run.projection);
    let mesh = &disc.mesh;
    let (requested, disc_a0, setup_ms) = (run.requested, run.samples, run.setup_ms);
    let (reference_cert, certificate, exported) =
        (&run.reference_cert, &out.certificate, &out.exported);
    let timings = projection.as_ref().map(|p| p.timings).unwrap_or_default();
    println!(
        "{}: space {}, {} cage vertices, |A| {}{} -> {}, {} triangles",
        name,
        scene.space.name(),
        disc.cage_len(),
        requested,
        if disc_a0 > requested {
            format!(
                " raised to {disc_a0} ({} per cage vertex)",
                spaces::MIN_SAMPLES_PER_CAGE_VERTEX
            )
        } else {
            String::new()
        },
        disc.a.len(),
        mesh.triangles().len()
    );
    println!("reference: {}", reference_cert.describe());
    if let Some(p) = &projection {
        println!(
            "solver: {} in {} iterations over {} solves, {} resampling rounds (margin {:.2}%)",
            p.status.name(),
            p.iterations(),
            p.solves.len(),
            p.resampling_rounds,
            100.0 * p.margin
        );
        println!(
            "time: reference {:.1} ms, solve {:.1} ms, integrate {:.1} ms, certificate {:.1} ms, projection {:.1} ms (setup {:.1} ms)",
            timings.reference,
            timings.solve,
            timings.integrate,
            timings.certificate,
            timings.total,
            setup_ms
        );
        let d = &p.diagnostics;
        if let Some(w) = d.winding {
            println!(
                "argument extraction: {} zeros of g_z inside ({:.1} ms over {} triangles), winding number {w} along the boundary ({} from the samples alone){}",
                d.zeros.len(),
                d.argument_ms.unwrap_or(0.0),
                disc.mesh.triangles().len(),
                d.winding_at_samples.unwrap_or(0),
                if d.argument_adjusted {
                    " (they disagree: the winding number decides)"
                } else {
                    ""
                }
            );
        }
        if let Some(active) = d.sigma_max_active {
            println!(
                "Lν: convexified Σ constraint (19) active at {active} of {} boundary samples",
                disc.a.len()
            );
        }
        if !d.handle_errors.is_empty() {
            let worst = d.handle_errors.iter().copied().fold(0.0, f64::max);
            println!(
                "positional constraints: {} handles, largest error {worst:.3e}",
                d.handle_errors.len()
            );
        }
        println!("result: {}", certificate.describe());
        if let Some(proof) = &certificate.proof {
            println!("proof: {}", proof.describe(certificate.boundary.count));
        }
    }
    println!(
        "mesh: {}{}",
        exported.certificate.describe(),
        if exported.added_vertices > 0 {
            format!(
                "; refined where triangles missed: {} vertices added in {} rounds, {:.1} ms{}",
                exported.added_vertices,
                exported.rounds,
                exported.ms,
                if exported.budget_spent {
                    " (vertex budget spent)"
                } else {
                    ""
                }
            )
        } else {
            String::new()
        }
    );
}

/// Exit 1 unless the bounds hold at every sample and on the exported mesh, or when the proof
/// found a boundary point that violates them; 4 when it left segments open.
fn exit_status(out: &Outcome) -> Result<(), Failure> {
    let code = |code| {
        Err(Failure {
            code,
            message: String::new(),
        })
    };
    if !(out.certificate.bounds_hold && out.exported.certificate.holds) {
        return code(1);
    }
    match out.certificate.proof.as_ref().map(|p| p.status) {
        Some(bdh_core::proof::ProofStatus::Refuted) => code(1),
        Some(bdh_core::proof::ProofStatus::Undecided) => code(4),
        _ => Ok(()),
    }
}

fn certificate_json(c: &Certificate) -> serde_json::Value {
    let summary = |s: &bdh_core::distortion::DistortionSummary| {
        serde_json::json!({
            "count": s.count, "sigma_min": s.sigma_min, "sigma_max": s.sigma_max,
            "k_max": s.k_max, "tau_max": s.tau_max, "non_injective": s.non_injective,
        })
    };
    serde_json::json!({
        "sigma_min": c.sigma_min,
        "sigma_max": c.sigma_max,
        "k_max": c.k_max,
        "tau_max": c.tau_max,
        "flipped_triangles": c.flipped_triangles,
        "bad_angle_vertices": c.bad_angle_vertices,
        "bounds_hold": c.bounds_hold,
        "tolerance": c.tolerance,
        "worst": c.worst.as_ref().map(|w| serde_json::json!({
            "quantity": w.quantity, "value": w.value, "bound": w.bound, "set": w.set, "index": w.index,
        })),
        "violated_dense_samples": c.violated_dense.len(),
        "proof": c.proof.as_ref().map(|p| serde_json::json!({
            "status": p.status.name(),
            "segments": p.segments,
            "undecided_segments": p.undecided,
            "smallest_margins": {"sigma_min": p.margins.sigma_min, "sigma_max": p.margins.sigma_max, "k": p.margins.k},
            "worst_segment": p.worst.map(|(a, b, q)| serde_json::json!({"from": [a.re, a.im], "to": [b.re, b.im], "quantity": q})),
            "refuted_at": p.refuted_at.map(|z| [z.re, z.im]),
            "tolerance": p.tolerance,
            "ms": p.ms,
            "summary": p.describe(c.boundary.count),
        })),
        "summary": c.describe(),
        "boundary": summary(&c.boundary),
        "vertices": summary(&c.vertices),
    })
}

fn write_mesh(
    path: &Path,
    comment: &str,
    vertices: &[Complex64],
    tc: &[[f64; 2]],
    tris: &[[u32; 3]],
) -> Result<(), Failure> {
    bdh_core::obj::write_obj_file(path, comment, vertices, Some(tc), tris)
        .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))
}

fn progress(message: &str) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message(message.to_owned());
    bar.enable_steady_tick(std::time::Duration::from_millis(100));
    Some(bar)
}

/// The exported mesh's part of the report.
fn mesh_json(e: &bdh_core::export::ExportedMesh) -> serde_json::Value {
    let c = &e.certificate;
    serde_json::json!({
        "holds": c.holds,
        "tolerance": c.tolerance,
        "triangles": c.triangles.count,
        "vertices": e.source.len(),
        "sigma_min": c.triangles.sigma_min,
        "sigma_max": c.triangles.sigma_max,
        "k_max": c.triangles.k_max,
        "flipped": c.flipped,
        "failing_triangles": c.failing,
        "worst": c.worst.as_ref().map(|w| serde_json::json!({
            "quantity": w.quantity, "value": w.value, "bound": w.bound, "triangle": w.index,
        })),
        "added_vertices": e.added_vertices,
        "refinement_rounds": e.rounds,
        "refinement_ms": e.ms,
        "budget_spent": e.budget_spent,
        "summary": c.describe(),
    })
}
