//! The SIMD kernel of the camera renderer's fast path: one exposure sub-step of one image
//! row, bilinear-sampled from a power-of-two texture and added to the row's accumulator,
//! eight pixels at a time with AVX2 gathers. It computes exactly what the scalar reference
//! in [`super::camera`] computes (same float operations in the same order, same integer
//! weights); a test renders with both and compares every byte.
//!
//! The choice is made once per process: AVX2 when the CPU has it, unless the environment
//! variable `GROUNDTRACK_FORCE_SCALAR` is set (CI runs the tests once more that way).
#![allow(unsafe_code)]

use std::cell::Cell;
use std::sync::OnceLock;

thread_local! {
    static SCALAR_ONLY: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` with the scalar reference only, on this thread (for tests and benches).
pub fn with_scalar_only<T>(f: impl FnOnce() -> T) -> T {
    let before = SCALAR_ONLY.with(|c| c.replace(true));
    let out = f();
    SCALAR_ONLY.with(|c| c.set(before));
    out
}

/// Whether the AVX2 kernel may run on this machine and has not been switched off.
pub fn avx2_enabled() -> bool {
    static ENABLED: OnceLock<bool> = OnceLock::new();
    *ENABLED.get_or_init(|| {
        if std::env::var_os("GROUNDTRACK_FORCE_SCALAR").is_some() {
            return false;
        }
        #[cfg(target_arch = "x86_64")]
        {
            is_x86_feature_detected!("avx2")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// One row's inputs for [`accumulate_row_avx2`].
pub struct RowJob<'a> {
    /// Undistorted pixel offsets of the row.
    pub xu: &'a [f32],
    /// Undistorted pixel offsets of the row.
    pub yu: &'a [f32],
    /// Texel-coordinate map: `t = o + a·xu + b·yu` for x and y.
    pub map: [f32; 6],
    /// Texture width − 1 and height − 1 (powers of two minus one).
    pub mask: (u32, u32),
    /// The padded texels (row stride `stride`, with at least 3 bytes after the last texel).
    pub texels: &'a [u8],
    /// Row stride of `texels`.
    pub stride: usize,
}

/// Adds the row's samples into `acc` for the first `8·⌊n/8⌋` pixels and returns how many
/// pixels it did; the caller does the rest with the scalar reference.
///
/// # Panics
/// Never; if the texel buffer is too small for the mask it does nothing and returns 0.
#[cfg(target_arch = "x86_64")]
pub fn accumulate_row_avx2(job: &RowJob, acc: &mut [u32]) -> usize {
    let n = job.xu.len().min(job.yu.len()).min(acc.len()) / 8 * 8;
    let (mx, my) = job.mask;
    // The largest index read: the last row's last texel pair of the padded tile, 4 bytes.
    let max_index = (my as usize + 1) * job.stride + mx as usize + 4;
    if !avx2_enabled()
        || SCALAR_ONLY.with(Cell::get)
        || job.texels.len() < max_index
        || job.stride > i32::MAX as usize / 2
    {
        return 0;
    }
    // SAFETY: AVX2 is present (checked just above). Every gather reads 4 bytes at
    // `iy·stride + ix` or one stride further, with `ix ≤ mx` and `iy ≤ my` after masking,
    // so the largest byte read is at `(my+1)·stride + mx + 3 < max_index ≤ texels.len()`.
    // Loads and stores of `xu`, `yu` and `acc` stay below `n`, which is within all three.
    unsafe { row_avx2(job, acc, n) };
    n
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_avx2(job: &RowJob, acc: &mut [u32], n: usize) {
    use std::arch::x86_64::*;
    const MAGIC: f32 = 12_582_912.0;
    let [ox, ax, bx, oy, ay, by] = job.map;
    let (mx, my) = job.mask;
    let (vox, vax, vbx) = (_mm256_set1_ps(ox), _mm256_set1_ps(ax), _mm256_set1_ps(bx));
    let (voy, vay, vby) = (_mm256_set1_ps(oy), _mm256_set1_ps(ay), _mm256_set1_ps(by));
    let (v256f, vmagic) = (_mm256_set1_ps(256.0), _mm256_set1_ps(MAGIC));
    let vmagic_bits = _mm256_set1_epi32(MAGIC.to_bits() as i32);
    let (vmx, vmy) = (_mm256_set1_epi32(mx as i32), _mm256_set1_epi32(my as i32));
    let vstride = _mm256_set1_epi32(job.stride as i32);
    let (v255, v256) = (_mm256_set1_epi32(0xff), _mm256_set1_epi32(256));
    let base = job.texels.as_ptr() as *const i32;
    let mut j = 0;
    while j < n {
        // SAFETY: j + 8 ≤ n ≤ every slice's length; gather indices are bounded as
        // explained in `accumulate_row_avx2`.
        unsafe {
            let xu = _mm256_loadu_ps(job.xu.as_ptr().add(j));
            let yu = _mm256_loadu_ps(job.yu.as_ptr().add(j));
            // Same operations, same order as the scalar `to_fixed_8(o + a·xu + b·yu)`.
            let fx = _mm256_add_ps(
                _mm256_add_ps(vox, _mm256_mul_ps(vax, xu)),
                _mm256_mul_ps(vbx, yu),
            );
            let fy = _mm256_add_ps(
                _mm256_add_ps(voy, _mm256_mul_ps(vay, xu)),
                _mm256_mul_ps(vby, yu),
            );
            let tx = _mm256_sub_epi32(
                _mm256_castps_si256(_mm256_add_ps(_mm256_mul_ps(fx, v256f), vmagic)),
                vmagic_bits,
            );
            let ty = _mm256_sub_epi32(
                _mm256_castps_si256(_mm256_add_ps(_mm256_mul_ps(fy, v256f), vmagic)),
                vmagic_bits,
            );
            let ix = _mm256_and_si256(_mm256_srli_epi32(tx, 8), vmx);
            let iy = _mm256_and_si256(_mm256_srli_epi32(ty, 8), vmy);
            let idx = _mm256_add_epi32(_mm256_mullo_epi32(iy, vstride), ix);
            let wx = _mm256_and_si256(tx, v255);
            let wy = _mm256_and_si256(ty, v255);
            let g0 = _mm256_i32gather_epi32::<1>(base, idx);
            let g1 = _mm256_i32gather_epi32::<1>(base, _mm256_add_epi32(idx, vstride));
            let t00 = _mm256_and_si256(g0, v255);
            let t10 = _mm256_and_si256(_mm256_srli_epi32(g0, 8), v255);
            let t01 = _mm256_and_si256(g1, v255);
            let t11 = _mm256_and_si256(_mm256_srli_epi32(g1, 8), v255);
            let iwx = _mm256_sub_epi32(v256, wx);
            let iwy = _mm256_sub_epi32(v256, wy);
            let top = _mm256_add_epi32(_mm256_mullo_epi32(t00, iwx), _mm256_mullo_epi32(t10, wx));
            let bottom =
                _mm256_add_epi32(_mm256_mullo_epi32(t01, iwx), _mm256_mullo_epi32(t11, wx));
            let v = _mm256_add_epi32(_mm256_mullo_epi32(top, iwy), _mm256_mullo_epi32(bottom, wy));
            let p = acc.as_mut_ptr().add(j) as *mut __m256i;
            _mm256_storeu_si256(p, _mm256_add_epi32(_mm256_loadu_si256(p), v));
        }
        j += 8;
    }
}

/// On other architectures the scalar reference does all the work.
#[cfg(not(target_arch = "x86_64"))]
pub fn accumulate_row_avx2(_job: &RowJob, _acc: &mut [u32]) -> usize {
    0
}
