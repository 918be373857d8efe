//! The view transform that the editor's canvas and the offscreen renderer share: pan and zoom
//! as a world point at the viewport's centre and pixels per world unit, and the shader's
//! uniform block built from it. World y points up, pixel y down.

use bytemuck::{Pod, Zeroable};
use glam::{DAffine2, DVec2, Vec2};

use crate::colormap::Colormap;

/// What the fragment shader multiplies the colormap by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TextureMode {
    None = 0,
    /// A 16 × 16 checkerboard in texture coordinates.
    Checkerboard = 1,
    /// The bound texture image.
    Image = 2,
}

/// The shader's `colormap` code for no colormap: the mesh is light grey (times the texture).
pub const PLAIN: u32 = 3;

/// The uniform block `View` of `shaders/mesh.wgsl` (WGSL layout: 8-byte vectors, 32 bytes in
/// all): `clip = world · scale + offset`, `t = (value − range.x) / (range.y − range.x)`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct View {
    pub scale: Vec2,
    pub offset: Vec2,
    pub range: Vec2,
    pub colormap: u32,
    pub texture: u32,
}

/// Pan and zoom: the world point at the viewport's centre and pixels per world unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewTransform {
    pub center: DVec2,
    pub zoom: f64,
}

impl Default for ViewTransform {
    fn default() -> Self {
        Self {
            center: DVec2::ZERO,
            zoom: 100.0,
        }
    }
}

impl ViewTransform {
    /// The transform that shows the box `[lo, hi]` centred in a viewport of `size` pixels,
    /// filling the fraction `fill` of its tighter side.
    pub fn fit(lo: DVec2, hi: DVec2, size: DVec2, fill: f64) -> Self {
        let extent = (hi - lo).max(DVec2::splat(1e-9));
        let zoom = fill * (size.x / extent.x).min(size.y / extent.y);
        Self {
            center: (lo + hi) / 2.0,
            zoom: if zoom.is_finite() && zoom > 0.0 {
                zoom
            } else {
                1.0
            },
        }
    }

    /// World → pixels of a viewport of `size` (origin at its top-left corner).
    pub fn world_to_pixel(&self, size: DVec2) -> DAffine2 {
        DAffine2::from_translation(size / 2.0)
            * DAffine2::from_scale(DVec2::new(self.zoom, -self.zoom))
            * DAffine2::from_translation(-self.center)
    }

    /// Pixels of a viewport of `size` → world.
    pub fn pixel_to_world(&self, size: DVec2) -> DAffine2 {
        self.world_to_pixel(size).inverse()
    }

    /// Moves the view with a pointer dragged by `delta` pixels (the world follows the pointer).
    pub fn pan(&mut self, delta: DVec2) {
        self.center -= DVec2::new(delta.x, -delta.y) / self.zoom;
    }

    /// Zooms by `factor` keeping the world point under pixel `at` where it is.
    pub fn zoom_at(&mut self, size: DVec2, at: DVec2, factor: f64) {
        let before = self.pixel_to_world(size).transform_point2(at);
        self.zoom *= factor;
        let after = self.pixel_to_world(size).transform_point2(at);
        self.center += before - after;
    }

    /// The shader's uniform block for a viewport of `size` pixels.
    pub fn uniform(
        &self,
        size: Vec2,
        range: [f32; 2],
        colormap: Colormap,
        texture: TextureMode,
    ) -> View {
        let scale = Vec2::new(2.0, 2.0) * self.zoom as f32 / size;
        View {
            scale,
            offset: -self.center.as_vec2() * scale,
            range: Vec2::from(range),
            colormap: colormap as u32,
            texture: texture as u32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The uniform's clip coordinates and the pixel transform agree: clip (x, y) ↔ pixel
    /// ((x + 1) w / 2, (1 − y) h / 2).
    #[test]
    fn clip_and_pixel_transforms_agree() {
        let t = ViewTransform {
            center: DVec2::new(0.3, -1.2),
            zoom: 37.0,
        };
        let size = DVec2::new(640.0, 360.0);
        let u = t.uniform(
            size.as_vec2(),
            [0.0, 1.0],
            Colormap::Turbo,
            TextureMode::None,
        );
        for p in [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.5, 1.0),
            DVec2::new(-4.0, 3.0),
        ] {
            let clip = p.as_vec2() * u.scale + u.offset;
            let px = t.world_to_pixel(size).transform_point2(p);
            let from_clip = DVec2::new(
                (clip.x as f64 + 1.0) * size.x / 2.0,
                (1.0 - clip.y as f64) * size.y / 2.0,
            );
            assert!((px - from_clip).length() < 1e-3, "{px} vs {from_clip}");
            let back = t.pixel_to_world(size).transform_point2(px);
            assert!((back - p).length() < 1e-12);
        }
    }

    #[test]
    fn fit_shows_the_box_and_zoom_at_keeps_the_point() {
        let size = DVec2::new(400.0, 200.0);
        let t = ViewTransform::fit(DVec2::new(-3.0, -1.0), DVec2::new(3.0, 1.0), size, 0.9);
        let m = t.world_to_pixel(size);
        let (a, b) = (
            m.transform_point2(DVec2::new(-3.0, 1.0)),
            m.transform_point2(DVec2::new(3.0, -1.0)),
        );
        assert!(
            (a.x - 20.0).abs() < 1e-9 && (b.x - 380.0).abs() < 1e-9,
            "{a} {b}"
        );
        assert!(a.y > 0.0 && b.y < 200.0 && ((a.y + b.y) / 2.0 - 100.0).abs() < 1e-9);
        let mut z = t;
        let at = DVec2::new(50.0, 170.0);
        let w = z.pixel_to_world(size).transform_point2(at);
        z.zoom_at(size, at, 1.7);
        assert!((z.world_to_pixel(size).transform_point2(w) - at).length() < 1e-9);
        let mut p = z;
        p.pan(DVec2::new(10.0, -5.0));
        let moved = p.world_to_pixel(size).transform_point2(w);
        assert!((moved - at - DVec2::new(10.0, -5.0)).length() < 1e-9);
    }
}
