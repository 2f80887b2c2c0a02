//! What the command lines (`mlt render`, `info`, `compare` in [`crate::cli`] and `mlt bench`
//! in [`crate::bench`]) share, so that neither imports the other: scene loading with
//! Mitsuba `-D` overrides ([`load`]) and the render flags ([`flags`]).

pub mod flags;
pub mod load;
