//! Resource limits: the largest input a projection takes on, chosen so that one setup fits in
//! a few GiB and some seconds on a 2-core machine. A request beyond a limit is refused with a
//! [`LimitError`] that names the limit and the value, before anything large is allocated.

use thiserror::Error;

/// The largest shape or scene file read, in bytes.
pub const MAX_FILE_BYTES: u64 = 32 << 20;
/// The most polygon vertices (the simplicity check and the cage grow with them).
pub const MAX_POLYGON_VERTICES: usize = 20_000;
/// The most cage vertices: the Cauchy matrices have one column per cage vertex.
pub const MAX_CAGE_VERTICES: usize = 5_000;
/// The most mesh triangles asked for.
pub const MAX_TRIANGLES: usize = 200_000;
/// The most boundary samples |A| asked for.
pub const MAX_BOUNDARY_SAMPLES: usize = 20_000;
/// The most handles (positional constraints or cage targets).
pub const MAX_HANDLES: usize = 1_000;
/// The largest estimate of the precomputed Cauchy matrices of one discretization
/// ([`discretization_bytes`]), in bytes.
pub const MAX_MATRIX_BYTES: u64 = 2 << 30;

/// A request beyond a resource limit.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{what} is {value}, above the limit of {limit}")]
pub struct LimitError {
    /// What was asked for, e.g. "the target triangle count".
    pub what: String,
    pub value: u64,
    pub limit: u64,
}

/// `Err` when `value` exceeds `limit`.
pub fn check(what: &str, value: u64, limit: u64) -> Result<(), LimitError> {
    if value > limit {
        Err(LimitError {
            what: what.to_string(),
            value,
            limit,
        })
    } else {
        Ok(())
    }
}

/// An estimate of the bytes of a discretization's dense complex matrices for `cage` vertices,
/// `samples` = |A|, a certificate `density` and about `triangles` triangles: `C` and `C'` at the
/// dense samples and at A, `C'` at the barycentres B, `C` and `C'` at the vertices (about half
/// as many as triangles) and `C` at the tree quadrature's nodes (about three per triangle),
/// 16 bytes an entry.
pub fn discretization_bytes(cage: usize, samples: usize, density: usize, triangles: usize) -> u64 {
    let rows = 2 * (density as u64 + 1) * samples as u64 + 5 * triangles as u64;
    16 * cage as u64 * rows
}

/// Checks the sizes of a discretization against [`MAX_CAGE_VERTICES`],
/// [`MAX_BOUNDARY_SAMPLES`], [`MAX_TRIANGLES`] and [`MAX_MATRIX_BYTES`].
pub fn check_discretization(
    cage: usize,
    samples: usize,
    density: usize,
    triangles: usize,
) -> Result<(), LimitError> {
    check(
        "the cage's vertex count",
        cage as u64,
        MAX_CAGE_VERTICES as u64,
    )?;
    check(
        "the boundary sample count |A|",
        samples as u64,
        MAX_BOUNDARY_SAMPLES as u64,
    )?;
    check(
        "the target triangle count",
        triangles as u64,
        MAX_TRIANGLES as u64,
    )?;
    check(
        &format!(
            "the estimated memory of the Cauchy matrices in bytes (cage {cage}, |A| {samples}, \
             {density}×|A| certificate samples, {triangles} triangles)"
        ),
        discretization_bytes(cage, samples, density, triangles),
        MAX_MATRIX_BYTES,
    )
}

/// Checks a file's size against [`MAX_FILE_BYTES`] before it is read.
pub fn check_file(path: &std::path::Path) -> Result<(), LimitError> {
    match std::fs::metadata(path) {
        Ok(m) => check("the file's size in bytes", m.len(), MAX_FILE_BYTES),
        // Unreadable files are reported by the read that follows.
        Err(_) => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_scenes_we_measure_fit_and_the_reported_ones_do_not() {
        // The largest size the benches measure (cage 150, |A| 1000, 10k triangles) fits.
        assert!(check_discretization(150, 1000, 10, 10_000).is_ok());
        assert!(discretization_bytes(150, 1000, 10, 10_000) < 200_000_000);
        // A billion triangles, a billion samples, a 200k-vertex cage.
        let e = check_discretization(50, 300, 10, 1_000_000_000).unwrap_err();
        assert_eq!(
            (e.what.as_str(), e.limit),
            ("the target triangle count", MAX_TRIANGLES as u64)
        );
        assert!(e.to_string().contains("1000000000") && e.to_string().contains("200000"));
        assert!(check_discretization(50, 1_000_000_000, 10, 10_000).is_err());
        assert!(check_discretization(200_000, 300, 10, 10_000).is_err());
        // Each within its own limit, too large together.
        let e = check_discretization(1_000, 20_000, 10, 100_000).unwrap_err();
        assert!(e.what.contains("memory"), "{e}");
    }
}
