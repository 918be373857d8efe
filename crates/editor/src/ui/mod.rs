//! egui panels and the canvas. They read the app's state and push [`crate::command::Command`]s;
//! they never call the solver.

pub mod canvas;
pub mod panel;

use crate::app::EditorApp;

/// The whole window: menu bar, side panel, status bar, canvas.
pub fn show(app: &mut EditorApp, ui: &mut egui::Ui) {
    egui::Panel::top("menu").show(ui, |ui| panel::menu_bar(app, ui));
    egui::Panel::bottom("status").show(ui, |ui| panel::status_bar(app, ui));
    egui::Panel::left("controls")
        .resizable(true)
        .default_size(280.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| panel::side_panel(app, ui));
        });
    egui::CentralPanel::default().show(ui, |ui| canvas::show(app, ui));
}
