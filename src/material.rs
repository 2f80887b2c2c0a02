//! Materials as stored in the scene: a BSDF kind with its (possibly textured) parameters,
//! and an optional diffuse emission.

use crate::bsdf::{Bsdf, ConductorFresnel, Microfacet};
use crate::color::Rgb;
use crate::texture::{Bitmap, Texture};
use glam::Vec2;

/// The scattering model of a material, before texture lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaterialKind {
    /// Lambertian reflection, f = R / pi.
    Diffuse { reflectance: Texture },
    /// A conductor: smooth (a delta lobe) when `roughness` is `None` or effectively
    /// smooth, else a microfacet BRDF; `reflectance` scales its Fresnel term (Mitsuba's
    /// `specular_reflectance`). A mirror is a smooth conductor with `ConductorFresnel::One`.
    Conductor {
        reflectance: Texture,
        fresnel: ConductorFresnel,
        roughness: Option<Microfacet>,
    },
    /// Dielectric interface with relative index `ior` (inside over outside), smooth or rough.
    Dielectric {
        ior: f32,
        roughness: Option<Microfacet>,
    },
}

impl MaterialKind {
    /// A perfect mirror scaled by `r`.
    pub fn mirror(r: Rgb) -> Self {
        MaterialKind::Conductor {
            reflectance: Texture::Constant(r),
            fresnel: ConductorFresnel::One,
            roughness: None,
        }
    }

    /// A smooth dielectric interface.
    pub fn dielectric(ior: f32) -> Self {
        MaterialKind::Dielectric {
            ior,
            roughness: None,
        }
    }

    /// True when the kind reads a non-constant texture.
    pub fn is_textured(&self) -> bool {
        match self {
            MaterialKind::Diffuse { reflectance } | MaterialKind::Conductor { reflectance, .. } => {
                !reflectance.is_constant()
            }
            MaterialKind::Dielectric { .. } => false,
        }
    }
}

/// A material: how it scatters and what it emits.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub kind: MaterialKind,
    /// Emitted radiance Le (W sr^-1 m^-2 per channel); zero means not a light.
    pub emission: Rgb,
    /// Emit from both sides instead of the front (counter-clockwise) side only.
    pub emit_both_sides: bool,
    /// Scatter on both sides (native materials); false: black from behind (Mitsuba's
    /// BSDFs without `twosided`; dielectrics are always two-sided).
    pub two_sided: bool,
}

impl Material {
    pub fn diffuse(name: &str, r: Rgb) -> Self {
        Self {
            name: name.to_string(),
            kind: MaterialKind::Diffuse {
                reflectance: Texture::Constant(r),
            },
            emission: Rgb::ZERO,
            emit_both_sides: false,
            two_sided: true,
        }
    }

    pub fn is_emissive(&self) -> bool {
        !self.emission.is_black()
    }

    /// Is its BSDF a Dirac delta (a smooth conductor or dielectric)? `None` for diffuse.
    pub fn is_delta(&self) -> Option<bool> {
        let smooth = |m: &Option<Microfacet>| m.is_none_or(|m| m.effectively_smooth());
        match &self.kind {
            MaterialKind::Diffuse { .. } => None,
            MaterialKind::Conductor { roughness, .. }
            | MaterialKind::Dielectric { roughness, .. } => Some(smooth(roughness)),
        }
    }

    /// The BSDF at a surface point with texture coordinates `uv`.
    pub fn bsdf(&self, uv: Vec2, textures: &[Bitmap]) -> Bsdf {
        let rough = |m: Option<Microfacet>| m.filter(|m| !m.effectively_smooth());
        match self.kind {
            MaterialKind::Diffuse { reflectance } => Bsdf::Diffuse {
                r: reflectance.eval(uv, textures),
            },
            MaterialKind::Conductor {
                reflectance,
                fresnel,
                roughness,
            } => {
                let r = reflectance.eval(uv, textures);
                match rough(roughness) {
                    Some(mf) => Bsdf::RoughConductor { r, fresnel, mf },
                    None => Bsdf::Conductor { r, fresnel },
                }
            }
            MaterialKind::Dielectric { ior, roughness } => match rough(roughness) {
                Some(mf) => Bsdf::RoughDielectric { eta: ior, mf },
                None => Bsdf::Dielectric { eta: ior },
            },
        }
    }
}
