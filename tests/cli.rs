//! End-to-end tests of the `bdh` command: exit codes, messages, and OBJ output read back with an
//! independent parser (tobj).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bdh(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bdh"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("bdh runs")
}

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
