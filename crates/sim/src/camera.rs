//! The simulated downward camera (method.md §1): bilinear sampling of the floor under the
//! camera pose, barrel distortion, camera-height jitter (scale), motion blur over the
//! exposure, LED fall-off with its flat-field reference, sensor read and shot noise, 8-bit
//! output.
//!
//! Image geometry: pixel `(u, v)` is sampled at image coordinates `(u, v)`; the optical axis
//! is at `c = (W/2, H/2)`. The floor point seen at image offset `q = p − c` (pixels) lies
//! at `(−q_x, +q_y) · mm_per_px` in the camera's (vehicle-aligned) frame: the image's −X
//! axis is the vehicle's forward direction and image +Y is the vehicle's left (a
//! reflection, because the camera looks down). [`expected_image_motion`] turns two camera
//! poses into the image motion of the `track` convention (ARCHITECTURE.md).

use std::ops::Range;

use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::floor::{Appearance, Blob, Finish, Floor, Phase, Region};
use crate::render_simd::{
    Exposure, Kernel, RowJob, Wrap, accumulate_row, expose_row, to_fixed_8, with_kernel,
};
use crate::texture::Texture;
use groundtrack_vehicle::Frame;
use groundtrack_vehicle::Pose2;

/// Everything about the simulated camera. [`CameraConfig::default`] is realistic (method.md §1
/// chosen values, and a modest flicker); [`CameraConfig::ideal`] turns every imperfection
/// off.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraConfig {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Ground size of one pixel at the nominal camera height.
    pub mm_per_px: f64,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// Exposure time; the motion during it blurs the image.
    pub exposure_ms: f64,
    /// Largest spacing, in pixels, between the sub-images averaged for motion blur.
    pub blur_step_px: f64,
    /// Signal gain: digital numbers per texel unit at the image centre.
    pub gain: f32,
    /// Read noise, standard deviation in digital numbers.
    pub read_noise_dn: f32,
    /// Shot noise: variance in DN² per DN of signal.
    pub shot_noise_dn2_per_dn: f32,
    /// LED fall-off: fraction of the centre's illumination lost at the corners.
    pub led_falloff: f32,
    /// Barrel distortion: relative radial stretch at the corners.
    pub barrel_distortion: f32,
    /// Camera-height jitter: peak relative scale change.
    pub height_jitter: f64,
    /// The two frequencies of the height jitter, Hz (the floor's unevenness at speed).
    pub height_jitter_hz: [f64; 2],
    /// Brightness that changes from frame to frame (exposure flicker, LED ripple): each
    /// frame's signal is scaled by 1 plus a uniform draw within ±this.
    pub flicker_gain: f32,
    /// ... and shifted by a uniform draw within ±this many DN.
    pub flicker_offset_dn: f32,
    /// Brightness that drifts over seconds (sunlight under the shield, a sagging battery):
    /// the peak relative gain change ...
    pub drift_gain: f32,
    /// ... over this period, seconds.
    pub drift_period_s: f64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            width: 512,
            height: 480,
            mm_per_px: 0.390625,
            frame_rate_hz: 70.0,
            exposure_ms: 2.0,
            blur_step_px: 0.75,
            gain: 1.0,
            read_noise_dn: 2.0,
            shot_noise_dn2_per_dn: 0.05,
            led_falloff: 0.25,
            barrel_distortion: 0.005,
            height_jitter: 0.005,
            height_jitter_hz: [1.3, 2.7],
            // Modest, as a camera at fixed exposure under its own constant-current LEDs
            // shows: 1 % ripple and 1 DN of black level from frame to frame, 5 % over
            // 20 s as the battery sags or daylight leaks under the shield (decision 0018).
            flicker_gain: 0.01,
            flicker_offset_dn: 1.0,
            drift_gain: 0.05,
            drift_period_s: 20.0,
        }
    }
}

impl CameraConfig {
    /// A perfect camera: no noise, blur, fall-off, distortion or jitter.
    pub fn ideal() -> Self {
        CameraConfig {
            exposure_ms: 0.0,
            read_noise_dn: 0.0,
            shot_noise_dn2_per_dn: 0.0,
            led_falloff: 0.0,
            barrel_distortion: 0.0,
            height_jitter: 0.0,
            flicker_gain: 0.0,
            flicker_offset_dn: 0.0,
            drift_gain: 0.0,
            ..CameraConfig::default()
        }
    }

    /// Time between frames.
    pub fn frame_period_s(&self) -> f64 {
        1.0 / self.frame_rate_hz
    }

    /// Relative scale (1 = nominal height) at time `t_s`, for a jitter phase `phase`.
    pub fn height_scale(&self, t_s: f64, phase: f64) -> f64 {
        let [f1, f2] = self.height_jitter_hz;
        let tau = std::f64::consts::TAU;
        1.0 + self.height_jitter
            * (0.6 * (tau * f1 * t_s + phase).sin() + 0.4 * (tau * f2 * t_s + 2.0 * phase).sin())
    }

    /// Frame `seq`'s brightness as `(gain, offset DN)` applied to its signal: the slow
    /// drift times a draw of the flicker, from `seed` (the same for the same frame).
    pub fn brightness(&self, seq: u64, seed: u64) -> (f32, f32) {
        let t = seq as f64 / self.frame_rate_hz;
        let drift =
            self.drift_gain as f64 * (std::f64::consts::TAU * t / self.drift_period_s).sin();
        let mut rng =
            Pcg64Mcg::seed_from_u64(seed.wrapping_mul(0xA24B_AED4_963E_E407) ^ seq ^ 0x666c_6963);
        let mut draw = |half: f32| {
            if half > 0.0 {
                rng.random_range(-half..=half)
            } else {
                0.0
            }
        };
        let (flicker, offset) = (draw(self.flicker_gain), draw(self.flicker_offset_dn));
        ((1.0 + drift) as f32 * (1.0 + flicker), offset)
    }

    /// The LED illumination at pixel `(u, v)`, relative to the centre.
    pub fn illumination(&self, u: u32, v: u32) -> f32 {
        let (cx, cy) = (self.width as f32 / 2.0, self.height as f32 / 2.0);
        let r2 = ((u as f32 - cx).powi(2) + (v as f32 - cy).powi(2)) / (cx * cx + cy * cy);
        1.0 - self.led_falloff * r2
    }

    /// The flat-field reference image: what the camera shows, noise averaged out, of a
    /// uniform gray card of `level` DN at the centre. The tracker divides by it.
    pub fn flat_field(&self, level: f32) -> Frame {
        let mut frame = Frame::new(self.width, self.height);
        for v in 0..self.height {
            for u in 0..self.width {
                let i = (v * self.width + u) as usize;
                frame.data[i] = (level * self.gain * self.illumination(u, v))
                    .round()
                    .clamp(0.0, 255.0) as u8;
            }
        }
        frame
    }
}

/// The image motion between two camera poses in the `track` convention (ARCHITECTURE.md): a point
/// `p_f` of the image taken at `camera_f` lies at `R(θ)·(p_f − c) + c + (x_px, y_px)` in the
/// image taken at `camera_0`. Returns `(x_px, y_px, θ_rad)`.
pub fn expected_image_motion(
    camera_0: &Pose2,
    camera_f: &Pose2,
    mm_per_px: f64,
) -> (f64, f64, f64) {
    let d =
        DVec2::from_angle(-camera_0.theta_rad).rotate(camera_f.position() - camera_0.position());
    let px_per_m = 1000.0 / mm_per_px;
    (
        -d.x * px_per_m,
        d.y * px_per_m,
        -(camera_f.theta_rad - camera_0.theta_rad),
    )
}

/// Number of standard-normal samples in the noise table (a power of two).
const NORMALS: usize = 4096;

/// Rows of a band. A frame is rendered in bands of rows, in parallel on rayon's pool, each
/// from the floor to its 8-bit pixels (so its radiance stays in the core's cache): the
/// simulator's camera thread was the pipeline's bottleneck on one core.
const BAND_ROWS: usize = 32;

/// Noise-table indices taken from one 64-bit draw (12 bits each).
const INDICES_PER_DRAW: usize = 5;

/// Renders frames, in bands of rows on the current rayon pool (decision 0026); owns its
/// scratch buffers, one set a band.
pub struct CameraRenderer {
    config: CameraConfig,
    /// Gain × illumination per pixel.
    gain_map: Vec<f32>,
    /// The LEDs' reflections in a glossy surface, DN per pixel ([`glint_map`]).
    glints: Vec<f32>,
    /// Standard-normal samples, drawn once (an array: a masked index needs no bounds check).
    normals: Box<[f32; NORMALS]>,
    regions: Vec<Region>,
    blobs: Vec<Blob>,
    sub_maps: Vec<SubMap>,
    /// Each band's buffers.
    bands: Vec<BandScratch>,
    seed: u64,
}

/// One band's buffers: its radiance, its rows' sampling scratch, a row of noise.
#[derive(Default)]
struct BandScratch {
    /// Scene radiance of the band's rows before illumination and noise.
    radiance: Vec<f32>,
    rows: RowScratch,
    noise_row: Vec<f32>,
}

/// The affine map of one exposure sub-step: undistorted pixel offset `(xu, yu)` to world
/// millimetres relative to the frame's origin.
#[derive(Clone, Copy, Debug, Default)]
struct SubMap {
    ox: f32,
    oy: f32,
    xx: f32,
    xy: f32,
    yx: f32,
    yy: f32,
}

impl SubMap {
    #[inline(always)]
    fn apply(&self, xu: f32, yu: f32) -> (f32, f32) {
        (
            self.ox + self.xx * xu + self.xy * yu,
            self.oy + self.yx * xu + self.yy * yu,
        )
    }
}

/// A texture prepared for one frame: texel coordinates = `b + world_rel_mm × inv`.
#[derive(Clone, Copy)]
struct TexView<'a> {
    texture: &'a Texture,
    bx: f32,
    by: f32,
    inv_mm: f32,
    wrap: (Wrap, Wrap),
}

impl<'a> TexView<'a> {
    /// Prepares `texture` for a frame whose origin is `origin_mm` and whose points lie within
    /// `reach_mm` of it: the offset is reduced modulo the tile and lifted so that every
    /// texel coordinate of the frame is positive (truncation is then flooring).
    fn new(texture: &'a Texture, origin_mm: DVec2, reach_mm: f64) -> Self {
        let inv = 1.0 / texture.mm_per_texel();
        let reach = reach_mm * inv + 2.0;
        // Per axis: the base texel coordinate and how indices wrap. A power-of-two side
        // masks; a frame spanning less than half of another side is placed within its first
        // two periods, where one subtraction wraps; anything else takes a remainder.
        let axis = |origin_mm: f64, side: usize| {
            let s = side as f64;
            let phase = (origin_mm * inv - 0.5).rem_euclid(s);
            if side.is_power_of_two() {
                (phase + s * (reach / s).ceil(), Wrap::Mask(side as u32 - 1))
            } else if 2.0 * reach < s {
                let base = if phase >= reach { phase } else { phase + s };
                (base, Wrap::Fold(side as u32))
            } else {
                (phase + s * (reach / s).ceil(), Wrap::Modulo(side as u32))
            }
        };
        let (bx, wrap_x) = axis(origin_mm.x, texture.width());
        let (by, wrap_y) = axis(origin_mm.y, texture.height());
        TexView {
            texture,
            bx: bx as f32,
            by: by as f32,
            inv_mm: inv as f32,
            wrap: (wrap_x, wrap_y),
        }
    }

    #[inline(always)]
    fn sample_world(&self, wx: f32, wy: f32) -> f32 {
        self.sample(self.bx + wx * self.inv_mm, self.by + wy * self.inv_mm)
    }

    /// Bilinear sample at positive texel coordinates.
    #[inline(always)]
    fn sample(&self, tx: f32, ty: f32) -> f32 {
        let (ix, iy) = (tx as u32, ty as u32);
        let (ax, ay) = (tx - ix as f32, ty - iy as f32);
        let (ix, iy) = (
            self.wrap.0.apply(ix) as usize,
            self.wrap.1.apply(iy) as usize,
        );
        let stride = self.texture.padded_stride();
        let p = self.texture.padded();
        let i = iy * stride + ix;
        let (t0, t1) = match (p.get(i..i + 2), p.get(i + stride..i + stride + 2)) {
            (Some(a), Some(b)) => (a, b),
            _ => return 0.0,
        };
        let top = f32::from(t0[0]) + ax * (f32::from(t0[1]) - f32::from(t0[0]));
        let bottom = f32::from(t1[0]) + ax * (f32::from(t1[1]) - f32::from(t1[0]));
        top + ay * (bottom - top)
    }
}

impl CameraRenderer {
    /// A renderer for `config`; `seed` decides the sensor noise of every frame.
    pub fn new(config: CameraConfig, seed: u64) -> Self {
        let (w, h) = (config.width, config.height);
        let mut gain_map = Vec::with_capacity((w * h) as usize);
        for v in 0..h {
            for u in 0..w {
                gain_map.push(config.gain * config.illumination(u, v));
            }
        }
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x006e_6f69_7365);
        let normals = Box::new(std::array::from_fn(|_| {
            rng.sample::<f32, _>(StandardNormal)
        }));
        let glints = glint_map(config.width as usize, config.height as usize);
        CameraRenderer {
            config,
            gain_map,
            glints,
            normals,
            regions: Vec::new(),
            blobs: Vec::new(),
            sub_maps: Vec::new(),
            bands: Vec::new(),
            seed,
        }
    }

    /// The configuration it renders with.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Renders the floor seen along `exposure` (camera poses evenly spread over the
    /// exposure, in order; one pose for no blur) at relative scale `scale` into `out`.
    /// `seq` seeds this frame's noise.
    pub fn render(
        &mut self,
        floor: &Floor,
        phase: Phase,
        exposure: &[Pose2],
        scale: f64,
        seq: u64,
        out: &mut Frame,
    ) {
        let cfg = &self.config;
        let (w, h) = (cfg.width as usize, cfg.height as usize);
        if out.width != cfg.width || out.height != cfg.height || out.data.len() < w * h {
            *out = Frame::new(cfg.width, cfg.height);
        }
        out.stride = cfg.width;
        if w == 0 || h == 0 {
            return;
        }
        let Some(mid) = exposure.get(exposure.len() / 2) else {
            out.data.fill(0);
            return;
        };
        let origin_mm = mid.position() * 1000.0;
        let mm_per_px = cfg.mm_per_px * scale;
        let k = cfg.barrel_distortion / ((w * w + h * h) as f32 / 4.0);
        let corner_px =
            ((w * w + h * h) as f64).sqrt() / 2.0 * (1.0 + f64::from(cfg.barrel_distortion));
        let travel_mm = exposure
            .iter()
            .map(|p| (p.position() - mid.position()).length() * 1000.0)
            .fold(0.0, f64::max);
        let reach_mm = corner_px * mm_per_px + travel_mm + 1.0;

        self.sub_maps.clear();
        for pose in exposure {
            let (s, c) = (pose.theta_rad.sin(), pose.theta_rad.cos());
            let o = pose.position() * 1000.0 - origin_mm;
            self.sub_maps.push(SubMap {
                ox: o.x as f32,
                oy: o.y as f32,
                xx: (-mm_per_px * c) as f32,
                xy: (-mm_per_px * s) as f32,
                yx: (-mm_per_px * s) as f32,
                yy: (mm_per_px * c) as f32,
            });
        }

        let single =
            floor.textures_near(mid.position(), reach_mm / 1000.0, phase, &mut self.regions);
        let source = match single {
            Some(t) => Source::Single(TexView::new(&floor.textures[t], origin_mm, reach_mm)),
            None => Source::Regions {
                base: TexView::new(&floor.textures[0], origin_mm, reach_mm),
                views: self
                    .regions
                    .iter()
                    .map(|r| {
                        (
                            r.clone(),
                            TexView::new(&floor.textures[r.texture], origin_mm, reach_mm),
                        )
                    })
                    .collect(),
            },
        };
        floor.blobs_near(mid.position(), reach_mm / 1000.0, phase, &mut self.blobs);
        let job = FrameJob {
            geometry: Geometry {
                width: w,
                height: h,
                k,
            },
            maps: &self.sub_maps,
            source,
            look: floor.look(phase),
            blobs: &self.blobs,
            glints: &self.glints,
            placement: Placement {
                origin_mm,
                mm_per_px,
                mid: *mid,
            },
            light: Light::new(cfg, self.seed, seq, &self.gain_map, &self.normals),
            kernel: Kernel::current(),
        };
        self.bands
            .resize_with(h.div_ceil(BAND_ROWS), BandScratch::default);
        out.data[..w * h]
            .par_chunks_mut(w * BAND_ROWS)
            .zip(self.bands.par_iter_mut())
            .enumerate()
            .for_each(|(band, (out, scratch))| job.render_band(band * BAND_ROWS, out, scratch));
    }
}

/// Where the floor's radiance comes from in one frame.
enum Source<'a> {
    /// The whole frame on one texture: the fast path.
    Single(TexView<'a>),
    /// The frame straddles a region's edge: the texture is chosen point by point, the
    /// topmost region containing it, else the base.
    Regions {
        base: TexView<'a>,
        views: Vec<(Region, TexView<'a>)>,
    },
}

/// Where the frame lies: what paints the scattered objects needs.
struct Placement {
    /// The middle exposure pose's position, world millimetres.
    origin_mm: DVec2,
    /// Ground size of a pixel this frame (the height jitter's scale included).
    mm_per_px: f64,
    /// The middle exposure pose.
    mid: Pose2,
}

/// The light and noise of one frame.
struct Light<'a> {
    exposure: Exposure,
    /// Gain × illumination per pixel.
    gain_map: &'a [f32],
    normals: &'a [f32; NORMALS],
    /// The frame's noise stream at its first row; `None` for a camera without noise.
    noise: Option<Pcg64Mcg>,
}

impl<'a> Light<'a> {
    fn new(
        cfg: &CameraConfig,
        seed: u64,
        seq: u64,
        gain_map: &'a [f32],
        normals: &'a [f32; NORMALS],
    ) -> Self {
        let (read2, shot) = (
            cfg.read_noise_dn * cfg.read_noise_dn,
            cfg.shot_noise_dn2_per_dn,
        );
        let (light_gain, light_offset) = cfg.brightness(seq, seed);
        let noisy = read2 > 0.0 || shot > 0.0;
        Light {
            exposure: Exposure {
                light_gain,
                light_offset,
                read2,
                shot,
            },
            gain_map,
            normals,
            noise: noisy
                .then(|| Pcg64Mcg::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ seq)),
        }
    }
}

/// One frame's inputs, shared by its bands.
struct FrameJob<'a> {
    geometry: Geometry,
    maps: &'a [SubMap],
    source: Source<'a>,
    look: Appearance,
    blobs: &'a [Blob],
    glints: &'a [f32],
    placement: Placement,
    light: Light<'a>,
    kernel: Kernel,
}

impl FrameJob<'_> {
    /// Renders the rows from `first_row` on, as many as `out` holds, into `out`: the
    /// floor's radiance, its look, the objects on it, then light, noise and quantization.
    fn render_band(&self, first_row: usize, out: &mut [u8], scratch: &mut BandScratch) {
        with_kernel(self.kernel, || {
            self.render_band_here(first_row, out, scratch)
        });
    }

    /// [`Self::render_band`]'s body, compiled for the kernel it is inlined into.
    #[inline(always)]
    fn render_band_here(&self, first_row: usize, out: &mut [u8], scratch: &mut BandScratch) {
        let g = &self.geometry;
        let rows = first_row..first_row + out.len() / g.width;
        scratch.radiance.resize(out.len(), 0.0);
        let radiance = &mut scratch.radiance[..];
        match &self.source {
            Source::Single(view) => sample_floor_single(
                g,
                rows.clone(),
                self.maps,
                view,
                self.kernel,
                &mut scratch.rows,
                radiance,
            ),
            Source::Regions { base, views } => {
                sample_floor_regions(g, rows.clone(), self.maps, radiance, |wx, wy| {
                    let p = self.placement.origin_mm + DVec2::new(f64::from(wx), f64::from(wy));
                    views
                        .iter()
                        .rev()
                        .find(|(r, _)| r.area.contains(p / 1000.0))
                        .map_or(*base, |(_, v)| *v)
                });
            }
        }
        if self.look != Appearance::default() {
            for r in radiance.iter_mut() {
                *r = *r * self.look.gain + self.look.offset;
            }
        }
        for blob in self.blobs {
            let glints = (blob.finish == Finish::Glossy).then_some(self.glints);
            paint_blob(
                g,
                rows.clone(),
                self.maps,
                &self.placement,
                blob,
                glints,
                radiance,
            );
        }
        self.expose(rows.start, radiance, out, &mut scratch.noise_row);
    }

    /// Illumination, noise and quantization of the rows from `first_row` on: radiance →
    /// 8-bit pixels. Each row's noise continues the frame's one stream where the row
    /// before left it, however the frame is split into bands.
    #[inline(always)]
    fn expose(&self, first_row: usize, radiance: &[f32], out: &mut [u8], noise_row: &mut Vec<f32>) {
        let light = &self.light;
        let w = self.geometry.width;
        noise_row.resize(w, 0.0);
        let mut noise = light.noise.clone();
        match &mut noise {
            Some(rng) => rng.advance((first_row * w.div_ceil(INDICES_PER_DRAW)) as u128),
            None => noise_row.fill(0.0),
        }
        let rows = out.chunks_exact_mut(w).zip(radiance.chunks_exact(w));
        for (row, (out_row, radiance)) in (first_row..).zip(rows) {
            if let Some(rng) = &mut noise {
                for chunk in noise_row.chunks_mut(INDICES_PER_DRAW) {
                    let mut bits = rng.random::<u64>();
                    for z in chunk {
                        *z = light.normals[(bits as usize) & (NORMALS - 1)];
                        bits >>= 12;
                    }
                }
            }
            let gains = &light.gain_map[row * w..][..w];
            expose_row(
                self.kernel,
                out_row,
                radiance,
                gains,
                noise_row,
                light.exposure,
            );
        }
    }
}

/// The camera's LEDs as a glossy (wet) floor reflects them: four spots that stay where they
/// are in the image as the camera moves, 150 DN at their centre, 10 pixels in standard
/// deviation, a quarter of the frame's width and height from its centre.
fn glint_map(width: usize, height: usize) -> Vec<f32> {
    const PEAK_DN: f32 = 150.0;
    const SIGMA_PX: f32 = 10.0;
    let (cx, cy) = (width as f32 / 2.0, height as f32 / 2.0);
    let spots = [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
        .map(|(sx, sy)| (cx + sx * width as f32 / 4.0, cy + sy * height as f32 / 4.0));
    let mut map = Vec::with_capacity(width * height);
    for v in 0..height {
        for u in 0..width {
            let glint: f32 = spots
                .iter()
                .map(|&(x, y)| {
                    let d2 = (u as f32 - x).powi(2) + (v as f32 - y).powi(2);
                    PEAK_DN * (-d2 / (2.0 * SIGMA_PX * SIGMA_PX)).exp()
                })
                .sum();
            map.push(glint);
        }
    }
    map
}

/// Frame size and distortion coefficient, shared by the sampling loops.
struct Geometry {
    width: usize,
    height: usize,
    /// Radial distortion: undistorted = distorted × (1 + k·r²), r in pixels.
    k: f32,
}

impl Geometry {
    /// Undistorted pixel offset from the optical axis for pixel `(u, v)`.
    #[inline(always)]
    fn undistort(&self, u: usize, v: usize) -> (f32, f32) {
        let xc = u as f32 - (self.width / 2) as f32;
        let yc = v as f32 - (self.height / 2) as f32;
        let f = 1.0 + self.k * (xc * xc + yc * yc);
        (xc * f, yc * f)
    }
}

/// Averages the floor over the exposure's sub-steps into `radiance` (the frame's `rows`).
/// `view_at` picks the texture at a world point (relative millimetres): the general path,
/// for frames that straddle a region's edge.
#[inline(always)]
fn sample_floor_regions<'a>(
    g: &Geometry,
    rows: Range<usize>,
    maps: &[SubMap],
    radiance: &mut [f32],
    view_at: impl Fn(f32, f32) -> TexView<'a>,
) {
    let inv_n = 1.0 / maps.len() as f32;
    for (v, row) in rows.zip(radiance.chunks_exact_mut(g.width)) {
        for (u, out) in row.iter_mut().enumerate() {
            let (xu, yu) = g.undistort(u, v);
            let mut sum = 0.0;
            for m in maps {
                let (wx, wy) = m.apply(xu, yu);
                sum += view_at(wx, wy).sample_world(wx, wy);
            }
            *out = sum * inv_n;
        }
    }
}

/// Row buffers of the single-texture fast path.
#[derive(Default)]
struct RowScratch {
    xc: Vec<f32>,
    xu: Vec<f32>,
    yu: Vec<f32>,
    tx: Vec<i32>,
    ty: Vec<i32>,
    acc: Vec<u32>,
}

/// The fast path: the whole frame on one texture, its `rows` into `radiance`. Row by row,
/// the texel coordinates of each exposure sub-step are computed in bulk (the compiler
/// vectorizes these loops), converted to 16.16 fixed point, and sampled with integer
/// bilinear weights.
#[inline(always)]
fn sample_floor_single(
    g: &Geometry,
    rows: Range<usize>,
    maps: &[SubMap],
    view: &TexView,
    kernel: Kernel,
    scratch: &mut RowScratch,
    radiance: &mut [f32],
) {
    let w = g.width;
    for buf in [&mut scratch.xu, &mut scratch.yu] {
        buf.resize(w, 0.0);
    }
    scratch.tx.resize(w, 0);
    scratch.ty.resize(w, 0);
    scratch.acc.resize(w, 0);
    let norm = 1.0 / (maps.len() as f32 * 65536.0);
    if scratch.xc.len() != w {
        // Column offsets from the optical axis, so that the per-row loop vectorizes.
        scratch.xc = (0..w).map(|u| u as f32 - (w / 2) as f32).collect();
    }
    let inv = view.inv_mm;
    for (v, row) in rows.zip(radiance.chunks_exact_mut(w)) {
        let yc = v as f32 - (g.height / 2) as f32;
        for ((xu, yu), &xc) in scratch
            .xu
            .iter_mut()
            .zip(scratch.yu.iter_mut())
            .zip(&scratch.xc)
        {
            let f = 1.0 + g.k * (xc * xc + yc * yc);
            (*xu, *yu) = (xc * f, yc * f);
        }
        scratch.acc.fill(0);
        for m in maps {
            // World millimetres → texel coordinates, folded into one affine map.
            let (ox, oy) = (view.bx + m.ox * inv, view.by + m.oy * inv);
            let (xx, xy, yx, yy) = (m.xx * inv, m.xy * inv, m.yx * inv, m.yy * inv);
            let job = RowJob {
                xu: &scratch.xu,
                yu: &scratch.yu,
                map: [ox, xx, xy, oy, yx, yy],
                wrap: view.wrap,
                quads: view.texture.quads(),
                stride: view.texture.width(),
            };
            let done = accumulate_row(kernel, &job, &mut scratch.acc);
            for (((tx, ty), &xu), &yu) in scratch.tx[done..]
                .iter_mut()
                .zip(&mut scratch.ty[done..])
                .zip(&scratch.xu[done..])
                .zip(&scratch.yu[done..])
            {
                *tx = to_fixed_8(ox + xx * xu + xy * yu);
                *ty = to_fixed_8(oy + yx * xu + yy * yu);
            }
            let acc = &mut scratch.acc[done..];
            let (tx, ty) = (&scratch.tx[done..], &scratch.ty[done..]);
            accumulate(view, tx, ty, acc);
        }
        for (out, &a) in row.iter_mut().zip(&scratch.acc) {
            *out = a as f32 * norm;
        }
    }
}

/// Adds one bilinear sample per pixel of the row at the fixed-point coordinates in
/// `scratch.tx/ty` (8 fraction bits, positive by construction) into `scratch.acc` (16
/// fraction bits).
#[inline(always)]
fn accumulate(view: &TexView, tx: &[i32], ty: &[i32], acc: &mut [u32]) {
    let (wrap_x, wrap_y) = view.wrap;
    let stride = view.texture.padded_stride();
    let p = view.texture.padded();
    for ((acc, &tx), &ty) in acc.iter_mut().zip(tx).zip(ty) {
        let (tx, ty) = (tx as u32, ty as u32);
        let i = wrap_y.apply(ty >> 8) as usize * stride + wrap_x.apply(tx >> 8) as usize;
        let (ax, ay) = (tx & 0xff, ty & 0xff);
        let (Some(t), Some(b)) = (p.get(i..i + 2), p.get(i + stride..i + stride + 2)) else {
            continue;
        };
        let top = u32::from(t[0]) * (256 - ax) + u32::from(t[1]) * ax;
        let bottom = u32::from(b[0]) * (256 - ax) + u32::from(b[1]) * ax;
        *acc += top * (256 - ay) + bottom * ay;
    }
}

/// Paints one scattered object over `radiance` (the frame's `rows`), with its coverage
/// averaged over the exposure so that its edges blur like the floor's.
fn paint_blob(
    g: &Geometry,
    rows: Range<usize>,
    maps: &[SubMap],
    placement: &Placement,
    blob: &Blob,
    glints: Option<&[f32]>,
    radiance: &mut [f32],
) {
    let Placement {
        origin_mm,
        mm_per_px,
        mid,
    } = placement;
    let (origin_mm, mm_per_px) = (*origin_mm, *mm_per_px);
    // Where its centre appears (inverse of the pixel → floor map, without distortion).
    let local = mid.inverse_transform_point(blob.center) * 1000.0 / mm_per_px;
    let (cu, cv) = (
        -local.x + (g.width / 2) as f64,
        local.y + (g.height / 2) as f64,
    );
    let r_px = blob.semi_major_m * 1000.0 / mm_per_px * 1.01 + 4.0;
    let u0 = (cu - r_px).floor().max(0.0) as usize;
    let v0 = ((cv - r_px).floor().max(0.0) as usize).max(rows.start);
    let u1 = ((cu + r_px).ceil().max(0.0) as usize).min(g.width);
    let v1 = ((cv + r_px).ceil().max(0.0) as usize).min(rows.end);
    let c_mm = blob.center * 1000.0 - origin_mm;
    let (sa, ca) = blob.angle_rad.sin_cos();
    let (ia, ib) = (
        1.0 / (blob.semi_major_m * 1000.0),
        1.0 / (blob.semi_minor_m * 1000.0),
    );
    let inv_n = 1.0 / maps.len() as f32;
    for v in v0..v1 {
        for u in u0..u1 {
            let (xu, yu) = g.undistort(u, v);
            let mut cover = 0.0f32;
            let mut shade = 0.0f32;
            for m in maps {
                let (wx, wy) = m.apply(xu, yu);
                let (dx, dy) = (f64::from(wx) - c_mm.x, f64::from(wy) - c_mm.y);
                let (a, b) = ((ca * dx + sa * dy) * ia, (-sa * dx + ca * dy) * ib);
                let rho2 = a * a + b * b;
                if rho2 <= 1.0 {
                    cover += 1.0;
                    let rib = if blob.midrib && (b / ib).abs() < 0.6 {
                        0.75
                    } else {
                        1.0
                    };
                    let edge = match blob.finish {
                        Finish::Rounded => 1.0 - 0.2 * rho2,
                        Finish::Flat | Finish::Glossy => 1.0,
                    };
                    shade += (rib * edge) as f32;
                }
            }
            if cover > 0.0 {
                let i = (v - rows.start) * g.width + u;
                let value = blob.value * shade / cover;
                let alpha = blob.opacity * cover * inv_n;
                radiance[i] += alpha * (value - radiance[i]);
                if let Some(glints) = glints {
                    radiance[i] += cover * inv_n * glints[v * g.width + u];
                }
            }
        }
    }
}
