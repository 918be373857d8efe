//! The canvas: the mesh drawn by the wgpu callback, cage and handles on top; dragging handles
//! emits commands; pan (middle or right drag, or space + drag), zoom at the cursor, fit (F).

use crate::app::{EditorApp, Mode};
use crate::command::Command;
use crate::render::{MeshCallback, View};

/// A handle being dragged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drag {
    Cage(usize),
    Handle(usize),
    Pan,
}

const HANDLE_RADIUS: f32 = 7.0;

/// Screen position of world point `p` on the canvas `rect`.
pub fn to_screen(app: &EditorApp, rect: egui::Rect, p: [f64; 2]) -> egui::Pos2 {
    let c = rect.center();
    egui::pos2(
        c.x + ((p[0] - app.view.center[0]) * app.view.zoom) as f32,
        c.y - ((p[1] - app.view.center[1]) * app.view.zoom) as f32,
    )
}

fn to_world(app: &EditorApp, rect: egui::Rect, p: egui::Pos2) -> [f64; 2] {
    let c = rect.center();
    [
        app.view.center[0] + (p.x - c.x) as f64 / app.view.zoom,
        app.view.center[1] - (p.y - c.y) as f64 / app.view.zoom,
    ]
}

fn fit(app: &mut EditorApp, rect: egui::Rect) {
    let mut pts: Vec<[f64; 2]> = app.cage.iter().map(|z| [z.re, z.im]).collect();
    if let Some(s) = &app.solution {
        pts.extend(s.deformed.iter().map(|p| [p[0] as f64, p[1] as f64]));
    }
    if let Some(t) = app.doc.cage_targets() {
        pts.extend_from_slice(t);
    }
    if pts.is_empty() {
        return;
    }
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in &pts {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    app.view.center = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let w = (hi[0] - lo[0]).max(1e-9);
    let h = (hi[1] - lo[1]).max(1e-9);
    app.view.zoom = 0.9 * (rect.width() as f64 / w).min(rect.height() as f64 / h);
    app.view.fit_pending = false;
}

/// Positions of the draggable handles in world coordinates.
fn handle_positions(app: &EditorApp) -> Vec<(Drag, [f64; 2])> {
    match app.mode {
        Mode::Cage => {
            let targets = handle_positions_for_cage(app);
            targets
                .into_iter()
                .enumerate()
                .map(|(i, p)| (Drag::Cage(i), p))
                .collect()
        }
        Mode::Points => app
            .doc
            .scene
            .handles
            .iter()
            .enumerate()
            .map(|(i, h)| (Drag::Handle(i), h.target))
            .collect(),
    }
}

/// Draws and handles the canvas.
pub fn show(app: &mut EditorApp, ui: &mut egui::Ui) {
    let (rect, response) =
        ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    app.canvas_rect = rect;
    if app.view.fit_pending && (app.solution.is_some() || !app.cage.is_empty()) {
        fit(app, rect);
    }
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, egui::Color32::from_gray(30));

    // The mesh through the wgpu pipeline.
    if app.solution.is_some() {
        let zoom = app.view.zoom as f32;
        let scale = [2.0 * zoom / rect.width(), 2.0 * zoom / rect.height()];
        let [lo, hi] = app.value_range();
        let view = View {
            scale,
            offset: [
                -(app.view.center[0] as f32) * scale[0],
                -(app.view.center[1] as f32) * scale[1],
            ],
            range: [lo, hi],
            colormap: app.colormap as u32,
            texture: match (app.texture, &app.image) {
                (false, _) => 0,
                (true, None) => 1,
                (true, Some(_)) => 2,
            },
        };
        painter.add(egui_wgpu::Callback::new_paint_callback(
            rect,
            MeshCallback {
                mesh: app.mesh.clone(),
                view,
                image: app.image.clone(),
            },
        ));
    }
    if let Some(s) = &app.solution {
        if app.show_edges {
            let stroke = egui::Stroke::new(0.5, egui::Color32::from_black_alpha(90));
            for t in &s.triangles {
                let p = t.map(|i| {
                    let d = s.deformed[i as usize];
                    to_screen(app, rect, [d[0] as f64, d[1] as f64])
                });
                painter.line_segment([p[0], p[1]], stroke);
                painter.line_segment([p[1], p[2]], stroke);
            }
        }
        if app.show_samples {
            for p in &s.samples {
                painter.circle_filled(to_screen(app, rect, *p), 1.5, egui::Color32::WHITE);
            }
        }
        if app.show_zeros {
            // Zeros live in the source domain: draw them where the map takes them.
            for z in s.zeros.iter().filter_map(|z| forward(s, *z)) {
                let c = to_screen(app, rect, z);
                painter.circle_stroke(
                    c,
                    6.0,
                    egui::Stroke::new(2.0, egui::Color32::from_rgb(255, 0, 255)),
                );
            }
        }
    }
    if app.show_cage && !app.cage.is_empty() {
        let pts: Vec<egui::Pos2> = handle_positions_for_cage(app)
            .iter()
            .map(|p| to_screen(app, rect, *p))
            .collect();
        let stroke = egui::Stroke::new(1.0, egui::Color32::from_rgb(120, 200, 255));
        for i in 0..pts.len() {
            painter.line_segment([pts[i], pts[(i + 1) % pts.len()]], stroke);
        }
    }
    // Handles.
    let handles = handle_positions(app);
    let pointer = response.interact_pointer_pos().or(response.hover_pos());
    let hovered = pointer.and_then(|p| {
        handles
            .iter()
            .map(|(d, w)| (*d, to_screen(app, rect, *w).distance(p)))
            .filter(|(_, d)| *d <= HANDLE_RADIUS + 3.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|x| x.0)
    });
    for (drag, w) in &handles {
        let c = to_screen(app, rect, *w);
        let active = app.dragging == Some(*drag) || hovered == Some(*drag);
        match drag {
            Drag::Cage(_) => {
                painter.circle_filled(
                    c,
                    HANDLE_RADIUS * 0.8,
                    if active {
                        egui::Color32::YELLOW
                    } else {
                        egui::Color32::from_rgb(120, 200, 255)
                    },
                );
            }
            Drag::Handle(i) => {
                let h = &app.doc.scene.handles[*i];
                let src = to_screen(app, rect, h.source);
                painter.circle_stroke(
                    src,
                    HANDLE_RADIUS,
                    egui::Stroke::new(2.0, egui::Color32::from_rgb(80, 220, 120)),
                );
                painter.line_segment(
                    [src, c],
                    egui::Stroke::new(1.0, egui::Color32::from_gray(200)),
                );
                painter.circle_filled(
                    c,
                    HANDLE_RADIUS,
                    if active {
                        egui::Color32::YELLOW
                    } else {
                        egui::Color32::from_rgb(230, 60, 60)
                    },
                );
                if let Some(s) = &app.solution
                    && let Some(reached) = s.handles_reached.get(*i)
                {
                    let r = to_screen(app, rect, *reached);
                    painter.circle_stroke(
                        r,
                        HANDLE_RADIUS * 0.6,
                        egui::Stroke::new(2.0, egui::Color32::WHITE),
                    );
                }
            }
            Drag::Pan => {}
        }
    }

    // Interaction.
    let space_held = ui.input(|i| i.key_down(egui::Key::Space));
    if response.drag_started() {
        let pan = response.dragged_by(egui::PointerButton::Middle)
            || response.dragged_by(egui::PointerButton::Secondary)
            || space_held;
        app.dragging = if pan {
            Some(Drag::Pan)
        } else {
            hovered.or(Some(Drag::Pan))
        };
    }
    if response.dragged()
        && let (Some(drag), Some(p)) = (app.dragging, response.interact_pointer_pos())
    {
        let w = to_world(app, rect, p);
        match drag {
            Drag::Pan => {
                let d = response.drag_delta();
                app.view.center[0] -= d.x as f64 / app.view.zoom;
                app.view.center[1] += d.y as f64 / app.view.zoom;
            }
            Drag::Cage(index) => app
                .pending
                .push(Command::MoveCageTarget { index, target: w }),
            Drag::Handle(index) => app.pending.push(Command::MoveHandle { index, target: w }),
        }
    }
    if response.drag_stopped() {
        let was_moving = matches!(app.dragging, Some(Drag::Cage(_) | Drag::Handle(_)));
        app.dragging = None;
        app.history.seal();
        // The result a drag ends on is a fresh projection's (the drag's updates carry samples
        // and a margin from one to the next).
        if was_moving {
            app.request();
        }
    }
    if response.clicked()
        && app.mode == Mode::Points
        && hovered.is_none()
        && let Some(p) = response.interact_pointer_pos()
    {
        // The click is on the deformed shape: its source point is the preimage under the
        // piecewise-linear mesh map.
        let w = to_world(app, rect, p);
        if let Some(source) = app.solution.as_ref().and_then(|s| preimage(s, w)) {
            app.pending.push(Command::AddHandle { source, target: w });
        }
    }
    if response.secondary_clicked()
        && let Some(Drag::Handle(index)) = hovered
    {
        app.pending.push(Command::RemoveHandle { index });
    }
    if let Some(p) = response.hover_pos() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            let before = to_world(app, rect, p);
            app.view.zoom *= (scroll as f64 * 0.002).exp();
            let after = to_world(app, rect, p);
            app.view.center[0] += before[0] - after[0];
            app.view.center[1] += before[1] - after[1];
        }
    }
}

fn handle_positions_for_cage(app: &EditorApp) -> Vec<[f64; 2]> {
    match app.doc.scene.reference.cage_targets() {
        Some(targets) if targets.len() == app.cage.len() => targets.clone(),
        _ => app.cage.iter().map(|z| [z.re, z.im]).collect(),
    }
}

/// The source point that the deformed mesh of `s` maps to `w`, if `w` lies on it.
pub fn preimage(s: &crate::worker::Solution, w: [f64; 2]) -> Option<[f64; 2]> {
    locate(&s.deformed, &s.source, &s.triangles, w)
}

/// Where the piecewise-linear mesh map of `s` takes the source point `z`.
pub fn forward(s: &crate::worker::Solution, z: [f64; 2]) -> Option<[f64; 2]> {
    locate(&s.source, &s.deformed, &s.triangles, z)
}

/// Finds the triangle of `from` containing `w` and returns the point with the same barycentric
/// coordinates in `to`.
fn locate(
    from: &[[f32; 2]],
    to: &[[f32; 2]],
    triangles: &[[u32; 3]],
    w: [f64; 2],
) -> Option<[f64; 2]> {
    let q = [w[0] as f32, w[1] as f32];
    for t in triangles {
        let [a, b, c] = t.map(|i| from[i as usize]);
        let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        if det == 0.0 {
            continue;
        }
        let l1 = ((q[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (q[1] - a[1])) / det;
        let l2 = ((b[0] - a[0]) * (q[1] - a[1]) - (q[0] - a[0]) * (b[1] - a[1])) / det;
        if l1 >= 0.0 && l2 >= 0.0 && l1 + l2 <= 1.0 {
            let [sa, sb, sc] = t.map(|i| to[i as usize]);
            let l0 = 1.0 - l1 - l2;
            return Some([
                (l0 * sa[0] + l1 * sb[0] + l2 * sc[0]) as f64,
                (l0 * sa[1] + l1 * sb[1] + l2 * sc[1]) as f64,
            ]);
        }
    }
    None
}
