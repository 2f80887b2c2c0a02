//! Every render knob, with its validation: the settings every mode reads, then each
//! algorithm's own.

use crate::bdpt::{BdptSettings, MAX_DEPTH_BDPT};
use crate::driver::Run;
use crate::error::{InputError, InputResult};
use crate::filter::FilterKind;
use crate::metropolis::MetropolisSettings;
use crate::pssmlt::PssmltSettings;
use crate::scene::SceneIntegrator;
use crate::veach::VeachSettings;
use serde::Serialize;

/// The integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Unidirectional path tracing with next-event estimation and MIS.
    Pt,
    /// Bidirectional path tracing, all strategies combined by the power heuristic.
    Bdpt,
    /// Primary-sample-space MLT over BDPT (Kelemen et al. 2002).
    Pssmlt,
    /// Multiplexed MLT: path depth per chain, strategy as a dimension (Hachisuka 2014).
    Mmlt,
    /// Path-space MLT: Veach and Guibas 1997's mutations of an explicit path.
    Veach,
    /// One chain in both spaces: Veach's mutations and Kelemen steps of mmlt's primary
    /// sample, mapped to and from the path (Otsu et al. 2017).
    Fused,
}

impl Mode {
    /// Every mode, in declaration order.
    pub const ALL: [Mode; 6] = [
        Mode::Pt,
        Mode::Bdpt,
        Mode::Pssmlt,
        Mode::Mmlt,
        Mode::Veach,
        Mode::Fused,
    ];

    /// The mode [`Mode::name`] calls `name`.
    pub fn named(name: &str) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The Metropolis driver's defaults in this mode: mmlt's own bootstrap size and chain
    /// count ([`crate::pssmlt::MMLT_BOOTSTRAP`], [`crate::pssmlt::MMLT_CHAINS`]: its
    /// all-strategies bootstrap makes fewer, longer chains pay), the shared ones otherwise.
    pub fn metropolis_defaults(self) -> MetropolisSettings {
        match self {
            Mode::Mmlt => MetropolisSettings {
                bootstrap: crate::pssmlt::MMLT_BOOTSTRAP,
                chains: crate::pssmlt::MMLT_CHAINS,
                ..Default::default()
            },
            _ => MetropolisSettings::default(),
        }
    }

    /// Whether the mode is a Markov chain whose image is normalised by one estimate b of
    /// the image's total per render (pssmlt, mmlt, veach), rather than an average of
    /// independent pixel estimates (pt, bdpt).
    pub fn is_metropolis(self) -> bool {
        matches!(self, Mode::Pssmlt | Mode::Mmlt | Mode::Veach | Mode::Fused)
    }

    pub fn name(self) -> &'static str {
        match self {
            Mode::Pt => "pt",
            Mode::Bdpt => "bdpt",
            Mode::Pssmlt => "pssmlt",
            Mode::Mmlt => "mmlt",
            Mode::Veach => "veach",
            Mode::Fused => "fused",
        }
    }
}

/// Settings of one render, after merging scene defaults with the command line.
#[derive(Clone, Debug, Serialize)]
pub struct RenderSettings {
    pub mode: Mode,
    /// Samples per pixel (pt, bdpt) or mutations per pixel (MLT modes).
    pub spp: u32,
    /// Wall-clock budget in seconds; the render also stops at `spp`.
    pub time: Option<f64>,
    pub seed: u64,
    /// Worker threads; 0 means one per core.
    pub threads: usize,
    /// Maximum number of bounces (path edges - 1).
    pub max_depth: u32,
    pub filter: FilterKind,
    /// bdpt: `--strategy`, `--strategy-images`.
    pub bdpt: BdptSettings,
    /// Both Metropolis spaces: bootstrap size, chains.
    pub metropolis: MetropolisSettings,
    /// pssmlt, mmlt: large-step probability, kernel, Kelemen's weights.
    pub pssmlt: PssmltSettings,
    /// veach: the mutation mixture and how it is used, the direct pass, `--check`.
    pub veach: VeachSettings,
    /// `--shard K/N`: render this shard's units only (not part of the image's settings:
    /// every shard and the unsharded render share them).
    #[serde(skip)]
    pub shard: Option<crate::driver::units::Shard>,
}

impl RenderSettings {
    /// The settings every mode reads.
    pub fn run(&self) -> Run {
        Run {
            spp: self.spp,
            time: self.time,
            seed: self.seed,
            max_depth: self.max_depth,
            filter: self.filter,
            shard: self.shard,
        }
    }
}

/// `--spp` when only a time budget bounds the render (`--time` or `--snapshots` without
/// `--spp`, and every `mlt bench` run): as good as unbounded, the time stops it.
pub const UNBOUNDED_SPP: u32 = 1 << 30;

/// The default bounce cap: Mitsuba's unlimited `max_depth` (-1) imports as this, and `mmlt`
/// (one bootstrap and set of chains per depth 0..=max_depth) and bdpt's `--strategy-images`
/// (one image per strategy: (D + 2)(D + 3)/2 - 1 of them) stop here.
pub const MAX_DEPTH: u32 = crate::scene::UNLIMITED_DEPTH;

impl Mode {
    /// The largest `--max-depth` this mode accepts; `None`: no limit (`pt` keeps no
    /// per-path state).
    pub fn depth_cap(self) -> Option<u32> {
        match self {
            Mode::Pt => None,
            Mode::Bdpt | Mode::Pssmlt => Some(MAX_DEPTH_BDPT),
            Mode::Mmlt | Mode::Veach | Mode::Fused => Some(MAX_DEPTH),
        }
    }
}

impl Mode {
    /// The mode a scene file asks for.
    pub fn requested_by(i: SceneIntegrator) -> Mode {
        match i {
            SceneIntegrator::Pt => Mode::Pt,
            SceneIntegrator::Bdpt => Mode::Bdpt,
            SceneIntegrator::Pssmlt => Mode::Pssmlt,
            SceneIntegrator::Mmlt => Mode::Mmlt,
            SceneIntegrator::Veach => Mode::Veach,
        }
    }

    /// The depth to render with when the command line gives none: the scene's own default,
    /// capped at this mode's [`Self::depth_cap`] with a warning (an explicit `--max-depth`
    /// over the cap stays an error, see [`RenderSettings::validate`]).
    pub fn scene_depth(self, scene_depth: u32) -> u32 {
        match self.depth_cap() {
            Some(cap) if scene_depth > cap => {
                log::warn!(
                    "the scene's max depth {scene_depth} exceeds {}'s cap of {cap} bounces: rendering with {cap}",
                    self.name()
                );
                cap
            }
            _ => scene_depth,
        }
    }
}

impl RenderSettings {
    pub fn validate(&self) -> InputResult<()> {
        if self.spp == 0 {
            return Err(InputError::new("--spp must be at least 1"));
        }
        if let Some(t) = self.time
            && (!(t > 0.0) || !t.is_finite())
        {
            return Err(InputError::new(
                "--time must be a positive number of seconds",
            ));
        }
        if let Some(cap) = self.mode.depth_cap()
            && self.max_depth > cap
        {
            return Err(InputError::new(format!(
                "--max-depth must be at most {cap} bounces in {} mode, got {}",
                self.mode.name(),
                self.max_depth
            )));
        }
        if !(0.0..=1.0).contains(&self.veach.fused_mix) {
            return Err(InputError::new("--fused-mix must be in [0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.pssmlt.large_step) {
            return Err(InputError::new("--large-step must be in [0, 1]"));
        }
        let m = &self.metropolis;
        if m.bootstrap == 0 || m.chains == 0 {
            return Err(InputError::new(
                "--bootstrap and --chains must be at least 1",
            ));
        }
        if self.pssmlt.small_step.is_gradient() && self.mode != Mode::Mmlt {
            return Err(InputError::new(format!(
                "--small-step {} needs --mode mmlt (it differentiates mmlt's one-strategy target)",
                self.pssmlt.small_step.name()
            )));
        }
        if !(self.pssmlt.small_step_scale > 0.0) || !self.pssmlt.small_step_scale.is_finite() {
            return Err(InputError::new(
                "--small-step-scale must be a positive number",
            ));
        }
        if self.bdpt.strategy_images && self.mode != Mode::Bdpt {
            return Err(InputError::new("--strategy-images needs --mode bdpt"));
        }
        if self.bdpt.strategy_images && self.max_depth > MAX_DEPTH {
            return Err(InputError::new(format!(
                "--strategy-images needs --max-depth at most {MAX_DEPTH}, got {}",
                self.max_depth
            )));
        }
        if self.shard.is_some() {
            // A shard is a fixed share of fixed work: what a time budget, the debugging
            // layers or the batch images would need lives in every unit at once.
            let clash = [
                (self.time.is_some(), "--time (or --snapshots)"),
                (self.bdpt.strategy_images, "--strategy-images"),
                (self.metropolis.debug_images, "--debug-images"),
                (self.metropolis.keep_groups, "chain-group images"),
            ];
            if let Some((_, what)) = clash.iter().find(|c| c.0) {
                return Err(InputError::new(format!(
                    "--shard renders fixed work (--spp) and cannot be combined with {what}"
                )));
            }
        }
        if let Some((s, t)) = self.bdpt.strategy {
            if self.mode != Mode::Bdpt {
                return Err(InputError::new("--strategy needs --mode bdpt"));
            }
            if t < 1 || u64::from(s) + u64::from(t) < 2 {
                return Err(InputError::new(format!(
                    "--strategy {s},{t}: needs t >= 1 and s + t >= 2"
                )));
            }
        }
        Ok(())
    }
}
