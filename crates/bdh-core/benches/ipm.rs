//! The interior-point back end ([`bdh_core::ipm`]) on the bench bend, beside clarabel:
//! the H SOCP (13) and the Lψ LP (28) alone (the LP also by the simplex of
//! [`bdh_core::piecewise_linear`], cold and warm), whole H and Lψ projections from a cold
//! discretization, and *drag updates*: a projection on the discretization the previous one left
//! (its added samples, margin and active samples, see `spaces::working_set`) of the bend moved
//! from 330° to 331° — the editor's per-drag path, reference evaluation to certified mesh, with
//! its interactive tolerances (`Ipm::interactive`, 1e-7; the Lν drag after drags is printed
//! once with the default 1e-8 as well). At (cage 50, |A| 300) and (cage 150, |A| 1000) on 10k
//! triangles. Lν's first drag after a projection is sampled at the small size and printed once
//! at both; its drag after drags (330° -> 331° -> 332° -> 333°, then 334° sampled) is sampled
//! at both, and so is an update of the long drag that follows (back and forth between 334°
//! and 344°, each update from the last). The scaling of each stage of an H drag with |A| (300, 1000, 3000) and with the mesh
//! (2.5k, 10k, 40k triangles) is printed once, not sampled.

use std::hint::black_box;

use bdh_core::conic::{Clarabel, ConicProblem, ConicSolver};
use bdh_core::harmonic_map::HarmonicMap;
use bdh_core::ipm::Ipm;
use bdh_core::spaces::{
    self, Discretization, Projection, ReferenceSamples, Space, WarmStart, h, l_psi,
};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

#[path = "bend.rs"]
mod bend;
use bend::{BOUNDS, bent_map, setup, setup_with};

/// The bench bend at `degrees` instead of 330° (same cage, same ψ).
fn bent(g: &HarmonicMap, degrees: f64) -> HarmonicMap {
    bent_map(&g.cage, degrees)
}

/// A discretization with what the last projection on it left for the next (a drag's state, as
/// the editor's worker keeps it).
type Dragged = (Discretization, WarmStart);

/// A discretization with nothing carried: the next projection is one from nothing.
fn fresh(disc: &Discretization) -> Dragged {
    (disc.clone(), WarmStart::default())
}

/// A projection with the default tolerances (1e-8).
fn project(space: Space, d: &mut Dragged, g: &HarmonicMap) -> Projection {
    project_with(space, d, g, &Ipm::default())
}

/// A drag's update as the editor's worker makes it: the interactive tolerances
/// ([`Ipm::interactive`]), and the certificate at the samples without the boundary proof (the
/// projection a drag ends on proves).
fn drag(space: Space, d: &mut Dragged, g: &HarmonicMap) -> Projection {
    d.0.settings.prove = false;
    project_with(space, d, g, &Ipm::default().interactive())
}

fn project_with(space: Space, d: &mut Dragged, g: &HarmonicMap, ipm: &Ipm) -> Projection {
    spaces::project_warm(space, &mut d.0, &mut d.1, g, &[], &BOUNDS, ipm)
        .expect("a space that projects")
}

fn describe(p: &Projection, ms: f64) -> String {
    let t = &p.timings;
    format!(
        "{ms:.0} ms: reference {:.1}, solve {:.1} ({} solves, {} iterations: {:?}), integrate \
         {:.1}, certificate {:.1}, argument {:.1}; {} rounds, {:?}, bounds hold {:?}",
        t.reference,
        t.solve,
        p.solves.len(),
        p.iterations(),
        p.solves
            .iter()
            .map(|s| (s.name, s.iterations, s.ms.round() as u32, s.backend))
            .collect::<Vec<_>>(),
        t.integrate,
        t.certificate,
        p.diagnostics.argument_ms.unwrap_or(0.0),
        p.resampling_rounds,
        p.status,
        p.result.as_ref().map(|r| r.certificate.bounds_hold)
    )
}

/// The discretization a projection of the bend leaves behind, warm for the next drag (as the
/// editor leaves it: with the interactive tolerances).
fn warmed(space: Space, disc: &Discretization, g: &HarmonicMap) -> Dragged {
    let mut d = fresh(disc);
    drag(space, &mut d, g);
    d
}

/// Iterations and milliseconds per iteration of one solve.
fn per_iteration(solver: &dyn ConicSolver, problem: &ConicProblem) -> String {
    let sol = solver.solve(problem);
    format!(
        "{:?} in {} iterations, {:.2} ms/iteration, objective {:.9e}",
        sol.status,
        sol.iterations,
        sol.seconds * 1e3 / sol.iterations.max(1) as f64,
        sol.objective
    )
}

type Group<'a> = criterion::BenchmarkGroup<'a, criterion::measurement::WallTime>;

fn ipm(c: &mut Criterion) {
    let mut group = c.benchmark_group("ipm");
    group.sample_size(10);
    for (cage, samples) in [(50, 300), (150, 1000)] {
        let (disc, g) = setup(cage, samples);
        cold_solves(&mut group, &disc, &g, (cage, samples));
        space_drags(&mut group, &disc, &g, (cage, samples));
        lnu_drags(&mut group, &disc, &g, (cage, samples));
    }
    group.finish();
    scaling();
}

/// H's SOCP and Lψ's LP (28) from cold by the IPM (clarabel's time per iteration printed), and
/// the LP by the simplex from cold and from the last optimum.
fn cold_solves(
    group: &mut Group,
    disc: &Discretization,
    g: &HarmonicMap,
    (cage, samples): (usize, usize),
) {
    let refs = ReferenceSamples::new(disc, g);
    let socp = h::socp_problem(disc, &refs, &BOUNDS);
    let theta: Vec<f64> = refs.gz_a.iter().map(|z| z.arg()).collect();
    let ln: Vec<f64> = refs.gz_a.iter().map(|z| z.norm().ln()).collect();
    let lp = l_psi::log_lp(disc, &ln, &theta, &BOUNDS);
    for (name, problem) in [("h_socp", &socp), ("lpsi_lp", &lp)] {
        eprintln!(
            "{name} cage {cage} |A| {samples}: ipm {}; clarabel {}",
            per_iteration(&Ipm::default(), problem),
            per_iteration(&Clarabel::default(), problem)
        );
        group.bench_function(format!("{name}_cage{cage}_a{samples}"), |b| {
            b.iter(|| Ipm::default().solve(black_box(problem)))
        });
    }
    // The LP (28) by the simplex of `piecewise_linear`: from cold, and from the 330° optimum
    // for the data of 331° (a drag). The penalty is the first one Lψ tries.
    let pl = l_psi::log_lp_piecewise(disc, &ln, &theta, &BOUNDS, 1e3);
    let zero = nalgebra::DVector::zeros(pl.g.ncols());
    let cold = pl
        .minimise(None, &zero, 100_000)
        .expect("the simplex solves (28)");
    let moved_refs = ReferenceSamples::new(disc, &bent(g, 331.0));
    let moved_theta: Vec<f64> = moved_refs.gz_a.iter().map(|z| z.arg()).collect();
    let moved_ln: Vec<f64> = moved_refs.gz_a.iter().map(|z| z.norm().ln()).collect();
    let moved_pl = l_psi::log_lp_piecewise(disc, &moved_ln, &moved_theta, &BOUNDS, 1e3);
    let warm = moved_pl
        .minimise(Some(&cold.vertex), &zero, 100_000)
        .expect("the simplex solves (28)");
    eprintln!(
        "lpsi_lp simplex cage {cage} |A| {samples}: cold {} pivots, drag {} pivots",
        cold.pivots, warm.pivots
    );
    group.bench_function(format!("lpsi_lp_simplex_cold_cage{cage}_a{samples}"), |b| {
        b.iter(|| pl.minimise(None, black_box(&zero), 100_000))
    });
    group.bench_function(format!("lpsi_lp_simplex_drag_cage{cage}_a{samples}"), |b| {
        b.iter(|| moved_pl.minimise(Some(&cold.vertex), black_box(&zero), 100_000))
    });
}

/// H and Lψ: the projection from nothing and a drag (330° -> 331°) on the discretization the
/// projection left.
fn space_drags(
    group: &mut Group,
    disc: &Discretization,
    g: &HarmonicMap,
    (cage, samples): (usize, usize),
) {
    for space in [Space::H, Space::Lpsi] {
        let name = space.name();
        let p = project(space, &mut fresh(disc), g);
        eprintln!(
            "{name} projection cage {cage} |A| {samples}: {:?}, {} rounds, {:?}, solves {:?}",
            p.status,
            p.resampling_rounds,
            p.timings,
            p.solves
                .iter()
                .map(|s| (s.name, s.iterations, s.ms as u32, s.backend))
                .collect::<Vec<_>>()
        );
        group.bench_function(format!("{name}_projection_cage{cage}_a{samples}"), |b| {
            b.iter_batched(
                || fresh(disc),
                |mut d| project(space, &mut d, g),
                BatchSize::LargeInput,
            )
        });
        // A drag: 330° -> 331° on the discretization the 330° projection left.
        let warm = warmed(space, disc, g);
        let moved = bent(g, 331.0);
        let start = std::time::Instant::now();
        let p = drag(space, &mut warm.clone(), &moved);
        eprintln!(
            "{name} drag cage {cage} |A| {samples} (now {}): {}",
            warm.0.a.len(),
            describe(&p, start.elapsed().as_secs_f64() * 1e3)
        );
        group.bench_function(format!("{name}_drag_cage{cage}_a{samples}"), |b| {
            b.iter_batched(
                || warm.clone(),
                |mut d| drag(space, &mut d, &moved),
                BatchSize::LargeInput,
            )
        });
    }
}

/// Lν's drags: the first after a projection, a drag after drags, and a long drag.
fn lnu_drags(
    group: &mut Group,
    disc: &Discretization,
    g: &HarmonicMap,
    (cage, samples): (usize, usize),
) {
    // Lν: the first drag after a projection (whose solves were on the exponential cones,
    // through the IPM's nonsymmetric scaling), printed at both sizes, sampled at the small
    // one.
    let warm = warmed(Space::Lnu, disc, g);
    let moved = bent(g, 331.0);
    let start = std::time::Instant::now();
    let p = drag(Space::Lnu, &mut warm.clone(), &moved);
    eprintln!(
        "lnu drag cage {cage} |A| {samples}: {}",
        describe(&p, start.elapsed().as_secs_f64() * 1e3)
    );
    if cage == 50 {
        group.bench_function(format!("lnu_drag_cage{cage}_a{samples}"), |b| {
            b.iter_batched(
                || warm.clone(),
                |mut d| drag(Space::Lnu, &mut d, &moved),
                BatchSize::LargeInput,
            )
        });
    }
    // A drag after drags (the editor's steady state: every update of a drag starts from
    // the last one's discretization): 330° -> 331° -> 332° -> 333°, and 333° -> 334°
    // sampled. The first drag after a projection restarts its chord problem from the point
    // the projection left (a projection that ends on the exponential cones solves the
    // chord problem once more for it, `l_nu::leave_chord_restart`); later ones restart from
    // the last one's point.
    let mut steady = warm.clone();
    for degrees in [331.0, 332.0, 333.0] {
        drag(Space::Lnu, &mut steady, &bent(g, degrees));
    }
    let next = bent(g, 334.0);
    let start = std::time::Instant::now();
    let p = drag(Space::Lnu, &mut steady.clone(), &next);
    eprintln!(
        "lnu drag after drags cage {cage} |A| {samples}: {}",
        describe(&p, start.elapsed().as_secs_f64() * 1e3)
    );
    // The same drag with the default tolerances (1e-8), for comparison.
    let start = std::time::Instant::now();
    let p = project(Space::Lnu, &mut steady.clone(), &next);
    eprintln!(
        "lnu drag after drags cage {cage} |A| {samples}, tolerances 1e-8: {}",
        describe(&p, start.elapsed().as_secs_f64() * 1e3)
    );
    group.bench_function(format!("lnu_drag_after_drag_cage{cage}_a{samples}"), |b| {
        b.iter_batched(
            || steady.clone(),
            |mut d| drag(Space::Lnu, &mut d, &next),
            BatchSize::LargeInput,
        )
    });
    // A long drag from there: back and forth between 334° and 344° in 1° steps, each update
    // from the last one's discretization, as the editor's worker goes on (a single update's
    // iterations vary, 6 to 19 on these drags, with the path its restart points took, and
    // where the working set grows the chord problem is analysed anew: the long drag
    // averages both). Printed once for its first 20 updates, then sampled as it goes on.
    let back_and_forth: Vec<HarmonicMap> = (334..344)
        .chain((335..=344).rev())
        .map(|d| bent(g, d as f64))
        .collect();
    let mut d = steady.clone();
    let (start, mut iterations) = (std::time::Instant::now(), Vec::new());
    for moved in &back_and_forth {
        iterations.push(drag(Space::Lnu, &mut d, moved).iterations());
    }
    eprintln!(
        "lnu long drag cage {cage} |A| {samples}: {:.0} ms an update, iterations {iterations:?}",
        start.elapsed().as_secs_f64() * 1e3 / back_and_forth.len() as f64
    );
    let mut k = 0;
    group.bench_function(format!("lnu_long_drag_cage{cage}_a{samples}"), |b| {
        b.iter(|| {
            k += 1;
            drag(
                Space::Lnu,
                &mut d,
                &back_and_forth[k % back_and_forth.len()],
            )
        })
    });
}

/// Scaling of the stages of an H drag with |A| and the triangle count (one run each, after a
/// warming projection).
fn scaling() {
    for (samples, triangles) in [
        (300, 10_000),
        (1000, 10_000),
        (3000, 10_000),
        (300, 2_500),
        (300, 40_000),
    ] {
        let (disc, g) = setup_with(50, samples, triangles);
        let warm = warmed(Space::H, &disc, &g);
        let start = std::time::Instant::now();
        let p = drag(Space::H, &mut warm.clone(), &bent(&g, 331.0));
        eprintln!(
            "scaling h drag cage 50 |A| {samples} (now {}) triangles {}: {}",
            warm.0.a.len(),
            disc.mesh.triangles().len(),
            describe(&p, start.elapsed().as_secs_f64() * 1e3)
        );
    }
}

criterion_group!(benches, ipm);
criterion_main!(benches);
