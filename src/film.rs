//! The film and its one estimator convention.
//!
//! Pixel j measures I_j = integral of h_j(r) L(r) dr over the raster plane (pixel units),
//! with h_j the reconstruction filter centred on the pixel and normalised to integrate to 1.
//! Two kinds of estimate accumulate into the same sums, and the image is their total divided
//! by the number of samples per pixel N / (W H) of the run:
//! - a camera sample for pixel j draws r from h_j (filter importance sampling) and adds
//!   L(r) h_j(r) / p(r) to pixel j alone (so edge pixels see their whole filter: no
//!   darkening at the border);
//! - a splat (light tracing, Metropolis) adds C h_j(r) to every pixel j whose filter covers
//!   raster point r, where C is a contribution with respect to the camera importance We
//!   of `camera.rs` (normalised to integrate to one over the whole image). With one light
//!   path per camera sample, N = spp W H paths estimate I_j = (W H / N) sum_k h_j(r_k) C_k,
//!   which is the same division by spp.

use crate::color::Rgb;
use crate::filter::Filter;
use glam::{DVec3, Vec2};

/// A contribution to an image other than the sample's own pixel: a splat at a raster
/// position (`raster` set; filtered onto every pixel it covers), or a camera-side value for
/// the sample's pixel (`raster` none) in an extra `layer` (0 is the main image; bdpt's
/// `--strategy-images` use one layer per (s, t)).
#[derive(Clone, Copy, Debug)]
pub struct Splat {
    pub layer: u32,
    pub raster: Option<Vec2>,
    pub pixel: u32,
    pub value: Rgb,
}

/// A rectangle of pixels [x0, x1) x [y0, y1).
#[derive(Clone, Copy, Debug)]
pub struct Tile {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Tile {
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub fn pixel_count(&self) -> usize {
        ((self.x1 - self.x0) * (self.y1 - self.y0)) as usize
    }
}

/// Tiles of `size` pixels covering a `w` x `h` image, row by row.
pub fn tiles(w: u32, h: u32, size: u32) -> Vec<Tile> {
    let mut out = Vec::new();
    for y0 in (0..h).step_by(size as usize) {
        for x0 in (0..w).step_by(size as usize) {
            out.push(Tile {
                x0,
                y0,
                x1: (x0 + size).min(w),
                y1: (y0 + size).min(h),
            });
        }
    }
    out
}

/// Accumulated estimates of a whole image. The sums are f64: a Metropolis film adds
/// millions of near-equal splats to a pixel, and an f32 sum stops registering them after
/// about 2^24 (each then falls below half an ulp of the total).
#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub filter: Filter,
    sum: Vec<DVec3>,
}

impl Film {
    pub fn new(width: u32, height: u32, filter: Filter) -> Self {
        Self {
            width,
            height,
            filter,
            sum: vec![DVec3::ZERO; (width * height) as usize],
        }
    }

    /// Add camera-sample sums for the pixels of `tile` (row-major within the tile).
    pub fn add_tile(&mut self, tile: &Tile, pixels: &[Rgb]) {
        let w = tile.width() as usize;
        for (i, v) in pixels.iter().enumerate() {
            let x = tile.x0 as usize + i % w;
            let y = tile.y0 as usize + i / w;
            self.sum[y * self.width as usize + x] += v.to_dvec3();
        }
    }

    /// Add a camera-sample value to pixel `index` (row-major).
    pub fn add_pixel(&mut self, index: u32, value: Rgb) {
        self.sum[index as usize] += value.to_dvec3();
    }

    /// Add `value * h_j(raster)` to every pixel j whose filter support covers `raster`.
    pub fn splat(&mut self, raster: Vec2, value: Rgb) {
        let r = self.filter.radius;
        let x0 = ((raster.x - r - 0.5).ceil().max(0.0)) as i64;
        let x1 = ((raster.x + r - 0.5).floor()).min(self.width as f32 - 1.0) as i64;
        let y0 = ((raster.y - r - 0.5).ceil().max(0.0)) as i64;
        let y1 = ((raster.y + r - 0.5).floor()).min(self.height as f32 - 1.0) as i64;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = raster - Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let h = self.filter.eval(d);
                if h != 0.0 {
                    self.sum[y as usize * self.width as usize + x as usize] +=
                        (value * h).to_dvec3();
                }
            }
        }
    }

    /// Merge another film's sums (same size), for deterministic reductions in a fixed order.
    pub fn add_film(&mut self, other: &Film) {
        for (a, b) in self.sum.iter_mut().zip(&other.sum) {
            *a += *b;
        }
    }

    /// Merge another film's sums times `k`.
    pub fn add_film_scaled(&mut self, other: &Film, k: f64) {
        for (a, b) in self.sum.iter_mut().zip(&other.sum) {
            *a += *b * k;
        }
    }

    /// Every sum back to zero.
    pub fn clear(&mut self) {
        self.sum.fill(DVec3::ZERO);
    }

    /// The image of two films' sums added (same size), times `scale`.
    pub fn image_of_sum(a: &Film, b: &Film, scale: f64) -> Vec<Rgb> {
        a.sum
            .iter()
            .zip(&b.sum)
            .map(|(x, y)| {
                let c = (*x + *y) * scale;
                Rgb::new(c.x as f32, c.y as f32, c.z as f32)
            })
            .collect()
    }

    /// The sums, row-major, as f64 triples (what a shard file stores).
    pub fn sums(&self) -> &[DVec3] {
        &self.sum
    }

    /// The sums to fill in place (a shard file's unit, read back).
    pub fn sums_mut(&mut self) -> &mut [DVec3] {
        &mut self.sum
    }

    /// The image: the sums times `scale` (1 / samples per pixel).
    pub fn image(&self, scale: f32) -> Vec<Rgb> {
        self.image_f64(scale as f64)
    }

    /// The image: the sums times `scale`, rounded to f32 once at the end.
    pub fn image_f64(&self, scale: f64) -> Vec<Rgb> {
        self.sum
            .iter()
            .map(|v| {
                let c = *v * scale;
                Rgb::new(c.x as f32, c.y as f32, c.z as f32)
            })
            .collect()
    }
}
