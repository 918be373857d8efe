//! A proof of the bounds on the whole boundary, not only at samples (Section 5, proof of
//! Theorem 1): by Chen & Weber 2015, Theorem 4, bounds on σ_f, Σ_f and k_f that hold on the
//! boundary hold everywhere for a harmonic map whose `f_z` does not vanish inside, and
//! `f_z = e^{l}` never does. What is left is every point of the boundary.
//!
//! The boundary is cut into straight segments between consecutive boundary points (the dense
//! samples and the polygon's corners, so no segment turns a corner). On a segment `[p, q]` of
//! length h, any C² function `φ` (real or complex) stays within its chord's reach:
//! `|φ(z) - L(z)| <= ½ max|φ''| t(h - t) <= max|φ''| h²/8` with `L` the linear interpolant of
//! its end values. Applied to
//! - `Re l` (`l'' = Σ C''_j λ_j`): `ln|f_z|` lies within `[min, max]` of its end values widened
//!   by `M₂(λ) h²/8`;
//! - `Ψ'` (H, Lψ; `Ψ''' = Σ C'''_j ψ_j`): `|f_z̄| <= max` of its end values `+ M₃(ψ) h²/8`;
//! - `ν` (Lν; `ν'' = Σ C''_j ν_j`): `|ν| <= max + M₂(ν) h²/8`, and `|f_z̄| = |ν| |f_z|`.
//!
//! The second and third derivatives of the Cauchy coordinates are sums over cage edges, so with
//! `δ_e` the exact distance from cage vertex `z_e` to the segment (`|B_e(z)| >= δ_e` on it):
//! `|Σ_j C''_j c_j| = |1/(2πi) Σ_e (c_{e+1} - c_e)/(B_e B_{e+1})| <= M₂(c) = 1/(2π) Σ_e
//! |c_{e+1} - c_e| / (δ_e δ_{e+1})` and, differentiating once more,
//! `M₃(c) = 1/(2π) Σ_e |c_{e+1} - c_e| (δ_e + δ_{e+1}) / (δ_e² δ_{e+1}²)`.
//! Then `σ_f >= e^{lo} - b`, `Σ_f <= e^{hi} + b` and `k_f <= b / e^{lo}` (Lν: `k_f = |ν|`) on
//! the whole segment, with `b` the bound on `|f_z̄|`. A segment is proved when these meet the
//! bounds relaxed by the certificate's tolerance; refuted when one of its end points violates
//! them; otherwise it is split at its midpoint (f_z, f_z̄ evaluated there in closed form), up to
//! a depth and a budget of new points, and what is left is undecided.
//!
//! Floating point: the bounds are computed in f64 and then widened by a relative
//! [`ROUNDING_SLACK`] each, which covers the rounding of these few operations and of the
//! closed-form evaluation at the end points; this is a margin on the safe side, not interval
//! arithmetic.

use std::f64::consts::TAU;
use std::time::Instant;

use num_complex::Complex64;

use crate::distortion::{Bounds, PointDistortion};
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap, Wirtinger};

/// Relative widening of every bound for rounding.
pub const ROUNDING_SLACK: f64 = 1e-10;

/// How deep a segment may be split (a segment of the dense sampling into 2^depth pieces).
pub const MAX_DEPTH: u32 = 12;

/// The outcome of the proof.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProofStatus {
    /// Every segment proved.
    Proved,
    /// A boundary point violates the bounds (beyond the tolerance).
    Refuted,
    /// Some segments could be neither proved nor refuted within the budget.
    Undecided,
}

impl ProofStatus {
    pub fn name(&self) -> &'static str {
        match self {
            ProofStatus::Proved => "proved",
            ProofStatus::Refuted => "refuted",
            ProofStatus::Undecided => "undecided",
        }
    }
}

/// The bounds a segment's end values and the coefficients give on the whole segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentBounds {
    /// `min |f_z|` and `max |f_z|` over the segment, bounded.
    pub fz_min: f64,
    pub fz_max: f64,
    /// `max |f_z̄|`, bounded.
    pub fzbar_max: f64,
    /// `max k_f`, bounded.
    pub k_max: f64,
}

impl SegmentBounds {
    /// `σ_f >= fz_min - fzbar_max`.
    pub fn sigma_min(&self) -> f64 {
        self.fz_min - self.fzbar_max
    }

    /// `Σ_f <= fz_max + fzbar_max`.
    pub fn sigma_max(&self) -> f64 {
        self.fz_max + self.fzbar_max
    }
}

/// The smallest margins a proof established: relative for σ and Σ
/// (`σ_lo/σ - 1`, `1 - Σ_hi/Σ`), and for k relative to [`Bounds::k_scale`]
/// (`(k - k_hi) / max(k, 1e-3)`); negative down to minus the
/// tolerance where a segment is proved only within it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProofMargins {
    pub sigma_min: f64,
    pub sigma_max: f64,
    pub k: f64,
}

/// The proof of a map's bounds on the boundary.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryProof {
    pub status: ProofStatus,
    /// Segments at the end (after splitting).
    pub segments: usize,
    /// Segments neither proved nor refuted.
    pub undecided: usize,
    pub margins: ProofMargins,
    /// The segment whose proved margin is smallest, or the first undecided or refuted one:
    /// its ends, and the quantity.
    pub worst: Option<(Complex64, Complex64, &'static str)>,
    /// Where a refuting point lies.
    pub refuted_at: Option<Complex64>,
    /// Indices (into the input points) of the points at the ends of segments left undecided
    /// or refuted.
    pub unresolved_points: Vec<usize>,
    /// Points between the input points where the map violates the bounds, found by splitting:
    /// each with the index of the input point its segment starts from.
    pub violating_points: Vec<(usize, Complex64)>,
    pub tolerance: f64,
    pub ms: f64,
}

impl BoundaryProof {
    /// What holds, in words.
    pub fn describe(&self, samples: usize) -> String {
        match self.status {
            ProofStatus::Proved => format!(
                "bounds proved on the boundary ({} segments; smallest relative margins σ {:+.2e}, Σ {:+.2e}, k {:+.2e}) and, by Chen-Weber Theorem 4, everywhere",
                self.segments, self.margins.sigma_min, self.margins.sigma_max, self.margins.k
            ),
            ProofStatus::Refuted => format!(
                "bounds refuted at the boundary point {}",
                self.refuted_at
                    .map_or("?".into(), |z| format!("({:.6}, {:.6})", z.re, z.im))
            ),
            ProofStatus::Undecided => format!(
                "bounds checked at {samples} samples, not proved (undecided on {} segments)",
                self.undecided
            ),
        }
    }
}

/// `|c_{e+1} - c_e|` for each cage edge `e` (cyclically): the part of [`derivative_bounds`]
/// that depends on the map alone, the same on every segment.
fn jumps(c: &[Complex64]) -> Vec<f64> {
    let n = c.len();
    (0..n).map(|e| (c[(e + 1) % n] - c[e]).norm()).collect()
}

/// The coefficient jumps ([`jumps`]) of `map`'s `l` and of its `ψ` or `ν`.
struct MapJumps {
    l: Vec<f64>,
    anti: Vec<f64>,
}

impl MapJumps {
    fn new(map: &LogHarmonicMap) -> Self {
        let anti = match &map.anti {
            Antiholomorphic::Psi(c) | Antiholomorphic::Nu(c) => jumps(c),
        };
        Self {
            l: jumps(&map.l),
            anti,
        }
    }
}

/// `M₂(c)` and `M₃(c)` of the module documentation for distances `delta` (one per cage vertex),
/// from the coefficients' [`jumps`].
fn derivative_bounds(jumps: &[f64], delta: &[f64]) -> (f64, f64) {
    let n = jumps.len();
    let (mut m2, mut m3) = (0.0, 0.0);
    for (e, &jump) in jumps.iter().enumerate() {
        let f = (e + 1) % n;
        let (a, b) = (delta[e], delta[f]);
        m2 += jump / (a * b);
        m3 += jump * (a + b) / (a * a * b * b);
    }
    (m2 / TAU, m3 / TAU)
}

/// The distance from `z` to the segment `[p, q]`.
fn distance_to_segment(z: Complex64, p: Complex64, q: Complex64) -> f64 {
    let d = q - p;
    let t = ((z - p).re * d.re + (z - p).im * d.im) / d.norm_sqr().max(f64::MIN_POSITIVE);
    (z - (p + d * t.clamp(0.0, 1.0))).norm()
}

/// Bounds of `|f_z|`, `|f_z̄|` and `k_f` over the segment `[p, q]` of `map` from `(f_z, f_z̄)` at
/// its ends.
pub fn segment_bounds(
    map: &LogHarmonicMap,
    p: Complex64,
    q: Complex64,
    at_p: Wirtinger,
    at_q: Wirtinger,
) -> SegmentBounds {
    bounds_on_segment(map, &MapJumps::new(map), p, q, at_p, at_q)
}

/// [`segment_bounds`] with the map's coefficient jumps computed once for all its segments.
fn bounds_on_segment(
    map: &LogHarmonicMap,
    jumps: &MapJumps,
    p: Complex64,
    q: Complex64,
    at_p: Wirtinger,
    at_q: Wirtinger,
) -> SegmentBounds {
    let delta: Vec<f64> = map
        .cage
        .iter()
        .map(|&z| distance_to_segment(z, p, q))
        .collect();
    let eta = (q - p).norm_sqr() / 8.0;
    let widen = |x: f64| x.abs() * ROUNDING_SLACK;
    let (l_p, l_q) = (at_p.fz.norm().ln(), at_q.fz.norm().ln());
    let (m2_l, _) = derivative_bounds(&jumps.l, &delta);
    let lo = l_p.min(l_q) - m2_l * eta;
    let hi = l_p.max(l_q) + m2_l * eta;
    let (fz_min, fz_max) = (
        (lo - widen(lo) - ROUNDING_SLACK).exp(),
        (hi + widen(hi) + ROUNDING_SLACK).exp(),
    );
    let (fzbar_max, k_max) = match &map.anti {
        Antiholomorphic::Psi(_) => {
            let (_, m3) = derivative_bounds(&jumps.anti, &delta);
            let b = at_p.fzbar.norm().max(at_q.fzbar.norm()) + m3 * eta;
            let b = b * (1.0 + ROUNDING_SLACK);
            (b, b / fz_min)
        }
        Antiholomorphic::Nu(_) => {
            let (m2, _) = derivative_bounds(&jumps.anti, &delta);
            let ratio = |w: Wirtinger| w.fzbar.norm() / w.fz.norm();
            let n = (ratio(at_p).max(ratio(at_q)) + m2 * eta) * (1.0 + ROUNDING_SLACK);
            (n * fz_max, n)
        }
    };
    SegmentBounds {
        fz_min,
        fz_max,
        fzbar_max,
        k_max,
    }
}

/// One segment of the boundary, with the end values.
#[derive(Debug, Clone, Copy)]
struct Segment {
    p: Complex64,
    q: Complex64,
    at_p: Wirtinger,
    at_q: Wirtinger,
    /// The input points it lies between.
    from: usize,
    to: usize,
    depth: u32,
}

/// Whether `w` violates `bounds` beyond `tol` (relative for σ, Σ; for k relative to
/// [`Bounds::k_scale`]).
fn violates(w: Wirtinger, bounds: &Bounds, tol: f64) -> bool {
    let d = PointDistortion::new(w);
    !d.orientation_preserving
        || d.sigma < bounds.sigma * (1.0 - tol)
        || d.big_sigma > bounds.big_sigma * (1.0 + tol)
        || d.k > bounds.k + tol * bounds.k_scale()
}

/// The segments between consecutive distinct `points` (the loop closes), with `(f_z, f_z̄)` at
/// their ends.
fn initial_segments(points: &[Complex64], at: &[Wirtinger]) -> Vec<Segment> {
    let n = points.len();
    (0..n)
        .filter(|&i| points[i] != points[(i + 1) % n])
        .map(|i| Segment {
            p: points[i],
            q: points[(i + 1) % n],
            at_p: at[i],
            at_q: at[(i + 1) % n],
            from: i,
            to: (i + 1) % n,
            depth: 0,
        })
        .collect()
}

impl ProofMargins {
    /// Takes a proved segment's relative margins `(σ, Σ, k)` into the smallest so far; returns
    /// the segment's smallest margin and its quantity.
    fn take(&mut self, (m_sigma, m_big, m_k): (f64, f64, f64)) -> (f64, &'static str) {
        self.sigma_min = self.sigma_min.min(m_sigma);
        self.sigma_max = self.sigma_max.min(m_big);
        self.k = self.k.min(m_k);
        [(m_sigma, "sigma_min"), (m_big, "sigma_max"), (m_k, "k_max")]
            .into_iter()
            .fold((f64::INFINITY, ""), |a, b| if b.0 < a.0 { b } else { a })
    }
}

/// Proves `bounds` (relaxed by `tol`) on the boundary through `points`, the boundary points in
/// counterclockwise order (consecutive ones on one polygon edge; the loop closes) with `(f_z,
/// f_z̄)` of `map` there. Splitting adds at most `budget` points.
pub fn prove(
    map: &LogHarmonicMap,
    points: &[Complex64],
    at: &[Wirtinger],
    bounds: &Bounds,
    tol: f64,
    budget: usize,
) -> BoundaryProof {
    let start = Instant::now();
    let mut margins = ProofMargins {
        sigma_min: f64::INFINITY,
        sigma_max: f64::INFINITY,
        k: f64::INFINITY,
    };
    let mut worst: Option<(f64, (Complex64, Complex64, &'static str))> = None;
    let mut refuted_at = None;
    let mut unresolved = Vec::new();
    let mut violating = Vec::new();
    let mut proved = 0;
    let mut undecided = 0;
    // Refuted at a sample: the map violates there.
    for (i, w) in at.iter().enumerate() {
        if violates(*w, bounds, tol) && refuted_at.is_none() {
            refuted_at = Some(points[i]);
        }
    }
    let jumps = MapJumps::new(map);
    let mut queue = initial_segments(points, at);
    let mut spent = 0;
    while !queue.is_empty() {
        let mut split = Vec::new();
        for s in queue.drain(..) {
            let b = bounds_on_segment(map, &jumps, s.p, s.q, s.at_p, s.at_q);
            let (m_sigma, m_big, m_k) = (
                b.sigma_min() / bounds.sigma - 1.0,
                1.0 - b.sigma_max() / bounds.big_sigma,
                (bounds.k - b.k_max) / bounds.k_scale(),
            );
            if m_sigma >= -tol && m_big >= -tol && m_k >= -tol {
                proved += 1;
                let (smallest, quantity) = margins.take((m_sigma, m_big, m_k));
                if worst.as_ref().is_none_or(|w| smallest < w.0) {
                    worst = Some((smallest, (s.p, s.q, quantity)));
                }
                continue;
            }
            if violates(s.at_p, bounds, tol) || violates(s.at_q, bounds, tol) {
                unresolved.extend([s.from, s.to]);
                continue;
            }
            if s.depth < MAX_DEPTH && spent < budget {
                spent += 1;
                split.push(s);
            } else {
                undecided += 1;
                unresolved.extend([s.from, s.to]);
                if worst.as_ref().is_none_or(|w| w.0 > f64::NEG_INFINITY) {
                    worst = Some((f64::NEG_INFINITY, (s.p, s.q, "undecided")));
                }
            }
        }
        if split.is_empty() {
            break;
        }
        let mids: Vec<Complex64> = split.iter().map(|s| (s.p + s.q) * 0.5).collect();
        let at_mid = map.derivatives_many(&mids);
        for (s, (m, w)) in split.into_iter().zip(mids.into_iter().zip(at_mid)) {
            if violates(w, bounds, tol) {
                refuted_at.get_or_insert(m);
                violating.push((s.from, m));
            }
            let depth = s.depth + 1;
            queue.push(Segment {
                q: m,
                at_q: w,
                depth,
                ..s
            });
            queue.push(Segment {
                p: m,
                at_p: w,
                depth,
                ..s
            });
        }
    }
    unresolved.sort_unstable();
    unresolved.dedup();
    let status = if refuted_at.is_some() {
        ProofStatus::Refuted
    } else if undecided > 0 || !unresolved.is_empty() {
        ProofStatus::Undecided
    } else {
        ProofStatus::Proved
    };
    BoundaryProof {
        status,
        segments: proved + undecided,
        undecided,
        margins,
        worst: worst.map(|w| w.1),
        refuted_at,
        unresolved_points: unresolved,
        violating_points: violating,
        tolerance: tol,
        ms: start.elapsed().as_secs_f64() * 1e3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use rand::{Rng, SeedableRng};

    fn circle(n: usize, r: f64) -> Vec<Complex64> {
        (0..n)
            .map(|k| Complex64::from_polar(r, TAU * k as f64 / n as f64))
            .collect()
    }

    /// A random smooth log-form map on a 24-gon cage of radius 1.2: `l` and `ψ` (or `ν`) from
    /// low-order polynomials, so that the map is tame inside.
    fn random_map(rng: &mut rand::rngs::StdRng, nu: bool) -> LogHarmonicMap {
        let cage = circle(24, 1.2);
        let mut poly = |scale: f64| {
            let a: Vec<Complex64> = (0..3)
                .map(|_| c(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) * scale)
                .collect();
            cage.iter()
                .map(|z| a[0] + a[1] * z + a[2] * z * z)
                .collect::<Vec<_>>()
        };
        let l = poly(0.4);
        let anti = if nu {
            Antiholomorphic::Nu(poly(0.15))
        } else {
            Antiholomorphic::Psi(poly(0.3))
        };
        LogHarmonicMap { cage, l, anti }
    }

    #[test]
    fn segment_bounds_hold_against_brute_force() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(23);
        for case in 0..200 {
            let map = random_map(&mut rng, case % 2 == 1);
            let p = Complex64::from_polar(rng.random_range(0.0..0.9), rng.random_range(0.0..TAU));
            let q =
                p + Complex64::from_polar(rng.random_range(0.01..0.3), rng.random_range(0.0..TAU));
            let b = segment_bounds(&map, p, q, map.derivatives(p), map.derivatives(q));
            for k in 0..=1000 {
                let z = p + (q - p) * (k as f64 / 1000.0);
                let w = map.derivatives(z);
                let d = PointDistortion::new(w);
                assert!(
                    w.fz.norm() >= b.fz_min && w.fz.norm() <= b.fz_max,
                    "case {case}: |f_z|"
                );
                assert!(w.fzbar.norm() <= b.fzbar_max, "case {case}: |f_z̄|");
                assert!(d.k <= b.k_max, "case {case}: k");
                assert!(d.sigma >= b.sigma_min() && d.big_sigma <= b.sigma_max());
            }
            // The bounds are not vacuous: they close in on the values as the segment shrinks.
            let short = p + (q - p) * 1e-3;
            let s = segment_bounds(&map, p, short, map.derivatives(p), map.derivatives(short));
            let fz = map.derivatives(p).fz.norm();
            assert!(s.fz_max / s.fz_min < 1.0 + 1e-3 * (1.0 + fz), "case {case}");
        }
    }

    /// A map on the unit disk's 64-gon whose `|f_z̄|` has a narrow spike between two boundary
    /// samples: `Ψ'` is large near a cage vertex pulled in close to the boundary there.
    fn spiky(height: f64) -> (LogHarmonicMap, Vec<Complex64>) {
        let mut cage = circle(48, 1.05);
        // The cage vertex at angle 0, pulled in to 1.001, with a Ψ coefficient.
        cage[0] = c(1.001, 0.0);
        let mut psi = vec![c(0.0, 0.0); 48];
        psi[0] = c(height, 0.0);
        let map = LogHarmonicMap {
            l: vec![c(0.0, 0.0); 48],
            anti: Antiholomorphic::Psi(psi),
            cage,
        };
        // Samples on a 30-gon inscribed in the unit circle, none at angle 0.
        let points: Vec<Complex64> = (0..30)
            .map(|k| Complex64::from_polar(1.0, TAU * (k as f64 + 0.5) / 30.0))
            .collect();
        (map, points)
    }

    #[test]
    fn a_spike_between_samples_is_refuted_and_a_tame_one_proved() {
        let bounds = Bounds {
            sigma: 0.5,
            big_sigma: 2.0,
            k: 0.5,
        };
        // Find the spike heights where the samples still hold but a point between them does not.
        let peak = |map: &LogHarmonicMap| {
            (0..2000)
                .map(|k| {
                    let t = (k as f64 / 2000.0 - 0.5) * TAU / 30.0;
                    map.derivatives(Complex64::from_polar(1.0, t)).fzbar.norm()
                })
                .fold(0.0, f64::max)
        };
        let (probe, points) = spiky(1.0);
        let at: Vec<Wirtinger> = points.iter().map(|&z| probe.derivatives(z)).collect();
        let at_samples = at.iter().map(|w| w.fzbar.norm()).fold(0.0, f64::max);
        let between = peak(&probe);
        assert!(
            between > 2.5 * at_samples,
            "a spike: {between} vs {at_samples} at samples"
        );
        // Scaled so that the spike reaches k = 0.9 and the samples see at most 0.9/2.5.
        let (tall, points) = spiky(0.9 / between);
        let at: Vec<Wirtinger> = points.iter().map(|&z| tall.derivatives(z)).collect();
        assert!(
            at.iter().all(|w| !violates(*w, &bounds, 1e-4)),
            "the samples hold"
        );
        let proof = prove(&tall, &points, &at, &bounds, 1e-4, 10_000);
        assert_eq!(proof.status, ProofStatus::Refuted, "{}", proof.describe(30));
        let z = proof.refuted_at.unwrap();
        assert!(proof.violating_points.iter().any(|v| v.1 == z));
        assert!(
            z.arg().abs() < TAU / 60.0,
            "refuted between the samples around 0: {z}"
        );
        // A spike within the bounds is proved, after splitting its segments.
        let (tame, points) = spiky(0.4 / between);
        let at: Vec<Wirtinger> = points.iter().map(|&z| tame.derivatives(z)).collect();
        let proof = prove(&tame, &points, &at, &bounds, 1e-4, 10_000);
        assert_eq!(proof.status, ProofStatus::Proved, "{}", proof.describe(30));
        assert!(proof.segments > 30, "split: {} segments", proof.segments);
        assert!(proof.margins.k > 0.0 && proof.margins.k < (0.5 - 0.3) / 0.5);
        // Without a budget to split it stays open, and says where.
        let proof = prove(&tame, &points, &at, &bounds, 1e-4, 0);
        assert_eq!(proof.status, ProofStatus::Undecided);
        assert!(!proof.unresolved_points.is_empty() && proof.undecided > 0);
    }
}
