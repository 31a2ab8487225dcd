//! The AVX2 SAD kernel: 32 translations of one grid row per load, 16-bit partial sums
//! spilled into the 32-bit totals every 256 pixels.
#![allow(unsafe_code)]

use super::{CHUNK, Grid};
use std::arch::x86_64::*;

/// Same contract as the scalar reference; the caller has checked the bounds
/// (`max(bases) + (ny − 1)·stride + 32 ≤ image.len()`) and that AVX2 is present.
pub(super) fn sad_grid(grid: &Grid, out: &mut [u32]) {
    // SAFETY: the caller (`sad_grid_with`) checked that the CPU has AVX2 and that every
    // 32-byte read at `base + j·stride` for j < ny lies inside `image`.
    unsafe { grid_rows(grid, out) }
}

#[target_feature(enable = "avx2")]
unsafe fn grid_rows(grid: &Grid, out: &mut [u32]) {
    let Grid {
        image,
        stride,
        bases,
        refs,
        nx,
        ny,
        cap,
    } = *grid;
    let cap = _mm256_set1_epi8(cap as i8);
    // Two grid rows per pass share each pixel's broadcast and loop; an odd last row
    // repeats itself (its second sum is dropped).
    for j in (0..ny).step_by(2) {
        let pair = j + 1 < ny;
        let j2 = if pair { j + 1 } else { j };
        let mut totals = [[0u32; 32]; 2];
        for (chunk_bases, chunk_refs) in bases.chunks(CHUNK).zip(refs.chunks(CHUNK)) {
            let zero = _mm256_setzero_si256();
            let mut acc = [zero; 4];
            for (&base, &r) in chunk_bases.iter().zip(chunk_refs) {
                // SAFETY: base + j2·stride + 32 ≤ image.len() (j2 < ny), checked by the
                // caller.
                let (c0, c1) = unsafe {
                    let p = image.as_ptr().add(base as usize);
                    (
                        _mm256_loadu_si256(p.add(j * stride) as *const __m256i),
                        _mm256_loadu_si256(p.add(j2 * stride) as *const __m256i),
                    )
                };
                let rv = _mm256_set1_epi8(r as i8);
                let d0 = _mm256_sub_epi8(_mm256_max_epu8(c0, rv), _mm256_min_epu8(c0, rv));
                let d1 = _mm256_sub_epi8(_mm256_max_epu8(c1, rv), _mm256_min_epu8(c1, rv));
                let (d0, d1) = (_mm256_min_epu8(d0, cap), _mm256_min_epu8(d1, cap));
                acc[0] = _mm256_add_epi16(acc[0], _mm256_unpacklo_epi8(d0, zero));
                acc[1] = _mm256_add_epi16(acc[1], _mm256_unpackhi_epi8(d0, zero));
                acc[2] = _mm256_add_epi16(acc[2], _mm256_unpacklo_epi8(d1, zero));
                acc[3] = _mm256_add_epi16(acc[3], _mm256_unpackhi_epi8(d1, zero));
            }
            for (row, total) in totals.iter_mut().enumerate() {
                spill(acc[2 * row], acc[2 * row + 1], total);
            }
        }
        for (o, t) in out[j * nx..(j + 1) * nx].iter_mut().zip(totals[0]) {
            *o += t;
        }
        if pair {
            for (o, t) in out[j2 * nx..(j2 + 1) * nx].iter_mut().zip(totals[1]) {
                *o += t;
            }
        }
    }
}

/// Adds the 16-bit partial sums of one grid row into its totals. Unpacking works within
/// 128-bit halves: `lo` holds translations 0..8 and 16..24, `hi` 8..16 and 24..32.
#[target_feature(enable = "avx2")]
fn spill(lo: __m256i, hi: __m256i, totals: &mut [u32; 32]) {
    let mut lanes = [0u16; 32];
    // SAFETY: `lanes` has room for two 32-byte stores.
    unsafe {
        _mm256_storeu_si256(lanes.as_mut_ptr() as *mut __m256i, lo);
        _mm256_storeu_si256(lanes.as_mut_ptr().add(16) as *mut __m256i, hi);
    }
    for (i, t) in totals.iter_mut().enumerate() {
        let lane = match i {
            8..16 => i + 8,
            16..24 => i - 8,
            _ => i,
        };
        *t += u32::from(lanes[lane]);
    }
}
