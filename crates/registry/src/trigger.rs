//! When to ask for an absolute search while repeating: once the estimate has reached the
//! nearest registered image within the search radius — passed it since the last frame, or
//! come within 2 mm of it — and that image was not searched just before.
//!
//! Not as soon as the image is the nearest, as method.md §4 reads: with images 5 cm apart
//! that is 25 mm before it, where the frame shows the registered patch near its edge and
//! matches it worse (indoors, SAD 10.7 DN/px there against 3.6 at 3 mm, and an occasional
//! rejection on the unchanged floor; decision 0003).

use groundtrack_tracker::ImagePose;

use crate::TaughtPath;

/// The absolute search is asked for within this distance of a registered image (method.md §4).
pub const SEARCH_RADIUS_MM: f64 = 25.0;

/// Within this distance a registered image counts as reached, passed or not.
const REACHED_MM: f64 = 2.0;

/// The trigger's state from frame to frame.
#[derive(Clone, Debug)]
pub struct SearchTrigger {
    radius_px: f64,
    reached_px: f64,
    /// The image searched last.
    searched: Option<usize>,
    /// The nearest registered image on the last frame and the estimate's offset from it
    /// along its heading: a sign change says the estimate passed it.
    approach: Option<(usize, f64)>,
}

impl SearchTrigger {
    /// A trigger for a camera of `mm_per_px`.
    pub fn new(mm_per_px: f64) -> SearchTrigger {
        SearchTrigger {
            radius_px: SEARCH_RADIUS_MM / mm_per_px,
            reached_px: REACHED_MM / mm_per_px,
            searched: None,
            approach: None,
        }
    }

    /// Forgets which image was searched last (a new leg: the last one searched on the leg
    /// before is searched again on the way back; the end's own image, 10 mm beyond where
    /// a leg stops, is reached on neither).
    pub fn new_leg(&mut self) {
        self.searched = None;
        self.approach = None;
    }

    /// The image of `path` to search on this frame, at `estimate`, if one is due.
    pub fn due(&mut self, path: &TaughtPath, estimate: &ImagePose) -> Option<usize> {
        let nearest = path.nearest(estimate.x_px, estimate.y_px, self.radius_px);
        let Some((i, distance)) = nearest.filter(|&(i, _)| self.searched != Some(i)) else {
            self.approach = None;
            return None;
        };
        let at = path.poses()[i];
        let (sin, cos) = at.theta_rad.sin_cos();
        let along = (estimate.x_px - at.x_px) * cos + (estimate.y_px - at.y_px) * sin;
        let passed =
            matches!(self.approach, Some((j, before)) if j == i && (before < 0.0) != (along < 0.0));
        self.approach = Some((i, along));
        if !(passed || distance <= self.reached_px) {
            return None;
        }
        self.searched = Some(i);
        Some(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GroundImage, PATCH_PIXELS, PathParams};

    const MM_PER_PX: f64 = 0.390625;

    /// Images every 128 px (5 cm) along x, heading +x.
    fn path(images: usize) -> TaughtPath {
        let mut path = TaughtPath::new(PathParams::new(512, 480, MM_PER_PX));
        for i in 0..images {
            path.push(&GroundImage {
                pose: at(128.0 * i as f64, 0.0),
                pixels: [0; PATCH_PIXELS],
            });
        }
        path
    }

    fn at(x_px: f64, y_px: f64) -> ImagePose {
        ImagePose {
            x_px,
            y_px,
            theta_rad: 0.0,
        }
    }

    /// The frames' x (px), of those at `xs` and `y` px beside the path, at which a search
    /// is due.
    fn due_at(trigger: &mut SearchTrigger, path: &TaughtPath, xs: &[f64], y: f64) -> Vec<f64> {
        xs.iter()
            .filter(|&&x| trigger.due(path, &at(x, y)).is_some())
            .copied()
            .collect()
    }

    fn steps(from: f64, to: f64, step: f64) -> Vec<f64> {
        let n = ((to - from) / step).round() as usize;
        (0..=n).map(|i| from + step * i as f64).collect()
    }

    #[test]
    fn a_search_is_due_where_an_image_is_passed_once_each() {
        let path = path(4);
        let mut trigger = SearchTrigger::new(MM_PER_PX);
        // 20 px a frame (0.55 m/s at 70 Hz), 3 px to the side: each image is passed
        // between two frames, never within 2 mm (5.1 px) of a frame; due on the frame
        // after, and only once.
        let xs = steps(-50.0, 450.0, 20.0);
        let due = due_at(&mut trigger, &path, &xs, 3.0);
        assert_eq!(due, [10.0, 130.0, 270.0, 390.0]);
    }

    #[test]
    fn a_search_is_due_within_2_mm_though_the_image_is_never_passed() {
        let path = path(2);
        let mut trigger = SearchTrigger::new(MM_PER_PX);
        // Towards image 1 and standing 4 px short of it.
        let xs = steps(60.0, 124.0, 8.0);
        assert_eq!(due_at(&mut trigger, &path, &xs, 0.0), [124.0]);
    }

    #[test]
    fn nothing_is_due_beyond_the_search_radius() {
        let path = path(3);
        let mut trigger = SearchTrigger::new(MM_PER_PX);
        // 26 mm beside the path: 66.6 px, beyond the 64 px radius.
        let xs = steps(-50.0, 300.0, 10.0);
        assert!(due_at(&mut trigger, &path, &xs, 66.6).is_empty());
    }

    #[test]
    fn a_new_leg_searches_the_end_image_again() {
        let path = path(2);
        let mut trigger = SearchTrigger::new(MM_PER_PX);
        assert_eq!(trigger.due(&path, &at(128.0, 0.0)), Some(1));
        assert_eq!(
            trigger.due(&path, &at(128.0, 0.0)),
            None,
            "standing at the end"
        );
        trigger.new_leg();
        assert_eq!(trigger.due(&path, &at(128.0, 0.0)), Some(1));
    }
}
