//! Assembles a [`Scene`] from loaded meshes: canonical scaling, light table, BVH.

use super::source::Source;
use super::{Features, RenderDefaults, Scene, SceneIntegrator, TriangleAttr, bvh::Bvh};
use crate::camera::{Camera, CameraDesc};
use crate::color::Rgb;
use crate::error::{InputError, InputResult};
use crate::light::{AreaLight, ConstantLight, Light, LightSet, PointLight};
use crate::material::Material;
use crate::texture::Bitmap;
use glam::{Mat4, Vec2, Vec3};
use std::path::{Path, PathBuf};

/// Largest internal coordinate lies in [2^11, 2^12): far above obvhs's fixed 1e-4 node
/// cull distance and far below f32 overflow, for any input scale.
const CANONICAL_EXPONENT: i32 = 11;

/// Scene under construction, in world units.
#[derive(Default)]
pub struct SceneBuilder {
    pub positions: Vec<[Vec3; 3]>,
    pub attrs: Vec<TriangleAttr>,
    pub materials: Vec<Material>,
    pub textures: Vec<Bitmap>,
    pub camera: Option<CameraDesc>,
    pub defaults: RenderDefaults,
    /// Point lights: position and intensity (W/sr), world units.
    pub point_lights: Vec<(Vec3, Rgb)>,
    /// Radiance of the constant environment (the sum of all given), if any.
    pub environment: Option<Rgb>,
    /// What [`Scene::integrator`] and [`Scene::integrator_name`] report.
    pub integrator: Option<SceneIntegrator>,
    pub integrator_name: Option<String>,
    /// Every file read so far, in the order read (what [`Scene::inputs`] reports).
    pub inputs: Vec<PathBuf>,
}

impl SceneBuilder {
    /// Read a whole file through `src` and note it in [`SceneBuilder::inputs`]; `referrer`
    /// names the file (and line) that asked for it.
    pub fn read(
        &mut self,
        src: &Source,
        path: &Path,
        referrer: Option<(&Path, usize)>,
    ) -> InputResult<Vec<u8>> {
        self.note_input(path);
        src.read(path, referrer)
    }

    /// Note in [`SceneBuilder::inputs`] a file read otherwise (the scene file, whose text
    /// the parser is given; an MTL file tobj asked for), unless it is there already.
    pub fn note_input(&mut self, path: &Path) {
        if !self.inputs.iter().any(|p| p == path) {
            self.inputs.push(path.to_path_buf());
        }
    }

    pub fn add_material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    pub fn add_texture(&mut self, b: Bitmap) -> u32 {
        self.textures.push(b);
        (self.textures.len() - 1) as u32
    }

    /// Add an isotropic point light at `p` with intensity `intensity` (W/sr), world units.
    pub fn add_point_light(&mut self, p: Vec3, intensity: Rgb) {
        self.point_lights.push((p, intensity));
    }

    /// Add a constant environment of radiance `radiance`; several add up.
    pub fn add_environment(&mut self, radiance: Rgb) {
        self.environment = Some(self.environment.unwrap_or(Rgb::ZERO) + radiance);
    }

    /// Add a triangle mesh transformed by `m`. A transform that mirrors space swaps the
    /// winding so that the front side stays the image of the original front side.
    pub fn add_mesh(
        &mut self,
        m: &Mat4,
        tris: impl IntoIterator<Item = ([Vec3; 3], Option<[Vec3; 3]>, Option<[Vec2; 3]>, u32)>,
    ) {
        let normal_m = m.inverse().transpose();
        let flip = m.determinant() < 0.0;
        for (mut p, mut n, mut uv, mat) in tris {
            for v in p.iter_mut() {
                *v = m.transform_point3(*v);
            }
            if let Some(n) = n.as_mut() {
                for v in n.iter_mut() {
                    *v = normal_m.transform_vector3(*v).normalize_or_zero();
                }
            }
            if flip {
                p.swap(1, 2);
                if let Some(n) = n.as_mut() {
                    n.swap(1, 2);
                }
                if let Some(uv) = uv.as_mut() {
                    uv.swap(1, 2);
                }
            }
            self.positions.push(p);
            self.attrs.push(TriangleAttr {
                normals: n,
                uvs: uv,
                material: mat,
                light: u32::MAX,
            });
        }
    }

    /// Power of two mapping the largest |coordinate| into [2^11, 2^12).
    fn canonical_scale(&self) -> InputResult<f32> {
        let mut m = 0.0f32;
        for p in self.positions.iter().flatten() {
            if !p.is_finite() {
                return Err(InputError::new("scene has a non-finite vertex position"));
            }
            m = m.max(p.abs().max_element());
        }
        if m == 0.0 {
            return Err(InputError::new(
                "scene geometry is empty or all at the origin",
            ));
        }
        let e = m.log2().floor() as i32;
        Ok(2.0f64.powi(CANONICAL_EXPONENT - e) as f32)
    }

    /// An area light for every emissive triangle of positive area (at the internal scale),
    /// its index noted in the triangle's attributes.
    fn area_lights(&mut self) -> Vec<Light> {
        let mut lights = Vec::new();
        for (i, (p, a)) in self.positions.iter().zip(self.attrs.iter_mut()).enumerate() {
            let mat = &self.materials[a.material as usize];
            if !mat.is_emissive() {
                continue;
            }
            let c = (p[1] - p[0]).cross(p[2] - p[0]);
            let area = 0.5 * c.length();
            if !(area > 0.0) || !area.is_finite() {
                continue;
            }
            a.light = lights.len() as u32;
            lights.push(Light::Area(AreaLight {
                tri: i as u32,
                p: *p,
                n: c.normalize(),
                area,
                le: mat.emission,
                two_sided: mat.emit_both_sides,
            }));
        }
        lights
    }

    /// [`SceneBuilder::build`] for a scene read from `path`: errors without a file name it.
    pub fn build_file(self, path: &Path) -> InputResult<Scene> {
        self.build(&path.display().to_string())
            .map_err(|e| match e.file {
                None => InputError {
                    file: Some(path.to_path_buf()),
                    ..e
                },
                Some(_) => e,
            })
    }

    /// Finish the scene; `name` is what [`Scene::name`] reports (the caller adds the file to
    /// errors).
    pub fn build(mut self, name: &str) -> InputResult<Scene> {
        let err = |msg: &str| InputError::new(msg);
        if self.positions.is_empty() {
            return Err(err("scene has no geometry"));
        }
        let desc = self
            .camera
            .clone()
            .ok_or_else(|| err("scene has no camera"))?;
        let scale = self.canonical_scale()?;
        for p in self.positions.iter_mut().flatten() {
            *p *= scale;
        }
        let mut lights = self.area_lights();
        for &(p, intensity) in &self.point_lights {
            // Irradiance I cos / r^2 is unchanged when lengths scale by c and I by c^2.
            let light = PointLight {
                p: p * scale,
                intensity: intensity * (scale * scale),
            };
            if !light.p.is_finite() || !light.intensity.is_finite() {
                return Err(err(
                    "point light position or intensity is not finite at the internal scale",
                ));
            }
            if !light.intensity.is_black() {
                lights.push(Light::Point(light));
            }
        }
        if let Some(radiance) = self.environment.filter(|l| !l.is_black()) {
            let (center, radius) = bounding_sphere(&self.positions);
            lights.push(Light::Constant(ConstantLight {
                radiance,
                center,
                radius,
            }));
        }
        let lights = LightSet::new(lights).ok_or_else(|| {
            err("scene has no light (no emitting material, point light or environment)")
        })?;
        let features = Features {
            textures: self.materials.iter().any(|m| m.kind.is_textured()),
            specular: self.materials.iter().any(|m| m.is_delta() == Some(true)),
            glossy: self.materials.iter().any(|m| m.is_delta() == Some(false)),
            thin_lens: desc.lens_radius > 0.0,
            shading_normals: self.attrs.iter().any(|a| a.normals.is_some()),
        };
        let camera = Camera::new(&desc, scale);
        let bvh = Bvh::build(&self.positions, &self.attrs);
        Ok(Scene {
            positions: self.positions,
            attrs: self.attrs,
            materials: self.materials,
            textures: self.textures,
            lights,
            camera,
            camera_desc: desc,
            bvh,
            defaults: self.defaults,
            features,
            scale,
            name: name.to_string(),
            integrator: self.integrator,
            integrator_name: self.integrator_name,
            inputs: self.inputs,
        })
    }
}

/// The sphere around the bounding box of `positions` (pbrt's `Bounds3::BoundingSphere`),
/// its radius padded by 1e-4 so that rounding never leaves a vertex outside (and at least 1,
/// for degenerate geometry; canonical coordinates are in the thousands).
fn bounding_sphere(positions: &[[Vec3; 3]]) -> (Vec3, f32) {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in positions.iter().flatten() {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let center = 0.5 * (lo + hi);
    (center, (0.5 * (hi - lo).length() * (1.0 + 1e-4)).max(1.0))
}
