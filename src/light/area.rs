//! Diffuse area lights: one per emissive triangle.

use crate::autodiff::{Real, V3};
use crate::color::Rgb;
use crate::geometry::{Frame, Ray, SpawnPoint, gamma};
use crate::sampling::{
    ONE_MINUS_EPSILON, barycentrics, cosine_hemisphere_inverse, cosine_hemisphere_r,
    uniform_triangle, uniform_triangle_inverse,
};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// A diffusely emitting triangle: constant radiance `le` from its front side (the side its
/// counter-clockwise winding faces), or from both sides.
#[derive(Clone, Copy, Debug)]
pub struct AreaLight {
    pub tri: u32,
    pub p: [Vec3; 3],
    /// Unit geometric normal of the front side.
    pub n: Vec3,
    pub area: f32,
    pub le: Rgb,
    pub two_sided: bool,
}

impl AreaLight {
    /// Emitted radiance towards unit direction `w` (pointing away from the light).
    pub fn le(&self, w: Vec3) -> Rgb {
        let c = self.n.dot(w);
        if c > 0.0 || (self.two_sided && c < 0.0) {
            self.le
        } else {
            Rgb::ZERO
        }
    }

    /// Emitted flux Phi = pi * A * Le (per side), the weight of light selection.
    pub fn power(&self) -> f64 {
        let sides = if self.two_sided { 2.0 } else { 1.0 };
        std::f64::consts::PI * self.area as f64 * self.le.luminance() as f64 * sides
    }

    /// A uniform point on the triangle (density 1 / area, area measure) and its error bound.
    pub fn sample_point(&self, u: Vec2) -> (Vec3, Vec3) {
        let b = uniform_triangle(u);
        let p = self.at_r(b).vec3();
        let p_err = (self.p[0] * b[0]).abs() + (self.p[1] * b[1]).abs() + (self.p[2] * b[2]).abs();
        (p, p_err * gamma(6))
    }

    /// The point at barycentrics `b` over any [`Real`] (the triangle a constant).
    pub fn at_r<T: Real>(&self, b: [T; 3]) -> V3<T> {
        let q = self.p.map(V3::<T>::from_vec3);
        q[0] * b[0] + q[1] * b[1] + q[2] * b[2]
    }

    /// The inverse of [`AreaLight::sample_point`]: the sample of point `p` on the triangle.
    pub fn sample_point_inverse(&self, p: Vec3) -> Vec2 {
        uniform_triangle_inverse(barycentrics(&self.p, p))
    }

    /// The inverse of [`AreaLight::sample_le`]'s direction: the sample that emits in unit
    /// direction `w` (a two-sided light's side is the half of u.x it reads); `None` behind a
    /// one-sided light.
    pub fn sample_le_inverse(&self, w: Vec3) -> Option<Vec2> {
        let c = self.n.dot(w);
        if !self.two_sided && c <= 0.0 {
            return None;
        }
        let side = if self.two_sided && c < 0.0 { -1.0 } else { 1.0 };
        let u = cosine_hemisphere_inverse(Frame::from_z(self.n * side).to_local(w));
        Some(if !self.two_sided {
            u
        } else if side > 0.0 {
            Vec2::new(0.5 * u.x, u.y)
        } else {
            Vec2::new((0.5 * (u.x + 1.0)).min(ONE_MINUS_EPSILON), u.y)
        })
    }

    /// Solid-angle density of [`AreaLight::sample_le`] emitting in unit direction `w`:
    /// cos / pi over the emitting hemisphere (both, each with probability 1/2, when two-sided).
    pub fn pdf_dir(&self, w: Vec3) -> f32 {
        let c = self.n.dot(w);
        if self.two_sided {
            0.5 * c.abs() * FRAC_1_PI
        } else if c > 0.0 {
            c * FRAC_1_PI
        } else {
            0.0
        }
    }

    /// A light ray from `at` (a point sampled with area density `pdf_area`, light selection
    /// included) in a cosine-weighted direction, and its throughput
    /// beta_1 = Le cos / (p_A p_sigma). Two-sided lights pick a side with probability 1/2,
    /// reusing u.x.
    pub fn sample_le(&self, at: SpawnPoint, pdf_area: f32, u: Vec2) -> Option<(Ray, Rgb)> {
        let (dir, cos, pdf_dir) = self.sample_dir_r([u.x, u.y])?;
        Some((at.spawn(dir.vec3()), self.le * (cos / (pdf_area * pdf_dir))))
    }

    /// [`AreaLight::sample_le`]'s direction over any [`Real`]: the world direction, its
    /// cosine with the emitting side's normal and its solid-angle density; `None` where
    /// that density is zero.
    pub fn sample_dir_r<T: Real>(&self, u: [T; 2]) -> Option<(V3<T>, T, T)> {
        let (one, two) = (T::c(1.0), T::c(2.0));
        let (u, side) = if !self.two_sided {
            (u, 1.0)
        } else if u[0] < T::c(0.5) {
            ([two * u[0], u[1]], 1.0)
        } else {
            ([two * u[0] - one, u[1]], -1.0)
        };
        let local = cosine_hemisphere_r(u);
        let dir = Frame::from_z(self.n * side).to_world_r(local);
        let half = if self.two_sided { 0.5 } else { 1.0 };
        let pdf_dir = local.z * T::c(FRAC_1_PI as f64) * T::c(half);
        (pdf_dir > T::c(0.0)).then_some((dir, local.z, pdf_dir))
    }
}
