//! Which pixels of a tracking area hold one of a group's reference pixels, with a margin
//! round each: a pixel selected anew is put where no other of its group is, so that the
//! group keeps as many distinct pixels as it has.
//!
//! Without it the group dwindles: two pixels of the same kind that wrap into the same
//! column (rotation shifts columns against each other, reselection rounds them to whole
//! pixels) pick the same extreme there, move together from then on and pick the same pixel
//! at every wrap after. Outdoors, 768 pixels became 13 distinct ones over 60 000 frames,
//! and the tracker, left with a dozen, took wrong motions without noticing (decision 0002).

use crate::area::{Area, nearest_pixel};

/// Pixels within this distance (in x and in y) of a reference pixel count as taken.
const MARGIN: i32 = 1;

/// A map of an area's taken pixels. A pixel is taken when its stamp is the map's current
/// one, so that emptying the map (every frame) touches no pixel.
#[derive(Clone, Debug)]
pub(crate) struct Occupancy {
    area: Area,
    stamps: Vec<u16>,
    now: u16,
}

impl Occupancy {
    /// An empty map of `area`.
    pub fn new(area: Area) -> Occupancy {
        Occupancy {
            area,
            stamps: vec![0; (area.w * area.h) as usize],
            now: 1,
        }
    }

    /// Nothing taken.
    pub fn clear(&mut self) {
        self.now = self.now.wrapping_add(1);
        if self.now == 0 {
            // Once in 65 535 frames: old stamps could pass for the new one.
            self.stamps.fill(0);
            self.now = 1;
        }
    }

    /// Takes the pixel nearest `(x, y)` and those within the margin of it.
    pub fn take(&mut self, x: f64, y: f64) {
        let a = self.area;
        let (xi, yi) = (nearest_pixel(x) - a.x0, nearest_pixel(y) - a.y0);
        for v in (yi - MARGIN).max(0)..=(yi + MARGIN).min(a.h - 1) {
            for u in (xi - MARGIN).max(0)..=(xi + MARGIN).min(a.w - 1) {
                self.stamps[(v * a.w + u) as usize] = self.now;
            }
        }
    }

    /// Whether pixel `(x, y)` is free (outside the area counts as taken).
    pub fn is_free(&self, x: i32, y: i32) -> bool {
        let a = self.area;
        let (u, v) = (x - a.x0, y - a.y0);
        (0..a.w).contains(&u)
            && (0..a.h).contains(&v)
            && self.stamps[(v * a.w + u) as usize] != self.now
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taken_pixel_blocks_its_neighbours_and_nothing_beyond() {
        let mut map = Occupancy::new(Area {
            x0: 10,
            y0: 20,
            w: 8,
            h: 6,
        });
        map.take(12.4, 21.6);
        let taken: Vec<(i32, i32)> = (20..26)
            .flat_map(|y| (10..18).map(move |x| (x, y)))
            .filter(|&(x, y)| !map.is_free(x, y))
            .collect();
        let expected: Vec<(i32, i32)> = (21..24)
            .flat_map(|y| (11..14).map(move |x| (x, y)))
            .collect();
        assert_eq!(taken, expected);
        assert!(!map.is_free(9, 21), "outside the area");
        map.clear();
        assert!(map.is_free(12, 22));
    }

    #[test]
    fn the_stamps_wrapping_round_leave_nothing_taken() {
        let mut map = Occupancy::new(Area {
            x0: 0,
            y0: 0,
            w: 4,
            h: 4,
        });
        map.take(1.0, 1.0);
        for _ in 0..u16::MAX {
            map.clear();
        }
        assert!((0..4).all(|y| (0..4).all(|x| map.is_free(x, y))));
    }
}
