//! The lens subpath mutation (Veach thesis 11.4.4): replace the lens subpath of the form
//! (D|L) S* E, from the lens down to its first non-delta vertex, with a new one cast through
//! a fresh raster position, following specular bounces (lobes chosen by sampling) to the
//! first non-delta vertex, and join it to the kept vertex before.
//!
//! T treats the raster position as uniform over the window (its constant density cancels).
//! That holds only if each proposal's point is uniform *and independent of the chain's
//! past*: a per-chain low-discrepancy sequence is not (consecutive proposals are a fixed
//! translation apart, the kernel is not reversible, and the floor under a square light came
//! out 24% bright). [`lattice_point`] keeps stratification in a form that leaves f
//! invariant: chain j's i-th point is a rank-1 lattice point j g shifted by s_i, a fresh
//! uniform shift per proposal index shared by all chains. For one chain the points are
//! independent and uniform (s_i is new each time), so every step is Metropolis-Hastings
//! with the T it uses; across the chains, the i-th points of all chains form one shifted
//! lattice, which spreads them over the image (papers/veach-mlt.md, "Lens subpath points").

use super::Outcome;
use super::local::{ChainRng, MutationContext, Replaced};
use super::mutator::Mutator;
use super::params::{Mutation, MutatorOptions};
use super::state::{Regen, VeachPath, as_light_endpoint, normalized};
use crate::bsdf::TransportMode;
use crate::color::luminance_f64;
use crate::path::VertexKind;
use crate::path::connect::unoccluded;
use crate::sampler::{Sampler, hash_u64};
use crate::scene::Scene;
use glam::Vec2;

/// The R2 sequence's increments (Roberts 2018: powers of the plastic number's inverse) in
/// 0.64 fixed point: the generator g of a rank-1 lattice over the chains that stays well
/// spread for any number of chains, computed exactly in integers.
const R2: [u64; 2] = [
    (0.754_877_666_246_692_7 * 18_446_744_073_709_551_616.0) as u64,
    (0.569_840_290_998_053_3 * 18_446_744_073_709_551_616.0) as u64,
];

/// How the lens subpath mutation draws its raster points (`--lens-subpath-points`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum LensPoints {
    /// Chain j's i-th point is frac(s_i + j g): uniform and independent per chain,
    /// stratified across the chains ([`lattice_point`]).
    #[default]
    Stratified,
    /// A fresh uniform point from the chain's own random numbers.
    Uniform,
}

/// Point `index` of chain `chain` under run seed `seed`: frac(s_index + chain g), with
/// s_index uniform in [0, 1)^2 from a hash of (seed, index) alone. Its density is 1 on the
/// unit square and it is independent of every earlier point of the same chain.
pub fn lattice_point(seed: u64, chain: u64, index: u64) -> Vec2 {
    let s = [
        hash_u64(&[seed, 0x1E25, index, 0]),
        hash_u64(&[seed, 0x1E25, index, 1]),
    ];
    let unit = |s: u64, a: u64| {
        let v = s.wrapping_add(chain.wrapping_mul(a));
        ((v >> 40) as f32) * (1.0 / (1u64 << 24) as f32)
    };
    Vec2::new(unit(s[0], R2[0]), unit(s[1], R2[1]))
}

/// The form the mutation needs, (D|L) S* E with the vertex before (D|L) not delta (the new
/// subpath is joined to it): the index e of the (D|L) vertex.
pub fn form(x: &VeachPath) -> Option<usize> {
    let n = x.len();
    let e = n - 2 - x.specular_run_down(n - 2);
    (e == 0 || !x.delta[e - 1]).then_some(e)
}

/// Lens subpath mutation; `u` is the chain's next raster point in [0, 1)^2 (uniform and
/// independent of the chain's past: [`LensPoints`]).
pub fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath, u: Vec2) -> Outcome {
    let n = x.len();
    let Some(e) = form(x) else {
        return Outcome::NotApplicable;
    };
    if !new_lens_subpath(ctx, x, y, e, u) {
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
        Some(q) if luminance_f64(kept * q) > 0.0 => luminance_f64(qy) / luminance_f64(kept * q),
        _ => 0.0,
    };
    y.color = color;
    ctx.replaced = Replaced {
        l: e as isize - 1,
        m: n,
        m_y: ny,
        kd: 0,
        ka: 0,
    };
    Outcome::Proposed { ratio: a }
}

/// Cast the new lens subpath through raster point `u` (window coordinates in [0, 1)^2),
/// following delta bounces to the first non-delta vertex, and put x_0..x_{e-1} and it in
/// `y`; false when it is lost (escapes, is absorbed, or would make the path too long).
fn new_lens_subpath(
    ctx: &mut MutationContext,
    x: &VeachPath,
    y: &mut VeachPath,
    e: usize,
    u: Vec2,
) -> bool {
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
    ok
}

/// Where one chain's lens subpath mutations take their raster points.
#[derive(Clone, Copy, Debug)]
pub struct LensCursor {
    pub points: LensPoints,
    /// The run's seed and the chain's number: its place in the lattice.
    pub seed: u64,
    pub chain: u64,
    /// Lens subpath proposals made so far (the lattice's shift index).
    pub index: u64,
}

impl LensCursor {
    /// The next raster point in [0, 1)^2.
    pub fn next(&mut self, rng: &mut ChainRng) -> Vec2 {
        match self.points {
            LensPoints::Stratified => {
                let u = lattice_point(self.seed, self.chain, self.index);
                self.index += 1;
                u
            }
            LensPoints::Uniform => Vec2::new(rng.uniform(), rng.uniform()),
        }
    }
}

/// The lens subpath mutation as a [`Mutator`]: it applies to every path in every scene
/// (a path whose lens subpath cannot be replaced is rejected by [`form`]).
pub struct LensSubpath;

impl Mutator for LensSubpath {
    const KIND: Mutation = Mutation::LensSubpath;
    fn applies(_: &Scene, _: u32, _: MutatorOptions) -> bool {
        true
    }
    fn suitable(x: &VeachPath, _: MutatorOptions) -> bool {
        form(x).is_some()
    }
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        let u = ctx.lens.next(ctx.rng);
        propose(ctx, x, y, u)
    }
}
