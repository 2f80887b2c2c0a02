//! # mlt: a CPU renderer built around Metropolis light transport
//!
//! Architecture (one concept per module):
//! - [`scene`] loads scenes (native TOML + OBJ/MTL), stores triangles at a canonical scale and
//!   answers ray queries through an obvhs CwBvh with a watertight triangle test;
//! - [`bsdf`], [`light`], [`camera`] give each scattering, emission and sensing event its
//!   value and densities, in both transport directions;
//! - [`sampler`] is where integrators get random numbers (separate camera, light and
//!   connection streams, static dispatch);
//! - [`integrator`] drives renders (passes of one sample per pixel, tiles in parallel,
//!   merged in a fixed order) and holds the estimators (`pt`);
//! - [`film`] states the single estimator convention shared by camera samples and splats;
//! - [`image_io`] writes EXR/PNG atomically and compares images.
//! - [`app`] holds what the command lines share ([`cli`]: render, info, compare; [`bench`]);
//! - [`bench`] is the time-vs-error harness (`mlt bench`): snapshots at time budgets
//!   against references, CSV, plots and a report.
//!
//! Data flow: CLI -> [`settings::RenderSettings`] -> scene load -> BVH -> integrator -> film
//! -> EXR + PNG + stats JSON.

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod app;
pub mod bench;
pub mod bsdf;
pub mod camera;
pub mod cli;
pub mod color;
pub mod distribution;
pub mod error;
pub mod film;
pub mod filter;
pub mod geometry;
pub mod image_io;
pub mod info;
pub mod integrator;
pub mod light;
pub mod material;
pub mod mlt;
pub mod path;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod settings;
pub mod stats;
pub mod texture;
pub mod veach;
