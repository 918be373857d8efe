//! The crate's threads: one pool for the per-drag path, and binary splits of its large products.
//!
//! Every split is into two fixed halves, whichever thread runs them, so a result does not
//! depend on how many cores the machine has (a half run on the calling thread sums in the same
//! order). The pool has at most two threads, since nothing is split further, and its threads
//! run with FTZ/DAZ set (see [`crate::denormals`]): faer's kernels read the padding of their
//! matrices, which may hold subnormal garbage.

use std::sync::OnceLock;

/// The pool: `min(2, available cores)` threads, each with subnormals flushed for its whole
/// life (they run only this crate's kernels); `None` where threads cannot be started, and then
/// everything runs on the caller.
fn pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get().min(2));
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("bdh-{i}"))
            // The main thread's size: a projection's recursion depth is that of its caller's.
            .stack_size(8 << 20)
            .start_handler(|_| std::mem::forget(crate::denormals::FlushDenormals::new()))
            .build()
            .ok()
    })
    .as_ref()
}

/// Whether the calling thread is one of the pool's.
fn on_pool() -> bool {
    pool().is_some_and(|p| p.current_thread_index().is_some())
}

/// Runs `f` on the crate's pool (on the calling thread when that is already one of its, or
/// when there is no pool). The caller waits; its own stack size does not carry over (the
/// pool's threads have 8 MiB), and callers on many threads share the pool's two: a thread
/// waiting in a [`join`] may run another caller's work meanwhile.
pub(crate) fn install<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    match pool() {
        Some(pool) if pool.current_thread_index().is_none() => pool.install(f),
        _ => f(),
    }
}

/// `(a(), b())`: on two threads when `split` (the halves are worth a thread's wake-up) and the
/// caller runs on the pool ([`install`]), else one after the other.
pub(crate) fn join<A: Send, B: Send>(
    split: bool,
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    if split && on_pool() {
        rayon::join(a, b)
    } else {
        (a(), b())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_join_gives_both_results_split_or_not() {
        for split in [false, true] {
            let (a, b) = install(|| join(split, || (0..1000u64).sum::<u64>(), || 7 * 6));
            assert_eq!((a, b), (499_500, 42));
            // Outside the pool it runs in order on the caller.
            assert_eq!(join(split, || 1, || 2), (1, 2));
        }
    }

    #[test]
    fn the_pool_flushes_subnormals() {
        let tiny = f64::MIN_POSITIVE / 4.0;
        let flushed = install(|| std::hint::black_box(tiny) * std::hint::black_box(1.0));
        #[cfg(target_arch = "x86_64")]
        assert_eq!(flushed, 0.0);
        #[cfg(not(target_arch = "x86_64"))]
        let _ = flushed;
    }
}
