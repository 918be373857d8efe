//! Every edit of the scene is a [`Command`], applied once per frame by the app. Undo and redo
//! keep snapshots of the document (scenes are small), so undo restores a state exactly.

use bdh_core::scene::{Handle, ReferenceSpec, TextureSpec};
use bdh_core::spaces::Space;

use crate::document::Document;

/// The reference kinds the panel offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceKind {
    Cage,
    HarmonicCoordinates,
    P2p,
    Arap,
    HarArap,
}

impl ReferenceKind {
    /// The kind of a scene's reference (harmonic references count as none of these).
    pub fn of(spec: &ReferenceSpec) -> Option<Self> {
        match spec {
            ReferenceSpec::Cage { .. } => Some(Self::Cage),
            ReferenceSpec::P2p {} => Some(Self::P2p),
            ReferenceSpec::Arap {} => Some(Self::Arap),
            ReferenceSpec::HarArap {} => Some(Self::HarArap),
            ReferenceSpec::HarmonicCoordinates { .. } => Some(Self::HarmonicCoordinates),
            ReferenceSpec::Harmonic { .. } => None,
        }
    }
}

/// An edit of the document.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Replace the whole document (open a file, the built-in scene).
    Load(Box<Document>),
    SetSpace(Space),
    SetBounds {
        sigma_min: f64,
        sigma_max: f64,
        k: f64,
    },
    SetBoundarySamples(usize),
    SetTriangles(usize),
    /// The scene's texture image and its uv convention (`None`: the checkerboard).
    SetTexture(Option<TextureSpec>),
    /// Move cage vertex `index` to `target` (cage mode).
    MoveCageTarget {
        index: usize,
        target: [f64; 2],
    },
    /// Add a positional constraint from `source` to `target` (points mode: the target is where
    /// the point is now, so adding a constraint moves nothing).
    AddHandle {
        source: [f64; 2],
        target: [f64; 2],
    },
    /// Move the target of handle `index`.
    MoveHandle {
        index: usize,
        target: [f64; 2],
    },
    RemoveHandle {
        index: usize,
    },
    /// Switch the reference kind: the Cauchy cage deformation (starting from the identity),
    /// point-to-point or ARAP (both from the handles).
    SetReference(ReferenceKind),
    /// Back to the identity: cage targets at the cage, handle targets at their sources.
    Reset,
}

impl Command {
    /// Whether consecutive commands of this kind merge into one undo step (a drag).
    fn merges_with(&self, previous: &Command) -> bool {
        matches!(
            (self, previous),
            (Command::MoveCageTarget { index: a, .. }, Command::MoveCageTarget { index: b, .. }) if a == b
        ) || matches!(
            (self, previous),
            (Command::MoveHandle { index: a, .. }, Command::MoveHandle { index: b, .. }) if a == b
        ) || matches!(
            (self, previous),
            (Command::SetBounds { .. }, Command::SetBounds { .. })
        )
    }

    /// Applies the command. `cage` is the current cage (for cage targets); returns an error
    /// message for a command that does not apply.
    pub fn apply(&self, doc: &mut Document, cage: &[bdh_core::Complex64]) -> Result<(), String> {
        let scene = &mut doc.scene;
        match self {
            Command::Load(d) => *doc = (**d).clone(),
            Command::SetSpace(s) => scene.space = *s,
            Command::SetBounds {
                sigma_min,
                sigma_max,
                k,
            } => {
                let b = bdh_core::distortion::Bounds {
                    sigma: *sigma_min,
                    big_sigma: *sigma_max,
                    k: *k,
                };
                if !b.is_valid() {
                    return Err(format!(
                        "bounds need 0 < σ <= Σ and 0 <= k < 1 (got σ {sigma_min}, Σ {sigma_max}, k {k})"
                    ));
                }
                scene.bounds = bdh_core::scene::BoundsSpec {
                    sigma_min: *sigma_min,
                    sigma_max: *sigma_max,
                    k: *k,
                };
            }
            Command::SetBoundarySamples(n) => {
                scene.samples = Some(bdh_core::scene::SamplesSpec {
                    boundary: (*n).max(3),
                })
            }
            Command::SetTriangles(n) => {
                scene.mesh = Some(bdh_core::scene::MeshSpec {
                    triangles: (*n).max(10),
                })
            }
            Command::SetTexture(texture) => scene.texture = texture.clone(),
            Command::MoveCageTarget { index, target } => {
                let mut targets = match scene.reference.cage_targets() {
                    Some(targets) if targets.len() == cage.len() => targets.clone(),
                    _ => cage.iter().map(|z| [z.re, z.im]).collect(),
                };
                let slot = targets.get_mut(*index).ok_or("no such cage vertex")?;
                *slot = *target;
                // Harmonic coordinates stay harmonic coordinates; anything else becomes the
                // Cauchy cage deformation.
                scene.reference = match scene.reference {
                    ReferenceSpec::HarmonicCoordinates { .. } => {
                        ReferenceSpec::HarmonicCoordinates { targets }
                    }
                    _ => ReferenceSpec::Cage { targets },
                };
            }
            Command::AddHandle { source, target } => scene.handles.push(Handle {
                source: *source,
                target: *target,
            }),
            Command::MoveHandle { index, target } => {
                scene
                    .handles
                    .get_mut(*index)
                    .ok_or("no such handle")?
                    .target = *target;
            }
            Command::RemoveHandle { index } => {
                if *index >= scene.handles.len() {
                    return Err("no such handle".into());
                }
                scene.handles.remove(*index);
            }
            Command::SetReference(kind) => {
                scene.reference = match kind {
                    ReferenceKind::Cage => ReferenceSpec::Cage {
                        targets: cage.iter().map(|z| [z.re, z.im]).collect(),
                    },
                    ReferenceKind::HarmonicCoordinates => ReferenceSpec::HarmonicCoordinates {
                        targets: match scene.reference.cage_targets() {
                            Some(t) if t.len() == cage.len() => t.clone(),
                            _ => cage.iter().map(|z| [z.re, z.im]).collect(),
                        },
                    },
                    ReferenceKind::P2p => ReferenceSpec::P2p {},
                    ReferenceKind::Arap => ReferenceSpec::Arap {},
                    ReferenceKind::HarArap => ReferenceSpec::HarArap {},
                };
            }
            Command::Reset => {
                if scene.reference.uses_handles() {
                    for h in &mut scene.handles {
                        h.target = h.source;
                    }
                    return Ok(());
                }
                let targets = cage.iter().map(|z| [z.re, z.im]).collect();
                scene.reference = match scene.reference {
                    ReferenceSpec::HarmonicCoordinates { .. } => {
                        ReferenceSpec::HarmonicCoordinates { targets }
                    }
                    _ => ReferenceSpec::Cage { targets },
                };
                for h in &mut scene.handles {
                    h.target = h.source;
                }
            }
        }
        Ok(())
    }
}

/// Undo/redo over document snapshots. Consecutive moves of the same handle (a drag) and
/// consecutive bound changes are one step until [`History::seal`].
#[derive(Debug, Default)]
pub struct History {
    undo: Vec<Document>,
    redo: Vec<Document>,
    open: Option<Command>,
}

impl History {
    /// Records that `command` is about to change `before`.
    pub fn record(&mut self, before: &Document, command: &Command) {
        let merge = self
            .open
            .as_ref()
            .is_some_and(|last| command.merges_with(last));
        if !merge {
            self.undo.push(before.clone());
        }
        self.open = Some(command.clone());
        self.redo.clear();
    }

    /// Ends a drag: the next move starts a new undo step.
    pub fn seal(&mut self) {
        self.open = None;
    }

    /// Undoes the last edit of `doc`.
    pub fn undo(&mut self, doc: &mut Document) -> bool {
        self.open = None;
        match self.undo.pop() {
            Some(before) => {
                self.redo.push(std::mem::replace(doc, before));
                true
            }
            None => false,
        }
    }

    /// Redoes the last undone edit.
    pub fn redo(&mut self, doc: &mut Document) -> bool {
        self.open = None;
        match self.redo.pop() {
            Some(after) => {
                self.undo.push(std::mem::replace(doc, after));
                true
            }
            None => false,
        }
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drag_is_one_undo_step_and_undo_restores_exactly() {
        let mut doc = Document::built_in();
        let cage = doc.cage_vertices().unwrap();
        let original = doc.clone();
        let mut history = History::default();
        for k in 0..5 {
            let cmd = Command::MoveCageTarget {
                index: 3,
                target: [1.0 + k as f64, 2.0],
            };
            history.record(&doc, &cmd);
            cmd.apply(&mut doc, &cage).unwrap();
        }
        history.seal();
        let cmd = Command::SetSpace(bdh_core::spaces::Space::Lpsi);
        history.record(&doc, &cmd);
        cmd.apply(&mut doc, &cage).unwrap();
        let after = doc.clone();
        assert!(history.undo(&mut doc));
        assert_eq!(doc.scene.space, original.scene.space);
        assert!(history.undo(&mut doc));
        assert_eq!(doc, original);
        assert!(!history.undo(&mut doc));
        assert!(history.redo(&mut doc) && history.redo(&mut doc));
        assert_eq!(doc, after);
    }

    #[test]
    fn invalid_bounds_are_refused() {
        let mut doc = Document::built_in();
        let cage = doc.cage_vertices().unwrap();
        let before = doc.clone();
        let e = Command::SetBounds {
            sigma_min: 2.0,
            sigma_max: 1.0,
            k: 0.5,
        }
        .apply(&mut doc, &cage);
        assert!(e.is_err());
        assert_eq!(doc, before);
    }
}
