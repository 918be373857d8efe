//! The eframe application: owns the [`EditorState`], the UI's [`UiState`], the worker and the
//! frame metrics; applies the UI's [`Action`]s and the edit commands once per frame, drains
//! worker results, draws.

use std::path::Path;
use std::sync::Arc;

use bdh_core::Complex64;

use crate::command::{Command, History};
use crate::document::Document;
use crate::render::{self, MeshData, Vertex};
use crate::state::{Action, EditorState, FrameMetrics, Latency, UiState};
use crate::worker::{Outcome, Request, Solution, Worker};

/// The longest a frame waits for a drag's result before painting without it, in ms.
pub const IN_FRAME_WAIT_MS: f64 = 16.0;

/// The editor.
pub struct EditorApp {
    state: EditorState,
    ui: UiState,
    worker: Worker,
    /// The edits of this frame, applied after the UI has run.
    pending: Vec<Command>,
    actions: Vec<Action>,
    /// Request time of the newest generation, to measure drag-to-screen latency.
    requested_at: Option<(u64, std::time::Instant)>,
    /// The request time of the result drained this frame, until the next frame starts.
    showing: Option<std::time::Instant>,
    /// When the last frame started.
    frame_started: Option<std::time::Instant>,
    /// The image file and uv convention of the texture on screen, to load the document's when it
    /// changes.
    texture_source: Option<(std::path::PathBuf, bdh_core::scene::UvSpec)>,
    /// Errors of work that finishes outside a frame (a screenshot written to file).
    async_errors: Arc<std::sync::Mutex<Option<String>>>,
}

impl EditorApp {
    /// The app on the built-in scene or on `path`; registers the wgpu pipeline when eframe runs
    /// on wgpu.
    pub fn new(cc: &eframe::CreationContext<'_>, path: Option<&Path>) -> Self {
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            let pipeline = render::MeshPipeline::new(&rs.device, rs.target_format);
            rs.renderer
                .write()
                .callback_resources
                .insert(render::Resources {
                    pipeline,
                    buffers: None,
                });
        }
        let ctx = cc.egui_ctx.clone();
        let worker = Worker::spawn(move || ctx.request_repaint());
        let doc = Document::built_in();
        let cage = doc.cage_vertices().unwrap_or_default();
        let mut app = Self {
            state: EditorState {
                doc,
                history: History::default(),
                cage,
                solution: None,
                error: None,
                texture_error: None,
                image: None,
                mesh: Arc::new(MeshData::default()),
                generation: 0,
                metrics: FrameMetrics::default(),
            },
            ui: UiState::default(),
            worker,
            pending: vec![],
            actions: vec![],
            requested_at: None,
            showing: None,
            frame_started: None,
            texture_source: None,
            async_errors: Default::default(),
        };
        if let Some(p) = path {
            app.open(p);
        }
        app.sync_bound_text();
        app.sync_texture();
        app.request();
        app
    }

    /// What the UI reads.
    pub fn state(&self) -> &EditorState {
        &self.state
    }

    /// The UI's own settings.
    pub fn ui_state(&self) -> &UiState {
        &self.ui
    }

    pub fn ui_state_mut(&mut self) -> &mut UiState {
        &mut self.ui
    }

    pub fn doc(&self) -> &Document {
        &self.state.doc
    }

    pub fn cage(&self) -> &[Complex64] {
        &self.state.cage
    }

    pub fn solution(&self) -> Option<&Solution> {
        self.state.solution()
    }

    pub fn error(&self) -> Option<&String> {
        self.state.error()
    }

    /// Generation of the last request sent.
    pub fn generation(&self) -> u64 {
        self.state.generation
    }

    /// Whether actions or edits wait for the next frame.
    pub fn has_pending(&self) -> bool {
        !(self.pending.is_empty() && self.actions.is_empty())
    }

    /// Queues an action for the next frame, as a widget does.
    pub fn act(&mut self, action: Action) {
        self.actions.push(action);
    }

    /// Opens a scene or shape; on failure the current scene stays and the error is shown.
    pub fn open(&mut self, path: &Path) {
        match Document::open(path) {
            Ok(doc) => self.pending.push(Command::Load(Box::new(doc))),
            Err(e) => self.state.error = Some(e),
        }
    }

    fn sync_bound_text(&mut self) {
        let b = &self.state.doc.scene.bounds;
        self.ui.bound_text = [
            format!("{}", b.sigma_min),
            format!("{}", b.sigma_max),
            format!("{}", b.k),
        ];
    }

    /// Sends the current scene to the worker.
    pub fn request(&mut self) {
        self.state.generation += 1;
        let generation = self.state.generation;
        self.requested_at = Some((generation, std::time::Instant::now()));
        self.worker.request(Request {
            generation,
            scene: self.state.doc.scene.clone(),
            base: self.state.doc.base.clone(),
            fresh: self.ui.dragging.is_none(),
            method: self.ui.method,
        });
    }

    /// Applies the queued commands; returns whether the document changed in more than its
    /// texture (which needs no new projection).
    fn apply_pending(&mut self) -> bool {
        let mut changed = false;
        let mut solve = false;
        let state = &mut self.state;
        for cmd in std::mem::take(&mut self.pending) {
            let mut next = state.doc.clone();
            match cmd.apply(&mut next, &state.cage) {
                Ok(()) => {
                    if matches!(cmd, Command::Load(_)) {
                        match next.cage_vertices() {
                            Ok(c) => state.cage = c,
                            Err(e) => {
                                state.error = Some(e);
                                continue;
                            }
                        }
                        self.ui.view.fit_pending = true;
                        state.solution = None;
                        if next.scene.reference.uses_handles() {
                            self.ui.mode = crate::state::Mode::Points;
                        }
                    }
                    state.history.record(&state.doc, &cmd);
                    state.doc = next;
                    state.error = None;
                    changed = true;
                    solve |= !matches!(cmd, Command::SetTexture(_));
                }
                Err(e) => state.error = Some(e),
            }
        }
        if changed {
            self.sync_bound_text();
            self.sync_texture();
        }
        solve
    }

    pub fn undo(&mut self) {
        if self.state.history.undo(&mut self.state.doc) {
            self.after_history();
        }
    }

    pub fn redo(&mut self) {
        if self.state.history.redo(&mut self.state.doc) {
            self.after_history();
        }
    }

    fn after_history(&mut self) {
        self.state.cage = self.state.doc.cage_vertices().unwrap_or_default();
        self.sync_bound_text();
        self.sync_texture();
        self.request();
    }

    /// Loads the document's texture image where it differs from the one on screen; an image
    /// that cannot be read is an error shown beside the scene, which stays, with the
    /// checkerboard.
    fn sync_texture(&mut self) {
        let doc = &self.state.doc;
        let wanted = doc
            .scene
            .texture
            .as_ref()
            .map(|t| (t.path(&doc.base), t.uv));
        if wanted == self.texture_source {
            return;
        }
        let same_file = wanted.as_ref().map(|w| &w.0) == self.texture_source.as_ref().map(|s| &s.0);
        self.texture_source = wanted.clone();
        if !same_file {
            self.state.texture_error = None;
        }
        match wanted {
            None => self.state.image = None,
            Some((path, _)) if !same_file => self.load_image(&path),
            Some(_) => {}
        }
        self.rebuild_mesh();
    }

    /// Appends the newest result's latency to the file `BDH_LATENCY_LOG` names, one line per
    /// result on screen, for measuring the editor in a real window (`scripts/window_latency.sh`).
    fn log_latency(&self) {
        let (Some(path), Some(l)) = (
            std::env::var_os("BDH_LATENCY_LOG"),
            self.state.metrics.latency,
        ) else {
            return;
        };
        let line = format!(
            "worker {:.2} waited {:.2} sent {:.2} drained {:.2} shown {:.2} frame {:.2} drag {}\n",
            l.worker(),
            l.received,
            l.sent,
            l.drained,
            l.shown.unwrap_or(f64::NAN),
            self.state.metrics.frame_interval_ms,
            self.ui.dragging.is_some(),
        );
        use std::io::Write;
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
        {
            let _ = f.write_all(line.as_bytes());
        }
    }

    /// A drag's update that the worker finishes within a quarter of a frame (at most
    /// [`IN_FRAME_WAIT_MS`]) is shown in this frame: egui runs the UI again with the result
    /// instead of painting the old mesh and the new one a frame later.
    fn wait_for_result(&mut self, ctx: &egui::Context) {
        let budget = (self.state.metrics.frame_interval_ms / 4.0).min(IN_FRAME_WAIT_MS);
        let outcomes = self
            .worker
            .wait(std::time::Duration::from_secs_f64(budget.max(0.0) / 1e3));
        if !outcomes.is_empty() {
            self.take(outcomes);
            ctx.request_discard("a drag's result arrived within the frame");
        }
    }

    /// Takes finished results from the worker.
    fn drain(&mut self) {
        let outcomes = self.worker.poll();
        self.take(outcomes);
    }

    /// Takes in the worker's results.
    fn take(&mut self, outcomes: Vec<Outcome>) {
        for outcome in outcomes {
            match outcome {
                Outcome::Done(s) => {
                    if let Some((g, t)) = self.requested_at
                        && g == s.generation
                    {
                        let ms = |i: std::time::Instant| {
                            i.saturating_duration_since(t).as_secs_f64() * 1e3
                        };
                        self.state.metrics.latency = Some(Latency {
                            received: ms(s.received_at),
                            sent: ms(s.sent_at),
                            drained: ms(std::time::Instant::now()),
                            shown: None,
                        });
                        self.showing = Some(t);
                    }
                    if s.generation == self.state.generation {
                        self.state.error = None;
                    }
                    self.state.solution = Some(s);
                    self.rebuild_mesh();
                }
                Outcome::Failed {
                    generation,
                    message,
                } => {
                    if generation == self.state.generation {
                        self.state.error =
                            Some(format!("solve failed (last valid result kept): {message}"));
                    }
                }
            }
        }
    }

    /// Makes the image at `path` the document's texture (an undoable edit, saved with the scene),
    /// relative to the scene's folder where it lies inside it, with the uv convention the
    /// document had.
    fn set_texture(&mut self, path: &Path) {
        let doc = &self.state.doc;
        let image = path
            .strip_prefix(&doc.base)
            .unwrap_or(path)
            .to_string_lossy()
            .into_owned();
        let uv = doc.scene.texture.as_ref().map(|t| t.uv).unwrap_or_default();
        let spec = bdh_core::scene::TextureSpec { image, uv };
        self.pending.push(Command::SetTexture(Some(spec)));
    }

    /// The texture coordinates of `points` (source positions): by the document's texture
    /// convention where its image is on screen, else the bounding box.
    fn texcoords(&self, points: &[Complex64]) -> Vec<[f64; 2]> {
        let bbox = bdh_core::polygon::bounding_box(points);
        match (&self.state.doc.scene.texture, &self.state.image) {
            (Some(t), Some(img)) => t.uv.coordinates(points, bbox, (img.width, img.height)),
            _ => bdh_core::scene::UvSpec::BoundingBox.coordinates(points, bbox, (1, 1)),
        }
    }

    /// Saves the scene to `path`, which becomes the document's path.
    fn save(&mut self, path: std::path::PathBuf) {
        if let Err(e) = self.state.doc.save(&path) {
            self.state.error = Some(e);
        }
    }

    /// Applies the UI's actions in the order they came.
    fn apply_actions(&mut self, ctx: &egui::Context) {
        for action in std::mem::take(&mut self.actions) {
            match action {
                Action::Edit(cmd) => self.pending.push(cmd),
                Action::Undo => self.undo(),
                Action::Redo => self.redo(),
                Action::Open(p) => self.open(&p),
                Action::Save(p) => self.save(p),
                Action::ExportObj(p) => {
                    if let Err(e) = self.export_obj(&p) {
                        self.state.error = Some(e);
                    }
                }
                Action::ExportPng(p) => self.export_png(ctx, p),
                Action::LoadImage(p) => self.set_texture(&p),
                Action::ClearImage => self.pending.push(Command::SetTexture(None)),
                Action::EndDrag { moved } => {
                    self.state.history.seal();
                    // The result a drag ends on is a fresh projection's (the drag's updates
                    // carry samples and a margin from one to the next).
                    if moved {
                        self.request();
                    }
                }
                Action::SetMethod(method) => {
                    self.ui.method = method;
                    self.request();
                }
                Action::Error(e) => self.state.error = Some(e),
            }
        }
    }

    /// Rebuilds the GPU mesh from the current solution and quantity.
    fn rebuild_mesh(&mut self) {
        let (quantity, per_triangle) = (self.ui.quantity, self.ui.per_triangle);
        let values = self
            .state
            .values(quantity, per_triangle)
            .unwrap_or(&[])
            .to_vec();
        let Some(s) = &self.state.solution else {
            return;
        };
        let source: Vec<Complex64> = s
            .source
            .iter()
            .map(|p| Complex64::new(p[0] as f64, p[1] as f64))
            .collect();
        let uv = self.texcoords(&source);
        let vertex = |i: usize, v: f32| Vertex {
            position: s.deformed[i],
            uv: [uv[i][0] as f32, uv[i][1] as f32],
            value: if v.is_finite() { v } else { 1e3 },
        };
        // Per triangle, each triangle gets its own three vertices (flat colours).
        let (vertices, indices, edges) = if per_triangle {
            let vertices = s
                .triangles
                .iter()
                .zip(&values)
                .flat_map(|(t, &v)| t.map(|i| vertex(i as usize, v)))
                .collect();
            let n = 3 * s.triangles.len() as u32;
            let edges = (0..n).flat_map(|i| [i, i - i % 3 + (i + 1) % 3]).collect();
            (vertices, (0..n).collect(), edges)
        } else {
            let vertices = values
                .iter()
                .enumerate()
                .map(|(i, &v)| vertex(i, v))
                .collect();
            let indices = s.triangles.iter().flatten().copied().collect();
            (vertices, indices, s.edges.clone())
        };
        let version = self.state.mesh.version.wrapping_add(1);
        self.state.mesh = Arc::new(MeshData {
            vertices,
            indices,
            edges,
            version,
        });
    }

    /// Exports the deformed mesh as OBJ (the CLI's writer), `vt` = normalised source positions.
    pub fn export_obj(&self, path: &Path) -> Result<(), String> {
        let s = self
            .state
            .solution
            .as_ref()
            .ok_or("nothing to export yet")?;
        let src: Vec<Complex64> = s
            .source
            .iter()
            .map(|p| Complex64::new(p[0] as f64, p[1] as f64))
            .collect();
        let def: Vec<Complex64> = s
            .deformed
            .iter()
            .map(|p| Complex64::new(p[0] as f64, p[1] as f64))
            .collect();
        let tc = self.texcoords(&src);
        bdh_core::obj::write_obj_file(
            path,
            &format!(
                "bdh editor: {} via {}",
                self.state.doc.scene.name,
                s.space.name()
            ),
            &def,
            Some(&tc),
            &s.triangles,
        )
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
    }

    /// Loads a texture image (PNG or JPEG).
    fn load_image(&mut self, path: &Path) {
        match image::open(path) {
            Ok(img) => {
                let rgba = img.to_rgba8();
                let version = self.state.image.as_ref().map_or(1, |i| i.version + 1);
                self.state.image = Some(Arc::new(render::TextureImage {
                    width: rgba.width(),
                    height: rgba.height(),
                    rgba: rgba.into_raw(),
                    version,
                }));
                self.ui.texture = true;
            }
            Err(e) => {
                self.state.image = None;
                self.state.texture_error = Some(format!(
                    "texture: cannot read {} (showing the checkerboard): {e}",
                    path.display()
                ));
            }
        }
    }

    /// Asks for a screenshot; the canvas part is saved as PNG when it arrives.
    pub fn export_png(&mut self, ctx: &egui::Context, path: std::path::PathBuf) {
        let errors = self.async_errors.clone();
        let repaint = ctx.clone();
        let (canvas, ppp) = (self.ui.canvas_rect, ctx.pixels_per_point());
        let callback = egui::ScreenshotCallback::new(move |window| {
            let image = if canvas.is_positive() {
                window.region(&canvas, Some(ppp))
            } else {
                (*window).clone()
            };
            let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
            let saved = image::save_buffer(
                &path,
                &rgba,
                image.size[0] as u32,
                image.size[1] as u32,
                image::ColorType::Rgba8,
            );
            if let Err(e) = saved
                && let Ok(mut slot) = errors.lock()
            {
                *slot = Some(format!("cannot write {}: {e}", path.display()));
            }
            repaint.request_repaint();
        });
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(callback));
    }

    /// Keyboard shortcuts and dropped files, as actions.
    fn handle_input(&mut self, ctx: &egui::Context) {
        if let Ok(mut slot) = self.async_errors.lock()
            && let Some(e) = slot.take()
        {
            self.state.error = Some(e);
        }
        let (undo, redo, fit, dropped) = ctx.input(|i| {
            let cmd = i.modifiers.command;
            (
                cmd && !i.modifiers.shift && i.key_pressed(egui::Key::Z),
                cmd && (i.key_pressed(egui::Key::Y)
                    || (i.modifiers.shift && i.key_pressed(egui::Key::Z))),
                !i.focused && i.key_pressed(egui::Key::F),
                i.raw
                    .dropped_files
                    .iter()
                    .map(|f| f.path().to_path_buf())
                    .filter(|p| !p.as_os_str().is_empty())
                    .collect::<Vec<_>>(),
            )
        });
        if undo {
            self.undo();
        }
        if redo {
            self.redo();
        }
        if fit {
            self.ui.view.fit_pending = true;
        }
        for p in dropped {
            self.open(&p);
        }
    }

    /// One frame: input, panels, canvas, actions, commands, results.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let start = std::time::Instant::now();
        let ctx = ui.ctx().clone();
        // A frame's first pass: the last frame has been painted and presented by now.
        if ctx.current_pass_index() == 0 {
            if let Some(t) = self.showing.take()
                && let Some(l) = self.state.metrics.latency.as_mut()
            {
                l.shown = Some(start.saturating_duration_since(t).as_secs_f64() * 1e3);
                self.log_latency();
            }
            if let Some(last) = self.frame_started {
                self.state.metrics.frame_interval_ms = (start - last).as_secs_f64() * 1e3;
            }
            self.frame_started = Some(start);
        }
        self.drain();
        if self.showing.is_some() {
            // One more frame, to learn when this one reached the screen.
            ctx.request_repaint();
        }
        self.handle_input(&ctx);
        let shown = (self.ui.quantity, self.ui.per_triangle);
        crate::ui::show(&self.state, &mut self.ui, &mut self.actions, ui);
        if shown != (self.ui.quantity, self.ui.per_triangle) {
            self.rebuild_mesh();
        }
        self.apply_actions(&ctx);
        let dragging = self.ui.dragging.is_some();
        // A baseline is iterative and slow: it runs when the drag ends.
        let solve_now = !dragging || (self.ui.continuous && self.ui.method.is_none());
        if self.apply_pending() && solve_now {
            self.request();
            if dragging {
                self.wait_for_result(&ctx);
            }
        }
        let m = &mut self.state.metrics;
        m.last_frame_ms = start.elapsed().as_secs_f64() * 1e3;
        m.worst_frame_ms = m.worst_frame_ms.max(m.last_frame_ms);
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }
}
