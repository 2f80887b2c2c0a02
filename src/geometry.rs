//! Rays, orthonormal frames and robust spawning of secondary rays.
//!
//! Spawning follows pbrt-v4 (Pharr, Jakob, Humphreys, 4th ed., section 6.8.6): every
//! intersection carries a conservative bound `p_err` on the floating-point error of its
//! position, and a spawned ray starts just outside that error box along the geometric normal.
//! The offset is proportional to the coordinates' magnitude, so it works at any scene scale.

use crate::autodiff::{Real, V3};
use glam::Vec3;

/// A ray with unit direction `d`; `t_max` is a distance along `d`.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub o: Vec3,
    pub d: Vec3,
    pub t_max: f32,
}

impl Ray {
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Self {
            o,
            d,
            t_max: f32::INFINITY,
        }
    }
}

/// An orthonormal frame (s, t, n); `to_local` maps world directions so that n becomes +z.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// Branchless ONB of Duff et al. 2017, "Building an Orthonormal Basis, Revisited".
    pub fn from_z(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Self { s, t, n }
    }
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        self.to_local_r(V3::from(v)).vec3()
    }
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.to_world_r(V3::from(v)).vec3()
    }
    /// [`Frame::to_local`] of a vector over any [`Real`] (the frame a constant).
    pub fn to_local_r<T: Real>(&self, v: V3<T>) -> V3<T> {
        V3::new(
            v.dot(V3::from_vec3(self.s)),
            v.dot(V3::from_vec3(self.t)),
            v.dot(V3::from_vec3(self.n)),
        )
    }
    /// [`Frame::to_world`] of a vector over any [`Real`].
    pub fn to_world_r<T: Real>(&self, v: V3<T>) -> V3<T> {
        V3::from_vec3(self.s) * v.x + V3::from_vec3(self.t) * v.y + V3::from_vec3(self.n) * v.z
    }
}

/// Bound on the relative rounding error of n floating-point operations (pbrt's gamma_n).
pub const fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5;
    (n as f32 * e) / (1.0 - n as f32 * e)
}

fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    f32::from_bits(if v >= 0.0 { bits + 1 } else { bits - 1 })
}

fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    f32::from_bits(if v > 0.0 { bits - 1 } else { bits + 1 })
}

/// Origin for a ray leaving `p` (error bound `p_err`, geometric normal `n`) in direction `w`:
/// moved outside the error box along ±n, then rounded away from `p` (pbrt-v4 eq. 6.21).
pub fn offset_ray_origin(p: Vec3, p_err: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(p_err);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}

/// A point on a surface as needed to spawn rays from it robustly.
#[derive(Clone, Copy, Debug)]
pub struct SpawnPoint {
    pub p: Vec3,
    pub p_err: Vec3,
    pub ng: Vec3,
}

impl SpawnPoint {
    /// A point with no error bound and no surface (a pinhole, a point light).
    pub fn exact(p: Vec3) -> Self {
        Self {
            p,
            p_err: Vec3::ZERO,
            ng: Vec3::ZERO,
        }
    }

    /// A ray leaving this point in unit direction `d`.
    pub fn spawn(&self, d: Vec3) -> Ray {
        Ray::new(offset_ray_origin(self.p, self.p_err, self.ng, d), d)
    }

    /// A shadow ray from this point to `to`, ending just short of it; `None` when the two
    /// points coincide.
    pub fn spawn_to(&self, to: &SpawnPoint) -> Option<Ray> {
        let d0 = to.p - self.p;
        let o = offset_ray_origin(self.p, self.p_err, self.ng, d0);
        let target = offset_ray_origin(to.p, to.p_err, to.ng, -d0);
        let v = target - o;
        let len = v.length();
        if len <= 0.0 || !len.is_finite() {
            return None;
        }
        // Shorten by a relative epsilon: the target lies outside its own error box already.
        Some(Ray {
            o,
            d: v / len,
            t_max: len * (1.0 - 1e-4),
        })
    }
}
