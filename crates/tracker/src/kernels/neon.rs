//! The NEON SAD kernel: two 16-byte loads per grid row cover 32 translations; absolute
//! differences are widened into 16-bit partial sums, spilled every 256 pixels.
#![allow(unsafe_code)]

use super::{CHUNK, Grid};
use std::arch::aarch64::*;

/// Same contract as the scalar reference; the caller has checked the bounds
/// (`max(bases) + (ny − 1)·stride + 32 ≤ image.len()`) and that NEON is present.
pub(super) fn sad_grid(grid: &Grid, out: &mut [u32]) {
    // SAFETY: the caller (`sad_grid_with`) checked that the CPU has NEON and that every
    // 32-byte read at `base + j·stride` for j < ny lies inside `image`.
    unsafe { grid_rows(grid, out) }
}

#[target_feature(enable = "neon")]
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
    let mut lanes = [0u16; 32];
    let cap = vdupq_n_u8(cap);
    for j in 0..ny {
        let mut totals = [0u32; 32];
        for (chunk_bases, chunk_refs) in bases.chunks(CHUNK).zip(refs.chunks(CHUNK)) {
            let mut acc = [vdupq_n_u16(0); 4];
            for (&base, &r) in chunk_bases.iter().zip(chunk_refs) {
                // SAFETY: base + j·stride + 32 ≤ image.len(), checked by the caller.
                let (c0, c1) = unsafe {
                    let p = image.as_ptr().add(base as usize + j * stride);
                    (vld1q_u8(p), vld1q_u8(p.add(16)))
                };
                let rv = vdupq_n_u8(r);
                let (d0, d1) = (vabdq_u8(c0, rv), vabdq_u8(c1, rv));
                let (d0, d1) = (vminq_u8(d0, cap), vminq_u8(d1, cap));
                acc[0] = vaddw_u8(acc[0], vget_low_u8(d0));
                acc[1] = vaddw_high_u8(acc[1], d0);
                acc[2] = vaddw_u8(acc[2], vget_low_u8(d1));
                acc[3] = vaddw_high_u8(acc[3], d1);
            }
            for (k, a) in acc.iter().enumerate() {
                // SAFETY: `lanes` has room for four 8-lane stores.
                unsafe { vst1q_u16(lanes.as_mut_ptr().add(8 * k), *a) };
            }
            for (t, &l) in totals.iter_mut().zip(&lanes) {
                *t += u32::from(l);
            }
        }
        for (o, t) in out[j * nx..(j + 1) * nx].iter_mut().zip(totals) {
            *o += t;
        }
    }
}
