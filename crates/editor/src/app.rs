//! The eframe application: applies commands once per frame, drains worker results, draws.

use std::path::Path;
use std::sync::Arc;

use bdh_core::Complex64;

use crate::command::{Command, History};
use crate::document::Document;
use crate::render::{self, Colormap, MeshData, Vertex};
use crate::worker::{Outcome, Request, Solution, Worker};

/// Which handles the canvas drags.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Drag the Cauchy cage's vertices (reference = Cauchy cage deformation).
    Cage,
    /// Positional constraints: left-click adds, drag moves the target, right-click removes.
    Points,
}

/// The quantity the colormap shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Tau,
    K,
    Sigma,
    BigSigma,
}

impl Quantity {
    pub fn label(&self) -> &'static str {
        match self {
            Quantity::Tau => "τ_f = max(Σ_f, 1/σ_f)",
            Quantity::K => "k_f",
            Quantity::Sigma => "σ_f",
            Quantity::BigSigma => "Σ_f",
        }
    }
}

/// Pan and zoom of the canvas: world point at the canvas center, pixels per unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewState {
    pub center: [f64; 2],
    pub zoom: f64,
    pub fit_pending: bool,
}

/// The editor.
pub struct EditorApp {
    pub doc: Document,
    pub history: History,
    /// The cage of the current document.
    pub cage: Vec<Complex64>,
    pub worker: Worker,
    /// Generation of the last request sent.
    pub generation: u64,
    /// The last good result (kept on screen when a solve fails).
    pub solution: Option<Box<Solution>>,
    /// The last error, shown in the window.
    pub error: Option<String>,
    pub pending: Vec<Command>,
    pub view: ViewState,
    pub mode: Mode,
    pub quantity: Quantity,
    pub colormap: Colormap,
    pub show_edges: bool,
    /// Colour by each exported triangle's affine map instead of the smooth map at the vertices.
    pub per_triangle: bool,
    pub show_cage: bool,
    pub show_samples: bool,
    pub show_zeros: bool,
    /// Texture: checkerboard (when no image is loaded) or the loaded image.
    pub texture: bool,
    /// A texture image loaded from file, mapped by the source positions.
    pub image: Option<Arc<render::TextureImage>>,
    /// Solve while dragging (else on release).
    pub continuous: bool,
    pub mesh: Arc<MeshData>,
    pub dragging: Option<crate::ui::canvas::Drag>,
    /// Text of the bound fields.
    pub bound_text: [String; 3],
    /// Longest frame seen, and the last frame's duration, in ms.
    pub worst_frame_ms: f64,
    pub last_frame_ms: f64,
    /// Request time of the newest generation, to measure drag-to-screen latency.
    pub requested_at: Option<(u64, std::time::Instant)>,
    pub last_latency_ms: Option<f64>,
    /// Show timings in the status bar (off for reproducible snapshots).
    pub show_timings: bool,
    /// Where the canvas was drawn last frame.
    pub canvas_rect: egui::Rect,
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
        let mut app = Self {
            doc: Document::built_in(),
            history: History::default(),
            cage: vec![],
            worker,
            generation: 0,
            solution: None,
            error: None,
            pending: vec![],
            view: ViewState {
                center: [0.0, 0.0],
                zoom: 100.0,
                fit_pending: true,
            },
            mode: Mode::Cage,
            quantity: Quantity::Tau,
            colormap: Colormap::Turbo,
            show_edges: true,
            per_triangle: false,
            show_cage: true,
            show_samples: false,
            show_zeros: true,
            texture: true,
            image: None,
            continuous: true,
            mesh: Arc::new(MeshData::default()),
            dragging: None,
            bound_text: Default::default(),
            worst_frame_ms: 0.0,
            last_frame_ms: 0.0,
            requested_at: None,
            last_latency_ms: None,
            show_timings: true,
            canvas_rect: egui::Rect::NOTHING,
            async_errors: Default::default(),
        };
        app.cage = app.doc.cage_vertices().unwrap_or_default();
        if let Some(p) = path {
            app.open(p);
        }
        app.sync_bound_text();
        app.request();
        app
    }

    /// Opens a scene or shape; on failure the current scene stays and the error is shown.
    pub fn open(&mut self, path: &Path) {
        match Document::open(path) {
            Ok(doc) => self.pending.push(Command::Load(Box::new(doc))),
            Err(e) => self.error = Some(e),
        }
    }

    fn sync_bound_text(&mut self) {
        let b = &self.doc.scene.bounds;
        self.bound_text = [
            format!("{}", b.sigma_min),
            format!("{}", b.sigma_max),
            format!("{}", b.k),
        ];
    }

    /// Sends the current scene to the worker.
    pub fn request(&mut self) {
        self.generation += 1;
        self.requested_at = Some((self.generation, std::time::Instant::now()));
        self.worker.request(Request {
            generation: self.generation,
            scene: self.doc.scene.clone(),
            base: self.doc.base.clone(),
            fresh: self.dragging.is_none(),
        });
    }

    /// Applies the queued commands; returns whether the document changed.
    pub fn apply_pending(&mut self) -> bool {
        let mut changed = false;
        for cmd in std::mem::take(&mut self.pending) {
            let mut next = self.doc.clone();
            match cmd.apply(&mut next, &self.cage) {
                Ok(()) => {
                    if matches!(cmd, Command::Load(_)) {
                        match next.cage_vertices() {
                            Ok(c) => self.cage = c,
                            Err(e) => {
                                self.error = Some(e);
                                continue;
                            }
                        }
                        self.view.fit_pending = true;
                        self.solution = None;
                        if next.scene.reference.uses_handles() {
                            self.mode = Mode::Points;
                        }
                    }
                    self.history.record(&self.doc, &cmd);
                    self.doc = next;
                    self.error = None;
                    changed = true;
                }
                Err(e) => self.error = Some(e),
            }
        }
        if changed {
            self.sync_bound_text();
        }
        changed
    }

    pub fn undo(&mut self) {
        if self.history.undo(&mut self.doc) {
            self.after_history();
        }
    }

    pub fn redo(&mut self) {
        if self.history.redo(&mut self.doc) {
            self.after_history();
        }
    }

    fn after_history(&mut self) {
        self.cage = self.doc.cage_vertices().unwrap_or_default();
        self.sync_bound_text();
        self.request();
    }

    /// Takes finished results from the worker.
    pub fn drain(&mut self) {
        for outcome in self.worker.poll() {
            match outcome {
                Outcome::Done(s) => {
                    if let Some((g, t)) = self.requested_at
                        && g == s.generation
                    {
                        self.last_latency_ms = Some(t.elapsed().as_secs_f64() * 1e3);
                    }
                    if s.generation == self.generation {
                        self.error = None;
                    }
                    self.solution = Some(s);
                    self.rebuild_mesh();
                }
                Outcome::Failed {
                    generation,
                    message,
                } => {
                    if generation == self.generation {
                        self.error =
                            Some(format!("solve failed (last valid result kept): {message}"));
                    }
                }
            }
        }
    }

    /// The values of the colormap quantity: per vertex (the smooth map), or per triangle (the
    /// affine maps of the exported mesh) when `per_triangle` is on.
    pub fn values(&self) -> Option<&[f32]> {
        let s = self.solution.as_ref()?;
        let d = if self.per_triangle {
            &s.per_triangle
        } else {
            &s.per_vertex
        };
        Some(match self.quantity {
            Quantity::Tau => &d.tau,
            Quantity::K => &d.k,
            Quantity::Sigma => &d.sigma,
            Quantity::BigSigma => &d.big_sigma,
        })
    }

    /// The value range of the legend: the bounds where they apply.
    pub fn value_range(&self) -> [f32; 2] {
        let b = &self.doc.scene.bounds;
        match self.quantity {
            Quantity::Tau => [1.0, b.sigma_max.max(1.0 / b.sigma_min) as f32],
            Quantity::K => [0.0, 1.0],
            Quantity::Sigma => [0.0, 1.0f32.max(b.sigma_min as f32 * 2.0)],
            Quantity::BigSigma => [0.0, b.sigma_max as f32],
        }
    }

    /// Rebuilds the GPU mesh from the current solution and quantity.
    pub fn rebuild_mesh(&mut self) {
        let Some(s) = &self.solution else { return };
        let values = self.values().unwrap_or(&[]).to_vec();
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for p in &s.source {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let vertex = |i: usize, v: f32| {
            let src = s.source[i];
            Vertex {
                position: s.deformed[i],
                uv: [
                    (src[0] - lo[0]) / (hi[0] - lo[0]).max(1e-9),
                    (src[1] - lo[1]) / (hi[1] - lo[1]).max(1e-9),
                ],
                value: if v.is_finite() { v } else { 1e3 },
            }
        };
        // Per triangle, each triangle gets its own three vertices (flat colours).
        let (vertices, indices) = if self.per_triangle {
            let vertices = s
                .triangles
                .iter()
                .zip(&values)
                .flat_map(|(t, &v)| t.map(|i| vertex(i as usize, v)))
                .collect();
            (vertices, (0..3 * s.triangles.len() as u32).collect())
        } else {
            let vertices = values
                .iter()
                .enumerate()
                .map(|(i, &v)| vertex(i, v))
                .collect();
            (vertices, s.triangles.iter().flatten().copied().collect())
        };
        let version = self.mesh.version.wrapping_add(1);
        self.mesh = Arc::new(MeshData {
            vertices,
            indices,
            version,
        });
    }

    /// Exports the deformed mesh as OBJ (the CLI's writer), `vt` = normalised source positions.
    pub fn export_obj(&self, path: &Path) -> Result<(), String> {
        let s = self.solution.as_ref().ok_or("nothing to export yet")?;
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
        let (lo, hi) = bdh_core::polygon::bounding_box(&src);
        let tc = bdh_core::obj::normalized_texcoords(&src, lo, hi);
        bdh_core::obj::write_obj_file(
            path,
            &format!("bdh editor: {} via {}", self.doc.scene.name, s.space.name()),
            &def,
            Some(&tc),
            &s.triangles,
        )
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
    }

    /// Loads a texture image (PNG or JPEG).
    pub fn load_image(&mut self, path: &Path) {
        match image::open(path) {
            Ok(img) => {
                let rgba = img.to_rgba8();
                let version = self.image.as_ref().map_or(1, |i| i.version + 1);
                self.image = Some(Arc::new(render::TextureImage {
                    width: rgba.width(),
                    height: rgba.height(),
                    rgba: rgba.into_raw(),
                    version,
                }));
                self.texture = true;
            }
            Err(e) => self.error = Some(format!("cannot read image {}: {e}", path.display())),
        }
    }

    /// Asks for a screenshot; the canvas part is saved as PNG when it arrives.
    pub fn export_png(&mut self, ctx: &egui::Context, path: std::path::PathBuf) {
        let errors = self.async_errors.clone();
        let repaint = ctx.clone();
        let (canvas, ppp) = (self.canvas_rect, ctx.pixels_per_point());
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

    fn handle_input(&mut self, ctx: &egui::Context) {
        if let Ok(mut slot) = self.async_errors.lock()
            && let Some(e) = slot.take()
        {
            self.error = Some(e);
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
            self.view.fit_pending = true;
        }
        for p in dropped {
            self.open(&p);
        }
    }

    /// One frame: input, panels, canvas, commands, results.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let start = std::time::Instant::now();
        let ctx = ui.ctx().clone();
        self.drain();
        self.handle_input(&ctx);
        crate::ui::show(self, ui);
        let dragging = self.dragging.is_some();
        if self.apply_pending() && (self.continuous || !dragging) {
            self.request();
        }
        self.last_frame_ms = start.elapsed().as_secs_f64() * 1e3;
        self.worst_frame_ms = self.worst_frame_ms.max(self.last_frame_ms);
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }
}
