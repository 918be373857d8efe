//! Cauchy coordinates of a cage (Weber et al. 2009; Eqs. (11)-(12) of the paper).
//!
//! For cage vertices `z_1..z_n` (indices cyclic) and a point `z` not on the cage, with
//! `B_j = z_j - z` and `A_j = z_j - z_{j-1}`:
//!
//! - `C_j(z)   = 1/(2πi) [ (B_{j+1}/A_{j+1}) log(B_{j+1}/B_j) - (B_{j-1}/A_j) log(B_j/B_{j-1}) ]`
//! - `C'_j(z)  = 1/(2πi) [ log(B_j/B_{j-1}) / A_j - log(B_{j+1}/B_j) / A_{j+1} ]`
//! - `C''_j(z) = 1/(2πi) [ 1/(B_{j-1} B_j) - 1/(B_j B_{j+1}) ]`
//!
//! `log` is the principal logarithm of the ratio (the angle an edge subtends from `z` is in
//! `(-π, π)`), never a difference of logarithms. Inside the cage `Σ_j C_j = 1` and
//! `Σ_j C_j z_j = z`; outside, the Cauchy integral of a polynomial vanishes and so does `Σ_j C_j`.
//! A holomorphic function in this basis is `Φ(z) = Σ_j C_j(z) φ_j` (Eq. (11)) with derivatives
//! `Φ'(z) = Σ_j C'_j(z) φ_j` (Eq. (12)) and `Φ''(z) = Σ_j C''_j(z) φ_j`.

use std::f64::consts::PI;

use nalgebra::DMatrix;
use num_complex::Complex64;

/// Which function of the basis to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// `C_j`
    Value,
    /// `C'_j`
    First,
    /// `C''_j`
    Second,
}

/// `1 / (2πi)`.
const INV_2PI_I: Complex64 = Complex64::new(0.0, -1.0 / (2.0 * PI));

/// Writes `C_j(z)`, `C'_j(z)` or `C''_j(z)` for all `j` into `out` (length n).
///
/// `z` must not lie on the cage; there the coordinates are singular and the result is not finite.
pub fn row(cage: &[Complex64], z: Complex64, order: Order, out: &mut [Complex64]) {
    let n = cage.len();
    debug_assert_eq!(out.len(), n);
    let b = |j: usize| cage[j % n] - z;
    let a = |j: usize| cage[j % n] - cage[(j + n - 1) % n];
    match order {
        Order::Value | Order::First => {
            // log_j = log(B_j / B_{j-1}), the edge from z_{j-1} to z_j seen from z.
            let mut log_prev = (b(0) / b(n - 1)).ln();
            for (j, o) in out.iter_mut().enumerate() {
                let log_next = (b(j + 1) / b(j)).ln();
                *o = INV_2PI_I
                    * match order {
                        Order::Value => {
                            b(j + 1) / a(j + 1) * log_next - b(j + n - 1) / a(j) * log_prev
                        }
                        _ => log_prev / a(j) - log_next / a(j + 1),
                    };
                log_prev = log_next;
            }
        }
        Order::Second => {
            for (j, o) in out.iter_mut().enumerate() {
                let bj = b(j);
                *o = INV_2PI_I * (1.0 / (b(j + n - 1) * bj) - 1.0 / (bj * b(j + 1)));
            }
        }
    }
}

/// `M c`: a function `Σ_j c_j C_j^{(k)}` at the points of a [`matrix`] `M`, by faer's
/// vectorised complex product (nalgebra's generic one is several times slower).
pub fn apply(m: &DMatrix<Complex64>, coefficients: &[Complex64]) -> Vec<Complex64> {
    product(m, coefficients, false)
}

/// `Mᴴ v`, the adjoint product, without forming `Mᴴ`.
pub fn apply_adjoint(m: &DMatrix<Complex64>, v: &[Complex64]) -> Vec<Complex64> {
    product(m, v, true)
}

/// Products with at least this many entries are split by rows between two threads
/// ([`crate::parallel`]): the per-drag evaluations (tree-quadrature nodes, interior samples,
/// mesh vertices: 10⁴-2·10⁴ rows) are memory-bound passes over matrices of 8-50 MB.
const SPLIT_ENTRIES: usize = 200_000;

fn product(m: &DMatrix<Complex64>, v: &[Complex64], adjoint: bool) -> Vec<Complex64> {
    let (rows, cols) = m.shape();
    let a = faer::MatRef::from_column_major_slice(m.as_slice(), rows, cols);
    assert_eq!(
        v.len(),
        if adjoint { rows } else { cols },
        "one value per column"
    );
    let zero = Complex64::new(0.0, 0.0);
    let one = Complex64::new(1.0, 0.0);
    fn rhs(v: &[Complex64]) -> faer::MatRef<'_, Complex64> {
        faer::MatRef::from_column_major_slice(v, v.len(), 1)
    }
    // The rows `range` of `M v`, or that block's part of `Mᴴ v`.
    let part = |range: std::ops::Range<usize>| {
        let block = a.subrows(range.start, range.len());
        let (acc, par) = (faer::Accum::Replace, faer::Par::Seq);
        if adjoint {
            let mut out = vec![zero; cols];
            let dst = faer::MatMut::from_column_major_slice_mut(&mut out, cols, 1);
            faer::linalg::matmul::matmul(dst, acc, block.adjoint(), rhs(&v[range]), one, par);
            out
        } else {
            let mut out = vec![zero; range.len()];
            let dst = faer::MatMut::from_column_major_slice_mut(&mut out, range.len(), 1);
            faer::linalg::matmul::matmul(dst, acc, block, rhs(v), one, par);
            out
        }
    };
    if rows * cols < SPLIT_ENTRIES {
        return part(0..rows);
    }
    let mid = rows / 2;
    let (mut first, second) = crate::parallel::install(|| {
        crate::parallel::join(true, || part(0..mid), || part(mid..rows))
    });
    if adjoint {
        for (a, b) in first.iter_mut().zip(second) {
            *a += b;
        }
    } else {
        first.extend(second);
    }
    first
}

/// The dense |points| × n matrix of `C_j`, `C'_j` or `C''_j` at each point (complex).
pub fn matrix(cage: &[Complex64], points: &[Complex64], order: Order) -> DMatrix<Complex64> {
    match order {
        Order::Value => return build(cage, points, true, false).0.expect("asked for"),
        Order::First => return build(cage, points, false, true).1.expect("asked for"),
        Order::Second => {}
    }
    let n = cage.len();
    let mut m = DMatrix::zeros(points.len(), n);
    let mut buf = vec![Complex64::new(0.0, 0.0); n];
    for (i, &z) in points.iter().enumerate() {
        row(cage, z, order, &mut buf);
        for j in 0..n {
            m[(i, j)] = buf[j];
        }
    }
    m
}

/// Coefficients (highest first) of `P(s)` with `atan(u) ≈ u + u³ P(u²)` on
/// `|u| <= tan(π/8)`: the Chebyshev fit of degree 10, absolute error under 3e-18.
const ATAN_POLY: [f64; 11] = [
    -0.019_176_887_119_062_26,
    0.039_231_658_295_587_19,
    -0.050_854_497_379_402_6,
    0.058_581_489_128_022_1,
    -0.066_645_114_473_819_48,
    0.076_921_831_908_260_87,
    -0.090_909_045_781_239_03,
    0.111_111_110_152_563_61,
    -0.142_857_142_846_665_42,
    0.199_999_999_999_955_2,
    -0.333_333_333_333_333_3,
];

/// `atan2(y, x)` for finite `(y, x) ≠ (0, 0)`, to a few units in the last place of π, without
/// branches (so that the per-edge loop vectorises): the angle an edge subtends, once per edge
/// and point, is most of the cost of the Cauchy coordinates. With `num/den = min/max(|x|, |y|)`,
/// folded to `|u| <= tan(π/8)` by `atan t = π/4 + atan((t - 1)/(t + 1))` in one division
/// `u = (num - f·den)/(den + f·num)`, `f ∈ {0, 1}`, then the octant's symmetries.
#[inline(always)]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, SQRT_2};
    let (ax, ay) = (x.abs(), y.abs());
    let steep = ay > ax;
    let (num, den) = if steep { (ax, ay) } else { (ay, ax) };
    let f = if num > (SQRT_2 - 1.0) * den { 1.0 } else { 0.0 };
    let u = (num - f * den) / (den + f * num);
    let s = u * u;
    let p = ATAN_POLY.iter().fold(0.0f64, |acc, c| acc * s + c);
    let a = u * s * p + u + f * FRAC_PI_4;
    let a = if steep { FRAC_PI_2 - a } else { a };
    let a = if x < 0.0 { PI - a } else { a };
    a.copysign(y)
}

/// Coefficients (highest first) of `Q(s²) = Σ_k s^{2k}/(2k + 1)`, `k <= 9`, with
/// `ln m = 2 atanh s = 2 s Q(s²)` for `s = (m - 1)/(m + 1)`: on `|s| <= 3 - 2√2` the series'
/// remainder is under 3e-17 of `Q`.
const ATANH_SERIES: [f64; 10] = [
    1.0 / 19.0,
    1.0 / 17.0,
    1.0 / 15.0,
    1.0 / 13.0,
    1.0 / 11.0,
    1.0 / 9.0,
    1.0 / 7.0,
    1.0 / 5.0,
    1.0 / 3.0,
    1.0,
];

/// `ln 2` in two parts, the first with trailing zero bits so that `e · LN_2_HI` is exact for
/// any exponent `e` of an `f64`.
const LN_2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN_2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// `ln x` for a normal, finite `x > 0` (anything else gives a meaningless value), to about an
/// ulp and without branches, so that the per-vertex loop vectorises: `x = 2^e m` with
/// `m ∈ [√½, √2)`, `ln x = e ln 2 + 2 s Q(s²)` ([`ATANH_SERIES`]). The exponent becomes a float
/// by the `2^52` bias trick, which needs no integer conversion.
#[inline(always)]
fn ln_normal(x: f64) -> f64 {
    use std::f64::consts::SQRT_2;
    const MANTISSA: u64 = (1 << 52) - 1;
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let bits = x.to_bits();
    let m = f64::from_bits((bits & MANTISSA) | 1.0f64.to_bits());
    let e = f64::from_bits((bits >> 52) | TWO_52.to_bits()) - (TWO_52 + 1023.0);
    let big = m > SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let e = if big { e + 1.0 } else { e };
    let s = (m - 1.0) / (m + 1.0);
    let q = ATANH_SERIES.iter().fold(0.0f64, |acc, c| acc * (s * s) + c);
    e * LN_2_HI + (e * LN_2_LO + 2.0 * s * q)
}

/// The squared distances whose logarithm [`ln_normal`] takes.
const NORMAL: std::ops::RangeInclusive<f64> = f64::MIN_POSITIVE..=f64::MAX;

/// Sets with at least this many matrix entries are split by points between two threads.
const SPLIT_BUILD: usize = 20_000;

/// The per-point quantities of the one-pass evaluation, as separate real and imaginary parts
/// (so that the loops over vertices and edges vectorise), in buffers padded cyclically by one
/// entry at each end (`b[k] = B_{k-1}`, `b[0] = B_{n-1}`, `b[n+1] = B_0`) so that the loops need
/// no modular indices: `b` and `la[k] = L_{k-1}/A_{k-1}`, with `L_e = log(B_e/B_{e-1})` from
/// one `ln|B_j|` per vertex and one `atan2` per edge (the angle the edge subtends, in `(-π, π)`,
/// as the principal logarithm of the ratio gives it).
struct EdgeLogs {
    cage_re: Vec<f64>,
    cage_im: Vec<f64>,
    /// `1/A_e`, `A_e = z_e - z_{e-1}`.
    inv_a_re: Vec<f64>,
    inv_a_im: Vec<f64>,
    b_re: Vec<f64>,
    b_im: Vec<f64>,
    ln_abs: Vec<f64>,
    la_re: Vec<f64>,
    la_im: Vec<f64>,
}

impl EdgeLogs {
    fn new(cage: &[Complex64]) -> Self {
        let n = cage.len();
        let inv_a: Vec<Complex64> = (0..n)
            .map(|e| 1.0 / (cage[e] - cage[(e + n - 1) % n]))
            .collect();
        Self {
            cage_re: cage.iter().map(|c| c.re).collect(),
            cage_im: cage.iter().map(|c| c.im).collect(),
            inv_a_re: inv_a.iter().map(|c| c.re).collect(),
            inv_a_im: inv_a.iter().map(|c| c.im).collect(),
            b_re: vec![0.0; n + 2],
            b_im: vec![0.0; n + 2],
            ln_abs: vec![0.0; n + 1],
            la_re: vec![0.0; n + 2],
            la_im: vec![0.0; n + 2],
        }
    }

    /// `B`, `ln|B|` and `L/A` seen from `z` (inlined into the loops over points, which
    /// [`vectorised`] compiles for AVX2 where the processor has it).
    #[inline(always)]
    fn at(&mut self, z: Complex64) {
        let n = self.cage_re.len();
        let (cage_re, cage_im) = (&self.cage_re[..n], &self.cage_im[..n]);
        let (b_re, b_im) = (&mut self.b_re[1..n + 1], &mut self.b_im[1..n + 1]);
        let ln_abs = &mut self.ln_abs[1..n + 1];
        let mut abnormal = false;
        for k in 0..n {
            let (re, im) = (cage_re[k] - z.re, cage_im[k] - z.im);
            let q = re * re + im * im;
            abnormal |= !NORMAL.contains(&q);
            (b_re[k], b_im[k], ln_abs[k]) = (re, im, 0.5 * ln_normal(q));
        }
        if abnormal {
            // A point so near a vertex, or so far, that |B|² is subnormal, zero or infinite.
            for k in 0..n {
                let q = b_re[k] * b_re[k] + b_im[k] * b_im[k];
                if !NORMAL.contains(&q) {
                    ln_abs[k] = 0.5 * q.ln();
                }
            }
        }
        (self.b_re[0], self.b_re[n + 1]) = (self.b_re[n], self.b_re[1]);
        (self.b_im[0], self.b_im[n + 1]) = (self.b_im[n], self.b_im[1]);
        self.ln_abs[0] = self.ln_abs[n];
        let (p_re, p_im) = (&self.b_re[..n], &self.b_im[..n]);
        let (c_re, c_im) = (&self.b_re[1..n + 1], &self.b_im[1..n + 1]);
        let (l_prev, l_next) = (&self.ln_abs[..n], &self.ln_abs[1..n + 1]);
        let (ia_re, ia_im) = (&self.inv_a_re[..n], &self.inv_a_im[..n]);
        let (la_re, la_im) = (&mut self.la_re[1..n + 1], &mut self.la_im[1..n + 1]);
        for e in 0..n {
            let angle = atan2(
                c_im[e] * p_re[e] - c_re[e] * p_im[e],
                c_re[e] * p_re[e] + c_im[e] * p_im[e],
            );
            let l = l_next[e] - l_prev[e];
            // (l + i angle) / A_e.
            la_re[e] = l * ia_re[e] - angle * ia_im[e];
            la_im[e] = l * ia_im[e] + angle * ia_re[e];
        }
        (self.la_re[0], self.la_re[n + 1]) = (self.la_re[n], self.la_re[1]);
        (self.la_im[0], self.la_im[n + 1]) = (self.la_im[n], self.la_im[1]);
    }

    fn b(&self, k: usize) -> Complex64 {
        Complex64::new(self.b_re[k], self.b_im[k])
    }

    fn la(&self, k: usize) -> Complex64 {
        Complex64::new(self.la_re[k], self.la_im[k])
    }

    /// `C_j = 1/(2πi) [B_{j+1} L_{j+1}/A_{j+1} - B_{j-1} L_j/A_j]` for all j.
    fn values(&self, row: &mut [Complex64]) {
        for (j, o) in row.iter_mut().enumerate() {
            *o = INV_2PI_I * (self.b(j + 2) * self.la(j + 2) - self.b(j) * self.la(j + 1));
        }
    }

    /// `C'_j = 1/(2πi) [L_j/A_j - L_{j+1}/A_{j+1}]` for all j.
    fn firsts(&self, row: &mut [Complex64]) {
        for (j, o) in row.iter_mut().enumerate() {
            *o = INV_2PI_I * (self.la(j + 1) - self.la(j + 2));
        }
    }

    /// `Σ_j C_j c_j = 1/(2πi) Σ_e (L_e/A_e)(c_{e-1} B_e - c_e B_{e-1})`.
    #[inline(always)]
    fn value_sum(&self, c: &SumCoefficients) -> Complex64 {
        let n = c.re.len();
        let (la_re, la_im) = (&self.la_re[1..n + 1], &self.la_im[1..n + 1]);
        let (prev_re, prev_im) = (&self.b_re[..n], &self.b_im[..n]);
        let (next_re, next_im) = (&self.b_re[1..n + 1], &self.b_im[1..n + 1]);
        let (c_re, c_im) = (&c.re[..n], &c.im[..n]);
        let (cp_re, cp_im) = (&c.prev_re[..n], &c.prev_im[..n]);
        let (mut re, mut im) = ([0.0f64; LANES], [0.0f64; LANES]);
        for e in 0..n {
            // w = c_{e-1} B_e - c_e B_{e-1}, then (L_e/A_e) w.
            let w_re = cp_re[e] * next_re[e]
                - cp_im[e] * next_im[e]
                - (c_re[e] * prev_re[e] - c_im[e] * prev_im[e]);
            let w_im = cp_re[e] * next_im[e] + cp_im[e] * next_re[e]
                - (c_re[e] * prev_im[e] + c_im[e] * prev_re[e]);
            re[e % LANES] += la_re[e] * w_re - la_im[e] * w_im;
            im[e % LANES] += la_re[e] * w_im + la_im[e] * w_re;
        }
        INV_2PI_I * Complex64::new(re.iter().sum(), im.iter().sum())
    }

    /// `Σ_j C'_j c_j = 1/(2πi) Σ_e (L_e/A_e)(c_e - c_{e-1})`.
    #[inline(always)]
    fn first_sum(&self, c: &SumCoefficients) -> Complex64 {
        let n = c.re.len();
        let (la_re, la_im) = (&self.la_re[1..n + 1], &self.la_im[1..n + 1]);
        let (d_re, d_im) = (&c.diff_re[..n], &c.diff_im[..n]);
        let (mut re, mut im) = ([0.0f64; LANES], [0.0f64; LANES]);
        for e in 0..n {
            re[e % LANES] += la_re[e] * d_re[e] - la_im[e] * d_im[e];
            im[e % LANES] += la_re[e] * d_im[e] + la_im[e] * d_re[e];
        }
        INV_2PI_I * Complex64::new(re.iter().sum(), im.iter().sum())
    }
}

/// Independent partial sums of [`EdgeLogs::value_sum`] and [`EdgeLogs::first_sum`]: floating
/// point sums in one accumulator cannot be reordered, so four (by edge index modulo 4) let the
/// loop run in vector lanes.
const LANES: usize = 4;

/// A coefficient vector `c` as [`EdgeLogs`]' sums read it, per edge `e` (from `z_{e-1}` to
/// `z_e`): `c_e`, `c_{e-1}` and `c_e - c_{e-1}`, real and imaginary parts apart.
struct SumCoefficients {
    re: Vec<f64>,
    im: Vec<f64>,
    prev_re: Vec<f64>,
    prev_im: Vec<f64>,
    diff_re: Vec<f64>,
    diff_im: Vec<f64>,
}

impl SumCoefficients {
    fn new(c: &[Complex64]) -> Self {
        let n = c.len();
        let prev = |e: usize| c[(e + n - 1) % n];
        Self {
            re: c.iter().map(|c| c.re).collect(),
            im: c.iter().map(|c| c.im).collect(),
            prev_re: (0..n).map(|e| prev(e).re).collect(),
            prev_im: (0..n).map(|e| prev(e).im).collect(),
            diff_re: (0..n).map(|e| (c[e] - prev(e)).re).collect(),
            diff_im: (0..n).map(|e| (c[e] - prev(e)).im).collect(),
        }
    }
}

/// Whether this processor runs the AVX2 builds of the loops over points ([`rows_into`],
/// [`sums`]): the same operations in four lanes instead of two, so the results are the same bit
/// for bit.
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    return false;
}

/// Defines `$name` to run the body `$body` (a function marked `#[inline(always)]` taking
/// `$args`), compiled for AVX2 where [`has_avx2`], else for the baseline.
macro_rules! vectorised {
    ($(#[$doc:meta])* fn $name:ident($($arg:ident: $ty:ty),*) -> $ret:ty = $body:ident) => {
        $(#[$doc])*
        fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                if has_avx2() {
                    // SAFETY: the processor has AVX2.
                    return unsafe { avx2($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}

/// An entry of a matrix being built, written once.
type Entry = std::mem::MaybeUninit<Complex64>;

/// The columns (one per cage vertex) of a column-major matrix, each cut at row `at`: the upper
/// parts and the lower parts, for two threads that fill the rows of their half of the points.
fn split_columns(
    buf: &mut [Entry],
    rows: usize,
    at: usize,
) -> (Vec<&mut [Entry]>, Vec<&mut [Entry]>) {
    buf.chunks_mut(rows.max(1))
        .map(|column| column.split_at_mut(at))
        .unzip()
}

type Columns<'a> = Option<Vec<&'a mut [Entry]>>;

vectorised! {
    /// `C_j` (when `value`) and `C'_j` (when `first`) at each point, written into the columns'
    /// rows for these points (`value[j][i]` for point i), one logarithm per edge and point
    /// serving both ([`EdgeLogs`]).
    fn rows_into(
        cage: &[Complex64],
        points: &[Complex64],
        value: Columns<'_>,
        first: Columns<'_>
    ) -> () = rows_into_body
}

#[inline(always)]
fn rows_into_body(
    cage: &[Complex64],
    points: &[Complex64],
    mut value: Columns<'_>,
    mut first: Columns<'_>,
) {
    let n = cage.len();
    let mut logs = EdgeLogs::new(cage);
    let mut row = vec![Complex64::new(0.0, 0.0); n];
    for (i, &z) in points.iter().enumerate() {
        logs.at(z);
        if let Some(columns) = value.as_mut() {
            logs.values(&mut row);
            for (column, v) in columns.iter_mut().zip(&row) {
                column[i] = Entry::new(*v);
            }
        }
        if let Some(columns) = first.as_mut() {
            logs.firsts(&mut row);
            for (column, v) in columns.iter_mut().zip(&row) {
                column[i] = Entry::new(*v);
            }
        }
    }
}

/// The |points| × n matrices of `C_j` and `C'_j` (each where asked for), built by
/// [`rows_into`] in two halves of the points on the crate's two threads for large sets.
fn build(
    cage: &[Complex64],
    points: &[Complex64],
    value: bool,
    first: bool,
) -> (Option<DMatrix<Complex64>>, Option<DMatrix<Complex64>>) {
    let (n, rows) = (cage.len(), points.len());
    // Left uninitialised: each thread's writes are the first touch of its half of the pages
    // (a page fault costs more than computing the entries on it), and nothing writes twice.
    let buffer = |on: bool| Vec::<Complex64>::with_capacity(if on { rows * n } else { 0 });
    let (mut v, mut d) = (buffer(value), buffer(first));
    let mid = rows / 2;
    fn halves(buf: &mut Vec<Complex64>, rows: usize, n: usize) -> (Columns<'_>, Columns<'_>) {
        if buf.capacity() == 0 {
            return (None, None);
        }
        let entries = &mut buf.spare_capacity_mut()[..rows * n];
        let (upper, lower) = split_columns(entries, rows, rows / 2);
        (Some(upper), Some(lower))
    }
    let (v0, v1) = halves(&mut v, rows, n);
    let (d0, d1) = halves(&mut d, rows, n);
    let split = rows * n >= SPLIT_BUILD;
    crate::parallel::install(|| {
        crate::parallel::join(
            split,
            || rows_into(cage, &points[..mid], v0, d0),
            || rows_into(cage, &points[mid..], v1, d1),
        )
    });
    let matrix = |on: bool, mut buf: Vec<Complex64>| {
        on.then(|| {
            // SAFETY: `rows_into` wrote every entry: each point of each half, in every column.
            unsafe { buf.set_len(rows * n) };
            DMatrix::from_vec(rows, n, buf)
        })
    };
    (matrix(value, v), matrix(first, d))
}

/// The |points| × n matrices of `C_j` and `C'_j` at each point, in one pass over the points:
/// one logarithm per edge and point serves both.
pub fn value_and_first(
    cage: &[Complex64],
    points: &[Complex64],
) -> (DMatrix<Complex64>, DMatrix<Complex64>) {
    let (v, d) = build(cage, points, true, true);
    (v.expect("asked for"), d.expect("asked for"))
}

/// `Σ_j C_j(z) c_j` (when `value`) and `Σ_j C'_j(z) c_j` (when `first`) at each point for
/// each coefficient vector `c`, without forming the matrices. Gathered by edges, with
/// `L_e = log(B_e/B_{e-1})` the edge from `z_{e-1}` to `z_e` seen from z:
/// `Σ_j C_j c_j = 1/(2πi) Σ_e (L_e/A_e)(c_{e-1} B_e - c_e B_{e-1})` and
/// `Σ_j C'_j c_j = 1/(2πi) Σ_e (L_e/A_e)(c_e - c_{e-1})`. Returns `[set][point]` for each
/// order asked for (empty otherwise); large sets are split between the pool's two threads.
pub fn sums(
    cage: &[Complex64],
    coefficients: &[&[Complex64]],
    points: &[Complex64],
    value: bool,
    first: bool,
) -> (Vec<Vec<Complex64>>, Vec<Vec<Complex64>>) {
    let n = cage.len();
    assert!(coefficients.iter().all(|c| c.len() == n), "one per vertex");
    let prepared: Vec<SumCoefficients> = coefficients
        .iter()
        .map(|c| SumCoefficients::new(c))
        .collect();
    let part = |part: &[Complex64]| sums_part(cage, &prepared, part, value, first);
    let mid = points.len() / 2;
    let split = points.len() * n >= SPLIT_BUILD;
    let ((mut values, mut firsts), (values_2, firsts_2)) = crate::parallel::install(|| {
        crate::parallel::join(split, || part(&points[..mid]), || part(&points[mid..]))
    });
    for (a, b) in values.iter_mut().zip(values_2) {
        a.extend(b);
    }
    for (a, b) in firsts.iter_mut().zip(firsts_2) {
        a.extend(b);
    }
    (values, firsts)
}

type SetsAtPoints = (Vec<Vec<Complex64>>, Vec<Vec<Complex64>>);

vectorised! {
    /// [`sums`] at the points `part`: `[set][point]` for each order asked for.
    fn sums_part(
        cage: &[Complex64],
        coefficients: &[SumCoefficients],
        part: &[Complex64],
        value: bool,
        first: bool
    ) -> SetsAtPoints = sums_part_body
}

#[inline(always)]
fn sums_part_body(
    cage: &[Complex64],
    coefficients: &[SumCoefficients],
    part: &[Complex64],
    value: bool,
    first: bool,
) -> SetsAtPoints {
    let sets = coefficients.len();
    let mut values = vec![Vec::with_capacity(if value { part.len() } else { 0 }); sets];
    let mut firsts = vec![Vec::with_capacity(if first { part.len() } else { 0 }); sets];
    let mut logs = EdgeLogs::new(cage);
    for &z in part {
        logs.at(z);
        for (k, c) in coefficients.iter().enumerate() {
            if value {
                values[k].push(logs.value_sum(c));
            }
            if first {
                firsts[k].push(logs.first_sum(c));
            }
        }
    }
    (values, firsts)
}

/// `Σ_j basis_j(z) coeffs_j` for one point.
pub fn eval(cage: &[Complex64], coeffs: &[Complex64], z: Complex64, order: Order) -> Complex64 {
    let mut buf = vec![Complex64::new(0.0, 0.0); cage.len()];
    row(cage, z, order, &mut buf);
    buf.iter().zip(coeffs).map(|(c, f)| c * f).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;
    use rand::{Rng, SeedableRng};

    /// The branch-free logarithm agrees with the library's to within 2 ulp of the result (or
    /// 1e-300 absolute near 1) over many decades, at powers of two, at the fold √2 and at the
    /// ends of the normal range.
    #[test]
    fn ln_normal_agrees_with_the_library() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(12);
        let mut xs: Vec<f64> = (0..200_000)
            .map(|i| match i % 3 {
                0 => rng.random_range(0.5..2.0),
                1 => 10f64.powf(rng.random_range(-300.0..300.0)),
                _ => 1.0 + rng.random_range(-1e-6..1e-6),
            })
            .collect();
        let sqrt2 = std::f64::consts::SQRT_2;
        xs.extend([
            1.0,
            2.0,
            0.5,
            sqrt2,
            sqrt2.next_up(),
            sqrt2.next_down(),
            f64::MIN_POSITIVE,
            f64::MAX,
            1.0f64.next_up(),
            1.0f64.next_down(),
        ]);
        xs.extend((-1022..1024).map(|e| 2f64.powi(e)));
        for x in xs {
            let (ours, theirs) = (ln_normal(x), x.ln());
            let tol = 2.0 * f64::EPSILON * theirs.abs() + 1e-300;
            assert!(
                (ours - theirs).abs() <= tol,
                "ln {x:e}: {ours:e} vs {theirs:e}"
            );
        }
    }

    /// Points so near a cage vertex that `|B|²` underflows, and so far that it overflows, take
    /// the library's logarithm: the coordinates stay those of the closed form.
    #[test]
    fn logarithms_outside_the_normal_range_take_the_library_path() {
        let cage = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
        let mut logs = EdgeLogs::new(&cage);
        for z in [c(1e-170, 0.0), c(1e160, 1e160)] {
            logs.at(z);
            for k in 1..=4 {
                let q = logs.b(k).norm_sqr();
                if !NORMAL.contains(&q) {
                    assert_eq!(logs.ln_abs[k], 0.5 * q.ln(), "{z} vertex {k}");
                }
            }
            assert!(
                logs.ln_abs[1].is_infinite(),
                "{z}: ln|B_0| = {}",
                logs.ln_abs[1]
            );
        }
    }

    #[test]
    fn atan2_agrees_with_the_library() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            // Every octant, magnitudes over many decades, and the axes and diagonals.
            let (x, y): (f64, f64) = match i % 4 {
                0 => (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)),
                1 => {
                    let e = rng.random_range(-30.0..30.0);
                    (
                        rng.random_range(-1.0..1.0) * 10f64.powf(e),
                        rng.random_range(-1.0..1.0),
                    )
                }
                2 => {
                    let v: f64 = rng.random_range(-1.0..1.0);
                    let d = [0.0, 1.0, -1.0][rng.random_range(0..3)];
                    (v, v * d + rng.random_range(-1e-12..1e-12) * v)
                }
                _ => (rng.random_range(-1.0..1.0), 0.0),
            };
            let (x, y) = if i % 8 >= 4 { (y, x) } else { (x, y) };
            if x == 0.0 && y == 0.0 {
                continue;
            }
            worst = worst.max((atan2(y, x) - y.atan2(x)).abs());
        }
        assert!(worst < 1.5e-15, "worst difference {worst:e}");
        assert_eq!(atan2(0.0, -1.0), PI);
        assert_eq!(atan2(-0.0, -1.0), -PI);
        assert_eq!(atan2(0.0, 1.0), 0.0);
    }

    /// A few cages: convex, star-shaped with reflex corners, and a thin U.
    fn cages() -> Vec<Vec<Complex64>> {
        let circle: Vec<Complex64> = (0..40)
            .map(|k| Complex64::from_polar(1.0, std::f64::consts::TAU * k as f64 / 40.0))
            .collect();
        let star: Vec<Complex64> = (0..14)
            .map(|k| {
                let r = if k % 2 == 0 { 1.0 } else { 0.45 };
                Complex64::from_polar(r, std::f64::consts::TAU * k as f64 / 14.0 + 0.1)
            })
            .collect();
        let u = vec![
            c(0.0, 0.0),
            c(3.0, 0.0),
            c(3.0, 2.0),
            c(2.0, 2.0),
            c(2.0, 0.5),
            c(1.0, 0.5),
            c(1.0, 2.0),
            c(0.0, 2.0),
        ];
        vec![circle, star, u]
    }

    fn random_inside(cage: &[Complex64], rng: &mut impl Rng, count: usize) -> Vec<Complex64> {
        let (lo, hi) = crate::polygon::bounding_box(cage);
        let edges = crate::polygon::loop_edges(cage);
        let mut out = Vec::new();
        while out.len() < count {
            let z = c(
                rng.random_range(lo.re..hi.re),
                rng.random_range(lo.im..hi.im),
            );
            let dist = edges
                .iter()
                .map(|e| crate::polygon::point_segment_distance(z, e.0, e.1))
                .fold(f64::INFINITY, f64::min);
            if crate::polygon::point_in_polygon(cage, z) && dist > 1e-3 {
                out.push(z);
            }
        }
        out
    }

    #[test]
    fn reproduces_constants_and_linear_functions() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        for cage in cages() {
            let m = matrix(&cage, &random_inside(&cage, &mut rng, 200), Order::Value);
            let points = random_inside(&cage, &mut rng, 200);
            let m2 = matrix(&cage, &points, Order::Value);
            for (i, &z) in points.iter().enumerate() {
                let row = m2.row(i);
                let sum: Complex64 = row.iter().sum();
                let lin: Complex64 = row.iter().zip(&cage).map(|(c, zj)| c * zj).sum();
                assert!((sum - 1.0).norm() < 1e-12, "Σ C_j = {sum} at {z}");
                assert!((lin - z).norm() < 1e-12, "Σ C_j z_j = {lin} at {z}");
            }
            assert_eq!(m.ncols(), cage.len());
        }
    }

    #[test]
    fn vanishes_outside() {
        for cage in cages() {
            for z in [c(5.0, 5.0), c(-4.0, 0.3), c(0.0, -7.0)] {
                let mut out = vec![Complex64::new(0.0, 0.0); cage.len()];
                row(&cage, z, Order::Value, &mut out);
                assert!(out.iter().sum::<Complex64>().norm() < 1e-12);
            }
        }
    }

    #[test]
    fn derivatives_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        let h = 1e-5;
        for cage in cages() {
            let n = cage.len();
            let buf = |z: Complex64, o: Order| {
                let mut out = vec![Complex64::new(0.0, 0.0); n];
                row(&cage, z, o, &mut out);
                out
            };
            for z in random_inside(&cage, &mut rng, 50) {
                let d1 = buf(z, Order::First);
                let d2 = buf(z, Order::Second);
                // Holomorphic: the derivative along x equals the complex derivative, and along y
                // it is i times it.
                for (dir, factor) in [(c(h, 0.0), c(1.0, 0.0)), (c(0.0, h), c(0.0, 1.0))] {
                    let (cp, cm) = (buf(z + dir, Order::Value), buf(z - dir, Order::Value));
                    let (dp, dm) = (buf(z + dir, Order::First), buf(z - dir, Order::First));
                    for j in 0..n {
                        let fd1 = (cp[j] - cm[j]) / (2.0 * h);
                        let fd2 = (dp[j] - dm[j]) / (2.0 * h);
                        let scale1 = 1.0 + d1[j].norm();
                        let scale2 = 1.0 + d2[j].norm();
                        assert!(
                            (fd1 - factor * d1[j]).norm() < 1e-6 * scale1,
                            "C'_{j} at {z}"
                        );
                        assert!(
                            (fd2 - factor * d2[j]).norm() < 1e-5 * scale2,
                            "C''_{j} at {z}"
                        );
                    }
                }
            }
        }
    }

    /// The one-pass matrices of `C_j` and `C'_j` (split between threads above
    /// `SPLIT_BUILD` entries) are the rows of [`row`], point by point.
    #[test]
    fn one_pass_matrices_are_the_rows() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        for cage in cages() {
            let n = cage.len();
            for count in [7, SPLIT_BUILD / n + 31] {
                let points = random_inside(&cage, &mut rng, count);
                let (v, d) = value_and_first(&cage, &points);
                assert_eq!((v.shape(), d.shape()), ((count, n), (count, n)));
                let mut buf = vec![Complex64::new(0.0, 0.0); n];
                for (i, &z) in points.iter().enumerate() {
                    for (order, m) in [(Order::Value, &v), (Order::First, &d)] {
                        row(&cage, z, order, &mut buf);
                        for j in 0..n {
                            let e = (m[(i, j)] - buf[j]).norm();
                            assert!(e <= 1e-12 * (1.0 + buf[j].norm()), "{order:?} ({i}, {j})");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn sums_are_the_matrix_products() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for cage in cages() {
            let n = cage.len();
            let sets: Vec<Vec<Complex64>> = (0..2)
                .map(|_| {
                    (0..n)
                        .map(|_| c(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
                        .collect()
                })
                .collect();
            let refs: Vec<&[Complex64]> = sets.iter().map(|s| s.as_slice()).collect();
            for count in [5, SPLIT_BUILD / n + 17] {
                let points = random_inside(&cage, &mut rng, count);
                let (v, d) = value_and_first(&cage, &points);
                let (sv, sd) = sums(&cage, &refs, &points, true, true);
                for (k, set) in sets.iter().enumerate() {
                    for (m, got) in [(&v, &sv[k]), (&d, &sd[k])] {
                        let want = apply(m, set);
                        assert_eq!(got.len(), count);
                        for (g, w) in got.iter().zip(&want) {
                            assert!((g - w).norm() <= 1e-12 * (1.0 + w.norm()), "{g} vs {w}");
                        }
                    }
                }
                // Only what is asked for.
                let (none, firsts) = sums(&cage, &refs, &points, false, true);
                assert!(none.iter().all(|v| v.is_empty()) && firsts[0].len() == count);
            }
        }
    }

    #[test]
    fn derivative_of_affine_is_its_slope() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let (a, b) = (c(0.7, -1.3), c(2.0, 0.5));
        for cage in cages() {
            let coeffs: Vec<Complex64> = cage.iter().map(|z| a * z + b).collect();
            for z in random_inside(&cage, &mut rng, 50) {
                assert!((eval(&cage, &coeffs, z, Order::First) - a).norm() < 1e-11);
                assert!(eval(&cage, &coeffs, z, Order::Second).norm() < 1e-9);
                assert!((eval(&cage, &coeffs, z, Order::Value) - (a * z + b)).norm() < 1e-11);
            }
        }
    }

    #[test]
    fn quadratic_is_reproduced_only_approximately_but_its_derivatives_converge() {
        // z² is not in the span, but on a fine circle cage C and C' approach it.
        let cage: Vec<Complex64> = (0..400)
            .map(|k| Complex64::from_polar(1.0, std::f64::consts::TAU * k as f64 / 400.0))
            .collect();
        let coeffs: Vec<Complex64> = cage.iter().map(|z| z * z).collect();
        let z = c(0.2, -0.1);
        assert!((eval(&cage, &coeffs, z, Order::Value) - z * z).norm() < 1e-3);
        assert!((eval(&cage, &coeffs, z, Order::First) - 2.0 * z).norm() < 1e-3);
        assert!((eval(&cage, &coeffs, z, Order::Second) - 2.0).norm() < 1e-3);
    }
}
