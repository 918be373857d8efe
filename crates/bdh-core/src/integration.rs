//! Integration of `Φ' = e^{l}` along the mesh's spanning tree (Algorithm 1, line 5).
//!
//! The paper integrates with the trapezoidal rule from the anchor z0; that has been seen to flip
//! triangles on coarse meshes, so each tree edge `[a, b]` is integrated with the Gauss-Lobatto
//! rule of `q` interior nodes, exact for polynomials of degree `2q + 1`:
//! `∫_a^b F(z) dz ≈ (b - a)/2 · [w_0 (F(a) + F(b)) + Σ_k w_k F((a + b)/2 + (b - a)/2 · ξ_k)]`.
//! Its end nodes are mesh vertices, where the integrand is evaluated anyway, so an edge costs
//! `q` new evaluations. Holomorphic integrands make the result path independent, so the tree
//! is only a schedule.

use num_complex::Complex64;

use crate::mesh::{Mesh, SpanningTree};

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

/// Interior quadrature nodes on every tree edge, in the tree's order: edge `e` (from
/// `parent[v]` to the vertex `v = order[e + 1]`) owns nodes `e·q .. (e+1)·q`.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeQuadrature {
    pub points_per_edge: usize,
    /// All interior nodes, `(|V| - 1) · q` of them.
    pub nodes: Vec<Complex64>,
    end_weight: f64,
    weights: Vec<f64>,
}

impl TreeQuadrature {
    /// Nodes of the rule with `q` interior nodes on each edge of `tree`.
    pub fn new(mesh: &Mesh, tree: &SpanningTree, q: usize) -> Self {
        let (end_weight, xi, w) = gauss_lobatto(q);
        let v = mesh.vertices();
        let mut nodes = Vec::with_capacity(tree.order.len().saturating_sub(1) * xi.len());
        for &child in &tree.order[1..] {
            let (a, b) = (v[tree.parent[child as usize] as usize], v[child as usize]);
            let (mid, half) = ((a + b) * 0.5, (b - a) * 0.5);
            nodes.extend(xi.iter().map(|x| mid + half * *x));
        }
        Self {
            points_per_edge: xi.len(),
            nodes,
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
            let half = (v[child] - v[parent]) * 0.5;
            let ends = (at_vertices[parent] + at_vertices[child]) * self.end_weight;
            let sum: Complex64 = at_nodes[e * q..(e + 1) * q]
                .iter()
                .zip(&self.weights)
                .map(|(f, w)| f * *w)
                .sum();
            out[child] = out[parent] + half * (ends + sum);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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

    #[test]
    fn integrates_exp_along_the_tree() {
        // F' = e^{2z} integrates to F = (e^{2z} - e^{2z0})/2 + F(z0).
        let poly = Polygon::new(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]).unwrap();
        let mesh = Mesh::build(
            &poly,
            &MeshParams {
                triangles: 400,
                ..Default::default()
            },
        )
        .unwrap();
        let root = mesh.nearest_vertex(Complex64::new(1.0, 0.5));
        let tree = mesh.spanning_tree(root);
        let z0 = mesh.vertices()[root as usize];
        let f0 = Complex64::new(1.0, 2.0);
        let exact = |z: Complex64| ((2.0 * z).exp() - (2.0 * z0).exp()) * 0.5 + f0;
        // Error bounds of the three rules on edges of about 0.1 (degree 3, 5, 7).
        for (q, tol) in [(1, 1e-4), (2, 1e-7), (3, 1e-10)] {
            let quad = TreeQuadrature::new(&mesh, &tree, q);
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
}
