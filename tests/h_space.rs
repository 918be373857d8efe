//! Whole projections through H (Algorithm 1): the paper's guarantees on references of known
//! character, checked on the certificate's dense samples, and the SOCP's optimality checked by its
//! KKT conditions.

use bdh_core::conic::ConicSolver;
use bdh_core::distortion::Bounds;
use bdh_core::harmonic_map::HarmonicMap;
use bdh_core::spaces::{ReferenceSamples, WarmStart, h};
use bdh_core::{Complex64, c};

mod common;
use common::{PAPER_BOUNDS, bar, bent_bar, discretize, disk, square_with_a_zero};

fn assert_holds(p: &bdh_core::spaces::Projection) -> &bdh_core::spaces::ProjectedMap {
    let r = p
        .result
        .as_ref()
        .unwrap_or_else(|| panic!("no result: {:?}", p.status));
    assert!(r.certificate.bounds_hold, "{}", r.certificate.describe());
    assert_eq!(r.certificate.flipped_triangles, 0);
    r
}

#[test]
fn bent_bar_far_outside_the_bounds_is_brought_inside() {
    for (_backend, solver) in common::solvers() {
        let solver = solver.as_ref();
        let mut disc = discretize(&bar(), 50, 300, vec![c(3.0, 0.5)]);
        let g = bent_bar(disc.cage.vertices(), 270.0, 0.4);
        let bounds = Bounds {
            sigma: 0.5,
            big_sigma: 1.5,
            k: 0.3,
        };
        let reference = disc.certify_reference(&g, &bounds).certificate;
        assert!(
            !reference.bounds_hold && reference.sigma_min < 0.1 && reference.k_max > 0.9,
            "{}",
            reference.describe()
        );
        let p = h::project(&mut disc, &mut WarmStart::default(), &g, &bounds, solver);
        let r = assert_holds(&p);
        assert!(r.certificate.boundary.count >= 3000);
        assert_eq!(r.certificate.bad_angle_vertices, 0);
        // f(z0) = g(z0).
        let z0 = disc.mesh.vertices()[disc.tree.root as usize];
        assert!((r.vertices[disc.tree.root as usize] - g.eval(z0)).norm() < 1e-9);
    }
}

#[test]
fn vanishing_derivative_is_repaired() {
    for (_backend, solver) in common::solvers() {
        let solver = solver.as_ref();
        // g = (z - 0.05)² on the unit disk: g_z = 2(z - 0.05) vanishes inside, the boundary image
        // winds twice.
        let poly = disk(64);
        let mut disc = discretize(&poly, 64, 400, vec![c(0.5, 0.0)]);
        let g = square_with_a_zero(disc.cage.vertices());
        let bounds = PAPER_BOUNDS;
        assert!(!disc.certify_reference(&g, &bounds).certificate.bounds_hold);
        let p = h::project(&mut disc, &mut WarmStart::default(), &g, &bounds, solver);
        assert_holds(&p);
    }
}

#[test]
fn k_zero_gives_a_conformal_map() {
    for (_backend, solver) in common::solvers() {
        let solver = solver.as_ref();
        let mut disc = discretize(&bar(), 50, 300, vec![c(3.0, 0.5)]);
        let g = bent_bar(disc.cage.vertices(), 200.0, 0.3);
        let bounds = Bounds {
            sigma: 0.2,
            big_sigma: 5.0,
            k: 0.0,
        };
        let p = h::project(&mut disc, &mut WarmStart::default(), &g, &bounds, solver);
        let r = assert_holds(&p);
        assert!(
            r.certificate.boundary.k_max < 1e-6,
            "k_max {}",
            r.certificate.boundary.k_max
        );
        assert!(r.certificate.k_max < 1e-6);
    }
}

#[test]
fn reference_inside_the_bounds_comes_back_unchanged() {
    for (_backend, solver) in common::solvers() {
        let solver = solver.as_ref();
        // An affine map inside the bounds is represented exactly by the basis: f = g.
        let mut disc = discretize(&bar(), 40, 200, vec![c(3.0, 0.5)]);
        let cage = disc.cage.vertices().to_vec();
        let (a, b) = (Complex64::from_polar(1.2, 0.7), c(0.05, -0.08));
        let g = HarmonicMap {
            phi: cage.iter().map(|z| a * z + c(1.0, -2.0)).collect(),
            psi: cage.iter().map(|z| b.conj() * z).collect(),
            cage,
        };
        let bounds = Bounds {
            sigma: 0.2,
            big_sigma: 5.0,
            k: 0.7,
        };
        let p = h::project(&mut disc, &mut WarmStart::default(), &g, &bounds, solver);
        let r = assert_holds(&p);
        assert_eq!(p.resampling_rounds, 0);
        let expect = g.eval_many(disc.mesh.vertices());
        let err = r
            .vertices
            .iter()
            .zip(&expect)
            .map(|(f, g)| (f - g).norm())
            .fold(0.0, f64::max);
        assert!(err < 1e-6, "max |f - g| = {err}");

        // A bend inside the bounds: the fit of ln|g_z| in the Cauchy basis is not exact, but close.
        let mut disc = discretize(&bar(), 50, 300, vec![c(3.0, 0.5)]);
        let g = bent_bar(disc.cage.vertices(), 270.0, 0.0);
        assert!(disc.certify_reference(&g, &bounds).certificate.bounds_hold);
        let p = h::project(&mut disc, &mut WarmStart::default(), &g, &bounds, solver);
        let r = assert_holds(&p);
        let expect = g.eval_many(disc.mesh.vertices());
        let err = r
            .vertices
            .iter()
            .zip(&expect)
            .map(|(f, g)| (f - g).norm())
            .fold(0.0, f64::max);
        assert!(err < 0.01 * disc.polygon.diameter(), "max |f - g| = {err}");
    }
}

#[test]
fn h_socp_optimum_satisfies_kkt() {
    for (backend, solver) in common::solvers() {
        let solver = solver.as_ref();
        let disc = discretize(&bar(), 30, 120, vec![c(3.0, 0.5)]);
        let g = bent_bar(disc.cage.vertices(), 270.0, 0.4);
        let bounds = Bounds {
            sigma: 0.5,
            big_sigma: 1.5,
            k: 0.3,
        };
        let refs = ReferenceSamples::new(&disc, &g);
        let prob = h::socp_problem(&disc, &refs, &bounds);
        let sol = solver.solve(&prob);
        assert!(sol.status.is_usable(), "{backend}: {:?}", sol.status);
        let kkt = prob.kkt_residuals(&sol.x, &sol.s, &sol.z);
        let scale = 1.0 + prob.q.iter().map(|q| q.abs()).fold(0.0, f64::max);
        assert!(kkt.stationarity < 1e-5 * scale, "{kkt:?}");
        assert!(kkt.primal < 1e-7 && kkt.cone < 1e-7, "{kkt:?}");
        assert!(
            kkt.complementarity < 1e-5 * (1.0 + sol.objective.abs()),
            "{kkt:?}"
        );
        // The bounds hold at every sample: t_i >= |Ψ'(p_i)| and the three linear rows.
        let m = prob.num_vars() - 2 * disc.a.len();
        for i in 0..disc.a.len() {
            let (r, t) = (sol.x[m + i], sol.x[m + disc.a.len() + i]);
            assert!(
                t <= bounds.k * r + 1e-7
                    && t <= bounds.big_sigma - r + 1e-7
                    && t <= r - bounds.sigma + 1e-7
            );
        }
        // Objective agrees with an independent evaluation of (14) at the solution.
        assert!(
            (prob.objective(&sol.x) - sol.objective).abs() < 1e-6 * (1.0 + sol.objective.abs())
        );
    }
}

mod feasibility {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    /// Feasibility for any bounds (Section 5: "for any choice of the bounds ... the algorithm
    /// always converges and produces a valid mapping"): over random bends and bounds, including
    /// σ = Σ and k = 0, the projection solves and its certificate holds.
    fn check(degrees: f64, psi_scale: f64, sigma: f64, ratio: f64, k: f64) {
        for (backend, solver) in common::solvers() {
            let mut disc = discretize(&bar(), 30, 120, vec![c(3.0, 0.5)]);
            let g = bent_bar(disc.cage.vertices(), degrees, psi_scale);
            let bounds = Bounds {
                sigma,
                big_sigma: sigma * ratio,
                k,
            };
            let p = h::project(
                &mut disc,
                &mut WarmStart::default(),
                &g,
                &bounds,
                solver.as_ref(),
            );
            let r = p
                .result
                .as_ref()
                .unwrap_or_else(|| panic!("{backend} {bounds:?}: {:?}", p.status));
            assert!(
                r.certificate.bounds_hold,
                "{backend} {bounds:?} {degrees}° ψ {psi_scale}: {}",
                r.certificate.describe()
            );
        }
    }

    #[test]
    fn isometric_and_conformal_extremes() {
        check(270.0, 0.3, 1.0, 1.0, 0.0);
        check(180.0, 0.0, 0.5, 1.0, 0.5);
        check(300.0, 0.4, 0.2, 5.0 / 0.2, 0.0);
    }

    proptest! {
        #![proptest_config(Config { cases: 40, rng_seed: RngSeed::Fixed(2016), failure_persistence: None, ..Config::default() })]
        #[test]
        fn random_bounds_are_feasible(
            degrees in 30.0f64..330.0,
            psi_scale in 0.0f64..0.5,
            sigma in 0.05f64..1.2,
            ratio in 1.0f64..6.0,
            k in 0.0f64..0.95,
        ) {
            check(degrees, psi_scale, sigma, ratio, k);
        }
    }
}

/// The interior-point back end and clarabel reach the same optimum (to 1e-6 relative) on the
/// H SOCP (13) and the Lψ LP (28) of hard bends, at two sizes.
#[test]
fn ipm_and_clarabel_agree_on_the_space_problems() {
    use bdh_core::conic::Clarabel;
    use bdh_core::ipm::Ipm;
    use bdh_core::spaces::{l_nu, l_psi};
    for (cage, samples, degrees) in [(30, 120, 270.0), (50, 300, 330.0)] {
        let mut disc = discretize(&bar(), cage, samples, vec![c(3.0, 0.5)]);
        disc.set_interior_subsample(200);
        let g = bent_bar(disc.cage.vertices(), degrees, 0.4);
        let refs = ReferenceSamples::new(&disc, &g);
        let ln_gz: Vec<f64> = refs.gz_a.iter().map(|z| z.norm().ln()).collect();
        let theta = vec![0.0; disc.a.len()];
        for (name, problem) in [
            ("h_socp", h::socp_problem(&disc, &refs, &PAPER_BOUNDS)),
            (
                "lpsi_lp",
                l_psi::log_lp(&disc, &ln_gz, &theta, &PAPER_BOUNDS),
            ),
        ] {
            let a = Ipm::default().solve(&problem);
            let b = Clarabel::default().solve(&problem);
            assert_eq!(a.status, b.status, "{name} cage {cage}");
            assert_eq!(a.backend, "ipm");
            let rel = (a.objective - b.objective).abs() / b.objective.abs().max(1.0);
            assert!(
                rel < 1e-6,
                "{name} cage {cage}: ipm {} vs clarabel {} ({rel:.1e})",
                a.objective,
                b.objective
            );
        }
        // Lν (22) with its exponential cones, θ the continuous branch of arg g_z (the bend has
        // no zero of g_z). The nonsymmetric end game may stop at the reduced tolerances.
        let mut theta = vec![refs.gz_a[0].arg()];
        for i in 1..refs.gz_a.len() {
            theta.push(theta[i - 1] + (refs.gz_a[i] / refs.gz_a[i - 1]).arg());
        }
        let problem = l_nu::problem(&disc, &refs, &theta, &PAPER_BOUNDS);
        let a = Ipm::default().solve(&problem);
        let b = Clarabel::default().solve(&problem);
        assert!(
            a.status.is_usable() && b.status.is_usable(),
            "{:?} {:?}",
            a.status,
            b.status
        );
        assert_eq!(a.backend, "ipm");
        let rel = (a.objective - b.objective).abs() / b.objective.abs().max(1.0);
        assert!(
            rel < 1e-6,
            "lnu cage {cage}: ipm {} vs clarabel {} ({rel:.1e})",
            a.objective,
            b.objective
        );
    }
}

/// The reference samples of a harmonic map on the discretization's cage come from the
/// precomputed matrices; they agree with evaluating the map point by point.
#[test]
fn reference_samples_by_matrices_match_pointwise_evaluation() {
    struct Pointwise<'a>(&'a HarmonicMap);
    impl bdh_core::reference::ReferenceMap for Pointwise<'_> {
        fn eval(&self, z: Complex64) -> Complex64 {
            self.0.eval(z)
        }
        fn derivatives(&self, z: Complex64) -> bdh_core::harmonic_map::Wirtinger {
            self.0.derivatives(z)
        }
    }
    let disc = discretize(&bar(), 40, 200, vec![c(3.0, 0.5)]);
    let g = bent_bar(disc.cage.vertices(), 250.0, 0.3);
    let (fast, slow) = (
        ReferenceSamples::new(&disc, &g),
        ReferenceSamples::new(&disc, &Pointwise(&g)),
    );
    let close = |a: &[Complex64], b: &[Complex64]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).norm() <= 1e-9 * (1.0 + y.norm()))
    };
    assert!(close(&fast.gz_a, &slow.gz_a));
    assert!(close(&fast.gz_b, &slow.gz_b));
    assert!(close(&fast.conj_gzbar_b, &slow.conj_gzbar_b));
}

/// A reference whose `|f_z̄|` has a narrow spike between the certificate's dense samples (a
/// cage vertex pulled in to 1e-5 from the unit disk, carrying a Ψ coefficient): the first
/// round's dense samples hold the bounds and miss it, its proof refutes them between the
/// samples; the proof's points go into A, and the projection ends with the bounds proved.
#[test]
fn a_spike_between_samples_is_resampled_until_proved() {
    use bdh_core::cage::Cage;
    use bdh_core::distortion::PointDistortion;
    use bdh_core::mesh::{Mesh, MeshParams};
    use bdh_core::proof::ProofStatus;
    use bdh_core::spaces::{Discretization, ProjectionSettings};
    use std::f64::consts::TAU;
    let poly = disk(64);
    // A 16-gon of radius 1.2 whose first vertex is pulled in to 1e-3 outside the 64-gon's edge
    // from angle 0 to 5.6°, a quarter along it: away from the mesh's boundary vertices (the
    // edge's ends and middle) and the dense samples (the corner at 0 and 2/3 along the edge).
    let (v0, v1) = (c(1.0, 0.0), Complex64::from_polar(1.0, TAU / 64.0));
    let foot = v0 + (v1 - v0) * 0.25;
    let spike = foot + (v1 - v0) * c(0.0, -1.0) / (v1 - v0).norm() * 1e-3;
    let ring: Vec<[f64; 2]> = (0..16)
        .map(|k| {
            let z = if k == 0 {
                spike
            } else {
                Complex64::from_polar(1.2, foot.arg() + TAU * k as f64 / 16.0)
            };
            [z.re, z.im]
        })
        .collect();
    let cage = Cage::explicit(&ring, &poly).unwrap();
    let mesh = Mesh::build(
        &poly,
        &MeshParams {
            triangles: 2000,
            extra_vertices: vec![c(0.0, 0.0)],
            ..Default::default()
        },
    )
    .unwrap();
    let root = mesh.extra_vertices()[0];
    let mut disc = Discretization::new(
        poly,
        cage,
        mesh,
        root,
        ProjectionSettings {
            boundary_samples: 48,
            certificate_density: 2,
            ..Default::default()
        },
    );
    let z = disc.cage.vertices().to_vec();
    let reference = |height: f64| {
        let mut psi = vec![c(0.0, 0.0); z.len()];
        psi[0] = c(height, 0.0);
        HarmonicMap {
            cage: z.clone(),
            phi: z.clone(),
            psi,
        }
    };
    // k of the reference along the edge, at 4000 points.
    let peak = |g: &HarmonicMap| {
        (0..=4000)
            .map(|i| PointDistortion::new(g.derivatives(v0 + (v1 - v0) * (i as f64 / 4000.0))).k)
            .fold(0.0, f64::max)
    };
    let bounds = Bounds {
        sigma: 0.2,
        big_sigma: 5.0,
        k: 0.5,
    };
    let g = reference(0.9 / peak(&reference(1.0)));
    // The reference: k 0.9 at its spike, within the bounds at every sample.
    let at_samples = disc.certify_reference(&g, &bounds).certificate;
    assert!(at_samples.bounds_hold, "{}", at_samples.describe());
    let p = h::project(
        &mut disc,
        &mut WarmStart::default(),
        &g,
        &bounds,
        &bdh_core::ipm::Ipm::default(),
    );
    let r = assert_holds(&p);
    let first = p.rounds.first().unwrap();
    assert_eq!(
        first.excess, 0.0,
        "the first round's dense samples hold: {:?}",
        p.rounds
    );
    assert_eq!(first.proof, Some(ProofStatus::Refuted), "{:?}", p.rounds);
    assert_eq!(
        r.certificate.proof.as_ref().map(|p| p.status),
        Some(ProofStatus::Proved),
        "{:?}",
        p.rounds
    );
}
