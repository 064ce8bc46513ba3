//! `cargo xtask observe RESULT_DIR... [--noise SPEC] --out FILE`: simulation results written as
//! an observations file, as if they were measurements, so that anyone can make test data for
//! `cargo xtask diagnose` from a scenario of their own.
//!
//! Each RESULT_DIR is the output of a finished run (`result.json`, `final.csv`) with the
//! scenario beside it (`scenario.ron`, as in the result store) or given with `--scenario`.
//! Directories are repeats of one condition when they are named alike (`NAME=DIR`) or, unnamed,
//! when their scenarios differ only in the seed. With `--base`, each condition's `changes` are
//! the fields in which its scenario differs from the base (as `Set(path, value)` changes);
//! without it they are empty. Piles are measured like the diagnosis' own simulations
//! (silhouettes at `--azimuths`, dem-repose). `--noise angle=1deg,height=1mm,base_radius=2mm,
//! mass=0.1g,profile=1mm` adds Gaussian measurement noise (one sd per value), seeded by `--seed`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use dem_integrator::scenario::{LoadedScenario, RunResult, Scenario};

use dem_calibrate::changes::Change;
use dem_calibrate::config::MeasurementConfig;
use dem_calibrate::observations::{self, ConditionSpec, ObservationsFile};
use dem_calibrate::simulate;
use dem_diagnose::pipeline::PileValues;
use dem_diagnose::synthetic::{Noise, NoiseDraws, measured};

/// Command-line arguments of `cargo xtask observe`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run output directories, optionally `NAME=DIR` to name (and group) their condition.
    #[arg(required = true)]
    pub results: Vec<String>,
    /// The observations file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Measurement noise, e.g. `angle=1deg,height=1mm,mass=0.1g` (default: none).
    #[arg(long, default_value = "")]
    pub noise: String,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The scenario of directories without a `scenario.ron`.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// A base scenario: conditions record how they differ from it.
    #[arg(long)]
    pub base: Option<PathBuf>,
    /// Silhouette azimuths per pile.
    #[arg(long, default_value_t = 4)]
    pub azimuths: usize,
    /// Silhouette width (pixels).
    #[arg(long, default_value_t = 600)]
    pub image_width: u32,
    /// Name of the observations file.
    #[arg(long, default_value = "observed simulations")]
    pub name: String,
}

fn read_scenario(path: &Path) -> Result<Scenario> {
    Ok(LoadedScenario::from_file(path).map_err(|e| anyhow::anyhow!("{e}"))?.scenario)
}

/// The scenario without what does not define a condition (seed, name, description).
fn condition_key(s: &Scenario) -> Result<String> {
    let mut s = s.clone();
    s.seed = 0;
    s.name.clear();
    s.description.clear();
    Ok(serde_json::to_string(&s)?)
}

/// The `Set` changes that turn `base` into `target` (leaf fields; whole lists where their
/// lengths differ; a whole value where its type differs).
pub fn differences(base: &Scenario, target: &Scenario) -> Result<Vec<Change>> {
    let mut a = base.clone();
    let mut b = target.clone();
    for s in [&mut a, &mut b] {
        s.seed = 0;
        s.name.clear();
        s.description.clear();
    }
    let a = serde_json::to_value(&a)?;
    let b = serde_json::to_value(&b)?;
    let mut out = Vec::new();
    diff(&a, &b, &mut Vec::new(), &mut out)?;
    Ok(out)
}

fn segment_of(item: &serde_json::Value, index: usize) -> String {
    let s = |k: &str| item.get(k).and_then(serde_json::Value::as_str).map(str::to_owned);
    s("name")
        .or_else(|| s("template"))
        .or_else(|| Some(format!("{}-{}", s("a")?, s("b")?)))
        .unwrap_or_else(|| index.to_string())
}

fn diff(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &mut Vec<String>,
    out: &mut Vec<Change>,
) -> Result<()> {
    use serde_json::Value;
    if a == b {
        return Ok(());
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) if x.len() == y.len() && x.keys().eq(y.keys()) => {
            // An enum variant ({"Repose": …}) is stepped through, as paths do.
            let variant =
                x.len() == 1 && x.keys().all(|k| k.starts_with(|c: char| c.is_ascii_uppercase()));
            for (k, va) in x {
                if !variant {
                    path.push(k.clone());
                }
                diff(va, &y[k], path, out)?;
                if !variant {
                    path.pop();
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (va, vb)) in x.iter().zip(y).enumerate() {
                let seg = segment_of(va, i);
                if seg != segment_of(vb, i) {
                    return set(path, b, out);
                }
                path.push(seg);
                diff(va, vb, path, out)?;
                path.pop();
            }
        }
        _ => set(path, b, out)?,
    }
    Ok(())
}

fn set(path: &[String], value: &serde_json::Value, out: &mut Vec<Change>) -> Result<()> {
    use serde::Deserialize;
    if path.is_empty() {
        bail!("the scenarios differ at the top level");
    }
    let value = ron::Value::deserialize(value.clone())
        .map_err(|e| anyhow::anyhow!("{}: no RON form for the value: {e}", path.join(".")))?;
    out.push(Change::Set { path: path.join("."), value });
    Ok(())
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let noise = Noise::parse(&args.noise).context("--noise")?;
    let base = args.base.as_deref().map(read_scenario).transpose().context("--base")?;
    let measurement = MeasurementConfig {
        azimuths: args.azimuths,
        image_width_px: args.image_width,
        band: (0.2, 0.8),
    };
    // (name given?, condition key, scenario, values) per directory.
    let mut groups: Vec<(String, String, Scenario, Vec<PileValues>)> = Vec::new();
    for item in &args.results {
        let (name, dir) = match item.split_once('=') {
            Some((n, d)) => (Some(n.to_owned()), PathBuf::from(d)),
            None => (None, PathBuf::from(item)),
        };
        let scenario_path = dir.join("scenario.ron");
        let scenario = if scenario_path.is_file() {
            read_scenario(&scenario_path)?
        } else if let Some(p) = &args.scenario {
            read_scenario(p)?
        } else {
            bail!("{}: no scenario.ron; give the scenario with --scenario", dir.display());
        };
        let result_path = dir.join("result.json");
        let text = std::fs::read_to_string(&result_path).with_context(|| {
            format!("reading {} (is it a finished run?)", result_path.display())
        })?;
        let result: RunResult = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a run result", result_path.display()))?;
        let job = simulate::job(dir.display().to_string(), scenario.clone())?;
        let values = PileValues::measure(&job, &result, &dir, &measurement)
            .with_context(|| format!("measuring {}", dir.display()))?;
        if let Some(why) = &values.unmeasured {
            eprintln!(
                "warning: {}: no angle ({why}); its other observables are kept",
                dir.display()
            );
        }
        let key = condition_key(&scenario)?;
        let label = name.clone().unwrap_or_else(|| scenario.name.clone());
        let found = groups.iter_mut().find(|g| match &name {
            Some(n) => &g.0 == n,
            None => g.1 == key,
        });
        match found {
            Some(g) => {
                if g.1 != key {
                    eprintln!(
                        "warning: {} is grouped with `{}` but its scenario differs beyond the seed",
                        dir.display(),
                        g.0
                    );
                }
                g.3.push(values);
            }
            None => {
                let mut label = label;
                if groups.iter().any(|g| g.0 == label) {
                    label = format!("{label}-{}", groups.len() + 1);
                }
                groups.push((label, key, scenario, vec![values]));
            }
        }
    }
    let mut draws = NoiseDraws::new(args.seed);
    let mut conditions = Vec::new();
    for (name, _, scenario, values) in &groups {
        let changes = match &base {
            Some(b) => differences(b, scenario)?,
            None => Vec::new(),
        };
        let model_paths = model_changes(&changes);
        if !model_paths.is_empty() {
            eprintln!(
                "note: condition `{name}` differs from --base in the model itself ({}): a \
                 diagnosis simulates these as part of the condition; to withhold them from it, \
                 give as --base a scenario that has them",
                model_paths.join(", ")
            );
        }
        conditions.push(ConditionSpec {
            name: name.clone(),
            description: format!(
                "{} simulated pile(s) of scenario `{}`",
                values.len(),
                scenario.name
            ),
            changes,
            measured: measured(&values.iter().collect::<Vec<_>>(), &noise, &mut draws),
        });
    }
    let file = ObservationsFile {
        name: args.name.clone(),
        description: format!("simulation results observed with noise `{}`", args.noise),
        source: "cargo xtask observe".into(),
        conditions,
    };
    let header = if base.is_none() {
        "// Written by `cargo xtask observe` without --base: the conditions' changes are empty.\n"
    } else {
        "// Written by `cargo xtask observe`.\n"
    };
    observations::write(&args.out, &file, header)?;
    // Read back as a check that the file is what `diagnose` accepts.
    observations::load(&args.out)?;
    println!("wrote {} conditions to {}", groups.len(), args.out.display());
    Ok(())
}

/// The paths of `changes` that alter the model rather than the test (the contact law, material
/// pairs, materials or particle templates).
fn model_changes(changes: &[Change]) -> Vec<String> {
    changes
        .iter()
        .filter_map(|c| match c {
            Change::Set { path, .. }
                if ["law", "pairs", "materials", "templates"].iter().any(|m| {
                    path.strip_prefix(m)
                        .is_some_and(|rest| rest.is_empty() || rest.starts_with('.'))
                }) =>
            {
                Some(path.clone())
            }
            _ => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_changes_of_the_model_are_noted() {
        let set = |path: &str| Change::Set { path: path.into(), value: ron::Value::Unit };
        let changes = [
            set("law.cohesion"),
            set("pairs.maize-maize.cohesion_energy_density"),
            set("rig.outlet_height"),
            set("lawful.thing"),
            set("templates"),
            set("factory.region"),
        ];
        assert_eq!(
            model_changes(&changes),
            ["law.cohesion", "pairs.maize-maize.cohesion_energy_density", "templates"]
        );
    }
}
