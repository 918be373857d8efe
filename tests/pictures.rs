//! `bdh render` and `bdh compare` end to end: the PNG's size, its legend, the colours where the
//! reference violates a bound and the projection does not, and the comparison table against
//! `bdh project`'s reports.

mod common;

use bdh_render::{Colormap, colormap_rgb8, figure};
use common::bdh;

fn read_png(path: &std::path::Path) -> image::RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8()
}

/// The pixels of the mesh viewport whose colour is jet's at some `t < below` (within one step
/// of 8-bit rounding), found among 2048 samples of the map.
fn pixels_below(img: &image::RgbaImage, below: f32) -> usize {
    let samples: Vec<(f32, [u8; 3])> = (0..2048)
        .map(|i| {
            let t = i as f32 / 2047.0;
            (t, colormap_rgb8(Colormap::Jet, t))
        })
        .collect();
    let rows = figure::CAPTION_HEIGHT..img.height() - figure::LEGEND_HEIGHT;
    let mut count = 0;
    for y in rows {
        for x in 0..img.width() {
            let p = img.get_pixel(x, y).0;
            let nearest = samples
                .iter()
                .map(|&(t, c)| (t, (0..3).map(|k| p[k].abs_diff(c[k])).max().unwrap()))
                .min_by_key(|&(_, d)| d)
                .unwrap();
            if nearest.1 <= 2 && nearest.0 < below {
                count += 1;
            }
        }
    }
    count
}

/// bar_bend's reference takes σ_f to 0.096 against σ = 0.2 (`bdh project --space none`): its
/// picture coloured by σ_f (jet over [0, 1]) shows colours below the bound's, H's certified
/// result none; both are PNGs of the size asked for, with the legend's bar and mark.
#[test]
fn render_shows_where_the_reference_violates_a_bound_and_has_a_legend() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (360u32, 260u32);
    let mut below = Vec::new();
    for space in ["none", "h"] {
        let png = dir.path().join(format!("{space}.png"));
        let o = bdh(&[
            "render",
            "assets/scenes/bar_bend.json",
            "--space",
            space,
            "--quantity",
            "sigma",
            "--colormap",
            "jet",
            "--size",
            &format!("{w}x{h}"),
            "--out",
            png.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let img = read_png(&png);
        assert_eq!(img.dimensions(), (w, h));
        // The legend: the colour bar column by column, and the bound σ = 0.2 marked in black.
        let top = h - figure::LEGEND_HEIGHT + figure::LEGEND_BAR.start + 4;
        let (x0, x1) = (figure::LEGEND_MARGIN, w - figure::LEGEND_MARGIN);
        let span = (x1 - x0) as f32;
        let mark = x0 + (0.2 * span).round() as u32;
        for x in (x0..x1).step_by(5).filter(|x| x.abs_diff(mark) > 1) {
            let want = colormap_rgb8(Colormap::Jet, (x - x0) as f32 / span + 0.5 / span);
            assert_eq!(
                img.get_pixel(x, top).0[..3],
                want,
                "{space}: legend column {x}"
            );
        }
        assert_eq!(
            img.get_pixel(mark, top).0[..3],
            [0, 0, 0],
            "{space}: σ's mark"
        );
        below.push(pixels_below(&img, 0.195));
    }
    assert!(below[0] > 20, "the reference's σ_f < 0.2 shows: {below:?}");
    assert_eq!(below[1], 0, "H's result keeps σ_f ≥ 0.2: {below:?}");
}

/// `bdh render --method` draws a baseline's mesh map at the size asked for, with its verdict.
#[test]
fn render_draws_a_baseline() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("k.png");
    let o = bdh(&[
        "render",
        "assets/scenes/disk_zero.json",
        "--method",
        "kovalsky15",
        "--triangles",
        "800",
        "--size",
        "200x180",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read_png(&png).dimensions(), (200, 180));
    assert!(String::from_utf8_lossy(&o.stdout).contains("not locally injective"));
}

#[test]
fn render_refuses_a_bad_size_naming_it() {
    let o = bdh(&[
        "render",
        "assets/scenes/bar_bend.json",
        "--size",
        "12x9000",
        "--out",
        "/tmp/never.png",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("16 to 8192 pixels"));
}

/// `bdh compare` writes a picture per space, the four side by side, and a table whose numbers
/// are those of `bdh project --report` for each space.
#[test]
fn compare_writes_pictures_and_a_table_that_matches_project() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let scene = "assets/scenes/fish_p2p.json";
    let o = bdh(&[
        "compare",
        scene,
        "--size",
        "200x180",
        "--handles",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["none", "h", "lnu", "lpsi"] {
        assert_eq!(
            read_png(&out.join(format!("{name}.png"))).dimensions(),
            (200, 180)
        );
    }
    assert_eq!(read_png(&out.join("compare.png")).dimensions(), (800, 180));
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| ")).count(),
        5,
        "{md}"
    );
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for (row, space) in rows.iter().zip(["none", "h", "lnu", "lpsi"]) {
        let report = dir.path().join(format!("{space}.json"));
        let o = bdh(&[
            "project",
            scene,
            "--space",
            space,
            "--report",
            report.to_str().unwrap(),
        ]);
        assert!(o.status.code().is_some_and(|c| c <= 1), "{space}");
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let same = |a: &serde_json::Value, b: &serde_json::Value, what: &str| {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{space} {what}: {a} vs {b}"
            );
        };
        for q in ["sigma_min", "sigma_max", "k_max"] {
            same(&row["smooth"][q], &r["certificate"][q], q);
            same(&row["mesh"][q], &r["mesh"][q], q);
        }
        assert_eq!(row["mesh"]["flipped"], r["mesh"]["flipped"], "{space}");
        assert_eq!(
            row["bounds_hold"], r["certificate"]["bounds_hold"],
            "{space}"
        );
        let errors = if space == "none" {
            &r["reference_handle_errors"]
        } else {
            &r["handle_errors"]
        };
        let worst = errors
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_f64().unwrap())
            .fold(0.0, f64::max);
        assert!(
            (row["handle_error_max"].as_f64().unwrap() - worst).abs() <= 1e-9,
            "{space}: handle error {} vs {worst}",
            row["handle_error_max"]
        );
        // A locally injective result's f_z has no zero inside: it winds 0 times.
        if space != "none" {
            assert_eq!(row["winding_fz_boundary"], 0, "{space}");
        }
    }
}
