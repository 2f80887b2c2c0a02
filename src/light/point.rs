//! Isotropic point lights: a Dirac delta in position, never hit by a ray.

use crate::color::Rgb;
use crate::geometry::Ray;
use crate::sampling::{UNIFORM_SPHERE_PDF, uniform_sphere};
use glam::{Vec2, Vec3};

/// A point light of radiant intensity `intensity` (W/sr, the same in every direction) at
/// `p`, both in the scene's canonical units: a world intensity I becomes I * scale^2, so that
/// the irradiance I cos / r^2 it gives is scale-invariant like everything else.
#[derive(Clone, Copy, Debug)]
pub struct PointLight {
    pub p: Vec3,
    pub intensity: Rgb,
}

impl PointLight {
    /// Emitted flux Phi = 4 pi I (pbrt-v4 `PointLight::Phi`), the weight of light selection.
    pub fn power(&self) -> f64 {
        4.0 * std::f64::consts::PI * self.intensity.luminance() as f64
    }

    /// A light ray from the light in a uniform direction (solid-angle density 1 / (4 pi)),
    /// with throughput beta_1 = I / (p_choice p_sigma): the position is a delta, so its
    /// density is the selection probability `pmf` alone (pbrt-v4 `PointLight::SampleLe`).
    pub fn sample_le(&self, pmf: f32, u: Vec2) -> (Ray, Rgb) {
        let dir = uniform_sphere(u);
        (
            Ray::new(self.p, dir),
            self.intensity / (pmf * UNIFORM_SPHERE_PDF),
        )
    }
}
