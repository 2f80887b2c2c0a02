//! Loading the scene a command line names (or the built-in Cornell box), with Mitsuba
//! `-D name=value` overrides.

use super::logger::LOCATED;
use crate::error::InputError;
use crate::scene::Scene;
use crate::scene::source::Source;
use crate::scene::toml::{load_scene, parse_scene};
use std::path::Path;

/// The built-in default scene: the Cornell box of `scenes/`.
pub const DEFAULT_SCENE: &[(&str, &[u8])] = &[
    (
        "cornell-box.toml",
        include_bytes!("../../scenes/cornell-box.toml"),
    ),
    (
        "cornell-box.obj",
        include_bytes!("../../scenes/cornell-box.obj"),
    ),
    (
        "cornell-box.mtl",
        include_bytes!("../../scenes/cornell-box.mtl"),
    ),
];

/// A `-D NAME=VALUE` (or `--reference SCENE=REF`) argument, both sides trimmed.
pub fn parse_define(v: &str) -> Result<(String, String), String> {
    let (k, val) = v.split_once('=').ok_or("expected NAME=VALUE")?;
    Ok((k.trim().to_string(), val.trim().to_string()))
}

/// Load the scene named on the command line, or the built-in one.
pub fn load(path: Option<&Path>) -> Result<Scene, InputError> {
    load_with(path, &[])
}

/// [`load`] with Mitsuba `-D name=value` overrides; the loader's warnings go to the log
/// (`log::warn!`, which `mlt render --quiet` silences).
pub fn load_with(path: Option<&Path>, defines: &[(String, String)]) -> Result<Scene, InputError> {
    match path {
        Some(p) => {
            if p.extension().is_some_and(|e| e == "xml") {
                let (scene, warnings) = crate::scene::mitsuba::load_scene(p, defines)?;
                for w in warnings {
                    log::warn!(target: LOCATED, "{w}");
                }
                return Ok(scene);
            }
            load_scene(p)
        }
        None => {
            let text = std::str::from_utf8(DEFAULT_SCENE[0].1).expect("built-in scene is UTF-8");
            parse_scene(
                text,
                Path::new(DEFAULT_SCENE[0].0),
                &Source::Embedded(DEFAULT_SCENE),
            )
        }
    }
}

/// Override `scene`'s resolution: both sides as given, or one side with the other keeping
/// the scene's aspect ratio (rounded, at least 1), as `mlt render` and `mlt bench` both do;
/// the vertical field of view is kept either way. The side so derived must be at most
/// `max` (the given ones are checked before the scene loads): the message says why not.
pub fn fit_size(
    scene: &mut Scene,
    width: Option<u32>,
    height: Option<u32>,
    max: u32,
) -> Result<(), String> {
    let (sw, sh) = (scene.camera.width as f64, scene.camera.height as f64);
    let derive = |given: u32, ratio: f64| ((given as f64 * ratio).round() as u64).max(1);
    let (w, h) = match (width, height) {
        (Some(w), Some(h)) => (w as u64, h as u64),
        (Some(w), None) => (w as u64, derive(w, sh / sw)),
        (None, Some(h)) => (derive(h, sw / sh), h as u64),
        (None, None) => return Ok(()),
    };
    if w > max as u64 || h > max as u64 {
        return Err(format!(
            "{w}x{h} (the scene's aspect ratio kept) is over {max} on a side: give both \
             --width and --height"
        ));
    }
    scene.set_resolution(w as u32, h as u32);
    Ok(())
}
