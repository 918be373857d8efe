//! The analysis of `G`: its rows as CSR, the scaling blocks, which columns are dense (the
//! coefficients ξ every boundary sample sees) and which local, and for the general path the
//! pattern of the local block `M_SS` with its symbolic factorisation and the rows `R` of the
//! dense block `RᵀR`. Built once per problem and kept between solves of problems that differ
//! only in local values ([`Structure::refresh`], [`Structure::rewrite`]).

use faer::Side;
use faer::sparse::linalg::solvers::SymbolicLlt;
use faer::sparse::{SparseColMat, Triplet};

use super::clusters;
use super::cones::Block;
use crate::conic::{Cone, ConicProblem, EditableProblem};

/// Columns of G with more nonzeros than this are treated as dense.
pub(super) const DENSE_COLUMN: usize = 16;

/// The problem in the layout the iteration needs, and the normal matrix's fixed pattern.
pub(super) struct Structure {
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) blocks: Vec<Block>,
    /// Rows of G as flat CSR arrays (columns sorted), for the products with G and Gᵀ, and each entry's column
    /// position among its block's columns.
    pub(super) row_ptr: Vec<usize>,
    pub(super) col_idx: Vec<u32>,
    pub(super) vals: Vec<f64>,
    pub(super) local: Vec<u32>,
    /// Columns of each block (sorted, unique).
    pub(super) block_cols: Vec<Vec<usize>>,
    /// Dense columns D and sparse (local) columns S, and each column's position in its set.
    pub(super) dense: Vec<usize>,
    pub(super) sparse: Vec<usize>,
    pub(super) position: Vec<usize>,
    pub(super) is_dense: Vec<bool>,
    /// Per block, the (local i, local j, value index) pairs of `M_SS` (lower triangle).
    pub(super) block_pairs: Vec<Vec<(u32, u32, usize)>>,
    /// P's entries: (row, col, value) with row, col global.
    pub(super) p_entries: Vec<(usize, usize, f64)>,
    /// The pattern of `M_SS` (lower) and its symbolic factorisation.
    pub(super) pattern: Option<(SparseColMat<usize, f64>, SymbolicLlt<usize>)>,
    /// Value index of each diagonal entry of `M_SS`.
    pub(super) diagonal: Vec<usize>,
    /// The dense block `Σ_b G_{b,D}ᵀ W_b⁻² G_{b,D}` as few rows of `R` as the structure allows.
    pub(super) units: Vec<DenseUnit>,
    /// Rows of `R` (one per group, `|rows|` per cone unit).
    pub(super) unit_rows: usize,
    /// The sample clusters, when the problem has that structure.
    pub(super) clusters: Option<clusters::Clusters>,
    /// For each entry of the problem's `G` (in its order) its position in `vals`, when no two
    /// entries share a position ([`Structure::refresh`]).
    pub(super) origin: Option<Vec<u32>>,
    /// The entries of the problem's `G` as given (kept only with `origin`).
    pub(super) g_entries: Vec<(usize, usize, f64)>,
    /// The `local_elimination` it was built with.
    pub(super) local_elimination: bool,
    /// The [`EditableProblem`] lineage whose fixed part this structure is of, where it was last
    /// made for one whose editable entries all lie on local columns of its clusters
    /// ([`Structure::rewrite`]).
    pub(super) lineage: Option<u64>,
}

/// Rows of `R` with `RᵀR = Σ_b G_{b,D}ᵀ W_b⁻² G_{b,D}` (the dense block of the normal matrix).
#[derive(Debug, Clone)]
pub(super) enum DenseUnit {
    /// Orthant blocks whose dense parts are multiples `c_b v` of one vector `v` (in the Lψ LP
    /// the four rows of `|Re l - a_i|` and the bounds `ln σ <= Re l <= ln Σ` share `v`): their sum
    /// `Σ_b (c_b / d_b)² v vᵀ` is one row. `members` holds `(block, c_b)`; `vector` is `v` over D.
    Group {
        members: Vec<(usize, f64)>,
        vector: Vec<f64>,
    },
    /// A cone whose rows `rows` (offsets in the block) carry dense entries `vectors` (one
    /// D-vector per row, concatenated): with `B = W⁻¹[:, rows]` and `BᵀB = LLᵀ`, the rows
    /// `Lᵀ vectors` — two rather than three for the SOCs of H, whose first row is local.
    Cone {
        block: usize,
        rows: Vec<usize>,
        vectors: Vec<f64>,
    },
}

/// The scaling blocks of `cones`, in order.
pub(super) fn blocks_of(cones: &[Cone]) -> Result<Vec<Block>, String> {
    let mut blocks = Vec::new();
    let mut row = 0;
    for c in cones {
        match *c {
            Cone::Nonnegative(d) => blocks.extend((row..row + d).map(Block::Orthant)),
            Cone::SecondOrder(d) => blocks.push(Block::Soc { start: row, dim: d }),
            Cone::Exponential => blocks.push(Block::Exp { start: row }),
            _ => return Err("unsupported cone".into()),
        }
        row += c.dim();
    }
    Ok(blocks)
}

/// The rows of `G` as CSR: columns sorted within each row, duplicate entries summed.
struct Csr {
    row_ptr: Vec<usize>,
    col_idx: Vec<u32>,
    vals: Vec<f64>,
    /// For each entry of `G` (in its order) its position in `vals`, when no two entries share
    /// one.
    origin: Option<Vec<u32>>,
    /// Nonzeros of each column.
    col_nnz: Vec<usize>,
}

impl Csr {
    /// By a counting pass (the entries come in any order) that scatters them straight into the
    /// CSR arrays, then each row sorted by column where it is not (Lν's cones interleave their
    /// rows) and duplicates summed, compacting in place.
    fn of(g: &[(usize, usize, f64)], m: usize, n: usize) -> Self {
        let mut row_ptr = vec![0usize; m + 1];
        for e in g {
            row_ptr[e.0 + 1] += 1;
        }
        for i in 0..m {
            row_ptr[i + 1] += row_ptr[i];
        }
        let entries = g.len();
        let mut col_idx = vec![0u32; entries];
        let mut vals = vec![0.0f64; entries];
        // The entry (index into `g`) at each position.
        let mut entry_at = vec![0u32; entries];
        let mut origin = (entries < u32::MAX as usize).then(|| vec![0u32; entries]);
        {
            let mut slot = row_ptr.clone();
            for (k, &(i, j, v)) in g.iter().enumerate() {
                let p = slot[i];
                col_idx[p] = j as u32;
                vals[p] = v;
                entry_at[p] = k as u32;
                slot[i] += 1;
            }
        }
        let mut col_nnz = vec![0usize; n];
        let mut written = 0;
        let mut row_buffer: Vec<(u32, f64, u32)> = Vec::new();
        for i in 0..m {
            let (a, b) = (row_ptr[i], row_ptr[i + 1]);
            if !col_idx[a..b].is_sorted() {
                row_buffer.clear();
                row_buffer.extend((a..b).map(|e| (col_idx[e], vals[e], entry_at[e])));
                row_buffer.sort_unstable_by_key(|e| e.0);
                for (e, &(c, v, k)) in (a..b).zip(&row_buffer) {
                    (col_idx[e], vals[e], entry_at[e]) = (c, v, k);
                }
            }
            // Compaction: `written <= e`, so every entry is read before its place is reused.
            let row_start = written;
            for e in a..b {
                let (c, v, k) = (col_idx[e], vals[e], entry_at[e]);
                if written > row_start && col_idx[written - 1] == c {
                    vals[written - 1] += v;
                    origin = None;
                } else {
                    col_idx[written] = c;
                    vals[written] = v;
                    if let Some(o) = origin.as_mut() {
                        o[k as usize] = written as u32;
                    }
                    col_nnz[c as usize] += 1;
                    written += 1;
                }
            }
            row_ptr[i] = row_start;
        }
        row_ptr[m] = written;
        col_idx.truncate(written);
        vals.truncate(written);
        Self {
            row_ptr,
            col_idx,
            vals,
            origin,
            col_nnz,
        }
    }
}

impl Structure {
    /// Makes this structure (of an earlier problem) that of `problem`, if it can: the same
    /// sizes, cones, `P` and pattern of `G` (entry by entry, in the same order), and the same
    /// values on the dense columns. Values on local columns may differ where the problem has
    /// sample clusters (Lν's chords move only the coefficients of `t_i`); they are written into
    /// the rows and the clusters. `false` leaves the structure unusable for `problem`.
    pub(super) fn refresh(&mut self, problem: &ConicProblem) -> bool {
        self.lineage = None;
        let Some(origin) = &self.origin else {
            return false;
        };
        if problem.num_vars() != self.n
            || problem.h.len() != self.m
            || problem.g.entries.len() != self.g_entries.len()
            || problem.p.entries != self.p_entries
            || blocks_of(&problem.cones).ok().as_ref() != Some(&self.blocks)
        {
            return false;
        }
        // Entry by entry against the last problem's (one sequential pass).
        let mut changed = Vec::new();
        for (k, (new, old)) in problem.g.entries.iter().zip(&self.g_entries).enumerate() {
            if new.2.to_bits() != old.2.to_bits() || new.0 != old.0 || new.1 != old.1 {
                if new.0 != old.0 || new.1 != old.1 || self.is_dense[new.1] {
                    return false;
                }
                changed.push(k);
            }
        }
        if !changed.is_empty() {
            let Some(c) = self.clusters.as_mut() else {
                return false;
            };
            for k in changed {
                let (i, j, v) = problem.g.entries[k];
                self.vals[origin[k] as usize] = v;
                self.g_entries[k].2 = v;
                c.set_local(i, j, v);
            }
        }
        true
    }

    /// Makes this structure that of `problem`, which descends from the problem it was last made
    /// for ([`Self::adopt`]): only the editable entries are read, and those that changed are
    /// written into the rows and the clusters.
    pub(super) fn rewrite(&mut self, problem: &EditableProblem) {
        let (Some(origin), Some(c)) = (&self.origin, self.clusters.as_mut()) else {
            return;
        };
        let entries = &problem.problem().g.entries;
        for &k in problem.editable() {
            let (i, j, v) = entries[k];
            if v.to_bits() != self.g_entries[k].2.to_bits() {
                self.vals[origin[k] as usize] = v;
                self.g_entries[k].2 = v;
                c.set_local(i, j, v);
            }
        }
    }

    /// Marks this structure, just made for `problem`, as that of its lineage when
    /// [`Self::rewrite`] can follow its edits: every editable entry has a position of its own
    /// and lies on a local column, and there are clusters to write it into (or nothing to edit).
    pub(super) fn adopt(&mut self, problem: &EditableProblem) {
        let entries = &problem.problem().g.entries;
        let local = problem
            .editable()
            .iter()
            .all(|&k| k < entries.len() && !self.is_dense[entries[k].1]);
        let editable = problem.editable().is_empty() || self.clusters.is_some();
        self.lineage = (self.origin.is_some() && local && editable).then_some(problem.lineage());
    }

    /// The layout of `problem`; with `local_elimination`, by sample clusters where the problem
    /// has them.
    pub(super) fn new(problem: &ConicProblem, local_elimination: bool) -> Result<Self, String> {
        let (n, m) = (problem.num_vars(), problem.h.len());
        let blocks = blocks_of(&problem.cones)?;
        let row = blocks.last().map_or(0, |b| b.range().end);
        if row != m {
            return Err(format!("the cones cover {row} rows but G has {m}"));
        }
        let Csr {
            row_ptr,
            col_idx,
            vals,
            origin,
            col_nnz,
        } = Csr::of(&problem.g.entries, m, n);
        let row_cols = |r: usize| {
            col_idx[row_ptr[r]..row_ptr[r + 1]]
                .iter()
                .map(|&c| c as usize)
        };
        let is_dense: Vec<bool> = col_nnz.iter().map(|&c| c > DENSE_COLUMN).collect();
        let (mut dense, mut sparse, mut position) = (Vec::new(), Vec::new(), vec![0; n]);
        for j in 0..n {
            let set = if is_dense[j] { &mut dense } else { &mut sparse };
            position[j] = set.len();
            set.push(j);
        }
        let block_cols: Vec<Vec<usize>> = blocks
            .iter()
            .map(|b| match *b {
                // A row's columns are sorted and unique already.
                Block::Orthant(r) => row_cols(r).collect(),
                Block::Soc { .. } | Block::Exp { .. } => {
                    let mut cols: Vec<usize> = b.range().flat_map(row_cols).collect();
                    cols.sort_unstable();
                    cols.dedup();
                    cols
                }
            })
            .collect();
        let g_entries = if origin.is_some() {
            problem.g.entries.clone()
        } else {
            Vec::new()
        };
        let mut st = Self {
            n,
            m,
            blocks,
            block_cols,
            dense,
            sparse,
            position,
            is_dense,
            block_pairs: Vec::new(),
            row_ptr,
            col_idx,
            local: Vec::new(),
            vals,
            p_entries: problem.p.entries.clone(),
            pattern: None,
            diagonal: Vec::new(),
            units: Vec::new(),
            unit_rows: 0,
            clusters: None,
            g_entries,
            origin,
            local_elimination,
            lineage: None,
        };
        if local_elimination {
            // The sample clusters need none of the general path's pattern.
            if let Some(c) = clusters::Clusters::new(&st) {
                st.clusters = Some(c);
                return Ok(st);
            }
        }
        st.general_path()?;
        Ok(st)
    }

    /// The general path's pattern of `M_SS` with its symbolic factorisation, each entry's
    /// position among its block's columns, and the dense units.
    fn general_path(&mut self) -> Result<(), String> {
        let rows: Vec<Vec<(usize, f64)>> = (0..self.m)
            .map(|r| {
                (self.row_ptr[r]..self.row_ptr[r + 1])
                    .map(|e| (self.col_idx[e] as usize, self.vals[e]))
                    .collect()
            })
            .collect();
        (self.pattern, self.block_pairs, self.diagonal) = self.local_pattern()?;
        self.local = self.local_positions(&rows);
        (self.units, self.unit_rows) = dense_units(
            &self.blocks,
            &rows,
            &self.is_dense,
            &self.position,
            self.dense.len(),
        );
        Ok(())
    }

    /// The pattern of `M_SS` (lower, in S positions: P, the sparse pairs of every block, the
    /// diagonal) and its symbolic factorisation; per block its `(local i, local j, value index)`
    /// pairs; the value index of each diagonal entry.
    #[allow(clippy::type_complexity)]
    fn local_pattern(
        &self,
    ) -> Result<
        (
            Option<(SparseColMat<usize, f64>, SymbolicLlt<usize>)>,
            Vec<Vec<(u32, u32, usize)>>,
            Vec<usize>,
        ),
        String,
    > {
        let (is_dense, position) = (&self.is_dense, &self.position);
        let ns = self.sparse.len();
        let mut pairs: Vec<(usize, usize)> = (0..ns).map(|k| (k, k)).collect();
        for &(i, j, _) in &self.p_entries {
            if !is_dense[i] && !is_dense[j] {
                let (a, b) = (position[i], position[j]);
                pairs.push((a.max(b), a.min(b)));
            }
        }
        // The sparse columns of each block, as (local index, column): a block's pairs are
        // only among these (a block may see hundreds of dense columns).
        let block_sparse: Vec<Vec<(usize, usize)>> = self
            .block_cols
            .iter()
            .map(|cols| {
                cols.iter()
                    .enumerate()
                    .filter(|(_, c)| !is_dense[**c])
                    .map(|(a, &c)| (a, c))
                    .collect()
            })
            .collect();
        for sp in &block_sparse {
            for (k, &(_, ca)) in sp.iter().enumerate() {
                for &(_, cb) in &sp[..=k] {
                    let (pa, pb) = (position[ca], position[cb]);
                    pairs.push((pa.max(pb), pa.min(pb)));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        if ns == 0 {
            return Ok((None, vec![Vec::new(); self.blocks.len()], Vec::new()));
        }
        let triplets: Vec<Triplet<usize, usize, f64>> = pairs
            .iter()
            .map(|&(i, j)| Triplet::new(i, j, 0.0))
            .collect();
        let pattern = SparseColMat::<usize, f64>::try_new_from_triplets(ns, ns, &triplets)
            .map_err(|e| format!("normal matrix pattern: {e:?}"))?;
        let index = |i: usize, j: usize| -> usize {
            let (i, j) = (i.max(j), i.min(j));
            let sym = pattern.symbolic();
            let start = sym.col_ptr()[j];
            let col = &sym.row_idx()[start..sym.col_ptr()[j + 1]];
            start + col.binary_search(&i).expect("pair in the pattern")
        };
        let block_pairs = block_sparse
            .iter()
            .map(|sp| {
                let mut out = Vec::new();
                for (k, &(a, ca)) in sp.iter().enumerate() {
                    for &(b, cb) in &sp[..=k] {
                        out.push((a as u32, b as u32, index(position[ca], position[cb])));
                    }
                }
                out
            })
            .collect();
        let diagonal = (0..ns).map(|k| index(k, k)).collect();
        let symbolic = SymbolicLlt::try_new(pattern.symbolic(), Side::Lower)
            .map_err(|e| format!("symbolic factorisation: {e:?}"))?;
        Ok((Some((pattern, symbolic)), block_pairs, diagonal))
    }

    /// Each entry's column position among its block's columns, in CSR order.
    fn local_positions(&self, rows: &[Vec<(usize, f64)>]) -> Vec<u32> {
        let mut row_block = vec![0usize; self.m];
        for (b, block) in self.blocks.iter().enumerate() {
            for r in block.range() {
                row_block[r] = b;
            }
        }
        rows.iter()
            .enumerate()
            .flat_map(|(i, r)| {
                let cols = &self.block_cols[row_block[i]];
                r.iter()
                    .map(move |e| cols.binary_search(&e.0).expect("column of the block") as u32)
            })
            .collect()
    }

    pub(super) fn gx(&self, x: &[f64]) -> Vec<f64> {
        if let Some(c) = &self.clusters {
            return c.gx(self, x);
        }
        (0..self.m)
            .map(|i| {
                let r = self.row_ptr[i]..self.row_ptr[i + 1];
                self.col_idx[r.clone()]
                    .iter()
                    .zip(&self.vals[r])
                    .map(|(&j, v)| v * x[j as usize])
                    .sum()
            })
            .collect()
    }

    /// `P x` from P's upper-triangle entries (by the clusters' dense block where there are
    /// clusters).
    pub(super) fn p_times(&self, x: &[f64]) -> Vec<f64> {
        if let Some(c) = &self.clusters {
            return c.p_times(self, x);
        }
        let mut out = vec![0.0; x.len()];
        for &(i, j, v) in &self.p_entries {
            out[i] += v * x[j];
            if i != j {
                out[j] += v * x[i];
            }
        }
        out
    }

    pub(super) fn gtz(&self, z: &[f64]) -> Vec<f64> {
        if let Some(c) = &self.clusters {
            return c.gtz(self, z);
        }
        let mut out = vec![0.0; self.n];
        for (i, &zi) in z.iter().enumerate().take(self.m) {
            if zi == 0.0 {
                continue;
            }
            let r = self.row_ptr[i]..self.row_ptr[i + 1];
            for (&j, v) in self.col_idx[r.clone()].iter().zip(&self.vals[r]) {
                out[j as usize] += v * zi;
            }
        }
        out
    }
}

/// The [`DenseUnit`]s of the blocks: orthant rows grouped by their dense part up to a factor
/// (exactly equal after division by the first entry), cones with the rows that carry dense
/// entries.
pub(super) fn dense_units(
    blocks: &[Block],
    rows: &[Vec<(usize, f64)>],
    is_dense: &[bool],
    position: &[usize],
    nd: usize,
) -> (Vec<DenseUnit>, usize) {
    let mut units = Vec::new();
    let mut groups: std::collections::HashMap<Vec<(u32, u64)>, usize> =
        std::collections::HashMap::new();
    let dense_part = |r: usize| -> Vec<(usize, f64)> {
        rows[r]
            .iter()
            .filter(|e| is_dense[e.0] && e.1 != 0.0)
            .map(|e| (position[e.0], e.1))
            .collect()
    };
    let mut count = 0;
    for (b, block) in blocks.iter().enumerate() {
        match *block {
            Block::Orthant(r) => {
                let part = dense_part(r);
                let Some(&(_, c)) = part.first() else {
                    continue;
                };
                let key: Vec<(u32, u64)> = part
                    .iter()
                    .map(|&(p, v)| (p as u32, (v / c).to_bits()))
                    .collect();
                match groups.get(&key) {
                    Some(&u) => {
                        if let DenseUnit::Group { members, .. } = &mut units[u] {
                            members.push((b, c));
                        }
                    }
                    None => {
                        let mut vector = vec![0.0; nd];
                        for &(p, v) in &part {
                            vector[p] = v / c;
                        }
                        groups.insert(key, units.len());
                        units.push(DenseUnit::Group {
                            members: vec![(b, c)],
                            vector,
                        });
                        count += 1;
                    }
                }
            }
            Block::Soc { .. } | Block::Exp { .. } => {
                let (mut offsets, mut vectors) = (Vec::new(), Vec::new());
                for (k, r) in block.range().enumerate() {
                    let part = dense_part(r);
                    if part.is_empty() {
                        continue;
                    }
                    offsets.push(k);
                    let start = vectors.len();
                    vectors.resize(start + nd, 0.0);
                    for (p, v) in part {
                        vectors[start + p] = v;
                    }
                }
                if !offsets.is_empty() {
                    count += offsets.len();
                    units.push(DenseUnit::Cone {
                        block: b,
                        rows: offsets,
                        vectors,
                    });
                }
            }
        }
    }
    (units, count)
}
