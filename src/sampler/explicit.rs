//! A primary sample held explicitly: per stream, the numbers a walk reads, in order. It is
//! what a path maps back to (the inverse mappings of `crate::sampling` and friends, put
//! together per BDPT technique by the path-space chain's `technique` module), and what a primary-sample
//! step perturbs in the fused chain: eagerly, since a fixed-length technique reads a
//! number of coordinates known in advance (tens, not the unbounded vector that
//! [`super::PrimarySample`] keeps lazily).

use super::primary::{kelemen_offset, normal, wrap};
use super::{Sampler, SmallStep, Stream, to_unit_f32};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The numbers of the camera, light and connection streams, with a read cursor each.
///
/// Reading past the end of a stream draws a fresh uniform number from the vector's own
/// generator ([`Explicit::reseed`]), appends it (a rewind replays it) and counts it in
/// [`Explicit::overrun`]. That is the primary sample's infinite tail: the coordinates a
/// state's technique never read are uniform and independent of the path, so a proposal
/// whose strategy reads more of a stream than the state's did draws them as mmlt's lazy
/// vector would. A technique's inverse fills every number its own forward map reads, so
/// replaying it overruns nothing (the tests watch the count).
#[derive(Clone, Debug)]
pub struct Explicit {
    streams: [Vec<f32>; 3],
    cursor: [usize; 3],
    stream: usize,
    pub overrun: usize,
    rng: Xoshiro256PlusPlus,
}

impl Default for Explicit {
    fn default() -> Self {
        Self::new()
    }
}

impl Explicit {
    pub fn new() -> Self {
        Self {
            streams: Default::default(),
            cursor: [0; 3],
            stream: 0,
            overrun: 0,
            rng: Xoshiro256PlusPlus::seed_from_u64(0),
        }
    }

    /// Seed the generator that draws the numbers read past a stream's end.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    }

    /// Empty every stream (keeping the buffers) and rewind.
    pub fn clear(&mut self) {
        for s in &mut self.streams {
            s.clear();
        }
        self.rewind();
    }

    /// Put every cursor back at the start, for reading the same numbers again.
    pub fn rewind(&mut self) {
        self.cursor = [0; 3];
        self.stream = 0;
        self.overrun = 0;
    }

    /// Append `v` (in [0, 1)) to `stream`.
    pub fn push(&mut self, stream: Stream, v: f32) {
        debug_assert!((0.0..1.0).contains(&v), "{v} is not in [0, 1)");
        self.streams[stream as usize].push(v);
    }

    pub fn stream(&self, stream: Stream) -> &[f32] {
        &self.streams[stream as usize]
    }

    /// Overwrite number `i` of `stream` (which exists) with `v` in [0, 1).
    pub fn set(&mut self, stream: Stream, i: usize, v: f32) {
        debug_assert!((0.0..1.0).contains(&v), "{v} is not in [0, 1)");
        self.streams[stream as usize][i] = v;
    }

    /// How many numbers of each stream have been read since the last rewind.
    pub fn read(&self) -> [usize; 3] {
        self.cursor
    }

    /// Copy `other`'s numbers into this one (no allocation once the buffers have grown).
    pub fn copy_from(&mut self, other: &Explicit) {
        for (a, b) in self.streams.iter_mut().zip(&other.streams) {
            a.clear();
            a.extend_from_slice(b);
        }
        self.rewind();
    }

    /// A Kelemen small step (Kelemen et al. 2002, section 4) of every number: each moved by
    /// one draw of `kernel` and wrapped into [0, 1). The kernel is symmetric, so the step's
    /// transition density cancels in the acceptance ratio.
    pub fn small_step(&mut self, kernel: SmallStep, rng: &mut impl Rng) {
        for s in &mut self.streams {
            for v in s.iter_mut() {
                let offset = match kernel {
                    SmallStep::Kelemen { s1, s2 } => {
                        kelemen_offset(rng.next_u64(), s2, (s2 / s1).ln())
                    }
                    SmallStep::Gaussian { sigma } => {
                        let a = rng.next_u64();
                        normal(a, rng.next_u64()) * sigma as f64
                    }
                };
                *v = wrap(*v as f64 + offset);
            }
        }
        self.rewind();
    }

    /// A large step: every number drawn afresh, uniformly (an independent proposal, itself
    /// symmetric).
    pub fn large_step(&mut self, rng: &mut impl Rng) {
        for s in &mut self.streams {
            for v in s.iter_mut() {
                *v = to_unit_f32(rng.next_u64());
            }
        }
        self.rewind();
    }
}

impl Sampler for Explicit {
    /// Switch streams; each keeps its own cursor, as [`super::PrimarySample`]'s streams do
    /// within an iteration (a walk that reads the camera stream twice continues it).
    fn start_stream(&mut self, stream: Stream) {
        self.stream = stream as usize;
    }

    fn next_1d(&mut self) -> f32 {
        let i = self.cursor[self.stream];
        self.cursor[self.stream] += 1;
        match self.streams[self.stream].get(i) {
            Some(&v) => v,
            None => {
                self.overrun += 1;
                let v = to_unit_f32(self.rng.next_u64());
                self.streams[self.stream].push(v);
                v
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Streams keep their own cursors across switches; a rewind replays the same numbers; a
    /// read past the end draws a number, keeps it and counts it; a small step moves every
    /// number a little (within the kernel's largest step, on the circle) and a large step
    /// anywhere.
    #[test]
    fn streams_replay_and_steps_move_every_number() {
        let mut e = Explicit::new();
        for (i, s) in [Stream::Camera, Stream::Light, Stream::Camera]
            .iter()
            .enumerate()
        {
            e.push(*s, 0.1 * (i + 1) as f32);
        }
        e.start_stream(Stream::Camera);
        assert_eq!(e.next_1d(), 0.1);
        e.start_stream(Stream::Light);
        assert_eq!(e.next_1d(), 0.2);
        e.start_stream(Stream::Camera);
        assert_eq!(e.next_1d(), 0.3);
        assert_eq!(e.overrun, 0);
        let tail = e.next_1d();
        assert!((0.0..1.0).contains(&tail));
        assert_eq!(e.overrun, 1);
        assert_eq!(e.read(), [3, 1, 0]);
        e.rewind();
        e.start_stream(Stream::Camera);
        let replay: Vec<f32> = (0..3).map(|_| e.next_1d()).collect();
        assert_eq!(replay, [0.1, 0.3, tail], "the drawn number is kept");
        assert_eq!(e.overrun, 0);
        let before = e.clone();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
        e.small_step(SmallStep::KELEMEN, &mut rng);
        assert_eq!(e.read(), [0, 0, 0], "a step rewinds");
        for s in [Stream::Camera, Stream::Light] {
            for (a, b) in e.stream(s).iter().zip(before.stream(s)) {
                let d = (a - b).abs();
                let d = d.min(1.0 - d);
                assert!(d > 0.0 && d <= 1.0 / 64.0 + 1e-6, "{a} from {b}");
            }
        }
        let mut moved = e.clone();
        moved.large_step(&mut rng);
        assert!(moved.stream(Stream::Camera) != e.stream(Stream::Camera));
    }
}
