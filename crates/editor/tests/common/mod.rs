//! The editor harness shared by the kittest tests and the latency example: the app at
//! 1280 × 800 on the wgpu renderer, and stepping until a result is on screen.
#![allow(dead_code)] // each user takes a different subset

use std::time::{Duration, Instant};

use editor::EditorApp;
use egui_kittest::Harness;

pub fn harness() -> Harness<'static, EditorApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| EditorApp::new(cc, None));
    h.state_mut().ui_state_mut().show_timings = false;
    settle(&mut h);
    h
}

/// Steps frames until the newest request's result (or an error) is on screen.
pub fn settle(h: &mut Harness<'static, EditorApp>) {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        h.step();
        let s = h.state();
        let done = s.solution().is_some_and(|x| x.generation == s.generation()) && !s.has_pending();
        if done {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "no result in time; error: {:?}",
            s.error()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    h.step();
    h.step();
}
