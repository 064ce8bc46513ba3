//! `cargo xtask run SCENARIO.ron [--threads N] [--out DIR] [--resume]`: one scenario.
//!
//! Shows a progress bar (simulated time of the maximum, bodies and spheres, contacts, ETA) and
//! writes into `--out` (default `target/runs/<scenario name>`) `scenario.ron` (the scenario as
//! run, standing alone: relative paths resolved), `result.json`, `final.csv`, VTU snapshots at
//! the scenario's interval and `checkpoint.cbor`; `--resume` continues from the checkpoint to the
//! same final state, bit for bit, as an uninterrupted run. With its `scenario.ron` an output
//! directory is a finished measurement that `cargo xtask observe` reads as it stands.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dem_integrator::scenario::{LoadedScenario, RunOptions, run_scenario};
use indicatif::{ProgressBar, ProgressStyle};

/// Command-line arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (RON).
    scenario: PathBuf,
    /// Worker threads (0: all cores). Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Output directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue from the checkpoint in the output directory.
    #[arg(long)]
    resume: bool,
    /// Stop after this much simulated time with a checkpoint (to try `--resume`).
    #[arg(long)]
    stop_at: Option<f64>,
    /// Only build the world and print its time step, the pair that sets it and each template's
    /// mass and contact mass (JSON); simulate nothing.
    #[arg(long)]
    check: bool,
}

/// Runs the scenario.
pub fn run(args: Args) -> Result<()> {
    let loaded = LoadedScenario::from_file(&args.scenario)?;
    if args.check {
        let plan = dem_integrator::scenario::time_step_plan(&loaded)?;
        println!("{}", serde_json::to_string_pretty(&plan)?);
        return Ok(());
    }
    let out = args.out.unwrap_or_else(|| PathBuf::from("target/runs").join(&loaded.scenario.name));
    keep_scenario(&loaded, &args.scenario, &out)?;
    let options = RunOptions {
        threads: args.threads,
        out_dir: out.clone(),
        resume: args.resume,
        stop_at: args.stop_at,
    };
    let scale = 1e6; // the bar counts simulated microseconds
    let bar = ProgressBar::new((loaded.scenario.time.max_time * scale) as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} t = {msg} [{elapsed_precise} elapsed, ETA {eta_precise}]",
        )
        .context("progress style")?,
    );
    let result = run_scenario(&loaded, &options, &mut |p| {
        bar.set_position((p.time * scale) as u64);
        bar.set_message(format!(
            "{:.4}/{:.2} s (dt {:.2e} s) | {} bodies ({} inserted of {}), {} spheres | {} contacts | rms {:.2e} m/s",
            p.time, p.max_time, p.time_step, p.bodies, p.inserted.0, p.inserted.1, p.spheres, p.contacts, p.rms_speed
        ));
    });
    bar.finish();
    let result = result?;
    println!("{}", serde_json::to_string_pretty(&result)?);
    println!("results in {}", out.display());
    Ok(())
}

/// Writes the scenario as run into `out/scenario.ron`, unless it was read from that very file
/// (a stored job or a cluster task runs its own `scenario.ron` into its own directory).
fn keep_scenario(loaded: &LoadedScenario, source: &Path, out: &Path) -> Result<()> {
    let target = out.join("scenario.ron");
    let same_file = match (source.canonicalize(), target.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same_file {
        return Ok(());
    }
    let header = format!("// The scenario of this run, as read from {}.\n", source.display());
    crate::calibration::simulate::write_scenario(&target, &loaded.standalone(), &header)
}
