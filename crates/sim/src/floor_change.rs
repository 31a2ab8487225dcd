//! How a floor changes after teaching: days later (leaves moved and added, dirt shifted,
//! spots scuffed, the light dimmer or brighter), wet patches, and a thin cover of sand.
//!
//! The outdoor scenario's repeat is day 1 of this model, the floor the next day; a later
//! day is what the days between did to it. Any scenario's floor can be changed so (the
//! tests change the 10 m straight's, to be quick). Each day, half the leaves and dirt
//! still there go and new ones come, and a few spots get scuffed for good; which ones stay
//! is a draw of each object's own ([`crate::floor::Overlay::keep`]), so that what lies on
//! day 5 is a part of what lay on day 4 and a part new. A wet floor is darker and flatter in patches
//! along the path, with the camera's LEDs glinting in them; sand lies as a thin film with
//! grains over stretches of the path. Whatever changes, it is in the repeat only: the
//! path is taught on the floor as it was.

use std::num::NonZeroU32;

use glam::DVec2;

use crate::floor::{
    Appearance, Blob, Finish, Floor, Hash, Overlay, OverlayKind, Patch, Rect, When,
};
use crate::route::Route;

/// Leaves per square metre the next day (day 1).
pub const LEAVES_DAY_1_PER_M2: f64 = 12.0;
/// Dirt specks per square metre the next day.
pub const DIRT_DAY_1_PER_M2: f64 = 150.0;
/// The share of leaves and specks still there a day later.
pub const STAY_PER_DAY: f64 = 0.5;
/// New leaves per square metre each day after the first (the 6 gone, and one more).
pub const NEW_LEAVES_PER_M2: f64 = 7.0;
/// New dirt specks per square metre each day after the first.
pub const NEW_DIRT_PER_M2: f64 = 75.0;
/// Spots scuffed per square metre each day after the first (they stay).
pub const NEW_SCUFFS_PER_M2: f64 = 0.6;
/// The light on days 1 to 5 (then again from day 1): gain and offset of the floor's
/// levels. Day 1 is the outdoor scenario's next day.
pub const LOOKS: [(f32, f32); 5] = [
    (0.85, 6.0),
    (1.10, -6.0),
    (0.80, 10.0),
    (1.05, -3.0),
    (0.90, 8.0),
];

/// One wet patch every this many metres along the path.
pub const WET_EVERY_M: f64 = 8.0;
/// A wet patch's level and opacity: the floor below keeps 65 % of its contrast and is a
/// quarter darker (levels × 0.65 + 10). A thicker film (42 % of the contrast, levels ×
/// 0.42 + 28) leaves smooth concrete too little texture for the relative search: the
/// vehicle stopped safely on the first such patch there (measured, decision 0035).
pub const WET_LEVEL: f32 = 29.0;
/// See [`WET_LEVEL`].
pub const WET_OPACITY: f32 = 0.35;

/// One stretch of sand every this many metres along the path (the outdoor pattern's
/// period: it lies on each first straight).
pub const SAND_EVERY_M: f64 = 30.4;
/// Where along each period the sand's stretch is centred, metres.
pub const SAND_AT_M: f64 = 5.5;
/// Its half length along the path and half width, metres.
pub const SAND_SEMI_AXES_M: (f64, f64) = (2.0, 0.5);
/// The film's level and opacity: a thin cover through which the floor still shows.
pub const SAND_LEVEL: f32 = 170.0;
/// See [`SAND_LEVEL`].
pub const SAND_OPACITY: f32 = 0.45;
/// Sand grains per square metre on the stretch.
pub const SAND_GRAINS_PER_M2: f64 = 4000.0;

/// Whether the floor is wet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Weather {
    /// Dry.
    #[default]
    Dry,
    /// Wet patches along the path.
    Wet,
}

/// What covers parts of the path.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Cover {
    /// Nothing.
    #[default]
    Bare,
    /// A thin film of sand with grains.
    Sand,
}

/// The floor as the repeat finds it, some days after teaching.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FloorChange {
    /// Days since teaching (1: the next day).
    pub day: NonZeroU32,
    /// Dry or wet.
    pub weather: Weather,
    /// Bare or under sand.
    pub cover: Cover,
}

impl Default for FloorChange {
    /// The next day, dry and bare: the outdoor scenario's repeat.
    fn default() -> Self {
        FloorChange {
            day: NonZeroU32::MIN,
            weather: Weather::Dry,
            cover: Cover::Bare,
        }
    }
}

/// What a change put on the floor, for the report.
#[derive(Clone, Debug, PartialEq)]
pub struct ChangeFacts {
    /// Days since teaching.
    pub day: u32,
    /// Leaves per square metre on that day (mean).
    pub leaves_per_m2: f64,
    /// The share of day 1's leaves still there.
    pub day_1_leaves_left: f64,
    /// Dirt specks per square metre (mean).
    pub dirt_per_m2: f64,
    /// Scuffed spots per square metre.
    pub scuffs_per_m2: f64,
    /// The light: the floor's levels × gain + offset.
    pub look: (f32, f32),
    /// Wet patches laid, and the share of the path's length they cover.
    pub wet_patches: usize,
    /// See `wet_patches`.
    pub wet_share: f64,
    /// Stretches of sand laid, and their total length, metres.
    pub sand_stretches: usize,
    /// See `sand_stretches`.
    pub sand_m: f64,
}

impl FloorChange {
    /// Lays this change over `floor` (its repeat phase) along `route`, objects placed from
    /// `seed` (the scenario's); the floor as taught is left alone.
    pub fn apply(&self, floor: &mut Floor, route: &Route, seed: u64) -> ChangeFacts {
        let day = self.day.get();
        floor.overlays.retain(|o| o.when != When::RepeatOnly);
        floor.patches.retain(|p| p.when != When::RepeatOnly);
        // Generation g came on day g; on day `day` a share STAY^(day − g) of it is left.
        let mut leaves = 0.0;
        let mut dirt = 0.0;
        for generation in 1..=day {
            let keep = STAY_PER_DAY.powi((day - generation) as i32);
            let (leaf_seed, dirt_seed) = match generation {
                // Day 1's as the outdoor scenario places them.
                1 => (seed, seed ^ 1),
                g => {
                    let salt = u64::from(g).wrapping_mul(0xA076_1D64_78BD_642F);
                    (seed ^ salt, seed ^ salt ^ 1)
                }
            };
            let (leaf_density, dirt_density) = match generation {
                1 => (LEAVES_DAY_1_PER_M2, DIRT_DAY_1_PER_M2),
                _ => (NEW_LEAVES_PER_M2, NEW_DIRT_PER_M2),
            };
            floor.overlays.push(repeat_overlay(
                OverlayKind::Leaves,
                leaf_density,
                leaf_seed,
                keep,
            ));
            floor.overlays.push(repeat_overlay(
                OverlayKind::Dirt,
                dirt_density,
                dirt_seed,
                keep,
            ));
            leaves += leaf_density * keep;
            dirt += dirt_density * keep;
            if generation > 1 {
                let scuff_seed = seed ^ u64::from(generation).wrapping_mul(0xE703_7ED1_A0B4_28DB);
                floor.overlays.push(repeat_overlay(
                    OverlayKind::Scuffs,
                    NEW_SCUFFS_PER_M2,
                    scuff_seed,
                    1.0,
                ));
            }
        }
        let (gain, offset) = LOOKS[(day as usize - 1) % LOOKS.len()];
        floor.repeat_look = Appearance { gain, offset };
        let (wet_patches, wet_share) = match self.weather {
            Weather::Dry => (0, 0.0),
            Weather::Wet => lay_wet_patches(floor, route, seed),
        };
        let (sand_stretches, sand_m) = match self.cover {
            Cover::Bare => (0, 0.0),
            Cover::Sand => lay_sand(floor, route, seed),
        };
        ChangeFacts {
            day,
            leaves_per_m2: leaves,
            day_1_leaves_left: STAY_PER_DAY.powi(day as i32 - 1),
            dirt_per_m2: dirt,
            scuffs_per_m2: NEW_SCUFFS_PER_M2 * f64::from(day - 1),
            look: (gain, offset),
            wet_patches,
            wet_share,
            sand_stretches,
            sand_m,
        }
    }
}

fn repeat_overlay(kind: OverlayKind, per_m2: f64, seed: u64, keep: f64) -> Overlay {
    Overlay {
        kind,
        area: None,
        per_m2,
        when: When::RepeatOnly,
        seed,
        keep,
    }
}

/// A patch along the route at arc length `s_m`, `aside_m` to its left, its major axis
/// along the route.
fn patch_along(route: &Route, s_m: f64, aside_m: f64, semi_axes_m: (f64, f64)) -> Blob {
    let at = route.at(s_m);
    Blob {
        center: at.transform_point(DVec2::new(0.0, aside_m)),
        semi_major_m: semi_axes_m.0,
        semi_minor_m: semi_axes_m.1,
        angle_rad: at.theta_rad,
        value: 0.0,
        opacity: 0.0,
        midrib: false,
        finish: Finish::Flat,
    }
}

/// Wet patches every [`WET_EVERY_M`], 0.8–2 m long, 0.6–1.2 m wide, up to 0.15 m aside;
/// how many, and the share of the route they cover.
fn lay_wet_patches(floor: &mut Floor, route: &Route, seed: u64) -> (usize, f64) {
    let mut draw = Hash(seed ^ 0x7765_7421);
    let mut covered_m = 0.0;
    let mut count = 0;
    let mut s = WET_EVERY_M / 2.0;
    while s < route.length_m() {
        let semi_major = 0.4 + 0.6 * draw.unit();
        let semi_minor = 0.3 + 0.3 * draw.unit();
        let aside = 0.3 * (draw.unit() - 0.5);
        let blob = Blob {
            value: WET_LEVEL,
            opacity: WET_OPACITY,
            finish: Finish::Glossy,
            ..patch_along(route, s, aside, (semi_major, semi_minor))
        };
        floor.patches.push(Patch {
            blob,
            when: When::RepeatOnly,
        });
        covered_m += 2.0 * semi_major;
        count += 1;
        s += WET_EVERY_M;
    }
    (count, covered_m / route.length_m())
}

/// A film of sand with grains on the middle of each period's first straight; how many
/// stretches, and their length.
fn lay_sand(floor: &mut Floor, route: &Route, seed: u64) -> (usize, f64) {
    let mut count = 0;
    let mut s = SAND_AT_M;
    while s + SAND_SEMI_AXES_M.0 < route.length_m() {
        let blob = Blob {
            value: SAND_LEVEL,
            opacity: SAND_OPACITY,
            ..patch_along(route, s, 0.0, SAND_SEMI_AXES_M)
        };
        // The grains over the film's bounding box.
        let ((a, b), (sin, cos)) = (SAND_SEMI_AXES_M, blob.angle_rad.sin_cos());
        let half_x = (a * a * cos * cos + b * b * sin * sin).sqrt();
        let half_y = (a * a * sin * sin + b * b * cos * cos).sqrt();
        floor.overlays.push(Overlay {
            area: Some(Rect::new(
                blob.center.x - half_x,
                blob.center.y - half_y,
                blob.center.x + half_x,
                blob.center.y + half_y,
            )),
            ..repeat_overlay(
                OverlayKind::Grains,
                SAND_GRAINS_PER_M2,
                seed ^ 0x5A4D ^ count as u64,
                1.0,
            )
        });
        floor.patches.push(Patch {
            blob,
            when: When::RepeatOnly,
        });
        count += 1;
        s += SAND_EVERY_M;
    }
    (count, count as f64 * 2.0 * SAND_SEMI_AXES_M.0)
}
