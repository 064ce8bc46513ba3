//! `cargo xtask calibrate`: the whole calibration in one command (issue #7), a command line over
//! [`dem_calibrate`].
//!
//! The library designs, simulates (here through the runner `--executor` builds), measures,
//! analyses, verifies and compares; this task reads the arguments, prints where it stands, and
//! writes `report.md`, `summary.json` and the plots from the [`dem_calibrate::Calibration`]
//! (`calibration/report.rs`).
//!
//! `--responses FILE.csv` skips the simulations and analyses the given responses (a header row,
//! one column per factor in coded units named as in the configuration, the response last).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dem_calibrate::{
    CalibrateOptions, Calibration, CalibrationConfig, Plan, Store, analyse_responses,
    read_responses,
};

use crate::calibration::report;
use crate::executor::ExecutorArgs;

/// The embedded default calibration, so that `cargo xtask calibrate` works from any directory.
pub const DEFAULT_CONFIG_PATH: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../data/calibration/default.ron");

/// Command-line arguments of `cargo xtask calibrate`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// The calibration configuration (RON); the embedded default `data/calibration/default.ron`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The small profile (a few hundred particles; the CI smoke test). Same as `--profile quick`.
    #[arg(long, conflicts_with = "profile")]
    pub quick: bool,
    /// The simulation profile of the configuration (`quick`, `default`, `paper`, …).
    #[arg(long)]
    pub profile: Option<String>,
    /// Swap the contact law of the base scenario for another registered one (e.g. `hertz-mindlin`).
    #[arg(long)]
    pub law: Option<String>,
    /// Analyse these responses instead of simulating (CSV: coded factors named as in the config,
    /// response last).
    #[arg(long)]
    pub responses: Option<PathBuf>,
    /// Output directory (default `target/calibrate/<name>/`, `<name>-<profile>` for other profiles).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Ignore finished simulations in the result store and run everything again.
    #[arg(long)]
    pub fresh: bool,
    /// Simulations run in parallel (default: the number of cores).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Run (or complete) the design simulations and stop before measuring and analysing them.
    #[arg(long)]
    pub simulate_only: bool,
    /// Where the simulations run (this machine, or a Slurm cluster).
    #[command(flatten)]
    pub executor: ExecutorArgs,
}

/// Runs the calibration.
pub fn run(args: Args) -> Result<()> {
    let config_path = args.config.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_CONFIG_PATH));
    let config = CalibrationConfig::load(&config_path)?;
    let profile_name = match (&args.profile, args.quick) {
        (Some(p), _) => p.clone(),
        (None, true) => "quick".to_owned(),
        (None, false) => "default".to_owned(),
    };
    let default_out = if profile_name == "default" || args.responses.is_some() {
        config.name.clone()
    } else {
        format!("{}-{profile_name}", config.name)
    };
    let out =
        args.out.clone().unwrap_or_else(|| workspace_target().join("calibrate").join(default_out));
    // Fails here, before any simulation, when the output directory is not writable.
    Store::open(&out)?;
    match &args.responses {
        Some(path) => {
            let responses = read_responses(&config, path)?;
            for warning in &responses.warnings {
                eprintln!("warning: {warning}");
            }
            let calibration = analyse_responses(&config, &config_path, &responses, path)?;
            finish(&out, &config, &calibration)
        }
        None => calibrate(&config, &config_path, profile_name, &args, &out),
    }
}

/// The full pipeline through the library's stages, with a line at each: design, simulations,
/// measurement, analysis, verification; then the report.
fn calibrate(
    config: &CalibrationConfig,
    config_path: &Path,
    profile_name: String,
    args: &Args,
    out: &Path,
) -> Result<()> {
    let options = CalibrateOptions {
        config_file: config_path.to_owned(),
        profile: profile_name,
        law: args.law.clone(),
        out: Some(out.to_owned()),
    };
    let plan = Plan::new(config, &options)?;
    let store = Store::open(&out.join("runs"))?;
    let workers =
        args.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let runner = args.executor.build(workers, &out.join("slurm"))?;
    if args.fresh {
        store.clear().context("--fresh: clearing the result store")?;
        runner.forget().context("--fresh")?;
    }
    let stored = plan.jobs().iter().filter(|j| store.contains(&j.key)).count();
    eprintln!(
        "calibrate {} ({}): {} design points × {} repeats = {} piles, {} already in the store; {}",
        config.name,
        options.profile,
        plan.points(),
        plan.repeats(),
        plan.jobs().len(),
        stored,
        runner.describe()
    );
    let Some(results) = plan.simulate(runner.as_ref(), &store)? else {
        eprintln!(
            "--dry-run: nothing was submitted (the verification piles follow from the design's results)"
        );
        return Ok(());
    };
    if args.simulate_only {
        eprintln!(
            "--simulate-only: {} design piles are in {}",
            results.len(),
            store.dir("").display()
        );
        return Ok(());
    }
    let calibration = plan.finish(runner.as_ref(), &store, &results)?;
    finish(out, config, &calibration)
}

/// Writes the report and prints the optimum and the verification.
fn finish(out: &Path, config: &CalibrationConfig, calibration: &Calibration) -> Result<()> {
    let files = report::write(out, config, calibration)?;
    let o = &calibration.optimum;
    println!(
        "optimum: {} → predicted {:.2}° (target {:.2}°{})",
        config
            .factor_names()
            .iter()
            .zip(calibration.optimum_actual())
            .map(|(n, v)| format!("{n} = {:.3}", v.unwrap_or(f64::NAN)))
            .collect::<Vec<_>>()
            .join(", "),
        o.predicted_deg,
        config.target.angle_deg,
        if o.target_reachable {
            String::new()
        } else {
            format!(", not reachable in the box: best reachable {:.2}°", o.best_reachable_deg)
        }
    );
    if let Some(v) = &calibration.verification {
        println!(
            "verification: {:.2}° ± {:.2}° over {} piles, {:.2} % from the physical {:.2}°",
            v.mean_deg,
            v.sd_deg,
            v.angles_deg.len(),
            v.relative_error_percent,
            v.target_deg
        );
    }
    println!("wrote {} files; report: {}", files.len(), out.join("report.md").display());
    Ok(())
}

/// The workspace's `target/` directory (honouring `CARGO_TARGET_DIR`).
pub fn workspace_target() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| {
        let xtask = Path::new(env!("CARGO_MANIFEST_DIR"));
        xtask.parent().unwrap_or(xtask).join("target")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--responses data/table4.csv` on the default configuration gives the study's analysis and
    /// optimum (paper-facts.md): a ≈ 0.228, b ≈ 0.673, c = 0.300, 51.85° predicted, target 54.1°
    /// unreachable in the box. Tolerances: the study prints three decimals for the factors and two
    /// for the angle, so half a unit of the last printed digit.
    #[test]
    fn study_responses_give_the_study_optimum() -> Result<()> {
        let out = std::env::temp_dir().join(format!("calibrate-responses-{}", std::process::id()));
        let table4 = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/table4.csv"));
        run(Args { responses: Some(table4), out: Some(out.clone()), ..Args::default() })?;
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json"))?)?;
        let optimum = &summary["optimum"];
        let get = |k: &str| optimum["actual"][k].as_f64().unwrap_or(f64::NAN);
        assert!((get("a") - 0.228).abs() <= 0.0005, "a = {}", get("a"));
        assert!((get("b") - 0.673).abs() <= 0.0005, "b = {}", get("b"));
        assert!((get("c") - 0.300).abs() <= 0.0005, "c = {}", get("c"));
        let predicted = optimum["predicted_deg"].as_f64().unwrap_or(f64::NAN);
        assert!((predicted - 51.85).abs() <= 0.005, "predicted {predicted}");
        assert_eq!(optimum["target_reachable"], serde_json::Value::Bool(false));
        let r2 = summary["fit"]["r2"].as_f64().unwrap_or(f64::NAN);
        assert!((r2 - 0.9653).abs() <= 0.00005, "R² {r2}");
        for file in [
            "report.md",
            "predicted-vs-actual.png",
            "effects.svg",
            "contour-bc.png",
            "surface-bc.png",
            "residuals-normal.png",
            "cooks-distance.svg",
            "box-cox.png",
        ] {
            assert!(out.join(file).is_file(), "{file} missing");
        }
        std::fs::remove_dir_all(&out)?;
        Ok(())
    }
}
