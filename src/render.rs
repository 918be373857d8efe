//! `bdh render`: a scene projected through one space, drawn offscreen (wgpu, on a GPU or
//! llvmpipe) to a PNG with its legend and caption. Exit 0 when the picture is written (the
//! caption and stdout carry the certificate's verdict), 2 bad input, 3 no solution, 5 nothing
//! could be drawn.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::baseline::BaselineRun;
use crate::picture::{self, LookArgs};
use crate::project::{self, Outcome, Run};
use crate::{Choice, Failure, SceneArgs};

#[derive(clap::Args)]
pub(crate) struct RenderArgs {
    #[command(flatten)]
    input: SceneArgs,
    /// A baseline is drawn flat-coloured per triangle.
    #[command(flatten)]
    choice: Choice,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    look: LookArgs,
}

/// `bdh render`.
pub(crate) fn render(args: &RenderArgs) -> Result<(), Failure> {
    let scene = project::load_scene(&args.input, args.choice.space)?;
    let base = args.input.scene.parent().unwrap_or(Path::new("."));
    let texture = project::texture_size(&scene, base)?;
    // The adapter first: no projection is wasted on a machine that cannot draw.
    let mut gpu = picture::offscreen()?;
    let image = picture::texture_image(&scene, base, &args.look)?;
    let t;
    let (pixels, what, verdict) = match args.choice.method {
        Some(method) => {
            let run = BaselineRun::compute(&args.input, &scene, crate::baseline::method(method))?;
            t = Instant::now();
            let pixels = picture::render_baseline(
                &mut gpu,
                &scene,
                image.as_ref(),
                &run,
                texture,
                &args.look,
            )?;
            let what = format!(
                "{} triangles, method {}",
                run.result.report.mesh.triangles.count,
                run.result.method.name()
            );
            (pixels, what, run.verdict())
        }
        None => {
            let run = Run::compute(&args.input, &scene)?;
            let out = Outcome::of(&args.input, &scene, &run, texture)?;
            t = Instant::now();
            let pixels = picture::render(&mut gpu, &scene, image.as_ref(), &run, &out, &args.look)?;
            let what = format!(
                "{} triangles, space {}",
                out.exported.triangles.len(),
                run.space.name()
            );
            (pixels, what, picture::verdict(&run, &out))
        }
    };
    let render_ms = t.elapsed().as_secs_f64() * 1e3;
    picture::save_png(&args.out, &pixels, args.look.size)?;
    println!(
        "{}: {} × {} pixels, {what}, drawn in {render_ms:.0} ms on {}; {verdict}",
        args.out.display(),
        args.look.size.0,
        args.look.size.1,
        gpu.adapter,
    );
    Ok(())
}
