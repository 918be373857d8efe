//! Tests of the interior-point method against clarabel, closed forms and its own invariants.

use nalgebra::DMatrix;

use super::cholesky::*;
use super::cones::*;
use super::restart::*;
use super::structure::*;
use super::*;
use crate::conic::Triplets;
use crate::conic::*;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};

/// A random objective: `P = AᵀA/10 + ridge I` (upper triangle) and `q` uniform in [-1, 1].
fn random_objective(rng: &mut rand::rngs::StdRng, n: usize, ridge: f64) -> (Triplets, Vec<f64>) {
    let mut p = Triplets::new(n, n);
    let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    let pp = a.tr_mul(&a) * 0.1 + DMatrix::identity(n, n) * ridge;
    for j in 0..n {
        for i in 0..=j {
            p.push(i, j, pp[(i, j)]);
        }
    }
    let q = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    (p, q)
}

/// A random feasible, bounded problem: P = AᵀA + I/10, rows of G in orthant and SOC blocks,
/// h = G x0 + s0 with s0 interior.
fn random_problem(seed: u64, n: usize, orthant: usize, socs: usize) -> ConicProblem {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let (p, q) = random_objective(&mut rng, n, 0.1);
    let m = orthant + 3 * socs;
    let mut g = Triplets::new(m, n);
    for i in 0..m {
        for j in 0..n {
            if rng.random_bool(0.5) {
                g.push(i, j, rng.random_range(-1.0..1.0));
            }
        }
    }
    let x0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut gx = vec![0.0; m];
    for &(i, j, v) in &g.entries {
        gx[i] += v * x0[j];
    }
    let mut h = gx;
    for hi in h.iter_mut().take(orthant) {
        *hi += rng.random_range(0.1..1.0);
    }
    for k in 0..socs {
        h[orthant + 3 * k] += 2.0;
    }
    let mut cones = vec![Cone::Nonnegative(orthant)];
    cones.extend(std::iter::repeat_n(Cone::SecondOrder(3), socs));
    ConicProblem { p, q, g, h, cones }
}

/// The blocked factor (two threads, from order `SPLIT_CHOLESKY`: at it and above) is faer's
/// own to rounding, solves `M x = b`, and is the same bits on the crate's threads or the
/// caller's.
#[test]
fn a_large_cholesky_factor_by_blocks_is_the_factor() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(21);
    for n in [SPLIT_CHOLESKY, SPLIT_CHOLESKY + 101] {
        let a = faer::Mat::<f64>::from_fn(n, n + 7, |_, _| rng.random_range(-1.0..1.0));
        let mut m = lower_gram(a.as_ref(), a.transpose());
        for j in 0..n {
            m[(j, j)] += 1e-3;
        }
        let by_blocks = DenseCholesky::new(m.clone()).expect("positive definite");
        let on_pool = crate::parallel::install(|| DenseCholesky::new(m.clone()).unwrap());
        let mut whole = m.clone();
        cholesky_in_place(whole.as_mut()).unwrap();
        for j in 0..n {
            for i in j..n {
                let (l, w) = (by_blocks.l[(i, j)], whole[(i, j)]);
                assert!(
                    (l - w).abs() <= 1e-10 * (1.0 + w.abs()),
                    "({i}, {j}): {l} {w}"
                );
                assert_eq!(l.to_bits(), on_pool.l[(i, j)].to_bits());
            }
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut x = b.clone();
        by_blocks.solve_in_place(&mut x);
        for i in 0..n {
            let mx: f64 = (0..n)
                .map(|j| if i >= j { m[(i, j)] } else { m[(j, i)] } * x[j])
                .sum();
            assert!(
                (mx - b[i]).abs() < 1e-8 * (1.0 + b[i].abs()),
                "{i}: {mx} {}",
                b[i]
            );
        }
    }
}

/// G's rows from triplets in any order, with entries split in two: the same CSR (each row
/// sorted, duplicates summed, the same dense columns) and the same optimum as from the
/// triplets in row order; only the problem without duplicates keeps the entry-to-position
/// map (`origin`) that restarts with rewritten values need.
#[test]
fn rows_of_g_come_sorted_and_summed_from_any_order() {
    let problem = random_problem(5, 6, 9, 3);
    let st = Structure::new(&problem, true).expect("a structure");
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let mut scrambled = problem.clone();
    // Each entry split into two parts at a random fraction, all parts shuffled (so that
    // a row's entries and an entry's parts come apart).
    let mut parts: Vec<(usize, usize, f64)> = problem
        .g
        .entries
        .iter()
        .flat_map(|&(i, j, v)| {
            let f = rng.random_range(0.2..0.8);
            [(i, j, f * v), (i, j, (1.0 - f) * v)]
        })
        .collect();
    parts.shuffle(&mut rng);
    scrambled.g.entries = parts;
    let sc = Structure::new(&scrambled, true).expect("a structure");
    assert_eq!(sc.row_ptr, st.row_ptr);
    assert_eq!(sc.col_idx, st.col_idx);
    assert_eq!((&sc.is_dense, &sc.dense), (&st.is_dense, &st.dense));
    for (a, b) in sc.vals.iter().zip(&st.vals) {
        assert!((a - b).abs() <= 1e-15 * b.abs().max(1.0), "{a} {b}");
    }
    for r in 0..sc.m {
        assert!(sc.col_idx[sc.row_ptr[r]..sc.row_ptr[r + 1]].is_sorted());
    }
    assert!(st.origin.is_some() && sc.origin.is_none());
    let origin = st.origin.as_ref().expect("origin");
    for (k, &(i, j, v)) in problem.g.entries.iter().enumerate() {
        let at = origin[k] as usize;
        assert!(st.row_ptr[i] <= at && at < st.row_ptr[i + 1]);
        assert_eq!((st.col_idx[at] as usize, st.vals[at]), (j, v));
    }
    let (a, b) = (
        Ipm::default().solve(&problem),
        Ipm::default().solve(&scrambled),
    );
    assert_eq!(
        (a.status, b.status),
        (SolveStatus::Solved, SolveStatus::Solved)
    );
    assert!(relative_difference(&a, &b) < 1e-8);
}

#[test]
fn agrees_with_clarabel_on_random_problems() {
    for seed in 0..20 {
        let problem = random_problem(seed, 12, 10, 8);
        let a = Ipm::default().solve(&problem);
        let b = Clarabel::default().solve(&problem);
        assert_eq!(a.status, SolveStatus::Solved, "seed {seed}");
        assert!(b.status.is_usable());
        let rel = relative_difference(&a, &b);
        assert!(
            rel < 1e-6,
            "seed {seed}: {} vs {}",
            a.objective,
            b.objective
        );
        let k = problem.kkt_residuals(&a.x, &a.s, &a.z);
        assert!(
            k.stationarity < 1e-6 && k.primal < 1e-6,
            "seed {seed}: {k:?}"
        );
        assert!(
            k.cone < 1e-9 && k.complementarity < 1e-6,
            "seed {seed}: {k:?}"
        );
    }
}

#[test]
fn a_restart_reaches_the_same_optimum_in_fewer_iterations() {
    let mut fewer = 0;
    for seed in 0..10 {
        let problem = random_problem(seed, 12, 10, 8);
        let first = Ipm::default().solve(&problem);
        let restart = first.restart.clone().expect("a restart point");
        // The next problem of a drag: q and h perturbed a little, as a drag moves them.
        let mut moved = problem.clone();
        let mut rng = rand::rngs::StdRng::seed_from_u64(100 + seed);
        for v in moved.q.iter_mut().chain(moved.h.iter_mut()) {
            *v += 0.01 * rng.random_range(-1.0..1.0);
        }
        let cold = Ipm::default().solve(&moved);
        let warm = Ipm::default().solve_from(&moved, Some(&restart));
        assert_eq!(warm.status, SolveStatus::Solved, "seed {seed}");
        assert!(!cold.restarted && warm.restarted, "seed {seed}");
        let rel = relative_difference(&warm, &cold);
        assert!(rel < 1e-7, "seed {seed}: {rel:e}");
        fewer += usize::from(warm.iterations < cold.iterations);
        // A start of another shape is ignored.
        let other = random_problem(seed, 12, 9, 8);
        let ignored = Ipm::default().solve_from(&other, Some(&restart));
        assert_eq!(ignored.iterations, Ipm::default().solve(&other).iterations);
        assert!(!ignored.restarted, "seed {seed}");
    }
    assert!(fewer >= 8, "fewer iterations in {fewer} of 10");
}

/// A drag of 20 steps, each solve restarted from the last one's restart point: the points
/// do not creep towards the optimum (μ stays above a tenth of the first point's, and at
/// most at the restart gap: a restart's first step only centres), every solve reaches the
/// cold solve's optimum, and the chain takes no more iterations than restarting every step
/// from the first point.
#[test]
fn restart_points_follow_a_drag_without_creeping_towards_the_optimum() {
    for seed in 0..6 {
        let mut problem = random_problem(seed, 12, 10, 8);
        let first = Ipm::default()
            .solve(&problem)
            .restart
            .expect("a restart point");
        let mu0 = dot(&first.s, &first.z);
        let mut rng = rand::rngs::StdRng::seed_from_u64(200 + seed);
        let (mut point, mut chained, mut from_first) = (first.clone(), 0, 0);
        for step in 0..20 {
            for v in problem.q.iter_mut().chain(problem.h.iter_mut()) {
                *v += 0.005 * rng.random_range(-1.0..1.0);
            }
            let cold = Ipm::default().solve(&problem);
            let warm = Ipm::default().solve_from(&problem, Some(&point));
            assert!(warm.status.is_usable(), "seed {seed} step {step}");
            assert!(cold.status.is_usable(), "seed {seed} step {step}");
            assert!(warm.restarted, "seed {seed} step {step}");
            let rel = relative_difference(&warm, &cold);
            assert!(rel < 1e-7, "seed {seed} step {step}: {rel:e}");
            point = warm.restart.clone().expect("a restart point");
            let mu = dot(&point.s, &point.z);
            let at_most = RESTART_GAP * problem.objective(&point.x).abs().max(1.0);
            assert!(
                mu > 0.1 * mu0 && mu <= 1.5 * at_most,
                "seed {seed} step {step}: μ {mu:e} from {mu0:e}, at most {at_most:e}"
            );
            chained += warm.iterations;
            from_first += Ipm::default().solve_from(&problem, Some(&first)).iterations;
        }
        assert!(
            chained <= from_first,
            "seed {seed}: {chained} > {from_first}"
        );
    }
}

/// The restart point is the first iterate at the restart gap, replaced once by the first
/// within the residual bound; none is taken below the floor once one is kept.
#[test]
fn the_restart_point_is_the_first_iterate_near_its_problem() {
    let offers = |iterates: &[(f64, f64)]| {
        let mut choice = RestartChoice::default();
        iterates
            .iter()
            .map(|&(gap, residual)| choice.offer(gap, residual))
            .collect::<Vec<_>>()
    };
    // Above the restart gap nothing; the first at the gap within the bound, kept.
    assert_eq!(
        offers(&[(1e-3, 0.1), (5e-5, 1e-4), (3e-5, 1e-5), (1e-7, 1e-8)]),
        [false, true, false, false]
    );
    // The first at the gap, replaced by the first later one within the bound.
    assert_eq!(
        offers(&[(5e-5, 5e-3), (2e-5, 2e-3), (1.5e-5, 5e-4), (1.2e-5, 1e-4)]),
        [true, false, true, false]
    );
    // Below the floor the first at the gap stays.
    assert_eq!(
        offers(&[(5e-5, 5e-3), (5e-6, 1e-4), (1e-6, 1e-6)]),
        [true, false, false]
    );
}

/// The random problem of `seed` (12 columns, 10 orthant rows, 8 cones) and the restart
/// point its solve leaves.
fn with_restart(seed: u64) -> (ConicProblem, StartPoint) {
    let problem = random_problem(seed, 12, 10, 8);
    let point = Ipm::default()
        .solve(&problem)
        .restart
        .expect("a restart point");
    (problem, point)
}

/// The shifted restart point stays in the cones' interior, further from their boundary:
/// every orthant slack and dual grows by `RESTART_SHIFT √μ`, and so does each second-order
/// block's margin `s_0 - |s_1..|`.
#[test]
fn a_shifted_restart_point_is_interior_and_further_from_the_boundary() {
    for seed in 0..10 {
        let (problem, point) = with_restart(seed);
        let st = Structure::new(&problem, true).expect("structure");
        let moved = shifted(&st, &point);
        assert!(fits(&st, &moved), "seed {seed}");
        let mu = dot(&point.s, &point.z) / point.s.len() as f64;
        let delta = RESTART_SHIFT * mu.sqrt();
        for b in &st.blocks {
            let r = b.range();
            let margin = |u: &[f64]| match b {
                Block::Soc { .. } => u[0] - u[1..].iter().map(|v| v * v).sum::<f64>().sqrt(),
                _ => u.iter().copied().fold(f64::INFINITY, f64::min),
            };
            for (a, c) in [(&point.s, &moved.s), (&point.z, &moved.z)] {
                let gain = margin(&c[r.clone()]) - margin(&a[r.clone()]);
                assert!((gain - delta).abs() <= 1e-12 * (1.0 + delta), "seed {seed}");
            }
        }
    }
}

/// A restart far from its problem is abandoned, retried from its shifted point and, that
/// abandoned too, solved cold: at most twice [`RESTART_TRIAL`] iterations more than cold.
#[test]
fn a_restart_far_from_the_new_problem_costs_at_most_a_few_iterations() {
    for seed in 0..10 {
        let (problem, restart) = with_restart(seed);
        // Same shape, other data: q drawn afresh, h moved by G δ for a large δ (so that
        // x₀ + δ is as feasible as x₀ was).
        let mut other = problem.clone();
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        for v in other.q.iter_mut() {
            *v = rng.random_range(-1.0..1.0);
        }
        let delta: Vec<f64> = (0..12).map(|_| rng.random_range(-1.0..1.0)).collect();
        for &(i, j, v) in &problem.g.entries {
            other.h[i] += v * delta[j];
        }
        let cold = Ipm::default().solve(&other);
        let warm = Ipm::default().solve_from(&other, Some(&restart));
        assert_eq!(cold.status, SolveStatus::Solved, "seed {seed}");
        assert_eq!(warm.status, cold.status, "seed {seed}");
        let rel = relative_difference(&warm, &cold);
        assert!(rel < 1e-7, "seed {seed}: {rel:e}");
        assert!(
            warm.iterations <= cold.iterations + 2 * RESTART_TRIAL,
            "seed {seed}: {} iterations from the restart, {} cold",
            warm.iterations,
            cold.iterations
        );
    }
}

#[test]
fn a_linear_program_with_structure_agrees_with_clarabel() {
    // min -Σ x subject to |x_j| <= 1 + j/10 written as two orthant rows each, and a dense
    // row Σ x <= 3 (columns are dense: each appears in more rows than the threshold only
    // through the dense row here, so both code paths run).
    let n = 30;
    let mut g = Triplets::new(2 * n + 1, n);
    let mut h = vec![0.0; 2 * n + 1];
    for j in 0..n {
        g.push(2 * j, j, 1.0);
        g.push(2 * j + 1, j, -1.0);
        h[2 * j] = 1.0 + j as f64 / 10.0;
        h[2 * j + 1] = 1.0 + j as f64 / 10.0;
        g.push(2 * n, j, 1.0);
    }
    h[2 * n] = 3.0;
    let problem = ConicProblem {
        p: Triplets::new(n, n),
        q: (0..n).map(|j| -1.0 - j as f64 / 100.0).collect(),
        g,
        h,
        cones: vec![Cone::Nonnegative(2 * n + 1)],
    };
    let a = Ipm::default().solve(&problem);
    let b = Clarabel::default().solve(&problem);
    assert_eq!(a.status, SolveStatus::Solved);
    assert!((a.objective - b.objective).abs() < 1e-6 * b.objective.abs());
}

/// `|a - b| / max(|b|, 1)` of two solutions' objectives.
pub(super) fn relative_difference(a: &ConicSolution, b: &ConicSolution) -> f64 {
    (a.objective - b.objective).abs() / b.objective.abs().max(1.0)
}

#[test]
fn the_exponential_cone_alone() {
    // min -x s.t. (x, 1, e) ∈ K_exp, i.e. e^x <= e: x = 1.
    let mut g = Triplets::new(3, 1);
    g.push(0, 0, -1.0);
    let problem = ConicProblem {
        p: Triplets::new(1, 1),
        q: vec![-1.0],
        g,
        h: vec![0.0, 1.0, std::f64::consts::E],
        cones: vec![Cone::Exponential],
    };
    let sol = Ipm {
        fallback_on_failure: false,
        ..Default::default()
    }
    .solve(&problem);
    assert_eq!(sol.status, SolveStatus::Solved);
    assert_eq!(sol.backend, "ipm");
    assert!((sol.x[0] - 1.0).abs() < 1e-6, "{}", sol.x[0]);
}

/// A random feasible, bounded problem with orthant rows, SOCs and exponential cones
/// `(a·x + b, 1, c·x + d) ∈ K_exp` (the form of Lν's `σ e^{-Re l} <= e_i`).
fn random_exp_problem(seed: u64, n: usize, orthant: usize, exps: usize) -> ConicProblem {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let (p, q) = random_objective(&mut rng, n, 0.05);
    let x0: Vec<f64> = (0..n).map(|_| rng.random_range(-0.5..0.5)).collect();
    let m = orthant + 3 * exps;
    let mut g = Triplets::new(m, n);
    let mut h = vec![0.0; m];
    for (i, hi) in h.iter_mut().enumerate().take(orthant) {
        let mut gx = 0.0;
        for (j, xj) in x0.iter().enumerate() {
            let v = rng.random_range(-1.0..1.0);
            g.push(i, j, v);
            gx += v * xj;
        }
        *hi = gx + rng.random_range(0.1..1.0);
    }
    for k in 0..exps {
        let r = orthant + 3 * k;
        // s0 = (x, 1, z) with e^x < z.
        let sx: f64 = rng.random_range(-1.0..0.5);
        let sz = sx.exp() + rng.random_range(0.2..1.0);
        let (mut gx0, mut gx2) = (0.0, 0.0);
        for (j, xj) in x0.iter().enumerate() {
            let (v0, v2) = (rng.random_range(-1.0..1.0), rng.random_range(-0.3..0.3));
            g.push(r, j, v0);
            g.push(r + 2, j, v2);
            gx0 += v0 * xj;
            gx2 += v2 * xj;
        }
        h[r] = gx0 + sx;
        h[r + 1] = 1.0;
        h[r + 2] = gx2 + sz;
    }
    let mut cones = vec![Cone::Nonnegative(orthant)];
    cones.extend(std::iter::repeat_n(Cone::Exponential, exps));
    ConicProblem { p, q, g, h, cones }
}

#[test]
fn exponential_cones_agree_with_clarabel() {
    let mut solved = 0;
    for seed in 0..20 {
        let problem = random_exp_problem(seed, 8, 6, 10);
        let a = Ipm {
            fallback_on_failure: false,
            ..Default::default()
        }
        .solve(&problem);
        let b = Clarabel::default().solve(&problem);
        assert!(b.status.is_usable(), "seed {seed}: clarabel {:?}", b.status);
        // The nonsymmetric end game may stall just short of the tolerances; the answer is
        // then AlmostSolved, and still agrees.
        assert!(a.status.is_usable(), "seed {seed}: {:?}", a.status);
        solved += usize::from(a.status == SolveStatus::Solved);
        let rel = relative_difference(&a, &b);
        assert!(
            rel < 1e-6,
            "seed {seed}: {} vs {}",
            a.objective,
            b.objective
        );
        // s in K_exp (closed), x feasible.
        for k in 0..10 {
            let sb = &a.s[6 + 3 * k..9 + 3 * k];
            assert!(sb[1] > 0.0 && sb[1] * (sb[0] / sb[1]).exp() <= sb[2] * (1.0 + 1e-7) + 1e-9);
        }
        let kkt = problem.kkt_residuals(&a.x, &a.s, &a.z);
        assert!(
            kkt.primal < 1e-6 && kkt.stationarity < 1e-6,
            "seed {seed}: {kkt:?}"
        );
    }
    assert!(solved >= 18, "{solved} of 20 reached the full tolerances");
}

#[test]
fn infeasible_and_unbounded_problems_get_the_statuses_clarabel_gives() {
    // x <= -1 and x >= 1: primal infeasible.
    let mut g = Triplets::new(2, 1);
    g.push(0, 0, 1.0);
    g.push(1, 0, -1.0);
    let infeasible = ConicProblem {
        p: Triplets::new(1, 1),
        q: vec![1.0],
        g: g.clone(),
        h: vec![-1.0, -1.0],
        cones: vec![Cone::Nonnegative(2)],
    };
    // min -x subject to |(x, y)| <= t... here: min -x s.t. -x <= 0 only: unbounded.
    let mut g2 = Triplets::new(1, 1);
    g2.push(0, 0, -1.0);
    let unbounded = ConicProblem {
        p: Triplets::new(1, 1),
        q: vec![-1.0],
        g: g2,
        h: vec![0.0],
        cones: vec![Cone::Nonnegative(1)],
    };
    // An SOC version of infeasibility: |(x, 1)| <= -1 - x... t = -1 < 0 with x free:
    // (t, u) = (-1, x) in the cone is impossible.
    let mut g3 = Triplets::new(2, 1);
    g3.push(1, 0, -1.0);
    let soc_infeasible = ConicProblem {
        p: Triplets::new(1, 1),
        q: vec![0.0],
        g: g3,
        h: vec![-1.0, 0.0],
        cones: vec![Cone::SecondOrder(2)],
    };
    for (problem, expected) in [
        (&infeasible, SolveStatus::PrimalInfeasible),
        (&unbounded, SolveStatus::DualInfeasible),
        (&soc_infeasible, SolveStatus::PrimalInfeasible),
    ] {
        let a = Ipm::default().solve(problem);
        let b = Clarabel::default().solve(problem);
        assert_eq!(b.status, expected);
        assert_eq!(a.status, expected, "{problem:?}");
    }
}

#[test]
fn scaling_maps_z_to_lambda_and_s_to_lambda() {
    let b = Block::Soc { start: 0, dim: 3 };
    let (s, z) = ([2.0, 0.5, -0.7], [1.5, -0.3, 0.9]);
    let mut lambda = [0.0; 3];
    let w = nt_scaling(&b, &s, &z, &mut lambda, 1.0).expect("an SOC scaling");
    let mut ws = s;
    w.apply(&mut ws, true);
    for k in 0..3 {
        assert!((ws[k] - lambda[k]).abs() < 1e-12, "{ws:?} vs {lambda:?}");
    }
    // λ ∘ (λ \ d) = d.
    let d = [0.3, -0.2, 0.8];
    let mut u = [0.0; 3];
    jordan_divide(&b, &lambda, &d, &mut u);
    let mut back = [0.0; 3];
    jordan(&b, &lambda, &u, &mut back);
    for k in 0..3 {
        assert!((back[k] - d[k]).abs() < 1e-12);
    }
    // The step to the boundary lands on it.
    let du = [-1.0, 0.4, 0.2];
    let a = max_step(&b, &s, &du);
    let e: Vec<f64> = (0..3).map(|k| s[k] + a * du[k]).collect();
    assert!((e[0] - (e[1] * e[1] + e[2] * e[2]).sqrt()).abs() < 1e-12);
}
