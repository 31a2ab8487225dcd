//! One reference pixel group (method.md §2): its tracking area and rotation centre, each pixel's
//! Q9.7 coordinates and illuminance, selection by column maximum and minimum, the SAD
//! search, the rigid update and the wrap-around with reselection.

use glam::DVec2;

use crate::area::{Area, nearest_pixel};
use crate::config::TrackerConfig;
use crate::fixed::Fixed;
use crate::image::PaddedImage;
use crate::kernels::{self, KernelError};
use crate::light::Light;
use crate::occupancy::Occupancy;

/// The part of the grid of translations and rotations one search covers: whole pixels
/// `-reach..=reach` about the predicted translation in x and in y, and rotation steps
/// `-turns..=turns` about `centre_rad`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Window {
    pub reach: i32,
    pub turns: i32,
    pub centre_rad: f64,
}

impl Window {
    /// The paper's search: ±`search_px` and ±`search_steps` about no rotation.
    pub fn full(config: &TrackerConfig) -> Window {
        Window {
            reach: config.search_px,
            turns: config.search_steps,
            centre_rad: 0.0,
        }
    }

    /// Translations and rotations on a side.
    fn sides(&self) -> (usize, usize) {
        ((2 * self.reach + 1) as usize, (2 * self.turns + 1) as usize)
    }
}

/// The SAD surface of one search: `sad[(k·n + j)·n + i]`, `n = 2·reach + 1`.
#[derive(Clone, Debug, Default)]
pub(crate) struct Surface {
    pub sad: Vec<u32>,
    pub n: usize,
    pub steps: usize,
}

impl Surface {
    pub fn at(&self, i: usize, j: usize, k: usize) -> u32 {
        self.sad[(k * self.n + j) * self.n + i]
    }
}

/// The outcome of a group's integer search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Found {
    /// Index of the best translation in x, y and rotation (0-based in the grid).
    pub i: usize,
    pub j: usize,
    pub k: usize,
    /// Best SAD.
    pub best: u32,
    /// Mean SAD over the whole search.
    pub mean: f64,
}

impl Found {
    /// Distinctness of the minimum: 1 − best / mean SAD over the window.
    pub fn quality(&self) -> f32 {
        if self.mean > 0.0 {
            (1.0 - f64::from(self.best) / self.mean) as f32
        } else {
            0.0
        }
    }

    /// Whether the minimum lies on the window's edge in translation.
    pub fn at_translation_edge(&self, window: &Window) -> bool {
        let last = 2 * window.reach as usize;
        self.i == 0 || self.j == 0 || self.i == last || self.j == last
    }

    /// Whether the minimum lies inside the window in every direction, rotation included
    /// (when it searches rotations).
    pub fn inside(&self, window: &Window) -> bool {
        let turns = 2 * window.turns as usize;
        !self.at_translation_edge(window) && (turns == 0 || (self.k > 0 && self.k < turns))
    }
}

/// The direction of a run of pixels a reference pixel is selected anew from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Along {
    Column,
    Row,
}

/// A group of reference pixels.
#[derive(Clone, Debug)]
pub(crate) struct Group {
    pub area: Area,
    /// Rotation centre O: the area's centre.
    pub centre: DVec2,
    fixed: Fixed,
    count: usize,
    /// Coordinates, Q9.7 (or the frame's fixed format).
    pub tx: Vec<u16>,
    pub ty: Vec<u16>,
    /// Each pixel's level on the references' scale: that of the frame the group was
    /// selected on.
    reference: Vec<f32>,
    /// Each pixel's level as the current frame's light shows it: what the search compares
    /// (decision 0018).
    pub intensity: Vec<u8>,
    /// The current frame's light against the references' scale.
    light: Light,
    /// Whether a pixel is a column maximum (else a minimum): its reselection keeps the kind.
    is_max: Vec<bool>,
    bases: Vec<u32>,
    /// Scratch: each pixel's offset from the centre during a search.
    offsets: Vec<DVec2>,
    /// Where the pixels are, so that one selected anew lands apart from the others.
    occupancy: Occupancy,
    /// Scratch: the pixels that wrapped in a frame, where they landed, and whether in x.
    wrapped: Vec<(usize, f64, f64, bool)>,
    /// Scratch: a run's levels, and whether each pixel is free.
    run: Vec<(u8, bool)>,
    pub surface: Surface,
}

impl Group {
    pub fn new(config: &TrackerConfig, origin: (u32, u32), fixed: Fixed) -> Self {
        let area = Area {
            x0: origin.0 as i32,
            y0: origin.1 as i32,
            w: config.area_width as i32,
            h: config.area_height as i32,
        };
        let n = config.pixels_per_group;
        Group {
            area,
            centre: DVec2::new(
                f64::from(area.x0) + f64::from(area.w) / 2.0,
                f64::from(area.y0) + f64::from(area.h) / 2.0,
            ),
            fixed,
            count: n,
            tx: vec![0; n],
            ty: vec![0; n],
            reference: vec![0.0; n],
            intensity: vec![0; n],
            light: Light::SAME,
            is_max: (0..n).map(|k| k % 2 == 0).collect(),
            bases: vec![0; n],
            offsets: Vec::with_capacity(n),
            occupancy: Occupancy::new(area),
            wrapped: Vec::with_capacity(n),
            run: Vec::with_capacity(config.area_width.max(config.area_height) as usize),
            surface: Surface::default(),
        }
    }

    pub fn len(&self) -> usize {
        self.count
    }

    /// The pixel's position as real coordinates.
    pub fn position(&self, n: usize) -> DVec2 {
        DVec2::new(
            f64::from(self.fixed.to_f32(self.tx[n])),
            f64::from(self.fixed.to_f32(self.ty[n])),
        )
    }

    /// Initial selection: in evenly spread columns of the area, the brightest and the
    /// darkest pixel. Their levels become the references' scale.
    pub fn select(&mut self, img: &PaddedImage) {
        self.light = Light::SAME;
        self.occupancy.clear();
        let columns = self.count.div_ceil(2);
        for n in 0..self.count {
            let k = n / 2;
            let x =
                self.area.x0 + ((k as f64 + 0.5) * f64::from(self.area.w) / columns as f64) as i32;
            self.reselect_in_column(img, n, x);
        }
    }

    /// Mean range (max − min) of the columns the group was selected in: how much texture
    /// its area shows.
    pub fn texture_dn(&self) -> f32 {
        let pairs = self.count / 2;
        if pairs == 0 {
            return 0.0;
        }
        let sum: u32 = (0..pairs)
            .map(|k| u32::from(self.intensity[2 * k].abs_diff(self.intensity[2 * k + 1])))
            .sum();
        sum as f32 / pairs as f32
    }

    /// Takes the current frame's light against the references' scale: the levels the next
    /// search compares, and the light a pixel selected anew is seen in.
    pub fn set_light(&mut self, light: Light) {
        self.light = light;
        for (i, &r) in self.intensity.iter_mut().zip(&self.reference) {
            *i = light.level(r);
        }
    }

    fn set(&mut self, n: usize, x: i32, y: i32, value: u8) {
        self.tx[n] = self.fixed.from_f32(x as f32);
        self.ty[n] = self.fixed.from_f32(y as f32);
        self.intensity[n] = value;
        self.reference[n] = self.light.reference(value);
        self.occupancy.take(f64::from(x), f64::from(y));
    }

    fn reselect_in_column(&mut self, img: &PaddedImage, n: usize, x: i32) {
        let a = self.area;
        self.reselect_in_column_span(img, n, x, a.y0, a.y0 + a.h);
    }

    fn reselect_in_column_span(&mut self, img: &PaddedImage, n: usize, x: i32, y0: i32, y1: i32) {
        let x = x.clamp(self.area.x0, self.area.x0 + self.area.w - 1);
        self.reselect_along(img, n, (x, y0), Along::Column, y1 - y0);
    }

    fn reselect_in_row_span(&mut self, img: &PaddedImage, n: usize, y: i32, x0: i32, x1: i32) {
        let y = y.clamp(self.area.y0, self.area.y0 + self.area.h - 1);
        self.reselect_along(img, n, (x0, y), Along::Row, x1 - x0);
    }

    /// Selects pixel `n` anew: the extreme of its kind among the `len` pixels from `first`
    /// along a column or a row of the area, on a free one when any is free.
    fn reselect_along(
        &mut self,
        img: &PaddedImage,
        n: usize,
        first: (i32, i32),
        along: Along,
        len: i32,
    ) {
        let (max, upper) = (self.is_max[n], n % 4 < 2);
        let cell = |k: i32| match along {
            Along::Column => (first.0, first.1 + k),
            Along::Row => (first.0 + k, first.1),
        };
        // The run lies inside the area, and so inside the frame: read straight from it.
        let pad = img.pad() as i32;
        let step = match along {
            Along::Column => img.stride(),
            Along::Row => 1,
        };
        let start = (first.1 + pad) as usize * img.stride() + (first.0 + pad) as usize;
        self.run.clear();
        for k in 0..len.max(0) {
            let (x, y) = cell(k);
            let value = img.data()[start + k as usize * step];
            self.run.push((value, self.occupancy.is_free(x, y)));
        }
        let sample = |(k, &(v, _)): (usize, &(u8, bool))| (k as i32, v);
        let free = self.run.iter().enumerate().filter(|(_, (_, free))| *free);
        let pick = extreme(free.map(sample), max, upper)
            .or_else(|| extreme(self.run.iter().enumerate().map(sample), max, upper));
        let Some((k, value)) = pick else { return };
        let (x, y) = cell(k);
        self.set(n, x, y, value);
    }

    /// Selects pixel `n` anew after it wrapped to `(x, y)`: the extreme of its kind along
    /// the side it entered by (a column for a jump in x, a row for a jump in y), within a
    /// quarter of the side's length of where it landed, so that pixels wrapping in the same
    /// frame do not all pick the same one.
    fn reselect_wrapped(&mut self, img: &PaddedImage, n: usize, x: f64, y: f64, jumped_x: bool) {
        let a = self.area;
        let (xi, yi) = (nearest_pixel(x), nearest_pixel(y));
        if jumped_x {
            let half = (a.h / 4).max(1);
            let y0 = (yi - half).clamp(a.y0, a.y0 + a.h - 1);
            let y1 = (yi + half + 1).clamp(y0 + 1, a.y0 + a.h);
            self.reselect_in_column_span(img, n, xi, y0, y1);
        } else {
            let half = (a.w / 4).max(1);
            let x0 = (xi - half).clamp(a.x0, a.x0 + a.w - 1);
            let x1 = (xi + half + 1).clamp(x0 + 1, a.x0 + a.w);
            self.reselect_in_row_span(img, n, yi, x0, x1);
        }
    }

    /// Evaluates E(i, j, k) over `window` around `prediction`, filling `self.surface`, and
    /// returns the minimum.
    pub fn search(
        &mut self,
        img: &PaddedImage,
        prediction: DVec2,
        window: &Window,
        step_rad: f64,
    ) -> Result<Found, KernelError> {
        let r = window.reach;
        let (n, steps) = window.sides();
        self.surface.n = n;
        self.surface.steps = steps;
        self.surface.sad.clear();
        self.surface.sad.resize(n * n * steps, 0);
        let pad = img.pad() as i32;
        let stride = img.stride();
        let rows = (img.data().len() / stride) as i32;
        // Candidate windows stay inside the padded image: 2r + 1 rows of 32-byte reads.
        let max_bx = stride as i32 - kernels::ROW_READ as i32;
        let max_by = rows - 2 * r - 1;
        let DVec2 { x: ox, y: oy } = self.centre;
        self.offsets.clear();
        for m in 0..self.count {
            self.offsets.push(self.position(m) - self.centre);
        }
        for (ki, k) in (-window.turns..=window.turns).enumerate() {
            let (s, c) = (window.centre_rad + f64::from(k) * step_rad).sin_cos();
            for (m, &DVec2 { x: dx, y: dy }) in self.offsets.iter().enumerate() {
                // Addressing rounds (the integer part of the coordinate plus half a pixel);
                // shifted into the padded buffer and clamped there, truncation floors.
                let xr = (c * dx - s * dy + ox + prediction.x + 0.5 + f64::from(pad - r))
                    .clamp(0.0, f64::from(max_bx));
                let yr = (s * dx + c * dy + oy + prediction.y + 0.5 + f64::from(pad - r))
                    .clamp(0.0, f64::from(max_by));
                let (bx, by) = (xr as i32, yr as i32);
                self.bases[m] = (by as usize * stride + bx as usize) as u32;
            }
            let out = &mut self.surface.sad[ki * n * n..(ki + 1) * n * n];
            let grid = kernels::Grid {
                image: img.data(),
                stride,
                bases: &self.bases,
                refs: &self.intensity,
                nx: n,
                ny: n,
                cap: kernels::IN_FULL,
            };
            kernels::sad_grid(&grid, out)?;
        }
        let (mut best, mut at) = (u32::MAX, 0);
        let mut sum = 0u64;
        for (idx, &e) in self.surface.sad.iter().enumerate() {
            sum += u64::from(e);
            if e < best {
                (best, at) = (e, idx);
            }
        }
        Ok(Found {
            i: at % n,
            j: (at / n) % n,
            k: at / (n * n),
            best,
            mean: sum as f64 / self.surface.sad.len() as f64,
        })
    }

    /// Moves every pixel by `p ↦ origin + (1 + scale)·R(θ)(p − origin) + t`, wraps those
    /// that left the area round to the other side and selects them anew from `img`.
    /// Returns the mean rounding of the kept pixels' new coordinates (what the Q9.7 storage
    /// added to the motion) and the number of pixels reselected.
    pub fn apply(
        &mut self,
        img: &PaddedImage,
        origin: DVec2,
        t: DVec2,
        theta: f64,
        scale: f64,
    ) -> (DVec2, usize) {
        let (s, c) = theta.sin_cos();
        let k = 1.0 + scale;
        let DVec2 { x: ox, y: oy } = origin;
        let a = self.area;
        let (x0, x1) = (f64::from(a.x0), f64::from(a.x0 + a.w));
        let (y0, y1) = (f64::from(a.y0), f64::from(a.y0 + a.h));
        let (mut round_x, mut round_y, mut kept) = (0.0, 0.0, 0usize);
        // The pixels that stay first, marking where they are; then those that wrapped are
        // selected anew where none of them is. A wrapped pixel lands no farther from the
        // side it enters by than any pixel moved, and looks along the row or column it
        // lands on: only kept pixels that close to a side (and a pixel for the map's
        // margin and the rounding) can be in its way, and only they are marked.
        let corner = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
            .map(|(x, y)| (x - ox).hypot(y - oy))
            .into_iter()
            .fold(0.0, f64::max);
        let band = t.x.hypot(t.y) + (scale.abs() + k * theta.abs()) * corner + 2.0;
        self.occupancy.clear();
        self.wrapped.clear();
        for n in 0..self.count {
            let DVec2 { x: dx, y: dy } = self.position(n) - origin;
            let (nx, jumped_x) = wrap(ox + k * (c * dx - s * dy) + t.x, x0, x1);
            let (ny, jumped_y) = wrap(oy + k * (s * dx + c * dy) + t.y, y0, y1);
            if jumped_x || jumped_y {
                self.wrapped.push((n, nx, ny, jumped_x));
                continue;
            }
            self.tx[n] = self.fixed.from_f32(nx as f32);
            self.ty[n] = self.fixed.from_f32(ny as f32);
            let DVec2 { x: qx, y: qy } = self.position(n);
            if qx - x0 < band || x1 - qx < band || qy - y0 < band || y1 - qy < band {
                self.occupancy.take(qx, qy);
            }
            round_x += qx - nx;
            round_y += qy - ny;
            kept += 1;
        }
        let wrapped = self.wrapped.len();
        for w in 0..wrapped {
            let (n, nx, ny, jumped_x) = self.wrapped[w];
            self.reselect_wrapped(img, n, nx, ny, jumped_x);
        }
        let k = kept.max(1) as f64;
        (DVec2::new(round_x / k, round_y / k), wrapped)
    }
}

/// A coordinate that left `[lo, hi − ½)` moved by the span to the other side, and whether
/// it had to be.
fn wrap(v: f64, lo: f64, hi: f64) -> (f64, bool) {
    if v < lo {
        (v + (hi - lo), true)
    } else if v >= hi - 0.5 {
        (v - (hi - lo), true)
    } else {
        (v, false)
    }
}

/// The position and value of the brightest (`max`) or darkest sample, at the middle of
/// the first run of equal extremes. Blur and 8-bit levels make flat tops common on weak
/// textures: taking a run's first pixel would put every pick on the same side of its
/// peak, and the fit would pull the pixels selected on the entering side all the same
/// way, which turns the heading. `upper` takes the upper of an even run's two middles, so
/// that callers can alternate.
fn extreme(samples: impl Iterator<Item = (i32, u8)>, max: bool, upper: bool) -> Option<(i32, u8)> {
    // (value, first position of its run, run length, whether the run is still open)
    let mut best: Option<(u8, i32, i32, bool)> = None;
    for (pos, v) in samples {
        best = match best {
            Some((b, start, len, open)) if v == b => {
                let grows = open && pos == start + len;
                Some((b, start, len + i32::from(grows), grows))
            }
            Some((b, start, len, _)) if (v < b) == max => Some((b, start, len, false)),
            _ => Some((v, pos, 1, true)),
        };
    }
    best.map(|(v, start, len, _)| (start + (len - 1 + i32::from(upper)) / 2, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extreme_takes_the_middle_of_the_first_flat_top() {
        let at = |values: &[u8], max: bool, upper: bool| {
            extreme(
                values.iter().enumerate().map(|(i, &v)| (i as i32, v)),
                max,
                upper,
            )
        };
        assert_eq!(at(&[1, 5, 2, 5, 5, 5, 3], true, false), Some((1, 5)));
        assert_eq!(at(&[1, 3, 7, 7, 7, 2, 7], true, false), Some((3, 7)));
        assert_eq!(at(&[1, 3, 7, 7, 2], true, false), Some((2, 7)));
        assert_eq!(at(&[1, 3, 7, 7, 2], true, true), Some((3, 7)));
        assert_eq!(at(&[9, 4, 4, 4, 4, 8, 4], false, false), Some((2, 4)));
        assert_eq!(at(&[9, 4, 4, 4, 4, 8, 4], false, true), Some((3, 4)));
        assert_eq!(at(&[6], false, true), Some((0, 6)));
        assert_eq!(at(&[], true, true), None);
    }
}
