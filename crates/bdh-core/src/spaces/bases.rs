//! The real form of complex coefficient vectors and the reduced bases of the sampled spaces:
//! `ψ ∈ ℂⁿ` as `x = [Re ψ; Im ψ] ∈ ℝ²ⁿ`, and for a complex matrix `D = X + iY`,
//! `Re(Dψ) = [X, -Y] x` and `Im(Dψ) = [Y, X] x`.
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
//!
//! Also the farthest-point subsampling of Lν's interior samples.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use num_complex::Complex64;

use crate::cauchy::{self};
use crate::polygon::Polygon;

/// `[Re D, -Im D]` and `[Im D, Re D]`: the real-form rows of `Re(Dψ)` and `Im(Dψ)`.
pub(crate) fn real_rows(d: &DMatrix<Complex64>) -> (DMatrix<f64>, DMatrix<f64>) {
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

/// The real form `R(Dᴴ D)` (2n × 2n) of a complex Gram matrix: the lower triangle of the
/// Hermitian `H = Dᴴ D` by faer's complex product over the two halves of the rows of `D`, one
/// per thread for large `D` (no real copy of `D` is made), and `R(H) = [Re H, -Im H; Im H, Re H]`.
pub(crate) fn complex_gram_real(d: &DMatrix<Complex64>) -> DMatrix<f64> {
    use faer::linalg::matmul::triangular::{BlockStructure, matmul};
    let (m, n) = d.shape();
    let df = faer::MatRef::from_column_major_slice(d.as_slice(), m, n);
    let lower = |rows: std::ops::Range<usize>| {
        let block = df.subrows(rows.start, rows.len());
        let mut out = faer::Mat::<Complex64>::zeros(n, n);
        matmul(
            out.as_mut(),
            BlockStructure::TriangularLower,
            faer::Accum::Replace,
            block.adjoint(),
            BlockStructure::Rectangular,
            block,
            BlockStructure::Rectangular,
            Complex64::new(1.0, 0.0),
            faer::Par::Seq,
        );
        out
    };
    let mid = m / 2;
    let (a, b) = crate::parallel::install(|| {
        crate::parallel::join(m * 2 * n >= SPLIT_GRAM, || lower(0..mid), || lower(mid..m))
    });
    let mut g = DMatrix::zeros(2 * n, 2 * n);
    for j in 0..n {
        for i in j..n {
            let h = a[(i, j)] + b[(i, j)];
            // H is Hermitian: its diagonal is real, whatever the product's rounding left.
            let h = if i == j { Complex64::new(h.re, 0.0) } else { h };
            // H_ij and H_ji = conj(H_ij).
            for (r, c, v) in [(i, j, h), (j, i, h.conj())] {
                g[(r, c)] = v.re;
                g[(n + r, n + c)] = v.re;
                g[(r, n + c)] = -v.im;
                g[(n + r, c)] = v.im;
            }
        }
    }
    g
}

/// Gram products `DᴴD` with at least this many real entries in `D` are split by rows between
/// the two threads.
pub(crate) const SPLIT_GRAM: usize = 100_000;

/// `x ∈ ℝ²ⁿ` back to `ψ ∈ ℂⁿ`.
pub(crate) fn to_complex(x: &DVector<f64>) -> Vec<Complex64> {
    let n = x.len() / 2;
    (0..n).map(|j| Complex64::new(x[j], x[n + j])).collect()
}

pub(crate) fn matvec(m: &DMatrix<Complex64>, v: &[Complex64]) -> Vec<Complex64> {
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
    pub(crate) fn new(d_a: &DMatrix<Complex64>, gram_b: &DMatrix<f64>, num_b: usize) -> Self {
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

    pub(crate) fn dim(&self) -> usize {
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
pub(crate) fn reduced_basis(g: DMatrix<f64>, rel: f64) -> DMatrix<f64> {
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
    pub(crate) fn new(c_a: &DMatrix<Complex64>) -> Self {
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
pub(crate) fn corner_arclengths(polygon: &Polygon) -> Vec<f64> {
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
    pub(crate) fn new(sets: &[&DMatrix<Complex64>]) -> Self {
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
    pub(crate) l: std::sync::OnceLock<ValueBasis>,
    /// `[Re; Im]` of the l basis at A (2|A| x m): the rows of the LP (28) for the simplex.
    pub(crate) l_rows: std::sync::OnceLock<DMatrix<f64>>,
    pub(crate) nu: std::sync::OnceLock<(ValueBasis, DMatrix<f64>, DMatrix<f64>)>,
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
