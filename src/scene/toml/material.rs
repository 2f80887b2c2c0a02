//! A native scene's `[materials.NAME]` tables: diffuse, mirror, (rough) conductor and
//! (rough) dielectric, with textures, checkerboards and microfacet roughness.

use super::{Spans, check_rgb};
use crate::bsdf::{ConductorFresnel, Distribution, Microfacet};
use crate::color::Rgb;
use crate::error::InputResult;
use crate::material::{Material, MaterialKind};
use crate::scene::builder::SceneBuilder;
use crate::scene::source::Source;
use crate::texture::{Bitmap, Texture};
use glam::{Affine2, Vec2};
use serde::Deserialize;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MaterialToml {
    #[serde(rename = "type")]
    kind: Spanned<String>,
    reflectance: Option<[f32; 3]>,
    texture: Option<String>,
    #[serde(default)]
    raw: bool,
    emission: Option<[f32; 3]>,
    ior: Option<f32>,
    #[serde(default)]
    emit_both_sides: bool,
    /// `[color0, color1]` of a checkerboard reflectance (instead of `texture`).
    checkerboard: Option<[[f32; 3]; 2]>,
    /// Scale and offset of the texture lookup: uv' = uv * uv_scale + uv_offset.
    uv_scale: Option<[f32; 2]>,
    uv_offset: Option<[f32; 2]>,
    /// Microfacet roughness (`roughconductor`, `roughdielectric`): isotropic `alpha` or
    /// `alpha_u` / `alpha_v`, and the distribution ("beckmann" or "ggx").
    alpha: Option<f32>,
    alpha_u: Option<f32>,
    alpha_v: Option<f32>,
    distribution: Option<String>,
    /// Conductors: complex index eta + i k per channel, or a named `metal`.
    eta: Option<[f32; 3]>,
    k: Option<[f32; 3]>,
    metal: Option<String>,
}

/// One material table and where it stands in the file, for its errors.
struct Table<'a> {
    cx: &'a Spans<'a>,
    name: &'a str,
    m: &'a MaterialToml,
    span: usize,
}

impl Table<'_> {
    fn err<T>(&self, msg: String) -> InputResult<T> {
        Err(self
            .cx
            .at(self.span, format!("material '{}': {msg}", self.name)))
    }

    /// The reflectance: a bitmap, a checkerboard or the constant `reflectance` (`default`
    /// without one), looked up through `uv_scale` and `uv_offset`.
    fn reflectance(
        &self,
        src: &Source,
        b: &mut SceneBuilder,
        default: [f32; 3],
    ) -> InputResult<Texture> {
        let m = self.m;
        let to_uv = Affine2::from_scale_angle_translation(
            Vec2::from_array(m.uv_scale.unwrap_or([1.0, 1.0])),
            0.0,
            Vec2::from_array(m.uv_offset.unwrap_or([0.0, 0.0])),
        );
        let t = match (&m.texture, m.checkerboard) {
            (Some(_), Some(_)) => return self.err("give texture or checkerboard, not both".into()),
            (Some(t), None) => {
                let p = src.resolve(self.cx.path, t);
                let bytes = b.read(src, &p, Some((self.cx.path, self.cx.line(self.span))))?;
                Texture::bitmap(b.add_texture(Bitmap::decode(&bytes, m.raw, &p)?))
            }
            (None, Some([c0, c1])) => {
                if !check_rgb(c0, Some(1.0)) || !check_rgb(c1, Some(1.0)) {
                    return self.err("checkerboard colours must lie in [0, 1]".into());
                }
                Texture::Checkerboard {
                    color0: Rgb::from_array(c0),
                    color1: Rgb::from_array(c1),
                    to_uv: Affine2::IDENTITY,
                }
            }
            (None, None) => Texture::Constant(Rgb::from_array(m.reflectance.unwrap_or(default))),
        };
        Ok(t.with_to_uv(to_uv))
    }

    /// The microfacet roughness of a `rough*` type (`None` for the smooth ones).
    fn roughness(&self) -> InputResult<Option<Microfacet>> {
        let m = self.m;
        if !m.kind.get_ref().starts_with("rough") {
            return Ok(None);
        }
        let distribution = match m.distribution.as_deref() {
            None | Some("beckmann") => Distribution::Beckmann,
            Some("ggx") => Distribution::Ggx,
            Some(d) => return self.err(format!("distribution '{d}' (expected beckmann or ggx)")),
        };
        let alpha = m.alpha.unwrap_or(0.1);
        let mf = Microfacet {
            distribution,
            alpha_x: m.alpha_u.unwrap_or(alpha),
            alpha_y: m.alpha_v.unwrap_or(alpha),
        };
        if !(mf.alpha_x >= 0.0 && mf.alpha_y >= 0.0 && mf.alpha_x.max(mf.alpha_y).is_finite()) {
            return self.err("alpha must be finite and >= 0".into());
        }
        Ok(Some(mf))
    }

    /// A dielectric's index of refraction (1 would make a rough one vanish).
    fn ior(&self, rough: bool) -> InputResult<f32> {
        let ior = self.m.ior.unwrap_or(1.5);
        if !(ior > 0.0) || !ior.is_finite() || (rough && ior == 1.0) {
            return self.err("ior must be positive (and not 1 when rough)".into());
        }
        Ok(ior)
    }

    /// A conductor's Fresnel term: none given reflects everything; else eta and k, or a
    /// named metal.
    fn fresnel(&self) -> InputResult<ConductorFresnel> {
        let m = self.m;
        Ok(match (m.eta, m.k, &m.metal) {
            (None, None, None) => ConductorFresnel::One,
            (_, _, Some(metal)) if m.eta.is_none() && m.k.is_none() => {
                match ConductorFresnel::named(metal) {
                    Some(f) => f,
                    None => {
                        return self.err(format!(
                            "unknown metal '{metal}' (Au, Ag, Cu, Al, Cr, none)"
                        ));
                    }
                }
            }
            (Some(eta), Some(k), None) if check_rgb(eta, None) && check_rgb(k, None) => {
                ConductorFresnel::Complex {
                    eta: Rgb::from_array(eta),
                    k: Rgb::from_array(k),
                }
            }
            _ => return self.err("give both eta and k (finite, >= 0), or metal, not both".into()),
        })
    }

    fn kind(&self, src: &Source, b: &mut SceneBuilder) -> InputResult<MaterialKind> {
        let m = self.m;
        let roughness = self.roughness()?;
        Ok(match m.kind.get_ref().as_str() {
            "diffuse" => MaterialKind::Diffuse {
                reflectance: self.reflectance(src, b, [0.5; 3])?,
            },
            "mirror" => MaterialKind::mirror(Rgb::from_array(m.reflectance.unwrap_or([1.0; 3]))),
            "conductor" | "roughconductor" => {
                let fresnel = self.fresnel()?;
                MaterialKind::Conductor {
                    reflectance: self.reflectance(src, b, [1.0; 3])?,
                    fresnel,
                    roughness,
                }
            }
            "dielectric" | "roughdielectric" => MaterialKind::Dielectric {
                ior: self.ior(roughness.is_some())?,
                roughness,
            },
            other => {
                return Err(self.cx.at(
                    m.kind.span().start,
                    format!(
                        "material '{}': unknown type '{other}' (expected diffuse, mirror, conductor, roughconductor, dielectric or roughdielectric)",
                        self.name
                    ),
                ));
            }
        })
    }
}

/// The material `name` of the scene `cx`, its textures added to `b`.
pub(super) fn material(
    cx: &Spans,
    src: &Source,
    name: &str,
    m: &Spanned<MaterialToml>,
    b: &mut SceneBuilder,
) -> InputResult<Material> {
    let t = Table {
        cx,
        name,
        m: m.get_ref(),
        span: m.span().start,
    };
    let emission = t.m.emission.unwrap_or([0.0; 3]);
    if !check_rgb(emission, None) {
        return t.err("emission must be finite and non-negative".into());
    }
    if !check_rgb(t.m.reflectance.unwrap_or([0.5; 3]), Some(1.0)) {
        return t.err("reflectance must lie in [0, 1]".into());
    }
    Ok(Material {
        name: name.to_string(),
        kind: t.kind(src, b)?,
        emission: Rgb::from_array(emission),
        emit_both_sides: t.m.emit_both_sides,
        two_sided: true,
    })
}
