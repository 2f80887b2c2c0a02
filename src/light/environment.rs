//! The constant environment: radiance arriving from every direction at infinity
//! (pbrt-v4 `UniformInfiniteLight`).

use crate::color::Rgb;
use crate::geometry::{Frame, Ray};
use crate::sampling::{concentric_disk, concentric_disk_inverse};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Radiance `radiance` from every direction, with the scene's bounding sphere (canonical
/// units) from which light rays start.
///
/// Measures: an environment vertex is a direction, so its densities are in solid angle
/// (uniform, 1 / (4 pi)); a light ray's origin is a point on the disk of radius `radius`
/// facing that direction, density 1 / (pi r^2) in area measure on the disk, which becomes
/// cos / (pi r^2) in area measure on the surface the ray first hits.
#[derive(Clone, Copy, Debug)]
pub struct ConstantLight {
    pub radiance: Rgb,
    pub center: Vec3,
    pub radius: f32,
}

impl ConstantLight {
    /// Phi = 4 pi * pi r^2 * L (pbrt-v4 `UniformInfiniteLight::Phi`): the flux through the
    /// bounding sphere's cross-section from every direction, the weight of light selection.
    pub fn power(&self) -> f64 {
        let r = self.radius as f64;
        4.0 * std::f64::consts::PI.powi(2) * r * r * self.radiance.luminance() as f64
    }

    /// Area density 1 / (pi r^2) of a light ray's origin on the disk facing its direction.
    pub fn pdf_pos(&self) -> f32 {
        1.0 / (PI * self.radius * self.radius)
    }

    /// A stand-in position for the vertex in direction `w` (2 r beyond the centre, outside the
    /// scene); transport never uses it, only `w`.
    pub fn far_point(&self, w: Vec3) -> Vec3 {
        self.center + w * (2.0 * self.radius)
    }

    /// A light ray arriving from direction `w` (unit, pointing from the scene towards the
    /// environment, chosen with solid-angle density `pdf_dir`, light selection included): its
    /// origin uniform on the disk of radius r through the centre perpendicular to `w`, moved
    /// out by r along `w`; throughput beta_1 = L / (p_sigma * p_disk) (pbrt-v4
    /// `UniformInfiniteLight::SampleLe`).
    pub fn sample_le(&self, w: Vec3, pdf_dir: f32, u: Vec2) -> (Ray, Rgb) {
        let frame = Frame::from_z(w);
        let d = concentric_disk(u) * self.radius;
        let o = self.center + frame.s * d.x + frame.t * d.y + w * self.radius;
        (Ray::new(o, -w), self.radiance / (pdf_dir * self.pdf_pos()))
    }

    /// The inverse of [`ConstantLight::sample_le`]: the disk sample of the ray arriving from
    /// `w` that passes through `p` (its projection onto the disk; Jacobian pi r^2).
    pub fn sample_le_inverse(&self, w: Vec3, p: Vec3) -> Vec2 {
        let frame = Frame::from_z(w);
        let d = p - self.center;
        concentric_disk_inverse(Vec2::new(frame.s.dot(d), frame.t.dot(d)) / self.radius)
    }
}
