//! The paper's baselines against their defining properties: the projection methods
//! (Aigerman & Lipman 2013, Kovalsky et al. 2015) end without flipped triangles when they
//! converge, but keep the singular vertex of `(z − 0.05)²` on the disk, which all three spaces
//! remove; Lipman 2012 from the identity's frames obeys the bounds on every triangle and loses
//! the rotation of a bar bent 270°, which Lν keeps.

mod common;

use bdh_core::baselines::{self, BaselineInput, BaselineResult, BaselineStatus, Method};
use bdh_core::conic::Clarabel;
use bdh_core::reference::ReferenceMap;
use bdh_core::reference::arap::PlMap;
use bdh_core::spaces::{self, Discretization, Space};
use bdh_core::{Complex64, c};
use common::{PAPER_BOUNDS, bar, bent_bar, discretize, disk, square_with_a_zero};

fn unconstrained<'a>(disc: &'a Discretization, reference: &'a [Complex64]) -> BaselineInput<'a> {
    BaselineInput {
        mesh: &disc.mesh,
        reference,
        handles: &[],
        bounds: &PAPER_BOUNDS,
        anchor: disc.tree.root as usize,
    }
}

fn run(
    method: Method,
    disc: &Discretization,
    g: &dyn ReferenceMap,
    input: &BaselineInput<'_>,
) -> BaselineResult {
    baselines::run(method, disc, g, input, &Clarabel::default(), 0.02).unwrap()
}

/// `(z − 0.05)²` on the disk: its derivative vanishes at 0.05, and the projection methods keep
/// the branch point there (an interior vertex whose image angles sum to 4π, the boundary's
/// image turning twice) while their triangles are not flipped; H, Lν and Lψ return maps whose
/// boundary image turns once.
#[test]
fn projection_methods_keep_the_singular_vertex_and_the_spaces_remove_it() {
    let poly = disk(64);
    let disc = discretize(&poly, 64, 400, vec![c(0.5, 0.0)]);
    let g = square_with_a_zero(disc.cage.vertices());
    let reference = g.eval_many(disc.mesh.vertices());
    let input = unconstrained(&disc, &reference);
    for method in [Method::Kovalsky15, Method::Aigerman13] {
        let r = run(method, &disc, &g, &input);
        eprintln!(
            "{}: {} after {} iterations, {} flipped, {} branch vertices, turning number {}",
            method.name(),
            r.status.name(),
            r.iterations,
            r.report.flipped,
            r.report.bad_angle_vertices,
            r.report.turning_number
        );
        assert_eq!(r.status, BaselineStatus::Converged, "{}", method.name());
        assert_eq!(
            r.report.flipped,
            0,
            "{}: converged without flips",
            method.name()
        );
        assert!(
            r.report.bad_angle_vertices >= 1,
            "{}: the branch point stays",
            method.name()
        );
        assert_eq!(r.report.turning_number, 2, "{}", method.name());
        assert!(!r.report.locally_injective());
    }
    for space in [Space::H, Space::Lnu, Space::Lpsi] {
        let mut d = disc.clone();
        let p = spaces::project(space, &mut d, &g, &[], &PAPER_BOUNDS, &Clarabel::default())
            .expect("a projection");
        let r = p.result.as_ref().expect("a map");
        assert!(r.certificate.bounds_hold, "{space:?}");
        let report = baselines::InjectivityReport::new(&d.mesh, &r.vertices, &PAPER_BOUNDS, 0.02);
        assert_eq!(report.turning_number, 1, "{space:?}");
        assert_eq!(
            (report.flipped, report.bad_angle_vertices),
            (0, 0),
            "{space:?}"
        );
    }
}

/// The total turn of the image of the bar's axis `y = 0.5` from `x = 0.3` to `x = 5.7`, in
/// degrees (the tangent's argument, unwrapped).
fn axis_turn(map: &dyn ReferenceMap) -> f64 {
    let points: Vec<Complex64> = (0..=108).map(|i| c(0.3 + 0.05 * i as f64, 0.5)).collect();
    let image = map.eval_many(&points);
    let mut total = 0.0;
    for w in image.windows(3) {
        total += ((w[2] - w[1]) / (w[1] - w[0])).arg();
    }
    total.to_degrees()
}

/// A bar bent 270°: Lipman 2012 from the identity's frames keeps every triangle within the
/// bounds, Chen & Weber 2015 every boundary sample, and both turn the bar by far less than the
/// reference; Lν keeps the turn.
#[test]
fn frames_from_the_identity_lose_the_rotation_that_l_nu_keeps() {
    let disc = discretize(&bar(), 50, 300, vec![c(3.0, 0.5)]);
    let g = bent_bar(disc.cage.vertices(), 270.0, 0.0);
    let reference = g.eval_many(disc.mesh.vertices());
    let input = unconstrained(&disc, &reference);
    let r = run(Method::Lipman12, &disc, &g, &input);
    let pl = |u: &[Complex64]| PlMap::new(disc.mesh.vertices(), u, disc.mesh.triangles());
    let (want, got) = (axis_turn(&g), axis_turn(&pl(&r.vertices)));
    eprintln!(
        "lipman12: {} after {} iterations; reference turns {want:.0}°, result {got:.0}°",
        r.status.name(),
        r.iterations
    );
    assert_ne!(r.status, BaselineStatus::Infeasible);
    assert!(r.report.mesh.holds, "{}", r.report.mesh.describe());
    assert_eq!(r.report.flipped, 0);
    // The axis from x = 0.3 to 5.7 is 0.9 of the bar: 243° of the 270°.
    assert!((want - 243.0).abs() < 3.0, "{want}");
    assert!(got < 200.0, "the identity's frames lose the turn: {got}");
    // Chen & Weber 2015: the same frames on harmonic maps, the bounds at the samples A.
    let ipm = bdh_core::ipm::Ipm::default();
    let chen = baselines::chen15::project(&disc, &g, &input, &ipm, 0.02);
    let map = chen.map.as_ref().expect("a harmonic map");
    let turned = axis_turn(map);
    eprintln!(
        "chen15: {} after {} iterations; result turns {turned:.0}°",
        chen.status.name(),
        chen.iterations
    );
    assert_ne!(chen.status, BaselineStatus::Infeasible);
    for w in map.derivatives_many(&disc.a) {
        let d = bdh_core::distortion::PointDistortion::new(w);
        let b = PAPER_BOUNDS;
        assert!(d.orientation_preserving);
        assert!(d.sigma >= b.sigma * (1.0 - 1e-6) && d.big_sigma <= b.big_sigma * (1.0 + 1e-6));
        assert!(d.k <= b.k + 1e-6, "k {} at a sample", d.k);
    }
    assert!(
        turned < 200.0,
        "the identity's frames lose the turn: {turned}"
    );
    let mut d = disc.clone();
    let p = spaces::project(
        Space::Lnu,
        &mut d,
        &g,
        &[],
        &PAPER_BOUNDS,
        &Clarabel::default(),
    )
    .expect("a projection");
    let lnu = p.result.as_ref().expect("a map");
    let kept = axis_turn(&pl(&lnu.vertices));
    assert!(
        (kept - want).abs() < 20.0,
        "Lν keeps the turn: {kept} against {want}"
    );
}

/// `bdh project --method` runs a baseline on a scene: its report has the status, iterations
/// and the injectivity checks, and the exit code follows them; `--method` and `--space`
/// together are refused.
#[test]
fn project_runs_a_baseline_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("k.json");
    let o = common::bdh(&[
        "project",
        "assets/scenes/disk_zero.json",
        "--method",
        "kovalsky15",
        "--triangles",
        "1500",
        "--report",
        report.to_str().unwrap(),
    ]);
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["method"], "kovalsky15");
    assert_eq!(r["turning_number"], 2, "{r}");
    assert_eq!(r["flipped_triangles"], 0, "{r}");
    assert_eq!(r["locally_injective"], false);
    assert_eq!(o.status.code(), Some(1), "not locally injective");
    let o = common::bdh(&[
        "project",
        "assets/scenes/disk_zero.json",
        "--method",
        "lipman12",
        "--space",
        "h",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot be used with"));
}

/// `bdh compare --baselines` adds a picture and a row per method, and a row's figures are those
/// of `bdh project --method` for that method.
#[test]
fn compare_adds_the_baselines() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let scene = "assets/scenes/disk_zero.json";
    let o = common::bdh(&[
        "compare",
        scene,
        "--baselines",
        "--triangles",
        "800",
        "--size",
        "160x160",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    let image = image::open(out.join("compare.png")).unwrap();
    assert_eq!(
        (image.width(), image.height()),
        (640, 320),
        "two rows of four"
    );
    let report = dir.path().join("k.json");
    common::bdh(&[
        "project",
        scene,
        "--method",
        "kovalsky15",
        "--triangles",
        "800",
        "--report",
        report.to_str().unwrap(),
    ]);
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let row = rows.iter().find(|r| r["method"] == "kovalsky15").unwrap();
    for q in ["sigma_min", "sigma_max", "k_max"] {
        assert_eq!(row["mesh"][q], r["mesh"][q], "{q}");
    }
    assert_eq!(row["turning_number"], r["turning_number"]);
    assert_eq!(row["iterations"], r["iterations"]);
    assert!(out.join("kovalsky15.png").exists() && out.join("chen15.png").exists());
}

/// Kovalsky's iteration tests convergence on fitted iterates only: a reference already within
/// the bounds whose constraint is elsewhere (the identity, its one handle moved) is carried to
/// the constraint, not returned as it was.
#[test]
fn kovalsky_meets_the_constraints_of_a_reference_within_the_bounds() {
    let disc = discretize(&disk(32), 32, 100, vec![c(0.2, 0.1)]);
    let reference = disc.mesh.vertices().to_vec();
    let v = disc.mesh.extra_vertices()[0];
    let target = reference[v as usize] + c(0.1, -0.05);
    let handles = [bdh_core::spaces::l_psi::PositionalConstraint { vertex: v, target }];
    let input = BaselineInput {
        handles: &handles,
        ..unconstrained(&disc, &reference)
    };
    let g = bdh_core::harmonic_map::HarmonicMap::identity(disc.cage.vertices());
    let r = run(Method::Kovalsky15, &disc, &g, &input);
    assert_eq!(r.status, BaselineStatus::Converged);
    assert!(r.iterations >= 1);
    assert!(
        (r.vertices[v as usize] - target).norm() < 1e-3,
        "{}",
        r.vertices[v as usize]
    );
    assert!(r.report.locally_injective() && r.report.mesh.holds);
}
