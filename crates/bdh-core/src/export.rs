//! The exported mesh: the piecewise-linear map that leaves the tool, with its own certificate and
//! the local refinement that makes it keep the bounds the smooth map keeps.
//!
//! A triangle's affine interpolant of f has the Jacobian of f averaged over the triangle, not f's
//! Jacobian anywhere, so where the smooth map rests on a bound the mesh misses it by a term of the
//! order of `|f_zz| h / |f_z|` for triangles of size h. The mesh part of the certificate measures
//! each triangle's affine map (Eqs. (4)-(5) on its `f_z`, `f_z̄`) against the bounds with a
//! tolerance that is relative for σ and Σ (`σ_T >= σ(1 - tol)`, `Σ_T <= Σ(1 + tol)`) and absolute
//! for k (`k_T <= k + tol`: for k = 0 no triangle of a curved conformal map is exactly
//! conformal), and no triangle may flip. Where the smooth map holds and a triangle misses,
//! [`export`] splits the edges of the failing triangles at their midpoints, re-triangulates
//! (constrained Delaunay, by spade), evaluates f at the new vertices and measures again, until
//! the mesh holds or a vertex budget is spent.
//!
//! f at a new vertex m, the midpoint of an edge from vertex a, is exact up to quadrature: for any
//! smooth f, `df = f_z dz + f_z̄ dz̄`, and `f_z = e^{l}` and `conj(f_z̄)` are holomorphic and known
//! in closed form, so `f(m) = f(a) + ∫_a^m f_z dz + conj(∫_a^m conj(f_z̄) dz)` by the 5-point
//! Gauss-Lobatto rule (degree 7) on the half edge.

use std::collections::HashMap;
use std::time::Instant;

use num_complex::Complex64;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use crate::certificate::Violation;
use crate::distortion::{Bounds, DistortionSummary, PlDistortion};
use crate::harmonic_map::LogHarmonicMap;
use crate::integration::gauss_lobatto;

/// The default tolerance of the mesh part: relative for σ and Σ, absolute for k.
pub const MESH_TOLERANCE: f64 = 0.02;

/// Settings of [`export`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExportSettings {
    /// See the module documentation.
    pub tolerance: f64,
    /// The most vertices the refinement may add.
    pub max_added_vertices: usize,
    /// The most rounds of splitting. A round re-triangulates, and where the map's distortion
    /// varies fast near the boundary the triangles next to the split ones can take over the
    /// failure, so a round may fix few triangles; the vertex budget is the real bound
    /// (docs/tuning.md).
    pub max_rounds: usize,
}

impl Default for ExportSettings {
    fn default() -> Self {
        Self {
            tolerance: MESH_TOLERANCE,
            max_added_vertices: 20_000,
            max_rounds: 40,
        }
    }
}

/// The certificate of a piecewise-linear map: each triangle's affine map against the bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshCertificate {
    /// Extremes over the triangles' affine maps (`count` is the number of triangles).
    pub triangles: DistortionSummary,
    /// Triangles with `det J <= 0`.
    pub flipped: usize,
    /// Triangles outside the bounds by more than the tolerance (flips included).
    pub failing: usize,
    pub tolerance: f64,
    /// No flip and every triangle within the bounds up to the tolerance.
    pub holds: bool,
    /// The triangle that misses most (set `"triangles"`), where one misses.
    pub worst: Option<Violation>,
}

impl MeshCertificate {
    /// Measures the map from `source` to `deformed` over `triangles`.
    pub fn new(
        source: &[Complex64],
        deformed: &[Complex64],
        triangles: &[[u32; 3]],
        bounds: &Bounds,
        tolerance: f64,
    ) -> Self {
        let pl = PlDistortion::new(source, deformed, triangles);
        Self::of(&pl, bounds, tolerance)
    }

    pub(crate) fn of(pl: &PlDistortion, bounds: &Bounds, tolerance: f64) -> Self {
        let summary = DistortionSummary::of(&pl.triangles);
        let failing = failing_triangles(pl, bounds, tolerance).len();
        let mut worst: Option<(f64, Violation)> = None;
        let mut consider = |excess: f64, quantity, value, bound, index| {
            if excess > tolerance && worst.as_ref().is_none_or(|w| excess > w.0) {
                worst = Some((
                    excess,
                    Violation {
                        quantity,
                        value,
                        bound,
                        set: "triangles",
                        index,
                    },
                ));
            }
        };
        if let Some(&t) = pl.flipped.first() {
            let w = pl.triangles[t];
            consider(
                f64::INFINITY,
                "injectivity",
                w.fz.norm() - w.fzbar.norm(),
                0.0,
                t,
            );
        }
        let s = &summary;
        consider(
            (bounds.sigma - s.sigma_min) / bounds.sigma,
            "sigma_min",
            s.sigma_min,
            bounds.sigma,
            s.argmin_sigma,
        );
        consider(
            (s.sigma_max - bounds.big_sigma) / bounds.big_sigma,
            "sigma_max",
            s.sigma_max,
            bounds.big_sigma,
            s.argmax_big_sigma,
        );
        consider(s.k_max - bounds.k, "k_max", s.k_max, bounds.k, s.argmax_k);
        Self {
            triangles: summary,
            flipped: pl.flipped.len(),
            failing,
            tolerance,
            holds: failing == 0,
            worst: worst.map(|w| w.1),
        }
    }

    /// One line for people.
    pub fn describe(&self) -> String {
        let s = &self.triangles;
        let base = format!(
            "{} triangles: σ_min {:.4}, Σ_max {:.4}, k_max {:.4}, {} flipped, tolerance {}",
            s.count, s.sigma_min, s.sigma_max, s.k_max, self.flipped, self.tolerance
        );
        match &self.worst {
            None => format!("mesh holds the bounds ({base})"),
            Some(v) => format!(
                "mesh misses the bounds in {} triangles, worst triangle {}: {} = {:.4} against {:.4} ({base})",
                self.failing, v.index, v.quantity, v.value, v.bound
            ),
        }
    }
}

/// Indices of the triangles outside `bounds` beyond `tolerance`, flips included.
fn failing_triangles(pl: &PlDistortion, bounds: &Bounds, tolerance: f64) -> Vec<usize> {
    pl.triangles
        .iter()
        .enumerate()
        .filter(|(_, w)| !DistortionSummary::of(std::slice::from_ref(w)).within(bounds, tolerance))
        .map(|(t, _)| t)
        .collect()
}

/// The mesh that leaves the tool.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportedMesh {
    /// Source vertices: the discretization's mesh vertices, then those the refinement added.
    pub source: Vec<Complex64>,
    /// `f` at every source vertex.
    pub deformed: Vec<Complex64>,
    pub triangles: Vec<[u32; 3]>,
    pub certificate: MeshCertificate,
    /// Vertices the refinement added.
    pub added_vertices: usize,
    /// Rounds of splitting.
    pub rounds: usize,
    /// The refinement stopped at its vertex or round budget with triangles still failing.
    pub budget_spent: bool,
    pub ms: f64,
}

/// The exported mesh of `map` on the mesh (`source`, `triangles`, boundary loop `boundary`)
/// whose vertices it sends to `deformed`: measured, and where `refine` (the smooth map holds)
/// and a triangle misses, refined locally until the mesh holds or the budget is spent.
pub fn export(
    map: &LogHarmonicMap,
    mesh: &crate::mesh::Mesh,
    deformed: &[Complex64],
    bounds: &Bounds,
    refine: bool,
    settings: &ExportSettings,
) -> ExportedMesh {
    let start = Instant::now();
    let mut source = mesh.vertices().to_vec();
    let mut deformed = deformed.to_vec();
    let mut triangles = mesh.triangles().to_vec();
    let mut boundary = mesh.boundary().to_vec();
    let mut rounds = 0;
    let mut budget_spent = false;
    loop {
        let pl = PlDistortion::new(&source, &deformed, &triangles);
        let failing = failing_triangles(&pl, bounds, settings.tolerance);
        if failing.is_empty() || !refine {
            break;
        }
        let added = source.len() - mesh.vertices().len();
        if rounds >= settings.max_rounds || added >= settings.max_added_vertices {
            budget_spent = true;
            break;
        }
        let split = Split::of(&failing, &triangles, &boundary);
        if split.edges.is_empty() {
            budget_spent = true;
            break;
        }
        let budget = settings.max_added_vertices - added;
        let edges = &split.edges[..split.edges.len().min(budget)];
        let midpoints: Vec<(u32, Complex64)> = edges
            .iter()
            .map(|&(a, b)| (a, (source[a as usize] + source[b as usize]) * 0.5))
            .collect();
        let values = values_at(map, &source, &deformed, &midpoints);
        let first_new = source.len() as u32;
        let mut new_index: HashMap<(u32, u32), u32> = HashMap::with_capacity(edges.len());
        for (k, (&edge, (_, m))) in edges.iter().zip(&midpoints).enumerate() {
            new_index.insert(edge, first_new + k as u32);
            source.push(*m);
        }
        deformed.extend(values);
        boundary = split_boundary(&boundary, &new_index);
        match triangulate(&source, &boundary) {
            Some(t) => triangles = t,
            None => {
                budget_spent = true;
                break;
            }
        }
        rounds += 1;
    }
    let certificate =
        MeshCertificate::new(&source, &deformed, &triangles, bounds, settings.tolerance);
    ExportedMesh {
        added_vertices: source.len() - mesh.vertices().len(),
        source,
        deformed,
        triangles,
        budget_spent: budget_spent && !certificate.holds,
        certificate,
        rounds,
        ms: start.elapsed().as_secs_f64() * 1e3,
    }
}

/// The edges to split: every edge of a failing triangle, as `(a, b)` with `a < b`, in a
/// deterministic order.
struct Split {
    edges: Vec<(u32, u32)>,
}

impl Split {
    fn of(failing: &[usize], triangles: &[[u32; 3]], _boundary: &[u32]) -> Self {
        let mut edges: Vec<(u32, u32)> = failing
            .iter()
            .flat_map(|&t| {
                let tri = triangles[t];
                (0..3).map(move |k| {
                    let (a, b) = (tri[k], tri[(k + 1) % 3]);
                    (a.min(b), a.max(b))
                })
            })
            .collect();
        edges.sort_unstable();
        edges.dedup();
        Self { edges }
    }
}

/// The boundary loop with each split boundary edge's midpoint between its ends.
fn split_boundary(boundary: &[u32], new_index: &HashMap<(u32, u32), u32>) -> Vec<u32> {
    let n = boundary.len();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let (a, b) = (boundary[i], boundary[(i + 1) % n]);
        out.push(a);
        if let Some(&m) = new_index.get(&(a.min(b), a.max(b))) {
            out.push(m);
        }
    }
    out
}

/// The constrained Delaunay triangulation of `points` inside the closed loop `boundary`
/// (counterclockwise triangles over our indices); `None` if the triangulator rejects a point
/// or merges two.
fn triangulate(points: &[Complex64], boundary: &[u32]) -> Option<Vec<[u32; 3]>> {
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
    let mut ours: HashMap<usize, u32> = HashMap::with_capacity(points.len());
    let mut handles = Vec::with_capacity(points.len());
    for (i, z) in points.iter().enumerate() {
        let h = cdt.insert(Point2::new(z.re, z.im)).ok()?;
        if ours.insert(h.index(), i as u32).is_some() {
            return None;
        }
        handles.push(h);
    }
    for i in 0..boundary.len() {
        let (a, b) = (boundary[i], boundary[(i + 1) % boundary.len()]);
        cdt.add_constraint(handles[a as usize], handles[b as usize]);
    }
    // Faces outside the loop: flood from the convex hull across unconstrained edges.
    let outer = outer_faces(&cdt);
    let triangles = cdt
        .inner_faces()
        .filter(|f| !outer.contains(&f.fix().index()))
        .map(|f| f.vertices().map(|v| ours[&v.fix().index()]))
        .collect();
    Some(triangles)
}

/// Indices of the inner faces that lie outside the constraint loop: those reached from the
/// convex hull without crossing a constraint edge.
fn outer_faces(
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
) -> std::collections::HashSet<usize> {
    let mut outer = std::collections::HashSet::new();
    let mut stack: Vec<_> = cdt
        .convex_hull()
        .filter(|e| !cdt.is_constraint_edge(e.as_undirected().fix()))
        .filter_map(|e| {
            [e.face(), e.rev().face()]
                .into_iter()
                .find_map(|f| f.as_inner())
        })
        .collect();
    while let Some(f) = stack.pop() {
        if !outer.insert(f.fix().index()) {
            continue;
        }
        for e in f.adjacent_edges() {
            if cdt.is_constraint_edge(e.as_undirected().fix()) {
                continue;
            }
            if let Some(g) = e.rev().face().as_inner()
                && !outer.contains(&g.fix().index())
            {
                stack.push(g);
            }
        }
    }
    outer
}

/// `f` at each `(from, m)`: `f(from) + ∫ f_z dz + conj(∫ conj(f_z̄) dz)` along the segment from
/// vertex `from` to `m`, by the 5-point Gauss-Lobatto rule on pieces short against their
/// distance to the map's cage vertices ([`crate::integration::pieces`]).
fn values_at(
    map: &LogHarmonicMap,
    source: &[Complex64],
    deformed: &[Complex64],
    targets: &[(u32, Complex64)],
) -> Vec<Complex64> {
    let (end_weight, xi, w) = gauss_lobatto(3);
    let per_piece = xi.len() + 2;
    let weights: Vec<f64> = [end_weight, end_weight].into_iter().chain(w).collect();
    // (start node, pieces) of each target.
    let mut layout = Vec::with_capacity(targets.len());
    let mut nodes = Vec::new();
    for &(from, m) in targets {
        let a = source[from as usize];
        let s = crate::integration::pieces(&map.cage, a, m);
        layout.push((nodes.len(), s));
        for k in 0..s {
            let pa = a + (m - a) * (k as f64 / s as f64);
            let pb = a + (m - a) * ((k + 1) as f64 / s as f64);
            let (mid, half) = ((pa + pb) * 0.5, (pb - pa) * 0.5);
            nodes.push(pa);
            nodes.push(pb);
            nodes.extend(xi.iter().map(|x| mid + half * *x));
        }
    }
    let d = map.derivatives_many(&nodes);
    targets
        .iter()
        .zip(&layout)
        .map(|(&(from, m), &(start, s))| {
            let a = source[from as usize];
            let half = (m - a) * (0.5 / s as f64);
            let (mut fz, mut fzbar) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
            for (wi, wk) in d[start..start + s * per_piece]
                .iter()
                .zip(weights.iter().cycle())
            {
                fz += wi.fz * *wk;
                fzbar += wi.fzbar * *wk;
            }
            deformed[from as usize] + half * fz + half.conj() * fzbar
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use crate::harmonic_map::Antiholomorphic;
    use crate::mesh::{Mesh, MeshParams};
    use crate::polygon::Polygon;

    /// `f = e^{z}` on a square cage around a unit square: `l = z` in Cauchy coordinates.
    fn exp_map() -> (LogHarmonicMap, Mesh) {
        // 32 vertices along the square's sides, counterclockwise.
        let side = |from: Complex64, to: Complex64| {
            (0..8).map(move |k| from + (to - from) * (k as f64 / 8.0))
        };
        let cage: Vec<Complex64> = side(c(-0.5, -0.5), c(1.5, -0.5))
            .chain(side(c(1.5, -0.5), c(1.5, 1.5)))
            .chain(side(c(1.5, 1.5), c(-0.5, 1.5)))
            .chain(side(c(-0.5, 1.5), c(-0.5, -0.5)))
            .collect();
        let l = cage.clone();
        let map = LogHarmonicMap {
            cage,
            l,
            anti: Antiholomorphic::Psi(vec![c(0.0, 0.0); 32]),
        };
        let square = Polygon::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]).unwrap();
        let mesh = Mesh::build(
            &square,
            &MeshParams {
                triangles: 60,
                ..Default::default()
            },
        )
        .unwrap();
        (map, mesh)
    }

    #[test]
    fn new_vertices_get_f_by_the_line_integral() {
        let (map, mesh) = exp_map();
        let deformed: Vec<Complex64> = mesh.vertices().iter().map(|z| z.exp()).collect();
        let targets: Vec<(u32, Complex64)> = (0..mesh.vertices().len() as u32)
            .map(|i| (i, mesh.vertices()[i as usize] * 0.9 + c(0.05, 0.03)))
            .collect();
        let got = values_at(&map, mesh.vertices(), &deformed, &targets);
        for ((_, m), f) in targets.iter().zip(got) {
            assert!((f - m.exp()).norm() < 1e-9, "{f} vs {}", m.exp());
        }
    }

    #[test]
    fn refinement_brings_a_coarse_mesh_within_the_bounds() {
        // e^{z} is conformal (k = 0): a coarse mesh's triangles are not, and σ, Σ of e^z on the
        // unit square are 1 and e.
        let (map, mesh) = exp_map();
        let deformed: Vec<Complex64> = mesh.vertices().iter().map(|z| z.exp()).collect();
        let bounds = Bounds {
            sigma: 1.0,
            big_sigma: std::f64::consts::E,
            k: 0.0,
        };
        let settings = ExportSettings::default();
        let before = MeshCertificate::new(
            mesh.vertices(),
            &deformed,
            mesh.triangles(),
            &bounds,
            settings.tolerance,
        );
        assert!(!before.holds, "{}", before.describe());
        let unrefined = export(&map, &mesh, &deformed, &bounds, false, &settings);
        assert_eq!(unrefined.added_vertices, 0);
        assert_eq!(unrefined.certificate, before);
        let out = export(&map, &mesh, &deformed, &bounds, true, &settings);
        assert!(out.certificate.holds, "{}", out.certificate.describe());
        assert!(out.added_vertices > 0 && !out.budget_spent);
        // Every vertex, old and new, is on e^z, and the triangles tile the square.
        for (z, f) in out.source.iter().zip(&out.deformed) {
            assert!((f - z.exp()).norm() < 1e-9);
        }
        let area: f64 = out
            .triangles
            .iter()
            .map(|t| {
                let [a, b, cc] = t.map(|i| out.source[i as usize]);
                0.5 * crate::cross(b - a, cc - a)
            })
            .sum();
        assert!((area - 1.0).abs() < 1e-12, "{area}");
        // An independent affine check of every exported triangle.
        for t in &out.triangles {
            let [a, b, cc] = t.map(|i| out.source[i as usize]);
            let [fa, fb, fc] = t.map(|i| out.deformed[i as usize]);
            let (e1, e2, w1, w2) = (b - a, cc - a, fb - fa, fc - fa);
            // J = [w1 w2][e1 e2]⁻¹ as real 2×2 matrices.
            let det_e = e1.re * e2.im - e1.im * e2.re;
            let j = [
                [
                    (w1.re * e2.im - w2.re * e1.im) / det_e,
                    (w2.re * e1.re - w1.re * e2.re) / det_e,
                ],
                [
                    (w1.im * e2.im - w2.im * e1.im) / det_e,
                    (w2.im * e1.re - w1.im * e2.re) / det_e,
                ],
            ];
            let (p, q) = (j[0][0] + j[1][1], j[1][0] - j[0][1]);
            let (r, s) = (j[0][0] - j[1][1], j[1][0] + j[0][1]);
            let (big, small) = (
                0.5 * (p.hypot(q) + r.hypot(s)),
                0.5 * (p.hypot(q) - r.hypot(s)),
            );
            assert!(small >= 1.0 - 0.02 && big <= std::f64::consts::E * 1.02);
            assert!((big - small) / (big + small) <= 0.02);
        }
    }
}
