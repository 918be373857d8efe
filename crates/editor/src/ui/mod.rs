//! egui panels and the canvas. They read the [`EditorState`], change the [`UiState`] and push
//! [`Action`]s; they never call the solver.

pub mod canvas;
pub mod panel;

use crate::state::{Action, EditorState, UiState};

/// The whole window: menu bar, side panel, status bar, canvas.
pub fn show(
    state: &EditorState,
    local: &mut UiState,
    actions: &mut Vec<Action>,
    ui: &mut egui::Ui,
) {
    egui::Panel::top("menu").show(ui, |ui| panel::menu_bar(state, local, actions, ui));
    egui::Panel::bottom("status").show(ui, |ui| panel::status_bar(state, local, ui));
    egui::Panel::left("controls")
        .resizable(true)
        .default_size(280.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical()
                .show(ui, |ui| panel::side_panel(state, local, actions, ui));
        });
    egui::CentralPanel::default().show(ui, |ui| canvas::show(state, local, actions, ui));
}
