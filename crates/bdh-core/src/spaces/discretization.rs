//! [`Discretization`]: everything a projection needs that depends only on the shape, the cage,
//! the mesh and the sample sets — the Cauchy matrices at the boundary samples A, the interior
//! samples B, the mesh vertices, the tree-quadrature nodes and the certificate's dense boundary
//! samples, and the reduced bases. It is built once per shape and setting; a projection (one
//! drag) only evaluates the reference, solves, and multiplies.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::*;
use crate::cage::Cage;
use crate::cauchy::{self, Order};
use crate::certificate::{Certificate, CertificateInput};
use crate::distortion::Bounds;
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap, Wirtinger};
use crate::integration::TreeQuadrature;
use crate::mesh::{Mesh, SpanningTree};
use crate::polygon::Polygon;
use crate::reference::ReferenceMap;
use crate::samples::BoundarySamples;

/// Interior samples of Lν's `E_ν` (24) per real degree of freedom of `ν` (`2n` for a cage of `n`
/// vertices), at most [`INTERIOR_SUBSAMPLE_MAX`] in all: more moves the objective less from its
/// value on all of B, at the price of rows in every Newton step (docs/tuning.md).
pub const INTERIOR_PER_DOF: usize = 3;
/// The most interior samples of Lν's `E_ν` (see [`INTERIOR_PER_DOF`]).
pub const INTERIOR_SUBSAMPLE_MAX: usize = 500;

/// |A| is at least this many samples per cage vertex ([`Discretization::new`] raises it): `Ψ'`
/// and `l` have two real degrees of freedom per cage vertex, and with fewer samples than a
/// few per vertex the bounds imposed at A leave the boundary between samples uncontrolled
/// (rounds of adding samples then chase violations from one gap to the next).
pub const MIN_SAMPLES_PER_CAGE_VERTEX: usize = 3;

/// A counter that a clone copies (rather than shares), so that what one clone does does not
/// change how another evaluates.
#[derive(Debug, Default)]
struct UseCount(std::sync::atomic::AtomicUsize);

impl Clone for UseCount {
    fn clone(&self) -> Self {
        Self(std::sync::atomic::AtomicUsize::new(
            self.0.load(std::sync::atomic::Ordering::Relaxed),
        ))
    }
}

/// A [`Discretization::samples_id`] no discretization has had before in this process.
fn next_samples_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// Everything a projection needs that depends only on the shape, cage, mesh and samples.
#[derive(Debug, Clone)]
pub struct Discretization {
    pub polygon: Polygon,
    pub cage: Cage,
    pub mesh: Mesh,
    pub tree: SpanningTree,
    /// The anchor z0 (a mesh vertex, the tree's root).
    pub anchor: Complex64,
    /// Boundary samples A (uniform, plus any added by resampling), counterclockwise.
    pub a: Vec<Complex64>,
    /// Arc length of each sample of A from the polygon's first vertex (increasing).
    pub a_arclength: Vec<f64>,
    /// Interior samples B (triangle barycenters).
    pub b: Vec<Complex64>,
    /// The certificate's dense boundary samples (and the polygon's corners).
    pub dense: Vec<Complex64>,
    /// Arc length of each dense sample.
    pub dense_arclength: Vec<f64>,
    /// Arc length of each polygon vertex.
    pub corner_arclength: Vec<f64>,
    pub settings: ProjectionSettings,
    pub(crate) c_a: DMatrix<Complex64>,
    pub(crate) d_a: DMatrix<Complex64>,
    pub(crate) d_b: Arc<DMatrix<Complex64>>,
    pub(crate) gram_b: Arc<DMatrix<f64>>,
    pub(crate) c_anchor: Vec<Complex64>,
    pub(crate) c_vertices: Arc<DMatrix<Complex64>>,
    pub(crate) d_vertices: Arc<DMatrix<Complex64>>,
    pub(crate) c_dense: Arc<DMatrix<Complex64>>,
    pub(crate) d_dense: Arc<DMatrix<Complex64>>,
    /// `C_j` at B, built on first use (the zero search of a fitted `Γ`).
    pub(crate) c_b: std::sync::OnceLock<Arc<DMatrix<Complex64>>>,
    pub(crate) quadrature: Arc<TreeQuadrature>,
    /// `C_j` at the tree-quadrature nodes, built at their second evaluation
    /// ([`Discretization::at_quadrature_nodes`]).
    c_quadrature: std::sync::OnceLock<Arc<DMatrix<Complex64>>>,
    /// How often maps were evaluated at the quadrature nodes (a clone starts from the count).
    quadrature_uses: UseCount,
    pub(crate) psi_basis: PsiBasis,
    /// The basis of (15), built on first use (H only) and dropped when A changes.
    pub(crate) log_basis: std::sync::OnceLock<LogBasis>,
    /// The size of Lν's interior subsample S ([`Discretization::interior_subsample`]) where
    /// set; else the default count.
    interior_count: Option<usize>,
    /// S and its weights, built on first use (Lν only).
    interior: std::sync::OnceLock<(Vec<usize>, Vec<f64>)>,
    pub(crate) log_bases: LogSpaceBases,
    /// See [`Discretization::samples_id`].
    pub(crate) samples_id: u64,
    /// The skip tests of the zero search for `Γ` of order `Value` and `First`, built on first
    /// use (they depend on mesh and cage only).
    pub(crate) skip_tests: [std::sync::OnceLock<Arc<crate::argument::SkipTest>>; 2],
}

impl Discretization {
    /// Precomputes the matrices for `mesh` of `polygon` with `cage`, rooted at mesh vertex
    /// `anchor_vertex`; |A| is raised to [`MIN_SAMPLES_PER_CAGE_VERTEX`] per cage vertex where
    /// `settings` ask for fewer (`settings.boundary_samples` then says how many).
    pub fn new(
        polygon: Polygon,
        cage: Cage,
        mesh: Mesh,
        anchor_vertex: u32,
        mut settings: ProjectionSettings,
    ) -> Self {
        let z = cage.vertices().to_vec();
        settings.boundary_samples = settings
            .boundary_samples
            .max(MIN_SAMPLES_PER_CAGE_VERTEX * z.len());
        let tree = mesh.spanning_tree(anchor_vertex);
        let anchor = mesh.vertices()[anchor_vertex as usize];
        let uniform = BoundarySamples::uniform(&polygon, settings.boundary_samples);
        let (a, a_arclength) = (uniform.points, uniform.arclength);
        let b = mesh.barycenters();
        let dense_samples = BoundarySamples::uniform(
            &polygon,
            settings.boundary_samples * settings.certificate_density.max(1),
        );
        let corner_arclength = corner_arclengths(&polygon);
        let mut dense = dense_samples.points;
        let mut dense_arclength = dense_samples.arclength;
        dense.extend_from_slice(polygon.vertices());
        dense_arclength.extend_from_slice(&corner_arclength);
        let d_b = cauchy::matrix(&z, &b, Order::First);
        let gram_b = complex_gram_real(&d_b);
        let quadrature = TreeQuadrature::new(&mesh, &tree, settings.quadrature_points, &z);
        let (c_a, d_a) = cauchy::value_and_first(&z, &a);
        let psi_basis = PsiBasis::new(&d_a, &gram_b, b.len());
        let mut c_anchor = vec![Complex64::new(0.0, 0.0); z.len()];
        cauchy::row(&z, anchor, Order::Value, &mut c_anchor);
        let (c_vertices, d_vertices) = cauchy::value_and_first(&z, mesh.vertices());
        let (c_dense, d_dense) = cauchy::value_and_first(&z, &dense);
        Self {
            c_vertices: Arc::new(c_vertices),
            d_vertices: Arc::new(d_vertices),
            c_dense: Arc::new(c_dense),
            d_dense: Arc::new(d_dense),
            c_b: std::sync::OnceLock::new(),
            c_quadrature: std::sync::OnceLock::new(),
            quadrature_uses: UseCount::default(),
            quadrature: Arc::new(quadrature),
            polygon,
            cage,
            mesh,
            tree,
            anchor,
            a,
            a_arclength,
            b,
            dense,
            dense_arclength,
            corner_arclength,
            settings,
            c_a,
            d_a,
            d_b: Arc::new(d_b),
            gram_b: Arc::new(gram_b),
            c_anchor,
            psi_basis,
            log_basis: std::sync::OnceLock::new(),
            interior_count: None,
            interior: std::sync::OnceLock::new(),
            log_bases: LogSpaceBases::default(),
            samples_id: next_samples_id(),
            skip_tests: Default::default(),
        }
    }

    /// `C_j` at B (built on first use).
    pub(crate) fn c_b(&self) -> Arc<DMatrix<Complex64>> {
        self.c_b
            .get_or_init(|| Arc::new(cauchy::matrix(self.cage.vertices(), &self.b, Order::Value)))
            .clone()
    }

    /// The precomputed skip test of the zero search for `Γ` of `order` (`Value` or `First`).
    pub(crate) fn skip_test(&self, order: Order) -> Arc<crate::argument::SkipTest> {
        let slot = usize::from(order != Order::Value);
        self.skip_tests[slot]
            .get_or_init(|| {
                let z = self.cage.vertices();
                let (value, derivative) = if order == Order::Value {
                    (self.c_b(), self.d_b.clone())
                } else {
                    (
                        self.d_b.clone(),
                        Arc::new(cauchy::matrix(z, &self.b, Order::Second)),
                    )
                };
                Arc::new(crate::argument::SkipTest::new(
                    z,
                    &self.mesh,
                    if order == Order::Value {
                        Order::Value
                    } else {
                        Order::First
                    },
                    value,
                    derivative,
                ))
            })
            .clone()
    }

    /// A back to the uniform samples of the settings (dropping those added by resampling).
    pub fn reset_samples(&mut self) {
        let uniform = BoundarySamples::uniform(&self.polygon, self.settings.boundary_samples);
        self.a = uniform.points;
        self.a_arclength = uniform.arclength;
        self.rebuild_a();
    }

    /// Adds dense samples (by index) to A, keeping A ordered along the boundary, and rebuilds
    /// what depends on A. Samples already in A are skipped; returns how many were added.
    pub fn add_dense_samples(&mut self, indices: &[usize]) -> usize {
        self.insert_dense_samples(indices)
            .map_or(0, |from| from.iter().filter(|f| f.is_none()).count())
    }

    /// [`Self::add_dense_samples`], returning for each sample of the new A the index it had
    /// in the old one (`None` for an added sample); `None` when nothing was added.
    pub(crate) fn insert_dense_samples(&mut self, indices: &[usize]) -> Option<Vec<Option<usize>>> {
        let new: Vec<(f64, Complex64)> = indices
            .iter()
            .map(|&i| (self.dense_arclength[i], self.dense[i]))
            .collect();
        self.insert_samples(&new)
    }

    /// Adds boundary points, each with its arc length, to A as
    /// [`Self::insert_dense_samples`] does.
    pub(crate) fn insert_samples(
        &mut self,
        new: &[(f64, Complex64)],
    ) -> Option<Vec<Option<usize>>> {
        let existing: std::collections::HashSet<u64> =
            self.a_arclength.iter().map(|s| s.to_bits()).collect();
        let mut merged: Vec<(f64, Complex64, Option<usize>)> = self
            .a_arclength
            .iter()
            .copied()
            .zip(self.a.iter().copied())
            .enumerate()
            .map(|(i, (s, p))| (s, p, Some(i)))
            .collect();
        let before = merged.len();
        for &(s, p) in new {
            if !existing.contains(&s.to_bits()) && !merged[before..].iter().any(|m| m.0 == s) {
                merged.push((s, p, None));
            }
        }
        if merged.len() == before {
            return None;
        }
        merged.sort_by(|x, y| x.0.total_cmp(&y.0));
        self.a_arclength = merged.iter().map(|m| m.0).collect();
        self.a = merged.iter().map(|m| m.1).collect();
        self.rebuild_a();
        Some(merged.iter().map(|m| m.2).collect())
    }

    /// The boundary between consecutive samples of A: for each `i`, the polygon vertices passed
    /// on the way from `p_i` to `p_{i+1}` (cyclically).
    pub fn a_gaps(&self) -> Vec<Vec<Complex64>> {
        let total = self.polygon.perimeter();
        let na = self.a.len();
        (0..na)
            .map(|i| {
                let (s0, mut s1) = (self.a_arclength[i], self.a_arclength[(i + 1) % na]);
                if i + 1 == na {
                    s1 += total;
                }
                let mut pts = Vec::new();
                for (k, &c) in self.corner_arclength.iter().enumerate() {
                    for s in [c, c + total] {
                        if s > s0 && s < s1 {
                            pts.push((s, self.polygon.vertices()[k]));
                        }
                    }
                }
                pts.sort_by(|x, y| x.0.total_cmp(&y.0));
                pts.into_iter().map(|p| p.1).collect()
            })
            .collect()
    }

    pub(crate) fn rebuild_a(&mut self) {
        let z = self.cage.vertices().to_vec();
        (self.c_a, self.d_a) = cauchy::value_and_first(&z, &self.a);
        self.psi_basis = PsiBasis::new(&self.d_a, &self.gram_b, self.b.len());
        self.log_basis = std::sync::OnceLock::new();
        self.log_bases = LogSpaceBases::default();
        self.samples_id = next_samples_id();
    }

    /// Uses a farthest-point subsample of `count` interior samples for Lν's E_ν (all of B when
    /// `count >= |B|`), each weighted by its Voronoi cell.
    pub fn set_interior_subsample(&mut self, count: usize) {
        self.interior_count = Some(count);
        self.interior = std::sync::OnceLock::new();
        self.log_bases = LogSpaceBases::default();
        // Lν's carried problem and restart point are of the old subsample.
        self.samples_id = next_samples_id();
    }

    /// Names the current sample sets (A and the interior subsample S): a new value, unique in
    /// the process, whenever either changes, so that a [`working_set::WarmStart`] left on
    /// other samples is not taken for these.
    pub fn samples_id(&self) -> u64 {
        self.samples_id
    }

    /// The interior subsample S ⊂ B of Lν's E_ν (indices into B), farthest-point spread:
    /// [`INTERIOR_PER_DOF`] samples per real degree of freedom of ν, at most
    /// [`INTERIOR_SUBSAMPLE_MAX`], unless set ([`Discretization::set_interior_subsample`]).
    pub fn interior_subsample(&self) -> &[usize] {
        &self.interior().0
    }

    /// How many samples of B each sample of S stands for in E_ν (its Voronoi cell among B; the
    /// weights sum to |B|).
    pub fn interior_weights(&self) -> &[f64] {
        &self.interior().1
    }

    fn interior(&self) -> &(Vec<usize>, Vec<f64>) {
        self.interior.get_or_init(|| match self.interior_count {
            Some(count) if count >= self.b.len() => {
                ((0..self.b.len()).collect(), vec![1.0; self.b.len()])
            }
            Some(count) => farthest_points(&self.b, count),
            None => farthest_points(
                &self.b,
                (INTERIOR_PER_DOF * 2 * self.cage.len()).min(INTERIOR_SUBSAMPLE_MAX),
            ),
        })
    }

    /// The basis of `l` in H's fit (15): `Re l(A) = u ξ` with orthonormal `u`.
    pub(crate) fn log_basis(&self) -> &LogBasis {
        self.log_basis.get_or_init(|| LogBasis::new(&self.c_a))
    }

    /// The basis for `l` of Lν and Lψ: values at A.
    pub(crate) fn l_basis(&self) -> &ValueBasis {
        self.log_bases
            .l
            .get_or_init(|| ValueBasis::new(&[&self.c_a]))
    }

    /// `[Re; Im]` of [`Self::l_basis`] at A, stacked (2|A| x m).
    pub(crate) fn l_rows(&self) -> &DMatrix<f64> {
        self.log_bases.l_rows.get_or_init(|| {
            let b = self.l_basis();
            let (na, m) = (b.re.nrows(), b.dim());
            let mut rows = DMatrix::zeros(2 * na, m);
            rows.rows_mut(0, na).copy_from(&b.re);
            rows.rows_mut(na, na).copy_from(&b.im);
            rows
        })
    }

    /// The basis for `ν` of Lν (values at A and at S) with its rows at S.
    pub(crate) fn nu_basis(&self) -> &(ValueBasis, DMatrix<f64>, DMatrix<f64>) {
        self.log_bases.nu.get_or_init(|| {
            let s: Vec<Complex64> = self
                .interior_subsample()
                .iter()
                .map(|&i| self.b[i])
                .collect();
            let c_s = cauchy::matrix(self.cage.vertices(), &s, Order::Value);
            let basis = ValueBasis::new(&[&self.c_a, &c_s]);
            let (re, im) = basis.rows_at(&c_s);
            (basis, re, im)
        })
    }

    /// Number of tree-quadrature nodes (besides the mesh vertices).
    pub fn quadrature_nodes(&self) -> usize {
        self.quadrature.nodes.len()
    }

    /// Number of cage vertices n.
    pub fn cage_len(&self) -> usize {
        self.cage.len()
    }

    /// `Ψ(z0) = 0`: subtracts the constant `Σ C_j(z0) ψ_j` (Σ C_j = 1).
    pub(crate) fn anchor_psi(&self, psi: &mut [Complex64]) {
        Self::anchor_psi_at(&self.c_anchor, psi);
    }

    /// `Ψ(c) = 0` for the point whose row of Cauchy coordinates is `row`.
    pub(crate) fn anchor_psi_at(row: &[Complex64], psi: &mut [Complex64]) {
        let at: Complex64 = row.iter().zip(psi.iter()).map(|(c, p)| c * p).sum();
        for p in psi.iter_mut() {
            *p -= at;
        }
    }

    /// `Im l(z0) = θ`: adds the imaginary constant that makes it so.
    pub(crate) fn anchor_l(&self, l: &mut [Complex64], theta: f64) {
        let at: Complex64 = self.c_anchor.iter().zip(l.iter()).map(|(c, p)| c * p).sum();
        let shift = Complex64::new(0.0, theta - at.im);
        for v in l.iter_mut() {
            *v += shift;
        }
    }

    /// `Re l = Re Σ C_j l_j` at A.
    pub(crate) fn l_at_a(&self, l: &[Complex64]) -> Vec<Complex64> {
        matvec(&self.c_a, l)
    }

    /// The linear term of `Σ_B |Ψ' - β|²` in ξ: `Tᵀ [Xᵀβ_r + Yᵀβ_i; Xᵀβ_i - Yᵀβ_r]`, so that
    /// `Σ_B |Ψ' - β|² = ξᵀ P_B ξ - 2 linᵀ ξ + |β|²`.
    pub(crate) fn b_linear_term(&self, beta: &[Complex64]) -> DVector<f64> {
        let n = self.cage_len();
        // D_Bᴴ β = (Xᵀ - iYᵀ)(β_r + iβ_i) = (Xᵀβ_r + Yᵀβ_i) + i(Xᵀβ_i - Yᵀβ_r).
        let dh_beta = cauchy::apply_adjoint(&self.d_b, beta);
        let mut lin = DVector::zeros(2 * n);
        for j in 0..n {
            lin[j] = dh_beta[j].re;
            lin[n + j] = dh_beta[j].im;
        }
        self.psi_basis.t.tr_mul(&lin)
    }

    /// `ψ` (anchored) from reduced coordinates ξ.
    pub(crate) fn psi_from(&self, xi: &DVector<f64>) -> Vec<Complex64> {
        let mut psi = to_complex(&(&self.psi_basis.t * xi));
        self.anchor_psi(&mut psi);
        psi
    }

    /// `Σ_j C_j c_j` at the tree-quadrature nodes for each coefficient vector `c`. Where no drag
    /// follows ([`ProjectionSettings::prepare_drag`] off), the first evaluation sums without a
    /// matrix (a projection from nothing integrates once or twice, and the matrix of
    /// |nodes| × n entries costs more to write than to use) and the second builds it; else the
    /// first builds the matrix, which every later evaluation (a drag's) multiplies.
    pub(crate) fn at_quadrature_nodes(&self, coefficients: &[&[Complex64]]) -> Vec<Vec<Complex64>> {
        let nodes = &self.quadrature.nodes;
        let use_matrix = self.settings.prepare_drag
            || self.c_quadrature.get().is_some()
            || self
                .quadrature_uses
                .0
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
                >= 1;
        if !use_matrix {
            return cauchy::sums(self.cage.vertices(), coefficients, nodes, true, false).0;
        }
        let m = self
            .c_quadrature
            .get_or_init(|| Arc::new(cauchy::matrix(self.cage.vertices(), nodes, Order::Value)));
        coefficients.iter().map(|c| matvec(m, c)).collect()
    }

    /// The quadrature matrix, if it was built.
    #[cfg(test)]
    pub(crate) fn c_quadrature_built(&self) -> Option<&Arc<DMatrix<Complex64>>> {
        self.c_quadrature.get()
    }

    /// `e^{l}` at the mesh vertices and at the tree-quadrature nodes.
    pub(crate) fn fz_at_quadrature(
        &self,
        map: &LogHarmonicMap,
    ) -> (Vec<Complex64>, Vec<Complex64>) {
        let exp = |l: Vec<Complex64>| l.into_iter().map(|l| l.exp()).collect();
        let at_nodes = self.at_quadrature_nodes(&[&map.l]).swap_remove(0);
        (exp(matvec(&self.c_vertices, &map.l)), exp(at_nodes))
    }

    /// `Φ = ∫ e^{l}` at every vertex along the tree, shifted so that `Φ(vertex) = value`.
    pub(crate) fn integrate_phi(
        &self,
        map: &LogHarmonicMap,
        vertex: u32,
        value: Complex64,
    ) -> Vec<Complex64> {
        let (at_vertices, at_nodes) = self.fz_at_quadrature(map);
        self.integrate_fz(&at_vertices, &at_nodes, vertex, value)
    }

    /// `Φ = ∫ f_z` from `f_z` at the vertices and the tree-quadrature nodes, with
    /// `Φ(vertex) = value`.
    pub(crate) fn integrate_fz(
        &self,
        at_vertices: &[Complex64],
        at_nodes: &[Complex64],
        vertex: u32,
        value: Complex64,
    ) -> Vec<Complex64> {
        let mut phi = self.quadrature.integrate(
            &self.mesh,
            &self.tree,
            at_vertices,
            at_nodes,
            Complex64::new(0.0, 0.0),
        );
        let shift = value - phi[vertex as usize];
        for p in &mut phi {
            *p += shift;
        }
        phi
    }

    /// The deformed mesh `f = Φ + conj(Ψ)` with `Φ(vertex) = value`. `Ψ` is evaluated in
    /// closed form from ψ, or for the ν form integrated as `∫ ν e^{l}` with `Ψ(z0) = 0` (`e^l`
    /// at the nodes serving both integrals).
    pub(crate) fn integrate(
        &self,
        map: &LogHarmonicMap,
        vertex: u32,
        value: Complex64,
    ) -> Vec<Complex64> {
        let (phi, psi) = match &map.anti {
            Antiholomorphic::Psi(psi) => (
                self.integrate_phi(map, vertex, value),
                matvec(&self.c_vertices, psi),
            ),
            Antiholomorphic::Nu(nu) => {
                let mut at_nodes = self.at_quadrature_nodes(&[&map.l, nu]);
                let (nu_nodes, l_nodes) = (at_nodes.pop().unwrap(), at_nodes.pop().unwrap());
                let fz_vertices: Vec<Complex64> = matvec(&self.c_vertices, &map.l)
                    .into_iter()
                    .map(|l| l.exp())
                    .collect();
                let fz_nodes: Vec<Complex64> = l_nodes.into_iter().map(|l| l.exp()).collect();
                let times = |n: Vec<Complex64>, f: &[Complex64]| -> Vec<Complex64> {
                    n.iter().zip(f).map(|(n, f)| n * f).collect()
                };
                let nu_fz_vertices = times(matvec(&self.c_vertices, nu), &fz_vertices);
                let nu_fz_nodes = times(nu_nodes, &fz_nodes);
                // The two walks along the tree, one per thread.
                crate::parallel::install(|| {
                    crate::parallel::join(
                        true,
                        || self.integrate_fz(&fz_vertices, &fz_nodes, vertex, value),
                        || {
                            self.quadrature.integrate(
                                &self.mesh,
                                &self.tree,
                                &nu_fz_vertices,
                                &nu_fz_nodes,
                                Complex64::new(0.0, 0.0),
                            )
                        },
                    )
                })
            }
        };
        phi.iter().zip(&psi).map(|(p, s)| p + s.conj()).collect()
    }

    /// `(f_z, f_z̄)` of a projected map at every mesh vertex.
    pub fn vertex_derivatives(&self, map: &LogHarmonicMap) -> Vec<crate::harmonic_map::Wirtinger> {
        map.derivatives_from(&self.c_vertices, &self.d_vertices)
    }

    /// The certificate of a result: distortion at the dense boundary samples, B and the
    /// vertices, and the PL mesh map's flips and angle sums.
    pub fn certify(
        &self,
        map: &LogHarmonicMap,
        deformed: &[Complex64],
        bounds: &Bounds,
    ) -> Certificate {
        // The derivatives at the three sets on one thread, the PL map's checks on the other.
        let ((dense, vertices), pl) = crate::parallel::install(|| {
            crate::parallel::join(
                true,
                || {
                    (
                        map.derivatives_from(&self.c_dense, &self.d_dense),
                        map.derivatives_from(&self.c_vertices, &self.d_vertices),
                    )
                },
                || {
                    crate::distortion::PlDistortion::of_mesh(
                        self.mesh.vertices(),
                        deformed,
                        self.mesh.triangles(),
                        Some(self.mesh.boundary()),
                    )
                },
            )
        });
        let mut certificate = Certificate::with_pl(
            CertificateInput {
                dense: &self.dense,
                dense_derivatives: &dense,
                vertex_derivatives: &vertices,
                source: self.mesh.vertices(),
                deformed,
                triangles: self.mesh.triangles(),
                boundary: Some(self.mesh.boundary()),
            },
            pl,
            bounds,
            self.settings.tolerance,
        );
        // A map that holds at the dense samples but not at a mesh vertex violates the bounds
        // between the dense samples (Chen-Weber Theorem 4): the proof finds where, even when
        // only the samples were asked for, so that a resampling round can add those points.
        let between = !certificate.bounds_hold && certificate.violated_dense.is_empty();
        if self.settings.prove || between {
            certificate.proof = Some(self.prove(map, &dense, bounds));
        }
        certificate
    }

    /// The boundary proof ([`crate::proof`]) of `map` from `(f_z, f_z̄)` at the dense samples:
    /// the dense samples and corners in arc-length order are the segments' ends, and splitting
    /// may add as many points again.
    pub(crate) fn prove(
        &self,
        map: &LogHarmonicMap,
        dense: &[Wirtinger],
        bounds: &Bounds,
    ) -> crate::proof::BoundaryProof {
        let mut order: Vec<usize> = (0..self.dense.len()).collect();
        order.sort_by(|&a, &b| self.dense_arclength[a].total_cmp(&self.dense_arclength[b]));
        let points: Vec<Complex64> = order.iter().map(|&i| self.dense[i]).collect();
        let at: Vec<Wirtinger> = order.iter().map(|&i| dense[i]).collect();
        let mut proof = crate::proof::prove(
            map,
            &points,
            &at,
            bounds,
            self.settings.tolerance,
            self.dense.len(),
        );
        for i in &mut proof.unresolved_points {
            *i = order[*i];
        }
        for v in &mut proof.violating_points {
            v.0 = order[v.0];
        }
        proof
    }

    /// `g` as a harmonic map on this discretization's own cage, when it is one: its values
    /// and derivatives at the sample sets are then products with the precomputed matrices.
    pub(crate) fn on_own_cage<'g>(
        &self,
        g: &'g dyn ReferenceMap,
    ) -> Option<&'g crate::harmonic_map::HarmonicMap> {
        g.as_harmonic()
            .filter(|m| m.cage.as_slice() == self.cage.vertices())
    }

    /// `(g_z, g_z̄)` at `points`, whose matrix of `C'_j` for this cage is `d`.
    pub(crate) fn reference_derivatives(
        &self,
        g: &dyn ReferenceMap,
        points: &[Complex64],
        d: &DMatrix<Complex64>,
    ) -> Vec<Wirtinger> {
        match self.on_own_cage(g) {
            Some(m) => harmonic_derivatives(d, m),
            None => g.derivatives_many(points),
        }
    }

    /// The certificate of a reference map, evaluated in its own representation (by the
    /// precomputed matrices where it is harmonic on this cage), with `g` and its derivatives
    /// at the mesh vertices that it measured.
    pub fn certify_reference(&self, g: &dyn ReferenceMap, bounds: &Bounds) -> CertifiedReference {
        let vertices = self.mesh.vertices();
        let (deformed, derivatives) = match self.on_own_cage(g) {
            Some(m) => {
                let (phi, psi) = (
                    cauchy::apply(&self.c_vertices, &m.phi),
                    cauchy::apply(&self.c_vertices, &m.psi),
                );
                (
                    phi.iter().zip(&psi).map(|(a, b)| a + b.conj()).collect(),
                    harmonic_derivatives(&self.d_vertices, m),
                )
            }
            None => g.eval_and_derivatives_many(vertices),
        };
        let certificate = Certificate::new(
            CertificateInput {
                dense: &self.dense,
                dense_derivatives: &self.reference_derivatives(g, &self.dense, &self.d_dense),
                vertex_derivatives: &derivatives,
                source: vertices,
                deformed: &deformed,
                triangles: self.mesh.triangles(),
                boundary: Some(self.mesh.boundary()),
            },
            bounds,
            self.settings.tolerance,
        );
        CertifiedReference {
            certificate,
            vertices: deformed,
            derivatives,
        }
    }
}

/// A reference map's certificate, with `g` and `(g_z, g_z̄)` at the mesh vertices.
#[derive(Debug, Clone)]
pub struct CertifiedReference {
    pub certificate: Certificate,
    pub vertices: Vec<Complex64>,
    pub derivatives: Vec<Wirtinger>,
}

/// `(f_z, f_z̄)` of the harmonic map `m` at the points whose matrix of `C'_j` for its cage is
/// `d`: `f_z = C' φ`, `conj(f_z̄) = C' ψ`.
pub(crate) fn harmonic_derivatives(
    d: &DMatrix<Complex64>,
    m: &crate::harmonic_map::HarmonicMap,
) -> Vec<Wirtinger> {
    let (fz, psi_prime) = (cauchy::apply(d, &m.phi), cauchy::apply(d, &m.psi));
    fz.iter()
        .zip(&psi_prime)
        .map(|(&fz, p)| Wirtinger {
            fz,
            fzbar: p.conj(),
        })
        .collect()
}

/// What the reference contributes to a projection, evaluated at the samples.
#[derive(Debug, Clone)]
pub struct ReferenceSamples {
    /// `g_z` at A.
    pub gz_a: Vec<Complex64>,
    /// `conj(g_z̄)` at B.
    pub conj_gzbar_b: Vec<Complex64>,
    /// `g_z` at B.
    pub gz_b: Vec<Complex64>,
    /// `g(z0)`.
    pub g_anchor: Complex64,
    /// `g_z(z0)`.
    pub gz_anchor: Complex64,
}

impl ReferenceSamples {
    /// Evaluates `g` at the discretization's samples. A harmonic map on the discretization's own
    /// cage (the cage, P2P and har-ARAP references) is evaluated as products with the
    /// precomputed `C'` at A and B: `g_z = C' φ`, `conj(g_z̄) = C' ψ`.
    pub fn new(disc: &Discretization, g: &dyn ReferenceMap) -> Self {
        let a = disc.reference_derivatives(g, &disc.a, &disc.d_a);
        let b = disc.reference_derivatives(g, &disc.b, &disc.d_b);
        Self {
            gz_a: a.iter().map(|w| w.fz).collect(),
            conj_gzbar_b: b.iter().map(|w| w.fzbar.conj()).collect(),
            gz_b: b.iter().map(|w| w.fz).collect(),
            g_anchor: g.eval(disc.anchor),
            gz_anchor: g.derivatives(disc.anchor).fz,
        }
    }

    /// `g_z` at A anew after samples were inserted into A (B and z0 stay).
    pub(crate) fn samples_inserted(&mut self, disc: &Discretization, g: &dyn ReferenceMap) {
        self.gz_a = disc
            .reference_derivatives(g, &disc.a, &disc.d_a)
            .iter()
            .map(|w| w.fz)
            .collect();
    }
}
