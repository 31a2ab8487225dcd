//! Where a registered ground image sits (method.md §3): the 44 × 44 square at the centre of the
//! half-resolution image, and the coordinates that tie its pixels to the full-resolution
//! frame, whose centre `c = (W/2, H/2)` the poses turn about (the `track` convention).

use glam::DVec2;

/// Side of a registered ground image, half-resolution pixels.
pub const PATCH_SIDE: usize = 44;
/// Pixels of a registered ground image.
pub const PATCH_PIXELS: usize = PATCH_SIDE * PATCH_SIDE;
/// Side of one of the four quadrants the agreement rule compares.
pub const QUADRANT_SIDE: usize = PATCH_SIDE / 2;
/// Bytes of one registered ground image: its illuminances and its pose as three f64.
pub const IMAGE_BYTES: usize = PATCH_PIXELS + 3 * 8;

/// The frame's geometry as the registry sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Geometry {
    /// Full-resolution frame width.
    pub width: u32,
    /// Full-resolution frame height.
    pub height: u32,
}

impl Geometry {
    /// The geometry of `width × height` frames, if the registered square and a search
    /// around it fit the half-resolution image (at least 44 + 2·32 pixels a side).
    pub fn new(width: u32, height: u32) -> Option<Geometry> {
        let fits = |side: u32| side / 2 >= (PATCH_SIDE + 64) as u32 && side <= 8192;
        (fits(width) && fits(height)).then_some(Geometry { width, height })
    }

    /// Size of the half-resolution image.
    pub fn half_size(&self) -> (u32, u32) {
        (self.width / 2, self.height / 2)
    }

    /// The full-resolution frame's centre, about which poses turn.
    pub fn centre(&self) -> DVec2 {
        DVec2::new(f64::from(self.width) / 2.0, f64::from(self.height) / 2.0)
    }

    /// Top-left half-resolution pixel of the registered square.
    pub fn patch_origin(&self) -> (u32, u32) {
        let (hw, hh) = self.half_size();
        let side = PATCH_SIDE as u32;
        (hw / 2 - side / 2, hh / 2 - side / 2)
    }

    /// Where pixel `(a, b)` of the registered square lies, as a full-resolution offset
    /// from the frame's centre. Half-resolution pixel `X` averages full-resolution pixels
    /// `2X` and `2X + 1`, so its centre is at `2X + 0.5`.
    pub fn patch_offset(&self, a: usize, b: usize) -> DVec2 {
        let (x0, y0) = self.patch_origin();
        let centre = self.centre();
        DVec2::new(
            2.0 * (f64::from(x0) + a as f64) + 0.5 - centre.x,
            2.0 * (f64::from(y0) + b as f64) + 0.5 - centre.y,
        )
    }

    /// A full-resolution position in half-resolution pixel coordinates.
    pub fn to_half(p: DVec2) -> DVec2 {
        (p - 0.5) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_frame() {
        let g = Geometry::new(512, 480).unwrap();
        assert_eq!(IMAGE_BYTES, 1960);
        assert_eq!(g.half_size(), (256, 240));
        assert_eq!(g.patch_origin(), (106, 98));
        // The square's centre is the frame's centre, to half a full-resolution pixel.
        let first = g.patch_offset(0, 0);
        let last = g.patch_offset(PATCH_SIDE - 1, PATCH_SIDE - 1);
        assert_eq!((first + last) / 2.0, DVec2::splat(-0.5));
        // A half-resolution pixel maps back onto itself.
        assert_eq!(
            Geometry::to_half(first + g.centre()),
            DVec2::new(106.0, 98.0)
        );
        assert!(Geometry::new(200, 480).is_none());
    }
}
