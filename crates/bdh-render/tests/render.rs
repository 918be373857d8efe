//! The renderer without a window: every WGSL file validated with naga, the mesh pipeline drawn
//! offscreen and its pixels checked against the colormap, and a figure's strips and overlays.

use bdh_render::glam::{DVec2, Vec2};
use bdh_render::{
    Colormap, Figure, Legend, MeshData, Offscreen, RenderError, TextureImage, TextureMode, Vertex,
    View, colormap, colormap_rgb8, figure,
};

#[test]
fn every_shader_validates() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let src = std::fs::read_to_string(&path).unwrap();
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::all(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
            count += 1;
        }
    }
    assert!(count >= 1);
}

/// A quad over [0, 1]² whose value and uv are x.
fn quad() -> MeshData {
    let v = |x: f32, y: f32| Vertex {
        position: [x, y],
        uv: [x, y],
        value: x,
    };
    MeshData {
        vertices: vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)],
        indices: vec![0, 1, 2, 0, 2, 3],
        edges: vec![],
        version: 1,
    }
}

/// World [0,1]² to clip [-1,1]², turbo over [0, 1], no texture.
fn unit_view() -> View {
    View {
        scale: Vec2::new(2.0, 2.0),
        offset: Vec2::new(-1.0, -1.0),
        range: Vec2::new(0.0, 1.0),
        colormap: Colormap::Turbo as u32,
        texture: TextureMode::None as u32,
    }
}

fn offscreen() -> Offscreen {
    Offscreen::new().expect("a wgpu adapter (llvmpipe/lavapipe on CPU-only machines)")
}

#[test]
fn offscreen_render_matches_the_colormap() {
    let mut gpu = offscreen();
    let (w, h) = (256u32, 64u32);
    let view = unit_view();
    let pixel = |data: &[u8], px: u32| {
        let i = ((h / 2) * w * 4 + px * 4) as usize;
        [data[i], data[i + 1], data[i + 2]].map(|c| c as f32 / 255.0)
    };
    let mesh = quad();
    let data = gpu.render(&mesh, view, None, (w, h), [0.0; 4]).unwrap();
    assert_eq!(data.len(), (4 * w * h) as usize);
    for px in [8u32, 64, 128, 200, 250] {
        let got = pixel(&data, px);
        // Pixel centers: x = (px + 0.5) / w is the interpolated value.
        let want = colormap(Colormap::Turbo, (px as f32 + 0.5) / w as f32);
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() < 3.0 / 255.0,
                "pixel {px}: {got:?} vs {want:?}"
            );
        }
    }
    // A loaded image multiplies the colormap: a uniform sRGB (255, 128, 0) image.
    let image = TextureImage {
        width: 2,
        height: 2,
        rgba: [255u8, 128, 0, 255].repeat(4),
        version: 7,
    };
    let textured = View {
        texture: TextureMode::Image as u32,
        colormap: Colormap::Jet as u32,
        ..view
    };
    let data = gpu
        .render(&mesh, textured, Some(&image), (w, h), [0.0; 4])
        .unwrap();
    let srgb_half = ((128.0f32 / 255.0 + 0.055) / 1.055).powf(2.4);
    for px in [40u32, 128, 220] {
        let got = pixel(&data, px);
        let c = colormap(Colormap::Jet, (px as f32 + 0.5) / w as f32);
        let want = [c[0], c[1] * srgb_half, 0.0];
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() < 4.0 / 255.0,
                "textured pixel {px}: {got:?} vs {want:?}"
            );
        }
    }
    // No colormap: light grey.
    let plain = View {
        colormap: bdh_render::view::PLAIN,
        ..view
    };
    let data = gpu.render(&mesh, plain, None, (w, h), [0.0; 4]).unwrap();
    assert!(
        pixel(&data, 100)
            .iter()
            .all(|&c| (c - 0.85).abs() < 2.0 / 255.0)
    );
}

/// A figure of the quad: the caption strip holds dark text on white, the mesh fills the middle
/// as fitted (its pixels follow the colormap from left to right), the legend's bar is the
/// colormap column by column with the bound's mark, and the cage is drawn in its colour.
#[test]
fn a_figure_has_its_strips_mesh_and_legend() {
    let mut gpu = offscreen();
    let mesh = quad();
    let (w, h) = (320u32, 240u32);
    let cage = [
        DVec2::new(-0.1, -0.1),
        DVec2::new(1.1, -0.1),
        DVec2::new(1.1, 1.1),
        DVec2::new(-0.1, 1.1),
    ];
    let fig = Figure {
        size: (w, h),
        mesh: &mesh,
        triangles: &[[0, 1, 2], [0, 2, 3]],
        colormap: Some(Colormap::Jet),
        texture: TextureMode::None,
        image: None,
        legend: Some(Legend {
            label: "k_f".into(),
            range: [0.0, 1.0],
            bound: Some((0.5, "k = 0.5".into())),
        }),
        caption: "H · σ 0.2 Σ 5 k 0.5 · certified".into(),
        edges: false,
        cage: Some(&cage),
        handles: &[],
    };
    let (pixels, place) = fig.render(&mut gpu).unwrap();
    assert_eq!(pixels.len(), (4 * w * h) as usize);
    let at = |x: u32, y: u32| {
        let i = 4 * (y * w + x) as usize;
        [pixels[i], pixels[i + 1], pixels[i + 2]]
    };
    let dark = (0..w)
        .flat_map(|x| (0..figure::CAPTION_HEIGHT).map(move |y| (x, y)))
        .filter(|&(x, y)| at(x, y).iter().all(|&c| c < 100))
        .count();
    assert!(dark > 50, "caption text: {dark} dark pixels");
    // The mesh: value x at world x; pixels inside the quad follow the colormap.
    let (vw, vh) = place.viewport;
    let m = place.view.world_to_pixel(DVec2::new(vw as f64, vh as f64));
    for x in [0.2, 0.45, 0.8] {
        let p = m.transform_point2(DVec2::new(x, 0.5));
        let got = at(p.x as u32, p.y as u32 + place.top);
        let want = colormap_rgb8(Colormap::Jet, x as f32);
        assert!(
            got.iter().zip(want).all(|(&g, w)| g.abs_diff(w) <= 6),
            "mesh at x = {x}: {got:?} vs {want:?}"
        );
    }
    // The cage's stroke: its colour along the left side.
    let c = m.transform_point2(DVec2::new(-0.1, 0.5));
    let blue = (c.x as i64 - 1..=c.x as i64 + 1)
        .map(|x| at(x as u32, c.y as u32 + place.top))
        .any(|p| p[2] > 150 && p[0] < 120);
    assert!(blue, "the cage is drawn");
    // The legend's bar: the colormap at each column's centre.
    let top = h - figure::LEGEND_HEIGHT + figure::LEGEND_BAR.start + 4;
    let (x0, x1) = (figure::LEGEND_MARGIN, w - figure::LEGEND_MARGIN);
    let mark = x0 + ((x1 - x0) as f32 * 0.5).round() as u32;
    for x in (x0..x1).step_by(7).filter(|x| x.abs_diff(mark) > 1) {
        let t = (x - x0) as f32 / (x1 - x0) as f32 + 0.5 / (x1 - x0) as f32;
        assert_eq!(
            at(x, top),
            colormap_rgb8(Colormap::Jet, t),
            "legend column {x}"
        );
    }
    assert_eq!(at(mark, top), [0, 0, 0], "the bound's mark");
}

/// Each offscreen picture draws the mesh it is given, even one with the version of the last.
#[test]
fn consecutive_renders_draw_their_own_meshes() {
    let mut gpu = offscreen();
    let view = unit_view();
    let first = quad();
    let mut second = quad();
    for v in &mut second.vertices {
        v.position = [v.position[0] * 0.5, v.position[1]];
    }
    let a = gpu.render(&first, view, None, (64, 16), [0.0; 4]).unwrap();
    let b = gpu.render(&second, view, None, (64, 16), [0.0; 4]).unwrap();
    let right = |p: &[u8]| p[4 * (8 * 64 + 60)];
    assert!(right(&a) > 0, "the first quad covers the right edge");
    assert_eq!(right(&b), 0, "the second, half as wide, does not");
}

#[test]
fn a_figure_too_small_for_its_strips_is_an_error() {
    let mut gpu = offscreen();
    let mesh = quad();
    let fig = Figure {
        size: (200, 90),
        mesh: &mesh,
        triangles: &[],
        colormap: Some(Colormap::Turbo),
        texture: TextureMode::None,
        image: None,
        legend: Some(Legend {
            label: "k_f".into(),
            range: [0.0, 1.0],
            bound: None,
        }),
        caption: String::new(),
        edges: true,
        cage: None,
        handles: &[],
    };
    let e = fig.render(&mut gpu).unwrap_err();
    assert!(matches!(e, RenderError::TooSmall { .. }), "{e}");
    assert!(e.to_string().contains("at least 16 × 108"), "{e}");
}
