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
mod sensor;
mod shapes;
mod texture;

use crate::color::Rgb;
use crate::error::{InputError, InputResult};
use crate::scene::builder::SceneBuilder;
use crate::scene::source::Source;
use crate::scene::{RenderDefaults, Scene, SceneIntegrator, UNLIMITED_DEPTH};
use glam::Vec3;
use roxmltree::Document;
use std::collections::HashMap;
use std::path::Path;

use context::Ctx;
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
    let mut cx = context(path, &doc, overrides);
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
                cx.integrator(n, &mut b, &mut defaults)?;
            }
            "sensor" => b.camera = Some(cx.sensor(n, &mut defaults)?),
            "shape" => {
                let mut sink = TextureSink {
                    builder: &mut b,
                    src,
                    cache: &mut bitmaps,
                };
                cx.shape(n, &mut sink)?;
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

/// The parser state, with the `<default>` values (then the `-D` overrides) and every
/// element with an `id`, for `$name` and `<ref>`.
fn context<'a>(path: &'a Path, doc: &'a Document<'a>, overrides: &[(String, String)]) -> Ctx<'a> {
    let mut cx = Ctx {
        path,
        doc,
        defaults: HashMap::new(),
        ids: HashMap::new(),
        warnings: Vec::new(),
    };
    for n in doc.root_element().descendants().filter(|n| n.is_element()) {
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
    cx
}

impl<'a> Ctx<'a> {
    /// `<integrator>` `n`: the mode it requests and its `max_depth`.
    fn integrator(
        &self,
        n: roxmltree::Node<'a, 'a>,
        b: &mut SceneBuilder,
        defaults: &mut RenderDefaults,
    ) -> InputResult<()> {
        let kind = self.attr(n, "type").unwrap_or_default();
        b.integrator = SceneIntegrator::from_mitsuba(&kind);
        b.integrator_name = Some(kind);
        let edges = self.int(n, "max_depth", -1)?;
        defaults.max_depth = mitsuba_depth(edges);
        defaults.max_depth_note = Some(depth_note(edges, "the integrator's max_depth"));
        Ok(())
    }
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
