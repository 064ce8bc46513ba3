//! `cargo xtask bench-pour`: the engine on the LIGGGHTS reference pour decks.
//!
//! Builds exactly the case of `benches/liggghts/in.pour` (or `in.pour-clumps` with `--clumps`; see
//! `dem_integrator::decks`), runs `--steps` steps on `--threads` threads and prints
//! `{"spheres", "steps", "wall_s", "sphere_steps_per_s", "contacts_final"}` (also `bodies`,
//! `threads`, `rebuilds`). With `--liggghts DIR` it also runs the LIGGGHTS deck from `DIR` with
//! the same N and STEPS if `liggghts` is on the PATH, on one core, and prints both wall times,
//! their ratio and the throughput ratio (sphere-steps per second: the codes insert different
//! numbers of spheres; LIGGGHTS is never needed to build or test the project). `--repeats K`
//! runs the pair K times, alternately, and prints medians with every run under `runs`: the
//! host's speed drifts by several per cent within minutes (VALIDATION E14), and a drift slows
//! both codes of an alternating pair alike.
//!
//! `--scaling` measures the step from one thread to `--threads` the same way: every repeat runs
//! the deck on one thread and on `--threads`, in alternating order, and prints the median of the
//! pairs' wall-time ratios (`speedup_vs_one_thread`) and whether every run ended in the same
//! state, bit for bit (`same_bits`; the engine's determinism across thread counts).
//!
//! `--study-scale` builds the study's full-scale system instead (8000 hollow straws of 180
//! spheres and 152 films of 100) and reports its peak memory, dispersed, or with `--dense` as
//! a settled bed (a tile settled in a box and repeated side by side, see
//! `dem_integrator::decks::study_scale_tiled_world`).

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result};
use dem_contact::{ContactLaw, LawVisitor};
use dem_integrator::decks;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

/// Command-line arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Seven-sphere straws (`in.pour-clumps`) instead of single spheres (`in.pour`).
    #[arg(long)]
    clumps: bool,
    /// Number of bodies (LIGGGHTS `N`).
    #[arg(long, default_value_t = 20_000)]
    n: u64,
    /// Steps timed after insertion (LIGGGHTS `STEPS`).
    #[arg(long, default_value_t = 20_000)]
    steps: u64,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Insertion seed.
    #[arg(long, default_value_t = 32_452_867)]
    seed: u64,
    /// Print JSON only.
    #[arg(long)]
    json: bool,
    /// Also run the LIGGGHTS deck found in this directory (needs `liggghts` on the PATH).
    #[arg(long)]
    liggghts: Option<PathBuf>,
    /// Run the deck this many times (with `--liggghts`, ours and LIGGGHTS alternately, so that
    /// a host whose speed drifts slows both alike) and report medians, every run listed under
    /// `runs`.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    repeats: u32,
    /// Also run the deck on one thread beside every `--threads` run (alternating which goes
    /// first) and report the median ratio of their wall times and whether their final states
    /// agree bit for bit.
    #[arg(long, conflicts_with_all = ["liggghts", "study_scale"])]
    scaling: bool,
    /// Instead of a deck, build the study's full-scale system (8000 hollow straws of 180
    /// spheres + 152 films of 100, HSCM), run `--steps` steps and report the peak memory.
    #[arg(long)]
    study_scale: bool,
    /// With `--study-scale`: the system as a dense bed instead of dispersed (one tile of 53
    /// straws and a film settled in a box, repeated 152 times side by side), so that the peak
    /// memory includes a pile's neighbour list and contact history.
    #[arg(long, requires = "study_scale")]
    dense: bool,
}

struct StudyScale {
    steps: u64,
    seed: u64,
}

impl LawVisitor for StudyScale {
    type Output = Result<serde_json::Value>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<serde_json::Value> {
        let mut world = decks::study_scale_world(law, self.seed)?;
        memory_run(&mut world, self.steps)
    }
}

/// Runs `steps` steps and reports the system's size, neighbour pairs, wall time, time step and
/// the process's peak memory.
fn memory_run<L: ContactLaw>(
    world: &mut dem_integrator::World<L>,
    steps: u64,
) -> Result<serde_json::Value> {
    let start = Instant::now();
    world.run(steps)?;
    let wall_s = start.elapsed().as_secs_f64();
    Ok(json!({
        "bodies": world.body_count(),
        "spheres": world.sphere_count(),
        "neighbour_pairs": world.neighbour_pairs(),
        "steps": steps,
        "wall_s": wall_s,
        "time_step": world.time_step(),
        "peak_rss_mib": peak_rss_mib(),
    }))
}

/// The dense study system: settles one tile, then runs the tiled full-scale bed.
struct DenseStudyScale {
    spec: dem_contact::LawSpec,
    steps: u64,
    seed: u64,
}

/// A tile is settled when the bodies' root-mean-square speed stays below this (m/s) for
/// [`SETTLED_CHECKS`] checks in a row, or at [`SETTLE_MAX_TIME`].
const SETTLED_SPEED: f64 = 0.005;
const SETTLED_CHECKS: u32 = 5;
const SETTLE_CHECK_INTERVAL: f64 = 0.01;
const SETTLE_MAX_TIME: f64 = 1.5;

impl LawVisitor for DenseStudyScale {
    type Output = Result<serde_json::Value>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<serde_json::Value> {
        let mut tile = decks::study_scale_tile(law, self.seed)?;
        let mass: f64 = tile.bodies().map(|b| b.mass()).sum();
        let steps_per_check = (SETTLE_CHECK_INTERVAL / tile.time_step()).ceil() as u64;
        let bar = ProgressBar::new((SETTLE_MAX_TIME * 1000.0) as u64);
        bar.set_style(
            ProgressStyle::with_template("settling one tile {bar:30} t = {pos} ms, {msg}")
                .context("progress style")?,
        );
        let mut quiet_checks = 0;
        while quiet_checks < SETTLED_CHECKS && tile.time() < SETTLE_MAX_TIME {
            tile.run(steps_per_check)?;
            let rms_speed = (2.0 * tile.kinetic_energy() / mass).sqrt();
            quiet_checks = if rms_speed < SETTLED_SPEED { quiet_checks + 1 } else { 0 };
            bar.set_position((tile.time() * 1000.0) as u64);
            bar.set_message(format!("rms speed {:.1} mm/s", rms_speed * 1000.0));
        }
        bar.finish_and_clear();
        let settled = quiet_checks >= SETTLED_CHECKS;
        let bed_top = tile.sphere_positions().map(|(p, r)| p.z + r).fold(0.0, f64::max);
        let tile_json = json!({
            "bodies": tile.body_count(),
            "spheres": tile.sphere_count(),
            "settled": settled,
            "settle_time_s": tile.time(),
            "bed_top_m": bed_top,
            "neighbour_pairs_per_sphere": tile.neighbour_pairs() as f64 / tile.sphere_count() as f64,
            "contacts_per_sphere": tile.contacts() as f64 / tile.sphere_count() as f64,
        });
        let tiled = TiledStudyScale { tile: &tile, steps: self.steps };
        let mut out = self.spec.dispatch(tiled)??;
        out["tile"] = tile_json;
        Ok(out)
    }
}

struct TiledStudyScale<'a, T: ContactLaw> {
    tile: &'a dem_integrator::World<T>,
    steps: u64,
}

impl<T: ContactLaw> LawVisitor for TiledStudyScale<'_, T> {
    type Output = Result<serde_json::Value>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<serde_json::Value> {
        let mut world = decks::study_scale_tiled_world(law, self.tile)?;
        let mut out = memory_run(&mut world, self.steps)?;
        let spheres = world.sphere_count() as f64;
        out["neighbour_pairs_per_sphere"] = json!(world.neighbour_pairs() as f64 / spheres);
        out["contacts"] = json!(world.contacts());
        out["contacts_per_sphere"] = json!(world.contacts() as f64 / spheres);
        Ok(out)
    }
}

/// Peak resident memory of this process (MiB), from `/proc/self/status` (Linux).
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

struct Measure {
    n: u64,
    clumps: bool,
    steps: u64,
    seed: u64,
}

struct Measured {
    spheres: usize,
    bodies: usize,
    wall_s: f64,
    contacts: usize,
    rebuilds: u64,
    timings: dem_integrator::PhaseTimings,
    /// [`dem_integrator::World::state_hash`] of the final state.
    state_hash: u64,
}

impl LawVisitor for Measure {
    type Output = Result<Measured>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<Measured> {
        let mut world = decks::pour_deck(law, self.n, self.clumps, self.seed)?;
        let start = Instant::now();
        world.run(self.steps)?;
        let wall_s = start.elapsed().as_secs_f64();
        Ok(Measured {
            spheres: world.sphere_count(),
            bodies: world.body_count(),
            wall_s,
            contacts: world.contacts(),
            rebuilds: world.rebuilds(),
            timings: world.timings(),
            state_hash: world.state_hash(),
        })
    }
}

/// Runs the benchmark.
pub fn run(args: Args) -> Result<()> {
    if args.study_scale {
        let spec = dem_contact::LawSpec::new("hscm").with_rolling(dem_contact::RollingSpec::Cdt);
        let out = if args.dense {
            let visitor =
                DenseStudyScale { spec: spec.clone(), steps: args.steps, seed: args.seed };
            dem_integrator::with_threads(args.threads, || spec.dispatch(visitor))???
        } else {
            let visitor = StudyScale { steps: args.steps, seed: args.seed };
            dem_integrator::with_threads(args.threads, || spec.dispatch(visitor))???
        };
        println!("{out}");
        return Ok(());
    }
    let measure_on = |threads: usize| -> Result<Measured> {
        let measure =
            Measure { n: args.n, clumps: args.clumps, steps: args.steps, seed: args.seed };
        dem_integrator::with_threads(threads, || decks::pour_law().dispatch(measure))??
    };
    let mut runs: Vec<(Measured, Option<LiggghtsRun>)> = Vec::new();
    let mut one_thread: Vec<Measured> = Vec::new();
    for k in 0..args.repeats {
        // Alternating which goes first, so that a drift of the host's speed within a pair
        // favours neither side over the repeats.
        if args.scaling && k % 2 == 0 {
            one_thread.push(measure_on(1)?);
        }
        let m = measure_on(args.threads)?;
        if args.scaling && k % 2 == 1 {
            one_thread.push(measure_on(1)?);
        }
        let theirs = match &args.liggghts {
            Some(dir) => run_liggghts(dir, &args)?,
            None => None,
        };
        runs.push((m, theirs));
    }
    let steps = args.steps as f64;
    let ours_rate = |m: &Measured| m.spheres as f64 * steps / m.wall_s;
    let their_rate = |l: &LiggghtsRun| l.spheres.map(|n| n as f64 * steps / l.wall_s);
    // The run of median wall time stands for ours (its phases are printed).
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| runs[a].0.wall_s.total_cmp(&runs[b].0.wall_s));
    let m = &runs[order[order.len() / 2]].0;
    let mut out = json!({
        "spheres": m.spheres,
        "bodies": m.bodies,
        "steps": args.steps,
        "threads": if args.threads == 0 { rayon::current_num_threads() } else { args.threads },
        "wall_s": median(runs.iter().map(|(m, _)| m.wall_s)),
        "sphere_steps_per_s": median(runs.iter().map(|(m, _)| ours_rate(m))),
        "contacts_final": m.contacts,
        "rebuilds": m.rebuilds,
        "phase_s": m.timings,
    });
    if args.liggghts.is_some() {
        let paired: Vec<(&Measured, &LiggghtsRun)> =
            runs.iter().filter_map(|(m, l)| l.as_ref().map(|l| (m, l))).collect();
        if paired.is_empty() {
            out["liggghts_wall_s"] = json!(null);
        } else {
            out["liggghts_wall_s"] = json!(median(paired.iter().map(|(_, l)| l.wall_s)));
            out["speedup_vs_liggghts"] =
                json!(median(paired.iter().map(|(m, l)| l.wall_s / m.wall_s)));
            // The decks insert by random sequential addition, so the two codes place different
            // numbers of spheres in the same volume: throughput (sphere-steps per second) is
            // the fair comparison, each run against the LIGGGHTS run beside it.
            let throughput: Vec<(f64, f64, u64)> = paired
                .iter()
                .filter_map(|(m, l)| {
                    let theirs = their_rate(l)?;
                    Some((theirs, ours_rate(m) / theirs, l.spheres?))
                })
                .collect();
            if let Some(&(_, _, spheres)) = throughput.first() {
                out["liggghts_spheres"] = json!(spheres);
                out["liggghts_sphere_steps_per_s"] = json!(median(throughput.iter().map(|t| t.0)));
                out["throughput_vs_liggghts"] = json!(median(throughput.iter().map(|t| t.1)));
            }
        }
    }
    // Each `--threads` run against the one-thread run beside it (none without `--scaling`).
    let speedups: Vec<f64> =
        runs.iter().zip(&one_thread).map(|((m, _), one)| one.wall_s / m.wall_s).collect();
    if args.scaling {
        out["one_thread_wall_s"] = json!(median(one_thread.iter().map(|m| m.wall_s)));
        out["speedup_vs_one_thread"] = json!(median(speedups.iter().copied()));
        out["same_bits"] = json!(
            runs.iter()
                .map(|(m, _)| m.state_hash)
                .chain(one_thread.iter().map(|m| m.state_hash))
                .all(|h| h == m.state_hash)
        );
    }
    if args.repeats > 1 || args.scaling {
        out["runs"] = runs
            .iter()
            .enumerate()
            .map(|(k, (m, l))| {
                let mut run = json!({"wall_s": m.wall_s, "sphere_steps_per_s": ours_rate(m)});
                if let (Some(one), Some(speedup)) = (one_thread.get(k), speedups.get(k)) {
                    run["one_thread_wall_s"] = json!(one.wall_s);
                    run["speedup_vs_one_thread"] = json!(speedup);
                }
                if let Some(l) = l {
                    run["liggghts_wall_s"] = json!(l.wall_s);
                    if let Some(theirs) = their_rate(l) {
                        run["throughput_vs_liggghts"] = json!(ours_rate(m) / theirs);
                    }
                }
                run
            })
            .collect();
    }
    if args.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}

/// The median of the values ([`crate::pour_speed::median`]); NaN for none, which the JSON
/// prints as null.
fn median(values: impl Iterator<Item = f64>) -> f64 {
    crate::pour_speed::median(values).unwrap_or(f64::NAN)
}

/// What a LIGGGHTS run took.
struct LiggghtsRun {
    /// Loop time of the timed run (s), or the process wall time if the log has none.
    wall_s: f64,
    /// Atoms (spheres) in the timed run, from the log.
    spheres: Option<u64>,
}

/// Runs the LIGGGHTS deck on one core and reads the timed (second) run's loop time and atom
/// count from its output. `None` when LIGGGHTS is not installed.
fn run_liggghts(dir: &std::path::Path, args: &Args) -> Result<Option<LiggghtsRun>> {
    let deck = if args.clumps { "in.pour-clumps" } else { "in.pour" };
    if !dir.join(deck).is_file() {
        anyhow::bail!("{}: no {deck} there", dir.display());
    }
    let start = Instant::now();
    let output = match Command::new("liggghts")
        .current_dir(dir)
        .args(["-var", "N", &args.n.to_string(), "-var", "STEPS", &args.steps.to_string()])
        .args(["-in", deck, "-log", "none"])
        .env("OMP_NUM_THREADS", "1")
        .output()
    {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!("liggghts is not installed: skipping the side-by-side run");
            return Ok(None);
        }
        Err(e) => return Err(e).context("running liggghts"),
    };
    let elapsed = start.elapsed().as_secs_f64();
    let text = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        anyhow::bail!("liggghts failed: {}", String::from_utf8_lossy(&output.stderr));
    }
    Ok(Some(parse_loop_line(&text).unwrap_or(LiggghtsRun { wall_s: elapsed, spheres: None })))
}

/// The last "Loop time of 49.8 on 1 procs for 20000 steps with 17674 atoms" line of a LIGGGHTS
/// log (the timed run).
fn parse_loop_line(log: &str) -> Option<LiggghtsRun> {
    let line = log.lines().rev().find_map(|l| l.trim().strip_prefix("Loop time of "))?;
    let words: Vec<&str> = line.split_whitespace().collect();
    let wall_s = words.first()?.parse().ok()?;
    let spheres = words
        .iter()
        .position(|w| *w == "with")
        .and_then(|k| words.get(k + 1))
        .and_then(|n| n.parse().ok());
    Some(LiggghtsRun { wall_s, spheres })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timed_run_is_the_last_loop_line() {
        let log = "Loop time of 0.02 on 1 procs for 1 steps with 17674 atoms\n\
                   ...\n  Loop time of 49.8 on 1 procs for 20000 steps with 17600 atoms\n";
        let run = parse_loop_line(log).unwrap();
        assert_eq!(run.wall_s, 49.8);
        assert_eq!(run.spheres, Some(17600));
        assert!(parse_loop_line("no timing here").is_none());
    }

    #[test]
    fn the_median_takes_the_middle_or_the_mean_of_the_middle_two() {
        assert_eq!(median([3.0, 1.0, 2.0].into_iter()), 2.0);
        assert_eq!(median([4.0, 1.0, 3.0, 2.0].into_iter()), 2.5);
        assert!(median(std::iter::empty()).is_nan());
    }
}
