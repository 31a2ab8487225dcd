//! A rectangle of the frame in whole pixels: a group's tracking area, and the extent of
//! the occupancy map kept over it. A leaf module, so that the group and its map both see
//! it without depending on each other's insides; and how a coordinate rounds to a pixel.

/// A rectangle of the frame, in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Area {
    pub x0: i32,
    pub y0: i32,
    pub w: i32,
    pub h: i32,
}

/// The pixel whose centre is nearest to coordinate `v` (halves round up): `(v + ½).floor()`
/// without the library call that `floor` is on x86-64's baseline (each frame rounds
/// thousands of coordinates).
pub(crate) fn nearest_pixel(v: f64) -> i32 {
    let t = v + 0.5;
    let i = t as i32;
    i - i32::from(f64::from(i) > t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_pixel_rounds_halves_up_on_both_sides_of_zero() {
        for (v, want) in [
            (2.49, 2),
            (2.5, 3),
            (-0.5, 0),
            (-0.51, -1),
            (-3.2, -3),
            (0.0, 0),
        ] {
            assert_eq!(nearest_pixel(v), want, "{v}");
            assert_eq!(nearest_pixel(v), (v + 0.5).floor() as i32, "{v}");
        }
    }
}
