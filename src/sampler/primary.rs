//! The primary-sample vector of primary-sample-space Metropolis (Kelemen, Szirmay-Kalos,
//! Antal and Csonka 2002, "A Simple and Robust Mutation Strategy for the Metropolis Light
//! Transport Algorithm"), with the lazy coordinate update of pbrt-v3's `MLTSampler`.
//!
//! A state of the chain is an infinite vector of uniform numbers in [0, 1); a path is the
//! deterministic image of the numbers it reads. A proposal is either a *large step* (every
//! coordinate redrawn uniformly: an independent sample, which keeps the chain ergodic) or a
//! *small step* (every coordinate perturbed by a symmetric kernel and wrapped into [0, 1)).
//!
//! Laziness: only the coordinates a proposal reads are touched. A coordinate remembers the
//! (accepted) iteration at which it was last modified; when it is next read it first receives
//! what happened to it in between: a uniform redraw if a large step was accepted since, then
//! the small steps of the accepted iterations after that. Rejected proposals are undone
//! (coordinates *and* the iteration counter), so the lazily materialised vector is always
//! distributed exactly as the eagerly updated one would be.
//!
//! Streams: the i-th number read from stream k within an iteration is coordinate 3 i + k,
//! and every stream has its own generator, so a path that reads more camera numbers changes
//! neither the indices nor the values of its light and connection numbers.

use super::independent::{hash_u64, to_unit_f32};
use super::{Sampler, Stream};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The small-step perturbation kernel (Kelemen et al. 2002, section 4, "mutations").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SmallStep {
    /// Kelemen's kernel: offset `±s2 exp(-ln(s2 / s1) u)`, u uniform, random sign; the
    /// magnitude is log-uniform on [s1, s2] (density `1 / (|dv| ln(s2 / s1))`). Requires
    /// `0 < s1 <= s2 <= 0.5`.
    Kelemen { s1: f32, s2: f32 },
    /// A normal offset N(0, sigma^2) (as in pbrt-v3). Requires `sigma > 0`.
    Gaussian { sigma: f32 },
}

impl SmallStep {
    /// Kelemen et al.'s parameters: s1 = 1/1024, s2 = 1/64.
    pub const KELEMEN: SmallStep = SmallStep::Kelemen {
        s1: 1.0 / 1024.0,
        s2: 1.0 / 64.0,
    };
    /// pbrt-v3's default: sigma = 0.01.
    pub const GAUSSIAN: SmallStep = SmallStep::Gaussian { sigma: 0.01 };

    /// The same kernel with its sizes (Kelemen's s1 and s2, the Gaussian's sigma) times
    /// `scale`.
    pub fn scaled(self, scale: f32) -> SmallStep {
        match self {
            SmallStep::Kelemen { s1, s2 } => SmallStep::Kelemen {
                s1: s1 * scale,
                s2: s2 * scale,
            },
            SmallStep::Gaussian { sigma } => SmallStep::Gaussian {
                sigma: sigma * scale,
            },
        }
    }
}

/// `modified` of a coordinate whose slot exists but which has never been drawn.
const UNDRAWN: u64 = u64::MAX;

#[derive(Clone, Copy, Debug)]
struct Coord {
    value: f32,
    /// The accepted iteration at which `value` was last brought up to date, or [`UNDRAWN`].
    modified: u64,
}

impl Coord {
    const EMPTY: Coord = Coord {
        value: 0.0,
        modified: UNDRAWN,
    };
}

/// Generator index of the large/small decisions (streams use 0, 1, 2).
const CONTROL: usize = 3;

/// The Kelemen primary-sample vector: a [`Sampler`] whose numbers are the coordinates of the
/// current proposal (Kelemen et al. 2002, with the lazy update described in the module
/// documentation).
///
/// Life cycle: after [`new`](Self::new) the sampler is at iteration 0, which behaves as a large
/// step (every number read is a fresh uniform draw), so a bootstrap sample and a chain started
/// from the same seed read the same numbers. Then, per proposal:
/// [`start_iteration`](Self::start_iteration), read numbers through [`Sampler`], then
/// [`accept`](Self::accept) or [`reject`](Self::reject). (`start_iteration` without either
/// keeps the previous proposal, as `accept` would.)
///
/// Steady state allocates nothing except when the coordinate vector grows.
pub struct PrimarySample {
    /// Coordinates, indexed 3 i + stream.
    x: Vec<Coord>,
    /// Indices and prior contents of the coordinates touched this iteration, in order.
    touched: Vec<(usize, Coord)>,
    /// `x.len()` when the current iteration began.
    len_at_start: usize,
    /// Generators of the camera, light and connection streams, then of the step decisions.
    rngs: [Xoshiro256PlusPlus; 4],
    stream: usize,
    /// Numbers read from each stream in this iteration.
    counters: [usize; 3],
    /// Accepted iterations so far plus the open proposal, if any.
    iteration: u64,
    /// A proposal was started and neither accepted nor rejected yet.
    open: bool,
    large_step: bool,
    last_large_step: u64,
    large_step_probability: f32,
    kernel: SmallStep,
    /// Kelemen kernel: `ln(s2 / s1)`.
    log_ratio: f32,
    /// Kelemen kernel: a catch-up of at least this many steps is drawn uniformly (see
    /// [`kelemen_uniform_after`]).
    uniform_after: u64,
}

impl PrimarySample {
    /// A fresh vector at iteration 0. `seed` seeds the generators that create coordinates
    /// lazily and draw mutations (one per stream plus one for the large/small decisions);
    /// nothing is drawn here, and the numbers read at iteration 0 depend on `seed` and the
    /// read order only, not on `large_step_probability` or `kernel`.
    ///
    /// Panics if `large_step_probability` is not in [0, 1] or the kernel's parameters are
    /// out of range (see [`SmallStep`]).
    pub fn new(seed: u64, large_step_probability: f32, kernel: SmallStep) -> Self {
        assert!(
            (0.0..=1.0).contains(&large_step_probability),
            "large-step probability {large_step_probability} not in [0, 1]"
        );
        let (log_ratio, uniform_after) = match kernel {
            SmallStep::Kelemen { s1, s2 } => {
                assert!(
                    s1 > 0.0 && s1 <= s2 && s2 <= 0.5,
                    "Kelemen kernel needs 0 < s1 <= s2 <= 0.5, got s1 = {s1}, s2 = {s2}"
                );
                ((s2 / s1).ln(), kelemen_uniform_after(s1, s2))
            }
            SmallStep::Gaussian { sigma } => {
                assert!(
                    sigma > 0.0 && sigma.is_finite(),
                    "Gaussian kernel needs sigma > 0, got {sigma}"
                );
                (0.0, u64::MAX)
            }
        };
        let mk = |k: u64| Xoshiro256PlusPlus::seed_from_u64(hash_u64(&[seed, 0x5053_5331, k]));
        Self {
            x: Vec::new(),
            touched: Vec::new(),
            len_at_start: 0,
            rngs: [mk(0), mk(1), mk(2), mk(3)],
            stream: 0,
            counters: [0; 3],
            iteration: 0,
            open: false,
            large_step: true,
            last_large_step: 0,
            large_step_probability,
            kernel,
            log_ratio,
            uniform_after,
        }
    }

    /// The vector [`new`](Self::new) would make from `seed` with this one's step settings,
    /// keeping this one's buffers: no allocation once they have grown (the bootstrap replays
    /// one sample's connection stream per strategy with it).
    pub fn restart(&mut self, seed: u64) {
        let (mut x, mut touched) = (
            std::mem::take(&mut self.x),
            std::mem::take(&mut self.touched),
        );
        x.clear();
        touched.clear();
        *self = Self::new(seed, self.large_step_probability, self.kernel);
        self.x = x;
        self.touched = touched;
    }

    /// Give the vector new generators (for everything drawn from now on), keeping its
    /// coordinates. A chain replays its bootstrap start state from that sample's seed, then
    /// reseeds from its own (seed, chain index), so that chains starting from the same state
    /// do not share their mutation streams.
    pub fn reseed(&mut self, seed: u64) {
        let mk = |k: u64| Xoshiro256PlusPlus::seed_from_u64(hash_u64(&[seed, 0x5253_4544, k]));
        self.rngs = [mk(0), mk(1), mk(2), mk(3)];
    }

    /// Begin a new proposal: decide large vs small step (large with the probability given
    /// to [`new`](Self::new)) and reset the per-stream read counters. An open proposal is
    /// kept, as by [`accept`](Self::accept).
    pub fn start_iteration(&mut self) {
        if self.open {
            self.accept();
        }
        self.touched.clear();
        self.len_at_start = self.x.len();
        self.iteration += 1;
        self.open = true;
        self.counters = [0; 3];
        self.stream = 0;
        self.large_step = self.uniform(CONTROL) < self.large_step_probability;
    }

    /// Whether the current proposal is a large step (true at iteration 0, before the first
    /// [`start_iteration`](Self::start_iteration)).
    pub fn is_large_step(&self) -> bool {
        self.large_step
    }

    /// Keep the proposal: it becomes the current state. An accepted large step is recorded,
    /// so coordinates it did not read are redrawn (as of it) when next read.
    pub fn accept(&mut self) {
        if self.large_step {
            self.last_large_step = self.iteration;
        }
        self.touched.clear();
        self.open = false;
    }

    /// Discard the proposal: every coordinate touched since the iteration began gets back
    /// its previous value and modification iteration, and the iteration counter goes back,
    /// so the state is exactly the one before [`start_iteration`](Self::start_iteration).
    /// Coordinates first created by the rejected proposal are forgotten (the vector is
    /// truncated to its prior length and slots inside it return to "not drawn"): they are
    /// drawn afresh when next read. Time is proportional to the coordinates touched.
    ///
    /// At iteration 0 this forgets the numbers read so far.
    pub fn reject(&mut self) {
        for &(i, c) in self.touched.iter().rev() {
            self.x[i] = c;
        }
        self.touched.clear();
        self.x.truncate(self.len_at_start);
        if self.open {
            self.iteration -= 1;
            self.open = false;
        }
    }

    /// Size of the coordinate vector: one more than the highest index read so far (by kept
    /// proposals). Lower slots that were never read count, but [`value`](Self::value) gives
    /// `None` for them.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Overwrite the value of coordinate `index` (already read in this iteration), keeping
    /// its modification iteration: a chain's start state with one coordinate placed where
    /// the bootstrap put it (mmlt's strategy coordinate within its strategy's cell).
    pub fn set_value(&mut self, index: usize, value: f32) {
        assert!(
            (0.0..1.0).contains(&value),
            "coordinate {value} not in [0, 1)"
        );
        self.x[index].value = value;
    }

    /// Whether no coordinate has been read.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The current value of coordinate `i` (as last read; pending lazy updates are not
    /// applied), `None` if it has never been drawn.
    pub fn value(&self, i: usize) -> Option<f32> {
        self.x
            .get(i)
            .filter(|c| c.modified != UNDRAWN)
            .map(|c| c.value)
    }

    fn uniform(&mut self, g: usize) -> f32 {
        to_unit_f32(self.rngs[g].next_u64())
    }

    /// One Kelemen offset from generator `g`.
    fn kelemen_offset(&mut self, g: usize, s2: f32) -> f64 {
        kelemen_offset(self.rngs[g].next_u64(), s2, self.log_ratio)
    }

    /// A standard normal number from generator `g`.
    fn normal(&mut self, g: usize) -> f64 {
        let a = self.rngs[g].next_u64();
        normal(a, self.rngs[g].next_u64())
    }

    /// Coordinate `index` brought up to the current proposal (pbrt-v3's `EnsureReady`), its
    /// prior contents saved for [`reject`](Self::reject).
    fn ready(&mut self, index: usize, g: usize) -> f32 {
        if index >= self.x.len() {
            self.x.resize(index + 1, Coord::EMPTY);
        }
        let old = self.x[index];
        self.touched.push((index, old));
        let value = if self.large_step {
            self.uniform(g)
        } else {
            // Catch up to the last accepted large step: a uniform draw "as of" it (a slot
            // never drawn is conceptually uniform since iteration 0 or that step).
            let (value, since) = if old.modified == UNDRAWN || old.modified < self.last_large_step {
                (self.uniform(g), self.last_large_step)
            } else {
                (old.value, old.modified)
            };
            // Then the small steps of the accepted iterations since, and this one.
            let n = self.iteration - since;
            self.small_steps(value, n, g)
        };
        self.x[index] = Coord {
            value,
            modified: self.iteration,
        };
        value
    }

    /// `v` after `n` small steps of the kernel, wrapped into [0, 1).
    fn small_steps(&mut self, v: f32, n: u64, g: usize) -> f32 {
        if n == 0 {
            return v;
        }
        let offset = match self.kernel {
            SmallStep::Kelemen { s2, .. } => {
                if n >= self.uniform_after {
                    return self.uniform(g);
                }
                let mut sum = 0.0f64;
                for _ in 0..n {
                    sum += self.kelemen_offset(g, s2);
                }
                sum
            }
            // A sum of n independent N(0, sigma^2) is N(0, n sigma^2).
            SmallStep::Gaussian { sigma } => self.normal(g) * sigma as f64 * (n as f64).sqrt(),
        };
        wrap(v as f64 + offset)
    }
}

/// A Kelemen offset from 64 random bits: magnitude s2 exp(-ln(s2 / s1) u) (log-uniform on
/// [s1, s2]; `log_ratio` = ln(s2 / s1)), sign from the lowest bit.
pub(crate) fn kelemen_offset(bits: u64, s2: f32, log_ratio: f32) -> f64 {
    let mag = s2 * (-log_ratio * to_unit_f32(bits)).exp();
    if bits & 1 == 0 {
        mag as f64
    } else {
        -(mag as f64)
    }
}

/// A standard normal number from two 64-bit draws (Box-Muller on 53-bit uniforms).
pub(crate) fn normal(a: u64, b: u64) -> f64 {
    let u1 = 1.0 - (a >> 11) as f64 * (1.0 / (1u64 << 53) as f64); // (0, 1]
    let u2 = (b >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `x` modulo 1 as an f32 in [0, 1): a value that rounds up to 1.0 is 0.0 (the same point of
/// the circle).
pub(crate) fn wrap(x: f64) -> f32 {
    let w = (x - x.floor()) as f32;
    if w >= 1.0 { 0.0 } else { w }
}

/// Number of Kelemen steps after which the wrapped sum is uniform for every practical purpose,
/// so a long catch-up can be one uniform draw instead of n kernel draws.
///
/// The k-th Fourier coefficient of the wrapped n-step sum is phi(2 pi k)^n, phi the step's
/// characteristic function; for a log-uniform magnitude with s2 >= 4 s1 and s2 <= 1/8 the
/// first mode dominates and |phi(2 pi)| <= exp(-2 pi^2 E[dv^2] (1 - 1%)) (checked numerically
/// over k < 5000 and several (s1, s2)), so after 32 / (2 pi^2 E[dv^2]) steps every coefficient
/// is below e^-31 ~ 3e-14: far below what 2^24-level coordinates or any test can resolve. For
/// the default kernel this is ~37 000 steps. Other kernels are always summed exactly.
fn kelemen_uniform_after(s1: f32, s2: f32) -> u64 {
    if !(s2 >= 4.0 * s1 && s2 <= 0.125) {
        return u64::MAX;
    }
    let (s1, s2) = (s1 as f64, s2 as f64);
    let l = (s2 / s1).ln();
    // E[dv^2] = integral_0^1 s2^2 exp(-2 l u) du.
    let second_moment = s2 * s2 * (1.0 - (s1 / s2).powi(2)) / (2.0 * l);
    let rate = 2.0 * std::f64::consts::PI.powi(2) * second_moment;
    (32.0 / rate).ceil() as u64
}

impl Sampler for PrimarySample {
    fn start_stream(&mut self, stream: Stream) {
        self.stream = stream as usize;
    }

    fn next_1d(&mut self) -> f32 {
        let k = self.stream;
        let index = 3 * self.counters[k] + k;
        self.counters[k] += 1;
        self.ready(index, k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_stays_below_one() {
        assert_eq!(wrap(-1e-12), 0.0);
        assert_eq!(wrap(1.0), 0.0);
        assert_eq!(wrap(-1.0), 0.0);
        assert_eq!(wrap(0.999_999_999_9), 0.0);
        assert!((wrap(-0.25) - 0.75).abs() < 1e-7);
        assert!((wrap(2.5) - 0.5).abs() < 1e-7);
        let below = wrap(1.0 - 1e-7);
        assert!(below < 1.0 && below > 0.999);
    }

    #[test]
    fn uniform_after_default() {
        let n = kelemen_uniform_after(1.0 / 1024.0, 1.0 / 64.0);
        assert!((30_000..45_000).contains(&n), "{n}");
        assert_eq!(kelemen_uniform_after(0.01, 0.02), u64::MAX);
    }
}
