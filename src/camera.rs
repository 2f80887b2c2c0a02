//! Perspective camera: pinhole or thin lens, with its importance function We.
//!
//! Raster coordinates are in pixels, (0,0) at the top-left corner of the image, x right and
//! y down. The image plane is the plane at distance 1 in front of the lens; `plane_area` is
//! its area A covered by the image. Following Veach (thesis section 8.2.2) and pbrt-v3,
//! the importance of a ray leaving lens point p in direction w at angle theta to the axis is
//! We = 1 / (A * A_lens * cos^4 theta), normalised so that integrating We * L * cos over
//! lens area and solid angle gives the image-average of L; the film's convention
//! (`film.rs`) turns that into per-pixel values. For the pinhole A_lens = 1 and the lens
//! position is a delta.

use crate::autodiff::{Real, V3};
use crate::geometry::{Frame, Ray};
use glam::{Vec2, Vec3};

/// Camera parameters in world units, as a scene file states them.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraDesc {
    pub eye: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y: f32,
    pub width: u32,
    pub height: u32,
    pub lens_radius: f32,
    pub focus_distance: f32,
}

/// A camera ready to trace, in the scene's internal (canonical) units.
#[derive(Clone, Debug)]
pub struct Camera {
    pub pos: Vec3,
    /// s = right, t = up, n = forward.
    pub frame: Frame,
    pub width: u32,
    pub height: u32,
    tan_half_y: f32,
    aspect: f32,
    pub lens_radius: f32,
    pub focus_distance: f32,
    /// Area A of the image on the plane at distance 1.
    pub plane_area: f32,
    /// Area of the lens; 1 for a pinhole (the convention that makes We a density ratio).
    pub lens_area: f32,
}

/// A connection from a surface point to the lens (used by light tracing).
#[derive(Clone, Copy, Debug)]
pub struct CameraConnection {
    pub p_lens: Vec3,
    /// Unit direction from the reference point towards the lens.
    pub wi: Vec3,
    pub dist: f32,
    pub raster: Vec2,
    pub we: f32,
    /// Density of choosing the lens point, in solid angle at the reference point.
    pub pdf: f32,
}

impl Camera {
    /// Build from a description scaled into canonical units by `scale`.
    pub fn new(desc: &CameraDesc, scale: f32) -> Self {
        let forward = (desc.look_at - desc.eye).normalize();
        let right = forward.cross(desc.up).normalize();
        let up = right.cross(forward);
        let frame = Frame {
            s: right,
            t: up,
            n: forward,
        };
        let tan_half_y = (desc.fov_y.to_radians() * 0.5).tan();
        let aspect = desc.width as f32 / desc.height as f32;
        let lens_radius = desc.lens_radius * scale;
        Self {
            pos: desc.eye * scale,
            frame,
            width: desc.width,
            height: desc.height,
            tan_half_y,
            aspect,
            lens_radius,
            focus_distance: desc.focus_distance * scale,
            plane_area: 4.0 * aspect * tan_half_y * tan_half_y,
            lens_area: if lens_radius > 0.0 {
                std::f32::consts::PI * lens_radius * lens_radius
            } else {
                1.0
            },
        }
    }

    /// The angle one pixel subtends at the image centre (radians; pixels are square): what
    /// turns a raster distance into the angle Veach's caustic perturbation moves by.
    pub fn radians_per_pixel(&self) -> f32 {
        2.0 * self.tan_half_y.atan() / self.height as f32
    }

    pub fn is_pinhole(&self) -> bool {
        self.lens_radius <= 0.0
    }

    /// Camera-space direction (z = 1 plane) through raster point `r`.
    fn plane_point(&self, r: Vec2) -> Vec3 {
        self.plane_point_r([r.x, r.y]).vec3()
    }

    /// Raster position of a camera-space direction, `None` behind the camera.
    fn raster_of_local(&self, d: Vec3) -> Option<Vec2> {
        if d.z <= 0.0 {
            return None;
        }
        let x = d.x / d.z / (self.aspect * self.tan_half_y);
        let y = d.y / d.z / self.tan_half_y;
        Some(Vec2::new(
            (x + 1.0) * 0.5 * self.width as f32,
            (1.0 - y) * 0.5 * self.height as f32,
        ))
    }

    /// The inverse of the lens sampling of [`Camera::generate_ray`] and
    /// [`Camera::sample_lens`]: the lens sample of world lens point `p_lens`; `None` for a
    /// pinhole, which reads the numbers but ignores them (any do). Its Jacobian is the lens
    /// area (area per unit square).
    pub fn lens_sample_of(&self, p_lens: Vec3) -> Option<Vec2> {
        if self.is_pinhole() {
            return None;
        }
        let l = self.frame.to_local(p_lens - self.pos) / self.lens_radius;
        Some(crate::sampling::concentric_disk_inverse(Vec2::new(
            l.x, l.y,
        )))
    }

    /// The primary ray through raster point `raster`, lens sample `u_lens`.
    pub fn generate_ray(&self, raster: Vec2, u_lens: Vec2) -> Ray {
        let (o, d) = self.generate_ray_r([raster.x, raster.y], [u_lens.x, u_lens.y]);
        Ray::new(o.vec3(), d.vec3())
    }

    /// A lens point in world space from `u` (uniform over the lens, density 1 / lens area;
    /// the centre for a pinhole).
    pub fn sample_lens(&self, u: Vec2) -> Vec3 {
        self.sample_lens_r([u.x, u.y]).vec3()
    }

    /// The ray from world lens point `p_lens` through raster point `raster` (through its
    /// point on the plane of focus for a thin lens): the inverse of [`Camera::raster_of_ray`].
    pub fn ray_from_lens(&self, p_lens: Vec3, raster: Vec2) -> Ray {
        let dir = self.plane_point(raster);
        let local_dir = if self.is_pinhole() {
            dir.normalize()
        } else {
            let lens = self.frame.to_local(p_lens - self.pos);
            (dir * self.focus_distance - lens).normalize()
        };
        Ray::new(p_lens, self.frame.to_world(local_dir))
    }

    /// Raster position of the ray leaving lens point `p_lens` in world direction `w`.
    pub fn raster_of_ray(&self, p_lens: Vec3, w: Vec3) -> Option<Vec2> {
        let wl = self.frame.to_local(w);
        if wl.z <= 0.0 {
            return None;
        }
        if self.is_pinhole() {
            return self.raster_of_local(wl);
        }
        let lens = self.frame.to_local(p_lens - self.pos);
        let focus = lens + wl * (self.focus_distance / wl.z);
        self.raster_of_local(focus / self.focus_distance)
    }

    /// Importance We of the ray (p_lens, w), zero outside the raster window
    /// `[-margin, W + margin] x [-margin, H + margin]` (the margin is the filter radius).
    pub fn we(&self, p_lens: Vec3, w: Vec3, margin: f32) -> (f32, Option<Vec2>) {
        let cos = w.dot(self.frame.n);
        if cos <= 0.0 {
            return (0.0, None);
        }
        let Some(r) = self.raster_of_ray(p_lens, w) else {
            return (0.0, None);
        };
        if !self.in_window(r, margin) {
            return (0.0, None);
        }
        (self.we_of_cos(cos), Some(r))
    }

    /// Densities of generating the ray (p_lens, w) by uniform raster and lens sampling:
    /// (area density of the lens point, solid-angle density of the direction
    /// = 1 / (A cos^3 theta)).
    pub fn pdf_we(&self, w: Vec3) -> (f32, f32) {
        let cos = w.dot(self.frame.n);
        if cos <= 0.0 {
            return (0.0, 0.0);
        }
        (1.0 / self.lens_area, self.pdf_we_dir_r(V3::from(w)))
    }

    pub fn in_window(&self, r: Vec2, margin: f32) -> bool {
        r.x >= -margin
            && r.y >= -margin
            && r.x <= self.width as f32 + margin
            && r.y <= self.height as f32 + margin
    }

    /// [`Camera::plane_point`] over any [`Real`].
    fn plane_point_r<T: Real>(&self, r: [T; 2]) -> V3<T> {
        let (w, h) = (T::c(self.width as f64), T::c(self.height as f64));
        let (a, t) = (T::c(self.aspect as f64), T::c(self.tan_half_y as f64));
        let (one, two) = (T::c(1.0), T::c(2.0));
        let x = (two * r[0] / w - one) * a * t;
        let y = (one - two * r[1] / h) * t;
        V3::new(x, y, one)
    }

    /// The world lens point of lens sample `u` ([`Camera::sample_lens`]) over any [`Real`].
    pub fn sample_lens_r<T: Real>(&self, u: [T; 2]) -> V3<T> {
        let lens = self.lens_point_r(u);
        V3::from_vec3(self.pos) + self.frame.to_world_r(lens)
    }

    fn lens_point_r<T: Real>(&self, u: [T; 2]) -> V3<T> {
        if self.is_pinhole() {
            return V3::splat(T::c(0.0));
        }
        let [x, y] = crate::sampling::concentric_disk_r(u);
        let r = T::c(self.lens_radius as f64);
        V3::new(x * r, y * r, T::c(0.0))
    }

    /// [`Camera::generate_ray`] over any [`Real`]: (origin, unit direction).
    pub fn generate_ray_r<T: Real>(&self, raster: [T; 2], u_lens: [T; 2]) -> (V3<T>, V3<T>) {
        let dir = self.plane_point_r(raster);
        let lens = self.lens_point_r(u_lens);
        let local = if self.is_pinhole() {
            dir.normalize()
        } else {
            (dir * T::c(self.focus_distance as f64) - lens).normalize()
        };
        (
            V3::from_vec3(self.pos) + self.frame.to_world_r(lens),
            self.frame.to_world_r(local),
        )
    }

    /// [`Camera::we`] over any [`Real`] (the window test on the value).
    pub fn we_r<T: Real>(&self, p_lens: V3<T>, w: V3<T>, margin: f32) -> T {
        let cos = w.dot(V3::from_vec3(self.frame.n));
        let zero = T::c(0.0);
        if cos <= zero {
            return zero;
        }
        let v =
            |x: V3<T>| glam::Vec3::new(x.x.value() as f32, x.y.value() as f32, x.z.value() as f32);
        match self.raster_of_ray(v(p_lens), v(w)) {
            Some(r) if self.in_window(r, margin) => self.we_of_cos(cos),
            _ => zero,
        }
    }

    /// We = 1 / (A_plane A_lens cos^4 theta) inside the window, from cos theta.
    fn we_of_cos<T: Real>(&self, cos: T) -> T {
        let cos2 = cos * cos;
        (T::c((self.plane_area * self.lens_area) as f64) * cos2 * cos2).recip()
    }

    /// The solid-angle density of [`Camera::pdf_we`] over any [`Real`].
    pub fn pdf_we_dir_r<T: Real>(&self, w: V3<T>) -> T {
        let cos = w.dot(V3::from_vec3(self.frame.n));
        if cos <= T::c(0.0) {
            return T::c(0.0);
        }
        (T::c(self.plane_area as f64) * cos * cos * cos).recip()
    }

    /// Choose a lens point to connect reference point `p` to (Veach's t = 1 strategy).
    pub fn sample_wi(&self, p: Vec3, u_lens: Vec2, margin: f32) -> Option<CameraConnection> {
        let p_lens = self.sample_lens(u_lens);
        let to_lens = p_lens - p;
        let dist2 = to_lens.length_squared();
        if dist2 <= 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = to_lens / dist;
        let (we, raster) = self.we(p_lens, -wi, margin);
        let raster = raster?;
        let cos = wi.dot(self.frame.n).abs();
        let pdf = dist2 / (cos * self.lens_area);
        Some(CameraConnection {
            p_lens,
            wi,
            dist,
            raster,
            we,
            pdf,
        })
    }
}
