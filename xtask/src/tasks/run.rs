//! `cargo xtask run SCENARIO.ron [--threads N] [--out DIR] [--resume]`: one scenario.
//!
//! Shows a progress bar (simulated time of the maximum, bodies and spheres, contacts, ETA) on a
//! terminal and plain log lines elsewhere ([`dem_calibrate::progress`]), and writes into `--out` (default
//! `target/runs/<scenario name>`) `scenario.ron` (the scenario as run, standing alone: relative
//! paths resolved), `result.json`, `final.csv`, VTU snapshots at the scenario's interval and
//! `checkpoint.cbor`; `--resume` continues from the checkpoint to the same final state, bit for
//! bit, as an uninterrupted run. It prints a one-screen summary; the whole result is in
//! `result.json`. With its `scenario.ron` an output directory is a finished measurement that
//! `cargo xtask observe` reads as it stands.
//!
//! `--check` builds the world and prints its time step, what sets it and the run's size, with an
//! estimate of its wall time on the project's 2-core host: `sphere_steps` (every sphere present
//! from the first step, the run going to `max_time`: an upper bound) times the range of costs per
//! sphere-step measured over the shipped pours, [`NS_PER_SPHERE_STEP`].

use std::path::{Path, PathBuf};

use anyhow::Result;
use dem_integrator::scenario::RunResult;
use dem_integrator::scenario::{LoadedScenario, RunOptions, run_scenario};

use dem_calibrate::progress::Meter;

/// Wall time of one sphere for one step on one core of this project's 2-core host, counted as
/// steps run × spheres at the end, over the shipped funnel pours: the default calibration's straws
/// and films 87 ns (session 23, after the rolling lever's lanes were inlined), the quick
/// calibration 154 ns, the LIGGGHTS funnel deck's 4000 spheres 173–194 ns, the diagnosis
/// self-test's tiny piles 427 ns (sessions 21–22, engine revision 8, two piles at a time). Small
/// piles pay the funnel mesh and the per-step passes. (The throughput deck of E15, 21 000 spheres
/// in a box, runs at 56 ns: a pour is not that deck.)
const NS_PER_SPHERE_STEP: (f64, f64) = (80.0, 450.0);
/// The speed-up of each thread beyond the first (E16: ≥ 1.7× from one thread to two).
const EXTRA_THREAD_GAIN: f64 = 0.7;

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
        let threads = if args.threads == 0 {
            std::thread::available_parallelism().map_or(1, usize::from)
        } else {
            args.threads
        };
        let effective = 1.0 + EXTRA_THREAD_GAIN * (threads as f64 - 1.0);
        let minutes = |ns: f64| plan.cost.sphere_steps * ns * 1e-9 / 60.0 / effective;
        let mut json = serde_json::to_value(&plan)?;
        json["estimate"] = serde_json::json!({
            "threads": threads,
            "minutes_at_most": [minutes(NS_PER_SPHERE_STEP.0), minutes(NS_PER_SPHERE_STEP.1)],
            "ns_per_sphere_step_one_core": [NS_PER_SPHERE_STEP.0, NS_PER_SPHERE_STEP.1],
            "basis": "max_steps × spheres (all inserted, the run going to max_time: an upper bound) \
                      × the cost of a sphere-step measured over the shipped pours on the project's \
                      2-core host, from the cheapest to the dearest, over 1 + 0.7 per extra thread",
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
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
    let meter = Meter::new(
        "run",
        "µs simulated",
        (loaded.scenario.time.max_time * scale) as u64,
        "{bar:30} t = {msg} [{elapsed_precise} elapsed, ETA {eta_precise}]",
    );
    let result = run_scenario(&loaded, &options, &mut |p| {
        meter.set_message(format!(
            "{:.4}/{:.2} s (dt {:.2e} s) | {} bodies ({} inserted of {}), {} spheres | {} contacts | rms {:.2e} m/s",
            p.time, p.max_time, p.time_step, p.bodies, p.inserted.0, p.inserted.1, p.spheres, p.contacts, p.rms_speed
        ));
        meter.set_position((p.time * scale) as u64);
    });
    meter.finish();
    let result = result?;
    println!("{}", summary(&result, &out));
    Ok(())
}

/// A one-screen account of a finished run.
fn summary(r: &RunResult, out: &Path) -> String {
    let mut lines = vec![
        format!("{} — {}", r.scenario, r.law),
        format!(
            "{} at t = {:.4} s after {} steps of {:.3e} s (critical {:.3e} s, set by {})",
            if r.settled { "settled" } else { "NOT settled: max_time reached" },
            r.time,
            r.steps,
            r.time_step,
            r.critical_time_step,
            r.critical_pair
        ),
        format!(
            "bodies: {} inserted, {} removed ({:.4e} kg), {} left with {} spheres",
            r.inserted, r.removed, r.removed_mass, r.bodies, r.spheres
        ),
        format!("wall time {:.1} s on {} threads", r.wall_s, r.threads),
    ];
    if let Some(settled) = r.settling_time {
        lines.push(format!("calm from t = {settled:.4} s"));
    }
    if let Some(p) = &r.pile {
        let deg = |a: Option<f64>| a.map_or("none".to_owned(), |a| format!("{a:.2}°"));
        lines.push(format!(
            "pile: {} bodies, {:.4e} kg on the plate ({:.4e} kg left in the funnel), height {:.2} mm, base radius {:.2} mm",
            p.bodies_on_plate,
            p.mass_on_plate,
            p.mass_in_funnel,
            p.pile_height * 1e3,
            p.base_radius * 1e3
        ));
        lines.push(format!(
            "angle: geometric {}, profile {} ± {}",
            deg(p.geometric_angle_deg),
            deg(p.profile_angle_deg),
            deg(p.profile_angle_sd_deg)
        ));
    }
    if let Some(d) = &r.discharge {
        lines.push(format!(
            "discharge: {:.4e} kg through the outlet, 5–95 % from {:.3} to {:.3} s, {:.4e} kg/s",
            d.passed_mass, d.t05, d.t95, d.mass_flow_rate
        ));
    }
    let snapshots = r.files.iter().filter(|f| f.starts_with("snapshot-")).count();
    lines.push(format!(
        "files in {}: result.json (everything above and the profiles), {}",
        out.display(),
        r.files
            .iter()
            .filter(|f| !f.starts_with("snapshot-"))
            .cloned()
            .chain((snapshots > 0).then(|| format!("{snapshots} snapshots")))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    lines.join("\n")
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
    Ok(dem_calibrate::simulate::write_scenario(&target, &loaded.standalone(), &header)?)
}
