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

use super::{Block, Scaling, Structure, dot};

/// The products of an iteration are split between two threads
/// ([`crate::parallel::join`]) where a half is worth a thread's wake-up: `RᵀR` with its rows
/// from this many multiply-adds (`Σ rows · columns² / 2` over R's segments, and
/// `rows · columns · columns'` for their cross blocks), the clusters' factors from this many
/// entries of R, the products with `V` and `Vᵀ` from this many entries of `V` touched.
/// Measured on Lν's chord problem (drag after drags, bench bend), before clusters sharing a
/// vector joined and split rows: at cage 150 (3358 clusters, `RᵀR` 3.0e8, R 1.6e6, V 1.5e6)
/// the split took an iteration from 28-32 to 19-21 ms. At cage 50 (1581 clusters, 1.7e7,
/// 2.8e5, 2.6e5) splitting everything cost more than it saved (median drag 54 -> 61 ms: the
/// products with V take 65 µs, short against the threads' wake-ups); `RᵀR` and R's rows alone
/// saved about 2 ms a drag.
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
/// core's cache between the two). Cage-150 Lν drags, IPM time per iteration (medians of 11):
/// 32 rows 19.8-20.3 ms, 64 18.2-19.2, 128 18.3-20, 256 19.9-20.1.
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

impl Clusters {
    /// The clusters of `st`, or `None` when the problem lacks the structure.
    pub(super) fn new(st: &Structure) -> Option<Self> {
        let nb = st.blocks.len();
        let nd = st.dense.len();
        // Blocks sharing a local column belong together.
        let mut parent: Vec<usize> = (0..nb).collect();
        let mut owner: Vec<Option<usize>> = vec![None; st.n];
        for (b, cols) in st.block_cols.iter().enumerate() {
            for &c in cols {
                if st.is_dense[c] {
                    continue;
                }
                match owner[c] {
                    Some(o) => {
                        let (x, y) = (find(&mut parent, o), find(&mut parent, b));
                        parent[x] = y;
                    }
                    None => owner[c] = Some(b),
                }
            }
        }
        // An orthant row without local columns joins a cluster that has a row with the same
        // dense part up to a factor (the bounds `ln σ <= Re l <= ln Σ` of the Lψ LP join the L1
        // rows of their sample): the cluster's Schur complement then covers it at no extra row.
        // Each row's dense part up to its first entry c₀: a fingerprint (FNV over positions and
        // normalised values) and c₀; `same` compares two rows exactly.
        let dense_entries = |r: usize| {
            (st.row_ptr[r]..st.row_ptr[r + 1])
                .filter(|&e| st.is_dense[st.col_idx[e] as usize] && st.vals[e] != 0.0)
        };
        let fingerprint: Vec<Option<(u64, f64)>> = (0..st.m)
            .map(|r| {
                let c0 = st.vals[dense_entries(r).next()?];
                let mut hash = 0xcbf2_9ce4_8422_2325u64;
                for e in dense_entries(r) {
                    for word in [st.col_idx[e] as u64, (st.vals[e] / c0).to_bits()] {
                        hash = (hash ^ word).wrapping_mul(0x0100_0000_01b3);
                    }
                }
                Some((hash, c0))
            })
            .collect();
        let same = |r1: usize, r2: usize| -> bool {
            let (Some((h1, c1)), Some((h2, c2))) = (fingerprint[r1], fingerprint[r2]) else {
                return false;
            };
            h1 == h2
                && dense_entries(r1).count() == dense_entries(r2).count()
                && dense_entries(r1).zip(dense_entries(r2)).all(|(e1, e2)| {
                    st.col_idx[e1] == st.col_idx[e2]
                        && (st.vals[e1] / c1).to_bits() == (st.vals[e2] / c2).to_bits()
                })
        };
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
        let mut hosts: std::collections::HashMap<u64, Vec<(usize, usize)>> =
            std::collections::HashMap::new();
        if !orphans.is_empty() {
            for (b, block) in st.blocks.iter().enumerate() {
                if has_locals(b) {
                    for r in block.range() {
                        if let Some((hash, _)) = fingerprint[r] {
                            hosts.entry(hash).or_default().push((b, r));
                        }
                    }
                }
            }
        }
        for &(b, r) in &orphans {
            let Some((hash, _)) = fingerprint[r] else {
                continue;
            };
            if let Some(&(host, _)) = hosts
                .get(&hash)
                .and_then(|list| list.iter().find(|&&(_, hr)| same(r, hr)))
            {
                let (x, y) = (find(&mut parent, b), find(&mut parent, host));
                parent[x] = y;
            }
        }
        // Clusters whose rows share a dense vector (up to a factor) join while the union stays
        // within the limits: the vector is then one row of R instead of one per cluster (Lν's
        // bound and chord rows of sample i see Re l_i, as do the L1 fit's rows of its u_i).
        let mut size = vec![(0usize, 0usize); nb];
        for (b, block) in st.blocks.iter().enumerate() {
            size[find(&mut parent, b)].0 += block.range().len();
        }
        for (c, o) in owner.iter().enumerate() {
            if let (Some(b), false) = (*o, st.is_dense[c]) {
                size[find(&mut parent, b)].1 += 1;
            }
        }
        let mut row_block = vec![0; st.m];
        for (b, block) in st.blocks.iter().enumerate() {
            row_block[block.range()].fill(b);
        }
        let mut seen: std::collections::HashMap<u64, Vec<usize>> = std::collections::HashMap::new();
        for (b, block) in st.blocks.iter().enumerate() {
            for r in block.range() {
                let Some((hash, _)) = fingerprint[r] else {
                    continue;
                };
                let list = seen.entry(hash).or_default();
                match list.iter().find(|&&hr| same(r, hr)) {
                    Some(&hr) => {
                        let (x, y) = (find(&mut parent, b), find(&mut parent, row_block[hr]));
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
        // P: dense-dense entries are kept, local ones must be diagonal.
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
        // Every local column must be seen by some block.
        if st.sparse.iter().any(|&c| owner[c].is_none()) {
            return None;
        }
        let mut index_of_root = vec![usize::MAX; nb];
        let mut list: Vec<Cluster> = Vec::new();
        let mut members: Vec<Vec<usize>> = Vec::new();
        for b in 0..nb {
            let root = find(&mut parent, b);
            if index_of_root[root] == usize::MAX {
                index_of_root[root] = members.len();
                members.push(Vec::new());
            }
            members[index_of_root[root]].push(b);
        }
        let mut dense_rows = 0;
        let mut all_vectors: Vec<f64> = Vec::new();
        for blocks in members {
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
                let Some((_, c0)) = fingerprint[r] else {
                    continue;
                };
                let g = match representatives.iter().position(|&rep| same(rep, r)) {
                    Some(g) => g,
                    None => {
                        let start = vectors.len();
                        vectors.resize(start + nd, 0.0);
                        for e in dense_entries(r) {
                            vectors[start + st.position[st.col_idx[e] as usize]] = st.vals[e] / c0;
                        }
                        representatives.push(r);
                        representatives.len() - 1
                    }
                };
                coef.push((k, g, c0));
            }
            // The vectors ordered by their hulls, so that a row of R₂₂ V, which combines
            // vectors t..d, touches as few columns as the cluster allows.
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
            list.push(Cluster {
                p_sqrt: locals.iter().map(|&c| p_diag[c].sqrt()).collect(),
                blocks,
                rows,
                locals,
                g_s,
                e,
                v0: dense_rows,
                cut: d,
            });
            dense_rows += d;
            all_vectors.extend(vectors);
        }
        let v_hulls: Vec<std::ops::Range<usize>> = (0..dense_rows)
            .map(|g| hull(&all_vectors[g * nd..(g + 1) * nd]))
            .collect();
        let (v_order, v_support) = by_support(&v_hulls, nd);
        // V's rows in that order, column-major: filled by blocks of rows, so that each block's
        // rows stay in cache while every column takes their entries (element by element, each
        // column read every row of V once; this step with V's hulls took 36 ms for a
        // cage-150 chord problem, and the analysis as a whole went with the CSR change of
        // `Structure::new` from 224-267 to 192-214 ms).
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

/// Part `part` (0 or 1) of `0..n` split in two halves.
fn halves(n: usize, part: usize) -> (usize, usize) {
    if part == 0 { (0, n / 2) } else { (n / 2, n) }
}

/// The Householder QR factor `R` (`cols × cols`, upper, row-major) of the `rows × cols`
/// column-major `a` (overwritten), written into `r` (zero on entry). Rows of `R` past `rows`
/// are zero.
fn householder_r(a: &mut [f64], rows: usize, cols: usize, r: &mut [f64]) {
    for j in 0..cols.min(rows) {
        let norm = a[j * rows + j..(j + 1) * rows]
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        if norm > 0.0 {
            let x0 = a[j * rows + j];
            let alpha = if x0 > 0.0 { -norm } else { norm };
            // v = x - α e₁, stored in place of the column below the diagonal.
            a[j * rows + j] -= alpha;
            let vv: f64 = a[j * rows + j..(j + 1) * rows].iter().map(|x| x * x).sum();
            if vv > 0.0 {
                for c in j + 1..cols {
                    let (left, right) = a.split_at_mut(c * rows);
                    let v = &left[j * rows + j..(j + 1) * rows];
                    let col = &mut right[j..rows];
                    let f = 2.0 * dot(v, col) / vv;
                    for (x, vi) in col.iter_mut().zip(v) {
                        *x -= f * vi;
                    }
                }
            }
            r[j * cols + j] = alpha;
        }
        for c in j + 1..cols {
            r[j * cols + c] = a[c * rows + j];
        }
    }
}

/// One cluster's factor in one iteration: `R` of its QR (`(q + d)²`, upper, row-major; where the
/// cluster has a cut, `T` in `R₂`'s place, see [`GramSegment`]), whose
/// first `q` rows are `[R₁₁ R₁₂]`.
struct ClusterFactor<'f> {
    r: &'f [f64],
    q: usize,
    d: usize,
}

impl ClusterFactor<'_> {
    fn r11(&self, i: usize, j: usize) -> f64 {
        self.r[i * (self.q + self.d) + j]
    }
    fn r12(&self, i: usize, g: usize) -> f64 {
        self.r[i * (self.q + self.d) + self.q + g]
    }
}

/// The factored normal matrix of one iteration.
pub(super) struct Factored<'a> {
    st: &'a Structure,
    clusters: &'a Clusters,
    /// The clusters' factors `R`, flat (see [`Clusters`]' `f_at`).
    factors: Vec<f64>,
    schur: super::DenseCholesky,
}

impl<'a> Factored<'a> {
    /// Factors `M = P + Gᵀ W⁻² G` for the scalings (the identity when `None`).
    pub(super) fn new(
        st: &'a Structure,
        clusters: &'a Clusters,
        scalings: Option<&[Scaling]>,
    ) -> Result<Self, String> {
        let nd = st.dense.len();
        // Per cluster, the QR factor of its scaled rows; the clusters in two halves, one per
        // thread (each factor has its own place in `factors`).
        let nc = clusters.list.len();
        let mut factors = vec![0.0; clusters.f_at[nc]];
        let half = nc / 2;
        let (first, second) = factors.split_at_mut(clusters.f_at[half]);
        let (r1, r2) = crate::parallel::join(
            clusters.split.rows,
            || clusters.factor_range(st, scalings, 0..half, first),
            || clusters.factor_range(st, scalings, half..nc, second),
        );
        r1?;
        r2?;
        // RᵀR by segments of R's rows, each added on the columns it touches (lower triangles),
        // the rows written [`GRAM_CHUNK`] at a time just before their product: the rows of each
        // segment in two halves, one per thread (the sum is the same whichever runs them).
        let factors_ref = &factors;
        let gram = |part: usize| {
            let mut m = faer::Mat::<f64>::zeros(nd, nd);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for seg in &clusters.gram {
                let (lo, hi) = halves(seg.rows.len(), part);
                let w = seg.cols.len();
                for start in (lo..hi).step_by(GRAM_CHUNK) {
                    let end = (start + GRAM_CHUNK).min(hi);
                    a.resize(w * (end - start), 0.0);
                    clusters.write_rows(factors_ref, &seg.rows[start..end], &seg.cols, &mut a);
                    let am = faer::MatRef::from_column_major_slice(&a, w, end - start);
                    super::add_lower_gram(
                        m.as_mut()
                            .submatrix_mut(seg.cols.start, seg.cols.start, w, w),
                        am,
                        am.transpose(),
                        1.0,
                    );
                    if let Some((cols2, rows2)) = &seg.cross {
                        let w2 = cols2.len();
                        b.resize(w2 * (end - start), 0.0);
                        clusters.write_rows(factors_ref, &rows2[start..end], cols2, &mut b);
                        let bm = faer::MatRef::from_column_major_slice(&b, w2, end - start);
                        faer::linalg::matmul::matmul(
                            m.as_mut().submatrix_mut(cols2.start, seg.cols.start, w2, w),
                            faer::Accum::Add,
                            bm,
                            am.transpose(),
                            1.0,
                            faer::Par::Seq,
                        );
                    }
                }
            }
            m
        };
        let (mut m, other) = crate::parallel::join(clusters.split.gram, || gram(0), || gram(1));
        for j in 0..nd {
            for i in j..nd {
                m[(i, j)] += other[(i, j)] + clusters.p_dense[(i, j)];
            }
            let dj = m[(j, j)];
            m[(j, j)] += dj.abs() * 1e-12 + 1e-14;
        }
        let schur = super::DenseCholesky::new(m)?;
        Ok(Self {
            st,
            clusters,
            factors,
            schur,
        })
    }

    /// Cluster `c`'s factor.
    fn factor(&self, c: usize) -> ClusterFactor<'_> {
        let cl = &self.clusters.list[c];
        let at = &self.clusters.f_at;
        ClusterFactor {
            r: &self.factors[at[c]..at[c + 1]],
            q: cl.q(),
            d: cl.d(),
        }
    }

    /// The reduced Newton system `M dx = e1 + Gᵀu` (`u = W⁻² e2`), with `G dx`: the products
    /// `Gᵀu`, `M⁻¹` and `G dx` share their passes over `V` (one `Vᵀ`, one `V`) where applied
    /// one after the other they take four.
    pub(super) fn reduced(&self, e1: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (st, cs) = (self.st, self.clusters);
        // Per cluster: b_S = e1_S + G_Sᵀu; the weights Eᵀu of its vectors, so that
        // b_D = e1_D + Vᵀ(Eᵀu).
        let (gtu_local, etu) = cs.gt_local(st, u);
        let mut b_s = vec![0.0; cs.y_at[cs.list.len()]];
        for (c, cl) in cs.list.iter().enumerate() {
            for (l, &col) in cl.locals.iter().enumerate() {
                b_s[cs.y_at[c] + l] = e1[col] + gtu_local[col];
            }
        }
        let b_d: Vec<f64> = st.dense.iter().map(|&c| e1[c]).collect();
        let (dx, vx) = self.solve_parts(b_s, b_d, Some(etu));
        let gdx = cs.g_from(st, &dx, &vx);
        (dx, gdx)
    }

    /// One solve of `M x = b` with the factors.
    pub(super) fn raw(&self, b: &[f64]) -> Vec<f64> {
        let (st, cs) = (self.st, self.clusters);
        let mut b_s = vec![0.0; cs.y_at[cs.list.len()]];
        for (c, cl) in cs.list.iter().enumerate() {
            for (l, &col) in cl.locals.iter().enumerate() {
                b_s[cs.y_at[c] + l] = b[col];
            }
        }
        let b_d: Vec<f64> = st.dense.iter().map(|&c| b[c]).collect();
        self.solve_parts(b_s, b_d, None).0
    }

    /// `M x = b` from `b`'s local parts (flat, by cluster) and dense part, with `Vᵀ extra` added
    /// to the dense part (`extra` one weight per distinct vector); `x` and `V x_D`.
    fn solve_parts(
        &self,
        mut y: Vec<f64>,
        b_d: Vec<f64>,
        extra: Option<Vec<f64>>,
    ) -> (Vec<f64>, Vec<f64>) {
        let (st, cs) = (self.st, self.clusters);
        let nd = st.dense.len();
        // y = R₁₁⁻ᵀ b_S per cluster; b_D - Vᵀ(R₁₂ᵀ y) (+ Vᵀ extra) for the Schur complement.
        let mut w = extra.unwrap_or_else(|| vec![0.0; cs.dense_rows]);
        for (c, cl) in cs.list.iter().enumerate() {
            let f = self.factor(c);
            let (q, d) = (f.q, f.d);
            let y = &mut y[cs.y_at[c]..cs.y_at[c] + q];
            for i in 0..q {
                let v = y[i] - (0..i).map(|k| f.r11(k, i) * y[k]).sum::<f64>();
                y[i] = v / f.r11(i, i);
            }
            for g in 0..d {
                w[cl.v0 + g] -= (0..q).map(|i| f.r12(i, g) * y[i]).sum::<f64>();
            }
        }
        let mut xd = b_d;
        for (x, vw) in xd.iter_mut().zip(cs.vt_times(&w, nd)) {
            *x += vw;
        }
        self.schur.solve_in_place(&mut xd);
        let vx = cs.v_times(&xd);
        let mut out = vec![0.0; st.n];
        for (k, &c) in st.dense.iter().enumerate() {
            out[c] = xd[k];
        }
        for (c, cl) in cs.list.iter().enumerate() {
            let f = self.factor(c);
            let (q, d) = (f.q, f.d);
            let y = &mut y[cs.y_at[c]..cs.y_at[c] + q];
            for (i, yi) in y.iter_mut().enumerate() {
                *yi -= (0..d).map(|g| f.r12(i, g) * vx[cl.v0 + g]).sum::<f64>();
            }
            // x_S = R₁₁⁻¹ y (back substitution).
            for i in (0..q).rev() {
                let v = y[i] - (i + 1..q).map(|k| f.r11(i, k) * y[k]).sum::<f64>();
                y[i] = v / f.r11(i, i);
            }
            for (i, &col) in cl.locals.iter().enumerate() {
                out[col] = y[i];
            }
        }
        (out, vx)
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

    /// Every cluster's local coefficients `G_S`, concatenated.
    #[cfg(test)]
    pub(super) fn local_coefficients(&self) -> Vec<f64> {
        self.list
            .iter()
            .flat_map(|cl| cl.g_s.iter().copied())
            .collect()
    }

    /// Splits every product between two threads, or none.
    #[cfg(test)]
    pub(super) fn set_split(&mut self, on: bool) {
        self.split = Split {
            gram: on,
            rows: on,
            products: on,
        };
    }

    /// Number of clusters.
    #[cfg(test)]
    pub(super) fn len(&self) -> usize {
        self.list.len()
    }

    /// Each cluster's cut (its vector count where it has none).
    #[cfg(test)]
    pub(super) fn cuts(&self) -> Vec<usize> {
        self.list.iter().map(|cl| cl.cut).collect()
    }

    /// Rows of `R`.
    #[cfg(test)]
    pub(super) fn dense_rows(&self) -> usize {
        self.dense_rows
    }

    /// The QR factors of the clusters `range` for the scalings, into `out` (their part of
    /// `Factored::factors`, from `f_at[range.start]`).
    fn factor_range(
        &self,
        st: &Structure,
        scalings: Option<&[Scaling]>,
        range: std::ops::Range<usize>,
        out: &mut [f64],
    ) -> Result<(), String> {
        let base = self.f_at[range.start];
        let (mut a, mut t) = (Vec::new(), Vec::new());
        for ci in range {
            let cl = &self.list[ci];
            let (p, q, d) = (cl.p(), cl.q(), cl.d());
            let rows = p + q;
            let cols = q + d;
            // [W⁻¹G_S  W⁻¹E; diag √P  0], column-major.
            a.clear();
            a.resize(rows * cols, 0.0);
            for c in 0..q {
                a[c * rows..c * rows + p].copy_from_slice(&cl.g_s[c * p..(c + 1) * p]);
                a[c * rows + p + c] = cl.p_sqrt[c];
            }
            for g in 0..d {
                a[(q + g) * rows..(q + g) * rows + p].copy_from_slice(&cl.e[g * p..(g + 1) * p]);
            }
            if let Some(sc) = scalings {
                for c in 0..cols {
                    let mut off = c * rows;
                    for &b in &cl.blocks {
                        let len = st.blocks[b].range().len();
                        sc[b].apply(&mut a[off..off + len], true);
                        off += len;
                    }
                }
            }
            let r = &mut out[self.f_at[ci] - base..self.f_at[ci + 1] - base];
            householder_r(&mut a, rows, cols, r);
            if (0..q).any(|i| r[i * cols + i].abs() <= 1e-150) {
                return Err("a local variable is not determined".into());
            }
            if cl.cut < d {
                // [R₁₂; R₂] (R₂₂'s columns of the second group) to its triangular factor T, in
                // R₂'s place (see GramSegment).
                let (k, d2) = (cl.cut, d - cl.cut);
                a.clear();
                a.extend(
                    (0..d2)
                        .flat_map(|j| (0..d).map(move |i| (i, j)))
                        .map(|(i, j)| r[(q + i) * cols + q + k + j]),
                );
                t.clear();
                t.resize(d2 * d2, 0.0);
                householder_r(&mut a, d, d2, &mut t);
                for i in 0..d2 {
                    for j in 0..d2 {
                        r[(q + k + i) * cols + q + k + j] = t[i * d2 + j];
                    }
                }
            }
        }
        Ok(())
    }

    /// The rows `rows` of `R` on the columns `cols` from the clusters' factors, into `out`
    /// (row after row, `cols.len()` entries each).
    fn write_rows(
        &self,
        factors: &[f64],
        rows: &[RowRef],
        cols: &std::ops::Range<usize>,
        out: &mut [f64],
    ) {
        let nd = self.v.len() / self.dense_rows.max(1);
        for (row, out) in rows.iter().zip(out.chunks_exact_mut(cols.len())) {
            let cl = &self.list[row.cluster as usize];
            let (q, d) = (cl.q(), cl.d());
            let r = &factors[self.f_at[row.cluster as usize]..];
            let t = row.t as usize;
            let mut written = false;
            for g in row.g0 as usize..row.g1 as usize {
                let f = r[(q + t) * (q + d) + q + g];
                if f == 0.0 {
                    continue;
                }
                let v = &self.v[(cl.v0 + g) * nd..(cl.v0 + g + 1) * nd][cols.clone()];
                if written {
                    for (x, vi) in out.iter_mut().zip(v) {
                        *x += f * vi;
                    }
                } else {
                    for (x, vi) in out.iter_mut().zip(v) {
                        *x = f * vi;
                    }
                    written = true;
                }
            }
            if !written {
                out.fill(0.0);
            }
        }
    }

    /// Segments of equal support among the rows of `V`, and the [`GramSegment`]s of `R`.
    #[cfg(test)]
    pub(super) fn segments(&self) -> (usize, usize) {
        (self.v_support.segments.len(), self.gram.len())
    }

    /// The block of the sorted `V` that a segment touches.
    fn v_segment(
        &self,
        rows: &std::ops::Range<usize>,
        cols: &std::ops::Range<usize>,
    ) -> faer::MatRef<'_, f64> {
        self.v_sorted
            .as_ref()
            .submatrix(rows.start, cols.start, rows.len(), cols.len())
    }

    /// `V x_D` (one value per distinct vector), by segments of equal support, each segment's
    /// rows in two halves (one per thread).
    fn v_times(&self, xd: &[f64]) -> Vec<f64> {
        let mut sorted = vec![0.0; self.dense_rows];
        let mut rest = sorted.as_mut_slice();
        let mut parts: [Vec<(usize, &mut [f64])>; 2] = [Vec::new(), Vec::new()];
        for (s, (rows, _)) in self.v_support.segments.iter().enumerate() {
            let (segment, tail) = std::mem::take(&mut rest).split_at_mut(rows.len());
            rest = tail;
            let (a, b) = segment.split_at_mut(rows.len() / 2);
            parts[0].push((s, a));
            parts[1].push((s, b));
        }
        let [p0, p1] = parts;
        let product = |part: usize, outs: Vec<(usize, &mut [f64])>| {
            for (s, out) in outs {
                let (rows, cols) = &self.v_support.segments[s];
                let (lo, hi) = halves(rows.len(), part);
                if lo == hi || cols.is_empty() {
                    out.fill(0.0);
                    continue;
                }
                let block = self.v_segment(&(rows.start + lo..rows.start + hi), cols);
                faer::linalg::matmul::matmul(
                    column_mut(out),
                    faer::Accum::Replace,
                    block,
                    column(&xd[cols.clone()]),
                    1.0,
                    faer::Par::Seq,
                );
            }
        };
        crate::parallel::join(self.split.products, || product(0, p0), || product(1, p1));
        let mut out = vec![0.0; self.dense_rows];
        for (k, &g) in self.v_order.iter().enumerate() {
            out[g] = sorted[k];
        }
        out
    }

    /// `Vᵀ w` (`nd` values), by segments of equal support, each segment's rows in two halves
    /// (one per thread, their sums added).
    fn vt_times(&self, w: &[f64], nd: usize) -> Vec<f64> {
        let sorted: Vec<f64> = self.v_order.iter().map(|&g| w[g]).collect();
        let product = |part: usize| {
            let mut out = vec![0.0; nd];
            for (rows, cols) in &self.v_support.segments {
                let (lo, hi) = halves(rows.len(), part);
                if lo == hi || cols.is_empty() {
                    continue;
                }
                let rows = rows.start + lo..rows.start + hi;
                faer::linalg::matmul::matmul(
                    column_mut(&mut out[cols.clone()]),
                    faer::Accum::Add,
                    self.v_segment(&rows, cols).transpose(),
                    column(&sorted[rows.clone()]),
                    1.0,
                    faer::Par::Seq,
                );
            }
            out
        };
        let (mut out, other) =
            crate::parallel::join(self.split.products, || product(0), || product(1));
        for (o, v) in out.iter_mut().zip(other) {
            *o += v;
        }
        out
    }

    /// `P x`: one dense product on the dense columns and the local diagonal.
    pub(super) fn p_times(&self, st: &Structure, x: &[f64]) -> Vec<f64> {
        let nd = st.dense.len();
        let xd: Vec<f64> = st.dense.iter().map(|&c| x[c]).collect();
        let mut yd = vec![0.0; nd];
        if nd > 0 {
            faer::linalg::matmul::matmul(
                faer::MatMut::from_column_major_slice_mut(&mut yd, nd, 1),
                faer::Accum::Replace,
                self.p_dense.as_ref(),
                faer::MatRef::from_column_major_slice(&xd, nd, 1),
                1.0,
                faer::Par::Seq,
            );
        }
        let mut out = vec![0.0; x.len()];
        for (k, &c) in st.dense.iter().enumerate() {
            out[c] = yd[k];
        }
        for &(c, v) in &self.p_local {
            out[c] += v * x[c];
        }
        out
    }

    /// `G x`, the dense columns through `V x_D` (one product) and `E`.
    pub(super) fn gx(&self, st: &Structure, x: &[f64]) -> Vec<f64> {
        let xd: Vec<f64> = st.dense.iter().map(|&c| x[c]).collect();
        self.g_from(st, x, &self.v_times(&xd))
    }

    /// `G x` from `x`'s local values and `vx = V x_D`.
    fn g_from(&self, st: &Structure, x: &[f64], vx: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; st.m];
        for cl in &self.list {
            let (p, q, d) = (cl.p(), cl.q(), cl.d());
            for (k, &r) in cl.rows.iter().enumerate() {
                out[r] = (0..q)
                    .map(|l| cl.g_s[l * p + k] * x[cl.locals[l]])
                    .sum::<f64>()
                    + (0..d).map(|g| cl.e[g * p + k] * vx[cl.v0 + g]).sum::<f64>();
            }
        }
        out
    }

    /// `Gᵀ z`, the dense columns through `Vᵀ (Eᵀ z)` (one product).
    pub(super) fn gtz(&self, st: &Structure, z: &[f64]) -> Vec<f64> {
        let (mut out, w) = self.gt_local(st, z);
        for (k, vw) in self.vt_times(&w, st.dense.len()).into_iter().enumerate() {
            out[st.dense[k]] += vw;
        }
        out
    }

    /// `Gᵀ z` on the local columns (zero on the dense ones), and the weights `Eᵀ z` of the
    /// distinct vectors (`Vᵀ` of them is `Gᵀ z` on the dense columns).
    fn gt_local(&self, st: &Structure, z: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut out = vec![0.0; st.n];
        let mut w = vec![0.0; self.dense_rows];
        for cl in &self.list {
            let (p, q, d) = (cl.p(), cl.q(), cl.d());
            for l in 0..q {
                out[cl.locals[l]] += cl
                    .rows
                    .iter()
                    .enumerate()
                    .map(|(k, &r)| cl.g_s[l * p + k] * z[r])
                    .sum::<f64>();
            }
            for g in 0..d {
                w[cl.v0 + g] = cl
                    .rows
                    .iter()
                    .enumerate()
                    .map(|(k, &r)| cl.e[g * p + k] * z[r])
                    .sum();
            }
        }
        (out, w)
    }
}

/// A slice as a one-column faer matrix.
fn column(v: &[f64]) -> faer::MatRef<'_, f64> {
    faer::MatRef::from_column_major_slice(v, v.len(), 1)
}

fn column_mut(v: &mut [f64]) -> faer::MatMut<'_, f64> {
    let n = v.len();
    faer::MatMut::from_column_major_slice_mut(v, n, 1)
}
