//! Mitsuba 3 XML scenes (and 0.6 where it differs only in names): a first subset.
//!
//! Supported: `<default>` with `$name` substitution (and `-D name=value` overrides), `<ref>`,
//! `<integrator>` (its type as [`SceneIntegrator`], its `max_depth`),
//! `twosided`, sensors `perspective` / `thinlens` (`fov`, `fov_axis`, `to_world` as
//! `matrix` / `lookat` / `translate` / `rotate` / `scale`, film `width`/`height`, `rfilter`
//! box / tent / gaussian), shapes `obj`, `ply`, `rectangle`, `cube`, `sphere`, `disk` (`to_world`,
//! `flip_normals`, `face_normals`, `flip_tex_coords`), BSDFs `diffuse` (rgb reflectance),
//! `dielectric` (`int_ior` / `ext_ior`), `conductor` (as a mirror of its
//! `specular_reflectance`), `area` emitters on shapes, and top-level `point` and `constant`
//! emitters. Anything else is a warning naming the element
//! and what was substituted. Errors name the file and line.

mod bsdf;
mod context;
mod shapes;
mod texture;

use crate::camera::CameraDesc;
use crate::color::Rgb;
use crate::error::{InputError, InputResult};
use crate::filter::FilterKind;
use crate::material::Material;
use crate::scene::builder::SceneBuilder;
use crate::scene::mesh::{MeshOptions, flip_winding};
use crate::scene::obj::load_obj;
use crate::scene::ply::load_ply;
use crate::scene::source::Source;
use crate::scene::{RenderDefaults, Scene, SceneIntegrator, UNLIMITED_DEPTH};
use glam::Vec3;
use roxmltree::Document;
use std::collections::HashMap;
use std::path::Path;

use context::Ctx;
use shapes::builtin;
use texture::TextureSink;

/// Parse a Mitsuba XML scene; `overrides` are `-D name=value` pairs. Returns the scene and
/// the warnings (one line each, naming file and line).
pub fn parse_scene(
    text: &str,
    path: &Path,
    src: &Source,
    overrides: &[(String, String)],
) -> InputResult<(Scene, Vec<String>)> {
    let doc = Document::parse(text).map_err(|e| {
        let p = e.pos();
        InputError::at_line(path, p.row as usize, format!("malformed XML: {e}"))
    })?;
    let root = doc.root_element();
    if !root.has_tag_name("scene") {
        return Err(InputError::at_line(
            path,
            1,
            "the root element must be <scene>",
        ));
    }
    let mut cx = Ctx {
        path,
        doc: &doc,
        defaults: HashMap::new(),
        ids: HashMap::new(),
        warnings: Vec::new(),
    };
    for n in root.descendants().filter(|n| n.is_element()) {
        if let (true, Some(k), Some(v)) = (
            n.has_tag_name("default"),
            n.attribute("name"),
            n.attribute("value"),
        ) {
            cx.defaults.insert(k.to_string(), v.to_string());
        }
        // `<ref id=...>` names its target; only definitions go in the table.
        if let (Some(id), false) = (n.attribute("id"), n.has_tag_name("ref")) {
            cx.ids.insert(id.to_string(), n);
        }
    }
    for (k, v) in overrides {
        cx.defaults.insert(k.clone(), v.clone());
    }
    let mut b = SceneBuilder::default();
    b.note_input(path);
    let mut defaults = RenderDefaults::default();
    let mut bitmaps = HashMap::new();
    let mut integrator = false;
    for n in root.children().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "default" | "bsdf" | "texture" => {}
            "integrator" => {
                integrator = true;
                let kind = cx.attr(n, "type").unwrap_or_default();
                b.integrator = SceneIntegrator::from_mitsuba(&kind);
                b.integrator_name = Some(kind);
                let edges = cx.int(n, "max_depth", -1)?;
                defaults.max_depth = mitsuba_depth(edges);
                defaults.max_depth_note = Some(depth_note(edges, "the integrator's max_depth"));
            }
            "sensor" => {
                let kind = cx.attr(n, "type").unwrap_or_default();
                if kind != "perspective" && kind != "thinlens" {
                    return Err(cx.err(
                        n,
                        format!("sensor '{kind}' is not supported (perspective, thinlens)"),
                    ));
                }
                let m = cx.to_world(n)?;
                let film = n.children().find(|c| c.has_tag_name("film"));
                let (w, h) = match film {
                    Some(f) => (cx.int(f, "width", 768)?, cx.int(f, "height", 576)?),
                    None => (768, 576),
                };
                if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
                    return Err(cx.err(
                        film.unwrap_or(n),
                        format!("film size {w}x{h} must be 1..=16384 on a side"),
                    ));
                }
                if let Some(rf) =
                    film.and_then(|f| f.children().find(|c| c.has_tag_name("rfilter")))
                {
                    defaults.filter = match cx.attr(rf, "type").as_deref() {
                        Some("box") => FilterKind::Box,
                        Some("tent") => FilterKind::Tent,
                        Some("gaussian") => FilterKind::Gaussian,
                        other => {
                            cx.warn(
                                rf,
                                format!("rfilter {other:?} not supported: using gaussian"),
                            );
                            FilterKind::Gaussian
                        }
                    };
                }
                if let Some(smp) = n.children().find(|c| c.has_tag_name("sampler")) {
                    let spp = cx.int(smp, "sample_count", 4)?;
                    if !(1..=1 << 24).contains(&spp) {
                        return Err(cx.err(smp, format!("sample_count {spp} must be positive")));
                    }
                    defaults.spp = spp as u32;
                }
                let fov = cx.float(n, "fov", 45.0)?;
                let axis = cx
                    .prop(n, "fov_axis")
                    .and_then(|p| cx.attr(p, "value"))
                    .unwrap_or_else(|| "x".into());
                let aspect = w as f32 / h as f32;
                let half = (fov.to_radians() * 0.5).tan();
                let tan_y = match axis.as_str() {
                    "x" => half / aspect,
                    "y" => half,
                    "larger" => {
                        if w >= h {
                            half / aspect
                        } else {
                            half
                        }
                    }
                    "smaller" => {
                        if w >= h {
                            half
                        } else {
                            half / aspect
                        }
                    }
                    other => return Err(cx.err(n, format!("fov_axis '{other}' not supported"))),
                };
                let eye = m.transform_point3(Vec3::ZERO);
                let look_at = m.transform_point3(Vec3::Z);
                let up = m.transform_vector3(Vec3::Y);
                let (lens_radius, focus_distance) = if kind == "thinlens" {
                    (
                        cx.float(n, "aperture_radius", 0.0)?,
                        cx.float(n, "focus_distance", 1.0)?,
                    )
                } else {
                    (0.0, 1.0)
                };
                b.camera = Some(CameraDesc {
                    eye,
                    look_at,
                    up,
                    fov_y: 2.0 * tan_y.atan().to_degrees(),
                    width: w as u32,
                    height: h as u32,
                    lens_radius,
                    focus_distance,
                });
            }
            "shape" => {
                let kind = cx.attr(n, "type").unwrap_or_default();
                let bsdf_node = n
                    .children()
                    .find(|c| c.has_tag_name("bsdf") || c.has_tag_name("ref"));
                let mut mat = match bsdf_node {
                    Some(bn) => {
                        let mut sink = TextureSink {
                            builder: &mut b,
                            src,
                            cache: &mut bitmaps,
                        };
                        cx.bsdf(bn, false, &mut sink)?
                    }
                    None => {
                        let mut m = Material::diffuse("default", Rgb::splat(0.5));
                        m.two_sided = false;
                        m
                    }
                };
                if let Some(e) = n.children().find(|c| c.has_tag_name("emitter")) {
                    match cx.attr(e, "type").as_deref() {
                        Some("area") => mat.emission = cx.rgb(e, "radiance", Rgb::ONE)?,
                        other => cx.warn(
                            e,
                            format!("emitter {other:?} on a shape is not supported: ignored"),
                        ),
                    }
                }
                let mid = b.add_material(mat);
                let m = cx.to_world(n)?;
                let flip = cx.boolean(n, "flip_normals", false);
                match kind.as_str() {
                    "obj" | "ply" => {
                        let file = cx
                            .prop(n, "filename")
                            .and_then(|p| cx.attr(p, "value"))
                            .ok_or_else(|| cx.err(n, format!("{kind} shape needs a filename")))?;
                        let opts = MeshOptions {
                            face_normals: cx.boolean(n, "face_normals", false),
                            // flip_tex_coords is the OBJ plugin's alone (Mitsuba addresses
                            // bitmaps v down, as PLY exporters write them).
                            flip_v: kind == "obj" && cx.boolean(n, "flip_tex_coords", true),
                            flip_winding: flip,
                        };
                        let p = src.resolve(path, &file);
                        let referrer = (path, cx.line(n));
                        if kind == "obj" {
                            load_obj(src, &p, referrer, &mut b, Some(mid), &m, opts)?;
                        } else {
                            load_ply(src, &p, referrer, &mut b, Some(mid), &m, opts)?;
                        }
                    }
                    "rectangle" | "cube" | "disk" | "sphere" => {
                        let (center, radius) = if kind == "sphere" {
                            let c = match cx.prop(n, "center") {
                                Some(p) => cx.point(p)?,
                                None => Vec3::ZERO,
                            };
                            (c, cx.float(n, "radius", 1.0)?)
                        } else {
                            (Vec3::ZERO, 1.0)
                        };
                        let mut tris = builtin(&kind, mid, center, radius);
                        if flip {
                            tris.iter_mut().for_each(flip_winding);
                        }
                        if kind != "sphere" {
                            // Flat shapes shade with their geometric normal.
                            for t in &mut tris {
                                t.1 = None;
                            }
                        }
                        b.add_mesh(&m, tris);
                    }
                    other => cx.warn(n, format!("shape '{other}' is not supported: skipped")),
                }
            }
            "emitter" => emitter(&mut cx, n, &mut b)?,
            other => cx.warn(n, format!("<{other}> is not supported: ignored")),
        }
    }
    if !integrator {
        defaults.max_depth = mitsuba_depth(-1);
        defaults.max_depth_note = Some(depth_note(-1, "Mitsuba's default max_depth"));
    }
    b.defaults = defaults;
    let scene = b.build_file(path)?;
    Ok((scene, cx.warnings))
}

/// A top-level `<emitter>`: `point` (`intensity`; `position`, or `to_world` placing the
/// origin) or `constant` (`radiance`); others are a warning.
fn emitter<'a>(
    cx: &mut Ctx<'a>,
    n: roxmltree::Node<'a, 'a>,
    b: &mut SceneBuilder,
) -> InputResult<()> {
    let nonnegative = |cx: &Ctx, v: Rgb, what: &str| {
        if v.to_array().iter().all(|c| c.is_finite() && *c >= 0.0) {
            Ok(v)
        } else {
            Err(cx.err(n, format!("{what} must be finite and non-negative")))
        }
    };
    match cx.attr(n, "type").as_deref() {
        Some("point") => {
            let has_xf = n.children().any(|c| c.has_tag_name("transform"));
            let p = match cx.prop(n, "position") {
                Some(_) if has_xf => {
                    return Err(cx.err(n, "point emitter: give position or to_world, not both"));
                }
                Some(p) => cx.point(p)?,
                None => cx.to_world(n)?.transform_point3(Vec3::ZERO),
            };
            if !p.is_finite() {
                return Err(cx.err(n, "point emitter: position is not finite"));
            }
            let i = cx.rgb(n, "intensity", Rgb::ONE)?;
            b.add_point_light(p, nonnegative(cx, i, "point emitter intensity")?);
        }
        Some("constant") => {
            let l = cx.rgb(n, "radiance", Rgb::ONE)?;
            b.add_environment(nonnegative(cx, l, "constant emitter radiance")?);
        }
        other => cx.warn(n, format!("emitter {other:?} is not supported: ignored")),
    }
    Ok(())
}

/// Mitsuba's `max_depth` counts path edges (-1: unlimited); ours counts bounces = edges - 1,
/// capped at [`UNLIMITED_DEPTH`].
fn mitsuba_depth(edges: i64) -> u32 {
    if edges < 0 {
        UNLIMITED_DEPTH
    } else {
        (edges - 1).clamp(0, i64::from(UNLIMITED_DEPTH)) as u32
    }
}

fn depth_note(edges: i64, what: &str) -> String {
    let b = mitsuba_depth(edges);
    if edges < 0 {
        format!("{what} {edges} (unlimited path edges) -> {b} bounces (our cap)")
    } else {
        format!("{what} {edges} path edges -> {b} bounces")
    }
}

/// Load a Mitsuba XML scene from disk.
pub fn load_scene(
    path: &Path,
    overrides: &[(String, String)],
) -> InputResult<(Scene, Vec<String>)> {
    parse_scene(
        &Source::Disk.read_text(path)?,
        path,
        &Source::Disk,
        overrides,
    )
}
