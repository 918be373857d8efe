//! What a projection returns: the map, its certificate, each solve with its back end and status,
//! the resampling rounds and the time per stage.

use num_complex::Complex64;

use super::*;
use crate::certificate::Certificate;
use crate::conic::SolveStatus;
use crate::harmonic_map::LogHarmonicMap;

/// One conic solve inside a projection.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveRecord {
    /// Which problem: e.g. "h_socp", "log_fit", "psi_socp".
    pub name: &'static str,
    pub status: SolveStatus,
    pub iterations: u32,
    pub ms: f64,
    /// The back end that solved it ([`crate::conic::ConicSolution::backend`]).
    pub backend: &'static str,
}

/// Milliseconds per stage of a projection.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    pub reference: f64,
    pub solve: f64,
    pub integrate: f64,
    pub certificate: f64,
    pub total: f64,
}

/// Space-specific findings of a projection.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Diagnostics {
    /// Zeros of `Γ ≈ g_z` found by argument extraction (Lν, Lψ).
    pub zeros: Vec<Complex64>,
    /// Winding number of `g_z` along the boundary samples (Lν, Lψ).
    pub winding: Option<i64>,
    /// Winding number of `g_z` read from its values at the boundary samples alone.
    pub winding_at_samples: Option<i64>,
    /// Whether the zero count disagreed with the winding number.
    pub argument_adjusted: bool,
    /// Boundary samples where Lν's convexified Σ constraint (19) is active.
    pub sigma_max_active: Option<usize>,
    /// `|f(c_i) - f_i|` for each positional constraint, set by [`super::project`] in every
    /// space (only Lψ imposes them).
    pub handle_errors: Vec<f64>,
    /// Milliseconds spent finding the zeros of `Γ` over the mesh (Lν, Lψ).
    pub argument_ms: Option<f64>,
}

/// What one solve round produces: the map, where Φ is pinned, and diagnostics.
pub(crate) struct Solved {
    pub map: LogHarmonicMap,
    pub phi_vertex: u32,
    pub phi_value: Complex64,
    pub diagnostics: Diagnostics,
}

/// A projected map: coefficients (evaluable anywhere), the deformed mesh, its certificate.
#[derive(Debug, Clone)]
pub struct ProjectedMap {
    pub map: LogHarmonicMap,
    /// `f` at every mesh vertex.
    pub vertices: Vec<Complex64>,
    pub certificate: Certificate,
}

/// One solve round of the resampling loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Round {
    /// |A| in this round.
    pub samples: usize,
    /// The worst relative excess over the bounds that the certificate found (0 when they held).
    pub excess: f64,
    /// The boundary proof's status, where the certificate ran one.
    pub proof: Option<crate::proof::ProofStatus>,
}

/// The result of a projection: how the solves ended and, when they produced one, the map.
#[derive(Debug, Clone)]
pub struct Projection {
    pub space: Space,
    /// The worst status of the solves (`Solved` when all solved).
    pub status: SolveStatus,
    pub solves: Vec<SolveRecord>,
    /// `None` when a solve ended without a usable solution (see `status`).
    pub result: Option<ProjectedMap>,
    /// Rounds of adding violated dense samples to A.
    pub resampling_rounds: usize,
    /// Relative margin by which the bounds imposed at A were tightened in the last round.
    pub margin: f64,
    /// What the space reports beyond the certificate.
    pub diagnostics: Diagnostics,
    /// Each solve round, in order.
    pub rounds: Vec<Round>,
    pub timings: Timings,
}

impl Projection {
    /// Total interior-point iterations over all solves.
    pub fn iterations(&self) -> u32 {
        self.solves.iter().map(|s| s.iterations).sum()
    }

    /// How many solves each back end finished, in order of first use (`ipm`, `simplex`,
    /// `clarabel`, or `ipm+clarabel` for a solve the IPM handed to clarabel).
    pub fn backends(&self) -> Vec<(&'static str, usize)> {
        let mut counts: Vec<(&'static str, usize)> = Vec::new();
        for s in &self.solves {
            match counts.iter_mut().find(|(b, _)| *b == s.backend) {
                Some((_, c)) => *c += 1,
                None => counts.push((s.backend, 1)),
            }
        }
        counts
    }

    /// The back end that finished every solve, or `mixed`.
    pub fn backend(&self) -> &'static str {
        match self.backends().as_slice() {
            [] => "none",
            [(b, _)] => b,
            _ => "mixed",
        }
    }

    /// Solves that the IPM could not finish and handed to clarabel.
    pub fn fallbacks(&self) -> usize {
        self.solves
            .iter()
            .filter(|s| s.backend.ends_with("+clarabel"))
            .count()
    }

    /// Solves that ended without a usable solution.
    pub fn failed_solves(&self) -> usize {
        self.solves.iter().filter(|s| !s.status.is_usable()).count()
    }
}
