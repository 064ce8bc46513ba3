//! The calibration end to end (issue #7): [`calibrate`], or its stages through a [`Plan`].
//!
//! Steps: build the central composite design of the configuration; simulate each design point
//! (`repeats` piles with different seeds, through a [`JobRunner`], finished ones kept in the
//! result store so that a killed run restarted with the same inputs recomputes nothing); measure
//! each pile from rendered silhouettes at several azimuths with dem-repose (and the geometric
//! measure beside it); fit the response surface with ANOVA; optimise for the physical angle with
//! desirability; re-simulate the optimum; compare the responses with the published runs of the
//! configuration's `compare_with`. The result is a [`Calibration`].
//!
//! [`analyse_responses`] is the analysis half alone, on responses read from a CSV by
//! [`read_responses`] (nothing simulated).

use std::path::{Path, PathBuf};

use dem_integrator::scenario::RunResult;
use dem_stats::{AxialDistance, CcdSpec, CentralComposite, Table};

use crate::analysis::{analyse, factor_ranges};
use crate::comparison::{self, StudyComparison};
use crate::config::{Alpha, CalibrationConfig, Profile};
use crate::error::{Context, Error, Result, bail, invalid};
use crate::observations::{self, Observations};
use crate::runner::JobRunner;
use crate::simulate::{self, BaseScenario, PileJob, PileOutcome};
use crate::store::Store;
use crate::summary::{Calibration, DesignRow, Verification, mean_sd};

/// How a calibration runs, beyond its configuration.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CalibrateOptions {
    /// The file the configuration was read from: its directory resolves the configuration's
    /// relative paths (each profile's `scenario`, `compare_with`), and errors about those fields
    /// name it.
    pub config_file: PathBuf,
    /// The profile to simulate (`quick`, `default`, `paper`, …).
    pub profile: String,
    /// Another registered contact law for the base scenario (`hertz-mindlin`, …).
    pub law: Option<String>,
    /// The output directory: the verification piles' overlays and final VTU states go to its
    /// `verification/`, and [`Verification::overlays`] are relative to it. `None` writes
    /// neither.
    pub out: Option<PathBuf>,
}

impl CalibrateOptions {
    /// The options of a calibration of the configuration read from `config_file` on `profile`,
    /// with its own law and no output directory.
    pub fn new(config_file: impl Into<PathBuf>, profile: impl Into<String>) -> Self {
        Self { config_file: config_file.into(), profile: profile.into(), law: None, out: None }
    }
}

/// Runs the whole calibration: the design's piles through `runner` into `store`, their
/// measurement and analysis, the verification piles at the optimum, the comparison with the
/// published runs. A runner that only shows what it would run (a dry run) is an
/// [`Error::DryRun`]; use a [`Plan`] to stop there, or after the design piles, instead.
pub fn calibrate(
    config: &CalibrationConfig,
    runner: &dyn JobRunner,
    store: &Store,
    options: &CalibrateOptions,
) -> Result<Calibration> {
    let plan = Plan::new(config, options)?;
    let results =
        plan.simulate(runner, store)?.ok_or_else(|| Error::DryRun("design piles".into()))?;
    plan.finish(runner, store, &results)
}

/// A calibration's design and its piles, made before anything is simulated: everything that
/// can be refused (the profile, the base scenario, the reference runs, the design) has been.
pub struct Plan<'a> {
    config: &'a CalibrationConfig,
    options: &'a CalibrateOptions,
    profile: &'a Profile,
    reference: Option<(PathBuf, Observations)>,
    base: BaseScenario,
    design: CentralComposite,
    coded: Vec<Vec<f64>>,
    actual: Vec<Vec<f64>>,
    /// The design piles in the randomised run order, each point's repeats together.
    jobs: Vec<PileJob>,
    /// The standard-order point (0-based) of each job.
    job_points: Vec<usize>,
}

impl<'a> Plan<'a> {
    /// The design of `config` and its piles on `options.profile`; reads the base scenario and
    /// the reference runs, so that a bad file costs no simulation.
    pub fn new(config: &'a CalibrationConfig, options: &'a CalibrateOptions) -> Result<Self> {
        let profile = config.profile(&options.profile)?;
        let reference = reference_runs(config, &options.config_file)?;
        let base = BaseScenario::load(&options.config_file, &profile.scenario)
            .with_context(|| format!("profile {:?}", options.profile))?;
        let design = ccd(config)?;
        let ranges = factor_ranges(config)?;
        let coded: Vec<Vec<f64>> = design.points().map(<[f64]>::to_vec).collect();
        let actual: Vec<Vec<f64>> = coded
            .iter()
            .map(|x| x.iter().zip(&ranges).map(|(&c, r)| r.to_actual(c)).collect())
            .collect();
        let mut jobs = Vec::new();
        let mut job_points = Vec::new();
        for std in design.execution_sequence() {
            for repeat in 0..profile.repeats {
                let scenario = base.derive(
                    config,
                    &actual[std],
                    run_seed(config.design.seed, std, repeat),
                    options.law.as_deref(),
                )?;
                let label = format!("point {:>2}.{}", std + 1, repeat + 1);
                jobs.push(simulate::job(label, scenario)?);
                job_points.push(std);
            }
        }
        Ok(Self {
            config,
            options,
            profile,
            reference,
            base,
            design,
            coded,
            actual,
            jobs,
            job_points,
        })
    }

    /// The design's points (standard order).
    pub fn points(&self) -> usize {
        self.design.runs()
    }

    /// Piles simulated per design point.
    pub fn repeats(&self) -> usize {
        self.profile.repeats
    }

    /// The design piles, in the randomised run order.
    pub fn jobs(&self) -> &[PileJob] {
        &self.jobs
    }

    /// Runs the design piles not yet in `store` through `runner`; their results in job order,
    /// or `None` after a dry run.
    pub fn simulate(
        &self,
        runner: &dyn JobRunner,
        store: &Store,
    ) -> Result<Option<Vec<RunResult>>> {
        runner.run(store, &self.jobs)
    }

    /// The rest of the calibration on the design piles' `results` (in job order, as
    /// [`Plan::simulate`] gives them): measurement, analysis, verification through `runner`,
    /// comparison.
    pub fn finish(
        &self,
        runner: &dyn JobRunner,
        store: &Store,
        results: &[RunResult],
    ) -> Result<Calibration> {
        let config = self.config;
        if results.len() != self.jobs.len() {
            bail!(
                "{} results for the {} design piles: give every pile's result, in job order",
                results.len(),
                self.jobs.len()
            );
        }
        let outcomes: Vec<PileOutcome> = self
            .jobs
            .iter()
            .zip(results)
            .map(|(job, result)| {
                simulate::measure(job, result, &store.dir(&job.key), &config.measurement, None)
                    .with_context(|| format!("{} ({})", job.label, store.dir(&job.key).display()))
            })
            .collect::<Result<_>>()?;

        let mut rows = Vec::new();
        for std in 0..self.design.runs() {
            let mine: Vec<&PileOutcome> = self
                .job_points
                .iter()
                .zip(&outcomes)
                .filter(|(s, _)| **s == std)
                .map(|(_, o)| o)
                .collect();
            let angles: Vec<f64> = mine.iter().map(|o| o.image_angle_deg).collect();
            let geometric: Vec<f64> = mine.iter().filter_map(|o| o.geometric_angle_deg).collect();
            let (mean_deg, sd_deg) = mean_sd(&angles);
            rows.push(DesignRow {
                std_order: std + 1,
                run_order: self.design.run_order()[std],
                coded: self.coded[std].clone(),
                actual: self.actual[std].clone(),
                angles_deg: angles,
                mean_deg,
                sd_deg,
                geometric_deg: (!geometric.is_empty()).then(|| mean_sd(&geometric).0),
                wall_s: mine.iter().map(|o| o.wall_s).sum(),
            });
        }
        let responses: Vec<f64> = rows.iter().map(|r| r.mean_deg).collect();
        let analysis = analyse(config, &self.coded, &responses)?;
        let verification = self.verify(runner, store, &analysis.optimum_actual)?;

        let mut notes = Vec::new();
        let unsettled = outcomes.iter().filter(|o| !o.settled).count();
        if unsettled > 0 {
            notes.push(format!(
                "{unsettled} of {} design piles reached the scenario's max_time before the settle criterion",
                outcomes.len()
            ));
        }
        let blocked: Vec<String> = self
            .jobs
            .iter()
            .zip(&outcomes)
            .filter(|(_, o)| o.blocked)
            .map(|(j, _)| j.label.trim().to_owned())
            .collect();
        if !blocked.is_empty() {
            notes.push(format!(
                "The funnel clogged or the pile reached its outlet in {}: those angles are set by the \
                 rig's geometry as much as by the material (peer-runs.md); a wider outlet or a higher \
                 funnel frees them.",
                blocked.join(", ")
            ));
        }
        let comparison =
            compare_with(config, &self.options.config_file, self.reference.as_ref(), &rows)?;
        let mut calibration = Calibration::new(config, &self.options.profile, rows, analysis);
        calibration.verification = Some(verification);
        calibration.notes = notes;
        calibration.law = results.first().map(|r| r.law.clone());
        calibration.study_comparison = comparison;
        Ok(calibration)
    }

    /// Re-simulates the optimum `verification_repeats` times and measures the piles (overlays
    /// and final states into `<out>/verification` when there is an output directory).
    fn verify(
        &self,
        runner: &dyn JobRunner,
        store: &Store,
        optimum_actual: &[f64],
    ) -> Result<Verification> {
        let config = self.config;
        let mut jobs = Vec::new();
        for i in 0..self.profile.verification_repeats {
            let scenario = self.base.derive(
                config,
                optimum_actual,
                verification_seed(config.design.seed, i),
                self.options.law.as_deref(),
            )?;
            jobs.push(simulate::job(format!("verify {}", i + 1), scenario)?);
        }
        let verified =
            runner.run(store, &jobs)?.ok_or_else(|| Error::DryRun("verification piles".into()))?;
        let out = self.options.out.as_deref();
        let overlay_dir = out.map(|out| out.join("verification"));
        let mut angles = Vec::new();
        let mut overlays = Vec::new();
        for (job, result) in jobs.iter().zip(&verified) {
            let outcome = simulate::measure(
                job,
                result,
                &store.dir(&job.key),
                &config.measurement,
                overlay_dir.as_deref(),
            )
            .with_context(|| job.label.clone())?;
            angles.push(outcome.image_angle_deg);
            let (Some(out), Some(overlay_dir)) = (out, &overlay_dir) else { continue };
            overlays.extend(
                outcome
                    .overlays
                    .iter()
                    .filter_map(|p| p.strip_prefix(out).ok().map(Path::to_path_buf)),
            );
            let vtu = store.dir(&job.key).join("final.vtu");
            if vtu.is_file() {
                let copy = overlay_dir.join(format!("{}.vtu", job.label.replace(' ', "-")));
                std::fs::copy(&vtu, &copy)
                    .with_context(|| format!("copying {} to {}", vtu.display(), copy.display()))?;
            }
        }
        Ok(Verification::new(angles, config.target.angle_deg, overlays))
    }
}

/// The analysis half on given responses (`cargo xtask calibrate --responses FILE.csv`): the
/// fit, ANOVA and optimum of `responses` as read from `path` by [`read_responses`], compared with
/// the configuration's `compare_with`; nothing is simulated. `config_file` is the file the
/// configuration was read from (see [`CalibrateOptions::config_file`]).
pub fn analyse_responses(
    config: &CalibrationConfig,
    config_file: &Path,
    responses: &Responses,
    path: &Path,
) -> Result<Calibration> {
    let Responses { coded, responses, warnings } = responses;
    let analysis = analyse(config, coded, responses)
        .with_context(|| format!("analysing {}", path.display()))?;
    let design: Vec<DesignRow> = coded
        .iter()
        .zip(responses)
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
    notes.extend(warnings.iter().cloned());
    let reference = reference_runs(config, config_file)?;
    let comparison = compare_with(config, config_file, reference.as_ref(), &design)?;
    let mut calibration = Calibration::new(config, "responses", design, analysis);
    calibration.notes = notes;
    calibration.study_comparison = comparison;
    Ok(calibration)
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

fn alpha(a: Alpha) -> AxialDistance {
    match a {
        Alpha::Rotatable => AxialDistance::Rotatable,
        Alpha::Orthogonal => AxialDistance::Orthogonal,
        Alpha::FaceCentred => AxialDistance::FaceCentred,
        Alpha::Value(x) => AxialDistance::Value(x),
    }
}

/// The central composite design of a configuration.
fn ccd(config: &CalibrationConfig) -> Result<CentralComposite> {
    CcdSpec {
        factors: config.factors.len(),
        alpha: alpha(config.design.alpha),
        centre_points: config.design.centre_points,
        seed: config.design.seed,
    }
    .build()
    .map_err(|e| invalid!("field `design`: {e}"))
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

/// A responses file as read: coded factor rows, the responses, and warnings about the columns
/// that were not coded.
#[derive(Clone, Debug, PartialEq)]
pub struct Responses {
    /// One row of coded factor values per response, in the configuration's factor order.
    pub coded: Vec<Vec<f64>>,
    /// The responses (degrees).
    pub responses: Vec<f64>,
    /// What was read other than as written: a column in actual units converted, a column that
    /// could be either.
    pub warnings: Vec<String>,
}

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
pub fn read_responses(config: &CalibrationConfig, path: &Path) -> Result<Responses> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let table = Table::parse_csv(&text).map_err(|e| invalid!("{}: {e}", path.display()))?;
    let Some(response_column) = table.columns().len().checked_sub(1) else {
        bail!("{}: no columns", path.display());
    };
    let alpha = ccd(config)?.alpha();
    let mut columns = Vec::new();
    for name in config.factor_names() {
        let index = table.column_index(&name).map_err(|e| invalid!("{}: {e}", path.display()))?;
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
    Ok(Responses { coded, responses, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{DEFAULT_CONFIG, TestResult, full, scratch};

    /// The study's first rows in actual units (a 0.1–0.3, b 0.3–0.7, c 0.1–0.3 at ±1, in the
    /// default configuration) are recognised, converted back to the coded design and reported;
    /// the same rows coded are read as they are; a BOM (Excel's "CSV UTF-8") is skipped.
    #[test]
    fn responses_in_actual_units_are_converted_with_a_warning() -> TestResult {
        let dir = scratch("responses-actual");
        let config = CalibrationConfig::load(Path::new(DEFAULT_CONFIG))?;
        let csv = dir.join("actual.csv");
        std::fs::write(
            &csv,
            "\u{feff}a,b,c,y\n0.1,0.3,0.1,39.94\n0.3,0.3,0.1,39.82\n0.2,0.5,0.2,41.0\n",
        )?;
        let Responses { coded, responses, warnings } = read_responses(&config, &csv)?;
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
        let again = read_responses(&config, &csv)?;
        for (row, want) in again.coded.iter().zip(expected) {
            assert_eq!(row, &want.to_vec());
        }
        assert!(again.warnings.is_empty(), "{:?}", again.warnings);
        std::fs::write(&csv, "a,b,c,y\n-1,-1,-1,39.94\n5,-1,-1,39.82\n0,0,0,41.0\n")?;
        let e = read_responses(&config, &csv).map(|_| ()).map_err(full).unwrap_err();
        assert!(e.contains("column `a`: the value 5 is neither coded"), "{e}");
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn responses_missing_a_factor_column_is_named() -> TestResult {
        let dir = scratch("responses-missing");
        let csv = dir.join("r.csv");
        std::fs::write(&csv, "a,b,y\n1,1,40\n")?;
        let config = CalibrationConfig::load(Path::new(DEFAULT_CONFIG))?;
        let message = match read_responses(&config, &csv) {
            Ok(_) => String::new(),
            Err(e) => full(e),
        };
        assert!(message.contains('c'), "{message}");
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    /// The study's Table 4 analysed through the library gives the study's optimum
    /// (paper-facts.md: a ≈ 0.228, b ≈ 0.673, c = 0.300, 51.85° predicted, unreachable), the
    /// comparison with its own transcription (no gap), and a `Calibration` that survives its
    /// JSON: what `summary.json` holds reads back to the same values.
    #[test]
    fn study_responses_analyse_to_the_study_optimum_and_round_trip_through_json() -> TestResult {
        let config = CalibrationConfig::load(Path::new(DEFAULT_CONFIG))?;
        let table4 = crate::testing::data("table4.csv");
        let responses = read_responses(&config, &table4)?;
        let calibration =
            analyse_responses(&config, Path::new(DEFAULT_CONFIG), &responses, &table4)?;
        let a = calibration.optimum.actual["a"];
        assert!((a - 0.228).abs() <= 0.0005, "a = {a}");
        assert!((calibration.optimum.predicted_deg - 51.85).abs() <= 0.005);
        assert!(!calibration.optimum.target_reachable);
        let comparison = calibration.study_comparison.as_ref().ok_or("no study comparison")?;
        assert!(comparison.rms_difference_deg < 0.006, "{}", comparison.rms_difference_deg);
        let json = serde_json::to_string_pretty(&calibration)?;
        let back: Calibration = serde_json::from_str(&json)?;
        assert!(back.analysis.is_none());
        assert_eq!(serde_json::to_string_pretty(&back)?, json);
        assert_eq!(back.optimum, calibration.optimum);
        assert_eq!(back.anova, calibration.anova);
        Ok(())
    }
}
