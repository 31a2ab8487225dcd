//! SAD kernels shared by the relative search and the registry's absolute search: for a set of
//! reference pixels, each with an intensity and a base address in an image, the sums of
//! absolute differences over a grid of `nx × ny` translations, the x translation innermost
//! so that every pixel reads contiguous bytes (the paper's loop-order shuffle).
//!
//! One scalar reference ([`sad_grid_scalar`]) and SIMD versions (AVX2 on x86-64, chosen at
//! run time; NEON on aarch64), which must give exactly the same sums: property tests
//! compare them over random images, pixel sets and grid sizes. The environment variable
//! `GROUNDTRACK_FORCE_SCALAR` forces the reference everywhere (CI runs the tests so).

use std::sync::OnceLock;

use thiserror::Error;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "aarch64")]
mod neon;

/// The widest grid row a kernel computes in one pass.
pub const MAX_NX: usize = 32;

/// Pixels a SIMD kernel adds in 16-bit partial sums before it spills them into the 32-bit
/// totals: 256 × 255 < 65536, so they cannot overflow.
const CHUNK: usize = 256;

/// Bytes a kernel may read from each row start: the SIMD kernels load 32 at a time.
pub const ROW_READ: usize = 32;

/// The implementations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// The reference.
    Scalar,
    /// x86-64 with AVX2.
    Avx2,
    /// aarch64 with NEON.
    Neon,
}

/// The kernel this process uses: the best the CPU has, unless `GROUNDTRACK_FORCE_SCALAR`
/// is set. Decided once.
pub fn active_kernel() -> Kernel {
    static ACTIVE: OnceLock<Kernel> = OnceLock::new();
    *ACTIVE.get_or_init(|| {
        if std::env::var_os("GROUNDTRACK_FORCE_SCALAR").is_some() {
            return Kernel::Scalar;
        }
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            return Kernel::Avx2;
        }
        #[cfg(target_arch = "aarch64")]
        if std::arch::is_aarch64_feature_detected!("neon") {
            return Kernel::Neon;
        }
        Kernel::Scalar
    })
}

/// Arguments a kernel cannot work with.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum KernelError {
    /// `bases` and `refs` differ in length, `nx` is outside 1..=32, or `out` is too short.
    #[error("SAD grid: {0}")]
    Shape(&'static str),
    /// A read would go past the end of the image.
    #[error("SAD grid: base {base} reads past the image ({len} bytes)")]
    OutOfBounds {
        /// The largest base address.
        base: u32,
        /// The image length.
        len: usize,
    },
}

/// One SAD grid to compute: reference pixels (their intensities `refs` and base addresses
/// `bases` in `image`, whose rows are `stride` bytes apart) over `nx × ny` translations.
#[derive(Clone, Copy, Debug)]
pub struct Grid<'a> {
    /// The image searched.
    pub image: &'a [u8],
    /// Its row stride.
    pub stride: usize,
    /// Each reference pixel's address for translation (0, 0).
    pub bases: &'a [u32],
    /// Each reference pixel's intensity.
    pub refs: &'a [u8],
    /// Translations along a row (1..=32).
    pub nx: usize,
    /// Translations down the rows.
    pub ny: usize,
    /// Each absolute difference counts at most this much ([`IN_FULL`]: as it is). The
    /// absolute search caps them so that ground changed since teaching (a leaf) weighs no
    /// more at one translation than at another.
    pub cap: u8,
}

/// A [`Grid::cap`] that leaves every difference as it is.
pub const IN_FULL: u8 = u8::MAX;

impl Grid<'_> {
    fn check(&self, out: &[u32]) -> Result<(), KernelError> {
        let Grid {
            image,
            stride,
            bases,
            refs,
            nx,
            ny,
            cap: _,
        } = *self;
        if bases.len() != refs.len() {
            return Err(KernelError::Shape("bases and refs differ in length"));
        }
        if !(1..=MAX_NX).contains(&nx) || ny == 0 {
            return Err(KernelError::Shape("nx must be 1..=32 and ny at least 1"));
        }
        if out.len() < nx * ny {
            return Err(KernelError::Shape("out is shorter than nx·ny"));
        }
        let max = bases.iter().copied().max().unwrap_or(0);
        if max as usize + (ny - 1) * stride + ROW_READ > image.len() {
            return Err(KernelError::OutOfBounds {
                base: max,
                len: image.len(),
            });
        }
        Ok(())
    }
}

/// `out[j·nx + i] += Σ_n min(|refs[n] − image[bases[n] + j·stride + i]|, cap)` for `i < nx`,
/// `j < ny`, with the active kernel. Every base must leave `(ny − 1)·stride + 32` bytes
/// after it (the SIMD kernels read 32 bytes per row even when `nx` is smaller).
pub fn sad_grid(grid: &Grid, out: &mut [u32]) -> Result<(), KernelError> {
    sad_grid_with(active_kernel(), grid, out)
}

/// [`sad_grid`] with a chosen kernel (which falls back to the scalar one where the CPU
/// lacks it).
pub fn sad_grid_with(kernel: Kernel, grid: &Grid, out: &mut [u32]) -> Result<(), KernelError> {
    grid.check(out)?;
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 if is_x86_feature_detected!("avx2") => avx2::sad_grid(grid, out),
        #[cfg(target_arch = "aarch64")]
        Kernel::Neon if std::arch::is_aarch64_feature_detected!("neon") => {
            neon::sad_grid(grid, out)
        }
        _ => scalar(grid, out),
    }
    Ok(())
}

/// The scalar reference of [`sad_grid`].
pub fn sad_grid_scalar(grid: &Grid, out: &mut [u32]) -> Result<(), KernelError> {
    grid.check(out)?;
    scalar(grid, out);
    Ok(())
}

fn scalar(grid: &Grid, out: &mut [u32]) {
    let Grid {
        image,
        stride,
        bases,
        refs,
        nx,
        ny,
        cap,
    } = *grid;
    for j in 0..ny {
        let sums = &mut out[j * nx..(j + 1) * nx];
        for (&base, &r) in bases.iter().zip(refs) {
            let row = &image[base as usize + j * stride..][..nx];
            for (s, &c) in sums.iter_mut().zip(row) {
                *s += u32::from(c.abs_diff(r).min(cap));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    type Case = (Vec<u8>, usize, Vec<u32>, Vec<u8>, usize, usize, u8);

    fn case() -> impl Strategy<Value = Case> {
        let cap = prop_oneof![Just(IN_FULL), any::<u8>()];
        (8usize..80, 1usize..=MAX_NX, 1usize..20, 0usize..1200, cap).prop_flat_map(
            |(stride, nx, ny, n, cap)| {
                let rows = ny + 8;
                let len = rows * stride + ROW_READ;
                let max_base = (len - (ny - 1) * stride - ROW_READ) as u32;
                (
                    proptest::collection::vec(any::<u8>(), len),
                    Just(stride),
                    proptest::collection::vec(0..=max_base, n),
                    proptest::collection::vec(any::<u8>(), n),
                    Just(nx),
                    Just(ny),
                    Just(cap),
                )
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        /// Every kernel this machine has gives the reference's sums, element for element,
        /// up to the last byte of the image (tails, odd sizes, more than 256 pixels).
        #[test]
        fn simd_equals_scalar((image, stride, bases, refs, nx, ny, cap) in case()) {
            let grid = Grid { image: &image, stride, bases: &bases, refs: &refs, nx, ny, cap };
            let mut want = vec![7u32; nx * ny];
            sad_grid_scalar(&grid, &mut want).unwrap();
            for kernel in [Kernel::Avx2, Kernel::Neon, active_kernel()] {
                let mut got = vec![7u32; nx * ny];
                sad_grid_with(kernel, &grid, &mut got).unwrap();
                prop_assert_eq!(&got, &want, "{:?}", kernel);
            }
        }
    }

    /// The SIMD kernel is really the one in use (so that the property test above compares
    /// it), unless the scalar one is forced.
    #[test]
    fn the_best_kernel_is_chosen() {
        let best = || {
            #[cfg(target_arch = "aarch64")]
            return Kernel::Neon;
            #[cfg(target_arch = "x86_64")]
            if is_x86_feature_detected!("avx2") {
                return Kernel::Avx2;
            }
            #[allow(unreachable_code)]
            Kernel::Scalar
        };
        let forced = std::env::var_os("GROUNDTRACK_FORCE_SCALAR").is_some();
        let expected = if forced { Kernel::Scalar } else { best() };
        println!("kernel: {:?}", active_kernel());
        assert_eq!(active_kernel(), expected);
    }

    #[test]
    fn worst_case_sums_do_not_overflow() {
        // 2000 pixels all 255 away from a black image: 16-bit partial sums must spill.
        let image = vec![0u8; 64 * 40];
        let bases = vec![0u32; 2000];
        let refs = vec![255u8; 2000];
        let mut out = vec![0u32; 17 * 17];
        let grid = Grid {
            image: &image,
            stride: 64,
            bases: &bases,
            refs: &refs,
            nx: 17,
            ny: 17,
            cap: IN_FULL,
        };
        sad_grid(&grid, &mut out).unwrap();
        assert!(out.iter().all(|&v| v == 2000 * 255));
    }

    #[test]
    fn reads_past_the_image_are_refused() {
        let image = vec![0u8; 100];
        let mut out = vec![0u32; 4];
        let grid = |bases: &'static [u32], refs: &'static [u8]| Grid {
            image: &image,
            stride: 10,
            bases,
            refs,
            nx: 2,
            ny: 2,
            cap: IN_FULL,
        };
        let err = sad_grid(&grid(&[69], &[1]), &mut out).unwrap_err();
        assert!(matches!(err, KernelError::OutOfBounds { .. }));
        assert!(sad_grid(&grid(&[58], &[1]), &mut out).is_ok());
        assert!(sad_grid(&grid(&[0], &[1, 2]), &mut out).is_err());
    }
}
