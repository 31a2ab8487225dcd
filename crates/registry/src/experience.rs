//! Experiences: what the ground at a registered image looked like on later repeats
//! (beyond the paper; decision 0035, method.md §4).
//!
//! A floor outdoors changes from day to day: leaves move, dirt shifts, spots get scuffed.
//! A registered image taught on the first day matches worse every day. So, while
//! repeating, an absolute search accepted with a clear margin ([`clear_margin`]) keeps the
//! ground at the image's pose as the searched frame shows it
//! ([`crate::search::aligned_patch`]) as another experience of that image; the next search
//! there searches the image as taught and its experiences at once ([`candidates`],
//! [`crate::search::search_among`]), each quadrant from the look that matches it best. At
//! most [`MAX_PER_IMAGE`] are kept per image, the newest; the path file keeps those
//! appended, and its reader the newest.
//!
//! No poisoning: a search that was wrong must not teach. A wrong acceptance would move the
//! estimate by more than the odometry drifts between two searches, or turn it by more than
//! its heading's spread; an experience is kept only when all four quadrants agree within a
//! pixel, the correction is within [`CONSISTENT_MM`] and the turn within two standard
//! deviations of the heading filter's.

use groundtrack_tracker::ImagePose;

use crate::geometry::PATCH_PIXELS;
pub use crate::learning::ExperienceMode;
use crate::search::{SearchResult, spread};
use crate::taken::Taken;

/// Experiences kept per registered image.
pub const MAX_PER_IMAGE: usize = 2;

/// Looks one search takes at most: the image as taught and its experiences.
pub const MAX_CANDIDATES: usize = MAX_PER_IMAGE + 1;

/// An accepted correction this far (mm) from the odometry's estimate is not clear enough
/// to learn from: between two searches 5 cm apart the odometry drifts by hundredths of a
/// millimetre, a metre without any correction by 0.5–1.1 mm (measured outdoors).
pub const CONSISTENT_MM: f64 = 1.5;

/// The quadrants' placed minima must lie within this many half-resolution pixels of one
/// another on each axis (the rule accepts 2).
pub const TIGHT_PX: i32 = 1;

/// What the ground at one registered image looked like on one repeat.
#[derive(Clone, Debug, PartialEq)]
pub struct Experience {
    /// The registered image it is of.
    pub image: u32,
    /// The repeat that kept it: 1 for the first repeat with learning, and so on.
    pub session: u32,
    /// Where it lies: its image's pose (kept in the file for a later kind of experience
    /// taken elsewhere).
    pub pose: ImagePose,
    /// The image's 44 × 44 illuminances as that repeat's frame showed them.
    pub pixels: [u8; PATCH_PIXELS],
}

/// Whether an accepted search is clear enough to learn from: four quadrants within
/// [`TIGHT_PX`], a correction within [`CONSISTENT_MM`] (`mm_per_px` the full-resolution
/// pixel's), and `turn_consistent` (the heading filter's word).
pub fn clear_margin(result: &SearchResult, mm_per_px: f64, turn_consistent: bool) -> bool {
    let Some(offset) = result.offset else {
        return false;
    };
    result.taken == Taken::Four
        && spread(&result.placed, |m| m.i) <= TIGHT_PX
        && spread(&result.placed, |m| m.j) <= TIGHT_PX
        && offset.t_px.length() * mm_per_px <= CONSISTENT_MM
        && turn_consistent
}

/// The experiences of every registered image: at most [`MAX_PER_IMAGE`] each, in a pool
/// with room for one new one per image and repeat (a repeat keeps at most one an image),
/// so that keeping one while repeating never allocates.
#[derive(Clone, Debug, Default)]
pub struct Experiences {
    pool: Vec<Experience>,
    /// Per image, the pool's indices of its experiences.
    slots: Vec<[Option<u32>; MAX_PER_IMAGE]>,
    /// The pool's indices kept since [`Experiences::begin_session`], oldest first.
    fresh: Vec<u32>,
    /// The session being kept, one after the newest loaded.
    session: u32,
}

impl Experiences {
    /// Makes room for `images` images.
    pub fn grow_to(&mut self, images: usize) {
        if self.slots.len() < images {
            self.slots.resize(images, [None; MAX_PER_IMAGE]);
        }
    }

    /// Adds one read from a file: the oldest of its image's goes when it has
    /// [`MAX_PER_IMAGE`]. `false` when its image is not one of the path's.
    pub fn add(&mut self, experience: Experience) -> bool {
        let session = experience.session;
        let added = self.insert(experience).is_some();
        if added {
            self.session = self.session.max(session.saturating_add(1));
        }
        added
    }

    /// A repeat starts keeping experiences: room for one per image.
    pub fn begin_session(&mut self) {
        self.fresh.clear();
        self.fresh.reserve(self.slots.len());
        self.pool.reserve(self.slots.len());
    }

    /// The session a repeat keeps its experiences as: one after the newest read.
    pub fn session(&self) -> u32 {
        self.session.max(1)
    }

    /// Keeps `experience` as this session's, unless its image has one of this session
    /// already; whether it was kept.
    pub fn keep(&mut self, mut experience: Experience) -> bool {
        experience.session = self.session();
        let (image, session) = (experience.image as usize, experience.session);
        if self.of(image).any(|e| e.session == session) {
            return false;
        }
        match self.insert(experience) {
            Some(id) => {
                self.fresh.push(id);
                true
            }
            None => false,
        }
    }

    /// Puts `experience` in its image's slots, in place of the oldest when they are full;
    /// its index in the pool, `None` when its image is not one of the path's.
    fn insert(&mut self, experience: Experience) -> Option<u32> {
        let slots = self.slots.get_mut(experience.image as usize)?;
        let pool = &self.pool;
        let at = slots.iter().position(Option::is_none).unwrap_or_else(|| {
            (0..MAX_PER_IMAGE)
                .min_by_key(|&k| slots[k].map_or(0, |id| pool[id as usize].session))
                .unwrap_or(0)
        });
        let id = self.pool.len() as u32;
        slots[at] = Some(id);
        self.pool.push(experience);
        Some(id)
    }

    /// The experiences of image `i`, in no order.
    pub fn of(&self, i: usize) -> impl Iterator<Item = &Experience> {
        let slots = self.slots.get(i).into_iter().flatten();
        slots.filter_map(|s| s.map(|id| &self.pool[id as usize]))
    }

    /// How many experiences image `i` has.
    pub fn count(&self, i: usize) -> usize {
        self.slots
            .get(i)
            .map_or(0, |s| s.iter().filter(|x| x.is_some()).count())
    }

    /// Every experience kept, over all images.
    pub fn total(&self) -> usize {
        (0..self.slots.len()).map(|i| self.count(i)).sum()
    }

    /// Every experience kept, image by image.
    pub fn all(&self) -> impl Iterator<Item = &Experience> {
        (0..self.slots.len()).flat_map(move |i| self.of(i))
    }

    /// The experiences kept since the session began, oldest first (to append to the
    /// path file).
    pub fn fresh(&self) -> impl Iterator<Item = &Experience> {
        self.fresh.iter().map(|&id| &self.pool[id as usize])
    }
}

/// One look a search takes: a registered image as taught, or one of its experiences.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// Its illuminances.
    pub reference: [u8; PATCH_PIXELS],
    /// Where they were taken.
    pub pose: ImagePose,
    /// Which it is.
    pub source: Source,
}

/// Where a candidate comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The image as taught.
    Taught,
    /// An experience, kept on this session.
    Experience {
        /// See [`Experience::session`].
        session: u32,
    },
}

/// The image as taught alone, as the paper searches.
pub fn taught_alone(taught: Candidate) -> [Option<Candidate>; MAX_CANDIDATES] {
    let mut out: [Option<Candidate>; MAX_CANDIDATES] = Default::default();
    out[0] = Some(taught);
    out
}

/// The looks to search for image `i`: the image as taught, then its experiences, the
/// newest first.
pub fn candidates(
    experiences: &Experiences,
    taught: Candidate,
    i: usize,
) -> [Option<Candidate>; MAX_CANDIDATES] {
    let mut found: [Option<&Experience>; MAX_PER_IMAGE] = [None; MAX_PER_IMAGE];
    for (slot, e) in found.iter_mut().zip(experiences.of(i)) {
        *slot = Some(e);
    }
    // The newest first; `None` (a free slot) last.
    found.sort_by_key(|e| std::cmp::Reverse(e.map(|e| e.session)));
    let mut out = taught_alone(taught);
    for (slot, e) in out.iter_mut().skip(1).zip(found.iter().flatten()) {
        *slot = Some(Candidate {
            reference: e.pixels,
            pose: e.pose,
            source: Source::Experience { session: e.session },
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn of(image: u32, session: u32, level: u8) -> Experience {
        Experience {
            image,
            session,
            pose: ImagePose::default(),
            pixels: [level; PATCH_PIXELS],
        }
    }

    fn taught() -> Candidate {
        Candidate {
            reference: [0; PATCH_PIXELS],
            pose: ImagePose::default(),
            source: Source::Taught,
        }
    }

    fn order(e: &Experiences) -> Vec<Source> {
        let found = candidates(e, taught(), 0);
        found.iter().flatten().map(|c| c.source).collect()
    }

    #[test]
    fn each_image_keeps_its_newest_two_and_a_repeat_one() {
        let mut e = Experiences::default();
        e.grow_to(2);
        for session in [1, 2, 3, 4] {
            assert!(e.add(of(0, session, 100)));
        }
        assert!(!e.add(of(2, 1, 100)), "no image 2");
        let mut kept: Vec<u32> = e.of(0).map(|x| x.session).collect();
        kept.sort();
        assert_eq!(kept, [3, 4]);
        // The next repeat is session 5: one an image, the oldest making way.
        e.begin_session();
        assert_eq!(e.session(), 5);
        assert!(e.keep(of(0, 0, 100)));
        assert!(!e.keep(of(0, 0, 100)), "one an image a repeat");
        assert!(e.keep(of(1, 0, 100)));
        let mut kept: Vec<u32> = e.of(0).map(|x| x.session).collect();
        kept.sort();
        assert_eq!(kept, [4, 5]);
        assert_eq!((e.total(), e.fresh().count()), (3, 2));
        assert!(e.fresh().all(|x| x.session == 5));
    }

    #[test]
    fn the_image_as_taught_is_searched_with_its_experiences_the_newest_first() {
        let mut e = Experiences::default();
        e.grow_to(1);
        assert_eq!(order(&e), [Source::Taught]);
        e.add(of(0, 2, 60));
        e.add(of(0, 1, 100));
        let exp = |session| Source::Experience { session };
        assert_eq!(order(&e), [Source::Taught, exp(2), exp(1)]);
        e.add(of(0, 3, 64));
        assert_eq!(order(&e), [Source::Taught, exp(3), exp(2)]);
    }
}
