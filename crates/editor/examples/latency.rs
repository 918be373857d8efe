//! Editor latencies, measured (not a test: no timing is asserted anywhere). Run with
//! `cargo run --release -p editor --example latency`: UI frame times while the worker solves,
//! the time from an edit to its result on screen at cage 150 / |A| 1000 and cage 50 / |A| 300
//! in each space, and the time from a space toggle and a bounds change to the result (a
//! projection from nothing) at the default scene and at cage 150 / |A| 1000.

use std::time::{Duration, Instant};

use editor::EditorApp;
use editor::state::Action;
use egui_kittest::Harness;

#[path = "../tests/common/mod.rs"]
mod common;
use common::{harness, settle};

fn main() {
    measure_frames_and_latency();
    measure_space_toggle_and_bounds_change();
}

/// The document on an offset cage of `cage` vertices with |A| `samples` and 10k triangles, its
/// reference the cage bent by 250° along the bar.
fn bend_at(doc: &mut editor::document::Document, cage: usize, samples: usize) {
    use bdh_core::scene::{CageSpec, ReferenceSpec, SamplesSpec};
    doc.scene.cage = Some(CageSpec {
        offset: Some(0.001),
        min_vertices: Some(cage),
        points: None,
    });
    doc.scene.samples = Some(SamplesSpec { boundary: samples });
    doc.scene.mesh = Some(bdh_core::scene::MeshSpec { triangles: 10_000 });
    doc.scene.reference = ReferenceSpec::Cage { targets: vec![] };
    let cage_vertices = {
        let poly = doc.polygon().unwrap();
        doc.scene.cage(&poly).unwrap().vertices().to_vec()
    };
    let targets = cage_vertices
        .iter()
        .map(|&z| {
            let w = bdh_core::examples::bend(z, 250.0);
            [w.re, w.im]
        })
        .collect();
    doc.scene.reference = ReferenceSpec::Cage { targets };
}

/// UI frame times while the worker solves, and the time from an edit to its result on screen,
/// at cage 150 / |A| 1000 and cage 50 / |A| 300, in each space.
fn measure_frames_and_latency() {
    use bdh_core::spaces::Space;
    let cases = [Space::H, Space::Lpsi, Space::Lnu]
        .into_iter()
        .flat_map(|space| [(space, 150usize, 1000usize), (space, 50, 300)]);
    for (space, cage, samples) in cases {
        let mut h = harness();
        let mut doc = h.state().doc().clone();
        bend_at(&mut doc, cage, samples);
        // Bounds the bent reference breaks (σ_f reaches 0.47 and Σ_f 1.6 along the bend), so
        // every drag goes through the solver.
        doc.scene.bounds = bdh_core::scene::BoundsSpec {
            sigma_min: 0.7,
            sigma_max: 1.3,
            k: 0.2,
        };
        doc.scene.space = space;
        h.state_mut()
            .act(Action::Edit(editor::command::Command::Load(Box::new(doc))));
        settle(&mut h);
        // Now nudge one cage target, six times in a row during one drag (the updates carry what
        // the last one left, as a drag on the canvas does), and time the frames until each
        // result arrives.
        let mut latencies = Vec::new();
        let mut worst: f64 = 0.0;
        let mut frames = 0;
        h.state_mut().ui_state_mut().dragging = Some(editor::state::Drag::Cage(3));
        for step in 0..6 {
            let t0 = Instant::now();
            let target = h.state().doc().cage_targets().unwrap()[3];
            h.state_mut()
                .act(Action::Edit(editor::command::Command::MoveCageTarget {
                    index: 3,
                    target: [target[0] + 0.02, target[1]],
                }));
            loop {
                let t = Instant::now();
                h.step();
                worst = worst.max(t.elapsed().as_secs_f64() * 1e3);
                frames += 1;
                let s = h.state();
                if s.solution().is_some_and(|x| x.generation == s.generation()) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            latencies.push(t0.elapsed().as_secs_f64() * 1e3);
            let s = h.state().solution().unwrap();
            eprintln!(
                "{space:?} cage {cage} |A| {samples} step {step}: drag-to-screen {:.0} ms; {} ; \
                 {} solver iterations; {}",
                latencies[step], s.timings, s.iterations, s.certificate
            );
        }
        h.state_mut().ui_state_mut().dragging = None;
        h.state_mut().act(Action::EndDrag { moved: true });
        settle(&mut h);
        let mut sorted = latencies[1..].to_vec();
        sorted.sort_by(f64::total_cmp);
        eprintln!(
            "{space:?} cage {cage} |A| {samples}: drag-to-screen first {:.0} ms, then median \
             {:.0} ms (max {:.0}) over {frames} frames, worst frame {worst:.1} ms",
            latencies[0],
            sorted[sorted.len() / 2],
            sorted[sorted.len() - 1]
        );
    }
}

/// Pushes `command` and steps frames until its result is on screen: the milliseconds from
/// the edit to the result, and the worst frame meanwhile.
fn time_to_result(
    h: &mut Harness<'static, EditorApp>,
    command: editor::command::Command,
) -> (f64, f64) {
    let t0 = Instant::now();
    h.state_mut().act(Action::Edit(command));
    let mut worst: f64 = 0.0;
    loop {
        let t = Instant::now();
        h.step();
        worst = worst.max(t.elapsed().as_secs_f64() * 1e3);
        let s = h.state();
        if !s.has_pending() && s.solution().is_some_and(|x| x.generation == s.generation()) {
            return (t0.elapsed().as_secs_f64() * 1e3, worst);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The time from a space toggle and from a bounds change to the result on screen (a projection
/// from nothing), at the editor's default scene and at cage 150 / |A| 1000, with the worst UI
/// frame meanwhile.
fn measure_space_toggle_and_bounds_change() {
    use bdh_core::spaces::Space;
    use editor::command::Command;
    for large in [false, true] {
        let mut h = harness();
        if large {
            let mut doc = h.state().doc().clone();
            bend_at(&mut doc, 150, 1000);
            h.state_mut()
                .act(Action::Edit(Command::Load(Box::new(doc))));
            settle(&mut h);
        }
        let label = if large {
            "cage 150 |A| 1000"
        } else {
            "default scene"
        };
        for space in [Space::Lpsi, Space::Lnu, Space::H] {
            let (ms, worst) = time_to_result(&mut h, Command::SetSpace(space));
            let s = h.state().solution().unwrap();
            eprintln!(
                "{label}: toggle to {space:?} {ms:.0} ms (worst frame {worst:.1} ms); {}; {} iterations",
                s.timings, s.iterations
            );
            let b = h.state().doc().scene.bounds;
            let (ms, worst) = time_to_result(
                &mut h,
                Command::SetBounds {
                    sigma_min: b.sigma_min * 1.2,
                    sigma_max: b.sigma_max,
                    k: b.k,
                },
            );
            let s = h.state().solution().unwrap();
            eprintln!(
                "{label}: {space:?} σ {:.3} -> {:.3}: {ms:.0} ms (worst frame {worst:.1} ms); {}; {} iterations",
                b.sigma_min,
                b.sigma_min * 1.2,
                s.timings,
                s.iterations
            );
        }
    }
}
