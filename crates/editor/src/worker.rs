//! The worker thread: turns scenes into projected, certified meshes without blocking the UI.
//!
//! It keeps the newest request only (older ones waiting in the channel are dropped), raises a
//! cancel flag that stops a running solve (interior-point or clarabel) when a newer request
//! arrives, builds the discretization (mesh, Cauchy matrices, bases) only when the
//! shape-dependent part of the scene changes and otherwise reuses the one the last projection
//! left — with the samples it added and its warm start (`spaces::working_set`), so a drag starts
//! where the previous one ended — tags each result with the request's generation and asks egui
//! to repaint.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Instant;

use bdh_core::Complex64;
use bdh_core::baselines::{self, BaselineInput, Method};
use bdh_core::scene::{ReferenceCache, Scene, SceneSetup};
use bdh_core::spaces::{self, Discretization, ProjectionSettings, Space, WarmStart};
pub use bdh_render::Distortions;

/// What the UI asks for.
#[derive(Debug, Clone)]
pub struct Request {
    pub generation: u64,
    pub scene: Scene,
    pub base: PathBuf,
    /// Project as from nothing (A back to its uniform samples, no [`WarmStart`]): every request
    /// but a drag's updates, so that what stays on screen does not depend on the drag's path.
    pub fresh: bool,
    /// Run this baseline instead of the scene's space.
    pub method: Option<Method>,
}

/// A finished projection, in plain buffers for the renderer and the panels.
#[derive(Debug, Clone)]
pub struct Solution {
    pub generation: u64,
    pub space: Space,
    /// The baseline that made this result, when not a space.
    pub method: Option<Method>,
    pub source: Vec<[f32; 2]>,
    pub deformed: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
    /// The line list of the triangles' edges, each shared edge once (made here, off the UI
    /// thread).
    pub edges: Vec<u32>,
    /// The smooth map's distortion at each vertex.
    pub per_vertex: Distortions,
    /// Each triangle's affine map's distortion (what an exported OBJ carries).
    pub per_triangle: Distortions,
    /// The exported mesh's certificate, in words, and whether it holds.
    pub mesh_certificate: String,
    pub mesh_holds: bool,
    /// Where each positional constraint's source went.
    pub handles_reached: Vec<[f64; 2]>,
    pub zeros: Vec<[f64; 2]>,
    pub samples: Vec<[f64; 2]>,
    pub status: String,
    pub iterations: u32,
    pub timings: String,
    pub certificate: String,
    /// The bounds hold at every sample and, for a projection, are proved on the boundary.
    pub bounds_hold: bool,
    /// Milliseconds from receiving the request to sending this.
    pub latency_ms: f64,
    /// When the worker took the request, and when it finished this.
    pub received_at: Instant,
    pub sent_at: Instant,
}

/// The outcome of a request.
#[derive(Debug, Clone)]
pub enum Outcome {
    Done(Box<Solution>),
    /// The request could not be solved; the message says why. The last good result stays.
    Failed {
        generation: u64,
        message: String,
    },
}

/// Counters for tests and the status bar.
#[derive(Debug, Default)]
pub struct Stats {
    /// Requests received.
    pub received: AtomicU64,
    /// Projections started.
    pub solves: AtomicU64,
    /// Discretizations built.
    pub setups: AtomicU64,
}

/// Handle to the worker thread.
pub struct Worker {
    tx: Sender<Request>,
    rx: Receiver<Outcome>,
    cancel: Arc<AtomicBool>,
    pub stats: Arc<Stats>,
}

/// The shape-dependent part of a scene: when it changes, the discretization is rebuilt.
fn setup_key(scene: &Scene) -> String {
    let sources: Vec<_> = scene.handles.iter().map(|h| h.source).collect();
    serde_json::json!({
        "shape": scene.shape, "cage": scene.cage, "mesh": scene.mesh, "samples": scene.samples,
        "anchor": scene.anchor, "sources": sources,
    })
    .to_string()
}

impl Worker {
    /// Starts the thread; `repaint` is called after each result.
    pub fn spawn(repaint: impl Fn() + Send + 'static) -> Self {
        let (tx, requests) = channel::<Request>();
        let (results, rx) = channel::<Outcome>();
        let cancel = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(Stats::default());
        let (flag, counters) = (cancel.clone(), stats.clone());
        std::thread::Builder::new()
            .name("bdh-worker".into())
            .spawn(move || {
                let mut cache: Option<Kept> = None;
                let mut references = ReferenceCache::default();
                while let Ok(mut req) = requests.recv() {
                    counters.received.fetch_add(1, Ordering::Relaxed);
                    // Only the newest request matters.
                    while let Ok(newer) = requests.try_recv() {
                        counters.received.fetch_add(1, Ordering::Relaxed);
                        req = newer;
                    }
                    flag.store(false, Ordering::Relaxed);
                    counters.solves.fetch_add(1, Ordering::Relaxed);
                    let outcome = solve(&req, &mut cache, &mut references, &flag, &counters);
                    if results.send(outcome).is_err() {
                        return;
                    }
                    repaint();
                }
            })
            .expect("spawn the worker thread");
        Self {
            tx,
            rx,
            cancel,
            stats,
        }
    }

    /// Queues a request and cancels the solve in progress.
    pub fn request(&self, req: Request) {
        self.cancel.store(true, Ordering::Relaxed);
        let _ = self.tx.send(req);
    }

    /// Results that arrived since the last call.
    pub fn poll(&self) -> Vec<Outcome> {
        self.rx.try_iter().collect()
    }

    /// Waits up to `budget` for a result, then takes whatever else arrived; empty if none came
    /// in time.
    pub fn wait(&self, budget: std::time::Duration) -> Vec<Outcome> {
        match self.rx.recv_timeout(budget) {
            Ok(first) => std::iter::once(first).chain(self.rx.try_iter()).collect(),
            Err(_) => Vec::new(),
        }
    }
}

fn c32(z: Complex64) -> [f32; 2] {
    [z.re as f32, z.im as f32]
}

/// The certificate line of the status bar: the samples' verdict and the proof's, or why a drag's
/// update has no proof.
fn describe(certificate: &bdh_core::certificate::Certificate, req: &Request) -> String {
    match &certificate.proof {
        Some(p) => format!(
            "{}; {}",
            certificate.describe(),
            p.describe(certificate.boundary.count)
        ),
        None if !req.fresh && req.scene.space != Space::None => format!(
            "{}; not proved during a drag (the result it ends on is)",
            certificate.describe()
        ),
        None => certificate.describe(),
    }
}

/// The discretization the worker keeps between requests on the same shape, with what a drag's
/// last projection left for the next.
struct Kept {
    /// [`setup_key`] of the scenes it serves, and their folder.
    key: String,
    base: PathBuf,
    disc: Discretization,
    warm: WarmStart,
}

/// The scene's set-up: from scratch where the shape-dependent part of the scene changed (kept
/// in `cache` for the next request), else on the kept discretization.
fn scene_setup(
    req: &Request,
    key: &str,
    cache: &mut Option<Kept>,
    references: &mut ReferenceCache,
    stats: &Stats,
) -> Result<SceneSetup, String> {
    match cache {
        Some(kept) if kept.key == key && kept.base == req.base => req
            .scene
            .setup_on(kept.disc.clone(), references)
            .map_err(|e| e.to_string()),
        _ => {
            let s = req
                .scene
                .setup_cached(&req.base, ProjectionSettings::default(), references)
                .map_err(|e| e.to_string())?;
            stats.setups.fetch_add(1, Ordering::Relaxed);
            *cache = Some(Kept {
                key: key.to_owned(),
                base: req.base.clone(),
                disc: s.discretization.clone(),
                warm: WarmStart::default(),
            });
            Ok(s)
        }
    }
}

/// The exported mesh: the projection's, refined where the smooth map holds and a triangle
/// misses the bounds beyond the mesh tolerance (the display shows what an export writes), with
/// `(f_z, f_z̄)` at its vertices; the mesh map of `deformed` where there is no projection.
#[allow(clippy::type_complexity)]
fn exported_mesh(
    result: Option<&bdh_core::spaces::ProjectedMap>,
    mesh: &bdh_core::mesh::Mesh,
    deformed: Vec<Complex64>,
    mut derivatives: Vec<bdh_core::harmonic_map::Wirtinger>,
    bounds: &bdh_core::distortion::Bounds,
) -> (
    Vec<Complex64>,
    Vec<Complex64>,
    Vec<[u32; 3]>,
    Vec<bdh_core::harmonic_map::Wirtinger>,
    bdh_core::export::MeshCertificate,
    usize,
) {
    let export_settings = bdh_core::export::ExportSettings::default();
    match result {
        Some(r) => {
            let e = bdh_core::export::export(
                &r.map,
                mesh,
                &deformed,
                bounds,
                r.certificate.worst.is_none(),
                &export_settings,
            );
            derivatives.extend(r.map.derivatives_many(&e.source[mesh.vertices().len()..]));
            (
                e.source,
                e.deformed,
                e.triangles,
                derivatives,
                e.certificate,
                e.added_vertices,
            )
        }
        None => {
            let c = bdh_core::export::MeshCertificate::new(
                mesh.vertices(),
                &deformed,
                mesh.triangles(),
                bounds,
                export_settings.tolerance,
            );
            let t = mesh.triangles().to_vec();
            (mesh.vertices().to_vec(), deformed, t, derivatives, c, 0)
        }
    }
}

/// What a request's result shows before the mesh is exported: the map at the mesh vertices
/// with its derivatives and certificate, and the status bar's words.
struct Shown {
    deformed: Vec<Complex64>,
    derivatives: Vec<bdh_core::harmonic_map::Wirtinger>,
    certificate: bdh_core::certificate::Certificate,
    status: String,
    iterations: u32,
    timings: String,
    zeros: Vec<[f64; 2]>,
}

/// The projection's result (the reference, certified, without one); `None` when the solver
/// gave no map.
fn shown(
    disc: &Discretization,
    g: &dyn bdh_core::reference::ReferenceMap,
    bounds: &bdh_core::distortion::Bounds,
    projection: Option<&bdh_core::spaces::Projection>,
    setup_ms: f64,
) -> Option<Shown> {
    Some(match projection {
        None => {
            let r = disc.certify_reference(g, bounds);
            Shown {
                deformed: r.vertices,
                derivatives: r.derivatives,
                certificate: r.certificate,
                status: "reference only".to_owned(),
                iterations: 0,
                timings: String::new(),
                zeros: vec![],
            }
        }
        Some(p) => {
            let r = p.result.as_ref()?;
            let t = &p.timings;
            Shown {
                deformed: r.vertices.clone(),
                derivatives: disc.vertex_derivatives(&r.map),
                certificate: r.certificate.clone(),
                status: format!("{} ({} rounds)", p.status.name(), p.resampling_rounds),
                iterations: p.iterations(),
                timings: format!(
                    "setup {setup_ms:.0} ms · reference {:.0} · solve {:.0} · integrate {:.0} · certificate {:.0} ms",
                    t.reference, t.solve, t.integrate, t.certificate
                ),
                zeros: p.diagnostics.zeros.iter().map(|z| [z.re, z.im]).collect(),
            }
        }
    })
}

/// A baseline's result for the canvas: its mesh map, coloured per triangle (and at each vertex
/// by the mean of its triangles), and its report in words. Nothing is proved: the status bar
/// says what the report measured.
#[allow(clippy::too_many_arguments)]
fn baseline(
    req: &Request,
    method: Method,
    disc: &Discretization,
    g: &dyn bdh_core::reference::ReferenceMap,
    handles: &[bdh_core::spaces::l_psi::PositionalConstraint],
    bounds: &bdh_core::distortion::Bounds,
    handle_vertices: &[u32],
    start: Instant,
) -> Outcome {
    let reference = g.eval_many(disc.mesh.vertices());
    let input = BaselineInput {
        mesh: &disc.mesh,
        reference: &reference,
        handles,
        bounds,
        anchor: disc.tree.root as usize,
    };
    let tolerance = bdh_core::export::ExportSettings::default().tolerance;
    let ipm = bdh_core::ipm::Ipm::default();
    let result = match baselines::run(method, disc, g, &input, &ipm, tolerance) {
        Ok(r) => r,
        Err(message) => {
            return Outcome::Failed {
                generation: req.generation,
                message,
            };
        }
    };
    let (source, triangles) = (disc.mesh.vertices(), disc.mesh.triangles());
    let pl = bdh_core::distortion::PlDistortion::new(source, &result.vertices, triangles);
    let per_triangle = Distortions::of(&pl.triangles);
    let per_vertex = vertex_means(&per_triangle, triangles, source.len());
    let r = &result.report;
    let holds = r.mesh.holds && r.locally_injective();
    let solution = Solution {
        generation: req.generation,
        space: req.scene.space,
        method: Some(method),
        source: source.iter().map(|&z| c32(z)).collect(),
        deformed: result.vertices.iter().map(|&z| c32(z)).collect(),
        triangles: triangles.to_vec(),
        edges: bdh_render::edge_list(triangles),
        per_vertex,
        per_triangle,
        mesh_certificate: r.mesh.describe(),
        mesh_holds: r.mesh.holds,
        handles_reached: handle_vertices
            .iter()
            .map(|&v| {
                [
                    result.vertices[v as usize].re,
                    result.vertices[v as usize].im,
                ]
            })
            .collect(),
        zeros: vec![],
        samples: vec![],
        status: format!(
            "{} ({})",
            method.name(),
            result.status.name().replace('_', " ")
        ),
        iterations: result.iterations as u32,
        timings: format!("{} {:.0} ms", method.name(), result.ms),
        certificate: format!(
            "baseline, iterative, no guarantee: {}; {} flipped triangles, {} vertices whose angles do not sum to 2π, boundary turning number {}",
            if r.locally_injective() {
                "locally injective"
            } else {
                "not locally injective"
            },
            r.flipped,
            r.bad_angle_vertices,
            r.turning_number
        ),
        bounds_hold: holds,
        latency_ms: start.elapsed().as_secs_f64() * 1e3,
        received_at: start,
        sent_at: Instant::now(),
    };
    Outcome::Done(Box::new(solution))
}

/// Each vertex's mean of its triangles' values.
fn vertex_means(per_triangle: &Distortions, triangles: &[[u32; 3]], n: usize) -> Distortions {
    let mean = |values: &[f32]| {
        let (mut sum, mut count) = (vec![0.0f32; n], vec![0u32; n]);
        for (t, &v) in triangles.iter().zip(values) {
            for &i in t {
                sum[i as usize] += v.min(1e3);
                count[i as usize] += 1;
            }
        }
        sum.iter()
            .zip(&count)
            .map(|(s, &c)| s / c.max(1) as f32)
            .collect()
    };
    Distortions {
        tau: mean(&per_triangle.tau),
        k: mean(&per_triangle.k),
        sigma: mean(&per_triangle.sigma),
        big_sigma: mean(&per_triangle.big_sigma),
    }
}

fn solve(
    req: &Request,
    cache: &mut Option<Kept>,
    references: &mut ReferenceCache,
    cancel: &Arc<AtomicBool>,
    stats: &Stats,
) -> Outcome {
    let start = Instant::now();
    let fail = |message: String| Outcome::Failed {
        generation: req.generation,
        message,
    };
    let setup_start = Instant::now();
    let key = setup_key(&req.scene);
    let SceneSetup {
        discretization,
        reference,
        bounds,
        handle_vertices,
        ..
    } = match scene_setup(req, &key, cache, references, stats) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    let setup_ms = setup_start.elapsed().as_secs_f64() * 1e3;
    let mut disc = discretization;
    if req.fresh {
        disc.reset_samples();
    }
    // A drag's updates are checked at the samples; the projection it ends on is proved.
    disc.settings.prove = req.fresh;
    // The interactive tolerances (`ipm::INTERACTIVE_TOL`): any request may be a drag's update.
    let solver = bdh_core::ipm::Ipm::with_cancel(cancel.clone()).interactive();
    let handles = req.scene.positional_constraints(&handle_vertices);
    let g = reference.as_ref();
    if let Some(method) = req.method {
        return baseline(
            req,
            method,
            &disc,
            g,
            &handles,
            &bounds,
            &handle_vertices,
            start,
        );
    }
    // What the last projection of the drag left (a baseline's request, above, leaves it for
    // the next); a fresh request starts from nothing.
    let mut warm = match cache.as_mut() {
        Some(kept) if !req.fresh => std::mem::take(&mut kept.warm),
        _ => WarmStart::default(),
    };
    let projection = spaces::project_warm(
        req.scene.space,
        &mut disc,
        &mut warm,
        g,
        &handles,
        &bounds,
        &solver,
    );
    let mesh = &disc.mesh;
    let Some(Shown {
        deformed,
        derivatives,
        certificate,
        status,
        iterations,
        timings,
        zeros,
    }) = shown(&disc, g, &bounds, projection.as_ref(), setup_ms)
    else {
        let p = projection.as_ref().expect("a projection without a map");
        return fail(format!(
            "the {} solve ended with status {}",
            p.space.name(),
            p.status.name()
        ));
    };
    let result = projection.as_ref().and_then(|p| p.result.as_ref());
    let (source, deformed, triangles, derivatives, mesh_certificate, mesh_added) =
        exported_mesh(result, mesh, deformed, derivatives, &bounds);
    let per_vertex = Distortions::of(&derivatives);
    let per_triangle = Distortions::of(
        &bdh_core::distortion::PlDistortion::new(&source, &deformed, &triangles).triangles,
    );
    let solution = Solution {
        generation: req.generation,
        space: req.scene.space,
        method: None,
        source: source.iter().map(|&z| c32(z)).collect(),
        deformed: deformed.iter().map(|&z| c32(z)).collect(),
        edges: bdh_render::edge_list(&triangles),
        triangles,
        per_vertex,
        per_triangle,
        mesh_holds: mesh_certificate.holds,
        mesh_certificate: if mesh_added > 0 {
            format!(
                "{} (refined by {mesh_added} vertices)",
                mesh_certificate.describe()
            )
        } else {
            mesh_certificate.describe()
        },
        handles_reached: handle_vertices
            .iter()
            .map(|&v| [deformed[v as usize].re, deformed[v as usize].im])
            .collect(),
        zeros,
        samples: disc.a.iter().map(|z| [z.re, z.im]).collect(),
        status,
        iterations,
        timings,
        bounds_hold: certificate.bounds_hold
            && certificate
                .proof
                .as_ref()
                .is_none_or(|p| p.status == bdh_core::proof::ProofStatus::Proved),
        certificate: describe(&certificate, req),
        latency_ms: start.elapsed().as_secs_f64() * 1e3,
        received_at: start,
        sent_at: Instant::now(),
    };
    // The samples added by resampling and the warm start stay for the next drag.
    if let Some(kept) = cache.as_mut()
        && kept.key == key
        && kept.base == req.base
    {
        (kept.disc, kept.warm) = (disc, warm);
    }
    Outcome::Done(Box::new(solution))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::document::Document;

    #[test]
    fn a_burst_of_requests_makes_few_solves_and_ends_on_the_last() {
        let worker = Worker::spawn(|| {});
        let doc = Document::built_in();
        for generation in 1..=100 {
            let mut scene = doc.scene.clone();
            scene.bounds.sigma_min = 0.2 + 0.001 * generation as f64;
            worker.request(Request {
                generation,
                scene,
                base: doc.base.clone(),
                fresh: true,
                method: None,
            });
        }
        let mut last = None;
        let deadline = Instant::now() + std::time::Duration::from_secs(120);
        while Instant::now() < deadline {
            for o in worker.poll() {
                last = Some(o);
            }
            if let Some(Outcome::Done(s)) = &last
                && s.generation == 100
            {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let Some(Outcome::Done(s)) = last else {
            panic!("no result: {last:?}")
        };
        assert_eq!(s.generation, 100);
        let solves = worker.stats.solves.load(Ordering::Relaxed);
        assert!(solves < 20, "{solves} solves for 100 requests");
        assert_eq!(
            worker.stats.setups.load(Ordering::Relaxed),
            1,
            "the shape did not change"
        );
        assert!(s.bounds_hold, "{}", s.certificate);
    }

    /// A seeded sequence of drag updates (cage moves in each space, checked at the samples
    /// only) holds the bounds at every check, the mesh vertices included.
    #[test]
    fn drag_updates_hold_at_the_mesh_vertices() {
        let mut doc = Document::built_in();
        let (mut cache, mut references) = (None, ReferenceCache::default());
        let (cancel, stats) = (Arc::new(AtomicBool::new(false)), Stats::default());
        let mut x: u64 = 0x2545_f491_4f6c_dd1d;
        let mut random = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let home = doc.cage_targets().unwrap().to_vec();
        let mut generation = 0;
        for space in [Space::H, Space::Lpsi, Space::Lnu] {
            doc.scene.space = space;
            for step in 0..40 {
                let fresh = step == 0;
                if !fresh {
                    let cage = cache
                        .as_ref()
                        .map(|c: &Kept| c.disc.cage.vertices().to_vec());
                    let index = (random() * home.len() as f64) as usize % home.len();
                    let now = doc.cage_targets().unwrap()[index];
                    let target = [
                        now[0] + 0.4 * (random() - 0.5) + 0.3 * (home[index][0] - now[0]),
                        now[1] + 0.4 * (random() - 0.5) + 0.3 * (home[index][1] - now[1]),
                    ];
                    crate::command::Command::MoveCageTarget { index, target }
                        .apply(&mut doc, &cage.unwrap())
                        .unwrap();
                }
                generation += 1;
                let req = Request {
                    generation,
                    scene: doc.scene.clone(),
                    base: doc.base.clone(),
                    fresh,
                    method: None,
                };
                match solve(&req, &mut cache, &mut references, &cancel, &stats) {
                    Outcome::Done(s) => assert!(
                        s.bounds_hold,
                        "{} update {step}: {}",
                        space.name(),
                        s.certificate
                    ),
                    Outcome::Failed { message, .. } => panic!("{message}"),
                }
            }
        }
    }
}
