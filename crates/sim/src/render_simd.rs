//! The SIMD kernel of the camera renderer's fast path: one exposure sub-step of one image
//! row, bilinear-sampled from a texture of any size and added to the row's accumulator,
//! eight pixels at a time with AVX2 gathers. A power-of-two tile wraps with a mask, any
//! other with a remainder taken through a float reciprocal and corrected by one. It
//! computes exactly what the scalar reference in [`super::camera`] computes (same float
//! operations in the same order, same integer weights); a test renders with both and
//! compares every byte. The frame's exposure (light, noise, rounding to 8 bits) is one loop
//! compiled twice, for AVX2 and for the baseline, and so is the rest of a band's work
//! ([`with_kernel`]).
//!
//! The choice is a [`Kernel`], made on the thread that asks for a frame and handed to the
//! threads that render its bands: AVX2 when the CPU has it, unless the environment variable
//! `GROUNDTRACK_FORCE_SCALAR` is set (CI runs the tests once more that way) or the thread is
//! inside [`with_scalar_only`].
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

/// Which code renders: the AVX2 kernels or the scalar reference. Chosen on the thread that
/// asks for a frame ([`Kernel::current`]) and handed to the threads that render its bands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// The AVX2 kernels (the CPU has AVX2 and they are not switched off).
    Avx2,
    /// The scalar reference, and the loops compiled for the baseline.
    Scalar,
}

impl Kernel {
    /// AVX2 when the CPU has it, unless `GROUNDTRACK_FORCE_SCALAR` is set or this thread is
    /// inside [`with_scalar_only`].
    pub fn current() -> Kernel {
        if avx2_enabled() && !SCALAR_ONLY.with(Cell::get) {
            Kernel::Avx2
        } else {
            Kernel::Scalar
        }
    }
}

/// Runs `f` compiled for AVX2 when `kernel` says so (the loops it inlines then run eight
/// lanes wide), else as it is.
#[inline(always)]
pub fn with_kernel<R>(kernel: Kernel, f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if kernel == Kernel::Avx2 && avx2_enabled() {
        #[target_feature(enable = "avx2")]
        fn avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: AVX2 is present (checked just above).
        return unsafe { avx2(f) };
    }
    f()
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

/// The light and the sensor of one frame, for [`expose_row`].
#[derive(Clone, Copy, Debug)]
pub struct Exposure {
    /// The light's gain this frame (flicker, drift).
    pub light_gain: f32,
    /// The light's offset this frame, DN.
    pub light_offset: f32,
    /// The read noise's variance, DN².
    pub read2: f32,
    /// The shot noise's variance per DN of signal.
    pub shot: f32,
}

/// One row's illumination, noise and quantization: radiance × gain under this frame's
/// light, plus noise scaled to the signal, rounded to 8 bits. One loop compiled twice — with
/// AVX2 (eight lanes) for [`Kernel::Avx2`], else for the baseline (four) — and the same
/// float operations in the same order either way, so both give the same bytes.
pub fn expose_row(
    kernel: Kernel,
    out: &mut [u8],
    radiance: &[f32],
    gains: &[f32],
    noise: &[f32],
    e: Exposure,
) {
    #[cfg(target_arch = "x86_64")]
    if kernel == Kernel::Avx2 && avx2_enabled() {
        // SAFETY: AVX2 is present (checked just above).
        unsafe { expose_row_avx2(out, radiance, gains, noise, e) };
        return;
    }
    expose_row_body(out, radiance, gains, noise, e);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn expose_row_avx2(out: &mut [u8], radiance: &[f32], gains: &[f32], noise: &[f32], e: Exposure) {
    expose_row_body(out, radiance, gains, noise, e);
}

#[inline(always)]
fn expose_row_body(out: &mut [u8], radiance: &[f32], gains: &[f32], noise: &[f32], e: Exposure) {
    for (((o, &r), &g), &z) in out.iter_mut().zip(radiance).zip(gains).zip(noise) {
        let signal = (r * g * e.light_gain + e.light_offset).max(0.0);
        let value = signal + z * (e.read2 + e.shot * signal).sqrt();
        *o = to_fixed_8(value.clamp(0.0, 255.0) / 256.0) as u8;
    }
}

/// Rounds `x × 256` to an integer without a float-to-int conversion instruction, so that
/// loops over it vectorize: adding 1.5·2²³ puts the rounded value in the low mantissa bits.
/// Exact for |x × 256| < 2²².
#[inline(always)]
pub(super) fn to_fixed_8(x: f32) -> i32 {
    const MAGIC: f32 = 12_582_912.0;
    ((x * 256.0 + MAGIC).to_bits() as i32) - MAGIC.to_bits() as i32
}

/// How texel indices wrap around the tile along one axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    /// A power-of-two side: `i & mask` (the mask is side − 1).
    Mask(u32),
    /// Indices known to lie below twice the side (the frame spans less than half the
    /// tile): one subtraction, `i − side` from `side` on.
    Fold(u32),
    /// Any side and any index: `i % side`.
    Modulo(u32),
}

impl Wrap {
    /// The wrapped index, as the SIMD kernel computes it (an index beyond a fold's range,
    /// which the renderer never makes, is held at the last texel so that no read strays).
    #[inline(always)]
    pub fn apply(self, i: u32) -> u32 {
        match self {
            Wrap::Mask(mask) => i & mask,
            Wrap::Fold(side) if i >= side => (i - side).min(side - 1),
            Wrap::Fold(_) => i,
            Wrap::Modulo(side) => i % side,
        }
    }

    /// The largest index it wraps to.
    pub fn last(self) -> u32 {
        match self {
            Wrap::Mask(mask) => mask,
            Wrap::Fold(side) | Wrap::Modulo(side) => side.saturating_sub(1),
        }
    }
}

/// One row's inputs for [`accumulate_row`].
pub struct RowJob<'a> {
    /// Undistorted pixel offsets of the row.
    pub xu: &'a [f32],
    /// Undistorted pixel offsets of the row.
    pub yu: &'a [f32],
    /// Texel-coordinate map: `t = o + a·xu + b·yu` for x and y.
    pub map: [f32; 6],
    /// How column and row indices wrap around the tile.
    pub wrap: (Wrap, Wrap),
    /// Each texel's four bilinear neighbours as one word (row stride `stride`).
    pub quads: &'a [u32],
    /// Row stride of `quads` (the tile's width).
    pub stride: usize,
}

/// With [`Kernel::Avx2`], adds the row's samples into `acc` for the first `8·⌊n/8⌋` pixels
/// and returns how many pixels it did; the caller does the rest with the scalar reference.
///
/// # Panics
/// Never; if the texel buffer is too small for the tile it does nothing and returns 0.
#[cfg(target_arch = "x86_64")]
pub fn accumulate_row(kernel: Kernel, job: &RowJob, acc: &mut [u32]) -> usize {
    let n = job.xu.len().min(job.yu.len()).min(acc.len()) / 8 * 8;
    let (lx, ly) = (job.wrap.0.last(), job.wrap.1.last());
    // The number of words the largest index reads into.
    let max_index = ly as usize * job.stride + lx as usize + 1;
    // A side of 0 or 1 has nothing to wrap to; the remainder's estimate needs ≥ 2.
    let side_fits = |w: Wrap| !matches!(w, Wrap::Fold(s) | Wrap::Modulo(s) if s < 2);
    if kernel != Kernel::Avx2
        || !avx2_enabled()
        || !side_fits(job.wrap.0)
        || !side_fits(job.wrap.1)
        || job.quads.len() < max_index
        || job.stride > i32::MAX as usize / 2
    {
        return 0;
    }
    // SAFETY: AVX2 is present (`avx2_enabled`, checked just above). Every gather reads the
    // word at `iy·stride + ix`, with `ix ≤ lx` and `iy ≤ ly` after wrapping (a mask by
    // construction, a fold or remainder held there by an unsigned minimum), so the largest
    // word read is at `ly·stride + lx < max_index ≤ quads.len()`.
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
    let (vox, vax, vbx) = (_mm256_set1_ps(ox), _mm256_set1_ps(ax), _mm256_set1_ps(bx));
    let (voy, vay, vby) = (_mm256_set1_ps(oy), _mm256_set1_ps(ay), _mm256_set1_ps(by));
    let (v256f, vmagic) = (_mm256_set1_ps(256.0), _mm256_set1_ps(MAGIC));
    let vmagic_bits = _mm256_set1_epi32(MAGIC.to_bits() as i32);
    let (wrap_x, wrap_y) = (Lanes::new(job.wrap.0), Lanes::new(job.wrap.1));
    let vstride = _mm256_set1_epi32(job.stride as i32);
    let (v255, v256) = (_mm256_set1_epi32(0xff), _mm256_set1_epi32(256));
    let base = job.quads.as_ptr() as *const i32;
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
            let ix = wrap_x.apply(_mm256_srli_epi32(tx, 8));
            let iy = wrap_y.apply(_mm256_srli_epi32(ty, 8));
            let idx = _mm256_add_epi32(_mm256_mullo_epi32(iy, vstride), ix);
            let wx = _mm256_and_si256(tx, v255);
            let wy = _mm256_and_si256(ty, v255);
            // One gather of the four neighbours: a gather costs more than all the
            // arithmetic around it (on Zen 2, two of them were three quarters of the time).
            let q = _mm256_i32gather_epi32::<4>(base, idx);
            let t00 = _mm256_and_si256(q, v255);
            let t10 = _mm256_and_si256(_mm256_srli_epi32(q, 8), v255);
            let t01 = _mm256_and_si256(_mm256_srli_epi32(q, 16), v255);
            let t11 = _mm256_srli_epi32(q, 24);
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

/// A [`Wrap`] with its constants in vector registers.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Lanes {
    wrap: Wrap,
    /// The mask, or the side.
    n: std::arch::x86_64::__m256i,
    /// The last index (side − 1).
    last: std::arch::x86_64::__m256i,
    /// 1 / side, for the remainder.
    inv: std::arch::x86_64::__m256,
}

#[cfg(target_arch = "x86_64")]
impl Lanes {
    #[target_feature(enable = "avx2")]
    fn new(wrap: Wrap) -> Self {
        use std::arch::x86_64::*;
        let n = match wrap {
            Wrap::Mask(n) | Wrap::Fold(n) | Wrap::Modulo(n) => n,
        };
        Lanes {
            wrap,
            n: _mm256_set1_epi32(n as i32),
            last: _mm256_set1_epi32(wrap.last() as i32),
            inv: _mm256_set1_ps(1.0 / n.max(1) as f32),
        }
    }

    /// [`Wrap::apply`] on eight indices below 2²⁴.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn apply(self, i: std::arch::x86_64::__m256i) -> std::arch::x86_64::__m256i {
        use std::arch::x86_64::*;
        let (n, zero) = (self.n, _mm256_setzero_si256());
        match self.wrap {
            Wrap::Mask(_) => _mm256_and_si256(i, n),
            Wrap::Fold(_) => {
                // i ≥ n: take n away (the compare is signed; indices are below 2²⁴).
                let over = _mm256_cmpgt_epi32(n, i);
                _mm256_min_epu32(_mm256_sub_epi32(i, _mm256_andnot_si256(over, n)), self.last)
            }
            Wrap::Modulo(_) => {
                // The float quotient of i < 2²⁴ by n ≥ 2 is off by at most one (its
                // relative error is below 2⁻²³), so one correction each way makes the
                // remainder exact: the same as the scalar `%`.
                let q = _mm256_cvttps_epi32(_mm256_mul_ps(_mm256_cvtepi32_ps(i), self.inv));
                let r = _mm256_sub_epi32(i, _mm256_mullo_epi32(q, n));
                let r = _mm256_add_epi32(r, _mm256_and_si256(_mm256_cmpgt_epi32(zero, r), n));
                let r = _mm256_sub_epi32(r, _mm256_andnot_si256(_mm256_cmpgt_epi32(n, r), n));
                _mm256_min_epu32(r, self.last)
            }
        }
    }
}

/// On other architectures the scalar reference does all the work.
#[cfg(not(target_arch = "x86_64"))]
pub fn accumulate_row(_kernel: Kernel, _job: &RowJob, _acc: &mut [u32]) -> usize {
    0
}
