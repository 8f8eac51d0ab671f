//! A minimal 3-vector for the renderer's inner loops: `Copy`, `f32`, no dependencies.
//!
//! Only what ray casting needs (add, scale, dot, cross, normalise); not a linear-algebra library.

use std::ops::{Add, Mul, Neg, Sub};

/// A point or direction in world space (x, y, z; z is up).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V3 {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

impl V3 {
    #[inline]
    pub const fn new(x: f32, y: f32, z: f32) -> Self {
        Self { x, y, z }
    }

    #[inline]
    pub fn from_array(a: [f32; 3]) -> Self {
        Self::new(a[0], a[1], a[2])
    }

    #[inline]
    pub fn dot(self, o: Self) -> f32 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline]
    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }

    #[inline]
    pub fn length(self) -> f32 {
        self.dot(self).sqrt()
    }

    /// Unit vector in the same direction; the zero vector maps to +x so callers never see NaN.
    #[inline]
    pub fn normalized(self) -> Self {
        let l2 = self.dot(self);
        if l2 > 1e-30 && l2.is_finite() {
            self * (1.0 / l2.sqrt())
        } else {
            Self::new(1.0, 0.0, 0.0)
        }
    }

    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

impl Add for V3 {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for V3 {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl Mul<f32> for V3 {
    type Output = Self;
    #[inline]
    fn mul(self, s: f32) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
}

impl Neg for V3 {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}

/// Linear interpolation between two colours, `t` in [0, 1].
#[inline]
pub fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// A 32-bit integer hash (lowbias32 by Chris Wellons) for procedural textures.
#[inline]
pub fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// Hash of an integer lattice point in 2D, mapped to [0, 1).
#[inline]
pub fn hash2(ix: i32, iy: i32, seed: u32) -> f32 {
    // One multiply-xorshift round over a linear mix of the coordinates: enough for textures,
    // and a quarter of the cost of two full `hash32` rounds.
    let mut h = (ix as u32).wrapping_mul(0x8da6_b343)
        ^ (iy as u32).wrapping_mul(0xd816_3841)
        ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^= h >> 15;
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// `min` without NaN handling (Rust's `f32::min` returns the non-NaN operand, which costs extra
/// instructions in hot loops); with a NaN operand the result is either operand.
#[inline(always)]
pub fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `max` without NaN handling; see [`fmin`].
#[inline(always)]
pub fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// `floor` as an integer without a libm call (baseline x86-64 has no SSE4.1 `roundss`); values
/// beyond the i32 range saturate, NaN gives 0.
#[inline(always)]
pub fn floor_i32(v: f32) -> i32 {
    let i = v as i32;
    if (i as f32) > v {
        i - 1
    } else {
        i
    }
}

/// Smooth 2D value noise in [0, 1): bilinear interpolation of lattice hashes with a smoothstep.
#[inline]
pub fn value_noise(x: f32, y: f32, seed: u32) -> f32 {
    let (ix, iy) = (floor_i32(x), floor_i32(y));
    let (fx, fy) = (ix as f32, iy as f32);
    let (tx, ty) = (x - fx, y - fy);
    let sx = tx * tx * (3.0 - 2.0 * tx);
    let sy = ty * ty * (3.0 - 2.0 * ty);
    let a = hash2(ix, iy, seed);
    let b = hash2(ix + 1, iy, seed);
    let c = hash2(ix, iy + 1, seed);
    let d = hash2(ix + 1, iy + 1, seed);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_of_x_and_y_is_z() {
        let z = V3::new(1.0, 0.0, 0.0).cross(V3::new(0.0, 1.0, 0.0));
        assert_eq!(z, V3::new(0.0, 0.0, 1.0));
    }

    #[test]
    fn normalizing_zero_gives_a_finite_unit_vector() {
        let n = V3::default().normalized();
        assert!(n.is_finite());
        assert!((n.length() - 1.0).abs() < 1e-6);
        let n = V3::new(3.0, 0.0, 4.0).normalized();
        assert!((n.x - 0.6).abs() < 1e-6 && (n.z - 0.8).abs() < 1e-6);
    }

    #[test]
    fn value_noise_stays_in_unit_interval_and_matches_lattice() {
        for i in 0..1000 {
            let v = value_noise(i as f32 * 0.37 - 100.0, i as f32 * -0.91 + 7.0, 5);
            assert!((0.0..1.0).contains(&v));
        }
        // At a lattice point the noise equals the lattice hash.
        assert_eq!(value_noise(3.0, -2.0, 9), hash2(3, -2, 9));
    }
}
