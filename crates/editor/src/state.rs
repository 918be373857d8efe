//! What the editor shows and what the UI may ask of it. The UI reads an [`EditorState`] (the
//! document, its history, the last result, the error), changes its own [`UiState`]
//! (presentation settings, pan and zoom, the drag in progress, the bound fields' text) and pushes
//! [`Action`]s; the app ([`crate::app`]) owns both, applies the actions once per frame and talks
//! to the worker.

use std::path::PathBuf;
use std::sync::Arc;

use bdh_core::Complex64;

use crate::command::{Command, History};
use crate::document::Document;
pub use bdh_render::Quantity;
use bdh_render::ViewTransform;

use crate::render::{Colormap, MeshData, TextureImage};
use crate::worker::Solution;

/// Which handles the canvas drags.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Drag the Cauchy cage's vertices (reference = Cauchy cage deformation).
    Cage,
    /// Positional constraints: left-click adds, drag moves the target, right-click removes.
    Points,
}

/// Pan and zoom of the canvas, and whether it is to be fitted to the shape on the next frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewState {
    pub transform: ViewTransform,
    pub fit_pending: bool,
}

/// A handle being dragged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drag {
    Cage(usize),
    Handle(usize),
    Pan,
}

/// What the UI asks of the app: an edit, a step in the history, a file to open, save or
/// write, the end of a drag, or an error to show.
#[derive(Debug, Clone)]
pub enum Action {
    Edit(Command),
    Undo,
    Redo,
    Open(PathBuf),
    Save(PathBuf),
    ExportObj(PathBuf),
    ExportPng(PathBuf),
    /// Make the image the document's texture (an edit: saved with the scene, undoable).
    LoadImage(PathBuf),
    /// Back to the checkerboard (an edit).
    ClearImage,
    /// A drag ended; `moved` when it moved a handle (the result it ends on is a fresh
    /// projection's).
    EndDrag {
        moved: bool,
    },
    /// Run a baseline instead of the document's space (`None`: back to the space).
    SetMethod(Option<bdh_core::baselines::Method>),
    Error(String),
}

/// The frame and latency figures of the status bar.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameMetrics {
    /// Longest time spent in the app's frame function, and the last one's, in ms (the UI's own
    /// work: painting and presenting come after it).
    pub worst_frame_ms: f64,
    pub last_frame_ms: f64,
    /// Time between the starts of the last two frames, in ms: the frame's whole cost, painting
    /// and presenting included.
    pub frame_interval_ms: f64,
    /// Where the newest result's time went, from its request to the screen.
    pub latency: Option<Latency>,
}

/// A result's way from the request to the screen, in ms from the request: the worker took it
/// (`received`), sent its result (`sent`), the frame that took it in began (`drained`), and the
/// next frame began (`shown`: the frame with the result had been painted and presented).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Latency {
    pub received: f64,
    pub sent: f64,
    pub drained: f64,
    pub shown: Option<f64>,
}

impl Latency {
    /// The worker's own time: from taking the request to sending its result.
    pub fn worker(&self) -> f64 {
        self.sent - self.received
    }
}

/// The editor's state as the UI reads it; only the app changes it.
pub struct EditorState {
    pub(crate) doc: Document,
    pub(crate) history: History,
    /// The cage of the current document.
    pub(crate) cage: Vec<Complex64>,
    /// The last good result (kept on screen when a solve fails).
    pub(crate) solution: Option<Box<Solution>>,
    /// The last error, shown in the window.
    pub(crate) error: Option<String>,
    /// Why the document's texture image is not on screen, shown until the texture changes.
    pub(crate) texture_error: Option<String>,
    /// A texture image loaded from file, mapped by the source positions.
    pub(crate) image: Option<Arc<TextureImage>>,
    /// The mesh the renderer draws.
    pub(crate) mesh: Arc<MeshData>,
    /// Generation of the last request sent.
    pub(crate) generation: u64,
    pub(crate) metrics: FrameMetrics,
}

impl EditorState {
    pub fn doc(&self) -> &Document {
        &self.doc
    }

    pub fn cage(&self) -> &[Complex64] {
        &self.cage
    }

    pub fn solution(&self) -> Option<&Solution> {
        self.solution.as_deref()
    }

    /// The last error, else why the texture is not on screen.
    pub fn error(&self) -> Option<&String> {
        self.error.as_ref().or(self.texture_error.as_ref())
    }

    /// The texture image on screen, if one is loaded.
    pub fn texture_image(&self) -> Option<&TextureImage> {
        self.image.as_deref()
    }

    /// The values of `quantity`: per vertex (the smooth map), or per triangle (the affine maps
    /// of the exported mesh).
    pub fn values(&self, quantity: Quantity, per_triangle: bool) -> Option<&[f32]> {
        let s = self.solution.as_ref()?;
        let d = if per_triangle {
            &s.per_triangle
        } else {
            &s.per_vertex
        };
        Some(quantity.values(d))
    }

    /// The value range of the legend for `quantity`: the bounds where they apply.
    pub fn value_range(&self, quantity: Quantity) -> [f32; 2] {
        quantity.range(&self.doc.scene.bounds.bounds())
    }
}

/// The UI's own state: presentation settings, which change nothing but what is drawn, the
/// canvas's pan, zoom and drag, and the text of the bound fields.
pub struct UiState {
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
    /// Solve while dragging (else on release).
    pub continuous: bool,
    /// Show timings in the status bar (off for reproducible snapshots).
    pub show_timings: bool,
    pub view: ViewState,
    /// The baseline shown instead of the document's space (not part of the document).
    pub method: Option<bdh_core::baselines::Method>,
    pub dragging: Option<Drag>,
    /// Text of the bound fields.
    pub bound_text: [String; 3],
    /// Where the canvas was drawn last frame.
    pub canvas_rect: egui::Rect,
}

impl Default for UiState {
    fn default() -> Self {
        Self {
            mode: Mode::Cage,
            quantity: Quantity::Tau,
            colormap: Colormap::Turbo,
            show_edges: true,
            per_triangle: false,
            show_cage: true,
            show_samples: false,
            show_zeros: true,
            texture: true,
            continuous: true,
            show_timings: true,
            view: ViewState {
                transform: ViewTransform::default(),
                fit_pending: true,
            },
            method: None,
            dragging: None,
            bound_text: Default::default(),
            canvas_rect: egui::Rect::NOTHING,
        }
    }
}
