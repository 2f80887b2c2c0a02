//! Warps from the unit square with their densities and their inverses, and MIS heuristics.
//!
//! Each warp's inverse maps an outcome back to the numbers that produce it (Bitterli et al.
//! 2017, "Reversible jump Metropolis light transport using inverse mappings", section 4;
//! Otsu et al. 2017, "Fusing state spaces for Markov chain Monte Carlo rendering", section
//! 4): what lets a chain hold a path and its primary samples at once. A warp's Jacobian
//! determinant is its density's reciprocal (outcome measure per unit square), so the
//! density functions here are the Jacobians too; `tests/inverse.rs` checks both against
//! finite differences.

use crate::autodiff::{Real, V3};
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, FRAC_PI_4, TAU};

/// The largest f32 below 1: primary sample numbers live in [0, 1).
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// The numbers in [lo, hi) that a routine maps to one discrete outcome (a light, a lobe, a
/// side of a two-sided light, an mmlt strategy, surviving Russian roulette). A routine that
/// reads a number only to choose is many-to-one, so its inverse is this interval: a state
/// mapped back to primary samples draws the number uniformly in it, with density 1 / width
/// in primary sample space, which the fused acceptance ratio carries (Otsu et al. 2017,
/// section 4.2). [`Interval::UNIT`]: the number is not read at all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: f32,
    pub hi: f32,
}

impl Interval {
    pub const UNIT: Interval = Interval { lo: 0.0, hi: 1.0 };

    pub fn new(lo: f32, hi: f32) -> Self {
        Self { lo, hi }
    }

    pub fn width(self) -> f32 {
        (self.hi - self.lo).max(0.0)
    }

    /// The number at fraction `v` in [0, 1) of the interval, kept in [lo, hi) despite
    /// rounding (`lo` for an empty interval).
    pub fn at(self, v: f32) -> f32 {
        if self.hi <= self.lo {
            return self.lo;
        }
        let below_hi = if self.hi > 0.0 {
            f32::from_bits(self.hi.to_bits() - 1)
        } else {
            self.lo
        };
        (self.lo + v * (self.hi - self.lo)).clamp(self.lo, below_hi)
    }

    pub fn contains(self, u: f32) -> bool {
        u >= self.lo && u < self.hi
    }
}

/// A point of the unit square clamped into [0, 1)^2 (inverses computed in f32 can land on 1).
fn unit(u: Vec2) -> Vec2 {
    u.clamp(Vec2::ZERO, Vec2::splat(ONE_MINUS_EPSILON))
}

/// Concentric map of the unit square to the unit disc (Shirley & Chiu 1997); density 1/pi
/// with respect to disc area. The renderer's f32 map is [`concentric_disk_r`] at f32.
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let [x, y] = concentric_disk_r([u.x, u.y]);
    Vec2::new(x, y)
}

/// [`concentric_disk`] over any [`Real`] (the one definition: the f32 renderer and the
/// differentiated replay of issue 30 both call it). Its Jacobian determinant is pi.
pub fn concentric_disk_r<T: Real>(u: [T; 2]) -> [T; 2] {
    let one = T::c(1.0);
    let o = [T::c(2.0) * u[0] - one, T::c(2.0) * u[1] - one];
    let zero = T::c(0.0);
    if o[0] == zero && o[1] == zero {
        return [zero, zero];
    }
    let quarter = T::c(std::f64::consts::FRAC_PI_4);
    let (r, theta) = if o[0].abs() > o[1].abs() {
        (o[0], quarter * (o[1] / o[0]))
    } else {
        (
            o[1],
            T::c(std::f64::consts::FRAC_PI_2) - quarter * (o[0] / o[1]),
        )
    };
    [r * theta.cos(), r * theta.sin()]
}

/// The inverse of [`concentric_disk`]: the point of the unit square that maps to `p` (in the
/// closed unit disc). The map is one-to-one away from the centre and the wedge boundaries
/// |x| = |y|, where either side's formula gives the same point.
pub fn concentric_disk_inverse(p: Vec2) -> Vec2 {
    let r = p.length();
    if r == 0.0 {
        return Vec2::splat(0.5);
    }
    // The wedge around the x axis (forward |o.x| > |o.y|) or around the y axis; `s` is the
    // sign of the signed radius, which turns the point into the wedge's own angle.
    let o = if p.x.abs() >= p.y.abs() {
        let s = p.x.signum();
        let theta = (s * p.y).atan2(s * p.x);
        let ox = s * r;
        Vec2::new(ox, ox * theta / FRAC_PI_4)
    } else {
        let s = p.y.signum();
        let theta = (s * p.y).atan2(s * p.x);
        let oy = s * r;
        Vec2::new(oy * (FRAC_PI_2 - theta) / FRAC_PI_4, oy)
    };
    unit((o + Vec2::ONE) * 0.5)
}

/// Cosine-weighted direction in the +z hemisphere (Malley's method); density cos(theta)/pi
/// with respect to solid angle ([`cosine_hemisphere_pdf`]). The renderer's f32 map is
/// [`cosine_hemisphere_r`] at f32.
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let w = cosine_hemisphere_r([u.x, u.y]);
    Vec3::new(w.x, w.y, w.z)
}

/// [`cosine_hemisphere`] over any [`Real`] (the one definition).
pub fn cosine_hemisphere_r<T: Real>(u: [T; 2]) -> V3<T> {
    let [x, y] = concentric_disk_r(u);
    let z = (T::c(1.0) - (x * x + y * y)).max(T::c(0.0)).sqrt();
    V3::new(x, y, z)
}

/// The inverse of [`cosine_hemisphere`] for a unit direction on either side (the samplers
/// that use it mirror the hemisphere themselves): the disc point under it, unwarped.
pub fn cosine_hemisphere_inverse(w: Vec3) -> Vec2 {
    concentric_disk_inverse(Vec2::new(w.x, w.y))
}

/// Solid-angle density of [`cosine_hemisphere`].
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Uniform direction on the unit sphere (Archimedes' projection); density
/// [`UNIFORM_SPHERE_PDF`] = 1 / (4 pi) with respect to solid angle.
/// [`uniform_sphere`] over any [`Real`] (the replay's point-light directions).
pub fn uniform_sphere_r<T: Real>(u: [T; 2]) -> V3<T> {
    let z = T::c(1.0) - T::c(2.0) * u[0];
    let r = (T::c(1.0) - z * z).max(T::c(0.0)).sqrt();
    let phi = T::c(2.0 * std::f64::consts::PI) * u[1];
    V3::new(r * phi.cos(), r * phi.sin(), z)
}

pub fn uniform_sphere(u: Vec2) -> Vec3 {
    uniform_sphere_r([u.x, u.y]).vec3()
}

/// The inverse of [`uniform_sphere`] for a unit direction: u.x from the height, u.y from the
/// azimuth in [0, 2 pi).
pub fn uniform_sphere_inverse(w: Vec3) -> Vec2 {
    let mut phi = w.y.atan2(w.x);
    if phi < 0.0 {
        phi += TAU;
    }
    unit(Vec2::new(0.5 * (1.0 - w.z), phi / TAU))
}

/// Solid-angle density of [`uniform_sphere`].
pub const UNIFORM_SPHERE_PDF: f32 = 0.25 * FRAC_1_PI;

/// Uniform point on a triangle, as barycentrics (b0, b1, b2) (Heitz 2019, low-distortion
/// map); density 1/area with respect to area.
pub fn uniform_triangle(u: Vec2) -> [f32; 3] {
    uniform_triangle_r([u.x, u.y])
}

/// [`uniform_triangle`] over any [`Real`] (the replay's light points).
pub fn uniform_triangle_r<T: Real>(u: [T; 2]) -> [T; 3] {
    let half = T::c(0.5);
    let (b0, b1) = if u[0] < u[1] {
        let b0 = u[0] * half;
        (b0, u[1] - b0)
    } else {
        let b1 = u[1] * half;
        (u[0] - b1, b1)
    };
    [b0, b1, T::c(1.0) - b0 - b1]
}

/// The inverse of [`uniform_triangle`]: the forward map's two halves of the square meet
/// on u.x = u.y, which is b0 = b1 in barycentrics.
pub fn uniform_triangle_inverse(b: [f32; 3]) -> Vec2 {
    unit(if b[0] < b[1] {
        Vec2::new(2.0 * b[0], b[0] + b[1])
    } else {
        Vec2::new(b[0] + b[1], 2.0 * b[1])
    })
}

/// Barycentrics (b0, b1, b2) of point `p` in the plane of triangle `t` (least squares off
/// the plane): the inverse of p = b0 t0 + b1 t1 + b2 t2.
pub fn barycentrics(t: &[Vec3; 3], p: Vec3) -> [f32; 3] {
    let (e1, e2, v) = (t[1] - t[0], t[2] - t[0], p - t[0]);
    let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d20, d21) = (v.dot(e1), v.dot(e2));
    let denom = d00 * d11 - d01 * d01;
    if denom == 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let b1 = (d11 * d20 - d01 * d21) / denom;
    let b2 = (d00 * d21 - d01 * d20) / denom;
    [1.0 - b1 - b2, b1, b2]
}

/// Power heuristic with beta = 2 (Veach thesis eq. 9.13), for one sample of each strategy.
pub fn power_heuristic(pdf_f: f32, pdf_g: f32) -> f32 {
    let f = pdf_f * pdf_f;
    let g = pdf_g * pdf_g;
    if f.is_infinite() {
        return 1.0;
    }
    if f + g == 0.0 { 0.0 } else { f / (f + g) }
}
