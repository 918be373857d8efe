//! The `bdh-map/1` file read by an independent reader: projections of a bent bar at |A| 300 in
//! every space end with the bounds proved on the boundary; their files, read here with
//! serde_json alone and evaluated with Cauchy coordinates written out from docs/map-format.md
//! (complex logarithms, point by point), hold the bounds at 100 times |A| boundary points.

mod common;

use bdh_core::Complex64;
use bdh_core::distortion::Bounds;
use bdh_core::ipm::Ipm;
use bdh_core::map_file::MapFile;
use bdh_core::proof::ProofStatus;
use bdh_core::spaces::{self, Space};

/// `C_j(z)` and `C'_j(z)` for every j, straight from the formulas of docs/map-format.md.
fn coordinates(cage: &[Complex64], z: Complex64) -> (Vec<Complex64>, Vec<Complex64>) {
    let n = cage.len();
    let b = |j: usize| cage[j % n] - z;
    let a = |j: usize| cage[j % n] - cage[(j + n - 1) % n];
    let two_pi_i = Complex64::new(0.0, 2.0 * std::f64::consts::PI);
    let (mut c, mut d) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for j in 0..n {
        let (prev, next) = ((b(j) / b(j + n - 1)).ln(), (b(j + 1) / b(j)).ln());
        c.push((b(j + 1) / a(j + 1) * next - b(j + n - 1) / a(j) * prev) / two_pi_i);
        d.push((prev / a(j) - next / a(j + 1)) / two_pi_i);
    }
    (c, d)
}

fn pairs(v: &serde_json::Value) -> Vec<Complex64> {
    v.as_array()
        .expect("a list of pairs")
        .iter()
        .map(|p| Complex64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

/// σ, Σ, k at `count` points spaced evenly along the file's polygon.
fn distortion_along_boundary(file: &serde_json::Value, count: usize) -> Vec<(f64, f64, f64)> {
    let cage = pairs(&file["cage"]);
    let l = pairs(&file["l"]);
    let polygon = pairs(&file["polygon"]);
    let (psi, nu) = (
        (!file["psi"].is_null()).then(|| pairs(&file["psi"])),
        (!file["nu"].is_null()).then(|| pairs(&file["nu"])),
    );
    let n = polygon.len();
    let lengths: Vec<f64> = (0..n)
        .map(|i| (polygon[(i + 1) % n] - polygon[i]).norm())
        .collect();
    let perimeter: f64 = lengths.iter().sum();
    let dot = |x: &[Complex64], y: &[Complex64]| -> Complex64 {
        x.iter().zip(y).map(|(a, b)| a * b).sum()
    };
    (0..count)
        .map(|k| {
            // The point at arc length k/count of the perimeter.
            let mut s = perimeter * k as f64 / count as f64;
            let mut i = 0;
            while s > lengths[i] {
                s -= lengths[i];
                i += 1;
            }
            let z = polygon[i] + (polygon[(i + 1) % n] - polygon[i]) * (s / lengths[i]);
            let (c, d) = coordinates(&cage, z);
            let fz: Complex64 = dot(&c, &l).exp();
            let conj_fzbar: Complex64 = match (&psi, &nu) {
                (Some(psi), _) => dot(&d, psi),
                (_, Some(nu)) => dot(&c, nu) * fz,
                _ => panic!("psi or nu"),
            };
            let (a, b) = (fz.norm(), conj_fzbar.norm());
            (a - b, a + b, b / a)
        })
        .collect()
}

#[test]
fn proved_maps_hold_at_100_times_the_samples_by_an_independent_reader() {
    let poly = common::bar();
    let bounds = Bounds {
        sigma: 0.5,
        big_sigma: 2.0,
        k: 0.4,
    };
    for space in [Space::H, Space::Lpsi, Space::Lnu] {
        let mut disc = common::discretize(&poly, 50, 300, vec![bdh_core::c(3.0, 0.5)]);
        let g = common::bent_bar(disc.cage.vertices(), 300.0, 0.3);
        let p = spaces::project(space, &mut disc, &g, &[], &bounds, &Ipm::default()).unwrap();
        let r = p.result.as_ref().unwrap();
        let proof = r.certificate.proof.as_ref().unwrap();
        assert_eq!(
            proof.status,
            ProofStatus::Proved,
            "{space:?}: {}",
            proof.describe(disc.dense.len())
        );
        let root = disc.tree.root as usize;
        let text = MapFile::new(
            space.name(),
            &r.map,
            disc.mesh.vertices()[root],
            r.vertices[root],
            disc.polygon.vertices(),
        )
        .to_json();
        let file: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(file["format"], "bdh-map/1");
        assert_eq!(file["space"], space.name());
        let tol = disc.settings.tolerance;
        let samples = 100 * disc.settings.boundary_samples;
        let mut worst: (f64, f64, f64) = (f64::INFINITY, 0.0, 0.0);
        for (sigma, big_sigma, k) in distortion_along_boundary(&file, samples) {
            worst = (worst.0.min(sigma), worst.1.max(big_sigma), worst.2.max(k));
        }
        eprintln!(
            "{space:?}: at {samples} points σ ≥ {:.4}, Σ ≤ {:.4}, k ≤ {:.4}",
            worst.0, worst.1, worst.2
        );
        assert!(
            worst.0 >= bounds.sigma * (1.0 - tol),
            "{space:?}: σ {}",
            worst.0
        );
        assert!(
            worst.1 <= bounds.big_sigma * (1.0 + tol),
            "{space:?}: Σ {}",
            worst.1
        );
        assert!(worst.2 <= bounds.k + tol, "{space:?}: k {}", worst.2);
        // The reference breaks these bounds: the projection had work to do.
        assert!(!disc.certify_reference(&g, &bounds).certificate.bounds_hold);
        // The library's reader gives back the same map.
        assert_eq!(MapFile::from_json_str(&text).unwrap().map(), r.map);
    }
}
