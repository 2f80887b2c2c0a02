//! The replay's per-chain buffers: the subpaths' vertices and the MIS weight's pdf arrays,
//! one set per scalar type (f64 and each dual size a chain meets), kept between calls so
//! that a warm replay allocates nothing (the renderer's rule for hot loops).

use super::vertex::RVertex;
use crate::autodiff::Real;
use std::any::Any;

/// The buffers of one scalar type.
pub(super) struct Set<T> {
    pub cam: Vec<RVertex<T>>,
    pub light: Vec<RVertex<T>>,
    pub p_light: Vec<T>,
    pub p_eye: Vec<T>,
    pub delta: Vec<bool>,
}

/// Type-erased [`Set`]s, found by type: a chain uses a handful of scalar types (the f64
/// pass and the dual sizes of its depth), so a linear search is cheaper than a map.
#[derive(Default)]
pub struct Buffers {
    sets: Vec<Box<dyn Any + Send>>,
}

impl Buffers {
    /// The set for `T`, made on first use.
    pub(super) fn get<T: Real>(&mut self) -> &mut Set<T> {
        let i = match self.sets.iter().position(|b| b.is::<Set<T>>()) {
            Some(i) => i,
            None => {
                self.sets.push(Box::new(Set::<T> {
                    cam: Vec::new(),
                    light: Vec::new(),
                    p_light: Vec::new(),
                    p_eye: Vec::new(),
                    delta: Vec::new(),
                }));
                self.sets.len() - 1
            }
        };
        self.sets[i]
            .downcast_mut()
            .expect("the set's type was just checked")
    }
}

/// A copy starts empty: the buffers are scratch, not state.
impl Clone for Buffers {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for Buffers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Buffers({} scalar types)", self.sets.len())
    }
}
