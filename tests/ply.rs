//! PLY meshes: ASCII and binary (both byte orders) load through a Mitsuba `<shape
//! type="ply">` and a native scene's `.ply` mesh to exactly the triangles of the same mesh
//! given as OBJ; bad PLY files are one-line errors naming the file.

use mlt::scene::Scene;
use mlt::scene::mitsuba::parse_scene as parse_xml;
use mlt::scene::source::Source;
use mlt::scene::toml::parse_scene as parse_toml;
use std::path::{Path, PathBuf};

/// A quad (a fan of two triangles once loaded) and a triangle, with normals and uvs.
const POSITIONS: [[f32; 3]; 5] = [
    [-1.0, -1.0, 0.0],
    [1.0, -1.0, 0.0],
    [1.0, 1.0, 0.2],
    [-1.0, 1.0, 0.0],
    [0.0, 2.0, 0.5],
];
const NORMALS: [[f32; 3]; 5] = [
    [0.0, 0.0, 1.0],
    [0.1, 0.0, 1.0],
    [0.0, 0.2, 1.0],
    [-0.1, 0.0, 1.0],
    [0.0, 0.3, 0.9],
];
const UVS: [[f32; 2]; 5] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.25]];
const FACES: [&[u32]; 2] = [&[0, 1, 2, 3], &[3, 2, 4]];

/// A fresh folder for one test's files.
fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("ply-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn obj_text() -> String {
    let mut s = String::new();
    for p in POSITIONS {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for n in NORMALS {
        s += &format!("vn {} {} {}\n", n[0], n[1], n[2]);
    }
    for t in UVS {
        s += &format!("vt {} {}\n", t[0], t[1]);
    }
    for f in FACES {
        let v: Vec<String> = f.iter().map(|i| format!("{0}/{0}/{0}", i + 1)).collect();
        s += &format!("f {}\n", v.join(" "));
    }
    s
}

/// How a test PLY spells its attributes.
#[derive(Clone, Copy)]
enum Layout {
    /// `u v`, faces as `vertex_indices` with uchar counts and int indices.
    Usual,
    /// `s t`, faces as `vertex_index` with int counts and uint indices.
    Other,
}

fn header(format: &str, layout: Layout) -> String {
    let (uv, face) = match layout {
        Layout::Usual => ("u v", "list uchar int vertex_indices"),
        Layout::Other => ("s t", "list int uint vertex_index"),
    };
    let uv: Vec<String> = uv
        .split(' ')
        .map(|n| format!("property float {n}\n"))
        .collect();
    format!(
        "ply\nformat {format} 1.0\ncomment test mesh\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n{}\
         element face {}\nproperty {face}\nend_header\n",
        POSITIONS.len(),
        uv.concat(),
        FACES.len()
    )
}

fn ascii_ply(layout: Layout) -> Vec<u8> {
    let mut s = header("ascii", layout);
    for i in 0..POSITIONS.len() {
        let (p, n, t) = (POSITIONS[i], NORMALS[i], UVS[i]);
        s += &format!(
            "{} {} {} {} {} {} {} {}\n",
            p[0], p[1], p[2], n[0], n[1], n[2], t[0], t[1]
        );
    }
    for f in FACES {
        let v: Vec<String> = f.iter().map(u32::to_string).collect();
        s += &format!("{} {}\n", f.len(), v.join(" "));
    }
    s.into_bytes()
}

fn binary_ply(big_endian: bool, layout: Layout) -> Vec<u8> {
    let format = if big_endian {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let mut b = header(format, layout).into_bytes();
    let f32b = |x: f32| {
        if big_endian {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    let u32b = |x: u32| {
        if big_endian {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    for i in 0..POSITIONS.len() {
        for x in POSITIONS[i].iter().chain(&NORMALS[i]).chain(&UVS[i]) {
            b.extend(f32b(*x));
        }
    }
    for f in FACES {
        match layout {
            Layout::Usual => b.push(f.len() as u8),
            Layout::Other => b.extend(u32b(f.len() as u32)),
        }
        for &i in f {
            b.extend(u32b(i));
        }
    }
    b
}

/// A Mitsuba scene showing the mesh `file` as a shape of `kind` (with `extra` properties),
/// emissive so that it builds.
fn xml(kind: &str, file: &str, extra: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
<sensor type="perspective"><float name="fov" value="40"/>
<transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
<film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
</sensor>
<shape type="{kind}">
<string name="filename" value="{file}"/>
<transform name="to_world"><scale value="2,1,3"/><rotate y="1" angle="30"/><translate value="0.5,0,0"/></transform>
<bsdf type="diffuse"/>
<emitter type="area"><rgb name="radiance" value="1,1,1"/></emitter>
{extra}
</shape>
</scene>
"#
    )
}

fn load_xml(dir: &Path, text: &str) -> Result<Scene, String> {
    let p = dir.join("scene.xml");
    std::fs::write(&p, text).unwrap();
    parse_xml(text, &p, &Source::Disk, &[])
        .map(|(s, w)| {
            assert!(w.is_empty(), "{w:?}");
            s
        })
        .map_err(|e| e.to_string())
}

fn toml(file: &str) -> String {
    format!(
        r#"[camera]
eye = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
fov = 40
width = 8
height = 8

[materials.lamp]
type = "diffuse"
emission = [1.0, 1.0, 1.0]

[[shape]]
obj = "{file}"
material = "lamp"
transform = {{ scale = [2.0, 1.0, 3.0], rotate = [0, 1, 0, 30], translate = [0.5, 0.0, 0.0] }}
"#
    )
}

fn load_toml(dir: &Path, text: &str) -> Result<Scene, String> {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    parse_toml(text, &p, &Source::Disk).map_err(|e| e.to_string())
}

/// The same triangles, bit for bit: positions, normals, uvs and materials.
fn assert_same_triangles(a: &Scene, b: &Scene, what: &str) {
    assert_eq!(
        a.positions.len(),
        3,
        "{what}: a quad and a triangle make 3 triangles"
    );
    assert_eq!(a.positions, b.positions, "{what}: positions");
    assert_eq!(a.scale, b.scale, "{what}: scale");
    for (i, (x, y)) in a.attrs.iter().zip(&b.attrs).enumerate() {
        assert_eq!(x.normals, y.normals, "{what}: normals of triangle {i}");
        assert_eq!(x.uvs, y.uvs, "{what}: uvs of triangle {i}");
        assert_eq!(x.material, y.material, "{what}: material of triangle {i}");
    }
}

/// Every PLY encoding, named, as bytes.
fn encodings() -> Vec<(&'static str, Vec<u8>)> {
    vec![
        ("ascii", ascii_ply(Layout::Usual)),
        ("ascii-other-names", ascii_ply(Layout::Other)),
        ("little-endian", binary_ply(false, Layout::Usual)),
        ("big-endian", binary_ply(true, Layout::Usual)),
        ("big-endian-other-names", binary_ply(true, Layout::Other)),
    ]
}

/// A Mitsuba `ply` shape loads to the triangles of the same mesh as an `obj` shape (whose
/// uvs Mitsuba flips unless told not to: its PLY plugin never flips them), also with
/// `face_normals` and `flip_normals`.
#[test]
fn mitsuba_ply_equals_obj() {
    let d = dir("mitsuba");
    std::fs::write(d.join("mesh.obj"), obj_text()).unwrap();
    let no_flip = r#"<boolean name="flip_tex_coords" value="false"/>"#;
    for extra in [
        "",
        r#"<boolean name="face_normals" value="true"/>"#,
        r#"<boolean name="flip_normals" value="true"/>"#,
    ] {
        let obj = load_xml(&d, &xml("obj", "mesh.obj", &format!("{extra}{no_flip}"))).unwrap();
        for (name, bytes) in encodings() {
            std::fs::write(d.join("mesh.ply"), bytes).unwrap();
            let ply = load_xml(&d, &xml("ply", "mesh.ply", extra)).unwrap();
            assert_same_triangles(&ply, &obj, &format!("{name} {extra}"));
        }
        let has_normals = obj.attrs[0].normals.is_some();
        assert_eq!(has_normals, !extra.contains("face_normals"), "{extra}");
    }
}

/// A native scene's mesh ending in `.ply` loads as PLY, to the triangles of the OBJ.
#[test]
fn toml_ply_equals_obj() {
    let d = dir("toml");
    std::fs::write(d.join("mesh.obj"), obj_text()).unwrap();
    let obj = load_toml(&d, &toml("mesh.obj")).unwrap();
    assert!(obj.attrs[0].normals.is_some() && obj.attrs[0].uvs.is_some());
    for (name, bytes) in encodings() {
        std::fs::write(d.join("mesh.PLY"), bytes).unwrap();
        let ply = load_toml(&d, &toml("mesh.PLY")).unwrap();
        assert_same_triangles(&ply, &obj, name);
    }
}

/// A PLY without normals or uvs shades flat with barycentric uvs, as an OBJ without them.
#[test]
fn ply_positions_only() {
    let d = dir("positions-only");
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n\
               property double z\nelement face 1\nproperty list uchar uint vertex_indices\n\
               end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    std::fs::write(d.join("tri.ply"), ply).unwrap();
    let s = load_toml(&d, &toml("tri.ply")).unwrap();
    assert_eq!(s.positions.len(), 1);
    assert!(s.attrs[0].normals.is_none() && s.attrs[0].uvs.is_none());
}

/// Bad PLY, through both scene formats: one line naming the PLY file.
#[test]
fn bad_ply_names_the_file() {
    let d = dir("bad");
    let text = String::from_utf8(ascii_ply(Layout::Usual)).unwrap();
    let bin = binary_ply(false, Layout::Usual);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated-binary",
            bin[..bin.len() - 5].to_vec(),
            "truncated-binary.ply: malformed PLY: Unexpected end of file",
        ),
        (
            "truncated-ascii",
            text.as_bytes()[..text.rfind("3 3 2 4").unwrap()].to_vec(),
            "truncated-ascii.ply:22: malformed PLY: Unexpected end of file",
        ),
        (
            "not-ply",
            b"solid cube\nfacet normal 0 0 1\n".to_vec(),
            "not-ply.ply:1: malformed PLY: Expected magic number 'ply'.",
        ),
        (
            "no-vertex",
            b"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n3 0 1 2\n".to_vec(),
            "no vertex element",
        ),
        (
            "no-faces",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n".to_vec(),
            "no faces",
        ),
        (
            "index-out-of-range",
            text.replace("3 3 2 4", "3 3 2 5").into_bytes(),
            "face 1 refers to vertex 5, but the file has 5",
        ),
        (
            "two-vertex-face",
            text.replace("3 3 2 4", "2 3 2").into_bytes(),
            "face 1 has 2 vertices",
        ),
        (
            "negative-index",
            text.replace("3 3 2 4", "3 3 -2 4").into_bytes(),
            "non-negative",
        ),
        (
            "no-z",
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0\n1 0\n0 1\n3 0 1 2\n".to_vec(),
            "need x, y and z",
        ),
    ];
    for (name, bytes, expect) in cases {
        let file = format!("{name}.ply");
        std::fs::write(d.join(&file), bytes).unwrap();
        let errs = [
            load_toml(&d, &toml(&file)).err(),
            load_xml(&d, &xml("ply", &file, "")).err(),
        ];
        for e in errs {
            let e = e.unwrap_or_else(|| panic!("{name}: expected an error"));
            assert!(e.contains(&file) && e.contains(expect), "{name}: {e}");
            assert!(!e.contains('\n'), "{name}: one line: {e}");
        }
    }
    for e in [
        load_toml(&d, &toml("missing.ply")).err().unwrap(),
        load_xml(&d, &xml("ply", "missing.ply", "")).err().unwrap(),
    ] {
        assert!(e.contains("missing.ply: cannot read"), "{e}");
    }
}
