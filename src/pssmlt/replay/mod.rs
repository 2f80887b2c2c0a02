//! mmlt's target F(u) = n_k w_s C*_s (Hachisuka et al. 2014) replayed over any [`Real`],
//! with the discrete choices of the path the renderer made from u held fixed: the
//! triangles hit, the lobes, the light, the strategy (issue 30, `papers/h2mc.md`). As f64
//! it is the renderer's value to rounding (`tests/replay.rs`); as [`Dual2`] it gives the
//! gradient and Hessian of F with respect to the continuous coordinates of u, which is
//! what the H2MC and Langevin small steps shape their proposals with. Visibility is held
//! too: a proposal is always judged by the renderer's own trace.
//!
//! The replay reads the state's numbers in the order [`super::eval::evaluate`] does, per
//! stream (the layout of `veach::technique`):
//!
//! | stream | numbers | variables |
//! |---|---|---|
//! | camera | raster (2), lens (2), (uc, u, u) per bounce | raster when t >= 2; lens on a thin lens; u at non-delta bounces |
//! | connection | strategy; t = 1: lens (2); s = 1, t >= 2: light choice, point (2) | lens (thin lens), light point (area lights) |
//! | light | light choice, point (2), direction (2), (uc, u, u) per bounce | point (area lights, s >= 1 unless s = 1 and t >= 2), direction (s >= 2), u at non-delta bounces |
//!
//! Every other number (a choice, a lobe number, a number the technique ignores) is a
//! constant. The variables are numbered in reading order, camera stream first.

mod buffers;
mod connect;
mod mis;
mod vertex;

pub use buffers::Buffers;

use crate::autodiff::{Dual1, Dual2, Packed, Real, Tri, V3};
use crate::bsdf::TransportMode;
use crate::color::LUMINANCE;
use crate::light::Light;
use crate::metropolis::RasterWindow;
use crate::path::{Vertex, VertexKind};
use crate::sampler::{Explicit, Stream};
use crate::sampling::UNIFORM_SPHERE_PDF;
use crate::scene::Scene;
use mis::mis_weight;
use vertex::RVertex;

/// The path the renderer made from the state: its subpaths (from the chain's scratch), the
/// strategy, and the endpoint the connection sampled.
pub struct Fixed<'a> {
    pub light: &'a [Vertex],
    pub cam: &'a [Vertex],
    pub s: usize,
    pub t: usize,
    pub sampled: Option<Vertex>,
}

/// Where variable i of the replay sits in the state: (stream, index in that stream).
pub type Slot = (Stream, usize);

/// Reads the state's numbers in [`super::eval::evaluate`]'s order, turning the continuous
/// ones into the replay's inputs and recording their slots.
pub(super) struct Reader<'a> {
    u: &'a Explicit,
    cursor: [usize; 3],
    slots: &'a mut Vec<Slot>,
}

impl Reader<'_> {
    fn number(&mut self, s: Stream) -> Option<f64> {
        let i = self.cursor[s as usize];
        self.cursor[s as usize] += 1;
        self.u.stream(s).get(i).map(|&v| v as f64)
    }

    /// A continuous number: the next input.
    pub(super) fn var<T: Real>(&mut self, s: Stream) -> Option<T> {
        let i = self.cursor[s as usize];
        let v = self.number(s)?;
        self.slots.push((s, i));
        Some(T::input(v, self.slots.len() - 1))
    }

    fn var2<T: Real>(&mut self, s: Stream) -> Option<[T; 2]> {
        Some([self.var(s)?, self.var(s)?])
    }

    /// A number held fixed (a choice, or one the technique ignores).
    pub(super) fn skip(&mut self, s: Stream, n: usize) {
        self.cursor[s as usize] += n;
    }

    /// Two numbers, variables when `vary`.
    pub(super) fn pair<T: Real>(&mut self, s: Stream, vary: bool) -> Option<[T; 2]> {
        if vary {
            return self.var2(s);
        }
        let a = self.number(s)?;
        Some([T::c(a), T::c(self.number(s)?)])
    }
}

/// The point and shading normal where the ray (o, d) meets triangle `tri`'s plane, the
/// normal interpolated as [`Scene::surface_hit`] does (flipped to `ng`'s side).
fn hit_triangle<T: Real>(
    scene: &Scene,
    tri: u32,
    ng: glam::Vec3,
    o: V3<T>,
    d: V3<T>,
) -> (V3<T>, V3<T>) {
    let q = scene.positions[tri as usize];
    let p0 = V3::from_vec3(q[0]);
    let n = V3::from_vec3(ng);
    let t = (p0 - o).dot(n) / d.dot(n);
    let p = o + d * t;
    let Some(vn) = scene.attrs[tri as usize].normals.as_ref() else {
        return (p, n);
    };
    let (e1, e2, r) = (
        V3::from_vec3(q[1] - q[0]),
        V3::from_vec3(q[2] - q[0]),
        p - p0,
    );
    let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d20, d21) = (r.dot(e1), r.dot(e2));
    let den = (d00 * d11 - d01 * d01).recip();
    let b1 = (d11 * d20 - d01 * d21) * den;
    let b2 = (d00 * d21 - d01 * d20) * den;
    let b0 = T::c(1.0) - b1 - b2;
    (
        p,
        crate::scene::shading_normal_r(Some(vn), [b0, b1, b2], ng),
    )
}

/// True when the renderer's walk left `v` (arrived from `prev`) towards `next` on the
/// same side of its shading frame: the lobe the replay holds.
fn reflects(prev: &Vertex, v: &Vertex, next: &Vertex) -> bool {
    let n = v.ns;
    (prev.p - v.p).dot(n) * (next.p - v.p).dot(n) > 0.0
}

/// [`crate::path::walk`]'s random walk along the renderer's vertices `fixed[1..]` (the
/// endpoint `path[0]` already placed), from the ray (o, d) with throughput `beta`.
#[allow(clippy::too_many_arguments)]
fn walk<T: Real>(
    scene: &Scene,
    fixed: &[Vertex],
    mut o: V3<T>,
    mut d: V3<T>,
    mut beta: V3<T>,
    mode: TransportMode,
    stream: Stream,
    r: &mut Reader,
    path: &mut Vec<RVertex<T>>,
) -> Option<()> {
    for k in 1..fixed.len() {
        let fv = &fixed[k];
        if fv.kind != VertexKind::Surface {
            return None;
        }
        let (p, ns) = hit_triangle(scene, fv.tri, fv.ng, o, d);
        let mut v = RVertex::surface(scene, fv, p, ns, beta)?;
        let n = path.len();
        let prev = &path[n - 1];
        v.pdf_fwd = prev.pdf(scene, (n >= 2).then(|| &path[n - 2]), &v);
        if n >= 2 {
            let rev = prev.pdf(scene, Some(&v), &path[n - 2]);
            path[n - 2].pdf_rev = rev;
        }
        path.push(v);
        if k + 1 == fixed.len() {
            break;
        }
        r.skip(stream, 1);
        let u = r.pair(stream, !fv.delta)?;
        let reflect = reflects(&fixed[k - 1], fv, &fixed[k + 1]);
        let v = &path[n];
        let (wi, w) = v.bsdf.as_ref()?.sample_held(-d, u, reflect, mode)?;
        beta = beta.mul_elem(w);
        o = v.p;
        d = wi;
    }
    Some(())
}

/// The light endpoint of light `light` at the point its 2-D sample `u` places, with
/// [`Vertex::from_light_point`]'s beta = Le / p and pdf_fwd = p.
pub(super) fn light_point<T: Real>(scene: &Scene, light: u32, u: [T; 2]) -> Option<RVertex<T>> {
    let pmf = scene.lights.pmf(light) as f64;
    match &scene.lights.lights[light as usize] {
        Light::Area(l) => {
            let p = l.at_r(crate::sampling::uniform_triangle_r(u));
            let pdf = pmf / l.area as f64;
            let beta = crate::bsdf::generic::rgb::<T>(l.le).scale(1.0 / pdf);
            let n = V3::from_vec3(l.n);
            Some(RVertex::endpoint(
                VertexKind::AreaLight,
                light,
                p,
                n,
                beta,
                T::c(pdf),
            ))
        }
        Light::Point(l) => {
            let beta = crate::bsdf::generic::rgb::<T>(l.intensity).scale(1.0 / pmf);
            let z = V3::splat(T::c(0.0));
            Some(RVertex::endpoint(
                VertexKind::PointLight,
                light,
                V3::from_vec3(l.p),
                z,
                beta,
                T::c(pmf),
            ))
        }
        Light::Constant(_) => None,
    }
}

/// The first light ray's direction and throughput beta_1 ([`crate::light::LightSet::sample_le`]).
fn light_ray<T: Real>(scene: &Scene, y0: &RVertex<T>, u: [T; 2]) -> Option<(V3<T>, V3<T>)> {
    match &scene.lights.lights[y0.light as usize] {
        Light::Area(l) => {
            let (dir, cos, pdf_dir) = l.sample_dir_r(u)?;
            let w = cos / (y0.pdf_fwd * pdf_dir);
            Some((dir, crate::bsdf::generic::rgb::<T>(l.le) * w))
        }
        Light::Point(l) => {
            let dir = crate::sampling::uniform_sphere_r(u);
            let w = 1.0 / (y0.pdf_fwd.value() * UNIFORM_SPHERE_PDF as f64);
            Some((dir, crate::bsdf::generic::rgb::<T>(l.intensity).scale(w)))
        }
        Light::Constant(_) => None,
    }
}

/// The replay's context: what does not vary.
pub struct Context<'a> {
    pub scene: &'a Scene,
    pub window: &'a RasterWindow,
    pub depth: u32,
}

/// F(u) over `T` for the path `x` the renderer made from `u`, and the slots of its
/// variables (cleared first), the vertices in `bufs`; `None` where the replay cannot
/// follow the path (an environment vertex or light, a lobe the replay finds impossible)
/// or F is zero.
pub fn replay<T: Real>(
    ctx: &Context,
    u: &Explicit,
    x: &Fixed,
    slots: &mut Vec<Slot>,
    bufs: &mut Buffers,
) -> Option<T> {
    slots.clear();
    let (s, t) = (x.s, x.t);
    let n_k = super::eval::strategies_at(ctx.depth);
    if s + t != n_k {
        return None;
    }
    let mut r = Reader {
        u,
        cursor: [0; 3],
        slots,
    };
    let set = bufs.get::<T>();
    let (cam, light) = (&mut set.cam, &mut set.light);
    camera_subpath::<T>(ctx, x, &mut r, cam)?;
    light_subpath::<T>(ctx, x, &mut r, light)?;
    r.skip(Stream::Connection, 1);
    let (l, sampled) = connect::connect(ctx, x, &mut r, light, cam)?;
    if let Some(v) = sampled {
        if v.kind == VertexKind::Camera {
            cam.push(v);
        } else {
            light.push(v);
        }
    }
    let pdfs = (&mut set.p_light, &mut set.p_eye, &mut set.delta);
    let w = mis_weight(ctx.scene, &set.light, &set.cam, s, t, pdfs);
    let lum = l.x * T::c(LUMINANCE[0]) + l.y * T::c(LUMINANCE[1]) + l.z * T::c(LUMINANCE[2]);
    let area = if t >= 2 {
        ctx.window.area_ratio as f64
    } else {
        1.0
    };
    let f = lum * w * T::c(n_k as f64 * area);
    (f.value() > 0.0 && f.value().is_finite()).then_some(f)
}

/// The camera stream: the raster, then (t >= 2) the camera subpath z_0 .. z_{t-1} into
/// `cam`.
fn camera_subpath<T: Real>(
    ctx: &Context,
    x: &Fixed,
    r: &mut Reader,
    cam: &mut Vec<RVertex<T>>,
) -> Option<()> {
    let (scene, window) = (ctx.scene, ctx.window);
    let raster = r.pair::<T>(Stream::Camera, x.t >= 2)?;
    cam.clear();
    if x.t < 2 {
        return Some(());
    }
    let lens = r.pair::<T>(Stream::Camera, !scene.camera.is_pinhole())?;
    let raster = [
        raster[0] * T::c(window.width as f64) - T::c(window.margin as f64),
        raster[1] * T::c(window.height as f64) - T::c(window.margin as f64),
    ];
    let (o, d) = scene.camera.generate_ray_r(raster, lens);
    let one = V3::splat(T::c(1.0));
    let n = V3::from_vec3(scene.camera.frame.n);
    let z0 = RVertex::endpoint(VertexKind::Camera, u32::MAX, o, n, one, T::c(0.0));
    cam.push(z0);
    let mode = TransportMode::Radiance;
    walk(scene, x.cam, o, d, one, mode, Stream::Camera, r, cam)
}

/// The light stream: (s >= 1, unless s = 1 and t >= 2, whose connection resamples y_0) the
/// light subpath y_0 .. y_{s-1} into `light`.
fn light_subpath<T: Real>(
    ctx: &Context,
    x: &Fixed,
    r: &mut Reader,
    light: &mut Vec<RVertex<T>>,
) -> Option<()> {
    let scene = ctx.scene;
    let (s, t) = (x.s, x.t);
    light.clear();
    if s == 1 && t >= 2 {
        r.skip(Stream::Light, 5);
        return Some(());
    }
    if s == 0 {
        return Some(());
    }
    r.skip(Stream::Light, 1);
    let y = &x.light[0];
    let point = y.kind == VertexKind::AreaLight;
    let y0 = light_point(scene, y.light, r.pair(Stream::Light, point)?)?;
    let dir = r.pair::<T>(Stream::Light, s >= 2)?;
    light.push(y0);
    if s >= 2 {
        let (d, beta) = light_ray(scene, &y0, dir)?;
        let mode = TransportMode::Importance;
        walk(scene, x.light, y0.p, d, beta, mode, Stream::Light, r, light)?;
    }
    Some(())
}

/// F and its derivatives with respect to the replay's variables at one state.
#[derive(Clone, Debug, Default)]
pub struct Derivatives {
    /// F(u) (the replay's, which equals the renderer's to rounding).
    pub f: f64,
    /// Where each variable sits in the state.
    pub slots: Vec<Slot>,
    /// The gradient of log F.
    pub g: Vec<f64>,
    /// The Hessian of log F, row-major, `slots.len()` squared (empty when only the
    /// gradient was asked for).
    pub h: Vec<f64>,
    /// The replay's vertices, kept between calls.
    pub bufs: Buffers,
}

/// The most variables [`derivatives`] takes the Hessian in (about a depth-6 path): a
/// [`Dual2<N>`] is 8 (N + 1) (N + 2) / 2 + 8 bytes (its Hessian packed), the replay keeps
/// a few hundred of them on the stack (N = 32, before the packing, overflowed a 2 MiB
/// thread stack), and the cost grows as N^2. A state with more is left to the isotropic
/// step (counted).
pub const MAX_VARIABLES: usize = 16;

/// The most variables [`derivatives`] takes the gradient alone in ([`Dual1`], 8 (N + 1)
/// bytes): a depth-14 path on a thin lens.
pub const MAX_GRADIENT_VARIABLES: usize = 32;

/// Whether [`derivatives`] gives derivatives at `u` of path `x` in at least one variable,
/// from the f64 pass alone (the dual pass follows the same branches): the replay follows
/// the path and its variables, written to `out.slots`, fit [`MAX_VARIABLES`] (with
/// `hessian`) or [`MAX_GRADIENT_VARIABLES`].
pub fn has_derivatives(
    ctx: &Context,
    u: &Explicit,
    x: &Fixed,
    hessian: bool,
    out: &mut Derivatives,
) -> bool {
    let max = if hessian {
        MAX_VARIABLES
    } else {
        MAX_GRADIENT_VARIABLES
    };
    replay::<f64>(ctx, u, x, &mut out.slots, &mut out.bufs).is_some()
        && (1..=max).contains(&out.slots.len())
}

/// log F, its gradient and (with `hessian`) its Hessian at state `u` of path `x`, from one
/// f64 pass (which counts the variables) and one [`Dual2`] (or [`Dual1`]) pass of the
/// smallest size that holds them; `None` where [`replay`] is, beyond [`MAX_VARIABLES`]
/// ([`MAX_GRADIENT_VARIABLES`]), or when `require` is given and the variables are not
/// those slots.
pub fn derivatives(
    ctx: &Context,
    u: &Explicit,
    x: &Fixed,
    require: Option<&[Slot]>,
    hessian: bool,
    out: &mut Derivatives,
) -> Option<()> {
    out.f = replay::<f64>(ctx, u, x, &mut out.slots, &mut out.bufs)?;
    if require.is_some_and(|r| r != out.slots.as_slice()) {
        return None;
    }
    out.g.clear();
    out.h.clear();
    let m = out.slots.len();
    if m == 0 {
        return Some(());
    }
    if !hessian {
        return match m {
            1..=4 => log_gradient::<4>(ctx, u, x, out),
            5..=8 => log_gradient::<8>(ctx, u, x, out),
            9..=12 => log_gradient::<12>(ctx, u, x, out),
            13..=16 => log_gradient::<16>(ctx, u, x, out),
            17..=24 => log_gradient::<24>(ctx, u, x, out),
            25..=32 => log_gradient::<32>(ctx, u, x, out),
            _ => None,
        };
    }
    match m {
        1..=2 => log_derivatives::<2>(ctx, u, x, out),
        3..=4 => log_derivatives::<4>(ctx, u, x, out),
        5..=6 => log_derivatives::<6>(ctx, u, x, out),
        7..=8 => log_derivatives::<8>(ctx, u, x, out),
        9..=10 => log_derivatives::<10>(ctx, u, x, out),
        11..=12 => log_derivatives::<12>(ctx, u, x, out),
        13..=14 => log_derivatives::<14>(ctx, u, x, out),
        15..=16 => log_derivatives::<16>(ctx, u, x, out),
        _ => None,
    }
}

/// The replay over a differentiable `D` for the variables the f64 pass found in `out`.
fn dual_pass<D: Real>(ctx: &Context, u: &Explicit, x: &Fixed, out: &mut Derivatives) -> Option<D> {
    let m = out.slots.len();
    let d = replay::<D>(ctx, u, x, &mut out.slots, &mut out.bufs)?;
    (out.slots.len() == m).then_some(d)
}

/// The [`Dual1<N>`] pass: g = grad F / F.
fn log_gradient<const N: usize>(
    ctx: &Context,
    u: &Explicit,
    x: &Fixed,
    out: &mut Derivatives,
) -> Option<()> {
    let d = dual_pass::<Dual1<N>>(ctx, u, x, out)?;
    let inv = 1.0 / d.v;
    out.g.extend(d.g[..out.slots.len()].iter().map(|g| g * inv));
    Some(())
}

/// The [`Dual2<N>`] pass: g = grad F / F, H = hess F / F - g g^T.
fn log_derivatives<const N: usize>(
    ctx: &Context,
    u: &Explicit,
    x: &Fixed,
    out: &mut Derivatives,
) -> Option<()>
where
    Tri<N>: Packed,
{
    let d = dual_pass::<Dual2<N>>(ctx, u, x, out)?;
    let (m, inv) = (out.slots.len(), 1.0 / d.v);
    out.g.extend(d.g[..m].iter().map(|g| g * inv));
    for i in 0..m {
        for j in 0..m {
            out.h.push(d.hess(i, j) * inv - out.g[i] * out.g[j]);
        }
    }
    Some(())
}
