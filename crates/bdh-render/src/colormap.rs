//! The colormaps of `shaders/mesh.wgsl`, mirrored on the CPU for legends, histograms and tests.

/// Colormaps of the shader (the discriminant is the shader's `colormap` code).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Colormap {
    Turbo = 0,
    Viridis = 1,
    Jet = 2,
}

impl Colormap {
    pub fn name(&self) -> &'static str {
        match self {
            Colormap::Turbo => "turbo",
            Colormap::Viridis => "viridis",
            Colormap::Jet => "jet",
        }
    }
}

fn poly(x: f32, c: &[f32]) -> f32 {
    c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

/// The colormap of the shader at `t ∈ [0, 1]`, as linear RGB in `[0, 1]`.
// The coefficients are those of the shader, digit for digit, so both agree.
#[allow(clippy::excessive_precision)]
pub fn colormap(map: Colormap, t: f32) -> [f32; 3] {
    let x = t.clamp(0.0, 1.0);
    let rgb = match map {
        Colormap::Turbo => [
            poly(
                x,
                &[
                    0.13572138,
                    4.6153926,
                    -42.66032258,
                    132.13108234,
                    -152.94239396,
                    59.28637943,
                ],
            ),
            poly(
                x,
                &[
                    0.09140261,
                    2.19418839,
                    4.84296658,
                    -14.18503333,
                    4.27729857,
                    2.82956604,
                ],
            ),
            poly(
                x,
                &[
                    0.1066733,
                    12.64194608,
                    -60.58204836,
                    110.36276771,
                    -89.90310912,
                    27.34824973,
                ],
            ),
        ],
        Colormap::Viridis => [
            poly(
                x,
                &[
                    0.27772733,
                    0.10509304,
                    -0.33086183,
                    -4.6342305,
                    6.22826994,
                    4.776385,
                    -5.43545586,
                ],
            ),
            poly(
                x,
                &[
                    0.00540734,
                    1.40461353,
                    0.21484756,
                    -5.79910097,
                    14.17993337,
                    -13.74514538,
                    4.64585261,
                ],
            ),
            poly(
                x,
                &[
                    0.33409981,
                    1.38459016,
                    0.09509516,
                    -19.33244096,
                    56.69055260,
                    -65.35303263,
                    26.31243525,
                ],
            ),
        ],
        Colormap::Jet => [
            1.5 - (4.0 * x - 3.0).abs(),
            1.5 - (4.0 * x - 2.0).abs(),
            1.5 - (4.0 * x - 1.0).abs(),
        ],
    };
    rgb.map(|c| c.clamp(0.0, 1.0))
}

/// [`colormap`] as 8-bit RGB, rounded as a unorm render target stores it.
pub fn colormap_rgb8(map: Colormap, t: f32) -> [u8; 3] {
    colormap(map, t).map(|c| (c * 255.0).round() as u8)
}
