//! The native scene format: a TOML file naming OBJ/MTL or PLY meshes, with optional point and
//! environment lights (documented in the README).

mod material;

use crate::camera::CameraDesc;
use crate::color::Rgb;
use crate::error::{InputError, InputResult};
use crate::filter::FilterKind;
use crate::scene::builder::SceneBuilder;
use crate::scene::mesh::{MeshOptions, load_mesh};
use crate::scene::source::Source;
use crate::scene::{RenderDefaults, Scene, SceneIntegrator};
use glam::{Mat4, Quat, Vec3};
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
    materials: BTreeMap<String, Spanned<material::MaterialToml>>,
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

/// The scene file's text and path, for errors at the line of a span.
struct Spans<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Spans<'_> {
    fn line(&self, offset: usize) -> usize {
        line_of(self.text, offset)
    }
    fn at(&self, offset: usize, msg: impl Into<String>) -> InputError {
        InputError::at_line(self.path, self.line(offset), msg)
    }
}

/// Parse a native scene from `text` (the contents of `path`), reading OBJ, PLY, MTL and
/// texture files through `src`.
pub fn parse_scene(text: &str, path: &Path, src: &Source) -> InputResult<Scene> {
    let doc: SceneToml = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(1);
        InputError::at_line(path, line, e.message().trim().replace('\n', " "))
    })?;
    let cx = Spans { text, path };
    let mut b = SceneBuilder::default();
    b.note_input(path);
    b.camera = Some(camera(&cx, &doc.camera)?);
    b.defaults = render_defaults(&doc.render);
    b.integrator = integrator(&cx, &doc.render)?;
    let mut names: HashMap<String, u32> = HashMap::new();
    for (name, m) in &doc.materials {
        let mat = material::material(&cx, src, name, m, &mut b)?;
        names.insert(name.clone(), b.add_material(mat));
    }
    shapes(&cx, src, &doc.shape, &names, &mut b)?;
    lights(&cx, &doc.light, &mut b)?;
    b.build_file(path)
}

/// `[camera]`, checked.
fn camera(cx: &Spans, cam: &CameraToml) -> InputResult<CameraDesc> {
    for (v, name) in [(&cam.width, "width"), (&cam.height, "height")] {
        if !(1..=MAX_RESOLUTION as i64).contains(v.get_ref()) {
            return Err(cx.at(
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
        return Err(cx.at(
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
            cx.path,
            "camera: eye, look_at and up must span a view",
        ));
    }
    if cam.lens_radius < 0.0 || !(cam.focus_distance > 0.0) {
        return Err(InputError::in_file(
            cx.path,
            "camera: lens_radius must be >= 0 and focus_distance > 0",
        ));
    }
    Ok(CameraDesc {
        eye,
        look_at,
        up,
        fov_y: fov,
        width: *cam.width.get_ref() as u32,
        height: *cam.height.get_ref() as u32,
        lens_radius: cam.lens_radius,
        focus_distance: cam.focus_distance,
    })
}

/// `[render]`'s settings, ours where it gives none.
fn render_defaults(r: &RenderToml) -> RenderDefaults {
    let d = RenderDefaults::default();
    RenderDefaults {
        max_depth: r.max_depth.unwrap_or(d.max_depth),
        spp: r.spp.unwrap_or(d.spp),
        filter: r.filter.unwrap_or(d.filter),
        max_depth_note: None,
    }
}

/// `[render]`'s `integrator`, one of our mode names.
fn integrator(cx: &Spans, r: &RenderToml) -> InputResult<Option<SceneIntegrator>> {
    let Some(name) = &r.integrator else {
        return Ok(None);
    };
    match SceneIntegrator::from_mode_name(name.get_ref()) {
        Some(i) => Ok(Some(i)),
        None => {
            let names: Vec<&str> = SceneIntegrator::ALL.iter().map(|i| i.mode_name()).collect();
            Err(cx.at(
                name.span().start,
                format!(
                    "render integrator '{}' (expected {})",
                    name.get_ref(),
                    names.join(", ")
                ),
            ))
        }
    }
}

/// Every `[[shape]]`'s mesh, with its material (by name) and transform.
fn shapes(
    cx: &Spans,
    src: &Source,
    shapes: &[Spanned<ShapeToml>],
    names: &HashMap<String, u32>,
    b: &mut SceneBuilder,
) -> InputResult<()> {
    if shapes.is_empty() {
        return Err(InputError::in_file(cx.path, "scene has no [[shape]]"));
    }
    for shape in shapes {
        let s = shape.get_ref();
        let material = match &s.material {
            Some(m) => Some(*names.get(m.get_ref()).ok_or_else(|| {
                cx.at(
                    m.span().start,
                    format!("unknown material '{}'", m.get_ref()),
                )
            })?),
            None => None,
        };
        let xf = match &s.transform {
            Some(t) => t.get_ref().matrix().map_err(|e| cx.at(t.span().start, e))?,
            None => Mat4::IDENTITY,
        };
        let mesh_path = src.resolve(cx.path, s.obj.get_ref());
        let line = cx.line(s.obj.span().start);
        load_mesh(
            src,
            &mesh_path,
            (cx.path, line),
            b,
            material,
            &xf,
            MeshOptions::default(),
        )?;
    }
    Ok(())
}

/// Every `[[light]]`: point lights and constant environments.
fn lights(cx: &Spans, lights: &[Spanned<LightToml>], b: &mut SceneBuilder) -> InputResult<()> {
    for light in lights {
        let span = light.span().start;
        let l = light.get_ref();
        let rgb = |v: Option<[f32; 3]>, key: &str| -> InputResult<Rgb> {
            match v {
                Some(v) if check_rgb(v, None) => Ok(Rgb::from_array(v)),
                Some(_) => Err(cx.at(
                    span,
                    format!("light: {key} must be finite and non-negative"),
                )),
                None => Err(cx.at(span, format!("light: '{}' needs {key}", l.kind.get_ref()))),
            }
        };
        match l.kind.get_ref().as_str() {
            "point" => {
                if l.radiance.is_some() {
                    return Err(cx.at(span, "light: a point light has intensity, not radiance"));
                }
                let p = l
                    .position
                    .filter(|p| p.iter().all(|c| c.is_finite()))
                    .ok_or_else(|| cx.at(span, "light: 'point' needs a finite position"))?;
                b.add_point_light(Vec3::from(p), rgb(l.intensity, "intensity")?);
            }
            "environment" => {
                if l.position.is_some() || l.intensity.is_some() {
                    return Err(cx.at(
                        span,
                        "light: an environment has radiance only (no position or intensity)",
                    ));
                }
                b.add_environment(rgb(l.radiance, "radiance")?);
            }
            other => {
                return Err(cx.at(
                    l.kind.span().start,
                    format!("light: unknown type '{other}' (expected point or environment)"),
                ));
            }
        }
    }
    Ok(())
}

/// Load a native scene file from disk.
pub fn load_scene(path: &Path) -> InputResult<Scene> {
    parse_scene(&Source::Disk.read_text(path)?, path, &Source::Disk)
}
