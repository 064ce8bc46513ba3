//! `cargo xtask calibrate`: the whole calibration in one command (issue #7).
//!
//! Steps: build the central composite design of the configuration; simulate each design point
//! (`repeats` piles with different seeds, several simulations in parallel, finished ones kept in
//! the result store so that a killed run restarted with the same command recomputes nothing);
//! measure each pile from rendered silhouettes at several azimuths with dem-repose (and the
//! geometric measure beside it); fit the response surface with ANOVA; optimise for the physical
//! angle with desirability; re-simulate the optimum; write `report.md`, `summary.json` and plots.
//!
//! `--responses FILE.csv` skips the simulations and analyses the given responses (a header row,
//! one column per factor in coded units named as in the configuration, the response last).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use dem_stats::{AxialDistance, CcdSpec, Table};

use crate::calibration::analysis::{analyse, factor_ranges};
use crate::calibration::comparison::{self, StudyComparison};
use crate::calibration::config::{Alpha, CalibrationConfig, DEFAULT_CONFIG_PATH};
use crate::calibration::report::{self, DesignRow, ReportInput, Verification, mean_sd};
use crate::calibration::simulate::{self, BaseScenario, PileJob, PileOutcome};
use crate::diagnose::observations::{self, Observations};
use crate::executor::{ExecutorArgs, run_jobs};
use crate::store::Store;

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
        Some(path) => analyse_given(&config, &config_path, path, &out),
        None => calibrate(&config, &config_path, &profile_name, &args, &out),
    }
}

/// `--responses`: the analysis half on given responses.
fn analyse_given(
    config: &CalibrationConfig,
    config_path: &Path,
    path: &Path,
    out: &Path,
) -> Result<()> {
    let (coded, responses, warnings) = read_responses(config, path)?;
    for warning in &warnings {
        eprintln!("warning: {warning}");
    }
    let analysis = analyse(config, &coded, &responses)
        .with_context(|| format!("analysing {}", path.display()))?;
    let design: Vec<DesignRow> = coded
        .iter()
        .zip(&responses)
        .enumerate()
        .map(|(i, (x, &y))| DesignRow {
            std_order: i + 1,
            run_order: i + 1,
            coded: x.clone(),
            actual: x.iter().zip(&analysis.ranges).map(|(&c, r)| r.to_actual(c)).collect(),
            angles_deg: vec![y],
            mean_deg: y,
            sd_deg: 0.0,
            geometric_deg: None,
            wall_s: 0.0,
        })
        .collect();
    let mut notes = vec![format!("Responses read from {}; nothing was simulated.", path.display())];
    notes.extend(warnings);
    let reference = reference_runs(config, config_path)?;
    let comparison = compare_with(config, config_path, reference.as_ref(), &design)?;
    let input = ReportInput {
        config,
        profile: "responses",
        design: &design,
        analysis: &analysis,
        verification: None,
        notes: &notes,
        law: None,
        comparison: comparison.as_ref(),
    };
    finish(out, &input)
}

/// The config's `compare_with` file (relative to the config), read and checked, when it names
/// one: read before any simulation, so that a bad file costs nothing.
fn reference_runs(
    config: &CalibrationConfig,
    config_path: &Path,
) -> Result<Option<(PathBuf, Observations)>> {
    let Some(file) = &config.compare_with else { return Ok(None) };
    let path = config_path.parent().unwrap_or(Path::new(".")).join(file);
    let observations = observations::load(&path)
        .with_context(|| format!("{}: field `compare_with`", config_path.display()))?;
    Ok(Some((path, observations)))
}

/// The design against the reference runs, when there are any.
fn compare_with(
    config: &CalibrationConfig,
    config_path: &Path,
    reference: Option<&(PathBuf, Observations)>,
    design: &[DesignRow],
) -> Result<Option<StudyComparison>> {
    reference
        .map(|(path, observations)| {
            comparison::compare(config, design, observations, path)
                .with_context(|| format!("{}: field `compare_with`", config_path.display()))
        })
        .transpose()
}

fn finish(out: &Path, input: &ReportInput<'_>) -> Result<()> {
    let files = report::write(out, input)?;
    let a = input.analysis;
    let o = &a.optimum;
    println!(
        "optimum: {} → predicted {:.2}° (target {:.2}°{})",
        input
            .config
            .factor_names()
            .iter()
            .zip(&a.optimum_actual)
            .map(|(n, v)| format!("{n} = {v:.3}"))
            .collect::<Vec<_>>()
            .join(", "),
        o.predicted_deg,
        input.config.target.angle_deg,
        if o.target_reachable {
            String::new()
        } else {
            format!(", not reachable in the box: best reachable {:.2}°", o.best_reachable_deg)
        }
    );
    if let Some(v) = input.verification {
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

fn alpha(a: Alpha) -> AxialDistance {
    match a {
        Alpha::Rotatable => AxialDistance::Rotatable,
        Alpha::Orthogonal => AxialDistance::Orthogonal,
        Alpha::FaceCentred => AxialDistance::FaceCentred,
        Alpha::Value(x) => AxialDistance::Value(x),
    }
}

/// The seed of repeat `repeat` of standard-order point `std`: distinct for every run, so that
/// centre points are true replicates (different packings), and reproducible from the config.
fn run_seed(base: u64, std: usize, repeat: usize) -> u64 {
    base.wrapping_mul(1_000_003).wrapping_add((std as u64) * 1000 + repeat as u64)
}

/// The seed of verification pile `i`.
fn verification_seed(base: u64, i: usize) -> u64 {
    base.wrapping_mul(1_000_003).wrapping_add(900_000 + i as u64)
}

/// The full pipeline: design, simulations, measurement, analysis, verification, report.
fn calibrate(
    config: &CalibrationConfig,
    config_path: &Path,
    profile_name: &str,
    args: &Args,
    out: &Path,
) -> Result<()> {
    let profile = config.profile(profile_name)?;
    let reference = reference_runs(config, config_path)?;
    let base = BaseScenario::load(config_path, &profile.scenario)
        .with_context(|| format!("profile {profile_name:?}"))?;
    let store = Store::open(&out.join("runs"))?;
    let workers =
        args.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let executor = args.executor.build(workers, &out.join("slurm"))?;
    if args.fresh {
        store.clear().context("--fresh: clearing the result store")?;
        executor.forget().context("--fresh")?;
    }
    let design = CcdSpec {
        factors: config.factors.len(),
        alpha: alpha(config.design.alpha),
        centre_points: config.design.centre_points,
        seed: config.design.seed,
    }
    .build()
    .map_err(|e| anyhow::anyhow!("field `design`: {e}"))?;
    let ranges = factor_ranges(config)?;
    let coded: Vec<Vec<f64>> = design.points().map(<[f64]>::to_vec).collect();
    let actual: Vec<Vec<f64>> = coded
        .iter()
        .map(|x| x.iter().zip(&ranges).map(|(&c, r)| r.to_actual(c)).collect())
        .collect();

    // The jobs in the randomised run order, each point's repeats together.
    let mut jobs: Vec<(usize, PileJob)> = Vec::new();
    for std in design.execution_sequence() {
        for repeat in 0..profile.repeats {
            let scenario = base.derive(
                config,
                &actual[std],
                run_seed(config.design.seed, std, repeat),
                args.law.as_deref(),
            )?;
            let label = format!("point {:>2}.{}", std + 1, repeat + 1);
            jobs.push((std, simulate::job(label, scenario)?));
        }
    }
    let pending = jobs.iter().filter(|(_, j)| store.contains(&j.key)).count();
    eprintln!(
        "calibrate {} ({profile_name}): {} design points × {} repeats = {} piles, {} already in the store; {}",
        config.name,
        design.runs(),
        profile.repeats,
        jobs.len(),
        pending,
        executor.describe()
    );
    let only_jobs: Vec<PileJob> = jobs.iter().map(|(_, j)| j.clone()).collect();
    let Some(results) = run_jobs(&store, &only_jobs, &executor)? else {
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
    let outcomes: Vec<PileOutcome> = only_jobs
        .iter()
        .zip(&results)
        .map(|(job, result)| {
            simulate::measure(job, result, &store.dir(&job.key), &config.measurement, None)
                .with_context(|| format!("{} ({})", job.label, store.dir(&job.key).display()))
        })
        .collect::<Result<_>>()?;

    let mut rows = Vec::new();
    for std in 0..design.runs() {
        let mine: Vec<&PileOutcome> =
            jobs.iter().zip(&outcomes).filter(|((s, _), _)| *s == std).map(|(_, o)| o).collect();
        let angles: Vec<f64> = mine.iter().map(|o| o.image_angle_deg).collect();
        let geometric: Vec<f64> = mine.iter().filter_map(|o| o.geometric_angle_deg).collect();
        let (mean_deg, sd_deg) = mean_sd(&angles);
        rows.push(DesignRow {
            std_order: std + 1,
            run_order: design.run_order()[std],
            coded: coded[std].clone(),
            actual: actual[std].clone(),
            angles_deg: angles,
            mean_deg,
            sd_deg,
            geometric_deg: (!geometric.is_empty()).then(|| mean_sd(&geometric).0),
            wall_s: mine.iter().map(|o| o.wall_s).sum(),
        });
    }
    let responses: Vec<f64> = rows.iter().map(|r| r.mean_deg).collect();
    let analysis = analyse(config, &coded, &responses)?;

    // Verification at the optimum.
    let mut verification_jobs = Vec::new();
    for i in 0..profile.verification_repeats {
        let scenario = base.derive(
            config,
            &analysis.optimum_actual,
            verification_seed(config.design.seed, i),
            args.law.as_deref(),
        )?;
        verification_jobs.push(simulate::job(format!("verify {}", i + 1), scenario)?);
    }
    let verified = run_jobs(&store, &verification_jobs, &executor)?
        .context("the verification piles ran in a dry run")?;
    let overlay_dir = out.join("verification");
    let mut angles = Vec::new();
    let mut overlays = Vec::new();
    for (job, result) in verification_jobs.iter().zip(&verified) {
        let outcome = simulate::measure(
            job,
            result,
            &store.dir(&job.key),
            &config.measurement,
            Some(&overlay_dir),
        )
        .with_context(|| job.label.clone())?;
        angles.push(outcome.image_angle_deg);
        overlays.extend(
            outcome.overlays.iter().filter_map(|p| p.strip_prefix(out).ok().map(Path::to_path_buf)),
        );
        let vtu = store.dir(&job.key).join("final.vtu");
        if vtu.is_file() {
            let copy = overlay_dir.join(format!("{}.vtu", job.label.replace(' ', "-")));
            std::fs::copy(&vtu, &copy)
                .with_context(|| format!("copying {} to {}", vtu.display(), copy.display()))?;
        }
    }
    let verification = Verification::new(angles, config.target.angle_deg, overlays);
    let mut notes = Vec::new();
    let unsettled = outcomes.iter().filter(|o| !o.settled).count();
    if unsettled > 0 {
        notes.push(format!(
            "{unsettled} of {} design piles reached the scenario's max_time before the settle criterion",
            outcomes.len()
        ));
    }
    let blocked: Vec<String> = jobs
        .iter()
        .zip(&outcomes)
        .filter(|(_, o)| o.blocked)
        .map(|((_, j), _)| j.label.trim().to_owned())
        .collect();
    if !blocked.is_empty() {
        notes.push(format!(
            "The funnel clogged or the pile reached its outlet in {}: those angles are set by the \
             rig's geometry as much as by the material (peer-runs.md); a wider outlet or a higher \
             funnel frees them.",
            blocked.join(", ")
        ));
    }
    let comparison = compare_with(config, config_path, reference.as_ref(), &rows)?;
    let input = ReportInput {
        config,
        profile: profile_name,
        design: &rows,
        analysis: &analysis,
        verification: Some(&verification),
        notes: &notes,
        law: results.first().map(|r| r.law.as_str()),
        comparison: comparison.as_ref(),
    };
    finish(out, &input)
}

/// The workspace's `target/` directory (honouring `CARGO_TARGET_DIR`).
pub fn workspace_target() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| {
        let xtask = Path::new(env!("CARGO_MANIFEST_DIR"));
        xtask.parent().unwrap_or(xtask).join("target")
    })
}

/// A responses file as read: coded factor rows, the responses, and warnings about the columns
/// that were not coded.
type Responses = (Vec<Vec<f64>>, Vec<f64>, Vec<String>);

/// Reads a responses CSV: one column per configured factor (by name), the response last.
/// Cell errors name their line and column (dem-stats' reader).
///
/// The factor columns should be coded, but a column in actual units is recognised rather than
/// taken as coded: a column whose values are all design levels in coded units (0, ±1, ±α) is
/// coded; one whose values are all the factor's actual values at those levels, or one with a
/// value outside ±α and every value inside the factor's actual range at ±α, is read as actual
/// units and converted (with a warning, returned, that `calibrate` prints on stderr and puts in
/// the report's notes); a column within ±α that is also inside the actual range but not at the
/// design levels stays coded, with a warning; anything else is an error naming the column.
fn read_responses(config: &CalibrationConfig, path: &std::path::Path) -> Result<Responses> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let table = Table::parse_csv(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let Some(response_column) = table.columns().len().checked_sub(1) else {
        bail!("{}: no columns", path.display());
    };
    let alpha = CcdSpec {
        factors: config.factors.len(),
        alpha: alpha(config.design.alpha),
        centre_points: config.design.centre_points,
        seed: config.design.seed,
    }
    .build()
    .map_err(|e| anyhow::anyhow!("field `design`: {e}"))?
    .alpha();
    let mut columns = Vec::new();
    for name in config.factor_names() {
        let index =
            table.column_index(&name).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        if index == response_column {
            bail!(
                "{}: the last column is the response, but it is named like factor `{name}`",
                path.display()
            );
        }
        columns.push(index);
    }
    let mut coded: Vec<Vec<f64>> =
        table.rows().iter().map(|row| columns.iter().map(|&c| row[c]).collect()).collect();
    let mut warnings = Vec::new();
    for (j, factor) in config.factors.iter().enumerate() {
        let values: Vec<f64> = coded.iter().map(|row| row[j]).collect();
        let (mid, half) = ((factor.high + factor.low) / 2.0, (factor.high - factor.low) / 2.0);
        let levels = [-alpha, -1.0, 0.0, 1.0, alpha];
        // Within 1e-3 coded units of a level: Design-Expert and the study print α = 1.68179 as
        // 1.682.
        let at_level = |v: f64, scale: f64, to: &dyn Fn(f64) -> f64| {
            levels.iter().any(|&l| (v - to(l)).abs() <= 1e-3 * scale.max(1e-300))
        };
        let coded_levels = values.iter().all(|&v| at_level(v, 1.0, &|l| l));
        let actual_levels = values.iter().all(|&v| at_level(v, half, &|l| mid + l * half));
        let slack = 1e-3;
        let in_coded = |v: f64| v.abs() <= alpha + slack;
        let in_actual = |v: f64| (v - mid).abs() <= (alpha + slack) * half;
        let all_coded = values.iter().all(|&v| in_coded(v));
        let all_actual = values.iter().all(|&v| in_actual(v));
        let shown = format!("{}: column `{}`", path.display(), factor.name);
        let convert = if coded_levels {
            false
        } else if actual_levels || (!all_coded && all_actual) {
            warnings.push(format!(
                "{shown} is in actual units (its values are {}), not coded: converted with the \
                 factor's range {} at -1 to {} at +1",
                if actual_levels { "the factor's actual levels" } else { "outside ±α" },
                factor.low,
                factor.high
            ));
            true
        } else if all_coded {
            if all_actual {
                warnings.push(format!(
                    "{shown}: read as coded, but its values are not the design's levels (0, ±1, \
                     ±{alpha:.4}) and would also fit actual units ({} at -1 to {} at +1); give \
                     coded values",
                    factor.low, factor.high
                ));
            }
            false
        } else {
            let bad = values.iter().find(|&&v| !in_coded(v)).copied().unwrap_or(f64::NAN);
            bail!(
                "{shown}: the value {bad} is neither coded (within ±{alpha:.4}) nor in actual \
                 units (within {} to {}, the factor's range at ±α)",
                mid - alpha * half,
                mid + alpha * half
            );
        };
        if convert {
            for row in &mut coded {
                row[j] = (row[j] - mid) / half;
            }
        }
    }
    let responses = table.rows().iter().map(|row| row[response_column]).collect();
    Ok((coded, responses, warnings))
}

/// [`read_responses`] for the loader tests elsewhere in xtask.
#[cfg(test)]
pub fn read_responses_for_tests(
    config: &CalibrationConfig,
    path: &std::path::Path,
) -> Result<Responses> {
    read_responses(config, path)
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

    /// The study's first rows in actual units (a 0.1–0.3, b 0.3–0.7, c 0.1–0.3 at ±1, in the
    /// default configuration) are recognised, converted back to the coded design and reported;
    /// the same rows coded are read as they are; a BOM (Excel's "CSV UTF-8") is skipped.
    #[test]
    fn responses_in_actual_units_are_converted_with_a_warning() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("calibrate-actual-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let config = CalibrationConfig::load(std::path::Path::new(DEFAULT_CONFIG_PATH))?;
        let csv = dir.join("actual.csv");
        std::fs::write(
            &csv,
            "\u{feff}a,b,c,y\n0.1,0.3,0.1,39.94\n0.3,0.3,0.1,39.82\n0.2,0.5,0.2,41.0\n",
        )?;
        let (coded, responses, warnings) = read_responses(&config, &csv)?;
        let expected = [[-1.0, -1.0, -1.0], [1.0, -1.0, -1.0], [0.0, 0.0, 0.0]];
        for (row, want) in coded.iter().zip(expected) {
            for (got, want) in row.iter().zip(want) {
                assert!((got - want).abs() < 1e-12, "{coded:?}");
            }
        }
        assert_eq!(responses, vec![39.94, 39.82, 41.0]);
        assert_eq!(warnings.len(), 3, "{warnings:?}");
        assert!(warnings[0].contains("column `a` is in actual units"), "{warnings:?}");
        std::fs::write(&csv, "\u{feff}a,b,c,y\n-1,-1,-1,39.94\n1,-1,-1,39.82\n0,0,0,41.0\n")?;
        let (again, _, warnings) = read_responses(&config, &csv)?;
        for (row, want) in again.iter().zip(expected) {
            assert_eq!(row, &want.to_vec());
        }
        assert!(warnings.is_empty(), "{warnings:?}");
        std::fs::write(&csv, "a,b,c,y\n-1,-1,-1,39.94\n5,-1,-1,39.82\n0,0,0,41.0\n")?;
        let e = format!("{:#}", read_responses(&config, &csv).unwrap_err());
        assert!(e.contains("column `a`: the value 5 is neither coded"), "{e}");
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn responses_missing_a_factor_column_is_named() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("calibrate-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let csv = dir.join("r.csv");
        std::fs::write(&csv, "a,b,y\n1,1,40\n")?;
        let config = CalibrationConfig::load(std::path::Path::new(DEFAULT_CONFIG_PATH))?;
        let message = match read_responses(&config, &csv) {
            Ok(_) => String::new(),
            Err(e) => format!("{e:#}"),
        };
        assert!(message.contains('c'), "{message}");
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn config_errors_name_line_and_column() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("calibrate-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let text = std::fs::read_to_string(DEFAULT_CONFIG_PATH)?
            .replace("azimuths: 4,", "azimuths: 4, zoom: 2,");
        let path = dir.join("bad.ron");
        std::fs::write(&path, &text)?;
        let message = match CalibrationConfig::load(&path) {
            Ok(_) => String::new(),
            Err(e) => format!("{e:#}"),
        };
        let line = text.lines().position(|l| l.contains("zoom")).map_or(0, |i| i + 1);
        assert!(message.contains(&format!("bad.ron:{line}:")), "{message}");
        assert!(message.contains("zoom"), "{message}");
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }
}
