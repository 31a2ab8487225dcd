//! Fixed-point image coordinates: Q9.7 for frames up to 512 pixels (the paper's), and in
//! general as many fraction bits as a `u16` leaves after the frame's integer range. Only
//! the integer part addresses a pixel.

/// A fixed-point format for coordinates stored in `u16`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fixed {
    /// Fraction bits (7 for Q9.7).
    pub frac_bits: u32,
}

impl Fixed {
    /// The format for a frame whose larger side is `max_side` pixels: Q9.7 up to 512.
    pub fn for_side(max_side: u32) -> Fixed {
        let int_bits = 32 - (max_side.max(2) - 1).leading_zeros();
        Fixed {
            frac_bits: 16u32.saturating_sub(int_bits),
        }
    }

    /// One pixel in this format.
    pub fn one(self) -> f32 {
        (1u32 << self.frac_bits) as f32
    }

    /// The nearest representable value (clamped to the `u16` range; halves round up).
    pub fn from_f32(self, v: f32) -> u16 {
        // Clamped first, the value is not negative, and truncation after adding a half
        // rounds it without the library call `round` is on x86-64's baseline.
        ((v * self.one()).clamp(0.0, f32::from(u16::MAX)) + 0.5) as u16
    }

    /// The value as a real number of pixels.
    pub fn to_f32(self, q: u16) -> f32 {
        // Times 2^−frac_bits, built from its exponent: exact, as dividing would be, and
        // without a division for every coordinate.
        f32::from(q) * f32::from_bits(127u32.saturating_sub(self.frac_bits) << 23)
    }

    /// The pixel a coordinate addresses: its integer part.
    pub fn pixel(self, q: u16) -> u32 {
        u32::from(q) >> self.frac_bits
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q9_7_for_the_papers_frame() {
        let q = Fixed::for_side(512);
        assert_eq!(q.frac_bits, 7);
        assert_eq!(q.from_f32(511.5), 511 * 128 + 64);
        assert_eq!(q.pixel(q.from_f32(300.99)), 300);
        assert_eq!(Fixed::for_side(1024).frac_bits, 6);
        assert_eq!(Fixed::for_side(320).frac_bits, 7);
        assert_eq!(Fixed::for_side(256).frac_bits, 8);
        for frac_bits in 0..=16 {
            let f = Fixed { frac_bits };
            for v in [0u16, 1, 77, 12345, u16::MAX] {
                assert_eq!(f.to_f32(v), f32::from(v) / f.one());
            }
        }
    }
}
