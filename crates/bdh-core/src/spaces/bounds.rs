//! The bounds a step imposes rather than the user's: tightened by a relative margin for the
//! resampling rounds, and the conformal bounds on `|f_z|` that keep the ψ step's cones an
//! interior.

use crate::distortion::Bounds;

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
