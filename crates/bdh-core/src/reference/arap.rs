//! As-rigid-as-possible deformation (Sorkine & Alexa 2007) of the mesh, the `"arap"` reference,
//! and the piecewise-linear reference map it defines ([`PlMap`]).
//!
//! Energy over triangles t and their edges (a, b) with cotangent weights
//! `w_ab = ½ cot(angle opposite ab)`:
//! `E(x, R) = Σ_t Σ_{(a,b) ∈ t} w_ab |(x_a - x_b) - R_t (p_a - p_b)|²`, `R_t` unit complex numbers.
//! Local step: `R_t = normalize(Σ w_ab (x_a - x_b) conj(p_a - p_b))`. Global step: the cotangent
//! Laplacian system `L x = b`, `b_a = Σ w_ab R_t (p_a - p_b)`, with the handles as hard
//! constraints (their rows eliminated); `L_ff` is factored once per mesh and handle set (sparse
//! Cholesky with a fill-reducing ordering, [`super::laplacian`]) and reused by every iteration
//! and drag. Weights are clamped below at
//! `1e-6 · mean` so that obtuse boundary triangles cannot make `L_ff` indefinite.

use nalgebra::DMatrix;
use num_complex::Complex64;

use super::laplacian::{SparseCholesky, corner_weights};

use crate::distortion::affine_wirtinger;
use crate::harmonic_map::Wirtinger;
use crate::reference::ReferenceMap;

/// The precomputed ARAP system of a mesh and handle set.
pub struct Arap {
    source: Vec<Complex64>,
    triangles: Vec<[u32; 3]>,
    /// `w` of the edge opposite each corner, per triangle.
    weights: Vec<[f64; 3]>,
    handles: Vec<u32>,
    /// Position of each vertex among the free ones (`usize::MAX` for handles).
    free_index: Vec<usize>,
    free: Vec<u32>,
    cholesky: SparseCholesky,
    /// `L_fc` as (free row, handle column, value) entries.
    l_fc: Vec<(usize, usize, f64)>,
}

/// The result of [`Arap::solve`].
#[derive(Debug, Clone)]
pub struct ArapSolution {
    pub positions: Vec<Complex64>,
    /// Energy after each iteration.
    pub energies: Vec<f64>,
}

impl Arap {
    /// Builds and factors the system; `handles` are mesh vertices (at least one).
    pub fn new(
        source: &[Complex64],
        triangles: &[[u32; 3]],
        handles: &[u32],
    ) -> Result<Self, String> {
        if handles.is_empty() {
            return Err("arap needs at least one handle".into());
        }
        let n = source.len();
        let mut weights = corner_weights(source, triangles);
        let mean = weights.iter().flatten().map(|w| w.abs()).sum::<f64>()
            / (3 * triangles.len()).max(1) as f64;
        for w in weights.iter_mut().flatten() {
            *w = w.max(1e-6 * mean);
        }
        let mut free_index = vec![0usize; n];
        for &h in handles {
            free_index[h as usize] = usize::MAX;
        }
        let mut free = Vec::with_capacity(n);
        for (i, slot) in free_index.iter_mut().enumerate() {
            if *slot != usize::MAX {
                *slot = free.len();
                free.push(i as u32);
            }
        }
        let handle_index: std::collections::HashMap<u32, usize> =
            handles.iter().enumerate().map(|(k, &h)| (h, k)).collect();
        let mut ff = Vec::new();
        let mut fc = Vec::new();
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let w = weights[t][k];
                for (i, j) in [(a, b), (b, a)] {
                    let fi = free_index[i as usize];
                    if fi == usize::MAX {
                        continue;
                    }
                    ff.push((fi, fi, w));
                    match free_index[j as usize] {
                        usize::MAX => fc.push((fi, handle_index[&j], -w)),
                        fj => ff.push((fi, fj, -w)),
                    }
                }
            }
        }
        let cholesky = SparseCholesky::factor(free.len(), &ff)
            .map_err(|e| format!("arap: the Laplacian could not be factored: {e}"))?;
        Ok(Self {
            source: source.to_vec(),
            triangles: triangles.to_vec(),
            weights,
            handles: handles.to_vec(),
            free_index,
            free,
            cholesky,
            l_fc: fc,
        })
    }

    /// The least-squares similarity `z ↦ a z + b` taking the handle sources to `targets`.
    fn similarity(&self, targets: &[Complex64]) -> (Complex64, Complex64) {
        let n = self.handles.len() as f64;
        let p: Vec<Complex64> = self
            .handles
            .iter()
            .map(|&h| self.source[h as usize])
            .collect();
        let (pm, tm) = (
            p.iter().sum::<Complex64>() / n,
            targets.iter().sum::<Complex64>() / n,
        );
        let num: Complex64 = p
            .iter()
            .zip(targets)
            .map(|(p, t)| (p - pm).conj() * (t - tm))
            .sum();
        let den: f64 = p.iter().map(|p| (p - pm).norm_sqr()).sum();
        let a = if den > 0.0 {
            num / den
        } else {
            Complex64::new(1.0, 0.0)
        };
        (a, tm - a * pm)
    }

    /// `E(x, R)` for the best rotations of `x`.
    pub fn energy(&self, x: &[Complex64]) -> f64 {
        let rotations = self.rotations(x);
        self.energy_with(x, &rotations)
    }

    fn energy_with(&self, x: &[Complex64], rotations: &[Complex64]) -> f64 {
        let mut e = 0.0;
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
                let d = (x[a] - x[b]) - rotations[t] * (self.source[a] - self.source[b]);
                e += self.weights[t][k] * d.norm_sqr();
            }
        }
        e
    }

    fn rotations(&self, x: &[Complex64]) -> Vec<Complex64> {
        self.triangles
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                let mut s = Complex64::new(0.0, 0.0);
                for k in 0..3 {
                    let (a, b) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
                    s += self.weights[t][k]
                        * (x[a] - x[b])
                        * (self.source[a] - self.source[b]).conj();
                }
                if s.norm() > 0.0 {
                    s / s.norm()
                } else {
                    Complex64::new(1.0, 0.0)
                }
            })
            .collect()
    }

    /// Alternates local and global steps from `initial` (default: the similarity `a z + b` that
    /// best fits the handles, in least squares) until the relative energy change is below `tol` or
    /// `max_iter` iterations.
    pub fn solve(
        &self,
        targets: &[Complex64],
        initial: Option<&[Complex64]>,
        max_iter: usize,
        tol: f64,
    ) -> ArapSolution {
        let mut x: Vec<Complex64> = match initial {
            Some(x) => x.to_vec(),
            None => {
                let (a, b) = self.similarity(targets);
                self.source.iter().map(|z| a * z + b).collect()
            }
        };
        for (&h, &t) in self.handles.iter().zip(targets) {
            x[h as usize] = t;
        }
        // The handles' contribution -L_fc x_c, in real and imaginary columns.
        let mut fixed = DMatrix::zeros(self.free.len(), 2);
        for &(i, k, w) in &self.l_fc {
            fixed[(i, 0)] += w * targets[k].re;
            fixed[(i, 1)] += w * targets[k].im;
        }
        let mut energies = Vec::new();
        for _ in 0..max_iter {
            let rotations = self.rotations(&x);
            let mut b = DMatrix::zeros(self.free.len(), 2);
            for (t, tri) in self.triangles.iter().enumerate() {
                for k in 0..3 {
                    let (a, c) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                    let r = self.weights[t][k]
                        * rotations[t]
                        * (self.source[a as usize] - self.source[c as usize]);
                    for (i, sign) in [(a, 1.0), (c, -1.0)] {
                        let fi = self.free_index[i as usize];
                        if fi != usize::MAX {
                            b[(fi, 0)] += sign * r.re;
                            b[(fi, 1)] += sign * r.im;
                        }
                    }
                }
            }
            let sol = self.cholesky.solve(&(b - &fixed));
            for (fi, &v) in self.free.iter().enumerate() {
                x[v as usize] = Complex64::new(sol[(fi, 0)], sol[(fi, 1)]);
            }
            let e = self.energy(&x);
            if super::record_energy(&mut energies, e, tol) {
                break;
            }
        }
        ArapSolution {
            positions: x,
            energies,
        }
    }
}

/// A piecewise-linear map between two meshes of the same connectivity, as a reference: `g`, `g_z`
/// and `g_z̄` from the triangle containing the point (Weber et al. 2012, Eq. (6): the affine map of
/// a triangle has constant `f_z`, `f_z̄`), found through a uniform grid of triangle bounding boxes.
/// The grid depends only on the source mesh and is shared by the maps of one mesh
/// ([`PlMap::with_positions`]), so a drag only recomputes the per-triangle derivatives.
#[derive(Clone)]
pub struct PlMap {
    grid: std::sync::Arc<Grid>,
    deformed: Vec<Complex64>,
    derivatives: Vec<Wirtinger>,
}

/// The source mesh and its point-location grid.
struct Grid {
    source: Vec<Complex64>,
    triangles: Vec<[u32; 3]>,
    origin: Complex64,
    cell: f64,
    dims: (usize, usize),
    cells: Vec<Vec<u32>>,
}

impl PlMap {
    /// The PL map taking `source` to `deformed` over `triangles`.
    pub fn new(source: &[Complex64], deformed: &[Complex64], triangles: &[[u32; 3]]) -> Self {
        let (lo, hi) = crate::polygon::bounding_box(source);
        let area = ((hi.re - lo.re) * (hi.im - lo.im)).max(1e-300);
        let cell = (2.0 * area / triangles.len().max(1) as f64)
            .sqrt()
            .max(1e-12);
        let dims = (
            ((hi.re - lo.re) / cell) as usize + 1,
            ((hi.im - lo.im) / cell) as usize + 1,
        );
        let mut cells = vec![Vec::new(); dims.0 * dims.1];
        for (t, tri) in triangles.iter().enumerate() {
            let p = tri.map(|i| source[i as usize]);
            let (tlo, thi) = crate::polygon::bounding_box(&p);
            let (x0, y0) = (
                ((tlo.re - lo.re) / cell) as usize,
                ((tlo.im - lo.im) / cell) as usize,
            );
            let (x1, y1) = (
                ((thi.re - lo.re) / cell) as usize,
                ((thi.im - lo.im) / cell) as usize,
            );
            for y in y0..=y1.min(dims.1 - 1) {
                for x in x0..=x1.min(dims.0 - 1) {
                    cells[y * dims.0 + x].push(t as u32);
                }
            }
        }
        let grid = std::sync::Arc::new(Grid {
            source: source.to_vec(),
            triangles: triangles.to_vec(),
            origin: lo,
            cell,
            dims,
            cells,
        });
        Self::on_grid(grid, deformed)
    }

    /// The PL map of the same source mesh taking it to `deformed` (the grid is shared).
    pub fn with_positions(&self, deformed: &[Complex64]) -> Self {
        Self::on_grid(self.grid.clone(), deformed)
    }

    fn on_grid(grid: std::sync::Arc<Grid>, deformed: &[Complex64]) -> Self {
        assert_eq!(deformed.len(), grid.source.len(), "one position per vertex");
        Self {
            derivatives: grid
                .triangles
                .iter()
                .map(|t| {
                    affine_wirtinger(
                        t.map(|i| grid.source[i as usize]),
                        t.map(|i| deformed[i as usize]),
                    )
                })
                .collect(),
            deformed: deformed.to_vec(),
            grid,
        }
    }

    /// The triangle containing `z` (points on edges and vertices included) and its barycentric
    /// coordinates; the closest triangle of the cell when `z` is just outside the mesh.
    pub fn locate(&self, z: Complex64) -> (usize, [f64; 3]) {
        let g = &*self.grid;
        let cx = (((z.re - g.origin.re) / g.cell).max(0.0) as usize).min(g.dims.0 - 1);
        let cy = (((z.im - g.origin.im) / g.cell).max(0.0) as usize).min(g.dims.1 - 1);
        let bary = |t: usize| {
            let [a, b, c] = g.triangles[t].map(|i| g.source[i as usize]);
            // z = a + l1 (b - a) + l2 (c - a).
            let d = crate::cross(b - a, c - a);
            let l1 = crate::cross(z - a, c - a) / d;
            let l2 = crate::cross(b - a, z - a) / d;
            [1.0 - l1 - l2, l1, l2]
        };
        let mut best = (usize::MAX, [0.0; 3], f64::NEG_INFINITY);
        let consider = |t: usize, best: &mut (usize, [f64; 3], f64)| {
            let l = bary(t);
            let worst = l.iter().copied().fold(f64::INFINITY, f64::min);
            if worst > best.2 {
                *best = (t, l, worst);
            }
        };
        for dy in [0isize, -1, 1] {
            for dx in [0isize, -1, 1] {
                let (x, y) = (cx as isize + dx, cy as isize + dy);
                if x < 0 || y < 0 || x >= g.dims.0 as isize || y >= g.dims.1 as isize {
                    continue;
                }
                for &t in &g.cells[y as usize * g.dims.0 + x as usize] {
                    consider(t as usize, &mut best);
                }
            }
            if best.2 >= -1e-12 {
                break;
            }
        }
        if best.0 == usize::MAX {
            for t in 0..g.triangles.len() {
                consider(t, &mut best);
            }
        }
        (best.0, best.1)
    }
}

impl ReferenceMap for PlMap {
    fn eval(&self, z: Complex64) -> Complex64 {
        let (t, b) = self.locate(z);
        let tri = self.grid.triangles[t];
        (0..3).map(|k| self.deformed[tri[k] as usize] * b[k]).sum()
    }
    fn derivatives(&self, z: Complex64) -> Wirtinger {
        self.derivatives[self.locate(z).0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use crate::mesh::{Mesh, MeshParams};

    fn bar_mesh(extra: Vec<Complex64>) -> Mesh {
        let p = crate::examples::bar();
        Mesh::build(
            &p,
            &MeshParams {
                triangles: 600,
                extra_vertices: extra,
                ..Default::default()
            },
        )
        .unwrap()
    }

    #[test]
    fn rigid_handle_motion_gives_that_motion_and_energy_decreases() {
        let sources = vec![c(0.5, 0.5), c(5.5, 0.5), c(3.0, 0.2)];
        let mesh = bar_mesh(sources.clone());
        let arap = Arap::new(mesh.vertices(), mesh.triangles(), mesh.extra_vertices()).unwrap();
        let motion = |z: Complex64| Complex64::from_polar(1.0, 0.8) * z + c(2.0, -1.0);
        let targets: Vec<Complex64> = sources.iter().map(|&z| motion(z)).collect();
        // From the identity the iteration converges to the motion (slowly, linearly); from the
        // default start (the similarity fitted to the handles) it is there at once.
        let slow = arap.solve(&targets, Some(mesh.vertices()), 400, 0.0);
        for (v, x) in mesh.vertices().iter().zip(&slow.positions) {
            assert!((x - motion(*v)).norm() < 1e-3, "{x} vs {}", motion(*v));
        }
        let sol = arap.solve(&targets, None, 200, 1e-12);
        for (v, x) in mesh.vertices().iter().zip(&sol.positions) {
            assert!((x - motion(*v)).norm() < 1e-9, "{x} vs {}", motion(*v));
        }
        for w in slow.energies.windows(2) {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-12) + 1e-15,
                "energy rose: {} -> {}",
                w[0],
                w[1]
            );
        }
        for w in sol.energies.windows(2) {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-12) + 1e-15,
                "energy rose: {} -> {}",
                w[0],
                w[1]
            );
        }
        // A bend: energies decrease monotonically too.
        let bent = vec![c(0.5, 0.5), c(3.5, 3.0), c(3.0, 0.2)];
        let sol = arap.solve(&bent, None, 50, 1e-9);
        assert!(sol.energies.len() > 2);
        for w in sol.energies.windows(2) {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-9),
                "energy rose: {} -> {}",
                w[0],
                w[1]
            );
        }
    }

    #[test]
    fn pl_map_of_an_affine_map_is_exact_and_locates_points() {
        let mesh = bar_mesh(vec![]);
        let (a, b, t) = (c(1.2, 0.3), c(0.1, -0.2), c(3.0, 1.0));
        let affine = |z: Complex64| a * z + b * z.conj() + t;
        let img: Vec<Complex64> = mesh.vertices().iter().map(|&z| affine(z)).collect();
        let g = PlMap::new(mesh.vertices(), &img, mesh.triangles());
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for _ in 0..500 {
            let z = c(rng.random_range(0.0..6.0), rng.random_range(0.0..1.0));
            let (tri, bary) = g.locate(z);
            assert!(
                bary.iter().all(|&l| l >= -1e-9),
                "point {z} not in triangle {tri}: {bary:?}"
            );
            assert!((ReferenceMap::eval(&g, z) - affine(z)).norm() < 1e-9);
            let w = ReferenceMap::derivatives(&g, z);
            assert!((w.fz - a).norm() < 1e-9 && (w.fzbar - b).norm() < 1e-9);
        }
        // Vertices and edge midpoints.
        for tri in mesh.triangles().iter().take(50) {
            let p = tri.map(|i| mesh.vertices()[i as usize]);
            for z in [p[0], (p[0] + p[1]) * 0.5] {
                let (_, bary) = g.locate(z);
                assert!(bary.iter().all(|&l| l >= -1e-9));
                assert!((ReferenceMap::eval(&g, z) - affine(z)).norm() < 1e-9);
            }
        }
    }
}
