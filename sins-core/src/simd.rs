//! The vector unit's state between faer's kernels and ours.
//!
//! faer's gemm kernels run at AVX-512 width and return with the upper halves of the vector
//! registers in use. Code compiled for baseline x86-64 — ours, and libm's — uses the legacy
//! SSE encodings, and on Intel cores SSE instructions issued while that upper state is dirty
//! carry a false dependency on it: measured here, the library evaluation between two blocks'
//! products ran markedly slower, and libm's `sincos` about 20× slower, until the state was
//! cleared. `vzeroupper` clears it; compilers emit it at the end of their own AVX functions,
//! but the gemm kernels leave it to the caller.

/// Clears the upper halves of the vector registers (`vzeroupper`) where the CPU has AVX; does
/// nothing elsewhere. Call it after a faer kernel, before scalar or SSE code runs.
#[inline]
pub fn clear_upper_state() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: AVX is present, checked just above.
            unsafe { zero_upper() }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn zero_upper() {
    std::arch::x86_64::_mm256_zeroupper();
}
