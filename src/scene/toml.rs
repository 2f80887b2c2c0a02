//! The native scene format: a TOML file naming OBJ/MTL or PLY meshes, with optional point and
//! environment lights (documented in the README).

use super::builder::SceneBuilder;
use super::mesh::{MeshOptions, load_mesh};
use super::source::Source;
use super::{RenderDefaults, Scene, SceneIntegrator};
use crate::bsdf::{ConductorFresnel, Distribution, Microfacet};
use crate::camera::CameraDesc;
use crate::color::Rgb;
use crate::error::{InputError, InputResult};
use crate::filter::FilterKind;
use crate::material::{Material, MaterialKind};
use crate::texture::{Bitmap, Texture};
use glam::{Affine2, Mat4, Quat, Vec2, Vec3};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use toml::Spanned;

/// Largest accepted image side, in pixels.
pub const MAX_RESOLUTION: u32 = 16384;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneToml {
    camera: CameraToml,
    #[serde(default)]
    render: RenderToml,
    #[serde(default)]
    materials: BTreeMap<String, Spanned<MaterialToml>>,
    #[serde(default)]
    shape: Vec<Spanned<ShapeToml>>,
    #[serde(default)]
    light: Vec<Spanned<LightToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraToml {
    eye: [f32; 3],
    look_at: [f32; 3],
    #[serde(default = "default_up")]
    up: [f32; 3],
    fov: Spanned<f32>,
    width: Spanned<i64>,
    height: Spanned<i64>,
    #[serde(default)]
    lens_radius: f32,
    #[serde(default = "one")]
    focus_distance: f32,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn one() -> f32 {
    1.0
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RenderToml {
    /// The mode the scene asks for: "pt", "bdpt", "pssmlt" or "veach".
    integrator: Option<Spanned<String>>,
    max_depth: Option<u32>,
    spp: Option<u32>,
    filter: Option<FilterKind>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialToml {
    #[serde(rename = "type")]
    kind: Spanned<String>,
    reflectance: Option<[f32; 3]>,
    texture: Option<String>,
    #[serde(default)]
    raw: bool,
    emission: Option<[f32; 3]>,
    ior: Option<f32>,
    #[serde(default)]
    emit_both_sides: bool,
    /// `[color0, color1]` of a checkerboard reflectance (instead of `texture`).
    checkerboard: Option<[[f32; 3]; 2]>,
    /// Scale and offset of the texture lookup: uv' = uv * uv_scale + uv_offset.
    uv_scale: Option<[f32; 2]>,
    uv_offset: Option<[f32; 2]>,
    /// Microfacet roughness (`roughconductor`, `roughdielectric`): isotropic `alpha` or
    /// `alpha_u` / `alpha_v`, and the distribution ("beckmann" or "ggx").
    alpha: Option<f32>,
    alpha_u: Option<f32>,
    alpha_v: Option<f32>,
    distribution: Option<String>,
    /// Conductors: complex index eta + i k per channel, or a named `metal`.
    eta: Option<[f32; 3]>,
    k: Option<[f32; 3]>,
    metal: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ShapeToml {
    /// The mesh file: PLY when its name ends in `.ply`, else OBJ (`mesh` is a synonym).
    #[serde(alias = "mesh")]
    obj: Spanned<String>,
    material: Option<Spanned<String>>,
    transform: Option<Spanned<TransformToml>>,
}

/// `[[light]]`: `type = "point"` with `position` and `intensity`, or `type = "environment"`
/// with `radiance`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightToml {
    #[serde(rename = "type")]
    kind: Spanned<String>,
    position: Option<[f32; 3]>,
    intensity: Option<[f32; 3]>,
    radiance: Option<[f32; 3]>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Scale {
    Uniform(f32),
    Axes([f32; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TransformToml {
    scale: Option<Scale>,
    rotate: Option<[f32; 4]>,
    translate: Option<[f32; 3]>,
    matrix: Option<[f32; 16]>,
}

/// 1-based line of byte `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

impl TransformToml {
    /// scale, then rotate (axis, degrees), then translate; or a row-major matrix.
    fn matrix(&self) -> Result<Mat4, String> {
        if let Some(m) = self.matrix {
            if self.scale.is_some() || self.rotate.is_some() || self.translate.is_some() {
                return Err("transform: give either matrix or scale/rotate/translate".into());
            }
            let mat = Mat4::from_cols_array(&m).transpose();
            if !mat.is_finite() || mat.determinant() == 0.0 {
                return Err("transform: matrix is singular or not finite".into());
            }
            return Ok(mat);
        }
        let s = match self.scale {
            None => Vec3::ONE,
            Some(Scale::Uniform(v)) => Vec3::splat(v),
            Some(Scale::Axes(a)) => Vec3::from(a),
        };
        if s.cmpeq(Vec3::ZERO).any() || !s.is_finite() {
            return Err("transform: scale must be finite and non-zero".into());
        }
        let r = match self.rotate {
            None => Quat::IDENTITY,
            Some([x, y, z, deg]) => {
                let axis = Vec3::new(x, y, z);
                if axis.length_squared() == 0.0 {
                    return Err("transform: rotation axis is zero".into());
                }
                Quat::from_axis_angle(axis.normalize(), deg.to_radians())
            }
        };
        let t = Vec3::from(self.translate.unwrap_or([0.0; 3]));
        Ok(Mat4::from_scale_rotation_translation(s, r, t))
    }
}

fn check_rgb(v: [f32; 3], max: Option<f32>) -> bool {
    v.iter()
        .all(|c| c.is_finite() && *c >= 0.0 && max.is_none_or(|m| *c <= m))
}

/// Parse a native scene from `text` (the contents of `path`), reading OBJ, MTL and texture
/// files through `src`.
pub fn parse_scene(text: &str, path: &Path, src: &Source) -> InputResult<Scene> {
    let at = |offset: usize, msg: String| InputError::at_line(path, line_of(text, offset), msg);
    let doc: SceneToml = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(1);
        InputError::at_line(path, line, e.message().trim().replace('\n', " "))
    })?;
    let mut b = SceneBuilder::default();
    b.note_input(path);

    let cam = &doc.camera;
    for (v, name) in [(&cam.width, "width"), (&cam.height, "height")] {
        if !(1..=MAX_RESOLUTION as i64).contains(v.get_ref()) {
            return Err(at(
                v.span().start,
                format!(
                    "camera {name} must be 1..={MAX_RESOLUTION}, got {}",
                    v.get_ref()
                ),
            ));
        }
    }
    let fov = *cam.fov.get_ref();
    if !(fov > 0.0 && fov < 180.0) {
        return Err(at(
            cam.fov.span().start,
            format!("camera fov must be in (0, 180) degrees, got {fov}"),
        ));
    }
    let (eye, look_at, up) = (
        Vec3::from(cam.eye),
        Vec3::from(cam.look_at),
        Vec3::from(cam.up),
    );
    if (look_at - eye).length_squared() == 0.0 || (look_at - eye).cross(up).length_squared() == 0.0
    {
        return Err(InputError::in_file(
            path,
            "camera: eye, look_at and up must span a view",
        ));
    }
    if cam.lens_radius < 0.0 || !(cam.focus_distance > 0.0) {
        return Err(InputError::in_file(
            path,
            "camera: lens_radius must be >= 0 and focus_distance > 0",
        ));
    }
    b.camera = Some(CameraDesc {
        eye,
        look_at,
        up,
        fov_y: fov,
        width: *cam.width.get_ref() as u32,
        height: *cam.height.get_ref() as u32,
        lens_radius: cam.lens_radius,
        focus_distance: cam.focus_distance,
    });
    let d = RenderDefaults::default();
    b.defaults = RenderDefaults {
        max_depth: doc.render.max_depth.unwrap_or(d.max_depth),
        spp: doc.render.spp.unwrap_or(d.spp),
        filter: doc.render.filter.unwrap_or(d.filter),
        max_depth_note: None,
    };
    if let Some(name) = &doc.render.integrator {
        b.integrator = Some(
            SceneIntegrator::from_mode_name(name.get_ref()).ok_or_else(|| {
                let names: Vec<&str> = SceneIntegrator::ALL.iter().map(|i| i.mode_name()).collect();
                at(
                    name.span().start,
                    format!(
                        "render integrator '{}' (expected {})",
                        name.get_ref(),
                        names.join(", ")
                    ),
                )
            })?,
        );
    }

    let mut names: HashMap<String, u32> = HashMap::new();
    for (name, m) in &doc.materials {
        let span = m.span().start;
        let m = m.get_ref();
        let emission = m.emission.unwrap_or([0.0; 3]);
        if !check_rgb(emission, None) {
            return Err(at(
                span,
                format!("material '{name}': emission must be finite and non-negative"),
            ));
        }
        let reflectance = m.reflectance.unwrap_or([0.5; 3]);
        if !check_rgb(reflectance, Some(1.0)) {
            return Err(at(
                span,
                format!("material '{name}': reflectance must lie in [0, 1]"),
            ));
        }
        let reflectance_texture = |b: &mut SceneBuilder, default: [f32; 3]| {
            let to_uv = Affine2::from_scale_angle_translation(
                Vec2::from_array(m.uv_scale.unwrap_or([1.0, 1.0])),
                0.0,
                Vec2::from_array(m.uv_offset.unwrap_or([0.0, 0.0])),
            );
            let t = match (&m.texture, m.checkerboard) {
                (Some(_), Some(_)) => {
                    return Err(at(
                        span,
                        format!("material '{name}': give texture or checkerboard, not both"),
                    ));
                }
                (Some(t), None) => {
                    let p = src.resolve(path, t);
                    let bytes = b.read(src, &p, Some((path, line_of(text, span))))?;
                    Texture::bitmap(b.add_texture(Bitmap::decode(&bytes, m.raw, &p)?))
                }
                (None, Some([c0, c1])) => {
                    if !check_rgb(c0, Some(1.0)) || !check_rgb(c1, Some(1.0)) {
                        return Err(at(
                            span,
                            format!("material '{name}': checkerboard colours must lie in [0, 1]"),
                        ));
                    }
                    Texture::Checkerboard {
                        color0: Rgb::from_array(c0),
                        color1: Rgb::from_array(c1),
                        to_uv: Affine2::IDENTITY,
                    }
                }
                (None, None) => {
                    Texture::Constant(Rgb::from_array(m.reflectance.unwrap_or(default)))
                }
            };
            Ok(t.with_to_uv(to_uv))
        };
        let kind_name = m.kind.get_ref().as_str();
        let roughness = if kind_name.starts_with("rough") {
            let distribution = match m.distribution.as_deref() {
                None | Some("beckmann") => Distribution::Beckmann,
                Some("ggx") => Distribution::Ggx,
                Some(d) => {
                    return Err(at(
                        span,
                        format!("material '{name}': distribution '{d}' (expected beckmann or ggx)"),
                    ));
                }
            };
            let alpha = m.alpha.unwrap_or(0.1);
            let mf = Microfacet {
                distribution,
                alpha_x: m.alpha_u.unwrap_or(alpha),
                alpha_y: m.alpha_v.unwrap_or(alpha),
            };
            if !(mf.alpha_x >= 0.0 && mf.alpha_y >= 0.0 && mf.alpha_x.max(mf.alpha_y).is_finite()) {
                return Err(at(
                    span,
                    format!("material '{name}': alpha must be finite and >= 0"),
                ));
            }
            Some(mf)
        } else {
            None
        };
        let ior = || {
            let ior = m.ior.unwrap_or(1.5);
            if !(ior > 0.0) || !ior.is_finite() || (roughness.is_some() && ior == 1.0) {
                return Err(at(
                    span,
                    format!("material '{name}': ior must be positive (and not 1 when rough)"),
                ));
            }
            Ok(ior)
        };
        let kind = match kind_name {
            "diffuse" => MaterialKind::Diffuse {
                reflectance: reflectance_texture(&mut b, [0.5; 3])?,
            },
            "mirror" => MaterialKind::mirror(Rgb::from_array(m.reflectance.unwrap_or([1.0; 3]))),
            "conductor" | "roughconductor" => {
                let fresnel = match (m.eta, m.k, &m.metal) {
                    (None, None, None) => ConductorFresnel::One,
                    (_, _, Some(metal)) if m.eta.is_none() && m.k.is_none() => {
                        ConductorFresnel::named(metal).ok_or_else(|| {
                            at(
                                span,
                                format!(
                                    "material '{name}': unknown metal '{metal}' (Au, Ag, Cu, Al, Cr, none)"
                                ),
                            )
                        })?
                    }
                    (Some(eta), Some(k), None) if check_rgb(eta, None) && check_rgb(k, None) => {
                        ConductorFresnel::Complex {
                            eta: Rgb::from_array(eta),
                            k: Rgb::from_array(k),
                        }
                    }
                    _ => {
                        return Err(at(
                            span,
                            format!(
                                "material '{name}': give both eta and k (finite, >= 0), or metal, not both"
                            ),
                        ));
                    }
                };
                MaterialKind::Conductor {
                    reflectance: reflectance_texture(&mut b, [1.0; 3])?,
                    fresnel,
                    roughness,
                }
            }
            "dielectric" | "roughdielectric" => MaterialKind::Dielectric {
                ior: ior()?,
                roughness,
            },
            other => {
                return Err(at(
                    m.kind.span().start,
                    format!(
                        "material '{name}': unknown type '{other}' (expected diffuse, mirror, conductor, roughconductor, dielectric or roughdielectric)"
                    ),
                ));
            }
        };
        let id = b.add_material(Material {
            name: name.clone(),
            kind,
            emission: Rgb::from_array(emission),
            emit_both_sides: m.emit_both_sides,
            two_sided: true,
        });
        names.insert(name.clone(), id);
    }

    if doc.shape.is_empty() {
        return Err(InputError::in_file(path, "scene has no [[shape]]"));
    }
    for shape in &doc.shape {
        let s = shape.get_ref();
        let material = match &s.material {
            Some(m) => Some(*names.get(m.get_ref()).ok_or_else(|| {
                at(
                    m.span().start,
                    format!("unknown material '{}'", m.get_ref()),
                )
            })?),
            None => None,
        };
        let xf = match &s.transform {
            Some(t) => t.get_ref().matrix().map_err(|e| at(t.span().start, e))?,
            None => Mat4::IDENTITY,
        };
        let obj_path = src.resolve(path, s.obj.get_ref());
        let line = line_of(text, s.obj.span().start);
        load_mesh(
            src,
            &obj_path,
            (path, line),
            &mut b,
            material,
            &xf,
            MeshOptions::default(),
        )?;
    }
    for light in &doc.light {
        let span = light.span().start;
        let l = light.get_ref();
        let rgb = |v: Option<[f32; 3]>, key: &str| -> InputResult<Rgb> {
            match v {
                Some(v) if check_rgb(v, None) => Ok(Rgb::from_array(v)),
                Some(_) => Err(at(
                    span,
                    format!("light: {key} must be finite and non-negative"),
                )),
                None => Err(at(
                    span,
                    format!("light: '{}' needs {key}", l.kind.get_ref()),
                )),
            }
        };
        match l.kind.get_ref().as_str() {
            "point" => {
                if l.radiance.is_some() {
                    return Err(at(
                        span,
                        "light: a point light has intensity, not radiance".into(),
                    ));
                }
                let p = l
                    .position
                    .filter(|p| p.iter().all(|c| c.is_finite()))
                    .ok_or_else(|| at(span, "light: 'point' needs a finite position".into()))?;
                b.add_point_light(Vec3::from(p), rgb(l.intensity, "intensity")?);
            }
            "environment" => {
                if l.position.is_some() || l.intensity.is_some() {
                    return Err(at(
                        span,
                        "light: an environment has radiance only (no position or intensity)".into(),
                    ));
                }
                b.add_environment(rgb(l.radiance, "radiance")?);
            }
            other => {
                return Err(at(
                    l.kind.span().start,
                    format!("light: unknown type '{other}' (expected point or environment)"),
                ));
            }
        }
    }
    b.build_file(path)
}

/// Load a native scene file from disk.
pub fn load_scene(path: &Path) -> InputResult<Scene> {
    parse_scene(&Source::Disk.read_text(path)?, path, &Source::Disk)
}
