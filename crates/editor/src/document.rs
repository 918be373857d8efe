//! The document: the scene being edited, exactly what is saved, plus where it came from.

use std::path::{Path, PathBuf};

use bdh_core::Complex64;
use bdh_core::polygon::Polygon;
use bdh_core::scene::{BoundsSpec, FORMAT, ReferenceSpec, Scene, ShapeSpec};
use bdh_core::spaces::Space;

/// The built-in scene the editor opens with: a bar bent by its cage, two positional constraints.
pub const BUILT_IN: &str = include_str!("../../../assets/scenes/editor_default.json");

/// The scene and the folder its relative paths refer to.
#[derive(Debug, Clone, PartialEq)]
pub struct Document {
    pub scene: Scene,
    pub base: PathBuf,
    /// Where it was loaded from or last saved, if anywhere.
    pub path: Option<PathBuf>,
}

impl Document {
    /// The built-in bar.
    pub fn built_in() -> Self {
        Self {
            scene: Scene::from_json_str(BUILT_IN).expect("the built-in scene is valid"),
            base: PathBuf::from("."),
            path: None,
        }
    }

    /// Opens a scene (`.json` with `"format": "bdh-scene/1"`) or a shape (`.json` point list,
    /// `.obj`). A shape becomes a scene with the identity cage deformation. The document is checked
    /// by building its polygon, cage and reference, so a bad file is an error here, not later.
    pub fn open(path: &Path) -> Result<Self, String> {
        bdh_core::limits::check_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let is_scene = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|v| v.get("format").cloned())
            .is_some();
        let scene = if is_scene {
            Scene::from_json_str(&text).map_err(|e| format!("{}: {e}", path.display()))?
        } else {
            let polygon =
                Polygon::from_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
            scene_for_shape(&polygon, path)
        };
        let doc = Self {
            scene,
            base,
            path: Some(path.to_path_buf()),
        };
        doc.cage_vertices()?;
        Ok(doc)
    }

    /// The polygon of the scene.
    pub fn polygon(&self) -> Result<Polygon, String> {
        self.scene.polygon(&self.base).map_err(|e| e.to_string())
    }

    /// The cage vertices the projection uses (and the cage handles of cage mode).
    pub fn cage_vertices(&self) -> Result<Vec<Complex64>, String> {
        let polygon = self.polygon()?;
        let cage = self.scene.cage(&polygon).map_err(|e| e.to_string())?;
        // Mesh-based references (ARAP, har-ARAP, harmonic coordinates) are checked by the worker,
        // which has the mesh.
        if !self.scene.reference.needs_mesh() {
            self.scene
                .reference_map(&polygon, &cage, None)
                .map_err(|e| e.to_string())?;
        }
        Ok(cage.vertices().to_vec())
    }

    /// Cage targets of a cage-deformation or harmonic-coordinates reference.
    pub fn cage_targets(&self) -> Option<&[[f64; 2]]> {
        self.scene.reference.cage_targets().map(Vec::as_slice)
    }

    /// Saves atomically (temporary file, then rename) and makes `path` the document's: the
    /// scene's relative paths (shape file, texture image) are rewritten for its folder, so they
    /// still name the same files.
    pub fn save(&mut self, path: &Path) -> Result<(), String> {
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let scene = self.scene.rebased(&self.base, folder);
        scene
            .save(path)
            .map_err(|e| format!("cannot save {}: {e}", path.display()))?;
        self.scene = scene;
        self.base = folder.to_path_buf();
        self.path = Some(path.to_path_buf());
        Ok(())
    }
}

/// A scene for a bare shape: offset cage, identity cage deformation, default bounds, H.
pub fn scene_for_shape(polygon: &Polygon, path: &Path) -> Scene {
    let points: Vec<[f64; 2]> = polygon.vertices().iter().map(|z| [z.re, z.im]).collect();
    let mut scene = Scene {
        format: FORMAT.to_owned(),
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        shape: ShapeSpec {
            points: Some(points),
            file: None,
        },
        cage: None,
        mesh: Some(bdh_core::scene::MeshSpec { triangles: 3000 }),
        reference: ReferenceSpec::Cage { targets: vec![] },
        handles: vec![],
        bounds: BoundsSpec {
            sigma_min: 0.2,
            sigma_max: 5.0,
            k: 0.7,
        },
        space: Space::H,
        samples: Some(bdh_core::scene::SamplesSpec { boundary: 300 }),
        anchor: None,
        texture: None,
    };
    let cage = scene
        .cage(polygon)
        .map(|c| c.vertices().to_vec())
        .unwrap_or_default();
    scene.reference = ReferenceSpec::Cage {
        targets: cage.iter().map(|z| [z.re, z.im]).collect(),
    };
    scene
}
