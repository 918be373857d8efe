//! # editor
//!
//! The interactive editor of bdh: drag cage vertices or positional constraints and watch the
//! shape follow through the projection spaces of Levi & Weber 2016.
//!
//! - [`document`]: the scene being edited (exactly what is saved) and how shapes become scenes.
//! - [`command`]: every edit is a [`command::Command`]; undo/redo keeps document snapshots.
//! - [`worker`]: a named thread that builds the discretization once per shape and projects the
//!   newest request only, cancelling a running solve when a newer one arrives.
//! - [`render`]: the wgpu mesh pipeline (created once, buffers updated in `prepare`, drawn in
//!   `paint` through egui-wgpu's callback) with the distortion colormap.
//! - [`state`]: what the UI reads ([`state::EditorState`]), its own settings
//!   ([`state::UiState`]) and what it asks for ([`state::Action`]).
//! - [`ui`]: egui panels and the canvas. Widgets read the state and push actions; they never
//!   call the solver.
//! - [`app`]: the eframe application: owns the state and the worker, applies the actions.

pub mod app;
pub mod command;
pub mod document;
pub mod render;
pub mod state;
pub mod ui;
pub mod worker;

pub use app::EditorApp;
