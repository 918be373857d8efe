//! The domain boundary P: a simple, counterclockwise polygon (Section 5.1).
//!
//! Parse, don't validate: a [`Polygon`] that exists is finite, has at least three distinct
//! vertices, positive area, no self-intersections and is oriented counterclockwise. Consecutive
//! duplicate and collinear (up to rounding) vertices are removed on construction; a clockwise input is
//! reversed and [`Polygon::orientation_fixed`] reports it. Every rejection is a
//! [`PolygonError`] that names the offending vertex or edge pair by its index in the input.

use std::path::{Path, PathBuf};

use num_complex::Complex64;
use thiserror::Error;

use crate::{cross, dot};

/// Why a list of points is not a valid domain boundary. Indices refer to the input points; edge
/// `i` runs from input vertex `i` to the next kept vertex.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PolygonError {
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate ({x}, {y})")]
    NonFinite { vertex: usize, x: f64, y: f64 },
    /// Fewer than three distinct, non-collinear vertices remain.
    #[error("a polygon needs at least 3 distinct non-collinear vertices, this one has {count}")]
    TooFewVertices { count: usize },
    /// The signed area is zero.
    #[error("the polygon has zero area")]
    ZeroArea,
    /// Two edges that are not neighbours meet, or two neighbouring edges overlap.
    #[error(
        "edge {edge_a} (from vertex {edge_a}) and edge {edge_b} (from vertex {edge_b}) intersect"
    )]
    SelfIntersection { edge_a: usize, edge_b: usize },
    /// Beyond a resource limit.
    #[error("{0}")]
    Limit(#[from] crate::limits::LimitError),
}

/// Why a shape file could not be read into a [`Polygon`].
#[derive(Debug, Error)]
pub enum ShapeError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid JSON shape: {reason}")]
    Json { reason: String },
    #[error("invalid OBJ shape, line {line}: {reason}")]
    Obj { line: usize, reason: String },
    #[error("invalid SVG shape: {reason}")]
    Svg { reason: String },
    #[error("unsupported shape file {path}: expected .json, .obj or .svg")]
    UnsupportedFormat { path: PathBuf },
    #[error("invalid polygon: {0}")]
    Polygon(#[from] PolygonError),
    #[error("{0}")]
    Limit(#[from] crate::limits::LimitError),
}

/// The largest magnitude of a number in an SVG shape file: usvg flattens an arc of radius r
/// into a number of segments that grows with r, so unbounded numbers mean unbounded work.
pub const SVG_NUMBER_LIMIT: f64 = 1e7;

/// The first decimal number in `text` whose magnitude exceeds `limit`, as written.
fn svg_number_beyond(text: &str, limit: f64) -> Option<&str> {
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() || (b[i] == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let start = i;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                i += 1;
            }
            if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                let mut j = i + 1;
                if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                    j += 1;
                }
                if j < b.len() && b[j].is_ascii_digit() {
                    i = j;
                    while i < b.len() && b[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let token = &text[start..i];
            // Hex colours (#rrggbbaa) are not numbers.
            if start > 0 && b[start - 1] == b'#' {
                continue;
            }
            // A token like "1.2.3" is several numbers to SVG; its leading run is the largest.
            let value = token
                .split('.')
                .next()
                .filter(|int| !int.is_empty())
                .map_or_else(
                    || token.parse::<f64>().unwrap_or(0.0),
                    |int| {
                        token
                            .parse::<f64>()
                            .unwrap_or_else(|_| int.parse().unwrap_or(f64::INFINITY))
                    },
                );
            if value.abs() > limit {
                return Some(token);
            }
        } else {
            i += 1;
        }
    }
    None
}

/// A simple counterclockwise polygon with finite vertices and positive area.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    vertices: Vec<Complex64>,
    source_index: Vec<usize>,
    orientation_fixed: bool,
    removed: usize,
}

impl Polygon {
    /// Validates `points` (`[[x, y], ...]`, the closing edge implied) into a polygon.
    pub fn new(points: &[[f64; 2]]) -> Result<Self, PolygonError> {
        crate::limits::check(
            "the polygon's vertex count",
            points.len() as u64,
            crate::limits::MAX_POLYGON_VERTICES as u64,
        )?;
        for (i, p) in points.iter().enumerate() {
            if !p[0].is_finite() || !p[1].is_finite() {
                return Err(PolygonError::NonFinite {
                    vertex: i,
                    x: p[0],
                    y: p[1],
                });
            }
        }
        let mut verts: Vec<(Complex64, usize)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (Complex64::new(p[0], p[1]), i))
            .collect();
        remove_degenerate(&mut verts)?;
        if verts.len() < 3 {
            return Err(PolygonError::TooFewVertices { count: verts.len() });
        }
        let pts: Vec<Complex64> = verts.iter().map(|v| v.0).collect();
        let area = check_simple_loop(&pts).map_err(|e| match e {
            PolygonError::SelfIntersection { edge_a, edge_b } => PolygonError::SelfIntersection {
                edge_a: verts[edge_a].1,
                edge_b: verts[edge_b].1,
            },
            other => other,
        })?;
        let removed = points.len() - verts.len();
        let orientation_fixed = area < 0.0;
        if orientation_fixed {
            verts.reverse();
        }
        Ok(Self {
            vertices: verts.iter().map(|v| v.0).collect(),
            source_index: verts.iter().map(|v| v.1).collect(),
            orientation_fixed,
            removed,
        })
    }

    /// Reads a polygon from JSON: `[[x, y], ...]` or `{"points": [[x, y], ...]}`.
    pub fn from_json_str(text: &str) -> Result<Self, ShapeError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ShapeError::Json {
                reason: e.to_string(),
            })?;
        let points = points_from_json(&value).map_err(|reason| ShapeError::Json { reason })?;
        Ok(Self::new(&points)?)
    }

    /// Reads a polygon from Wavefront OBJ: `v x y [z]` lines (z ignored) and either one face
    /// `f` whose loop is the boundary, or line elements `l` that chain into one closed loop.
    pub fn from_obj_str(text: &str) -> Result<Self, ShapeError> {
        let points = points_from_obj(text)?;
        Ok(Self::new(&points)?)
    }

    /// Reads a polygon from SVG: the outline of the first closed subpath of the first path in
    /// document order (after usvg resolves shapes, `use` and transforms), with quadratic and cubic
    /// Bézier segments flattened to 16 chords each. SVG's y axis points down; it is flipped so the
    /// shape appears as drawn.
    pub fn from_svg_str(text: &str) -> Result<Self, ShapeError> {
        let err = |reason: String| ShapeError::Svg { reason };
        if let Some(x) = svg_number_beyond(text, SVG_NUMBER_LIMIT) {
            return Err(err(format!(
                "the number {x} is outside ±{SVG_NUMBER_LIMIT:e} (such arcs and curves flatten into unbounded work)"
            )));
        }
        let tree = usvg::Tree::from_str(text, &usvg::Options::default())
            .map_err(|e| err(e.to_string()))?;
        fn first_path(g: &usvg::Group) -> Option<&usvg::Path> {
            g.children().iter().find_map(|n| match n {
                usvg::Node::Path(p) => Some(p.as_ref()),
                usvg::Node::Group(g) => first_path(g),
                _ => None,
            })
        }
        let path = first_path(tree.root()).ok_or_else(|| err("the document has no path".into()))?;
        let tf = path.abs_transform();
        let map = |p: usvg::tiny_skia_path::Point| {
            let mut q = p;
            tf.map_point(&mut q);
            [q.x as f64, -(q.y as f64)]
        };
        const CHORDS: usize = 16;
        let mut pts: Vec<[f64; 2]> = Vec::new();
        let mut current = usvg::tiny_skia_path::Point::zero();
        for seg in path.data().segments() {
            use usvg::tiny_skia_path::PathSegment as S;
            match seg {
                S::MoveTo(p) => {
                    if !pts.is_empty() {
                        break;
                    }
                    pts.push(map(p));
                    current = p;
                }
                S::LineTo(p) => {
                    pts.push(map(p));
                    current = p;
                }
                S::QuadTo(c, p) => {
                    for k in 1..=CHORDS {
                        let t = k as f32 / CHORDS as f32;
                        let u = 1.0 - t;
                        let q = usvg::tiny_skia_path::Point::from_xy(
                            u * u * current.x + 2.0 * u * t * c.x + t * t * p.x,
                            u * u * current.y + 2.0 * u * t * c.y + t * t * p.y,
                        );
                        pts.push(map(q));
                    }
                    current = p;
                }
                S::CubicTo(c1, c2, p) => {
                    for k in 1..=CHORDS {
                        let t = k as f32 / CHORDS as f32;
                        let u = 1.0 - t;
                        let (a, b, cc, d) =
                            (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
                        let q = usvg::tiny_skia_path::Point::from_xy(
                            a * current.x + b * c1.x + cc * c2.x + d * p.x,
                            a * current.y + b * c1.y + cc * c2.y + d * p.y,
                        );
                        pts.push(map(q));
                    }
                    current = p;
                }
                S::Close => break,
            }
        }
        // The closing point repeats the first; Polygon::new drops it as a duplicate.
        Ok(Self::new(&pts)?)
    }

    /// Reads a `.json`, `.obj` or `.svg` shape file.
    pub fn from_file(path: &Path) -> Result<Self, ShapeError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        crate::limits::check_file(path)?;
        let read = || {
            std::fs::read_to_string(path).map_err(|source| ShapeError::Io {
                path: path.to_path_buf(),
                source,
            })
        };
        match ext.as_deref() {
            Some("json") => Self::from_json_str(&read()?),
            Some("obj") => Self::from_obj_str(&read()?),
            Some("svg") => Self::from_svg_str(&read()?),
            _ => Err(ShapeError::UnsupportedFormat {
                path: path.to_path_buf(),
            }),
        }
    }

    /// The vertices `w_1..w_N`, counterclockwise.
    pub fn vertices(&self) -> &[Complex64] {
        &self.vertices
    }

    /// Number of vertices N.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Always false: a polygon has at least three vertices.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Index in the input of each kept vertex.
    pub fn source_indices(&self) -> &[usize] {
        &self.source_index
    }

    /// Whether the input was clockwise and has been reversed.
    pub fn orientation_fixed(&self) -> bool {
        self.orientation_fixed
    }

    /// How many input vertices were dropped as consecutive duplicates or collinear (up to rounding).
    pub fn removed_vertices(&self) -> usize {
        self.removed
    }

    /// Edge `i` as `(w_i, w_{i+1})`, cyclically.
    pub fn edge(&self, i: usize) -> (Complex64, Complex64) {
        let n = self.vertices.len();
        (self.vertices[i % n], self.vertices[(i + 1) % n])
    }

    /// Area `½ Σ cross(w_i, w_{i+1}) > 0`.
    pub fn area(&self) -> f64 {
        signed_area(&self.vertices)
    }

    /// Perimeter `Σ |w_{i+1} - w_i|`.
    pub fn perimeter(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                let (a, b) = self.edge(i);
                (b - a).norm()
            })
            .sum()
    }

    /// Axis-aligned bounding box as `(min, max)` corners.
    pub fn bounding_box(&self) -> (Complex64, Complex64) {
        bounding_box(&self.vertices)
    }

    /// Diameter of the bounding box, a length scale for tolerances.
    pub fn diameter(&self) -> f64 {
        let (lo, hi) = self.bounding_box();
        (hi - lo).norm()
    }

    /// Whether `z` lies strictly inside (even-odd rule; points on the boundary count as outside).
    pub fn contains(&self, z: Complex64) -> bool {
        self.distance_to_boundary(z) > 0.0 && point_in_polygon(&self.vertices, z)
    }

    /// Euclidean distance from `z` to the boundary.
    pub fn distance_to_boundary(&self, z: Complex64) -> f64 {
        (0..self.len())
            .map(|i| {
                let (a, b) = self.edge(i);
                point_segment_distance(z, a, b)
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// Drops consecutive duplicates and collinear vertices (cyclically), until none is left.
/// Collinear means up to rounding: the boundary turns at the vertex by an angle whose sine is at
/// most [`COLLINEAR_SINE`] (the vertex is then within that fraction of its edges' lengths of
/// the line through its neighbours). Such turns are rounding of straight input, and spade's
/// refinement takes them for needle-sharp input angles that it must not split near, leaving
/// large and thin triangles. A vertex where the boundary turns back on itself (collinear,
/// reversing) is an overlap.
const COLLINEAR_SINE: f64 = 1e-12;

fn remove_degenerate(verts: &mut Vec<(Complex64, usize)>) -> Result<(), PolygonError> {
    loop {
        let n = verts.len();
        if n < 3 {
            verts.dedup_by(|a, b| a.0 == b.0);
            if verts.len() > 1 && verts[0].0 == verts[verts.len() - 1].0 {
                verts.pop();
            }
            return Ok(());
        }
        let mut drop = (0..n).find(|&i| verts[i].0 == verts[(i + 1) % n].0);
        for i in 0..n {
            if drop.is_some() {
                break;
            }
            let prev = verts[(i + n - 1) % n];
            let cur = verts[i];
            let next = verts[(i + 1) % n];
            let (u, v) = (cur.0 - prev.0, next.0 - cur.0);
            if cross(u, v).abs() <= COLLINEAR_SINE * u.norm() * v.norm() {
                if dot(u, v) > 0.0 {
                    drop = Some(i);
                    break;
                }
                return Err(PolygonError::SelfIntersection {
                    edge_a: prev.1,
                    edge_b: cur.1,
                });
            }
        }
        match drop {
            Some(i) => {
                verts.remove(i);
            }
            None => return Ok(()),
        }
    }
}

fn points_from_json(value: &serde_json::Value) -> Result<Vec<[f64; 2]>, String> {
    let list = match value {
        serde_json::Value::Array(a) => a,
        serde_json::Value::Object(o) => match o.get("points") {
            Some(serde_json::Value::Array(a)) => a,
            _ => return Err("expected an array [[x, y], ...] or {\"points\": [...]}".into()),
        },
        _ => return Err("expected an array [[x, y], ...] or {\"points\": [...]}".into()),
    };
    list.iter()
        .enumerate()
        .map(|(i, p)| match p.as_array().map(Vec::as_slice) {
            Some([x, y]) => match (x.as_f64(), y.as_f64()) {
                (Some(x), Some(y)) => Ok([x, y]),
                _ => Err(format!("point {i} has a coordinate that is not a number")),
            },
            _ => Err(format!("point {i} is not a pair [x, y]")),
        })
        .collect()
}

fn points_from_obj(text: &str) -> Result<Vec<[f64; 2]>, ShapeError> {
    let err = |line: usize, reason: String| ShapeError::Obj { line, reason };
    let mut verts: Vec<[f64; 2]> = Vec::new();
    let mut face: Option<(usize, Vec<usize>)> = None;
    let mut segments: Vec<(usize, usize, usize)> = Vec::new();
    for (ln, raw) in text.lines().enumerate() {
        let line_no = ln + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let coords: Vec<&str> = it.collect();
                if coords.len() < 2 {
                    return Err(err(line_no, "a vertex needs x and y".into()));
                }
                let parse = |s: &str| {
                    s.parse::<f64>()
                        .map_err(|_| err(line_no, format!("'{s}' is not a number")))
                };
                verts.push([parse(coords[0])?, parse(coords[1])?]);
            }
            Some(kind @ ("f" | "l")) => {
                let mut idx = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let k: i64 = first
                        .parse()
                        .map_err(|_| err(line_no, format!("'{tok}' is not a vertex index")))?;
                    let resolved = if k > 0 { k - 1 } else { verts.len() as i64 + k };
                    if k == 0 || resolved < 0 || resolved >= verts.len() as i64 {
                        return Err(err(
                            line_no,
                            format!("vertex index {k} is out of range (1..={})", verts.len()),
                        ));
                    }
                    idx.push(resolved as usize);
                }
                if kind == "f" {
                    if let Some((first, _)) = face {
                        return Err(err(
                            line_no,
                            format!(
                                "a second face; the shape must be one face loop (first at line {first})"
                            ),
                        ));
                    }
                    face = Some((line_no, idx));
                } else {
                    if idx.len() < 2 {
                        return Err(err(line_no, "a line element needs two vertices".into()));
                    }
                    segments.extend(idx.windows(2).map(|w| (w[0], w[1], line_no)));
                }
            }
            _ => {}
        }
    }
    let loop_idx = match (face, segments.is_empty()) {
        (Some(_), false) => {
            return Err(err(
                0,
                "both a face and line elements; give one boundary".into(),
            ));
        }
        (Some((_, idx)), true) => idx,
        (None, false) => chain_segments(&segments)?,
        (None, true) => return Err(err(0, "no face 'f' or line elements 'l'".into())),
    };
    Ok(loop_idx.iter().map(|&i| verts[i]).collect())
}

/// Chains `l` segments (pairs of vertex indices) into one closed loop.
fn chain_segments(segments: &[(usize, usize, usize)]) -> Result<Vec<usize>, ShapeError> {
    use std::collections::HashMap;
    let mut next: HashMap<usize, Vec<(usize, usize)>> = HashMap::new();
    for (k, &(a, b, _)) in segments.iter().enumerate() {
        if a == b {
            continue;
        }
        next.entry(a).or_default().push((b, k));
        next.entry(b).or_default().push((a, k));
    }
    for (v, adj) in &next {
        if adj.len() != 2 {
            let line = segments[adj[0].1].2;
            return Err(ShapeError::Obj {
                line,
                reason: format!(
                    "line elements do not form one closed loop: vertex {} has {} segments",
                    v + 1,
                    adj.len()
                ),
            });
        }
    }
    let start = segments.iter().find(|s| s.0 != s.1).map(|s| s.0);
    let Some(start) = start else {
        return Err(ShapeError::Obj {
            line: 0,
            reason: "line elements are empty".into(),
        });
    };
    let mut out = vec![start];
    let (mut prev_edge, mut cur) = (next[&start][0].1, next[&start][0].0);
    while cur != start {
        out.push(cur);
        let adj = &next[&cur];
        let (nv, ne) = if adj[0].1 == prev_edge {
            adj[1]
        } else {
            adj[0]
        };
        prev_edge = ne;
        cur = nv;
    }
    if out.len() != next.len() {
        return Err(ShapeError::Obj {
            line: 0,
            reason: format!(
                "line elements form more than one loop ({} of {} vertices in the first)",
                out.len(),
                next.len()
            ),
        });
    }
    Ok(out)
}

/// `½ Σ cross(w_i, w_{i+1})`, positive for counterclockwise loops.
pub fn signed_area(pts: &[Complex64]) -> f64 {
    let n = pts.len();
    0.5 * (0..n).map(|i| cross(pts[i], pts[(i + 1) % n])).sum::<f64>()
}

/// `(min, max)` corners of the points' bounding box.
pub fn bounding_box(pts: &[Complex64]) -> (Complex64, Complex64) {
    let mut lo = Complex64::new(f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for p in pts {
        lo = Complex64::new(lo.re.min(p.re), lo.im.min(p.im));
        hi = Complex64::new(hi.re.max(p.re), hi.im.max(p.im));
    }
    (lo, hi)
}

/// Even-odd point-in-polygon test for a closed loop.
pub fn point_in_polygon(pts: &[Complex64], z: Complex64) -> bool {
    let n = pts.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        if (a.im > z.im) != (b.im > z.im) {
            let x = a.re + (z.im - a.im) / (b.im - a.im) * (b.re - a.re);
            if x > z.re {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `z` to the segment `[a, b]`.
pub fn point_segment_distance(z: Complex64, a: Complex64, b: Complex64) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_sqr();
    let t = if len2 > 0.0 {
        (dot(z - a, ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (z - (a + ab * t)).norm()
}

fn orient(a: Complex64, b: Complex64, c: Complex64) -> f64 {
    cross(b - a, c - a)
}

fn on_segment(a: Complex64, b: Complex64, p: Complex64) -> bool {
    p.re >= a.re.min(b.re)
        && p.re <= a.re.max(b.re)
        && p.im >= a.im.min(b.im)
        && p.im <= a.im.max(b.im)
}

/// Whether the closed segments `[p1, p2]` and `[q1, q2]` share a point.
pub fn segments_intersect(p1: Complex64, p2: Complex64, q1: Complex64, q2: Complex64) -> bool {
    let d1 = orient(q1, q2, p1);
    let d2 = orient(q1, q2, p2);
    let d3 = orient(p1, p2, q1);
    let d4 = orient(p1, p2, q2);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(q1, q2, p1))
        || (d2 == 0.0 && on_segment(q1, q2, p2))
        || (d3 == 0.0 && on_segment(p1, p2, q1))
        || (d4 == 0.0 && on_segment(p1, p2, q2))
}

/// Pairs `(i, j)` of segments from `a` and `b` (by index) whose bounding boxes overlap in x,
/// found by a sweep over the segments sorted by their left end. `f` returns true to stop.
pub(crate) fn sweep_segment_pairs(
    a: &[(Complex64, Complex64)],
    b: &[(Complex64, Complex64)],
    same: bool,
    mut f: impl FnMut(usize, usize) -> bool,
) {
    // Entries: (min x, max x, set, index).
    let mut items: Vec<(f64, f64, u8, usize)> = a
        .iter()
        .enumerate()
        .map(|(i, s)| (s.0.re.min(s.1.re), s.0.re.max(s.1.re), 0u8, i))
        .collect();
    if !same {
        items.extend(
            b.iter()
                .enumerate()
                .map(|(i, s)| (s.0.re.min(s.1.re), s.0.re.max(s.1.re), 1u8, i)),
        );
    }
    items.sort_by(|x, y| x.0.total_cmp(&y.0));
    for (k, &(_, hi, set, i)) in items.iter().enumerate() {
        for &(lo2, _, set2, j) in &items[k + 1..] {
            if lo2 > hi {
                break;
            }
            let pair = if same {
                Some((i.min(j), i.max(j)))
            } else if set != set2 {
                Some(if set == 0 { (i, j) } else { (j, i) })
            } else {
                None
            };
            if let Some((x, y)) = pair
                && f(x, y)
            {
                return;
            }
        }
    }
}

/// Closed-loop edges `(w_i, w_{i+1})`.
pub(crate) fn loop_edges(pts: &[Complex64]) -> Vec<(Complex64, Complex64)> {
    let n = pts.len();
    (0..n).map(|i| (pts[i], pts[(i + 1) % n])).collect()
}

/// Checks that a closed loop is a simple polygon without changing it (collinear vertices are
/// allowed, as on a supersampled cage) and returns its signed area. Edge indices in the error
/// are positions in `pts`.
pub(crate) fn check_simple_loop(pts: &[Complex64]) -> Result<f64, PolygonError> {
    let n = pts.len();
    if n < 3 {
        return Err(PolygonError::TooFewVertices { count: n });
    }
    for (i, p) in pts.iter().enumerate() {
        if !p.re.is_finite() || !p.im.is_finite() {
            return Err(PolygonError::NonFinite {
                vertex: i,
                x: p.re,
                y: p.im,
            });
        }
    }
    for i in 0..n {
        let (prev, cur, next) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
        let (u, v) = (cur - prev, next - cur);
        if u == Complex64::new(0.0, 0.0) || (cross(u, v) == 0.0 && dot(u, v) <= 0.0) {
            return Err(PolygonError::SelfIntersection {
                edge_a: (i + n - 1) % n,
                edge_b: i,
            });
        }
    }
    if let Some((a, b)) = first_self_intersection(pts) {
        return Err(PolygonError::SelfIntersection {
            edge_a: a,
            edge_b: b,
        });
    }
    let area = signed_area(pts);
    if area == 0.0 || !area.is_finite() {
        return Err(PolygonError::ZeroArea);
    }
    Ok(area)
}

/// First pair of non-adjacent edges of the closed loop that meet, if any.
fn first_self_intersection(pts: &[Complex64]) -> Option<(usize, usize)> {
    let n = pts.len();
    let edges = loop_edges(pts);
    let mut found: Option<(usize, usize)> = None;
    sweep_segment_pairs(&edges, &edges, true, |i, j| {
        let adjacent = j == i + 1 || (i == 0 && j == n - 1);
        if adjacent {
            return false;
        }
        let (p, q) = (edges[i], edges[j]);
        if segments_intersect(p.0, p.1, q.0, q.1) {
            let pair = (i, j);
            if found.is_none_or(|f| pair < f) {
                found = Some(pair);
            }
        }
        false
    });
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    }

    #[test]
    fn valid_square_is_kept() {
        let p = Polygon::new(&square()).unwrap();
        assert_eq!(p.len(), 4);
        assert!(!p.orientation_fixed());
        assert_eq!(p.area(), 1.0);
        assert_eq!(p.perimeter(), 4.0);
        assert!(p.contains(crate::c(0.5, 0.5)));
        assert!(!p.contains(crate::c(1.5, 0.5)));
        assert!(!p.contains(crate::c(1.0, 0.5)));
    }

    #[test]
    fn clockwise_is_reversed_and_reported() {
        let mut pts = square();
        pts.reverse();
        let p = Polygon::new(&pts).unwrap();
        assert!(p.orientation_fixed());
        assert!(p.area() > 0.0);
        assert!(signed_area(p.vertices()) > 0.0);
        // Source indices still name input vertices.
        let mut idx = p.source_indices().to_vec();
        idx.sort();
        assert_eq!(idx, vec![0, 1, 2, 3]);
    }

    #[test]
    fn duplicates_and_collinear_are_removed() {
        let pts = vec![
            [0.0, 0.0],
            [0.0, 0.0],
            [0.5, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.0, 0.0],
        ];
        let p = Polygon::new(&pts).unwrap();
        assert_eq!(p.len(), 4);
        assert_eq!(p.removed_vertices(), 3);
        assert_eq!(p.area(), 1.0);
    }

    #[test]
    fn non_finite_names_the_vertex() {
        let mut pts = square();
        pts[2][1] = f64::NAN;
        assert!(matches!(
            Polygon::new(&pts),
            Err(PolygonError::NonFinite { vertex: 2, .. })
        ));
        pts[2][1] = f64::INFINITY;
        assert!(matches!(
            Polygon::new(&pts),
            Err(PolygonError::NonFinite { vertex: 2, .. })
        ));
    }

    #[test]
    fn too_few_vertices() {
        assert_eq!(
            Polygon::new(&[[0.0, 0.0], [1.0, 0.0]]),
            Err(PolygonError::TooFewVertices { count: 2 })
        );
        assert_eq!(
            Polygon::new(&[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]),
            Err(PolygonError::TooFewVertices { count: 1 })
        );
        // Collinear points collapse to a back-and-forth segment, an overlap.
        assert!(matches!(
            Polygon::new(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),
            Err(PolygonError::SelfIntersection { .. })
        ));
    }

    #[test]
    fn bowtie_names_the_crossing_edges() {
        let pts = vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(
            Polygon::new(&pts),
            Err(PolygonError::SelfIntersection {
                edge_a: 0,
                edge_b: 2
            })
        );
    }

    #[test]
    fn touching_vertex_is_a_self_intersection() {
        // Two squares sharing the corner (1, 1) as a figure eight with a repeated vertex.
        let pts = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [2.0, 1.0],
            [2.0, 2.0],
            [1.0, 2.0],
            [1.0, 1.0],
            [0.0, 1.0],
        ];
        assert!(matches!(
            Polygon::new(&pts),
            Err(PolygonError::SelfIntersection { .. })
        ));
    }

    #[test]
    fn spike_is_an_overlap() {
        let pts = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.5, 0.0], [1.0, 1.0]];
        assert!(matches!(
            Polygon::new(&pts),
            Err(PolygonError::SelfIntersection { .. })
        ));
    }

    #[test]
    fn json_forms() {
        let p = Polygon::from_json_str("[[0,0],[1,0],[0,1]]").unwrap();
        assert_eq!(p.len(), 3);
        let p = Polygon::from_json_str(r#"{"points": [[0,0],[1,0],[0,1]]}"#).unwrap();
        assert_eq!(p.len(), 3);
        let e = Polygon::from_json_str("[[0,0],[1,0],[0,\"a\"]]").unwrap_err();
        assert!(e.to_string().contains("point 2"), "{e}");
        assert!(matches!(
            Polygon::from_json_str("[[0,0],[1,0]"),
            Err(ShapeError::Json { .. })
        ));
    }

    #[test]
    fn obj_face_and_lines() {
        let face = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 4/4\n";
        assert_eq!(Polygon::from_obj_str(face).unwrap().len(), 4);
        let polyline = "v 0 0\nv 1 0\nv 1 1\nv 0 1\nl 1 2 3 4 1\n";
        assert_eq!(Polygon::from_obj_str(polyline).unwrap().len(), 4);
        let segments = "v 0 0\nv 1 0\nv 1 1\nv 0 1\nl 3 4\nl 1 2\nl 4 1\nl 2 3\n";
        let p = Polygon::from_obj_str(segments).unwrap();
        assert_eq!(p.len(), 4);
        assert_eq!(p.area(), 1.0);
        let negative = "v 0 0\nv 1 0\nv 0 1\nf -3 -2 -1\n";
        assert_eq!(Polygon::from_obj_str(negative).unwrap().len(), 3);
    }

    #[test]
    fn obj_errors_name_the_line() {
        let bad_index = "v 0 0\nv 1 0\nv 0 1\nf 1 2 7\n";
        match Polygon::from_obj_str(bad_index) {
            Err(ShapeError::Obj { line: 4, reason }) => assert!(reason.contains('7')),
            other => panic!("{other:?}"),
        }
        let two_faces = "v 0 0\nv 1 0\nv 0 1\nf 1 2 3\nf 1 2 3\n";
        assert!(matches!(
            Polygon::from_obj_str(two_faces),
            Err(ShapeError::Obj { line: 5, .. })
        ));
        let branching = "v 0 0\nv 1 0\nv 0 1\nv 2 2\nl 1 2\nl 2 3\nl 3 1\nl 1 4\n";
        assert!(matches!(
            Polygon::from_obj_str(branching),
            Err(ShapeError::Obj { .. })
        ));
        assert!(matches!(
            Polygon::from_obj_str("v 0 0\nv x 0\n"),
            Err(ShapeError::Obj { line: 2, .. })
        ));
        assert!(matches!(
            Polygon::from_obj_str("v 0 0\n"),
            Err(ShapeError::Obj { .. })
        ));
    }

    #[test]
    fn svg_outline_with_curves() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10">
            <g transform="translate(1,1)">
              <path d="M 0 0 L 4 0 C 5 0 6 1 6 2 L 6 4 Q 3 6 0 4 Z"/>
            </g></svg>"#;
        let p = Polygon::from_svg_str(svg).unwrap();
        assert!(p.len() > 20, "curves are flattened: {}", p.len());
        let (lo, hi) = p.bounding_box();
        assert!(
            (lo.re - 1.0).abs() < 1e-6 && (hi.re - 7.0).abs() < 1e-6,
            "{lo} {hi}"
        );
        // y is flipped: the path spans SVG y in [1, 6], so y in [-6, -1] here (the quadratic
        // peaks at SVG y = 5 + 1 - its control point pulls to 6 at most).
        assert!(hi.im <= -1.0 + 1e-6 && lo.im >= -7.0, "{lo} {hi}");
        let rect = Polygon::from_svg_str(
            r#"<svg xmlns="http://www.w3.org/2000/svg"><rect x="0" y="0" width="3" height="2"/></svg>"#,
        )
        .unwrap();
        assert_eq!(rect.len(), 4);
        assert!((rect.area() - 6.0).abs() < 1e-9);
        assert!(matches!(
            Polygon::from_svg_str("<svg xmlns=\"http://www.w3.org/2000/svg\"></svg>"),
            Err(ShapeError::Svg { .. })
        ));
        assert!(matches!(
            Polygon::from_svg_str("not svg"),
            Err(ShapeError::Svg { .. })
        ));
    }

    #[test]
    fn random_star_polygons_are_simple() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for _ in 0..50 {
            let n = rng.random_range(3..60);
            let pts: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let t =
                        std::f64::consts::TAU * (i as f64 + rng.random_range(0.0..0.5)) / n as f64;
                    let r = rng.random_range(0.3..1.0);
                    [r * t.cos(), r * t.sin()]
                })
                .collect();
            let p = Polygon::new(&pts).unwrap();
            assert!(p.area() > 0.0);
        }
    }
}
