//! Distortion of planar maps (Section 3, Eqs. (4)-(5); Definition 1).
//!
//! From the Wirtinger derivatives: `Σ_f = |f_z| + |f_z̄|`, `σ_f = ||f_z| - |f_z̄||` (Eq. (5)),
//! `k_f = |f_z̄| / |f_z|`, `τ_f = max(Σ_f, 1/σ_f)`; `f` is locally injective and orientation
//! preserving where `|f_z| > |f_z̄|` (Eq. (4)). A map is `(k, Σ, σ)` bounded (Definition 1) when
//! `k_f <= k < 1`, `Σ_f <= Σ` and `σ <= |f_z| - |f_z̄|` everywhere.
//!
//! For piecewise-linear maps between two meshes of the same connectivity, each triangle's affine
//! map `f(z) = a z + b z̄ + c` gives `f_z = a`, `f_z̄ = b` exactly ([`affine_wirtinger`]).

use num_complex::Complex64;

use crate::harmonic_map::Wirtinger;

/// The distortion of a map at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointDistortion {
    /// Little dilatation `k_f = |f_z̄| / |f_z|` (infinite where `f_z = 0`).
    pub k: f64,
    /// Smaller singular value `σ_f = ||f_z| - |f_z̄||`.
    pub sigma: f64,
    /// Larger singular value `Σ_f = |f_z| + |f_z̄|`.
    pub big_sigma: f64,
    /// Isometric distortion `τ_f = max(Σ_f, 1/σ_f)`.
    pub tau: f64,
    /// `|f_z| > |f_z̄|`: locally injective and orientation preserving (Eq. (4)).
    pub orientation_preserving: bool,
}

impl PointDistortion {
    /// Eqs. (4)-(5) from `f_z` and `f_z̄`.
    pub fn new(w: Wirtinger) -> Self {
        let (a, b) = (w.fz.norm(), w.fzbar.norm());
        let sigma = (a - b).abs();
        let big_sigma = a + b;
        Self {
            k: if a > 0.0 { b / a } else { f64::INFINITY },
            sigma,
            big_sigma,
            tau: big_sigma.max(1.0 / sigma),
            orientation_preserving: a > b,
        }
    }
}

/// Distortion bounds of Definition 1: `0 < σ <= Σ`, `0 <= k < 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower bound `σ` on the smaller singular value.
    pub sigma: f64,
    /// Upper bound `Σ` on the larger singular value.
    pub big_sigma: f64,
    /// Upper bound `k` on the little dilatation.
    pub k: f64,
}

/// The smallest scale of the k tolerance: a tolerance `tol` on k allows `k_f <= k + tol ·
/// max(k, K_TOLERANCE_FLOOR)`, relative for k down to 1e-3 and `1e-3 tol` absolute below, so that
/// a tiny k is not exceeded several-fold within the tolerance.
pub const K_TOLERANCE_FLOOR: f64 = 1e-3;

impl Bounds {
    /// The scale of a tolerance on k: `max(k, K_TOLERANCE_FLOOR)`.
    pub fn k_scale(&self) -> f64 {
        self.k.max(K_TOLERANCE_FLOOR)
    }

    /// Whether `0 < σ <= Σ < ∞` and `0 <= k < 1`.
    pub fn is_valid(&self) -> bool {
        self.sigma > 0.0
            && self.sigma <= self.big_sigma
            && self.big_sigma.is_finite()
            && (0.0..1.0).contains(&self.k)
    }
}

/// Extremes of the distortion over a set of points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistortionSummary {
    /// Number of points.
    pub count: usize,
    /// `min σ_f` (signed: `|f_z| - |f_z̄|`, negative where orientation is reversed).
    pub sigma_min: f64,
    /// `max Σ_f`.
    pub sigma_max: f64,
    /// `max k_f`.
    pub k_max: f64,
    /// `max τ_f`.
    pub tau_max: f64,
    /// Points where `|f_z| <= |f_z̄|` (not locally injective or orientation reversing).
    pub non_injective: usize,
    /// Indices of the points attaining `sigma_min`, `sigma_max` and `k_max`.
    pub argmin_sigma: usize,
    pub argmax_big_sigma: usize,
    pub argmax_k: usize,
}

impl DistortionSummary {
    /// Summarizes `(f_z, f_z̄)` at a set of points.
    pub fn of(derivatives: &[Wirtinger]) -> Self {
        let mut s = Self {
            count: derivatives.len(),
            sigma_min: f64::INFINITY,
            sigma_max: 0.0,
            k_max: 0.0,
            tau_max: 0.0,
            non_injective: 0,
            argmin_sigma: 0,
            argmax_big_sigma: 0,
            argmax_k: 0,
        };
        for (i, w) in derivatives.iter().enumerate() {
            let d = PointDistortion::new(*w);
            let signed = w.fz.norm() - w.fzbar.norm();
            if signed < s.sigma_min {
                (s.sigma_min, s.argmin_sigma) = (signed, i);
            }
            if d.big_sigma > s.sigma_max {
                (s.sigma_max, s.argmax_big_sigma) = (d.big_sigma, i);
            }
            if d.k > s.k_max {
                (s.k_max, s.argmax_k) = (d.k, i);
            }
            let tau = if d.orientation_preserving {
                d.tau
            } else {
                f64::INFINITY
            };
            s.tau_max = s.tau_max.max(tau);
            if !d.orientation_preserving {
                s.non_injective += 1;
            }
        }
        s
    }

    /// Whether all points satisfy `bounds` up to a relative tolerance `tol`.
    pub fn within(&self, bounds: &Bounds, tol: f64) -> bool {
        self.non_injective == 0
            && self.sigma_min >= bounds.sigma * (1.0 - tol)
            && self.sigma_max <= bounds.big_sigma * (1.0 + tol)
            && self.k_max <= bounds.k + tol
    }
}

/// The affine map sending triangle `src` to `dst`, as `f(z) = a z + b z̄ + c`: returns
/// `(f_z, f_z̄) = (a, b)`. With `e_k = src_k - src_0`, `w_k = dst_k - dst_0` and
/// `D = e_1 ē_2 - e_2 ē_1`: `a = (w_1 ē_2 - w_2 ē_1) / D`, `b = (e_1 w_2 - e_2 w_1) / D`.
pub fn affine_wirtinger(src: [Complex64; 3], dst: [Complex64; 3]) -> Wirtinger {
    let (e1, e2) = (src[1] - src[0], src[2] - src[0]);
    let (w1, w2) = (dst[1] - dst[0], dst[2] - dst[0]);
    let d = e1 * e2.conj() - e2 * e1.conj();
    Wirtinger {
        fz: (w1 * e2.conj() - w2 * e1.conj()) / d,
        fzbar: (e1 * w2 - e2 * w1) / d,
    }
}

/// The vertices (of `n`) on an edge that only one of `triangles` has.
pub fn boundary_vertices(triangles: &[[u32; 3]], n: usize) -> Vec<bool> {
    // Every edge as `min << 32 | max`, sorted: an edge that appears once is on the boundary.
    let mut edges: Vec<u64> = triangles
        .iter()
        .flat_map(|tri| {
            (0..3).map(move |k| {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                (u64::from(a.min(b)) << 32) | u64::from(a.max(b))
            })
        })
        .collect();
    edges.sort_unstable();
    let mut boundary = vec![false; n];
    for run in edges.chunk_by(|x, y| x == y) {
        if run.len() == 1 {
            boundary[(run[0] >> 32) as usize] = true;
            boundary[(run[0] & 0xffff_ffff) as usize] = true;
        }
    }
    boundary
}

/// The distortion of a piecewise-linear map between two meshes with the same triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct PlDistortion {
    /// `(f_z, f_z̄)` of each triangle's affine map.
    pub triangles: Vec<Wirtinger>,
    /// Triangles whose image has `det J = |f_z|² - |f_z̄|² <= 0`.
    pub flipped: Vec<usize>,
    /// For each vertex, the sum of the signed angles of its image triangles at it; `None` on
    /// boundary vertices. Local injectivity at an interior vertex means exactly `2π`.
    pub angle_sums: Vec<Option<f64>>,
}

impl PlDistortion {
    /// Compares `target` (the deformed positions) with `source` over `triangles`.
    pub fn new(source: &[Complex64], target: &[Complex64], triangles: &[[u32; 3]]) -> Self {
        Self::with_boundary(
            source,
            target,
            triangles,
            &boundary_vertices(triangles, source.len()),
        )
    }

    /// [`Self::new`], or [`Self::with_boundary`] where the boundary loop is known (`boundary`:
    /// its vertices, as a mesh lists them).
    pub fn of_mesh(
        source: &[Complex64],
        target: &[Complex64],
        triangles: &[[u32; 3]],
        boundary: Option<&[u32]>,
    ) -> Self {
        let Some(boundary) = boundary else {
            return Self::new(source, target, triangles);
        };
        let mut marks = vec![false; source.len()];
        for &v in boundary {
            if let Some(b) = marks.get_mut(v as usize) {
                *b = true;
            }
        }
        Self::with_boundary(source, target, triangles, &marks)
    }

    /// [`Self::new`] with the boundary vertices given (`boundary[v]`), as a mesh knows them:
    /// finding them from the edges takes a hash map of every edge.
    pub fn with_boundary(
        source: &[Complex64],
        target: &[Complex64],
        triangles: &[[u32; 3]],
        boundary: &[bool],
    ) -> Self {
        let mut per = Vec::with_capacity(triangles.len());
        let mut flipped = Vec::new();
        let mut sums = vec![0.0f64; source.len()];
        for (t, tri) in triangles.iter().enumerate() {
            let src = tri.map(|i| source[i as usize]);
            let dst = tri.map(|i| target[i as usize]);
            let w = affine_wirtinger(src, dst);
            if w.fz.norm_sqr() - w.fzbar.norm_sqr() <= 0.0 {
                flipped.push(t);
            }
            per.push(w);
            for k in 0..3 {
                let (v, nx, pv) = (dst[k], dst[(k + 1) % 3], dst[(k + 2) % 3]);
                sums[tri[k] as usize] +=
                    crate::cross(nx - v, pv - v).atan2(crate::dot(nx - v, pv - v));
            }
        }
        Self {
            triangles: per,
            flipped,
            angle_sums: sums
                .iter()
                .enumerate()
                .map(|(v, &s)| (!boundary.get(v).copied().unwrap_or(false)).then_some(s))
                .collect(),
        }
    }

    /// Interior vertices whose angle sum differs from `2π` by more than `tol`.
    pub fn bad_vertices(&self, tol: f64) -> Vec<usize> {
        self.angle_sums
            .iter()
            .enumerate()
            .filter_map(|(i, s)| {
                s.filter(|s| (s - std::f64::consts::TAU).abs() > tol)
                    .map(|_| i)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use std::f64::consts::{PI, TAU};

    #[test]
    fn identity_is_undistorted() {
        let d = PointDistortion::new(Wirtinger {
            fz: c(1.0, 0.0),
            fzbar: c(0.0, 0.0),
        });
        assert_eq!((d.k, d.sigma, d.big_sigma, d.tau), (0.0, 1.0, 1.0, 1.0));
        assert!(d.orientation_preserving);
    }

    #[test]
    fn affine_map_gives_its_singular_values() {
        // J = [[3, 1], [0, 2]]: singular values from the SVD of a 2x2 matrix.
        let j = [[3.0, 1.0], [0.0, 2.0]];
        let src = [c(0.0, 0.0), c(1.0, 0.0), c(0.0, 1.0)];
        let apply = |z: Complex64| {
            c(
                j[0][0] * z.re + j[0][1] * z.im,
                j[1][0] * z.re + j[1][1] * z.im,
            )
        };
        let w = affine_wirtinger(src, src.map(apply));
        let d = PointDistortion::new(w);
        let m = nalgebra::Matrix2::new(j[0][0], j[0][1], j[1][0], j[1][1]);
        let sv = m.singular_values();
        let (hi, lo) = (sv.max(), sv.min());
        assert!((d.big_sigma - hi).abs() < 1e-12 && (d.sigma - lo).abs() < 1e-12);
        assert!((d.k - (hi - lo) / (hi + lo)).abs() < 1e-12);
        assert!((d.tau - hi.max(1.0 / lo)).abs() < 1e-12);
        // Wirtinger derivatives from the Jacobian: f_z = ((a+d) + i(c-b))/2, f_z̄ = ((a-d) + i(c+b))/2.
        assert!((w.fz - c(2.5, -0.5)).norm() < 1e-12 && (w.fzbar - c(0.5, 0.5)).norm() < 1e-12);
    }

    #[test]
    fn summary_and_bounds() {
        let ws = [
            Wirtinger {
                fz: c(1.0, 0.0),
                fzbar: c(0.0, 0.0),
            },
            Wirtinger {
                fz: c(0.0, 2.0),
                fzbar: c(0.5, 0.0),
            },
            Wirtinger {
                fz: c(0.3, 0.0),
                fzbar: c(0.0, 0.4),
            },
        ];
        let s = DistortionSummary::of(&ws);
        assert_eq!(s.non_injective, 1);
        assert!((s.sigma_min + 0.1).abs() < 1e-12 && s.argmin_sigma == 2);
        assert!((s.sigma_max - 2.5).abs() < 1e-12 && s.argmax_big_sigma == 1);
        assert!(s.tau_max.is_infinite());
        let b = Bounds {
            sigma: 0.2,
            big_sigma: 5.0,
            k: 0.7,
        };
        assert!(b.is_valid());
        assert!(!s.within(&b, 0.0));
        assert!(DistortionSummary::of(&ws[..2]).within(&b, 0.0));
        assert!(
            !Bounds {
                sigma: 0.0,
                big_sigma: 1.0,
                k: 0.5
            }
            .is_valid()
        );
        assert!(
            !Bounds {
                sigma: 1.0,
                big_sigma: 1.0,
                k: 1.0
            }
            .is_valid()
        );
    }

    /// A fan of `m` triangles around the origin on the unit circle, center vertex 0.
    fn fan(m: usize) -> (Vec<Complex64>, Vec<[u32; 3]>) {
        let mut v = vec![c(0.0, 0.0)];
        v.extend((0..m).map(|k| Complex64::from_polar(1.0, TAU * k as f64 / m as f64)));
        let t = (0..m as u32)
            .map(|k| [0, 1 + k, 1 + (k + 1) % m as u32])
            .collect();
        (v, t)
    }

    #[test]
    fn identity_pl_map_has_no_flips_and_full_angles() {
        let (v, t) = fan(8);
        let d = PlDistortion::new(&v, &v, &t);
        assert!(d.flipped.is_empty());
        assert!((d.angle_sums[0].unwrap() - TAU).abs() < 1e-12);
        assert!(d.angle_sums[1..].iter().all(Option::is_none));
        assert!(d.bad_vertices(1e-9).is_empty());
    }

    #[test]
    fn squaring_map_has_angle_sum_four_pi() {
        // z -> z² on a 12-triangle fan: every triangle keeps its orientation (angles 60° -> 120°),
        // but the link winds twice around the image of the center.
        let (v, t) = fan(12);
        let img: Vec<Complex64> = v.iter().map(|z| z * z).collect();
        let d = PlDistortion::new(&v, &img, &t);
        assert!(d.flipped.is_empty());
        assert!((d.angle_sums[0].unwrap() - 2.0 * TAU).abs() < 1e-9);
        assert_eq!(d.bad_vertices(1e-6), vec![0]);
    }

    #[test]
    fn folded_map_reports_flips() {
        // Reflect the upper half of the fan across the real axis: the upper triangles fold onto
        // the lower ones and flip.
        let (v, t) = fan(8);
        let img: Vec<Complex64> = v
            .iter()
            .map(|z| if z.im > 0.0 { z.conj() } else { *z })
            .collect();
        let d = PlDistortion::new(&v, &img, &t);
        assert_eq!(d.flipped, vec![0, 1, 2, 3]);
        // The image triangles cancel: the angle sum around the center is 0 instead of 2π.
        assert!(d.angle_sums[0].unwrap().abs() < 1e-9);
        assert_eq!(d.bad_vertices(1e-6), vec![0]);
        let _ = PI;
    }

    /// The boundary a mesh knows (its boundary loop) is the one the edges give: the fast path
    /// of the certificate equals the general one on a bent bar.
    #[test]
    fn a_mesh_boundary_gives_the_same_pl_distortion() {
        let (disc, g) = crate::spaces::test_bend::bent(200.0);
        let (src, tris) = (disc.mesh.vertices(), disc.mesh.triangles());
        let dst = g.eval_many(src);
        let mut flags = vec![false; src.len()];
        for &v in disc.mesh.boundary() {
            flags[v as usize] = true;
        }
        assert_eq!(flags, boundary_vertices(tris, src.len()));
        assert_eq!(
            PlDistortion::with_boundary(src, &dst, tris, &flags),
            PlDistortion::new(src, &dst, tris)
        );
    }
}
