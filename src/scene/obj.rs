//! OBJ/MTL loading through tobj, with line numbers in every error (tobj reports none).

use super::builder::SceneBuilder;
use super::mesh::{MeshOptions, Tri, flip_winding};
use super::source::Source;
use crate::color::Rgb;
use crate::error::{InputError, InputResult};
use crate::material::{Material, MaterialKind};
use crate::texture::{Bitmap, Texture};
use glam::{Mat4, Vec2, Vec3};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

/// A reader that counts the lines tobj has consumed, so a parse error can name its line.
struct LineCounter<'a> {
    data: &'a [u8],
    pos: usize,
    newlines: &'a Cell<usize>,
}

impl Read for LineCounter<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = buf.len().min(self.data.len() - self.pos);
        buf[..n].copy_from_slice(&self.data[self.pos..self.pos + n]);
        self.consume(n);
        Ok(n)
    }
}

impl BufRead for LineCounter<'_> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        Ok(&self.data[self.pos..])
    }
    fn consume(&mut self, n: usize) {
        let end = (self.pos + n).min(self.data.len());
        let nl = self.data[self.pos..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.newlines.set(self.newlines.get() + nl);
        self.pos = end;
    }
}

/// The line just read when `newlines` newlines were consumed from `data[..pos]`.
fn current_line(data: &[u8], pos: usize, newlines: usize) -> usize {
    if pos > 0 && data[pos - 1] == b'\n' {
        newlines
    } else {
        newlines + 1
    }
}

/// tobj checks face indices only when a mesh is finished: find the first face line that
/// refers past the vertices, texture coordinates or normals the file defines.
fn find_bad_index_line(text: &str) -> Option<(usize, String)> {
    let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
    for l in text.lines() {
        match l.split_whitespace().next() {
            Some("v") => nv += 1,
            Some("vt") => nt += 1,
            Some("vn") => nn += 1,
            _ => {}
        }
    }
    for (i, l) in text.lines().enumerate() {
        let mut words = l.split_whitespace();
        if words.next() != Some("f") {
            continue;
        }
        for w in words {
            for (k, (part, count)) in w.split('/').zip([nv, nt, nn]).enumerate() {
                let Ok(idx) = part.parse::<i64>() else {
                    continue;
                };
                if idx == 0 || idx > count || -idx > count {
                    let what = ["vertex", "texture coordinate", "normal"][k];
                    return Some((
                        i + 1,
                        format!("face refers to {what} {idx}, but the file has {count}"),
                    ));
                }
            }
        }
    }
    None
}

/// tobj panics (rather than failing) on a colour with fewer than three components: check
/// those lines first.
fn check_mtl_colours(path: &Path, data: &[u8]) -> InputResult<()> {
    for (i, l) in String::from_utf8_lossy(data).lines().enumerate() {
        let mut w = l.split_whitespace();
        if let Some(k @ ("Ka" | "Kd" | "Ks" | "Ke")) = w.next() {
            let n = w.take(3).filter(|v| v.parse::<f32>().is_ok()).count();
            if n < 3 {
                return Err(InputError::at_line(
                    path,
                    i + 1,
                    format!("{k} needs three numbers"),
                ));
            }
        }
    }
    Ok(())
}

fn tobj_error(
    path: &Path,
    data: &[u8],
    pos: usize,
    newlines: usize,
    e: tobj::LoadError,
) -> InputError {
    use tobj::LoadError::*;
    if matches!(
        e,
        FaceVertexOutOfBounds | FaceTexCoordOutOfBounds | FaceNormalOutOfBounds
    ) && let Some((line, msg)) = find_bad_index_line(&String::from_utf8_lossy(data))
    {
        return InputError::at_line(path, line, msg);
    }
    InputError::at_line(
        path,
        current_line(data, pos, newlines),
        format!("malformed OBJ/MTL: {e}"),
    )
}

fn rgb(a: Option<[f32; 3]>, default: Rgb) -> Rgb {
    a.map(Rgb::from_array).unwrap_or(default)
}

/// Map an MTL material onto ours (see the README's format section).
fn convert_material(
    m: &tobj::Material,
    mtl_dir: &Path,
    src: &Source,
    mtl_path: &Path,
    builder: &mut SceneBuilder,
    texture_cache: &mut HashMap<PathBuf, u32>,
) -> InputResult<Material> {
    let illum = m.illumination_model.unwrap_or(2);
    let kind = match illum {
        3 | 5 => MaterialKind::mirror(rgb(m.specular, Rgb::ONE)),
        4 | 6 | 7 => MaterialKind::dielectric(m.optical_density.unwrap_or(1.5)),
        _ => {
            let reflectance = match &m.diffuse_texture {
                Some(t) => {
                    let p = mtl_dir.join(t);
                    let id = match texture_cache.get(&p) {
                        Some(&id) => id,
                        None => {
                            let bytes = builder.read(src, &p, Some((mtl_path, 0)))?;
                            let id = builder.add_texture(Bitmap::decode(&bytes, false, &p)?);
                            texture_cache.insert(p, id);
                            id
                        }
                    };
                    Texture::bitmap(id)
                }
                None => Texture::Constant(rgb(m.diffuse, Rgb::splat(0.5))),
            };
            MaterialKind::Diffuse { reflectance }
        }
    };
    if let MaterialKind::Dielectric { ior, .. } = kind
        && (!(ior > 0.0) || !ior.is_finite())
    {
        return Err(InputError::in_file(
            mtl_path,
            format!("material '{}': Ni must be positive", m.name),
        ));
    }
    let emission = rgb(m.emissive, Rgb::ZERO);
    if !emission.is_valid() {
        return Err(InputError::in_file(
            mtl_path,
            format!("material '{}': Ke must be non-negative", m.name),
        ));
    }
    Ok(Material {
        name: m.name.clone(),
        kind,
        emission,
        emit_both_sides: false,
        two_sided: true,
    })
}

/// What tobj made of an OBJ file: its models, its materials (or why not), the MTL file it
/// read last and our error for a bad MTL.
struct Parsed {
    models: Vec<tobj::Model>,
    materials: Result<Vec<tobj::Material>, tobj::LoadError>,
    mtl_path: PathBuf,
    mtl_error: Option<InputError>,
}

/// Parse the OBJ text `data` of `path`, reading its MTL files through `src` (noted in
/// `builder`'s inputs).
fn parse_obj(
    src: &Source,
    path: &Path,
    data: &[u8],
    builder: &mut SceneBuilder,
) -> InputResult<Parsed> {
    let newlines = Cell::new(0);
    let mut reader = LineCounter {
        data,
        pos: 0,
        newlines: &newlines,
    };
    let mtl_error: RefCell<Option<InputError>> = RefCell::new(None);
    let mtl_path: RefCell<PathBuf> = RefCell::new(PathBuf::new());
    // tobj's material callback cannot reach the builder: the MTL files it reads wait here.
    let mtl_reads: RefCell<Vec<PathBuf>> = RefCell::new(Vec::new());
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let loaded = tobj::load_obj_buf(&mut reader, &options, |p| {
        let full = src.resolve(path, &p.to_string_lossy());
        *mtl_path.borrow_mut() = full.clone();
        mtl_reads.borrow_mut().push(full.clone());
        let bytes = match src.read(&full, Some((path, 0))) {
            Ok(b) => b,
            Err(e) => {
                *mtl_error.borrow_mut() = Some(e);
                return Err(tobj::LoadError::OpenFileFailed);
            }
        };
        if let Err(e) = check_mtl_colours(&full, &bytes) {
            *mtl_error.borrow_mut() = Some(e);
            return Err(tobj::LoadError::MaterialParseError);
        }
        let nl = Cell::new(0);
        let mut r = LineCounter {
            data: &bytes,
            pos: 0,
            newlines: &nl,
        };
        let res = tobj::load_mtl_buf(&mut r);
        if let Err(e) = &res {
            *mtl_error.borrow_mut() = Some(tobj_error(&full, &bytes, r.pos, nl.get(), *e));
        }
        res
    });
    for p in mtl_reads.take() {
        builder.note_input(&p);
    }
    let pos = reader.pos;
    let (models, materials) = loaded.map_err(|e| tobj_error(path, data, pos, newlines.get(), e))?;
    Ok(Parsed {
        models,
        materials,
        mtl_path: mtl_path.take(),
        mtl_error: mtl_error.take(),
    })
}

/// The OBJ's MTL materials converted and added to `builder`, their ids in MTL order.
fn mtl_materials(
    parsed: &mut Parsed,
    src: &Source,
    path: &Path,
    builder: &mut SceneBuilder,
) -> InputResult<Vec<u32>> {
    match &parsed.materials {
        Ok(ms) => {
            let mtl_file = &parsed.mtl_path;
            let dir = mtl_file.parent().map(Path::to_path_buf).unwrap_or_default();
            let mut cache = HashMap::new();
            let mut ids = Vec::with_capacity(ms.len());
            for m in ms {
                let mat = convert_material(m, &dir, src, mtl_file, builder, &mut cache)?;
                ids.push(builder.add_material(mat));
            }
            Ok(ids)
        }
        Err(e) => Err(parsed.mtl_error.take().unwrap_or_else(|| {
            InputError::in_file(path, format!("cannot load its materials: {e}"))
        })),
    }
}

/// The triangles of one tobj mesh, in material `mat`, attributes read as `opts` says.
fn mesh_triangles(
    mesh: &tobj::Mesh,
    mat: u32,
    opts: MeshOptions,
) -> impl Iterator<Item = Tri> + '_ {
    let p = |i: u32| {
        let i = i as usize * 3;
        Vec3::new(
            mesh.positions[i],
            mesh.positions[i + 1],
            mesh.positions[i + 2],
        )
    };
    let n = |i: u32| {
        let i = i as usize * 3;
        Vec3::new(mesh.normals[i], mesh.normals[i + 1], mesh.normals[i + 2])
    };
    let t = move |i: u32| {
        let i = i as usize * 2;
        let v = mesh.texcoords[i + 1];
        Vec2::new(mesh.texcoords[i], if opts.flip_v { 1.0 - v } else { v })
    };
    let has_n = !opts.face_normals
        && !mesh.normals.is_empty()
        && mesh.normal_indices.len() == mesh.indices.len();
    let has_t = !mesh.texcoords.is_empty() && mesh.texcoord_indices.len() == mesh.indices.len();
    mesh.indices
        .chunks_exact(3)
        .enumerate()
        .map(move |(f, idx)| {
            let k = f * 3;
            let normals = has_n.then(|| {
                let ni = &mesh.normal_indices[k..k + 3];
                [n(ni[0]), n(ni[1]), n(ni[2])]
            });
            let uvs = has_t.then(|| {
                let ti = &mesh.texcoord_indices[k..k + 3];
                [t(ti[0]), t(ti[1]), t(ti[2])]
            });
            let mut tri = ([p(idx[0]), p(idx[1]), p(idx[2])], normals, uvs, mat);
            if opts.flip_winding {
                flip_winding(&mut tri);
            }
            tri
        })
}

/// Load the OBJ at `path` into `builder`, transformed by `xf`, its attributes read as `opts`
/// says. Faces use `material` when given, else their MTL material (a grey diffuse where they
/// have none). `referrer` is the scene file and line that named the OBJ.
#[allow(clippy::too_many_arguments)]
pub fn load_obj(
    src: &Source,
    path: &Path,
    referrer: (&Path, usize),
    builder: &mut SceneBuilder,
    material: Option<u32>,
    xf: &Mat4,
    opts: MeshOptions,
) -> InputResult<()> {
    let data = builder.read(src, path, Some(referrer))?;
    let mut parsed = parse_obj(src, path, &data, builder)?;
    let mat_ids = match material {
        Some(_) => Vec::new(),
        None => mtl_materials(&mut parsed, src, path, builder)?,
    };
    let mut default_mat = None;
    for model in &parsed.models {
        let mesh = &model.mesh;
        let mat = match (material, mesh.material_id) {
            (Some(m), _) => m,
            (None, Some(id)) if id < mat_ids.len() => mat_ids[id],
            _ => *default_mat.get_or_insert_with(|| {
                builder.add_material(Material::diffuse("default", Rgb::splat(0.5)))
            }),
        };
        builder.add_mesh(xf, mesh_triangles(mesh, mat, opts));
    }
    Ok(())
}
