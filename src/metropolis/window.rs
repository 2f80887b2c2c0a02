//! The raster window of the Metropolis chains.

use crate::scene::Scene;
use glam::Vec2;

/// Where the chains place raster points: the image widened by the filter radius (so edge
/// pixels get their whole filter), with the area ratio (window / image) by which the
/// camera-side contributions are scaled to keep the estimator unbiased.
#[derive(Clone, Copy, Debug)]
pub struct RasterWindow {
    pub margin: f32,
    pub width: f32,
    pub height: f32,
    pub area_ratio: f32,
}

impl RasterWindow {
    pub fn new(scene: &Scene, margin: f32) -> Self {
        let (w, h) = (scene.camera.width as f32, scene.camera.height as f32);
        let (ww, wh) = (w + 2.0 * margin, h + 2.0 * margin);
        Self {
            margin,
            width: ww,
            height: wh,
            area_ratio: ww * wh / (w * h),
        }
    }
    /// The raster point of primary sample `u` (uniform over the window: Jacobian
    /// width x height pixels per unit square).
    pub fn raster(&self, u: Vec2) -> Vec2 {
        Vec2::new(
            u.x * self.width - self.margin,
            u.y * self.height - self.margin,
        )
    }

    /// The inverse of [`RasterWindow::raster`]: the primary sample of a raster point in the
    /// window.
    pub fn unit(&self, raster: Vec2) -> Vec2 {
        Vec2::new(
            (raster.x + self.margin) / self.width,
            (raster.y + self.margin) / self.height,
        )
        .clamp(Vec2::ZERO, Vec2::splat(crate::sampling::ONE_MINUS_EPSILON))
    }
}
