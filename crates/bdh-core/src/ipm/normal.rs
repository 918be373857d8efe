//! The normal equations `(P + Gᵀ W⁻² G) dx = r` of a Newton step, factored once per iteration:
//! by cluster elimination ([`super::clusters`]) where the problem allows it, else by the general
//! split into a sparse local block (faer's sparse Cholesky) and a dense Schur complement.

use faer::Side;
use faer::linalg::solvers::SolveCore;
use faer::sparse::SparseColMatRef;
use faer::sparse::linalg::solvers::Llt;
use nalgebra::DMatrix;

use super::cholesky::{DenseCholesky, lower_gram};
use super::clusters;
use super::cones::Scaling;
use super::structure::{DenseUnit, Structure};
use super::{dot, norm_inf};

/// The factored normal matrix `M = P + Gᵀ W⁻² G` of one iteration, in blocks over the dense
/// columns D and the local columns S: `M_SS` sparse (factored by faer), `M_DS` and `M_DD` dense,
/// and the Schur complement `M_DD - M_DS M_SS⁻¹ M_SD` factored by a dense Cholesky.
pub(super) struct Normal<'a> {
    pub(super) structure: &'a Structure,
    pub(super) ss: Vec<f64>,
    pub(super) ss_llt: Option<Llt<usize, f64>>,
    pub(super) ds: DMatrix<f64>,
    pub(super) dd: DMatrix<f64>,
    /// `M_SS⁻¹ M_SD`.
    pub(super) z: DMatrix<f64>,
    /// The Schur complement's dense (blocked) Cholesky factor, by faer.
    pub(super) schur: Option<DenseCholesky>,
}

impl<'a> Normal<'a> {
    /// Assembles and factors `M` for the scalings (the identity when `None`).
    pub(super) fn new(
        structure: &'a Structure,
        scalings: Option<&[Scaling]>,
    ) -> Result<Self, String> {
        let st = structure;
        let (nd, ns) = (st.dense.len(), st.sparse.len());
        let mut ss = vec![0.0; st.pattern.as_ref().map_or(0, |p| p.0.compute_nnz())];
        let mut ds = DMatrix::<f64>::zeros(nd, ns);
        let mut dd = DMatrix::<f64>::zeros(nd, nd);
        add_p(st, &mut ss, &mut ds, &mut dd);
        // R: the rows of the dense units, so that Σ_b (W⁻¹G_b)ᵀ_D (W⁻¹G_b)_D = RᵀR.
        let dense_rows = st.unit_rows;
        let mut r = faer::Mat::<f64>::zeros(nd, dense_rows);
        fill_dense_rows(st, scalings, &mut r);
        add_local_blocks(st, scalings, &mut ss, &mut ds);
        if nd > 0 && dense_rows > 0 {
            let gram = lower_gram(r.as_ref(), r.transpose());
            for a in 0..nd {
                for b in 0..=a {
                    dd[(a, b)] += gram[(a, b)];
                    if a != b {
                        dd[(b, a)] += gram[(a, b)];
                    }
                }
            }
        }
        // A small static regularisation relative to each diagonal entry, removed again by the
        // refinement in `solve`.
        let reg = |d: f64| d * 1e-12 + 1e-14;
        let ss_llt = match &st.pattern {
            Some((pattern, symbolic)) => {
                let mut regularised = ss.clone();
                for &k in &st.diagonal {
                    regularised[k] += reg(regularised[k].abs());
                }
                let mat = SparseColMatRef::new(pattern.symbolic(), &regularised);
                Some(
                    Llt::try_new_with_symbolic(symbolic.clone(), mat, Side::Lower)
                        .map_err(|e| format!("M_SS not positive definite: {e:?}"))?,
                )
            }
            None => None,
        };
        let mut z = DMatrix::<f64>::zeros(ns, nd);
        let mut schur_m = dd.clone();
        if let Some(llt) = &ss_llt
            && nd > 0
        {
            let mut zf = faer::Mat::<f64>::from_fn(ns, nd, |i, j| ds[(j, i)]);
            llt.solve_in_place_with_conj(faer::Conj::No, zf.as_mut());
            z = DMatrix::from_fn(ns, nd, |i, j| zf[(i, j)]);
            // M_DS Z over the columns of M_DS that are not zero (local variables that never
            // meet a dense column, such as the r_i of H, drop out).
            let live: Vec<usize> = (0..ns)
                .filter(|&c| (0..nd).any(|d| ds[(d, c)] != 0.0))
                .collect();
            let dsl = faer::Mat::<f64>::from_fn(nd, live.len(), |d, k| ds[(d, live[k])]);
            let zl = faer::Mat::<f64>::from_fn(live.len(), nd, |k, d| zf[(live[k], d)]);
            let prod = lower_gram(dsl.as_ref(), zl.as_ref());
            for a in 0..nd {
                for b in 0..=a {
                    schur_m[(a, b)] -= prod[(a, b)];
                    if a != b {
                        schur_m[(b, a)] -= prod[(a, b)];
                    }
                }
            }
        }
        for k in 0..nd {
            schur_m[(k, k)] += reg(dd[(k, k)].abs());
        }
        let schur = if nd > 0 {
            let m = faer::Mat::<f64>::from_fn(nd, nd, |i, j| schur_m[(i, j)]);
            Some(DenseCholesky::new(m)?)
        } else {
            None
        };
        Ok(Self {
            structure,
            ss,
            ss_llt,
            ds,
            dd,
            z,
            schur,
        })
    }

    /// `M x` with the exact (unregularised) blocks.
    pub(super) fn times(&self, x: &[f64]) -> Vec<f64> {
        let st = self.structure;
        let xd = gather(x, &st.dense);
        let xs = gather(x, &st.sparse);
        let mut out = vec![0.0; x.len()];
        let yd = &self.dd * &xd + &self.ds * &xs;
        let mut ys = self.ds.tr_mul(&xd);
        if let Some((pattern, _)) = &st.pattern {
            let sym = pattern.symbolic();
            for j in 0..st.sparse.len() {
                for k in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
                    let i = sym.row_idx()[k];
                    ys[i] += self.ss[k] * xs[j];
                    if i != j {
                        ys[j] += self.ss[k] * xs[i];
                    }
                }
            }
        }
        for (k, &c) in st.dense.iter().enumerate() {
            out[c] = yd[k];
        }
        for (k, &c) in st.sparse.iter().enumerate() {
            out[c] = ys[k];
        }
        out
    }

    /// One solve with the regularised factors.
    pub(super) fn raw(&self, b: &[f64]) -> Vec<f64> {
        let st = self.structure;
        let bd = gather(b, &st.dense);
        let mut xs = gather(b, &st.sparse);
        if let Some(llt) = &self.ss_llt {
            let mut col = faer::Mat::<f64>::from_fn(xs.len(), 1, |i, _| xs[i]);
            llt.solve_in_place_with_conj(faer::Conj::No, col.as_mut());
            for i in 0..xs.len() {
                xs[i] = col[(i, 0)];
            }
        }
        let mut out = vec![0.0; b.len()];
        if let Some(schur) = &self.schur {
            let mut xd = bd - &self.ds * &xs;
            schur.solve_in_place(xd.as_mut_slice());
            xs -= &self.z * &xd;
            for (k, &c) in st.dense.iter().enumerate() {
                out[c] = xd[k];
            }
        }
        for (k, &c) in st.sparse.iter().enumerate() {
            out[c] = xs[k];
        }
        out
    }

    /// Solves `M x = b` with up to three steps of iterative refinement.
    pub(super) fn solve(&self, b: &[f64]) -> Vec<f64> {
        let mut x = self.raw(b);
        let bnorm = norm_inf(b).max(1e-300);
        for _ in 0..3 {
            let mx = self.times(&x);
            let res: Vec<f64> = b.iter().zip(&mx).map(|(a, c)| a - c).collect();
            if norm_inf(&res) <= 1e-14 * bnorm {
                break;
            }
            let dx = self.raw(&res);
            for (xi, d) in x.iter_mut().zip(dx) {
                *xi += d;
            }
        }
        x
    }
}

/// Adds `P`'s entries to the blocks `M_SS` (values in the pattern's order), `M_DS` and `M_DD`.
fn add_p(st: &Structure, ss: &mut [f64], ds: &mut DMatrix<f64>, dd: &mut DMatrix<f64>) {
    let pos = &st.position;
    for &(i, j, v) in &st.p_entries {
        match (st.is_dense[i], st.is_dense[j]) {
            (true, true) => {
                dd[(pos[i], pos[j])] += v;
                if i != j {
                    dd[(pos[j], pos[i])] += v;
                }
            }
            (true, false) => ds[(pos[i], pos[j])] += v,
            (false, true) => ds[(pos[j], pos[i])] += v,
            (false, false) => {
                let sym = st.pattern.as_ref().expect("S nonempty").0.symbolic();
                let (a, b) = (pos[i].max(pos[j]), pos[i].min(pos[j]));
                let start = sym.col_ptr()[b];
                let col = &sym.row_idx()[start..sym.col_ptr()[b + 1]];
                ss[start + col.binary_search(&a).expect("in pattern")] += v;
            }
        }
    }
}

/// Adds each block's `V = W⁻¹ G_b` products to `M_SS` and `M_DS`: `VᵀV` over the block's local
/// pairs and its local-dense pairs (the dense-dense part is in the dense units).
fn add_local_blocks(
    st: &Structure,
    scalings: Option<&[Scaling]>,
    ss: &mut [f64],
    ds: &mut DMatrix<f64>,
) {
    let pos = &st.position;
    let mut v = Vec::new();
    for (b, block) in st.blocks.iter().enumerate() {
        let cols = &st.block_cols[b];
        if cols.is_empty() {
            continue;
        }
        if cols.iter().all(|&c| st.is_dense[c]) {
            // Only dense columns: all of it is in the dense units.
            continue;
        }
        let range = block.range();
        let dim = range.len();
        // V = W⁻¹ G_b, dim × |cols|, column-major.
        v.clear();
        v.resize(dim * cols.len(), 0.0);
        for (k, row) in range.clone().enumerate() {
            for e in st.row_ptr[row]..st.row_ptr[row + 1] {
                v[st.local[e] as usize * dim + k] = st.vals[e];
            }
        }
        if let Some(sc) = scalings {
            for c in 0..cols.len() {
                sc[b].apply(&mut v[c * dim..(c + 1) * dim], true);
            }
        }
        for &(a, bb, idx) in &st.block_pairs[b] {
            let (a, bb) = (a as usize, bb as usize);
            ss[idx] += dot(&v[a * dim..(a + 1) * dim], &v[bb * dim..(bb + 1) * dim]);
        }
        if cols.iter().any(|&c| st.is_dense[c]) {
            // M_DS pairs of this block.
            for (c, &col) in cols.iter().enumerate() {
                if st.is_dense[col] {
                    continue;
                }
                let vc = &v[c * dim..(c + 1) * dim];
                for (c2, &col2) in cols.iter().enumerate() {
                    if st.is_dense[col2] {
                        ds[(pos[col2], pos[col])] += dot(vc, &v[c2 * dim..(c2 + 1) * dim]);
                    }
                }
            }
        }
    }
}

/// Writes the rows of the [`DenseUnit`]s, scaled by the blocks' `W⁻¹` (the identity when
/// `scalings` is `None`), into the columns of `r` (`nd × unit_rows`).
pub(super) fn fill_dense_rows(
    st: &Structure,
    scalings: Option<&[Scaling]>,
    r: &mut faer::Mat<f64>,
) {
    let nd = st.dense.len();
    let mut next = 0;
    for unit in &st.units {
        match unit {
            DenseUnit::Group { members, vector } => {
                let weight: f64 = members
                    .iter()
                    .map(|&(b, c)| match scalings.map(|sc| &sc[b]) {
                        Some(Scaling::Orthant(d)) => (c / d) * (c / d),
                        _ => c * c,
                    })
                    .sum();
                let w = weight.sqrt();
                let col = r.col_mut(next);
                for (out, v) in col.iter_mut().zip(vector) {
                    *out = w * v;
                }
                next += 1;
            }
            DenseUnit::Cone {
                block,
                rows,
                vectors,
            } => {
                let dim = st.blocks[*block].range().len();
                let k = rows.len();
                // B = W⁻¹[:, rows] column by column and its QR factor: BᵀB = R̃ᵀR̃.
                let mut bcols = vec![0.0; dim * k];
                for (a, &row) in rows.iter().enumerate() {
                    let col = &mut bcols[a * dim..(a + 1) * dim];
                    col[row] = 1.0;
                    if let Some(sc) = scalings {
                        sc[*block].apply(col, true);
                    }
                }
                let rt = small_qr_r(&mut bcols, dim, k);
                // Row a of the output: Σ_{b >= a} R̃[a][b] vectors[b].
                for a in 0..k {
                    let mut col = r.col_mut(next + a);
                    for b in a..k {
                        let f = rt[a * k + b];
                        let vb = &vectors[b * nd..(b + 1) * nd];
                        for (p, v) in vb.iter().enumerate() {
                            if *v != 0.0 {
                                col[p] += f * v;
                            }
                        }
                    }
                }
                next += k;
            }
        }
    }
    debug_assert_eq!(next, st.unit_rows);
}

/// The factored normal matrix: by cluster elimination where the problem allows it, else by the
/// general split into a sparse local block and a dense Schur complement.
pub(super) enum Factor<'a> {
    General(Normal<'a>),
    Clustered(clusters::Factored<'a>),
}

impl Factor<'_> {
    /// `dx` with `M dx = e1 + Gᵀu`, and `G dx`.
    pub(super) fn reduced(&self, st: &Structure, e1: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        match self {
            Factor::Clustered(c) => c.reduced(e1, u),
            Factor::General(_) => {
                let gtu = st.gtz(u);
                let rhs: Vec<f64> = e1.iter().zip(&gtu).map(|(a, b)| a + b).collect();
                let dx = self.raw(&rhs);
                let gdx = st.gx(&dx);
                (dx, gdx)
            }
        }
    }
}

impl<'a> Factor<'a> {
    pub(super) fn new(st: &'a Structure, scalings: Option<&[Scaling]>) -> Result<Self, String> {
        Ok(match &st.clusters {
            Some(c) => Factor::Clustered(clusters::Factored::new(st, c, scalings)?),
            None => Factor::General(Normal::new(st, scalings)?),
        })
    }

    /// One solve with the factors.
    pub(super) fn raw(&self, b: &[f64]) -> Vec<f64> {
        match self {
            Factor::General(n) => n.raw(b),
            Factor::Clustered(c) => c.raw(b),
        }
    }

    /// `M x = b` with refinement, for the factors of the identity scaling (the initial point):
    /// `M = P + GᵀG`.
    pub(super) fn solve_identity(&self, st: &Structure, b: &[f64]) -> Vec<f64> {
        match self {
            Factor::General(n) => n.solve(b),
            Factor::Clustered(c) => {
                let mut x = c.raw(b);
                let bnorm = norm_inf(b).max(1e-300);
                for _ in 0..3 {
                    let gtgx = st.gtz(&st.gx(&x));
                    let px = st.p_times(&x);
                    let res: Vec<f64> = (0..b.len()).map(|j| b[j] - px[j] - gtgx[j]).collect();
                    if norm_inf(&res) <= 1e-14 * bnorm {
                        break;
                    }
                    for (xi, d) in x.iter_mut().zip(c.raw(&res)) {
                        *xi += d;
                    }
                }
                x
            }
        }
    }
}

/// The triangular factor `R` (row-major, `k × k`, upper) of the QR factorisation of the `dim × k`
/// matrix `b` (columns concatenated), by Gram-Schmidt with one reorthogonalisation: `bᵀb = RᵀR`
/// without forming `bᵀb` (whose condition number is the square of `b`'s, which near the optimum
/// exceeds 1e16 for a cone's `W⁻¹`).
pub(super) fn small_qr_r(b: &mut [f64], dim: usize, k: usize) -> Vec<f64> {
    let mut r = vec![0.0; k * k];
    for j in 0..k {
        for _ in 0..2 {
            for i in 0..j {
                let (head, tail) = b.split_at_mut(j * dim);
                let qi = &head[i * dim..(i + 1) * dim];
                let bj = &mut tail[..dim];
                let c = dot(qi, bj);
                r[i * k + j] += c;
                for (x, q) in bj.iter_mut().zip(qi) {
                    *x -= c * q;
                }
            }
        }
        let col = &mut b[j * dim..(j + 1) * dim];
        let norm = dot(col, col).sqrt();
        r[j * k + j] = norm;
        if norm > 0.0 {
            for x in col.iter_mut() {
                *x /= norm;
            }
        }
    }
    r
}

/// The entries of `x` at `idx`.
pub(super) fn gather(x: &[f64], idx: &[usize]) -> nalgebra::DVector<f64> {
    nalgebra::DVector::from_iterator(idx.len(), idx.iter().map(|&i| x[i]))
}
