//! `mlt info`: what a scene contains and how the renderer will read it (the depth
//! convention above all: our `max_depth` counts bounces, Mitsuba's counts path edges).

use crate::light::Light;
use crate::material::MaterialKind;
use crate::scene::Scene;
use crate::veach::params::{Mutation, MutatorOptions};
use std::fmt::Write;

/// A human-readable summary of `scene`, one fact per line.
pub fn summary(scene: &Scene) -> String {
    let mut out = String::new();
    let mut line = |s: String| {
        let _ = writeln!(out, "{s}");
    };
    line(format!("scene        {}", scene.name));
    line(format!("triangles    {}", scene.triangle_count()));
    let c = &scene.camera_desc;
    line(format!(
        "camera       {}x{}, vertical fov {:.3} deg, {}",
        scene.camera.width,
        scene.camera.height,
        c.fov_y,
        if c.lens_radius > 0.0 {
            format!(
                "thin lens radius {} focused at {}",
                c.lens_radius, c.focus_distance
            )
        } else {
            "pinhole".to_string()
        }
    ));
    line(lights(scene));
    line(materials(scene));
    line(format!("textures     {} bitmaps", scene.textures.len()));
    let d = &scene.defaults;
    line(format!(
        "max_depth    {} bounces (path edges - 1){}",
        d.max_depth,
        d.max_depth_note
            .as_ref()
            .map(|n| format!(": {n}"))
            .unwrap_or_default()
    ));
    line(format!(
        "integrator   {}",
        match (scene.integrator, &scene.integrator_name) {
            (Some(i), Some(n)) => format!("{} (the scene's {n})", i.mode_name()),
            (Some(i), None) => format!("{} (the scene's)", i.mode_name()),
            (None, Some(n)) => format!("none (the scene's {n} is not one of ours)"),
            (None, None) => "none (the scene names none)".to_string(),
        }
    ));
    line(format!("spp          {}", d.spp));
    line(format!("filter       {:?}", d.filter).to_lowercase());
    let f = &scene.features;
    line(format!(
        "features     textures {}, specular {}, glossy {}, thin lens {}, shading normals {}",
        f.textures, f.specular, f.glossy, f.thin_lens, f.shading_normals
    ));
    line(mutations(scene));
    line(format!(
        "bvh          built in {:.1} ms",
        scene.bvh.build_time.as_secs_f64() * 1e3
    ));
    line(format!(
        "scale        world units x {} internally",
        scene.scale
    ));
    out
}

/// The lights by kind.
fn lights(scene: &Scene) -> String {
    let (mut area, mut point, mut env) = (0, 0, 0);
    for l in &scene.lights.lights {
        match l {
            Light::Area(_) => area += 1,
            Light::Point(_) => point += 1,
            Light::Constant(_) => env += 1,
        }
    }
    format!("lights       {area} emissive triangles, {point} point, {env} environment")
}

/// The materials by kind.
fn materials(scene: &Scene) -> String {
    let mut kinds: std::collections::BTreeMap<&str, usize> = Default::default();
    for m in &scene.materials {
        let k = match m.kind {
            MaterialKind::Diffuse { .. } => "diffuse",
            MaterialKind::Conductor {
                roughness: Some(_), ..
            } => "roughconductor",
            MaterialKind::Conductor { .. } => "conductor",
            MaterialKind::Dielectric {
                roughness: Some(_), ..
            } => "roughdielectric",
            MaterialKind::Dielectric { .. } => "dielectric",
        };
        *kinds.entry(k).or_default() += 1;
    }
    let counted: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
    format!(
        "materials    {} ({})",
        scene.materials.len(),
        counted.join(", ")
    )
}

/// Which path-space mutations (Veach's and the manifold perturbation) can ever apply at the
/// scene's depth (the others are switched off at the start of a veach or fused render;
/// fused adds the primary-sample step `pss`, which applies everywhere).
fn mutations(scene: &Scene) -> String {
    let defaults = crate::veach::VeachSettings::default().options();
    let applies = |m: &Mutation, o: MutatorOptions| m.applies(scene, scene.defaults.max_depth, o);
    let (on, off): (Vec<_>, Vec<_>) = Mutation::VEACH
        .iter()
        .chain(&[Mutation::Manifold])
        .partition(|&&m| applies(&m, defaults));
    let names = |v: &[&Mutation]| v.iter().map(|m| m.name()).collect::<Vec<_>>().join(", ");
    let toggled = MutatorOptions {
        manifold_glossy: !defaults.manifold_glossy,
        ..defaults
    };
    // Where only the glossy vertices make the manifold perturbation apply, say which flag.
    let glossy_only =
        applies(&Mutation::Manifold, defaults) != applies(&Mutation::Manifold, toggled);
    let note = match (glossy_only, defaults.manifold_glossy) {
        (false, _) => "",
        (true, true) => "; manifold through glossy vertices only (--manifold-glossy off: never)",
        (true, false) => "; manifold applies with --manifold-glossy on",
    };
    format!(
        "mutations    veach: {}{}{note}",
        names(&on),
        if off.is_empty() {
            String::new()
        } else {
            format!(" (never apply here: {})", names(&off))
        },
    )
}
