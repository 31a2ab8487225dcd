//! Fewer than four quadrants, when the floor has changed under the others since teaching (a
//! leaf on one, a patch of sand, leaves come and gone over two): the search may be taken
//! from three that agree, or from two, when they put the image close to where the estimate
//! expects it.
//!
//! A floor that is not the same place lets three of four agree by chance anywhere in the
//! search (1 search in 1500 on the changed floors of the accuracy test, run ten times its
//! length by hand); near the estimate, about 15 times less often. On the next day's leaves
//! the changed quadrant could not be told by its own surface: its best match was 0.7–4
//! times the three's and its surface as distinct as theirs (1 − best / mean 0.23–0.81), as
//! a leaf has edges and a midrib. Two agree by chance more often still, so they must lie
//! closer to the estimate ([`TWO_WITHIN_PX`]), at one place only, and be distinct
//! ([`TWO_MIN_DISTINCTNESS`]); decision 0036.

use super::{Minimum, SearchConfig, Surfaces, minimum_at, spread};
use crate::taken::Taken;

/// The three quadrants' minimum must lie within this many half-resolution pixels of where
/// the estimate expects the image, on each axis (6.25 mm at 0.39 mm per pixel: a few times
/// the odometry's drift between two registered images over a changed floor).
pub const THREE_WITHIN_PX: i32 = 8;

/// Two quadrants' minimum must lie within this many half-resolution pixels of the estimate
/// (2.3 mm: the corrections found outdoors are at most 1.1 mm).
pub const TWO_WITHIN_PX: i32 = 3;

/// ... and be at least this distinct (1 − best / mean SAD over the search; measured with
/// differences capped at `CAP_DN`, as two-nearby is meant to run): those that matched the
/// same ground outdoors were 0.35–0.89, the two on floors that were not the same place
/// that came within [`TWO_WITHIN_PX`] 0.15 and 0.19.
pub const TWO_MIN_DISTINCTNESS: f64 = 0.3;

/// A search taken from fewer than four quadrants: which, their sum's minimum and its mean
/// over the search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Part {
    pub taken: Taken,
    pub minimum: Minimum,
    pub mean: f64,
}

/// Three quadrants, if exactly one can be left out so that the other three agree (within
/// `agree_px`, with one another and with the minimum of their sum, at its rotation) within
/// [`THREE_WITHIN_PX`].
pub(super) fn three_agree(surfaces: &[Surfaces], config: &SearchConfig) -> Option<Part> {
    let mut found = None;
    for left_out in 0..4 {
        let taken = Taken::Three { left_out };
        if let Some(part) = agree_among(surfaces, taken, THREE_WITHIN_PX, config) {
            if found.is_some() {
                return None; // two ways to read it: neither is sure
            }
            found = Some(part);
        }
    }
    found
}

/// Two quadrants that agree within [`TWO_WITHIN_PX`], distinctly, if every pair that does
/// puts the image at the same place (within `agree_px`); of those, the best.
pub(super) fn two_agree(surfaces: &[Surfaces], config: &SearchConfig) -> Option<Part> {
    let mut found: Option<Part> = None;
    for a in 0..4 {
        for b in a + 1..4 {
            let taken = Taken::Two { kept: [a, b] };
            let Some(part) = agree_among(surfaces, taken, TWO_WITHIN_PX, config) else {
                continue;
            };
            if 1.0 - f64::from(part.minimum.sad) / part.mean.max(1.0) < TWO_MIN_DISTINCTNESS {
                continue;
            }
            match found {
                None => found = Some(part),
                Some(other) => {
                    let (m, o) = (part.minimum, other.minimum);
                    if (m.i - o.i).abs() > config.agree_px || (m.j - o.j).abs() > config.agree_px {
                        return None; // two places: neither is sure
                    }
                    if m.sad < o.sad {
                        found = Some(part);
                    }
                }
            }
        }
    }
    found
}

/// The minimum of the sum of the quadrants `taken` and the sum's mean, if their own minima
/// at its rotation agree with one another and with it, and it lies within `within_px` of
/// the estimate.
fn agree_among(
    surfaces: &[Surfaces],
    taken: Taken,
    within_px: i32,
    config: &SearchConfig,
) -> Option<Part> {
    let mut best = (u32::MAX, 0usize, 0usize);
    let (mut sum_all, mut count) = (0u64, 0usize);
    let mut total = Vec::new();
    for (index, per_q) in surfaces.iter().enumerate() {
        total.clear();
        total.resize(per_q[0].len(), 0u32);
        for q in taken.quadrants() {
            for (t, v) in total.iter_mut().zip(&per_q[q]) {
                *t += v;
            }
        }
        count += total.len();
        for (idx, &t) in total.iter().enumerate() {
            sum_all += u64::from(t);
            if t < best.0 {
                best = (t, idx, index);
            }
        }
    }
    let (sad, idx, index) = best;
    let sum = minimum_at(idx, index as i32 - config.steps, sad, config);
    if sum.i.abs() > within_px || sum.j.abs() > within_px {
        return None;
    }
    // The quadrants' own minima, and their sum's in the places of those not taken.
    let mut minima = [sum; 4];
    for (slot, q) in minima.iter_mut().zip(taken.quadrants()) {
        let (at, &sad) = surfaces[index][q]
            .iter()
            .enumerate()
            .min_by_key(|&(_, &e)| e)
            .unwrap_or((0, &0));
        *slot = minimum_at(at, sum.k, sad, config);
    }
    let agree =
        spread(&minima, |m| m.i) <= config.agree_px && spread(&minima, |m| m.j) <= config.agree_px;
    agree.then_some(Part {
        taken,
        minimum: sum,
        mean: sum_all as f64 / count.max(1) as f64,
    })
}
