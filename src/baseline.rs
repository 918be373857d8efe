//! `bdh project --method M`: one of the paper's baselines ([`bdh_core::baselines`]) on the
//! scene's mesh, reference and handles, with the same outputs as a projection where they apply
//! (the deformed and source meshes, a JSON report of the injectivity checks, the bounds on the
//! triangles, iterations and time). Exit 0 when the result is locally injective and within the
//! bounds on every triangle, 1 when not, 3 when a convex program of the method was infeasible.

use std::path::Path;
use std::time::Instant;

use bdh_core::baselines::{self, BaselineInput, BaselineResult, BaselineStatus, Method};
use bdh_core::conic::Clarabel;
use bdh_core::spaces::ProjectionSettings;

use crate::project::{load_scene, texture_size};
use bdh_core::scene::Scene;

use crate::{Failure, MethodArg, ProjectArgs, SceneArgs, SolverArg, bad_input};

/// A baseline run on a scene: the set-up, the reference at the mesh vertices, the handles and
/// the result.
pub(crate) struct BaselineRun {
    pub(crate) setup: bdh_core::scene::SceneSetup,
    pub(crate) setup_ms: f64,
    pub(crate) reference: Vec<bdh_core::Complex64>,
    pub(crate) handles: Vec<bdh_core::spaces::l_psi::PositionalConstraint>,
    pub(crate) result: BaselineResult,
}

impl BaselineRun {
    /// Sets `scene` up and runs `method` on it.
    pub(crate) fn compute(
        args: &SceneArgs,
        scene: &Scene,
        method: Method,
    ) -> Result<Self, Failure> {
        let base = args.scene.parent().unwrap_or(Path::new("."));
        let t = Instant::now();
        let setup = scene
            .setup(base, ProjectionSettings::one_shot())
            .map_err(|e| bad_input(format!("{}: {e}", args.scene.display())))?;
        let setup_ms = t.elapsed().as_secs_f64() * 1e3;
        let disc = &setup.discretization;
        let g = setup.reference.as_ref();
        let reference = g.eval_many(disc.mesh.vertices());
        let handles = scene.positional_constraints(&setup.handle_vertices);
        let input = BaselineInput {
            mesh: &disc.mesh,
            reference: &reference,
            handles: &handles,
            bounds: &setup.bounds,
            anchor: disc.tree.root as usize,
        };
        let (ipm, clarabel) = (bdh_core::ipm::Ipm::default(), Clarabel::default());
        let solver: &dyn bdh_core::conic::ConicSolver = match args.solver {
            SolverArg::Ipm => &ipm,
            SolverArg::Clarabel => &clarabel,
        };
        let result = baselines::run(method, disc, g, &input, solver, args.mesh_tolerance)
            .map_err(bad_input)?;
        Ok(Self {
            setup_ms,
            reference,
            handles,
            result,
            setup,
        })
    }

    /// `|f(c_i) − f_i|` for each positional constraint.
    pub(crate) fn handle_errors(&self) -> Vec<f64> {
        self.handles
            .iter()
            .map(|h| (self.result.vertices[h.vertex as usize] - h.target).norm())
            .collect()
    }

    /// The verdict of the report in a few words.
    pub(crate) fn verdict(&self) -> String {
        let r = &self.result.report;
        format!(
            "{}, {}, {}",
            self.result.status.name().replace('_', " "),
            if r.locally_injective() {
                "locally injective"
            } else {
                "not locally injective"
            },
            if r.mesh.holds {
                "bounds held"
            } else {
                "bounds missed"
            }
        )
    }
}

/// The method `--method` names.
pub(crate) fn method(arg: MethodArg) -> Method {
    match arg {
        MethodArg::Chen15 => Method::Chen15,
        MethodArg::Lipman12 => Method::Lipman12,
        MethodArg::Aigerman13 => Method::Aigerman13,
        MethodArg::Kovalsky15 => Method::Kovalsky15,
    }
}

/// `bdh project --method`.
pub(crate) fn project(args: &ProjectArgs) -> Result<(), Failure> {
    let total = Instant::now();
    let input_args = &args.input;
    let scene = load_scene(input_args, None)?;
    let base = input_args.scene.parent().unwrap_or(Path::new("."));
    let texture = texture_size(&scene, base)?;
    let method = method(args.choice.method.expect("a method"));
    let run = BaselineRun::compute(input_args, &scene, method)?;
    let (disc, reference, result, setup_ms) = (
        &run.setup.discretization,
        &run.reference,
        &run.result,
        run.setup_ms,
    );
    let bbox = disc.polygon.bounding_box();
    let uv = scene.texture.as_ref().map(|t| t.uv).unwrap_or_default();
    let tc = uv.coordinates(disc.mesh.vertices(), bbox, texture.unwrap_or((1, 1)));
    let write = |path: &Path, comment: &str, vertices: &[bdh_core::Complex64]| {
        bdh_core::obj::write_obj_file(path, comment, vertices, Some(&tc), disc.mesh.triangles())
            .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))
    };
    if let Some(path) = &args.out {
        write(
            path,
            &format!("bdh project --method {}", method.name()),
            &result.vertices,
        )?;
    }
    if let Some(path) = &args.reference_out {
        write(path, "bdh project: reference", reference)?;
    }
    if let Some(path) = &args.source_out {
        write(path, "bdh project: source", disc.mesh.vertices())?;
    }
    let handle_errors = run.handle_errors();
    if let Some(path) = &args.report {
        let report = report_json(&scene.name, result, &handle_errors, setup_ms, total);
        std::fs::write(
            path,
            serde_json::to_string_pretty(&report).expect("serializes"),
        )
        .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))?;
    }
    let r = &result.report;
    println!(
        "{}: method {} ({}), {} iterations in {:.0} ms (setup {setup_ms:.0} ms)",
        if scene.name.is_empty() {
            input_args.scene.display().to_string()
        } else {
            scene.name.clone()
        },
        method.name(),
        result.status.name(),
        result.iterations,
        result.ms
    );
    println!(
        "injectivity: {} flipped triangles, {} interior vertices whose angles do not sum to 2π, boundary turning number {} — {}",
        r.flipped,
        r.bad_angle_vertices,
        r.turning_number,
        if r.locally_injective() {
            "locally injective"
        } else {
            "not locally injective"
        }
    );
    println!("mesh: {}", r.mesh.describe());
    if !handle_errors.is_empty() {
        let worst = handle_errors.iter().copied().fold(0.0, f64::max);
        println!(
            "positional constraints: {} handles, largest error {worst:.3e}",
            handle_errors.len()
        );
    }
    let code = |code| {
        Err(Failure {
            code,
            message: String::new(),
        })
    };
    match result.status {
        BaselineStatus::Infeasible => {
            eprintln!(
                "error: a convex program of {} was infeasible",
                method.name()
            );
            code(3)
        }
        _ if !(r.locally_injective() && r.mesh.holds) => code(1),
        _ => Ok(()),
    }
}

fn report_json(
    name: &str,
    result: &BaselineResult,
    handle_errors: &[f64],
    setup_ms: f64,
    total: Instant,
) -> serde_json::Value {
    let (r, m) = (&result.report, &result.report.mesh);
    serde_json::json!({
        "scene": name,
        "method": result.method.name(),
        "status": result.status.name(),
        "iterations": result.iterations,
        "max_iterations": result.method.max_iterations(),
        "timings_ms": {"setup": setup_ms, "method": result.ms, "total": total.elapsed().as_secs_f64() * 1e3},
        "locally_injective": r.locally_injective(),
        "flipped_triangles": r.flipped,
        "bad_angle_vertices": r.bad_angle_vertices,
        "turning_number": r.turning_number,
        "handle_errors": handle_errors,
        "mesh": {
            "holds": m.holds, "tolerance": m.tolerance, "triangles": m.triangles.count,
            "sigma_min": m.triangles.sigma_min, "sigma_max": m.triangles.sigma_max,
            "k_max": m.triangles.k_max, "failing_triangles": m.failing, "summary": m.describe(),
        },
    })
}
