//! Floor textures: a periodic tile of 8-bit texels with a physical scale, sampled
//! bilinearly, loaded from PNG files or made by [`super::procedural`].

use crate::SimError;

/// A periodic grayscale tile covering the floor: texel `(i, j)` spans
/// `[i, i+1) × [j, j+1)` texels, `mm_per_texel` millimetres a side, and the tile repeats.
#[derive(Clone, Debug)]
pub struct Texture {
    name: String,
    width: usize,
    height: usize,
    mm_per_texel: f64,
    /// `(width + 1) × (height + 1)` texels: the tile plus a copy of its first column and
    /// row, so that bilinear sampling reads its four neighbours without wrapping twice.
    padded: Vec<u8>,
    /// `width × height` words, one per texel: its four bilinear neighbours (itself, the one
    /// to its right, the one below, the one below right) as bytes, low to high, so that the
    /// SIMD renderer fetches all four with one gather.
    quads: Vec<u32>,
}

impl Texture {
    /// The memory a texture of `width × height` texels takes, bytes: its padded tile and
    /// its word of four neighbours a texel.
    pub fn bytes_for(width: usize, height: usize) -> u64 {
        ((width + 1) * (height + 1) + 4 * width * height) as u64
    }

    /// A texture from `width × height` texels in row order.
    pub fn from_texels(
        name: impl Into<String>,
        width: usize,
        height: usize,
        mm_per_texel: f64,
        texels: &[u8],
    ) -> Result<Self, SimError> {
        let name = name.into();
        if width < 2 || height < 2 || texels.len() != width * height {
            return Err(SimError::Texture {
                name,
                reason: format!("needs at least 2x2 texels, got {width}x{height}"),
            });
        }
        if !(mm_per_texel.is_finite() && mm_per_texel > 0.0) {
            return Err(SimError::Texture {
                name,
                reason: format!("scale must be positive, got {mm_per_texel} mm per texel"),
            });
        }
        let pw = width + 1;
        let mut padded = vec![0u8; pw * (height + 1)];
        for y in 0..=height {
            let src = &texels[(y % height) * width..][..width];
            padded[y * pw..y * pw + width].copy_from_slice(src);
            padded[y * pw + width] = src[0];
        }
        let quads = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (top, bottom) = (&padded[y * pw + x..], &padded[(y + 1) * pw + x..]);
                u32::from_le_bytes([top[0], top[1], bottom[0], bottom[1]])
            })
            .collect();
        Ok(Texture {
            name,
            width,
            height,
            mm_per_texel,
            padded,
            quads,
        })
    }

    /// A PNG file's bytes (any bit depth or colour; converted to 8-bit luma, at most
    /// [`crate::png::MAX_SIDE`] a side); `name` names it in errors.
    pub fn from_png(
        name: impl Into<String>,
        bytes: &[u8],
        mm_per_texel: f64,
    ) -> Result<Self, SimError> {
        let name = name.into();
        let img =
            groundtrack_vehicle::png::decode_gray(bytes).map_err(|reason| SimError::Texture {
                name: name.clone(),
                reason,
            })?;
        let (w, h) = img.dimensions();
        Texture::from_texels(name, w as usize, h as usize, mm_per_texel, img.as_raw())
    }

    /// The name it was made or loaded with (a generator name or a file path).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Tile width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Tile height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Physical size of one texel.
    pub fn mm_per_texel(&self) -> f64 {
        self.mm_per_texel
    }

    /// The tile's texels in row order (without padding).
    pub fn texels(&self) -> Vec<u8> {
        let pw = self.width + 1;
        (0..self.height)
            .flat_map(|y| self.padded[y * pw..y * pw + self.width].to_vec())
            .collect()
    }

    /// The top left `width × height` texels (as many as there are, when fewer), same scale.
    pub fn crop(&self, width: usize, height: usize) -> Result<Texture, SimError> {
        let (w, h) = (width.min(self.width), height.min(self.height));
        let pw = self.padded_stride();
        let texels: Vec<u8> = (0..h)
            .flat_map(|y| self.padded[y * pw..][..w].to_vec())
            .collect();
        Texture::from_texels(self.name.clone(), w, h, self.mm_per_texel, &texels)
    }

    /// Row stride of [`Self::padded`].
    pub(crate) fn padded_stride(&self) -> usize {
        self.width + 1
    }

    /// The padded texel array (see the field's documentation).
    pub(crate) fn padded(&self) -> &[u8] {
        &self.padded
    }

    /// Each texel's four bilinear neighbours, row by row (see the field's documentation).
    pub(crate) fn quads(&self) -> &[u32] {
        &self.quads
    }

    /// Bilinear sample at texel coordinates `(tx, ty)` (texel centres at `i + 0.5`), wrapped.
    pub fn sample(&self, tx: f64, ty: f64) -> f32 {
        let x = (tx - 0.5).rem_euclid(self.width as f64);
        let y = (ty - 0.5).rem_euclid(self.height as f64);
        let (ix, iy) = (x.floor() as usize, y.floor() as usize);
        let (ax, ay) = ((x - ix as f64) as f32, (y - iy as f64) as f32);
        let pw = self.width + 1;
        let i = iy.min(self.height - 1) * pw + ix.min(self.width - 1);
        let p = &self.padded;
        let top = f32::from(p[i]) + ax * (f32::from(p[i + 1]) - f32::from(p[i]));
        let bottom = f32::from(p[i + pw]) + ax * (f32::from(p[i + pw + 1]) - f32::from(p[i + pw]));
        top + ay * (bottom - top)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crop_keeps_the_top_left_texels_and_the_scale() {
        let texels: Vec<u8> = (0..12).collect();
        let t = Texture::from_texels("t", 4, 3, 0.5, &texels).unwrap();
        let c = t.crop(3, 2).unwrap();
        assert_eq!((c.width(), c.height(), c.mm_per_texel()), (3, 2, 0.5));
        assert_eq!(c.texels(), [0, 1, 2, 4, 5, 6]);
        assert_eq!(t.crop(9, 9).unwrap().texels(), texels);
    }

    #[test]
    fn a_quad_holds_a_texel_and_its_neighbours_right_and_below_wrapped() {
        let texels: Vec<u8> = (0..12).collect();
        let t = Texture::from_texels("t", 4, 3, 0.5, &texels).unwrap();
        assert_eq!(t.quads().len(), 12);
        assert_eq!(t.quads()[0].to_le_bytes(), [0, 1, 4, 5]);
        // The last column wraps to the first, the last row to the top.
        assert_eq!(t.quads()[3].to_le_bytes(), [3, 0, 7, 4]);
        assert_eq!(t.quads()[11].to_le_bytes(), [11, 8, 3, 0]);
    }
}
