//! `bdh`: the command-line tool of bounded-distortion harmonic deformation.
//!
//! Exit codes: 0 success; 1 solved, but the certificate finds the bounds violated; 2 bad input
//! (the message names the problem); 3 the solver ended without a usable solution.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use bdh_core::cage::{Cage, CageOffset, CageParams};
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::obj;
use bdh_core::polygon::Polygon;
use clap::{Args, Parser, Subcommand};

mod baseline;
mod compare;
mod corpus;
mod picture;
mod project;
mod render;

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
    /// Project a scene through one space and draw it offscreen to a PNG with a legend and a
    /// caption.
    Render(render::RenderArgs),
    /// Project a scene through none, H, Lν and Lψ: one PNG per space, a side-by-side PNG, and
    /// compare.md / compare.json with one row per space.
    Compare(compare::CompareArgs),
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

/// The scene and the overrides that `project`, `render` and `compare` share.
#[derive(Args)]
struct SceneArgs {
    /// Scene file in the `bdh-scene/1` format.
    scene: PathBuf,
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

/// The space to project through, or a baseline instead (`project` and `render`).
#[derive(Args)]
struct Choice {
    /// Space to project through (overrides the scene).
    #[arg(long, value_enum)]
    space: Option<SpaceArg>,
    /// Instead of a space, one of the methods the paper compares against (iterative; none
    /// guarantees the bounds or local injectivity, which the report measures): Chen & Weber
    /// 2015, Lipman 2012, Aigerman & Lipman 2013, Kovalsky et al. 2015.
    #[arg(long, value_enum, conflicts_with = "space")]
    method: Option<MethodArg>,
}

#[derive(Args)]
struct ProjectArgs {
    #[command(flatten)]
    input: SceneArgs,
    #[command(flatten)]
    choice: Choice,
    /// Write the deformed mesh here (OBJ with `vt` by the scene's texture convention, else the
    /// source positions normalised to the bounding box).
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
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum MethodArg {
    Chen15,
    Lipman12,
    Aigerman13,
    Kovalsky15,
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
        Command::Project(args) if args.choice.method.is_some() => baseline::project(&args),
        Command::Project(args) => project::project(&args),
        Command::Render(args) => render::render(&args),
        Command::Compare(args) => compare::compare(&args),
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
