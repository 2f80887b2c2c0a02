//! `mlt bench --modes`: a list of modes, each with optional parameters,
//! `mode[:key=value[;key=value]...]`, for example
//! `pssmlt,pssmlt:large-step=0.1,veach:mutations=bidir=1;direct=separate`.
//!
//! The keys are the render flags of that mode without their dashes: `max-depth`, `filter`
//! (every mode); `large-step`, `small-step`, `bootstrap`, `chains` (MLT modes);
//! `kelemen-weights` (pssmlt); `mutations`, `direct`, `direct-spp` (veach). A `--mutations`
//! value has commas of its own (`bidir=0.5,lens=0.5`): a comma-separated piece that is not a
//! mode name continues the piece before it.

use crate::error::{InputError, InputResult};
use crate::render::{Mode, RenderSettings};
use crate::veach::params::MutationMix;
use clap::ValueEnum;

/// One entry of `--modes`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeSpec {
    pub mode: Mode,
    /// `(key, value)` in the order given.
    pub params: Vec<(String, String)>,
}

impl ModeSpec {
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

    /// Apply the parameters to `s` (whose mode is set to this one) and validate the result.
    pub fn apply(&self, s: &mut RenderSettings) -> InputResult<()> {
        s.mode = self.mode;
        let mlt = matches!(self.mode, Mode::Pssmlt | Mode::Mmlt | Mode::Veach);
        for (k, v) in &self.params {
            let bad = |what: &str| {
                InputError::new(format!("--modes {}: {k}={v}: {what}", self.mode.name()))
            };
            let needs = |ok: bool, who: &str| {
                if ok {
                    Ok(())
                } else {
                    Err(bad(&format!("only for {who}")))
                }
            };
            let num = || bad("not a number");
            match k.as_str() {
                "max-depth" => s.max_depth = v.parse().map_err(|_| num())?,
                "filter" => s.filter = ValueEnum::from_str(v, true).map_err(|e| bad(&e))?,
                "large-step" => {
                    needs(mlt, "MLT modes")?;
                    s.pssmlt.large_step = v.parse().map_err(|_| num())?;
                }
                "small-step" => {
                    needs(mlt, "MLT modes")?;
                    s.pssmlt.small_step = ValueEnum::from_str(v, true).map_err(|e| bad(&e))?;
                }
                "bootstrap" => {
                    needs(mlt, "MLT modes")?;
                    s.metropolis.bootstrap = v.parse().map_err(|_| num())?;
                }
                "chains" => {
                    needs(mlt, "MLT modes")?;
                    s.metropolis.chains = v.parse().map_err(|_| num())?;
                }
                "kelemen-weights" => {
                    needs(self.mode == Mode::Pssmlt, "pssmlt")?;
                    s.pssmlt.kelemen_weights = v.parse().map_err(|_| bad("not true or false"))?;
                }
                "mutations" => {
                    needs(self.mode == Mode::Veach, "veach")?;
                    s.veach.mutations = MutationMix::parse(v).map_err(|e| bad(&e.to_string()))?;
                }
                "direct" => {
                    needs(self.mode == Mode::Veach, "veach")?;
                    s.veach.direct = ValueEnum::from_str(v, true).map_err(|e| bad(&e))?;
                }
                "mutation-select" => {
                    needs(self.mode == Mode::Veach, "veach")?;
                    s.veach.mutation_select = ValueEnum::from_str(v, true).map_err(|e| bad(&e))?;
                }
                "lens-subpath-points" => {
                    needs(self.mode == Mode::Veach, "veach")?;
                    s.veach.lens_points = ValueEnum::from_str(v, true).map_err(|e| bad(&e))?;
                }
                "direct-spp" => {
                    needs(self.mode == Mode::Veach, "veach")?;
                    s.veach.direct_spp = v.parse().map_err(|_| num())?;
                }
                _ => {
                    return Err(bad(
                        "unknown key (max-depth, filter, large-step, small-step, bootstrap, chains, kelemen-weights, mutations, mutation-select, lens-subpath-points, direct, direct-spp)",
                    ));
                }
            }
        }
        s.validate()
            .map_err(|e| InputError::new(format!("--modes {}: {e}", self.label())))
    }
}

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
            InputError::new(format!(
                "--modes: unknown mode '{}' (pt, bdpt, pssmlt, mmlt, veach)",
                name.trim()
            ))
        })?;
        let mut params = Vec::new();
        for kv in rest.into_iter().flat_map(|r| r.split(';')) {
            let (k, v) = kv.split_once('=').ok_or_else(|| {
                InputError::new(format!("--modes {name}: '{kv}' is not key=value"))
            })?;
            params.push((k.trim().to_string(), v.trim().to_string()));
        }
        out.push(ModeSpec { mode, params });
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
