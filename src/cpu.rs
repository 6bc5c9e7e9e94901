//! Which vector build of a hot loop this CPU runs: the nearest-triangle search and Zhao et al.'s
//! PFH are compiled a second (and third) time for wider vectors and choose at run time. Every
//! build gives the portable one's answers bit for bit (each loop's tests compare them), so this
//! changes speed only.

/// The widest vector build this CPU runs, in increasing order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Width {
    Portable,
    Avx2,
    Avx512,
}

/// Asked once: AVX-512 (F, BW and VL) where the CPU has it, else AVX2, else the portable build.
/// `DINA_NO_AVX512` stops at AVX2 and `DINA_NO_AVX2` forces the portable build.
pub fn width() -> Width {
    static WIDTH: std::sync::OnceLock<Width> = std::sync::OnceLock::new();
    *WIDTH.get_or_init(|| {
        let off = |name: &str| std::env::var_os(name).is_some();
        match () {
            _ if off("DINA_NO_AVX2") || !has_avx2() => Width::Portable,
            _ if off("DINA_NO_AVX512") || !has_avx512() => Width::Avx2,
            _ => Width::Avx512,
        }
    })
}

/// Whether the CPU has AVX2 (whatever the environment says).
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU has the AVX-512 subsets the wide builds use: F, BW and VL.
pub fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512bw")
            && is_x86_feature_detected!("avx512vl")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
