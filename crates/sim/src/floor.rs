//! The simulated floor: a base texture, rectangular regions laid over it (a carpet tile, a
//! stretch of asphalt), scattered objects (leaves, dirt), and an appearance (brightness)
//! that can differ between teaching and repeating.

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

    /// The overlay objects (active in `phase`) whose centre lies within `r` of `c`, into `out`.
    pub fn blobs_near(&self, c: DVec2, r: f64, phase: Phase, out: &mut Vec<Blob>) {
        out.clear();
        for overlay in self.overlays.iter().filter(|o| o.when.active(phase)) {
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
    for _ in 0..count {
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
                }
            }
        };
        emit(blob);
    }
}

/// A tiny counter hash (SplitMix64) for placing overlay objects without storing them.
struct Hash(u64);

impl Hash {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
