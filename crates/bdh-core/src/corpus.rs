//! A seeded corpus of random scenes, for measuring the projections on input nobody tuned for.
//!
//! Each case is a `bdh-scene/1` scene drawn from one seed:
//! - a shape: a star polygon (smooth or rough), a bar, a smooth blob (a radius of a few random
//!   Fourier modes) or one of the shapes handed in (SVG outlines, the shared cages), moved to
//!   the origin and scaled to a random size;
//! - a reference: a random harmonic map `f = g + conj(h)` with `g` a polynomial, a bend
//!   `(e^{w u} - 1)/w` (30°-300° along the shape, with stretch) or `u e^{a u}`, and `h = s e^{iφ} u`
//!   (shear `|f_z̄| = s` up to 0.6), given on a cage of its own or on the scene's cage; or a
//!   Cauchy cage deformation with noisy targets, or P2P, ARAP and harmonic ARAP with two to
//!   five handles moved by that map;
//! - bounds from loose to tight (σ 0.05-0.7 and Σ 1.05-8 log-uniform, k 0.05-0.95), one of the
//!   three spaces, cage 25-150 vertices, |A| 200-1000, 2k-10k triangles.

use num_complex::Complex64;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::cage::{Cage, CageParams};
use crate::polygon::Polygon;
use crate::scene::{
    BoundsSpec, CageSpec, FORMAT, Handle, MeshSpec, ReferenceSpec, SamplesSpec, Scene, ShapeSpec,
};
use crate::spaces::Space;

/// A shape handed to the generator: a name and a valid polygon.
#[derive(Debug, Clone)]
pub struct LibraryShape {
    pub name: String,
    pub polygon: Polygon,
}

/// Shapes for the generator's library: every `.svg`, `.obj` and `.json` shape file in `dirs`
/// and every `*/cage.obj` one level down, in path order; folders that cannot be read and
/// files that are not valid shapes are skipped.
pub fn library(dirs: &[std::path::PathBuf]) -> Vec<LibraryShape> {
    let mut files = Vec::new();
    for entries in dirs.iter().filter_map(|d| std::fs::read_dir(d).ok()) {
        for path in entries.flatten().map(|e| e.path()) {
            let cage = path.join("cage.obj");
            if cage.is_file() {
                files.push(cage);
            } else if matches!(
                path.extension().and_then(|x| x.to_str()),
                Some("svg" | "obj" | "json")
            ) {
                files.push(path);
            }
        }
    }
    files.sort();
    files
        .into_iter()
        .filter_map(|path| {
            Some(LibraryShape {
                polygon: Polygon::from_file(&path).ok()?,
                name: path.display().to_string(),
            })
        })
        .collect()
}

/// One generated case.
#[derive(Debug, Clone)]
pub struct Case {
    /// `NNNN-family-reference-space`, unique within the corpus.
    pub name: String,
    pub scene: Scene,
}

/// The holomorphic part `g` of a random reference, in `u = e^{-iα}(z - c)`.
#[derive(Debug, Clone, Copy)]
enum Holomorphic {
    /// `u + c₂u²/L + c₃u³/L²`.
    Polynomial(Complex64, Complex64),
    /// `(e^{w u} - 1)/w`, `w = (ln s + iβ)/L`.
    Bend(Complex64),
    /// `u e^{a u}`.
    ZExp(Complex64),
}

/// A random harmonic map `f(z) = e^{iα} g(u) + conj(h(u))`, `u = z - c`, `h = s e^{iφ} u`.
#[derive(Debug, Clone, Copy)]
struct RandomMap {
    center: Complex64,
    rotation: Complex64,
    g: Holomorphic,
    shear: Complex64,
}

impl RandomMap {
    fn draw(rng: &mut StdRng, center: Complex64, length: f64) -> (Self, &'static str) {
        let unit = |rng: &mut StdRng| {
            Complex64::from_polar(1.0, rng.random_range(0.0..std::f64::consts::TAU))
        };
        let (g, kind) = match rng.random_range(0..3) {
            0 => (
                Holomorphic::Polynomial(
                    unit(rng) * rng.random_range(0.0..0.6) / length,
                    unit(rng) * rng.random_range(0.0..0.6) / (length * length),
                ),
                "poly",
            ),
            1 => {
                let bend = rng.random_range(30f64..300.0).to_radians();
                let stretch: f64 = rng.random_range(1.0..3.0);
                let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                (
                    Holomorphic::Bend(Complex64::new(stretch.ln(), sign * bend) / length),
                    "bend",
                )
            }
            _ => (
                Holomorphic::ZExp(unit(rng) * rng.random_range(0.2..1.5) / length),
                "zexp",
            ),
        };
        let map = Self {
            center,
            rotation: unit(rng),
            g,
            shear: unit(rng) * rng.random_range(0.0..0.6),
        };
        (map, kind)
    }

    /// `e^{iα} g(u)`.
    fn holomorphic(&self, z: Complex64) -> Complex64 {
        let u = z - self.center;
        let g = match self.g {
            Holomorphic::Polynomial(c2, c3) => u + c2 * u * u + c3 * u * u * u,
            Holomorphic::Bend(w) => ((w * u).exp() - 1.0) / w,
            Holomorphic::ZExp(a) => u * (a * u).exp(),
        };
        self.rotation * g
    }

    /// `h(u)`, whose conjugate is the antiholomorphic part.
    fn antiholomorphic(&self, z: Complex64) -> Complex64 {
        self.shear * (z - self.center)
    }

    fn eval(&self, z: Complex64) -> Complex64 {
        self.holomorphic(z) + self.antiholomorphic(z).conj()
    }
}

fn pair(z: Complex64) -> [f64; 2] {
    [z.re, z.im]
}

/// A star polygon of `spikes` spikes around the origin; `rough` draws every vertex's radius
/// independently, else the radii alternate between two values with a little noise.
fn star(rng: &mut StdRng, rough: bool) -> Vec<[f64; 2]> {
    let spikes = rng.random_range(5..=24);
    let vertices = if rough {
        rng.random_range(20..=90)
    } else {
        2 * spikes
    };
    let inner = rng.random_range(0.35..0.8);
    (0..vertices)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / vertices as f64;
            let r = if rough {
                rng.random_range(inner..1.0)
            } else if i % 2 == 0 {
                1.0 + rng.random_range(-0.05..0.05)
            } else {
                inner + rng.random_range(-0.05..0.05)
            };
            [r * t.cos(), r * t.sin()]
        })
        .collect()
}

/// A `length × width` bar along x, its long sides subdivided into `pieces`.
fn bar(rng: &mut StdRng) -> Vec<[f64; 2]> {
    let length = rng.random_range(2.0..8.0);
    let width = rng.random_range(0.4..1.5);
    let pieces = if rng.random_bool(0.5) {
        1
    } else {
        rng.random_range(4..=24)
    };
    let mut pts = Vec::new();
    for i in 0..pieces {
        pts.push([length * i as f64 / pieces as f64, 0.0]);
    }
    for i in 0..pieces {
        pts.push([length * (1.0 - i as f64 / pieces as f64), width]);
    }
    // The corners after the bottom side's last point.
    pts.insert(pieces, [length, 0.0]);
    pts.push([0.0, width]);
    pts
}

/// A smooth blob: the radius `1 + Σ_{k=2}^{6} a_k cos(kt + φ_k)`, `a_k` up to `0.4/k`, kept
/// above 0.3, at 40-120 vertices.
fn blob(rng: &mut StdRng) -> Vec<[f64; 2]> {
    let modes: Vec<(f64, f64)> = (2..=6)
        .map(|k| {
            (
                rng.random_range(0.0..0.4 / k as f64),
                rng.random_range(0.0..std::f64::consts::TAU),
            )
        })
        .collect();
    let vertices = rng.random_range(40..=120);
    (0..vertices)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / vertices as f64;
            let r = 1.0
                + modes
                    .iter()
                    .enumerate()
                    .map(|(k, (a, p))| a * ((k + 2) as f64 * t + p).cos())
                    .sum::<f64>();
            let r = r.max(0.3);
            [r * t.cos(), r * t.sin()]
        })
        .collect()
}

/// `points` moved so that their bounding box is centred at the origin and scaled to diameter
/// `size`.
fn normalized(points: &[[f64; 2]], size: f64) -> Vec<[f64; 2]> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let diameter = (hi[0] - lo[0]).hypot(hi[1] - lo[1]).max(1e-300);
    let s = size / diameter;
    points
        .iter()
        .map(|p| [(p[0] - c[0]) * s, (p[1] - c[1]) * s])
        .collect()
}

/// A point at least `margin` inside `polygon`, by rejection in its bounding box.
fn interior_point(rng: &mut StdRng, polygon: &Polygon, margin: f64) -> Option<Complex64> {
    let (lo, hi) = polygon.bounding_box();
    (0..1000).find_map(|_| {
        let z = Complex64::new(
            rng.random_range(lo.re..=hi.re),
            rng.random_range(lo.im..=hi.im),
        );
        (polygon.contains(z) && polygon.distance_to_boundary(z) > margin).then_some(z)
    })
}

/// `count` cases from `seed`; `library` adds shapes of its own to the random families.
pub fn generate(seed: u64, count: usize, library: &[LibraryShape]) -> Vec<Case> {
    (0..count)
        .map(|i| {
            // One stream per case, so that a case does not depend on the count.
            let mut rng =
                StdRng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ i as u64);
            loop {
                if let Some(case) = draw_case(&mut rng, i, library) {
                    return case;
                }
            }
        })
        .collect()
}

/// A shape family, its raw outline and the size it is scaled to: a star, a rough star, a bar,
/// a blob, or (with a library) a shape handed in.
fn draw_shape(rng: &mut StdRng, library: &[LibraryShape]) -> (&'static str, Vec<[f64; 2]>, f64) {
    let families = if library.is_empty() { 4 } else { 5 };
    match rng.random_range(0..families) {
        0 => ("star", star(rng, false), rng.random_range(2.0..4.0)),
        1 => ("roughstar", star(rng, true), rng.random_range(2.0..4.0)),
        2 => {
            let pts = bar(rng);
            let len = pts.iter().map(|p| p[0]).fold(0.0, f64::max);
            let width = pts.iter().map(|p| p[1]).fold(0.0, f64::max);
            ("bar", pts, len.hypot(width))
        }
        3 => ("blob", blob(rng), rng.random_range(2.0..4.0)),
        _ => {
            let shape = &library[rng.random_range(0..library.len())];
            let pts: Vec<[f64; 2]> = shape.polygon.vertices().iter().map(|&z| pair(z)).collect();
            ("lib", pts, rng.random_range(2.0..6.0))
        }
    }
}

/// One case, or `None` where a draw made an invalid shape or cage (drawn again).
fn draw_case(rng: &mut StdRng, index: usize, library: &[LibraryShape]) -> Option<Case> {
    let (family, raw, size) = draw_shape(rng, library);
    let points = normalized(&raw, size);
    let polygon = Polygon::new(&points).ok()?;
    let points: Vec<[f64; 2]> = polygon.vertices().iter().map(|&z| pair(z)).collect();
    let length = polygon.diameter();
    let (lo, hi) = polygon.bounding_box();
    let (map, g_kind) = RandomMap::draw(rng, (lo + hi) / 2.0, length);
    let min_vertices = rng.random_range(25..=150);
    let cage_spec = CageSpec {
        offset: None,
        min_vertices: Some(min_vertices),
        points: None,
    };
    let scene_cage = Cage::offset(
        &polygon,
        &CageParams {
            min_vertices,
            ..Default::default()
        },
    )
    .ok()?;
    let margin = 0.02 * length;
    let handles = |rng: &mut StdRng| -> Option<Vec<Handle>> {
        let n = rng.random_range(2..=5);
        (0..n)
            .map(|_| {
                let c = interior_point(rng, &polygon, margin)?;
                Some(Handle {
                    source: pair(c),
                    target: pair(map.eval(c)),
                })
            })
            .collect()
    };
    let (reference_kind, reference, handles) = match rng.random_range(0..10) {
        0..=2 => {
            // On a cage of its own, finer than the scene's.
            let own = Cage::offset(
                &polygon,
                &CageParams {
                    min_vertices: rng.random_range(60..=200),
                    ..Default::default()
                },
            )
            .ok()?;
            (
                format!("harmonic-{g_kind}"),
                harmonic_on(&map, own.vertices()),
                vec![],
            )
        }
        3..=5 => (
            format!("harmonic-{g_kind}-samecage"),
            harmonic_on(&map, scene_cage.vertices()),
            vec![],
        ),
        6 => {
            let noise = 0.01 * length;
            let targets = scene_cage
                .vertices()
                .iter()
                .map(|&z| {
                    let jitter = Complex64::new(
                        rng.random_range(-noise..noise),
                        rng.random_range(-noise..noise),
                    );
                    pair(map.holomorphic(z) + jitter)
                })
                .collect();
            ("cage".to_owned(), ReferenceSpec::Cage { targets }, vec![])
        }
        7 => ("p2p".to_owned(), ReferenceSpec::P2p {}, handles(rng)?),
        8 => ("arap".to_owned(), ReferenceSpec::Arap {}, handles(rng)?),
        _ => (
            "har_arap".to_owned(),
            ReferenceSpec::HarArap {},
            handles(rng)?,
        ),
    };
    let sigma_min = log_uniform(rng, 0.05, 0.7);
    let sigma_max = log_uniform(rng, 1.05, 8.0);
    let k = rng.random_range(0.05..0.95);
    let space = [Space::H, Space::Lnu, Space::Lpsi][rng.random_range(0..3)];
    let name = format!("{index:04}-{family}-{reference_kind}-{}", space.name());
    Some(Case {
        scene: Scene {
            format: FORMAT.to_owned(),
            name: name.clone(),
            shape: ShapeSpec {
                points: Some(points),
                file: None,
            },
            cage: Some(cage_spec),
            mesh: Some(MeshSpec {
                triangles: rng.random_range(2000..=10_000),
            }),
            reference,
            handles,
            bounds: BoundsSpec {
                sigma_min,
                sigma_max,
                k,
            },
            space,
            samples: Some(SamplesSpec {
                boundary: rng.random_range(200..=1000),
            }),
            anchor: None,
            texture: None,
        },
        name,
    })
}

fn log_uniform(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo.ln()..hi.ln()).exp()
}

/// The map as a harmonic reference on `cage`: `φ_j = e^{iα} g(z_j)`, `ψ_j = h(z_j)` (the Cauchy
/// transforms of the two parts' values on the cage).
fn harmonic_on(map: &RandomMap, cage: &[Complex64]) -> ReferenceSpec {
    ReferenceSpec::Harmonic {
        cage: cage.iter().map(|&z| pair(z)).collect(),
        phi: cage.iter().map(|&z| pair(map.holomorphic(z))).collect(),
        psi: cage.iter().map(|&z| pair(map.antiholomorphic(z))).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same seed gives the same scenes, another seed others; every scene sets up.
    #[test]
    fn cases_are_reproducible_and_valid() {
        let a = generate(7, 12, &[]);
        let b = generate(7, 12, &[]);
        let c = generate(8, 12, &[]);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.scene, y.scene);
        }
        assert!(a.iter().zip(&c).any(|(x, y)| x.scene != y.scene));
        // A case does not depend on how many are drawn.
        assert_eq!(generate(7, 3, &[])[2].scene, a[2].scene);
        for case in &a {
            let mut scene = case.scene.clone();
            scene.mesh = Some(MeshSpec { triangles: 500 });
            scene
                .setup(
                    std::path::Path::new("."),
                    crate::spaces::ProjectionSettings::default(),
                )
                .unwrap_or_else(|e| panic!("{}: {e}", case.name));
            let b = scene.bounds().expect("valid bounds");
            assert!(
                b.sigma >= 0.05 && b.big_sigma <= 8.0 && b.k < 0.95,
                "{}",
                case.name
            );
        }
    }

    /// The random map's closed form is what the harmonic reference on a fine cage reproduces
    /// inside the shape (Cauchy's integral formula, to the cage's discretisation).
    #[test]
    fn the_harmonic_reference_reproduces_the_random_map() {
        let polygon = Polygon::new(&[[-1.0, -0.3], [1.0, -0.3], [1.0, 0.3], [-1.0, 0.3]]).unwrap();
        let mut rng = StdRng::seed_from_u64(3);
        let (map, _) = RandomMap::draw(&mut rng, Complex64::new(0.0, 0.0), polygon.diameter());
        let cage = Cage::offset(
            &polygon,
            &CageParams {
                min_vertices: 400,
                ..Default::default()
            },
        )
        .unwrap();
        let ReferenceSpec::Harmonic { phi, psi, .. } = harmonic_on(&map, cage.vertices()) else {
            unreachable!()
        };
        let h = crate::harmonic_map::HarmonicMap {
            cage: cage.vertices().to_vec(),
            phi: phi.iter().map(|p| Complex64::new(p[0], p[1])).collect(),
            psi: psi.iter().map(|p| Complex64::new(p[0], p[1])).collect(),
        };
        for z in [Complex64::new(0.1, 0.05), Complex64::new(-0.7, -0.1)] {
            let err = (h.eval(z) - map.eval(z)).norm();
            assert!(err < 1e-2, "{z}: {err}");
        }
    }
}
