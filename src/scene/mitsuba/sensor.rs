//! Mitsuba sensors: `perspective` and `thinlens` cameras, their film (size, `rfilter`) and
//! sampler (`sample_count`).

use super::context::Ctx;
use crate::camera::CameraDesc;
use crate::error::InputResult;
use crate::filter::FilterKind;
use crate::scene::RenderDefaults;
use glam::Vec3;
use roxmltree::Node;

/// Mitsuba's film size when the sensor gives none.
const DEFAULT_FILM: (i64, i64) = (768, 576);

impl<'a> Ctx<'a> {
    /// The camera of `<sensor>` `n`; its film's filter and its sampler's count go in
    /// `defaults`.
    pub fn sensor(
        &mut self,
        n: Node<'a, 'a>,
        defaults: &mut RenderDefaults,
    ) -> InputResult<CameraDesc> {
        let kind = self.attr(n, "type").unwrap_or_default();
        if kind != "perspective" && kind != "thinlens" {
            return Err(self.err(
                n,
                format!("sensor '{kind}' is not supported (perspective, thinlens)"),
            ));
        }
        let m = self.to_world(n)?;
        let (w, h) = self.film(n, defaults)?;
        if let Some(smp) = n.children().find(|c| c.has_tag_name("sampler")) {
            let spp = self.int(smp, "sample_count", 4)?;
            if !(1..=1 << 24).contains(&spp) {
                return Err(self.err(smp, format!("sample_count {spp} must be positive")));
            }
            defaults.spp = spp as u32;
        }
        let tan_y = self.tan_half_fov_y(n, w, h)?;
        let (lens_radius, focus_distance) = if kind == "thinlens" {
            (
                self.float(n, "aperture_radius", 0.0)?,
                self.float(n, "focus_distance", 1.0)?,
            )
        } else {
            (0.0, 1.0)
        };
        Ok(CameraDesc {
            eye: m.transform_point3(Vec3::ZERO),
            look_at: m.transform_point3(Vec3::Z),
            up: m.transform_vector3(Vec3::Y),
            fov_y: 2.0 * tan_y.atan().to_degrees(),
            width: w as u32,
            height: h as u32,
            lens_radius,
            focus_distance,
        })
    }

    /// The film size of sensor `n`, checked; its `rfilter` goes in `defaults`.
    fn film(&mut self, n: Node<'a, 'a>, defaults: &mut RenderDefaults) -> InputResult<(i64, i64)> {
        let film = n.children().find(|c| c.has_tag_name("film"));
        let (w, h) = match film {
            Some(f) => (
                self.int(f, "width", DEFAULT_FILM.0)?,
                self.int(f, "height", DEFAULT_FILM.1)?,
            ),
            None => DEFAULT_FILM,
        };
        if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
            return Err(self.err(
                film.unwrap_or(n),
                format!("film size {w}x{h} must be 1..=16384 on a side"),
            ));
        }
        if let Some(rf) = film.and_then(|f| f.children().find(|c| c.has_tag_name("rfilter"))) {
            defaults.filter = match self.attr(rf, "type").as_deref() {
                Some("box") => FilterKind::Box,
                Some("tent") => FilterKind::Tent,
                Some("gaussian") => FilterKind::Gaussian,
                other => {
                    self.warn(
                        rf,
                        format!("rfilter {other:?} not supported: using gaussian"),
                    );
                    FilterKind::Gaussian
                }
            };
        }
        Ok((w, h))
    }

    /// tan of half the vertical field of view of sensor `n` on a `w` x `h` film: `fov` is
    /// measured along `fov_axis` (x, y, larger or smaller).
    fn tan_half_fov_y(&self, n: Node<'a, 'a>, w: i64, h: i64) -> InputResult<f32> {
        let fov = self.float(n, "fov", 45.0)?;
        let axis = self
            .prop(n, "fov_axis")
            .and_then(|p| self.attr(p, "value"))
            .unwrap_or_else(|| "x".into());
        let aspect = w as f32 / h as f32;
        let half = (fov.to_radians() * 0.5).tan();
        let along_x = match axis.as_str() {
            "x" => true,
            "y" => false,
            "larger" => w >= h,
            "smaller" => w < h,
            other => return Err(self.err(n, format!("fov_axis '{other}' not supported"))),
        };
        Ok(if along_x { half / aspect } else { half })
    }
}
