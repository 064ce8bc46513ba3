//! `cargo xtask bench-pile`: the speed of one calibration pile by phase (issue #32).
//!
//! The box decks of `bench-pour` are LIGGGHTS's throughput benchmarks; the work users run is a
//! funnel pour of a thousand straws. This task runs a scenario file (by default the default
//! calibration's own pile, `data/calibration/default.scenario.ron`, whose stalk–stalk pair is
//! the design's centre point a, b, c = 0.2, 0.5, 0.2) `--repeats` times and reports, per phase
//! ([`crate::pour_speed`]: the pour until every body is inserted, then the settle), the steps,
//! the wall time, steps per second and sphere-steps per second, with the medians over the
//! repeats. With `--scaling` it also runs the pile on one thread beside every `--threads` run
//! (alternating which goes first, so that a drift of the host's speed favours neither) and
//! reports the median ratio of their wall times and whether every run ended in the same state
//! to the bit (`same_bits`: the final `final.csv`, every sphere's position and velocity written
//! to round-trip precision, byte for byte).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dem_integrator::scenario::{LoadedScenario, RunOptions, run_scenario};
use serde::Serialize;

use crate::pour_speed::{PhaseSpeed, PourSpeed, Timeline, median};

/// The default calibration's base scenario.
const DEFAULT_PILE: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../data/calibration/default.scenario.ron");

/// Command-line arguments of `cargo xtask bench-pile`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario to run (default: the default calibration's pile at the design centre).
    pub scenario: Option<PathBuf>,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Runs of the pile (medians are reported).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Also run on one thread beside every run and compare the final states bit for bit.
    #[arg(long)]
    pub scaling: bool,
    /// Output directory of the runs (default `target/bench-pile/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print JSON only.
    #[arg(long)]
    pub json: bool,
}

/// One run of the pile.
#[derive(Clone, Debug, Serialize)]
pub struct PileRun {
    /// Worker threads.
    pub threads: usize,
    /// Wall time of the whole run, set-up and output included (s).
    pub wall_s: f64,
    /// Speed by phase.
    pub speed: PourSpeed,
    /// Simulated time (s).
    pub sim_time: f64,
    /// Bodies and spheres at the end.
    pub bodies: usize,
    /// Spheres at the end.
    pub spheres: usize,
    /// The final state as written (`final.csv`), kept to compare runs.
    #[serde(skip)]
    pub final_state: Vec<u8>,
}

/// One phase's medians over the runs.
#[derive(Clone, Debug, Serialize)]
pub struct PhaseMedians {
    /// The phase (`pour`, `settle`, `whole run`).
    pub phase: &'static str,
    /// Median steps.
    pub steps: f64,
    /// Median wall time (s).
    pub wall_s: f64,
    /// Median steps per second.
    pub steps_per_s: f64,
    /// Median sphere-steps per second.
    pub sphere_steps_per_s: f64,
}

/// What the task reports.
#[derive(Clone, Debug, Serialize)]
pub struct PileBench {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Every run at `--threads`, in order.
    pub runs: Vec<PileRun>,
    /// The medians by phase.
    pub phases: Vec<PhaseMedians>,
    /// The one-thread runs of `--scaling`.
    pub one_thread: Vec<PileRun>,
    /// Median of one-thread wall time / `--threads` wall time, over the pairs.
    pub speedup: Option<f64>,
    /// Whether every run (both thread counts) ended in the same state, to the bit.
    pub same_bits: Option<bool>,
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let scenario = args.scenario.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_PILE));
    let loaded = LoadedScenario::from_file(&scenario)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::tasks::calibrate::workspace_target().join("bench-pile"));
    let mut runs = Vec::new();
    let mut one_thread = Vec::new();
    for k in 0..args.repeats.max(1) {
        let one = |k: usize| run_once(&loaded, 1, &out.join(format!("run-{k}-1")), args.json);
        if args.scaling && k % 2 == 0 {
            one_thread.push(one(k)?);
        }
        let dir = out.join(format!("run-{k}-{}", args.threads));
        runs.push(run_once(&loaded, args.threads, &dir, args.json)?);
        if args.scaling && k % 2 == 1 {
            one_thread.push(one(k)?);
        }
    }
    let bench = summarise(scenario, runs, one_thread, args.scaling);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&bench)?);
    } else {
        print_table(&bench);
    }
    Ok(())
}

fn run_once(loaded: &LoadedScenario, threads: usize, dir: &Path, quiet: bool) -> Result<PileRun> {
    let options = RunOptions { threads, out_dir: dir.to_path_buf(), ..RunOptions::default() };
    let mut timeline = Timeline::start();
    let result = run_scenario(loaded, &options, &mut |p| timeline.record(p))?;
    let final_csv = dir.join("final.csv");
    let final_state =
        std::fs::read(&final_csv).with_context(|| format!("reading {}", final_csv.display()))?;
    if !quiet {
        eprintln!(
            "{} thread(s): {:.2} s wall, {} steps, {} bodies",
            threads, result.wall_s, result.steps, result.bodies
        );
    }
    Ok(PileRun {
        threads,
        wall_s: result.wall_s,
        speed: timeline.speed(),
        sim_time: result.time,
        bodies: result.bodies,
        spheres: result.spheres,
        final_state,
    })
}

/// The medians by phase, the scaling ratio and the bit comparison.
fn summarise(
    scenario: PathBuf,
    runs: Vec<PileRun>,
    one_thread: Vec<PileRun>,
    scaling: bool,
) -> PileBench {
    let phases = ["pour", "settle", "whole run"]
        .into_iter()
        .enumerate()
        .map(|(k, phase)| {
            let of = |f: &dyn Fn(&PhaseSpeed) -> f64| {
                median(runs.iter().map(|r| f(&r.speed.phases()[k].1))).unwrap_or(0.0)
            };
            PhaseMedians {
                phase,
                steps: of(&|p| p.steps as f64),
                wall_s: of(&|p| p.wall_s),
                steps_per_s: of(&|p| p.steps_per_s().unwrap_or(0.0)),
                sphere_steps_per_s: of(&|p| p.sphere_steps_per_s().unwrap_or(0.0)),
            }
        })
        .collect();
    let speedup = if scaling {
        median(one_thread.iter().zip(&runs).map(|(one, many)| one.wall_s / many.wall_s))
    } else {
        None
    };
    let same_bits = scaling.then(|| {
        let first = &runs[0].final_state;
        runs.iter().chain(&one_thread).all(|r| &r.final_state == first)
    });
    PileBench { scenario, runs, phases, one_thread, speedup, same_bits }
}

fn print_table(bench: &PileBench) {
    let runs = &bench.runs;
    println!(
        "{}: {} run(s) on {} thread(s), {} bodies / {} spheres at the end",
        bench.scenario.display(),
        runs.len(),
        runs.first().map_or(0, |r| r.threads),
        runs.first().map_or(0, |r| r.bodies),
        runs.first().map_or(0, |r| r.spheres)
    );
    let mut table =
        crate::markdown::Table::new(["phase", "steps", "wall (s)", "steps/s", "sphere-steps/s"]);
    for p in &bench.phases {
        table.row([
            p.phase.to_owned(),
            format!("{:.0}", p.steps),
            format!("{:.2}", p.wall_s),
            format!("{:.0}", p.steps_per_s),
            format!("{:.3e}", p.sphere_steps_per_s),
        ]);
    }
    print!("{}", table.render());
    if let Some(s) = bench.speedup {
        println!("one thread / {} threads: {s:.2}×", runs[0].threads);
    }
    if let Some(same) = bench.same_bits {
        println!("same bits on every run and thread count: {same}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_with(wall_s: f64, state: &[u8]) -> PileRun {
        let phase = |steps: u64, wall_s: f64| PhaseSpeed { steps, wall_s, sphere_steps: 0.0 };
        PileRun {
            threads: 2,
            wall_s,
            speed: PourSpeed { pour: phase(100, wall_s / 2.0), settle: phase(300, wall_s / 2.0) },
            sim_time: 1.0,
            bodies: 10,
            spheres: 40,
            final_state: state.to_vec(),
        }
    }

    /// Medians by phase, the one-thread ratio, and a state that differs in one byte is not the
    /// same bits.
    #[test]
    fn the_summary_takes_medians_and_compares_every_state() {
        let runs = vec![run_with(2.0, b"a"), run_with(4.0, b"a"), run_with(3.0, b"a")];
        let ones = vec![run_with(6.0, b"a"), run_with(6.0, b"a"), run_with(6.0, b"b")];
        let bench = summarise(PathBuf::from("x.ron"), runs, ones, true);
        assert_eq!(bench.phases[0].phase, "pour");
        assert_eq!(bench.phases[0].wall_s, 1.5);
        assert_eq!(bench.phases[1].steps_per_s, 300.0 / 1.5);
        assert_eq!(bench.phases[2].steps, 400.0);
        assert_eq!(bench.speedup, Some(2.0));
        assert_eq!(bench.same_bits, Some(false));
        let runs = vec![run_with(2.0, b"a")];
        let bench = summarise(PathBuf::from("x.ron"), runs, vec![], false);
        assert_eq!((bench.speedup, bench.same_bits), (None, None));
    }
}
