//! Linear RGB radiance and reflectance triples.

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Sub};

/// Rec. 709 / sRGB-primaries luminance weights of R, G and B: one definition for the f32
/// colours of the film and the f64 colours of path-space ratios.
pub const LUMINANCE: [f64; 3] = [0.212671, 0.715160, 0.072169];

/// Luminance Y of an f64 colour (weights [`LUMINANCE`]).
pub fn luminance_f64(c: glam::DVec3) -> f64 {
    LUMINANCE[0] * c.x + LUMINANCE[1] * c.y + LUMINANCE[2] * c.z
}

/// A linear-RGB triple (radiance, importance, throughput or reflectance).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rgb {
    pub r: f32,
    pub g: f32,
    pub b: f32,
}

impl Rgb {
    pub const ZERO: Rgb = Rgb::new(0.0, 0.0, 0.0);
    pub const ONE: Rgb = Rgb::new(1.0, 1.0, 1.0);

    pub const fn new(r: f32, g: f32, b: f32) -> Self {
        Self { r, g, b }
    }
    pub const fn splat(v: f32) -> Self {
        Self::new(v, v, v)
    }
    pub fn from_array(a: [f32; 3]) -> Self {
        Self::new(a[0], a[1], a[2])
    }
    pub fn to_array(self) -> [f32; 3] {
        [self.r, self.g, self.b]
    }
    /// Rec. 709 / sRGB-primaries luminance Y (weights [`LUMINANCE`]).
    pub fn luminance(self) -> f32 {
        LUMINANCE[0] as f32 * self.r + LUMINANCE[1] as f32 * self.g + LUMINANCE[2] as f32 * self.b
    }
    /// The colour in f64, for sums and path-space ratios.
    pub fn to_dvec3(self) -> glam::DVec3 {
        glam::DVec3::new(self.r as f64, self.g as f64, self.b as f64)
    }
    pub fn max_component(self) -> f32 {
        self.r.max(self.g).max(self.b)
    }
    pub fn is_black(self) -> bool {
        self.r == 0.0 && self.g == 0.0 && self.b == 0.0
    }
    pub fn is_finite(self) -> bool {
        self.r.is_finite() && self.g.is_finite() && self.b.is_finite()
    }
    /// Finite and non-negative: the only values a contribution may take.
    pub fn is_valid(self) -> bool {
        self.is_finite() && self.r >= 0.0 && self.g >= 0.0 && self.b >= 0.0
    }
    pub fn map(self, f: impl Fn(f32) -> f32) -> Self {
        Self::new(f(self.r), f(self.g), f(self.b))
    }
}

impl Add for Rgb {
    type Output = Rgb;
    fn add(self, o: Rgb) -> Rgb {
        Rgb::new(self.r + o.r, self.g + o.g, self.b + o.b)
    }
}
impl AddAssign for Rgb {
    fn add_assign(&mut self, o: Rgb) {
        *self = *self + o;
    }
}
impl Sub for Rgb {
    type Output = Rgb;
    fn sub(self, o: Rgb) -> Rgb {
        Rgb::new(self.r - o.r, self.g - o.g, self.b - o.b)
    }
}
impl Mul for Rgb {
    type Output = Rgb;
    fn mul(self, o: Rgb) -> Rgb {
        Rgb::new(self.r * o.r, self.g * o.g, self.b * o.b)
    }
}
impl MulAssign for Rgb {
    fn mul_assign(&mut self, o: Rgb) {
        *self = *self * o;
    }
}
impl Mul<f32> for Rgb {
    type Output = Rgb;
    fn mul(self, s: f32) -> Rgb {
        Rgb::new(self.r * s, self.g * s, self.b * s)
    }
}
impl MulAssign<f32> for Rgb {
    fn mul_assign(&mut self, s: f32) {
        *self = *self * s;
    }
}
impl Div<f32> for Rgb {
    type Output = Rgb;
    fn div(self, s: f32) -> Rgb {
        self * (1.0 / s)
    }
}
impl DivAssign<f32> for Rgb {
    fn div_assign(&mut self, s: f32) {
        *self = *self / s;
    }
}

/// sRGB electro-optical transfer function (decode an 8-bit texture value to linear).
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Inverse of [`srgb_to_linear`] (encode linear radiance for a PNG preview).
pub fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.0031308 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod luminance_tests {
    use super::*;

    /// The f32 weights are the f64 ones rounded once more: they must equal the f32
    /// literals the film always used, or images would change.
    #[test]
    fn f32_weights_equal_their_literals() {
        assert_eq!(LUMINANCE[0] as f32, 0.212671f32);
        assert_eq!(LUMINANCE[1] as f32, 0.715160f32);
        assert_eq!(LUMINANCE[2] as f32, 0.072169f32);
    }
}
