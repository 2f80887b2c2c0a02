//! PLY (Stanford polygon file) meshes through ply-rs-bw: ASCII and binary of either byte
//! order; positions, optional normals and texture coordinates, polygons as triangle fans.

use super::builder::SceneBuilder;
use super::mesh::{MeshOptions, Tri, flip_winding};
use super::source::Source;
use crate::color::Rgb;
use crate::error::{InputError, InputResult};
use crate::material::Material;
use glam::{Mat4, Vec2, Vec3};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Ply, Property};
use std::path::Path;

/// Names of the texture coordinate pair, in the order they are looked for: Mitsuba's and
/// Blender's `u`/`v`, and the `s`/`t` and `texture_*` spellings other exporters use.
const UV_NAMES: [[&str; 2]; 4] = [
    ["u", "v"],
    ["s", "t"],
    ["texture_u", "texture_v"],
    ["texture_s", "texture_t"],
];

/// The vertex attributes of a PLY file, by vertex.
struct Vertices {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
}

/// Scalar property `name` of `e` as f32, `None` when absent or a list.
fn scalar(e: &DefaultElement, name: &str) -> Option<f32> {
    e.get(name).and_then(Property::to_f32_lossy)
}

/// The three (or two) scalar properties `names` of every element, or `None` unless the
/// element type declares all of them.
fn columns<const N: usize>(
    path: &Path,
    ply: &Ply<DefaultElement>,
    names: [&str; N],
) -> InputResult<Option<Vec<[f32; N]>>> {
    let def = &ply.header.elements["vertex"];
    if !names.iter().all(|n| def.properties.contains_key(*n)) {
        return Ok(None);
    }
    let mut out = Vec::with_capacity(def.count);
    for (i, e) in ply.payload["vertex"].iter().enumerate() {
        let mut v = [0.0; N];
        for (c, name) in v.iter_mut().zip(names) {
            *c = scalar(e, name).ok_or_else(|| {
                InputError::in_file(path, format!("vertex {i}: '{name}' is not a number"))
            })?;
        }
        out.push(v);
    }
    Ok(Some(out))
}

fn vertices(path: &Path, ply: &Ply<DefaultElement>) -> InputResult<Vertices> {
    if !ply.payload.contains_key("vertex") {
        return Err(InputError::in_file(path, "PLY has no vertex element"));
    }
    let positions = columns(path, ply, ["x", "y", "z"])?
        .ok_or_else(|| InputError::in_file(path, "PLY vertices need x, y and z"))?;
    let normals = columns(path, ply, ["nx", "ny", "nz"])?;
    let mut uvs = None;
    for names in UV_NAMES {
        if let Some(t) = columns(path, ply, names)? {
            uvs = Some(t);
            break;
        }
    }
    Ok(Vertices {
        positions: positions.into_iter().map(Vec3::from).collect(),
        normals: normals.map(|n| n.into_iter().map(Vec3::from).collect()),
        uvs: uvs.map(|t| t.into_iter().map(Vec2::from).collect()),
    })
}

/// Every face's vertex indices, checked against the vertex count.
fn faces(
    path: &Path,
    ply: &Ply<DefaultElement>,
    vertex_count: usize,
) -> InputResult<Vec<Vec<u32>>> {
    let faces = ply
        .payload
        .get("face")
        .filter(|f| !f.is_empty())
        .ok_or_else(|| InputError::in_file(path, "PLY has no faces"))?;
    let mut out = Vec::with_capacity(faces.len());
    for (i, f) in faces.iter().enumerate() {
        let idx = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .ok_or_else(|| {
                InputError::in_file(path, format!("face {i} has no vertex_indices list"))
            })?
            .to_u32_list()
            .ok_or_else(|| {
                InputError::in_file(
                    path,
                    format!("face {i}: vertex indices must be a list of non-negative integers"),
                )
            })?;
        if idx.len() < 3 {
            return Err(InputError::in_file(
                path,
                format!(
                    "face {i} has {} vertices: a face needs at least 3",
                    idx.len()
                ),
            ));
        }
        if let Some(&bad) = idx.iter().find(|&&k| k as usize >= vertex_count) {
            return Err(InputError::in_file(
                path,
                format!("face {i} refers to vertex {bad}, but the file has {vertex_count}"),
            ));
        }
        out.push(idx);
    }
    Ok(out)
}

/// The last line of the header (`end_header`), and whether the payload is ASCII text; every
/// line is the header's when the file has no `end_header`.
fn header_lines(data: &[u8]) -> (usize, bool) {
    let Some(end) = data.windows(10).position(|w| w == b"end_header") else {
        return (usize::MAX, false);
    };
    let head = &data[..end];
    let lines = head.iter().filter(|&&b| b == b'\n').count() + 1;
    (lines, head.windows(12).any(|w| w == b"format ascii"))
}

/// The file parsed, with the parser's error on the file's name: the line where it knows one
/// and the line means something (in the header, or anywhere in an ASCII file; it counts
/// newline bytes in binary data too).
fn parse(path: &Path, data: &[u8]) -> InputResult<Ply<DefaultElement>> {
    Parser::<DefaultElement>::new()
        .read_ply(&mut &data[..])
        .map_err(|e| {
            let text = e.to_string();
            // "Line N: what went wrong.\tError: <the causes, as Debug text>": keep the first
            // part; our error places the line after the file name.
            let text = match e.line() {
                Some(l) => text.strip_prefix(&format!("Line {l}: ")).unwrap_or(&text),
                None => &text,
            };
            let first = text.split('\t').next().unwrap_or_default();
            let msg = format!("malformed PLY: {}", first.trim().replace('\n', " "));
            let (head, ascii) = header_lines(data);
            match e.line() {
                Some(l) if ascii || l <= head => InputError::at_line(path, l, msg),
                _ => InputError::in_file(path, msg),
            }
        })
}

/// Load the PLY at `path` into `builder`, transformed by `xf`, its attributes read as
/// `opts` says; polygons become triangle fans around their first vertex. Faces use
/// `material`, or a grey diffuse without one (PLY names no materials). `referrer` is the
/// scene file and line that named the PLY.
#[allow(clippy::too_many_arguments)]
pub fn load_ply(
    src: &Source,
    path: &Path,
    referrer: (&Path, usize),
    builder: &mut SceneBuilder,
    material: Option<u32>,
    xf: &Mat4,
    opts: MeshOptions,
) -> InputResult<()> {
    let data = builder.read(src, path, Some(referrer))?;
    let ply = parse(path, &data)?;
    let v = vertices(path, &ply)?;
    let faces = faces(path, &ply, v.positions.len())?;
    let mat = material
        .unwrap_or_else(|| builder.add_material(Material::diffuse("default", Rgb::splat(0.5))));
    let normals = v.normals.as_ref().filter(|_| !opts.face_normals);
    let uv = |t: Vec2| Vec2::new(t.x, if opts.flip_v { 1.0 - t.y } else { t.y });
    let mut tris: Vec<Tri> = Vec::with_capacity(faces.iter().map(|f| f.len() - 2).sum());
    for f in &faces {
        for k in 1..f.len() - 1 {
            let i = [f[0], f[k], f[k + 1]];
            let mut t: Tri = (
                i.map(|i| v.positions[i as usize]),
                normals.map(|n| i.map(|i| n[i as usize])),
                v.uvs.as_ref().map(|t| i.map(|i| uv(t[i as usize]))),
                mat,
            );
            if opts.flip_winding {
                flip_winding(&mut t);
            }
            tris.push(t);
        }
    }
    builder.add_mesh(xf, tris);
    Ok(())
}
