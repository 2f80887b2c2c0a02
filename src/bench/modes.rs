//! `mlt bench --modes`: a list of modes, each with optional parameters,
//! `mode[:key=value[;key=value]...]`, for example
//! `pssmlt,pssmlt:large-step=0.1,veach:mutations=bidir=1;direct=separate`.
//!
//! The keys are the render flags of `mlt render` without their dashes (`max-depth`,
//! `filter`, `large-step`, `chains`, `mutations`, `direct`, ...: [`RenderFlags`], whose
//! parsers and defaults apply), each only in the modes it means something to (a flag under
//! the help heading `veach` only in veach); a switch takes `true` or `false`. `mode`, `spp`,
//! `time`, `seed` and `threads` are the bench's own. A `--mutations` value has commas of its
//! own (`bidir=0.5,lens=0.5`): a comma-separated piece that is not a mode name continues the
//! piece before it.

use crate::app::flags::{self, RenderFlags};
use crate::error::{InputError, InputResult};
use crate::render::{Mode, RenderSettings};
use crate::scene::RenderDefaults;
use clap::{CommandFactory, Parser, ValueEnum};

/// One entry of `--modes`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeSpec {
    pub mode: Mode,
    /// `(key, value)` in the order given.
    pub params: Vec<(String, String)>,
}

impl ModeSpec {
    /// `mode` without parameters.
    pub fn plain(mode: Mode) -> ModeSpec {
        ModeSpec {
            mode,
            params: Vec::new(),
        }
    }

    /// The entry as written, normalised: `mode` or `mode:key=value;...`.
    pub fn label(&self) -> String {
        if self.params.is_empty() {
            return self.mode.name().to_string();
        }
        format!("{}:{}", self.mode.name(), self.parameters())
    }

    /// The parameters as `key=value;...` (empty without).
    pub fn parameters(&self) -> String {
        self.params
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(";")
    }

    /// The render flags of one run of this entry: its mode and parameters at `seed`, for
    /// `time` seconds on `threads` threads. Each `key=value` becomes `--key=value` (a
    /// switch: `--key` for `true`, nothing for `false`), parsed by [`RenderFlags`] itself.
    pub fn flags(&self, seed: u64, time: f64, threads: usize) -> InputResult<RenderFlags> {
        let mut args = vec![
            "mlt bench --modes".to_string(),
            format!("--mode={}", self.mode.name()),
            format!("--seed={seed}"),
            format!("--time={time}"),
            format!("--threads={threads}"),
        ];
        let command = RenderFlags::command();
        for (k, v) in &self.params {
            args.extend(self.flag(&command, k, v)?);
        }
        RenderFlags::try_parse_from(&args).map_err(|e| {
            // clap's message, less its "error: " and the usage lines after it.
            let text = e.to_string();
            let first = text.lines().next().unwrap_or_default();
            let msg = first.strip_prefix("error: ").unwrap_or(first);
            InputError::new(format!("--modes {}: {msg}", self.label()))
        })
    }

    /// The flag that `key=value` stands for, checked against this mode.
    fn flag(&self, command: &clap::Command, k: &str, v: &str) -> InputResult<Vec<String>> {
        let bad =
            |what: &str| InputError::new(format!("--modes {}: {k}={v}: {what}", self.mode.name()));
        let keys = || {
            command
                .get_arguments()
                .filter_map(|a| a.get_long())
                .filter(|l| !SET_BY_BENCH.contains(l))
                .collect::<Vec<_>>()
                .join(", ")
        };
        if SET_BY_BENCH.contains(&k) {
            return Err(bad("set by mlt bench itself (--times, --seeds, --threads)"));
        }
        let Some(arg) = command.get_arguments().find(|a| a.get_long() == Some(k)) else {
            return Err(bad(&format!("unknown key ({})", keys())));
        };
        let heading = arg.get_help_heading();
        if !flags::applies(heading, self.mode) {
            return Err(bad(&format!("only for {}", heading.unwrap_or_default())));
        }
        if arg.get_action().takes_values() {
            return Ok(vec![format!("--{k}={v}")]);
        }
        match v {
            "true" => Ok(vec![format!("--{k}")]),
            "false" => Ok(Vec::new()),
            _ => Err(bad("not true or false")),
        }
    }

    /// The settings of one run ([`ModeSpec::flags`] over the scene's `defaults`), validated.
    pub fn settings(
        &self,
        defaults: &RenderDefaults,
        seed: u64,
        time: f64,
        threads: usize,
    ) -> InputResult<RenderSettings> {
        let flags = self.flags(seed, time, threads)?;
        let mut s = flags.to_settings(defaults, None);
        // The bench times its runs: proposals are verified only when asked, even in debug
        // builds.
        s.veach.check = flags.check;
        s.validate()
            .map_err(|e| InputError::new(format!("--modes {}: {e}", self.label())))?;
        Ok(s)
    }
}

/// The render flags the bench sets itself, from its own arguments.
const SET_BY_BENCH: [&str; 5] = ["mode", "spp", "time", "seed", "threads"];

fn mode_name(s: &str) -> Option<Mode> {
    Mode::from_str(s.trim(), true).ok()
}

/// Parse `--modes`.
pub fn parse_modes(text: &str) -> InputResult<Vec<ModeSpec>> {
    // Re-join the pieces of values that hold commas.
    let mut entries: Vec<String> = Vec::new();
    for piece in text.split(',') {
        let head = piece.split(':').next().unwrap_or("");
        match entries.last_mut() {
            Some(last) if mode_name(head).is_none() && last.contains(':') => {
                last.push(',');
                last.push_str(piece);
            }
            _ => entries.push(piece.to_string()),
        }
    }
    let mut out = Vec::new();
    for e in &entries {
        let (name, rest) = match e.split_once(':') {
            Some((n, r)) => (n, Some(r)),
            None => (e.as_str(), None),
        };
        let mode = mode_name(name).ok_or_else(|| {
            let names: Vec<String> = Mode::value_variants()
                .iter()
                .filter_map(|m| m.to_possible_value().map(|v| v.get_name().to_string()))
                .collect();
            InputError::new(format!(
                "--modes: unknown mode '{}' ({})",
                name.trim(),
                names.join(", ")
            ))
        })?;
        let mut params = Vec::new();
        for kv in rest.into_iter().flat_map(|r| r.split(';')) {
            let (k, v) = kv.split_once('=').ok_or_else(|| {
                InputError::new(format!("--modes {name}: '{kv}' is not key=value"))
            })?;
            params.push((k.trim().to_string(), v.trim().to_string()));
        }
        let spec = ModeSpec { mode, params };
        // Bad keys and values fail now, before any scene is loaded.
        spec.flags(0, 1.0, 0)?;
        out.push(spec);
    }
    if out.is_empty() {
        return Err(InputError::new("--modes: no mode given"));
    }
    for (i, m) in out.iter().enumerate() {
        if out[..i].iter().any(|o| o.label() == m.label()) {
            return Err(InputError::new(format!(
                "--modes: {} given twice",
                m.label()
            )));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::UNBOUNDED_SPP;
    use crate::veach::params::MutationMix;

    fn json(s: &RenderSettings) -> String {
        serde_json::to_string(s).unwrap()
    }

    /// A plain entry gets exactly the settings the bench built by hand before the flags were
    /// shared (so no bench image changed): the scene's depth and filter, the library's MLT
    /// defaults, unbounded spp, no verification.
    #[test]
    fn plain_entries_keep_the_old_bench_settings() {
        let d = RenderDefaults::default();
        for mode in [Mode::Pt, Mode::Bdpt, Mode::Pssmlt, Mode::Mmlt, Mode::Veach] {
            let old = RenderSettings {
                mode,
                spp: UNBOUNDED_SPP,
                time: Some(2.5),
                seed: 7,
                threads: 3,
                max_depth: d.max_depth,
                filter: d.filter,
                bdpt: Default::default(),
                metropolis: mode.metropolis_defaults(),
                pssmlt: Default::default(),
                veach: crate::veach::VeachSettings {
                    check: false,
                    ..Default::default()
                },
                shard: None,
            };
            let new = ModeSpec::plain(mode).settings(&d, 7, 2.5, 3).unwrap();
            assert_eq!(json(&new), json(&old), "{mode:?}");
        }
    }

    /// `key=value` means what `--key value` means to `mlt render`.
    #[test]
    fn parameters_are_the_render_flags() {
        let spec =
            &parse_modes("pssmlt:large-step=0.5;chains=256;kelemen-weights=true").unwrap()[0];
        let bench = spec
            .settings(&RenderDefaults::default(), 1, 4.0, 2)
            .unwrap();
        let render = RenderFlags::try_parse_from([
            "mlt",
            "--mode",
            "pssmlt",
            "--seed",
            "1",
            "--time",
            "4",
            "--threads",
            "2",
            "--large-step",
            "0.5",
            "--chains",
            "256",
            "--kelemen-weights",
        ])
        .unwrap()
        .to_settings(&RenderDefaults::default(), None);
        assert_eq!(bench.pssmlt.large_step, 0.5);
        assert_eq!(bench.metropolis.chains, 256);
        assert!(bench.pssmlt.kelemen_weights);
        assert_eq!(json(&bench), json(&render));
        let veach = &parse_modes("veach:mutations=bidir=1,lens=1;direct=separate").unwrap()[0];
        let s = veach
            .settings(&RenderDefaults::default(), 0, 1.0, 0)
            .unwrap();
        assert_eq!(
            s.veach.mutations,
            MutationMix::parse("bidir=1,lens=1").unwrap()
        );
        assert_eq!(s.veach.direct, crate::veach::DirectKind::Separate);
    }

    /// Bad parameters: one line naming the key.
    #[test]
    fn bad_parameters_name_the_key() {
        for (text, needle) in [
            ("pssmlt:nope=1", "nope=1: unknown key"),
            ("pssmlt:chains=many", "--chains"),
            ("pt:chains=4", "chains=4: only for MLT"),
            (
                "mmlt:mutations=bidir=1",
                "mutations=bidir=1: only for veach",
            ),
            (
                "pssmlt:kelemen-weights=yes",
                "kelemen-weights=yes: not true or false",
            ),
            ("bdpt:seed=1", "seed=1: set by mlt bench"),
            ("pssmlt:chains", "'chains' is not key=value"),
        ] {
            let e = parse_modes(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: '{needle}' in {e}");
            assert_eq!(e.lines().count(), 1, "{text}: {e}");
        }
    }
}
