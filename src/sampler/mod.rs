//! Sources of random numbers for the integrators.
//!
//! Integrators read numbers through [`Sampler`] with static dispatch. Numbers come in
//! separate streams (camera subpath, light subpath, connection) so that a consumer that uses
//! more dimensions of one stream never shifts the numbers of another: that is what lets a
//! primary-sample-space chain perturb one subpath without scrambling the others.

mod explicit;
mod independent;
mod primary;

pub use explicit::Explicit;
pub use independent::{Independent, hash_u64, to_unit_f32};
pub(crate) use primary::normal;
pub use primary::{PrimarySample, SmallStep};

use glam::Vec2;

/// The stream a dimension belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    Camera = 0,
    Light = 1,
    Connection = 2,
}

/// A source of uniform numbers in [0, 1).
pub trait Sampler {
    /// Subsequent numbers come from `stream` (until the next call).
    fn start_stream(&mut self, stream: Stream);
    fn next_1d(&mut self) -> f32;
    fn next_2d(&mut self) -> Vec2 {
        let x = self.next_1d();
        Vec2::new(x, self.next_1d())
    }
}
