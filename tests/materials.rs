//! Materials and textures as the scene formats give them: the native TOML types
//! (`conductor`, `roughconductor`, `roughdielectric`, checkerboards, uv transforms) and the
//! Mitsuba BSDFs and textures, with their errors; and the texture lookups themselves.

mod common;

use common::*;
use glam::{Affine2, Vec2};
use mlt::bsdf::{Bsdf, ConductorFresnel, Distribution, Microfacet};
use mlt::color::Rgb;
use mlt::material::MaterialKind;
use mlt::scene::Scene;
use mlt::scene::mitsuba::parse_scene as parse_xml;
use mlt::scene::source::Source;
use mlt::scene::toml::parse_scene;
use mlt::texture::Texture;

const CAMERA: &str =
    "[camera]\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 40\nwidth = 8\nheight = 8\n";

fn toml_scene(materials: &str) -> Result<Scene, String> {
    let text = format!(
        "{CAMERA}\n{materials}\n[materials.lamp]\ntype = \"diffuse\"\nemission = [1, 1, 1]\n\n[[shape]]\nobj = \"furnace.obj\"\nmaterial = \"lamp\"\n"
    );
    parse_scene(&text, &scenes_dir().join("m.toml"), &Source::Disk).map_err(|e| e.to_string())
}

fn kind(scene: &Scene, name: &str) -> MaterialKind {
    scene
        .materials
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no material {name}"))
        .kind
}

#[test]
fn native_rough_materials() {
    let s = toml_scene(
        "[materials.a]\ntype = \"roughconductor\"\ndistribution = \"ggx\"\nalpha = 0.2\nmetal = \"Cu\"\n\
         [materials.b]\ntype = \"roughconductor\"\nalpha_u = 0.1\nalpha_v = 0.3\neta = [0.2, 0.9, 1.1]\nk = [3.9, 2.4, 2.1]\nreflectance = [0.5, 0.5, 0.5]\n\
         [materials.c]\ntype = \"roughdielectric\"\nior = 1.33\nalpha = 0.05\n\
         [materials.d]\ntype = \"conductor\"\n\
         [materials.e]\ntype = \"diffuse\"\ncheckerboard = [[0.8, 0.8, 0.8], [0.2, 0.2, 0.2]]\nuv_scale = [4, 2]\n",
    )
    .unwrap();
    assert_eq!(
        kind(&s, "a"),
        MaterialKind::Conductor {
            reflectance: Texture::Constant(Rgb::ONE),
            fresnel: ConductorFresnel::named("Cu").unwrap(),
            roughness: Some(Microfacet::isotropic(Distribution::Ggx, 0.2)),
        }
    );
    let MaterialKind::Conductor {
        reflectance,
        fresnel: ConductorFresnel::Complex { eta, k },
        roughness: Some(mf),
    } = kind(&s, "b")
    else {
        panic!("b is a rough conductor with eta and k");
    };
    assert_eq!(reflectance, Texture::Constant(Rgb::splat(0.5)));
    assert_eq!((eta, k), (Rgb::new(0.2, 0.9, 1.1), Rgb::new(3.9, 2.4, 2.1)));
    assert_eq!(mf.distribution, Distribution::Beckmann, "the default");
    assert_eq!((mf.alpha_x, mf.alpha_y), (0.1, 0.3));
    assert_eq!(
        kind(&s, "c"),
        MaterialKind::Dielectric {
            ior: 1.33,
            roughness: Some(Microfacet::isotropic(Distribution::Beckmann, 0.05)),
        }
    );
    assert_eq!(kind(&s, "d"), MaterialKind::mirror(Rgb::ONE));
    let MaterialKind::Diffuse { reflectance } = kind(&s, "e") else {
        panic!("e is diffuse");
    };
    // uv_scale [4, 2]: u = 0.1 lands at 0.4 (low half), 0.2 at 0.8 (high half).
    let t = &s.textures;
    assert_eq!(
        reflectance.eval(Vec2::new(0.1, 0.1), t),
        Rgb::splat(0.8),
        "low u, low v"
    );
    assert_eq!(
        reflectance.eval(Vec2::new(0.2, 0.1), t),
        Rgb::splat(0.2),
        "high u, low v"
    );
    assert_eq!(
        reflectance.eval(Vec2::new(0.2, 0.3), t),
        Rgb::splat(0.8),
        "high u, high v"
    );
    // The material's BSDF at a point picks the rough lobe, and the smooth one below 1e-3.
    let m = s.materials.iter().find(|m| m.name == "c").unwrap();
    assert!(matches!(
        m.bsdf(Vec2::ZERO, t),
        Bsdf::RoughDielectric { .. }
    ));
}

#[test]
fn native_material_errors_name_the_line() {
    for (text, what) in [
        (
            "[materials.a]\ntype = \"roughconductor\"\nmetal = \"Pt\"\n",
            "unknown metal 'Pt'",
        ),
        (
            "[materials.a]\ntype = \"roughconductor\"\ndistribution = \"phong\"\n",
            "distribution 'phong'",
        ),
        (
            "[materials.a]\ntype = \"conductor\"\neta = [1, 1, 1]\n",
            "give both eta and k",
        ),
        (
            "[materials.a]\ntype = \"roughdielectric\"\nior = 1.0\n",
            "not 1 when rough",
        ),
        (
            "[materials.a]\ntype = \"diffuse\"\ncheckerboard = [[2, 0, 0], [0, 0, 0]]\n",
            "checkerboard colours",
        ),
        (
            "[materials.a]\ntype = \"plastic\"\n",
            "unknown type 'plastic'",
        ),
    ] {
        let e = toml_scene(text).err().expect("an error");
        assert!(e.contains("m.toml:") && e.contains(what), "{e}");
    }
}

fn xml_scene(body: &str) -> (Scene, Vec<String>) {
    let text = format!(
        r#"<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
  </sensor>
  {body}
  <shape type="rectangle"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
</scene>"#
    );
    parse_xml(&text, &scenes_dir().join("m.xml"), &Source::Disk, &[]).expect("scene loads")
}

#[test]
fn mitsuba_rough_materials_and_textures() {
    let (s, warnings) = xml_scene(
        r#"<bsdf type="roughconductor" id="floor">
    <float name="alpha" value="0.1"/><string name="distribution" value="ggx"/>
    <texture name="specular_reflectance" type="checkerboard">
      <rgb name="color0" value="0.8"/><rgb name="color1" value="0.2"/>
      <transform name="to_uv"><scale x="20" y="80"/></transform>
    </texture>
    <rgb name="eta" value="1.65746, 0.880369, 0.521229"/><rgb name="k" value="9.22387, 6.26952, 4.837"/>
  </bsdf>
  <bsdf type="roughdielectric" id="frost"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.2"/>
    <float name="int_ior" value="1.5"/><float name="ext_ior" value="1.0"/></bsdf>
  <bsdf type="conductor" id="gold"><string name="material" value="Au"/><float name="ext_eta" value="1.5"/></bsdf>
  <shape type="cube"><ref id="floor"/></shape>
  <shape type="cube"><ref id="frost"/></shape>
  <shape type="cube"><ref id="gold"/></shape>"#,
    );
    assert!(warnings.is_empty(), "{warnings:?}");
    let MaterialKind::Conductor {
        reflectance,
        fresnel,
        roughness: Some(mf),
    } = kind(&s, "floor")
    else {
        panic!("floor is a rough conductor");
    };
    assert_eq!(mf, Microfacet::isotropic(Distribution::Ggx, 0.1));
    assert_eq!(fresnel, ConductorFresnel::named("Al").unwrap());
    assert_eq!(
        reflectance,
        Texture::Checkerboard {
            color0: Rgb::splat(0.8),
            color1: Rgb::splat(0.2),
            to_uv: Affine2::from_scale(Vec2::new(20.0, 80.0)),
        }
    );
    let MaterialKind::Dielectric {
        ior,
        roughness: Some(mf),
    } = kind(&s, "frost")
    else {
        panic!("frost is a rough dielectric");
    };
    assert_eq!((ior, mf.alpha_x, mf.alpha_y), (1.5, 0.1, 0.2));
    assert_eq!(mf.distribution, Distribution::Beckmann, "Mitsuba's default");
    assert_eq!(
        kind(&s, "gold"),
        MaterialKind::Conductor {
            reflectance: Texture::Constant(Rgb::ONE),
            fresnel: ConductorFresnel::named("Au").unwrap().relative_to(1.5),
            roughness: None,
        }
    );
}

#[test]
fn mitsuba_unsupported_texture_and_material_warn() {
    let (s, warnings) = xml_scene(
        r#"<bsdf type="diffuse" id="a"><texture name="reflectance" type="mesh_attribute"/></bsdf>
  <bsdf type="conductor" id="b"><string name="material" value="Unobtainium"/></bsdf>
  <shape type="cube"><ref id="a"/></shape>
  <shape type="cube"><ref id="b"/></shape>"#,
    );
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(warnings[0].contains("m.xml:") && warnings[0].contains("mesh_attribute"));
    assert!(warnings[1].contains("Unobtainium") && warnings[1].contains("mirror"));
    assert_eq!(kind(&s, "b"), MaterialKind::mirror(Rgb::ONE));
}

/// A bitmap's uv transform applies before the lookup (a 2 x 1 image, left red, right blue).
#[test]
fn bitmap_to_uv() {
    let dir = temp_dir("bitmap_to_uv");
    let p = dir.join("rb.png");
    let mut img = image::RgbImage::new(2, 1);
    img.put_pixel(0, 0, image::Rgb([255, 0, 0]));
    img.put_pixel(1, 0, image::Rgb([0, 0, 255]));
    img.save(&p).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let bm = mlt::texture::Bitmap::decode(&bytes, false, &p).unwrap();
    let t = Texture::bitmap(0).with_to_uv(Affine2::from_scale(Vec2::new(0.5, 1.0)));
    // u = 0.5 becomes 0.25: the centre of the left (red) texel.
    assert_eq!(
        t.eval(Vec2::new(0.5, 0.5), std::slice::from_ref(&bm)),
        Rgb::new(1.0, 0.0, 0.0)
    );
    assert_eq!(
        Texture::bitmap(0).eval(Vec2::new(0.75, 0.5), &[bm]),
        Rgb::new(0.0, 0.0, 1.0)
    );
}

/// Anisotropic roughness follows dp/du: on a rectangle whose u runs along world +x, rotated
/// 90 degrees about its normal, the shading frame's first axis turns with it (isotropic
/// materials keep the plain frame of the normal).
#[test]
fn anisotropic_frame_follows_dpdu() {
    for (angle, expect) in [(0.0f32, glam::Vec3::X), (90.0, glam::Vec3::Y)] {
        let text = format!(
            "{CAMERA}\n[materials.brushed]\ntype = \"roughconductor\"\nalpha_u = 0.05\nalpha_v = 0.3\n\
             [materials.lamp]\ntype = \"diffuse\"\nemission = [1, 1, 1]\n\n\
             [[shape]]\nobj = \"../tests/data/rectangle.obj\"\nmaterial = \"brushed\"\n\
             transform = {{ rotate = [0, 0, 1, {angle}] }}\n\n\
             [[shape]]\nobj = \"furnace.obj\"\nmaterial = \"lamp\"\ntransform = {{ scale = 10.0 }}\n"
        );
        let s = parse_scene(&text, &scenes_dir().join("m.toml"), &Source::Disk).unwrap();
        let ray = mlt::geometry::Ray::new(
            glam::Vec3::new(0.1, 0.2, 1.0) * s.scale,
            glam::Vec3::new(0.0, 0.0, -1.0),
        );
        let hit = s.intersect(&ray).expect("the ray hits the rectangle");
        let b = s.bsdf(&hit);
        assert!(b.bsdf.is_anisotropic());
        assert!(
            (b.shading.s - expect).length() < 1e-4,
            "rotate {angle}: s = {}",
            b.shading.s
        );
        assert!((b.shading.n - glam::Vec3::Z).length() < 1e-6);
    }
}
