//! Denormal handling for render work.
//!
//! Subnormal floats (below about 1.2e-38) take a slow microcoded path on x86 processors, and
//! renderer arithmetic meets them routinely: products of small differences in the ray–triangle
//! and slab tests, and the unused fourth lane of vectorised three-component maths. Render work
//! (a camera-pass tile, a chunk of photons, a path-tracer tile) therefore runs with
//! flush-to-zero and denormals-are-zero set, as Embree and most production renderers do; no
//! value above 1.2e-38 changes. [`FlushDenormals`] sets both modes on the calling thread and
//! restores the previous ones when dropped, so each work item runs entirely in one mode
//! whichever thread takes it (images stay independent of the thread count) and code outside
//! the render keeps IEEE behaviour.

/// Flush-to-zero and denormals-are-zero on the calling thread while the guard lives.
#[derive(Debug)]
#[must_use = "the modes are restored when the guard is dropped"]
pub struct FlushDenormals {
    saved: Option<u32>,
}

impl FlushDenormals {
    /// Sets both modes on the calling thread.
    #[inline]
    pub fn new() -> FlushDenormals {
        let saved = arch::get();
        if let Some(csr) = saved {
            arch::set(arch::with_flush(csr));
        }
        FlushDenormals { saved }
    }
}

impl Default for FlushDenormals {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for FlushDenormals {
    #[inline]
    fn drop(&mut self) {
        if let Some(csr) = self.saved {
            arch::set(csr);
        }
    }
}

/// True when the calling thread flushes denormals to zero.
pub fn flushing() -> bool {
    arch::get()
        .map(|c| arch::with_flush(c) == c)
        .unwrap_or(false)
}

#[cfg(target_arch = "x86_64")]
mod arch {
    /// MXCSR bits: denormals-are-zero (6) and flush-to-zero (15).
    const DAZ_FTZ: u32 = (1 << 6) | (1 << 15);

    #[inline]
    pub fn with_flush(csr: u32) -> u32 {
        csr | DAZ_FTZ
    }

    #[inline]
    #[allow(unsafe_code, deprecated)]
    pub fn get() -> Option<u32> {
        // SAFETY: reading MXCSR has no preconditions; SSE is part of x86_64.
        Some(unsafe { std::arch::x86_64::_mm_getcsr() })
    }

    #[inline]
    #[allow(unsafe_code, deprecated)]
    pub fn set(csr: u32) {
        // SAFETY: `csr` is a value read from MXCSR with only the DAZ/FTZ mode bits changed;
        // both modes are supported by every x86_64 processor, so no reserved bit is set.
        unsafe { std::arch::x86_64::_mm_setcsr(csr) }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod arch {
    pub fn with_flush(csr: u32) -> u32 {
        csr
    }
    pub fn get() -> Option<u32> {
        None
    }
    pub fn set(_: u32) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guard_sets_and_restores_flushing() {
        let before = flushing();
        {
            let _g = FlushDenormals::new();
            if cfg!(target_arch = "x86_64") {
                assert!(flushing());
                {
                    // Nested guards restore the outer mode.
                    let _inner = FlushDenormals::new();
                }
                assert!(flushing());
                let tiny = std::hint::black_box(1e-30f32) * std::hint::black_box(1e-10f32);
                assert_eq!(tiny, 0.0);
            }
        }
        assert_eq!(flushing(), before);
        if !before {
            let tiny = std::hint::black_box(1e-30f32) * std::hint::black_box(1e-10f32);
            assert!(tiny > 0.0);
        }
    }
}
