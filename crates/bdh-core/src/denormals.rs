//! Subnormal numbers flushed to zero while the dense and sparse kernels run (the interior-point
//! method, the Laplacian factorisations).
//!
//! faer's SIMD kernels (the dense products, the Cholesky factorisations) run over whole vector
//! registers, including the padding rows of column-major storage, and faer does not clear that
//! padding: it holds whatever the reused heap memory held. The bit patterns of small integers
//! (indices, counts) are subnormal doubles, and every arithmetic operation on a subnormal costs a
//! microcode assist, an order of magnitude on the dense products (docs/tuning.md). With the x86 flags FTZ (flush results to zero) and DAZ (treat subnormal inputs as
//! zero) set, the padding costs nothing; the logical entries only lose values below 2.2e-308,
//! far below any tolerance of the solver.
//!
//! The flags are per thread; [`FlushDenormals`] sets them and restores the previous state when
//! dropped. Elsewhere than x86-64 it does nothing.

/// Sets FTZ and DAZ on this thread until dropped.
pub(crate) struct FlushDenormals {
    #[cfg(target_arch = "x86_64")]
    previous: u32,
}

#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = (1 << 15) | (1 << 6);

impl FlushDenormals {
    pub(crate) fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let mut previous: u32 = 0;
            // SAFETY: stmxcsr/ldmxcsr read and write this thread's SSE control register; only
            // the FTZ and DAZ bits change, which affect how subnormal numbers are rounded, not
            // memory or control flow. SSE is part of the x86-64 baseline.
            unsafe {
                std::arch::asm!("stmxcsr [{}]", in(reg) &mut previous, options(nostack));
                let flushed = previous | FTZ_DAZ;
                std::arch::asm!("ldmxcsr [{}]", in(reg) &flushed, options(nostack));
            }
            Self { previous }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Self {}
    }
}

impl Drop for FlushDenormals {
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: restores the control register saved in `new`.
        unsafe {
            std::arch::asm!("ldmxcsr [{}]", in(reg) &self.previous, options(nostack));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subnormals_flush_while_the_guard_lives_and_not_after() {
        let tiny = std::hint::black_box(f64::MIN_POSITIVE);
        {
            let _guard = FlushDenormals::new();
            let half = std::hint::black_box(tiny) / std::hint::black_box(2.0);
            if cfg!(target_arch = "x86_64") {
                assert_eq!(half, 0.0, "FTZ: a subnormal result is flushed");
            }
        }
        let half = std::hint::black_box(tiny) / std::hint::black_box(2.0);
        assert!(half > 0.0, "the previous state is restored");
    }
}
