//! Benches of the projections on a bar with a hard bend, at (cage 50, |A| 300) and
//! (cage 150, |A| 1000), 10k triangles: H (Algorithm 1: the SOCP (13) alone and the whole
//! projection from reference evaluation to certified mesh, with resampling rounds), Lψ
//! (Algorithm 3) and Lν (Algorithm 2) the same way, and argument extraction on the 10k mesh.
//! Lν at the large size takes tens of seconds per solve with clarabel; it is timed once and
//! printed rather than sampled.

use std::hint::black_box;

use bdh_core::argument;
use bdh_core::conic::{Clarabel, ConicSolver};
use bdh_core::harmonic_map::HarmonicMap;
use bdh_core::reference::ReferenceMap;
use bdh_core::spaces::{Discretization, ReferenceSamples, WarmStart, h, l_nu, l_psi};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

#[path = "bend.rs"]
mod bend;
use bend::{BOUNDS, setup};

fn h_projection(c: &mut Criterion) {
    let mut group = c.benchmark_group("h");
    group.sample_size(10);
    for (cage, samples) in [(50, 300), (150, 1000)] {
        let (disc, g) = setup(cage, samples);
        let refs = ReferenceSamples::new(&disc, &g);
        let problem = h::socp_problem(&disc, &refs, &BOUNDS);
        let sol = Clarabel::default().solve(&problem);
        let mut d = disc.clone();
        let p = h::project(
            &mut d,
            &mut WarmStart::default(),
            &g,
            &BOUNDS,
            &Clarabel::default(),
        );
        eprintln!(
            "h cage {cage} |A| {samples}: socp {} iterations {:.1} ms; projection {:?}, {} rounds, {:?}, solves {:?}",
            sol.iterations,
            sol.seconds * 1e3,
            p.status,
            p.resampling_rounds,
            p.timings,
            p.solves
                .iter()
                .map(|s| (s.name, s.iterations, s.ms as u32))
                .collect::<Vec<_>>()
        );
        group.bench_function(format!("socp_cage{cage}_a{samples}"), |b| {
            b.iter(|| Clarabel::default().solve(black_box(&problem)))
        });
        group.bench_function(format!("projection_cage{cage}_a{samples}"), |b| {
            b.iter_batched(
                || disc.clone(),
                |mut d| {
                    h::project(
                        &mut d,
                        &mut WarmStart::default(),
                        &g,
                        &BOUNDS,
                        &Clarabel::default(),
                    )
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

fn log_spaces(c: &mut Criterion) {
    let mut group = c.benchmark_group("log");
    group.sample_size(10);
    for (cage, samples) in [(50, 300), (150, 1000)] {
        let (disc, g) = setup(cage, samples);
        let refs = ReferenceSamples::new(&disc, &g);
        let theta: Vec<f64> = refs.gz_a.iter().map(|z| z.arg()).collect();
        let lp = l_psi::log_lp(&disc, &l_psi_ln(&refs), &theta, &BOUNDS);
        let lnu = l_nu::problem(&disc, &refs, &theta, &BOUNDS);
        for (name, prob) in [("lpsi_lp", &lp), ("lnu_socp", &lnu)] {
            let sol = Clarabel::default().solve(prob);
            eprintln!(
                "{name} cage {cage} |A| {samples}: {:?} in {} iterations, {:.1} ms",
                sol.status,
                sol.iterations,
                sol.seconds * 1e3
            );
        }
        for (space, run) in [
            (
                "lpsi",
                (|d: &mut Discretization, g: &HarmonicMap| {
                    l_psi::project(
                        d,
                        &mut WarmStart::default(),
                        g,
                        &[],
                        &BOUNDS,
                        &Clarabel::default(),
                    )
                }) as fn(&mut Discretization, &HarmonicMap) -> _,
            ),
            ("lnu", |d: &mut Discretization, g: &HarmonicMap| {
                l_nu::project(
                    d,
                    &mut WarmStart::default(),
                    g,
                    &BOUNDS,
                    &Clarabel::default(),
                )
            }),
        ] {
            let mut d = disc.clone();
            let p = run(&mut d, &g);
            eprintln!(
                "{space} cage {cage} |A| {samples}: {:?}, {} rounds, {:?}, solves {:?}",
                p.status,
                p.resampling_rounds,
                p.timings,
                p.solves
                    .iter()
                    .map(|s| (s.name, s.iterations, s.ms as u32))
                    .collect::<Vec<_>>()
            );
            if space == "lnu" && cage == 150 {
                continue;
            }
            group.bench_function(format!("{space}_projection_cage{cage}_a{samples}"), |b| {
                b.iter_batched(
                    || disc.clone(),
                    |mut d| run(&mut d, &g),
                    BatchSize::LargeInput,
                )
            });
        }
        group.bench_function(format!("lpsi_lp_cage{cage}_a{samples}"), |b| {
            b.iter(|| Clarabel::default().solve(black_box(&lp)))
        });
        if cage == 50 {
            group.bench_function(format!("lnu_socp_cage{cage}_a{samples}"), |b| {
                b.iter(|| Clarabel::default().solve(black_box(&lnu)))
            });
        }
    }
    let (disc, g) = setup(50, 300);
    let gamma = g.holomorphic_gz().expect("harmonic");
    let (zeros, integrated) = argument::find_zeros(&gamma, &disc.mesh);
    eprintln!(
        "argument extraction on {} triangles: {} zeros, {} triangles through the argument principle",
        disc.mesh.triangles().len(),
        zeros.len(),
        integrated
    );
    group.bench_function("argument_zeros_10k", |b| {
        b.iter(|| argument::find_zeros(&gamma, black_box(&disc.mesh)))
    });
    group.finish();
}

fn l_psi_ln(refs: &ReferenceSamples) -> Vec<f64> {
    refs.gz_a.iter().map(|z| z.norm().ln()).collect()
}

criterion_group!(benches, h_projection, log_spaces);
criterion_main!(benches);
