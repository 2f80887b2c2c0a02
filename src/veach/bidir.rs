//! The bidirectional mutation (Veach and Guibas 1997; thesis 11.4.2): delete the vertices
//! strictly between x_l and x_m (-1 <= l < m <= k + 1, so that either end, or both, can be
//! regenerated), then add ka - 1 new vertices, l' from the light side and m' from the eye
//! side, joined by a connection.
//!
//! T(x -> y) = pd1[kd] pd2[l | kd] pa1[ka | kd] sum_{l'} (1 / ka) p_{l'}(new vertices): the
//! sum runs over every split that could have produced y (the lecture's worked example), and
//! [`VeachPath::q_sampled`] evaluates f / T from it as a product of per-vertex factors.
//! pd2 importance-samples l from the weights w_{l,m} of the lecture: the factors of the
//! acceptance ratio known before y exists (1 / Q(x) of the deleted run, the unknown
//! factors set to one), mixed with a uniform choice (1/4) so no start is starved.

use super::Outcome;
use super::local::{MutationContext, Replaced};
use super::mutator::Mutator;
use super::params::{LengthPmf, MAX_LENGTH, addition_lengths_for, deletion_lengths};
use super::params::{Mutation, MutatorOptions};
use super::state::{VeachPath, as_light_endpoint, normalized};
use crate::color::luminance_f64;
use crate::path::VertexKind;
use crate::path::connect::unoccluded;
use crate::scene::Scene;

/// Weight of the uniform part of pd2.
const UNIFORM_SHARE: f64 = 0.25;

/// Most deletion starts a path has (l = -1 ..= k + 1 - kd).
const MAX_STARTS: usize = MAX_LENGTH + 3;

/// pd2[l | kd] over l = -1 ..= k + 1 - kd (index l + 1), on the stack: it is built twice
/// per bidirectional proposal (for x, and for y's reverse move).
struct StartPmf {
    p: [f64; MAX_STARTS],
    n: usize,
}

impl StartPmf {
    /// The deletions of `kd` edges possible on `x`, with the lecture's weights. A deletion
    /// of one edge (nothing deleted) must be interior: adding vertices beyond an endpoint
    /// would make the old light or lens vertex a scattering vertex.
    fn new(x: &VeachPath, kd: usize) -> Option<Self> {
        let k = x.len() - 1;
        if kd > k + 2 || k + 3 - kd > MAX_STARTS {
            return None;
        }
        let n = k + 3 - kd;
        let mut p = [0.0f64; MAX_STARTS];
        for (i, wi) in p[..n].iter_mut().enumerate() {
            let l = i as isize - 1;
            if kd == 1 && (l < 0 || l as usize >= k) {
                continue;
            }
            // The reverse move regenerates x's run l+1 ..= m-1; 1 / Q(x) with the unknown
            // discrete factors set to one.
            let a = (l + 1) as usize;
            let b = l + kd as isize - 1;
            if let Some(q) = x.q_sampled(a, b, 1.0) {
                let v = 1.0 / luminance_f64(q);
                if v.is_finite() && v > 0.0 {
                    *wi = v;
                }
            }
        }
        let total: f64 = p[..n].iter().sum();
        let valid = p[..n].iter().filter(|&&v| v > 0.0).count();
        if valid == 0 || !(total > 0.0) {
            return None;
        }
        for v in p[..n].iter_mut().filter(|v| **v > 0.0) {
            *v = UNIFORM_SHARE / valid as f64 + (1.0 - UNIFORM_SHARE) * *v / total;
        }
        Some(Self { p, n })
    }

    fn prob(&self, l: isize) -> f64 {
        self.p[..self.n]
            .get((l + 1) as usize)
            .copied()
            .unwrap_or(0.0)
    }

    fn sample(&self, u: f64) -> isize {
        let mut acc = 0.0;
        let mut last = 0;
        for (i, &p) in self.p[..self.n].iter().enumerate() {
            if p > 0.0 {
                last = i;
                acc += p;
                if u < acc {
                    return i as isize - 1;
                }
            }
        }
        last as isize - 1
    }
}

/// Does deleting `kd` edges after x_l (on a path of `k` edges) take the emitter or the lens?
fn touches_end(l: isize, kd: usize, k: usize) -> bool {
    l == -1 || l + kd as isize == k as isize + 1
}

/// The discrete part of T for deleting `kd` edges at `l` on `x` and adding `ka`.
pub fn discrete(ctx: &MutationContext, x: &VeachPath, kd: usize, l: isize, ka: usize) -> f64 {
    let k = x.len() - 1;
    let (Some(pd1), Some(pd2), Some(pa1)) = (
        deletion_lengths(k + 2),
        StartPmf::new(x, kd),
        addition_lengths_for(kd, k, ctx.min_edges, ctx.max_edges, touches_end(l, kd, k)),
    ) else {
        return 0.0;
    };
    pd1.prob(kd) as f64 * pd2.prob(l) * pa1.prob(ka) as f64
}

/// The bidirectional mutation's choices: delete x_{l+1}..x_{m-1} (`kd` edges) and add `ka`
/// edges, `lp` of the new vertices from the light side and `mp` from the eye side, with
/// the discrete densities of choosing them.
struct Choice {
    kd: usize,
    l: isize,
    m: isize,
    ka: usize,
    lp: usize,
    mp: usize,
    /// pd1(kd) pd2(l) pa1(ka): the discrete part of T(x -> y).
    fwd: f64,
    /// pa1(ka) alone (the whole-path regeneration's estimate of b divides by it).
    pa1: f64,
}

/// Draw the deleted range and the added lengths; `None` when no choice is possible (the
/// path is too long to delete from, or no length can be added within the limits).
fn choose(ctx: &mut MutationContext, x: &VeachPath) -> Option<Choice> {
    let k = x.len() - 1;
    let pd1 = deletion_lengths(k + 2)?;
    let kd = pd1.sample(ctx.rng.uniform());
    let pd2 = StartPmf::new(x, kd)?;
    let l = pd2.sample(ctx.rng.uniform_f64());
    let endpoint = touches_end(l, kd, k);
    let pa1: LengthPmf = addition_lengths_for(kd, k, ctx.min_edges, ctx.max_edges, endpoint)?;
    let ka = pa1.sample(ctx.rng.uniform());
    let lp = ((ctx.rng.uniform() * ka as f32) as usize).min(ka - 1);
    Some(Choice {
        kd,
        l,
        m: l + kd as isize,
        ka,
        lp,
        mp: ka - 1 - lp,
        fwd: pd1.prob(kd) as f64 * pd2.prob(l) * pa1.prob(ka) as f64,
        pa1: pa1.prob(ka) as f64,
    })
}

/// Propose y from x; on [`Outcome::Proposed`] `y` holds the new path.
pub fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let k = x.len() - 1;
    // The draws of `choose` happen in this order whatever the outcome (the chain's random
    // numbers): kd, l, ka, then the split lp, before the whole-path test below.
    let Some(c) = choose(ctx, x) else {
        return Outcome::NotApplicable;
    };
    // Deleting every vertex (l = -1, m = k + 1) regenerates y independently of x given ka:
    // an independent sample of b, counted whatever becomes of it (0 if it is lost).
    let whole = c.l == -1 && c.m as usize == k + 1;
    if whole {
        ctx.b_sample = Some(0.0);
    }
    // Recorded before the attempt can fail: tests count attempts per parameter set.
    ctx.replaced = Replaced {
        l: c.l,
        m: c.m as usize,
        m_y: (c.l + c.ka as isize) as usize,
        kd: c.kd,
        ka: c.ka,
    };
    let outcome = new_vertices(ctx, x, y, &c);
    let Outcome::Proposed { .. } = outcome else {
        return outcome;
    };
    acceptance(ctx, x, y, &c, whole)
}

/// Sample the new vertices: lp from the kept light-side prefix x_0..x_l, mp from x_m (or a
/// new lens point when m = k + 1), and join them ([`assemble`]).
fn new_vertices(
    ctx: &mut MutationContext,
    x: &VeachPath,
    y: &mut VeachPath,
    c: &Choice,
) -> Outcome {
    let k = x.len() - 1;
    // Light side: the kept prefix x_0..x_l, then l' new vertices.
    y.x.clear();
    y.x.extend_from_slice(&x.x[..(c.l + 1) as usize]);
    for _ in 0..c.lp {
        match ctx.extend_light(&y.x) {
            Some(v) => y.x.push(v),
            None => return Outcome::Rejected,
        }
    }
    // Eye side: from x_m (seeded with x_{m+1}, x_m so the walk knows where it came from),
    // or from a new lens point when m = k + 1.
    let mut eye = std::mem::take(ctx.eye);
    eye.clear();
    let m_us = c.m as usize;
    if m_us <= k {
        if m_us < k {
            eye.push(x.x[m_us + 1]);
        }
        eye.push(x.x[m_us]);
    }
    let seeds = eye.len();
    let mut lost = false;
    for _ in 0..c.mp {
        match ctx.extend_eye(&eye) {
            Some(v) => {
                let env = v.kind == VertexKind::Environment;
                eye.push(v);
                if env {
                    break;
                }
            }
            None => {
                lost = true;
                break;
            }
        }
    }
    let outcome = if lost || eye.len() - seeds != c.mp {
        Outcome::Rejected
    } else {
        assemble(ctx, x, y, c.l, c.lp, &eye, seeds, m_us)
    };
    *ctx.eye = eye;
    outcome
}

/// The acceptance ratio Q(y) / Q(x) with the kept factors' colour, and y's colour; with
/// `whole`, the regeneration's estimate of b too.
fn acceptance(
    ctx: &mut MutationContext,
    x: &VeachPath,
    y: &mut VeachPath,
    c: &Choice,
    whole: bool,
) -> Outcome {
    let n = x.len();
    let (l, m) = (c.l, c.m);
    let (a_y, b_y) = ((l + 1) as usize, l + c.ka as isize - 1);
    let Some(qy) = y.q_sampled(a_y, b_y, c.fwd) else {
        return Outcome::Rejected;
    };
    if whole {
        // q_sampled is f(y) / (discrete T_splits(y)); conditioned on the deletion (pd1, pd2)
        // only pa1's choice of ka remains: E[lum f(y) / (pa1(ka) T(y | ka)) | x] = sum over
        // the allowed lengths of the integral of f over them = b.
        ctx.b_sample = Some(luminance_f64(qy) * c.fwd / c.pa1);
    }
    let rev = discrete(ctx, y, c.ka, l, c.kd);
    let kept = x.kept_chroma([0..l.max(0) as usize, (m as usize + 1).min(n)..n]);
    let Some(color) = normalized(kept * qy) else {
        return Outcome::Rejected;
    };
    let num = luminance_f64(kept * qy);
    let a = match x.q_sampled((l + 1) as usize, m - 1, rev) {
        Some(qx) if luminance_f64(kept * qx) > 0.0 => num / luminance_f64(kept * qx),
        _ => 0.0,
    };
    y.color = color;
    Outcome::Proposed { ratio: a }
}

/// Join the new light-side vertices (already in `y.x`) to the new eye-side ones
/// (`eye[seeds..]`, eye order) and the kept suffix x_m.., test the connection, and fill
/// y's caches.
#[allow(clippy::too_many_arguments)]
fn assemble(
    ctx: &mut MutationContext,
    x: &VeachPath,
    y: &mut VeachPath,
    l: isize,
    lp: usize,
    eye: &[crate::path::Vertex],
    seeds: usize,
    m: usize,
) -> Outcome {
    let k = x.len() - 1;
    let joined_at_light = l == -1 && lp == 0;
    let start = y.x.len();
    for v in eye[seeds..].iter().rev() {
        y.x.push(*v);
    }
    if m <= k {
        y.x.extend_from_slice(&x.x[m..]);
    }
    let ny = y.x.len();
    if ny < 2 || ny - 1 < ctx.min_edges || ny - 1 > ctx.max_edges {
        return Outcome::Rejected;
    }
    if joined_at_light {
        // The eye walk (or the kept x_m) ended on the emitter: it becomes y_0.
        match as_light_endpoint(&y.x[0]) {
            Some(v) => y.x[0] = v,
            None => return Outcome::Rejected,
        }
    }
    if y.x[1..]
        .iter()
        .any(|v| v.kind == VertexKind::Environment || v.is_light())
    {
        return Outcome::Rejected;
    }
    if !y.update(ctx.scene, ctx.margin(), ctx.pdfs) {
        return Outcome::Rejected;
    }
    if !joined_at_light {
        // The connection edge (y_c, y_{c+1}), c = l + l'.
        let c = start - 1;
        if !y.connectible(c + 1) || !unoccluded(ctx.scene, &y.x[c], &y.x[c + 1], ctx.counters) {
            return Outcome::Rejected;
        }
    } else if !y.connectible(0) {
        return Outcome::Rejected;
    }
    Outcome::Proposed { ratio: 0.0 }
}

/// The bidirectional mutation as a [`Mutator`]: it applies to every path in every scene.
pub struct Bidirectional;

impl Mutator for Bidirectional {
    const KIND: Mutation = Mutation::Bidirectional;
    fn applies(_: &Scene, _: u32, _: MutatorOptions) -> bool {
        true
    }
    fn suitable(_: &VeachPath, _: MutatorOptions) -> bool {
        true
    }
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        propose(ctx, x, y)
    }
}
