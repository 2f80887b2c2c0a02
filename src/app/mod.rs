//! What the command lines (`mlt render`, `info`, `compare` in `cli` and `mlt bench` in
//! `bench`, both above this module) share, so that neither imports the other: scene loading with
//! Mitsuba `-D` overrides ([`load`]), the render flags ([`flags`]) and the logger that
//! prints the library's warnings ([`logger`]).

pub mod flags;
pub mod load;
pub mod logger;
