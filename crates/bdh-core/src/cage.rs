//! The Cauchy cage P̂ (Section 5.1): "a polygon that is obtained by slightly offsetting P in the
//! outward normal direction", supersampled "such that it has at least 25 vertices".
//!
//! The Cauchy coordinates of [`crate::cauchy`] are singular on the cage, so the cage must contain
//! the domain strictly; every constructor checks it.

use num_complex::Complex64;
use thiserror::Error;

use crate::polygon::{
    Polygon, PolygonError, check_simple_loop, loop_edges, point_in_polygon, segments_intersect,
    sweep_segment_pairs,
};

/// How far the cage lies outside the polygon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CageOffset {
    /// A fraction of the polygon's perimeter (the paper's default is 0.001, "0.1% of the overall
    /// length of P").
    Fraction(f64),
    /// An absolute distance.
    Absolute(f64),
}

/// Parameters of the offset cage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CageParams {
    pub offset: CageOffset,
    /// Edges are subdivided until the cage has at least this many vertices (paper: 25).
    pub min_vertices: usize,
    /// A convex corner whose miter would reach farther than `miter_limit · d` is squared off
    /// with two vertices; a reflex corner's miter is clamped to that length.
    pub miter_limit: f64,
}

impl Default for CageParams {
    fn default() -> Self {
        Self {
            offset: CageOffset::Fraction(0.001),
            min_vertices: 25,
            miter_limit: 4.0,
        }
    }
}

/// Why a cage could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CageError {
    #[error("cage offset must be positive and finite, got {0}")]
    BadOffset(f64),
    #[error("the cage is not a valid polygon: {0}")]
    Polygon(#[from] PolygonError),
    #[error("polygon vertex {vertex} is not strictly inside the cage")]
    VertexOutside { vertex: usize },
    #[error("the cage winds {0} times around the polygon; it must wind once")]
    Winding(i64),
    #[error("cage: {0}")]
    Limit(#[from] crate::limits::LimitError),
    #[error("polygon edge {polygon_edge} meets cage edge {cage_edge}")]
    EdgesMeet {
        polygon_edge: usize,
        cage_edge: usize,
    },
}

/// A counterclockwise cage `z_1..z_n` that strictly contains the domain polygon.
#[derive(Debug, Clone, PartialEq)]
pub struct Cage {
    vertices: Vec<Complex64>,
    /// `(used, requested)` offset distances of an offset cage.
    offset_distance: Option<(f64, f64)>,
}

impl Cage {
    /// The miter offset of `polygon` by the distance of `params`, supersampled to at least
    /// `params.min_vertices` vertices.
    pub fn offset(polygon: &Polygon, params: &CageParams) -> Result<Self, CageError> {
        let d = match params.offset {
            CageOffset::Fraction(f) => f * polygon.perimeter(),
            CageOffset::Absolute(d) => d,
        };
        if !(d > 0.0 && d.is_finite()) {
            return Err(CageError::BadOffset(d));
        }
        let most = crate::limits::MAX_CAGE_VERTICES as u64;
        crate::limits::check(
            "the requested cage vertex count",
            params.min_vertices as u64,
            most,
        )?;
        crate::limits::check("the cage's vertex count", polygon.len() as u64, most)?;
        // Where the polygon has a gap narrower than 2d, the offset would overlap itself: shrink
        // d until the cage is simple and contains the polygon.
        let mut distance = d;
        let mut last_err = None;
        for _ in 0..40 {
            let offset = miter_offset(polygon.vertices(), distance, params.miter_limit.max(1.0));
            let vertices = supersample(&offset, params.min_vertices);
            match Self::containing(vertices, polygon) {
                Ok(mut cage) => {
                    cage.offset_distance = Some((distance, d));
                    return Ok(cage);
                }
                Err(e) => last_err = Some(e),
            }
            distance *= 0.7;
        }
        Err(last_err.expect("at least one attempt"))
    }

    /// An explicit cage; it is validated as a polygon (so a clockwise one is reversed) and must
    /// strictly contain `polygon`.
    pub fn explicit(points: &[[f64; 2]], polygon: &Polygon) -> Result<Self, CageError> {
        crate::limits::check(
            "the cage's vertex count",
            points.len() as u64,
            crate::limits::MAX_CAGE_VERTICES as u64,
        )?;
        let vertices = points.iter().map(|p| Complex64::new(p[0], p[1])).collect();
        Self::containing(vertices, polygon)
    }

    /// The cage of a given harmonic map (e.g. a reference made elsewhere). It may self-intersect
    /// away from the domain: what the Cauchy coordinates need is that no cage edge meets the
    /// polygon and that the cage winds once around it (`Σ C_j = 1` inside). A cage that winds
    /// once clockwise is reversed; `Ok((cage, reversed))`.
    pub fn winding_once(points: &[[f64; 2]], polygon: &Polygon) -> Result<(Self, bool), CageError> {
        crate::limits::check(
            "the cage's vertex count",
            points.len() as u64,
            crate::limits::MAX_CAGE_VERTICES as u64,
        )?;
        let mut vertices: Vec<Complex64> =
            points.iter().map(|p| Complex64::new(p[0], p[1])).collect();
        if vertices.len() < 3 {
            return Err(PolygonError::TooFewVertices {
                count: vertices.len(),
            }
            .into());
        }
        if let Some(i) = vertices
            .iter()
            .position(|z| !(z.re.is_finite() && z.im.is_finite()))
        {
            return Err(PolygonError::NonFinite {
                vertex: i,
                x: vertices[i].re,
                y: vertices[i].im,
            }
            .into());
        }
        let w = polygon.vertices()[0];
        let n = vertices.len();
        let turns: f64 = (0..n)
            .map(|j| ((vertices[(j + 1) % n] - w) / (vertices[j] - w)).arg())
            .sum::<f64>()
            / std::f64::consts::TAU;
        let winding = turns.round() as i64;
        let reversed = winding == -1;
        if reversed {
            vertices.reverse();
        } else if winding != 1 {
            return Err(CageError::Winding(winding));
        }
        check_edges_apart(&vertices, polygon)?;
        Ok((
            Self {
                vertices,
                offset_distance: None,
            },
            reversed,
        ))
    }

    /// A cage that is not checked against a domain, e.g. the cage a reference map was made with.
    /// It must still be a simple polygon.
    pub fn standalone(points: &[[f64; 2]]) -> Result<Self, CageError> {
        let mut vertices: Vec<Complex64> =
            points.iter().map(|p| Complex64::new(p[0], p[1])).collect();
        if check_simple_loop(&vertices)? < 0.0 {
            vertices.reverse();
        }
        Ok(Self {
            vertices,
            offset_distance: None,
        })
    }

    fn containing(mut vertices: Vec<Complex64>, polygon: &Polygon) -> Result<Self, CageError> {
        if check_simple_loop(&vertices)? < 0.0 {
            vertices.reverse();
        }
        check_strictly_contains(&vertices, polygon)?;
        Ok(Self {
            vertices,
            offset_distance: None,
        })
    }

    /// The vertices `z_1..z_n`, counterclockwise.
    pub fn vertices(&self) -> &[Complex64] {
        &self.vertices
    }

    /// For an offset cage, the distance used and the distance asked for. They differ where the
    /// polygon has a gap narrower than twice the requested offset: the distance is then reduced by
    /// factors of 0.7 until the cage is simple and strictly contains the polygon.
    pub fn offset_distance(&self) -> Option<(f64, f64)> {
        self.offset_distance
    }

    /// Number of cage vertices n.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Always false: a cage has at least three vertices.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Smallest distance from `z` to a cage edge: how far `z` is from the coordinates'
    /// singularities.
    pub fn distance(&self, z: Complex64) -> f64 {
        loop_edges(&self.vertices)
            .iter()
            .map(|&(a, b)| crate::polygon::point_segment_distance(z, a, b))
            .fold(f64::INFINITY, f64::min)
    }
}

/// Every polygon vertex inside the cage, and no polygon edge meeting a cage edge.
fn check_strictly_contains(cage: &[Complex64], polygon: &Polygon) -> Result<(), CageError> {
    for (i, &w) in polygon.vertices().iter().enumerate() {
        if !point_in_polygon(cage, w) {
            return Err(CageError::VertexOutside {
                vertex: polygon.source_indices()[i],
            });
        }
    }
    check_edges_apart(cage, polygon)
}

/// No polygon edge meets a cage edge.
fn check_edges_apart(cage: &[Complex64], polygon: &Polygon) -> Result<(), CageError> {
    let pe = loop_edges(polygon.vertices());
    let ce = loop_edges(cage);
    let mut hit = None;
    sweep_segment_pairs(&pe, &ce, false, |i, j| {
        if segments_intersect(pe[i].0, pe[i].1, ce[j].0, ce[j].1) {
            hit = Some((i, j));
            return true;
        }
        false
    });
    match hit {
        Some((i, j)) => Err(CageError::EdgesMeet {
            polygon_edge: polygon.source_indices()[i],
            cage_edge: j,
        }),
        None => Ok(()),
    }
}

/// Offsets a counterclockwise loop outward by `d`. Each vertex moves along the bisector of its
/// two edge normals by `d / cos(θ/2)` (θ the angle between the normals), so both offset edges stay
/// at distance `d`; convex corners sharper than the limit get two vertices (a square cap at
/// distance `d`), reflex ones a miter clamped to `limit · d`.
fn miter_offset(pts: &[Complex64], d: f64, limit: f64) -> Vec<Complex64> {
    let n = pts.len();
    let mut out = Vec::with_capacity(n + 8);
    for i in 0..n {
        let prev = pts[(i + n - 1) % n];
        let cur = pts[i];
        let next = pts[(i + 1) % n];
        let e1 = (cur - prev).unscale((cur - prev).norm());
        let e2 = (next - cur).unscale((next - cur).norm());
        // Outward normal of a counterclockwise edge: the direction rotated by -90°.
        let n1 = Complex64::new(e1.im, -e1.re);
        let n2 = Complex64::new(e2.im, -e2.re);
        let sum = n1 + n2;
        let cos_half = (sum.norm() / 2.0).max(1e-12);
        let miter = 1.0 / cos_half;
        let convex = crate::cross(e1, e2) > 0.0;
        let bisector = sum.unscale(sum.norm().max(1e-300));
        if miter <= limit {
            out.push(cur + bisector * (d * miter));
        } else if convex {
            out.push(cur + (n1 + e1) * d);
            out.push(cur + (n2 - e2) * d);
        } else {
            out.push(cur + bisector * (d * limit));
        }
    }
    out
}

/// Subdivides edges of a closed loop until it has at least `min_vertices` vertices, each edge
/// into pieces of as equal a length as the counts allow (longest piece first).
fn supersample(pts: &[Complex64], min_vertices: usize) -> Vec<Complex64> {
    let n = pts.len();
    if n >= min_vertices {
        return pts.to_vec();
    }
    let len: Vec<f64> = (0..n).map(|i| (pts[(i + 1) % n] - pts[i]).norm()).collect();
    let mut pieces = vec![1usize; n];
    for _ in n..min_vertices {
        let (best, _) = (0..n)
            .map(|i| (i, len[i] / pieces[i] as f64))
            .fold((0, -1.0), |b, x| if x.1 > b.1 { x } else { b });
        pieces[best] += 1;
    }
    let mut out = Vec::with_capacity(min_vertices);
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        for k in 0..pieces[i] {
            out.push(a + (b - a) * (k as f64 / pieces[i] as f64));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(pts: &[[f64; 2]]) -> Polygon {
        Polygon::new(pts).unwrap()
    }

    #[test]
    fn square_offset_is_at_distance_d() {
        let p = poly(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let params = CageParams {
            offset: CageOffset::Absolute(0.1),
            min_vertices: 4,
            ..Default::default()
        };
        let cage = Cage::offset(&p, &params).unwrap();
        assert_eq!(cage.len(), 4);
        let on = |x: f64| (x + 0.1).abs() < 1e-12 || (x - 1.1).abs() < 1e-12;
        for z in cage.vertices() {
            assert!(on(z.re) && on(z.im), "{z}");
        }
        // Every polygon edge is at distance 0.1 from the cage.
        for w in p.vertices() {
            assert!((cage.distance(*w) - 0.1).abs() < 1e-12);
        }
    }

    #[test]
    fn default_offset_is_fraction_of_perimeter_and_supersampled() {
        let p = poly(&[[0.0, 0.0], [6.0, 0.0], [6.0, 1.0], [0.0, 1.0]]);
        let cage = Cage::offset(&p, &CageParams::default()).unwrap();
        assert_eq!(cage.len(), 25);
        let d = 0.001 * 14.0;
        for w in p.vertices() {
            assert!((cage.distance(*w) - d).abs() < 1e-9);
        }
        let (lo, hi) = crate::polygon::bounding_box(cage.vertices());
        assert!((lo.re + d).abs() < 1e-12 && (hi.im - 1.0 - d).abs() < 1e-12);
    }

    #[test]
    fn sharp_corners_do_not_spike() {
        // A thin wedge: 2° tip at the origin, and a reflex notch.
        let tip = 2f64.to_radians();
        let half = 10.0 * (tip / 2.0).tan();
        let p = poly(&[
            [0.0, 0.0],
            [10.0, -half],
            [10.0, -0.05],
            [9.0, 0.0],
            [10.0, 0.05],
            [10.0, half],
        ]);
        let params = CageParams {
            offset: CageOffset::Absolute(0.01),
            min_vertices: 0,
            miter_limit: 4.0,
        };
        let cage = Cage::offset(&p, &params).unwrap();
        for z in cage.vertices() {
            let near = p
                .vertices()
                .iter()
                .map(|w| (z - w).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(near <= 0.01 * 4.0 + 1e-12, "vertex {z} is {near} away");
        }
    }

    #[test]
    fn explicit_cage_must_contain() {
        let p = poly(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let ok = Cage::explicit(&[[-1.0, -1.0], [2.0, -1.0], [2.0, 2.0], [-1.0, 2.0]], &p);
        assert!(ok.is_ok());
        // Clockwise explicit cages are reversed.
        let cw = Cage::explicit(&[[-1.0, -1.0], [-1.0, 2.0], [2.0, 2.0], [2.0, -1.0]], &p).unwrap();
        assert!(crate::polygon::signed_area(cw.vertices()) > 0.0);
        let cut = Cage::explicit(&[[-1.0, -1.0], [0.5, -1.0], [0.5, 2.0], [-1.0, 2.0]], &p);
        assert!(matches!(cut, Err(CageError::VertexOutside { .. })));
        let touching = Cage::explicit(&[[0.0, -1.0], [2.0, -1.0], [2.0, 2.0], [0.0, 2.0]], &p);
        assert!(matches!(touching, Err(CageError::EdgesMeet { .. })));
        // A notch of the cage entering the polygon between two of its vertices.
        let notch = Cage::explicit(
            &[
                [-1.0, -1.0],
                [2.0, -1.0],
                [2.0, 2.0],
                [0.5, 2.0],
                [0.5, 0.5],
                [0.4, 2.0],
                [-1.0, 2.0],
            ],
            &p,
        );
        assert!(matches!(notch, Err(CageError::EdgesMeet { .. })));
    }

    #[test]
    fn narrow_gap_reduces_the_offset() {
        // A U whose slot is 0.02 wide: an offset of 0.05 would close it.
        let p = poly(&[
            [0.0, 0.0],
            [2.01, 0.0],
            [2.01, 2.0],
            [1.01, 2.0],
            [1.01, 0.5],
            [0.99, 0.5],
            [0.99, 2.0],
            [0.0, 2.0],
        ]);
        let params = CageParams {
            offset: CageOffset::Absolute(0.05),
            ..Default::default()
        };
        let cage = Cage::offset(&p, &params).unwrap();
        let (used, asked) = cage.offset_distance().unwrap();
        assert_eq!(asked, 0.05);
        assert!(used < 0.01 && used > 0.0, "{used}");
        for w in p.vertices() {
            assert!(cage.distance(*w) > 0.0);
        }
    }

    #[test]
    fn a_self_intersecting_reference_cage_that_winds_once() {
        let p = poly(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        // A loop with a small twisted ear far from the square: winding 1 around it.
        let pts = [
            [-1.0, -1.0],
            [2.0, -1.0],
            [2.0, 2.0],
            [3.0, 3.0],
            [3.0, 2.5],
            [2.5, 3.0],
            [-1.0, 2.0],
        ];
        assert!(Cage::explicit(&pts, &p).is_err());
        let (cage, reversed) = Cage::winding_once(&pts, &p).unwrap();
        assert!(!reversed && cage.len() == 7);
        let mut cw = pts;
        cw.reverse();
        assert!(Cage::winding_once(&cw, &p).unwrap().1);
        // Reproduction still holds inside: Σ C_j z_j = z.
        let z = crate::c(0.3, 0.6);
        let coeffs = cage.vertices().to_vec();
        let got = crate::cauchy::eval(cage.vertices(), &coeffs, z, crate::cauchy::Order::Value);
        assert!((got - z).norm() < 1e-12);
        let twice = [
            [-1.0, -1.0],
            [2.0, -1.0],
            [2.0, 2.0],
            [-1.0, 2.0],
            [-1.5, -1.5],
            [2.5, -1.5],
            [2.5, 2.5],
            [-1.5, 2.5],
        ];
        assert!(matches!(
            Cage::winding_once(&twice, &p),
            Err(CageError::Winding(2))
        ));
    }

    #[test]
    fn bad_offset() {
        let p = poly(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        for d in [0.0, -1.0, f64::NAN] {
            let params = CageParams {
                offset: CageOffset::Absolute(d),
                ..Default::default()
            };
            assert!(matches!(
                Cage::offset(&p, &params),
                Err(CageError::BadOffset(_))
            ));
        }
    }
}
