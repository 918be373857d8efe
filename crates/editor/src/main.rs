//! `editor [SCENE_OR_SHAPE]`: opens the built-in bar, or the given scene / shape file.

fn main() -> eframe::Result<()> {
    let path = std::env::args_os().nth(1).map(std::path::PathBuf::from);
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default()
            .with_title("bdh editor")
            .with_inner_size([1280.0, 800.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    eframe::run_native(
        "bdh editor",
        options,
        Box::new(move |cc| Ok(Box::new(editor::EditorApp::new(cc, path.as_deref())))),
    )
}
