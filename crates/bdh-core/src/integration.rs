//! Integration of `Φ' = e^{l}` along the mesh's spanning tree (Algorithm 1, line 5).
//!
//! The paper integrates with the trapezoidal rule from the anchor z0; that has been seen to flip
//! triangles on coarse meshes, so each tree edge `[a, b]` is integrated with the Gauss-Lobatto
//! rule of `q` interior nodes, exact for polynomials of degree `2q + 1`:
//! `∫_a^b F(z) dz ≈ (b - a)/2 · [w_0 (F(a) + F(b)) + Σ_k w_k F((a + b)/2 + (b - a)/2 · ξ_k)]`.
//! Its end nodes are mesh vertices, where the integrand is evaluated anyway. The integrand is
//! analytic but at the cage's vertices, where the Cauchy coordinates are singular, and a rule
//! on an interval of length h at distance δ from its nearest singularity errs by about
//! `(h / 4δ)^{2q+2}`: an edge near a cage vertex (boundary edges, at a cage offset comparable
//! to the mesh size) is split into `⌈h / (SUBINTERVAL_RATIO · δ)⌉` equal pieces, each
//! integrated by the rule, so that every piece is short against its distance to the vertices.
//! Holomorphic integrands make the result path independent, so the tree is only a schedule.

use num_complex::Complex64;

use crate::mesh::{Mesh, SpanningTree};

/// A piece of a tree edge is at most this fraction of its distance to the cage's vertices.
pub const SUBINTERVAL_RATIO: f64 = 0.5;

/// The distance from `z` to the nearest vertex of `cage`: the functions of the Cauchy
/// coordinates continue analytically across the open cage edges (on another branch of the
/// edges' logarithms) and are singular only at the cage vertices.
pub fn distance_to_vertices(cage: &[Complex64], z: Complex64) -> f64 {
    cage.iter()
        .map(|v| (v - z).norm_sqr())
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// How many equal pieces the segment `[a, b]` needs so that each is at most
/// [`SUBINTERVAL_RATIO`] of its distance to the cage's vertices (the distance of the segment
/// bounded below by its midpoint's minus half its length), capped at 64.
pub fn pieces(cage: &[Complex64], a: Complex64, b: Complex64) -> usize {
    let h = (b - a).norm();
    let delta = (distance_to_vertices(cage, (a + b) * 0.5) - 0.5 * h).max(1e-3 * h);
    ((h / (SUBINTERVAL_RATIO * delta)).ceil() as usize).clamp(1, 64)
}

/// The Gauss-Lobatto rule on `[-1, 1]` with `q` interior nodes (1 to 3; more give 3): the end
/// weight `w_0` (of `±1`), the interior nodes `ξ_k` and their weights `w_k`.
pub fn gauss_lobatto(q: usize) -> (f64, Vec<f64>, Vec<f64>) {
    match q {
        0 | 1 => (1.0 / 3.0, vec![0.0], vec![4.0 / 3.0]),
        2 => {
            let x = 1.0 / 5f64.sqrt();
            (1.0 / 6.0, vec![-x, x], vec![5.0 / 6.0, 5.0 / 6.0])
        }
        _ => {
            let x = (3.0f64 / 7.0).sqrt();
            (
                0.1,
                vec![-x, 0.0, x],
                vec![49.0 / 90.0, 32.0 / 45.0, 49.0 / 90.0],
            )
        }
    }
}

/// Quadrature nodes on every tree edge, in the tree's order: edge `e` (from `parent[v]` to the
/// vertex `v = order[e + 1]`) in `pieces[e]` equal pieces owns nodes `offsets[e]..offsets[e+1]`:
/// for each piece its `q` interior nodes, then the breakpoint that ends it (none after the
/// last piece, which ends at the vertex).
#[derive(Debug, Clone, PartialEq)]
pub struct TreeQuadrature {
    pub points_per_edge: usize,
    /// All nodes.
    pub nodes: Vec<Complex64>,
    offsets: Vec<usize>,
    pieces: Vec<usize>,
    end_weight: f64,
    weights: Vec<f64>,
}

impl TreeQuadrature {
    /// Nodes of the rule with `q` interior nodes on each edge of `tree`, edges split by their
    /// distance to `cage` ([`pieces`]).
    pub fn new(mesh: &Mesh, tree: &SpanningTree, q: usize, cage: &[Complex64]) -> Self {
        let (end_weight, xi, w) = gauss_lobatto(q);
        let v = mesh.vertices();
        let edges = tree.order.len().saturating_sub(1);
        let mut nodes = Vec::with_capacity(edges * xi.len());
        let mut offsets = Vec::with_capacity(edges + 1);
        let mut counts = Vec::with_capacity(edges);
        offsets.push(0);
        for &child in &tree.order[1..] {
            let (a, b) = (v[tree.parent[child as usize] as usize], v[child as usize]);
            let s = pieces(cage, a, b);
            for k in 0..s {
                let (pa, pb) = (
                    a + (b - a) * (k as f64 / s as f64),
                    a + (b - a) * ((k + 1) as f64 / s as f64),
                );
                let (mid, half) = ((pa + pb) * 0.5, (pb - pa) * 0.5);
                nodes.extend(xi.iter().map(|x| mid + half * *x));
                if k + 1 < s {
                    nodes.push(pb);
                }
            }
            counts.push(s);
            offsets.push(nodes.len());
        }
        Self {
            points_per_edge: xi.len(),
            nodes,
            offsets,
            pieces: counts,
            end_weight,
            weights: w,
        }
    }

    /// `F(v) = F(root) + ∫ F'` along the tree, from the integrand's values at the mesh
    /// vertices and at [`Self::nodes`]. Returns `F` at every mesh vertex.
    pub fn integrate(
        &self,
        mesh: &Mesh,
        tree: &SpanningTree,
        at_vertices: &[Complex64],
        at_nodes: &[Complex64],
        root_value: Complex64,
    ) -> Vec<Complex64> {
        assert_eq!(at_nodes.len(), self.nodes.len());
        let v = mesh.vertices();
        assert_eq!(at_vertices.len(), v.len());
        let q = self.points_per_edge;
        let mut out = vec![Complex64::new(f64::NAN, f64::NAN); v.len()];
        out[tree.root as usize] = root_value;
        for (e, &child) in tree.order[1..].iter().enumerate() {
            let (child, parent) = (child as usize, tree.parent[child as usize] as usize);
            let s = self.pieces[e];
            let half = (v[child] - v[parent]) * (0.5 / s as f64);
            let nodes = &at_nodes[self.offsets[e]..self.offsets[e + 1]];
            let mut sum = Complex64::new(0.0, 0.0);
            let mut start = at_vertices[parent];
            for k in 0..s {
                let piece = &nodes[k * (q + 1)..k * (q + 1) + q];
                let end = if k + 1 < s {
                    nodes[k * (q + 1) + q]
                } else {
                    at_vertices[child]
                };
                sum += (start + end) * self.end_weight;
                sum += piece
                    .iter()
                    .zip(&self.weights)
                    .map(|(f, w)| f * *w)
                    .sum::<Complex64>();
                start = end;
            }
            out[child] = out[parent] + half * sum;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use crate::mesh::MeshParams;
    use crate::polygon::Polygon;

    #[test]
    fn rules_integrate_polynomials_exactly() {
        for q in 1..=3 {
            let (w0, x, w) = gauss_lobatto(q);
            let nodes: Vec<(f64, f64)> = [(-1.0, w0), (1.0, w0)]
                .into_iter()
                .chain(x.iter().copied().zip(w.iter().copied()))
                .collect();
            for deg in 0..=(2 * q + 1) {
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                let got: f64 = nodes.iter().map(|(x, w)| w * x.powi(deg as i32)).sum();
                assert!((got - exact).abs() < 1e-14, "q={q} deg={deg}");
            }
            // Not exact one degree higher: the rule is what its degree says.
            let deg = 2 * q + 2;
            let got: f64 = nodes.iter().map(|(x, w)| w * x.powi(deg as i32)).sum();
            assert!((got - 2.0 / (deg as f64 + 1.0)).abs() > 1e-6, "q={q}");
        }
    }

    /// A 400-triangle mesh of the 2 × 1 rectangle, its tree from the centre, and the root.
    fn rectangle_tree() -> (Mesh, SpanningTree, Complex64) {
        let poly = Polygon::new(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]).unwrap();
        let mesh = Mesh::build(
            &poly,
            &MeshParams {
                triangles: 400,
                ..Default::default()
            },
        )
        .unwrap();
        let root = mesh.nearest_vertex(c(1.0, 0.5));
        let tree = mesh.spanning_tree(root);
        let z0 = mesh.vertices()[root as usize];
        (mesh, tree, z0)
    }

    #[test]
    fn integrates_exp_along_the_tree() {
        // F' = e^{2z} integrates to F = (e^{2z} - e^{2z0})/2 + F(z0).
        let (mesh, tree, z0) = rectangle_tree();
        let f0 = Complex64::new(1.0, 2.0);
        let exact = |z: Complex64| ((2.0 * z).exp() - (2.0 * z0).exp()) * 0.5 + f0;
        // Error bounds of the three rules on edges of about 0.1 (degree 3, 5, 7).
        for (q, tol) in [(1, 1e-4), (2, 1e-7), (3, 1e-10)] {
            // A cage far away: every edge is one piece.
            let far = [
                c(-100.0, -100.0),
                c(100.0, -100.0),
                c(100.0, 100.0),
                c(-100.0, 100.0),
            ];
            let quad = TreeQuadrature::new(&mesh, &tree, q, &far);
            assert_eq!(quad.nodes.len(), q * (mesh.vertices().len() - 1));
            let at_nodes: Vec<Complex64> = quad.nodes.iter().map(|z| (2.0 * z).exp()).collect();
            let at_vertices: Vec<Complex64> =
                mesh.vertices().iter().map(|z| (2.0 * z).exp()).collect();
            let f = quad.integrate(&mesh, &tree, &at_vertices, &at_nodes, f0);
            let worst = mesh
                .vertices()
                .iter()
                .zip(&f)
                .map(|(&z, f)| (f - exact(z)).norm())
                .fold(0.0, f64::max);
            eprintln!("q={q}: worst error {worst:.2e}");
            assert!(worst < tol, "q={q}: {worst:.2e}");
        }
    }

    #[test]
    fn edges_near_the_cage_are_split_until_the_rule_converges() {
        // F' = 1/(z - s) with s a vertex of a cage 0.02 below the rectangle's bottom edge:
        // F = log(z - s) + const, analytic in the rectangle, singular at the cage vertex.
        let (mesh, tree, z0) = rectangle_tree();
        let s = c(1.0, -0.02);
        let cage = [
            c(-0.02, -0.02),
            s,
            c(2.02, -0.02),
            c(2.02, 1.02),
            c(-0.02, 1.02),
        ];
        let far = [
            c(-100.0, -100.0),
            c(100.0, -100.0),
            c(100.0, 100.0),
            c(-100.0, 100.0),
        ];
        let worst = |cage: &[Complex64]| {
            let quad = TreeQuadrature::new(&mesh, &tree, 3, cage);
            let f = |z: &Complex64| 1.0 / (z - s);
            let at_nodes: Vec<Complex64> = quad.nodes.iter().map(f).collect();
            let at_vertices: Vec<Complex64> = mesh.vertices().iter().map(f).collect();
            let got = quad.integrate(&mesh, &tree, &at_vertices, &at_nodes, c(0.0, 0.0));
            mesh.vertices()
                .iter()
                .zip(&got)
                .map(|(&z, g)| (g - ((z - s).ln() - (z0 - s).ln())).norm())
                .fold(0.0, f64::max)
        };
        let (split, whole) = (worst(&cage), worst(&far));
        eprintln!("split {split:.2e}, unsplit {whole:.2e}");
        assert!(split < 1e-7, "{split:e}");
        assert!(whole > 1e3 * split, "the split matters here: {whole:e}");
    }
}
