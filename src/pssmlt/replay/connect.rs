//! The connection of strategy (s, t) over a [`Real`]: [`crate::path::connect::connect`]'s
//! four cases (s = 0: the camera walk hit the light; t = 1: a lens point sampled; s = 1: a
//! light point sampled; both subpaths joined), from the connection stream's numbers.

use super::vertex::{RVertex, geometry};
use super::{Context, Fixed, Reader, light_point};
use crate::autodiff::{Real, V3};
use crate::bsdf::TransportMode;
use crate::path::VertexKind;
use crate::sampler::Stream;

/// 1 where the emitter sends light towards `to`, else 0 (its radiance is in beta).
fn emits<T: Real>(ctx: &Context, v: &RVertex<T>, to: &RVertex<T>) -> T {
    let e = v.le(ctx.scene, to);
    T::c(if e.x.value() + e.y.value() + e.z.value() > 0.0 {
        1.0
    } else {
        0.0
    })
}

/// The unweighted contribution C*_{s,t} and the endpoint the strategy sampled.
pub fn connect<T: Real>(
    ctx: &Context,
    x: &Fixed,
    r: &mut Reader,
    light: &[RVertex<T>],
    cam: &[RVertex<T>],
) -> Option<(V3<T>, Option<RVertex<T>>)> {
    let (s, t) = (x.s, x.t);
    if s == 0 {
        let pt = &cam[t - 1];
        if !pt.is_emitter() {
            return None;
        }
        return Some((pt.beta.mul_elem(pt.le(ctx.scene, &cam[t - 2])), None));
    }
    if t == 1 {
        return to_lens(ctx, r, light, s);
    }
    if s == 1 {
        let pt = &cam[t - 1];
        if !pt.connectible() {
            return None;
        }
        r.skip(Stream::Connection, 1);
        let y = x.sampled.as_ref()?;
        let point = y.kind == VertexKind::AreaLight;
        let y0 = light_point(ctx.scene, y.light, r.pair(Stream::Connection, point)?)?;
        let f = pt.f(&cam[t - 2], &y0, TransportMode::Radiance);
        let l = pt.beta.mul_elem(f).mul_elem(y0.beta) * (emits(ctx, &y0, pt) * geometry(pt, &y0));
        return Some((l, Some(y0)));
    }
    let (qs, pt) = (&light[s - 1], &cam[t - 1]);
    if !qs.connectible() || !pt.connectible() {
        return None;
    }
    let l = qs
        .beta
        .mul_elem(qs.f(&light[s - 2], pt, TransportMode::Importance))
        .mul_elem(pt.f(&cam[t - 2], qs, TransportMode::Radiance))
        .mul_elem(pt.beta)
        * geometry(qs, pt);
    Some((l, None))
}

/// t = 1: the lens point from the connection stream, We over its density at y_{s-1}
/// ([`crate::camera::Camera::sample_wi`]).
fn to_lens<T: Real>(
    ctx: &Context,
    r: &mut Reader,
    light: &[RVertex<T>],
    s: usize,
) -> Option<(V3<T>, Option<RVertex<T>>)> {
    let camera = &ctx.scene.camera;
    let qs = light[s - 1];
    if !qs.connectible() {
        return None;
    }
    let p_lens = camera.sample_lens_r(r.pair(Stream::Connection, !camera.is_pinhole())?);
    let to = p_lens - qs.p;
    let dist2 = to.length_squared();
    let wi = to * dist2.sqrt().recip();
    let we = camera.we_r(p_lens, -wi, ctx.window.margin);
    let n = V3::from_vec3(camera.frame.n);
    let pdf = dist2 / (wi.dot(n).abs() * T::c(camera.lens_area as f64));
    let z = RVertex::endpoint(
        VertexKind::Camera,
        u32::MAX,
        p_lens,
        n,
        V3::splat(we / pdf),
        T::c(0.0),
    );
    let f = if s == 1 {
        V3::splat(emits(ctx, &qs, &z))
    } else {
        qs.f(&light[s - 2], &z, TransportMode::Importance)
    };
    let l = qs.beta.mul_elem(f).mul_elem(z.beta) * qs.ns.dot(wi).abs();
    Some((l, Some(z)))
}
