//! The lens subpath mutation (Veach thesis 11.4.4): replace the lens subpath of the form
//! (D|L) S* E, from the lens down to its first non-delta vertex, with a new one cast through
//! a fresh raster position, following specular bounces (lobes chosen by sampling) to the
//! first non-delta vertex, and join it to the kept vertex before. Raster positions come from
//! a per-chain stratified sequence so that every pixel receives its share of samples (Veach
//! treats them as uniform in T, as here: the window's density is a constant that cancels).

use super::Outcome;
use super::local::{Ctx, Record};
use super::path::{Regen, VeachPath, as_light_endpoint, lum, normalized};
use crate::bsdf::TransportMode;
use crate::path::VertexKind;
use crate::path::connect::unoccluded;
use crate::sampler::Sampler;
use glam::Vec2;

/// The R2 sequence's increments (Roberts 2018: powers of the plastic number's inverse) in
/// 0.64 fixed point: a rank-1 lattice that stays well stratified for any prefix length,
/// computed exactly (an f32 product would lose the fraction after a few million points).
const R2: [u64; 2] = [
    (0.754_877_666_246_692_7 * 18_446_744_073_709_551_616.0) as u64,
    (0.569_840_290_998_053_3 * 18_446_744_073_709_551_616.0) as u64,
];

/// Point `index` of a chain's stratified raster sequence with random `shift` in [0, 1)^2.
pub fn stratified(shift: Vec2, index: u64) -> Vec2 {
    let unit = |s: f32, a: u64| {
        let fixed = ((s as f64) * 18_446_744_073_709_551_616.0) as u64;
        let v = fixed.wrapping_add(index.wrapping_mul(a));
        ((v >> 40) as f32) * (1.0 / (1u64 << 24) as f32)
    };
    Vec2::new(unit(shift.x, R2[0]), unit(shift.y, R2[1]))
}

/// Lens subpath mutation; `u` is the chain's next stratified point in [0, 1)^2.
pub fn propose(ctx: &mut Ctx, x: &VeachPath, y: &mut VeachPath, u: Vec2) -> Outcome {
    let n = x.len();
    let e = n - 2 - x.specular_run_down(n - 2);
    if e >= 1 && x.delta[e - 1] {
        return Outcome::NotApplicable;
    }
    let cam = &ctx.scene.camera;
    let lens = crate::path::Vertex::camera(cam.sample_lens(ctx.rng.next_2d()), cam.frame.n);
    let mut ray = cam.ray_from_lens(lens.p, ctx.window.raster(u));
    let mut eye = std::mem::take(ctx.eye);
    eye.clear();
    eye.push(lens);
    let ok = loop {
        // Stop where the path would exceed its longest length.
        if e + eye.len() > ctx.max_edges {
            break false;
        }
        let Some(v) = ctx.trace(&ray, e == 0) else {
            break false;
        };
        eye.push(v);
        match v.bsdf {
            Some(b) if b.is_delta() => {
                let wo = -ray.d;
                match b.sample(
                    wo,
                    ctx.rng.uniform(),
                    ctx.rng.next_2d(),
                    TransportMode::Radiance,
                ) {
                    Some(s) => ray = v.spawn_point().spawn(s.wi),
                    None => break false,
                }
            }
            _ => break true,
        }
    };
    if ok {
        y.x.clear();
        y.x.extend_from_slice(&x.x[..e]);
        y.x.extend(eye.iter().rev());
    }
    *ctx.eye = eye;
    if !ok {
        return Outcome::Rejected;
    }
    let ny = y.len();
    if ny - 1 < ctx.min_edges || ny - 1 > ctx.max_edges {
        return Outcome::Rejected;
    }
    if e == 0 {
        match as_light_endpoint(&y.x[0]) {
            Some(v) => y.x[0] = v,
            None => return Outcome::Rejected,
        }
    } else if y.x[e].kind == VertexKind::Environment {
        return Outcome::Rejected;
    }
    if !y.update(ctx.scene, ctx.margin(), ctx.pdfs) {
        return Outcome::Rejected;
    }
    let c = e as isize - 1;
    if !y.connectible(e) || (e >= 1 && !unoccluded(ctx.scene, &y.x[e - 1], &y.x[e], ctx.counters)) {
        return Outcome::Rejected;
    }
    let kept = x.kept_chroma([0..e.saturating_sub(1), n..n]);
    let qy = match y.run_contribution(e, ny as isize - 1, c, Regen::Sampled, &[]) {
        Some(q) => kept * q,
        None => return Outcome::Rejected,
    };
    let Some(color) = normalized(qy) else {
        return Outcome::Rejected;
    };
    let a = match x.run_contribution(e, n as isize - 1, c, Regen::Sampled, &[]) {
        Some(q) if lum(kept * q) > 0.0 => (lum(qy) / lum(kept * q)).min(1.0),
        _ => 0.0,
    };
    y.color = color;
    ctx.record = Record {
        l: e as isize - 1,
        m: n,
        m_y: ny,
        kd: 0,
        ka: 0,
    };
    Outcome::Proposed { a }
}
