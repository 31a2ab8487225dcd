//! Three quadrants that agree and a fourth the floor has changed under since teaching (a
//! leaf on it, a patch of sand): the search may be taken from the three, when they put the
//! image close to where the estimate expects it. A floor that is not the same place lets
//! three of four agree by chance anywhere in the search (1 search in 1500 on the changed
//! floors of the accuracy test, run ten times its length by hand); near the estimate,
//! about 15 times less often. On the next day's leaves the changed quadrant could not be
//! told by its own surface: its best match was 0.7–4 times the three's and its surface as
//! distinct as theirs (1 − best / mean 0.23–0.81), as a leaf has edges and a midrib.

use super::{Minimum, SearchConfig, Surfaces, minimum_at, spread};

/// The three quadrants' minimum must lie within this many half-resolution pixels of where
/// the estimate expects the image, on each axis (6.25 mm at 0.39 mm per pixel: a few times
/// the odometry's drift between two registered images over a changed floor).
pub const THREE_WITHIN_PX: i32 = 8;

/// The quadrant left out, the other three's minimum and the mean of their sum over the
/// search, if exactly one quadrant can be left out so that the other three agree (within
/// `agree_px`, with one another and with the minimum of their sum, at its rotation) within
/// [`THREE_WITHIN_PX`].
pub(super) fn three_agree(
    surfaces: &[Surfaces],
    config: &SearchConfig,
) -> Option<(usize, Minimum, f64)> {
    let mut found = None;
    for left_out in 0..4 {
        if let Some(three) = without(surfaces, left_out, config) {
            if found.is_some() {
                return None; // two ways to read it: neither is sure
            }
            found = Some((left_out, three.0, three.1));
        }
    }
    found
}

/// The minimum of the sum of the quadrants other than `left_out` and the sum's mean, if
/// their own minima at its rotation agree with one another and with it, and it lies near
/// the estimate.
fn without(
    surfaces: &[Surfaces],
    left_out: usize,
    config: &SearchConfig,
) -> Option<(Minimum, f64)> {
    let kept = || (0..4).filter(move |&q| q != left_out);
    let mut best = (u32::MAX, 0usize, 0usize);
    let (mut sum_all, mut count) = (0u64, 0usize);
    for (index, per_q) in surfaces.iter().enumerate() {
        let mut three = kept().map(|q| &per_q[q]);
        let (Some(a), Some(b), Some(c)) = (three.next(), three.next(), three.next()) else {
            continue;
        };
        count += a.len();
        for (idx, ((x, y), z)) in a.iter().zip(b).zip(c).enumerate() {
            let total = x + y + z;
            sum_all += u64::from(total);
            if total < best.0 {
                best = (total, idx, index);
            }
        }
    }
    let (sad, idx, index) = best;
    let sum = minimum_at(idx, index as i32 - config.steps, sad, config);
    if sum.i.abs() > THREE_WITHIN_PX || sum.j.abs() > THREE_WITHIN_PX {
        return None;
    }
    // The three quadrants' own minima, and their sum's in the fourth place.
    let mut minima = [sum; 4];
    for (slot, q) in minima.iter_mut().zip(kept()) {
        let (at, &sad) = surfaces[index][q]
            .iter()
            .enumerate()
            .min_by_key(|&(_, &e)| e)
            .unwrap_or((0, &0));
        *slot = minimum_at(at, sum.k, sad, config);
    }
    let agree =
        spread(&minima, |m| m.i) <= config.agree_px && spread(&minima, |m| m.j) <= config.agree_px;
    agree.then_some((sum, sum_all as f64 / count.max(1) as f64))
}
