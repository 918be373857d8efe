//! A CI-sized soak (`scripts/soak.sh N` is the full one): 30 corpus cases through the `bdh
//! project` command, meshes capped at 2000 triangles. No case panics or runs past its time
//! limit, no generated scene is refused, every exit 0 has `certificate.bounds_hold`, and every
//! exported mesh, read back here from its OBJ text, has no flipped triangle and interior angle
//! sums of 2π.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bdh_core::corpus;
use bdh_core::scene::MeshSpec;

/// Vertices (x, y) and triangles of an OBJ file written by `bdh`.
fn read_obj(path: &Path) -> (Vec<[f64; 2]>, Vec<[usize; 3]>) {
    let text = std::fs::read_to_string(path).unwrap();
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let mut parts = line.split_whitespace();
        match parts.next() {
            Some("v") => {
                let x: Vec<f64> = parts.take(2).map(|p| p.parse().unwrap()).collect();
                v.push([x[0], x[1]]);
            }
            Some("f") => {
                let i: Vec<usize> = parts
                    .map(|p| p.split('/').next().unwrap().parse::<usize>().unwrap() - 1)
                    .collect();
                f.push([i[0], i[1], i[2]]);
            }
            _ => {}
        }
    }
    (v, f)
}

/// Flipped triangles (signed area <= 0) and interior vertices whose angles do not sum to 2π.
fn flips_and_folds(v: &[[f64; 2]], f: &[[usize; 3]]) -> (usize, usize) {
    let mut sums = vec![0.0; v.len()];
    let mut edges = std::collections::HashMap::new();
    let mut flipped = 0;
    for t in f {
        let [a, b, c] = t.map(|i| v[i]);
        if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 0.0 {
            flipped += 1;
        }
        for k in 0..3 {
            let (p, q, r) = (v[t[k]], v[t[(k + 1) % 3]], v[t[(k + 2) % 3]]);
            let (u, w) = ([q[0] - p[0], q[1] - p[1]], [r[0] - p[0], r[1] - p[1]]);
            sums[t[k]] += (u[0] * w[1] - u[1] * w[0])
                .abs()
                .atan2(u[0] * w[0] + u[1] * w[1]);
            let e = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
            *edges.entry(e).or_insert(0) += 1;
        }
    }
    let boundary: std::collections::HashSet<usize> = edges
        .iter()
        .filter(|(_, n)| **n == 1)
        .flat_map(|(e, _)| [e.0, e.1])
        .collect();
    let folded = (0..v.len())
        .filter(|i| !boundary.contains(i) && (sums[*i] - std::f64::consts::TAU).abs() > 1e-6)
        .count();
    (flipped, folded)
}

#[test]
fn thirty_corpus_cases_through_the_command() {
    let dir = tempfile::tempdir().unwrap();
    let shapes = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/shapes");
    let library = corpus::library(&[shapes]);
    let mut failures = Vec::new();
    for case in corpus::generate(24, 30, &library) {
        let mut scene = case.scene;
        let triangles = scene.mesh.as_ref().map_or(2000, |m| m.triangles.min(2000));
        scene.mesh = Some(MeshSpec { triangles });
        let path = dir.path().join(format!("{}.json", case.name));
        scene.save(&path).unwrap();
        let (src, dst, report) = (
            dir.path().join("src.obj"),
            dir.path().join("dst.obj"),
            dir.path().join("report.json"),
        );
        for p in [&src, &dst, &report] {
            let _ = std::fs::remove_file(p);
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_bdh"))
            .args(["project", path.to_str().unwrap(), "--source-out"])
            .arg(&src)
            .arg("--out")
            .arg(&dst)
            .arg("--report")
            .arg(&report)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(300);
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break Some(s);
            }
            if Instant::now() > deadline {
                child.kill().unwrap();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
        let Some(status) = status else {
            failures.push(format!("{}: timed out", case.name));
            continue;
        };
        let code = status.code();
        if code.is_none_or(|c| c == 2 || c >= 100) || stderr.contains("panicked") {
            failures.push(format!("{}: exit {code:?}: {stderr}", case.name));
            continue;
        }
        if code == Some(0) {
            let r: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
            if r["certificate"]["bounds_hold"] != true {
                failures.push(format!("{}: exit 0 without bounds_hold", case.name));
            }
        }
        if dst.exists() {
            let (source, triangles) = read_obj(&src);
            let (deformed, same) = read_obj(&dst);
            assert_eq!((source.len(), &triangles), (deformed.len(), &same));
            let (flipped, folded) = flips_and_folds(&deformed, &same);
            if flipped > 0 || folded > 0 {
                failures.push(format!(
                    "{}: exit {code:?}, {flipped} flipped triangles, {folded} folded vertices",
                    case.name
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
