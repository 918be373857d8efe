//! The methods Levi & Weber compare against (their Section 7), on the same scenes and bounds as
//! the spaces, each returning a piecewise-linear map of the mesh with the checks the paper
//! reports: flipped triangles, vertex angle sums, the turning number of the boundary's image,
//! the bounds on the triangles, and iterations.
//!
//! - [`chen15`]: Chen & Weber 2015, the same constraints on harmonic maps of the spaces'
//!   Cauchy basis, imposed at the boundary samples, frames from the identity.
//! - [`kovalsky15`]: Kovalsky, Galun & Lipman 2015, alternating projection between the
//!   piecewise-linear maps (a prefactored linear solve) and the bounded-distortion set
//!   (per-triangle, in closed form), with the isometric bounds added as in Section 7.
//! - [`lipman12`]: the convexified bounded-distortion constraints of Lipman 2012 on each
//!   triangle, around local frames, with the energy (32); the frames start from the identity
//!   and follow each result, for the paper's iteration count ([`Method::max_iterations`]).
//! - [`aigerman13`]: Aigerman & Lipman 2013, the same convex programs around the current
//!   Jacobians, from the reference's, until the map stops changing.
//!
//! None of them guarantees the bounds or local injectivity: that is what the report measures.

pub mod aigerman13;
pub mod chen15;
pub mod kovalsky15;
pub mod lipman12;

use std::f64::consts::TAU;

use num_complex::Complex64;

use crate::distortion::{Bounds, PlDistortion};
use crate::export::MeshCertificate;
use crate::mesh::Mesh;
use crate::spaces::l_psi::PositionalConstraint;

/// A baseline method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Chen15,
    Lipman12,
    Aigerman13,
    Kovalsky15,
}

impl Method {
    pub fn name(&self) -> &'static str {
        match self {
            Method::Chen15 => "chen15",
            Method::Lipman12 => "lipman12",
            Method::Aigerman13 => "aigerman13",
            Method::Kovalsky15 => "kovalsky15",
        }
    }

    /// The paper's iteration cap: 25 for the frame methods started at the identity, 300 for
    /// the projection methods.
    pub fn max_iterations(&self) -> usize {
        match self {
            Method::Chen15 | Method::Lipman12 => 25,
            Method::Aigerman13 | Method::Kovalsky15 => 300,
        }
    }
}

/// What a baseline needs: the mesh, the reference at its vertices, the positional constraints,
/// the bounds, and a vertex to hold in place when nothing else fixes the translation.
pub struct BaselineInput<'a> {
    pub mesh: &'a Mesh,
    pub reference: &'a [Complex64],
    pub handles: &'a [PositionalConstraint],
    pub bounds: &'a Bounds,
    pub anchor: usize,
}

impl BaselineInput<'_> {
    /// The vertices held at their targets: the positional constraints, else the anchor at
    /// its reference position (the fits only fix the map up to a translation).
    pub fn pinned(&self) -> Vec<(usize, Complex64)> {
        if self.handles.is_empty() {
            vec![(self.anchor, self.reference[self.anchor])]
        } else {
            self.handles
                .iter()
                .map(|h| (h.vertex as usize, h.target))
                .collect()
        }
    }
}

/// Runs `method` on `input` (whose mesh, reference and bounds are those of `disc` and `g`).
/// Chen15's programs have few dense columns and a cone per sample, the structure of the spaces'
/// programs: they go through `solver`. The mesh methods' programs are sparse and as large as
/// the mesh: clarabel's.
pub fn run(
    method: Method,
    disc: &crate::spaces::Discretization,
    g: &dyn crate::reference::ReferenceMap,
    input: &BaselineInput<'_>,
    solver: &dyn crate::conic::ConicSolver,
    mesh_tolerance: f64,
) -> Result<BaselineResult, String> {
    let clarabel = crate::conic::Clarabel::default();
    Ok(match method {
        Method::Chen15 => chen15::project(disc, g, input, solver, mesh_tolerance),
        Method::Lipman12 => lipman12::project(input, &clarabel, mesh_tolerance),
        Method::Aigerman13 => aigerman13::project(input, &clarabel, mesh_tolerance),
        Method::Kovalsky15 => {
            kovalsky15::project(input, mesh_tolerance).map_err(|e| format!("kovalsky15: {e}"))?
        }
    })
}

/// How a baseline ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaselineStatus {
    /// The iterate stopped changing (and, for the projections, lies in the bounded-distortion
    /// set within the tolerance).
    Converged,
    /// The iteration cap was reached first.
    IterationLimit,
    /// A convex program had no solution (its frames cut the feasible set empty).
    Infeasible,
}

impl BaselineStatus {
    pub fn name(&self) -> &'static str {
        match self {
            BaselineStatus::Converged => "converged",
            BaselineStatus::IterationLimit => "iteration_limit",
            BaselineStatus::Infeasible => "infeasible",
        }
    }
}

/// A baseline's result: the deformed mesh vertices and what the paper reports of it.
#[derive(Debug, Clone)]
pub struct BaselineResult {
    pub method: Method,
    pub status: BaselineStatus,
    pub vertices: Vec<Complex64>,
    /// The harmonic map itself, for the methods in the Cauchy basis (Chen15).
    pub map: Option<crate::harmonic_map::HarmonicMap>,
    pub iterations: usize,
    pub ms: f64,
    pub report: InjectivityReport,
}

impl BaselineResult {
    /// The result of `method` ending at `vertices`, measured against `bounds`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn measured(
        method: Method,
        status: BaselineStatus,
        mesh: &Mesh,
        vertices: Vec<Complex64>,
        map: Option<crate::harmonic_map::HarmonicMap>,
        iterations: usize,
        start: std::time::Instant,
        bounds: &Bounds,
        mesh_tolerance: f64,
    ) -> Self {
        Self {
            method,
            status,
            report: InjectivityReport::new(mesh, &vertices, bounds, mesh_tolerance),
            vertices,
            map,
            iterations,
            ms: start.elapsed().as_secs_f64() * 1e3,
        }
    }
}

/// The largest distance between corresponding points of `a` and `b`.
pub(crate) fn largest_move(a: &[Complex64], b: &[Complex64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max)
}

/// Local injectivity and the bounds of a piecewise-linear map.
#[derive(Debug, Clone)]
pub struct InjectivityReport {
    /// Triangles with `det J <= 0`.
    pub flipped: usize,
    /// Interior vertices whose image angle sum is not `2π` (within 1e-6): branch points.
    pub bad_angle_vertices: usize,
    /// Turning number of the image of the boundary polygon (1 for a locally injective map of a
    /// disk).
    pub turning_number: i64,
    /// The bounds on the triangles' affine maps.
    pub mesh: MeshCertificate,
}

impl InjectivityReport {
    pub fn new(mesh: &Mesh, deformed: &[Complex64], bounds: &Bounds, tolerance: f64) -> Self {
        let pl = PlDistortion::new(mesh.vertices(), deformed, mesh.triangles());
        let bad_angle_vertices = pl
            .angle_sums
            .iter()
            .flatten()
            .filter(|&&s| (s - TAU).abs() > 1e-6)
            .count();
        Self {
            flipped: pl.flipped.len(),
            bad_angle_vertices,
            turning_number: turning_number(mesh.boundary(), deformed),
            mesh: MeshCertificate::of(&pl, bounds, tolerance),
        }
    }

    /// No flipped triangle, every interior angle sum `2π`, and turning number 1.
    pub fn locally_injective(&self) -> bool {
        self.flipped == 0 && self.bad_angle_vertices == 0 && self.turning_number == 1
    }
}

/// The turning number of the closed polyline through `deformed[loop_[i]]`: the sum of its
/// exterior angles over `2π`.
/// Image points that coincide with the previous one are skipped (their edge has no
/// direction); a polyline of fewer than three distinct points turns 0 times.
pub fn turning_number(loop_: &[u32], deformed: &[Complex64]) -> i64 {
    let mut points: Vec<Complex64> = Vec::with_capacity(loop_.len());
    for &v in loop_ {
        let p = deformed[v as usize];
        if points.last() != Some(&p) {
            points.push(p);
        }
    }
    while points.len() > 1 && points.first() == points.last() {
        points.pop();
    }
    let n = points.len();
    if n < 3 {
        return 0;
    }
    let p = |i: usize| points[i % n];
    let turn: f64 = (0..n)
        .map(|i| {
            let (a, b) = (p(i + 1) - p(i), p(i + 2) - p(i + 1));
            (b / a).arg()
        })
        .sum();
    (turn / TAU).round() as i64
}

/// Per triangle, the Wirtinger derivatives of the piecewise-linear map as linear functions of
/// the vertex positions: `f_z = Σ_k α_k u_k` and `f_z̄ = Σ_k conj(α_k) u_k`, with
/// `α_k = ∂_z φ_k = conj(∇φ_k)/2` for the hat function `φ_k` of corner k (real, so `∂_z̄ φ_k =
/// conj(α_k)`), and the triangle's area.
pub struct PlWirtinger {
    pub alpha: Vec<[Complex64; 3]>,
    pub area: Vec<f64>,
}

impl PlWirtinger {
    pub fn new(mesh: &Mesh) -> Self {
        let v = mesh.vertices();
        let (mut alpha, mut area) = (Vec::new(), Vec::new());
        for t in mesh.triangles() {
            let p = t.map(|i| v[i as usize]);
            let a = 0.5 * ((p[1] - p[0]).conj() * (p[2] - p[0])).im;
            // ∇φ_k = i (p_{k+2} − p_{k+1}) / (2a) for a counterclockwise triangle.
            alpha.push(std::array::from_fn(|k| {
                let g = Complex64::i() * (p[(k + 2) % 3] - p[(k + 1) % 3]) / (2.0 * a);
                g.conj() / 2.0
            }));
            area.push(a);
        }
        Self { alpha, area }
    }

    /// The matrix `N` of the fit `Σ_j a_j (|f_z − P_j|² + |f_z̄ − Q_j|²) = uᴴNu − 2 Re(uᴴr) + c`:
    /// `N_kl = Σ_j a_j (conj α_k α_l + α_k conj α_l) = Σ_j 2 a_j Re(conj α_k α_l)`, real (half
    /// the cotangent stiffness matrix), as `(row, column, value)` entries, both orders.
    pub fn fit_matrix(&self, mesh: &Mesh) -> Vec<(usize, usize, f64)> {
        let mut entries = Vec::with_capacity(9 * self.area.len());
        for (j, t) in mesh.triangles().iter().enumerate() {
            for (k, &vk) in t.iter().enumerate() {
                for (l, &vl) in t.iter().enumerate() {
                    let v = 2.0 * self.area[j] * (self.alpha[j][k].conj() * self.alpha[j][l]).re;
                    entries.push((vk as usize, vl as usize, v));
                }
            }
        }
        entries
    }

    /// The vector `r` of that fit for the targets `(P_j, Q_j)`: `r_k = Σ_j a_j (conj α_k P_j +
    /// α_k Q_j)`.
    pub fn fit_vector(&self, mesh: &Mesh, targets: &[(Complex64, Complex64)]) -> Vec<Complex64> {
        let mut r = vec![Complex64::new(0.0, 0.0); mesh.vertices().len()];
        for (j, t) in mesh.triangles().iter().enumerate() {
            let (pa, pb) = targets[j];
            for (k, &v) in t.iter().enumerate() {
                let a = self.alpha[j][k];
                r[v as usize] += self.area[j] * (a.conj() * pa + a * pb);
            }
        }
        r
    }

    /// `(f_z, f_z̄)` of triangle `j` under the vertex positions `u`.
    pub fn at(&self, mesh: &Mesh, j: usize, u: &[Complex64]) -> (Complex64, Complex64) {
        let t = mesh.triangles()[j];
        let (mut a, mut b) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
        for k in 0..3 {
            let x = u[t[k] as usize];
            a += self.alpha[j][k] * x;
            b += self.alpha[j][k].conj() * x;
        }
        (a, b)
    }
}

/// The nearest point, in the Frobenius norm of the Jacobian, to `(f_z, f_z̄) = (a, b)` among the
/// orientation-preserving Jacobians with `σ ≤ σ_f`, `Σ_f ≤ Σ` and `k_f ≤ k`. The Frobenius
/// norm is `s₁² + s₂²` in the signed singular values `s₁ = |a| + |b|`, `s₂ = |a| − |b|`, and the
/// rotations (the arguments of a and b) stay: the point `(s₁, s₂)` is projected onto the convex
/// polygon `σ ≤ s₂`, `s₁ ≤ Σ`, `s₂ ≤ s₁`, `(1 − k) s₁ ≤ (1 + k) s₂`.
pub fn project_bounded_distortion(
    a: Complex64,
    b: Complex64,
    bounds: &Bounds,
) -> (Complex64, Complex64) {
    let (s1, s2) = (a.norm() + b.norm(), a.norm() - b.norm());
    let c = (1.0 - bounds.k) / (1.0 + bounds.k);
    // Half-planes n·p <= d.
    let planes = [
        ([0.0, -1.0], -bounds.sigma),
        ([1.0, 0.0], bounds.big_sigma),
        ([-1.0, 1.0], 0.0),
        ([c, -1.0], 0.0),
    ];
    let inside = |p: [f64; 2]| {
        planes
            .iter()
            .all(|(n, d)| n[0] * p[0] + n[1] * p[1] <= d + 1e-12 * (1.0 + d.abs()))
    };
    let p = [s1, s2];
    if inside(p) {
        return (a, b);
    }
    let best = {
        let mut candidates = Vec::with_capacity(10);
        for (n, d) in &planes {
            let excess = (n[0] * p[0] + n[1] * p[1] - d) / (n[0] * n[0] + n[1] * n[1]);
            candidates.push([p[0] - excess * n[0], p[1] - excess * n[1]]);
        }
        for i in 0..planes.len() {
            for j in i + 1..planes.len() {
                let ((n, d), (m, e)) = (planes[i], planes[j]);
                let det = n[0] * m[1] - n[1] * m[0];
                if det.abs() > 1e-14 {
                    candidates.push([(d * m[1] - n[1] * e) / det, (n[0] * e - d * m[0]) / det]);
                }
            }
        }
        candidates
            .into_iter()
            .filter(|&q| inside(q))
            .min_by(|q, r| {
                let d = |q: [f64; 2]| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
                d(*q).total_cmp(&d(*r))
            })
            .expect("the bounded-distortion polygon is not empty")
    };
    let unit = |z: Complex64| {
        if z.norm() > 0.0 {
            z / z.norm()
        } else {
            Complex64::new(1.0, 0.0)
        }
    };
    let (na, nb) = ((best[0] + best[1]) / 2.0, (best[0] - best[1]) / 2.0);
    (unit(a) * na, unit(b) * nb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use crate::mesh::MeshParams;

    /// The Wirtinger derivatives reproduce constants (0, 0), `z` (1, 0) and `z̄` (0, 1), and
    /// agree with the affine map's derivatives from `affine_wirtinger`.
    #[test]
    fn wirtinger_coefficients_reproduce_affine_maps() {
        let poly = crate::examples::disk(24);
        let mesh = Mesh::build(
            &poly,
            &MeshParams {
                triangles: 200,
                ..Default::default()
            },
        )
        .unwrap();
        let w = PlWirtinger::new(&mesh);
        let v = mesh.vertices();
        let map = |f: &dyn Fn(Complex64) -> Complex64| v.iter().map(|&z| f(z)).collect::<Vec<_>>();
        let (one, z, zbar) = (map(&|_| c(1.0, 0.0)), map(&|z| z), map(&|z| z.conj()));
        let g = map(&|z| c(2.0, 1.0) * z + c(0.3, -0.4) * z.conj());
        for j in 0..mesh.triangles().len() {
            let close = |x: Complex64, y: Complex64| (x - y).norm() < 1e-9;
            let (a, b) = w.at(&mesh, j, &one);
            assert!(close(a, c(0.0, 0.0)) && close(b, c(0.0, 0.0)));
            let (a, b) = w.at(&mesh, j, &z);
            assert!(close(a, c(1.0, 0.0)) && close(b, c(0.0, 0.0)), "{a} {b}");
            let (a, b) = w.at(&mesh, j, &zbar);
            assert!(close(a, c(0.0, 0.0)) && close(b, c(1.0, 0.0)));
            let (a, b) = w.at(&mesh, j, &g);
            let t = mesh.triangles()[j].map(|i| i as usize);
            let want = crate::distortion::affine_wirtinger(t.map(|i| v[i]), t.map(|i| g[i]));
            assert!(close(a, want.fz) && close(b, want.fzbar));
            assert!(w.area[j] > 0.0);
        }
    }

    /// The projection leaves a point of the set alone, lands in the set, keeps the rotations,
    /// and is nearest: no sampled point of the set is closer.
    #[test]
    fn bounded_distortion_projection_is_nearest() {
        let bounds = Bounds {
            sigma: 0.3,
            big_sigma: 2.5,
            k: 0.4,
        };
        let inside = |a: Complex64, b: Complex64| {
            let d = crate::distortion::PointDistortion::new(crate::harmonic_map::Wirtinger {
                fz: a,
                fzbar: b,
            });
            d.orientation_preserving
                && d.sigma >= bounds.sigma - 1e-9
                && d.big_sigma <= bounds.big_sigma + 1e-9
                && d.k <= bounds.k + 1e-9
        };
        let (a, b) = (c(0.8, 0.6), c(0.1, 0.05));
        assert_eq!(project_bounded_distortion(a, b, &bounds), (a, b));
        let frob = |a: Complex64, b: Complex64| 2.0 * (a.norm_sqr() + b.norm_sqr());
        let mut state = 7u64;
        let mut rand = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..200 {
            let (a, b) = (c(3.0 * rand(), 3.0 * rand()), c(3.0 * rand(), 3.0 * rand()));
            let (pa, pb) = project_bounded_distortion(a, b, &bounds);
            assert!(inside(pa, pb), "{a} {b} -> {pa} {pb}");
            if pa.norm() > 1e-9 && a.norm() > 1e-9 {
                assert!(
                    (pa / pa.norm() - a / a.norm()).norm() < 1e-9,
                    "the rotation stays"
                );
            }
            let d = frob(pa - a, pb - b);
            for _ in 0..50 {
                let (qa, qb) = (c(3.0 * rand(), 3.0 * rand()), c(rand(), rand()));
                if inside(qa, qb) {
                    assert!(
                        frob(qa - a, qb - b) >= d - 1e-9,
                        "a nearer point of the set"
                    );
                }
            }
        }
    }

    #[test]
    fn the_turning_number_of_a_square_and_of_a_loop() {
        let square = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
        assert_eq!(turning_number(&[0, 1, 2, 3], &square), 1);
        assert_eq!(turning_number(&[3, 2, 1, 0], &square), -1);
        let twice: Vec<Complex64> = (0..16)
            .map(|i| Complex64::from_polar(1.0, TAU * 2.0 * i as f64 / 16.0 + 0.01 * i as f64))
            .collect();
        let order: Vec<u32> = (0..16).collect();
        assert_eq!(turning_number(&order, &twice), 2);
        // A repeated image point is skipped, not a NaN.
        assert_eq!(turning_number(&[0, 1, 1, 2, 3], &square), 1);
    }
}
