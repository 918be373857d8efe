//! The canvas: the mesh drawn by the wgpu callback, cage and handles on top; dragging handles
//! emits commands; pan (middle or right drag, or space + drag), zoom at the cursor, fit (F).

use bdh_render::ViewTransform;
use bdh_render::glam::DVec2;

use crate::command::Command;
use crate::render::{MeshCallback, TextureMode};
use crate::state::{Action, Drag, EditorState, Mode, UiState, ViewState};

const HANDLE_RADIUS: f32 = 7.0;

fn size(rect: egui::Rect) -> DVec2 {
    DVec2::new(rect.width() as f64, rect.height() as f64)
}

/// Screen position of world point `p` on the canvas `rect` under `view`.
pub fn to_screen(view: &ViewState, rect: egui::Rect, p: [f64; 2]) -> egui::Pos2 {
    let q = view
        .transform
        .world_to_pixel(size(rect))
        .transform_point2(DVec2::from(p));
    rect.min + egui::vec2(q.x as f32, q.y as f32)
}

fn to_world(view: &ViewState, rect: egui::Rect, p: egui::Pos2) -> [f64; 2] {
    let d = p - rect.min;
    view.transform
        .pixel_to_world(size(rect))
        .transform_point2(DVec2::new(d.x as f64, d.y as f64))
        .to_array()
}

/// `view` fitted to the cage, the deformed mesh and the cage's targets.
fn fit(state: &EditorState, view: &mut ViewState, rect: egui::Rect) {
    let mut pts: Vec<[f64; 2]> = state.cage.iter().map(|z| [z.re, z.im]).collect();
    if let Some(s) = &state.solution {
        pts.extend(s.deformed.iter().map(|p| [p[0] as f64, p[1] as f64]));
    }
    if let Some(t) = state.doc.cage_targets() {
        pts.extend_from_slice(t);
    }
    if pts.is_empty() {
        return;
    }
    let (lo, hi) = pts.iter().map(|&p| DVec2::from(p)).fold(
        (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    );
    view.transform = ViewTransform::fit(lo, hi, size(rect), 0.9);
    view.fit_pending = false;
}

/// Positions of the draggable handles in world coordinates.
fn handle_positions(state: &EditorState, mode: Mode) -> Vec<(Drag, [f64; 2])> {
    match mode {
        Mode::Cage => {
            let targets = handle_positions_for_cage(state);
            targets
                .into_iter()
                .enumerate()
                .map(|(i, p)| (Drag::Cage(i), p))
                .collect()
        }
        Mode::Points => state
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
pub fn show(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    let (rect, response) =
        ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    local.canvas_rect = rect;
    if local.view.fit_pending && (state.solution.is_some() || !state.cage.is_empty()) {
        fit(state, &mut local.view, rect);
    }
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, egui::Color32::from_gray(30));
    draw_mesh(state, local, &painter, rect);
    draw_overlays(state, local, &painter, rect);
    let handles = handle_positions(state, local.mode);
    let pointer = response.interact_pointer_pos().or(response.hover_pos());
    let hovered = pointer.and_then(|p| {
        handles
            .iter()
            .map(|(d, w)| (*d, to_screen(&local.view, rect, *w).distance(p)))
            .filter(|(_, d)| *d <= HANDLE_RADIUS + 3.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|x| x.0)
    });
    draw_handles(state, local, &handles, hovered, &painter, rect);
    interact(state, local, actions, ui, &response, hovered);
}

/// The mesh through the wgpu pipeline.
fn draw_mesh(state: &EditorState, local: &UiState, painter: &egui::Painter, rect: egui::Rect) {
    if state.solution.is_none() {
        return;
    }
    let view = local.view.transform.uniform(
        size(rect).as_vec2(),
        state.value_range(local.quantity),
        local.colormap,
        match (local.texture, &state.image) {
            (false, _) => TextureMode::None,
            (true, None) => TextureMode::Checkerboard,
            (true, Some(_)) => TextureMode::Image,
        },
    );
    painter.add(egui_wgpu::Callback::new_paint_callback(
        rect,
        MeshCallback {
            mesh: state.mesh.clone(),
            view,
            image: state.image.clone(),
            edges: local.show_edges,
        },
    ));
}

/// Boundary samples, the images of the zeros of `g_z`, and the cage (the mesh's edges are
/// drawn by the renderer).
fn draw_overlays(state: &EditorState, local: &UiState, painter: &egui::Painter, rect: egui::Rect) {
    let screen = |p: [f64; 2]| to_screen(&local.view, rect, p);
    if let Some(s) = &state.solution {
        if local.show_samples {
            for p in &s.samples {
                painter.circle_filled(screen(*p), 1.5, egui::Color32::WHITE);
            }
        }
        if local.show_zeros {
            // Zeros live in the source domain: draw them where the map takes them.
            for z in s.zeros.iter().filter_map(|z| forward(s, *z)) {
                painter.circle_stroke(
                    screen(z),
                    6.0,
                    egui::Stroke::new(2.0, egui::Color32::from_rgb(255, 0, 255)),
                );
            }
        }
    }
    if local.show_cage && !state.cage.is_empty() {
        let pts: Vec<egui::Pos2> = handle_positions_for_cage(state)
            .iter()
            .map(|p| screen(*p))
            .collect();
        let stroke = egui::Stroke::new(1.0, egui::Color32::from_rgb(120, 200, 255));
        for i in 0..pts.len() {
            painter.line_segment([pts[i], pts[(i + 1) % pts.len()]], stroke);
        }
    }
}

/// The handles: cage vertices, or positional constraints with their sources and where the
/// result takes them.
fn draw_handles(
    state: &EditorState,
    local: &UiState,
    handles: &[(Drag, [f64; 2])],
    hovered: Option<Drag>,
    painter: &egui::Painter,
    rect: egui::Rect,
) {
    let screen = |p: [f64; 2]| to_screen(&local.view, rect, p);
    for (drag, w) in handles {
        let c = screen(*w);
        let active = local.dragging == Some(*drag) || hovered == Some(*drag);
        let highlight = |normal| {
            if active {
                egui::Color32::YELLOW
            } else {
                normal
            }
        };
        match drag {
            Drag::Cage(_) => {
                let fill = highlight(egui::Color32::from_rgb(120, 200, 255));
                painter.circle_filled(c, HANDLE_RADIUS * 0.8, fill);
            }
            Drag::Handle(i) => {
                let src = screen(state.doc.scene.handles[*i].source);
                let green = egui::Stroke::new(2.0, egui::Color32::from_rgb(80, 220, 120));
                painter.circle_stroke(src, HANDLE_RADIUS, green);
                let grey = egui::Stroke::new(1.0, egui::Color32::from_gray(200));
                painter.line_segment([src, c], grey);
                let fill = highlight(egui::Color32::from_rgb(230, 60, 60));
                painter.circle_filled(c, HANDLE_RADIUS, fill);
                if let Some(s) = &state.solution
                    && let Some(reached) = s.handles_reached.get(*i)
                {
                    let white = egui::Stroke::new(2.0, egui::Color32::WHITE);
                    painter.circle_stroke(screen(*reached), HANDLE_RADIUS * 0.6, white);
                }
            }
            Drag::Pan => {}
        }
    }
}

/// Drags (of a handle, or a pan), clicks (a constraint added where the shape is clicked,
/// removed by a right click on it) and zoom at the cursor.
fn interact(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &egui::Ui,
    response: &egui::Response,
    hovered: Option<Drag>,
) {
    let rect = response.rect;
    let space_held = ui.input(|i| i.key_down(egui::Key::Space));
    if response.drag_started() {
        let pan = response.dragged_by(egui::PointerButton::Middle)
            || response.dragged_by(egui::PointerButton::Secondary)
            || space_held;
        local.dragging = if pan {
            Some(Drag::Pan)
        } else {
            hovered.or(Some(Drag::Pan))
        };
    }
    // A pass without pointer motion (egui's second pass of a frame) moves nothing.
    if response.dragged()
        && response.drag_delta() != egui::Vec2::ZERO
        && let (Some(drag), Some(p)) = (local.dragging, response.interact_pointer_pos())
    {
        let w = to_world(&local.view, rect, p);
        match drag {
            Drag::Pan => {
                let d = response.drag_delta();
                local.view.transform.pan(DVec2::new(d.x as f64, d.y as f64));
            }
            Drag::Cage(index) => {
                actions.push(Action::Edit(Command::MoveCageTarget { index, target: w }))
            }
            Drag::Handle(index) => {
                actions.push(Action::Edit(Command::MoveHandle { index, target: w }))
            }
        }
    }
    if response.drag_stopped() {
        let moved = matches!(local.dragging, Some(Drag::Cage(_) | Drag::Handle(_)));
        local.dragging = None;
        actions.push(Action::EndDrag { moved });
    }
    if response.clicked()
        && local.mode == Mode::Points
        && hovered.is_none()
        && let Some(p) = response.interact_pointer_pos()
    {
        // The click is on the deformed shape: its source point is the preimage under the
        // piecewise-linear mesh map.
        let w = to_world(&local.view, rect, p);
        if let Some(source) = state.solution.as_ref().and_then(|s| preimage(s, w)) {
            actions.push(Action::Edit(Command::AddHandle { source, target: w }));
        }
    }
    if response.secondary_clicked()
        && let Some(Drag::Handle(index)) = hovered
    {
        actions.push(Action::Edit(Command::RemoveHandle { index }));
    }
    if let Some(p) = response.hover_pos() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            let at = p - rect.min;
            local.view.transform.zoom_at(
                size(rect),
                DVec2::new(at.x as f64, at.y as f64),
                (scroll as f64 * 0.002).exp(),
            );
        }
    }
}

/// The cage's targets where the reference is a cage deformation, else its vertices.
fn handle_positions_for_cage(state: &EditorState) -> Vec<[f64; 2]> {
    match state.doc.scene.reference.cage_targets() {
        Some(targets) if targets.len() == state.cage.len() => targets.clone(),
        _ => state.cage.iter().map(|z| [z.re, z.im]).collect(),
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
