//! The sample sets of the discretization (Section 5.1): "We sample the boundary P uniformly to
//! obtain the set A", and "the set B consists of the triangle barycenters of M"
//! ([`crate::mesh::Mesh::barycenters`]).

use num_complex::Complex64;

use crate::polygon::Polygon;

/// Boundary samples A: `count` points uniform in arc length along P, starting at its first
/// vertex and running counterclockwise.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundarySamples {
    /// The sample points `p_i`.
    pub points: Vec<Complex64>,
    /// Arc length `s_i = i · L / count` of each sample from the first vertex.
    pub arclength: Vec<f64>,
    /// Index of the polygon edge each sample lies on.
    pub edge: Vec<usize>,
}

impl BoundarySamples {
    /// `count` samples uniform in arc length (`count >= 1`).
    pub fn uniform(polygon: &Polygon, count: usize) -> Self {
        let total = polygon.perimeter();
        let step = total / count.max(1) as f64;
        let mut out = Self {
            points: Vec::with_capacity(count),
            arclength: Vec::with_capacity(count),
            edge: Vec::with_capacity(count),
        };
        let (mut edge, mut edge_start) = (0usize, 0.0f64);
        for i in 0..count {
            let s = i as f64 * step;
            loop {
                let (a, b) = polygon.edge(edge);
                let len = (b - a).norm();
                if s <= edge_start + len || edge + 1 == polygon.len() {
                    let t = ((s - edge_start) / len).clamp(0.0, 1.0);
                    out.points.push(a + (b - a) * t);
                    out.arclength.push(s);
                    out.edge.push(edge);
                    break;
                }
                edge_start += len;
                edge += 1;
            }
        }
        out
    }

    /// Number of samples |A|.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_on_a_rectangle() {
        let p = Polygon::new(&[[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [0.0, 1.0]]).unwrap();
        let a = BoundarySamples::uniform(&p, 16);
        assert_eq!(a.len(), 16);
        for i in 0..16 {
            let z = a.points[i];
            let next = a.points[(i + 1) % 16];
            assert!(p.distance_to_boundary(z) < 1e-12);
            // Consecutive samples are 0.5 apart along the boundary; chords too, except at corners.
            let chord = (next - z).norm();
            assert!(chord <= 0.5 + 1e-12 && chord >= 0.5 / 2f64.sqrt() - 1e-12);
        }
        assert_eq!(a.points[6], crate::c(3.0, 0.0));
        assert_eq!(a.edge[7], 1);
    }
}
