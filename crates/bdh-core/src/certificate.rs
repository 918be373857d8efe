//! The certificate of a map: its distortion measured where the constraints were *not* imposed.
//!
//! The projections impose the bounds of Definition 1 only at the boundary samples A. The
//! certificate measures `σ_f`, `Σ_f`, `k_f`, `τ_f` on boundary samples at least 10× denser than
//! A (plus the polygon's corners) and at the mesh vertices (the interior's samples: by Chen-Weber
//! Theorem 4 the boundary's bounds imply the interior's where `f_z ≠ 0`), and checks
//! the piecewise-linear mesh map for flipped triangles and interior vertices whose image angle sum
//! is not `2π`. It reports whether the bounds hold at the samples (up to a relative tolerance)
//! or the worst violation and where, and which dense samples violate them, so the projection can
//! add those samples to A and solve again. The mesh map's flips are reported, not decided here:
//! the mesh that leaves the tool is refined where it misses ([`crate::export`]), and its own
//! certificate decides.

use num_complex::Complex64;

use crate::distortion::{Bounds, DistortionSummary, PlDistortion, PointDistortion};
use crate::harmonic_map::Wirtinger;

/// What the certificate looks at.
#[derive(Debug, Clone, Copy)]
pub struct CertificateInput<'a> {
    /// Dense boundary samples and `(f_z, f_z̄)` there.
    pub dense: &'a [Complex64],
    pub dense_derivatives: &'a [Wirtinger],
    /// `(f_z, f_z̄)` at the mesh vertices.
    pub vertex_derivatives: &'a [Wirtinger],
    /// Mesh vertices, their images and the triangles (the PL map).
    pub source: &'a [Complex64],
    pub deformed: &'a [Complex64],
    pub triangles: &'a [[u32; 3]],
    /// The boundary vertices where the caller knows them (a mesh's boundary loop), else
    /// found from the triangles' edges.
    pub boundary: Option<&'a [u32]>,
}

/// The worst violation of a bound.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// `"sigma_min"`, `"sigma_max"`, `"k_max"` or `"injectivity"`.
    pub quantity: &'static str,
    pub value: f64,
    pub bound: f64,
    /// `"boundary"` or `"vertices"`.
    pub set: &'static str,
    /// Index of the point in its set.
    pub index: usize,
}

/// The certificate of a map against bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Certificate {
    pub boundary: DistortionSummary,
    pub vertices: DistortionSummary,
    /// Over both sets.
    pub sigma_min: f64,
    pub sigma_max: f64,
    pub k_max: f64,
    pub tau_max: f64,
    pub flipped_triangles: usize,
    /// Interior vertices whose image angle sum differs from `2π` by more than 1e-6.
    pub bad_angle_vertices: usize,
    /// The bounds hold at every sample, within the tolerance.
    pub bounds_hold: bool,
    pub worst: Option<Violation>,
    /// Indices into the dense boundary samples where a bound is violated.
    pub violated_dense: Vec<usize>,
    pub tolerance: f64,
    /// The proof on the whole boundary (maps in the log form only); its unresolved points are
    /// indices into the dense samples.
    pub proof: Option<crate::proof::BoundaryProof>,
}

impl Certificate {
    /// Measures the map against `bounds` with relative tolerance `tol`.
    pub fn new(input: CertificateInput<'_>, bounds: &Bounds, tol: f64) -> Self {
        let pl = PlDistortion::of_mesh(
            input.source,
            input.deformed,
            input.triangles,
            input.boundary,
        );
        Self::with_pl(input, pl, bounds, tol)
    }

    /// [`Certificate::new`] with the PL map's checks already made (`pl` must be those of
    /// `input`'s mesh map).
    pub(crate) fn with_pl(
        input: CertificateInput<'_>,
        pl: PlDistortion,
        bounds: &Bounds,
        tol: f64,
    ) -> Self {
        let boundary = DistortionSummary::of(input.dense_derivatives);
        let vertices = DistortionSummary::of(input.vertex_derivatives);
        let sets = [("boundary", &boundary), ("vertices", &vertices)];
        // Relative excess of each bound; the largest positive one is the worst violation.
        let mut worst: Option<(f64, Violation)> = None;
        let mut consider = |excess: f64, v: Violation| {
            if excess > tol && worst.as_ref().is_none_or(|w| excess > w.0) {
                worst = Some((excess, v));
            }
        };
        for (set, s) in sets {
            if s.count == 0 {
                continue;
            }
            if s.non_injective > 0 {
                consider(
                    f64::INFINITY,
                    Violation {
                        quantity: "injectivity",
                        value: s.sigma_min,
                        bound: 0.0,
                        set,
                        index: s.argmin_sigma,
                    },
                );
            }
            consider(
                (bounds.sigma - s.sigma_min) / bounds.sigma,
                Violation {
                    quantity: "sigma_min",
                    value: s.sigma_min,
                    bound: bounds.sigma,
                    set,
                    index: s.argmin_sigma,
                },
            );
            consider(
                (s.sigma_max - bounds.big_sigma) / bounds.big_sigma,
                Violation {
                    quantity: "sigma_max",
                    value: s.sigma_max,
                    bound: bounds.big_sigma,
                    set,
                    index: s.argmax_big_sigma,
                },
            );
            consider(
                (s.k_max - bounds.k) / bounds.k_scale(),
                Violation {
                    quantity: "k_max",
                    value: s.k_max,
                    bound: bounds.k,
                    set,
                    index: s.argmax_k,
                },
            );
        }
        let violated_dense = input
            .dense_derivatives
            .iter()
            .enumerate()
            .filter(|(_, w)| !point_within(w, bounds, tol))
            .map(|(i, _)| i)
            .collect();
        let bad_angle_vertices = pl.bad_vertices(1e-6).len();
        let flipped_triangles = pl.flipped.len();
        Self {
            sigma_min: boundary.sigma_min.min(vertices.sigma_min),
            sigma_max: boundary.sigma_max.max(vertices.sigma_max),
            k_max: boundary.k_max.max(vertices.k_max),
            tau_max: boundary.tau_max.max(vertices.tau_max),
            bounds_hold: worst.is_none(),
            worst: worst.map(|w| w.1),
            boundary,
            vertices,
            flipped_triangles,
            bad_angle_vertices,
            violated_dense,
            tolerance: tol,
            proof: None,
        }
    }

    /// Whether the bounds are proved on the whole boundary (and so, by Chen-Weber Theorem 4,
    /// everywhere) besides holding at every sample.
    pub fn proved(&self) -> bool {
        self.bounds_hold
            && self
                .proof
                .as_ref()
                .is_some_and(|p| p.status == crate::proof::ProofStatus::Proved)
    }

    /// One line for people: "bounds hold" or the worst violation.
    pub fn describe(&self) -> String {
        let base = format!(
            "σ_min {:.4}, Σ_max {:.4}, k_max {:.4}, τ_max {:.4}, {} flipped triangles",
            self.sigma_min, self.sigma_max, self.k_max, self.tau_max, self.flipped_triangles
        );
        match &self.worst {
            Some(v) => format!(
                "bounds violated: {} = {:.4} against {:.4} at {} sample {} ({base})",
                v.quantity, v.value, v.bound, v.set, v.index
            ),
            None if self.flipped_triangles > 0 || self.bad_angle_vertices > 0 => format!(
                "bounds hold ({base}); the mesh map before refinement has {} flipped triangles and {} vertices with angle sum ≠ 2π",
                self.flipped_triangles, self.bad_angle_vertices
            ),
            None => format!("bounds hold ({base})"),
        }
    }
}

fn point_within(w: &Wirtinger, bounds: &Bounds, tol: f64) -> bool {
    let d = PointDistortion::new(*w);
    d.orientation_preserving
        && d.sigma >= bounds.sigma * (1.0 - tol)
        && d.big_sigma <= bounds.big_sigma * (1.0 + tol)
        && d.k <= bounds.k + tol * bounds.k_scale()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;

    #[test]
    fn identity_holds_and_a_stretch_is_reported() {
        let pts = [c(0.0, 0.0), c(1.0, 0.0), c(0.0, 1.0)];
        let tri = [[0u32, 1, 2]];
        let id = [Wirtinger {
            fz: c(1.0, 0.0),
            fzbar: c(0.0, 0.0),
        }; 3];
        let bounds = Bounds {
            sigma: 0.5,
            big_sigma: 2.0,
            k: 0.3,
        };
        let input = CertificateInput {
            dense: &pts,
            dense_derivatives: &id,
            vertex_derivatives: &id,
            source: &pts,
            deformed: &pts,
            triangles: &tri,
            boundary: None,
        };
        let cert = Certificate::new(input, &bounds, 1e-6);
        assert!(cert.bounds_hold, "{}", cert.describe());
        let mut stretched = id;
        stretched[1] = Wirtinger {
            fz: c(2.0, 0.0),
            fzbar: c(0.5, 0.0),
        };
        let cert = Certificate::new(
            CertificateInput {
                dense_derivatives: &stretched,
                ..input
            },
            &bounds,
            1e-6,
        );
        assert!(!cert.bounds_hold);
        assert_eq!(cert.violated_dense, vec![1]);
        let w = cert.worst.unwrap();
        // Σ = 2.5 exceeds 2 by 25%; k = 0.25 is within 0.3.
        assert_eq!((w.quantity, w.set, w.index), ("sigma_max", "boundary", 1));
    }

    /// A hexagonal fan around the origin: ring vertex `k` at angle `k·60°`, and the identity's
    /// derivatives at every vertex (the smooth map is not what these tests vary).
    fn fan() -> (Vec<Complex64>, Vec<[u32; 3]>, Vec<Wirtinger>) {
        let mut pts = vec![c(0.0, 0.0)];
        pts.extend(
            (0..6).map(|k| Complex64::from_polar(1.0, k as f64 * std::f64::consts::FRAC_PI_3)),
        );
        let tris = (0..6u32).map(|k| [0, 1 + k, 1 + (k + 1) % 6]).collect();
        let id = vec![
            Wirtinger {
                fz: c(1.0, 0.0),
                fzbar: c(0.0, 0.0),
            };
            pts.len()
        ];
        (pts, tris, id)
    }

    fn certify(
        pts: &[Complex64],
        deformed: &[Complex64],
        tris: &[[u32; 3]],
        id: &[Wirtinger],
    ) -> Certificate {
        let bounds = Bounds {
            sigma: 0.5,
            big_sigma: 2.0,
            k: 0.3,
        };
        let input = CertificateInput {
            dense: &pts[1..],
            dense_derivatives: &id[1..],
            vertex_derivatives: id,
            source: pts,
            deformed,
            triangles: tris,
            boundary: None,
        };
        Certificate::new(input, &bounds, 1e-6)
    }

    /// Moving the fan's centre past a ring edge flips the triangle on that edge, and the centre's
    /// image angle sum is no longer 2π; the flips are reported beside `bounds_hold`, which the
    /// samples decide.
    #[test]
    fn a_centre_moved_past_an_edge_flips_its_triangle() {
        let (pts, tris, id) = fan();
        let cert = certify(&pts, &pts, &tris, &id);
        assert_eq!((cert.flipped_triangles, cert.bad_angle_vertices), (0, 0));
        assert!(cert.bounds_hold, "{}", cert.describe());
        // The edge from ring vertex 0 (1, 0) to 1 (1/2, √3/2) has its midpoint at distance
        // √3/2 ≈ 0.87 from the centre, in direction 30°: the centre moved to 1.2 there lies
        // beyond it.
        let mut moved = pts.clone();
        moved[0] = Complex64::from_polar(1.2, std::f64::consts::FRAC_PI_6);
        let cert = certify(&pts, &moved, &tris, &id);
        assert_eq!(cert.flipped_triangles, 1, "{}", cert.describe());
        assert_eq!(cert.bad_angle_vertices, 1, "{}", cert.describe());
        assert!(cert.bounds_hold, "the samples hold: {}", cert.describe());
    }

    /// The ring wound twice around the centre (vertex `k` to angle `k·120°`): every triangle keeps
    /// its orientation, but the centre's image angle sum is 4π, a branch point no flip count
    /// sees.
    #[test]
    fn a_ring_wound_twice_has_no_flip_but_a_bad_angle_sum() {
        let (pts, tris, id) = fan();
        let mut wound = pts.clone();
        for k in 0..6 {
            wound[1 + k] = Complex64::from_polar(1.0, 2.0 * k as f64 * std::f64::consts::FRAC_PI_3);
        }
        let cert = certify(&pts, &wound, &tris, &id);
        assert_eq!(cert.flipped_triangles, 0, "{}", cert.describe());
        assert_eq!(cert.bad_angle_vertices, 1, "{}", cert.describe());
    }
}
