//! Whole projections through the logarithmic spaces Lν (Algorithm 2) and Lψ (Algorithm 3), with
//! argument extraction (Algorithm 4).

use bdh_core::conic::Clarabel;
use bdh_core::distortion::Bounds;
use bdh_core::spaces::l_psi::PositionalConstraint;
use bdh_core::spaces::{
    self, Discretization, ProjectedMap, Projection, Space, WarmStart, l_nu, l_psi,
};
use bdh_core::{Complex64, c};

mod common;
use common::{PAPER_BOUNDS, bar, bent_bar, discretize, disk, square_with_a_zero};

fn holds(p: &Projection) -> &ProjectedMap {
    let r = p
        .result
        .as_ref()
        .unwrap_or_else(|| panic!("{:?}: no result, {:?}", p.space, p.status));
    assert!(
        r.certificate.bounds_hold,
        "{:?}: {}",
        p.space,
        r.certificate.describe()
    );
    assert_eq!(r.certificate.flipped_triangles, 0);
    r
}

/// `g` projected from nothing through Lν and through Lψ (no handles), each on its own copy of
/// `disc`.
fn both_log_spaces(
    disc: &Discretization,
    g: &bdh_core::harmonic_map::HarmonicMap,
    bounds: &Bounds,
    solver: &dyn bdh_core::conic::ConicSolver,
) -> [Projection; 2] {
    [Space::Lnu, Space::Lpsi].map(|space| {
        spaces::project(space, &mut disc.clone(), g, &[], bounds, solver).expect("a log space")
    })
}

/// Turning number of the closed polygon `pts`: total exterior angle / 2π.
fn turning_number(pts: &[Complex64]) -> f64 {
    let n = pts.len();
    (0..n)
        .map(|i| {
            let (a, b, cc) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            ((cc - b) / (b - a)).arg()
        })
        .sum::<f64>()
        / std::f64::consts::TAU
}

#[test]
fn square_with_a_zero_on_the_disk() {
    for (_backend, solver) in common::solvers() {
        let solver = solver.as_ref();
        let poly = disk(64);
        let disc = discretize(&poly, 64, 400, vec![c(0.5, 0.0)]);
        let g = square_with_a_zero(disc.cage.vertices());
        let bounds = PAPER_BOUNDS;
        let boundary: Vec<usize> = disc.mesh.boundary().iter().map(|&v| v as usize).collect();
        let image = g.eval_many(disc.mesh.vertices());
        let input_turns = turning_number(&boundary.iter().map(|&v| image[v]).collect::<Vec<_>>());
        assert!((input_turns - 2.0).abs() < 1e-6, "{input_turns}");
        for p in both_log_spaces(&disc, &g, &bounds, solver) {
            assert_eq!(p.diagnostics.zeros.len(), 1, "{:?}", p.diagnostics);
            assert!(
                (p.diagnostics.zeros[0] - c(0.05, 0.0)).norm() < 1e-3,
                "{:?}",
                p.diagnostics.zeros
            );
            assert_eq!(p.diagnostics.winding, Some(1));
            let r = holds(&p);
            let turns =
                turning_number(&boundary.iter().map(|&v| r.vertices[v]).collect::<Vec<_>>());
            assert!(
                (turns - 1.0).abs() < 1e-6,
                "{:?}: turning number {turns}",
                p.space
            );
        }
    }
}

#[test]
fn bent_bar_keeps_its_rotation() {
    for (_backend, solver) in common::solvers() {
        let solver = solver.as_ref();
        let far = [c(5.5, 0.5), c(6.0, 0.5)];
        let disc = discretize(&bar(), 50, 300, vec![c(0.5, 0.5), far[0], far[1]]);
        let g = bent_bar(disc.cage.vertices(), 270.0, 0.3);
        let bounds = Bounds {
            sigma: 0.2,
            big_sigma: 5.0,
            k: 0.7,
        };
        assert!(!disc.certify_reference(&g, &bounds).certificate.bounds_hold);
        let (a, b) = (
            disc.mesh.extra_vertices()[1] as usize,
            disc.mesh.extra_vertices()[2] as usize,
        );
        let gdir = (g.eval(far[1]) - g.eval(far[0])).arg();
        for p in both_log_spaces(&disc, &g, &bounds, solver) {
            let r = holds(&p);
            let fdir = (r.vertices[b] - r.vertices[a]).arg();
            let diff = ((fdir - gdir + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI)
                .to_degrees();
            assert!(
                diff.abs() < 10.0,
                "{:?}: far end turned {diff:.1}° away from the reference",
                p.space
            );
            eprintln!(
                "{:?}: far end within {diff:.2}°, {} rounds, Σ active {:?}",
                p.space, p.resampling_rounds, p.diagnostics.sigma_max_active
            );
        }
    }
}

#[test]
fn lpsi_meets_positional_constraints_of_an_admissible_map() {
    for (_backend, solver) in common::solvers() {
        let solver = solver.as_ref();
        let sources = [c(0.3, 0.5), c(3.0, 0.2), c(5.7, 0.8), c(2.0, 0.9)];
        let mut disc = discretize(&bar(), 50, 300, sources.to_vec());
        let g = bent_bar(disc.cage.vertices(), 150.0, 0.05);
        let bounds = Bounds {
            sigma: 0.2,
            big_sigma: 5.0,
            k: 0.7,
        };
        assert!(disc.certify_reference(&g, &bounds).certificate.bounds_hold);
        let handles: Vec<PositionalConstraint> = sources
            .iter()
            .zip(disc.mesh.extra_vertices())
            .map(|(&s, &v)| PositionalConstraint {
                vertex: v,
                target: g.eval(s),
            })
            .collect();
        let p = spaces::project(Space::Lpsi, &mut disc, &g, &handles, &bounds, solver)
            .expect("a projection");
        holds(&p);
        assert_eq!(p.diagnostics.handle_errors.len(), handles.len());
        let diameter = disc.polygon.diameter();
        for (i, e) in p.diagnostics.handle_errors.iter().enumerate() {
            assert!(
                *e < 1e-3 * diameter,
                "handle {i}: error {e} (diameter {diameter})"
            );
        }
        assert!(
            p.diagnostics.handle_errors[0] < 1e-9,
            "the first constraint is exact"
        );
    }
}

/// E_ν on a farthest-point subsample S (the default: three samples per real degree of freedom of
/// ν, here 180; and 500), each sample weighted by its Voronoi cell, against all of B: the full
/// objective E_l + λ_ν Σ_B |ν - ν_g| at the subsampled optimum is within half a percent of the
/// full optimum. The weights sum to |B|.
#[test]
fn interior_subsample_barely_changes_the_optimum() {
    use bdh_core::conic::ConicSolver;
    use bdh_core::spaces::ReferenceSamples;
    let mut disc = discretize(&bar(), 30, 150, vec![c(3.0, 0.5)]);
    let default_size = disc.interior_subsample().len();
    assert_eq!(default_size, 180);
    let weights: f64 = disc.interior_weights().iter().sum();
    assert_eq!(weights, disc.b.len() as f64);
    let g = bent_bar(disc.cage.vertices(), 270.0, 0.3);
    let bounds = Bounds {
        sigma: 0.2,
        big_sigma: 5.0,
        k: 0.7,
    };
    let refs = ReferenceSamples::new(&disc, &g);
    let theta: Vec<f64> = refs.gz_a.iter().map(|z| z.arg()).collect();
    let full_objective = |disc: &Discretization, x: &[f64]| {
        // Re-evaluate E_ν over all of B at the solution, E_l from the problem's u, v.
        let prob = l_nu::problem(disc, &refs, &theta, &bounds);
        let s = disc.interior_subsample().len();
        let e_l: f64 = prob
            .q
            .iter()
            .zip(x)
            .take(prob.q.len() - s)
            .map(|(q, x)| q * x)
            .sum();
        let nu = l_nu::nu_coefficients(disc, x);
        let e_nu: f64 = (0..disc.b.len())
            .map(|b| {
                let nu_b = bdh_core::cauchy::eval(
                    disc.cage.vertices(),
                    &nu,
                    disc.b[b],
                    bdh_core::cauchy::Order::Value,
                );
                (nu_b - l_nu::reference_nu(refs.gz_b[b], refs.conj_gzbar_b[b])).norm()
            })
            .sum();
        e_l + l_nu::LAMBDA_NU * e_nu
    };
    disc.set_interior_subsample(usize::MAX);
    let full = Clarabel::default().solve(&l_nu::problem(&disc, &refs, &theta, &bounds));
    let full_value = full_objective(&disc, &full.x);
    for size in [default_size, 500] {
        disc.set_interior_subsample(size);
        let sub = Clarabel::default().solve(&l_nu::problem(&disc, &refs, &theta, &bounds));
        let sub_value = full_objective(&disc, &sub.x);
        let change = sub_value / full_value - 1.0;
        eprintln!(
            "|B| {}: full objective {full_value:.4}, with |S| = {size}: {sub_value:.4} ({:+.3}%)",
            disc.b.len(),
            100.0 * change
        );
        assert!(change > -1e-6 && change < 0.005, "|S| {size}: {change}");
    }
}

/// The interactive tolerances (`Ipm::interactive`, 1e-6: the editor's and the drag benches')
/// against the default 1e-8: on Lν's problem (22) and H's SOCP (13) of a strong bend the optima
/// agree to 1e-5 relative (H's in no more iterations), and drags projected with them hold their
/// bounds in every space.
#[test]
fn interactive_tolerances_keep_the_optimum_and_the_bounds() {
    use bdh_core::conic::ConicSolver;
    use bdh_core::ipm::Ipm;
    use bdh_core::spaces::{ReferenceSamples, h};
    let disc = discretize(&bar(), 30, 150, vec![c(3.0, 0.5)]);
    let bounds = Bounds {
        sigma: 0.2,
        big_sigma: 5.0,
        k: 0.7,
    };
    let (default, interactive) = (Ipm::default(), Ipm::default().interactive());
    let g = bent_bar(disc.cage.vertices(), 300.0, 0.3);
    let refs = ReferenceSamples::new(&disc, &g);
    let theta: Vec<f64> = refs.gz_a.iter().map(|z| z.arg()).collect();
    for (name, problem) in [
        ("lnu", l_nu::problem(&disc, &refs, &theta, &bounds)),
        ("h", h::socp_problem(&disc, &refs, &bounds)),
    ] {
        let (a, b) = (default.solve(&problem), interactive.solve(&problem));
        assert!(a.status.is_usable() && b.status.is_usable(), "{name}");
        let rel = (a.objective - b.objective).abs() / a.objective.abs().max(1.0);
        eprintln!(
            "{name}: {} iterations at 1e-8, {} at 1e-6, objectives {:.10e} and {:.10e}",
            a.iterations, b.iterations, a.objective, b.objective
        );
        assert!(rel < 1e-5, "{name}: {rel:e}");
        // The exponential cones' end game, where the gap closes slowly, follows another path
        // (here 32 iterations at 1e-7 against 25 at 1e-8; on the bench bend's first
        // projections 23-36 at 1e-7 against 31-45 at 1e-8).
        if name == "h" {
            assert!(b.iterations <= a.iterations, "{name}");
        }
    }
    for space in [Space::H, Space::Lnu, Space::Lpsi] {
        let (mut d, mut warm) = (disc.clone(), WarmStart::default());
        for degrees in [300.0, 301.0, 302.0] {
            let g = bent_bar(d.cage.vertices(), degrees, 0.3);
            let p = spaces::project_warm(space, &mut d, &mut warm, &g, &[], &bounds, &interactive)
                .unwrap();
            holds(&p);
        }
    }
}

mod feasibility {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    /// Proposition 9 and its Lψ counterpart: for any 0 < σ <= Σ, 0 <= k < 1 both problems are
    /// feasible, and the results hold their bounds.
    fn check(degrees: f64, psi_scale: f64, sigma: f64, ratio: f64, k: f64) {
        let disc = discretize(&bar(), 30, 120, vec![c(3.0, 0.5)]);
        let g = bent_bar(disc.cage.vertices(), degrees, psi_scale);
        let bounds = Bounds {
            sigma,
            big_sigma: sigma * ratio,
            k,
        };
        for (backend, solver) in common::solvers() {
            for p in both_log_spaces(&disc, &g, &bounds, solver.as_ref()) {
                let r = p.result.as_ref().unwrap_or_else(|| {
                    panic!("{backend} {:?} {bounds:?}: {:?}", p.space, p.status)
                });
                assert!(
                    r.certificate.bounds_hold,
                    "{:?} {bounds:?} {degrees}° ψ {psi_scale}: {}",
                    p.space,
                    r.certificate.describe()
                );
            }
        }
    }

    #[test]
    fn extremes() {
        check(270.0, 0.3, 1.0, 1.0, 0.0);
        check(180.0, 0.0, 0.5, 1.0, 0.5);
        check(300.0, 0.4, 0.2, 25.0, 0.0);
    }

    proptest! {
        #![proptest_config(Config { cases: 16, rng_seed: RngSeed::Fixed(9), failure_persistence: None, ..Config::default() })]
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

/// A bar stretched as `e^{0.35x}`, turned 240° and sheared by `|f_z̄| = 0.6`, in Lψ with the
/// paper's bounds on a 50-vertex cage (the kind of scene whose ψ step (29) once had cones
/// without interior wherever the LP (28) rested on a bound): every solve is finished by the
/// interior-point method or the simplex, none crawls (an iteration cap well above a healthy
/// solve's), and the result is certified.
#[test]
fn lpsi_on_a_stretched_sheared_bar_needs_no_fallback() {
    let poly = bar();
    let mut disc = discretize(&poly, 50, 300, vec![c(3.0, 0.5)]);
    // The reference on a finer cage of its own.
    let own = bdh_core::cage::Cage::offset(
        &poly,
        &bdh_core::cage::CageParams {
            min_vertices: 120,
            ..Default::default()
        },
    )
    .unwrap();
    let w = c(0.35, 240f64.to_radians() / 6.0);
    let g = bdh_core::harmonic_map::HarmonicMap {
        cage: own.vertices().to_vec(),
        phi: own
            .vertices()
            .iter()
            .map(|&z| ((w * z).exp() - 1.0) / w)
            .collect(),
        psi: own.vertices().iter().map(|&z| 0.6 * z).collect(),
    };
    let p = l_psi::project(
        &mut disc,
        &mut WarmStart::default(),
        &g,
        &[],
        &PAPER_BOUNDS,
        &bdh_core::ipm::Ipm::default(),
    );
    holds(&p);
    assert_eq!(p.fallbacks(), 0, "{:?}", p.solves);
    for s in &p.solves {
        assert!(matches!(s.backend, "ipm" | "simplex"), "{s:?}");
        assert!(s.iterations <= 40, "{s:?}");
    }
}

/// σ = Σ, which `tightened` may also impose: the chords' nodes all merge at ln σ, and each chord
/// is then the tangent there, a finite row. Lν's projection holds the
/// bounds, every solve is finished by the interior-point method, and the chord problem it
/// leaves for the next drag solves.
#[test]
fn lnu_with_sigma_equal_to_big_sigma_solves_on_chords() {
    let mut disc = discretize(&bar(), 30, 120, vec![c(3.0, 0.5)]);
    let g = bent_bar(disc.cage.vertices(), 180.0, 0.2);
    let bounds = Bounds {
        sigma: 1.0,
        big_sigma: 1.0,
        k: 0.3,
    };
    let p = l_nu::project(
        &mut disc,
        &mut WarmStart::default(),
        &g,
        &bounds,
        &bdh_core::ipm::Ipm::default(),
    );
    holds(&p);
    assert!(
        p.solves
            .iter()
            .all(|r| r.status.is_usable() && r.backend == "ipm"),
        "{:?}",
        p.solves
    );
    let chords = p.solves.iter().find(|r| r.name.starts_with("lnu_chords"));
    assert_eq!(
        chords.map(|r| r.status),
        Some(bdh_core::conic::SolveStatus::Solved),
        "{:?}",
        p.solves
    );
}

/// A tiny k: the certificate's k tolerance is relative (`k + 1e-4·max(k, 1e-3)`), so a result
/// that passes cannot exceed k = 1e-5 several-fold; in every space the result stays within
/// 1e-5 + 1e-7 at the dense samples and the vertices, and its proof holds.
#[test]
fn a_tiny_k_is_kept_to_its_relative_tolerance() {
    let bounds = Bounds {
        sigma: 0.3,
        big_sigma: 3.0,
        k: 1e-5,
    };
    let ipm = bdh_core::ipm::Ipm::default();
    let disc = discretize(&bar(), 30, 120, vec![c(3.0, 0.5)]);
    let g = bent_bar(disc.cage.vertices(), 180.0, 0.2);
    for space in [
        bdh_core::spaces::Space::H,
        bdh_core::spaces::Space::Lnu,
        bdh_core::spaces::Space::Lpsi,
    ] {
        let mut disc = disc.clone();
        let p = match space {
            bdh_core::spaces::Space::H => bdh_core::spaces::h::project(
                &mut disc,
                &mut WarmStart::default(),
                &g,
                &bounds,
                &ipm,
            ),
            bdh_core::spaces::Space::Lnu => {
                l_nu::project(&mut disc, &mut WarmStart::default(), &g, &bounds, &ipm)
            }
            _ => l_psi::project(&mut disc, &mut WarmStart::default(), &g, &[], &bounds, &ipm),
        };
        let r = holds(&p);
        let cert = &r.certificate;
        assert!(cert.k_max <= 1e-5 + 1e-7, "{space:?}: {}", cert.describe());
        assert_eq!(
            cert.proof.as_ref().map(|p| p.status),
            Some(bdh_core::proof::ProofStatus::Proved),
            "{space:?}"
        );
    }
}

/// A result need not depend on the drag's history: g1 projected fresh, and g1 projected from
/// nothing (uniform samples, a new `WarmStart`) on the discretization a hard g2 left (its projection needed resampling rounds:
/// added samples and a tightening margin), give the same vertices within 1e-6 of the shape's
/// diameter, in every space. (A drag's updates carry them instead, for speed, and do depend on
/// the path.)
#[test]
fn a_fresh_start_does_not_depend_on_the_drag_before_it() {
    use bdh_core::spaces::Space;
    let bounds = Bounds {
        sigma: 0.5,
        big_sigma: 1.5,
        k: 0.3,
    };
    // The solver's own tolerance separates warm and cold solves too: solved to 1e-10, what is
    // left is what the path changes.
    let ipm = bdh_core::ipm::Ipm {
        tol_gap: 1e-10,
        tol_feas: 1e-10,
        ..Default::default()
    };
    let disc = discretize(&bar(), 30, 120, vec![c(3.0, 0.5)]);
    let g1 = bent_bar(disc.cage.vertices(), 120.0, 0.2);
    let g2 = bent_bar(disc.cage.vertices(), 300.0, 0.45);
    let diameter = 6.0f64.hypot(1.0);
    let mut resampled = Vec::new();
    for space in [Space::H, Space::Lnu, Space::Lpsi] {
        let project = |(disc, warm): &mut (Discretization, WarmStart),
                       g: &bdh_core::harmonic_map::HarmonicMap| {
            bdh_core::spaces::project_warm(space, disc, warm, g, &[], &bounds, &ipm).unwrap()
        };
        let fresh = project(&mut (disc.clone(), WarmStart::default()), &g1);
        let mut dragged = (disc.clone(), WarmStart::default());
        project(&mut dragged, &g1);
        let hard = project(&mut dragged, &g2);
        if hard.resampling_rounds >= 1 && hard.margin > 0.0 {
            resampled.push(space);
        }
        // From nothing again: the uniform samples and nothing carried.
        dragged.0.reset_samples();
        dragged.1 = WarmStart::default();
        let back = project(&mut dragged, &g1);
        let (a, b) = (&holds(&fresh).vertices, &holds(&back).vertices);
        let gap = a
            .iter()
            .zip(b.iter())
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max);
        assert!(
            gap <= 1e-6 * diameter,
            "{space:?}: {gap:e} apart; fresh rounds {:?}, after the drag {:?}",
            fresh.rounds,
            back.rounds
        );
    }
    assert!(
        resampled.contains(&Space::H),
        "g2 needs a round in H: {resampled:?}"
    );
}
