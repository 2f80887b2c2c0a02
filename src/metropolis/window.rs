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
    pub fn raster(&self, u: Vec2) -> Vec2 {
        Vec2::new(
            u.x * self.width - self.margin,
            u.y * self.height - self.margin,
        )
    }
}
