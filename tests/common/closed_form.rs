//! Closed-form radiance for the unbiasedness tests (`tests/unbiased.rs`): the form factor of
//! a point to a parallel rectangle, a point light over a plane, the smooth dielectric's
//! Fresnel reflectance, and the expected value of a pixel under the box filter (the average
//! over the pixel's raster square of the radiance along the camera ray, `film.rs`).
//!
//! Everything is in f64 and in world units (the scene's camera rays are taken from
//! `scene.camera` and divided by `scene.scale`).

use glam::{DVec3, Vec2};
use mlt::scene::Scene;
use std::f64::consts::PI;

/// A square of pixels [x0, x0 + size) x [y0, y0 + size) of the image.
#[derive(Clone, Copy, Debug)]
pub struct Region {
    pub name: &'static str,
    pub x0: u32,
    pub y0: u32,
    pub size: u32,
}

impl Region {
    pub fn pixels(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (0..self.size * self.size).map(|k| (self.x0 + k % self.size, self.y0 + k / self.size))
    }

    /// Mean of the region's pixels in a row-major image of width `w`.
    pub fn mean(&self, v: &[f64], w: usize) -> f64 {
        let s: f64 = self
            .pixels()
            .map(|(x, y)| v[y as usize * w + x as usize])
            .sum();
        s / (self.size * self.size) as f64
    }
}

/// The pinhole camera's ray through raster point `r` (pixels), in world units: origin and
/// unit direction.
pub fn camera_ray(scene: &Scene, r: Vec2) -> (DVec3, DVec3) {
    assert!(scene.camera.is_pinhole());
    let ray = scene.camera.generate_ray(r, Vec2::ZERO);
    (
        ray.o.as_dvec3() / scene.scale as f64,
        ray.d.as_dvec3().normalize(),
    )
}

/// Expected value of pixel (x, y) under the box filter: the mean of `radiance(origin, dir)`
/// over an `n` x `n` grid of raster points (cell midpoints) in the pixel.
pub fn pixel_expectation(
    scene: &Scene,
    x: u32,
    y: u32,
    n: u32,
    radiance: &dyn Fn(DVec3, DVec3) -> f64,
) -> f64 {
    let mut s = 0.0;
    for k in 0..n * n {
        let r = Vec2::new(
            x as f32 + ((k % n) as f32 + 0.5) / n as f32,
            y as f32 + ((k / n) as f32 + 0.5) / n as f32,
        );
        let (o, d) = camera_ray(scene, r);
        s += radiance(o, d);
    }
    s / (n * n) as f64
}

/// Mean expected value over a region's pixels (16 x 16 raster points per pixel).
pub fn region_expectation(
    scene: &Scene,
    region: &Region,
    radiance: &dyn Fn(DVec3, DVec3) -> f64,
) -> f64 {
    let s: f64 = region
        .pixels()
        .map(|(x, y)| pixel_expectation(scene, x, y, 16, radiance))
        .sum();
    s / (region.size * region.size) as f64
}

/// Distance along the ray (o, d) to the plane `axis` = `c` (0: x, 1: y, 2: z), if ahead.
pub fn hit_plane(o: DVec3, d: DVec3, axis: usize, c: f64) -> Option<f64> {
    let t = (c - o[axis]) / d[axis];
    (t > 0.0 && t.is_finite()).then_some(t)
}

/// Form factor of a corner rectangle: a receiving point at height `h` below one corner of a
/// parallel a x b rectangle (the emitter facing it). Odd in `a` and in `b`, so signed sides
/// add and subtract corner rectangles.
fn form_factor_corner(a: f64, b: f64, h: f64) -> f64 {
    let (a, b) = (a / h, b / h);
    let sa = (1.0 + a * a).sqrt();
    let sb = (1.0 + b * b).sqrt();
    (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * PI)
}

/// Form factor (1/pi) integral of cos cos / r^2 dA from a point to a parallel rectangle at
/// height `h` above it, the rectangle spanning [u0, u1] x [v0, v1] relative to the point's
/// foot: the sum of four signed corner rectangles.
pub fn form_factor_parallel_rect(u0: f64, u1: f64, v0: f64, v1: f64, h: f64) -> f64 {
    form_factor_corner(u1, v1, h) - form_factor_corner(u0, v1, h) - form_factor_corner(u1, v0, h)
        + form_factor_corner(u0, v0, h)
}

/// A square diffuse emitter of radiance `le`, centred above the floor y = 0 at
/// (`cx`, `height`, `cz`), side `2 half`, facing down; a diffuse floor of albedo `rho`.
#[derive(Clone, Copy, Debug)]
pub struct SquareLight {
    pub cx: f64,
    pub cz: f64,
    pub half: f64,
    pub height: f64,
    pub le: f64,
}

impl SquareLight {
    /// Radiance leaving the floor point p (y = 0) lit by the light alone: rho Le F.
    pub fn floor_radiance(&self, p: DVec3, rho: f64) -> f64 {
        let f = form_factor_parallel_rect(
            self.cx - self.half - p.x,
            self.cx + self.half - p.x,
            self.cz - self.half - p.z,
            self.cz + self.half - p.z,
            self.height,
        );
        rho * self.le * f
    }
}

/// Radiance of a diffuse plane y = 0 (albedo `rho`) at p lit by a point light of intensity
/// `intensity` at `light`: I cos / r^2 * rho / pi.
pub fn point_light_radiance(p: DVec3, light: DVec3, intensity: f64, rho: f64) -> f64 {
    let d = light - p;
    let r2 = d.length_squared();
    intensity * (d.y / r2.sqrt()) / r2 * rho / PI
}

/// Unpolarised Fresnel reflectance of a dielectric interface of relative index `eta`, for
/// incidence cosine `cos_i` on the outside (the same formula as `bsdf::fresnel_dielectric`).
pub fn fresnel_dielectric(cos_i: f64, eta: f64) -> f64 {
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

/// Refract unit direction `d` through a plane of unit normal `n` (on `d`'s incoming side,
/// d.n < 0) from index 1 into index `eta` (or `eta` = 1 / index when leaving).
pub fn refract(d: DVec3, n: DVec3, eta: f64) -> DVec3 {
    let cos_i = -d.dot(n);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    let cos_t = (1.0 - sin2_t).sqrt();
    (d / eta + n * (cos_i / eta - cos_t)).normalize()
}
