//! Integration of `Φ' = e^{l}` along the mesh's spanning tree (Algorithm 1, line 5).
//!
//! The paper integrates with the trapezoidal rule from the anchor z0; that has been seen to flip
//! triangles on coarse meshes, so each tree edge `[a, b]` is integrated with `q`-point
//! Gauss-Legendre quadrature of the holomorphic integrand:
//! `∫_a^b F(z) dz ≈ (b - a)/2 · Σ_k w_k F((a + b)/2 + (b - a)/2 · ξ_k)`.
//! Holomorphic integrands make the result path independent, so the tree is only a schedule.

use num_complex::Complex64;

use crate::mesh::{Mesh, SpanningTree};

/// Gauss-Legendre nodes `ξ_k` and weights `w_k` on `[-1, 1]` for 1 to 5 points.
pub fn gauss_legendre(points: usize) -> (Vec<f64>, Vec<f64>) {
    match points {
        1 => (vec![0.0], vec![2.0]),
        2 => {
            let x = 1.0 / 3f64.sqrt();
            (vec![-x, x], vec![1.0, 1.0])
        }
        3 => {
            let x = (3.0f64 / 5.0).sqrt();
            (vec![-x, 0.0, x], vec![5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])
        }
        4 => {
            let (a, b) = (0.339_981_043_584_856_3, 0.861_136_311_594_052_6);
            let (wa, wb) = (0.652_145_154_862_546_1, 0.347_854_845_137_453_9);
            (vec![-b, -a, a, b], vec![wb, wa, wa, wb])
        }
        _ => {
            let a = 1.0 / 3.0 * (5.0 - 2.0 * (10.0f64 / 7.0).sqrt()).sqrt();
            let b = 1.0 / 3.0 * (5.0 + 2.0 * (10.0f64 / 7.0).sqrt()).sqrt();
            let wa = (322.0 + 13.0 * 70f64.sqrt()) / 900.0;
            let wb = (322.0 - 13.0 * 70f64.sqrt()) / 900.0;
            (vec![-b, -a, 0.0, a, b], vec![wb, wa, 128.0 / 225.0, wa, wb])
        }
    }
}

/// Quadrature nodes on every tree edge, in the tree's order: edge `e` (from `parent[v]` to the
/// vertex `v = order[e + 1]`) owns nodes `e·q .. (e+1)·q`.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeQuadrature {
    pub points_per_edge: usize,
    /// All nodes, `(|V| - 1) · q` of them.
    pub nodes: Vec<Complex64>,
    weights: Vec<f64>,
}

impl TreeQuadrature {
    /// Nodes of the `q`-point rule on each edge of `tree`.
    pub fn new(mesh: &Mesh, tree: &SpanningTree, q: usize) -> Self {
        let (xi, w) = gauss_legendre(q);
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
            weights: w,
        }
    }

    /// `F(v) = F(root) + ∫ F'` along the tree, from the integrand's values at [`Self::nodes`].
    /// Returns `F` at every mesh vertex.
    pub fn integrate(
        &self,
        mesh: &Mesh,
        tree: &SpanningTree,
        integrand: &[Complex64],
        root_value: Complex64,
    ) -> Vec<Complex64> {
        assert_eq!(integrand.len(), self.nodes.len());
        let v = mesh.vertices();
        let q = self.points_per_edge;
        let mut out = vec![Complex64::new(f64::NAN, f64::NAN); v.len()];
        out[tree.root as usize] = root_value;
        for (e, &child) in tree.order[1..].iter().enumerate() {
            let parent = tree.parent[child as usize] as usize;
            let half = (v[child as usize] - v[parent]) * 0.5;
            let sum: Complex64 = integrand[e * q..(e + 1) * q]
                .iter()
                .zip(&self.weights)
                .map(|(f, w)| f * *w)
                .sum();
            out[child as usize] = out[parent] + half * sum;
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
        for q in 1..=5 {
            let (x, w) = gauss_legendre(q);
            assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
            for deg in 0..(2 * q) {
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                let got: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                assert!((got - exact).abs() < 1e-13, "q={q} deg={deg}");
            }
        }
    }

    #[test]
    fn integrates_exp_along_the_tree() {
        // F' = e^{z} integrates to F = e^{z} - e^{z0} + F(z0).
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
        let quad = TreeQuadrature::new(&mesh, &tree, 4);
        let integrand: Vec<Complex64> = quad.nodes.iter().map(|z| z.exp()).collect();
        let z0 = mesh.vertices()[root as usize];
        let f = quad.integrate(&mesh, &tree, &integrand, Complex64::new(1.0, 2.0));
        for (i, &z) in mesh.vertices().iter().enumerate() {
            let exact = z.exp() - z0.exp() + Complex64::new(1.0, 2.0);
            assert!(
                (f[i] - exact).norm() < 1e-10,
                "vertex {i}: {} vs {exact}",
                f[i]
            );
        }
    }
}
