//! `cargo xtask liggghts-aor`: the engine against LIGGGHTS 3.8 on the funnel angle-of-repose deck
//! (issue #28), case by case.
//!
//! For each `plate_mur` case (`--cases A,B,C`) and repeat `k < --seeds`, runs our scenario
//! `<scenario-dir>/plate-mur-<case>.ron` (`--rig analytic`: `plate-mur-<case>-analytic.ron`)
//! with its seed set to `aor::deck_seed(k)`, and, where LIGGGHTS is installed (`liggghts` on the
//! PATH or `--liggghts BIN`), the deck itself with the same insertion seed, from a copy of the
//! deck under the output directory (`in.aor` of `--deck`, the meshes of `data/rigs/`), on one
//! process (`--np N`: under `mpirun`). `--particle straw` runs the clump version instead: our
//! `straw-plate-mur-<case>.ron` against `in.aor-straw` (7-sphere straws, LIGGGHTS
//! `fix multisphere`), judged at the clump tolerances ([`aor::Tolerances::clumps`]); the deck
//! recorded no straw runs, so it needs LIGGGHTS. The two codes alternate which goes first. Both final
//! states are measured by `dem_integrator::aor` (the deck's `measure_aor.py`, reproduced).
//! Without LIGGGHTS, the reference is the deck's own `results.json`, and the report says so.
//!
//! Writes into `--out` (default `target/liggghts-aor`): per run a directory
//! `<case>/<code>-<seed>/` (ours: the scenario as run, `result.json`, `final.csv`; LIGGGHTS: the
//! deck copy, `screen.txt`, `log.liggghts`, `out/run/final.txt`) with `aor.json` (the
//! measurement); `report.md` (per case: ours per seed and mean ± sd, LIGGGHTS's, the
//! differences, pass or fail at the tolerances), `summary.json`, and `profile-<case>`
//! (PNG and SVG: h(r) of every run). A run whose `aor.json` is already there is reused with
//! `--reuse`.
//!
//! The report also gives each run's speed by phase (pour, until every body is inserted; settle,
//! the rest): steps, wall time, steps and sphere-steps per second, and per case the ratio of
//! the codes' median steps per second (`crate::pour_speed`; issue #32's side-by-side measure).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use dem_integrator::aor::{self, AorMeasurement, AorSettings, CaseSummary, DeckCase, PileFigures};
use dem_integrator::scenario::{LoadedScenario, RunOptions, run_scenario};
use serde::{Deserialize, Serialize};

use crate::markdown::Table;
use crate::plots::{self, Labels, Series};
use crate::pour_speed::{PourSpeed, Timeline, liggghts_speed, median};
use dem_calibrate::simulate::{scenario_ron, write_scenario};

/// Which of our rigs to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
pub enum Rig {
    /// The deck's STL meshes (`plate-mur-<case>.ron`).
    Mesh,
    /// The analytic funnel and plate of the same dimensions (`plate-mur-<case>-analytic.ron`).
    Analytic,
}

/// Which particles the deck pours.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
pub enum Particle {
    /// The deck's spheres (`plate-mur-<case>.ron`, `in.aor`).
    Sphere,
    /// Rigid 7-sphere 5 × 10 mm straws (`straw-plate-mur-<case>.ron`, `in.aor-straw`).
    Straw,
}

impl Particle {
    /// The prefix of our scenarios and of the output's case directories.
    fn prefix(self) -> &'static str {
        match self {
            Particle::Sphere => "",
            Particle::Straw => "straw-",
        }
    }

    /// The LIGGGHTS input file in the deck directory.
    fn deck_input(self) -> &'static str {
        match self {
            Particle::Sphere => "in.aor",
            Particle::Straw => "in.aor-straw",
        }
    }

    /// The pass thresholds (the issue's, for spheres and for clumps).
    fn tolerances(self) -> aor::Tolerances {
        match self {
            Particle::Sphere => aor::Tolerances::default(),
            Particle::Straw => aor::Tolerances::clumps(),
        }
    }
}

/// Command-line arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Cases of the deck's `plate_mur` set, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "A,B,C")]
    cases: Vec<String>,
    /// Repeats per case and code (seeds `aor::deck_seed(0..N)`).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..))]
    seeds: u32,
    /// Worker threads of our engine (0: all cores). Results do not depend on it.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// The LIGGGHTS binary; default `liggghts` on the PATH, if there.
    #[arg(long)]
    liggghts: Option<PathBuf>,
    /// LIGGGHTS MPI ranks (1: no MPI).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    np: u32,
    /// Do not run LIGGGHTS even where installed (compare against the deck's results.json).
    #[arg(long)]
    no_liggghts: bool,
    /// Output directory.
    #[arg(long, default_value = "target/liggghts-aor")]
    out: PathBuf,
    /// Directory of our scenarios.
    #[arg(long, default_value = "data/liggghts-aor")]
    scenario_dir: PathBuf,
    /// The deck: `in.aor` and `results.json`.
    #[arg(long, default_value = "data/liggghts-aor/deck")]
    deck: PathBuf,
    /// The deck's meshes (`aor-funnel.stl`, `aor-plate.stl`).
    #[arg(long, default_value = "data/rigs")]
    meshes: PathBuf,
    /// Our rig: the deck's meshes or the analytic twin.
    #[arg(long, value_enum, default_value_t = Rig::Mesh)]
    rig: Rig,
    /// The particles: the deck's spheres, or 7-sphere straws (the clump version).
    #[arg(long, value_enum, default_value_t = Particle::Sphere)]
    particle: Particle,
    /// Reuse runs whose `aor.json` is already in the output directory.
    #[arg(long)]
    reuse: bool,
}

/// Which code made a pile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
enum Code {
    Ours,
    Liggghts,
}

impl Code {
    fn label(self) -> &'static str {
        match self {
            Code::Ours => "ours",
            Code::Liggghts => "LIGGGHTS",
        }
    }
}

/// One finished run: what is compared, the measurement it came from (`None` for an empty plate
/// or a run recorded in `results.json`) and run data.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Run {
    code: Code,
    seed: u64,
    figures: PileFigures,
    measurement: Option<AorMeasurement>,
    sim_time: Option<f64>,
    wall_s: Option<f64>,
    /// Speed by phase (`None` for a recorded run).
    #[serde(default)]
    speed: Option<PourSpeed>,
    /// Where it ran, or `results.json` for a recorded one.
    source: String,
}

/// One case's runs and verdict.
#[derive(Serialize)]
struct CaseResult {
    case: DeckCase,
    ours: Vec<Run>,
    reference: Vec<Run>,
    ours_summary: Option<CaseSummary>,
    reference_summary: Option<CaseSummary>,
    comparison: Option<aor::CaseComparison>,
}

/// Runs the comparison.
pub fn run(args: Args) -> Result<()> {
    let cases = args
        .cases
        .iter()
        .map(|name| {
            aor::PLATE_MUR_CASES
                .iter()
                .find(|c| c.name.eq_ignore_ascii_case(name.trim()))
                .copied()
                .with_context(|| format!("--cases: no case `{name}`; the deck has A, B, C"))
        })
        .collect::<Result<Vec<_>>>()?;
    if args.particle == Particle::Straw && args.rig == Rig::Analytic {
        bail!("--particle straw has no analytic twin; use the mesh rig");
    }
    let liggghts = if args.no_liggghts { None } else { find_liggghts(args.liggghts.as_deref())? };
    if args.particle == Particle::Straw && liggghts.is_none() {
        bail!(
            "--particle straw: the deck recorded no straw runs, so the comparison needs LIGGGHTS \
             (`liggghts` on the PATH or --liggghts BIN; not run with --no-liggghts)"
        );
    }
    let results_json = args.deck.join("results.json");
    match &liggghts {
        Some(bin) => println!("LIGGGHTS: {} (runs beside ours, alternating)", bin.display()),
        None => println!(
            "LIGGGHTS: not run ({}); the reference is the deck's recorded {}",
            if args.no_liggghts { "--no-liggghts" } else { "no `liggghts` on the PATH" },
            results_json.display()
        ),
    }
    let settings = AorSettings::default();
    let tolerances = args.particle.tolerances();
    let mut results = Vec::new();
    for (c, case) in cases.iter().enumerate() {
        let mut ours = Vec::new();
        let mut reference = Vec::new();
        for k in 0..args.seeds as usize {
            let seed = aor::deck_seed(k);
            let liggghts_first = liggghts.is_some() && (c * args.seeds as usize + k) % 2 == 1;
            for code in if liggghts_first {
                [Code::Liggghts, Code::Ours]
            } else {
                [Code::Ours, Code::Liggghts]
            } {
                match (code, &liggghts) {
                    (Code::Ours, _) => ours.push(run_ours(&args, case, seed, &settings)?),
                    (Code::Liggghts, Some(bin)) => {
                        reference.push(run_liggghts(&args, bin, case, seed, &settings)?);
                    }
                    (Code::Liggghts, None) => {}
                }
            }
        }
        if liggghts.is_none() {
            reference = recorded_runs(&results_json, case)?;
        }
        let summary =
            |runs: &[Run]| CaseSummary::of(&runs.iter().map(|r| r.figures).collect::<Vec<_>>());
        let (ours_summary, reference_summary) = (summary(&ours), summary(&reference));
        let comparison =
            ours_summary.zip(reference_summary).map(|(o, r)| aor::compare(&o, &r, &tolerances));
        results.push(CaseResult {
            case: *case,
            ours,
            reference,
            ours_summary,
            reference_summary,
            comparison,
        });
    }
    let reference_name = match &liggghts {
        Some(_) => "LIGGGHTS 3.8, run here".to_owned(),
        None => format!("LIGGGHTS 3.8 as recorded in {}", results_json.display()),
    };
    write_outputs(&args, &results, &reference_name)
}

/// The LIGGGHTS binary: `--liggghts`, or `liggghts` found on the PATH.
fn find_liggghts(given: Option<&Path>) -> Result<Option<PathBuf>> {
    if let Some(bin) = given {
        if bin.is_file() {
            return Ok(Some(bin.to_owned()));
        }
        bail!("--liggghts {}: no such file", bin.display());
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    Ok(std::env::split_paths(&path).map(|d| d.join("liggghts")).find(|p| p.is_file()))
}

fn run_dir(args: &Args, case: &DeckCase, code: Code, seed: u64) -> PathBuf {
    let code = match code {
        Code::Ours => format!("ours-{:?}", args.rig).to_lowercase(),
        Code::Liggghts => "liggghts".to_owned(),
    };
    args.out.join(format!("{}{}", args.particle.prefix(), case.name)).join(format!("{code}-{seed}"))
}

/// A finished run kept in `dir` (its `run.json`), with `--reuse`.
fn reused(args: &Args, dir: &Path) -> Option<Run> {
    let text = std::fs::read_to_string(dir.join("run.json")).ok().filter(|_| args.reuse)?;
    let run: Run = serde_json::from_str(&text).ok()?;
    println!("  reusing {}", dir.display());
    Some(run)
}

fn finish(dir: &Path, run: Run) -> Result<Run> {
    let json = serde_json::to_string_pretty(&run)?;
    std::fs::write(dir.join("run.json"), json).context("writing run.json")?;
    if let Some(m) = &run.measurement {
        let a = |v: Option<f64>| v.map_or("none".to_owned(), |v| format!("{v:.2}°"));
        println!(
            "  {} seed {}: N {} | H {:.1} mm | flanks {} ± {} | radial {} | t {} s",
            run.code.label(),
            run.seed,
            m.n_on_plate,
            m.pile_height * 1e3,
            a(m.flank_mean_deg),
            a(m.flank_sd_deg),
            a(m.radial_angle_deg),
            run.sim_time.map_or("?".to_owned(), |t| format!("{t:.2}")),
        );
    } else {
        println!("  {} seed {}: nothing on the plate", run.code.label(), run.seed);
    }
    Ok(run)
}

/// Measures a final state; an empty plate is `None`, any other failure an error.
fn measure_file(path: &Path, settings: &AorSettings) -> Result<Option<AorMeasurement>> {
    let spheres = aor::read_spheres(path)?;
    match aor::measure(&spheres, settings) {
        Ok(m) => Ok(Some(m)),
        Err(aor::AorError::EmptyPile { .. }) => Ok(None),
        Err(e) => Err(e).with_context(|| format!("measuring {}", path.display())),
    }
}

fn run_ours(args: &Args, case: &DeckCase, seed: u64, settings: &AorSettings) -> Result<Run> {
    let dir = run_dir(args, case, Code::Ours, seed);
    if let Some(run) = reused(args, &dir) {
        return Ok(run);
    }
    let suffix = if args.rig == Rig::Analytic { "-analytic" } else { "" };
    let file = args.scenario_dir.join(format!(
        "{}plate-mur-{}{suffix}.ron",
        args.particle.prefix(),
        case.name.to_lowercase()
    ));
    let base = LoadedScenario::from_file(&file)?;
    let mut scenario = base.scenario.clone();
    scenario.seed = seed;
    // Parsed again from its own text, so that a checkpoint names the scenario it was made of;
    // errors past parsing point into that text, `scenario.ron` below its one header line.
    let shown = format!("{} with seed {seed}", file.display());
    let loaded = LoadedScenario::parse(&scenario_ron(&scenario)?, &shown, &base.base_dir)?;
    let header =
        format!("// {} with seed {seed}, as run by `cargo xtask liggghts-aor`.\n", file.display());
    write_scenario(&dir.join("scenario.ron"), &loaded.standalone(), &header)?;
    println!("case {} seed {seed}: ours ({}) in {}", case.name, file.display(), dir.display());
    let options =
        RunOptions { threads: args.threads, out_dir: dir.clone(), ..RunOptions::default() };
    let mut next_report = 0.0;
    let mut timeline = Timeline::start();
    let result = run_scenario(&loaded, &options, &mut |p| {
        timeline.record(p);
        if p.time + 1e-9 >= next_report {
            next_report += 0.5;
            println!(
                "  t = {:.2} s | {} of {} inserted | {} bodies | rms {:.2e} m/s",
                p.time, p.inserted.0, p.inserted.1, p.bodies, p.rms_speed
            );
        }
    })?;
    let measurement = measure_file(&dir.join("final.csv"), settings)?;
    if let Some(m) = &measurement {
        std::fs::write(dir.join("aor.json"), serde_json::to_string_pretty(m)?)?;
    }
    finish(
        &dir,
        Run {
            code: Code::Ours,
            seed,
            figures: measurement.as_ref().map_or_else(PileFigures::empty, PileFigures::from),
            measurement,
            sim_time: Some(result.time),
            wall_s: Some(result.wall_s),
            speed: Some(timeline.speed()),
            source: dir.display().to_string(),
        },
    )
}

fn run_liggghts(
    args: &Args,
    bin: &Path,
    case: &DeckCase,
    seed: u64,
    settings: &AorSettings,
) -> Result<Run> {
    let dir = run_dir(args, case, Code::Liggghts, seed);
    if let Some(run) = reused(args, &dir) {
        return Ok(run);
    }
    std::fs::create_dir_all(dir.join("meshes"))
        .with_context(|| format!("creating {}", dir.display()))?;
    let copy = |from: PathBuf, to: PathBuf| {
        std::fs::copy(&from, &to)
            .with_context(|| format!("copying {} to {}", from.display(), to.display()))
    };
    let input = args.particle.deck_input();
    copy(args.deck.join(input), dir.join(input))?;
    copy(args.meshes.join("aor-funnel.stl"), dir.join("meshes/funnel.stl"))?;
    copy(args.meshes.join("aor-plate.stl"), dir.join("meshes/plate.stl"))?;
    let vars = [
        ("case", "run".to_owned()),
        ("mus", case.mu_s.to_string()),
        ("mur", case.mu_r.to_string()),
        ("murp", case.mu_r.to_string()),
        ("seed", seed.to_string()),
    ];
    let mut command = if args.np > 1 {
        let mut c = Command::new("mpirun");
        c.args(["--allow-run-as-root", "-np", &args.np.to_string()]).arg(bin);
        c
    } else {
        Command::new(bin)
    };
    command.args(["-in", input, "-log", "log.liggghts"]);
    for (name, value) in &vars {
        command.args(["-var", name, value]);
    }
    let screen = std::fs::File::create(dir.join("screen.txt")).context("creating screen.txt")?;
    println!("case {} seed {seed}: LIGGGHTS ({} ranks) in {}", case.name, args.np, dir.display());
    let started = Instant::now();
    let status = command
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stdout(screen.try_clone()?)
        .stderr(screen)
        .status()
        .with_context(|| format!("starting {}", bin.display()))?;
    let wall_s = started.elapsed().as_secs_f64();
    let text = std::fs::read_to_string(dir.join("screen.txt")).unwrap_or_default();
    if !status.success() {
        let tail: Vec<&str> = text.lines().rev().take(15).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        bail!("LIGGGHTS failed ({status}) in {}:\n{}", dir.display(), tail.join("\n"));
    }
    // `print "FINAL case=... t=<time> steps=..."` of in.aor.
    let sim_time = text
        .lines()
        .rev()
        .find(|l| l.starts_with("FINAL case="))
        .and_then(|l| l.split_whitespace().find_map(|w| w.strip_prefix("t=")))
        .and_then(|t| t.parse().ok());
    let measurement = measure_file(&dir.join("out/run/final.txt"), settings)?;
    if let Some(m) = &measurement {
        std::fs::write(dir.join("aor.json"), serde_json::to_string_pretty(m)?)?;
    }
    finish(
        &dir,
        Run {
            code: Code::Liggghts,
            seed,
            figures: measurement.as_ref().map_or_else(PileFigures::empty, PileFigures::from),
            measurement,
            sim_time,
            wall_s: Some(wall_s),
            speed: liggghts_speed(&text),
            source: dir.display().to_string(),
        },
    )
}

/// The deck's recorded runs of a case, as runs without a profile (the script's numbers).
fn recorded_runs(path: &Path, case: &DeckCase) -> Result<Vec<Run>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let runs = aor::reference_runs(&text, &path.display().to_string(), "plate_mur", case.name)?;
    if runs.is_empty() {
        bail!("{}: no plate_mur run of case {}", path.display(), case.name);
    }
    Ok(runs
        .into_iter()
        .map(|r| Run {
            code: Code::Liggghts,
            seed: r.seed,
            figures: r.figures,
            measurement: None,
            sim_time: Some(r.sim_time),
            wall_s: None,
            speed: None,
            source: format!("{} ({})", path.display(), r.key),
        })
        .collect())
}

fn degrees(v: Option<f64>) -> String {
    v.map_or("n/a".to_owned(), |v| format!("{v:.1}"))
}

fn spread(s: Option<aor::Spread>, scale: f64, digits: usize) -> String {
    match s {
        None => "n/a".to_owned(),
        Some(s) => match s.sd {
            Some(sd) => format!("{:.digits$} ± {:.digits$}", s.mean * scale, sd * scale),
            None => format!("{:.digits$}", s.mean * scale),
        },
    }
}

/// The case's speed by phase, ours and LIGGGHTS's, with the ratio of the medians over seeds.
fn speed_table(r: &CaseResult) -> String {
    let timed: Vec<(&Run, PourSpeed)> =
        r.ours.iter().chain(&r.reference).filter_map(|run| run.speed.map(|s| (run, s))).collect();
    if timed.is_empty() {
        return String::new();
    }
    let mut t =
        Table::new(["run", "seed", "phase", "steps", "wall [s]", "steps/s", "sphere-steps/s"]);
    let rate = |v: Option<f64>| v.map_or("n/a".to_owned(), |v| format!("{v:.0}"));
    for (run, speed) in &timed {
        for (name, p) in speed.phases() {
            t.row([
                run.code.label().to_owned(),
                run.seed.to_string(),
                name.to_owned(),
                p.steps.to_string(),
                format!("{:.1}", p.wall_s),
                rate(p.steps_per_s()),
                format!("{:.3e}", p.sphere_steps_per_s().unwrap_or(f64::NAN)),
            ]);
        }
    }
    let mut md = format!("
Speed by phase (one core each unless `--threads`/`--np` say otherwise; pour: until every body is inserted):

{}", t.render());
    let median_rate = |code: Code, phase: usize| {
        let rates: Vec<f64> = timed
            .iter()
            .filter(|(run, _)| run.code == code)
            .filter_map(|(_, s)| s.phases()[phase].1.steps_per_s())
            .collect();
        median(rates)
    };
    let ratios: Vec<String> = PourSpeed::default()
        .phases()
        .iter()
        .enumerate()
        .filter_map(|(k, (name, _))| {
            let ours = median_rate(Code::Ours, k)?;
            let theirs = median_rate(Code::Liggghts, k)?;
            Some(format!("{name} **{:.2}×**", ours / theirs))
        })
        .collect();
    if !ratios.is_empty() {
        md += &format!(
            "
Steps per second, ours ÷ LIGGGHTS (medians over seeds): {}.
",
            ratios.join(", ")
        );
    }
    md
}

fn write_outputs(args: &Args, results: &[CaseResult], reference_name: &str) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let tol = args.particle.tolerances();
    let mut md = format!(
        "# LIGGGHTS cross-code check: funnel angle of repose, plate_mur set{} (issue #28)\n\n\
         Ours: `{}/{}plate-mur-<case>{}.ron`, {} seed(s) per case. Reference: {reference_name}. \
         Both measured by `dem_integrator::aor` (the deck's `measure_aor.py`{}). Pass: N on the \
         plate within {:.0} %, H within {:.0} %, the 8-flank mean within {}° (means over seeds).\n",
        if args.particle == Particle::Straw { ", 7-sphere straws" } else { "" },
        args.scenario_dir.display(),
        args.particle.prefix(),
        if args.rig == Rig::Analytic { "-analytic" } else { "" },
        args.seeds,
        if args.particle == Particle::Straw {
            "; N counts spheres, 7 to a straw, in both codes"
        } else {
            ""
        },
        tol.n_on_plate * 100.0,
        tol.pile_height * 100.0,
        tol.flank_mean_deg,
    );
    for r in results {
        let c = r.case;
        md += &format!(
            "\n## Case {} (μs {}, μr {}, plate μr {})\n\n",
            c.name, c.mu_s, c.mu_r, c.mu_r
        );
        let mut t = Table::new([
            "run",
            "seed",
            "N on plate",
            "H [mm]",
            "8 flanks [°]",
            "radial [°]",
            "base R [mm]",
            "t_sim [s]",
            "wall [s]",
        ]);
        for run in r.ours.iter().chain(&r.reference) {
            let f = run.figures;
            let sd = f.flank_sd_deg;
            t.row([
                run.code.label().to_owned(),
                run.seed.to_string(),
                f.n_on_plate.to_string(),
                format!("{:.1}", f.pile_height * 1e3),
                match sd {
                    Some(sd) => format!("{} ± {sd:.1}", degrees(f.flank_mean_deg)),
                    None => degrees(f.flank_mean_deg),
                },
                degrees(f.radial_angle_deg),
                format!("{:.1}", f.base_radius * 1e3),
                run.sim_time.map_or("?".into(), |t| format!("{t:.2}")),
                run.wall_s.map_or("".into(), |w| format!("{w:.0}")),
            ]);
        }
        for (name, s) in
            [("ours, mean ± sd", r.ours_summary), ("LIGGGHTS, mean ± sd", r.reference_summary)]
        {
            t.row([
                name.to_owned(),
                String::new(),
                spread(s.map(|s| s.n_on_plate), 1.0, 0),
                spread(s.map(|s| s.pile_height), 1e3, 1),
                spread(s.and_then(|s| s.flank_mean_deg), 1.0, 1),
                spread(s.and_then(|s| s.radial_angle_deg), 1.0, 1),
                spread(s.map(|s| s.base_radius), 1e3, 1),
                String::new(),
                String::new(),
            ]);
        }
        md += &t.render();
        if let Some(cmp) = r.comparison {
            let verdict = |ok: bool| if ok { "pass" } else { "FAIL" };
            md += &format!(
                "\nDifference (ours − LIGGGHTS): N {:+.1} % ({}), H {:+.1} % ({}), 8-flank mean {} \
                 ({}), radial {}. **Case {}: {}.**\n",
                cmp.n_on_plate_rel * 100.0,
                verdict(cmp.n_on_plate_pass),
                cmp.pile_height_rel * 100.0,
                verdict(cmp.pile_height_pass),
                cmp.flank_mean_diff_deg.map_or("n/a".into(), |d| format!("{d:+.1}°")),
                verdict(cmp.flank_mean_pass),
                cmp.radial_angle_diff_deg.map_or("n/a".into(), |d| format!("{d:+.1}°")),
                c.name,
                verdict(cmp.pass),
            );
        }
        md += &speed_table(r);
        let series: Vec<Series> = r
            .ours
            .iter()
            .chain(&r.reference)
            .filter_map(|run| {
                let m = run.measurement.as_ref().filter(|m| !m.radial_profile.is_empty())?;
                Some(Series {
                    name: format!("{} seed {}", run.code.label(), run.seed),
                    points: m.radial_profile.iter().map(|&(r, h)| (r * 1e3, h * 1e3)).collect(),
                    error: None,
                })
            })
            .collect();
        if !series.is_empty() {
            let title = format!("Case {}: h(r), highest top per 2R bin", c.name);
            let labels = Labels { title: &title, x: "r from the pile's axis [mm]", y: "h [mm]" };
            let name = format!("profile-{}{}", args.particle.prefix(), c.name);
            plots::lines(&args.out.join(&name), &labels, &series)?;
            md += &format!("\n![h(r), case {}]({name}.png)\n", c.name);
        }
    }
    std::fs::write(args.out.join("report.md"), &md).context("writing report.md")?;
    let summary =
        serde_json::json!({ "reference": reference_name, "tolerances": tol, "cases": results });
    std::fs::write(args.out.join("summary.json"), serde_json::to_string_pretty(&summary)?)
        .context("writing summary.json")?;
    println!("report in {}", args.out.join("report.md").display());
    Ok(())
}
