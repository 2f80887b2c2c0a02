//! One Veach chain's context outside a render: what the mutation tests (`tests/veach.rs`)
//! and the mutation benches (`benches/mutations.rs`, which include this file by path)
//! drive a single mutation with.

use mlt::bdpt::BdptScratch;
use mlt::metropolis::RasterWindow;
use mlt::path::Counters;
use mlt::path::mis::PathPdfs;
use mlt::scene::Scene;
use mlt::veach::Outcome;
use mlt::veach::lens_subpath::{LensCursor, LensPoints};
use mlt::veach::local::{ChainRng, MutationContext, Replaced};
use mlt::veach::pss::{PssScratch, PssStep};
use mlt::veach::seed::{BootstrapSpec, PathBootstrap};
use mlt::veach::state::VeachPath;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// A mutation's proposal from `x` into `y`.
pub type Propose = fn(&mut MutationContext, &VeachPath, &mut VeachPath) -> Outcome;

/// A chain's state: its scene, random numbers and scratch buffers.
pub struct Chain {
    pub scene: Scene,
    pub window: RasterWindow,
    pub rng: ChainRng,
    pub counters: Counters,
    pub pdfs: PathPdfs,
    pub eye: Vec<mlt::path::Vertex>,
    /// The raster points of lens subpath mutations proposed through the mixture.
    pub lens: LensCursor,
    /// The primary-sample step's buffers (default step parameters).
    pub pss: PssScratch,
    pub manifold: mlt::veach::manifold::ManifoldScratch,
    pub max_depth: u32,
}

impl Chain {
    pub fn new(scene: Scene, max_depth: u32) -> Self {
        Self {
            window: RasterWindow::new(&scene, 0.5),
            scene,
            rng: ChainRng(Xoshiro256PlusPlus::seed_from_u64(7)),
            counters: Counters::default(),
            pdfs: PathPdfs::default(),
            eye: Vec::new(),
            lens: LensCursor {
                points: LensPoints::Stratified,
                seed: 7,
                chain: 0,
                index: 0,
            },
            pss: PssScratch::new(PssStep::default(), max_depth),
            manifold: Default::default(),
            max_depth,
        }
    }

    pub fn ctx(&mut self) -> MutationContext<'_> {
        MutationContext {
            scene: &self.scene,
            window: self.window,
            min_edges: 1,
            max_edges: self.max_depth as usize + 1,
            rng: &mut self.rng,
            counters: &mut self.counters,
            pdfs: &mut self.pdfs,
            eye: &mut self.eye,
            lens: &mut self.lens,
            pss: &mut self.pss,
            manifold: &mut self.manifold,
            replaced: Replaced::default(),
            b_sample: None,
        }
    }

    /// The first start state ([`PathBootstrap::start_state`], stratified choices) of a 200 000
    /// sample bootstrap of paths of at least `min_depth` bounces that `m` applies to.
    pub fn first_start(&mut self, min_depth: u32, m: Propose) -> Option<VeachPath> {
        let spec = BootstrapSpec {
            seed: 2,
            window: self.window,
            min_depth,
            max_depth: self.max_depth,
        };
        let seeds = PathBootstrap::run(&self.scene, spec, 200_000, false, &mut self.counters);
        let mut scratch = BdptScratch::new(self.max_depth);
        let (mut x, mut y) = (VeachPath::default(), VeachPath::default());
        for i in 0..200_000u64 {
            let u = |k: u64| ((i * 7919 + k * 104_729) % 100_003) as f32 / 100_003.0;
            let found = seeds.start_state(
                &self.scene,
                [u(1), u(2)],
                0.5,
                &mut scratch,
                &mut self.counters,
                &mut self.pdfs,
                &mut x,
            );
            if found && m(&mut self.ctx(), &x, &mut y) != Outcome::NotApplicable {
                return Some(x);
            }
        }
        None
    }
}
