//! The projection spaces (Sections 5 and 6) and what they share.
//!
//! [`Discretization`] holds everything that depends only on the shape, the cage, the mesh and
//! the sample sets; a projection (one drag) only evaluates the reference, solves, and
//! multiplies. What one projection of a drag leaves for the next (working sets, restart points,
//! the margin) is a [`WarmStart`] that the caller keeps ([`project_warm`]). Files: `discretization`, `bases` (real form, reduced bases), `bounds`,
//! `resampling` (the loop every space runs), `projection` (result types), `log_fit` (15),
//! `psi_step` (29), `l1_energy` (23), `argument_extraction` (Algorithm 4's glue), and the
//! spaces `h`, `l_nu`, `l_psi` with their shared `working_set`.

mod argument_extraction;
mod bases;
mod bounds;
mod discretization;
mod l1_energy;
mod log_fit;
mod projection;
mod psi_step;
mod resampling;

pub mod h;
pub mod l_nu;
pub mod l_psi;
pub mod working_set;

pub use working_set::WarmStart;

pub(crate) use argument_extraction::*;
pub(crate) use bases::*;
pub use bounds::{CONFORMAL_MARGIN, conformal_bounds, tightened};
pub use discretization::{
    CertifiedReference, Discretization, INTERIOR_PER_DOF, INTERIOR_SUBSAMPLE_MAX,
    MIN_SAMPLES_PER_CAGE_VERTEX, ReferenceSamples,
};
pub(crate) use l1_energy::*;
pub(crate) use log_fit::*;
pub(crate) use projection::*;
pub use projection::{Diagnostics, ProjectedMap, Projection, Round, SolveRecord, Timings};
pub(crate) use psi_step::*;
pub(crate) use resampling::*;

/// The bench bend on a small discretization, for the unit tests of the spaces.
#[cfg(test)]
pub(crate) mod test_bend {
    use super::{Discretization, ProjectionSettings};
    use crate::harmonic_map::HarmonicMap;

    /// The bar [0,6]×[0,1] bent by `degrees` plus `conj(0.35 z)`, on a small mesh.
    pub(crate) fn bent(degrees: f64) -> (Discretization, HarmonicMap) {
        bent_with(
            degrees,
            ProjectionSettings {
                boundary_samples: 200,
                ..Default::default()
            },
        )
    }

    /// [`bent`] discretized with `settings`: cage 40, 1500 triangles.
    pub(crate) fn bent_with(
        degrees: f64,
        settings: ProjectionSettings,
    ) -> (Discretization, HarmonicMap) {
        crate::examples::bent_bar_scene(40, 1500, degrees, settings)
    }
}

use crate::conic::{ConicSolver, SolveStatus};
use crate::distortion::Bounds;
use crate::reference::ReferenceMap;

/// Which space a projection goes through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Space {
    /// No projection: the reference itself.
    None,
    /// The convex space H (Section 4, Algorithm 1).
    H,
    /// The logarithmic space Lν (Section 6.1, Algorithm 2).
    Lnu,
    /// The logarithmic space Lψ (Section 6.2, Algorithm 3).
    Lpsi,
}

impl Space {
    /// The name used in scenes and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Space::None => "none",
            Space::H => "h",
            Space::Lnu => "lnu",
            Space::Lpsi => "lpsi",
        }
    }
}

/// Settings of the discretization and the projection.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectionSettings {
    /// |A|, the number of boundary samples where the bounds are imposed.
    pub boundary_samples: usize,
    /// The certificate checks the boundary at `certificate_density · |A|` points.
    pub certificate_density: usize,
    /// Interior nodes of the Gauss-Lobatto rule on each tree edge (1 to 3; the rule is exact
    /// to degree `2q + 1`).
    pub quadrature_points: usize,
    /// λ_H of Eq. (14).
    pub lambda: f64,
    /// Rounds of adding violated dense samples to A and solving again: a bound on the work of
    /// a map whose distortion varies fast between samples, not a limit most projections meet
    /// (docs/tuning.md).
    pub max_resampling_rounds: usize,
    /// The relative margin ([`tightened`]) by which a projection's first round imposes the
    /// bounds at the samples. A map that meets its bounds exactly at the samples exceeds them a
    /// little between them; starting inside by this much lets most projections hold everywhere
    /// without a resampling round, at the price of results up to this much inside the bounds.
    /// 0 imposes the bounds as given and leaves every margin to the rounds.
    pub initial_margin: f64,
    /// Relative tolerance of the certificate (`σ_f >= σ(1 - tol)`, `Σ_f <= Σ(1 + tol)`,
    /// `k_f <= k + tol · max(k, 1e-3)`).
    pub tolerance: f64,
    /// Prove the bounds on the boundary ([`crate::proof`]) in each certificate. The editor's
    /// drag updates check the samples only (and prove only where the mesh vertices find a
    /// violation the dense samples miss), and the projection a drag ends on proves.
    pub prove: bool,
    /// Leave what a next drag starts from after a projection that does not need it for its
    /// own result (Lν's chord restart point after a projection that ended on the cones); a
    /// one-shot projection, as in the command, has no next drag.
    pub prepare_drag: bool,
}

impl Default for ProjectionSettings {
    fn default() -> Self {
        Self {
            boundary_samples: 1000,
            certificate_density: 10,
            quadrature_points: 3,
            lambda: 1.0,
            max_resampling_rounds: 12,
            initial_margin: 0.01,
            tolerance: 1e-4,
            prepare_drag: true,
            prove: true,
        }
    }
}

impl ProjectionSettings {
    /// The defaults for a projection that no drag follows (`prepare_drag` off).
    pub fn one_shot() -> Self {
        Self {
            prepare_drag: false,
            ..Self::default()
        }
    }
}

/// Projects `g` through `space` from nothing (`None` for [`Space::None`]); `handles` are the
/// positional constraints, which Lψ imposes and every space's diagnostics measure. `disc` keeps
/// the samples added to A; what the solves leave for a next projection is dropped.
pub fn project(
    space: Space,
    disc: &mut Discretization,
    g: &dyn ReferenceMap,
    handles: &[l_psi::PositionalConstraint],
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Option<Projection> {
    project_warm(
        space,
        disc,
        &mut WarmStart::default(),
        g,
        handles,
        bounds,
        solver,
    )
}

/// [`project`] as one step of a drag: it starts from what `warm` carries (the drag's last
/// projection on `disc`) and leaves there what the next step may start from.
pub fn project_warm(
    space: Space,
    disc: &mut Discretization,
    warm: &mut WarmStart,
    g: &dyn ReferenceMap,
    handles: &[l_psi::PositionalConstraint],
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Option<Projection> {
    let mut p = match space {
        Space::H => h::project(disc, warm, g, bounds, solver),
        Space::Lnu => l_nu::project(disc, warm, g, bounds, solver),
        Space::Lpsi => l_psi::project(disc, warm, g, handles, bounds, solver),
        Space::None => return None,
    };
    if let Some(r) = &p.result {
        p.diagnostics.handle_errors = handles
            .iter()
            .map(|h| (r.vertices[h.vertex as usize] - h.target).norm())
            .collect();
    }
    Some(p)
}

/// The worse of two statuses (usable < not usable; Solved < AlmostSolved).
pub(crate) fn worse(a: SolveStatus, b: SolveStatus) -> SolveStatus {
    let rank = |s: SolveStatus| match s {
        SolveStatus::Solved => 0,
        SolveStatus::AlmostSolved => 1,
        _ => 2,
    };
    if rank(b) > rank(a) { b } else { a }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use num_complex::Complex64;

    /// The bounded log fit (15) of a drag restarts from the point its last solve left, in
    /// fewer iterations, at the optimum a solve from the default start finds.
    #[test]
    fn the_bounded_log_fit_restarts_at_the_same_optimum() {
        let (disc, _) = test_bend::bent(250.0);
        let bounds = Bounds {
            sigma: 0.7,
            big_sigma: 1.3,
            k: 0.2,
        };
        let ipm = crate::ipm::Ipm::default().interactive();
        // ln r_i beyond both bounds, so that the bounds are active.
        let ln_r = |shift: f64| -> Vec<f64> {
            (0..disc.a.len())
                .map(|i| 0.5 * (i as f64 * 0.05 + shift).sin())
                .collect()
        };
        // One fit from `carried`: the map and its solve's record.
        let fit = |target: &[f64], carried: &mut working_set::Carried| {
            let mut records = Vec::new();
            let l = fit_log(&disc, target, 0.3, &bounds, carried, &ipm, &mut records).unwrap();
            (l, records.remove(0))
        };
        let mut carried = working_set::Carried::default();
        fit(&ln_r(0.0), &mut carried);
        assert!(carried.restart.is_some());
        for step in 1..4 {
            let target = ln_r(0.01 * step as f64);
            let (cold, c) = fit(&target, &mut working_set::Carried::default());
            let (warm, w) = fit(&target, &mut carried);
            assert_eq!((c.name, w.name), ("log_fit", "log_fit"));
            assert!(
                w.iterations < c.iterations,
                "step {step}: {} against {}",
                w.iterations,
                c.iterations
            );
            // The fit's objective Σ_A (Re l - ln r)² and Re l at A.
            let fitted = |l: &[Complex64]| -> (f64, Vec<f64>) {
                let re: Vec<f64> = disc.l_at_a(l).iter().map(|v| v.re).collect();
                let e = re.iter().zip(&target).map(|(a, b)| (a - b).powi(2)).sum();
                (e, re)
            };
            let ((ec, rc), (ew, rw)) = (fitted(&cold), fitted(&warm));
            assert!((ec - ew).abs() <= 1e-6 * ec, "step {step}: {ec} vs {ew}");
            let worst = rc
                .iter()
                .zip(&rw)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-4, "step {step}: Re l differs by {worst:e}");
        }
    }

    /// Where no drag follows, the first evaluation at the quadrature nodes sums without the
    /// matrix and the second builds it: both give the same values.
    #[test]
    fn the_quadrature_nodes_sum_first_and_multiply_after() {
        let (disc, g) = test_bend::bent_with(
            200.0,
            ProjectionSettings {
                boundary_samples: 200,
                ..ProjectionSettings::one_shot()
            },
        );
        let (l, psi) = (&g.phi, &g.psi);
        let summed = disc.at_quadrature_nodes(&[l, psi]);
        assert!(disc.c_quadrature_built().is_none());
        let multiplied = disc.at_quadrature_nodes(&[l, psi]);
        assert!(disc.c_quadrature_built().is_some());
        for (a, b) in summed.iter().flatten().zip(multiplied.iter().flatten()) {
            assert!((a - b).norm() <= 1e-11 * (1.0 + b.norm()), "{a} vs {b}");
        }
        assert_eq!(summed[0].len(), disc.quadrature_nodes());
    }

    /// A round adds the violated dense samples with their neighbours within `reach` where few
    /// are violated (cyclically, corners alone), else an even spread of at most `cap` of them.
    #[test]
    fn resampling_widens_few_violations_and_thins_many() {
        assert_eq!(
            resampled(&[0, 10, 103], 100, 50, 2),
            vec![0, 1, 2, 8, 9, 10, 11, 12, 98, 99, 103]
        );
        assert_eq!(resampled(&[0, 10, 103], 100, 50, 0), vec![0, 10, 103]);
        let many: Vec<usize> = (0..60).collect();
        let picked = resampled(&many, 100, 20, 2);
        assert_eq!(picked.len(), 20);
        assert!(picked.iter().all(|i| many.contains(i)));
    }

    /// `R(DᴴD)` from one real product (in two halves of the rows, split between threads for
    /// large `D`) is the real form of the complex Gram matrix formed entry by entry.
    #[test]
    fn the_real_gram_is_the_real_form_of_the_complex_gram() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for (m, n) in [(7, 3), (SPLIT_GRAM / 8 + 13, 4)] {
            let d = DMatrix::from_fn(m, n, |_, _| {
                Complex64::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
            });
            let g = complex_gram_real(&d);
            let h = d.adjoint() * &d;
            for i in 0..n {
                for j in 0..n {
                    let (re, im) = (h[(i, j)].re, h[(i, j)].im);
                    let tol = 1e-12 * m as f64;
                    assert!((g[(i, j)] - re).abs() < tol && (g[(n + i, n + j)] - re).abs() < tol);
                    assert!((g[(i, n + j)] + im).abs() < tol && (g[(n + i, j)] - im).abs() < tol);
                }
            }
        }
    }

    #[test]
    fn the_branch_from_the_cauchy_matrices_is_the_branch_from_closed_forms() {
        for degrees in [90.0, 330.0] {
            let (disc, g) = test_bend::bent(degrees);
            let refs = ReferenceSamples::new(&disc, &g);
            let zeros = ReferenceZeros::new(&disc, &g);
            assert_eq!(zeros.gamma.cage.as_slice(), disc.cage.vertices());
            let fast = zeros.branch(&disc, &refs);
            // Γ at A point by point, as for a Γ on another cage.
            let gamma_a: Vec<Complex64> = disc.a.iter().map(|&p| zeros.gamma.eval(p)).collect();
            let slow = crate::argument::branch(
                &zeros.gamma,
                zeros.zeros.clone(),
                zeros.integrated,
                &disc.a,
                &gamma_a,
                &disc.a_gaps(),
                &refs.gz_a,
            );
            assert_eq!(fast.winding, slow.winding);
            for (a, b) in fast.theta.iter().zip(&slow.theta) {
                assert!((a - b).abs() < 1e-9, "{degrees}°: θ {a} vs {b}");
            }
        }
    }

    /// A projection checked at the samples only, whose dense samples are A itself, meets the
    /// bounds at A and exceeds them between; the mesh's boundary vertices find that, and the
    /// proof run for it locates the violation so that resampling rounds remove it.
    #[test]
    fn a_violation_only_a_vertex_finds_is_resampled() {
        let (mut disc, g) = test_bend::bent_with(
            60.0,
            ProjectionSettings {
                boundary_samples: 120,
                certificate_density: 1,
                initial_margin: 0.0,
                prove: false,
                ..Default::default()
            },
        );
        let bounds = Bounds {
            sigma: 0.8,
            big_sigma: 1.25,
            k: 0.2,
        };
        let p = h::project(
            &mut disc,
            &mut WarmStart::default(),
            &g,
            &bounds,
            &crate::ipm::Ipm::default(),
        );
        let cert = &p.result.as_ref().expect("a map").certificate;
        assert!(cert.bounds_hold, "{}", cert.describe());
        assert!(p.resampling_rounds > 0, "{:?}", p.rounds);
    }
}
