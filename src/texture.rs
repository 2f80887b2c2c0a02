//! Reflectance textures: constants, bilinearly filtered bitmaps and checkerboards.

use crate::color::{Rgb, srgb_to_linear};
use crate::error::{InputError, InputResult};
use glam::{Affine2, Vec2};
use std::path::Path;

/// A linear-RGB bitmap, row 0 at the top, addressed with (u, v) in [0,1)^2 with v up
/// (OBJ convention), repeating outside.
#[derive(Clone, Debug)]
pub struct Bitmap {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<Rgb>,
}

impl Bitmap {
    /// Decode an 8-bit image; sRGB-encoded values are linearised unless `raw`.
    pub fn decode(bytes: &[u8], raw: bool, name: &Path) -> InputResult<Self> {
        let img = image::load_from_memory(bytes)
            .map_err(|e| InputError::in_file(name, format!("cannot decode texture: {e}")))?
            .to_rgb8();
        let (w, h) = (img.width() as usize, img.height() as usize);
        if w == 0 || h == 0 {
            return Err(InputError::in_file(name, "texture has zero size"));
        }
        let lut: Vec<f32> = (0..256)
            .map(|i| {
                let v = i as f32 / 255.0;
                if raw { v } else { srgb_to_linear(v) }
            })
            .collect();
        let texels = img
            .pixels()
            .map(|p| Rgb::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]))
            .collect();
        Ok(Self {
            width: w,
            height: h,
            texels,
        })
    }

    fn texel(&self, x: i64, y: i64) -> Rgb {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.rem_euclid(self.height as i64) as usize;
        self.texels[y * self.width + x]
    }

    /// Bilinear lookup with texel centres at half-integer coordinates.
    pub fn lookup(&self, uv: Vec2) -> Rgb {
        let x = uv.x * self.width as f32 - 0.5;
        let y = (1.0 - uv.y) * self.height as f32 - 0.5;
        if !x.is_finite() || !y.is_finite() {
            return self.texels[0];
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        self.texel(x0, y0) * ((1.0 - fx) * (1.0 - fy))
            + self.texel(x0 + 1, y0) * (fx * (1.0 - fy))
            + self.texel(x0, y0 + 1) * ((1.0 - fx) * fy)
            + self.texel(x0 + 1, y0 + 1) * (fx * fy)
    }
}

/// A reflectance: a constant, a bitmap (index into the scene's texture table) or a
/// checkerboard, the latter two looked up at `to_uv * uv` (Mitsuba's `to_uv`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Texture {
    Constant(Rgb),
    Bitmap {
        index: u32,
        to_uv: Affine2,
    },
    /// Mitsuba's `checkerboard`: `color0` where the fractional parts of u and v fall in the
    /// same half of [0, 1), `color1` elsewhere (2 x 2 cells per unit square).
    Checkerboard {
        color0: Rgb,
        color1: Rgb,
        to_uv: Affine2,
    },
}

impl Texture {
    /// A bitmap looked up at the surface's own uv.
    pub fn bitmap(index: u32) -> Self {
        Texture::Bitmap {
            index,
            to_uv: Affine2::IDENTITY,
        }
    }

    pub fn is_constant(&self) -> bool {
        matches!(self, Texture::Constant(_))
    }

    /// The value at surface texture coordinates `uv`.
    pub fn eval(&self, uv: Vec2, bitmaps: &[Bitmap]) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Bitmap { index, to_uv } => {
                bitmaps[*index as usize].lookup(to_uv.transform_point2(uv))
            }
            Texture::Checkerboard {
                color0,
                color1,
                to_uv,
            } => {
                let t = to_uv.transform_point2(uv);
                let high_u = t.x - t.x.floor() > 0.5;
                let high_v = t.y - t.y.floor() > 0.5;
                if high_u == high_v { *color0 } else { *color1 }
            }
        }
    }

    /// The same texture with `xf` applied after its current uv transform.
    pub fn with_to_uv(self, xf: Affine2) -> Self {
        match self {
            Texture::Constant(_) => self,
            Texture::Bitmap { index, to_uv } => Texture::Bitmap {
                index,
                to_uv: xf * to_uv,
            },
            Texture::Checkerboard {
                color0,
                color1,
                to_uv,
            } => Texture::Checkerboard {
                color0,
                color1,
                to_uv: xf * to_uv,
            },
        }
    }
}
