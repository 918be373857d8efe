//! Menu bar, side panel (reference and space, bounds, samples, display), status bar, histogram.

use bdh_core::baselines::Method;
use bdh_core::scene::{TextureSpec, UvSpec};
use bdh_core::spaces::Space;

use crate::command::Command;
use crate::document::Document;
use crate::render::{Colormap, colormap};
use crate::state::{Action, EditorState, Mode, Quantity, UiState};

/// File and Edit menus.
pub fn menu_bar(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| {
            if ui.button("Open scene or shape…").clicked() {
                if let Some(p) = rfd::FileDialog::new()
                    .add_filter("scene or shape", &["json", "obj", "svg"])
                    .pick_file()
                {
                    actions.push(Action::Open(p));
                }
                ui.close();
            }
            if ui.button("Built-in bar").clicked() {
                actions.push(Action::Edit(Command::Load(Box::new(Document::built_in()))));
                ui.close();
            }
            if ui.button("Save scene…").clicked() {
                if let Some(p) = rfd::FileDialog::new()
                    .add_filter("scene", &["json"])
                    .save_file()
                {
                    actions.push(Action::Save(p));
                }
                ui.close();
            }
            if ui.button("Export deformed mesh (OBJ)…").clicked() {
                if let Some(p) = rfd::FileDialog::new()
                    .add_filter("OBJ", &["obj"])
                    .save_file()
                {
                    actions.push(Action::ExportObj(p));
                }
                ui.close();
            }
            if ui.button("Export PNG…").clicked() {
                if let Some(p) = rfd::FileDialog::new()
                    .add_filter("PNG", &["png"])
                    .save_file()
                {
                    actions.push(Action::ExportPng(p));
                }
                ui.close();
            }
        });
        ui.menu_button("Edit", |ui| {
            if ui
                .add_enabled(state.history.can_undo(), egui::Button::new("Undo (Ctrl+Z)"))
                .clicked()
            {
                actions.push(Action::Undo);
                ui.close();
            }
            if ui
                .add_enabled(
                    state.history.can_redo(),
                    egui::Button::new("Redo (Ctrl+Shift+Z)"),
                )
                .clicked()
            {
                actions.push(Action::Redo);
                ui.close();
            }
            if ui.button("Reset to identity").clicked() {
                actions.push(Action::Edit(Command::Reset));
                ui.close();
            }
            if ui.button("Fit to view (F)").clicked() {
                local.view.fit_pending = true;
                ui.close();
            }
        });
        ui.label(egui::RichText::new(&state.doc.scene.name).strong());
    });
}

fn space_name(s: Space) -> &'static str {
    match s {
        Space::None => "None (reference)",
        Space::H => "H",
        Space::Lnu => "Lν",
        Space::Lpsi => "Lψ",
    }
}

/// The controls: handles and reference, space, bounds, discretization, display, histogram.
pub fn side_panel(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    handles_section(state, local, actions, ui);
    ui.separator();
    space_section(state, local, actions, ui);
    ui.separator();
    bounds_section(state, local, actions, ui);
    ui.separator();
    discretization_section(state, local, actions, ui);
    ui.separator();
    display_section(state, local, actions, ui);
    ui.separator();
    ui.heading("Histogram");
    histogram(state, local, ui);
}

/// What the canvas drags, and the reference map.
fn handles_section(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    ui.heading("Handles");
    ui.horizontal(|ui| {
        ui.radio_value(&mut local.mode, Mode::Cage, "cage");
        ui.radio_value(&mut local.mode, Mode::Points, "points");
    });
    ui.label(match local.mode {
        Mode::Cage => "Drag cage vertices: the reference is the Cauchy cage deformation, or harmonic coordinates when chosen below.",
        Mode::Points => "Click the shape to add a constraint, drag its target, right-click to remove. With the point-to-point, ARAP or harmonic ARAP reference every space follows them; Lψ also imposes them (softly).",
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("reference");
        let current = crate::command::ReferenceKind::of(&state.doc.scene.reference);
        for (kind, name) in [
            (crate::command::ReferenceKind::Cage, "cage deformation"),
            (
                crate::command::ReferenceKind::HarmonicCoordinates,
                "harmonic coordinates",
            ),
            (crate::command::ReferenceKind::P2p, "point-to-point"),
            (crate::command::ReferenceKind::Arap, "ARAP"),
            (crate::command::ReferenceKind::HarArap, "harmonic ARAP"),
        ] {
            if ui.selectable_label(current == Some(kind), name).clicked() && current != Some(kind) {
                actions.push(Action::Edit(Command::SetReference(kind)));
            }
        }
    });
}

/// The projection space.
fn space_section(
    state: &EditorState,
    local: &UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    ui.heading("Space");
    let current = state.doc.scene.space;
    let shown = local.method.is_none().then_some(current);
    ui.horizontal_wrapped(|ui| {
        for s in [Space::None, Space::H, Space::Lnu, Space::Lpsi] {
            if ui
                .selectable_label(shown == Some(s), space_name(s))
                .clicked()
            {
                if local.method.is_some() {
                    actions.push(Action::SetMethod(None));
                }
                if current != s {
                    actions.push(Action::Edit(Command::SetSpace(s)));
                }
            }
        }
    });
    ui.label(
        egui::RichText::new("baselines: iterative, no guarantee of the bounds or injectivity")
            .weak(),
    );
    ui.horizontal_wrapped(|ui| {
        for m in [
            Method::Chen15,
            Method::Lipman12,
            Method::Aigerman13,
            Method::Kovalsky15,
        ] {
            let chosen = local.method == Some(m);
            if ui
                .selectable_label(chosen, m.name())
                .on_hover_text(method_help(m))
                .clicked()
                && !chosen
            {
                actions.push(Action::SetMethod(Some(m)));
            }
        }
    });
}

fn method_help(m: Method) -> &'static str {
    match m {
        Method::Chen15 => {
            "Chen & Weber 2015: harmonic, convexified constraints at the boundary samples around frames from the identity, 25 iterations; solved when a drag ends"
        }
        Method::Lipman12 => {
            "Lipman 2012: convexified constraints per triangle around frames from the identity, 25 iterations; solved when a drag ends"
        }
        Method::Aigerman13 => {
            "Aigerman & Lipman 2013: convex programs around the current Jacobians from the reference's, until they settle (300 at most); solved when a drag ends"
        }
        Method::Kovalsky15 => {
            "Kovalsky et al. 2015: alternating projection onto the bounded-distortion Jacobians, 300 iterations at most; solved when a drag ends"
        }
    }
}

/// The bounds, by sliders and by text fields (submitted with Enter).
fn bounds_section(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    ui.heading("Bounds");
    let b = state.doc.scene.bounds;
    let (mut sigma, mut big, mut k) = (b.sigma_min, b.sigma_max, b.k);
    let mut changed = false;
    changed |= ui
        .add(clamped(egui::Slider::new(&mut sigma, 0.01..=1.0).text("σ")))
        .changed();
    changed |= ui
        .add(clamped(egui::Slider::new(&mut big, 1.0..=10.0).text("Σ")))
        .changed();
    changed |= ui
        .add(clamped(egui::Slider::new(&mut k, 0.0..=0.99).text("k")))
        .changed();
    if changed {
        actions.push(Action::Edit(Command::SetBounds {
            sigma_min: sigma,
            sigma_max: big.max(sigma),
            k,
        }));
    }
    let names = ["sigma min", "sigma max", "k bound"];
    let mut submit = false;
    egui::Grid::new("bound fields").show(ui, |ui| {
        for (i, name) in names.iter().enumerate() {
            let label = ui.label(*name);
            let r = ui
                .add(egui::TextEdit::singleline(&mut local.bound_text[i]).desired_width(80.0))
                .labelled_by(label.id);
            submit |= r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            ui.end_row();
        }
    });
    if submit {
        let parsed: Vec<Option<f64>> = local
            .bound_text
            .iter()
            .map(|t| t.trim().parse().ok())
            .collect();
        actions.push(match parsed[..] {
            [Some(sigma_min), Some(sigma_max), Some(k)] => Action::Edit(Command::SetBounds {
                sigma_min,
                sigma_max,
                k,
            }),
            _ => Action::Error("bounds: each field needs a number".into()),
        });
    }
}

/// |A|, the triangle count, and whether to solve while dragging.
fn discretization_section(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    ui.heading("Discretization");
    let samples = state
        .doc
        .scene
        .samples
        .as_ref()
        .map_or(1000, |s| s.boundary);
    if let Some(s) = settled(ui, samples, 50..=2000, false, "boundary samples |A|") {
        actions.push(Action::Edit(Command::SetBoundarySamples(s)));
    }
    let tris = state
        .doc
        .scene
        .mesh
        .as_ref()
        .map_or(10_000, |m| m.triangles);
    if let Some(t) = settled(ui, tris, 200..=20_000, true, "triangles") {
        actions.push(Action::Edit(Command::SetTriangles(t)));
    }
    ui.checkbox(&mut local.continuous, "solve while dragging");
}

/// A slider over `current` in `range` (clamped as [`clamped`] says), whose new value counts once
/// it is settled: at the end of a drag, or at once for a click or a key.
fn settled(
    ui: &mut egui::Ui,
    current: usize,
    range: std::ops::RangeInclusive<usize>,
    logarithmic: bool,
    text: &str,
) -> Option<usize> {
    let mut v = current;
    let slider = egui::Slider::new(&mut v, range)
        .logarithmic(logarithmic)
        .text(text);
    let response = ui.add(clamped(slider));
    (response.drag_stopped() || (v != current && !ui.ctx().egui_is_using_pointer())).then_some(v)
}

/// The colormap and its quantity, the legend, the texture and the overlays.
fn display_section(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    ui.heading("Display");
    egui::ComboBox::from_label("colormap of")
        .selected_text(local.quantity.label())
        .show_ui(ui, |ui| {
            for q in [
                Quantity::Tau,
                Quantity::K,
                Quantity::Sigma,
                Quantity::BigSigma,
            ] {
                ui.selectable_value(&mut local.quantity, q, q.label());
            }
        });
    ui.horizontal(|ui| {
        ui.radio_value(&mut local.colormap, Colormap::Turbo, "turbo");
        ui.radio_value(&mut local.colormap, Colormap::Viridis, "viridis");
        ui.radio_value(&mut local.colormap, Colormap::Jet, "jet");
    });
    ui.checkbox(&mut local.per_triangle, "per exported triangle")
        .on_hover_text("colour by each triangle's affine map, as an exported OBJ carries it");
    legend(state, local, ui);
    ui.horizontal(|ui| {
        ui.checkbox(
            &mut local.texture,
            if state.image.is_some() {
                "texture image"
            } else {
                "checkerboard texture"
            },
        );
        if ui.button("Load image…").clicked()
            && let Some(p) = rfd::FileDialog::new()
                .add_filter("image", &["png", "jpg", "jpeg"])
                .pick_file()
        {
            actions.push(Action::LoadImage(p));
        }
        if state.doc.scene.texture.is_some() && ui.button("Checkerboard").clicked() {
            actions.push(Action::ClearImage);
        }
    });
    if let Some(texture) = &state.doc.scene.texture {
        ui.horizontal(|ui| {
            ui.label("uv");
            let conventions = [
                (UvSpec::BoundingBox, "bounding box"),
                (UvSpec::Pixels { scale: 100.0 }, "pixels ×100"),
            ];
            for (uv, name) in conventions {
                if ui.selectable_label(texture.uv == uv, name).clicked() && texture.uv != uv {
                    let spec = TextureSpec {
                        uv,
                        ..texture.clone()
                    };
                    actions.push(Action::Edit(Command::SetTexture(Some(spec))));
                }
            }
        });
    }
    ui.checkbox(&mut local.show_edges, "mesh edges");
    ui.checkbox(&mut local.show_cage, "cage");
    ui.checkbox(&mut local.show_samples, "boundary samples");
    ui.checkbox(&mut local.show_zeros, "zeros of g_z");
}

fn legend(state: &EditorState, local: &UiState, ui: &mut egui::Ui) {
    let [lo, hi] = state.value_range(local.quantity);
    let (rect, _) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 14.0), egui::Sense::hover());
    let n = 48;
    for i in 0..n {
        let t = i as f32 / (n - 1) as f32;
        let c = colormap(local.colormap, t);
        let x0 = rect.left() + rect.width() * i as f32 / n as f32;
        let x1 = rect.left() + rect.width() * (i + 1) as f32 / n as f32;
        ui.painter().rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(x0, rect.top()),
                egui::pos2(x1 + 0.5, rect.bottom()),
            ),
            0.0,
            egui::Color32::from_rgb(
                (c[0] * 255.0) as u8,
                (c[1] * 255.0) as u8,
                (c[2] * 255.0) as u8,
            ),
        );
    }
    ui.horizontal(|ui| {
        ui.label(format!("{lo:.2}"));
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            ui.label(format!("{hi:.2}"))
        });
    });
}

fn histogram(state: &EditorState, local: &UiState, ui: &mut egui::Ui) {
    let Some(values) = state.values(local.quantity, local.per_triangle) else {
        ui.label("no result yet");
        return;
    };
    let [lo, hi] = state.value_range(local.quantity);
    let bins = 32;
    let mut counts = vec![0usize; bins];
    for &v in values {
        let t = ((v - lo) / (hi - lo).max(1e-6)).clamp(0.0, 0.999_999);
        counts[(t * bins as f32) as usize] += 1;
    }
    let max = counts.iter().copied().max().unwrap_or(1).max(1) as f32;
    let (rect, _) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 80.0), egui::Sense::hover());
    for (i, &c) in counts.iter().enumerate() {
        let w = rect.width() / bins as f32;
        let h = rect.height() * c as f32 / max;
        let col = colormap(local.colormap, (i as f32 + 0.5) / bins as f32);
        ui.painter().rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(rect.left() + i as f32 * w, rect.bottom() - h),
                egui::pos2(rect.left() + (i + 1) as f32 * w - 1.0, rect.bottom()),
            ),
            0.0,
            egui::Color32::from_rgb(
                (col[0] * 255.0) as u8,
                (col[1] * 255.0) as u8,
                (col[2] * 255.0) as u8,
            ),
        );
    }
    ui.label(format!(
        "{} vertices, {} from {lo:.2} to {hi:.2}",
        values.len(),
        local.quantity.label()
    ));
}

/// Solver status, timings, certificate.
pub fn status_bar(state: &EditorState, local: &UiState, ui: &mut egui::Ui) {
    for e in [&state.error, &state.texture_error].into_iter().flatten() {
        ui.colored_label(egui::Color32::from_rgb(220, 60, 60), format!("error: {e}"));
    }
    match &state.solution {
        None => {
            ui.label("computing…");
        }
        Some(s) => {
            ui.horizontal_wrapped(|ui| {
                match s.method {
                    Some(m) => ui.label(format!("baseline {} (no guarantee)", m.name())),
                    None => ui.label(format!("space {}", s.space.name())),
                };
                ui.separator();
                ui.label(format!("solver {} · {} iterations", s.status, s.iterations));
                ui.separator();
                if local.show_timings {
                    ui.label(&s.timings);
                    ui.separator();
                    ui.label(latency_text(&state.metrics, s.latency_ms));
                }
                if s.generation != state.generation {
                    ui.separator();
                    ui.label("updating…");
                }
            });
            let color = if s.bounds_hold {
                egui::Color32::from_rgb(60, 160, 80)
            } else {
                egui::Color32::from_rgb(220, 140, 40)
            };
            ui.colored_label(color, format!("certificate: {}", s.certificate));
            let color = if s.mesh_holds {
                egui::Color32::from_rgb(60, 160, 80)
            } else {
                egui::Color32::from_rgb(220, 140, 40)
            };
            ui.colored_label(color, format!("exported mesh: {}", s.mesh_certificate));
        }
    }
}

/// The status bar's latency: the worker's time, then the request's way to the screen.
fn latency_text(m: &crate::state::FrameMetrics, worker_ms: f64) -> String {
    let way = match m.latency {
        Some(l) => format!(
            "worker {:.0} ms · to screen {} (waited {:.0}, drained +{:.0})",
            l.worker(),
            l.shown
                .map_or("…".to_owned(), |shown| format!("{shown:.0} ms")),
            l.received,
            l.drained - l.sent,
        ),
        None => format!("worker {worker_ms:.0} ms"),
    };
    format!(
        "{way} · frames every {:.0} ms, UI {:.1} ms (worst {:.1})",
        m.frame_interval_ms, m.last_frame_ms, m.worst_frame_ms
    )
}

/// A slider whose own edits stay in its range while a document's value outside it (a scene
/// with 50k triangles, a σ of 0.005) is shown as it is, not rewritten by being drawn.
fn clamped(slider: egui::Slider<'_>) -> egui::Slider<'_> {
    slider.clamping(egui::SliderClamping::Edits)
}
