//! The one place that chooses a vector width: a [`VectorKernel`] runs compiled for
//! AVX2 when the CPU has it (detected once, then a cached load), else for the
//! baseline target (SSE2 on x86-64).
//!
//! Static dispatch only: the kernel is a type, monomorphised into each width's
//! function, and its `run` (with everything it calls `#[inline(always)]`) is inlined
//! there, so the width applies to the whole kernel and nothing is called through a
//! pointer. The kernels of this crate perform the same IEEE-754 operations in the same
//! order at every width — no fused multiply-add, the summation patterns of
//! [`super::lanes`] — so their results are bit-identical whichever runs; only the
//! vector width differs. (An AVX-512F build measured no faster than AVX2 on the 2-core
//! Xeon of `docs/benchmarks.md`, and slower for `idm`.)

/// A computation to run at the widest vector width the CPU has.
///
/// Requirements: `run` is `#[inline(always)]` and so is every function it calls in
/// its loops, so that they compile at the width of [`VectorWidth::run`]'s caller.
pub trait VectorKernel {
    /// What the computation returns.
    type Output;
    /// Runs the computation, at the vector width of the function it is inlined into.
    fn run(self) -> Self::Output;
}

/// A vector width a [`VectorKernel`] can be compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VectorWidth {
    /// The build's target (SSE2, two `f64`, on x86-64).
    Baseline,
    /// AVX2, four `f64`.
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl VectorWidth {
    /// The widest width this CPU runs.
    #[inline]
    pub fn widest() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return VectorWidth::Avx2;
        }
        VectorWidth::Baseline
    }

    /// Every width this CPU runs, narrowest first (for tests that compare them).
    pub fn available() -> Vec<Self> {
        let mut widths = vec![VectorWidth::Baseline];
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            widths.push(VectorWidth::Avx2);
        }
        widths
    }

    /// Runs `kernel` compiled for this width; for a width the CPU lacks, at the
    /// baseline (the same result, as said above).
    #[inline]
    pub fn run<K: VectorKernel>(self, kernel: K) -> K::Output {
        match self {
            VectorWidth::Baseline => kernel.run(),
            #[cfg(target_arch = "x86_64")]
            VectorWidth::Avx2 => {
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, the only requirement of `run_avx2`.
                    unsafe { run_avx2(kernel) }
                } else {
                    kernel.run()
                }
            }
        }
    }

    /// Runs `kernel` at the widest width this CPU has.
    #[inline]
    pub fn run_widest<K: VectorKernel>(kernel: K) -> K::Output {
        Self::widest().run(kernel)
    }
}

/// [`VectorKernel::run`] with AVX2 enabled.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<K: VectorKernel>(kernel: K) -> K::Output {
    kernel.run()
}
