//! The Mitsuba XML importer (first subset): the shared Cornell box loads to exactly the
//! native replica's scene and matches the reference; defaults, overrides and errors.

mod common;

use common::*;
use mlt::filter::FilterKind;
use mlt::render::Mode;
use mlt::scene::SceneIntegrator;
use mlt::scene::mitsuba::{load_scene as load_xml, parse_scene};
use mlt::scene::source::Source;
use mlt::scene::toml::load_scene;
use std::path::Path;

/// The XML Cornell box and its hand-written native replica render bit-identically: camera
/// handedness, fov axis, to_world matrices, rectangle and cube, twosided diffuse, the area
/// emitter and the tent rfilter all come through the importer as in the replica (which
/// `tests/reference.rs` checks against the converged reference).
#[test]
fn shared_cornell_xml_equals_the_native_replica() {
    let xml = classic_scenes().join("cornell-box/scene.xml");
    let (mut a, warnings) = load_xml(&xml, &[]).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let mut b =
        load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/shared-cornell.toml"))
            .unwrap();
    assert_eq!(a.defaults.filter, FilterKind::Tent);
    assert_eq!((a.camera.width, a.camera.height), (1024, 1024));
    a.set_resolution(32, 32);
    b.set_resolution(32, 32);
    let s = settings(Mode::Pt, 8, 16, FilterKind::Tent, 3);
    let (ia, ib) = (render(&a, &s).pixels, render(&b, &s).pixels);
    assert!(ia == ib, "XML import differs from the replica");
}

/// `$name` defaults apply and `-D` overrides them.
#[test]
fn defaults_and_overrides() {
    let xml = classic_scenes().join("cornell-box/scene.xml");
    let defs = [
        ("resx".to_string(), "40".to_string()),
        ("resy".to_string(), "20".to_string()),
    ];
    let (s, _) = load_xml(&xml, &defs).unwrap();
    assert_eq!((s.camera.width, s.camera.height), (40, 20));
}

fn xml_err(text: &str) -> String {
    let p = scenes_dir().join("bad.xml");
    match parse_scene(text, &p, &Source::Disk, &[]) {
        Ok(_) => panic!("expected an error for {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_xml_names_file_and_line() {
    let e = xml_err("<scene version=\"3.0.0\">\n  <shape type=\"cube\">\n</scene>\n");
    assert!(
        e.contains("bad.xml:3:") && e.contains("malformed XML"),
        "{e}"
    );
    let e = xml_err("<scene>\n<shape type=\"cube\">\n  <ref id=\"nope\"/>\n</shape>\n</scene>\n");
    assert!(e.contains("bad.xml:3: unknown id 'nope'"), "{e}");
    let e = xml_err(
        "<scene>\n<sensor type=\"perspective\">\n<float name=\"fov\" value=\"abc\"/>\n</sensor>\n</scene>\n",
    );
    assert!(
        e.contains("bad.xml:3:") && e.contains("not a number"),
        "{e}"
    );
    let e = xml_err("<scene>\n<sensor type=\"orthographic\"/>\n</scene>\n");
    assert!(
        e.contains("bad.xml:2: sensor 'orthographic' is not supported"),
        "{e}"
    );
    let e = xml_err("<root/>");
    assert!(e.contains("root element must be <scene>"), "{e}");
}

/// Every shared scene loads completely: everything it uses is supported, so the importer
/// has nothing to warn about (unsupported elements would be warnings naming the line).
#[test]
fn every_shared_scene_loads_without_warnings() {
    for name in ["cornell-box", "veach-ajar", "veach-bidir", "veach-mis"] {
        let (scene, warnings) =
            load_xml(&classic_scenes().join(name).join("scene.xml"), &[]).unwrap();
        assert!(
            scene.triangle_count() > 0 && !scene.lights.is_empty(),
            "{name}"
        );
        assert!(warnings.is_empty(), "{name}: {warnings:#?}");
    }
}

/// A Mitsuba BSDF without `twosided` is black from behind: the camera sees the back of a
/// diffuse rectangle lit from behind (from the camera's side) by a small emitter whose front
/// faces it; one-sided, the image is black; inside `twosided`, it is lit.
#[test]
fn one_sided_bsdf_is_black_from_behind() {
    let scene_text = |bsdf: &str| {
        format!(
            r#"<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 0, -3" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><scale value="5"/></transform>
    {bsdf}
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale value="0.3"/><translate z="-1"/></transform>
    <emitter type="area"><rgb name="radiance" value="10"/></emitter>
  </shape>
</scene>"#
        )
    };
    let diffuse = r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf>"#;
    let mean = |text: String| {
        let (scene, _) = parse_scene(
            &text,
            &scenes_dir().join("onesided.xml"),
            &Source::Disk,
            &[],
        )
        .unwrap();
        let out = render(&scene, &settings(Mode::Pt, 16, 3, FilterKind::Box, 1));
        out.pixels.iter().map(|p| p.luminance() as f64).sum::<f64>() / out.pixels.len() as f64
    };
    assert_eq!(
        mean(scene_text(diffuse)),
        0.0,
        "the back of a one-sided BSDF reflected light"
    );
    let two = mean(scene_text(&format!(
        r#"<bsdf type="twosided">{diffuse}</bsdf>"#
    )));
    assert!(two > 0.01, "twosided: {two}");
}

/// A small lit scene with `integrator` (an `<integrator>` element, or nothing) at its top.
fn integrator_scene(integrator: &str) -> mlt::scene::Scene {
    let text = format!(
        r#"<scene version="3.0.0">
  {integrator}
  <sensor type="perspective">
    <transform name="to_world"><lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
  </sensor>
  <shape type="rectangle">
    <emitter type="area"><rgb name="radiance" value="1"/></emitter>
  </shape>
</scene>"#
    );
    let (scene, warnings) =
        parse_scene(&text, &scenes_dir().join("i.xml"), &Source::Disk, &[]).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    scene
}

/// Mitsuba's integrator types map to our modes by what they compute; another type requests
/// none, without a warning, and the scene still says what it named; the depth is read as
/// before whichever it is.
#[test]
fn the_scene_requests_its_integrator() {
    for (kind, mode) in [
        ("path", Some("pt")),
        ("volpath", Some("pt")),
        ("volpath_simple", Some("pt")),
        ("bdpt", Some("bdpt")),
        ("pssmlt", Some("pssmlt")),
        ("mlt", Some("veach")),
        ("direct", None),
        ("path_guiding_integrator", None),
    ] {
        let s = integrator_scene(&format!(
            r#"<integrator type="{kind}"><integer name="max_depth" value="5"/></integrator>"#
        ));
        assert_eq!(s.integrator.map(SceneIntegrator::mode_name), mode, "{kind}");
        assert_eq!(s.integrator_name.as_deref(), Some(kind));
        assert_eq!(s.defaults.max_depth, 4, "{kind}");
        let info = mlt::info::summary(&s);
        let expect = match mode {
            Some(m) => format!("integrator   {m} (the scene's {kind})\n"),
            None => format!("integrator   none (the scene's {kind} is not one of ours)\n"),
        };
        assert!(info.contains(&expect), "{info}");
    }
    let s = integrator_scene("");
    assert_eq!((s.integrator, s.integrator_name), (None, None));
    // The classic scenes name their authors' integrator through a default, which -D changes.
    let xml = classic_scenes().join("cornell-box/scene.xml");
    let (s, _) = load_xml(&xml, &[]).unwrap();
    assert_eq!(s.integrator, None);
    assert_eq!(
        s.integrator_name.as_deref(),
        Some("path_guiding_integrator")
    );
    let d = [("integrator".to_string(), "bdpt".to_string())];
    let (s, _) = load_xml(&xml, &d).unwrap();
    assert_eq!(s.integrator, Some(SceneIntegrator::Bdpt));
}

/// A native scene names its integrator by our mode name in `[render]`; another name is an
/// error naming the file and line.
#[test]
fn a_native_scene_requests_its_integrator() {
    let text = |name: &str| {
        POINT_LIGHT_PLANE.replace(
            "[materials.grey]",
            &format!("[render]\nintegrator = \"{name}\"\n\n[materials.grey]"),
        )
    };
    for i in SceneIntegrator::ALL {
        let s = scene_from_text("i.toml", &text(i.mode_name()));
        assert_eq!(s.integrator, Some(i));
        assert_eq!(s.integrator_name, None);
        let info = mlt::info::summary(&s);
        assert!(
            info.contains(&format!("integrator   {} (the scene's)\n", i.mode_name())),
            "{info}"
        );
    }
    assert_eq!(
        scene_from_text("i.toml", POINT_LIGHT_PLANE).integrator,
        None
    );
    let p = scenes_dir().join("i.toml");
    let e = mlt::scene::toml::parse_scene(&text("path"), &p, &Source::Disk)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("i.toml:11: render integrator 'path' (expected pt, bdpt, pssmlt, mmlt, veach)"),
        "{e}"
    );
}

/// Mitsuba's unlimited depth imports as the scene module's cap, which the settings' cap is
/// defined as.
#[test]
fn unlimited_depth_is_the_settings_cap() {
    assert_eq!(mlt::scene::UNLIMITED_DEPTH, mlt::render::MAX_DEPTH);
    let s = integrator_scene(
        r#"<integrator type="path"><integer name="max_depth" value="-1"/></integrator>"#,
    );
    assert_eq!(s.defaults.max_depth, mlt::scene::UNLIMITED_DEPTH);
    let s = integrator_scene(
        r#"<integrator type="path"><integer name="max_depth" value="1000"/></integrator>"#,
    );
    assert_eq!(s.defaults.max_depth, mlt::scene::UNLIMITED_DEPTH);
}
