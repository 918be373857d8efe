//! End-to-end tests of the `bdh` command: exit codes, messages, and OBJ output read back with an
//! independent parser (tobj).

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::bdh;

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn asset(name: &str) -> String {
    format!("assets/shapes/{name}")
}

#[test]
fn mesh_writes_an_obj_that_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let out: PathBuf = dir.path().join("bar.obj");
    let o = bdh(&[
        "mesh",
        &asset("bar.json"),
        "--triangles",
        "2000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("triangles (target 2000)"), "{text}");
    assert!(text.contains("cage: 25 vertices"), "{text}");

    let (models, _) = tobj::load_obj(
        &out,
        &tobj::LoadOptions {
            single_index: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(models.len(), 1);
    let m = &models[0].mesh;
    let nv = m.positions.len() / 3;
    let nt = m.indices.len() / 3;
    assert_eq!(m.texcoords.len() / 2, nv);
    assert!((1700..=2300).contains(&nt), "{nt} triangles");
    assert!(
        text.contains(&format!("{nv} vertices, {nt} triangles")),
        "{text}"
    );
    // Texture coordinates are the positions normalised to the bar's bounding box [0,6]x[0,1].
    for k in 0..nv {
        let (x, y) = (m.positions[3 * k] as f64, m.positions[3 * k + 1] as f64);
        assert!((m.texcoords[2 * k] as f64 - x / 6.0).abs() < 1e-5);
        assert!((m.texcoords[2 * k + 1] as f64 - y).abs() < 1e-5);
    }
    // Every face is counterclockwise.
    for t in m.indices.chunks(3) {
        let p = |i: u32| {
            (
                m.positions[3 * i as usize] as f64,
                m.positions[3 * i as usize + 1] as f64,
            )
        };
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        assert!((b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0) > 0.0);
    }
}

#[test]
fn mesh_accepts_obj_shapes() {
    let o = bdh(&["mesh", &asset("lshape.obj"), "--triangles", "300"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn info_reports_geometry_and_orientation() {
    let o = bdh(&["info", &asset("bar.json")]);
    assert!(o.status.success());
    let text = stdout(&o);
    assert!(text.contains("vertices: 4"), "{text}");
    assert!(text.contains("area: 6"), "{text}");
    assert!(text.contains("perimeter: 14"), "{text}");
    assert!(text.contains("bounding box: [0, 6] x [0, 1]"), "{text}");
    assert!(!text.contains("reversed"), "{text}");

    let dir = tempfile::tempdir().unwrap();
    let cw = dir.path().join("cw.json");
    std::fs::write(&cw, "[[0,0],[0,1],[1,1],[1,0]]").unwrap();
    let o = bdh(&["info", cw.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("reversed"), "{}", stdout(&o));
}

fn expect_bad_input(args: &[&str], needle: &str) {
    let o = bdh(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert!(
        stderr(&o).contains(needle),
        "{args:?}: expected '{needle}' in: {}",
        stderr(&o)
    );
}

#[test]
fn bad_input_exits_2_and_names_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_owned()
    };
    expect_bad_input(&["info", "no/such/file.json"], "cannot read");
    expect_bad_input(&["info", &write("x.txt", "")], "unsupported shape file");
    expect_bad_input(
        &["info", &write("bow.json", "[[0,0],[1,1],[1,0],[0,1]]")],
        "edge 0",
    );
    expect_bad_input(&["info", &write("two.json", "[[0,0],[1,1]]")], "at least 3");
    expect_bad_input(
        &["info", &write("big.json", "[[0,0],[1,0],[0,1e999]]")],
        "out of range",
    );
    expect_bad_input(
        &[
            "info",
            &write("nan.obj", "v 0 0\nv 1 0\nv nan 1\nf 1 2 3\n"),
        ],
        "vertex 2",
    );
    expect_bad_input(
        &["mesh", &write("bad.obj", "v 0 0\nv 1 0\nf 1 2 3\n")],
        "line 3",
    );
    expect_bad_input(
        &["mesh", &asset("bar.json"), "--triangles", "0"],
        "at least 1",
    );
    expect_bad_input(&["mesh", &asset("bar.json"), "--cage-offset=-1"], "offset");
    expect_bad_input(
        &["mesh", &asset("bar.json"), "--triangles", "many"],
        "invalid value",
    );
    assert!(Path::new(&asset("bar.json")).exists());
}

fn read_obj(path: &Path) -> tobj::Mesh {
    let (models, _) = tobj::load_obj(
        path,
        &tobj::LoadOptions {
            single_index: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(models.len(), 1);
    models.into_iter().next().unwrap().mesh
}

#[test]
fn project_writes_meshes_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    let o = bdh(&[
        "project",
        "assets/scenes/bar_bend.json",
        "--triangles",
        "2000",
        "--out",
        &p("out.obj"),
        "--reference-out",
        &p("ref.obj"),
        "--source-out",
        &p("src.obj"),
        "--report",
        &p("report.json"),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("result: bounds hold"), "{}", stdout(&o));
    let (out, refm, src) = (
        read_obj(Path::new(&p("out.obj"))),
        read_obj(Path::new(&p("ref.obj"))),
        read_obj(Path::new(&p("src.obj"))),
    );
    assert_eq!(out.indices, src.indices);
    assert_eq!(refm.indices, src.indices);
    assert_eq!(out.positions.len(), src.positions.len());
    assert_eq!(out.texcoords, src.texcoords);
    assert_eq!(out.texcoords.len() / 2, out.positions.len() / 3);
    assert_ne!(out.positions, src.positions);

    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("report.json")).unwrap()).unwrap();
    assert_eq!(report["space"], "h");
    assert_eq!(report["bounds"]["sigma_min"], 0.2);
    let sizes = &report["sizes"];
    assert_eq!(
        sizes["mesh_vertices"].as_u64().unwrap() as usize,
        src.positions.len() / 3
    );
    assert_eq!(
        sizes["mesh_triangles"].as_u64().unwrap() as usize,
        src.indices.len() / 3
    );
    assert_eq!(sizes["boundary_samples"], 300);
    assert!(sizes["cage_vertices"].as_u64().unwrap() >= 25);
    assert!(sizes["interior_samples"].as_u64().unwrap() > 1000);
    for key in ["reference", "solve", "integrate", "certificate", "total"] {
        assert!(report["timings_ms"][key].as_f64().unwrap() >= 0.0, "{key}");
    }
    assert_eq!(report["solver"]["status"], "solved");
    assert!(report["solver"]["iterations"].as_u64().unwrap() > 0);
    assert!(report["resampling_rounds"].as_u64().is_some());
    assert_eq!(report["reference_certificate"]["bounds_hold"], false);
    assert_eq!(report["certificate"]["bounds_hold"], true);
    assert_eq!(report["certificate"]["flipped_triangles"], 0);
    for key in ["sigma_min", "sigma_max", "k_max", "tau_max"] {
        assert!(report["certificate"][key].as_f64().is_some(), "{key}");
    }
    assert!(report["certificate"]["sigma_min"].as_f64().unwrap() >= 0.2 * (1.0 - 1e-4));
}

#[test]
fn project_exit_codes() {
    // The reference alone violates the bounds: solved (nothing to solve) but the certificate fails.
    let o = bdh(&[
        "project",
        "assets/scenes/bar_bend.json",
        "--space",
        "none",
        "--triangles",
        "500",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    expect_bad_input(
        &["project", "assets/scenes/bar_bend.json", "--k", "1.5"],
        "bounds",
    );
    let dir = tempfile::tempdir().unwrap();
    let scene = std::fs::read_to_string("assets/scenes/bar_bend.json").unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, scene.replace("\"samples\"", "\"sampels\"")).unwrap();
    expect_bad_input(&["project", bad.to_str().unwrap()], "sampels");
    std::fs::write(&bad, scene.replace("\"harmonic\"", "\"bezier\"")).unwrap();
    expect_bad_input(&["project", bad.to_str().unwrap()], "bezier");
    // The shape path is relative to the scene file, which now lives elsewhere.
    std::fs::write(&bad, &scene).unwrap();
    expect_bad_input(&["project", bad.to_str().unwrap()], "cannot read");
}

#[test]
fn project_through_the_log_spaces() {
    let dir = tempfile::tempdir().unwrap();
    for space in ["lnu", "lpsi"] {
        let report = dir.path().join(format!("{space}.json"));
        let o = bdh(&[
            "project",
            "assets/scenes/bar_bend.json",
            "--space",
            space,
            "--triangles",
            "1500",
            "--boundary-samples",
            "150",
            "--report",
            report.to_str().unwrap(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{space}: {}{}",
            stdout(&o),
            stderr(&o)
        );
        assert!(stdout(&o).contains("argument extraction"), "{}", stdout(&o));
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(r["space"], space);
        assert_eq!(r["certificate"]["bounds_hold"], true);
        assert!(r["zeros"].is_array() && r["winding_number"].is_i64(), "{r}");
        assert!(r["handle_errors"].is_array());
    }
}

/// Every reference kind loads from one of our scenes and projects in every space.
#[test]
fn every_reference_kind_projects_in_every_space() {
    for scene in [
        "bar_bend",
        "editor_default",
        "star_cage_pull",
        "fish_p2p",
        "spiral_arap",
        "lshape_arap",
        "bar_har_arap",
        "lshape_harmonic_coordinates",
    ] {
        for space in ["h", "lnu", "lpsi"] {
            let o = bdh(&[
                "project",
                &format!("assets/scenes/{scene}.json"),
                "--space",
                space,
                "--triangles",
                "800",
            ]);
            assert_eq!(
                o.status.code(),
                Some(0),
                "{scene} via {space}: {}{}",
                stdout(&o),
                stderr(&o)
            );
        }
    }
}

/// For every reference kind one of our scenes has a reference that violates the paper's bounds
/// (σ = 0.2, Σ = 5, k = 0.7), and the report says so.
#[test]
fn every_reference_kind_has_a_violating_scene() {
    let dir = tempfile::tempdir().unwrap();
    for (scene, kind) in [
        ("bar_bend", "harmonic"),
        ("star_cage_pull", "cage"),
        ("fish_p2p", "p2p"),
        ("lshape_arap", "arap"),
        ("bar_har_arap", "har_arap"),
        ("lshape_harmonic_coordinates", "harmonic_coordinates"),
    ] {
        let text = std::fs::read_to_string(format!("assets/scenes/{scene}.json")).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(json["reference"]["kind"], kind, "{scene}");
        assert_eq!(json["bounds"]["sigma_min"], 0.2, "{scene}");
        assert_eq!(json["bounds"]["sigma_max"], 5.0, "{scene}");
        assert_eq!(json["bounds"]["k"], 0.7, "{scene}");
        let report = dir.path().join(format!("{scene}.json"));
        let o = bdh(&[
            "project",
            &format!("assets/scenes/{scene}.json"),
            "--space",
            "none",
            "--triangles",
            "1500",
            "--report",
            report.to_str().unwrap(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(1),
            "{scene}: {}{}",
            stdout(&o),
            stderr(&o)
        );
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(r["certificate"]["bounds_hold"], false, "{scene}: {r}");
        assert!(r["certificate"]["worst"].is_object(), "{scene}: {r}");
    }
}

/// A reader that closes the pipe early (`bdh corpus run DIR | head -1`) ends the command
/// quietly by SIGPIPE, as with other command-line tools, not with a panic in `println!`.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_command_quietly() {
    use std::io::BufRead;
    use std::os::unix::process::ExitStatusExt;
    let dir = std::env::temp_dir().join(format!("bdh-pipe-{}", std::process::id()));
    let out = bdh(&[
        "corpus",
        "generate",
        "--seed",
        "3",
        "--n",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_bdh"))
        .args(["corpus", "run", dir.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("case"), "{first}");
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.signal(),
        Some(libc_sigpipe()),
        "{:?}",
        out.status
    );
    assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
}

/// SIGPIPE's number on Linux and the BSDs.
#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}

/// A scene's texture sets the exported `vt`: with the shared cages' convention
/// `u = 0.5 + 100 x / W`, `v = 0.5 + 100 y / H` for a 400 × 200 image, at every source vertex
/// (read back by tobj); a missing image is exit 2 naming it, before anything is computed.
#[test]
fn a_scene_texture_sets_the_exported_texture_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    image::RgbaImage::from_pixel(400, 200, image::Rgba([200, 100, 50, 255]))
        .save(p("bar.png"))
        .unwrap();
    let mut scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(asset("../scenes/bar_bend.json")).unwrap())
            .unwrap();
    let shape = std::fs::canonicalize(asset("bar.json")).unwrap();
    scene["shape"] = serde_json::json!({"file": shape.to_str().unwrap()});
    scene["texture"] = serde_json::json!({"image": "bar.png", "uv": {"kind": "pixels"}});
    scene["mesh"] = serde_json::json!({"triangles": 1000});
    std::fs::write(p("scene.json"), scene.to_string()).unwrap();
    let o = bdh(&["project", &p("scene.json"), "--source-out", &p("src.obj")]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let src = read_obj(Path::new(&p("src.obj")));
    assert_eq!(src.texcoords.len() / 2, src.positions.len() / 3);
    for (uv, xyz) in src.texcoords.chunks(2).zip(src.positions.chunks(3)) {
        let (u, v) = (0.5 + 100.0 * xyz[0] / 400.0, 0.5 + 100.0 * xyz[1] / 200.0);
        assert!(
            (uv[0] - u).abs() < 1e-5 && (uv[1] - v).abs() < 1e-5,
            "{uv:?} at {xyz:?}"
        );
    }
    scene["texture"] = serde_json::json!({"image": "missing.png"});
    std::fs::write(p("missing.json"), scene.to_string()).unwrap();
    let o = bdh(&["project", &p("missing.json")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("texture: cannot read"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("missing.png"), "{}", stderr(&o));
}
