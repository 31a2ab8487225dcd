//! Decoding a PNG (a frame, a texture, a flat field) to 8-bit gray, with limits: its
//! header's size is checked before anything is allocated for the pixels, so a small file
//! claiming a huge image is refused instead of exhausting the memory.

use std::io::Cursor;

use image::{GrayImage, ImageFormat, ImageReader, Limits};

/// The widest and tallest image taken, pixels.
pub const MAX_SIDE: u32 = 8192;
/// The most memory a decode may take, bytes (an 8192 × 8192 RGBA image of 16-bit channels
/// would need 512 MiB: more than any floor photograph this program needs).
const MAX_ALLOC: u64 = 256 << 20;

/// `bytes`, a PNG of any bit depth or colour, as 8-bit luma; why not, in a line.
pub fn decode_gray(bytes: &[u8]) -> Result<GrayImage, String> {
    let mut reader = ImageReader::with_format(Cursor::new(bytes), ImageFormat::Png);
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    limits.max_alloc = Some(MAX_ALLOC);
    reader.limits(limits);
    let image = reader.decode().map_err(|e| e.to_string())?;
    Ok(image.into_luma8())
}

/// The width and height `bytes`, a PNG's first 24 bytes or more, says it has: its
/// signature, then the IHDR chunk that the format puts first (nothing else is read).
pub fn dimensions(bytes: &[u8]) -> Result<(u32, u32), String> {
    const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
    if bytes.len() < 24 || &bytes[..8] != SIGNATURE || &bytes[12..16] != b"IHDR" {
        return Err("not a PNG file (no PNG signature and header)".into());
    }
    let side =
        |at: usize| u32::from_be_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    Ok((side(16), side(20)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_header_claiming_a_huge_image_is_refused_before_decoding() {
        // A valid PNG, its IHDR rewritten to 60000 × 60000 (its CRC too).
        let mut png = Vec::new();
        GrayImage::new(4, 4)
            .write_to(&mut Cursor::new(&mut png), ImageFormat::Png)
            .unwrap_or_default();
        png[16..20].copy_from_slice(&60000u32.to_be_bytes());
        png[20..24].copy_from_slice(&60000u32.to_be_bytes());
        let crc = crc32fast::hash(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
        let err = decode_gray(&png).unwrap_err();
        assert!(err.contains("limit"), "{err}");
        assert_eq!(dimensions(&png[..24]), Ok((60000, 60000)));
        assert!(dimensions(&png[..20]).is_err());
        assert!(dimensions(b"GIF89a and more bytes than that").is_err());
        assert!(decode_gray(b"\x89PNG\r\n\x1a\n").is_err());
        assert!(decode_gray(&[]).is_err());
    }
}
