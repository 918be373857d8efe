//! The projection spaces (Sections 5 and 6) and what they share.
//!
//! [`Discretization`] holds everything that depends only on the shape, the cage, the mesh and
//! the sample sets: the Cauchy matrices at the boundary samples A, the interior samples B, the
//! mesh vertices, the tree-quadrature nodes and the certificate's dense boundary samples, and the
//! reduced bases. It is built once per shape and setting; a projection (one drag) only evaluates
//! the reference, solves, and multiplies.
//!
//! ## Real form and reduced bases
//! A complex coefficient vector `ψ ∈ ℂⁿ` is handled as `x = [Re ψ; Im ψ] ∈ ℝ²ⁿ`. For a complex
//! matrix `D = X + iY`, `Re(Dψ) = [X, -Y] x` and `Im(Dψ) = [Y, X] x`.
//!
//! The Cauchy basis is rank deficient inside the domain: constants are invisible to `C'`, and
//! about half of the remaining directions (functions that are large only near the cage) are
//! numerically zero on the samples. Rather than leaving that to the solver's regularisation, each
//! problem is posed on an orthonormal basis of the sampled space:
//! - for `Ψ'`: the eigenvectors of the Gram matrix `G = R(D_Aᴴ D_A)/|A| + R(D_Bᴴ D_B)/|B|`
//!   (`R(·)` the real form, `D = C'` at the samples) with eigenvalue above `1e-11 · λ_max`, scaled by
//!   `λ^{-1/2}`, so `x = T ξ` and the sampled derivatives of the basis are orthonormal. An eigen
//!   decomposition of the small `2n × 2n` Gram matrix is cheaper than an SVD of the tall sample
//!   matrix and gives the same subspace.
//! - for `l` in (15): the SVD of `[Re C_A, -Im C_A]`, so that `Re l(A) = U ξ` with orthonormal `U`;
//!   the imaginary constant, invisible to `Re l`, is fixed afterwards by `Im l(z0) = θ`.

pub mod h;
pub mod l_nu;
pub mod l_psi;
pub mod working_set;

/// The bench bend on a small discretization, for the unit tests of the spaces.
#[cfg(test)]
pub(crate) mod test_bend {
    use super::{Discretization, ProjectionSettings};
    use crate::c;
    use crate::cage::{Cage, CageParams};
    use crate::harmonic_map::HarmonicMap;
    use crate::mesh::{Mesh, MeshParams};
    use crate::polygon::Polygon;
    use num_complex::Complex64;

    /// The bar [0,6]×[0,1] bent by `degrees` plus `conj(0.35 z)`, on a small mesh.
    pub(crate) fn bent(degrees: f64) -> (Discretization, HarmonicMap) {
        bent_with(
            degrees,
            ProjectionSettings {
                boundary_samples: 200,
                ..Default::default()
            },
        )
    }

    /// [`bent`] discretized with `settings`.
    pub(crate) fn bent_with(
        degrees: f64,
        settings: ProjectionSettings,
    ) -> (Discretization, HarmonicMap) {
        let poly = Polygon::new(&[[0.0, 0.0], [6.0, 0.0], [6.0, 1.0], [0.0, 1.0]]).unwrap();
        let cage = Cage::offset(
            &poly,
            &CageParams {
                min_vertices: 40,
                ..Default::default()
            },
        )
        .unwrap();
        let theta = degrees.to_radians();
        let radius = 6.0 / theta;
        let bend = |z: Complex64| {
            c(0.0, radius)
                + (radius - z.im)
                    * Complex64::from_polar(1.0, z.re / 6.0 * theta - std::f64::consts::FRAC_PI_2)
        };
        let g = HarmonicMap {
            cage: cage.vertices().to_vec(),
            phi: cage.vertices().iter().map(|&z| bend(z)).collect(),
            psi: cage.vertices().iter().map(|&z| 0.35 * z).collect(),
        };
        let mesh = Mesh::build(
            &poly,
            &MeshParams {
                triangles: 1500,
                extra_vertices: vec![c(3.0, 0.5)],
                ..Default::default()
            },
        )
        .unwrap();
        let root = mesh.extra_vertices()[0];
        (Discretization::new(poly, cage, mesh, root, settings), g)
    }
}

use std::sync::Arc;
use std::time::Instant;

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use num_complex::Complex64;

use crate::cage::Cage;
use crate::cauchy::{self, Order};
use crate::certificate::{Certificate, CertificateInput};
use crate::conic::{Cone, ConicProblem, ConicSolver, SolveStatus, Triplets};
use crate::distortion::Bounds;
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap, Wirtinger};
use crate::integration::TreeQuadrature;
use crate::mesh::{Mesh, SpanningTree};
use crate::polygon::Polygon;
use crate::reference::ReferenceMap;
use crate::samples::BoundarySamples;
use working_set::WarmStart;

/// Which space a projection goes through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Space {
    /// No projection: the reference itself.
    None,
    /// The convex space H (Section 4, Algorithm 1).
    H,
    /// The logarithmic space Lν (Section 6.1, Algorithm 2).
    Lnu,
    /// The logarithmic space Lψ (Section 6.2, Algorithm 3).
    Lpsi,
}

impl Space {
    /// The name used in scenes and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Space::None => "none",
            Space::H => "h",
            Space::Lnu => "lnu",
            Space::Lpsi => "lpsi",
        }
    }
}

/// Settings of the discretization and the projection.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectionSettings {
    /// |A|, the number of boundary samples where the bounds are imposed.
    pub boundary_samples: usize,
    /// The certificate checks the boundary at `certificate_density · |A|` points.
    pub certificate_density: usize,
    /// Interior nodes of the Gauss-Lobatto rule on each tree edge (1 to 3; the rule is exact
    /// to degree `2q + 1`).
    pub quadrature_points: usize,
    /// λ_H of Eq. (14).
    pub lambda: f64,
    /// Rounds of adding violated dense samples to A and solving again.
    pub max_resampling_rounds: usize,
    /// The relative margin ([`tightened`]) by which a projection's first round imposes the
    /// bounds at the samples. A map that meets its bounds exactly at the samples exceeds them a
    /// little between them; starting inside by this much lets most projections hold everywhere
    /// without a resampling round, at the price of results up to this much inside the bounds.
    /// 0 imposes the bounds as given and leaves every margin to the rounds.
    pub initial_margin: f64,
    /// Relative tolerance of the certificate (`σ_f >= σ(1 - tol)`, `Σ_f <= Σ(1 + tol)`,
    /// `k_f <= k + tol · max(k, 1e-3)`).
    pub tolerance: f64,
    /// Prove the bounds on the boundary ([`crate::proof`]) in each certificate. The editor's
    /// drag updates check the samples only (and prove only where the mesh vertices find a
    /// violation the dense samples miss), and the projection a drag ends on proves.
    pub prove: bool,
    /// Leave what a next drag starts from after a projection that does not need it for its
    /// own result (Lν's chord restart point after a projection that ended on the cones); a
    /// one-shot projection, as in the command, has no next drag.
    pub prepare_drag: bool,
}

impl Default for ProjectionSettings {
    fn default() -> Self {
        Self {
            boundary_samples: 1000,
            certificate_density: 10,
            quadrature_points: 3,
            lambda: 1.0,
            max_resampling_rounds: 8,
            initial_margin: 0.01,
            tolerance: 1e-4,
            prepare_drag: true,
            prove: true,
        }
    }
}

impl ProjectionSettings {
    /// The defaults for a projection that no drag follows (`prepare_drag` off).
    pub fn one_shot() -> Self {
        Self {
            prepare_drag: false,
            ..Self::default()
        }
    }
}

/// `[Re D, -Im D]` and `[Im D, Re D]`: the real-form rows of `Re(Dψ)` and `Im(Dψ)`.
fn real_rows(d: &DMatrix<Complex64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let (m, n) = d.shape();
    let mut re = DMatrix::zeros(m, 2 * n);
    let mut im = DMatrix::zeros(m, 2 * n);
    for j in 0..n {
        for i in 0..m {
            let v = d[(i, j)];
            re[(i, j)] = v.re;
            re[(i, n + j)] = -v.im;
            im[(i, j)] = v.im;
            im[(i, n + j)] = v.re;
        }
    }
    (re, im)
}

/// The real form `R(Dᴴ D)` (2n × 2n) of a complex Gram matrix, through one real product of the
/// |rows| × 2n matrix `[X, Y]`: with `Aᵢⱼ` its blocks, `Dᴴ D = (A₁₁ + A₂₂) + i(A₁₂ - A₂₁)`.
pub(crate) fn complex_gram_real(d: &DMatrix<Complex64>) -> DMatrix<f64> {
    let (m, n) = d.shape();
    let mut xy = DMatrix::zeros(m, 2 * n);
    for j in 0..n {
        for i in 0..m {
            xy[(i, j)] = d[(i, j)].re;
            xy[(i, n + j)] = d[(i, j)].im;
        }
    }
    let a = gram(&xy);
    let mut g = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        for j in 0..n {
            let hr = a[(i, j)] + a[(n + i, n + j)];
            let hi = a[(i, n + j)] - a[(n + i, j)];
            g[(i, j)] = hr;
            g[(n + i, n + j)] = hr;
            g[(i, n + j)] = -hi;
            g[(n + i, j)] = hi;
        }
    }
    g
}

/// Products `XᵀX` with at least this many entries of `X` are split by rows between the two
/// threads.
const SPLIT_GRAM: usize = 100_000;

/// `XᵀX` (symmetric), by faer's lower-triangular product over the two halves of the rows of
/// `X`, one per thread for large `X`, summed.
fn gram(x: &DMatrix<f64>) -> DMatrix<f64> {
    let (m, k) = x.shape();
    let xf = faer::MatRef::from_column_major_slice(x.as_slice(), m, k);
    let lower = |rows: std::ops::Range<usize>| {
        let block = xf.subrows(rows.start, rows.len());
        crate::ipm::lower_gram(block.transpose(), block)
    };
    let mid = m / 2;
    let (a, b) = crate::parallel::install(|| {
        crate::parallel::join(m * k >= SPLIT_GRAM, || lower(0..mid), || lower(mid..m))
    });
    DMatrix::from_fn(k, k, |i, j| {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        a[(i, j)] + b[(i, j)]
    })
}

/// `x ∈ ℝ²ⁿ` back to `ψ ∈ ℂⁿ`.
pub(crate) fn to_complex(x: &DVector<f64>) -> Vec<Complex64> {
    let n = x.len() / 2;
    (0..n).map(|j| Complex64::new(x[j], x[n + j])).collect()
}

fn matvec(m: &DMatrix<Complex64>, v: &[Complex64]) -> Vec<Complex64> {
    cauchy::apply(m, v)
}

/// The basis for `Ψ'` on the current samples (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct PsiBasis {
    /// `x = T ξ`, 2n × m.
    pub t: DMatrix<f64>,
    /// `Re Ψ'(p_i) = e_re[i] · ξ`, `Im Ψ'(p_i) = e_im[i] · ξ` at A; |A| × m each.
    pub e_re: DMatrix<f64>,
    pub e_im: DMatrix<f64>,
    /// `Σ_B |Ψ'|² = ξᵀ p_b ξ`, m × m.
    pub p_b: DMatrix<f64>,
}

impl PsiBasis {
    fn new(d_a: &DMatrix<Complex64>, gram_b: &DMatrix<f64>, num_b: usize) -> Self {
        let gram_a = complex_gram_real(d_a);
        let g = &gram_a / d_a.nrows().max(1) as f64 + gram_b / num_b.max(1) as f64;
        let t = reduced_basis(g, 1e-11);
        let (re, im) = real_rows(d_a);
        Self {
            e_re: &re * &t,
            e_im: &im * &t,
            p_b: t.transpose() * gram_b * &t,
            t,
        }
    }

    fn dim(&self) -> usize {
        self.t.ncols()
    }

    /// `|Ψ'(p_i)|` at every sample of A for coefficients ξ.
    pub(crate) fn abs_at_a(&self, xi: &DVector<f64>) -> Vec<f64> {
        let (re, im) = (&self.e_re * xi, &self.e_im * xi);
        re.iter().zip(im.iter()).map(|(a, b)| a.hypot(*b)).collect()
    }
}

/// The minimiser of `½ξᵀPξ + qᵀξ` (P positive semidefinite; a relative `1e-12` ridge keeps it
/// unique where P is singular).
pub(crate) fn unconstrained_minimiser(p: &DMatrix<f64>, q: &[f64]) -> DVector<f64> {
    let n = p.nrows();
    let scale = (0..n)
        .map(|i| p[(i, i)].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let mut pr = p.clone();
    for i in 0..n {
        pr[(i, i)] += 1e-12 * scale;
    }
    let rhs = -DVector::from_column_slice(q);
    match pr.clone().cholesky() {
        Some(c) => c.solve(&rhs),
        None => pr.lu().solve(&rhs).unwrap_or_else(|| DVector::zeros(n)),
    }
}

/// Eigenvectors of the symmetric `g` with eigenvalue above `rel · λ_max`, each scaled by
/// `λ^{-1/2}`.
fn reduced_basis(g: DMatrix<f64>, rel: f64) -> DMatrix<f64> {
    let n = g.nrows();
    let eig = SymmetricEigen::new(g);
    let max = eig.eigenvalues.max();
    let keep: Vec<usize> = (0..n).filter(|&k| eig.eigenvalues[k] > rel * max).collect();
    let mut t = DMatrix::zeros(n, keep.len());
    for (c, &k) in keep.iter().enumerate() {
        let s = 1.0 / eig.eigenvalues[k].sqrt();
        for i in 0..n {
            t[(i, c)] = eig.eigenvectors[(i, k)] * s;
        }
    }
    t
}

/// The basis for `l` in (15): `Re l(A) = u ξ` with orthonormal `u`, `x = w ξ`.
#[derive(Debug, Clone)]
pub(crate) struct LogBasis {
    pub u: DMatrix<f64>,
    pub w: DMatrix<f64>,
}

impl LogBasis {
    fn new(c_a: &DMatrix<Complex64>) -> Self {
        let (re, _) = real_rows(c_a);
        let svd = re.svd(true, true);
        let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
        let s = &svd.singular_values;
        let max = s.max();
        let keep: Vec<usize> = (0..s.len()).filter(|&k| s[k] > 1e-10 * max).collect();
        let mut uk = DMatrix::zeros(u.nrows(), keep.len());
        let mut wk = DMatrix::zeros(vt.ncols(), keep.len());
        for (c, &k) in keep.iter().enumerate() {
            uk.set_column(c, &u.column(k));
            let col = vt.row(k).transpose() / s[k];
            wk.set_column(c, &col);
        }
        Self { u: uk, w: wk }
    }
}

/// Arc length of each polygon vertex from the first, counterclockwise.
fn corner_arclengths(polygon: &Polygon) -> Vec<f64> {
    let mut s = 0.0;
    (0..polygon.len())
        .map(|i| {
            let here = s;
            let (a, b) = polygon.edge(i);
            s += (b - a).norm();
            here
        })
        .collect()
}

/// An orthonormal basis of holomorphic functions `h = Σ C_j h_j` sampled by their values: for
/// `l` in Lν/Lψ (on A) and for `ν` in Lν (on A and the interior subsample S). `x = T ξ`; at the
/// rows of `c`: `Re h = re · ξ`, `Im h = im · ξ`.
#[derive(Debug, Clone)]
pub(crate) struct ValueBasis {
    pub t: DMatrix<f64>,
    pub re: DMatrix<f64>,
    pub im: DMatrix<f64>,
}

impl ValueBasis {
    /// From the value matrices of the sample sets, each weighted by 1/|set| in the Gram matrix;
    /// the rows `re`, `im` are those of the first set.
    fn new(sets: &[&DMatrix<Complex64>]) -> Self {
        let n = sets[0].ncols();
        let mut g = DMatrix::zeros(2 * n, 2 * n);
        for m in sets {
            g += complex_gram_real(m) / m.nrows().max(1) as f64;
        }
        let t = reduced_basis(g, 1e-11);
        let (re, im) = real_rows(sets[0]);
        Self {
            re: &re * &t,
            im: &im * &t,
            t,
        }
    }

    pub fn dim(&self) -> usize {
        self.t.ncols()
    }

    /// `(Re, Im)` rows of `h` at other points with value matrix `c`.
    pub fn rows_at(&self, c: &DMatrix<Complex64>) -> (DMatrix<f64>, DMatrix<f64>) {
        let (re, im) = real_rows(c);
        (&re * &self.t, &im * &self.t)
    }

    /// Coefficients `h_j` from ξ.
    pub fn coefficients(&self, xi: &[f64]) -> Vec<Complex64> {
        to_complex(&(&self.t * DVector::from_column_slice(xi)))
    }
}

/// Bases of the logarithmic spaces, built on first use and dropped when A or the interior
/// subsample change.
#[derive(Debug, Clone)]
pub(crate) struct LogSpaceBases {
    /// Which bases these are: drawn anew whenever they are dropped, kept by clones (a problem
    /// built on them can be kept while the id stays the same).
    pub id: u64,
    l: std::sync::OnceLock<ValueBasis>,
    /// `[Re; Im]` of the l basis at A (2|A| x m): the rows of the LP (28) for the simplex.
    l_rows: std::sync::OnceLock<DMatrix<f64>>,
    nu: std::sync::OnceLock<(ValueBasis, DMatrix<f64>, DMatrix<f64>)>,
}

impl Default for LogSpaceBases {
    fn default() -> Self {
        static IDS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        Self {
            id: IDS.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            l: Default::default(),
            l_rows: Default::default(),
            nu: Default::default(),
        }
    }
}

/// Indices of up to `count` points of `pts` by farthest-point sampling from the first, and how
/// many points of `pts` each stands for: the size of its Voronoi cell among `pts` (ties go to the
/// earlier one), so that the weights sum to `|pts|`.
pub(crate) fn farthest_points(pts: &[Complex64], count: usize) -> (Vec<usize>, Vec<f64>) {
    if pts.is_empty() {
        return (vec![], vec![]);
    }
    let count = count.min(pts.len());
    let mut chosen = vec![0usize];
    // Squared distances: the same order, without a square root per pair.
    let mut dist: Vec<f64> = pts.iter().map(|p| (p - pts[0]).norm_sqr()).collect();
    let mut owner = vec![0u32; pts.len()];
    while chosen.len() < count {
        let (far, _) = dist
            .iter()
            .enumerate()
            .fold((0, -1.0), |b, (i, &d)| if d > b.1 { (i, d) } else { b });
        let k = chosen.len() as u32;
        chosen.push(far);
        for (i, p) in pts.iter().enumerate() {
            let d = (p - pts[far]).norm_sqr();
            if d < dist[i] {
                dist[i] = d;
                owner[i] = k;
            }
        }
    }
    let mut weights = vec![0.0; chosen.len()];
    for &k in &owner {
        weights[k as usize] += 1.0;
    }
    (chosen, weights)
}

/// Interior samples of Lν's `E_ν` (24) per real degree of freedom of `ν` (`2n` for a cage of `n`
/// vertices), at most [`INTERIOR_SUBSAMPLE_MAX`] in all. On the bench bend (10k triangles), the full objective
/// `E_l + λ_ν Σ_B |ν - ν_g|` at the optimum on `S`, against the optimum on all of B, each sample
/// weighted by its Voronoi cell: cage 50 (100 degrees of freedom) +0.33% at |S| 300, +0.075% at
/// 500; cage 150 (300) +1.5% at 500, +2.9% at 300. Weighted uniformly (`|B|/|S|`, as before):
/// cage 50 +1.14% at 300, +0.27% at 500; cage 150 +1.66% at 500. At cage 50 the problem on 300
/// samples has 400 fewer of the 2571 rows of `R` it has on 500.
pub const INTERIOR_PER_DOF: usize = 3;
/// The most interior samples of Lν's `E_ν` (see [`INTERIOR_PER_DOF`]).
pub const INTERIOR_SUBSAMPLE_MAX: usize = 500;

/// |A| is at least this many samples per cage vertex ([`Discretization::new`] raises it): `Ψ'`
/// and `l` have two real degrees of freedom per cage vertex, and with fewer samples than a
/// few per vertex the bounds imposed at A leave the boundary between samples uncontrolled
/// (rounds of adding samples then chase violations from one gap to the next).
pub const MIN_SAMPLES_PER_CAGE_VERTEX: usize = 3;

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
    c_b: std::sync::OnceLock<Arc<DMatrix<Complex64>>>,
    pub(crate) quadrature: Arc<TreeQuadrature>,
    pub(crate) c_quadrature: Arc<DMatrix<Complex64>>,
    pub(crate) psi_basis: PsiBasis,
    /// The basis of (15), built on first use (H only) and dropped when A changes.
    log_basis: std::sync::OnceLock<LogBasis>,
    /// The interior subsample S ⊂ B of Lν's E_ν (indices into B), farthest-point spread:
    /// [`INTERIOR_PER_DOF`] samples per real degree of freedom of ν, at most
    /// [`INTERIOR_SUBSAMPLE_MAX`], unless set ([`Discretization::set_interior_subsample`]).
    pub interior_subsample: Vec<usize>,
    /// How many samples of B each sample of S stands for in E_ν (its Voronoi cell among B; the
    /// weights sum to |B|).
    pub interior_weights: Vec<f64>,
    pub(crate) log_bases: LogSpaceBases,
    /// What the last projection left for the next (see [`working_set`]).
    pub warm: WarmStart,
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
        let (interior_subsample, interior_weights) = farthest_points(
            &b,
            (INTERIOR_PER_DOF * 2 * z.len()).min(INTERIOR_SUBSAMPLE_MAX),
        );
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
            c_quadrature: Arc::new(cauchy::matrix(&z, &quadrature.nodes, Order::Value)),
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
            interior_subsample,
            interior_weights,
            log_bases: LogSpaceBases::default(),
            warm: WarmStart::default(),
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

    /// Forgets what earlier projections left: A back to the uniform samples and no warm start
    /// (no margin, working sets or restart points), so that the next projection is a fresh
    /// one's, whatever came before. A drag's projections carry these for speed, and their
    /// results depend on the drag's path; the editor ends each drag with a fresh projection.
    pub fn start_fresh(&mut self) {
        self.reset_samples();
        self.warm = WarmStart::default();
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

    fn rebuild_a(&mut self) {
        let z = self.cage.vertices().to_vec();
        (self.c_a, self.d_a) = cauchy::value_and_first(&z, &self.a);
        self.psi_basis = PsiBasis::new(&self.d_a, &self.gram_b, self.b.len());
        self.log_basis = std::sync::OnceLock::new();
        self.log_bases = LogSpaceBases::default();
        self.warm.samples_changed();
    }

    /// Uses a farthest-point subsample of `count` interior samples for Lν's E_ν (all of B when
    /// `count >= |B|`), each weighted by its Voronoi cell.
    pub fn set_interior_subsample(&mut self, count: usize) {
        (self.interior_subsample, self.interior_weights) = if count >= self.b.len() {
            ((0..self.b.len()).collect(), vec![1.0; self.b.len()])
        } else {
            farthest_points(&self.b, count)
        };
        self.log_bases = LogSpaceBases::default();
        // Lν's carried problem and restart point are of the old subsample.
        self.warm.samples_changed();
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
            let s: Vec<Complex64> = self.interior_subsample.iter().map(|&i| self.b[i]).collect();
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

    /// `e^{l}` at the mesh vertices and at the tree-quadrature nodes.
    fn fz_at_quadrature(&self, map: &LogHarmonicMap) -> (Vec<Complex64>, Vec<Complex64>) {
        let exp = |l: Vec<Complex64>| l.into_iter().map(|l| l.exp()).collect();
        (
            exp(matvec(&self.c_vertices, &map.l)),
            exp(matvec(&self.c_quadrature, &map.l)),
        )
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
    fn integrate_fz(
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
                let (fz_vertices, fz_nodes) = self.fz_at_quadrature(map);
                let times = |n: Vec<Complex64>, f: &[Complex64]| -> Vec<Complex64> {
                    n.iter().zip(f).map(|(n, f)| n * f).collect()
                };
                let nu_fz_vertices = times(matvec(&self.c_vertices, nu), &fz_vertices);
                let nu_fz_nodes = times(matvec(&self.c_quadrature, nu), &fz_nodes);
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
    fn prove(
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
    fn on_own_cage<'g>(
        &self,
        g: &'g dyn ReferenceMap,
    ) -> Option<&'g crate::harmonic_map::HarmonicMap> {
        g.as_harmonic()
            .filter(|m| m.cage.as_slice() == self.cage.vertices())
    }

    /// `(g_z, g_z̄)` at `points`, whose matrix of `C'_j` for this cage is `d`.
    fn reference_derivatives(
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
fn harmonic_derivatives(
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
    /// `|f(c_i) - f_i|` for each positional constraint (Lψ).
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

/// Projects `g` through `space` (`None` for [`Space::None`]); `handles` are Lψ's positional
/// constraints.
pub fn project(
    space: Space,
    disc: &mut Discretization,
    g: &dyn ReferenceMap,
    handles: &[l_psi::PositionalConstraint],
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Option<Projection> {
    match space {
        Space::H => Some(h::project(disc, g, bounds, solver)),
        Space::Lnu => Some(l_nu::project(disc, g, bounds, solver)),
        Space::Lpsi => Some(l_psi::project(disc, g, handles, bounds, solver)),
        Space::None => None,
    }
}

/// The relative margin, in `ln |f_z|`, by which the conformal steps keep `Re l` inside
/// `[ln σ, ln Σ]`: see [`conformal_bounds`].
pub const CONFORMAL_MARGIN: f64 = 0.01;

/// The bounds on `|f_z| = e^{Re l}` that the steps fixing `l` before a ψ step impose (Lψ's LP
/// (28), H's fit (15)): `σ e^{δ}` and `Σ e^{-δ}` with `δ = min(CONFORMAL_MARGIN, ln(Σ/σ)/4)`,
/// `k` unchanged. With `r_i` exactly on a bound the ψ step's radius `min(Σ - r_i, r_i - σ)`
/// is zero and its cones have no interior; wherever (28) rests on a bound along an arc the
/// problem is then ill-posed (its distance to infeasibility is the radius floor) and
/// interior-point methods crawl. With the margin every radius is at least about `δσ`, and
/// the final map may still reach σ and Σ through `|Ψ'|`.
pub fn conformal_bounds(b: &Bounds) -> Bounds {
    let delta = CONFORMAL_MARGIN.min((b.big_sigma / b.sigma).ln() / 4.0);
    if delta.is_nan() || delta <= 0.0 {
        return *b;
    }
    Bounds {
        sigma: b.sigma * delta.exp(),
        big_sigma: b.big_sigma * (-delta).exp(),
        k: b.k,
    }
}

/// Bounds tightened by a relative margin `m`: `σ(1 + m)`, `Σ(1 - m)`, `k - m·max(k, 1e-3)`
/// (the k tolerance's scale, [`Bounds::k_scale`]), kept ordered (where `σ(1 + m) > Σ(1 - m)`
/// both become `√(σΣ)`, which Lν's chords take as tangents) and with `k >= 0`.
pub fn tightened(b: &Bounds, m: f64) -> Bounds {
    if m <= 0.0 {
        return *b;
    }
    let (mut lo, mut hi) = (b.sigma * (1.0 + m), b.big_sigma * (1.0 - m));
    if lo > hi {
        lo = (b.sigma * b.big_sigma).sqrt();
        hi = lo;
    }
    Bounds {
        sigma: lo,
        big_sigma: hi,
        k: (b.k - m * b.k_scale()).max(0.0),
    }
}

/// Dense samples within this many of a violated one along the boundary join it in A.
const RESAMPLE_REACH: usize = 2;

/// The dense samples a resampling round adds to A, at most `cap` (half of A's size: the
/// samples a round adds are carried into every later drag): each violated one with its neighbours within `reach` (cyclically among the `uniform` evenly spaced ones, which come first; the polygon's corners
/// after them stand alone) where that fits, so that a few spots of violation are refined
/// around them; else the violated ones alone, spread evenly.
fn resampled(violated: &[usize], uniform: usize, cap: usize, reach: usize) -> Vec<usize> {
    if violated.len() * (2 * reach + 1) <= cap {
        let mut picked: Vec<usize> = violated
            .iter()
            .flat_map(|&i| {
                let reach = if i < uniform { reach } else { 0 };
                (0..=2 * reach).map(move |d| {
                    if reach == 0 {
                        i
                    } else {
                        (i + uniform + d - reach) % uniform
                    }
                })
            })
            .collect();
        picked.sort_unstable();
        picked.dedup();
        return picked;
    }
    let step = violated.len().div_ceil(cap);
    violated.iter().copied().step_by(step).collect()
}

fn relative_excess(v: &crate::certificate::Violation) -> f64 {
    match v.quantity {
        "sigma_min" => (v.bound - v.value) / v.bound,
        "sigma_max" => (v.value - v.bound) / v.bound,
        "k_max" => (v.value - v.bound) / v.bound.max(crate::distortion::K_TOLERANCE_FLOOR),
        _ => 0.0,
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The loop shared by the spaces: solve on the current samples with the bounds tightened by
/// [`ProjectionSettings::initial_margin`] (or the margin a drag carries, if larger), integrate,
/// certify; while the dense check fails, add (up to |A|/2 of) the violated dense samples to A,
/// tighten the bounds imposed at the samples by a margin of 1.5× the larger of the margin and
/// the worst relative excess seen so far (see [`tightened`]), and solve again, at most `max_resampling_rounds` times. The certificate always
/// measures against the user's bounds.
pub(crate) fn project_with_resampling(
    disc: &mut Discretization,
    g: &dyn ReferenceMap,
    bounds: &Bounds,
    space: Space,
    mut solve_once: impl FnMut(
        &Discretization,
        &ReferenceSamples,
        &Bounds,
        &mut WarmStart,
        &mut Vec<SolveRecord>,
    ) -> Result<Solved, SolveStatus>,
) -> Projection {
    // Samples added by earlier projections stay (a drag needs them again) until A has grown to
    // twice its size.
    if disc.a.len() > 2 * disc.settings.boundary_samples.max(1) {
        disc.reset_samples();
    }
    let mut warm = std::mem::take(&mut disc.warm).for_projection(space, bounds);
    let mut margin = warm.margin.max(disc.settings.initial_margin);
    let mut diagnostics = Diagnostics::default();
    let mut round_log = Vec::new();
    let start = Instant::now();
    let mut timings = Timings::default();
    let mut records = Vec::new();
    let mut rounds = 0;
    let t = Instant::now();
    let mut refs = ReferenceSamples::new(disc, g);
    timings.reference += ms(t);
    let result = loop {
        let t = Instant::now();
        let imposed = tightened(bounds, margin);
        let attempt = solve_once(disc, &refs, &imposed, &mut warm, &mut records);
        timings.solve += ms(t);
        let Ok(solved) = attempt else { break None };
        diagnostics = solved.diagnostics;
        let projected = h::finish(
            disc,
            solved.map,
            solved.phi_vertex,
            solved.phi_value,
            bounds,
            &mut timings,
        );
        let cert = &projected.certificate;
        round_log.push(Round {
            samples: disc.a.len(),
            excess: cert.worst.as_ref().map_or(0.0, relative_excess),
            proof: cert.proof.as_ref().map(|p| p.status),
        });
        // Violated dense samples, and the ends of the segments the proof left open.
        let mut open = cert.violated_dense.clone();
        if let Some(p) = &cert.proof {
            open.extend(&p.unresolved_points);
            open.sort_unstable();
            open.dedup();
        }
        if (cert.bounds_hold
            && cert
                .proof
                .as_ref()
                .is_none_or(|p| p.unresolved_points.is_empty()))
            || rounds >= disc.settings.max_resampling_rounds
            || open.is_empty()
        {
            break Some(projected);
        }
        let uniform = disc.dense.len() - disc.polygon.len();
        // The first round adds violated samples alone; later ones, whose violations the
        // last round's samples left, refine around them.
        let reach = if rounds == 0 { 0 } else { RESAMPLE_REACH };
        let cap = (disc.a.len() / 2).max(1);
        let picked = resampled(&open, uniform, cap, reach);
        let mut new: Vec<(f64, Complex64)> = picked
            .iter()
            .map(|&i| (disc.dense_arclength[i], disc.dense[i]))
            .collect();
        // The points between dense samples where the proof found a violation.
        if let Some(p) = &cert.proof {
            let perimeter = disc.polygon.perimeter();
            new.extend(p.violating_points.iter().take(cap).map(|&(i, m)| {
                let s = disc.dense_arclength[i] + (m - disc.dense[i]).norm();
                (s % perimeter, m)
            }));
        }
        let Some(from) = disc.insert_samples(&new) else {
            break Some(projected);
        };
        warm.samples_inserted(&from);
        let excess = cert.worst.as_ref().map_or(0.0, relative_excess);
        margin = (1.5 * margin.max(excess)).min(0.05);
        let t = Instant::now();
        refs.samples_inserted(disc, g);
        timings.reference += ms(t);
        rounds += 1;
    };
    timings.total = ms(start);
    warm.margin = margin;
    disc.warm = warm;
    Projection {
        margin,
        diagnostics,
        rounds: round_log,
        space,
        status: h::overall_status(&records),
        solves: records,
        result,
        resampling_rounds: rounds,
        timings,
    }
}

/// Runs one conic solve and records it.
pub(crate) fn timed_solve(
    name: &'static str,
    solver: &dyn ConicSolver,
    problem: &ConicProblem,
    records: &mut Vec<SolveRecord>,
) -> crate::conic::ConicSolution {
    timed_solve_from(name, solver, problem, None, None, records)
}

/// A problem as a space hands it to a solve: built for it, or kept between solves (Lν's chord
/// problem, edited per drag).
#[derive(Clone, Copy)]
pub(crate) enum Posed<'a> {
    Built(&'a ConicProblem),
    Kept(&'a crate::conic::EditableProblem),
}

impl<'a> From<&'a ConicProblem> for Posed<'a> {
    fn from(p: &'a ConicProblem) -> Self {
        Posed::Built(p)
    }
}

impl<'a> From<&'a crate::conic::EditableProblem> for Posed<'a> {
    fn from(p: &'a crate::conic::EditableProblem) -> Self {
        Posed::Kept(p)
    }
}

/// [`timed_solve`] from a restart point.
pub(crate) fn timed_solve_from<'a>(
    name: &'static str,
    solver: &dyn ConicSolver,
    problem: impl Into<Posed<'a>>,
    start: Option<&crate::conic::StartPoint>,
    prepared: Option<&crate::conic::Prepared>,
    records: &mut Vec<SolveRecord>,
) -> crate::conic::ConicSolution {
    let start_time = Instant::now();
    let sol = match (problem.into(), prepared) {
        (Posed::Built(b), Some(p)) => solver.solve_prepared(b, start, p),
        (Posed::Built(b), None) => solver.solve_from(b, start),
        (Posed::Kept(e), Some(p)) => solver.solve_editable(e, start, p),
        (Posed::Kept(e), None) => solver.solve_from(e.problem(), start),
    };
    records.push(SolveRecord {
        name,
        status: sol.status,
        iterations: sol.iterations,
        ms: start_time.elapsed().as_secs_f64() * 1e3,
        backend: sol.backend,
    });
    sol
}

/// Eq. (15), with the bounds kept: `min Σ_A (Re l(p_i) - ln r_i)²` subject to
/// `ln σ <= Re l(p_i) <= ln Σ` (so that `r_i = e^{Re l(p_i)}` admits the constraints of the
/// ψ step) and `Im l(z0) = θ`. Without active bounds this is (15) exactly, solved in closed form
/// on the orthonormal basis; otherwise a small QP, from the restart point and with the analysis
/// its last solve left in `carried` (a drag changes only its linear term: in the editor's
/// tight-bounds H nudge at cage 150 it took 10-12 iterations a drag from the default start).
pub(crate) fn fit_log(
    disc: &Discretization,
    ln_r: &[f64],
    theta: f64,
    bounds: &Bounds,
    carried: &mut working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Vec<Complex64>, SolveStatus> {
    let u = &disc.log_basis().u;
    let rho = DVector::from_column_slice(ln_r);
    let mut xi = u.tr_mul(&rho);
    let (lo, hi) = (bounds.sigma.ln(), bounds.big_sigma.ln());
    let fitted = u * &xi;
    if fitted.iter().any(|&v| v < lo || v > hi) {
        let (m, k) = u.shape();
        let mut p = Triplets::new(k, k);
        for j in 0..k {
            p.push(j, j, 2.0);
        }
        let q: Vec<f64> = (-2.0 * &xi).iter().copied().collect();
        let mut g = Triplets::new(2 * m, k);
        let mut h = Vec::with_capacity(2 * m);
        for i in 0..m {
            for j in 0..k {
                g.push(2 * i, j, -u[(i, j)]);
                g.push(2 * i + 1, j, u[(i, j)]);
            }
            h.push(-lo);
            h.push(hi);
        }
        let prob = ConicProblem {
            p,
            q,
            g,
            h,
            cones: vec![Cone::Nonnegative(2 * m)],
        };
        let all: Vec<usize> = (0..m).collect();
        let sol = working_set::solve_restarted(
            "log_fit",
            solver,
            &prob,
            &all,
            &mut carried.restart,
            &carried.prepared,
            records,
        );
        if !sol.status.is_usable() {
            return Err(sol.status);
        }
        xi = DVector::from_column_slice(&sol.x);
    }
    let mut l = to_complex(&(&disc.log_basis().w * xi));
    disc.anchor_l(&mut l, theta);
    Ok(l)
}

/// A quadratic term `weight · ‖rows ξ - target‖²` added to a ψ solve.
pub(crate) struct QuadraticTerm {
    pub rows: DMatrix<f64>,
    pub target: DVector<f64>,
    pub weight: f64,
}

/// The ψ step with `r_i` fixed (the form of Eq. (29)): `min λ Σ_B |Ψ' - β|² + extra(ξ)` subject
/// to `|Ψ'(p_i)| <= ρ_i = min(k r_i, Σ - r_i, r_i - σ)` at A. Feasible for any `r` with
/// `σ <= r_i <= Σ` (ξ = 0). Solved on a working set of the samples (see [`working_set`]),
/// starting from `hint` (the previous projection's active samples), which is updated. Returns ξ.
#[allow(clippy::too_many_arguments)] // the step's data, its warm start, the solver and the log
pub(crate) fn solve_psi_given_r(
    disc: &Discretization,
    r: &[f64],
    beta: &[Complex64],
    bounds: &Bounds,
    extra: Option<&QuadraticTerm>,
    hint: &mut working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<DVector<f64>, SolveStatus> {
    let basis = &disc.psi_basis;
    let (na, m) = (disc.a.len(), basis.dim());
    let lambda = disc.settings.lambda;
    let lin = disc.b_linear_term(beta);
    let mut pm = &basis.p_b * (2.0 * lambda);
    let mut q: Vec<f64> = lin.iter().map(|v| -2.0 * lambda * v).collect();
    if let Some(term) = extra {
        pm += term.rows.transpose() * &term.rows * (2.0 * term.weight);
        let lin2 = term.rows.transpose() * &term.target * (2.0 * term.weight);
        for (qj, l) in q.iter_mut().zip(lin2.iter()) {
            *qj -= l;
        }
    }
    // A radius of exactly zero (r_i on a bound, where (15) put Re l) leaves the cone without
    // interior, and interior-point methods crawl or fail. The floor, a quarter of the
    // certificate's tolerance on k (`tol · max(k, 1e-3)`) times σ, moves σ_f and Σ_f by at most
    // that relative and k_f by at most that (|f_z| >= σ), within the certificate's tolerance.
    let floor = 0.25 * disc.settings.tolerance * bounds.k_scale() * bounds.sigma;
    let radius: Vec<f64> = r
        .iter()
        .map(|&ri| {
            (bounds.k * ri)
                .min(bounds.big_sigma - ri)
                .min(ri - bounds.sigma)
                .max(floor)
        })
        .collect();
    let free = unconstrained_minimiser(&pm, &q);
    let mut start = working_set::initial_set(&basis.abs_at_a(&free), &radius, &hint.active);
    working_set::adopt_restart_set(&mut start, hint.restart.as_ref().map(|(s, _)| s.as_slice()));
    let (restart, prepared) = (&mut hint.restart, &hint.prepared);
    let solved = working_set::solve_on_working_set(
        na,
        start,
        |set| {
            if set.is_empty() {
                return Ok(free.clone());
            }
            let mut p = Triplets::new(m, m);
            for j in 0..m {
                for i in 0..=j {
                    p.push(i, j, pm[(i, j)]);
                }
            }
            let mut g = Triplets::new(3 * set.len(), m);
            let mut h = vec![0.0; 3 * set.len()];
            for (k, &i) in set.iter().enumerate() {
                h[3 * k] = radius[i];
                for j in 0..m {
                    g.push(3 * k + 1, j, -basis.e_re[(i, j)]);
                }
                for j in 0..m {
                    g.push(3 * k + 2, j, -basis.e_im[(i, j)]);
                }
            }
            let prob = ConicProblem {
                p,
                q: q.clone(),
                g,
                h,
                cones: vec![Cone::SecondOrder(3); set.len()],
            };
            let sol = working_set::solve_restarted(
                "psi_socp", solver, &prob, set, restart, prepared, records,
            );
            if !sol.status.is_usable() {
                return Err(sol.status);
            }
            Ok(DVector::from_column_slice(&sol.x))
        },
        |xi, set| working_set::violations(&basis.abs_at_a(xi), &radius, set, bounds.sigma),
    )?;
    hint.active = working_set::active(&basis.abs_at_a(&solved.value), &radius, &solved.working_set);
    hint.set = solved.working_set.clone();
    Ok(solved.value)
}

/// The worse of two statuses (usable < not usable; Solved < AlmostSolved).
pub(crate) fn worse(a: SolveStatus, b: SolveStatus) -> SolveStatus {
    let rank = |s: SolveStatus| match s {
        SolveStatus::Solved => 0,
        SolveStatus::AlmostSolved => 1,
        _ => 2,
    };
    if rank(b) > rank(a) { b } else { a }
}

/// Rows of the L1 energy (23), `E_l = Σ_A |Re l(p_i) - a_i| + |Im l(p_i) - θ_i|`, as
/// `±(Re l_i - a_i) <= u_i`, `±(Im l_i - θ_i) <= v_i`: four nonnegative-cone rows per sample from
/// `row0`, with ξ_l at column `xi0`, `u` at `u0` and `v` at `v0`.
#[allow(clippy::too_many_arguments)] // the columns of three variable blocks and the data
pub(crate) fn push_l1_fit(
    g: &mut Triplets,
    h: &mut [f64],
    row0: usize,
    columns: (usize, usize, usize),
    basis: &ValueBasis,
    a: &[f64],
    theta: &[f64],
) {
    push_l1_fit_rows(g, row0, columns, basis, a.len());
    l1_fit_rhs(h, row0, a, theta);
}

/// The entries of `G` of [`push_l1_fit`] for `na` samples.
pub(crate) fn push_l1_fit_rows(
    g: &mut Triplets,
    row0: usize,
    (xi0, u0, v0): (usize, usize, usize),
    basis: &ValueBasis,
    na: usize,
) {
    let m = basis.dim();
    for i in 0..na {
        let r = row0 + 4 * i;
        for j in 0..m {
            let (re, im) = (basis.re[(i, j)], basis.im[(i, j)]);
            g.push(r, xi0 + j, re);
            g.push(r + 1, xi0 + j, -re);
            g.push(r + 2, xi0 + j, im);
            g.push(r + 3, xi0 + j, -im);
        }
        g.push(r, u0 + i, -1.0);
        g.push(r + 1, u0 + i, -1.0);
        g.push(r + 2, v0 + i, -1.0);
        g.push(r + 3, v0 + i, -1.0);
    }
}

/// The right-hand side of [`push_l1_fit`].
pub(crate) fn l1_fit_rhs(h: &mut [f64], row0: usize, a: &[f64], theta: &[f64]) {
    for i in 0..a.len() {
        let r = row0 + 4 * i;
        h[r] = a[i];
        h[r + 1] = -a[i];
        h[r + 2] = theta[i];
        h[r + 3] = -theta[i];
    }
}

/// `Γ ≈ g_z` for argument extraction: the reference's own holomorphic `g_z` when it has one,
/// else the least-squares fit (30) on A in the orthonormal value basis
/// (`ξ = (reᵀ Re g_z + imᵀ Im g_z) / |A|`).
pub(crate) fn gamma_of(
    disc: &Discretization,
    g: &dyn ReferenceMap,
) -> crate::argument::CauchyFunction {
    if let Some(f) = g.holomorphic_gz() {
        return f;
    }
    let gz_a: Vec<Complex64> = g.derivatives_many(&disc.a).iter().map(|w| w.fz).collect();
    let basis = disc.l_basis();
    let re = DVector::from_iterator(gz_a.len(), gz_a.iter().map(|z| z.re));
    let im = DVector::from_iterator(gz_a.len(), gz_a.iter().map(|z| z.im));
    let xi = (basis.re.transpose() * re + basis.im.transpose() * im) / gz_a.len() as f64;
    crate::argument::CauchyFunction {
        cage: disc.cage.vertices().to_vec(),
        coeffs: basis.coefficients(xi.as_slice()),
        order: Order::Value,
    }
}

/// The first half of Algorithm 4 for a projection, which does not depend on A: `Γ ≈ g_z` and its
/// zeros over the mesh, found once before the resampling rounds.
pub(crate) struct ReferenceZeros {
    gamma: crate::argument::CauchyFunction,
    zeros: Vec<Complex64>,
    integrated: usize,
    /// Time spent finding the zeros.
    pub ms: f64,
}

impl ReferenceZeros {
    pub(crate) fn new(disc: &Discretization, g: &dyn ReferenceMap) -> Self {
        let gamma = gamma_of(disc, g);
        let started = Instant::now();
        // The precomputed matrices and skip test are for the discretization's own cage.
        let own_cage = gamma.cage.as_slice() == disc.cage.vertices();
        // No turn of Γ along the boundary: by the argument principle no zero inside, and the
        // search over the mesh is skipped.
        let gamma_a = gamma_at_samples(&gamma, disc);
        let winding = crate::argument::boundary_winding(&gamma, &disc.a, &disc.a_gaps(), &gamma_a);
        let (zeros, integrated) = match gamma.order {
            _ if winding == Some(0) => (Vec::new(), 0),
            Order::Value | Order::First if own_cage => {
                crate::argument::find_zeros_with(&gamma, &disc.mesh, &disc.skip_test(gamma.order))
            }
            _ => crate::argument::find_zeros(&gamma, &disc.mesh),
        };
        Self {
            gamma,
            zeros,
            integrated,
            ms: ms(started),
        }
    }

    /// The second half on the current samples: the branch θ.
    pub(crate) fn branch(
        &self,
        disc: &Discretization,
        refs: &ReferenceSamples,
    ) -> crate::argument::ArgumentExtraction {
        crate::argument::branch(
            &self.gamma,
            self.zeros.clone(),
            self.integrated,
            &disc.a,
            &gamma_at_samples(&self.gamma, disc),
            &disc.a_gaps(),
            &refs.gz_a,
        )
    }
}

/// `Γ` at the discretization's samples A: by its Cauchy matrices where `Γ` is on its cage (a
/// product), else point by point.
fn gamma_at_samples(
    gamma: &crate::argument::CauchyFunction,
    disc: &Discretization,
) -> Vec<Complex64> {
    let own_cage = gamma.cage.as_slice() == disc.cage.vertices();
    match gamma.order {
        Order::Value if own_cage => cauchy::apply(&disc.c_a, &gamma.coeffs),
        Order::First if own_cage => cauchy::apply(&disc.d_a, &gamma.coeffs),
        _ => disc.a.iter().map(|&p| gamma.eval(p)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bounded log fit (15) of a drag restarts from the point its last solve left, in
    /// fewer iterations, at the optimum a solve from the default start finds.
    #[test]
    fn the_bounded_log_fit_restarts_at_the_same_optimum() {
        let (disc, _) = test_bend::bent(250.0);
        let bounds = Bounds {
            sigma: 0.7,
            big_sigma: 1.3,
            k: 0.2,
        };
        let ipm = crate::ipm::Ipm::default().interactive();
        // ln r_i beyond both bounds, so that the bounds are active.
        let ln_r = |shift: f64| -> Vec<f64> {
            (0..disc.a.len())
                .map(|i| 0.5 * (i as f64 * 0.05 + shift).sin())
                .collect()
        };
        // One fit from `carried`: the map and its solve's record.
        let fit = |target: &[f64], carried: &mut working_set::Carried| {
            let mut records = Vec::new();
            let l = fit_log(&disc, target, 0.3, &bounds, carried, &ipm, &mut records).unwrap();
            (l, records.remove(0))
        };
        let mut carried = working_set::Carried::default();
        fit(&ln_r(0.0), &mut carried);
        assert!(carried.restart.is_some());
        for step in 1..4 {
            let target = ln_r(0.01 * step as f64);
            let (cold, c) = fit(&target, &mut working_set::Carried::default());
            let (warm, w) = fit(&target, &mut carried);
            assert_eq!((c.name, w.name), ("log_fit", "log_fit"));
            assert!(
                w.iterations < c.iterations,
                "step {step}: {} against {}",
                w.iterations,
                c.iterations
            );
            // The fit's objective Σ_A (Re l - ln r)² and Re l at A.
            let fitted = |l: &[Complex64]| -> (f64, Vec<f64>) {
                let re: Vec<f64> = disc.l_at_a(l).iter().map(|v| v.re).collect();
                let e = re.iter().zip(&target).map(|(a, b)| (a - b).powi(2)).sum();
                (e, re)
            };
            let ((ec, rc), (ew, rw)) = (fitted(&cold), fitted(&warm));
            assert!((ec - ew).abs() <= 1e-6 * ec, "step {step}: {ec} vs {ew}");
            let worst = rc
                .iter()
                .zip(&rw)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-4, "step {step}: Re l differs by {worst:e}");
        }
    }

    /// A round adds the violated dense samples with their neighbours within `reach` where few
    /// are violated (cyclically, corners alone), else an even spread of at most `cap` of them.
    #[test]
    fn resampling_widens_few_violations_and_thins_many() {
        assert_eq!(
            resampled(&[0, 10, 103], 100, 50, 2),
            vec![0, 1, 2, 8, 9, 10, 11, 12, 98, 99, 103]
        );
        assert_eq!(resampled(&[0, 10, 103], 100, 50, 0), vec![0, 10, 103]);
        let many: Vec<usize> = (0..60).collect();
        let picked = resampled(&many, 100, 20, 2);
        assert_eq!(picked.len(), 20);
        assert!(picked.iter().all(|i| many.contains(i)));
    }

    /// `R(DᴴD)` from one real product (in two halves of the rows, split between threads for
    /// large `D`) is the real form of the complex Gram matrix formed entry by entry.
    #[test]
    fn the_real_gram_is_the_real_form_of_the_complex_gram() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for (m, n) in [(7, 3), (SPLIT_GRAM / 8 + 13, 4)] {
            let d = DMatrix::from_fn(m, n, |_, _| {
                Complex64::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
            });
            let g = complex_gram_real(&d);
            let h = d.adjoint() * &d;
            for i in 0..n {
                for j in 0..n {
                    let (re, im) = (h[(i, j)].re, h[(i, j)].im);
                    let tol = 1e-12 * m as f64;
                    assert!((g[(i, j)] - re).abs() < tol && (g[(n + i, n + j)] - re).abs() < tol);
                    assert!((g[(i, n + j)] + im).abs() < tol && (g[(n + i, j)] - im).abs() < tol);
                }
            }
        }
    }

    #[test]
    fn the_branch_from_the_cauchy_matrices_is_the_branch_from_closed_forms() {
        for degrees in [90.0, 330.0] {
            let (disc, g) = test_bend::bent(degrees);
            let refs = ReferenceSamples::new(&disc, &g);
            let zeros = ReferenceZeros::new(&disc, &g);
            assert_eq!(zeros.gamma.cage.as_slice(), disc.cage.vertices());
            let fast = zeros.branch(&disc, &refs);
            // Γ at A point by point, as for a Γ on another cage.
            let gamma_a: Vec<Complex64> = disc.a.iter().map(|&p| zeros.gamma.eval(p)).collect();
            let slow = crate::argument::branch(
                &zeros.gamma,
                zeros.zeros.clone(),
                zeros.integrated,
                &disc.a,
                &gamma_a,
                &disc.a_gaps(),
                &refs.gz_a,
            );
            assert_eq!(fast.winding, slow.winding);
            for (a, b) in fast.theta.iter().zip(&slow.theta) {
                assert!((a - b).abs() < 1e-9, "{degrees}°: θ {a} vs {b}");
            }
        }
    }

    /// A projection checked at the samples only, whose dense samples are A itself, meets the
    /// bounds at A and exceeds them between; the mesh's boundary vertices find that, and the
    /// proof run for it locates the violation so that resampling rounds remove it.
    #[test]
    fn a_violation_only_a_vertex_finds_is_resampled() {
        let (mut disc, g) = test_bend::bent_with(
            60.0,
            ProjectionSettings {
                boundary_samples: 120,
                certificate_density: 1,
                initial_margin: 0.0,
                prove: false,
                ..Default::default()
            },
        );
        let bounds = Bounds {
            sigma: 0.8,
            big_sigma: 1.25,
            k: 0.2,
        };
        let p = h::project(&mut disc, &g, &bounds, &crate::ipm::Ipm::default());
        let cert = &p.result.as_ref().expect("a map").certificate;
        assert!(cert.bounds_hold, "{}", cert.describe());
        assert!(p.resampling_rounds > 0, "{:?}", p.rounds);
    }
}
