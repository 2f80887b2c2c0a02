//! Mitsuba BSDFs as materials: `diffuse`, `twosided`, `dielectric`, `roughdielectric`,
//! `conductor`, `roughconductor`; the rest substituted with a warning.

use super::context::Ctx;
use super::texture::TextureSink;
use crate::bsdf::{ConductorFresnel, Distribution, Microfacet};
use crate::color::Rgb;
use crate::error::InputResult;
use crate::material::{Material, MaterialKind};
use roxmltree::Node;

impl<'a> Ctx<'a> {
    /// A BSDF element (or a `<ref>` to one) as a material.
    pub fn bsdf(
        &mut self,
        n: Node<'a, 'a>,
        two_sided: bool,
        sink: &mut TextureSink,
    ) -> InputResult<Material> {
        if n.has_tag_name("ref") {
            let target = self.deref(n, "bsdf")?;
            return self.bsdf(target, two_sided, sink);
        }
        let name = self.attr(n, "id").unwrap_or_else(|| "bsdf".into());
        let kind = self.attr(n, "type").unwrap_or_default();
        let mut m = Material::diffuse(&name, Rgb::splat(0.5));
        m.two_sided = two_sided;
        match kind.as_str() {
            "twosided" => {
                let inner = n
                    .children()
                    .find(|c| c.has_tag_name("bsdf") || c.has_tag_name("ref"))
                    .ok_or_else(|| self.err(n, "twosided needs a nested bsdf"))?;
                return self.bsdf(inner, true, sink);
            }
            "diffuse" => {
                m.kind = MaterialKind::Diffuse {
                    reflectance: self.texture(n, "reflectance", Rgb::splat(0.5), sink)?,
                };
            }
            "dielectric" | "thindielectric" | "roughdielectric" => {
                let int = self.ior(n, "int_ior", 1.5046)?;
                let ext = self.ior(n, "ext_ior", 1.000277)?;
                if kind == "thindielectric" {
                    self.warn(n, "thindielectric rendered as a dielectric interface");
                }
                let roughness = if kind == "roughdielectric" {
                    Some(self.microfacet(n)?)
                } else {
                    None
                };
                let mut ior = int / ext;
                if roughness.is_some() && (ior - 1.0).abs() < 1e-4 {
                    self.warn(
                        n,
                        "roughdielectric with int_ior = ext_ior: rendered as smooth",
                    );
                    ior = 1.0;
                }
                m.kind = MaterialKind::Dielectric {
                    ior,
                    roughness: roughness.filter(|_| ior != 1.0),
                };
            }
            "conductor" | "roughconductor" => {
                let reflectance = self.texture(n, "specular_reflectance", Rgb::ONE, sink)?;
                let roughness = if kind == "roughconductor" {
                    Some(self.microfacet(n)?)
                } else {
                    None
                };
                m.kind = MaterialKind::Conductor {
                    reflectance,
                    fresnel: self.conductor_fresnel(n)?,
                    roughness,
                };
            }
            other => {
                self.warn(
                    n,
                    format!(
                        "bsdf '{other}' is not supported yet: substituted a grey diffuse (0.5)"
                    ),
                );
            }
        }
        Ok(m)
    }

    /// `distribution` (beckmann, ggx) and `alpha`, or `alpha_u` / `alpha_v`.
    fn microfacet(&mut self, n: Node<'a, 'a>) -> InputResult<Microfacet> {
        let distribution = match self
            .prop(n, "distribution")
            .and_then(|p| self.attr(p, "value"))
            .as_deref()
        {
            None | Some("beckmann") => Distribution::Beckmann,
            Some("ggx") => Distribution::Ggx,
            Some(other) => {
                let p = self.prop(n, "distribution").unwrap_or(n);
                return Err(self.err(
                    p,
                    format!("distribution '{other}' is not supported (beckmann, ggx)"),
                ));
            }
        };
        let alpha = self.float(n, "alpha", 0.1)?;
        let alpha_x = self.float(n, "alpha_u", alpha)?;
        let alpha_y = self.float(n, "alpha_v", alpha)?;
        for (a, key) in [(alpha_x, "alpha_u"), (alpha_y, "alpha_v")] {
            if !(a >= 0.0 && a.is_finite()) {
                let p = self.prop(n, key).or(self.prop(n, "alpha")).unwrap_or(n);
                return Err(self.err(p, format!("roughness {a} must be finite and >= 0")));
            }
        }
        if self.prop(n, "sample_visible").is_some() && !self.boolean(n, "sample_visible", true) {
            self.warn(
                n,
                "sample_visible=false ignored: visible normals are always sampled",
            );
        }
        Ok(Microfacet {
            distribution,
            alpha_x,
            alpha_y,
        })
    }

    /// A conductor's complex index: `eta` and `k` as rgb, or a named `material` (a few
    /// common metals, RGB fits of their spectral data; "none" is a perfect mirror, Mitsuba
    /// 3's default). Divided by the exterior index `ext_eta`.
    fn conductor_fresnel(&mut self, n: Node<'a, 'a>) -> InputResult<ConductorFresnel> {
        let ext = self.ior(n, "ext_eta", 1.0)?;
        if self.prop(n, "eta").is_some() || self.prop(n, "k").is_some() {
            let eta = self.rgb(n, "eta", Rgb::ZERO)?;
            let k = self.rgb(n, "k", Rgb::ONE)?;
            return Ok(ConductorFresnel::Complex { eta, k }.relative_to(ext));
        }
        let material = self
            .prop(n, "material")
            .and_then(|p| self.attr(p, "value"))
            .unwrap_or_else(|| "none".into());
        match ConductorFresnel::named(&material) {
            Some(f) => Ok(f.relative_to(ext)),
            None => {
                let p = self.prop(n, "material").unwrap_or(n);
                self.warn(
                    p,
                    format!(
                        "conductor material '{material}' is not tabulated: rendered as a mirror"
                    ),
                );
                Ok(ConductorFresnel::One)
            }
        }
    }

    fn ior(&self, n: Node<'a, 'a>, name: &str, default: f32) -> InputResult<f32> {
        let Some(p) = self.prop(n, name) else {
            return Ok(default);
        };
        let v = self.attr(p, "value").unwrap_or_default();
        let named = match v.trim() {
            "vacuum" => Some(1.0),
            "air" => Some(1.000277),
            "water" => Some(1.333),
            "bk7" => Some(1.5046),
            "glass" => Some(1.5),
            "diamond" => Some(2.419),
            _ => None,
        };
        match named.or_else(|| v.trim().parse().ok()) {
            Some(x) if x > 0.0 => Ok(x),
            _ => Err(self.err(p, format!("'{name}': '{v}' is not an index of refraction"))),
        }
    }
}
