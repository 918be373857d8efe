//! The editor driven as a person would, through egui_kittest with the wgpu renderer (llvmpipe
//! or lavapipe on machines without a GPU).

use std::time::{Duration, Instant};

use editor::EditorApp;
use editor::state::{Action, Mode};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

mod common;
use common::{harness, settle};

#[test]
fn starts_on_the_built_in_shape_and_switches_space() {
    let mut h = harness();
    h.get_by_label("space h");
    assert!(h.state().solution().unwrap().bounds_hold);
    h.get_by_label("Lψ").click();
    settle(&mut h);
    h.get_by_label("space lpsi");
    h.get_by_label("Lν").click();
    settle(&mut h);
    h.get_by_label("space lnu");
    h.get_by_label_contains("certificate: bounds hold");
}

#[test]
fn dragging_a_cage_vertex_deforms_and_undo_restores() {
    let mut h = harness();
    let before = h.state().solution().unwrap().deformed.clone();
    let original_scene = h.state().doc().scene.clone();
    let (start, end) = {
        let app = h.state();
        let target = app.doc().cage_targets().unwrap()[4];
        let p =
            editor::ui::canvas::to_screen(&app.ui_state().view, app.ui_state().canvas_rect, target);
        (p, p + egui::vec2(40.0, -30.0))
    };
    h.hover_at(start);
    h.step();
    h.drag_at(start);
    h.step();
    for k in 1..=8 {
        h.hover_at(start + (end - start) * (k as f32 / 8.0));
        h.step();
    }
    h.drop_at(end);
    settle(&mut h);
    let after = h.state().solution().unwrap().deformed.clone();
    assert_ne!(
        h.state().doc().scene,
        original_scene,
        "the drag edited the scene"
    );
    assert_ne!(after, before, "the deformed mesh changed");
    // Undo restores the scene exactly, and the mesh with it.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    settle(&mut h);
    assert_eq!(h.state().doc().scene, original_scene);
    assert_eq!(h.state().solution().unwrap().deformed, before);
}

#[test]
fn points_mode_adds_a_constraint_by_click() {
    let mut h = harness();
    h.state_mut().ui_state_mut().mode = Mode::Points;
    let count = h.state().doc().scene.handles.len();
    // Click on the deformed image of the source point (3, 0.5): the constraint's source is the
    // preimage of the click.
    let (p, image) = {
        let app = h.state();
        let s = app.solution().unwrap();
        let v = s
            .source
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let d = |p: &[f32; 2]| (p[0] - 3.0).powi(2) + (p[1] - 0.5).powi(2);
                d(a.1).total_cmp(&d(b.1))
            })
            .unwrap()
            .0;
        let image = [s.deformed[v][0] as f64, s.deformed[v][1] as f64];
        (
            editor::ui::canvas::to_screen(&app.ui_state().view, app.ui_state().canvas_rect, image),
            s.source[v],
        )
    };
    h.hover_at(p);
    h.step();
    h.drag_at(p);
    h.step();
    h.drop_at(p);
    settle(&mut h);
    let handles = &h.state().doc().scene.handles;
    assert_eq!(handles.len(), count + 1);
    let added = handles.last().unwrap().source;
    let d = ((added[0] - image[0] as f64).powi(2) + (added[1] - image[1] as f64).powi(2)).sqrt();
    assert!(d < 0.05, "source {added:?} should be near {image:?}");
    // Right-click on it removes it again.
    h.hover_at(p);
    h.step();
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: p,
            button: egui::PointerButton::Secondary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        h.step();
    }
    settle(&mut h);
    assert_eq!(h.state().doc().scene.handles.len(), count);
}

#[test]
fn a_bad_file_shows_an_error_and_keeps_the_scene() {
    let mut h = harness();
    let scene = h.state().doc().scene.clone();
    let dir = std::env::temp_dir().join(format!("bdh-editor-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bowtie.json");
    std::fs::write(&bad, "[[0,0],[1,1],[1,0],[0,1]]").unwrap();
    h.state_mut().open(&bad);
    h.step();
    h.step();
    h.get_by_label_contains("intersect");
    assert_eq!(h.state().doc().scene, scene);
    let missing = dir.join("missing.json");
    h.state_mut().open(&missing);
    h.step();
    h.get_by_label_contains("cannot read");
    assert_eq!(h.state().doc().scene, scene);
}

#[test]
fn bounds_typed_into_the_fields_are_applied() {
    let mut h = harness();
    let field = h.get_by_label("sigma min");
    field.focus();
    h.step();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.step();
    h.get_by_label("sigma min").type_text("0.35");
    h.step();
    h.key_press(egui::Key::Enter);
    settle(&mut h);
    assert_eq!(h.state().doc().scene.bounds.sigma_min, 0.35);
    assert!(
        h.state().solution().unwrap().certificate.contains("σ_min"),
        "certified again"
    );
}

#[test]
fn window_snapshot() {
    let mut h = harness();
    h.snapshot("editor_built_in");
}

#[test]
fn export_png_and_obj_of_the_canvas() {
    let mut h = harness();
    let dir = std::env::temp_dir().join(format!("bdh-editor-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("canvas.png");
    let ctx = h.ctx.clone();
    h.state_mut().export_png(&ctx, png.clone());
    for _ in 0..4 {
        h.step();
    }
    let img = image::open(&png).expect("the PNG was written").to_rgba8();
    let canvas = h.state().ui_state().canvas_rect;
    let ppp = ctx.pixels_per_point();
    assert_eq!(img.width(), (canvas.width() * ppp) as u32);
    assert_eq!(img.height(), (canvas.height() * ppp) as u32);
    // The mesh is on it: some pixels are not the canvas background.
    let background = img.get_pixel(2, 2).0;
    assert!(img.pixels().filter(|p| p.0 != background).count() > 1000);
    let obj = dir.join("mesh.obj");
    h.state().export_obj(&obj).unwrap();
    let text = std::fs::read_to_string(&obj).unwrap();
    let s = h.state().solution().unwrap();
    assert_eq!(
        text.lines().filter(|l| l.starts_with("v ")).count(),
        s.deformed.len()
    );
    assert_eq!(
        text.lines().filter(|l| l.starts_with("vt ")).count(),
        s.deformed.len()
    );
    assert_eq!(
        text.lines().filter(|l| l.starts_with("f ")).count(),
        s.triangles.len()
    );
}

/// Every reference kind of the panel gives a certified result, and moving a handle or a cage
/// vertex changes it.
#[test]
fn every_reference_kind_in_the_panel_solves() {
    use editor::command::Command;
    let mut h = harness();
    for (step, (label, kind)) in [
        ("harmonic ARAP", "har_arap"),
        ("ARAP", "arap"),
        ("point-to-point", "p2p"),
        ("harmonic coordinates", "harmonic_coordinates"),
        ("cage deformation", "cage"),
    ]
    .into_iter()
    .enumerate()
    {
        let shift = 0.1 * (step + 1) as f64;
        h.get_by_label(label).click();
        settle(&mut h);
        assert_eq!(h.state().doc().scene.reference.kind(), kind);
        assert!(
            h.state().error().is_none(),
            "{label}: {:?}",
            h.state().error()
        );
        let before = h.state().solution().unwrap().deformed.clone();
        let command = if h.state().doc().scene.reference.uses_handles() {
            Command::MoveHandle {
                index: 1,
                target: [4.0 + shift, 2.0],
            }
        } else {
            let z = h.state().cage()[3];
            Command::MoveCageTarget {
                index: 3,
                target: [z.re + 0.3, z.im + shift],
            }
        };
        h.state_mut().act(Action::Edit(command));
        settle(&mut h);
        let s = h.state().solution().unwrap();
        assert!(
            h.state().error().is_none(),
            "{label}: {:?}",
            h.state().error()
        );
        assert!(s.deformed != before, "{label}: the edit changed nothing");
        assert!(s.bounds_hold, "{label}: {}", s.certificate);
    }
}

/// A test's scratch folder.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("bdh-editor-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A file on disk as the windowing integration hands it to egui.
#[derive(Debug)]
struct DroppedPath(std::path::PathBuf);

impl egui::DroppedFile for DroppedPath {
    fn path(&self) -> &std::path::Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

/// Drops `path` on the window, as a file manager does.
fn drop_file(h: &mut Harness<'static, EditorApp>, path: &std::path::Path) {
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(DroppedPath(path.to_path_buf())));
    h.step();
    h.step();
}

/// Files dropped on the window open like File → Open: garbage, an oversized file and a bowtie
/// are refused with the error shown and the document and its result kept; a valid scene
/// replaces the document.
#[test]
fn a_dropped_file_opens_or_is_refused_keeping_the_document() {
    let mut h = harness();
    let scene = h.state().doc().scene.clone();
    let result = h.state().solution().unwrap().deformed.clone();
    let dir = scratch("drop");
    let garbage = dir.join("garbage.obj");
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let bytes: Vec<u8> = (0..4096)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    std::fs::write(&garbage, bytes).unwrap();
    let huge = dir.join("huge.json");
    std::fs::File::create(&huge)
        .unwrap()
        .set_len(bdh_core::limits::MAX_FILE_BYTES + 1)
        .unwrap();
    let bowtie = dir.join("bowtie.json");
    std::fs::write(&bowtie, "[[0,0],[1,1],[1,0],[0,1]]").unwrap();
    for (file, says) in [
        (&garbage, "garbage.obj"),
        (&huge, "file's size"),
        (&bowtie, "intersect"),
    ] {
        drop_file(&mut h, file);
        let error = h.state().error().cloned().unwrap_or_default();
        assert!(error.contains(says), "{}: {error}", file.display());
        h.get_by_label_contains(says);
        assert_eq!(
            h.state().doc().scene,
            scene,
            "{} kept the document",
            file.display()
        );
        let s = h.state().solution().unwrap();
        assert_eq!(s.deformed, result, "{} kept the result", file.display());
    }
    let valid = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/scenes/star_cage_pull.json");
    drop_file(&mut h, &valid);
    settle(&mut h);
    let app = h.state();
    assert!(app.error().is_none(), "{:?}", app.error());
    assert_eq!(app.doc().path.as_deref(), Some(valid.as_path()));
    assert_ne!(app.doc().scene, scene);
    assert!(app.solution().unwrap().bounds_hold);
}

/// A request the worker cannot solve (here one it refuses: more triangles than
/// `limits::MAX_TRIANGLES`, which the panel's own commands never send) leaves the last valid
/// result on screen with the reason shown; the next solvable edit clears the error.
#[test]
fn a_solve_that_fails_keeps_the_last_result_and_says_why() {
    let mut h = harness();
    let good = h.state().solution().unwrap().clone();
    let mesh = h.state().doc().scene.mesh.clone();
    h.state_mut()
        .act(Action::Edit(editor::command::Command::SetTriangles(
            1_000_000_000,
        )));
    let deadline = Instant::now() + Duration::from_secs(60);
    while h.state().error().is_none() {
        assert!(Instant::now() < deadline, "the failure was not reported");
        h.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    h.step();
    let error = h.state().error().cloned().unwrap();
    assert!(error.contains("last valid result kept"), "{error}");
    assert!(error.contains("triangle count"), "{error}");
    h.get_by_label_contains("last valid result kept");
    let kept = h.state().solution().unwrap();
    assert_eq!(kept.generation, good.generation);
    assert_eq!(kept.deformed, good.deformed);
    h.state_mut().undo();
    assert_eq!(h.state().doc().scene.mesh, mesh);
    settle(&mut h);
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
    assert!(h.state().solution().unwrap().bounds_hold);
}

/// A minute of random drags of random cage vertices, with the space switched between drags:
/// no panic, every result that reaches the screen holds the bounds at its samples, and every
/// drag ends on a result proved on the boundary.
#[test]
fn a_minute_of_random_drags_shows_only_certified_results() {
    use bdh_core::spaces::Space;
    use editor::command::Command;
    let mut h = harness();
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut random = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let home = h.state().doc().cage_targets().unwrap().to_vec();
    let start = Instant::now();
    let (mut shown, mut drags) = (0, 0);
    let mut last_seen = h.state().solution().unwrap().generation;
    let mut check = |h: &Harness<'static, EditorApp>| {
        let s = h.state().solution().unwrap();
        if s.generation != last_seen {
            last_seen = s.generation;
            shown += 1;
            assert!(
                s.bounds_hold,
                "generation {}: {}",
                s.generation, s.certificate
            );
        }
        assert!(h.state().error().is_none(), "{:?}", h.state().error());
    };
    while start.elapsed() < Duration::from_secs(60) {
        let space = [Space::H, Space::Lpsi, Space::Lnu][(random() * 3.0) as usize % 3];
        if space != h.state().doc().scene.space {
            h.state_mut().act(Action::Edit(Command::SetSpace(space)));
            settle(&mut h);
            check(&h);
        }
        let index = (random() * home.len() as f64) as usize % home.len();
        let (from, to) = {
            let app = h.state();
            let now = app.doc().cage_targets().unwrap()[index];
            // A move of up to half a unit, pulled back towards where the vertex started.
            let goal = [
                now[0] + random() - 0.5 + 0.3 * (home[index][0] - now[0]),
                now[1] + random() - 0.5 + 0.3 * (home[index][1] - now[1]),
            ];
            (
                editor::ui::canvas::to_screen(
                    &app.ui_state().view,
                    app.ui_state().canvas_rect,
                    now,
                ),
                editor::ui::canvas::to_screen(
                    &app.ui_state().view,
                    app.ui_state().canvas_rect,
                    goal,
                ),
            )
        };
        h.hover_at(from);
        h.step();
        h.drag_at(from);
        h.step();
        let steps = 4 + (random() * 12.0) as usize;
        for k in 1..=steps {
            h.hover_at(from + (to - from) * (k as f32 / steps as f32));
            h.step();
            check(&h);
            std::thread::sleep(Duration::from_millis((random() * 30.0) as u64));
        }
        h.drop_at(to);
        settle(&mut h);
        check(&h);
        drags += 1;
        let s = h.state().solution().unwrap();
        assert!(
            s.certificate.contains("bounds proved"),
            "drag {drags} ended unproved: {}",
            s.certificate
        );
    }
    assert!(drags >= 5, "only {drags} drags in a minute");
    assert_ne!(
        h.state().doc().cage_targets().unwrap(),
        &home[..],
        "the drags moved the cage"
    );
    eprintln!("{drags} drags, {shown} results shown");
}

/// A document whose values lie outside the panel sliders' ranges (50k triangles, |A| 3000,
/// σ 0.005, Σ 20) is shown as it is: drawing the panel neither edits it nor records an undo step.
#[test]
fn values_beyond_the_sliders_ranges_are_not_rewritten() {
    use editor::command::Command;
    let mut h = harness();
    let mut doc = h.state().doc().clone();
    doc.scene.mesh = Some(bdh_core::scene::MeshSpec { triangles: 50_000 });
    doc.scene.samples = Some(bdh_core::scene::SamplesSpec { boundary: 3000 });
    doc.scene.bounds = bdh_core::scene::BoundsSpec {
        sigma_min: 0.005,
        sigma_max: 20.0,
        k: 0.995,
    };
    h.state_mut()
        .act(Action::Edit(Command::Load(Box::new(doc.clone()))));
    settle(&mut h);
    h.run_steps(4);
    assert_eq!(h.state().doc().scene, doc.scene);
    h.state_mut().undo();
    h.run_steps(2);
    assert_ne!(
        h.state().doc().scene,
        doc.scene,
        "one undo leaves the loaded scene"
    );
}

/// A scene's texture is loaded with the scene; a missing image is an error shown beside the
/// scene, which opens with the checkerboard; "Load image…" makes an image the document's
/// texture (relative to the scene's folder), and undo takes it back.
#[test]
fn a_scene_texture_loads_and_a_missing_one_keeps_the_scene() {
    let mut h = harness();
    let dir = scratch("texture");
    image::RgbaImage::from_pixel(64, 32, image::Rgba([40, 160, 90, 255]))
        .save(dir.join("tex.png"))
        .unwrap();
    let mut scene: serde_json::Value = serde_json::from_str(editor::document::BUILT_IN).unwrap();
    scene["texture"] = serde_json::json!({"image": "tex.png", "uv": {"kind": "pixels"}});
    std::fs::write(dir.join("textured.json"), scene.to_string()).unwrap();
    scene["texture"] = serde_json::json!({"image": "nope.png"});
    std::fs::write(dir.join("missing.json"), scene.to_string()).unwrap();

    h.state_mut().open(&dir.join("textured.json"));
    settle(&mut h);
    let image = h
        .state()
        .state()
        .texture_image()
        .expect("the texture is loaded");
    assert_eq!((image.width, image.height), (64, 32));
    assert!(h.state().error().is_none(), "{:?}", h.state().error());

    h.state_mut().open(&dir.join("missing.json"));
    settle(&mut h);
    let error = h.state().error().cloned().unwrap_or_default();
    assert!(
        error.contains("texture: cannot read") && error.contains("nope.png"),
        "{error}"
    );
    assert_eq!(
        h.state().doc().path.as_deref(),
        Some(dir.join("missing.json").as_path())
    );
    assert!(h.state().state().texture_image().is_none());
    assert!(h.state().solution().is_some_and(|s| s.bounds_hold));

    h.state_mut().act(Action::LoadImage(dir.join("tex.png")));
    h.run_steps(2);
    let texture = h.state().doc().scene.texture.clone().expect("a texture");
    assert_eq!(texture.image, "tex.png");
    assert!(h.state().state().texture_image().is_some());
    h.state_mut().undo();
    h.run_steps(2);
    assert_eq!(
        h.state().doc().scene.texture.as_ref().unwrap().image,
        "nope.png"
    );
    assert!(h.state().state().texture_image().is_none());
}

/// A shared cage opens with its own image as the texture (the cages' pixel convention): the
/// image is loaded at its size, nothing is reported wrong, and the canvas shows it (turning the
/// texture off changes most of the mesh's pixels). No snapshot is kept: the picture is the
/// shared data's, which stays out of the repository; it is written to the temporary folder to
/// look at.
#[test]
fn a_shared_cage_opens_with_its_image() {
    let folder =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/cages/elephant");
    let Ok(text) = std::fs::read_to_string(folder.join("scene.json")) else {
        eprintln!("../shared/cages not present; skipping");
        return;
    };
    let dir = scratch("shared-texture");
    let mut scene: serde_json::Value = serde_json::from_str(&text).unwrap();
    let image = folder.join("image.png").canonicalize().unwrap();
    scene["texture"] = serde_json::json!({"image": image, "uv": {"kind": "pixels"}});
    scene["space"] = serde_json::json!("h");
    scene["samples"] = serde_json::json!({"boundary": 400});
    std::fs::write(dir.join("elephant.json"), scene.to_string()).unwrap();
    let mut h = harness();
    h.state_mut().open(&dir.join("elephant.json"));
    settle(&mut h);
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
    let (w, hgt) = image::image_dimensions(&image).unwrap();
    let loaded = h
        .state()
        .state()
        .texture_image()
        .expect("the image is loaded");
    assert_eq!((loaded.width, loaded.height), (w, hgt));
    let textured = h.render().unwrap();
    textured.save(dir.join("elephant.png")).unwrap();
    h.state_mut().ui_state_mut().texture = false;
    h.run_steps(2);
    let plain = h.render().unwrap();
    let rect = h.state().ui_state().canvas_rect;
    let ppp = textured.width() as f32 / 1280.0;
    let (mut differ, mut total) = (0usize, 0usize);
    for y in (rect.top() * ppp) as u32..(rect.bottom() * ppp) as u32 {
        for x in (rect.left() * ppp) as u32..(rect.right() * ppp) as u32 {
            let (a, b) = (textured.get_pixel(x, y).0, plain.get_pixel(x, y).0);
            if a != b {
                total += 1;
                if (0..3).any(|k| a[k].abs_diff(b[k]) > 24) {
                    differ += 1;
                }
            }
        }
    }
    assert!(
        total > 10_000,
        "the mesh covers the canvas: {total} pixels change"
    );
    assert!(
        differ * 2 > total,
        "the image shows: {differ} of {total} pixels differ"
    );
    eprintln!(
        "the elephant with its image: {}",
        dir.join("elephant.png").display()
    );
}

/// The texture's round trip: a scene with an image and the pixel convention opens in the
/// editor, is saved under a new name with its texture (the image's path relative to the new
/// folder), opens again with the image, and its exported OBJ carries `vt = (0.5 + 100 x / W,
/// 0.5 + 100 y / H)` of each source vertex, read back by tobj.
#[test]
fn a_texture_goes_from_scene_to_editor_to_saved_scene_to_obj() {
    let mut h = harness();
    let dir = scratch("texture-round-trip");
    let (w, hgt) = (64u32, 32u32);
    image::RgbaImage::from_pixel(w, hgt, image::Rgba([200, 120, 40, 255]))
        .save(dir.join("tex.png"))
        .unwrap();
    let mut scene: serde_json::Value = serde_json::from_str(editor::document::BUILT_IN).unwrap();
    scene["texture"] = serde_json::json!({"image": "tex.png", "uv": {"kind": "pixels"}});
    std::fs::write(dir.join("textured.json"), scene.to_string()).unwrap();
    h.state_mut().open(&dir.join("textured.json"));
    settle(&mut h);
    std::fs::create_dir_all(dir.join("saved")).unwrap();
    let saved = dir.join("saved/again.json");
    h.state_mut().act(Action::Save(saved.clone()));
    h.run_steps(2);
    let text: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert_eq!(
        text["texture"]["image"], "../tex.png",
        "{}",
        text["texture"]
    );
    assert_eq!(text["texture"]["uv"]["kind"], "pixels");

    h.state_mut().open(&saved);
    settle(&mut h);
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
    let image = h.state().state().texture_image().expect("the image again");
    assert_eq!((image.width, image.height), (w, hgt));
    let obj = dir.join("mesh.obj");
    h.state().export_obj(&obj).unwrap();
    let (models, _) = tobj::load_obj(&obj, &tobj::LoadOptions::default()).unwrap();
    let mesh = &models[0].mesh;
    let s = h.state().solution().unwrap();
    assert_eq!(mesh.texcoords.len(), 2 * s.source.len());
    assert_eq!(mesh.texcoord_indices, mesh.indices, "vt i goes with v i");
    for (i, p) in s.source.iter().enumerate() {
        let want = [
            0.5 + 100.0 * p[0] as f64 / w as f64,
            0.5 + 100.0 * p[1] as f64 / hgt as f64,
        ];
        for (k, want) in want.into_iter().enumerate() {
            let got = mesh.texcoords[2 * i + k] as f64;
            assert!((got - want).abs() < 1e-4, "vertex {i}: {got} vs {want}");
        }
    }
}

/// A baseline chosen in the space selector replaces the space's result, says that it
/// guarantees nothing and what its report measured, and choosing a space brings the projection
/// back.
#[test]
fn a_baseline_replaces_the_projection_until_a_space_is_chosen() {
    let mut h = harness();
    h.state_mut().act(Action::SetMethod(Some(
        bdh_core::baselines::Method::Kovalsky15,
    )));
    settle(&mut h);
    let s = h.state().solution().unwrap();
    assert_eq!(s.method, Some(bdh_core::baselines::Method::Kovalsky15));
    assert!(s.status.starts_with("kovalsky15"), "{}", s.status);
    assert!(s.certificate.contains("no guarantee"), "{}", s.certificate);
    assert!(
        s.certificate.contains("turning number"),
        "{}",
        s.certificate
    );
    assert_eq!(s.per_vertex.tau.len(), s.source.len());
    h.get_by_label("kovalsky15");
    h.state_mut().act(Action::SetMethod(None));
    settle(&mut h);
    let s = h.state().solution().unwrap();
    assert_eq!(s.method, None);
    assert!(s.bounds_hold, "{}", s.certificate);
}
