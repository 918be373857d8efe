//! Malformed input and requests beyond the resource limits (`bdh_core::limits`), through the
//! `bdh` command: each kind is refused with exit 2 and a message that names the problem, before
//! anything large is allocated (the whole table runs in seconds).

use std::path::Path;

use serde_json::{Value, json};

mod common;
use common::bdh;

/// A small valid scene: a 2 × 1 rectangle under a point-to-point reference.
fn scene() -> Value {
    json!({
        "format": "bdh-scene/1",
        "name": "hostile",
        "shape": {"points": [[0, 0], [2, 0], [2, 1], [0, 1]]},
        "mesh": {"triangles": 500},
        "reference": {"kind": "p2p"},
        "handles": [
            {"source": [0.5, 0.5], "target": [0.5, 0.6]},
            {"source": [1.5, 0.5], "target": [1.6, 0.5]}
        ],
        "bounds": {"sigma_min": 0.3, "sigma_max": 3.0, "k": 0.5},
        "samples": {"boundary": 300}
    })
}

/// `v` with the value at `path` (object keys, or indices into arrays) set to `value`.
fn with(mut v: Value, path: &[&str], value: Value) -> Value {
    let mut at = &mut v;
    for key in path {
        at = match key.parse::<usize>() {
            Ok(i) if at.is_array() => &mut at[i],
            _ => &mut at[*key],
        };
    }
    *at = value;
    v
}

/// What a case feeds `bdh`: a shape file for `info`, or a scene (its text) for `project`.
enum Input {
    Shape(&'static str, Vec<u8>),
    Scene(String),
    Args(Vec<&'static str>),
}

fn ring(n: usize, radius: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            [1.0 + radius * t.cos(), 0.5 + radius * t.sin()]
        })
        .collect()
}

/// A case: its name, what it feeds `bdh`, and a fragment of the message it must give.
type Case = (&'static str, Input, &'static str);

/// Malformed shape files and shapes beyond the limits.
fn shape_cases() -> Vec<Case> {
    use Input::*;
    let huge_polygon: Vec<[f64; 2]> = ring(25_000, 1.0);
    let mut big_file = b"[[0,0],[1,0],[0,1]]".to_vec();
    big_file.resize(33 << 20, b' ');
    vec![
        // Shapes.
        (
            "missing shape file",
            Args(vec!["info", "no/such/file.json"]),
            "cannot read",
        ),
        (
            "unknown extension",
            Shape("shape.txt", b"[[0,0],[1,0],[0,1]]".to_vec()),
            "unsupported shape file",
        ),
        (
            "bowtie",
            Shape("bow.json", b"[[0,0],[1,1],[1,0],[0,1]]".to_vec()),
            "intersect",
        ),
        (
            "two points",
            Shape("two.json", b"[[0,0],[1,1]]".to_vec()),
            "at least 3",
        ),
        (
            "one point repeated",
            Shape("same.json", b"[[1,1],[1,1],[1,1],[1,1]]".to_vec()),
            "at least 3",
        ),
        (
            "collinear points folding back",
            Shape("line.json", b"[[0,0],[1,1],[2,2],[3,3]]".to_vec()),
            "intersect",
        ),
        (
            "NaN coordinate in OBJ",
            Shape("nan.obj", b"v 0 0\nv 1 0\nv nan 1\nf 1 2 3\n".to_vec()),
            "vertex 2",
        ),
        (
            "number out of range",
            Shape("inf.json", b"[[0,0],[1,0],[0,1e999]]".to_vec()),
            "out of range",
        ),
        (
            "truncated JSON shape",
            Shape("cut.json", b"[[0,0],[1,0],".to_vec()),
            "invalid JSON shape",
        ),
        (
            "random bytes as JSON",
            Shape("noise.json", vec![0x8f, 0x00, 0xff, 0x13, 0x7b, 0x22]),
            "did not contain valid UTF-8",
        ),
        (
            "JSON of the wrong shape",
            Shape("obj.json", br#"{"vertices": 3}"#.to_vec()),
            "invalid JSON shape",
        ),
        (
            "OBJ index out of range",
            Shape("far.obj", b"v 0 0\nv 1 0\nv 0 1\nf 1 2 9\n".to_vec()),
            "line 4",
        ),
        (
            "OBJ without a face",
            Shape("empty.obj", b"v 0 0\nv 1 0\nv 0 1\n".to_vec()),
            "invalid OBJ shape",
        ),
        (
            "broken SVG",
            Shape(
                "cut.svg",
                b"<svg xmlns='http://www.w3.org/2000/svg'><path d='M 0 0 L".to_vec(),
            ),
            "invalid SVG shape",
        ),
        (
            "SVG arc of radius 6.7e31 (found by fuzzing: minutes of flattening)",
            Shape(
                "arc.svg",
                b"<svg xmlns='http://www.w3.org/2000/svg'><path d='M 42 60 a 50300 10300 115 1 066666666666666666666666666666666 05 0Z'/></svg>".to_vec(),
            ),
            "is outside \u{b1}1e7",
        ),
        (
            "SVG without a path",
            Shape(
                "none.svg",
                b"<svg xmlns='http://www.w3.org/2000/svg'></svg>".to_vec(),
            ),
            "invalid SVG shape",
        ),
        (
            "too many polygon vertices",
            Shape("huge.json", serde_json::to_vec(&huge_polygon).unwrap()),
            "the polygon's vertex count is 25000, above the limit of 20000",
        ),
        (
            "file too large",
            Shape("big.json", big_file),
            "the file's size in bytes is 34603008, above the limit of 33554432",
        ),
    ]
}

/// Malformed scenes.
fn scene_cases() -> Vec<Case> {
    use Input::*;
    let s = |v: Value| Scene(v.to_string());
    let base = scene();
    vec![
        // Scenes.
        (
            "wrong format",
            s(with(base.clone(), &["format"], json!("bdh-scene/9"))),
            "unsupported scene format",
        ),
        (
            "unknown field",
            s(with(base.clone(), &["sampels"], json!(3))),
            "unknown field `sampels`",
        ),
        (
            "truncated scene",
            Scene(base.to_string()[..60].to_string()),
            "invalid scene",
        ),
        (
            "σ above Σ",
            s(with(base.clone(), &["bounds", "sigma_min"], json!(4.0))),
            "bounds: need 0 < sigma_min <= sigma_max",
        ),
        (
            "σ zero",
            s(with(base.clone(), &["bounds", "sigma_min"], json!(0.0))),
            "bounds: need",
        ),
        (
            "negative σ",
            s(with(base.clone(), &["bounds", "sigma_min"], json!(-1.0))),
            "bounds: need",
        ),
        (
            "k one",
            s(with(base.clone(), &["bounds", "k"], json!(1.0))),
            "bounds: need",
        ),
        (
            "two boundary samples",
            s(with(base.clone(), &["samples", "boundary"], json!(2))),
            "at least 3 samples, got 2",
        ),
        (
            "zero triangles",
            s(with(base.clone(), &["mesh", "triangles"], json!(0))),
            "at least 1",
        ),
    ]
}

/// Scenes beyond the limits.
fn limit_cases() -> Vec<Case> {
    use Input::*;
    let s = |v: Value| Scene(v.to_string());
    let base = scene();
    vec![
        (
            "a billion triangles",
            s(with(
                base.clone(),
                &["mesh", "triangles"],
                json!(1_000_000_000u64),
            )),
            "the target triangle count is 1000000000, above the limit of 200000",
        ),
        (
            "a billion boundary samples",
            s(with(
                base.clone(),
                &["samples", "boundary"],
                json!(1_000_000_000u64),
            )),
            "|A| is 1000000000, above the limit of 20000",
        ),
        (
            "an explicit cage of 200,000 vertices",
            s(with(
                base.clone(),
                &["cage"],
                json!({"points": ring(200_000, 2.0)}),
            )),
            "the cage's vertex count is 200000, above the limit of 5000",
        ),
        (
            "a million cage vertices asked for",
            s(with(
                base.clone(),
                &["cage"],
                json!({"min_vertices": 1_000_000}),
            )),
            "the requested cage vertex count is 1000000",
        ),
        (
            "too much memory together",
            s(with(
                with(base.clone(), &["mesh", "triangles"], json!(150_000)),
                &["cage"],
                json!({"min_vertices": 1000}),
            )),
            "the estimated memory of the Cauchy matrices",
        ),
    ]
}

/// Scenes with invalid values: handles, anchors and bounds.
fn value_cases() -> Vec<Case> {
    use Input::*;
    let s = |v: Value| Scene(v.to_string());
    let base = scene();
    vec![
        (
            "too many handles",
            s(with(
                base.clone(),
                &["handles"],
                json!(vec![
                    json!({"source": [1.0, 0.5], "target": [1.0, 0.5]});
                    1001
                ]),
            )),
            "the handle count is 1001, above the limit of 1000",
        ),
        (
            "handle outside the shape",
            s(with(
                base.clone(),
                &["handles", "0", "source"],
                json!([5.0, 5.0]),
            )),
            "handle 0: source (5, 5) lies outside the shape",
        ),
        (
            "anchor outside the shape",
            s(with(base.clone(), &["anchor"], json!([-1.0, 0.5]))),
            "anchor (-1, 0.5) lies outside the shape",
        ),
        (
            "negative cage offset",
            s(with(base.clone(), &["cage"], json!({"offset": -0.01}))),
            "offset must be positive",
        ),
        (
            "cage that misses the shape",
            s(with(
                base.clone(),
                &["cage"],
                json!({"points": ring(32, 0.3)}),
            )),
            "not strictly inside the cage",
        ),
        (
            "cage points and offset both",
            s(with(
                base.clone(),
                &["cage"],
                json!({"points": ring(32, 2.0), "offset": 0.01}),
            )),
            "not both",
        ),
        (
            "cage targets of the wrong count",
            s(with(
                base.clone(),
                &["reference"],
                json!({"kind": "cage", "targets": [[0, 0]]}),
            )),
            "reference",
        ),
        (
            "unknown reference kind",
            s(with(base.clone(), &["reference", "kind"], json!("bezier"))),
            "bezier",
        ),
        (
            "shape with points and file",
            s(with(base.clone(), &["shape", "file"], json!("x.json"))),
            "exactly one of",
        ),
        (
            "shape file missing",
            s(with(
                base.clone(),
                &["shape"],
                json!({"file": "no/such.obj"}),
            )),
            "cannot read",
        ),
    ]
}

/// Command-line values out of range.
fn argument_cases() -> Vec<Case> {
    use Input::*;
    vec![
        // Arguments.
        (
            "k above 1 on the command line",
            Args(vec!["project", "assets/scenes/bar_bend.json", "--k", "1.5"]),
            "bounds",
        ),
        (
            "a word for a count",
            Args(vec![
                "mesh",
                "assets/shapes/bar.json",
                "--triangles",
                "many",
            ]),
            "invalid value",
        ),
        (
            "a billion triangles for bdh mesh",
            Args(vec![
                "mesh",
                "assets/shapes/bar.json",
                "--triangles",
                "1000000000",
            ]),
            "the target triangle count is 1000000000",
        ),
    ]
}

fn cases() -> Vec<Case> {
    [
        shape_cases(),
        scene_cases(),
        limit_cases(),
        value_cases(),
        argument_cases(),
    ]
    .into_iter()
    .flatten()
    .collect()
}

#[test]
fn every_malformed_input_and_limit_is_refused_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let cases = cases();
    assert_eq!(cases.len(), 45, "every group of cases runs");
    let mut failures = Vec::new();
    for (i, (kind, input, needle)) in cases.into_iter().enumerate() {
        let out = match input {
            Input::Shape(name, bytes) => {
                let p = dir.path().join(name);
                std::fs::write(&p, bytes).unwrap();
                bdh(&["info", p.to_str().unwrap()])
            }
            Input::Scene(text) => {
                let p = dir.path().join(format!("scene{i}.json"));
                std::fs::write(&p, text).unwrap();
                bdh(&["project", p.to_str().unwrap()])
            }
            Input::Args(args) => bdh(&args),
        };
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.code() != Some(2) || !stderr.contains(needle) || stderr.contains("panicked") {
            failures.push(format!(
                "{kind}: exit {:?}, expected '{needle}' in: {stderr}",
                out.status.code()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// |A| below what the certificate supports (3 samples per cage vertex) is raised, and the
/// command says so; the result is certified.
#[test]
fn too_few_samples_are_raised_and_said() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("few.json");
    std::fs::write(
        &p,
        with(scene(), &["samples", "boundary"], json!(3)).to_string(),
    )
    .unwrap();
    let report = dir.path().join("report.json");
    let out = bdh(&[
        "project",
        p.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("raised to"), "{stdout}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["sizes"]["boundary_samples_requested"], 3);
    let used = r["sizes"]["boundary_samples"].as_u64().unwrap();
    let cage = r["sizes"]["cage_vertices"].as_u64().unwrap();
    assert!(used >= 3 * cage, "{used} samples for {cage} cage vertices");
    assert_eq!(r["certificate"]["bounds_hold"], true);
    assert!(Path::new(&report).exists());
}

/// The readers' entry points on arbitrary bytes and on mutations of the valid files in
/// `assets/`: no panic, and either an error or a valid polygon (at least 3 finite vertices,
/// counterclockwise, positive area). Scenes that parse are taken through their bounds, polygon
/// and cage, the checks that run before the mesh.
mod parsers {
    use bdh_core::polygon::Polygon;
    use bdh_core::scene::Scene;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    const SHAPES: [(&str, &str); 5] = [
        ("json", include_str!("../assets/shapes/bar.json")),
        ("json", include_str!("../assets/shapes/star.json")),
        ("json", include_str!("../assets/shapes/spiral.json")),
        ("obj", include_str!("../assets/shapes/lshape.obj")),
        ("svg", include_str!("../assets/shapes/fish.svg")),
    ];
    const SCENES: [&str; 3] = [
        include_str!("../assets/scenes/star_cage_pull.json"),
        include_str!("../assets/scenes/fish_p2p.json"),
        include_str!("../assets/scenes/editor_default.json"),
    ];

    fn valid(p: &Polygon) {
        assert!(p.vertices().len() >= 3);
        assert!(
            p.vertices()
                .iter()
                .all(|z| z.re.is_finite() && z.im.is_finite())
        );
        assert!(p.area() > 0.0);
    }

    fn read_all(text: &str) {
        for p in [
            Polygon::from_json_str(text),
            Polygon::from_obj_str(text),
            Polygon::from_svg_str(text),
        ]
        .into_iter()
        .flatten()
        {
            valid(&p);
        }
        if let Ok(scene) = Scene::from_json_str(text) {
            let _ = scene.bounds();
            let base = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes"));
            if let Ok(p) = scene.polygon(base) {
                valid(&p);
                let _ = scene.cage(&p);
            }
        }
    }

    /// `text` with `edits` applied: each replaces, inserts or deletes one byte at a position
    /// taken modulo the length (the result read as UTF-8, lossily).
    fn mutated(text: &str, edits: &[(usize, u8, u8)]) -> String {
        let mut bytes = text.as_bytes().to_vec();
        for &(at, byte, op) in edits {
            let i = at % (bytes.len() + 1);
            match op % 3 {
                0 if i < bytes.len() => bytes[i] = byte,
                1 => bytes.insert(i, byte),
                _ if i < bytes.len() => {
                    bytes.remove(i);
                }
                _ => {}
            }
        }
        String::from_utf8_lossy(&bytes).into_owned()
    }

    proptest! {
        #![proptest_config(Config { cases: 300, rng_seed: RngSeed::Fixed(24), failure_persistence: None, ..Config::default() })]
        #[test]
        fn arbitrary_bytes_are_an_error_or_a_valid_polygon(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            read_all(&String::from_utf8_lossy(&bytes));
        }

        #[test]
        fn mutated_shapes_are_an_error_or_a_valid_polygon(
            which in 0..5usize,
            edits in proptest::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..12),
        ) {
            let (ext, text) = SHAPES[which];
            let text = mutated(text, &edits);
            let r = match ext {
                "json" => Polygon::from_json_str(&text),
                "obj" => Polygon::from_obj_str(&text),
                _ => Polygon::from_svg_str(&text),
            };
            if let Ok(p) = r {
                valid(&p);
            }
        }

        #[test]
        fn mutated_scenes_are_an_error_or_set_up_to_their_cage(
            which in 0..3usize,
            edits in proptest::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..12),
        ) {
            read_all(&mutated(SCENES[which], &edits));
        }
    }
}
