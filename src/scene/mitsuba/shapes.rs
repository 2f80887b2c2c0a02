//! Mitsuba `<shape>`s: mesh files (`obj`, `ply`) and the built-in shapes (`rectangle`,
//! `cube`, `disk`, `sphere`, as triangles in object space, front faces counter-clockwise),
//! with their BSDF and area emitter.

use super::context::Ctx;
use super::texture::TextureSink;
use crate::color::Rgb;
use crate::error::InputResult;
use crate::material::Material;
use crate::scene::mesh::{MeshOptions, Tri, flip_winding};
use crate::scene::obj::load_obj;
use crate::scene::ply::load_ply;
use glam::{Mat4, Vec2, Vec3};
use roxmltree::Node;
use std::f32::consts::PI;

impl<'a> Ctx<'a> {
    /// `<shape>` `n` into `sink`'s builder: its material (BSDF and area emitter) first, then
    /// its triangles; an unsupported type is a warning.
    pub fn shape(&mut self, n: Node<'a, 'a>, sink: &mut TextureSink) -> InputResult<()> {
        let kind = self.attr(n, "type").unwrap_or_default();
        let mat = self.shape_material(n, sink)?;
        let mid = sink.builder.add_material(mat);
        let m = self.to_world(n)?;
        let flip = self.boolean(n, "flip_normals", false);
        match kind.as_str() {
            "obj" | "ply" => self.mesh_file(n, &kind, mid, &m, flip, sink),
            "rectangle" | "cube" | "disk" | "sphere" => {
                let (center, radius) = if kind == "sphere" {
                    let c = match self.prop(n, "center") {
                        Some(p) => self.point(p)?,
                        None => Vec3::ZERO,
                    };
                    (c, self.float(n, "radius", 1.0)?)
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
                sink.builder.add_mesh(&m, tris);
                Ok(())
            }
            other => {
                self.warn(n, format!("shape '{other}' is not supported: skipped"));
                Ok(())
            }
        }
    }

    /// The material of shape `n`: its BSDF (a one-sided grey diffuse without one) and the
    /// radiance of its `area` emitter.
    fn shape_material(&mut self, n: Node<'a, 'a>, sink: &mut TextureSink) -> InputResult<Material> {
        let bsdf_node = n
            .children()
            .find(|c| c.has_tag_name("bsdf") || c.has_tag_name("ref"));
        let mut mat = match bsdf_node {
            Some(bn) => self.bsdf(bn, false, sink)?,
            None => {
                let mut m = Material::diffuse("default", Rgb::splat(0.5));
                m.two_sided = false;
                m
            }
        };
        if let Some(e) = n.children().find(|c| c.has_tag_name("emitter")) {
            match self.attr(e, "type").as_deref() {
                Some("area") => mat.emission = self.rgb(e, "radiance", Rgb::ONE)?,
                other => self.warn(
                    e,
                    format!("emitter {other:?} on a shape is not supported: ignored"),
                ),
            }
        }
        Ok(mat)
    }

    /// The `obj` or `ply` file of shape `n`, in material `mid`, transformed by `m`.
    fn mesh_file(
        &self,
        n: Node<'a, 'a>,
        kind: &str,
        mid: u32,
        m: &Mat4,
        flip: bool,
        sink: &mut TextureSink,
    ) -> InputResult<()> {
        let file = self
            .prop(n, "filename")
            .and_then(|p| self.attr(p, "value"))
            .ok_or_else(|| self.err(n, format!("{kind} shape needs a filename")))?;
        let opts = MeshOptions {
            face_normals: self.boolean(n, "face_normals", false),
            // flip_tex_coords is the OBJ plugin's alone (Mitsuba addresses bitmaps v down, as
            // PLY exporters write them).
            flip_v: kind == "obj" && self.boolean(n, "flip_tex_coords", true),
            flip_winding: flip,
        };
        let (src, b) = (sink.src, &mut *sink.builder);
        let p = src.resolve(self.path, &file);
        let referrer = (self.path, self.line(n));
        if kind == "obj" {
            load_obj(src, &p, referrer, b, Some(mid), m, opts)
        } else {
            load_ply(src, &p, referrer, b, Some(mid), m, opts)
        }
    }
}

fn quad(p: [Vec3; 4], n: Vec3, mat: u32, out: &mut Vec<Tri>) {
    let uv = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ];
    out.push((
        [p[0], p[1], p[2]],
        Some([n; 3]),
        Some([uv[0], uv[1], uv[2]]),
        mat,
    ));
    out.push((
        [p[0], p[2], p[3]],
        Some([n; 3]),
        Some([uv[0], uv[2], uv[3]]),
        mat,
    ));
}

/// Mitsuba's built-in shapes in object space, front faces counter-clockwise.
pub fn builtin(kind: &str, mat: u32, center: Vec3, radius: f32) -> Vec<Tri> {
    let mut t = Vec::new();
    let v = Vec3::new;
    match kind {
        "rectangle" => quad(
            [
                v(-1.0, -1.0, 0.0),
                v(1.0, -1.0, 0.0),
                v(1.0, 1.0, 0.0),
                v(-1.0, 1.0, 0.0),
            ],
            Vec3::Z,
            mat,
            &mut t,
        ),
        "cube" => {
            for axis in 0..3 {
                for sign in [-1.0f32, 1.0] {
                    let n =
                        Vec3::from_array(std::array::from_fn(
                            |i| if i == axis { sign } else { 0.0 },
                        ));
                    let (a, b) = (
                        Vec3::from_array(std::array::from_fn(|i| {
                            if i == (axis + 1) % 3 { 1.0 } else { 0.0 }
                        })),
                        Vec3::from_array(std::array::from_fn(|i| {
                            if i == (axis + 2) % 3 { 1.0 } else { 0.0 }
                        })),
                    );
                    let (a, b) = if sign > 0.0 { (a, b) } else { (b, a) };
                    quad([n - a - b, n + a - b, n + a + b, n - a + b], n, mat, &mut t);
                }
            }
        }
        "disk" => {
            let k = 64;
            for i in 0..k {
                let a0 = 2.0 * PI * i as f32 / k as f32;
                let a1 = 2.0 * PI * (i + 1) as f32 / k as f32;
                let (p0, p1) = (v(a0.cos(), a0.sin(), 0.0), v(a1.cos(), a1.sin(), 0.0));
                t.push(([Vec3::ZERO, p0, p1], Some([Vec3::Z; 3]), None, mat));
            }
        }
        "sphere" => {
            let (nl, nt) = (96, 48);
            let dir = |i: usize, j: usize| {
                let th = PI * i as f32 / nt as f32;
                let ph = 2.0 * PI * j as f32 / nl as f32;
                v(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
            };
            for i in 0..nt {
                for j in 0..nl {
                    let (a, b, c, d) = (dir(i, j), dir(i + 1, j), dir(i + 1, j + 1), dir(i, j + 1));
                    let mut push = |x: Vec3, y: Vec3, z: Vec3| {
                        if (y - x).cross(z - x).length_squared() > 0.0 {
                            t.push((
                                [
                                    center + x * radius,
                                    center + y * radius,
                                    center + z * radius,
                                ],
                                Some([x, y, z]),
                                None,
                                mat,
                            ));
                        }
                    };
                    push(a, b, c);
                    push(a, c, d);
                }
            }
        }
        _ => {}
    }
    t
}
