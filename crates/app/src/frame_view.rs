//! A camera frame as the tracker and the registry read it: a grey view borrowing the
//! frame's bytes, its size and stride checked against them.

use anyhow::Result;
use groundtrack_tracker::GrayImage;
use groundtrack_vehicle::Frame;

/// A view of `frame`'s pixels; an error when its bytes are fewer than its size says.
pub fn gray(frame: &Frame) -> Result<GrayImage<'_>> {
    Ok(GrayImage::new(
        frame.width,
        frame.height,
        frame.stride as usize,
        &frame.data,
    )?)
}
