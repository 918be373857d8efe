//! The mesh M (Section 5.1): a constrained Delaunay triangulation of the polygon P, refined to a
//! target triangle count (the paper uses "roughly 10,000 triangles"), on which the computed maps
//! are visualized and along whose spanning tree `Φ` is integrated.

use std::collections::{HashMap, HashSet, VecDeque};

use num_complex::Complex64;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, InsertionError, Point2, RefinementParameters,
    Triangulation,
};
use thiserror::Error;

use crate::polygon::Polygon;

mod sanity;
pub use sanity::{FORCING_CORNER_DEG, MeshDefect, MeshQuality, MeshSanity, angles_deg};

/// Parameters of [`Mesh::build`].
#[derive(Debug, Clone, PartialEq)]
pub struct MeshParams {
    /// Target number of triangles; the result lands within ±15% when the polygon allows it.
    pub triangles: usize,
    /// Smallest interior angle the refinement aims for, in degrees.
    pub min_angle_deg: f64,
    /// Points inserted exactly as mesh vertices (positional-constraint sources, the anchor z0).
    /// Each must lie inside the polygon or on its boundary.
    pub extra_vertices: Vec<Complex64>,
}

impl Default for MeshParams {
    fn default() -> Self {
        Self {
            triangles: 10_000,
            min_angle_deg: 25.0,
            extra_vertices: Vec::new(),
        }
    }
}

/// Why a mesh could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MeshError {
    #[error("target triangle count must be at least 1")]
    NoTriangles,
    #[error("extra vertex {index} at ({x}, {y}) lies outside the polygon")]
    ExtraVertexOutside { index: usize, x: f64, y: f64 },
    #[error("{0}")]
    Limit(#[from] crate::limits::LimitError),
    #[error("the triangulator rejected a point: {0:?}")]
    Insertion(InsertionError),
}

/// A triangle mesh of a polygon: counterclockwise triangles, the boundary loop, and where the
/// polygon's vertices and the extra vertices ended up.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    vertices: Vec<Complex64>,
    triangles: Vec<[u32; 3]>,
    boundary: Vec<u32>,
    polygon_vertices: Vec<u32>,
    extra_vertices: Vec<u32>,
    /// The largest triangle area the refinement allowed (infinite for a mesh built otherwise).
    area_bound: f64,
}

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

impl Mesh {
    /// Triangulates `polygon` with its edges as constraints, inserts the extra vertices, and
    /// refines (Ruppert/Chew, via spade) with an area bound adjusted until the triangle count is
    /// within 8% of the target (at most 10 rounds; the closest result is kept).
    pub fn build(polygon: &Polygon, params: &MeshParams) -> Result<Self, MeshError> {
        if params.triangles == 0 {
            return Err(MeshError::NoTriangles);
        }
        crate::limits::check(
            "the target triangle count",
            params.triangles as u64,
            crate::limits::MAX_TRIANGLES as u64,
        )?;
        for (index, &z) in params.extra_vertices.iter().enumerate() {
            let on_boundary = polygon.distance_to_boundary(z) == 0.0;
            if !(z.re.is_finite() && z.im.is_finite()) || !(on_boundary || polygon.contains(z)) {
                return Err(MeshError::ExtraVertexOutside {
                    index,
                    x: z.re,
                    y: z.im,
                });
            }
        }
        let target = params.triangles as f64;
        let area = polygon.area();
        // Mean triangle area is a fraction of the bound; `scale` tracks that ratio.
        let mut scale = 1.6;
        let mut best: Option<Mesh> = None;
        for _ in 0..10 {
            let mesh = Self::refined(polygon, params, scale * area / target)?;
            let count = mesh.triangles.len() as f64;
            let err = (count - target).abs();
            let improved = best
                .as_ref()
                .is_none_or(|b| err < (b.triangles.len() as f64 - target).abs());
            if improved {
                best = Some(mesh);
            }
            if err <= 0.08 * target {
                break;
            }
            scale *= (count / target).clamp(0.25, 4.0);
        }
        Ok(best.expect("at least one round ran"))
    }

    fn refined(polygon: &Polygon, params: &MeshParams, max_area: f64) -> Result<Self, MeshError> {
        let mut cdt = Cdt::new();
        let insert = |cdt: &mut Cdt, z: Complex64| {
            cdt.insert(Point2::new(z.re, z.im))
                .map_err(MeshError::Insertion)
        };
        let mut poly_handles = Vec::with_capacity(polygon.len());
        for &w in polygon.vertices() {
            poly_handles.push(insert(&mut cdt, w)?);
        }
        for i in 0..poly_handles.len() {
            let (a, b) = (poly_handles[i], poly_handles[(i + 1) % poly_handles.len()]);
            cdt.add_constraint(a, b);
        }
        let mut extra_handles = Vec::with_capacity(params.extra_vertices.len());
        for &z in &params.extra_vertices {
            extra_handles.push(insert(&mut cdt, z)?);
        }
        let refinement = || {
            RefinementParameters::<f64>::new()
                .exclude_outer_faces(true)
                .with_angle_limit(AngleLimit::from_deg(params.min_angle_deg))
                .with_max_allowed_area(max_area)
                .with_min_required_area(max_area * 1e-12)
                .with_max_additional_vertices(4 * params.triangles + 4 * polygon.len())
        };
        let mut result = cdt.refine(refinement());
        // Spade leaves a triangle above the area bound at a right-angled input corner now and
        // then (its circumcentre on the corner's segment); its centroid and one more
        // refinement settle it.
        for _ in 0..4 {
            let excluded: HashSet<usize> =
                result.excluded_faces.iter().map(|f| f.index()).collect();
            let large: Vec<Point2<f64>> = cdt
                .inner_faces()
                .filter(|f| !excluded.contains(&f.fix().index()) && f.area() > max_area)
                .map(|f| f.center())
                .collect();
            if large.is_empty() {
                break;
            }
            for p in large {
                cdt.insert(p).map_err(MeshError::Insertion)?;
            }
            result = cdt.refine(refinement());
        }
        let excluded: HashSet<usize> = result.excluded_faces.iter().map(|f| f.index()).collect();
        // Compact the vertices that inner faces use, in spade's order.
        let mut index = vec![u32::MAX; cdt.num_vertices()];
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for face in cdt.inner_faces() {
            if excluded.contains(&face.fix().index()) {
                continue;
            }
            let mut tri = [0u32; 3];
            for (k, v) in face.vertices().iter().enumerate() {
                let i = v.fix().index();
                if index[i] == u32::MAX {
                    index[i] = vertices.len() as u32;
                    let p = v.position();
                    vertices.push(Complex64::new(p.x, p.y));
                }
                tri[k] = index[i];
            }
            triangles.push(tri);
        }
        let polygon_vertices: Vec<u32> = poly_handles.iter().map(|h| index[h.index()]).collect();
        let extra_vertices: Vec<u32> = extra_handles.iter().map(|h| index[h.index()]).collect();
        let boundary = boundary_loop(&triangles, polygon_vertices[0]);
        Ok(Self {
            vertices,
            triangles,
            boundary,
            polygon_vertices,
            extra_vertices,
            area_bound: max_area,
        })
    }

    /// Vertex positions.
    pub fn vertices(&self) -> &[Complex64] {
        &self.vertices
    }

    /// Triangles as counterclockwise vertex-index triples.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The boundary vertices in counterclockwise order, starting at the polygon's first vertex.
    pub fn boundary(&self) -> &[u32] {
        &self.boundary
    }

    /// Mesh index of each polygon vertex.
    pub fn polygon_vertices(&self) -> &[u32] {
        &self.polygon_vertices
    }

    /// The largest triangle area the refinement allowed.
    pub fn area_bound(&self) -> f64 {
        self.area_bound
    }

    /// Mesh index of each of [`MeshParams::extra_vertices`], in order.
    pub fn extra_vertices(&self) -> &[u32] {
        &self.extra_vertices
    }

    /// The three corners of triangle `t`.
    pub fn corners(&self, t: usize) -> [Complex64; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// Triangle areas `½ (b - a) × (c - a)` (positive: triangles are counterclockwise), the
    /// quadrature weights of the barycenters.
    pub fn areas(&self) -> Vec<f64> {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                0.5 * crate::cross(b - a, c - a)
            })
            .collect()
    }

    /// Triangle barycenters `(a + b + c) / 3`: the interior samples B.
    pub fn barycenters(&self) -> Vec<Complex64> {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                (a + b + c) / 3.0
            })
            .collect()
    }

    /// Index of the vertex nearest to `z`.
    pub fn nearest_vertex(&self, z: Complex64) -> u32 {
        let mut best = (0u32, f64::INFINITY);
        for (i, v) in self.vertices.iter().enumerate() {
            let d = (v - z).norm_sqr();
            if d < best.1 {
                best = (i as u32, d);
            }
        }
        best.0
    }

    /// Vertex adjacency through triangle edges.
    pub fn adjacency(&self) -> Adjacency {
        let n = self.vertices.len();
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); n];
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                lists[a as usize].push(b);
                lists[b as usize].push(a);
            }
        }
        let mut offsets = Vec::with_capacity(n + 1);
        let mut neighbors = Vec::new();
        offsets.push(0);
        for mut l in lists {
            l.sort_unstable();
            l.dedup();
            neighbors.extend(l);
            offsets.push(neighbors.len() as u32);
        }
        Adjacency { offsets, neighbors }
    }

    /// Breadth-first spanning tree of the vertex graph from `root`.
    pub fn spanning_tree(&self, root: u32) -> SpanningTree {
        let adj = self.adjacency();
        let n = self.vertices.len();
        let mut parent = vec![u32::MAX; n];
        let mut order = Vec::with_capacity(n);
        let mut queue = VecDeque::from([root]);
        parent[root as usize] = root;
        while let Some(v) = queue.pop_front() {
            order.push(v);
            for &w in adj.neighbors(v) {
                if parent[w as usize] == u32::MAX {
                    parent[w as usize] = v;
                    queue.push_back(w);
                }
            }
        }
        SpanningTree {
            root,
            parent,
            order,
        }
    }
}

/// Follows the directed edges that have no twin (the boundary of a counterclockwise mesh).
fn boundary_loop(triangles: &[[u32; 3]], start: u32) -> Vec<u32> {
    let mut directed: HashSet<(u32, u32)> = HashSet::with_capacity(triangles.len() * 3);
    for t in triangles {
        for k in 0..3 {
            directed.insert((t[k], t[(k + 1) % 3]));
        }
    }
    let next: HashMap<u32, u32> = directed
        .iter()
        .filter(|(a, b)| !directed.contains(&(*b, *a)))
        .map(|&(a, b)| (a, b))
        .collect();
    let mut out = vec![start];
    let mut cur = start;
    while let Some(&nx) = next.get(&cur) {
        if nx == start || out.len() > next.len() {
            break;
        }
        out.push(nx);
        cur = nx;
    }
    out
}

/// Compressed vertex adjacency lists.
#[derive(Debug, Clone, PartialEq)]
pub struct Adjacency {
    offsets: Vec<u32>,
    neighbors: Vec<u32>,
}

impl Adjacency {
    /// Neighbours of vertex `v`, sorted.
    pub fn neighbors(&self, v: u32) -> &[u32] {
        &self.neighbors[self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize]
    }
}

/// A spanning tree of the mesh's vertex graph. `parent[root] == root`; `order` lists every
/// reached vertex after its parent, so integrating along it visits parents first.
#[derive(Debug, Clone, PartialEq)]
pub struct SpanningTree {
    pub root: u32,
    pub parent: Vec<u32>,
    pub order: Vec<u32>,
}

impl SpanningTree {
    /// Whether every vertex is reached.
    pub fn spans(&self) -> bool {
        self.parent.iter().all(|&p| p != u32::MAX)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;

    fn l_shape() -> Polygon {
        Polygon::new(&[
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ])
        .unwrap()
    }

    fn check_mesh(poly: &Polygon, mesh: &Mesh) {
        let mut area = 0.0;
        for t in 0..mesh.triangles().len() {
            let [a, b, cc] = mesh.corners(t);
            let signed = 0.5 * crate::cross(b - a, cc - a);
            assert!(signed > 0.0, "triangle {t} is not counterclockwise");
            area += signed;
            let g = (a + b + cc) / 3.0;
            assert!(poly.contains(g), "triangle {t} lies outside");
        }
        assert!((area - poly.area()).abs() < 1e-9 * poly.area());
        for &v in mesh.polygon_vertices() {
            assert!(poly.vertices().contains(&mesh.vertices()[v as usize]));
        }
        // The boundary loop walks the whole polygon perimeter.
        let b = mesh.boundary();
        let len: f64 = (0..b.len())
            .map(|i| {
                (mesh.vertices()[b[(i + 1) % b.len()] as usize] - mesh.vertices()[b[i] as usize])
                    .norm()
            })
            .sum();
        assert!((len - poly.perimeter()).abs() < 1e-9 * poly.perimeter());
    }

    #[test]
    fn l_shape_hits_target_band() {
        let poly = l_shape();
        for target in [200, 2000, 10_000] {
            let mesh = Mesh::build(
                &poly,
                &MeshParams {
                    triangles: target,
                    ..Default::default()
                },
            )
            .unwrap();
            let n = mesh.triangles().len() as f64;
            assert!(
                (n - target as f64).abs() <= 0.15 * target as f64,
                "{n} triangles for target {target}"
            );
            check_mesh(&poly, &mesh);
        }
    }

    #[test]
    fn extra_vertices_are_exact_mesh_vertices() {
        let poly = l_shape();
        let extra = vec![
            c(0.5, 0.5),
            c(1.5, 0.25),
            c(0.123456789, 1.87654321),
            c(2.0, 0.5),
        ];
        let mesh = Mesh::build(
            &poly,
            &MeshParams {
                triangles: 500,
                extra_vertices: extra.clone(),
                ..Default::default()
            },
        )
        .unwrap();
        for (k, &v) in mesh.extra_vertices().iter().enumerate() {
            assert_eq!(mesh.vertices()[v as usize], extra[k]);
        }
        check_mesh(&poly, &mesh);
        let outside = Mesh::build(
            &poly,
            &MeshParams {
                triangles: 500,
                extra_vertices: vec![c(1.5, 1.5)],
                ..Default::default()
            },
        );
        assert!(matches!(
            outside,
            Err(MeshError::ExtraVertexOutside { index: 0, .. })
        ));
    }

    #[test]
    fn spanning_tree_reaches_every_vertex() {
        let poly = l_shape();
        let mesh = Mesh::build(
            &poly,
            &MeshParams {
                triangles: 1000,
                ..Default::default()
            },
        )
        .unwrap();
        let root = mesh.nearest_vertex(c(0.5, 0.5));
        let tree = mesh.spanning_tree(root);
        assert!(tree.spans());
        assert_eq!(tree.order.len(), mesh.vertices().len());
        assert_eq!(tree.order[0], root);
        let adj = mesh.adjacency();
        let mut seen = vec![false; mesh.vertices().len()];
        for &v in &tree.order {
            let p = tree.parent[v as usize];
            assert!(v == root || seen[p as usize], "parent after child");
            assert!(
                v == root || adj.neighbors(v).contains(&p),
                "tree edge is not a mesh edge"
            );
            seen[v as usize] = true;
        }
    }

    #[test]
    fn small_target_on_many_vertices_keeps_the_closest() {
        // A 200-gon cannot have fewer than 198 triangles; ask for 20.
        let pts: Vec<[f64; 2]> = (0..200)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / 200.0;
                [t.cos(), t.sin()]
            })
            .collect();
        let poly = Polygon::new(&pts).unwrap();
        let mesh = Mesh::build(
            &poly,
            &MeshParams {
                triangles: 20,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(mesh.triangles().len() >= 198);
        check_mesh(&poly, &mesh);
        assert!(
            Mesh::build(
                &poly,
                &MeshParams {
                    triangles: 0,
                    ..Default::default()
                }
            )
            .is_err()
        );
    }
}
