//! # mlt: a CPU renderer built around Metropolis light transport
//!
//! The modules, bottom to top (each imports only modules below it; `tests/module_graph.rs`
//! fails on an import cycle between top-level modules):
//! - foundations: [`color`], [`geometry`], [`sampling`], [`distribution`], [`error`],
//!   [`autodiff`] (scalars with their gradient and Hessian, for issue 30's steps),
//!   [`texture`], [`bsdf`], [`material`], [`light`], [`camera`], [`filter`], [`film`] (the
//!   one estimator convention of camera samples and splats), [`sampler`] (random numbers,
//!   separate camera, light and connection streams);
//! - [`scene`]: loading (native TOML, Mitsuba XML, OBJ/MTL) and ray queries (obvhs CwBvh);
//! - [`path`]: the path-space core every algorithm shares (vertices, walks, connections,
//!   MIS densities, contributions, counters);
//! - [`driver`]: what every render driver shares (the pass/tile loop, snapshots, Ctrl-C);
//! - one module per algorithm: [`pt`], [`bdpt`], [`pssmlt`] (with mmlt) and [`veach`]
//!   (path-space MLT), the two Metropolis spaces over the shared [`metropolis`] machinery
//!   (bootstrap samples, chain groups, rounds, film scale, statistics);
//! - [`render`]: the only place that names every mode; its settings and output;
//! - above the library: [`stats`] (the stats file), [`info`], [`image_io`], [`app`] (what
//!   the command lines share: scene loading, the render flags, the logger), [`shard`] (the
//!   shard files of `--shard` and `mlt merge`), [`bench`] (the time-vs-error harness) and
//!   [`cli`].
//!
//! Data flow: CLI -> [`render::RenderSettings`] -> scene load -> BVH -> algorithm -> film
//! -> EXR / PFM / PNG + stats JSON.

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod app;
pub mod autodiff;
pub mod bdpt;
pub mod bench;
pub mod bsdf;
pub mod camera;
pub mod cli;
pub mod color;
pub mod distribution;
pub mod driver;
pub mod error;
pub mod film;
pub mod filter;
pub mod geometry;
pub mod image_io;
pub mod info;
pub mod light;
pub mod material;
pub mod metropolis;
pub mod path;
pub mod pssmlt;
pub mod pt;
pub mod render;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod shard;
pub mod stats;
pub mod texture;
pub mod veach;
