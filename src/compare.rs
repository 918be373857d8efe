//! `bdh compare`: one scene projected through none, H, Lν and Lψ with the same bounds, a picture
//! of each (and all four side by side), and the table a figure's caption needs, as
//! `compare.md` and `compare.json`: per space the smooth map's and the exported mesh's σ_min,
//! Σ_max and k_max, flipped triangles, the winding number of f_z along the boundary, the
//! handles' largest error and the time per stage. Exit 0 when everything is written.

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};
use std::time::Instant;

use bdh_core::Complex64;
use bdh_core::scene::Scene;
use bdh_core::spaces::Space;

use bdh_core::baselines::{self, Method};

use crate::baseline::BaselineRun;
use crate::picture::{self, LookArgs};
use crate::project::{self, Outcome, Run};
use crate::{Failure, SceneArgs, bad_input};

#[derive(clap::Args)]
pub(crate) struct CompareArgs {
    #[command(flatten)]
    input: SceneArgs,
    /// The folder to write the pictures and tables into (made if missing).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    look: LookArgs,
    /// Also run the methods the paper compares against (chen15, lipman12, aigerman13,
    /// kovalsky15): a picture and a row each.
    #[arg(long)]
    baselines: bool,
}

/// The spaces compared, in their order in the table and the side-by-side picture.
const SPACES: [Space; 4] = [Space::None, Space::H, Space::Lnu, Space::Lpsi];

/// `bdh compare`.
pub(crate) fn compare(args: &CompareArgs) -> Result<(), Failure> {
    let base = args.input.scene.parent().unwrap_or(Path::new("."));
    let mut scene = project::load_scene(&args.input, None)?;
    let texture = project::texture_size(&scene, base)?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| bad_input(format!("cannot make {}: {e}", args.out.display())))?;
    let mut gpu = picture::offscreen()?;
    let image = picture::texture_image(&scene, base, &args.look)?;
    let (w, h) = args.look.size;
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    for space in SPACES {
        scene.space = space;
        let start = Instant::now();
        let run = Run::compute(&args.input, &scene)?;
        let out = Outcome::of(&args.input, &scene, &run, texture)?;
        let total_ms = start.elapsed().as_secs_f64() * 1e3;
        let pixels = picture::render(&mut gpu, &scene, image.as_ref(), &run, &out, &args.look)?;
        let file = format!("{}.png", space_file(space));
        picture::save_png(&args.out.join(&file), &pixels, (w, h))?;
        panels.push(pixels);
        rows.push(row_json(&scene, &run, &out, &file, total_ms));
    }
    if args.baselines {
        for method in [
            Method::Chen15,
            Method::Lipman12,
            Method::Aigerman13,
            Method::Kovalsky15,
        ] {
            let start = Instant::now();
            let run = BaselineRun::compute(&args.input, &scene, method)?;
            let total_ms = start.elapsed().as_secs_f64() * 1e3;
            let pixels = picture::render_baseline(
                &mut gpu,
                &scene,
                image.as_ref(),
                &run,
                texture,
                &args.look,
            )?;
            let file = format!("{}.png", method.name());
            picture::save_png(&args.out.join(&file), &pixels, (w, h))?;
            panels.push(pixels);
            rows.push(baseline_row(&run, &file, total_ms));
        }
    }
    // Four panels a row.
    let columns = panels.len().min(4);
    let lines = panels.len().div_ceil(columns);
    let stride = 4 * w as usize;
    let mut grid = vec![255u8; stride * columns * h as usize * lines];
    for (k, pixels) in panels.iter().enumerate() {
        let (line, column) = (k / columns, k % columns);
        for y in 0..h as usize {
            let at = ((line * h as usize + y) * columns + column) * stride;
            grid[at..at + stride].copy_from_slice(&pixels[y * stride..(y + 1) * stride]);
        }
    }
    picture::save_png(
        &args.out.join("compare.png"),
        &grid,
        (w * columns as u32, h * lines as u32),
    )?;
    let b = &scene.bounds;
    let json = serde_json::json!({
        "scene": args.input.scene.display().to_string(),
        "bounds": {"sigma_min": b.sigma_min, "sigma_max": b.sigma_max, "k": b.k},
        "rows": rows,
    });
    let write = |name: &str, text: String| {
        let path = args.out.join(name);
        std::fs::write(&path, text)
            .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))
    };
    write(
        "compare.json",
        serde_json::to_string_pretty(&json).expect("rows serialize"),
    )?;
    let md = markdown(&args.input.scene, &json);
    write("compare.md", md.clone())?;
    print!("{md}");
    println!(
        "wrote {} (none.png, h.png, lnu.png, lpsi.png, compare.png, compare.md, compare.json)",
        args.out.display()
    );
    Ok(())
}

fn space_file(space: Space) -> &'static str {
    match space {
        Space::None => "none",
        Space::H => "h",
        Space::Lnu => "lnu",
        Space::Lpsi => "lpsi",
    }
}

/// One space's row: the same figures `bdh project --report` gives for that space.
fn row_json(
    scene: &Scene,
    run: &Run,
    out: &Outcome,
    png: &str,
    total_ms: f64,
) -> serde_json::Value {
    let (c, m) = (&out.certificate, &out.exported.certificate);
    let projection = run.projection.as_ref();
    let t = projection.map(|p| p.timings).unwrap_or_default();
    let handle_errors: Vec<f64> = match projection {
        Some(p) => p.diagnostics.handle_errors.clone(),
        None => scene
            .handles
            .iter()
            .map(|h| {
                let g = run
                    .setup
                    .reference
                    .eval(Complex64::new(h.source[0], h.source[1]));
                (g - Complex64::new(h.target[0], h.target[1])).norm()
            })
            .collect(),
    };
    let proved = c.proof.as_ref().map(|p| p.status.name());
    serde_json::json!({
        "space": run.space.name(),
        "method": serde_json::Value::Null,
        "turning_number": baselines::turning_number(
            run.setup.discretization.mesh.boundary(),
            &out.exported.deformed,
        ),
        "png": png,
        "status": out.status,
        "verdict": picture::verdict(run, out),
        "bounds_hold": c.bounds_hold,
        "proof": proved,
        "smooth": {"sigma_min": c.sigma_min, "sigma_max": c.sigma_max, "k_max": c.k_max},
        "mesh": {
            "sigma_min": m.triangles.sigma_min, "sigma_max": m.triangles.sigma_max,
            "k_max": m.triangles.k_max, "flipped": m.flipped, "holds": m.holds,
            "triangles": m.triangles.count,
        },
        "winding_fz_boundary": boundary_winding(run),
        "handle_error_max": handle_errors.iter().copied().reduce(f64::max),
        "iterations": projection.map_or(0, |p| p.iterations()),
        "timings_ms": {
            "setup": run.setup_ms,
            "reference_certificate": run.reference_cert_ms,
            "reference": t.reference,
            "solve": t.solve,
            "integrate": t.integrate,
            "certificate": t.certificate,
            "projection": t.total,
            "total": total_ms,
        },
    })
}

/// A baseline's row: its mesh map's figures where a space's row has the smooth map's too.
fn baseline_row(run: &BaselineRun, png: &str, total_ms: f64) -> serde_json::Value {
    let (r, m) = (&run.result, &run.result.report.mesh);
    serde_json::json!({
        "space": serde_json::Value::Null,
        "method": r.method.name(),
        "png": png,
        "status": r.status.name(),
        "verdict": run.verdict(),
        "bounds_hold": m.holds,
        "proof": serde_json::Value::Null,
        "smooth": serde_json::Value::Null,
        "mesh": {
            "sigma_min": m.triangles.sigma_min, "sigma_max": m.triangles.sigma_max,
            "k_max": m.triangles.k_max, "flipped": m.flipped, "holds": m.holds,
            "triangles": m.triangles.count,
        },
        "locally_injective": r.report.locally_injective(),
        "bad_angle_vertices": r.report.bad_angle_vertices,
        "turning_number": r.report.turning_number,
        "winding_fz_boundary": serde_json::Value::Null,
        "handle_error_max": run.handle_errors().into_iter().reduce(f64::max),
        "iterations": r.iterations,
        "timings_ms": {"setup": run.setup_ms, "method": r.ms, "total": total_ms},
    })
}

/// The number of turns of `f_z` along the boundary, counterclockwise over the certificate's
/// dense samples in arc-length order (the number of zeros of `f_z` inside where `f_z` is
/// holomorphic); `None` where `f_z` vanishes at a sample.
fn boundary_winding(run: &Run) -> Option<i64> {
    let disc = &run.setup.discretization;
    let mut order: Vec<usize> = (0..disc.dense.len()).collect();
    order.sort_by(|&a, &b| disc.dense_arclength[a].total_cmp(&disc.dense_arclength[b]));
    let points: Vec<Complex64> = order.iter().map(|&i| disc.dense[i]).collect();
    let derivatives = match run.projection.as_ref().and_then(|p| p.result.as_ref()) {
        Some(r) => r.map.derivatives_many(&points),
        None => run.setup.reference.derivatives_many(&points),
    };
    let fz: Vec<Complex64> = derivatives.iter().map(|w| w.fz).collect();
    if fz.iter().any(|z| !(z.norm() > 0.0 && z.is_finite())) {
        return None;
    }
    let n = fz.len();
    let turns: f64 = (0..n).map(|i| (fz[(i + 1) % n] / fz[i]).arg()).sum::<f64>() / TAU;
    Some(turns.round() as i64)
}

/// The table of `compare.md`.
fn markdown(scene: &Path, json: &serde_json::Value) -> String {
    let b = &json["bounds"];
    let mut s = format!(
        "# {}\n\nBounds σ ≥ {}, Σ ≤ {}, k ≤ {}. Smooth: the map at the dense boundary samples and \
         the mesh vertices; mesh: the exported triangles' affine maps.\n\n",
        scene.display(),
        b["sigma_min"],
        b["sigma_max"],
        b["k"]
    );
    s.push_str(
        "| space or method | verdict | σ_min | Σ_max | k_max | mesh σ_min | mesh Σ_max | mesh k_max | \
         flipped | boundary turning | winding of f_z | handle error | iterations | setup ms | solve ms | certificate ms | total ms |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let num = |v: &serde_json::Value| v.as_f64().map_or("–".to_owned(), |x| format!("{x:.4}"));
    let ms = |v: &serde_json::Value| v.as_f64().map_or("–".to_owned(), |x| format!("{x:.0}"));
    for r in json["rows"].as_array().into_iter().flatten() {
        let t = &r["timings_ms"];
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r["space"].as_str().or(r["method"].as_str()).unwrap_or(""),
            r["verdict"].as_str().unwrap_or(""),
            num(&r["smooth"]["sigma_min"]),
            num(&r["smooth"]["sigma_max"]),
            num(&r["smooth"]["k_max"]),
            num(&r["mesh"]["sigma_min"]),
            num(&r["mesh"]["sigma_max"]),
            num(&r["mesh"]["k_max"]),
            r["mesh"]["flipped"],
            r["turning_number"],
            r["winding_fz_boundary"]
                .as_i64()
                .map_or("–".to_owned(), |w| w.to_string()),
            r["handle_error_max"]
                .as_f64()
                .map_or("–".to_owned(), |x| format!("{x:.2e}")),
            r["iterations"],
            ms(&t["setup"]),
            ms(t.get("solve").unwrap_or(&t["method"])),
            ms(&t["certificate"]),
            ms(&t["total"]),
        ));
    }
    s
}
