//! `bdh`: the command-line tool of bounded-distortion harmonic deformation.
//!
//! Exit codes: 0 success; 1 solved, but the certificate finds the bounds violated; 2 bad input
//! (the message names the problem); 3 the solver ended without a usable solution.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use bdh_core::Complex64;
use bdh_core::cage::{Cage, CageOffset, CageParams};
use bdh_core::certificate::Certificate;
use bdh_core::conic::Clarabel;
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::obj;
use bdh_core::polygon::Polygon;
use bdh_core::scene::Scene;
use bdh_core::spaces::{self, ProjectionSettings, Space};
use clap::{Args, Parser, Subcommand};

mod corpus;

#[derive(Parser)]
#[command(
    name = "bdh",
    version,
    about = "Bounded-distortion harmonic deformation of planar shapes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Triangulate a shape and build its Cauchy cage; optionally write the mesh as OBJ.
    Mesh(MeshArgs),
    /// Project a scene's reference map onto bounded-distortion harmonic maps and certify it.
    Project(ProjectArgs),
    /// Generate or run the seeded corpus of random scenes.
    #[command(subcommand)]
    Corpus(CorpusCommand),
    /// Print a shape's vertex count, area, perimeter, orientation and bounding box.
    Info {
        /// Shape file: `.json` (`[[x, y], ...]`) or `.obj` (one `f` loop or `l` elements).
        shape: PathBuf,
    },
}

#[derive(Subcommand)]
enum CorpusCommand {
    /// Write N random scenes (shapes, references, bounds, spaces, sizes drawn from SEED) and
    /// a manifest into DIR.
    Generate {
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 100)]
        n: usize,
        #[arg(long)]
        out: PathBuf,
        /// Folders of shape files (`.svg`, `.obj`, `.json`, and `*/cage.obj`) the corpus also
        /// draws shapes from; folders that do not exist are skipped.
        #[arg(long, default_values = ["assets/shapes", "../shared/cages"])]
        library: Vec<PathBuf>,
    },
    /// Project every scene in DIR, print one row per case and a summary; exit 1 unless every
    /// case is certified without fallbacks or failed solves.
    Run {
        dir: PathBuf,
        /// Run only the first N cases (in name order).
        #[arg(long)]
        limit: Option<usize>,
        /// Write the rows here as JSON.
        #[arg(long)]
        report: Option<PathBuf>,
        #[arg(long, value_enum, default_value_t = SolverArg::Ipm)]
        solver: SolverArg,
    },
}

#[derive(Args)]
struct MeshArgs {
    /// Shape file: `.json` (`[[x, y], ...]`) or `.obj` (one `f` loop or `l` elements).
    shape: PathBuf,
    /// Target triangle count (the result lands within ±15%).
    #[arg(long, default_value_t = 10_000)]
    triangles: usize,
    /// Write the mesh here as OBJ (with `vt` normalised to the bounding box).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Cage offset as a fraction of the perimeter.
    #[arg(long, default_value_t = 0.001)]
    cage_offset: f64,
    /// Minimum number of cage vertices (edges are supersampled to reach it).
    #[arg(long, default_value_t = 25)]
    cage_min_vertices: usize,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum SpaceArg {
    None,
    H,
    Lnu,
    Lpsi,
}

#[derive(Args)]
struct ProjectArgs {
    /// Scene file in the `bdh-scene/1` format.
    scene: PathBuf,
    /// Space to project through (overrides the scene).
    #[arg(long, value_enum)]
    space: Option<SpaceArg>,
    /// Lower bound σ on the smaller singular value.
    #[arg(long)]
    sigma_min: Option<f64>,
    /// Upper bound Σ on the larger singular value.
    #[arg(long)]
    sigma_max: Option<f64>,
    /// Upper bound k on the conformal distortion |f_z̄|/|f_z|.
    #[arg(long)]
    k: Option<f64>,
    /// Number of boundary samples |A|.
    #[arg(long)]
    boundary_samples: Option<usize>,
    /// Target triangle count of the mesh.
    #[arg(long)]
    triangles: Option<usize>,
    /// Write the deformed mesh here (OBJ with `vt` = source positions normalised to the bounding box).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the reference map applied to the same mesh here.
    #[arg(long)]
    reference_out: Option<PathBuf>,
    /// Write the projected map itself here, in the `bdh-map/1` format (docs/map-format.md).
    #[arg(long)]
    map_out: Option<PathBuf>,
    /// Write the undeformed mesh here.
    #[arg(long)]
    source_out: Option<PathBuf>,
    /// Write a JSON report here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Conic back end: the structure-exploiting interior-point method (exponential cones
    /// included, Lψ's LP by the warm-started simplex, clarabel as its fallback), or clarabel
    /// alone.
    #[arg(long, value_enum, default_value_t = SolverArg::Ipm)]
    solver: SolverArg,
    /// Tolerance of the exported mesh's triangles against the bounds: relative for σ and Σ,
    /// absolute for k. Where the smooth map holds and a triangle misses by more, the mesh is
    /// refined there.
    #[arg(long, default_value_t = bdh_core::export::MESH_TOLERANCE)]
    mesh_tolerance: f64,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum SolverArg {
    Ipm,
    Clarabel,
}

/// A failure to report: its message and exit code.
struct Failure {
    code: u8,
    message: String,
}

fn bad_input(message: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        message: message.to_string(),
    }
}

/// Restores the default action of SIGPIPE (Rust ignores it), so that `bdh … | head` ends quietly
/// when the reader closes the pipe, as other command-line tools do, instead of panicking in
/// `println!`.
#[cfg(unix)]
fn die_quietly_on_closed_pipe() {
    // SAFETY: called first in `main`, before any other thread exists; `signal` with `SIG_DFL`
    // installs no handler code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn die_quietly_on_closed_pipe() {}

fn main() -> ExitCode {
    die_quietly_on_closed_pipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Mesh(args) => mesh(&args),
        Command::Project(args) => project(&args),
        Command::Info { shape } => info(&shape),
        Command::Corpus(CorpusCommand::Generate {
            seed,
            n,
            out,
            library,
        }) => corpus::generate(seed, n, &out, &library),
        Command::Corpus(CorpusCommand::Run {
            dir,
            limit,
            report,
            solver,
        }) => corpus::run(&dir, limit, report.as_deref(), solver),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) if f.message.is_empty() => ExitCode::from(f.code),
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn load_shape(path: &Path) -> Result<Polygon, Failure> {
    Polygon::from_file(path).map_err(|e| bad_input(format!("{}: {e}", path.display())))
}

fn mesh(args: &MeshArgs) -> Result<(), Failure> {
    let polygon = load_shape(&args.shape)?;
    let cage = Cage::offset(
        &polygon,
        &CageParams {
            offset: CageOffset::Fraction(args.cage_offset),
            min_vertices: args.cage_min_vertices,
            ..Default::default()
        },
    )
    .map_err(|e| bad_input(format!("cage: {e}")))?;
    let start = Instant::now();
    let mesh = Mesh::build(
        &polygon,
        &MeshParams {
            triangles: args.triangles,
            ..Default::default()
        },
    )
    .map_err(|e| bad_input(format!("mesh: {e}")))?;
    let elapsed = start.elapsed();
    println!(
        "mesh: {} vertices, {} triangles (target {}), {} boundary vertices, built in {:.1} ms",
        mesh.vertices().len(),
        mesh.triangles().len(),
        args.triangles,
        mesh.boundary().len(),
        elapsed.as_secs_f64() * 1e3
    );
    let (used, asked) = cage.offset_distance().expect("an offset cage");
    println!(
        "cage: {} vertices, offset {used:.6}{}",
        cage.len(),
        if used < asked {
            format!(
                " (reduced from {asked:.6} = {} of the perimeter: the shape has a narrower gap)",
                args.cage_offset
            )
        } else {
            format!(" ({} of the perimeter)", args.cage_offset)
        }
    );
    if let Some(out) = &args.out {
        let (lo, hi) = polygon.bounding_box();
        let tc = obj::normalized_texcoords(mesh.vertices(), lo, hi);
        let comment = format!(
            "bdh mesh of {}: {} vertices, {} triangles",
            args.shape.display(),
            mesh.vertices().len(),
            mesh.triangles().len()
        );
        obj::write_obj_file(out, &comment, mesh.vertices(), Some(&tc), mesh.triangles())
            .map_err(|e| bad_input(format!("cannot write {}: {e}", out.display())))?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn info(path: &Path) -> Result<(), Failure> {
    let p = load_shape(path)?;
    let (lo, hi) = p.bounding_box();
    println!("shape: {}", path.display());
    println!("vertices: {}", p.len());
    println!(
        "removed vertices: {} (duplicate or collinear)",
        p.removed_vertices()
    );
    println!("area: {}", p.area());
    println!("perimeter: {}", p.perimeter());
    println!(
        "orientation: counterclockwise{}",
        if p.orientation_fixed() {
            " (input was clockwise and has been reversed)"
        } else {
            ""
        }
    );
    println!(
        "bounding box: [{}, {}] x [{}, {}]",
        lo.re, hi.re, lo.im, hi.im
    );
    Ok(())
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
    obj::write_obj_file(path, comment, vertices, Some(tc), tris)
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

fn project(args: &ProjectArgs) -> Result<(), Failure> {
    let total = Instant::now();
    let mut scene = Scene::from_file(&args.scene)
        .map_err(|e| bad_input(format!("{}: {e}", args.scene.display())))?;
    if let Some(space) = args.space {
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
    let base = args.scene.parent().unwrap_or(Path::new("."));
    let bar = progress("meshing and precomputing");
    let t = Instant::now();
    let mut setup = scene
        .setup(base, ProjectionSettings::one_shot())
        .map_err(|e| bad_input(format!("{}: {e}", args.scene.display())))?;
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let disc_a0 = setup.discretization.a.len();
    let requested = scene
        .samples
        .as_ref()
        .map_or(ProjectionSettings::default().boundary_samples, |s| {
            s.boundary
        });
    if let Some(b) = &bar {
        b.set_message("certifying the reference");
    }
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
    // The reference's certificate beside the projection, on a thread of its own (it reads a
    // copy of the discretization as it was before the projection added samples).
    let before = disc.clone();
    let ((reference_cert, reference_cert_ms), projection) = std::thread::scope(|s| {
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
    let disc = &setup.discretization;
    let mesh = &disc.mesh;
    let (lo, hi) = disc.polygon.bounding_box();
    let name = if scene.name.is_empty() {
        args.scene.display().to_string()
    } else {
        scene.name.clone()
    };
    let reference_vertices = reference_cert.vertices;
    let reference_cert = reference_cert.certificate;
    let (result_vertices, certificate, status) = match &projection {
        None => (
            reference_vertices.clone(),
            reference_cert.clone(),
            "reference".to_owned(),
        ),
        Some(p) => match &p.result {
            Some(r) => (
                r.vertices.clone(),
                r.certificate.clone(),
                p.status.name().to_owned(),
            ),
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
    // The mesh that leaves the tool: measured, and refined where the smooth map holds and a
    // triangle misses.
    let export_settings = bdh_core::export::ExportSettings {
        tolerance: args.mesh_tolerance,
        ..Default::default()
    };
    let exported = match projection.as_ref().and_then(|p| p.result.as_ref()) {
        Some(r) => bdh_core::export::export(
            &r.map,
            mesh,
            &r.vertices,
            &setup.bounds,
            r.certificate.bounds_hold,
            &export_settings,
        ),
        None => bdh_core::export::ExportedMesh {
            source: mesh.vertices().to_vec(),
            deformed: result_vertices.clone(),
            triangles: mesh.triangles().to_vec(),
            certificate: bdh_core::export::MeshCertificate::new(
                mesh.vertices(),
                &result_vertices,
                mesh.triangles(),
                &setup.bounds,
                args.mesh_tolerance,
            ),
            added_vertices: 0,
            rounds: 0,
            budget_spent: false,
            ms: 0.0,
        },
    };
    let tc = obj::normalized_texcoords(&exported.source, lo, hi);
    let reference_vertices = if exported.added_vertices == 0 {
        reference_vertices
    } else {
        let mut all = reference_vertices;
        all.extend(
            setup
                .reference
                .eval_many(&exported.source[mesh.vertices().len()..]),
        );
        all
    };
    let (result_vertices, triangles) = (&exported.deformed, &exported.triangles);
    if let Some(path) = &args.out {
        write_mesh(
            path,
            &format!("bdh project {name}: space {}", scene.space.name()),
            result_vertices,
            &tc,
            triangles,
        )?;
    }
    if let (Some(path), Some(r)) = (
        &args.map_out,
        projection.as_ref().and_then(|p| p.result.as_ref()),
    ) {
        let root = disc.tree.root as usize;
        let file = bdh_core::map_file::MapFile::new(
            scene.space.name(),
            &r.map,
            mesh.vertices()[root],
            r.vertices[root],
            disc.polygon.vertices(),
        );
        std::fs::write(path, file.to_json())
            .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))?;
    }
    if let Some(path) = &args.reference_out {
        write_mesh(
            path,
            &format!("bdh project {name}: reference"),
            &reference_vertices,
            &tc,
            triangles,
        )?;
    }
    if let Some(path) = &args.source_out {
        write_mesh(
            path,
            &format!("bdh project {name}: source"),
            &exported.source,
            &tc,
            triangles,
        )?;
    }
    let timings = projection.as_ref().map(|p| p.timings).unwrap_or_default();
    let total_ms = total.elapsed().as_secs_f64() * 1e3;
    if let Some(path) = &args.report {
        let report = serde_json::json!({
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
            "reference_certificate": certificate_json(&reference_cert),
            "certificate": certificate_json(&certificate),
            "mesh": mesh_json(&exported),
        });
        std::fs::write(
            path,
            serde_json::to_string_pretty(&report).expect("report serializes"),
        )
        .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))?;
    }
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
    if !(certificate.bounds_hold && exported.certificate.holds) {
        return Err(Failure {
            code: 1,
            message: String::new(),
        });
    }
    // A projection's bounds hold at every sample: exit 1 when the proof found a boundary point
    // that violates them, 4 when it left segments open.
    match certificate.proof.as_ref().map(|p| p.status) {
        Some(bdh_core::proof::ProofStatus::Refuted) => Err(Failure {
            code: 1,
            message: String::new(),
        }),
        Some(bdh_core::proof::ProofStatus::Undecided) => Err(Failure {
            code: 4,
            message: String::new(),
        }),
        _ => Ok(()),
    }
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
