//! `Scene::inputs`: every file a scene's loader read, once each, in the order read: the
//! scene file, meshes (OBJ and PLY), MTL files and textures; names for the built-in scene.

mod common;

use common::*;
use mlt::scene::source::Source;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn texture(name: &str) -> PathBuf {
    classic_scenes().join("veach-ajar/textures").join(name)
}

/// A native scene reading a texture twice (listed once), an OBJ with its MTL and the MTL's
/// texture, and a PLY, in that order.
#[test]
fn a_native_scene_lists_what_it_read_in_order() {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("inputs-native");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let (lake, wood) = (
        texture("landscape-with-a-lake.jpg"),
        texture("cherry-wood-texture.jpg"),
    );
    std::fs::write(
        d.join("m.mtl"),
        format!("newmtl wood\nmap_Kd {}\n", wood.display()),
    )
    .unwrap();
    std::fs::write(
        d.join("m.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl wood\nf 1/1 2/2 3/3\n",
    )
    .unwrap();
    std::fs::write(
        d.join("lamp.ply"),
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 1\n1 0 1\n0 1 1\n3 0 1 2\n",
    )
    .unwrap();
    let text = format!(
        r#"[camera]
eye = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
fov = 40
width = 8
height = 8

[materials.a]
type = "diffuse"
texture = "{lake}"

[materials.b]
type = "diffuse"
texture = "{lake}"

[materials.lamp]
type = "diffuse"
emission = [1.0, 1.0, 1.0]

[[shape]]
obj = "m.obj"

[[shape]]
mesh = "lamp.ply"
material = "lamp"
"#,
        lake = lake.display()
    );
    let p = d.join("scene.toml");
    let s = mlt::scene::toml::parse_scene(&text, &p, &Source::Disk).unwrap();
    let expect = [
        p.clone(),
        lake,
        d.join("m.obj"),
        d.join("m.mtl"),
        wood,
        d.join("lamp.ply"),
    ];
    assert_eq!(s.inputs, expect);
}

/// The built-in scene lists the names of the built-in files it read.
#[test]
fn the_built_in_scene_lists_its_names() {
    let s = mlt::cli::load(None).unwrap();
    let names: Vec<&str> = s.inputs.iter().map(|p| p.to_str().unwrap()).collect();
    assert_eq!(
        names,
        ["cornell-box.toml", "cornell-box.obj", "cornell-box.mtl"]
    );
}

/// A Mitsuba scene lists itself first, then every mesh and texture it names, each once.
#[test]
fn a_mitsuba_scene_lists_every_file_it_names() {
    let dir = classic_scenes().join("veach-ajar");
    let xml = dir.join("scene.xml");
    let (s, _) = mlt::scene::mitsuba::load_scene(&xml, &[]).unwrap();
    assert_eq!(s.inputs[0], xml);
    let text = std::fs::read_to_string(&xml).unwrap();
    let named: BTreeSet<PathBuf> = text
        .split("name=\"filename\" value=\"")
        .skip(1)
        .map(|rest| dir.join(&rest[..rest.find('"').unwrap()]))
        .collect();
    let listed: BTreeSet<PathBuf> = s.inputs[1..].iter().cloned().collect();
    assert_eq!(listed.len(), s.inputs.len() - 1, "each file once");
    assert_eq!(listed, named);
}
