//! The AVX2 SAD kernel: 32 translations of one grid row per load, 16-bit partial sums
//! spilled into the 32-bit totals every 256 pixels.
#![allow(unsafe_code)]

use std::arch::x86_64::*;

/// Pixels whose 16-bit partial sums cannot overflow: 256 × 255 < 65536.
const CHUNK: usize = 256;

/// Same contract as the scalar reference; the caller has checked the bounds
/// (`max(bases) + (ny − 1)·stride + 32 ≤ image.len()`) and that AVX2 is present.
pub(super) fn sad_grid(
    image: &[u8],
    stride: usize,
    bases: &[u32],
    refs: &[u8],
    nx: usize,
    ny: usize,
    out: &mut [u32],
) {
    // SAFETY: the caller (`sad_grid_with`) checked that the CPU has AVX2 and that every
    // 32-byte load at `base + j·stride` for j < ny lies inside `image`.
    unsafe { grid(image, stride, bases, refs, nx, ny, out) }
}

#[target_feature(enable = "avx2")]
unsafe fn grid(
    image: &[u8],
    stride: usize,
    bases: &[u32],
    refs: &[u8],
    nx: usize,
    ny: usize,
    out: &mut [u32],
) {
    let zero = _mm256_setzero_si256();
    let mut lanes = [0u16; 32];
    for j in 0..ny {
        let mut totals = [0u32; 32];
        for (chunk_bases, chunk_refs) in bases.chunks(CHUNK).zip(refs.chunks(CHUNK)) {
            let (mut lo, mut hi) = (zero, zero);
            for (&base, &r) in chunk_bases.iter().zip(chunk_refs) {
                // SAFETY: base + j·stride + 32 ≤ image.len(), checked by the caller.
                let c = unsafe {
                    _mm256_loadu_si256(
                        image.as_ptr().add(base as usize + j * stride) as *const __m256i
                    )
                };
                let rv = _mm256_set1_epi8(r as i8);
                let d = _mm256_sub_epi8(_mm256_max_epu8(c, rv), _mm256_min_epu8(c, rv));
                lo = _mm256_add_epi16(lo, _mm256_unpacklo_epi8(d, zero));
                hi = _mm256_add_epi16(hi, _mm256_unpackhi_epi8(d, zero));
            }
            // Unpacking works within 128-bit halves: `lo` holds bytes 0..8 and 16..24,
            // `hi` bytes 8..16 and 24..32.
            // SAFETY: `lanes` has room for two 32-byte stores.
            unsafe {
                _mm256_storeu_si256(lanes.as_mut_ptr() as *mut __m256i, lo);
                _mm256_storeu_si256(lanes.as_mut_ptr().add(16) as *mut __m256i, hi);
            }
            for (i, t) in totals.iter_mut().enumerate() {
                let lane = match i {
                    0..8 => i,
                    8..16 => 16 + i - 8,
                    16..24 => 8 + i - 16,
                    _ => 24 + i - 24,
                };
                *t += u32::from(lanes[lane]);
            }
        }
        for (o, t) in out[j * nx..(j + 1) * nx].iter_mut().zip(totals) {
            *o += t;
        }
    }
}
