//! A three-vector over any [`Real`].

use super::Real;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// (x, y, z) over a [`Real`]: the differentiable code's points, directions and normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<T> {
    pub x: T,
    pub y: T,
    pub z: T,
}

impl<T: Real> V3<T> {
    #[inline]
    pub fn new(x: T, y: T, z: T) -> Self {
        Self { x, y, z }
    }

    /// A constant vector from the renderer's f32 one.
    #[inline]
    pub fn from_vec3(v: glam::Vec3) -> Self {
        Self::new(T::c(v.x as f64), T::c(v.y as f64), T::c(v.z as f64))
    }

    /// The value, derivatives dropped, in f64.
    #[inline]
    pub fn value(self) -> glam::DVec3 {
        glam::DVec3::new(self.x.value(), self.y.value(), self.z.value())
    }

    #[inline]
    pub fn dot(self, o: Self) -> T {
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
    pub fn length_squared(self) -> T {
        self.dot(self)
    }

    #[inline]
    pub fn length(self) -> T {
        self.dot(self).sqrt()
    }

    /// self / |self|.
    #[inline]
    pub fn normalize(self) -> Self {
        self * self.length().recip()
    }

    /// self / |self|, or `None` where 1 / |self| is not finite and positive (glam's
    /// `try_normalize`, to the instruction for f32).
    #[inline]
    pub fn try_normalize(self) -> Option<Self> {
        let rcp = self.length().recip();
        let v = rcp.value();
        (v.is_finite() && v > 0.0).then(|| self * rcp)
    }

    /// The componentwise product (colours: a throughput times a reflectance).
    #[inline]
    pub fn mul_elem(self, o: Self) -> Self {
        Self::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }

    /// Every component times the constant `s`.
    #[inline]
    pub fn scale(self, s: f64) -> Self {
        self * T::c(s)
    }

    #[inline]
    pub fn splat(v: T) -> Self {
        Self::new(v, v, v)
    }
}

impl<T: Real> Add for V3<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<T: Real> Sub for V3<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<T: Real> Neg for V3<T> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}

impl<T: Real> Div<T> for V3<T> {
    type Output = Self;
    #[inline]
    fn div(self, s: T) -> Self {
        Self::new(self.x / s, self.y / s, self.z / s)
    }
}

impl From<glam::Vec3> for V3<f32> {
    #[inline]
    fn from(v: glam::Vec3) -> Self {
        Self::new(v.x, v.y, v.z)
    }
}

impl V3<f32> {
    /// The renderer's vector.
    #[inline]
    pub fn vec3(self) -> glam::Vec3 {
        glam::Vec3::new(self.x, self.y, self.z)
    }
}

impl<T: Real> Mul<T> for V3<T> {
    type Output = Self;
    #[inline]
    fn mul(self, s: T) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
}
