//! The simulated floor: a base texture, rectangular regions laid over it (a carpet tile, a
//! stretch of asphalt), scattered objects (leaves, dirt, scuffs, sand grains), large
//! patches (a wet patch, a film of sand), and an appearance (brightness) that can differ
//! between teaching and repeating. The floor days later is made by `floor_change`.

use glam::DVec2;

use crate::texture::Texture;

/// Which run of the experiment is being rendered: the floor may change in between.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The person drives the path once (the floor as it was that day).
    Teach,
    /// The vehicle repeats the path (the floor as it is later).
    Repeat,
}

/// When a region or overlay is present.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum When {
    /// During teach and repeat.
    Always,
    /// Only while teaching.
    TeachOnly,
    /// Only while repeating (laid down after teaching).
    RepeatOnly,
}

impl When {
    /// Whether something with this lifetime is on the floor in `phase`.
    pub fn active(self, phase: Phase) -> bool {
        match self {
            When::Always => true,
            When::TeachOnly => phase == Phase::Teach,
            When::RepeatOnly => phase == Phase::Repeat,
        }
    }
}

/// An axis-aligned rectangle of the world, in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Lower x bound.
    pub min_x_m: f64,
    /// Lower y bound.
    pub min_y_m: f64,
    /// Upper x bound.
    pub max_x_m: f64,
    /// Upper y bound.
    pub max_y_m: f64,
}

impl Rect {
    /// A rectangle from its bounds.
    pub const fn new(min_x_m: f64, min_y_m: f64, max_x_m: f64, max_y_m: f64) -> Self {
        Rect {
            min_x_m,
            min_y_m,
            max_x_m,
            max_y_m,
        }
    }

    /// Whether the point lies inside.
    pub fn contains(&self, p: DVec2) -> bool {
        p.x >= self.min_x_m && p.x < self.max_x_m && p.y >= self.min_y_m && p.y < self.max_y_m
    }

    /// Whether the disc around `c` of radius `r` touches this rectangle.
    pub fn touches_disc(&self, c: DVec2, r: f64) -> bool {
        let nearest = DVec2::new(
            c.x.clamp(self.min_x_m, self.max_x_m),
            c.y.clamp(self.min_y_m, self.max_y_m),
        );
        nearest.distance_squared(c) <= r * r
    }

    /// Whether the disc around `c` of radius `r` lies wholly inside.
    pub fn contains_disc(&self, c: DVec2, r: f64) -> bool {
        c.x - r >= self.min_x_m
            && c.x + r < self.max_x_m
            && c.y - r >= self.min_y_m
            && c.y + r < self.max_y_m
    }
}

/// A texture laid over part of the floor.
#[derive(Clone, Debug)]
pub struct Region {
    /// Where it lies.
    pub area: Rect,
    /// Index into the floor's textures.
    pub texture: usize,
    /// When it is there.
    pub when: When,
}

/// Kinds of scattered objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OverlayKind {
    /// Fallen leaves: ellipses 30–70 mm long with a midrib, lighter or darker than the floor.
    Leaves,
    /// Dirt and crumbs: small dark specks 2–10 mm across.
    Dirt,
    /// Scuffs: worn spots 30–80 mm across, lighter and smoother than the floor around.
    Scuffs,
    /// Sand grains: light specks 0.8–2.4 mm across.
    Grains,
}

impl OverlayKind {
    /// The largest semi-axis of its objects, metres: how far beyond a frame's edge an
    /// object's centre may lie and still show.
    pub const fn reach_m(self) -> f64 {
        match self {
            OverlayKind::Leaves => 0.035,
            OverlayKind::Dirt => 0.005,
            OverlayKind::Scuffs => 0.04,
            OverlayKind::Grains => 0.0012,
        }
    }
}

/// Objects scattered at random (deterministically from `seed`) over an area.
#[derive(Clone, Debug)]
pub struct Overlay {
    /// What is scattered.
    pub kind: OverlayKind,
    /// Where (the whole floor when `None`).
    pub area: Option<Rect>,
    /// Mean number of objects per square metre.
    pub per_m2: f64,
    /// When they are there.
    pub when: When,
    /// Seed of their placement.
    pub seed: u64,
    /// The share of them that is there (1: all): each object is kept or not by a draw of
    /// its own, the same whatever the share, so a smaller share keeps a subset of a
    /// larger one's (the leaves still there days later).
    pub keep: f64,
}

/// A large patch laid on the floor (a wet patch, a film of sand), present in some phases.
#[derive(Clone, Debug)]
pub struct Patch {
    /// Its shape, level and finish.
    pub blob: Blob,
    /// When it is there.
    pub when: When,
}

/// How an object's surface looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Finish {
    /// Rounded: a little darker towards its edge (a leaf, a speck).
    Rounded,
    /// Flat: one level over the whole object (a scuff, a film of sand).
    Flat,
    /// Flat and glossy: the camera's LEDs show in it as glints that move with the camera
    /// (a wet patch).
    Glossy,
}

/// One scattered object: an ellipse on the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blob {
    /// Centre in world metres.
    pub center: DVec2,
    /// Semi-axis along `angle_rad`, metres.
    pub semi_major_m: f64,
    /// Semi-axis across, metres.
    pub semi_minor_m: f64,
    /// Orientation of the major axis.
    pub angle_rad: f64,
    /// Gray level of its surface (texel units, 0..255).
    pub value: f32,
    /// How much of the floor below it hides, 0..1.
    pub opacity: f32,
    /// Whether it has a darker midrib along its major axis (a leaf).
    pub midrib: bool,
    /// Its surface.
    pub finish: Finish,
}

/// The floor's brightness in one phase: `texel × gain + offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Appearance {
    /// Multiplies the texture.
    pub gain: f32,
    /// Added after the gain, in texel units.
    pub offset: f32,
}

impl Default for Appearance {
    fn default() -> Self {
        Appearance {
            gain: 1.0,
            offset: 0.0,
        }
    }
}

/// Side of the square cells in which overlay objects are placed.
const OVERLAY_CELL_M: f64 = 0.1;

/// The whole floor.
#[derive(Clone, Debug)]
pub struct Floor {
    /// Textures referenced by index; the first is the base covering everything.
    pub textures: Vec<Texture>,
    /// Regions, later ones on top of earlier ones.
    pub regions: Vec<Region>,
    /// Scattered objects.
    pub overlays: Vec<Overlay>,
    /// Large patches, over the scattered objects.
    pub patches: Vec<Patch>,
    /// Brightness while teaching.
    pub teach_look: Appearance,
    /// Brightness while repeating.
    pub repeat_look: Appearance,
}

impl Floor {
    /// A floor of one texture everywhere, unchanging.
    pub fn uniform(texture: Texture) -> Self {
        Floor {
            textures: vec![texture],
            regions: Vec::new(),
            overlays: Vec::new(),
            patches: Vec::new(),
            teach_look: Appearance::default(),
            repeat_look: Appearance::default(),
        }
    }

    /// The appearance in `phase`.
    pub fn look(&self, phase: Phase) -> Appearance {
        match phase {
            Phase::Teach => self.teach_look,
            Phase::Repeat => self.repeat_look,
        }
    }

    /// The texture index at a world point.
    pub fn texture_at(&self, p: DVec2, phase: Phase) -> usize {
        self.regions
            .iter()
            .rev()
            .find(|r| r.when.active(phase) && r.area.contains(p))
            .map_or(0, |r| r.texture)
    }

    /// The regions (active in `phase`) that a disc touches, topmost last, into `out`; returns
    /// the single texture covering the disc when there is one.
    pub fn textures_near(
        &self,
        c: DVec2,
        r: f64,
        phase: Phase,
        out: &mut Vec<Region>,
    ) -> Option<usize> {
        out.clear();
        let mut single = Some(0);
        for region in self.regions.iter().filter(|g| g.when.active(phase)) {
            if region.area.contains_disc(c, r) {
                out.clear();
                single = Some(region.texture);
            } else if region.area.touches_disc(c, r) {
                single = None;
            } else {
                continue;
            }
            out.push(region.clone());
        }
        single
    }

    /// The objects (active in `phase`) that may show within `r` of `c`, into `out`: the
    /// scattered ones whose centre lies within `r` and their size, then the patches.
    pub fn blobs_near(&self, c: DVec2, r: f64, phase: Phase, out: &mut Vec<Blob>) {
        out.clear();
        for overlay in self.overlays.iter().filter(|o| o.when.active(phase)) {
            let r = r + overlay.kind.reach_m();
            let lo = ((c - r) / OVERLAY_CELL_M).floor();
            let hi = ((c + r) / OVERLAY_CELL_M).floor();
            for cy in lo.y as i64..=hi.y as i64 {
                for cx in lo.x as i64..=hi.x as i64 {
                    cell_blobs(overlay, cx, cy, |b| {
                        if b.center.distance(c) <= r {
                            out.push(b);
                        }
                    });
                }
            }
        }
        let patches = self.patches.iter().filter(|p| p.when.active(phase));
        out.extend(
            patches
                .filter(|p| p.blob.center.distance(c) <= r + p.blob.semi_major_m)
                .map(|p| p.blob),
        );
    }
}

/// The objects of one overlay cell, from a hash of the cell and the overlay's seed.
fn cell_blobs(overlay: &Overlay, cx: i64, cy: i64, mut emit: impl FnMut(Blob)) {
    let mut h = Hash(
        overlay.seed
            ^ (cx as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (cy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    );
    // Poisson count by inversion (the mean is small).
    let mean = overlay.per_m2 * OVERLAY_CELL_M * OVERLAY_CELL_M;
    let (mut count, mut p, u) = (0u32, (-mean).exp(), h.unit());
    let mut cdf = p;
    while u > cdf && count < 64 {
        count += 1;
        p *= mean / f64::from(count);
        cdf += p;
    }
    // Whether each object is kept: draws of their own, so that the objects' shapes do
    // not depend on the share kept.
    let mut kept = Hash(h.0 ^ 0x5DEE_CE66_D1CE_4E5B);
    for _ in 0..count {
        let keep = kept.unit() < overlay.keep;
        let center = DVec2::new(
            (cx as f64 + h.unit()) * OVERLAY_CELL_M,
            (cy as f64 + h.unit()) * OVERLAY_CELL_M,
        );
        if overlay.area.is_some_and(|a| !a.contains(center)) {
            continue;
        }
        let blob = match overlay.kind {
            OverlayKind::Leaves => {
                let major = 0.015 + 0.02 * h.unit();
                Blob {
                    center,
                    semi_major_m: major,
                    semi_minor_m: major * (0.35 + 0.25 * h.unit()),
                    angle_rad: h.unit() * std::f64::consts::TAU,
                    value: (50.0 + 170.0 * h.unit()) as f32,
                    opacity: 1.0,
                    midrib: true,
                    finish: Finish::Rounded,
                }
            }
            OverlayKind::Dirt => {
                let major = 0.001 + 0.004 * h.unit();
                Blob {
                    center,
                    semi_major_m: major,
                    semi_minor_m: major * (0.5 + 0.5 * h.unit()),
                    angle_rad: h.unit() * std::f64::consts::TAU,
                    value: (20.0 + 50.0 * h.unit()) as f32,
                    opacity: (0.5 + 0.5 * h.unit()) as f32,
                    midrib: false,
                    finish: Finish::Rounded,
                }
            }
            OverlayKind::Scuffs => {
                let major = 0.015 + 0.025 * h.unit();
                Blob {
                    center,
                    semi_major_m: major,
                    semi_minor_m: major * (0.3 + 0.4 * h.unit()),
                    angle_rad: h.unit() * std::f64::consts::TAU,
                    value: (150.0 + 40.0 * h.unit()) as f32,
                    opacity: (0.35 + 0.2 * h.unit()) as f32,
                    midrib: false,
                    finish: Finish::Flat,
                }
            }
            OverlayKind::Grains => {
                let major = 0.0004 + 0.0008 * h.unit();
                Blob {
                    center,
                    semi_major_m: major,
                    semi_minor_m: major * (0.6 + 0.4 * h.unit()),
                    angle_rad: h.unit() * std::f64::consts::TAU,
                    value: (150.0 + 70.0 * h.unit()) as f32,
                    opacity: (0.6 + 0.3 * h.unit()) as f32,
                    midrib: false,
                    finish: Finish::Rounded,
                }
            }
        };
        if keep {
            emit(blob);
        }
    }
}

/// A tiny counter hash (SplitMix64) for placing overlay objects without storing them.
pub(crate) struct Hash(pub(crate) u64);

impl Hash {
    /// The next draw, uniform in 0..1.
    pub(crate) fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
