//! A three-vector over any [`Real`].

use super::Real;
use std::ops::{Add, Mul, Neg, Sub};

/// (x, y, z) over a [`Real`]: the differentiable code's points, directions and normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<T> {
    pub x: T,
    pub y: T,
    pub z: T,
}

impl<T: Real> V3<T> {
    pub fn new(x: T, y: T, z: T) -> Self {
        Self { x, y, z }
    }

    /// A constant vector from the renderer's f32 one.
    pub fn from_vec3(v: glam::Vec3) -> Self {
        Self::new(T::c(v.x as f64), T::c(v.y as f64), T::c(v.z as f64))
    }

    /// The value, derivatives dropped, in f64.
    pub fn value(self) -> glam::DVec3 {
        glam::DVec3::new(self.x.value(), self.y.value(), self.z.value())
    }

    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }

    pub fn length_squared(self) -> T {
        self.dot(self)
    }

    pub fn length(self) -> T {
        self.dot(self).sqrt()
    }

    /// self / |self|.
    pub fn normalize(self) -> Self {
        self * self.length().recip()
    }

    /// self / |self|, or `None` for a zero or non-finite length (glam's `try_normalize`).
    pub fn try_normalize(self) -> Option<Self> {
        let l = self.length();
        let v = l.value();
        (v > 0.0 && v.is_finite()).then(|| self * l.recip())
    }

    /// The componentwise product (colours: a throughput times a reflectance).
    pub fn mul_elem(self, o: Self) -> Self {
        Self::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }

    /// Every component times the constant `s`.
    pub fn scale(self, s: f64) -> Self {
        self * T::c(s)
    }

    pub fn splat(v: T) -> Self {
        Self::new(v, v, v)
    }
}

impl<T: Real> Add for V3<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<T: Real> Sub for V3<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<T: Real> Neg for V3<T> {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}

impl<T: Real> Mul<T> for V3<T> {
    type Output = Self;
    fn mul(self, s: T) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
}
