//! The scene format `bdh-scene/1` (docs/scene-format.md): a shape, its cage and mesh settings, a
//! reference map, positional constraints, distortion bounds and the space to project through.
//! Unknown fields and kinds are errors that name them; paths are relative to the scene file.
//!
//! [`Scene::setup`] turns a scene into what a projection needs: the validated polygon, the cage,
//! the mesh (with the anchor and handle sources as exact vertices), the [`Discretization`] and
//! the reference map.

use std::path::{Path, PathBuf};

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::cage::{Cage, CageError, CageOffset, CageParams};
use crate::distortion::Bounds;
use crate::harmonic_map::HarmonicMap;
use crate::mesh::{Mesh, MeshError, MeshParams};
use crate::polygon::{Polygon, ShapeError};
use crate::reference::ReferenceMap;
use crate::spaces::{Discretization, ProjectionSettings, Space};

/// The format tag every scene carries.
pub const FORMAT: &str = "bdh-scene/1";

/// A scene, exactly as saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub format: String,
    #[serde(default)]
    pub name: String,
    pub shape: ShapeSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cage: Option<CageSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<MeshSpec>,
    pub reference: ReferenceSpec,
    #[serde(default)]
    pub handles: Vec<Handle>,
    pub bounds: BoundsSpec,
    #[serde(default = "default_space")]
    pub space: Space,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<SamplesSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anchor: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<TextureSpec>,
}

/// A texture drawn on the shape: an image file (PNG or JPEG; a path relative to the scene's
/// folder, or absolute) and how shape points map to its coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureSpec {
    pub image: String,
    #[serde(default)]
    pub uv: UvSpec,
}

impl TextureSpec {
    /// The image's path for a scene in `base`.
    pub fn path(&self, base: &Path) -> PathBuf {
        base.join(&self.image)
    }
}

/// How a shape point `(x, y)` maps to texture coordinates `(u, v)`, `v` upward (OpenGL's and
/// OBJ's `vt`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum UvSpec {
    /// The shape's bounding box onto `[0, 1]²`.
    #[default]
    BoundingBox,
    /// `u = 0.5 + scale · x / W`, `v = 0.5 + scale · y / H`, with `W × H` the image's size in
    /// pixels: the convention of Chen & Weber's release (scale 100), in which the shared cages'
    /// images are drawn.
    Pixels {
        #[serde(default = "default_pixel_scale")]
        scale: f64,
    },
}

fn default_pixel_scale() -> f64 {
    100.0
}

impl UvSpec {
    /// The texture coordinates of `points` for a shape with bounding box `(lo, hi)` and an
    /// image of `size` pixels (which only [`UvSpec::Pixels`] reads).
    pub fn coordinates(
        &self,
        points: &[Complex64],
        (lo, hi): (Complex64, Complex64),
        size: (u32, u32),
    ) -> Vec<[f64; 2]> {
        match *self {
            UvSpec::BoundingBox => crate::obj::normalized_texcoords(points, lo, hi),
            UvSpec::Pixels { scale } => {
                let (w, h) = (f64::from(size.0.max(1)), f64::from(size.1.max(1)));
                points
                    .iter()
                    .map(|z| [0.5 + scale * z.re / w, 0.5 + scale * z.im / h])
                    .collect()
            }
        }
    }
}

fn default_space() -> Space {
    Space::H
}

/// `{"points": [[x, y], ...]}` or `{"file": "relative/path.obj|.json"}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
}

/// `{"offset": 0.001, "min_vertices": 25}` or `{"points": [[x, y], ...]}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CageSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_vertices: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
}

/// `{"triangles": 10000}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    pub triangles: usize,
}

/// `{"boundary": 1000}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplesSpec {
    pub boundary: usize,
}

/// A positional constraint: the point `source` of the shape should go to `target`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Handle {
    pub source: [f64; 2],
    pub target: [f64; 2],
}

/// `{"sigma_min": σ, "sigma_max": Σ, "k": k}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsSpec {
    pub sigma_min: f64,
    pub sigma_max: f64,
    pub k: f64,
}

impl BoundsSpec {
    /// As [`Bounds`].
    pub fn bounds(&self) -> Bounds {
        Bounds {
            sigma: self.sigma_min,
            big_sigma: self.sigma_max,
            k: self.k,
        }
    }
}

/// The reference map, by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// `f = Σ C_j φ_j + conj(Σ C_j ψ_j)` on its own cage; complex numbers as `[re, im]`.
    Harmonic {
        cage: Vec<[f64; 2]>,
        phi: Vec<[f64; 2]>,
        psi: Vec<[f64; 2]>,
    },
    /// Cauchy cage deformation `g = Σ C_j w_j` on the scene's cage, one target `w_j` per cage
    /// vertex (Weber et al. 2009). Holomorphic.
    Cage { targets: Vec<[f64; 2]> },
    /// Point-to-point Cauchy-Green coordinates: the holomorphic map on the scene's cage that best
    /// meets the scene's `handles` ([`crate::reference::p2p`]).
    P2p {},
    /// As-rigid-as-possible deformation of the mesh with the `handles` as hard constraints
    /// (Sorkine & Alexa 2007), a piecewise-linear reference ([`crate::reference::arap`]).
    Arap {},
    /// ARAP over the harmonic maps of the scene's cage with the `handles` as soft constraints
    /// (the paper's unconstrained har-ARAP, [`crate::reference::har_arap`]).
    HarArap {},
    /// Harmonic coordinates of the scene's cage (Joshi et al. 2007), one target per cage vertex:
    /// a piecewise-linear reference on a mesh of the cage's interior
    /// ([`crate::reference::harmonic_coordinates`]).
    HarmonicCoordinates { targets: Vec<[f64; 2]> },
}

impl ReferenceSpec {
    /// Whether the kind is built on the mesh (and is only checked once the mesh exists).
    pub fn needs_mesh(&self) -> bool {
        matches!(
            self,
            ReferenceSpec::Arap {}
                | ReferenceSpec::HarArap {}
                | ReferenceSpec::HarmonicCoordinates { .. }
        )
    }

    /// Whether the kind follows the `handles` (and the editor edits it in points mode).
    pub fn uses_handles(&self) -> bool {
        matches!(
            self,
            ReferenceSpec::P2p {} | ReferenceSpec::Arap {} | ReferenceSpec::HarArap {}
        )
    }

    /// The per-cage-vertex targets of the `cage` and `harmonic_coordinates` kinds.
    pub fn cage_targets(&self) -> Option<&Vec<[f64; 2]>> {
        match self {
            ReferenceSpec::Cage { targets } | ReferenceSpec::HarmonicCoordinates { targets } => {
                Some(targets)
            }
            _ => None,
        }
    }

    /// The kind's name.
    pub fn kind(&self) -> &'static str {
        match self {
            ReferenceSpec::Harmonic { .. } => "harmonic",
            ReferenceSpec::Cage { .. } => "cage",
            ReferenceSpec::P2p {} => "p2p",
            ReferenceSpec::Arap {} => "arap",
            ReferenceSpec::HarArap {} => "har_arap",
            ReferenceSpec::HarmonicCoordinates { .. } => "harmonic_coordinates",
        }
    }
}

/// Why a scene could not be loaded or set up.
#[derive(Debug, Error)]
pub enum SceneError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid scene: {0}")]
    Parse(String),
    #[error("unsupported scene format '{0}' (expected '{FORMAT}')")]
    Format(String),
    #[error("shape: {0}")]
    Shape(#[from] ShapeError),
    #[error("shape: give exactly one of \"points\" and \"file\"")]
    ShapeSpec,
    #[error("cage: give either \"points\" or \"offset\"/\"min_vertices\", not both")]
    CageSpec,
    #[error("cage: {0}")]
    Cage(#[from] CageError),
    #[error("mesh: {0}")]
    Mesh(#[from] MeshError),
    #[error(
        "bounds: need 0 < sigma_min <= sigma_max < inf and 0 <= k < 1, got sigma_min {sigma_min}, sigma_max {sigma_max}, k {k}"
    )]
    Bounds {
        sigma_min: f64,
        sigma_max: f64,
        k: f64,
    },
    #[error("{0}")]
    Limit(#[from] crate::limits::LimitError),
    #[error("texture: {0}")]
    Texture(String),
    #[error("samples: boundary needs at least 3 samples, got {0}")]
    Samples(usize),
    #[error("reference: {0}")]
    Reference(String),
    #[error("anchor ({x}, {y}) lies outside the shape")]
    AnchorOutside { x: f64, y: f64 },
    #[error("handle {index}: source ({x}, {y}) lies outside the shape")]
    HandleOutside { index: usize, x: f64, y: f64 },
}

fn cx(p: [f64; 2]) -> Complex64 {
    Complex64::new(p[0], p[1])
}

/// A scene made ready for projection.
pub struct SceneSetup {
    pub discretization: Discretization,
    pub reference: Box<dyn ReferenceMap>,
    pub bounds: Bounds,
    pub space: Space,
    /// Mesh vertex of each handle's source.
    pub handle_vertices: Vec<u32>,
}

impl Scene {
    /// Parses a scene from JSON text.
    pub fn from_json_str(text: &str) -> Result<Self, SceneError> {
        let scene: Scene =
            serde_json::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))?;
        if scene.format != FORMAT {
            return Err(SceneError::Format(scene.format));
        }
        if let Some(t) = &scene.texture {
            let scale_ok = match t.uv {
                UvSpec::Pixels { scale } => scale.is_finite() && scale > 0.0,
                UvSpec::BoundingBox => true,
            };
            if t.image.trim().is_empty() || !scale_ok {
                return Err(SceneError::Texture(
                    "needs an image path and a finite positive scale".into(),
                ));
            }
        }
        Ok(scene)
    }

    /// Reads a scene file.
    pub fn from_file(path: &Path) -> Result<Self, SceneError> {
        crate::limits::check_file(path)?;
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json_str(&text)
    }

    /// The handles as Lψ's positional constraints, `handle_vertices` being the mesh vertex of
    /// each handle's source ([`SceneSetup::handle_vertices`]).
    pub fn positional_constraints(
        &self,
        handle_vertices: &[u32],
    ) -> Vec<crate::spaces::l_psi::PositionalConstraint> {
        self.handles
            .iter()
            .zip(handle_vertices)
            .map(|(h, &vertex)| crate::spaces::l_psi::PositionalConstraint {
                vertex,
                target: cx(h.target),
            })
            .collect()
    }

    /// Writes the scene atomically (temporary file, then rename; [`crate::obj::write_atomically`]).
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        self.save_through(path, |w, bytes| w.write_all(bytes))
    }

    /// [`Scene::save`] with the bytes written to the temporary file by `write` (a test's
    /// failing writer stands in for a full disk or a crash).
    pub fn save_through(
        &self,
        path: &Path,
        write: impl FnOnce(&mut dyn std::io::Write, &[u8]) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).expect("scenes serialize");
        crate::obj::write_atomically(path, |w| write(w, text.as_bytes()))
    }

    /// This scene with its relative paths (the shape's file, the texture's image) rewritten so
    /// that, read from the folder `to`, they name the files they named from the folder `from`
    /// (a scene saved into another folder keeps its files). Absolute paths stay as they are.
    pub fn rebased(&self, from: &Path, to: &Path) -> Scene {
        let rebase = |file: &str| -> String {
            let file = Path::new(file);
            if file.is_absolute() {
                return file.display().to_string();
            }
            let target = lexical_absolute(&from.join(file));
            relative_path(&target, &lexical_absolute(to))
                .display()
                .to_string()
        };
        let mut scene = self.clone();
        if let Some(file) = &mut scene.shape.file {
            *file = rebase(file);
        }
        if let Some(texture) = &mut scene.texture {
            texture.image = rebase(&texture.image);
        }
        scene
    }

    /// The polygon, reading `shape.file` relative to `base` (the scene's folder).
    pub fn polygon(&self, base: &Path) -> Result<Polygon, SceneError> {
        match (&self.shape.points, &self.shape.file) {
            (Some(points), None) => Ok(Polygon::new(points).map_err(ShapeError::from)?),
            (None, Some(file)) => Ok(Polygon::from_file(&base.join(file))?),
            _ => Err(SceneError::ShapeSpec),
        }
    }

    /// The validated bounds.
    pub fn bounds(&self) -> Result<Bounds, SceneError> {
        let b = self.bounds.bounds();
        if !b.is_valid() {
            return Err(SceneError::Bounds {
                sigma_min: b.sigma,
                sigma_max: b.big_sigma,
                k: b.k,
            });
        }
        Ok(b)
    }

    /// Builds the polygon, cage, mesh, discretization and reference. `settings` gives the defaults
    /// that the scene's `samples` override.
    pub fn setup(
        &self,
        base: &Path,
        settings: ProjectionSettings,
    ) -> Result<SceneSetup, SceneError> {
        self.setup_cached(base, settings, &mut ReferenceCache::default())
    }

    /// The mesh parameters of the scene on its `polygon`: its triangle count, and the anchor
    /// (when given) and the handles' sources as extra vertices, each checked to lie in the
    /// polygon.
    pub fn mesh_params(&self, polygon: &Polygon) -> Result<MeshParams, SceneError> {
        let inside = |z: Complex64| polygon.contains(z) || polygon.distance_to_boundary(z) == 0.0;
        let mut extra = Vec::new();
        if let Some(a) = self.anchor {
            if !polygon.contains(cx(a)) {
                return Err(SceneError::AnchorOutside { x: a[0], y: a[1] });
            }
            extra.push(cx(a));
        }
        for (index, h) in self.handles.iter().enumerate() {
            if !inside(cx(h.source)) {
                return Err(SceneError::HandleOutside {
                    index,
                    x: h.source[0],
                    y: h.source[1],
                });
            }
            extra.push(cx(h.source));
        }
        Ok(MeshParams {
            triangles: self.mesh.as_ref().map_or(10_000, |m| m.triangles),
            extra_vertices: extra,
            ..Default::default()
        })
    }

    /// [`Scene::setup`] that leaves the reference's precomputation in `cache` for later
    /// [`Scene::reference_map_cached`] calls on the same shape (it is reset first).
    pub fn setup_cached(
        &self,
        base: &Path,
        mut settings: ProjectionSettings,
        cache: &mut ReferenceCache,
    ) -> Result<SceneSetup, SceneError> {
        *cache = ReferenceCache::default();
        let bounds = self.bounds()?;
        let polygon = self.polygon(base)?;
        crate::limits::check(
            "the handle count",
            self.handles.len() as u64,
            crate::limits::MAX_HANDLES as u64,
        )?;
        let cage = self.cage(&polygon)?;
        if let Some(s) = &self.samples {
            if s.boundary < 3 {
                return Err(SceneError::Samples(s.boundary));
            }
            settings.boundary_samples = s.boundary;
        }
        let params = self.mesh_params(&polygon)?;
        crate::limits::check_discretization(
            cage.len(),
            settings
                .boundary_samples
                .max(crate::spaces::MIN_SAMPLES_PER_CAGE_VERTEX * cage.len()),
            settings.certificate_density,
            params.triangles,
        )?;
        let mesh = Mesh::build(&polygon, &params)?;
        let offset = usize::from(self.anchor.is_some());
        let handle_vertices = mesh.extra_vertices()[offset..].to_vec();
        let anchor_vertex = match self.anchor {
            Some(_) => mesh.extra_vertices()[0],
            None => deepest_vertex(&mesh, &polygon),
        };
        let reference =
            self.reference_map_cached(&polygon, &cage, Some((&mesh, &handle_vertices)), cache)?;
        Ok(SceneSetup {
            discretization: Discretization::new(polygon, cage, mesh, anchor_vertex, settings),
            reference,
            bounds,
            space: self.space,
            handle_vertices,
        })
    }

    /// The set-up of this scene on `disc`, which an earlier set-up of a scene with the same
    /// shape, cage, mesh, anchor, handle sources and samples made (a drag keeps it, with what
    /// its projections added): only the reference, from `cache`'s kept systems, and the bounds
    /// are made anew.
    pub fn setup_on(
        &self,
        disc: Discretization,
        cache: &mut ReferenceCache,
    ) -> Result<SceneSetup, SceneError> {
        let offset = usize::from(self.anchor.is_some());
        let handle_vertices = disc.mesh.extra_vertices()[offset..].to_vec();
        let reference = self.reference_map_cached(
            &disc.polygon,
            &disc.cage,
            Some((&disc.mesh, &handle_vertices)),
            cache,
        )?;
        Ok(SceneSetup {
            bounds: self.bounds()?,
            discretization: disc,
            reference,
            space: self.space,
            handle_vertices,
        })
    }

    /// The cage of the scene for `polygon`: explicit points or the offset cage.
    pub fn cage(&self, polygon: &Polygon) -> Result<Cage, SceneError> {
        Ok(match &self.cage {
            Some(CageSpec {
                points: Some(points),
                offset: None,
                min_vertices: None,
            }) => Cage::explicit(points, polygon)?,
            Some(CageSpec {
                points: Some(_), ..
            }) => return Err(SceneError::CageSpec),
            spec => {
                let defaults = CageParams::default();
                Cage::offset(
                    polygon,
                    &CageParams {
                        offset: spec
                            .as_ref()
                            .and_then(|s| s.offset)
                            .map_or(defaults.offset, CageOffset::Fraction),
                        min_vertices: spec
                            .as_ref()
                            .and_then(|s| s.min_vertices)
                            .unwrap_or(defaults.min_vertices),
                        ..defaults
                    },
                )?
            }
        })
    }

    /// The reference map of the scene (`cage` is the scene's cage, for the `cage` kind; the mesh
    /// and the mesh vertex of each handle are needed by mesh-based kinds such as `arap`).
    pub fn reference_map(
        &self,
        polygon: &Polygon,
        cage: &Cage,
        mesh: Option<(&Mesh, &[u32])>,
    ) -> Result<Box<dyn ReferenceMap>, SceneError> {
        self.reference_map_cached(polygon, cage, mesh, &mut ReferenceCache::default())
    }

    /// [`Scene::reference_map`] reusing what `cache` holds from the previous call with the same
    /// kind, cage, mesh and handle sources: the P2P and har-ARAP normal matrices, the ARAP
    /// factorisation, the harmonic coordinates; ARAP and har-ARAP start from the previous
    /// solution (a drag is then a few iterations). The cache is only valid for one polygon, cage
    /// and mesh; callers drop it when those change.
    pub fn reference_map_cached(
        &self,
        polygon: &Polygon,
        cage: &Cage,
        mesh: Option<(&Mesh, &[u32])>,
        cache: &mut ReferenceCache,
    ) -> Result<Box<dyn ReferenceMap>, SceneError> {
        let sources: Vec<Complex64> = self.handles.iter().map(|h| cx(h.source)).collect();
        let targets: Vec<Complex64> = self.handles.iter().map(|h| cx(h.target)).collect();
        let key = ReferenceKey {
            kind: self.reference.kind(),
            cage: cage.vertices().to_vec(),
            triangles: mesh.map(|(m, _)| m.triangles().len()),
            sources: sources.clone(),
        };
        if cache.key.as_ref() != Some(&key) {
            *cache = ReferenceCache {
                key: Some(key),
                ..Default::default()
            };
        }
        match &self.reference {
            ReferenceSpec::Arap {} => {
                let (mesh, handle_vertices) =
                    mesh.ok_or_else(|| SceneError::Reference("arap: needs the mesh".into()))?;
                cache.arap(mesh, handle_vertices, &targets)
            }
            ReferenceSpec::HarArap {} => {
                let (mesh, _) =
                    mesh.ok_or_else(|| SceneError::Reference("har_arap: needs the mesh".into()))?;
                cache.har_arap(polygon, cage, mesh, &sources, &targets)
            }
            ReferenceSpec::HarmonicCoordinates { targets } => {
                let targets = cage_targets("harmonic_coordinates", targets, cage)?;
                let triangles = mesh.map_or(10_000, |(m, _)| m.triangles().len());
                cache.harmonic_coordinates(cage, triangles, &targets)
            }
            ReferenceSpec::P2p {} => cache.p2p(polygon, cage, &sources, &targets),
            ReferenceSpec::Cage { targets } => Ok(Box::new(HarmonicMap {
                cage: cage.vertices().to_vec(),
                phi: cage_targets("cage", targets, cage)?,
                psi: vec![Complex64::new(0.0, 0.0); cage.len()],
            })),
            ReferenceSpec::Harmonic { cage, phi, psi } => {
                harmonic_reference(polygon, cage, phi, psi)
            }
        }
    }
}

/// The `harmonic` reference of a scene: its own cage with φ and ψ, checked to contain the
/// shape and turned counterclockwise (the three reversed together) where given clockwise.
fn harmonic_reference(
    polygon: &Polygon,
    cage: &[[f64; 2]],
    phi: &[[f64; 2]],
    psi: &[[f64; 2]],
) -> Result<Box<dyn ReferenceMap>, SceneError> {
    if phi.len() != cage.len() || psi.len() != cage.len() {
        return Err(SceneError::Reference(format!(
            "harmonic: cage has {} vertices but phi has {} and psi {}",
            cage.len(),
            phi.len(),
            psi.len()
        )));
    }
    // The map's coordinates are singular on its cage: it must contain the shape. Its vertices
    // are kept as given (no reordering), since φ, ψ refer to them.
    let (_, reversed) = Cage::winding_once(cage, polygon)
        .map_err(|e| SceneError::Reference(format!("harmonic: cage: {e}")))?;
    let mut map = HarmonicMap {
        cage: cage.iter().map(|&p| cx(p)).collect(),
        phi: phi.iter().map(|&p| cx(p)).collect(),
        psi: psi.iter().map(|&p| cx(p)).collect(),
    };
    if reversed {
        map.cage.reverse();
        map.phi.reverse();
        map.psi.reverse();
    }
    Ok(Box::new(map))
}

impl ReferenceCache {
    /// ARAP on `mesh` with its factorisation kept, from the last solution.
    fn arap(
        &mut self,
        mesh: &Mesh,
        handle_vertices: &[u32],
        targets: &[Complex64],
    ) -> Result<Box<dyn ReferenceMap>, SceneError> {
        if handle_vertices.is_empty() {
            return Err(SceneError::Reference(
                "arap: needs at least one handle".into(),
            ));
        }
        if self.arap.is_none() {
            let arap = crate::reference::arap::Arap::new(
                mesh.vertices(),
                mesh.triangles(),
                handle_vertices,
            )
            .map_err(SceneError::Reference)?;
            let identity = crate::reference::arap::PlMap::new(
                mesh.vertices(),
                mesh.vertices(),
                mesh.triangles(),
            );
            self.arap = Some((arap, identity, None));
        }
        let (arap, identity, previous) = self.arap.as_mut().expect("just set");
        let solution = arap.solve(targets, previous.as_deref(), 200, 1e-6);
        let map = identity.with_positions(&solution.positions);
        *previous = Some(solution.positions);
        Ok(Box::new(map))
    }

    /// ARAP over the harmonic subspace with its prefactored step kept, from the last map.
    fn har_arap(
        &mut self,
        polygon: &Polygon,
        cage: &Cage,
        mesh: &Mesh,
        sources: &[Complex64],
        targets: &[Complex64],
    ) -> Result<Box<dyn ReferenceMap>, SceneError> {
        if self.har_arap.is_none() {
            let system = crate::reference::har_arap::HarArap::new(
                cage.vertices(),
                &mesh.barycenters(),
                &mesh.areas(),
                sources,
                polygon.area(),
                polygon.diameter(),
            )
            .map_err(SceneError::Reference)?;
            self.har_arap = Some((system, None));
        }
        let (system, previous) = self.har_arap.as_mut().expect("just set");
        let map = system.solve(targets, previous.as_ref(), 200, 1e-6).map;
        *previous = Some(map.clone());
        Ok(Box::new(map))
    }

    /// Harmonic coordinates of `cage` (one Laplace solve per vertex, kept) deformed to `targets`.
    fn harmonic_coordinates(
        &mut self,
        cage: &Cage,
        triangles: usize,
        targets: &[Complex64],
    ) -> Result<Box<dyn ReferenceMap>, SceneError> {
        if self.harmonic_coordinates.is_none() {
            self.harmonic_coordinates = Some(
                crate::reference::harmonic_coordinates::HarmonicCoordinates::new(
                    cage.vertices(),
                    triangles,
                )
                .map_err(SceneError::Reference)?,
            );
        }
        let coordinates = self.harmonic_coordinates.as_ref().expect("just set");
        Ok(Box::new(coordinates.deform(targets)))
    }

    /// Point-to-point Cauchy-Green with its normal matrix kept.
    fn p2p(
        &mut self,
        polygon: &Polygon,
        cage: &Cage,
        sources: &[Complex64],
        targets: &[Complex64],
    ) -> Result<Box<dyn ReferenceMap>, SceneError> {
        if self.p2p.is_none() {
            let samples = 400;
            let a = crate::samples::BoundarySamples::uniform(polygon, samples).points;
            self.p2p = Some(crate::reference::p2p::P2pSystem::new(
                cage.vertices(),
                &a,
                polygon.perimeter() / samples as f64,
                sources,
                polygon.diameter(),
            ));
        }
        let system = self.p2p.as_ref().expect("just set");
        let map = system
            .solve(targets)
            .ok_or_else(|| SceneError::Reference("p2p: the system could not be factored".into()))?;
        Ok(Box::new(map))
    }
}

/// What [`Scene::reference_map_cached`] keeps between calls.
#[derive(Default)]
pub struct ReferenceCache {
    key: Option<ReferenceKey>,
    p2p: Option<crate::reference::p2p::P2pSystem>,
    /// The ARAP system, the identity PL map (its grid reused) and the last positions.
    arap: Option<(
        crate::reference::arap::Arap,
        crate::reference::arap::PlMap,
        Option<Vec<Complex64>>,
    )>,
    har_arap: Option<(crate::reference::har_arap::HarArap, Option<HarmonicMap>)>,
    harmonic_coordinates: Option<crate::reference::harmonic_coordinates::HarmonicCoordinates>,
}

/// What the cached systems depend on besides the polygon and mesh themselves.
#[derive(PartialEq)]
struct ReferenceKey {
    kind: &'static str,
    cage: Vec<Complex64>,
    triangles: Option<usize>,
    sources: Vec<Complex64>,
}

/// One finite target per cage vertex, for the `kind` that needs them.
fn cage_targets(
    kind: &str,
    targets: &[[f64; 2]],
    cage: &Cage,
) -> Result<Vec<Complex64>, SceneError> {
    if targets.len() != cage.len() {
        return Err(SceneError::Reference(format!(
            "{kind}: {} targets for a cage of {} vertices",
            targets.len(),
            cage.len()
        )));
    }
    if let Some(i) = targets
        .iter()
        .position(|t| !(t[0].is_finite() && t[1].is_finite()))
    {
        return Err(SceneError::Reference(format!(
            "{kind}: target {i} is not finite"
        )));
    }
    Ok(targets.iter().map(|&p| cx(p)).collect())
}

/// The mesh vertex farthest from the boundary: a default anchor well inside the shape.
fn deepest_vertex(mesh: &Mesh, polygon: &Polygon) -> u32 {
    let mut best = (0u32, -1.0);
    for (i, &v) in mesh.vertices().iter().enumerate() {
        let d = polygon.distance_to_boundary(v);
        if d > best.1 {
            best = (i as u32, d);
        }
    }
    best.0
}

/// `path` made absolute against the working directory, with `.` and `..` resolved lexically.
fn lexical_absolute(path: &Path) -> PathBuf {
    let path = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// The relative path from the folder `base` to `target`, both absolute and lexically normal.
fn relative_path(target: &Path, base: &Path) -> PathBuf {
    let (t, b): (Vec<_>, Vec<_>) = (target.components().collect(), base.components().collect());
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_texture(texture: &str) -> String {
        format!(
            r#"{{"format": "bdh-scene/1", "shape": {{"points": [[0,0],[2,0],[2,1],[0,1]]}},
               "reference": {{"kind": "cage", "targets": []}},
               "bounds": {{"sigma_min": 0.2, "sigma_max": 5, "k": 0.7}}, "texture": {texture}}}"#
        )
    }

    /// The texture of a scene: read with its uv convention (the bounding box by default, the
    /// shared cages' scale 100 for `pixels`), written back the same, and refused without an
    /// image or with a scale that is not finite and positive.
    #[test]
    fn a_texture_is_read_written_and_checked() {
        let s = Scene::from_json_str(&with_texture(r#"{"image": "a.png"}"#)).unwrap();
        let t = s.texture.clone().unwrap();
        assert_eq!((t.image.as_str(), t.uv), ("a.png", UvSpec::BoundingBox));
        assert_eq!(t.path(Path::new("scenes")), Path::new("scenes/a.png"));
        let s = Scene::from_json_str(&with_texture(
            r#"{"image": "a.png", "uv": {"kind": "pixels"}}"#,
        ))
        .unwrap();
        assert_eq!(
            s.texture.as_ref().unwrap().uv,
            UvSpec::Pixels { scale: 100.0 }
        );
        let again = Scene::from_json_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(again, s);
        for bad in [
            r#"{"image": ""}"#,
            r#"{"image": "a.png", "uv": {"kind": "pixels", "scale": -1}}"#,
            r#"{"image": "a.png", "uv": {"kind": "pixels", "scale": 0}}"#,
            r#"{"image": "a.png", "colour": 1}"#,
            r#"{"image": "a.png", "uv": {"kind": "cylinder"}}"#,
        ] {
            assert!(Scene::from_json_str(&with_texture(bad)).is_err(), "{bad}");
        }
        let plain = Scene::from_json_str(&with_texture("null")).unwrap();
        assert!(plain.texture.is_none());
        assert!(!serde_json::to_string(&plain).unwrap().contains("texture"));
    }

    /// The conventions in closed form: the bounding box onto the unit square, and the release's
    /// `u = 0.5 + 100 x / W`, `v = 0.5 + 100 y / H` for a 400 × 200 image.
    #[test]
    fn uv_conventions_in_closed_form() {
        let pts = [crate::c(0.0, 0.0), crate::c(2.0, 1.0), crate::c(1.0, 0.5)];
        let bbox = (crate::c(0.0, 0.0), crate::c(2.0, 1.0));
        let uv = UvSpec::BoundingBox.coordinates(&pts, bbox, (400, 200));
        assert_eq!(uv, vec![[0.0, 0.0], [1.0, 1.0], [0.5, 0.5]]);
        let uv = UvSpec::Pixels { scale: 100.0 }.coordinates(&pts, bbox, (400, 200));
        assert_eq!(uv, vec![[0.5, 0.5], [1.0, 1.0], [0.75, 0.75]]);
    }

    /// A save that fails halfway (a writer that takes half the bytes, then errors) leaves the
    /// old file as it was and no temporary file beside it.
    /// A scene saved into another folder names the same shape file and image from there;
    /// absolute paths stay.
    #[test]
    fn rebased_paths_name_the_same_files() {
        let mut scene = Scene::from_json_str(
            &std::fs::read_to_string(
                Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/bar_bend.json"),
            )
            .unwrap(),
        )
        .unwrap();
        scene.shape = ShapeSpec {
            points: None,
            file: Some("shapes/bar.json".into()),
        };
        scene.texture = Some(TextureSpec {
            image: "tex.png".into(),
            uv: UvSpec::BoundingBox,
        });
        let image = |s: &Scene| s.texture.as_ref().unwrap().image.clone();
        let a = Path::new("/data/scenes");
        let down = scene.rebased(a, Path::new("/data/scenes/saved"));
        assert_eq!(down.shape.file.as_deref(), Some("../shapes/bar.json"));
        assert_eq!(image(&down), "../tex.png");
        let across = scene.rebased(a, Path::new("/elsewhere/x/../y"));
        assert_eq!(image(&across), "../../data/scenes/tex.png");
        assert_eq!(scene.rebased(a, a), scene);
        let mut absolute = scene.clone();
        absolute.texture.as_mut().unwrap().image = "/pictures/tex.png".into();
        assert_eq!(
            image(&absolute.rebased(a, Path::new("/tmp"))),
            "/pictures/tex.png"
        );
    }

    #[test]
    fn an_interrupted_save_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scene.json");
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/scenes/bar_bend.json"
        ))
        .unwrap();
        let mut scene = Scene::from_json_str(&text).unwrap();
        scene.save(&path).unwrap();
        let before = std::fs::read(&path).unwrap();
        scene.name = "changed".into();
        let err = scene
            .save_through(&path, |w, bytes| {
                w.write_all(&bytes[..bytes.len() / 2])?;
                w.flush()?;
                Err(std::io::Error::other("disk full"))
            })
            .unwrap_err();
        assert_eq!(err.to_string(), "disk full");
        assert_eq!(std::fs::read(&path).unwrap(), before);
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "only the scene is left: {left:?}");
        // The same save through a writer that works replaces it.
        scene.save(&path).unwrap();
        assert_eq!(Scene::from_file(&path).unwrap().name, "changed");
    }

    const MINIMAL: &str = r#"{
        "format": "bdh-scene/1",
        "shape": {"points": [[0,0],[2,0],[2,1],[0,1]]},
        "mesh": {"triangles": 300},
        "reference": {"kind": "harmonic", "cage": [[-1,-1],[3,-1],[3,2],[-1,2]],
                      "phi": [[-1,-1],[3,-1],[3,2],[-1,2]], "psi": [[0,0],[0,0],[0,0],[0,0]]},
        "bounds": {"sigma_min": 0.2, "sigma_max": 5.0, "k": 0.7},
        "samples": {"boundary": 100}
    }"#;

    #[test]
    fn minimal_scene_sets_up() {
        let scene = Scene::from_json_str(MINIMAL).unwrap();
        assert_eq!(scene.space, Space::H);
        let setup = scene
            .setup(Path::new("."), ProjectionSettings::default())
            .unwrap();
        assert_eq!(setup.discretization.a.len(), 100);
        // The reference is the identity: its Cauchy cage deformation with φ = z_j.
        let w = setup.reference.derivatives(Complex64::new(1.0, 0.5));
        assert!((w.fz - 1.0).norm() < 1e-12 && w.fzbar.norm() < 1e-12);
        // Round trip.
        let back = Scene::from_json_str(&serde_json::to_string(&scene).unwrap()).unwrap();
        assert_eq!(back, scene);
    }

    #[test]
    fn every_reference_kind_with_untouched_handles_is_the_identity() {
        for reference in [
            r#"{"kind": "p2p"}"#,
            r#"{"kind": "arap"}"#,
            r#"{"kind": "har_arap"}"#,
            r#"{"kind": "cage", "targets": []}"#,
            r#"{"kind": "harmonic_coordinates", "targets": []}"#,
        ] {
            let text = MINIMAL
                .replace(
                    r#"{"kind": "harmonic", "cage": [[-1,-1],[3,-1],[3,2],[-1,2]],
                      "phi": [[-1,-1],[3,-1],[3,2],[-1,2]], "psi": [[0,0],[0,0],[0,0],[0,0]]}"#,
                    reference,
                )
                .replace(
                    r#""samples""#,
                    r#""handles": [{"source": [0.5, 0.5], "target": [0.5, 0.5]}], "samples""#,
                );
            let mut scene = Scene::from_json_str(&text).unwrap();
            let poly = scene.polygon(Path::new(".")).unwrap();
            let cage: Vec<[f64; 2]> = scene
                .cage(&poly)
                .unwrap()
                .vertices()
                .iter()
                .map(|z| [z.re, z.im])
                .collect();
            match &mut scene.reference {
                ReferenceSpec::Cage { targets }
                | ReferenceSpec::HarmonicCoordinates { targets } => *targets = cage,
                _ => {}
            }
            let setup = scene
                .setup(Path::new("."), ProjectionSettings::default())
                .unwrap();
            for z in [Complex64::new(0.3, 0.2), Complex64::new(1.7, 0.8)] {
                assert!(
                    (setup.reference.eval(z) - z).norm() < 1e-9,
                    "{}",
                    scene.reference.kind()
                );
                let w = setup.reference.derivatives(z);
                assert!((w.fz - 1.0).norm() < 1e-9 && w.fzbar.norm() < 1e-9);
            }
        }
        // Targets that do not match the cage are named.
        let text = MINIMAL.replace(
            r#"{"kind": "harmonic", "cage": [[-1,-1],[3,-1],[3,2],[-1,2]],
                      "phi": [[-1,-1],[3,-1],[3,2],[-1,2]], "psi": [[0,0],[0,0],[0,0],[0,0]]}"#,
            r#"{"kind": "harmonic_coordinates", "targets": [[0, 0]]}"#,
        );
        let e = Scene::from_json_str(&text)
            .unwrap()
            .setup(Path::new("."), ProjectionSettings::default())
            .err()
            .unwrap();
        assert!(
            e.to_string().contains("harmonic_coordinates: 1 targets"),
            "{e}"
        );
    }

    #[test]
    fn unknown_fields_and_kinds_are_named() {
        let e = Scene::from_json_str(&MINIMAL.replace("\"mesh\"", "\"meshh\"")).unwrap_err();
        assert!(e.to_string().contains("meshh"), "{e}");
        let e = Scene::from_json_str(&MINIMAL.replace("\"harmonic\"", "\"spline\"")).unwrap_err();
        assert!(e.to_string().contains("spline"), "{e}");
        let e = Scene::from_json_str(&MINIMAL.replace("bdh-scene/1", "bdh-scene/9")).unwrap_err();
        assert!(e.to_string().contains("bdh-scene/9"), "{e}");
        let e = Scene::from_json_str(&MINIMAL.replace("\"k\": 0.7", "\"k\": 0.7, \"tau\": 2"))
            .unwrap_err();
        assert!(e.to_string().contains("tau"), "{e}");
    }

    #[test]
    fn invalid_values_are_named() {
        let bad_bounds =
            Scene::from_json_str(&MINIMAL.replace("\"k\": 0.7", "\"k\": 1.5")).unwrap();
        let e = bad_bounds
            .setup(Path::new("."), ProjectionSettings::default())
            .err()
            .unwrap();
        assert!(matches!(e, SceneError::Bounds { .. }), "{e}");
        let small_cage = Scene::from_json_str(&MINIMAL.replace(
            "[3,2],[-1,2]],\n                      \"phi\"",
            "[1,2],[-1,2]],\n                      \"phi\"",
        ))
        .unwrap();
        let e = small_cage
            .setup(Path::new("."), ProjectionSettings::default())
            .err()
            .unwrap();
        assert!(e.to_string().contains("reference"), "{e}");
        let mut outside = Scene::from_json_str(MINIMAL).unwrap();
        outside.handles.push(Handle {
            source: [5.0, 5.0],
            target: [0.0, 0.0],
        });
        let e = outside
            .setup(Path::new("."), ProjectionSettings::default())
            .err()
            .unwrap();
        assert!(
            matches!(e, SceneError::HandleOutside { index: 0, .. }),
            "{e}"
        );
    }
}
