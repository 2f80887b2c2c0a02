//! The render flags, defined once: `mlt render` flattens [`RenderFlags`] into its
//! arguments, and `mlt bench --modes` parses its `key=value` parameters with the same
//! definition ([`RenderFlags::try_parse_from`]), so both share every flag's name, parser
//! and default. [`RenderFlags::to_settings`] is the one place flags and a scene's defaults
//! become [`RenderSettings`].
//!
//! Each mode-specific flag carries the help heading of the modes it applies to
//! ([`BDPT`], [`MLT`], [`PSSMLT`], [`VEACH`], [`FUSED`]): `mlt render --help` groups them so, and
//! [`applies`] reads the heading back to tell whether a flag means anything in a mode.

use crate::bdpt::BdptSettings;
use crate::filter::FilterKind;
use crate::metropolis::MetropolisSettings;
use crate::pssmlt::{MmltAlloc, MmltBootstrap, PssmltSettings, SmallStepKind};
use crate::render::{Mode, RenderSettings, UNBOUNDED_SPP};
use crate::scene::{RenderDefaults, SceneIntegrator};
use crate::veach::lens_subpath::LensPoints;
use crate::veach::normaliser::Normaliser;
use crate::veach::params::{ManifoldStart, MutationMix};
use crate::veach::pss::{PssStep, Refresh};
use crate::veach::select::MutationSelect;
use crate::veach::{DirectKind, VeachSettings};
use clap::Parser;

/// Help heading of the flags for `bdpt` alone.
pub const BDPT: &str = "bdpt";
/// Help heading of the flags for every MLT mode.
pub const MLT: &str = "MLT modes (pssmlt, mmlt, veach)";
/// Help heading of the flags for the primary-sample modes.
pub const PSSMLT: &str = "Primary-sample modes (pssmlt, mmlt)";
/// Help heading of the flags for `veach` alone.
pub const VEACH: &str = "veach";
/// Help heading of the fused chain's own flag.
pub const FUSED: &str = "fused";

/// Every flag that becomes part of [`RenderSettings`], with its default.
#[derive(Parser, Clone, Debug)]
pub struct RenderFlags {
    /// The algorithm; default: the one the scene asks for (a Mitsuba `<integrator type>`, a
    /// native scene's `integrator`; `mlt info` shows it), else pt.
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
    /// Samples per pixel (pt, bdpt) or mutations per pixel (MLT); default: the scene's.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Wall-clock budget in seconds (stops at whichever of --time and --spp comes first).
    #[arg(long)]
    pub time: Option<f64>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Maximum number of bounces (path edges - 1); default: the scene's.
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Reconstruction filter; default: the scene's.
    #[arg(long, value_enum)]
    pub filter: Option<FilterKind>,
    /// bdpt: render strategy S,T alone without MIS weights (s light vertices, t camera
    /// vertices, pbrt's numbering).
    #[arg(long, value_parser = parse_strategy, help_heading = BDPT)]
    pub strategy: Option<(u32, u32)>,
    /// bdpt: first walk index (bounce) at which Russian roulette may end a subpath, with the
    /// vertex's albedo as survival (Mitsuba's rrDepth), or `off` (walks run to the maximum
    /// depth, as pbrt's BDPT: less noise per sample, more time per sample).
    #[arg(long, value_parser = parse_rr_depth, default_value = "3", help_heading = BDPT)]
    pub rr_depth: RrDepth,
    /// pssmlt, mmlt: probability of a large step (every coordinate redrawn).
    #[arg(long, default_value_t = PssmltSettings::default().large_step, help_heading = PSSMLT)]
    pub large_step: f32,
    /// pssmlt, mmlt: small-step kernel (Kelemen's exponential s1 = 1/1024, s2 = 1/64, or a Gaussian
    /// of sigma 0.01; mmlt also the gradient-informed h2mc and langevin).
    #[arg(long, value_enum, default_value_t = PssmltSettings::default().small_step, help_heading = PSSMLT)]
    pub small_step: SmallStepKind,
    /// MLT: independent samples that estimate the normaliser b (shared among depths in mmlt;
    /// with `--mmlt-bootstrap bdpt` whole BDPT samples) [default: 100000; mmlt: 8000].
    #[arg(long, help_heading = MLT)]
    pub bootstrap: Option<usize>,
    /// MLT: number of Markov chains [default: 1024; mmlt: 256].
    #[arg(long, help_heading = MLT)]
    pub chains: Option<usize>,
    /// pssmlt, mmlt: Kelemen's large-step weighting of contributions instead of plain expected
    /// values.
    #[arg(long, help_heading = PSSMLT)]
    pub kelemen_weights: bool,

    /// mmlt: the bootstrap: `bdpt` (--bootstrap whole BDPT samples without Russian roulette,
    /// every strategy of every depth evaluated, shared by all depths; every strategy that
    /// carried light is a start candidate) or `single` (each depth its share of --bootstrap
    /// samples, one random strategy each, as before issue 15)
    #[arg(long, value_enum, default_value_t = PssmltSettings::default().mmlt_bootstrap, help_heading = PSSMLT)]
    pub mmlt_bootstrap: MmltBootstrap,
    /// mmlt: how the chains are shared among the depths: `b` (in proportion to b_k) or
    /// `cost` (to b_k / sqrt(k + 2): the split of least variance at equal cost if every
    /// depth's chains had the same relative variance per mutation; measured worse).
    #[arg(long, value_enum, default_value_t = PssmltSettings::default().mmlt_alloc, help_heading = PSSMLT)]
    pub mmlt_alloc: MmltAlloc,

    /// pssmlt, mmlt: what one bootstrap sample counts as, in large steps, when b is refined
    /// by the large steps (times n_k = depth + 2 for mmlt's all-strategies bootstrap, whose
    /// sample is the MIS sum over the depth's n_k strategies)
    #[arg(long, default_value_t = PssmltSettings::default().bootstrap_weight, help_heading = PSSMLT)]
    pub bootstrap_weight: f64,

    /// pssmlt, mmlt: the small-step kernel's size relative to its default (Kelemen: s1 and
    /// s2 times this, up to 32; Gaussian: sigma)
    #[arg(long, default_value_t = PssmltSettings::default().small_step_scale, help_heading = PSSMLT)]
    pub small_step_scale: f32,
    /// veach: the fixed mutation mixture, NAME=WEIGHT,... (normalised; unnamed ones get 0).
    #[arg(long, value_parser = parse_mutations, help_heading = VEACH,
        default_value = crate::veach::params::DEFAULT_MUTATIONS)]
    pub mutations: MutationMix,
    /// veach: how an iteration picks its mutation: `fixed` (the mixture whatever the path; an
    /// inapplicable choice is a rejection) or `applicable` (among the mutations that apply to
    /// the current path, in proportion to the mixture, with that choice in the acceptance
    /// ratio, as Mitsuba's suitability).
    #[arg(long, value_enum, default_value_t = VeachSettings::default().mutation_select, help_heading = VEACH)]
    pub mutation_select: MutationSelect,
    /// veach: raster points of the lens subpath mutation: `stratified` (a lattice across the
    /// chains with a fresh random shift per proposal: uniform and independent per chain) or
    /// `uniform` (independent uniform points).
    #[arg(long, value_enum, default_value_t = VeachSettings::default().lens_points, help_heading = VEACH)]
    pub lens_subpath_points: LensPoints,
    /// veach, fused: the manifold perturbation may treat a rough conductor or dielectric
    /// as specular (an offset manifold: its half vector's offset kept), with a probability
    /// from its roughness (Jakob and Marschner 2012, section 5.4)
    #[arg(long, value_enum, default_value_t = OnOff::from(VeachSettings::default().manifold_glossy), help_heading = VEACH)]
    pub manifold_glossy: OnOff,
    /// veach, fused: where the manifold perturbation moves a path from: `eye` (the raster
    /// point; the light-side chain walked), `light` (the direction leaving the light; the
    /// eye-side chain walked to a fixed diffuse vertex) or `both` (each the path allows,
    /// equally likely)
    #[arg(long, value_enum, default_value_t = VeachSettings::default().manifold_start, help_heading = VEACH)]
    pub manifold_start: ManifoldStart,
    /// veach: `separate` renders direct illumination (paths of up to one bounce) with light
    /// and BSDF sampling and MIS and leaves the chain the rest; `mlt` (default) the chain
    /// renders everything.
    #[arg(long, value_enum, default_value_t = VeachSettings::default().direct, help_heading = VEACH)]
    pub direct: DirectKind,
    /// veach --direct separate: samples per pixel of the direct pass.
    #[arg(long, default_value_t = VeachSettings::default().direct_spp, help_heading = VEACH)]
    pub direct_spp: u32,
    /// veach: verify every proposal (kept vertices untouched, the acceptance ratio recomputed
    /// the direct way, delta vertices included) and report in the stats; on in debug builds.
    #[arg(long, help_heading = VEACH)]
    pub check: bool,
    /// veach, fused: the estimate of b the image is scaled by: `bdpt` (the mean of the
    /// bootstrap's and the interleaved BDPT samples: its error falls with the run),
    /// `bridge` (bridge sampling between those samples and the chains' states; for
    /// measurements) or `bootstrap` (the bootstrap's mean alone: its error never falls).
    #[arg(long, value_enum, default_value_t = VeachSettings::default().normaliser, help_heading = VEACH)]
    pub normaliser: Normaliser,
    /// veach, fused: BDPT samples interleaved through the run for b (bdpt, bridge), as a
    /// share of the chains' rays (each chain makes one whenever its rays times this reach
    /// the bootstrap's rays per sample once more); 0: none.
    #[arg(long, default_value_t = VeachSettings::default().b_share, value_parser = parse_share, help_heading = VEACH)]
    pub b_share: f32,
    /// fused: the probability of a primary-sample step (a Kelemen step of mmlt's primary
    /// sample, with --large-step and --small-step); the mutations of --mutations share the
    /// rest in their proportions.
    #[arg(long, default_value_t = VeachSettings::default().fused_mix, help_heading = FUSED)]
    pub fused_mix: f32,
    /// fused: when the primary-sample step redraws the current path's strategy and primary
    /// sample (inverting and tracing it): `stale` (default) only after another mutation
    /// moved the chain, else it keeps the last step's; `always` every step.
    #[arg(long, value_enum, default_value_t = PssStep::default().refresh, help_heading = FUSED)]
    pub fused_refresh: Refresh,
}

impl RenderFlags {
    /// The settings these flags ask for, a flag left out taking the scene's default
    /// (`mode`: the scene's `requested` one, else pt; `spp`, `max_depth`, `filter`) or its
    /// own. A scene's default depth over the mode's cap is capped with a warning (an
    /// explicit `--max-depth` over it stays an error). Output-side choices
    /// (`strategy_images`, `debug_images`) start off; the caller validates.
    pub fn to_settings(
        &self,
        defaults: &RenderDefaults,
        requested: Option<SceneIntegrator>,
    ) -> RenderSettings {
        let mode = self
            .mode
            .or(requested.map(Mode::requested_by))
            .unwrap_or(Mode::Pt);
        RenderSettings {
            mode,
            // A budget without --spp means "render for that long", not the scene's spp.
            spp: self.spp.unwrap_or(if self.time.is_some() {
                UNBOUNDED_SPP
            } else {
                defaults.spp
            }),
            time: self.time,
            seed: self.seed,
            threads: self.threads,
            max_depth: self
                .max_depth
                .unwrap_or_else(|| mode.scene_depth(defaults.max_depth)),
            filter: self.filter.unwrap_or(defaults.filter),
            bdpt: BdptSettings {
                strategy: self.strategy,
                rr_depth: self.rr_depth.0,
                strategy_images: false,
            },
            metropolis: MetropolisSettings {
                bootstrap: self
                    .bootstrap
                    .unwrap_or(mode.metropolis_defaults().bootstrap),
                chains: self.chains.unwrap_or(mode.metropolis_defaults().chains),
                keep_groups: false,
                debug_images: false,
            },
            pssmlt: PssmltSettings {
                large_step: self.large_step,
                small_step: self.small_step,
                kelemen_weights: self.kelemen_weights,
                mmlt_bootstrap: self.mmlt_bootstrap,
                mmlt_alloc: self.mmlt_alloc,
                bootstrap_weight: self.bootstrap_weight,
                small_step_scale: self.small_step_scale,
            },
            veach: VeachSettings {
                mutations: self.mutations,
                mutation_select: self.mutation_select,
                lens_points: self.lens_subpath_points,
                manifold_glossy: self.manifold_glossy == OnOff::On,
                manifold_start: self.manifold_start,
                direct: self.direct,
                direct_spp: self.direct_spp,
                check: self.check || cfg!(debug_assertions),
                keep_inapplicable: false,
                primary: PssStep {
                    large_step: self.large_step,
                    kernel: self.small_step.kernel(self.small_step_scale),
                    refresh: self.fused_refresh,
                },
                fused_mix: self.fused_mix,
                normaliser: self.normaliser,
                b_share: self.b_share,
            },
            shard: None,
        }
    }
}

/// Whether the flag of help heading `heading` (`None`: no heading, every mode's) means
/// anything in `mode`.
pub fn applies(heading: Option<&str>, mode: Mode) -> bool {
    match heading {
        None => true,
        Some(BDPT) => mode == Mode::Bdpt,
        Some(MLT) => mode.is_metropolis(),
        Some(PSSMLT) => matches!(mode, Mode::Pssmlt | Mode::Mmlt | Mode::Fused),
        Some(VEACH) => matches!(mode, Mode::Veach | Mode::Fused),
        Some(FUSED) => mode == Mode::Fused,
        Some(_) => true,
    }
}

fn parse_mutations(v: &str) -> Result<MutationMix, String> {
    MutationMix::parse(v).map_err(|e| e.to_string())
}

/// `--rr-depth`: a walk index, or `off` (`None`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RrDepth(pub Option<u32>);

fn parse_share(v: &str) -> Result<f32, String> {
    match v.parse::<f32>() {
        Ok(x) if (0.0..=1.0).contains(&x) => Ok(x),
        _ => Err(format!("`{v}` is not a share in 0..=1")),
    }
}

fn parse_rr_depth(v: &str) -> Result<RrDepth, String> {
    if v == "off" {
        return Ok(RrDepth(None));
    }
    v.parse::<u32>()
        .map(|d| RrDepth(Some(d)))
        .map_err(|_| format!("'{v}' is not a walk index or `off`"))
}

fn parse_strategy(v: &str) -> Result<(u32, u32), String> {
    let (a, b) = v.split_once(',').ok_or("expected S,T (for example 1,2)")?;
    let p = |x: &str| {
        x.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{x}' is not a count"))
    };
    Ok((p(a)?, p(b)?))
}

/// A switch written `on` or `off` (`--manifold-glossy`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

impl From<bool> for OnOff {
    fn from(on: bool) -> Self {
        if on { OnOff::On } else { OnOff::Off }
    }
}
