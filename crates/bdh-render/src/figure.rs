//! A picture of a deformed mesh for a paper or a report: a caption strip on top, the mesh drawn
//! by the GPU pipeline and fitted to the middle, optional mesh edges, cage and handles drawn
//! over it (tiny-skia), and a legend strip at the bottom with the colormap, its range and the
//! bound marked. Text is set in the Hack typeface that egui ships (ab_glyph).

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use glam::{DVec2, Vec2};
use tiny_skia::{Paint, PathBuilder, Pixmap, PixmapPaint, Stroke, Transform};

use crate::colormap::{Colormap, colormap_rgb8};
use crate::offscreen::{Offscreen, RenderError};
use crate::pipeline::{MeshData, TextureImage};
use crate::view::{TextureMode, ViewTransform};

/// Height of the caption strip in pixels.
pub const CAPTION_HEIGHT: u32 = 28;
/// Height of the legend strip in pixels.
pub const LEGEND_HEIGHT: u32 = 64;
/// Horizontal margin of the legend's colour bar in pixels.
pub const LEGEND_MARGIN: u32 = 16;
/// The colour bar's rows within the legend strip.
pub const LEGEND_BAR: std::ops::Range<u32> = 6..22;
/// The smallest mesh viewport a figure accepts, in pixels a side.
pub const MIN_VIEWPORT: u32 = 16;

/// The legend: the colormap over `range`, with the bound marked.
#[derive(Debug, Clone, PartialEq)]
pub struct Legend {
    pub label: String,
    pub range: [f32; 2],
    pub bound: Option<(f32, String)>,
}

/// A positional constraint: where it should go and where the map took its source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Handle {
    pub target: DVec2,
    pub reached: DVec2,
}

/// Everything a figure shows. `mesh` holds the deformed positions, the texture coordinates and
/// the coloured value per vertex.
pub struct Figure<'a> {
    /// The whole picture, strips included.
    pub size: (u32, u32),
    pub mesh: &'a MeshData,
    pub triangles: &'a [[u32; 3]],
    /// `None` draws the mesh plain light grey (times the texture, if any).
    pub colormap: Option<Colormap>,
    pub texture: TextureMode,
    pub image: Option<&'a TextureImage>,
    pub legend: Option<Legend>,
    pub caption: String,
    pub edges: bool,
    pub cage: Option<&'a [DVec2]>,
    pub handles: &'a [Handle],
}

/// Where the mesh went in a figure: its viewport's rows and the view transform within it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub top: u32,
    pub viewport: (u32, u32),
    pub view: ViewTransform,
}

impl Figure<'_> {
    /// The viewport between the strips and the transform that fits the mesh, cage and handles
    /// into it.
    pub fn placement(&self) -> Result<Placement, RenderError> {
        let (w, h) = self.size;
        let strips = CAPTION_HEIGHT
            + if self.legend.is_some() {
                LEGEND_HEIGHT
            } else {
                0
            };
        if w < MIN_VIEWPORT || h < strips + MIN_VIEWPORT {
            return Err(RenderError::TooSmall {
                width: w,
                height: h,
                min_width: MIN_VIEWPORT,
                min_height: strips + MIN_VIEWPORT,
            });
        }
        let viewport = (w, h - strips);
        let points = self
            .mesh
            .vertices
            .iter()
            .map(|v| DVec2::new(v.position[0] as f64, v.position[1] as f64))
            .chain(self.cage.into_iter().flatten().copied())
            .chain(self.handles.iter().flat_map(|h| [h.target, h.reached]))
            .filter(|p| p.is_finite());
        let (lo, hi) = points.fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
        let view = if lo.x <= hi.x {
            ViewTransform::fit(lo, hi, DVec2::new(w as f64, viewport.1 as f64), 0.92)
        } else {
            ViewTransform::default()
        };
        Ok(Placement {
            top: CAPTION_HEIGHT,
            viewport,
            view,
        })
    }

    /// Renders the figure: RGBA8 pixels, rows top to bottom, with its placement.
    pub fn render(&self, gpu: &mut Offscreen) -> Result<(Vec<u8>, Placement), RenderError> {
        let place = self.placement()?;
        let (w, h) = self.size;
        let (vw, vh) = place.viewport;
        let range = self.legend.as_ref().map_or([0.0, 1.0], |l| l.range);
        let mut uniform = place.view.uniform(
            Vec2::new(vw as f32, vh as f32),
            range,
            self.colormap.unwrap_or(Colormap::Turbo),
            self.texture,
        );
        if self.colormap.is_none() {
            uniform.colormap = crate::view::PLAIN;
        }
        let mesh_pixels = gpu.render(self.mesh, uniform, self.image, (vw, vh), WHITE)?;
        let mut canvas = Pixmap::new(w, h).ok_or(RenderError::TooLarge {
            width: w,
            height: h,
            max: u32::MAX,
        })?;
        canvas.fill(tiny_skia::Color::WHITE);
        let mesh_pixmap = Pixmap::from_vec(
            mesh_pixels,
            tiny_skia::IntSize::from_wh(vw, vh).expect("a positive size"),
        )
        .expect("opaque RGBA of the viewport's size");
        canvas.draw_pixmap(
            0,
            place.top as i32,
            mesh_pixmap.as_ref(),
            &PixmapPaint::default(),
            Transform::identity(),
            None,
        );
        self.draw_overlays(&mut canvas, &place);
        let mut pixels = canvas.take();
        let font = FontRef::try_from_slice(epaint_default_fonts::HACK_REGULAR)
            .expect("egui's Hack font parses");
        let mut text = Text {
            pixels: &mut pixels,
            width: w,
            height: h,
            font: &font,
        };
        draw_caption(&mut text, &self.caption, w as f32 - 16.0);
        if let Some(legend) = &self.legend {
            draw_legend(
                &mut text,
                legend,
                self.colormap.unwrap_or(Colormap::Turbo),
                h - LEGEND_HEIGHT,
            );
        }
        Ok((pixels, place))
    }

    /// Mesh edges, the cage and the handles, in the viewport's pixels.
    fn draw_overlays(&self, canvas: &mut Pixmap, place: &Placement) {
        let size = DVec2::new(place.viewport.0 as f64, place.viewport.1 as f64);
        let m = place.view.world_to_pixel(size);
        let at = |p: DVec2| {
            let q = m.transform_point2(p);
            (q.x as f32, q.y as f32 + place.top as f32)
        };
        let vertex = |i: u32| {
            let v = self.mesh.vertices[i as usize].position;
            at(DVec2::new(v[0] as f64, v[1] as f64))
        };
        let stroke = |width| Stroke {
            width,
            ..Default::default()
        };
        let paint = |r, g, b, a| {
            let mut p = Paint::default();
            p.set_color_rgba8(r, g, b, a);
            p.anti_alias = true;
            p
        };
        if self.edges && !self.triangles.is_empty() {
            let mut seen = std::collections::HashSet::new();
            let mut path = PathBuilder::new();
            for t in self.triangles {
                for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    if seen.insert((a.min(b), a.max(b))) {
                        let (p, q) = (vertex(a), vertex(b));
                        path.move_to(p.0, p.1);
                        path.line_to(q.0, q.1);
                    }
                }
            }
            if let Some(path) = path.finish() {
                canvas.stroke_path(
                    &path,
                    &paint(0, 0, 0, 70),
                    &stroke(0.6),
                    Transform::identity(),
                    None,
                );
            }
        }
        if let Some(cage) = self.cage.filter(|c| c.len() >= 2) {
            let mut path = PathBuilder::new();
            let first = at(cage[0]);
            path.move_to(first.0, first.1);
            for &p in &cage[1..] {
                let q = at(p);
                path.line_to(q.0, q.1);
            }
            path.close();
            let path = path.finish().expect("a closed polyline");
            canvas.stroke_path(
                &path,
                &paint(30, 110, 200, 230),
                &stroke(1.4),
                Transform::identity(),
                None,
            );
            for &p in cage {
                let q = at(p);
                if let Some(dot) = PathBuilder::from_circle(q.0, q.1, 2.5) {
                    canvas.fill_path(
                        &dot,
                        &paint(30, 110, 200, 255),
                        tiny_skia::FillRule::Winding,
                        Transform::identity(),
                        None,
                    );
                }
            }
        }
        for h in self.handles {
            let (t, r) = (at(h.target), at(h.reached));
            let mut line = PathBuilder::new();
            line.move_to(r.0, r.1);
            line.line_to(t.0, t.1);
            if let Some(line) = line.finish() {
                canvas.stroke_path(
                    &line,
                    &paint(40, 40, 40, 200),
                    &stroke(1.0),
                    Transform::identity(),
                    None,
                );
            }
            if let Some(ring) = PathBuilder::from_circle(r.0, r.1, 5.5) {
                canvas.stroke_path(
                    &ring,
                    &paint(20, 20, 20, 255),
                    &stroke(1.5),
                    Transform::identity(),
                    None,
                );
            }
            if let Some(dot) = PathBuilder::from_circle(t.0, t.1, 3.5) {
                canvas.fill_path(
                    &dot,
                    &paint(220, 40, 40, 255),
                    tiny_skia::FillRule::Winding,
                    Transform::identity(),
                    None,
                );
            }
        }
    }
}

/// The colour of a cleared viewport (linear RGBA).
const WHITE: [f64; 4] = [1.0, 1.0, 1.0, 1.0];

/// The colour bar, its range, the bound's mark and the quantity's name, in the strip whose top
/// row is `top`.
fn draw_legend(text: &mut Text<'_>, legend: &Legend, map: Colormap, top: u32) {
    let (x0, x1) = (LEGEND_MARGIN, text.width - LEGEND_MARGIN);
    let span = (x1 - x0) as f32;
    for x in x0..x1 {
        let rgb = colormap_rgb8(map, (x - x0) as f32 / span + 0.5 / span);
        for y in LEGEND_BAR {
            text.put(x, top + y, rgb);
        }
    }
    let [lo, hi] = legend.range;
    let size = 12.0;
    let below = (top + LEGEND_BAR.end + 15) as f32;
    // The ends' numbers, each unless the bound's label would cover it.
    let lo_text = format!("{lo:.2}");
    let hi_text = format!("{hi:.2}");
    let lo_span = (x0 as f32, x0 as f32 + text.width_of(&lo_text, size));
    let hi_span = (x1 as f32 - text.width_of(&hi_text, size), x1 as f32);
    let mut bound_span = None;
    if let Some((bound, label)) = &legend.bound {
        let t = ((bound - lo) / (hi - lo).max(1e-6)).clamp(0.0, 1.0);
        let x = (x0 as f32 + t * span).round().min(x1 as f32 - 1.0) as u32;
        for y in top + LEGEND_BAR.start - 3..top + LEGEND_BAR.end + 3 {
            text.put(x, y, [0, 0, 0]);
            text.put(x + 1, y, [255, 255, 255]);
        }
        let width = text.width_of(label, size);
        let left = (x as f32 - width / 2.0).clamp(x0 as f32, (x1 as f32 - width).max(x0 as f32));
        text.draw(label, left, below, size, [0, 0, 0]);
        bound_span = Some((left - 8.0, left + width + 8.0));
    }
    let clear = |(a, b): (f32, f32)| bound_span.is_none_or(|(c, d)| b < c || d < a);
    if clear(lo_span) {
        text.draw(&lo_text, lo_span.0, below, size, [20, 20, 20]);
    }
    if clear(hi_span) {
        text.draw(&hi_text, hi_span.0, below, size, [20, 20, 20]);
    }
    let label = format!("colour: {}", legend.label);
    let width = text.width_of(&label, size);
    text.draw(
        &label,
        (text.width as f32 - width) / 2.0,
        below + 17.0,
        size,
        [60, 60, 60],
    );
}

/// The caption on one line, or, where that would need letters smaller than [`MIN_CAPTION`]
/// pixels, on two lines split at the ` · ` nearest its middle.
fn draw_caption(text: &mut Text<'_>, caption: &str, width: f32) {
    let ink = [20, 20, 20];
    let size = fit_text(text.font, caption, 14.0, width);
    let split = caption
        .match_indices(" · ")
        .map(|(i, _)| i)
        .min_by_key(|&i| i.abs_diff(caption.len() / 2));
    match split {
        Some(i) if size < MIN_CAPTION => {
            let (first, second) = (&caption[..i], &caption[i + " · ".len()..]);
            let size = fit_text(text.font, first, 11.0, width)
                .min(fit_text(text.font, second, 11.0, width));
            text.draw(first, 8.0, 12.0, size, ink);
            text.draw(second, 8.0, 25.0, size, ink);
        }
        _ => text.draw(caption, 8.0, 19.0, size, ink),
    }
}

/// The smallest letters a one-line caption is set in, in pixels.
const MIN_CAPTION: f32 = 9.0;

/// The largest size up to `size` at which `s` fits in `width` pixels.
fn fit_text(font: &FontRef<'_>, s: &str, size: f32, width: f32) -> f32 {
    let w = text_width(font, s, size);
    if w <= width {
        size
    } else {
        (size * width / w).max(6.0)
    }
}

fn text_width(font: &FontRef<'_>, s: &str, size: f32) -> f32 {
    let f = font.as_scaled(PxScale::from(size));
    s.chars().map(|c| f.h_advance(f.glyph_id(c))).sum()
}

/// Opaque RGBA8 pixels that text and marks are blended into.
struct Text<'a> {
    pixels: &'a mut [u8],
    width: u32,
    height: u32,
    font: &'a FontRef<'a>,
}

impl Text<'_> {
    fn put(&mut self, x: u32, y: u32, rgb: [u8; 3]) {
        self.blend(x as i64, y as i64, rgb, 1.0);
    }

    fn blend(&mut self, x: i64, y: i64, rgb: [u8; 3], coverage: f32) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let i = 4 * (y as usize * self.width as usize + x as usize);
        let c = coverage.clamp(0.0, 1.0);
        for (old, &new) in self.pixels[i..i + 3].iter_mut().zip(&rgb) {
            *old = (*old as f32 + (new as f32 - *old as f32) * c).round() as u8;
        }
        self.pixels[i + 3] = 255;
    }

    fn width_of(&self, s: &str, size: f32) -> f32 {
        text_width(self.font, s, size)
    }

    /// `s` from `x` on the baseline `y`, `size` pixels high.
    fn draw(&mut self, s: &str, x: f32, y: f32, size: f32, rgb: [u8; 3]) {
        let font = self.font;
        let scaled = font.as_scaled(PxScale::from(size));
        let mut pen = x;
        let mut last = None;
        for c in s.chars() {
            let id = scaled.glyph_id(c);
            if let Some(prev) = last {
                pen += scaled.kern(prev, id);
            }
            let glyph = id.with_scale_and_position(size, ab_glyph::point(pen, y));
            pen += scaled.h_advance(id);
            last = Some(id);
            if let Some(outline) = font.outline_glyph(glyph) {
                let b = outline.px_bounds();
                let (left, top) = (b.min.x as i64, b.min.y as i64);
                outline.draw(|gx, gy, coverage| {
                    self.blend(left + gx as i64, top + gy as i64, rgb, coverage);
                });
            }
        }
    }
}
