//! The normal equations by local elimination per sample cluster.
//!
//! In the problems of the spaces every local variable (the `r_i`, `t_i` of H, the `u_i`, `v_i` of
//! the L1 fit) belongs to the rows of one boundary sample, and every row of that sample sees the
//! dense coefficients ξ only through two vectors (`Re` and `Im` of the basis at the sample, up to
//! sign). A *cluster* is such a set of blocks: the connected component of blocks that share local
//! columns, with the blocks joined to it (orphan rows and rows on a shared vector, see
//! [`Clusters::new`]). With `Ĝ = W⁻¹ [G_S  E]` on the cluster's rows (`G_S` its local columns,
//! `E` the factors `c_r` of the row's distinct dense vector `v_g`), stacked over
//! `[P_SS^{1/2}  0]`, the QR factor `[[R₁₁, R₁₂], [0, R₂₂]]` gives everything of the cluster:
//!
//! - `M_SS = R₁₁ᵀR₁₁`, `M_SD = R₁₁ᵀR₁₂ V` (`V` the distinct vectors as rows),
//! - its share of the Schur complement `M_DD - M_DS M_SS⁻¹ M_SD` is `Vᵀ R₂₂ᵀ R₂₂ V`: at most
//!   `d` rows `R₂₂ V` (one per distinct vector: one to three in Lν) of the dense product `RᵀR`,
//!   formed without the cancellation of subtracting `M_DS M_SS⁻¹ M_SD`, and without a sparse
//!   factorisation.
//!
//! A solve `M x = b`: `y_C = R₁₁⁻ᵀ b_{S,C}`; `(P_DD + RᵀR) x_D = b_D - Σ_C V_Cᵀ R₁₂ᵀ y_C`;
//! `x_{S,C} = R₁₁⁻¹ (y_C - R₁₂ V_C x_D)`. A Newton step's reduced solve `M dx = e1 + Gᵀu` with
//! `G dx` (`Factored::reduced`) folds `Gᵀu`'s dense part into the same `Vᵀ` product and takes
//! `G dx`'s from the back substitution's `V x_D`.
//!
//! Each row `t` of a cluster's `R₂₂ V` combines its vectors `t..d` (ordered by their hulls), so
//! it is zero outside their hull; rows of equal hull form a segment of `R`, and `RᵀR` is one
//! product per segment on the segment's columns, its rows written a chunk at a time just before
//! the chunk's product. Where a cluster's vectors split into two groups of disjoint hulls (Lν's
//! `Re l_i` and `ν_i`), its rows of the first group are taken apart (see [`GramSegment`]).
//! Clusters whose rows share a dense vector join (Lν's bound and chord rows of a sample and its
//! L1 pair, all on `Re l_i`), so that the vector is one row of `R` and of `V`.
//!
//! Problems without this structure (local columns coupled through P to other clusters or to
//! dense columns, clusters larger than [`MAX_ROWS`]) use the general path of the parent module.

use super::cones::Block;
use super::structure::Structure;

mod factor;
mod products;
#[cfg(test)]
mod tests;

pub(super) use factor::Factored;

/// The products of an iteration are split between two threads
/// ([`crate::parallel::join`]) where a half is worth a thread's wake-up: `RᵀR` with its rows
/// from this many multiply-adds (`Σ rows · columns² / 2` over R's segments, and
/// `rows · columns · columns'` for their cross blocks), the clusters' factors from this many
/// entries of R, the products with `V` and `Vᵀ` from this many entries of `V` touched.
/// Lower thresholds spend more on the threads' wake-ups than the halves save (docs/tuning.md).
const SPLIT_GRAM: usize = 10_000_000;
const SPLIT_ROWS: usize = 200_000;
const SPLIT_PRODUCT: usize = 500_000;

/// Which of the products are split between two threads; the halves are the same either way,
/// so the results are too.
#[derive(Debug, Clone, Copy)]
struct Split {
    gram: bool,
    rows: bool,
    products: bool,
}

/// Clusters with more rows than this go to the general path.
const MAX_ROWS: usize = 24;
/// Or with more local columns than this.
const MAX_LOCALS: usize = 12;

/// One cluster's fixed data.
#[derive(Debug, Clone)]
struct Cluster {
    /// Blocks, and their rows in the same order (concatenated ranges).
    blocks: Vec<usize>,
    rows: Vec<usize>,
    /// Global indices of the local columns.
    locals: Vec<usize>,
    /// `G` at (rows, locals), column-major `p × q`.
    g_s: Vec<f64>,
    /// `E`, column-major `p × d`: row `r` has `c_r` in the column of its distinct vector.
    e: Vec<f64>,
    /// The first row of the cluster's distinct dense vectors in [`Clusters::v`].
    v0: usize,
    /// Where its vectors (ordered by hull) split into two groups of disjoint hulls, the first
    /// vector of the second (`d` when they do not): see [`GramSegment`].
    cut: usize,
    /// `√P_ii` of the local columns (P diagonal among them).
    p_sqrt: Vec<f64>,
}

impl Cluster {
    fn p(&self) -> usize {
        self.rows.len()
    }
    fn q(&self) -> usize {
        self.locals.len()
    }
    fn d(&self) -> usize {
        self.e.len() / self.rows.len().max(1)
    }
}

/// Runs of rows that touch the same range of dense columns. In Lν the L1 fit's vectors touch
/// only ξ_l and E_ν's only ξ_ν: products restricted to those ranges do half the work.
#[derive(Debug, Clone)]
struct Support {
    /// `(rows, columns)`: rows `rows` (in the sorted order) are zero outside `columns`.
    segments: Vec<(std::ops::Range<usize>, std::ops::Range<usize>)>,
}

/// More distinct supports than this are treated as one (all columns).
const MAX_SEGMENTS: usize = 4;

/// The hull of the nonzero positions of `v`, `0..0` when there are none.
fn hull(v: &[f64]) -> std::ops::Range<usize> {
    match (
        v.iter().position(|&x| x != 0.0),
        v.iter().rposition(|&x| x != 0.0),
    ) {
        (Some(a), Some(b)) => a..b + 1,
        _ => 0..0,
    }
}

/// The order that sorts `hulls` by (start, end), and the segments of equal hulls in it (one
/// segment over `0..nd` when there would be more than [`MAX_SEGMENTS`]).
fn by_support(hulls: &[std::ops::Range<usize>], nd: usize) -> (Vec<usize>, Support) {
    let mut order: Vec<usize> = (0..hulls.len()).collect();
    order.sort_by_key(|&i| (hulls[i].start, hulls[i].end));
    let mut segments: Vec<(std::ops::Range<usize>, std::ops::Range<usize>)> = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        match segments.last_mut() {
            Some((rows, cols)) if *cols == hulls[i] => rows.end = k + 1,
            _ => segments.push((k..k + 1, hulls[i].clone())),
        }
    }
    if segments.len() > MAX_SEGMENTS {
        segments = vec![(0..hulls.len(), 0..nd)];
    }
    (order, Support { segments })
}

/// Row `t` of a cluster's `R₂₂ V` on its vectors `g0..g1` only:
/// `Σ_{g0 ≤ g < g1} R[q + t, q + g] v_g`.
#[derive(Debug, Clone, Copy)]
struct RowRef {
    cluster: u32,
    t: u16,
    g0: u16,
    g1: u16,
}

/// Rows of `R` zero outside the columns `cols`: `AᵀA` (`A` the rows) is added to `RᵀR` on
/// `cols × cols`. With `cross`, each row has a partner `b` zero outside the later columns
/// `cross.0`, and `BᵀA` is added on `cross.0 × cols`.
///
/// A cluster whose vectors (in order of their hulls) split into two groups of disjoint hulls
/// `H₁ < H₂` (Lν's bound rows see `Re l_i` on ξ_l and `ν_i` on ξ_ν) has
/// `R₂₂ = [[R₁, R₁₂], [0, R₂]]` in that order. Its rows of the first group as they stand
/// touch `H₁ ∪ H₂`, a Gram of `|H₁ ∪ H₂|²/2` each. Instead its share of `RᵀR`,
/// `V₁ᵀR₁ᵀR₁V₁ + V₂ᵀ(R₁₂ᵀR₁₂ + R₂ᵀR₂)V₂` and the cross block `V₂ᵀR₁₂ᵀR₁V₁`, is taken as
/// the rows `R₁V₁` on `H₁` with the partners `R₁₂V₂` on `H₂`, and the rows `T V₂` on `H₂`,
/// `T` the triangular factor of `[R₁₂; R₂]` (which takes `R₂`'s place in the cluster's
/// factor): `|H₁|²/2 + |H₁||H₂|` a row of the first group, and as many rows on `H₂` as
/// before.
#[derive(Debug, Clone)]
struct GramSegment {
    cols: std::ops::Range<usize>,
    rows: Vec<RowRef>,
    cross: Option<(std::ops::Range<usize>, Vec<RowRef>)>,
}

/// Rows of `R` written and added to `RᵀR` this many at a time (a chunk of rows stays in a
/// core's cache between the two); the product's kernels want chunks not much smaller.
const GRAM_CHUNK: usize = 64;

/// The smallest range that covers `a` and `b` (either may be empty).
fn cover(a: std::ops::Range<usize>, b: &std::ops::Range<usize>) -> std::ops::Range<usize> {
    match (a.is_empty(), b.is_empty()) {
        (true, _) => b.clone(),
        (_, true) => a,
        _ => a.start.min(b.start)..a.end.max(b.end),
    }
}

/// The rows of `R` by segments (each cluster's `cut` set where its vectors split), and the work
/// of `RᵀR` (multiply-adds) and of writing its rows (entries). With more than
/// [`MAX_SEGMENTS`] distinct segments, the segments without the cuts; with more than that still,
/// one segment of every row over all `nd` columns.
fn gram_segments(
    list: &mut [Cluster],
    v_hulls: &[std::ops::Range<usize>],
    nd: usize,
) -> (Vec<GramSegment>, (usize, usize)) {
    // With the clusters' cuts, else without them (cuts multiply the segments: each row before
    // a cut keys on its own hull and its partner's), else one segment.
    let mut segments = keyed_segments(list, v_hulls, true);
    if segments.len() > MAX_SEGMENTS {
        segments = keyed_segments(list, v_hulls, false);
    }
    if segments.len() > MAX_SEGMENTS {
        // The segments without cuts (none has a partner), as one over all columns.
        segments = vec![GramSegment {
            cols: 0..nd,
            rows: segments.into_iter().flat_map(|seg| seg.rows).collect(),
            cross: None,
        }];
    }
    let work = segments.iter().fold((0, 0), |(gram, entries), seg| {
        let (w, n) = (seg.cols.len(), seg.rows.len());
        let w2 = seg.cross.as_ref().map_or(0, |c| c.0.len());
        (gram + n * (w * w / 2 + w * w2), entries + n * (w + w2))
    });
    (segments, work)
}

/// The rows of `R` by segments of equal hull (and partner hull), each cluster's `cut` set where
/// its vectors split and `cuts` allows, else to `d`.
fn keyed_segments(
    list: &mut [Cluster],
    v_hulls: &[std::ops::Range<usize>],
    cuts: bool,
) -> Vec<GramSegment> {
    type Key = (std::ops::Range<usize>, Option<std::ops::Range<usize>>);
    let mut keyed: Vec<(Key, RowRef, Option<RowRef>)> = Vec::new();
    for (c, cl) in list.iter_mut().enumerate() {
        let d = cl.d();
        let h = &v_hulls[cl.v0..cl.v0 + d];
        let span = |g: std::ops::Range<usize>| h[g].iter().fold(0..0, cover);
        // The first cut after which the two groups' hulls are disjoint.
        cl.cut = (1..d)
            .filter(|_| cuts)
            .find(|&k| {
                let (first, second) = (span(0..k), span(k..d));
                !first.is_empty() && !second.is_empty() && first.end <= second.start
            })
            .unwrap_or(d);
        let row = |t: usize, g0: usize, g1: usize| RowRef {
            cluster: c as u32,
            t: t as u16,
            g0: g0 as u16,
            g1: g1 as u16,
        };
        let k = cl.cut;
        for t in 0..d {
            if t < k && k < d {
                keyed.push((
                    (span(t..k), Some(span(k..d))),
                    row(t, t, k),
                    Some(row(t, k, d)),
                ));
            } else {
                keyed.push(((span(t..d), None), row(t, t, d), None));
            }
        }
    }
    keyed.retain(|((cols, _), _, _)| !cols.is_empty());
    let key_order = |k: &Key| (k.0.start, k.0.end, k.1.as_ref().map(|r| (r.start, r.end)));
    keyed.sort_by_key(|(k, row, _)| (key_order(k), row.cluster, row.t));
    let mut segments: Vec<GramSegment> = Vec::new();
    for ((cols, cross), row, partner) in keyed {
        match segments.last_mut() {
            Some(seg) if seg.cols == cols && seg.cross.as_ref().map(|c| &c.0) == cross.as_ref() => {
                seg.rows.push(row);
                if let (Some((_, rows)), Some(p)) = (seg.cross.as_mut(), partner) {
                    rows.push(p);
                }
            }
            _ => segments.push(GramSegment {
                cols,
                rows: vec![row],
                cross: cross.zip(partner).map(|(c, p)| (c, vec![p])),
            }),
        }
    }
    segments
}

/// The clusters of a problem, when it has the structure.
#[derive(Debug, Clone)]
pub(super) struct Clusters {
    list: Vec<Cluster>,
    /// The distinct dense vectors of all clusters as rows (`Σ_C d_C × nd`, row-major).
    v: Vec<f64>,
    /// The rows of `v` sorted by support (`v_sorted` row `k` is `v` row `v_order[k]`), for the
    /// products with `V` and `Vᵀ`.
    v_sorted: faer::Mat<f64>,
    v_order: Vec<usize>,
    v_support: Support,
    /// The rows of `R` by segments, for `RᵀR`.
    gram: Vec<GramSegment>,
    /// Per cluster, where its QR factor `R` (`(q + d)²`, row-major) starts in
    /// `Factored::factors`, and where its local values start in the solves' flat vectors.
    f_at: Vec<usize>,
    y_at: Vec<usize>,
    /// `P` among the dense columns, full (`nd × nd`), and its diagonal entries among the local
    /// columns (column, value).
    p_dense: faer::Mat<f64>,
    p_local: Vec<(usize, f64)>,
    /// Rows of `R` in all: `Σ_C d_C`.
    dense_rows: usize,
    /// Which products are split between two threads (see [`SPLIT_GRAM`]).
    split: Split,
    /// Per row of `G`: its cluster and its position among the cluster's rows.
    row_owner: Vec<(u32, u32)>,
}

/// Disjoint sets over blocks.
fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Each row's dense part up to its first entry `c₀`, for joining rows whose dense parts are
/// multiples of one vector: a fingerprint (FNV over positions and normalised values) and `c₀`
/// per row; [`DenseParts::same`] compares two rows exactly.
struct DenseParts<'a> {
    st: &'a Structure,
    fingerprint: Vec<Option<(u64, f64)>>,
}

impl<'a> DenseParts<'a> {
    fn new(st: &'a Structure) -> Self {
        let mut parts = Self {
            st,
            fingerprint: Vec::new(),
        };
        parts.fingerprint = (0..st.m)
            .map(|r| {
                let c0 = st.vals[parts.entries(r).next()?];
                let mut hash = 0xcbf2_9ce4_8422_2325u64;
                for e in parts.entries(r) {
                    for word in [st.col_idx[e] as u64, (st.vals[e] / c0).to_bits()] {
                        hash = (hash ^ word).wrapping_mul(0x0100_0000_01b3);
                    }
                }
                Some((hash, c0))
            })
            .collect();
        parts
    }

    /// The CSR positions of row `r`'s nonzero entries on dense columns.
    fn entries(&self, r: usize) -> impl Iterator<Item = usize> + 'a {
        let st = self.st;
        (st.row_ptr[r]..st.row_ptr[r + 1])
            .filter(move |&e| st.is_dense[st.col_idx[e] as usize] && st.vals[e] != 0.0)
    }

    /// Whether rows `r1` and `r2` have the same dense part up to a factor.
    fn same(&self, r1: usize, r2: usize) -> bool {
        let st = self.st;
        let (Some((h1, c1)), Some((h2, c2))) = (self.fingerprint[r1], self.fingerprint[r2]) else {
            return false;
        };
        h1 == h2
            && self.entries(r1).count() == self.entries(r2).count()
            && self.entries(r1).zip(self.entries(r2)).all(|(e1, e2)| {
                st.col_idx[e1] == st.col_idx[e2]
                    && (st.vals[e1] / c1).to_bits() == (st.vals[e2] / c2).to_bits()
            })
    }
}

/// Joins the blocks that share a local column (`parent`, disjoint sets over blocks); returns
/// each column's first block.
fn join_by_locals(st: &Structure, parent: &mut [usize]) -> Vec<Option<usize>> {
    let mut owner: Vec<Option<usize>> = vec![None; st.n];
    for (b, cols) in st.block_cols.iter().enumerate() {
        for &c in cols {
            if st.is_dense[c] {
                continue;
            }
            match owner[c] {
                Some(o) => {
                    let (x, y) = (find(parent, o), find(parent, b));
                    parent[x] = y;
                }
                None => owner[c] = Some(b),
            }
        }
    }
    owner
}

/// An orthant row without local columns joins a cluster that has a row with the same dense
/// part up to a factor (the bounds `ln σ <= Re l <= ln Σ` of the Lψ LP join the L1 rows of
/// their sample): the cluster's Schur complement then covers it at no extra row.
fn join_orphans(st: &Structure, parts: &DenseParts, parent: &mut [usize]) {
    let has_locals = |b: usize| st.block_cols[b].iter().any(|&c| !st.is_dense[c]);
    let orphans: Vec<(usize, usize)> = st
        .blocks
        .iter()
        .enumerate()
        .filter_map(|(b, block)| match *block {
            Block::Orthant(r) if !has_locals(b) && !st.block_cols[b].is_empty() => Some((b, r)),
            _ => None,
        })
        .collect();
    if orphans.is_empty() {
        return;
    }
    let mut hosts: std::collections::HashMap<u64, Vec<(usize, usize)>> =
        std::collections::HashMap::new();
    for (b, block) in st.blocks.iter().enumerate() {
        if has_locals(b) {
            for r in block.range() {
                if let Some((hash, _)) = parts.fingerprint[r] {
                    hosts.entry(hash).or_default().push((b, r));
                }
            }
        }
    }
    for &(b, r) in &orphans {
        let Some((hash, _)) = parts.fingerprint[r] else {
            continue;
        };
        if let Some(&(host, _)) = hosts
            .get(&hash)
            .and_then(|list| list.iter().find(|&&(_, hr)| parts.same(r, hr)))
        {
            let (x, y) = (find(parent, b), find(parent, host));
            parent[x] = y;
        }
    }
}

/// Clusters whose rows share a dense vector (up to a factor) join while the union stays within
/// [`MAX_ROWS`] and [`MAX_LOCALS`]: the vector is then one row of R instead of one per cluster
/// (Lν's bound and chord rows of sample i see `Re l_i`, as do the L1 fit's rows of its `u_i`).
fn join_shared_vectors(
    st: &Structure,
    parts: &DenseParts,
    parent: &mut [usize],
    owner: &[Option<usize>],
) {
    let mut size = vec![(0usize, 0usize); st.blocks.len()];
    for (b, block) in st.blocks.iter().enumerate() {
        size[find(parent, b)].0 += block.range().len();
    }
    for (c, o) in owner.iter().enumerate() {
        if let (Some(b), false) = (*o, st.is_dense[c]) {
            size[find(parent, b)].1 += 1;
        }
    }
    let mut row_block = vec![0; st.m];
    for (b, block) in st.blocks.iter().enumerate() {
        row_block[block.range()].fill(b);
    }
    let mut seen: std::collections::HashMap<u64, Vec<usize>> = std::collections::HashMap::new();
    for (b, block) in st.blocks.iter().enumerate() {
        for r in block.range() {
            let Some((hash, _)) = parts.fingerprint[r] else {
                continue;
            };
            let list = seen.entry(hash).or_default();
            match list.iter().find(|&&hr| parts.same(r, hr)) {
                Some(&hr) => {
                    let (x, y) = (find(parent, b), find(parent, row_block[hr]));
                    let joined = (size[x].0 + size[y].0, size[x].1 + size[y].1);
                    if x != y && joined.0 <= MAX_ROWS && joined.1 <= MAX_LOCALS {
                        parent[x] = y;
                        size[y] = joined;
                    }
                }
                None => list.push(r),
            }
        }
    }
}

/// `P` split into its dense-dense entries (positions among the dense columns) and its diagonal
/// on local columns; `None` where `P` couples local columns or a local to a dense column, or
/// has a negative local diagonal.
#[allow(clippy::type_complexity)]
fn split_p(st: &Structure) -> Option<(Vec<f64>, Vec<(usize, usize, f64)>)> {
    let mut p_diag = vec![0.0; st.n];
    let mut p_dd = Vec::new();
    for &(i, j, v) in &st.p_entries {
        match (st.is_dense[i], st.is_dense[j]) {
            (true, true) => p_dd.push((st.position[i], st.position[j], v)),
            (false, false) if i == j => p_diag[i] += v,
            _ => return None,
        }
    }
    if p_diag.iter().any(|&v| v < 0.0) {
        return None;
    }
    Some((p_diag, p_dd))
}

/// The blocks of each set of `parent`, in the order of their first block.
fn members(parent: &mut [usize]) -> Vec<Vec<usize>> {
    let nb = parent.len();
    let mut index_of_root = vec![usize::MAX; nb];
    let mut members: Vec<Vec<usize>> = Vec::new();
    for b in 0..nb {
        let root = find(parent, b);
        if index_of_root[root] == usize::MAX {
            index_of_root[root] = members.len();
            members.push(Vec::new());
        }
        members[index_of_root[root]].push(b);
    }
    members
}

impl Cluster {
    /// The cluster of `blocks`, whose rows of `R` start at `v0`, and its distinct dense vectors
    /// ordered by their hulls (so that a row of `R₂₂ V`, which combines vectors `t..d`, touches
    /// as few columns as the cluster allows); `None` beyond [`MAX_ROWS`] or [`MAX_LOCALS`].
    fn of(
        st: &Structure,
        parts: &DenseParts,
        blocks: Vec<usize>,
        p_diag: &[f64],
        v0: usize,
    ) -> Option<(Self, Vec<f64>)> {
        let nd = st.dense.len();
        let rows: Vec<usize> = blocks.iter().flat_map(|&b| st.blocks[b].range()).collect();
        let mut locals: Vec<usize> = blocks
            .iter()
            .flat_map(|&b| st.block_cols[b].iter().copied())
            .filter(|&c| !st.is_dense[c])
            .collect();
        locals.sort_unstable();
        locals.dedup();
        let (p, q) = (rows.len(), locals.len());
        if p > MAX_ROWS || q > MAX_LOCALS {
            return None;
        }
        let mut g_s = vec![0.0; p * q];
        // Distinct dense parts → columns of E, each represented by its first row.
        let mut representatives: Vec<usize> = Vec::new();
        let mut vectors: Vec<f64> = Vec::new();
        let mut coef: Vec<(usize, usize, f64)> = Vec::new();
        for (k, &r) in rows.iter().enumerate() {
            for e in st.row_ptr[r]..st.row_ptr[r + 1] {
                let c = st.col_idx[e] as usize;
                if !st.is_dense[c] {
                    let l = locals
                        .binary_search(&c)
                        .expect("a local column of the cluster");
                    g_s[l * p + k] += st.vals[e];
                }
            }
            let Some((_, c0)) = parts.fingerprint[r] else {
                continue;
            };
            let g = match representatives.iter().position(|&rep| parts.same(rep, r)) {
                Some(g) => g,
                None => {
                    let start = vectors.len();
                    vectors.resize(start + nd, 0.0);
                    for e in parts.entries(r) {
                        vectors[start + st.position[st.col_idx[e] as usize]] = st.vals[e] / c0;
                    }
                    representatives.push(r);
                    representatives.len() - 1
                }
            };
            coef.push((k, g, c0));
        }
        let d = representatives.len();
        let mut order: Vec<usize> = (0..d).collect();
        let hulls: Vec<std::ops::Range<usize>> = (0..d)
            .map(|g| hull(&vectors[g * nd..(g + 1) * nd]))
            .collect();
        order.sort_by_key(|&g| (hulls[g].start, hulls[g].end));
        let mut rank = vec![0; d];
        for (k, &g) in order.iter().enumerate() {
            rank[g] = k;
        }
        let vectors: Vec<f64> = order
            .iter()
            .flat_map(|&g| vectors[g * nd..(g + 1) * nd].iter().copied())
            .collect();
        let mut e = vec![0.0; p * d];
        for (k, g, c) in coef {
            e[rank[g] * p + k] = c;
        }
        let cluster = Cluster {
            p_sqrt: locals.iter().map(|&c| p_diag[c].sqrt()).collect(),
            blocks,
            rows,
            locals,
            g_s,
            e,
            v0,
            cut: d,
        };
        Some((cluster, vectors))
    }
}

impl Clusters {
    /// The clusters of `st`, or `None` when the problem lacks the structure.
    pub(super) fn new(st: &Structure) -> Option<Self> {
        let nd = st.dense.len();
        let parts = DenseParts::new(st);
        let mut parent: Vec<usize> = (0..st.blocks.len()).collect();
        let owner = join_by_locals(st, &mut parent);
        join_orphans(st, &parts, &mut parent);
        join_shared_vectors(st, &parts, &mut parent, &owner);
        let (p_diag, p_dd) = split_p(st)?;
        // Every local column must be seen by some block.
        if st.sparse.iter().any(|&c| owner[c].is_none()) {
            return None;
        }
        let mut list: Vec<Cluster> = Vec::new();
        let mut dense_rows = 0;
        let mut all_vectors: Vec<f64> = Vec::new();
        for blocks in members(&mut parent) {
            let (cluster, vectors) = Cluster::of(st, &parts, blocks, &p_diag, dense_rows)?;
            dense_rows += cluster.d();
            list.push(cluster);
            all_vectors.extend(vectors);
        }
        let v_hulls: Vec<std::ops::Range<usize>> = (0..dense_rows)
            .map(|g| hull(&all_vectors[g * nd..(g + 1) * nd]))
            .collect();
        let (v_order, v_support) = by_support(&v_hulls, nd);
        // V's rows in that order, column-major: filled by blocks of rows, so that each block's
        // rows stay in cache while every column takes their entries.
        let mut v_sorted = faer::Mat::<f64>::zeros(dense_rows, nd);
        for k0 in (0..dense_rows).step_by(16) {
            let k1 = (k0 + 16).min(dense_rows);
            for c in 0..nd {
                for k in k0..k1 {
                    v_sorted[(k, c)] = all_vectors[v_order[k] * nd + c];
                }
            }
        }
        // The rows of R and their segments (see [`GramSegment`]).
        let (gram, gram_work) = gram_segments(&mut list, &v_hulls, nd);
        let v_work: usize = v_support
            .segments
            .iter()
            .map(|(rows, cols)| rows.len() * cols.len())
            .sum();
        let mut p_dense = faer::Mat::<f64>::zeros(nd, nd);
        for (i, j, val) in p_dd {
            p_dense[(i, j)] += val;
            if i != j {
                p_dense[(j, i)] += val;
            }
        }
        let p_local = (0..st.n)
            .filter(|&c| p_diag[c] != 0.0)
            .map(|c| (c, p_diag[c]))
            .collect();
        let (mut f_at, mut y_at) = (Vec::with_capacity(list.len() + 1), Vec::new());
        let (mut f, mut y) = (0, 0);
        for cl in &list {
            f_at.push(f);
            y_at.push(y);
            f += (cl.q() + cl.d()).pow(2);
            y += cl.q();
        }
        f_at.push(f);
        y_at.push(y);
        let mut row_owner = vec![(u32::MAX, 0); st.m];
        for (c, cl) in list.iter().enumerate() {
            for (k, &r) in cl.rows.iter().enumerate() {
                row_owner[r] = (c as u32, k as u32);
            }
        }
        Some(Self {
            row_owner,
            list,
            v: all_vectors,
            v_sorted,
            v_order,
            v_support,
            gram,
            f_at,
            y_at,
            p_dense,
            p_local,
            dense_rows,
            split: Split {
                gram: gram_work.0 >= SPLIT_GRAM,
                rows: gram_work.1 >= SPLIT_ROWS,
                products: v_work >= SPLIT_PRODUCT,
            },
        })
    }
}

impl Clusters {
    /// Sets `G`'s entry at row `row` and local column `col` (one the row has: see
    /// `Structure::refresh`) to `value`.
    pub(super) fn set_local(&mut self, row: usize, col: usize, value: f64) {
        let (c, k) = self.row_owner[row];
        let cl = &mut self.list[c as usize];
        let l = cl
            .locals
            .binary_search(&col)
            .expect("a local column of the row's cluster");
        let p = cl.rows.len();
        cl.g_s[l * p + k as usize] = value;
    }
}
