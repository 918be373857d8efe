//! `bdh`: the command-line tool of bounded-distortion harmonic deformation.
//!
//! Exit codes: 0 success, 2 bad input (the message names the problem).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use bdh_core::cage::{Cage, CageOffset, CageParams};
use bdh_core::mesh::{Mesh, MeshParams};
use bdh_core::obj;
use bdh_core::polygon::Polygon;
use clap::{Args, Parser, Subcommand};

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
    /// Print a shape's vertex count, area, perimeter, orientation and bounding box.
    Info {
        /// Shape file: `.json` (`[[x, y], ...]`) or `.obj` (one `f` loop or `l` elements).
        shape: PathBuf,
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Mesh(args) => mesh(&args),
        Command::Info { shape } => info(&shape),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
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
