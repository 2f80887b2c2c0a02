//! What the mesh loaders (OBJ, PLY, Mitsuba's built-in shapes) share: the triangle the
//! scene builder takes, how a file's attributes are read, and the choice of loader by the
//! file's extension.

use super::builder::SceneBuilder;
use super::obj::load_obj;
use super::ply::load_ply;
use super::source::Source;
use crate::error::InputResult;
use glam::{Mat4, Vec2, Vec3};
use std::path::Path;

/// A triangle as the scene builder takes it: positions, normals, uvs, material.
pub type Tri = ([Vec3; 3], Option<[Vec3; 3]>, Option<[Vec2; 3]>, u32);

/// How to read a mesh file's attributes (Mitsuba's `face_normals`, `flip_tex_coords` and
/// `flip_normals`).
#[derive(Clone, Copy, Debug, Default)]
pub struct MeshOptions {
    /// Ignore vertex normals (flat shading).
    pub face_normals: bool,
    /// v -> 1 - v.
    pub flip_v: bool,
    /// Reverse every triangle's winding (Mitsuba's `flip_normals`).
    pub flip_winding: bool,
}

/// Reverse a triangle's winding, its normals and uvs along with its positions.
pub fn flip_winding(t: &mut Tri) {
    t.0.swap(1, 2);
    if let Some(n) = t.1.as_mut() {
        n.swap(1, 2);
    }
    if let Some(uv) = t.2.as_mut() {
        uv.swap(1, 2);
    }
}

/// Load the mesh at `path`, a PLY file when its name ends in `.ply` (any case) and an OBJ
/// otherwise, as [`load_obj`] and [`load_ply`] say. A PLY mesh has no materials of its
/// own: without `material` its faces get a grey diffuse.
#[allow(clippy::too_many_arguments)]
pub fn load_mesh(
    src: &Source,
    path: &Path,
    referrer: (&Path, usize),
    builder: &mut SceneBuilder,
    material: Option<u32>,
    xf: &Mat4,
    opts: MeshOptions,
) -> InputResult<()> {
    if is_ply(path) {
        load_ply(src, path, referrer, builder, material, xf, opts)
    } else {
        load_obj(src, path, referrer, builder, material, xf, opts)
    }
}

/// Whether `path` names a PLY file (by its extension).
pub fn is_ply(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ply"))
}
