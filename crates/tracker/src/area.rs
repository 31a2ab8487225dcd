//! A rectangle of the frame in whole pixels: a group's tracking area, and the extent of
//! the occupancy map kept over it. A leaf module, so that the group and its map both see
//! it without depending on each other's insides.

/// A rectangle of the frame, in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Area {
    pub x0: i32,
    pub y0: i32,
    pub w: i32,
    pub h: i32,
}
