//! Refining a group's motion below a pixel and a rotation step, starting from the SAD
//! search's minimum: a parabola per axis through the SAD surface, or Gauss–Newton on the
//! Catmull–Rom-interpolated frame (the default; decision 0006), which carries the
//! reference pixels' fractional Q9.7 positions into the estimate instead of rounding them
//! away.

use glam::DVec2;

use crate::group::{Found, Group, Window};
use crate::image::{LANES, PaddedImage};

/// A group's refined rigid motion about its centre: translation (pixels) and rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Motion {
    pub t: DVec2,
    pub theta: f64,
}

impl Motion {
    /// Standing.
    pub const NONE: Motion = Motion {
        t: DVec2::ZERO,
        theta: 0.0,
    };
}

/// The integer solution: prediction plus the best grid offset.
pub(crate) fn integer(found: &Found, prediction: DVec2, window: &Window, step_rad: f64) -> Motion {
    Motion {
        t: DVec2::new(
            prediction.x + f64::from(found.i as i32 - window.reach),
            prediction.y + f64::from(found.j as i32 - window.reach),
        ),
        theta: window.centre_rad + f64::from(found.k as i32 - window.turns) * step_rad,
    }
}

/// Offset of a parabola's vertex through three samples at −1, 0, 1 (within ±0.5).
fn vertex(minus: u32, mid: u32, plus: u32) -> f64 {
    let (a, b, c) = (f64::from(minus), f64::from(mid), f64::from(plus));
    let curvature = a - 2.0 * b + c;
    if curvature <= 0.0 {
        0.0
    } else {
        (0.5 * (a - c) / curvature).clamp(-0.5, 0.5)
    }
}

/// Parabola refinement on each axis of the SAD surface (none at the range's edge).
pub(crate) fn parabola(group: &Group, found: &Found, start: Motion, step_rad: f64) -> Motion {
    let s = &group.surface;
    let (i, j, k) = (found.i, found.j, found.k);
    let di = if i > 0 && i + 1 < s.n {
        vertex(s.at(i - 1, j, k), found.best, s.at(i + 1, j, k))
    } else {
        0.0
    };
    let dj = if j > 0 && j + 1 < s.n {
        vertex(s.at(i, j - 1, k), found.best, s.at(i, j + 1, k))
    } else {
        0.0
    };
    let dk = if k > 0 && k + 1 < s.steps {
        vertex(s.at(i, j, k - 1), found.best, s.at(i, j, k + 1))
    } else {
        0.0
    };
    Motion {
        t: start.t + DVec2::new(di, dj),
        theta: start.theta + dk * step_rad,
    }
}

/// What the refinement expects before looking: the last frame's motion, and how much each
/// parameter (x, y, rotation, scale) may change in a frame, as weights
/// `σ_residual² / σ_change²` on the squared change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Prior {
    pub motion: Motion,
    pub weights: [f64; 4],
}

impl Prior {
    /// A prior around `motion`: residual noise of about 5 DN; a frame's motion changes by
    /// about 0.2 px, 0.0003 rad (the steering servos turn the vehicle that fast at most
    /// near cruise speed) and 0.002 in scale.
    pub fn around(motion: Motion) -> Prior {
        let noise2 = 25.0;
        Prior {
            motion,
            weights: [noise2 / 0.04, noise2 / 0.04, noise2 / 9e-8, noise2 / 4e-6],
        }
    }
}

/// Gauss–Newton iterations at most. The reference pixels are column extremes, where the
/// image is curved rather than sloped, so the first-order model converges only linearly
/// (each step about half the last); six bring it within a few thousandths of a pixel.
const MAX_ITERATIONS: usize = 6;

/// Residuals beyond this (DN) count less (Huber), so that pixels whose floor changed or
/// that sit on a moving edge do not pull the estimate.
const HUBER_DN: f32 = 12.0;

/// Gauss–Newton on `Σ ρ(C((1 + σ)·R(θ)(T − O) + O + t) − I)` over the pixels of
/// `groups`, with Catmull–Rom `C`, for one motion about `centre`, starting from `start`. The
/// floor is one rigid plane, so both groups share the motion: fitting them together uses
/// every pixel's lever arm for the rotation. The scale σ follows the camera's height as
/// the floor's unevenness rocks the vehicle (about ±0.5 %): left out, it misaligns the
/// pixels far from the centre by up to a pixel and the fit turns jumpy. `None` when the fit
/// ends more than a pixel or `max_turn_rad` from `start`. Returns the motion, the scale
/// change and the final robust cost (mean Huber loss per pixel). `pixels` is scratch space
/// (kept by the caller).
pub(crate) fn gradient(
    groups: &[Group],
    centre: DVec2,
    img: &PaddedImage,
    start: Motion,
    prior: &Prior,
    max_turn_rad: f64,
    pixels: &mut FitPixels,
) -> Option<(Motion, f64, f64)> {
    pixels.fill(groups, centre);
    let pixels = &*pixels;
    let mut m = start;
    let mut scale = 0.0f64;
    let mut cost = f64::INFINITY;
    for _ in 0..MAX_ITERATIONS {
        let (s, c) = m.theta.sin_cos();
        let k = (1.0 + scale) as f32;
        let (s, c) = (s as f32, c as f32);
        let (tx, ty) = ((centre.x + m.t.x) as f32, (centre.y + m.t.y) as f32);
        let warp = Warp { c, s, k, tx, ty };
        let Normal { h, mut g, loss } = normal_equations(pixels, img, &warp);
        cost = loss / pixels.count.max(1) as f64;
        // The prior pulls each parameter toward the predicted motion, with a weight that
        // only matters where the texture says little (along wood grain, say).
        let offsets = [
            m.t.x - prior.motion.t.x,
            m.t.y - prior.motion.t.y,
            m.theta - prior.motion.theta,
            scale,
        ];
        // Unpack the upper triangle (row by row) into the full symmetric matrix.
        let mut full = [[0.0f64; 4]; 4];
        let upper = (0..4).flat_map(|a| (a..4).map(move |b| (a, b)));
        for ((a, b), v) in upper.zip(h) {
            full[a][b] = v;
            full[b][a] = v;
        }
        for (a, (row, ga)) in full.iter_mut().zip(g.iter_mut()).enumerate() {
            row[a] += prior.weights[a];
            *ga += prior.weights[a] * offsets[a];
        }
        let d = solve(full, g)?;
        // Damped: no step beyond half a pixel or half the allowed turn.
        let damp = (d[0].abs().max(d[1].abs()) / 0.5)
            .max(d[2].abs() / (0.5 * max_turn_rad))
            .max(1.0);
        m.t.x -= d[0] / damp;
        m.t.y -= d[1] / damp;
        m.theta -= d[2] / damp;
        scale -= d[3] / damp;
        // Converged well below the noise (a few hundredths of a pixel).
        if damp == 1.0 && d[0].abs() < 2e-3 && d[1].abs() < 2e-3 && d[2].abs() < 1e-5 {
            break;
        }
    }
    // Within a pixel and a rotation step of the start; beyond, the linearization misleads.
    if (m.t.x - start.t.x).abs() > 1.0
        || (m.t.y - start.t.y).abs() > 1.0
        || (m.theta - start.theta).abs() > max_turn_rad
        || scale.abs() > 0.02
    {
        return None;
    }
    Some((m, scale, cost))
}

/// The motion a fit iteration linearizes at, as the warp of a pixel's offset `d` from the
/// centre: `k·R·d + (tx, ty)`, `R` with cosine `c` and sine `s`.
struct Warp {
    c: f32,
    s: f32,
    k: f32,
    tx: f32,
    ty: f32,
}

/// The fit's normal equations at one motion: the upper triangle of `JᵀWJ` row by row, the
/// gradient `JᵀWr` and the summed Huber loss.
struct Normal {
    h: [f64; 10],
    g: [f64; 4],
    loss: f64,
}

/// [`accumulate`] with AVX2 where the CPU has it (the kernel in use is AVX2): the same
/// arithmetic in eight lanes instead of four, no fused multiply-adds, so the same result
/// bit for bit.
fn normal_equations(pixels: &FitPixels, img: &PaddedImage, warp: &Warp) -> Normal {
    #[cfg(target_arch = "x86_64")]
    if crate::kernels::active_kernel() == crate::kernels::Kernel::Avx2 {
        #[allow(unsafe_code)]
        // SAFETY: the active kernel is AVX2 only on a CPU that has it.
        return unsafe { accumulate_avx2(pixels, img, warp) };
    }
    accumulate(pixels, img, warp)
}

/// [`accumulate`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn accumulate_avx2(pixels: &FitPixels, img: &PaddedImage, warp: &Warp) -> Normal {
    accumulate(pixels, img, warp)
}

/// The normal equations over every pixel, [`LANES`] at a time.
#[inline(always)]
fn accumulate(pixels: &FitPixels, img: &PaddedImage, warp: &Warp) -> Normal {
    let Warp { c, s, k, tx, ty } = *warp;
    let mut h = [0.0f64; 10];
    let mut g = [0.0f64; 4];
    let mut loss = 0.0f64;
    // f32 within blocks of 64 pixels (exact enough), f64 across them.
    for block in pixels.lanes.chunks(64 / LANES) {
        let mut hc = [[0.0f32; LANES]; 10];
        let mut gc = [[0.0f32; LANES]; 4];
        let mut lc = [0.0f32; LANES];
        for p in block {
            let (mut rx, mut ry) = ([0.0f32; LANES], [0.0f32; LANES]);
            let (mut sx, mut sy) = ([0.0f32; LANES], [0.0f32; LANES]);
            for l in 0..LANES {
                rx[l] = c * p.dx[l] - s * p.dy[l];
                ry[l] = s * p.dx[l] + c * p.dy[l];
                sx[l] = k * rx[l] + tx;
                sy[l] = k * ry[l] + ty;
            }
            let [v, gx, gy] = img.sample_lanes_with_gradient(&sx, &sy);
            // Residuals, Huber weights and the Jacobian, lane by lane.
            let (mut r, mut w) = ([0.0f32; LANES], [0.0f32; LANES]);
            let mut j = [[0.0f32; LANES]; 4];
            for l in 0..LANES {
                r[l] = v[l] - p.reference[l];
                let a = r[l].abs();
                // Lanes past the last pixel weigh nothing.
                w[l] = (HUBER_DN / a).min(1.0) * p.weight[l];
                let e = if a <= HUBER_DN {
                    0.5 * r[l] * r[l]
                } else {
                    HUBER_DN * (a - 0.5 * HUBER_DN)
                };
                lc[l] += e * p.weight[l];
                j[0][l] = gx[l];
                j[1][l] = gy[l];
                j[2][l] = k * (gy[l] * rx[l] - gx[l] * ry[l]);
                j[3][l] = gx[l] * rx[l] + gy[l] * ry[l];
            }
            let mut idx = 0;
            for a in 0..4 {
                for l in 0..LANES {
                    gc[a][l] += w[l] * j[a][l] * r[l];
                }
                for b in a..4 {
                    for l in 0..LANES {
                        hc[idx][l] += w[l] * j[a][l] * j[b][l];
                    }
                    idx += 1;
                }
            }
        }
        let sum = |lanes: &[f32; LANES]| lanes.iter().map(|&v| f64::from(v)).sum::<f64>();
        for (acc, v) in h.iter_mut().zip(&hc) {
            *acc += sum(v);
        }
        for (acc, v) in g.iter_mut().zip(&gc) {
            *acc += sum(v);
        }
        loss += sum(&lc);
    }
    Normal { h, g, loss }
}

/// [`LANES`] of the refinement's pixels: offsets from the centre, references, and a weight
/// of 1, or 0 for the lanes past the last pixel.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Lanes {
    dx: [f32; LANES],
    dy: [f32; LANES],
    reference: [f32; LANES],
    weight: [f32; LANES],
}

/// The pixels the refinement fits, [`LANES`] at a time: the caller keeps them, so that a
/// frame allocates nothing.
#[derive(Clone, Debug, Default)]
pub(crate) struct FitPixels {
    lanes: Vec<Lanes>,
    count: usize,
}

impl FitPixels {
    /// Every pixel of `groups`, as offsets from `centre`.
    fn fill(&mut self, groups: &[Group], centre: DVec2) {
        self.count = groups.iter().map(Group::len).sum();
        self.lanes.clear();
        self.lanes
            .resize(self.count.div_ceil(LANES), Lanes::default());
        let all = groups
            .iter()
            .flat_map(|g| (0..g.len()).map(move |n| (g, n)));
        for (i, (g, n)) in all.enumerate() {
            let d = g.position(n) - centre;
            let lanes = &mut self.lanes[i / LANES];
            let l = i % LANES;
            lanes.dx[l] = d.x as f32;
            lanes.dy[l] = d.y as f32;
            lanes.reference[l] = f32::from(g.intensity[n]);
            lanes.weight[l] = 1.0;
        }
    }
}

/// Solves a small symmetric positive definite system by Cholesky; `None` when singular.
fn solve<const N: usize>(a: [[f64; N]; N], b: [f64; N]) -> Option<[f64; N]> {
    let mut l = [[0.0f64; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let sum: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] - sum;
                if d.is_nan() || d <= 1e-12 {
                    return None;
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = (a[i][j] - sum) / l[j][j];
            }
        }
    }
    let mut y = [0.0f64; N];
    for i in 0..N {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0f64; N];
    for i in (0..N).rev() {
        x[i] = (y[i] - (i + 1..N).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::GrayImage;

    /// The fit's sums are the same bit for bit in eight lanes (AVX2) as in four, over a
    /// last block of lanes only partly filled.
    #[test]
    fn the_normal_equations_do_not_depend_on_the_lanes() {
        let data: Vec<u8> = (0..96 * 80u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 9) as u8)
            .collect();
        let mut img = PaddedImage::new(96, 80, 8);
        img.load(&GrayImage::new(96, 80, 96, &data).unwrap());
        let count: usize = 203;
        let mut pixels = FitPixels {
            lanes: vec![Lanes::default(); count.div_ceil(LANES)],
            count,
        };
        for i in 0..count {
            let h = (i as u32).wrapping_mul(2246822519);
            let lanes = &mut pixels.lanes[i / LANES];
            let l = i % LANES;
            lanes.dx[l] = (h % 9000) as f32 / 100.0 - 45.0;
            lanes.dy[l] = (h / 9000 % 7000) as f32 / 100.0 - 35.0;
            lanes.reference[l] = (h % 251) as f32;
            lanes.weight[l] = 1.0;
        }
        let warp = Warp {
            c: 0.9998,
            s: 0.02,
            k: 1.003,
            tx: 48.3,
            ty: 40.7,
        };
        let four = accumulate(&pixels, &img, &warp);
        let best = normal_equations(&pixels, &img, &warp);
        println!("kernel {:?}", crate::kernels::active_kernel());
        assert_eq!(four.h.map(f64::to_bits), best.h.map(f64::to_bits));
        assert_eq!(four.g.map(f64::to_bits), best.g.map(f64::to_bits));
        assert_eq!(four.loss.to_bits(), best.loss.to_bits());
        assert!(four.loss > 0.0 && four.h[0] > 0.0);
    }

    #[test]
    fn parabola_vertex_and_solver() {
        assert_eq!(vertex(10, 0, 10), 0.0);
        assert!((vertex(12, 2, 4) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(vertex(5, 5, 5), 0.0);
        let x = solve(
            [[4.0, 2.0, 0.0], [2.0, 3.0, 1.0], [0.0, 1.0, 2.0]],
            [2.0, 1.0, 3.0],
        )
        .unwrap();
        let back = [
            4.0 * x[0] + 2.0 * x[1],
            2.0 * x[0] + 3.0 * x[1] + x[2],
            x[1] + 2.0 * x[2],
        ];
        assert!(
            back.iter()
                .zip([2.0, 1.0, 3.0])
                .all(|(a, b)| (a - b).abs() < 1e-12)
        );
        assert!(solve([[0.0; 3]; 3], [1.0; 3]).is_none());
    }
}
