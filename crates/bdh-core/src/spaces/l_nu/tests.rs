//! Tests of Lν: the problem against clarabel, chords against cones, restarts and drags.

use super::chords::*;
use super::problem::*;
use super::restart::*;
use super::*;
use crate::Complex64;
use crate::conic::{Clarabel, Prepared};
use crate::ipm::Ipm;
use crate::spaces::test_bend::bent;

fn data<'a>(
    disc: &'a Discretization,
    refs: &'a ReferenceSamples,
    theta: &'a [f64],
    bounds: &'a Bounds,
) -> Data<'a> {
    Data {
        disc,
        refs,
        theta,
        bounds,
    }
}

/// The bounds of these tests: the 330° bend meets σ, and k at its ends.
const BOUNDS: Bounds = Bounds {
    sigma: 0.2,
    big_sigma: 5.0,
    k: 0.7,
};

/// The continuous branch of `arg g_z` along A (the bends have no zeros of `g_z`).
fn branch(refs: &ReferenceSamples) -> Vec<f64> {
    let mut theta = vec![refs.gz_a[0].arg()];
    for i in 1..refs.gz_a.len() {
        theta.push(theta[i - 1] + (refs.gz_a[i] / refs.gz_a[i - 1]).arg());
    }
    theta
}

#[test]
fn the_working_set_solution_is_the_optimum_of_the_whole_problem() {
    let bounds = BOUNDS;
    for first in [90.0, 330.0] {
        let solvers: [&dyn ConicSolver; 2] = [&Clarabel::default(), &Ipm::default()];
        for solver in solvers {
            // Pass 0 from nothing (exponential cones); pass 1, the bend moved by 1° (a
            // drag), from pass 0's centres (chords).
            let mut hint = super::super::working_set::Carried::default();
            for pass in 0..2 {
                let degrees = first + pass as f64;
                let (mut disc, g) = bent(degrees);
                disc.set_interior_subsample(100);
                let refs = ReferenceSamples::new(&disc, &g);
                let theta = branch(&refs);
                let full = problem(&disc, &refs, &theta, &bounds);
                let whole = Clarabel::default().solve(&full);
                assert!(whole.status.is_usable());
                let mut records = Vec::new();
                let x = solve_problem(
                    &disc,
                    &refs,
                    &theta,
                    &bounds,
                    &mut hint,
                    solver,
                    &mut records,
                )
                .unwrap();
                // The objective Σ(u + v) + λ_ν Σ weight_k w_k (and 1e-9 Σ t, negligible):
                // read it off the working-set solution's u, v and w.
                let (ml, mn) = (disc.l_basis().dim(), disc.nu_basis().0.dim());
                let (na, ns) = (disc.a.len(), disc.interior_subsample().len());
                let objective = x[ml + mn..ml + mn + 2 * na].iter().sum::<f64>()
                    + x[x.len() - ns..]
                        .iter()
                        .zip(disc.interior_weights())
                        .map(|(w, weight)| LAMBDA_NU * weight * w)
                        .sum::<f64>();
                let rel = (objective - whole.objective).abs() / whole.objective.abs().max(1.0);
                // The bounds (20) hold at every sample, imposed or not.
                let (abs_nu, radius) = nu_and_radius(&disc, &x, &bounds);
                for (i, (a, r)) in abs_nu.iter().zip(&radius).enumerate() {
                    assert!(*a <= r + 1e-7, "{degrees}° sample {i}: |ν| {a} > {r}");
                }
                // The mild bend: one solve, and no sample where the bounds are active.
                if first == 90.0 {
                    assert_eq!(records.len(), 1, "{records:?}");
                    assert!(hint.active.is_empty(), "{:?}", hint.active);
                }
                // The strong bend's second pass takes the chords.
                if first == 330.0 && pass == 1 {
                    assert!(
                        records.iter().all(|r| r.name == "lnu_chords"),
                        "{records:?}"
                    );
                }
                assert!(rel < 1e-6, "{degrees}° pass {pass}: {rel:e} ({records:?})");
            }
        }
    }
}

/// E_ν's target: ν_g where `|ν_g| <= 1`, scaled onto the unit circle beyond, 0 where
/// `g_z = 0`; and the problem's E_ν cones at S take exactly these values (their `h`), on a
/// reference with `|ν_g| > 1` somewhere.
#[test]
fn reference_nu_is_clipped_to_the_unit_disk_as_the_problem_uses_it() {
    use crate::c;
    assert_eq!(reference_nu(c(2.0, 0.0), c(1.0, 0.0)), c(0.5, 0.0));
    assert!((reference_nu(c(1.0, 0.0), c(0.0, 3.0)) - c(0.0, 1.0)).norm() < 1e-15);
    assert_eq!(reference_nu(c(0.0, 0.0), c(1.0, 0.0)), c(0.0, 0.0));
    let (mut disc, mut g) = bent(300.0);
    disc.set_interior_subsample(100);
    for (p, z) in g.psi.iter_mut().zip(g.cage.iter()) {
        *p = *z * 1.5;
    }
    let refs = ReferenceSamples::new(&disc, &g);
    let targets: Vec<Complex64> = disc
        .interior_subsample()
        .iter()
        .map(|&b| reference_nu(refs.gz_b[b], refs.conj_gzbar_b[b]))
        .collect();
    let raw_max = disc
        .interior_subsample()
        .iter()
        .map(|&b| (refs.conj_gzbar_b[b] / refs.gz_b[b]).norm())
        .fold(0.0, f64::max);
    assert!(
        raw_max > 1.0,
        "the reference reverses orientation somewhere: {raw_max}"
    );
    let set: Vec<usize> = (0..disc.a.len()).collect();
    let theta = branch(&refs);
    let prob = problem_on(data(&disc, &refs, &theta, &BOUNDS), &set, None);
    let at = rows(disc.a.len(), set.len(), targets.len(), false);
    for (k, t) in targets.iter().enumerate() {
        let s = at.soc_s + 3 * k;
        assert_eq!((prob.h[s + 1], prob.h[s + 2]), (-t.re, -t.im), "sample {k}");
        assert!(t.norm() <= 1.0 + 1e-15);
    }
}

/// The chord problem kept from one drag and edited for the next (`edit_chords`) is the one
/// built afresh for the new reference, centres and bounds, entry for entry.
#[test]
fn an_edited_chord_problem_is_the_one_built_afresh() {
    let bounds = BOUNDS;
    let (mut disc, g) = bent(330.0);
    disc.set_interior_subsample(100);
    let (_, moved) = bent(331.0);
    let set: Vec<usize> = (0..disc.a.len()).step_by(3).collect();
    let refs = ReferenceSamples::new(&disc, &g);
    let centres: Vec<f64> = set.iter().map(|&i| 0.1 + 1e-3 * i as f64).collect();
    let mut kept = chord_problem_on(data(&disc, &refs, &branch(&refs), &BOUNDS), &set, &centres);
    assert_eq!(kept.editable().len(), CHORDS * set.len());
    let refs = ReferenceSamples::new(&disc, &moved);
    let centres: Vec<f64> = centres.iter().map(|c| c - 0.02).collect();
    let other = Bounds {
        sigma: 0.3,
        ..bounds
    };
    let theta = branch(&refs);
    edit_chords(
        &mut kept,
        data(&disc, &refs, &theta, &other),
        &set,
        &centres,
    );
    let fresh = problem_on(data(&disc, &refs, &theta, &other), &set, Some(&centres));
    assert!(*kept.problem() == fresh);
}

/// A projection that ends on the exponential cones (the first at 330°) leaves the chord
/// problem's restart point for the next drag (`leave_chord_restart`): the drag to 331°
/// restarts and takes fewer iterations than the same drag without it, to the same map.
#[test]
fn a_projection_on_the_cones_leaves_the_next_drag_a_restart_point() {
    let (mut disc, g) = bent(330.0);
    disc.set_interior_subsample(100);
    let ipm = Ipm::default();
    let mut warm = WarmStart::default();
    let first = project(&mut disc, &mut warm, &g, &BOUNDS, &ipm);
    assert!(first.result.is_some());
    let names: Vec<&str> = first.solves.iter().map(|r| r.name).collect();
    assert_eq!(names.last(), Some(&"lnu_chords_restart"), "{names:?}");
    assert!(names.contains(&"lnu_socp"), "{names:?}");
    let (_, moved) = bent(331.0);
    let (mut without, mut no_restart) = (disc.clone(), warm.clone());
    no_restart.nu_active.restart = None;
    let drag = project(&mut disc, &mut warm, &moved, &BOUNDS, &ipm);
    let cold = project(&mut without, &mut no_restart, &moved, &BOUNDS, &ipm);
    let (a, b) = (&drag.solves[0], &cold.solves[0]);
    assert_eq!((a.name, b.name), ("lnu_chords", "lnu_chords"));
    assert!(a.iterations < b.iterations, "{a:?} against {b:?}");
    let (fa, fb) = (drag.result.unwrap(), cold.result.unwrap());
    let scale = fb.map.l.iter().map(|v| v.norm()).fold(1.0, f64::max);
    for (u, v) in fa.map.l.iter().zip(&fb.map.l) {
        assert!((u - v).norm() <= 1e-4 * scale, "{u} against {v}");
    }
}

/// A solve's restart point on a working set, grown to a superset (`grown_start`): the
/// shared variables and rows are kept, the point is interior, and a solve from it reaches the
/// optimum of a solve from the default start in fewer iterations.
#[test]
fn a_point_grown_to_a_larger_working_set_starts_its_solve() {
    let (mut disc, g) = bent(330.0);
    disc.set_interior_subsample(100);
    let refs = ReferenceSamples::new(&disc, &g);
    let theta = branch(&refs);
    let d = data(&disc, &refs, &theta, &BOUNDS);
    let na = disc.a.len();
    let small: Vec<usize> = (0..na).step_by(4).collect();
    let big: Vec<usize> = (0..na).filter(|i| i % 4 == 0 || i % 7 == 3).collect();
    let centre = |set: &[usize]| -> Vec<f64> { set.iter().map(|_| -0.5).collect() };
    let ipm = Ipm::default();
    let first = ipm.solve(&problem_on(d, &small, Some(&centre(&small))));
    let p = first.restart.expect("a restart point");
    assert!(grown_start(d, &small, &small, &p, &centre(&small)).is_none());
    assert!(grown_start(d, &big, &small, &p, &centre(&small)).is_none());
    // A set more than GROWN_START_MAX times as large starts from the default start.
    let all: Vec<usize> = (0..na).collect();
    assert!(grown_start(d, &small, &all, &p, &centre(&all)).is_none());
    assert!(big.len() as f64 <= GROWN_START_MAX * small.len() as f64);
    let grown = grown_start(d, &small, &big, &p, &centre(&big)).expect("a grown point");
    let problem = problem_on(d, &big, Some(&centre(&big)));
    assert_eq!(
        (grown.x.len(), grown.s.len()),
        (problem.q.len(), problem.h.len())
    );
    let (ml, mn) = (disc.l_basis().dim(), disc.nu_basis().0.dim());
    assert_eq!(grown.x[..ml + mn + 2 * na], p.x[..ml + mn + 2 * na]);
    let (lay0, lay) = (
        layout(ml, mn, na, small.len(), 100),
        layout(ml, mn, na, big.len(), 100),
    );
    let (rows0, rows) = (
        rows(na, small.len(), 100, true),
        rows(na, big.len(), 100, true),
    );
    for u in [(&grown.s, &p.s), (&grown.z, &p.z)] {
        assert_eq!(u.0[..4 * na], u.1[..4 * na]);
        assert_eq!(u.0[rows.soc_s..], u.1[rows0.soc_s..]);
    }
    assert_eq!(grown.x[lay.w..], p.x[lay0.w..]);
    for (k0, i) in small.iter().enumerate() {
        let k = big.binary_search(i).unwrap();
        assert_eq!(grown.x[lay.t + k], p.x[lay0.t + k0]);
        for (at, at0, len) in [
            (bound_row(na, k), bound_row(na, k0), 2),
            (
                chord_row(na, big.len(), k),
                chord_row(na, small.len(), k0),
                CHORDS,
            ),
            (rows.soc_a + 3 * k, rows0.soc_a + 3 * k0, 3),
        ] {
            assert_eq!(grown.s[at..at + len], p.s[at0..at0 + len]);
            assert_eq!(grown.z[at..at + len], p.z[at0..at0 + len]);
        }
    }
    // Interior: every orthant entry positive, every second-order block inside its cone.
    for u in [&grown.s, &grown.z] {
        assert!(u[..rows.orthant].iter().all(|&v| v > 0.0));
        for c in u[rows.orthant..].chunks(3) {
            assert!(c[0] > c[1].hypot(c[2]), "{c:?}");
        }
    }
    let cold = ipm.solve(&problem);
    let warm = ipm.solve_from(&problem, Some(&grown));
    assert!(cold.status.is_usable() && warm.status.is_usable());
    let rel = (warm.objective - cold.objective).abs() / cold.objective.abs().max(1.0);
    assert!(rel < 1e-6, "{rel:e}");
    assert!(
        warm.iterations < cold.iterations,
        "{} against {}",
        warm.iterations,
        cold.iterations
    );
}

/// A kept chord problem is edited for the next drag on the same discretization and set
/// (its lineage goes on) and built anew for another set or another discretization.
#[test]
fn a_kept_chord_problem_is_reused_only_where_it_was_built() {
    let (mut disc, g) = bent(330.0);
    disc.set_interior_subsample(100);
    let refs = ReferenceSamples::new(&disc, &g);
    let theta = branch(&refs);
    let set: Vec<usize> = (0..disc.a.len()).step_by(4).collect();
    let centres = vec![0.1; set.len()];
    let kept = Prepared::default();
    let d = data(&disc, &refs, &theta, &BOUNDS);
    let lineage = |k: &KeptChords| k.problem.lineage();
    let first = chord_problem(&kept, d, &set, &centres);
    let first_lineage = lineage(&first);
    kept.put(first);
    let again = chord_problem(&kept, d, &set, &centres);
    assert_eq!(lineage(&again), first_lineage);
    kept.put(again);
    let other: Vec<usize> = set.iter().map(|i| i + 1).collect();
    let moved = chord_problem(&kept, d, &other, &centres);
    assert_ne!(lineage(&moved), first_lineage);
    kept.put(moved);
    let mut elsewhere = disc.clone();
    elsewhere.set_interior_subsample(80);
    let refs2 = ReferenceSamples::new(&elsewhere, &g);
    let d2 = data(&elsewhere, &refs2, &theta, &BOUNDS);
    let rebuilt = chord_problem(&kept, d2, &other, &centres);
    assert_eq!(
        *rebuilt.problem.problem(),
        problem_on(d2, &other, Some(&centres))
    );
}

/// The chords' first-order cost (`chord_loss`) against a second method: the difference of
/// the chord problem's and the cone problem's optima, with the chords centred off the
/// solution so that they sag by about 1e-6 where they bind.
#[test]
fn the_chord_loss_predicts_what_the_cones_gain() {
    let bounds = BOUNDS;
    let (mut disc, g) = bent(330.0);
    disc.set_interior_subsample(100);
    let refs = ReferenceSamples::new(&disc, &g);
    let theta = branch(&refs);
    let na = disc.a.len();
    let all: Vec<usize> = (0..na).collect();
    let cones =
        Clarabel::default().solve(&problem_on(data(&disc, &refs, &theta, &bounds), &all, None));
    assert!(cones.status.is_usable());
    let (ml, mn) = (disc.l_basis().dim(), disc.nu_basis().0.dim());
    let lb = disc.l_basis();
    let re_l = |x: &[f64]| -> Vec<f64> {
        (0..na)
            .map(|i| (0..ml).map(|j| lb.re[(i, j)] * x[j]).sum())
            .collect()
    };
    let t0 = layout(ml, mn, na, na, 0).t;
    for shift in [1.5e-3, 2.5e-3, -2.5e-3] {
        let centres: Vec<f64> = re_l(&cones.x).iter().map(|c| c + shift).collect();
        let prob = problem_on(data(&disc, &refs, &theta, &bounds), &all, Some(&centres));
        let chords = Clarabel::default().solve(&prob);
        assert!(chords.status.is_usable());
        let gained = chords.objective - cones.objective;
        let predicted = chord_loss(&chords, &centres, &re_l(&chords.x), t0, na, &bounds);
        assert!(gained > 1e-7 * cones.objective.abs(), "{gained:e}");
        assert!(
            predicted > 0.8 * gained && predicted < 1.25 * gained,
            "shift {shift:e}: gained {gained:e}, predicted {predicted:e}"
        );
    }
}
