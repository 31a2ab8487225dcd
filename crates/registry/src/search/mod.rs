//! The absolute search (method.md §4): a registered ground image looked for in the current
//! half-resolution image around where the pose estimate expects it, ±32 pixels and ±15
//! rotation steps of atan(1/128); the four 22 × 22 quadrants' own minima must agree before
//! the whole image's minimum, refined below a pixel and a step, is taken as the pose error;
//! or, by default, three of them near the estimate when the fourth disagrees, or (the
//! `two-nearby` rule) two close to it when the other two do ([`fewer`]). Each pixel's
//! difference may be capped ([`SearchConfig::cap_dn`]: [`CAP_DN`] for floors that change).

mod fewer;

pub use fewer::{THREE_WITHIN_PX, TWO_MIN_DISTINCTNESS, TWO_WITHIN_PX};

use glam::{DMat3, DVec2, DVec3};
use groundtrack_tracker::kernels::{self, Grid, Kernel, KernelError, ROW_READ};
use groundtrack_tracker::{ImagePose, PaddedImage};
use rayon::prelude::*;

use crate::correction::PoseOffset;
use crate::geometry::{Geometry, PATCH_PIXELS, PATCH_SIDE, QUADRANT_SIDE};
use crate::half::HalfImage;
use crate::heading::HeadingFrom;
use crate::learning::ExperienceMode;
use crate::taken::Taken;

/// [`SearchConfig::cap_dn`] for floors that change: about the evened levels' spread (24 DN),
/// so that a pixel of the same ground counts in full and one of a leaf as much as one a few
/// pixels off. With [`QuadrantRule::TwoNearby`] it cut the rejections outdoors on the days
/// after teaching from 2.3–2.8 % to 0.5–0.8 %; but it costs a floor of sharp edges
/// accuracy (the brick photograph), so it is not the default (decision 0036).
pub const CAP_DN: u8 = 25;

/// Parameters of the absolute search. The defaults are method.md §4's.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchConfig {
    /// Translations searched each way, half-resolution pixels (±0.025 m).
    pub range_px: i32,
    /// Rotation steps searched each way.
    pub steps: i32,
    /// One rotation step, radians.
    pub step_rad: f64,
    /// The four quadrants' best translations (at the whole image's best rotation: a
    /// quadrant's own best rotation wanders on smooth floors, decision 0004) must lie
    /// within this many half-resolution pixels of one another, on each axis.
    pub agree_px: i32,
    /// ... and their own best rotations within this many steps (`None`, the default: not
    /// compared; a 22 × 22 quadrant of a smooth floor barely sees a turn, its best
    /// rotation wanders by ten steps and more on a perfect match).
    pub agree_steps: Option<i32>,
    /// Which quadrants must agree.
    pub quadrant_rule: QuadrantRule,
    /// How the estimate takes an accepted search's turn (not the search's own concern: the
    /// localizer's, which takes its config from here).
    pub heading: HeadingFrom,
    /// Whether the path learns from its repeats (the localizer's concern too: carried
    /// here as `heading` is).
    pub experiences: ExperienceMode,
    /// Each pixel's absolute difference counts at most this much in the SAD (DN, of the
    /// evened levels; 255, the default: in full): ground changed since teaching under part
    /// of a quadrant (a leaf, wet, scuffed) then adds about the same at every translation
    /// and leaves the minimum to the ground that did not change.
    pub cap_dn: u8,
    /// Below this mean absolute deviation (DN, of the evened levels: a frame's spread is
    /// brought to 24 DN, scaled by 4 at most) the registered image shows no texture and is
    /// not searched.
    pub min_texture_dn: f32,
}

impl SearchConfig {
    /// The search for floors that change from day to day (decision 0036): differences
    /// capped at [`CAP_DN`], and two quadrants close to the estimate may do.
    pub fn for_changing_floors() -> SearchConfig {
        SearchConfig {
            quadrant_rule: QuadrantRule::TwoNearby,
            cap_dn: CAP_DN,
            ..SearchConfig::default()
        }
    }
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            range_px: 32,
            steps: 15,
            step_rad: (1.0f64 / 128.0).atan(),
            agree_px: 2,
            agree_steps: None,
            quadrant_rule: QuadrantRule::ThreeNearby,
            heading: HeadingFrom::Filtered,
            experiences: ExperienceMode::Off,
            cap_dn: kernels::IN_FULL,
            min_texture_dn: 3.0,
        }
    }
}

/// Which of the four quadrants' minima must agree before a search is accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadrantRule {
    /// None need to (only to show what the rule prevents).
    Off,
    /// All four, as the paper's rule.
    AllFour,
    /// All four, or three when the fourth disagrees (the floor changed under it since
    /// teaching: a leaf) and the three put the image within [`THREE_WITHIN_PX`] of where
    /// the estimate expects it. The pose is then the three's.
    ThreeNearby,
    /// As [`QuadrantRule::ThreeNearby`], or else two that agree distinctly within
    /// [`TWO_WITHIN_PX`] when no other two agree elsewhere. The pose is then the two's.
    TwoNearby,
}

impl QuadrantRule {
    /// Every rule, as named in the config and the log.
    pub const ALL: [QuadrantRule; 4] = [
        QuadrantRule::Off,
        QuadrantRule::AllFour,
        QuadrantRule::ThreeNearby,
        QuadrantRule::TwoNearby,
    ];

    /// Its name in the config (`search.quadrant_rule`) and the log.
    pub fn name(self) -> &'static str {
        match self {
            QuadrantRule::Off => "off",
            QuadrantRule::AllFour => "all-four",
            QuadrantRule::ThreeNearby => "three-nearby",
            QuadrantRule::TwoNearby => "two-nearby",
        }
    }
}

impl std::str::FromStr for QuadrantRule {
    type Err = String;

    /// The rule of that name; the error lists the names.
    fn from_str(name: &str) -> Result<QuadrantRule, String> {
        crate::named::parse(
            &QuadrantRule::ALL,
            QuadrantRule::name,
            name,
            "quadrant rule",
        )
    }
}

/// A minimum of a SAD surface: offsets from the expected place, in half-resolution
/// pixels and rotation steps, and the SAD there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Minimum {
    /// Translation along x.
    pub i: i32,
    /// Translation along y.
    pub j: i32,
    /// Rotation step.
    pub k: i32,
    /// The sum of absolute differences.
    pub sad: u32,
}

/// What became of a search.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The quadrants agree: the correction may be applied.
    Accepted,
    /// The quadrants' minima lie apart: the floor has changed, or it is not this image.
    Disagree,
    /// The whole image's minimum is at the edge of the range: the error is likely larger
    /// than the search reaches.
    OutOfRange,
    /// The registered image is too even to search.
    NoTexture,
}

/// The outcome of one search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchResult {
    /// Accepted or why not.
    pub verdict: Verdict,
    /// The pose error (T, Δθ) at the best match; `None` when the registered image has no
    /// texture to look for, and nothing was searched.
    pub offset: Option<PoseOffset>,
    /// The whole image's minimum (the sum's of the quadrants taken, when fewer than four).
    pub whole: Minimum,
    /// Each quadrant's own minimum over the whole search (top-left, top-right,
    /// bottom-left, bottom-right).
    pub quadrants: [Minimum; 4],
    /// Each quadrant's minimum at the whole image's rotation: what the agreement rule
    /// compares.
    pub placed: [Minimum; 4],
    /// Which quadrants the pose and the measures were taken from.
    pub taken: Taken,
    /// The whole image's best SAD per pixel, DN.
    pub sad_per_px: f32,
    /// How distinct the minimum is: 1 − best SAD / mean SAD over the search.
    pub distinctness: f32,
    /// Whether the sub-pixel refinement converged (else the integer minimum is reported).
    pub refined: bool,
}

/// One registered image to look for, and where.
#[derive(Clone, Copy, Debug)]
pub struct Query<'a> {
    /// Its illuminances, row by row.
    pub reference: &'a [u8; PATCH_PIXELS],
    /// The pose it was registered at.
    pub registered: ImagePose,
    /// The estimated pose of the frame searched (P_SEARCH).
    pub estimate: ImagePose,
}

/// Searches `query` in `frame` with the active SAD kernel, its rotations spread over the
/// current rayon pool (call it inside `ThreadPool::install` to choose the pool).
pub fn search(
    frame: &HalfImage,
    query: &Query,
    config: &SearchConfig,
) -> Result<SearchResult, KernelError> {
    search_with(kernels::active_kernel(), frame, query, config)
}

/// [`search`] with a chosen SAD kernel.
pub fn search_with(
    kernel: Kernel,
    frame: &HalfImage,
    query: &Query,
    config: &SearchConfig,
) -> Result<SearchResult, KernelError> {
    search_among(kernel, frame, query, &[], config).map(|(result, _)| result)
}

/// [`search_with`] for the registered image and `others`, looks of the same ground at the
/// same pose (its experiences, `crate::experience`): each quadrant of each place and turn
/// is taken from whichever of them matches it best, so that a quadrant a leaf has left
/// since teaching matches the image as taught and one a leaf still lies on matches the
/// look that has it. Also says, per quadrant at the minimum, which it was taken from (0
/// the registered image, 1… `others`).
pub fn search_among(
    kernel: Kernel,
    frame: &HalfImage,
    query: &Query,
    others: &[&[u8; PATCH_PIXELS]],
    config: &SearchConfig,
) -> Result<(SearchResult, [usize; 4]), KernelError> {
    let geometry = frame.geometry();
    let mut result = SearchResult {
        verdict: Verdict::NoTexture,
        offset: None,
        whole: Minimum::default(),
        quadrants: [Minimum::default(); 4],
        placed: [Minimum::default(); 4],
        taken: Taken::Four,
        sad_per_px: 0.0,
        distinctness: 0.0,
        refined: false,
    };
    if texture_dn(query.reference) < config.min_texture_dn {
        return Ok((result, [0; 4]));
    }
    let looks: Vec<&[u8; PATCH_PIXELS]> = std::iter::once(query.reference)
        .chain(others.iter().copied())
        .collect();
    // each[look][k][q][j·n + i], and their least, quadrant by quadrant.
    let mut each = looks
        .iter()
        .map(|&reference| {
            let quadrants = Quadrants::new(reference);
            let query = Query {
                reference,
                ..*query
            };
            all_surfaces(
                kernel,
                frame.padded(),
                &geometry,
                &query,
                config,
                &quadrants,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    // One look (the paper's search): its surfaces as they are, not copied.
    let surfaces = match each.len() {
        1 => each.pop().unwrap_or_default(),
        _ => least_of(&each),
    };

    let (mut whole, best_q, mean_sad) = minima(&surfaces, config);
    result.whole = whole;
    result.quadrants = best_q;
    result.sad_per_px = whole.sad as f32 / PATCH_PIXELS as f32;
    result.distinctness = (1.0 - f64::from(whole.sad) / mean_sad.max(1.0)) as f32;

    // Where each quadrant puts the image at the whole image's rotation: a quadrant off the
    // centre moves sideways when it turns (12 steps move its centre 1.5 px), and a smooth
    // quadrant's own best rotation wanders by many steps, so its own best translation
    // would wander with it.
    let slice = &surfaces[(whole.k + config.steps) as usize];
    let placed: [Minimum; 4] = std::array::from_fn(|q| {
        let (idx, &sad) = slice[q]
            .iter()
            .enumerate()
            .min_by_key(|&(_, &e)| e)
            .unwrap_or((0, &0));
        minimum_at(idx, whole.k, sad, config)
    });
    result.placed = placed;
    let all_four = spread(&placed, |m| m.i) <= config.agree_px
        && spread(&placed, |m| m.j) <= config.agree_px
        && config
            .agree_steps
            .is_none_or(|s| spread(&best_q, |m| m.k) <= s);
    let partial = match config.quadrant_rule {
        QuadrantRule::Off | QuadrantRule::AllFour => None,
        _ if all_four => None,
        QuadrantRule::ThreeNearby => fewer::three_agree(&surfaces, config),
        QuadrantRule::TwoNearby => {
            fewer::three_agree(&surfaces, config).or_else(|| fewer::two_agree(&surfaces, config))
        }
    };
    if let Some(part) = partial {
        // The pose and the measures are those of the quadrants taken from here on.
        let pixels = (PATCH_PIXELS / 4 * part.taken.count()) as f32;
        result.taken = part.taken;
        result.sad_per_px = part.minimum.sad as f32 / pixels;
        result.distinctness = (1.0 - f64::from(part.minimum.sad) / part.mean.max(1.0)) as f32;
        whole = part.minimum;
    }
    let agree = match config.quadrant_rule {
        QuadrantRule::Off => true,
        QuadrantRule::AllFour => all_four,
        QuadrantRule::ThreeNearby | QuadrantRule::TwoNearby => all_four || partial.is_some(),
    };
    // The integer minimum as a pose error, then refined on the image itself. A quadrant
    // of wood grain barely sees a turn, and on smooth floors even the whole image's
    // minimum can be a few steps off in rotation; the refinement may move that far.
    let theta0 = f64::from(whole.k) * config.step_rad;
    let model = Model::at_step(&geometry, query, config, whole.k);
    let t0 = model.translation_for_shift(DVec2::new(f64::from(whole.i), f64::from(whole.j)));
    let mut found = PoseOffset {
        t_px: t0,
        theta_rad: theta0,
    };
    // Each quadrant refined on the look it was taken from at the minimum.
    let n = (2 * config.range_px + 1) as usize;
    let at = ((whole.j + config.range_px) as usize) * n + (whole.i + config.range_px) as usize;
    let k = (whole.k + config.steps) as usize;
    let chosen: [usize; 4] = std::array::from_fn(|q| {
        (0..each.len())
            .min_by_key(|&c| {
                (each[c].get(k)).map_or(u32::MAX, |s| s[q].get(at).copied().unwrap_or(u32::MAX))
            })
            .unwrap_or(0)
    });
    let mut composite = *query.reference;
    for (i, v) in composite.iter_mut().enumerate() {
        let (a, b) = (i % PATCH_SIDE, i / PATCH_SIDE);
        *v = looks[chosen[quadrant_of(a, b)]][i];
    }
    let refined_on = Query {
        reference: &composite,
        ..*query
    };
    if let Some(refined) = refine(frame.padded(), &geometry, &refined_on, found, result.taken) {
        let moved_px = (refined.t_px.x - t0.x).hypot(refined.t_px.y - t0.y);
        if moved_px <= 4.0 && (refined.theta_rad - theta0).abs() <= 8.0 * config.step_rad {
            (found, result.refined) = (refined, true);
        }
    }
    result.offset = Some(found);
    result.whole = whole;
    // Beyond the range: the error is likely larger than the search reaches.
    let turn_limit = f64::from(config.steps) * config.step_rad;
    let at_edge = whole.i.abs() == config.range_px
        || whole.j.abs() == config.range_px
        || if result.refined {
            found.theta_rad.abs() > turn_limit
        } else {
            whole.k.abs() == config.steps
        };
    result.verdict = if !agree {
        Verdict::Disagree
    } else if at_edge {
        Verdict::OutOfRange
    } else {
        Verdict::Accepted
    };
    Ok((result, chosen))
}

/// The least of several looks' surfaces, rotation by rotation and quadrant by quadrant.
fn least_of(each: &[Vec<Surfaces>]) -> Vec<Surfaces> {
    let mut out = each.first().cloned().unwrap_or_default();
    for other in each.iter().skip(1) {
        for (rotation, theirs) in out.iter_mut().zip(other) {
            for (mine, theirs) in rotation.iter_mut().zip(theirs) {
                for (m, t) in mine.iter_mut().zip(theirs) {
                    *m = (*m).min(*t);
                }
            }
        }
    }
    out
}

/// The registered image's pixels as `frame` shows them where `query` and the pose error
/// `offset` put it (Catmull–Rom): the ground at the registered pose, as it looks now.
pub fn aligned_patch(frame: &HalfImage, query: &Query, offset: &PoseOffset) -> [u8; PATCH_PIXELS] {
    let geometry = frame.geometry();
    let model = Model::new(&geometry, query, offset);
    std::array::from_fn(|i| {
        let p = Geometry::to_half(model.position(i % PATCH_SIDE, i / PATCH_SIDE));
        let (v, _, _) = frame.padded().sample_with_gradient(p.x as f32, p.y as f32);
        v.round().clamp(0.0, 255.0) as u8
    })
}

/// How far apart the minima lie along one axis (`f` picks it).
pub(crate) fn spread(minima: &[Minimum; 4], f: fn(&Minimum) -> i32) -> i32 {
    let values = minima.iter().map(f);
    values.clone().max().unwrap_or(0) - values.min().unwrap_or(0)
}

/// The minimum at index `idx` of a surface of rotation step `k`.
fn minimum_at(idx: usize, k: i32, sad: u32, config: &SearchConfig) -> Minimum {
    let n = (2 * config.range_px + 1) as usize;
    Minimum {
        i: (idx % n) as i32 - config.range_px,
        j: (idx / n) as i32 - config.range_px,
        k,
        sad,
    }
}

/// The whole image's minimum (the sum of the quadrants), each quadrant's own minimum, and
/// the mean of the whole image's SAD over the search.
fn minima(surfaces: &[Surfaces], config: &SearchConfig) -> (Minimum, [Minimum; 4], f64) {
    // (sad, index, step) of the whole image and of each quadrant, and the sum, per rotation
    // on the pool; then in order, so that ties go to the first as in one scan.
    type Best = (u32, usize, i32);
    let per_rotation: Vec<(Best, [Best; 4], u64)> = surfaces
        .par_iter()
        .enumerate()
        .map(|(index, per_q)| {
            let k = index as i32 - config.steps;
            let mut whole = (u32::MAX, 0, k);
            let mut quadrants = [(u32::MAX, 0, k); 4];
            let mut sum = 0u64;
            for idx in 0..per_q[0].len() {
                let mut total = 0u32;
                for (q, surface) in per_q.iter().enumerate() {
                    total += surface[idx];
                    if surface[idx] < quadrants[q].0 {
                        quadrants[q] = (surface[idx], idx, k);
                    }
                }
                sum += u64::from(total);
                if total < whole.0 {
                    whole = (total, idx, k);
                }
            }
            (whole, quadrants, sum)
        })
        .collect();
    let first = |a: Best, b: Best| if b.0 < a.0 { b } else { a };
    let start = ((u32::MAX, 0, 0), [(u32::MAX, 0, 0); 4], 0u64);
    let (whole, quadrants, sum) = per_rotation.into_iter().fold(start, |acc, r| {
        (
            first(acc.0, r.0),
            std::array::from_fn(|q| first(acc.1[q], r.1[q])),
            acc.2 + r.2,
        )
    });
    let count = surfaces.iter().map(|s| s[0].len()).sum::<usize>().max(1);
    let as_minimum = |(sad, idx, k): Best| minimum_at(idx, k, sad, config);
    (
        as_minimum(whole),
        quadrants.map(as_minimum),
        sum as f64 / count as f64,
    )
}

/// Mean absolute deviation from the mean, DN.
fn texture_dn(reference: &[u8]) -> f32 {
    let mean = reference.iter().map(|&v| f32::from(v)).sum::<f32>() / reference.len() as f32;
    reference
        .iter()
        .map(|&v| (f32::from(v) - mean).abs())
        .sum::<f32>()
        / reference.len() as f32
}

/// The quadrant of the registered image's pixel `(a, b)`: 0 top-left … 3 bottom-right.
fn quadrant_of(a: usize, b: usize) -> usize {
    (b / QUADRANT_SIDE) * 2 + a / QUADRANT_SIDE
}

/// The registered image's pixels sorted into the four quadrants.
struct Quadrants {
    /// Per quadrant: (a, b) of each pixel and its illuminance.
    pixels: [Vec<(usize, usize)>; 4],
    refs: [Vec<u8>; 4],
}

impl Quadrants {
    fn new(reference: &[u8; PATCH_PIXELS]) -> Quadrants {
        let mut pixels: [Vec<(usize, usize)>; 4] = Default::default();
        let mut refs: [Vec<u8>; 4] = Default::default();
        for b in 0..PATCH_SIDE {
            for a in 0..PATCH_SIDE {
                let q = quadrant_of(a, b);
                pixels[q].push((a, b));
                refs[q].push(reference[b * PATCH_SIDE + a]);
            }
        }
        Quadrants { pixels, refs }
    }
}

/// Where the registered image's pixels are expected in the current frame for a
/// hypothesised pose error (T, Δθ): pixel `o` (offset from the centre when registered)
/// is at `c + R(θ_r − θ')·o + R(−θ')·(t_r − t_est − T)` with `θ' = θ_est + Δθ`.
struct Model {
    centre: DVec2,
    /// R(θ_r − θ') as (cos, sin).
    turn: DVec2,
    /// R(−θ')·(t_r − t_est − T).
    shift: DVec2,
    /// θ'.
    heading: f64,
    geometry: Geometry,
}

impl Model {
    fn new(geometry: &Geometry, query: &Query, offset: &PoseOffset) -> Model {
        let t = offset.t_px;
        let heading = query.estimate.theta_rad + offset.theta_rad;
        let (s, c) = (query.registered.theta_rad - heading).sin_cos();
        let (dx, dy) = (
            query.registered.x_px - query.estimate.x_px - t.x,
            query.registered.y_px - query.estimate.y_px - t.y,
        );
        let (hs, hc) = (-heading).sin_cos();
        Model {
            centre: geometry.centre(),
            turn: DVec2::new(c, s),
            shift: DVec2::new(hc * dx - hs * dy, hs * dx + hc * dy),
            heading,
            geometry: *geometry,
        }
    }

    /// The model of rotation step `k` and no translation error, as the SAD search tries.
    fn at_step(geometry: &Geometry, query: &Query, config: &SearchConfig, k: i32) -> Model {
        let offset = PoseOffset {
            t_px: DVec2::ZERO,
            theta_rad: f64::from(k) * config.step_rad,
        };
        Model::new(geometry, query, &offset)
    }

    /// Full-resolution position of registered pixel `(a, b)`.
    fn position(&self, a: usize, b: usize) -> DVec2 {
        let o = self.geometry.patch_offset(a, b);
        let DVec2 { x: c, y: s } = self.turn;
        DVec2::new(
            self.centre.x + c * o.x - s * o.y + self.shift.x,
            self.centre.y + s * o.x + c * o.y + self.shift.y,
        )
    }

    /// The pose error T that moves the image by `shift` half-resolution pixels:
    /// `−R(θ')·(2·shift)`.
    fn translation_for_shift(&self, shift: DVec2) -> DVec2 {
        let (s, c) = self.heading.sin_cos();
        let DVec2 { x, y } = 2.0 * shift;
        DVec2::new(-(c * x - s * y), -(s * x + c * y))
    }
}

/// Four SAD surfaces, one per quadrant, `n × n` with x innermost.
type Surfaces = [Vec<u32>; 4];

/// Every rotation's quadrant surfaces, in order from `−steps` to `steps`. Rotation 0 is
/// computed in full (decision 0012: 4.4 ms against 7.9 on two cores); each next step out only for the pixels whose rounded position it
/// changes (a quarter of them, those far from the centre): the new surface is the last
/// plus their sums at the new places minus their sums at the old, exactly. The two
/// directions run side by side on the pool.
fn all_surfaces(
    kernel: Kernel,
    image: &PaddedImage,
    geometry: &Geometry,
    query: &Query,
    config: &SearchConfig,
    quadrants: &Quadrants,
) -> Result<Vec<Surfaces>, KernelError> {
    let range = config.range_px;
    let bases = |k: i32| {
        bases(
            image,
            &Model::at_step(geometry, query, config, k),
            quadrants,
            range,
        )
    };
    let centre_bases = bases(0);
    let cap = config.cap_dn;
    let centre = full_surfaces(kernel, image, &centre_bases, quadrants, range, cap)?;
    let chain = |sign: i32| -> Result<Vec<Surfaces>, KernelError> {
        let mut out: Vec<Surfaces> = Vec::with_capacity(config.steps as usize);
        let mut last_bases = centre_bases.clone();
        for step in 1..=config.steps {
            let next_bases = bases(sign * step);
            let last = out.last().unwrap_or(&centre);
            let next = stepped_surfaces(
                kernel,
                image,
                last,
                &last_bases,
                &next_bases,
                quadrants,
                range,
                cap,
            )?;
            out.push(next);
            last_bases = next_bases;
        }
        Ok(out)
    };
    let (up, down) = rayon::join(|| chain(1), || chain(-1));
    let (up, mut down) = (up?, down?);
    down.reverse();
    down.push(centre);
    down.extend(up);
    Ok(down)
}

/// Each quadrant's pixels' base addresses (translation −range, −range) for one rotation,
/// clamped so that every read of the search stays in the padded image.
fn bases(image: &PaddedImage, model: &Model, quadrants: &Quadrants, range: i32) -> [Vec<u32>; 4] {
    let n = i64::from(2 * range + 1);
    let pad = i64::from(image.pad());
    let stride = image.stride();
    let rows = (image.data().len() / stride) as i64;
    // Every base leaves room for the whole grid: n rows, and n + 32 bytes along a row.
    let max_bx = stride as i64 - n - ROW_READ as i64;
    let max_by = rows - n;
    std::array::from_fn(|q| {
        quadrants.pixels[q]
            .iter()
            .map(|&(a, b)| {
                let half = Geometry::to_half(model.position(a, b)).round();
                let bx = (half.x as i64 - i64::from(range) + pad).clamp(0, max_bx);
                let by = (half.y as i64 - i64::from(range) + pad).clamp(0, max_by);
                (by as usize * stride + bx as usize) as u32
            })
            .collect()
    })
}

/// The quadrants' surfaces of pixels at `bases`, in full.
fn full_surfaces(
    kernel: Kernel,
    image: &PaddedImage,
    bases: &[Vec<u32>; 4],
    quadrants: &Quadrants,
    range: i32,
    cap: u8,
) -> Result<Surfaces, KernelError> {
    let n = (2 * range + 1) as usize;
    let mut out: Surfaces = Default::default();
    // The quadrants side by side: this rotation is the one the two chains wait for.
    out.par_iter_mut()
        .enumerate()
        .try_for_each(|(q, surface)| {
            surface.resize(n * n, 0);
            add_sums(
                kernel,
                image,
                &bases[q],
                &quadrants.refs[q],
                n,
                cap,
                surface,
            )
        })?;
    Ok(out)
}

/// The surfaces after moving from `last_bases` to `next_bases`: `last`, plus the moved
/// pixels' sums at their new places, minus their sums at the old (in wrapping arithmetic,
/// which is exact because every true sum fits).
#[allow(clippy::too_many_arguments)]
fn stepped_surfaces(
    kernel: Kernel,
    image: &PaddedImage,
    last: &Surfaces,
    last_bases: &[Vec<u32>; 4],
    next_bases: &[Vec<u32>; 4],
    quadrants: &Quadrants,
    range: i32,
    cap: u8,
) -> Result<Surfaces, KernelError> {
    let n = (2 * range + 1) as usize;
    let mut out: Surfaces = Default::default();
    let mut removed = vec![0u32; n * n];
    let (mut old, mut new, mut refs) = (Vec::new(), Vec::new(), Vec::new());
    for q in 0..4 {
        old.clear();
        new.clear();
        refs.clear();
        for ((&o, &nb), &r) in last_bases[q]
            .iter()
            .zip(&next_bases[q])
            .zip(&quadrants.refs[q])
        {
            if o != nb {
                old.push(o);
                new.push(nb);
                refs.push(r);
            }
        }
        let mut surface = last[q].clone();
        add_sums(kernel, image, &new, &refs, n, cap, &mut surface)?;
        removed.fill(0);
        add_sums(kernel, image, &old, &refs, n, cap, &mut removed)?;
        for (s, r) in surface.iter_mut().zip(&removed) {
            *s = s.wrapping_sub(*r);
        }
        out[q] = surface;
    }
    Ok(out)
}

/// Adds the SADs of pixels `refs` at `bases` over the `n × n` translations to `surface`.
/// The kernels do at most 32 translations along a row: 65 take three passes.
fn add_sums(
    kernel: Kernel,
    image: &PaddedImage,
    bases: &[u32],
    refs: &[u8],
    n: usize,
    cap: u8,
    surface: &mut [u32],
) -> Result<(), KernelError> {
    if bases.is_empty() {
        return Ok(());
    }
    let passes = n.div_ceil(kernels::MAX_NX);
    let width = n.div_ceil(passes);
    let mut chunk = vec![0u32; n * width];
    let mut shifted = Vec::with_capacity(bases.len());
    for start in (0..n).step_by(width) {
        let nx = width.min(n - start);
        shifted.clear();
        shifted.extend(bases.iter().map(|&b| b + start as u32));
        let grid = Grid {
            image: image.data(),
            stride: image.stride(),
            bases: &shifted,
            refs,
            nx,
            ny: n,
            cap,
        };
        chunk[..nx * n].fill(0);
        kernels::sad_grid_with(kernel, &grid, &mut chunk)?;
        for j in 0..n {
            for (s, c) in surface[j * n + start..j * n + start + nx]
                .iter_mut()
                .zip(&chunk[j * nx..(j + 1) * nx])
            {
                *s = s.wrapping_add(*c);
            }
        }
    }
    Ok(())
}

/// Gauss–Newton iterations of the refinement at most.
const REFINE_ITERATIONS: usize = 20;
/// Residuals beyond this (DN) count less (Huber).
const HUBER_DN: f64 = 15.0;

/// Refines the pose error (T, Δθ) from the integer minimum by Gauss–Newton on the
/// Catmull–Rom-interpolated half-resolution frame, over the pixels of the quadrants
/// `taken`. `None` when the normal equations are singular, it does not
/// converge, or it ends worse than it began.
fn refine(
    image: &PaddedImage,
    geometry: &Geometry,
    query: &Query,
    start: PoseOffset,
    taken: Taken,
) -> Option<PoseOffset> {
    let centre = geometry.centre();
    let mut start_loss = None;
    let mut converged = false;
    let mut at = start;
    for _ in 0..=REFINE_ITERATIONS {
        let model = Model::new(geometry, query, &at);
        let (hs, hc) = (-model.heading).sin_cos();
        let mut h = DMat3::ZERO;
        let mut g = DVec3::ZERO;
        let mut loss = 0.0;
        for (n, &reference) in query.reference.iter().enumerate() {
            let (a, b) = (n % PATCH_SIDE, n / PATCH_SIDE);
            if !taken.uses(quadrant_of(a, b)) {
                continue;
            }
            let p = model.position(a, b);
            let rel = p - centre;
            let half = Geometry::to_half(p);
            let (v, gx, gy) = image.sample_with_gradient(half.x as f32, half.y as f32);
            let r = f64::from(v) - f64::from(reference);
            let (gx, gy) = (f64::from(gx) / 2.0, f64::from(gy) / 2.0);
            // ∂p/∂T = −R(−θ'); ∂p/∂Δθ = −J·(p − c) = (rel.y, −rel.x).
            let jt = (-(gx * hc + gy * hs), -(-gx * hs + gy * hc));
            let j = DVec3::new(jt.0, jt.1, gx * rel.y - gy * rel.x);
            let (w, l) = if r.abs() <= HUBER_DN {
                (1.0, 0.5 * r * r)
            } else {
                (HUBER_DN / r.abs(), HUBER_DN * (r.abs() - 0.5 * HUBER_DN))
            };
            loss += l;
            h += DMat3::from_cols(j * j.x, j * j.y, j * j.z) * w;
            g += j * (w * r);
        }
        let first_loss = *start_loss.get_or_insert(loss);
        if converged {
            return (loss <= first_loss).then_some(at);
        }
        if h.determinant().abs() < 1e-9 {
            return None;
        }
        let d = h.inverse() * g;
        at.t_px -= d.truncate();
        at.theta_rad -= d.z;
        // One more pass measures the cost where it ended.
        converged = d.x.abs().max(d.y.abs()) < 2e-3 && d.z.abs() < 2e-5;
        if !(at.t_px.is_finite() && at.theta_rad.is_finite()) {
            return None;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use groundtrack_tracker::GrayImage;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    /// A half-resolution image of `data` (512 × 480).
    fn half_of(data: &[u8]) -> HalfImage {
        let mut half = HalfImage::new(Geometry::new(512, 480).unwrap());
        half.load(&GrayImage::new(512, 480, 512, data).unwrap())
            .unwrap();
        half
    }

    /// A blotchy random frame: noise smoothed over a few pixels, so it has texture at the
    /// half resolution's scale.
    fn frame(seed: u64) -> Vec<u8> {
        let mut rng = Pcg64::seed_from_u64(seed);
        let coarse: Vec<f32> = (0..64 * 60).map(|_| rng.random_range(0.0..255.0)).collect();
        (0..512 * 480)
            .map(|i| {
                let (x, y) = ((i % 512) as f32 / 8.0, (i / 512) as f32 / 8.0);
                let (x0, y0) = (x.floor() as usize, y.floor() as usize);
                let (fx, fy) = (x - x0 as f32, y - y0 as f32);
                let at = |xx: usize, yy: usize| coarse[yy.min(59) * 64 + xx.min(63)];
                let v = at(x0, y0) * (1.0 - fx) * (1.0 - fy)
                    + at(x0 + 1, y0) * fx * (1.0 - fy)
                    + at(x0, y0 + 1) * (1.0 - fx) * fy
                    + at(x0 + 1, y0 + 1) * fx * fy;
                v as u8
            })
            .collect()
    }

    /// Stepping the rotations out from 0 gives every surface exactly as computing it
    /// afresh would, with the estimate off the registered place (so the steps move many
    /// pixels).
    #[test]
    fn stepped_surfaces_equal_fresh_ones() {
        let geometry = Geometry::new(512, 480).unwrap();
        let half = half_of(&frame(3));
        let reference = half.patch();
        let query = Query {
            reference: &reference,
            registered: ImagePose {
                x_px: 3.0,
                y_px: -2.0,
                theta_rad: 0.4,
            },
            estimate: ImagePose {
                x_px: -20.0,
                y_px: 15.0,
                theta_rad: 0.35,
            },
        };
        let config = SearchConfig::default();
        let quadrants = Quadrants::new(&reference);
        let image = half.padded();
        let stepped = all_surfaces(
            Kernel::Scalar,
            image,
            &geometry,
            &query,
            &config,
            &quadrants,
        )
        .unwrap();
        assert_eq!(stepped.len(), 31);
        for (k, surfaces) in (-config.steps..=config.steps).zip(&stepped) {
            let b = bases(
                image,
                &Model::at_step(&geometry, &query, &config, k),
                &quadrants,
                config.range_px,
            );
            let (range, cap) = (config.range_px, config.cap_dn);
            let fresh = full_surfaces(Kernel::Scalar, image, &b, &quadrants, range, cap).unwrap();
            assert!(fresh == *surfaces, "rotation {k}");
        }
    }

    /// `data` with the scene moved `dx` px right and `dy` down (the camera moved by
    /// −(dx, dy) in frame-0 axes).
    fn moved(data: &[u8], dx: usize, dy: usize) -> Vec<u8> {
        let mut moved = vec![0u8; 512 * 480];
        for y in dy..480 {
            for x in dx..512 {
                moved[y * 512 + x] = data[(y - dy) * 512 + x - dx];
            }
        }
        moved
    }

    /// The registered image taken from a frame, looked for in the frame shifted by a whole
    /// number of full-resolution pixel pairs: found exactly, by every kernel alike.
    #[test]
    fn finds_a_shift_and_every_kernel_agrees() {
        let data = frame(1);
        let reference = half_of(&data).patch();
        // The scene moves 12 px right and 6 px down in the image (6 and 3 half pixels).
        let half = half_of(&moved(&data, 12, 6));
        let query = Query {
            reference: &reference,
            registered: ImagePose::default(),
            estimate: ImagePose::default(),
        };
        let config = SearchConfig::default();
        let active = search(&half, &query, &config).unwrap();
        let scalar = search_with(Kernel::Scalar, &half, &query, &config).unwrap();
        assert_eq!(active, scalar);
        assert_eq!(active.verdict, Verdict::Accepted);
        // (A smooth floor hardly tells one rotation step from the next: the integer
        // minimum's rotation may be off by a few, the refined one is not.)
        assert_eq!((active.whole.i, active.whole.j), (6, 3));
        let offset = active.offset.unwrap();
        assert!(
            offset.t_px.distance(DVec2::new(-12.0, -6.0)) < 0.05,
            "{active:?}"
        );
        assert!(offset.theta_rad.abs() < 1e-3);
        // Another frame altogether: the quadrants disagree.
        let other = half_of(&frame(2));
        assert_eq!(
            search(&other, &query, &config).unwrap().verdict,
            Verdict::Disagree
        );
        // A blank registered image is not searched.
        let blank = [128u8; PATCH_PIXELS];
        let query = Query {
            reference: &blank,
            ..query
        };
        assert_eq!(
            search(&half, &query, &config).unwrap().verdict,
            Verdict::NoTexture
        );
    }

    /// A flat "leaf" over the top-left quadrant of where the registered image now lies:
    /// the paper's rule rejects the search; three-nearby takes it from the other three,
    /// exactly, as long as they put the image near the estimate.
    #[test]
    fn three_quadrants_are_taken_near_the_estimate_when_the_fourth_is_covered() {
        let data = frame(1);
        let reference = half_of(&data).patch();
        let query = Query {
            reference: &reference,
            registered: ImagePose::default(),
            estimate: ImagePose::default(),
        };
        // The registered square covers full-resolution x 212..300, y 196..284 of frame 0;
        // moved by (dx, dy), its top-left quadrant lies at x 212+dx..256+dx.
        let leaf = |dx: usize, dy: usize| {
            let mut frame = moved(&data, dx, dy);
            for y in 196 + dy..240 + dy {
                frame[y * 512 + 212 + dx..y * 512 + 256 + dx].fill(90);
            }
            half_of(&frame)
        };
        let four = SearchConfig {
            quadrant_rule: QuadrantRule::AllFour,
            ..SearchConfig::default()
        };
        let three = SearchConfig::default();
        let near = leaf(12, 6);
        assert_eq!(
            search(&near, &query, &four).unwrap().verdict,
            Verdict::Disagree
        );
        let found = search(&near, &query, &three).unwrap();
        assert_eq!(found.verdict, Verdict::Accepted, "{found:?}");
        assert_eq!(found.taken, Taken::Three { left_out: 0 });
        assert_eq!((found.whole.i, found.whole.j), (6, 3));
        let offset = found.offset.unwrap();
        assert!(
            offset.t_px.distance(DVec2::new(-12.0, -6.0)) < 0.05,
            "{found:?}"
        );
        assert_eq!(
            found,
            search_with(Kernel::Scalar, &near, &query, &three).unwrap()
        );
        // 20 half pixels from the estimate: beyond THREE_WITHIN_PX, the three are not
        // taken (all four would be, uncovered).
        let far = leaf(40, 6);
        let refused = search(&far, &query, &three).unwrap();
        assert_eq!(refused.verdict, Verdict::Disagree, "{refused:?}");
        assert_eq!(refused.taken, Taken::Four);
        let uncovered = half_of(&moved(&data, 40, 6));
        assert_eq!(
            search(&uncovered, &query, &three).unwrap().verdict,
            Verdict::Accepted
        );
        // Another frame altogether: no three agree either.
        let other = half_of(&frame(2));
        assert_eq!(
            search(&other, &query, &three).unwrap().verdict,
            Verdict::Disagree
        );
    }

    /// A flat "leaf" over the top two quadrants: three-nearby rejects the search; two-nearby
    /// takes it from the bottom two, as long as they put the image within TWO_WITHIN_PX of
    /// the estimate.
    #[test]
    fn two_quadrants_are_taken_close_to_the_estimate_when_two_are_covered() {
        let data = frame(1);
        let reference = half_of(&data).patch();
        let query = Query {
            reference: &reference,
            registered: ImagePose::default(),
            estimate: ImagePose::default(),
        };
        let leaf = |dx: usize, dy: usize| {
            let mut frame = moved(&data, dx, dy);
            for y in 196 + dy..240 + dy {
                frame[y * 512 + 212 + dx..y * 512 + 300 + dx].fill(90);
            }
            half_of(&frame)
        };
        let three = SearchConfig::default();
        assert_eq!(three.quadrant_rule, QuadrantRule::ThreeNearby);
        let two = SearchConfig::for_changing_floors();
        let near = leaf(4, 2);
        assert_eq!(
            search(&near, &query, &three).unwrap().verdict,
            Verdict::Disagree
        );
        let found = search(&near, &query, &two).unwrap();
        assert_eq!(found.verdict, Verdict::Accepted, "{found:?}");
        assert_eq!(found.taken, Taken::Two { kept: [2, 3] });
        assert_eq!((found.whole.i, found.whole.j), (2, 1));
        // Half the pixels: 0.10 px off (measured), where three quadrants are within 0.05.
        let offset = found.offset.unwrap();
        assert!(
            offset.t_px.distance(DVec2::new(-4.0, -2.0)) < 0.15,
            "{found:?}"
        );
        assert_eq!(
            found,
            search_with(Kernel::Scalar, &near, &query, &two).unwrap()
        );
        // 6 and 3 half pixels from the estimate: beyond TWO_WITHIN_PX, not taken.
        let far = leaf(12, 6);
        let refused = search(&far, &query, &two).unwrap();
        assert_eq!(refused.verdict, Verdict::Disagree, "{refused:?}");
        assert_eq!(refused.taken, Taken::Four);
        // Another frame altogether: no two agree distinctly near the estimate.
        let other = half_of(&frame(2));
        assert_eq!(
            search(&other, &query, &two).unwrap().verdict,
            Verdict::Disagree
        );
    }

    /// A bright spot over half of the top-left quadrant of where the registered image now
    /// lies: counted in full its differences pull that quadrant's minimum away from the
    /// others' (the paper's rule rejects); capped, they weigh the same at every
    /// translation, and all four agree.
    #[test]
    fn capped_differences_let_a_partly_covered_quadrant_agree() {
        let data = frame(1);
        let reference = half_of(&data).patch();
        let query = Query {
            reference: &reference,
            registered: ImagePose::default(),
            estimate: ImagePose::default(),
        };
        let mut covered = moved(&data, 4, 2);
        let mut rng = Pcg64::seed_from_u64(3);
        for y in 198..220 {
            for x in 216..260 {
                covered[y * 512 + x] = rng.random_range(200..=255);
            }
        }
        let covered = half_of(&covered);
        let paper = |cap_dn| SearchConfig {
            quadrant_rule: QuadrantRule::AllFour,
            cap_dn,
            ..SearchConfig::default()
        };
        let capped = search(&covered, &query, &paper(CAP_DN)).unwrap();
        assert_eq!(capped.verdict, Verdict::Accepted, "{capped:?}");
        let in_full = search(&covered, &query, &paper(kernels::IN_FULL)).unwrap();
        assert_eq!(in_full.verdict, Verdict::Disagree, "{in_full:?}");
    }
}
