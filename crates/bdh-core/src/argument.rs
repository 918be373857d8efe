//! Argument extraction (Section 6.3, Algorithm 4): a branch `θ_i` of `arg g_z` on the boundary
//! samples that the logarithmic spaces can fit, with every zero of `g_z` inside the domain
//! "pushed" to the nearest boundary sample.
//!
//! - `Γ = g_z` when g is harmonic (closed form through `C'`, `C''`); otherwise `Γ` is the
//!   least-squares holomorphic fit (30), `min Σ_A |Γ(p_i) - g_z(p_i)|²`, with `Γ = Σ C_j γ_j`.
//! - Zeros of `Γ`, triangle by triangle. A triangle with centroid `c` and circumradius-like
//!   `ρ = max |corner - c|` has no zero when `|Γ(c)| > |Γ'(c)| ρ + ½ M ρ²`, where
//!   `M >= max |Γ''|` over the disk `|z - c| <= ρ` comes from `|B_j| >= |z_j - c| - ρ` in the
//!   closed forms of `C''_j` (or `C'''_j`). Otherwise the argument principle (31) counts the
//!   zeros: `N = (1/2π) Σ Arg(Γ(w_{k+1}) / Γ(w_k))` around the triangle, each edge subdivided
//!   until every step turns by less than π/4, which makes the integer exact. Zeros are located by
//!   Newton's method, triangles with several zeros are split.
//! - `Δθ_i = Arg(Γ(p_{i+1}) / Γ(p_i))`; for each zero, `2π` is subtracted at the closest boundary
//!   sample; `θ_1 = Arg Γ(p_1)`, `θ_i = θ_{i-1} + Δθ_{i-1}`. The increments then sum to 0.
//! - The winding number of `g_z` along the boundary samples is reported beside the zero count:
//!   for a non-harmonic g the fit (30) can grow a spurious zero at the boundary. Where they
//!   disagree, the winding number decides (see [`ArgumentExtraction::adjusted`]).

use std::f64::consts::{PI, TAU};

use num_complex::Complex64;

use crate::cauchy::{self, Order};
use crate::mesh::Mesh;

/// A holomorphic function in Cauchy coordinates: `Γ = Σ C_j c_j` (`Order::Value`) or
/// `Γ = Σ C'_j c_j` (`Order::First`, the derivative of a Cauchy-coordinate map).
#[derive(Debug, Clone, PartialEq)]
pub struct CauchyFunction {
    pub cage: Vec<Complex64>,
    pub coeffs: Vec<Complex64>,
    pub order: Order,
}

impl CauchyFunction {
    fn next(order: Order) -> Order {
        match order {
            Order::Value => Order::First,
            _ => Order::Second,
        }
    }

    /// `Γ(z)`.
    pub fn eval(&self, z: Complex64) -> Complex64 {
        cauchy::eval(&self.cage, &self.coeffs, z, self.order)
    }

    /// `Γ'(z)`.
    pub fn derivative(&self, z: Complex64) -> Complex64 {
        cauchy::eval(&self.cage, &self.coeffs, z, Self::next(self.order))
    }

    /// An upper bound of `|Γ''|` on the disk `|z - c| <= rho`, from `|B_j| >= δ_j = |z_j - c| - ρ`
    /// in `C''_j = (1/2πi)[1/(B_{j-1}B_j) - 1/(B_j B_{j+1})]` and its derivative
    /// `C'''_j = (1/2πi)[1/(B_{j-1}²B_j) + 1/(B_{j-1}B_j²) - 1/(B_j²B_{j+1}) - 1/(B_j B_{j+1}²)]`.
    /// Infinite when the disk reaches a cage vertex.
    pub fn second_derivative_bound(&self, c: Complex64, rho: f64) -> f64 {
        let n = self.cage.len();
        let delta: Vec<f64> = self.cage.iter().map(|z| (z - c).norm() - rho).collect();
        if delta.iter().any(|&d| d <= 0.0) {
            return f64::INFINITY;
        }
        let mut m = 0.0;
        for j in 0..n {
            let (p, d, q) = (delta[(j + n - 1) % n], delta[j], delta[(j + 1) % n]);
            let bound = match self.order {
                Order::Value => 1.0 / (p * d) + 1.0 / (d * q),
                _ => 1.0 / (p * p * d) + 1.0 / (p * d * d) + 1.0 / (d * d * q) + 1.0 / (d * q * q),
            };
            m += self.coeffs[j].norm() * bound / TAU;
        }
        m
    }
}

/// The result of Algorithm 4.
#[derive(Debug, Clone, PartialEq)]
pub struct ArgumentExtraction {
    /// `θ_i` at each boundary sample.
    pub theta: Vec<f64>,
    /// Zeros of `Γ` found inside the domain.
    pub zeros: Vec<Complex64>,
    /// Winding number of `Γ` along the polygon of boundary samples, each step refined until it
    /// turns by less than π/4: for holomorphic `Γ` the exact number of zeros inside.
    pub winding: i64,
    /// Winding number of `g_z` from its values at the boundary samples alone (principal `Arg` of
    /// consecutive ratios), as Algorithm 4 reads it.
    pub winding_at_samples: i64,
    /// `Σ Δθ_i / 2π` after the subtractions (0 when consistent).
    pub residual_turns: f64,
    /// Whether the zero count disagreed with the winding number, so that the `2π` subtractions
    /// follow the winding number instead (at the samples nearest to the deepest zeros found, or
    /// where `|g_z|` is smallest).
    pub adjusted: bool,
    /// Triangles that needed the argument principle (the sufficient condition failed).
    pub triangles_integrated: usize,
}

/// The change of `arg Γ` along the segment `[a, b]`, subdivided until each step turns by less
/// than π/4 (so no turn is lost to the principal branch). `None` where `Γ` vanishes at a point.
fn segment(
    g: &CauchyFunction,
    a: Complex64,
    ga: Complex64,
    b: Complex64,
    gb: Complex64,
    depth: u32,
) -> Option<f64> {
    segment_refined(g, (a, ga), (b, gb), depth, false)
}

/// The bisection behind [`segment`]: at the depth limit a step of π/4 or more is accepted unless
/// `strict` (then `None`, as where `Γ` vanishes).
fn segment_refined(
    g: &CauchyFunction,
    (a, ga): (Complex64, Complex64),
    (b, gb): (Complex64, Complex64),
    depth: u32,
    strict: bool,
) -> Option<f64> {
    if ga.norm() == 0.0 || gb.norm() == 0.0 {
        return None;
    }
    let step = (gb / ga).arg();
    if step.abs() < PI / 4.0 {
        return Some(step);
    }
    if depth > 14 {
        return (!strict).then_some(step);
    }
    let m = (a + b) * 0.5;
    let gm = g.eval(m);
    Some(
        segment_refined(g, (a, ga), (m, gm), depth + 1, strict)?
            + segment_refined(g, (m, gm), (b, gb), depth + 1, strict)?,
    )
}

/// The winding number of `Γ` along the boundary through the samples `a` (counterclockwise, with
/// the polygon corners `gaps[i]` between `a[i]` and `a[i+1]`), `Γ = gamma_a` at the samples: by
/// the argument principle the number of zeros of the holomorphic `Γ` inside. `None` when a step
/// could not be resolved below π/4 (a zero on or very near the boundary).
pub fn boundary_winding(
    gamma: &CauchyFunction,
    a: &[Complex64],
    gaps: &[Vec<Complex64>],
    gamma_a: &[Complex64],
) -> Option<i64> {
    let na = a.len();
    let mut total = 0.0;
    for i in 0..na {
        let j = (i + 1) % na;
        let mut path = vec![(a[i], gamma_a[i])];
        path.extend(
            gaps.get(i)
                .into_iter()
                .flatten()
                .map(|&c| (c, gamma.eval(c))),
        );
        path.push((a[j], gamma_a[j]));
        for w in path.windows(2) {
            total += segment_refined(gamma, w[0], w[1], 0, true)?;
        }
    }
    Some((total / TAU).round() as i64)
}

/// Number of zeros of `gamma` inside the closed loop `pts`, by the change of argument.
fn count_zeros(gamma: &CauchyFunction, pts: &[Complex64]) -> Option<i64> {
    let n = pts.len();
    let mut total = 0.0;
    for k in 0..n {
        let (a, b) = (pts[k], pts[(k + 1) % n]);
        // Four pieces per edge to start.
        let mut prev = (a, gamma.eval(a));
        for s in 1..=4 {
            let z = a + (b - a) * (s as f64 / 4.0);
            let gz = gamma.eval(z);
            total += segment(gamma, prev.0, prev.1, z, gz, 0)?;
            prev = (z, gz);
        }
    }
    Some((total / TAU).round() as i64)
}

/// Newton's method for a zero of `Γ` from `start`.
fn newton(gamma: &CauchyFunction, start: Complex64, scale: f64) -> Complex64 {
    let mut z = start;
    for _ in 0..50 {
        let (g, d) = (gamma.eval(z), gamma.derivative(z));
        if d.norm() == 0.0 {
            break;
        }
        let step = g / d;
        let step = if step.norm() > scale {
            step * (scale / step.norm())
        } else {
            step
        };
        z -= step;
        if step.norm() < 1e-14 * (1.0 + z.norm()) {
            break;
        }
    }
    z
}

/// How often a triangle holding several zeros is split before they are taken as one cluster
/// at its centroid (a multiple zero stays one point however small the triangle).
const SPLIT_DEPTH: u32 = 6;

/// How often a triangle holding one zero is split when Newton leaves it: each split halves its
/// size, so the zero is then placed to within 2⁻⁴⁰ of the mesh triangle's size.
const LOCATE_DEPTH: u32 = 40;

/// Whether `z` lies in triangle `tri` (either orientation), up to rounding.
fn contains(tri: &[Complex64; 3], z: Complex64) -> bool {
    let cross = |a: Complex64, b: Complex64| (a.conj() * b).im;
    let area = cross(tri[1] - tri[0], tri[2] - tri[0]);
    let slack = -1e-12 * area.abs();
    (0..3).all(|k| cross(tri[(k + 1) % 3] - tri[k], z - tri[k]) * area.signum() >= slack)
}

/// Zeros of `Γ` in triangle `tri`, splitting it where it holds more than one, or where Newton
/// from its centroid leaves it.
fn zeros_in_triangle(
    gamma: &CauchyFunction,
    tri: [Complex64; 3],
    depth: u32,
    out: &mut Vec<Complex64>,
) {
    let Some(count) = count_zeros(gamma, &tri) else {
        // Γ vanishes exactly at a sample point of the boundary of the triangle.
        for p in tri {
            if gamma.eval(p).norm() == 0.0 {
                out.push(p);
                return;
            }
        }
        out.push((tri[0] + tri[1] + tri[2]) / 3.0);
        return;
    };
    if count <= 0 {
        return;
    }
    let c = (tri[0] + tri[1] + tri[2]) / 3.0;
    let size = tri.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
    if count == 1 {
        // Newton from the centroid may run to another zero outside: then the triangle is
        // split until Newton stays inside or the triangle is as small as the zero's position
        // needs to be.
        let z = newton(gamma, c, size);
        if contains(&tri, z) {
            out.push(z);
            return;
        }
        if depth >= LOCATE_DEPTH {
            out.push(c);
            return;
        }
    } else if depth >= SPLIT_DEPTH {
        for _ in 0..count {
            let z = newton(gamma, c, size);
            out.push(if contains(&tri, z) { z } else { c });
        }
        return;
    }
    let m = [
        (tri[0] + tri[1]) * 0.5,
        (tri[1] + tri[2]) * 0.5,
        (tri[2] + tri[0]) * 0.5,
    ];
    for sub in [
        [tri[0], m[0], m[2]],
        [m[0], tri[1], m[1]],
        [m[2], m[1], tri[2]],
        [m[0], m[1], m[2]],
    ] {
        zeros_in_triangle(gamma, sub, depth + 1, out);
    }
}

/// Zeros of `Γ` over the mesh, and how many triangles needed the argument principle.
pub fn find_zeros(gamma: &CauchyFunction, mesh: &Mesh) -> (Vec<Complex64>, usize) {
    let candidates = (0..mesh.triangles().len()).filter(|&t| {
        let tri = mesh.corners(t);
        let c = (tri[0] + tri[1] + tri[2]) / 3.0;
        let rho = tri.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
        let (g, d) = (gamma.eval(c), gamma.derivative(c));
        let m = gamma.second_derivative_bound(c, rho);
        g.norm() <= d.norm() * rho + 0.5 * m * rho * rho
    });
    collect_zeros(gamma, mesh, candidates)
}

/// The argument principle on the triangles that fail the skip test, zeros deduplicated.
fn collect_zeros(
    gamma: &CauchyFunction,
    mesh: &Mesh,
    candidates: impl Iterator<Item = usize>,
) -> (Vec<Complex64>, usize) {
    let mut zeros: Vec<(usize, Complex64)> = Vec::new();
    let mut integrated = 0;
    for t in candidates {
        let tri = mesh.corners(t);
        integrated += 1;
        let mut found = Vec::new();
        zeros_in_triangle(gamma, tri, 0, &mut found);
        zeros.extend(found.into_iter().map(|z| (t, z)));
    }
    // A zero on a shared edge or vertex can be found from two triangles.
    let scale = mesh
        .vertices()
        .iter()
        .fold(0.0f64, |s, v| s.max(v.norm()))
        .max(1.0);
    // Multiple zeros found in one triangle are kept (a double zero counts twice).
    let mut unique: Vec<(usize, Complex64)> = Vec::new();
    for (t, z) in zeros {
        if unique
            .iter()
            .all(|(ut, u)| *ut == t || (u - z).norm() > 1e-9 * scale)
        {
            unique.push((t, z));
        }
    }
    (unique.into_iter().map(|x| x.1).collect(), integrated)
}

/// The skip test of [`find_zeros`] precomputed for one mesh, cage and order of `Γ`: at every
/// triangle's centroid the rows of `Γ` and `Γ'` and the geometric factors of the bound `M`, so
/// that the test for a new `Γ` (every drag) is three matrix-vector products instead of
/// `O(n)` distance evaluations per triangle.
#[derive(Debug, Clone)]
pub struct SkipTest {
    order: Order,
    rho: Vec<f64>,
    value: std::sync::Arc<nalgebra::DMatrix<Complex64>>,
    derivative: std::sync::Arc<nalgebra::DMatrix<Complex64>>,
    /// `M_t = Σ_j |c_j| bound[t, j]` (the factors of [`CauchyFunction::second_derivative_bound`]
    /// divided by 2π); triangles whose disk reaches a cage vertex are marked in `reaches`.
    bound: nalgebra::DMatrix<f64>,
    reaches: Vec<bool>,
}

impl SkipTest {
    /// For `mesh` and `cage`, with `value` and `derivative` the Cauchy matrices of orders
    /// `order` and the next at the mesh's barycenters.
    pub fn new(
        cage: &[Complex64],
        mesh: &Mesh,
        order: Order,
        value: std::sync::Arc<nalgebra::DMatrix<Complex64>>,
        derivative: std::sync::Arc<nalgebra::DMatrix<Complex64>>,
    ) -> Self {
        let nt = mesh.triangles().len();
        let n = cage.len();
        let mut rho = Vec::with_capacity(nt);
        let mut bound = nalgebra::DMatrix::zeros(nt, n);
        let mut reaches = vec![false; nt];
        for t in 0..nt {
            let tri = mesh.corners(t);
            let c = (tri[0] + tri[1] + tri[2]) / 3.0;
            let r = tri.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
            rho.push(r);
            let delta: Vec<f64> = cage.iter().map(|z| (z - c).norm() - r).collect();
            if delta.iter().any(|&d| d <= 0.0) {
                reaches[t] = true;
                continue;
            }
            for j in 0..n {
                let (p, d, q) = (delta[(j + n - 1) % n], delta[j], delta[(j + 1) % n]);
                bound[(t, j)] = match order {
                    Order::Value => 1.0 / (p * d) + 1.0 / (d * q),
                    _ => {
                        1.0 / (p * p * d)
                            + 1.0 / (p * d * d)
                            + 1.0 / (d * d * q)
                            + 1.0 / (d * q * q)
                    }
                } / TAU;
            }
        }
        Self {
            order,
            rho,
            value,
            derivative,
            bound,
            reaches,
        }
    }

    /// The order of `Γ` this test is for.
    pub fn order(&self) -> Order {
        self.order
    }
}

/// [`find_zeros`] with the skip test precomputed; the same zeros.
pub fn find_zeros_with(
    gamma: &CauchyFunction,
    mesh: &Mesh,
    skip: &SkipTest,
) -> (Vec<Complex64>, usize) {
    assert_eq!(gamma.order, skip.order, "a skip test for the order of Γ");
    assert_eq!(
        gamma.coeffs.len(),
        skip.bound.ncols(),
        "a skip test for the cage of Γ"
    );
    let g = cauchy::apply(&skip.value, &gamma.coeffs);
    let d = cauchy::apply(&skip.derivative, &gamma.coeffs);
    let abs: Vec<f64> = gamma.coeffs.iter().map(|c| c.norm()).collect();
    let (nt, n) = skip.bound.shape();
    let mut m = vec![0.0; nt];
    faer::linalg::matmul::matmul(
        faer::MatMut::from_column_major_slice_mut(&mut m, nt, 1),
        faer::Accum::Replace,
        faer::MatRef::from_column_major_slice(skip.bound.as_slice(), nt, n),
        faer::MatRef::from_column_major_slice(&abs, n, 1),
        1.0,
        faer::Par::Seq,
    );
    let candidates = (0..nt).filter(|&t| {
        let rho = skip.rho[t];
        skip.reaches[t] || g[t].norm() <= d[t].norm() * rho + 0.5 * m[t] * rho * rho
    });
    collect_zeros(gamma, mesh, candidates)
}

/// Algorithm 4 on boundary samples `a` (counterclockwise), from `Γ` and the reference's `g_z` at
/// the samples.
pub fn extract(
    gamma: &CauchyFunction,
    mesh: &Mesh,
    a: &[Complex64],
    gaps: &[Vec<Complex64>],
    gz_a: &[Complex64],
) -> ArgumentExtraction {
    let (zeros, triangles_integrated) = find_zeros(gamma, mesh);
    let gamma_a: Vec<Complex64> = a.iter().map(|&p| gamma.eval(p)).collect();
    branch(gamma, zeros, triangles_integrated, a, &gamma_a, gaps, gz_a)
}

/// The second half of Algorithm 4, for zeros already found: the increments with `2π` subtracted
/// at the sample nearest to each zero, summed into `θ`. `gaps[i]` lists the polygon corners
/// between `p_i` and `p_{i+1}`: each increment follows the boundary through them. `gamma_a` is
/// `Γ` at the samples.
pub fn branch(
    gamma: &CauchyFunction,
    zeros: Vec<Complex64>,
    triangles_integrated: usize,
    a: &[Complex64],
    gamma_a: &[Complex64],
    gaps: &[Vec<Complex64>],
    gz_a: &[Complex64],
) -> ArgumentExtraction {
    let na = a.len();
    debug_assert_eq!(gamma_a.len(), na, "Γ at every sample");
    let turns = |v: &[Complex64]| -> f64 {
        (0..na).map(|i| (v[(i + 1) % na] / v[i]).arg()).sum::<f64>() / TAU
    };
    let winding_at_samples = turns(gz_a).round() as i64;
    // Δθ_i = Arg(Γ(p_{i+1}) / Γ(p_i)), refined along the boundary so no turn is lost.
    let mut delta: Vec<f64> = (0..na)
        .map(|i| {
            let j = (i + 1) % na;
            let mut path = vec![(a[i], gamma_a[i])];
            path.extend(
                gaps.get(i)
                    .into_iter()
                    .flatten()
                    .map(|&c| (c, gamma.eval(c))),
            );
            path.push((a[j], gamma_a[j]));
            path.windows(2)
                .map(|w| {
                    segment(gamma, w[0].0, w[0].1, w[1].0, w[1].1, 0)
                        .unwrap_or_else(|| (w[1].1 / w[0].1).arg())
                })
                .sum()
        })
        .collect();
    let winding = (delta.iter().sum::<f64>() / TAU).round() as i64;
    let nearest = |z: Complex64| {
        (0..na)
            .min_by(|&i, &j| (a[i] - z).norm().total_cmp(&(a[j] - z).norm()))
            .unwrap_or(0)
    };
    let adjusted = zeros.len() as i64 != winding;
    let mut places: Vec<usize> = zeros.iter().map(|&z| nearest(z)).collect();
    if adjusted {
        // Keep the zeros deepest inside; spurious ones sit at the boundary.
        let mut by_depth: Vec<(f64, usize)> = zeros
            .iter()
            .zip(&places)
            .map(|(z, &i)| ((a[i] - z).norm(), i))
            .collect();
        by_depth.sort_by(|x, y| y.0.total_cmp(&x.0));
        places = by_depth
            .iter()
            .take(winding.max(0) as usize)
            .map(|x| x.1)
            .collect();
    }
    for &i in &places {
        delta[i] -= TAU;
    }
    // Too few zeros found (or a negative winding): close the branch where |Γ| is smallest.
    let missing = winding - places.len() as i64;
    if missing != 0 {
        let weakest = (0..na)
            .min_by(|&i, &j| gamma_a[i].norm().total_cmp(&gamma_a[j].norm()))
            .unwrap_or(0);
        delta[weakest] -= TAU * missing as f64;
    }
    let residual_turns = delta.iter().sum::<f64>() / TAU;
    let mut theta = Vec::with_capacity(na);
    theta.push(gamma_a.first().map_or(0.0, |g| g.arg()));
    for i in 1..na {
        theta.push(theta[i - 1] + delta[i - 1]);
    }
    ArgumentExtraction {
        theta,
        zeros,
        winding,
        winding_at_samples,
        residual_turns,
        adjusted,
        triangles_integrated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use crate::cage::{Cage, CageParams};
    use crate::mesh::MeshParams;
    use crate::polygon::Polygon;
    use crate::samples::BoundarySamples;

    fn disk() -> (Polygon, Cage, Mesh) {
        let pts: Vec<[f64; 2]> = (0..64)
            .map(|k| {
                let t = TAU * k as f64 / 64.0;
                [t.cos(), t.sin()]
            })
            .collect();
        let p = Polygon::new(&pts).unwrap();
        let cage = Cage::offset(&p, &CageParams::default()).unwrap();
        let mesh = Mesh::build(
            &p,
            &MeshParams {
                triangles: 2000,
                ..Default::default()
            },
        )
        .unwrap();
        (p, cage, mesh)
    }

    /// Γ = derivative of the Cauchy-coordinate interpolant of `f` on the cage.
    fn derivative_of(cage: &Cage, f: impl Fn(Complex64) -> Complex64) -> CauchyFunction {
        CauchyFunction {
            cage: cage.vertices().to_vec(),
            coeffs: cage.vertices().iter().map(|&z| f(z)).collect(),
            order: Order::First,
        }
    }

    #[test]
    fn the_precomputed_skip_test_finds_the_same_zeros() {
        let (_, cage, mesh) = disk();
        let b = mesh.barycenters();
        let z = cage.vertices().to_vec();
        for (gamma, order) in [
            (
                derivative_of(&cage, |z| (z - 0.3) * (z - 0.3) * (z + 0.2)),
                Order::First,
            ),
            (
                CauchyFunction {
                    cage: z.clone(),
                    coeffs: z.iter().map(|&w| (w - 0.1) * (w + 0.4)).collect(),
                    order: Order::Value,
                },
                Order::Value,
            ),
        ] {
            let next = if order == Order::Value {
                Order::First
            } else {
                Order::Second
            };
            let skip = SkipTest::new(
                &z,
                &mesh,
                order,
                std::sync::Arc::new(cauchy::matrix(&z, &b, order)),
                std::sync::Arc::new(cauchy::matrix(&z, &b, next)),
            );
            let (a, na) = find_zeros(&gamma, &mesh);
            let (z, nz) = find_zeros_with(&gamma, &mesh, &skip);
            assert_eq!(na, nz);
            assert_eq!(a.len(), z.len());
            for (x, y) in a.iter().zip(&z) {
                assert!((x - y).norm() < 1e-12, "{x} vs {y}");
            }
            assert!(!a.is_empty(), "the test functions have zeros in the disk");
        }
    }

    #[test]
    fn boundary_winding_counts_the_zeros_inside() {
        let (p, cage, _) = disk();
        let a = BoundarySamples::uniform(&p, 200).points;
        for (f, zeros) in [
            (derivative_of(&cage, |z| (z - 0.05) * (z - 0.05)), 1),
            (
                derivative_of(&cage, |z| (z - 0.2) * (z - 0.2) * (z + 0.3)),
                2,
            ),
            (derivative_of(&cage, |z| z * 0.5 + z * z * z * 0.1), 0),
        ] {
            let ga: Vec<Complex64> = a.iter().map(|&z| f.eval(z)).collect();
            assert_eq!(boundary_winding(&f, &a, &[], &ga), Some(zeros));
        }
    }

    #[test]
    fn second_derivative_bound_is_an_upper_bound() {
        let (_, cage, _) = disk();
        let g = derivative_of(&cage, |z| (z - 0.3) * (z - 0.3) * (z + 0.2));
        let c0 = c(0.2, 0.1);
        let m = g.second_derivative_bound(c0, 0.1);
        for k in 0..16 {
            let z = c0 + Complex64::from_polar(0.1, TAU * k as f64 / 16.0);
            let h = 1e-4;
            let second = (g.derivative(z + h) - g.derivative(z - h)) / (2.0 * h);
            assert!(second.norm() <= m, "{} > {m}", second.norm());
        }
    }

    #[test]
    fn one_zero_of_a_square_near_its_center() {
        // g = (z - 0.05)²: g_z = 2(z - 0.05), one zero at 0.05; boundary image turns twice.
        let (p, cage, mesh) = disk();
        let gamma = derivative_of(&cage, |z| (z - 0.05) * (z - 0.05));
        let a = BoundarySamples::uniform(&p, 400).points;
        let gz: Vec<Complex64> = a.iter().map(|&z| gamma.eval(z)).collect();
        let ex = extract(&gamma, &mesh, &a, &[], &gz);
        assert_eq!(ex.zeros.len(), 1, "{:?}", ex.zeros);
        // Γ interpolates 2(z - 0.05) through the cage only up to O(h²): the zero moves slightly.
        assert!(gamma.eval(ex.zeros[0]).norm() < 1e-12, "Newton converged");
        assert!(
            (ex.zeros[0] - c(0.05, 0.0)).norm() < 1e-3,
            "{}",
            ex.zeros[0]
        );
        assert_eq!(ex.winding, 1);
        assert!(!ex.adjusted);
        assert!(ex.residual_turns.abs() < 1e-9);
        // The sufficient condition skips most triangles (the rest go through (31)).
        assert!(
            ex.triangles_integrated < mesh.triangles().len() / 3,
            "{}",
            ex.triangles_integrated
        );
        // θ is continuous between consecutive samples except at the pushed zero.
        let jumps = (1..a.len())
            .filter(|&i| (ex.theta[i] - ex.theta[i - 1]).abs() > 1.0)
            .count();
        assert_eq!(jumps, 1);
    }

    /// Newton from the triangle's centroid runs to the zero outside (nearer the centroid): the
    /// zero inside is found by splitting, and lies in the triangle.
    #[test]
    fn a_zero_is_located_in_its_triangle_when_newton_runs_out() {
        let (_, cage, _) = disk();
        let (z0, z1) = (c(0.45, 0.02), c(0.3, 0.28));
        let s = z0 + z1;
        let gamma = derivative_of(&cage, |z| z * z * z / 3.0 - s * z * z / 2.0 + z0 * z1 * z);
        let tri = [c(0.0, 0.0), c(0.5, 0.0), c(0.0, 0.5)];
        assert_eq!(count_zeros(&gamma, &tri), Some(1));
        let centroid = (tri[0] + tri[1] + tri[2]) / 3.0;
        let wandered = newton(&gamma, centroid, 0.3);
        assert!(
            !contains(&tri, wandered),
            "the setup: Newton leaves ({wandered})"
        );
        let mut out = Vec::new();
        zeros_in_triangle(&gamma, tri, 0, &mut out);
        assert_eq!(out.len(), 1);
        // Γ is the Cauchy coordinates' approximation of g' on the disk's cage: its zero is near z0.
        assert!(
            contains(&tri, out[0]) && (out[0] - z0).norm() < 5e-3,
            "{out:?}"
        );
    }

    #[test]
    fn several_zeros_and_none() {
        let (p, cage, mesh) = disk();
        let a = BoundarySamples::uniform(&p, 400).points;
        // Zeros of g_z = 3(z - 0.3)(z + 0.3)... with g = z³ - 0.27 z: g_z = 3z² - 0.27 = 3(z² - 0.09).
        let gamma = derivative_of(&cage, |z| z * z * z - 0.27 * z);
        let gz: Vec<Complex64> = a.iter().map(|&z| gamma.eval(z)).collect();
        let ex = extract(&gamma, &mesh, &a, &[], &gz);
        let mut zs = ex.zeros.clone();
        zs.sort_by(|x, y| x.re.total_cmp(&y.re));
        assert_eq!(zs.len(), 2, "{zs:?}");
        assert!(
            (zs[0] + 0.3).norm() < 2e-3 && (zs[1] - 0.3).norm() < 2e-3,
            "{zs:?}"
        );
        assert_eq!(ex.winding, 2);
        assert!(ex.residual_turns.abs() < 1e-9);
        // A double zero: g = (z - 0.1)³, g_z = 3(z - 0.1)².
        let gamma = derivative_of(&cage, |z| (z - 0.1) * (z - 0.1) * (z - 0.1));
        let gz: Vec<Complex64> = a.iter().map(|&z| gamma.eval(z)).collect();
        let ex = extract(&gamma, &mesh, &a, &[], &gz);
        assert_eq!(ex.winding, 2);
        assert_eq!(ex.zeros.len(), 2, "{:?}", ex.zeros);
        // No zeros: g = e^z.
        let gamma = derivative_of(&cage, |z| z.exp());
        let gz: Vec<Complex64> = a.iter().map(|&z| gamma.eval(z)).collect();
        let ex = extract(&gamma, &mesh, &a, &[], &gz);
        assert!(ex.zeros.is_empty() && ex.winding == 0);
        assert!(ex.triangles_integrated < mesh.triangles().len() / 3);
    }
}
