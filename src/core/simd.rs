//! The hot loops compiled twice: for the baseline x86-64 (SSE2, what the release build
//! targets so that the binary runs on any x86-64) and for AVX2, chosen at run time.
//!
//! The AVX2 copy processes two nodes per 256-bit register where the baseline does one.  It
//! does the same IEEE operations in the same order (Rust never contracts `a * b + c` into a
//! fused multiply-add, and FMA is not enabled here), so both copies give bit-identical
//! results: which one runs changes the speed only.  The test
//! `both_instruction_sets_give_identical_steps` checks it on a full step.

/// Runs `f`, compiled for AVX2 when this CPU has it (the check is one cached atomic load).
/// `f` must be a closure whose body is inlined into it: the kernels it calls are
/// `#[inline(always)]`.
#[inline(always)]
pub(crate) fn dispatch<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && !baseline_forced() {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { avx2(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
static FORCE_BASELINE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn baseline_forced() -> bool {
    FORCE_BASELINE.load(std::sync::atomic::Ordering::Relaxed)
}

/// Makes every later [`dispatch`] in this process run the baseline copy (`true`) or the best
/// one (`false`): for the test that compares them and for `bench kernels`.
pub fn force_baseline(on: bool) {
    #[cfg(target_arch = "x86_64")]
    FORCE_BASELINE.store(on, std::sync::atomic::Ordering::Relaxed);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = on;
}
