//! Scalars that carry their own derivatives, for the gradient-informed primary-sample steps
//! (issue 30: H2MC, Li et al. 2015; Langevin, Luan et al. 2020).
//!
//! The path contribution is to be written once over a [`Real`] and evaluated as `f32` by the
//! renderer, as `f64` by the replay, and as [`Dual2`] where the chain needs the gradient and
//! the Hessian of log F with respect to the primary sample coordinates (the way BachiLi/dpt
//! writes its contribution over a template scalar). [`Dual2`] is forward-mode second order:
//! each value carries its gradient and Hessian with respect to N inputs, so one evaluation
//! gives all three, by the chain rule applied op by op:
//!
//! ```text
//! (f o a)'  = f'(a) a',       (f o a)'' = f'(a) a'' + f''(a) a' a'^T
//! (a b)''   = a b'' + b a'' + a' b'^T + b' a'^T
//! ```
//!
//! [`V3`] is a three-vector over any [`Real`], where glam's `Vec3` (f32 only) cannot follow.
//! `papers/h2mc.md` says what is built and what is not yet.

mod dual1;
mod dual2;
mod real;
mod rules;
mod vec3;

pub use dual1::Dual1;
pub use dual2::{Dual2, Packed, Tri};
pub use real::Real;
pub use vec3::V3;
