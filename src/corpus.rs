//! `bdh corpus generate` and `bdh corpus run`: the random-scene corpus of `bdh_core::corpus`,
//! written as scene files, and a run over them that prints one row per case and a summary.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use bdh_core::conic::{Clarabel, ConicSolver};
use bdh_core::corpus;
use bdh_core::ipm::Ipm;
use bdh_core::scene::Scene;
use bdh_core::spaces::{self, ProjectionSettings};

use crate::{Failure, SolverArg, bad_input};

/// The manifest's name in a corpus folder.
const MANIFEST: &str = "corpus.json";

/// Writes `n` cases from `seed` into `out` (created), with the manifest.
pub fn generate(seed: u64, n: usize, out: &Path, libraries: &[PathBuf]) -> Result<(), Failure> {
    std::fs::create_dir_all(out)
        .map_err(|e| bad_input(format!("cannot create {}: {e}", out.display())))?;
    for dir in libraries.iter().filter(|d| !d.is_dir()) {
        eprintln!("note: no shape library at {}", dir.display());
    }
    let library = corpus::library(libraries);
    let cases = corpus::generate(seed, n, &library);
    for case in &cases {
        let path = out.join(format!("{}.json", case.name));
        case.scene
            .save(&path)
            .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))?;
    }
    let manifest = serde_json::json!({
        "seed": seed,
        "cases": cases.iter().map(|c| format!("{}.json", c.name)).collect::<Vec<_>>(),
        "library": library.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
    });
    let path = out.join(MANIFEST);
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&manifest).expect("the manifest serializes"),
    )
    .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))?;
    println!(
        "{} cases (seed {seed}, {} library shapes) in {}",
        cases.len(),
        library.len(),
        out.display()
    );
    Ok(())
}

/// What one case gave.
#[derive(Debug, Clone, Default, serde::Serialize)]
struct Row {
    case: String,
    space: String,
    cage: usize,
    samples: usize,
    samples_final: usize,
    triangles: usize,
    /// `certified` (the smooth map at every sample and proved on the boundary, and the exported
    /// mesh's triangles), `unproved` (all that but the proof), `mesh` (the smooth map holds at
    /// every sample, the exported mesh misses after its refinement), `violated` or `failed`.
    outcome: &'static str,
    /// The boundary proof's status (`proved`, `refuted`, `undecided`), where there is one.
    proof: Option<&'static str>,
    /// Vertices the exported mesh's refinement added, and its milliseconds.
    mesh_added: usize,
    mesh_ms: f64,
    /// Why a case failed.
    error: Option<String>,
    solves: usize,
    backends: Vec<(String, usize)>,
    fallbacks: usize,
    failed_solves: usize,
    iterations: u32,
    rounds: usize,
    worst_excess: f64,
    setup_ms: f64,
    reference_ms: f64,
    solve_ms: f64,
    integrate_ms: f64,
    certificate_ms: f64,
    total_ms: f64,
}

impl Row {
    /// A row for `case` before it ran: `failed`, with nothing measured.
    fn failed(case: String) -> Self {
        Self {
            case,
            outcome: "failed",
            ..Default::default()
        }
    }

    /// The stage that took the most time.
    fn slowest_stage(&self) -> &'static str {
        [
            ("setup", self.setup_ms),
            ("reference", self.reference_ms),
            ("solve", self.solve_ms),
            ("integrate", self.integrate_ms),
            ("certificate", self.certificate_ms),
        ]
        .into_iter()
        .fold(("none", 0.0), |b, s| if s.1 > b.1 { s } else { b })
        .0
    }
}

fn case_name(path: &Path) -> String {
    path.file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
}

/// Sets up and projects one scene file.
fn run_case(path: &Path, solver: &dyn ConicSolver) -> Row {
    let mut row = Row::failed(case_name(path));
    let scene = match Scene::from_file(path) {
        Ok(s) => s,
        Err(e) => {
            row.error = Some(e.to_string());
            return row;
        }
    };
    row.space = scene.space.name().to_owned();
    let base = path.parent().unwrap_or(Path::new("."));
    let clock = Instant::now();
    let mut setup = match scene.setup(base, ProjectionSettings::one_shot()) {
        Ok(s) => s,
        Err(e) => {
            row.error = Some(e.to_string());
            return row;
        }
    };
    row.setup_ms = clock.elapsed().as_secs_f64() * 1e3;
    let disc = &mut setup.discretization;
    (row.cage, row.samples, row.triangles) =
        (disc.cage_len(), disc.a.len(), disc.mesh.triangles().len());
    let handles = scene.positional_constraints(&setup.handle_vertices);
    let projection = spaces::project(
        scene.space,
        disc,
        setup.reference.as_ref(),
        &handles,
        &setup.bounds,
        solver,
    );
    row.total_ms = clock.elapsed().as_secs_f64() * 1e3;
    row.samples_final = disc.a.len();
    let Some(p) = projection else {
        row.outcome = "certified";
        return row;
    };
    row.solves = p.solves.len();
    row.backends = p
        .backends()
        .into_iter()
        .map(|(b, c)| (b.to_owned(), c))
        .collect();
    row.fallbacks = p.fallbacks();
    row.failed_solves = p.failed_solves();
    row.iterations = p.iterations();
    row.rounds = p.resampling_rounds;
    row.worst_excess = p.rounds.last().map_or(0.0, |r| r.excess);
    let t = p.timings;
    (
        row.reference_ms,
        row.solve_ms,
        row.integrate_ms,
        row.certificate_ms,
    ) = (t.reference, t.solve, t.integrate, t.certificate);
    match &p.result {
        None => row.error = Some(format!("the solver ended {}", p.status.name())),
        Some(r) if r.certificate.worst.is_none() => {
            row.proof = r.certificate.proof.as_ref().map(|p| p.status.name());
            // Bounds held at every sample: the exported mesh, refined where it misses.
            let out = bdh_core::export::export(
                &r.map,
                &disc.mesh,
                &r.vertices,
                &setup.bounds,
                true,
                &bdh_core::export::ExportSettings::default(),
            );
            (row.mesh_added, row.mesh_ms) = (out.added_vertices, out.ms);
            row.total_ms += out.ms;
            let proved = r
                .certificate
                .proof
                .as_ref()
                .is_none_or(|p| p.status == bdh_core::proof::ProofStatus::Proved);
            if out.certificate.holds && proved {
                row.outcome = "certified";
            } else if out.certificate.holds {
                row.outcome = "unproved";
                row.error = r.certificate.proof.as_ref().map(|p| p.describe(0));
            } else {
                row.outcome = "mesh";
                row.error = Some(out.certificate.describe());
            }
        }
        Some(r) => {
            row.outcome = "violated";
            row.error = Some(r.certificate.describe());
        }
    }
    row
}

fn print_row(r: &Row) {
    let backends: Vec<String> = r.backends.iter().map(|(b, c)| format!("{b}:{c}")).collect();
    println!(
        "{:<44} {:>4} {:>4}>{:<4} {:>5} {:<9} {:>3} {:<28} {:>4} {:>2} {:>8.0} {:>7.0} {:>7.0} {:>7.0} {:>6.0} {:>6.0}{}",
        r.case,
        r.cage,
        r.samples,
        r.samples_final,
        r.triangles,
        r.outcome,
        r.solves,
        backends.join(" "),
        r.iterations,
        r.rounds,
        r.total_ms,
        r.setup_ms,
        r.reference_ms,
        r.solve_ms,
        r.integrate_ms,
        r.certificate_ms,
        r.error.as_ref().map_or(String::new(), |e| format!("  {e}"))
    );
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The scene files of the corpus in `dir`, in name order, at most `limit`.
fn scene_files(dir: &Path, limit: Option<usize>) -> Result<Vec<PathBuf>, Failure> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| bad_input(format!("cannot read {}: {e}", dir.display())))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "json")
                && p.file_name().is_some_and(|n| n != MANIFEST)
        })
        .collect();
    files.sort();
    if let Some(n) = limit {
        files.truncate(n);
    }
    if files.is_empty() {
        return Err(bad_input(format!("no scenes in {}", dir.display())));
    }
    Ok(files)
}

/// The summary after the rows: outcomes, fallbacks and failed solves, the proofs, the median
/// and largest time per space, and the slowest ten cases.
fn print_summary(rows: &[Row]) {
    let count = |o: &str| rows.iter().filter(|r| r.outcome == o).count();
    let fallbacks: usize = rows.iter().map(|r| r.fallbacks).sum();
    let failed_solves: usize = rows.iter().map(|r| r.failed_solves).sum();
    println!();
    println!(
        "{} cases: {} certified, {} unproved, {} mesh, {} violated, {} failed; {} fallbacks (in {} cases), {} failed solves, {} resampling rounds",
        rows.len(),
        count("certified"),
        count("unproved"),
        count("mesh"),
        count("violated"),
        count("failed"),
        fallbacks,
        rows.iter().filter(|r| r.fallbacks > 0).count(),
        failed_solves,
        rows.iter().map(|r| r.rounds).sum::<usize>(),
    );
    let proofs = |status: &str| rows.iter().filter(|r| r.proof == Some(status)).count();
    println!(
        "boundary proofs of the cases whose bounds hold at every sample: {} proved, {} undecided, {} refuted",
        proofs("proved"),
        proofs("undecided"),
        proofs("refuted")
    );
    for space in ["h", "lnu", "lpsi"] {
        let mut t: Vec<f64> = rows
            .iter()
            .filter(|r| r.space == space && r.outcome != "failed")
            .map(|r| r.total_ms)
            .collect();
        let n = t.len();
        if n > 0 {
            let med = median(&mut t);
            println!(
                "{space:<5} {n:>4} cases, median total {med:.0} ms, max {:.0} ms",
                t[n - 1]
            );
        }
    }
    let mut slow: Vec<&Row> = rows.iter().collect();
    slow.sort_by(|a, b| b.total_ms.total_cmp(&a.total_ms));
    println!("slowest:");
    for r in slow.iter().take(10) {
        println!(
            "  {:<44} {:>8.0} ms  cage {} |A| {}>{} {} triangles, {} rounds, most in {}",
            r.case,
            r.total_ms,
            r.cage,
            r.samples,
            r.samples_final,
            r.triangles,
            r.rounds,
            r.slowest_stage()
        );
    }
}

/// Runs every case of the corpus in `dir` (in name order, at most `limit`), printing a row each
/// and a summary; the rows go to `report` as JSON. Fails (exit 1) when a case is not certified,
/// fell back or had a failed solve.
pub fn run(
    dir: &Path,
    limit: Option<usize>,
    report: Option<&Path>,
    solver_arg: SolverArg,
) -> Result<(), Failure> {
    let files = scene_files(dir, limit)?;
    let (ipm, clarabel) = (Ipm::default(), Clarabel::default());
    let solver: &dyn ConicSolver = match solver_arg {
        SolverArg::Ipm => &ipm,
        SolverArg::Clarabel => &clarabel,
    };
    println!(
        "{:<44} {:>4} {:>9} {:>5} {:<9} {:>3} {:<28} {:>4} {:>2} {:>8} {:>7} {:>7} {:>7} {:>6} {:>6}",
        "case",
        "cage",
        "|A|",
        "tris",
        "outcome",
        "sol",
        "backends",
        "its",
        "rd",
        "total ms",
        "setup",
        "ref",
        "solve",
        "integ",
        "cert"
    );
    let mut rows = Vec::new();
    for path in &files {
        let row =
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_case(path, solver)))
            {
                Ok(row) => row,
                Err(_) => Row {
                    error: Some("panicked".to_owned()),
                    ..Row::failed(case_name(path))
                },
            };
        print_row(&row);
        std::io::stdout().flush().ok();
        rows.push(row);
    }
    print_summary(&rows);
    let certified = rows.iter().filter(|r| r.outcome == "certified").count();
    let fallbacks: usize = rows.iter().map(|r| r.fallbacks).sum();
    let failed_solves: usize = rows.iter().map(|r| r.failed_solves).sum();
    if let Some(path) = report {
        std::fs::write(
            path,
            serde_json::to_string_pretty(&rows).expect("rows serialize"),
        )
        .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))?;
    }
    if certified == rows.len() && fallbacks == 0 && failed_solves == 0 {
        Ok(())
    } else {
        Err(Failure {
            code: 1,
            message: String::new(),
        })
    }
}
