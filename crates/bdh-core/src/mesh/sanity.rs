//! What a built mesh promises, checked: [`Mesh::sanity_check`]. Modelled on spade's
//! `sanity_check`, which panics at the first broken invariant; this one returns every defect
//! it finds beside the mesh's quality figures, so that tests and the command can say what is
//! wrong and where.

use std::collections::HashMap;

use thiserror::Error;

use super::{Mesh, MeshParams};
use crate::polygon::Polygon;

/// Input corners sharper than this may force smaller angles than the limit in the triangles
/// near them (Ruppert's refinement is guaranteed only for input angles of at least 60°; spade
/// protects sharper ones by not splitting the triangles around them). "Near" is within half the
/// corner's shorter edge.
pub const FORCING_CORNER_DEG: f64 = 60.0;

/// Quality figures of a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshQuality {
    /// The smallest angle of any triangle, in degrees.
    pub min_angle_deg: f64,
    /// The smallest angle of the triangles that no sharp input corner excuses.
    pub min_unforced_angle_deg: f64,
    /// Triangles with an angle under 10°.
    pub under_10_deg: usize,
    /// Triangles excused by a sharp input corner (with a vertex near a polygon vertex whose
    /// interior angle is under [`FORCING_CORNER_DEG`]).
    pub forced: usize,
    /// The largest triangle area over the area bound of the refinement.
    pub max_area_ratio: f64,
    /// The largest edge over the median edge.
    pub edge_ratio: f64,
}

/// A broken promise of a mesh.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MeshDefect {
    #[error(
        "triangle {triangle} at ({x:.6}, {y:.6}) has an angle of {angle_deg:.2}°, under the requested {limit_deg}°"
    )]
    SmallAngle {
        triangle: usize,
        x: f64,
        y: f64,
        angle_deg: f64,
        limit_deg: f64,
    },
    #[error(
        "triangle {triangle} at ({x:.6}, {y:.6}) has area {area:.3e}, above the refinement's bound {bound:.3e}"
    )]
    AboveAreaBound {
        triangle: usize,
        x: f64,
        y: f64,
        area: f64,
        bound: f64,
    },
    #[error("triangle {triangle} is not counterclockwise (signed area {area:.3e})")]
    Orientation { triangle: usize, area: f64 },
    #[error("edge ({a}, {b}) belongs to {count} triangles")]
    NonManifoldEdge { a: u32, b: u32, count: usize },
    #[error("the boundary loop is not the polygon: {0}")]
    Boundary(String),
    #[error("extra vertex {index} is not a mesh vertex at its position")]
    ExtraVertex { index: usize },
    #[error("the triangles cover an area of {area} instead of the polygon's {expected}")]
    Area { area: f64, expected: f64 },
}

/// What [`Mesh::sanity_check`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshSanity {
    pub quality: MeshQuality,
    pub defects: Vec<MeshDefect>,
}

impl MeshSanity {
    /// Whether the mesh keeps every promise.
    pub fn is_sane(&self) -> bool {
        self.defects.is_empty()
    }
}

impl std::fmt::Display for MeshSanity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let q = &self.quality;
        write!(
            f,
            "smallest angle {:.2}° ({:.2}° where no sharp corner forces less), {} under 10°, largest area {:.2}× the bound, largest edge {:.2}× the median",
            q.min_angle_deg,
            q.min_unforced_angle_deg,
            q.under_10_deg,
            q.max_area_ratio,
            q.edge_ratio
        )?;
        for d in self.defects.iter().take(5) {
            write!(f, "; {d}")?;
        }
        if self.defects.len() > 5 {
            write!(f, "; and {} more defects", self.defects.len() - 5)?;
        }
        Ok(())
    }
}

/// The three interior angles of triangle `[a, b, c]`, in degrees, in corner order.
pub fn angles_deg(
    a: num_complex::Complex64,
    b: num_complex::Complex64,
    c: num_complex::Complex64,
) -> [f64; 3] {
    let angle =
        |p: num_complex::Complex64, q: num_complex::Complex64, r: num_complex::Complex64| {
            let (u, v) = (q - p, r - p);
            crate::cross(u, v)
                .abs()
                .atan2(crate::dot(u, v))
                .to_degrees()
        };
    [angle(a, b, c), angle(b, c, a), angle(c, a, b)]
}

impl Mesh {
    /// Checks what [`Mesh::build`] promises for `polygon` and `params`: counterclockwise
    /// triangles whose edges meet at most two at a time and whose areas sum to the polygon's;
    /// a boundary loop that walks the polygon's vertices in order with every other boundary
    /// vertex on a polygon edge; the extra vertices at their positions; no triangle above the
    /// refinement's area bound; and every angle at least `params.min_angle_deg`, except in
    /// triangles near a polygon corner sharper than [`FORCING_CORNER_DEG`].
    pub fn sanity_check(&self, polygon: &Polygon, params: &MeshParams) -> MeshSanity {
        let mut defects = Vec::new();
        let v = &self.vertices;
        let scale = polygon.perimeter();
        // Polygon corners sharp enough to force small angles.
        let n = polygon.len();
        let pv = polygon.vertices();
        // (corner, radius of its excused neighbourhood)
        let sharp: Vec<(num_complex::Complex64, f64)> = (0..n)
            .filter_map(|i| {
                let (prev, cur, next) = (pv[(i + n - 1) % n], pv[i], pv[(i + 1) % n]);
                (interior_angle_deg(prev, cur, next) < FORCING_CORNER_DEG)
                    .then(|| (cur, 0.5 * (prev - cur).norm().min((next - cur).norm())))
            })
            .collect();
        let near_sharp =
            |z: num_complex::Complex64| sharp.iter().any(|(c, r)| (z - c).norm() <= *r);
        let mut quality = MeshQuality {
            min_angle_deg: f64::INFINITY,
            min_unforced_angle_deg: f64::INFINITY,
            under_10_deg: 0,
            forced: 0,
            max_area_ratio: 0.0,
            edge_ratio: 0.0,
        };
        let mut area = 0.0;
        let mut edges: HashMap<(u32, u32), usize> =
            HashMap::with_capacity(3 * self.triangles.len());
        let mut lengths = Vec::with_capacity(3 * self.triangles.len());
        for (t, tri) in self.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| v[i as usize]);
            let centroid = (a + b + c) / 3.0;
            let (x, y) = (centroid.re, centroid.im);
            let signed = 0.5 * crate::cross(b - a, c - a);
            area += signed;
            if signed <= 0.0 {
                defects.push(MeshDefect::Orientation {
                    triangle: t,
                    area: signed,
                });
            }
            if self.area_bound.is_finite() {
                quality.max_area_ratio = quality.max_area_ratio.max(signed / self.area_bound);
                // Spade's bound is on the area it measures; a relative slack of 1e-9 covers
                // its rounding.
                if signed > self.area_bound * (1.0 + 1e-9) {
                    defects.push(MeshDefect::AboveAreaBound {
                        triangle: t,
                        x,
                        y,
                        area: signed,
                        bound: self.area_bound,
                    });
                }
            }
            let smallest = angles_deg(a, b, c)
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            quality.min_angle_deg = quality.min_angle_deg.min(smallest);
            if smallest < 10.0 {
                quality.under_10_deg += 1;
            }
            if [a, b, c].into_iter().any(near_sharp) {
                quality.forced += 1;
            } else {
                quality.min_unforced_angle_deg = quality.min_unforced_angle_deg.min(smallest);
                // Spade refines to the limit up to its own rounding of the angle test.
                if smallest < params.min_angle_deg - 1e-6 {
                    defects.push(MeshDefect::SmallAngle {
                        triangle: t,
                        x,
                        y,
                        angle_deg: smallest,
                        limit_deg: params.min_angle_deg,
                    });
                }
            }
            for k in 0..3 {
                let (p, q) = (tri[k], tri[(k + 1) % 3]);
                *edges.entry((p.min(q), p.max(q))).or_default() += 1;
                lengths.push((v[p as usize] - v[q as usize]).norm());
            }
        }
        for (&(a, b), &count) in &edges {
            if count > 2 {
                defects.push(MeshDefect::NonManifoldEdge { a, b, count });
            }
        }
        if !lengths.is_empty() {
            lengths.sort_by(f64::total_cmp);
            quality.edge_ratio = lengths[lengths.len() - 1] / lengths[lengths.len() / 2];
        }
        if (area - polygon.area()).abs() > 1e-9 * polygon.area() {
            defects.push(MeshDefect::Area {
                area,
                expected: polygon.area(),
            });
        }
        let boundary_edges = edges.values().filter(|&&c| c == 1).count();
        if let Err(why) = self.boundary_is(polygon, boundary_edges, 1e-12 * scale) {
            defects.push(MeshDefect::Boundary(why));
        }
        for (index, (&i, &z)) in self
            .extra_vertices
            .iter()
            .zip(&params.extra_vertices)
            .enumerate()
        {
            if v.get(i as usize) != Some(&z) {
                defects.push(MeshDefect::ExtraVertex { index });
            }
        }
        if self.extra_vertices.len() != params.extra_vertices.len() {
            defects.push(MeshDefect::ExtraVertex {
                index: self.extra_vertices.len(),
            });
        }
        MeshSanity { quality, defects }
    }

    /// Whether the boundary loop is the polygon: it holds every boundary edge, meets the
    /// polygon's vertices in order, and its other vertices lie on the polygon's edges.
    fn boundary_is(
        &self,
        polygon: &Polygon,
        boundary_edges: usize,
        tol: f64,
    ) -> Result<(), String> {
        let (loop_, v, pv) = (&self.boundary, &self.vertices, polygon.vertices());
        if loop_.len() != boundary_edges {
            return Err(format!(
                "the loop has {} vertices but the mesh {} boundary edges (holes or a pinched boundary)",
                loop_.len(),
                boundary_edges
            ));
        }
        let n = pv.len();
        let mut corner = 0;
        for (k, &b) in loop_.iter().enumerate() {
            let z = v[b as usize];
            if corner < n && b == self.polygon_vertices[corner] {
                corner += 1;
                continue;
            }
            if corner == 0 {
                return Err(format!(
                    "the loop does not start at polygon vertex 0 (boundary vertex {k})"
                ));
            }
            let (p, q) = (pv[corner - 1], pv[corner % n]);
            if distance_to_segment(z, p, q) > tol {
                return Err(format!(
                    "boundary vertex {k} at ({}, {}) is off polygon edge {}",
                    z.re,
                    z.im,
                    corner - 1
                ));
            }
        }
        if corner != n {
            return Err(format!(
                "the loop meets {corner} of the polygon's {n} vertices"
            ));
        }
        Ok(())
    }
}

/// The interior angle at `cur` of a counterclockwise polygon, in degrees (0 to 360).
fn interior_angle_deg(
    prev: num_complex::Complex64,
    cur: num_complex::Complex64,
    next: num_complex::Complex64,
) -> f64 {
    let (to_prev, to_next) = (prev - cur, next - cur);
    let turn = crate::cross(to_next, to_prev).atan2(crate::dot(to_next, to_prev));
    turn.rem_euclid(std::f64::consts::TAU).to_degrees()
}

fn distance_to_segment(
    z: num_complex::Complex64,
    p: num_complex::Complex64,
    q: num_complex::Complex64,
) -> f64 {
    let d = q - p;
    let t = (crate::dot(z - p, d) / d.norm_sqr()).clamp(0.0, 1.0);
    (z - (p + d * t)).norm()
}
