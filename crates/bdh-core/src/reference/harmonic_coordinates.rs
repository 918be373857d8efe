//! Harmonic coordinates (Joshi et al. 2007), the `"harmonic_coordinates"` reference.
//!
//! The interior of the cage is meshed; for each cage vertex `j`, `h_j` is the discrete harmonic
//! function on that mesh (`(L h_j)_a = 0` at interior vertices, cotangent Laplacian
//! [`super::laplacian`]) whose boundary values are the piecewise-linear hat function of vertex
//! `j` along the cage. All `n` functions share one sparse factorisation of `L_II`:
//! `H_I = -L_II⁻¹ L_IB H_B`. The deformation is `g = Σ_j h_j w_j`, piecewise linear on the cage
//! mesh ([`super::arap::PlMap`]), and the per-drag work is the product `H w`.
//!
//! Properties (tested): `Σ_j h_j = 1` and `Σ_j h_j z_j = z` (affine maps are reproduced, since
//! the boundary data of an affine map is linear along each edge and `L` reproduces linear
//! functions), and `0 ≤ h_j ≤ 1` (maximum principle: on a Delaunay mesh every interior edge
//! weight `½(cot α + cot β)` is nonnegative; the rare negative sum from rounding is set to zero).
//! Unlike the Cauchy coordinates these are real, so `g` is not holomorphic, and large target moves
//! fold the map (the paper's Figure 4).
//!
//! Cage vertices that are collinear with their neighbours (the supersampling of a long edge) are
//! not corners of the meshed polygon; their hat functions are sampled at the mesh's boundary
//! vertices like any other boundary data.

use std::collections::HashMap;

use nalgebra::DMatrix;
use num_complex::Complex64;

use super::arap::PlMap;
use super::laplacian::{SparseCholesky, corner_weights};
use crate::mesh::{Mesh, MeshParams};
use crate::polygon::Polygon;

/// The coordinates `h_j` of a cage at the vertices of a mesh of its interior.
pub struct HarmonicCoordinates {
    cage: Vec<Complex64>,
    mesh: Mesh,
    /// `h_j(v)`: mesh vertices × cage vertices.
    coordinates: DMatrix<f64>,
    /// The identity on the cage mesh: its point-location grid is shared by every deformation.
    identity: PlMap,
}

impl HarmonicCoordinates {
    /// Meshes the interior of `cage` (counterclockwise, simple) with about `triangles` triangles
    /// and computes every coordinate function.
    pub fn new(cage: &[Complex64], triangles: usize) -> Result<Self, String> {
        let n = cage.len();
        let points: Vec<[f64; 2]> = cage.iter().map(|z| [z.re, z.im]).collect();
        let polygon = Polygon::new(&points)
            .map_err(|e| format!("harmonic_coordinates: the cage is not a simple polygon: {e}"))?;
        let mesh = Mesh::build(
            &polygon,
            &MeshParams {
                triangles,
                ..Default::default()
            },
        )
        .map_err(|e| format!("harmonic_coordinates: meshing the cage: {e}"))?;
        let vertices = mesh.vertices();
        let nv = vertices.len();

        // Boundary data: the hat functions of the cage at each boundary vertex.
        let mut boundary = vec![false; nv];
        let mut h = DMatrix::zeros(nv, n);
        for &b in mesh.boundary() {
            boundary[b as usize] = true;
            let z = vertices[b as usize];
            let (mut best, mut best_d, mut best_t) = (0, f64::INFINITY, 0.0);
            for j in 0..n {
                let (a, c) = (cage[j], cage[(j + 1) % n]);
                let e = c - a;
                let t = (crate::dot(z - a, e) / e.norm_sqr()).clamp(0.0, 1.0);
                let d = (a + e * t - z).norm();
                if d < best_d {
                    (best, best_d, best_t) = (j, d, t);
                }
            }
            h[(b as usize, best)] = 1.0 - best_t;
            h[(b as usize, (best + 1) % n)] = best_t;
        }

        // Edge weights ½(cot α + cot β), clamped at zero.
        let weights = corner_weights(vertices, mesh.triangles());
        let mut edges: HashMap<(u32, u32), f64> = HashMap::new();
        for (t, tri) in mesh.triangles().iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_insert(0.0) += weights[t][k];
            }
        }
        let mut interior_index = vec![usize::MAX; nv];
        let mut interior = Vec::new();
        for v in 0..nv {
            if !boundary[v] {
                interior_index[v] = interior.len();
                interior.push(v);
            }
        }
        let identity = PlMap::new(mesh.vertices(), mesh.vertices(), mesh.triangles());
        if interior.is_empty() {
            return Ok(Self {
                cage: cage.to_vec(),
                mesh,
                coordinates: h,
                identity,
            });
        }
        let mut ii = Vec::new();
        let mut rhs = DMatrix::zeros(interior.len(), n);
        for (&(a, b), &w) in &edges {
            let w = w.max(0.0);
            for (p, q) in [(a as usize, b as usize), (b as usize, a as usize)] {
                let Some(pi) = Some(interior_index[p]).filter(|&i| i != usize::MAX) else {
                    continue;
                };
                ii.push((pi, pi, w));
                match interior_index[q] {
                    usize::MAX => {
                        // -L_IB h_B: L_pq = -w, so the term is +w h_q.
                        for j in 0..n {
                            rhs[(pi, j)] += w * h[(q, j)];
                        }
                    }
                    qi => ii.push((pi, qi, -w)),
                }
            }
        }
        let cholesky = SparseCholesky::factor(interior.len(), &ii).map_err(|e| {
            format!("harmonic_coordinates: the Laplacian could not be factored: {e}")
        })?;
        let solved = cholesky.solve(&rhs);
        for (i, &v) in interior.iter().enumerate() {
            for j in 0..n {
                h[(v, j)] = solved[(i, j)];
            }
        }
        Ok(Self {
            cage: cage.to_vec(),
            mesh,
            coordinates: h,
            identity,
        })
    }

    /// The mesh of the cage's interior.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// `h_j(v)`: mesh vertices × cage vertices.
    pub fn coordinates(&self) -> &DMatrix<f64> {
        &self.coordinates
    }

    /// `g(v) = Σ_j h_j(v) w_j` at the mesh vertices.
    pub fn positions(&self, targets: &[Complex64]) -> Vec<Complex64> {
        assert_eq!(targets.len(), self.cage.len(), "one target per cage vertex");
        let h = &self.coordinates;
        (0..h.nrows())
            .map(|v| (0..h.ncols()).map(|j| targets[j] * h[(v, j)]).sum())
            .collect()
    }

    /// The piecewise-linear map `g = Σ_j h_j w_j` on the cage mesh.
    pub fn deform(&self, targets: &[Complex64]) -> PlMap {
        self.identity.with_positions(&self.positions(targets))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use crate::cage::{Cage, CageParams};
    use crate::reference::ReferenceMap;

    fn star_cage() -> Vec<Complex64> {
        // A star with reflex corners (the hardest case for the maximum principle's weights).
        let points: Vec<[f64; 2]> = (0..16)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 16.0;
                let r = if i % 2 == 0 { 2.0 } else { 1.0 };
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        let p = Polygon::new(&points).unwrap();
        Cage::offset(
            &p,
            &CageParams {
                min_vertices: 32,
                ..Default::default()
            },
        )
        .unwrap()
        .vertices()
        .to_vec()
    }

    #[test]
    fn reproduce_affine_maps_and_obey_the_maximum_principle() {
        let cage = star_cage();
        let hc = HarmonicCoordinates::new(&cage, 2000).unwrap();
        let h = hc.coordinates();
        for v in 0..h.nrows() {
            let row = h.row(v);
            assert!((row.sum() - 1.0).abs() < 1e-9, "partition of unity at {v}");
            assert!(
                row.iter().all(|&x| (-1e-12..=1.0 + 1e-12).contains(&x)),
                "maximum principle at {v}: {row}"
            );
        }
        let (a, b, t) = (c(1.1, 0.4), c(0.2, -0.1), c(-3.0, 0.5));
        let affine = |z: Complex64| a * z + b * z.conj() + t;
        let targets: Vec<Complex64> = cage.iter().map(|&z| affine(z)).collect();
        let g = hc.deform(&targets);
        for z in [c(0.0, 0.0), c(1.5, 0.1), c(-0.3, 0.8)] {
            assert!((ReferenceMap::eval(&g, z) - affine(z)).norm() < 1e-9);
            let w = ReferenceMap::derivatives(&g, z);
            assert!((w.fz - a).norm() < 1e-9 && (w.fzbar - b).norm() < 1e-9);
        }
    }

    #[test]
    fn untouched_targets_are_the_identity_and_moves_stay_inside_the_hull() {
        let cage = star_cage();
        let hc = HarmonicCoordinates::new(&cage, 1500).unwrap();
        let g = hc.deform(&cage);
        for z in [c(0.2, 0.3), c(1.7, 0.05)] {
            assert!((ReferenceMap::eval(&g, z) - z).norm() < 1e-9);
            let w = ReferenceMap::derivatives(&g, z);
            assert!((w.fz - 1.0).norm() < 1e-9 && w.fzbar.norm() < 1e-9);
        }
        // One target pulled far: every image is a convex combination of the targets, so its real
        // part stays within theirs.
        let mut targets = cage.clone();
        targets[0] += c(10.0, 0.0);
        let max_re = targets.iter().map(|t| t.re).fold(f64::MIN, f64::max);
        for p in hc.positions(&targets) {
            assert!(p.re <= max_re + 1e-9);
        }
    }
}
