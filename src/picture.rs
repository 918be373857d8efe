//! The picture of one projection (`bdh render`, and each panel of `bdh compare`): the exported
//! mesh coloured by a distortion quantity of the smooth map at its vertices, the legend with
//! the bound marked, and a caption with the space, the bounds and the certificate's verdict.

use std::path::Path;

use bdh_core::Complex64;
use bdh_core::scene::Scene;
use bdh_render::glam::DVec2;
use bdh_render::{
    Colormap, Distortions, Figure, Legend, MeshData, Offscreen, Quantity, TextureImage, Vertex,
};

use bdh_core::distortion::PlDistortion;

use crate::baseline::BaselineRun;
use crate::project::{Outcome, Run};
use crate::{Failure, bad_input};

/// What `--quantity` may name.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum QuantityArg {
    Tau,
    K,
    Sigma,
    #[value(name = "Sigma")]
    BigSigma,
    None,
}

/// What `--colormap` may name.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ColormapArg {
    Turbo,
    Viridis,
    Jet,
}

/// How a picture looks: the options `render` and `compare` share.
#[derive(clap::Args, Clone)]
pub(crate) struct LookArgs {
    /// The quantity the colormap shows: τ = max(Σ_f, 1/σ_f), k_f, σ_f, Σ_f, or none.
    #[arg(long, value_enum, default_value_t = QuantityArg::Tau)]
    pub(crate) quantity: QuantityArg,
    #[arg(long, value_enum, default_value_t = ColormapArg::Turbo)]
    pub(crate) colormap: ColormapArg,
    /// Multiply by the scene's texture image (by its uv convention), or a checkerboard when
    /// the scene has none.
    #[arg(long)]
    pub(crate) texture: bool,
    /// The picture's size in pixels, WIDTHxHEIGHT (a panel's, for `compare`).
    #[arg(long, default_value = "960x540", value_parser = parse_size)]
    pub(crate) size: (u32, u32),
    /// Draw the mesh's edges.
    #[arg(long)]
    pub(crate) edges: bool,
    /// Draw the cage (the targets of a cage reference, else the cage itself).
    #[arg(long)]
    pub(crate) cage: bool,
    /// Draw the positional constraints: each target and where the map took its source.
    #[arg(long)]
    pub(crate) handles: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WIDTHxHEIGHT such as 960x540, got {s:?}");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!("{w}x{h}: each side must be 16 to 8192 pixels"));
    }
    Ok((w, h))
}

/// `(f_z, f_z̄)` of the result (the reference for `none`) at the exported mesh's vertices.
pub(crate) fn vertex_derivatives(
    run: &Run,
    out: &Outcome,
) -> Vec<bdh_core::harmonic_map::Wirtinger> {
    let disc = &run.setup.discretization;
    match run.projection.as_ref().and_then(|p| p.result.as_ref()) {
        Some(r) => {
            let mut d = disc.vertex_derivatives(&r.map);
            let n = disc.mesh.vertices().len();
            d.extend(r.map.derivatives_many(&out.exported.source[n..]));
            d
        }
        None => run.reference_derivatives.clone(),
    }
}

/// The certificate's verdict in a few words.
pub(crate) fn verdict(run: &Run, out: &Outcome) -> String {
    let c = &out.certificate;
    let proved = c
        .proof
        .as_ref()
        .map(|p| p.status == bdh_core::proof::ProofStatus::Proved);
    let mesh = if out.exported.certificate.holds {
        "mesh holds"
    } else {
        "mesh misses"
    };
    match (&c.worst, proved) {
        (Some(w), _) => format!(
            "bounds violated ({} {:.3} against {:.3}), {mesh}",
            w.quantity.replace('_', " "),
            w.value,
            w.bound
        ),
        (None, Some(true)) => format!("certified: bounds proved on the boundary, {mesh}"),
        (None, Some(false)) => format!("bounds hold at the samples, proof open, {mesh}"),
        (None, None) if run.projection.is_none() => format!("reference within the bounds, {mesh}"),
        (None, None) => format!("bounds hold at the samples, {mesh}"),
    }
}

/// A map to draw: the deformed mesh with the values it is coloured by, and the words of its
/// caption.
pub(crate) struct Shot<'a> {
    pub(crate) name: &'a str,
    /// The space or method.
    pub(crate) label: &'a str,
    pub(crate) verdict: String,
    pub(crate) bounds: &'a bdh_core::distortion::Bounds,
    pub(crate) cage: &'a [Complex64],
    pub(crate) handle_vertices: &'a [u32],
    pub(crate) deformed: &'a [Complex64],
    pub(crate) tc: &'a [[f64; 2]],
    pub(crate) triangles: &'a [[u32; 3]],
    /// τ, k, σ, Σ per vertex (a smooth map), or per triangle (flat colours of a mesh map).
    pub(crate) distortions: Distortions,
    pub(crate) per_triangle: bool,
}

/// Renders the picture of `run` with `look`; RGBA8 rows top to bottom.
pub(crate) fn render(
    gpu: &mut Offscreen,
    scene: &Scene,
    image: Option<&TextureImage>,
    run: &Run,
    out: &Outcome,
    look: &LookArgs,
) -> Result<Vec<u8>, Failure> {
    let e = &out.exported;
    let shot = Shot {
        name: &run.name,
        label: run.space.name(),
        verdict: verdict(run, out),
        bounds: &run.setup.bounds,
        cage: run.setup.discretization.cage.vertices(),
        handle_vertices: &run.setup.handle_vertices,
        deformed: &e.deformed,
        tc: &out.tc,
        triangles: &e.triangles,
        distortions: Distortions::of(&vertex_derivatives(run, out)),
        per_triangle: false,
    };
    draw(gpu, scene, image, &shot, look)
}

/// Renders a baseline's mesh map, flat-coloured per triangle, with `look`.
pub(crate) fn render_baseline(
    gpu: &mut Offscreen,
    scene: &Scene,
    image: Option<&TextureImage>,
    run: &BaselineRun,
    texture: Option<(u32, u32)>,
    look: &LookArgs,
) -> Result<Vec<u8>, Failure> {
    let disc = &run.setup.discretization;
    let bbox = disc.polygon.bounding_box();
    let uv = scene.texture.as_ref().map(|t| t.uv).unwrap_or_default();
    let tc = uv.coordinates(disc.mesh.vertices(), bbox, texture.unwrap_or((1, 1)));
    let triangles = disc.mesh.triangles();
    let pl = PlDistortion::new(disc.mesh.vertices(), &run.result.vertices, triangles);
    let shot = Shot {
        name: &scene.name,
        label: run.result.method.name(),
        verdict: run.verdict(),
        bounds: &run.setup.bounds,
        cage: disc.cage.vertices(),
        handle_vertices: &run.setup.handle_vertices,
        deformed: &run.result.vertices,
        tc: &tc,
        triangles,
        distortions: Distortions::of(&pl.triangles),
        per_triangle: true,
    };
    draw(gpu, scene, image, &shot, look)
}

/// The mesh of `shot` as the pipeline draws it: shared vertices, or three of its own per
/// triangle for flat colours.
fn mesh_data(shot: &Shot<'_>, values: &[f32]) -> MeshData {
    let vertex = |i: usize, v: Option<&f32>| Vertex {
        position: [shot.deformed[i].re as f32, shot.deformed[i].im as f32],
        uv: [shot.tc[i][0] as f32, shot.tc[i][1] as f32],
        value: v.map_or(0.0, |&v| if v.is_finite() { v } else { 1e3 }),
    };
    let (vertices, indices) = if shot.per_triangle {
        let vertices = shot
            .triangles
            .iter()
            .enumerate()
            .flat_map(|(j, t)| t.map(|i| vertex(i as usize, values.get(j))))
            .collect();
        (vertices, (0..3 * shot.triangles.len() as u32).collect())
    } else {
        let vertices = (0..shot.deformed.len())
            .map(|i| vertex(i, values.get(i)))
            .collect();
        (vertices, shot.triangles.iter().flatten().copied().collect())
    };
    MeshData {
        vertices,
        indices,
        edges: vec![],
        version: 1,
    }
}

/// Renders `shot` with `look`; RGBA8 rows top to bottom.
pub(crate) fn draw(
    gpu: &mut Offscreen,
    scene: &Scene,
    image: Option<&TextureImage>,
    shot: &Shot<'_>,
    look: &LookArgs,
) -> Result<Vec<u8>, Failure> {
    let bounds = shot.bounds;
    let quantity = match look.quantity {
        QuantityArg::Tau => Some(Quantity::Tau),
        QuantityArg::K => Some(Quantity::K),
        QuantityArg::Sigma => Some(Quantity::Sigma),
        QuantityArg::BigSigma => Some(Quantity::BigSigma),
        QuantityArg::None => None,
    };
    let colormap = match look.colormap {
        ColormapArg::Turbo => Colormap::Turbo,
        ColormapArg::Viridis => Colormap::Viridis,
        ColormapArg::Jet => Colormap::Jet,
    };
    let values = quantity.map_or(&[][..], |q| q.values(&shot.distortions));
    let mesh = mesh_data(shot, values);
    let texture = match (look.texture, image) {
        (false, _) => bdh_render::TextureMode::None,
        (true, None) => bdh_render::TextureMode::Checkerboard,
        (true, Some(_)) => bdh_render::TextureMode::Image,
    };
    let cage: Vec<DVec2> = match scene.reference.cage_targets() {
        Some(t) => t.iter().map(|&p| DVec2::from(p)).collect(),
        None => shot.cage.iter().map(|z| DVec2::new(z.re, z.im)).collect(),
    };
    let handles: Vec<bdh_render::Handle> = scene
        .handles
        .iter()
        .zip(shot.handle_vertices)
        .map(|(h, &v)| {
            let r: Complex64 = shot.deformed[v as usize];
            bdh_render::Handle {
                target: DVec2::from(h.target),
                reached: DVec2::new(r.re, r.im),
            }
        })
        .collect();
    let caption = format!(
        "{} · {} · σ {} Σ {} k {} · {}",
        shot.name, shot.label, bounds.sigma, bounds.big_sigma, bounds.k, shot.verdict
    );
    let figure = Figure {
        size: look.size,
        mesh: &mesh,
        triangles: shot.triangles,
        colormap: quantity.map(|_| colormap),
        texture,
        image,
        legend: quantity.map(|q| Legend {
            label: q.label().to_owned(),
            range: q.range(bounds),
            bound: Some(q.bound(bounds)),
        }),
        caption,
        edges: look.edges,
        cage: look.cage.then_some(&cage[..]),
        handles: if look.handles { &handles } else { &[] },
    };
    let (pixels, _) = figure.render(gpu).map_err(render_failure)?;
    Ok(pixels)
}

/// The scene's texture image when `look` asks for it (read once, for every picture of a run);
/// `None` without one, when the checkerboard stands in.
pub(crate) fn texture_image(
    scene: &Scene,
    base: &Path,
    look: &LookArgs,
) -> Result<Option<TextureImage>, Failure> {
    let (Some(t), true) = (&scene.texture, look.texture) else {
        return Ok(None);
    };
    let path = t.path(base);
    let rgba = image::open(&path)
        .map_err(|e| bad_input(format!("texture: cannot read {}: {e}", path.display())))?
        .to_rgba8();
    Ok(Some(TextureImage {
        width: rgba.width(),
        height: rgba.height(),
        rgba: rgba.into_raw(),
        version: 1,
    }))
}

/// Exit 5: nothing could be drawn (no adapter, no device, a picture too large or too small).
pub(crate) fn render_failure(e: bdh_render::RenderError) -> Failure {
    Failure {
        code: 5,
        message: e.to_string(),
    }
}

/// The offscreen renderer, or exit 5 naming why there is none.
pub(crate) fn offscreen() -> Result<Offscreen, Failure> {
    Offscreen::new().map_err(render_failure)
}

/// Writes RGBA8 `pixels` of `size` as PNG.
pub(crate) fn save_png(path: &Path, pixels: &[u8], (w, h): (u32, u32)) -> Result<(), Failure> {
    image::save_buffer(path, pixels, w, h, image::ColorType::Rgba8)
        .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))
}
