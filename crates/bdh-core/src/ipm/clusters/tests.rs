//! Tests of the cluster elimination against the general path, clarabel and its own algebra.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};

use super::super::cones::*;
use super::super::normal::*;
use super::super::structure::*;
use super::super::tests::relative_difference;
use super::super::*;
use super::{Clusters, Split};
use crate::conic::*;

/// A random problem with the structure of the spaces: `nd` dense columns seen by every
/// sample, per sample two local columns (`r` with a P entry, `t` without), an L1-style
/// pair `±(a·ξ) - t <= h`, an SOC `(t, b·ξ, c·ξ)`, and bound rows `±(a·ξ) <= h` without
/// local columns.
/// With `split`, the vectors of a third of the samples touch only the first half of the
/// dense columns and those of another third only the second half (as Lν's L1 fit touches
/// only ξ_l and E_ν only ξ_ν).
fn clustered_problem(seed: u64, nd: usize, samples: usize, split: bool) -> ConicProblem {
    clustered_problem_with(seed, nd, samples, split, false)
}

/// [`clustered_problem`], with `cut` every sample's L1 vector on the first half of the dense
/// columns and its SOC vectors on the second (as Lν's bound rows see `Re l_i` on ξ_l and
/// `ν_i` on ξ_ν), the other way round for odd seeds (the vectors then come in the cluster's
/// rows in another order than their hulls'), and a block of a local `u` on the L1 vector.
fn clustered_problem_with(
    seed: u64,
    nd: usize,
    samples: usize,
    split: bool,
    cut: bool,
) -> ConicProblem {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let n = nd + if cut { 3 } else { 2 } * samples;
    let mut p = Triplets::new(n, n);
    let a = DMatrix::from_fn(nd, nd, |_, _| rng.random_range(-1.0..1.0));
    let pp = a.tr_mul(&a) * 0.1;
    for j in 0..nd {
        for i in 0..=j {
            p.push(i, j, pp[(i, j)]);
        }
    }
    let mut q: Vec<f64> = (0..nd).map(|_| rng.random_range(-1.0..1.0)).collect();
    for _ in 0..samples {
        q.push(rng.random_range(-1.0..1.0));
        q.push(1.0);
    }
    if cut {
        q.extend(std::iter::repeat_n(0.1, samples));
    }
    let (mut orth, mut socs) = (Vec::new(), Vec::new());
    for i in 0..samples {
        let (r, t) = (nd + 2 * i, nd + 2 * i + 1);
        p.push(r, r, 1.0);
        let support = match i % 3 {
            _ if !split => 0..nd,
            0 => 0..nd,
            1 => 0..nd / 2,
            _ => nd / 2..nd,
        };
        let (support_a, support_bc) = if cut && seed % 2 == 1 {
            // The SOC's vectors first by hull: a cut after two vectors.
            (nd / 2..nd, 0..nd / 2)
        } else if cut {
            (0..nd / 2, nd / 2..nd)
        } else {
            (support.clone(), support)
        };
        let mut vector = |support: &std::ops::Range<usize>| -> Vec<f64> {
            (0..nd)
                .map(|j| {
                    let v = rng.random_range(-1.0..1.0);
                    if support.contains(&j) { v } else { 0.0 }
                })
                .collect()
        };
        let (va, vb, vc) = (vector(&support_a), vector(&support_bc), vector(&support_bc));
        let off = rng.random_range(-0.5..0.5);
        for sign in [1.0, -1.0] {
            let mut row: Vec<(usize, f64)> =
                va.iter().enumerate().map(|(j, v)| (j, sign * v)).collect();
            row.push((t, -1.0));
            orth.push((row, sign * off));
            let bound: Vec<(usize, f64)> =
                va.iter().enumerate().map(|(j, v)| (j, sign * v)).collect();
            orth.push((bound, 3.0));
        }
        orth.push((vec![(t, 1.0), (r, -0.7)], 0.0));
        if cut {
            // A block of its own local u: va·ξ + u <= 2, u >= 0 (it shares va with the
            // L1 pair, so it joins the sample's cluster).
            let u = nd + 2 * samples + i;
            let mut row: Vec<(usize, f64)> = va.iter().copied().enumerate().collect();
            row.push((u, 1.0));
            orth.push((row, 1.0));
            orth.push((vec![(u, -1.0)], -1.0));
        }
        let mut soc = vec![vec![(t, -1.0), (r, -0.2)]];
        soc.push(vb.iter().enumerate().map(|(j, v)| (j, -v)).collect());
        soc.push(vc.iter().enumerate().map(|(j, v)| (j, -v)).collect());
        socs.push(soc);
    }
    let m = orth.len() + 3 * socs.len();
    let mut g = Triplets::new(m, n);
    let mut h = vec![0.0; m];
    for (k, (row, hk)) in orth.iter().enumerate() {
        for &(j, v) in row {
            g.push(k, j, v);
        }
        h[k] = *hk + 1.0;
    }
    for (s, soc) in socs.iter().enumerate() {
        for (k, row) in soc.iter().enumerate() {
            for &(j, v) in row {
                g.push(orth.len() + 3 * s + k, j, v);
            }
        }
        h[orth.len() + 3 * s] = 1.0;
    }
    let mut cones = vec![Cone::Nonnegative(orth.len())];
    cones.extend(std::iter::repeat_n(Cone::SecondOrder(3), socs.len()));
    ConicProblem { p, q, g, h, cones }
}

#[test]
fn cluster_elimination_agrees_with_the_general_path_and_clarabel() {
    for seed in 0..20 {
        // Seeds from 10: vectors restricted to halves of the dense columns (products by
        // segments of equal support).
        let problem = clustered_problem(seed, 8, 30, seed >= 10);
        let st = Structure::new(&problem, true).expect("structure");
        let cl = st
            .clusters
            .as_ref()
            .expect("the problem has sample clusters");
        // One cluster per sample (the bound rows joined their sample's), three rows of R each.
        assert_eq!(cl.len(), 30, "seed {seed}");
        assert_eq!(cl.dense_rows(), 90, "seed {seed}");
        let segments = if seed >= 10 { (3, 3) } else { (1, 1) };
        assert_eq!(cl.segments(), segments, "seed {seed}");
        let a = Ipm::default().solve(&problem);
        let general = Ipm {
            local_elimination: false,
            ..Default::default()
        }
        .solve(&problem);
        let b = Clarabel::default().solve(&problem);
        assert_eq!(a.status, SolveStatus::Solved, "seed {seed}");
        assert_eq!(general.status, SolveStatus::Solved, "seed {seed}");
        assert!(b.status.is_usable(), "seed {seed}");
        for other in [&general, &b] {
            let rel = relative_difference(&a, other);
            assert!(
                rel < 1e-6,
                "seed {seed}: {} vs {}",
                a.objective,
                other.objective
            );
        }
        let k = problem.kkt_residuals(&a.x, &a.s, &a.z);
        assert!(
            k.stationarity < 1e-6 && k.primal < 1e-6 && k.complementarity < 1e-6,
            "seed {seed}: {k:?}"
        );
    }
}

#[test]
fn the_fused_reduced_solve_is_the_three_products_in_turn() {
    for seed in 0..6 {
        let problem = clustered_problem(seed, 8, 30, seed >= 3);
        let st = Structure::new(&problem, true).expect("structure");
        assert!(st.clusters.is_some(), "seed {seed}");
        let normal = Factor::new(&st, None).expect("factors");
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let e1: Vec<f64> = (0..st.n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let u: Vec<f64> = (0..st.m).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (dx, gdx) = normal.reduced(&st, &e1, &u);
        let gtu = st.gtz(&u);
        let rhs: Vec<f64> = e1.iter().zip(&gtu).map(|(a, b)| a + b).collect();
        let dx_apart = normal.raw(&rhs);
        let gdx_apart = st.gx(&dx_apart);
        for (a, b) in dx.iter().zip(&dx_apart).chain(gdx.iter().zip(&gdx_apart)) {
            assert!(
                (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                "seed {seed}: {a} vs {b}"
            );
        }
    }
}

/// NT scalings of random interior points of `st`'s cones (symmetric cones only).
fn interior_scalings(st: &Structure, rng: &mut rand::rngs::StdRng) -> Vec<Scaling> {
    let (s, z): (Vec<f64>, Vec<f64>) = st
        .blocks
        .iter()
        .flat_map(|b| {
            let r = b.range();
            let lead = r.len() as f64;
            r.map(move |i| (i, lead))
        })
        .map(|(i, lead)| {
            let first = st.blocks.iter().any(|b| b.range().start == i);
            let v = rng.random_range(0.1..0.4);
            if first { (lead, lead + v) } else { (v, -v) }
        })
        .unzip();
    let mut lambda = vec![0.0; st.m];
    st.blocks
        .iter()
        .map(|b| {
            let r = b.range();
            nt_scaling(b, &s[r.clone()], &z[r.clone()], &mut lambda[r], 1.0)
                .expect("an interior point")
        })
        .collect()
}

#[test]
fn the_normal_matrix_of_clusters_split_across_dense_columns_is_p_plus_gt_w2_g() {
    for seed in 0..6 {
        let nd = 10;
        let problem = clustered_problem_with(seed, nd, 25, false, true);
        let mut st = Structure::new(&problem, true).expect("structure");
        // One cluster a sample (the block of u joined through va), each split: a segment of
        // L1 rows with partners on the SOC's columns, and one of the SOC rows.
        let cl = st.clusters.as_ref().expect("clusters");
        assert_eq!((cl.len(), cl.dense_rows()), (25, 75), "seed {seed}");
        assert_eq!(cl.segments(), (2, 2), "seed {seed}");
        // After the L1 vector, or after the two of the SOC for odd seeds.
        let cut = if seed % 2 == 1 { 2 } else { 1 };
        assert!(cl.cuts().iter().all(|&k| k == cut), "seed {seed}");
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let scalings = interior_scalings(&st, &mut rng);
        // M = P + Gᵀ W⁻² G from the problem's own triplets (not through the clusters), and
        // M x = b solved densely.
        let (n, rows) = (st.n, st.m);
        let mut g = DMatrix::<f64>::zeros(rows, n);
        for &(i, j, v) in &problem.g.entries {
            g[(i, j)] += v;
        }
        let mut w2g = g.clone();
        for j in 0..n {
            let mut col: Vec<f64> = w2g.column(j).iter().copied().collect();
            for (k, b) in st.blocks.iter().enumerate() {
                let r = b.range();
                scalings[k].apply(&mut col[r.clone()], true);
                scalings[k].apply(&mut col[r], true);
            }
            w2g.set_column(j, &nalgebra::DVector::from_vec(col));
        }
        let mut m = g.transpose() * w2g;
        for &(i, j, v) in &problem.p.entries {
            m[(i, j)] += v;
            if i != j {
                m[(j, i)] += v;
            }
        }
        let b: Vec<f64> = (0..st.n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let dense = m
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_vec(b.clone()))
            .expect("regular");
        for split in [false, true] {
            st.clusters.as_mut().expect("clusters").set_split(split);
            let x = Factor::new(&st, Some(&scalings)).expect("factors").raw(&b);
            for (a, d) in x.iter().zip(dense.iter()) {
                assert!(
                    (a - d).abs() <= 1e-8 * (1.0 + d.abs()),
                    "seed {seed}: {a} vs {d}"
                );
            }
        }
        // And a whole solve reaches clarabel's optimum.
        let (a, c) = (
            Ipm::default().solve(&problem),
            Clarabel::default().solve(&problem),
        );
        assert_eq!(a.status, SolveStatus::Solved, "seed {seed}");
        let rel = relative_difference(&a, &c);
        assert!(
            rel < 1e-6,
            "seed {seed}: {} vs {}",
            a.objective,
            c.objective
        );
    }
}

#[test]
fn products_split_between_threads_give_the_same_bits() {
    for seed in 0..4 {
        let problem = clustered_problem(seed, 12, 41, seed >= 2);
        let mut st = Structure::new(&problem, true).expect("structure");
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let scalings = interior_scalings(&st, &mut rng);
        let e1: Vec<f64> = (0..st.n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let u: Vec<f64> = (0..st.m).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut run = |split: bool| {
            st.clusters.as_mut().expect("clusters").set_split(split);
            let st = &st;
            crate::parallel::install(|| {
                let normal = Factor::new(st, Some(&scalings)).expect("factors");
                let (dx, gdx) = normal.reduced(st, &e1, &u);
                (dx, gdx, st.gx(&e1), st.gtz(&u))
            })
        };
        let (apart, together) = (run(true), run(false));
        assert!(
            apart == together,
            "seed {seed}: a split product differs from the whole"
        );
    }
}

/// `problem` with the coefficient of every local column in its orthant rows scaled by
/// `factor` (as Lν's chords move the coefficients of `t_i` between drags).
fn with_local_coefficients_scaled(problem: &ConicProblem, nd: usize, factor: f64) -> ConicProblem {
    let mut moved = problem.clone();
    let orthant = match problem.cones[0] {
        Cone::Nonnegative(d) => d,
        _ => unreachable!(),
    };
    for e in &mut moved.g.entries {
        if e.1 >= nd && e.0 < orthant {
            e.2 *= factor;
        }
    }
    moved
}

#[test]
fn a_kept_structure_is_refreshed_for_new_local_coefficients_and_refused_otherwise() {
    for seed in 0..6 {
        let problem = clustered_problem(seed, 8, 30, seed >= 3);
        let moved = with_local_coefficients_scaled(&problem, 8, 1.5);
        let mut st = Structure::new(&problem, true).expect("structure");
        assert!(
            st.refresh(&moved),
            "seed {seed}: only local coefficients moved"
        );
        // The refreshed structure is the one built afresh, entry for entry and cluster for
        // cluster, and a solve through it reaches the fresh solve's optimum.
        let fresh = Structure::new(&moved, true).expect("structure");
        assert_eq!(st.vals, fresh.vals, "seed {seed}");
        let local = |s: &Structure| s.clusters.as_ref().map(|c| c.local_coefficients());
        assert_eq!(local(&st), local(&fresh), "seed {seed}");
        assert!(local(&st).is_some(), "seed {seed}");
        let prepared = Prepared::default();
        let first = Ipm::default().solve_prepared(&problem, None, &prepared);
        let reused = Ipm::default().solve_prepared(&moved, None, &prepared);
        let cold = Ipm::default().solve(&moved);
        assert_eq!(first.status, SolveStatus::Solved, "seed {seed}");
        assert_eq!(reused.status, SolveStatus::Solved, "seed {seed}");
        assert_eq!(reused.iterations, cold.iterations, "seed {seed}");
        let rel = relative_difference(&reused, &cold);
        assert!(
            rel < 1e-12,
            "seed {seed}: {} vs {}",
            reused.objective,
            cold.objective
        );
        assert!(
            (moved.objective(&reused.x) - cold.objective).abs() < 1e-6,
            "seed {seed}"
        );
        // A dense value, the pattern, or the cones moved: the structure is refused.
        let mut dense = moved.clone();
        let e = dense
            .g
            .entries
            .iter()
            .position(|e| e.1 < 8)
            .expect("a dense entry");
        dense.g.entries[e].2 *= 1.0 + 1e-12;
        assert!(!st.refresh(&dense), "seed {seed}: a dense value moved");
        let mut pattern = moved.clone();
        pattern.g.entries.pop();
        assert!(!st.refresh(&pattern), "seed {seed}: an entry is gone");
        let mut swapped = moved.clone();
        swapped.g.entries.swap(0, 1);
        assert!(
            !st.refresh(&swapped),
            "seed {seed}: entries in another order"
        );
        let mut cones = moved.clone();
        if let Cone::Nonnegative(d) = cones.cones[0] {
            cones.cones[0] = Cone::Nonnegative(d - 3);
            cones.cones.insert(1, Cone::SecondOrder(3));
        }
        assert!(!st.refresh(&cones), "seed {seed}: other cones");
        let mut q = moved.clone();
        q.p.entries[0].2 += 1.0;
        assert!(!st.refresh(&q), "seed {seed}: another P");
    }
}

/// An [`EditableProblem`] whose editable entries are the local coefficients of the orthant
/// rows: the second solve rewrites only those (the kept structure is of its lineage) and
/// matches a solve from nothing; another lineage, or a plain problem, is compared whole;
/// editable entries on a dense column keep the structure from following the lineage.
#[test]
fn an_editable_problem_is_followed_at_its_editable_entries() {
    let lineage_of = |prepared: &Prepared| {
        let st = prepared
            .take()
            .and_then(|b| b.downcast::<Structure>().ok())
            .expect("a kept structure");
        let lineage = st.lineage;
        prepared.put(st);
        lineage
    };
    for seed in 0..6 {
        let problem = clustered_problem(seed, 8, 30, seed >= 3);
        let orthant = match problem.cones[0] {
            Cone::Nonnegative(d) => d,
            _ => unreachable!(),
        };
        let editable: Vec<usize> = (0..problem.g.entries.len())
            .filter(|&k| problem.g.entries[k].1 >= 8 && problem.g.entries[k].0 < orthant)
            .collect();
        assert!(!editable.is_empty(), "seed {seed}");
        let mut kept = EditableProblem::new(problem.clone(), editable.clone());
        let prepared = Prepared::default();
        let first = Ipm::default().solve_editable(&kept, None, &prepared);
        assert_eq!(first.status, SolveStatus::Solved, "seed {seed}");
        assert_eq!(lineage_of(&prepared), Some(kept.lineage()), "seed {seed}");
        // Edits at the editable entries: the local coefficients scaled and h perturbed.
        let moved = with_local_coefficients_scaled(&problem, 8, 1.5);
        for (w, &k) in editable.iter().enumerate() {
            kept.set_entry(w, moved.g.entries[k].2);
        }
        for v in kept.h_mut() {
            *v *= 1.01;
        }
        assert_eq!(kept.problem().g, moved.g, "seed {seed}");
        let edited = Ipm::default().solve_editable(&kept, None, &prepared);
        let cold = Ipm::default().solve(kept.problem());
        assert_eq!(edited.status, SolveStatus::Solved, "seed {seed}");
        assert_eq!(edited.iterations, cold.iterations, "seed {seed}");
        let rel = relative_difference(&edited, &cold);
        assert!(rel < 1e-12, "seed {seed}: {rel:e}");
        // The rewritten structure is the one built afresh.
        let st = prepared
            .take()
            .and_then(|b| b.downcast::<Structure>().ok())
            .expect("a kept structure");
        let fresh = Structure::new(kept.problem(), true).expect("structure");
        assert_eq!(st.vals, fresh.vals, "seed {seed}");
        let local = |s: &Structure| s.clusters.as_ref().map(|c| c.local_coefficients());
        assert_eq!(local(&st), local(&fresh), "seed {seed}");
        prepared.put(st);
        // A plain problem is compared whole and ends the lineage; another lineage too.
        let plain = Ipm::default().solve_prepared(&problem, None, &prepared);
        assert_eq!(plain.status, SolveStatus::Solved, "seed {seed}");
        assert_eq!(lineage_of(&prepared), None, "seed {seed}");
        let other = EditableProblem::new(problem.clone(), editable.clone());
        Ipm::default().solve_editable(&other, None, &prepared);
        assert_eq!(lineage_of(&prepared), Some(other.lineage()), "seed {seed}");
        // An editable entry on a dense column: the lineage is not followed.
        let dense = (0..problem.g.entries.len())
            .find(|&k| problem.g.entries[k].1 < 8)
            .expect("a dense entry");
        let wide = EditableProblem::new(problem.clone(), vec![dense]);
        Ipm::default().solve_editable(&wide, None, &prepared);
        assert_eq!(lineage_of(&prepared), None, "seed {seed}");
    }
}

/// What the tests read of the clusters.
impl Clusters {
    /// Every cluster's local coefficients `G_S`, concatenated.
    fn local_coefficients(&self) -> Vec<f64> {
        self.list
            .iter()
            .flat_map(|cl| cl.g_s.iter().copied())
            .collect()
    }

    /// Splits every product between two threads, or none.
    fn set_split(&mut self, on: bool) {
        self.split = Split {
            gram: on,
            rows: on,
            products: on,
        };
    }

    /// Number of clusters.
    fn len(&self) -> usize {
        self.list.len()
    }

    /// Each cluster's cut (its vector count where it has none).
    fn cuts(&self) -> Vec<usize> {
        self.list.iter().map(|cl| cl.cut).collect()
    }

    /// Rows of `R`.
    fn dense_rows(&self) -> usize {
        self.dense_rows
    }

    /// Segments of equal support among the rows of `V`, and the gram segments of `R`.
    fn segments(&self) -> (usize, usize) {
        (self.v_support.segments.len(), self.gram.len())
    }
}
