//! Mitsuba textures as reflectances: `bitmap` (sRGB-decoded unless `raw`) and
//! `checkerboard`, both with `to_uv`; inline, or by `<ref name=... id=...>`.

use super::context::Ctx;
use crate::color::Rgb;
use crate::error::InputResult;
use crate::scene::builder::SceneBuilder;
use crate::scene::source::Source;
use crate::texture::{Bitmap, Texture};
use glam::{Affine2, Mat2, Vec2};
use roxmltree::Node;
use std::collections::HashMap;
use std::path::PathBuf;

/// Where textures go: the scene's bitmap table, deduplicated by (path, raw).
pub(super) struct TextureSink<'s> {
    pub builder: &'s mut SceneBuilder,
    pub src: &'s Source,
    pub cache: &'s mut HashMap<(PathBuf, bool), u32>,
}

impl<'a> Ctx<'a> {
    /// The reflectance property `name` of `n` as a texture: an rgb / spectrum / float, a
    /// nested `<texture>`, or a `<ref>` to one; `default` when absent.
    pub fn texture(
        &mut self,
        n: Node<'a, 'a>,
        name: &str,
        default: Rgb,
        sink: &mut TextureSink,
    ) -> InputResult<Texture> {
        let Some(p) = self.prop(n, name) else {
            return Ok(Texture::Constant(default));
        };
        let tex = match p.tag_name().name() {
            "texture" => p,
            "ref" => self.deref(p, "texture")?,
            _ => return Ok(Texture::Constant(self.rgb(n, name, default)?)),
        };
        let to_uv = self.to_uv(tex)?;
        let kind = self.attr(tex, "type").unwrap_or_default();
        let t = match kind.as_str() {
            "bitmap" => return self.bitmap(tex, to_uv, sink),
            "checkerboard" => Texture::Checkerboard {
                color0: self.rgb(tex, "color0", Rgb::splat(0.4))?,
                color1: self.rgb(tex, "color1", Rgb::splat(0.2))?,
                to_uv: Affine2::IDENTITY,
            },
            other => {
                self.warn(
                    tex,
                    format!(
                        "texture '{other}' is not supported: substituted {:?}",
                        default.to_array()
                    ),
                );
                return Ok(Texture::Constant(default));
            }
        };
        Ok(t.with_to_uv(to_uv))
    }

    /// The `to_uv` transform of texture `tex` (the identity without one).
    fn to_uv(&self, tex: Node<'a, 'a>) -> InputResult<Affine2> {
        Ok(
            match tex
                .children()
                .find(|c| c.has_tag_name("transform") && c.attribute("name") == Some("to_uv"))
            {
                Some(t) => {
                    // Mitsuba composes 4x4 transforms; the uv map is their upper-left 2x2 block
                    // plus the first two translation components.
                    let m = self.transform(t)?;
                    Affine2::from_mat2_translation(
                        Mat2::from_cols(
                            m.x_axis.truncate().truncate(),
                            m.y_axis.truncate().truncate(),
                        ),
                        Vec2::new(m.w_axis.x, m.w_axis.y),
                    )
                }
                None => Affine2::IDENTITY,
            },
        )
    }

    /// A `bitmap` texture `tex`, read once per file and `raw` flag.
    fn bitmap(
        &mut self,
        tex: Node<'a, 'a>,
        to_uv: Affine2,
        sink: &mut TextureSink,
    ) -> InputResult<Texture> {
        let file = self
            .prop(tex, "filename")
            .and_then(|f| self.attr(f, "value"))
            .ok_or_else(|| self.err(tex, "bitmap texture needs a filename"))?;
        let raw = self.boolean(tex, "raw", false);
        if let Some(w) = self
            .prop(tex, "wrap_mode")
            .and_then(|w| self.attr(w, "value"))
            && w != "repeat"
        {
            self.warn(
                tex,
                format!("bitmap wrap_mode '{w}' not supported: repeating"),
            );
        }
        let path = sink.src.resolve(self.path, &file);
        let index = match sink.cache.get(&(path.clone(), raw)) {
            Some(&i) => i,
            None => {
                let bytes =
                    sink.builder
                        .read(sink.src, &path, Some((self.path, self.line(tex))))?;
                let i = sink
                    .builder
                    .add_texture(Bitmap::decode(&bytes, raw, &path)?);
                sink.cache.insert((path, raw), i);
                i
            }
        };
        // Mitsuba addresses bitmaps with v down from the top row (its OBJ loader's
        // flip_tex_coords turns OBJ's v-up coordinates into that); our bitmaps are
        // v up, so the lookup flips v after to_uv.
        let flip = Affine2::from_mat2_translation(
            Mat2::from_diagonal(Vec2::new(1.0, -1.0)),
            Vec2::new(0.0, 1.0),
        );
        Ok(Texture::bitmap(index).with_to_uv(flip * to_uv))
    }
}
