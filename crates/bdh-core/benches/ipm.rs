//! The interior-point back end ([`bdh_core::ipm`]) on the bench bend, beside clarabel:
//! the H SOCP (13) and the Lψ LP (28) alone, and whole H and Lψ projections (reference
//! evaluation to certified mesh), at (cage 50, |A| 300) and (cage 150, |A| 1000) on 10k
//! triangles. The scaling of each stage with |A| (300, 1000, 3000) and with the mesh (2.5k, 10k,
//! 40k triangles) is printed once per size, not sampled.

use std::hint::black_box;

use bdh_core::conic::{Clarabel, ConicProblem, ConicSolver};
use bdh_core::ipm::Ipm;
use bdh_core::spaces::{ReferenceSamples, h, l_psi};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

#[path = "bend.rs"]
mod bend;
use bend::{BOUNDS, setup, setup_with};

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

fn ipm(c: &mut Criterion) {
    let mut group = c.benchmark_group("ipm");
    group.sample_size(10);
    for (cage, samples) in [(50, 300), (150, 1000)] {
        let (disc, g) = setup(cage, samples);
        let refs = ReferenceSamples::new(&disc, &g);
        let socp = h::socp_problem(&disc, &refs, &BOUNDS);
        let theta: Vec<f64> = refs.gz_a.iter().map(|z| z.arg()).collect();
        let ln: Vec<f64> = refs.gz_a.iter().map(|z| z.norm().ln()).collect();
        let lp = l_psi::log_lp(&disc, &ln, &theta, &BOUNDS);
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
        for space in ["h", "lpsi"] {
            let run = |d: &mut bdh_core::spaces::Discretization| match space {
                "h" => h::project(d, &g, &BOUNDS, &Ipm::default()),
                _ => l_psi::project(d, &g, &[], &BOUNDS, &Ipm::default()),
            };
            let p = run(&mut disc.clone());
            eprintln!(
                "{space} projection cage {cage} |A| {samples}: {:?}, {} rounds, {:?}, solves {:?}",
                p.status,
                p.resampling_rounds,
                p.timings,
                p.solves
                    .iter()
                    .map(|s| (s.name, s.iterations, s.ms as u32, s.backend))
                    .collect::<Vec<_>>()
            );
            group.bench_function(format!("{space}_projection_cage{cage}_a{samples}"), |b| {
                b.iter_batched(|| disc.clone(), |mut d| run(&mut d), BatchSize::LargeInput)
            });
        }
    }
    group.finish();
    // Scaling of the stages of an H projection (one run each).
    for (samples, triangles) in [
        (300, 10_000),
        (1000, 10_000),
        (3000, 10_000),
        (300, 2_500),
        (300, 40_000),
    ] {
        let (mut disc, g) = setup_with(50, samples, triangles);
        let t = std::time::Instant::now();
        let p = h::project(&mut disc, &g, &BOUNDS, &Ipm::default());
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let tm = &p.timings;
        eprintln!(
            "scaling h cage 50 |A| {samples} triangles {}: {ms:.0} ms total, reference {:.0}, \
             solve {:.0} ({} solves, {} iterations), integrate {:.0}, certificate {:.0}, \
             {} rounds, {:?}",
            disc.mesh.triangles().len(),
            tm.reference,
            tm.solve,
            p.solves.len(),
            p.iterations(),
            tm.integrate,
            tm.certificate,
            p.resampling_rounds,
            p.status
        );
    }
}

criterion_group!(benches, ipm);
criterion_main!(benches);
