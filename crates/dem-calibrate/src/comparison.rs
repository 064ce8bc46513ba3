//! The design's responses against published ones, run by run (issue #29): how far this
//! calibration's piles are from another study's at the same design points.
//!
//! The published runs come as an observations file (`data/observations/study-table4.ron`, the
//! study's Table 4): each condition sets the factors' parameters with its changes and gives the
//! mean angle measured there. A condition is matched to the design point whose coded
//! coordinates are within [`CODED_TOLERANCE`] of its own in every factor; conditions at the same
//! point (the centre replicates) are paired with that point's design rows in standard order.
//! For each pair the difference is simulated − published; the summary is their mean and root
//! mean square, and the share of runs whose difference is within two standard errors of the
//! published mean (sd/√n) — the published runs' own scatter, not ours, which a design row of one
//! repeat cannot give.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use dem_stats::{Coefficient, Dataset, ModelOrder};

use crate::analysis::factor_ranges;
use crate::changes::Change;
use crate::config::{CalibrationConfig, Parameter};
use crate::error::{Result, bail};
use crate::observations::{Observable, Observations};
use crate::summary::DesignRow;

/// Largest difference in coded units between a condition's factor value and its design point's:
/// the study prints its axial levels rounded to two or three digits (0.032 for the rotatable
/// design's 0.0318, coded −1.682 → −1.68), which this allows; the nearest other level is 0.3
/// coded units away (1.682 against 1), so no condition can match two points.
pub const CODED_TOLERANCE: f64 = 0.02;

/// One published run beside the design row it was matched to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunComparison {
    /// The condition's name in the observations file.
    pub run: String,
    /// The matched design row's standard order (1-based).
    pub std_order: usize,
    /// The condition's factor values, coded.
    pub coded: Vec<f64>,
    /// This calibration's mean angle at the point (degrees).
    pub simulated_deg: f64,
    /// The published mean angle (degrees).
    pub published_deg: f64,
    /// The published sd between repeats (degrees), where given.
    pub published_sd_deg: Option<f64>,
    /// The published number of repeats.
    pub published_n: usize,
    /// Simulated − published (degrees).
    pub difference_deg: f64,
}

/// The whole comparison, as `summary.json`'s `study_comparison`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyComparison {
    /// The observations file's name.
    pub name: String,
    /// Where its data come from.
    pub source: String,
    /// The file it was read from.
    pub file: PathBuf,
    /// Every matched run, in the file's order.
    pub runs: Vec<RunComparison>,
    /// Mean of the differences (degrees): the offset.
    pub mean_difference_deg: f64,
    /// Root mean square of the differences (degrees).
    pub rms_difference_deg: f64,
    /// Runs whose difference is within two published standard errors (sd/√n); runs without an
    /// sd are not counted.
    pub within_two_standard_errors: usize,
    /// Design rows no published run was matched to (standard order), e.g. extra centre points.
    pub unmatched_design_rows: Vec<usize>,
    /// Where the gap lies across the design box: the differences fitted with the design's own
    /// model order (coded units; the intercept is the offset at the centre, the main effects
    /// its slopes, the squares its curvature), each coefficient with its standard error and p.
    /// `None` when the runs cannot carry that model (too few, or too few distinct points).
    pub gap_model: Option<GapModel>,
}

/// The differences (ours − published) fitted over the design's coded points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GapModel {
    /// The model order fitted, by its display name (`Quadratic`, …).
    pub order: String,
    /// Its coefficients, coded, with their inference.
    #[serde(deserialize_with = "crate::stats_serde::coefficients")]
    pub coefficients: Vec<Coefficient>,
    /// Residual standard deviation of the fit (degrees).
    pub residual_sd_deg: f64,
}

/// Matches every condition of `observations` to a design row and compares their angles.
///
/// Errors name the condition: one that does not set every factor's parameter, that has no
/// angle, or whose point is not in the design (or has fewer design rows than conditions).
pub fn compare(
    config: &CalibrationConfig,
    design: &[DesignRow],
    observations: &Observations,
    path: &Path,
) -> Result<StudyComparison> {
    let ranges = factor_ranges(config)?;
    let mut used = vec![false; design.len()];
    let mut runs = Vec::new();
    for condition in &observations.conditions {
        let mut coded = Vec::with_capacity(config.factors.len());
        for (factor, range) in config.factors.iter().zip(&ranges) {
            let Some(value) = factor_value(&factor.parameter, &condition.changes) else {
                bail!(
                    "{}: condition `{}` does not set factor {} ({}): each published run must set \
                     every factor's parameter with its changes",
                    path.display(),
                    condition.name,
                    factor.name,
                    factor.description
                );
            };
            coded.push(range.to_coded(value));
        }
        let Some(angle) = condition.values.get(&Observable::Angle) else {
            bail!("{}: condition `{}` gives no angle to compare", path.display(), condition.name);
        };
        let matched = design.iter().enumerate().position(|(k, row)| {
            !used[k]
                && row.coded.len() == coded.len()
                && row.coded.iter().zip(&coded).all(|(a, b)| (a - b).abs() <= CODED_TOLERANCE)
        });
        let Some(k) = matched else {
            bail!(
                "{}: condition `{}` (coded {}) matches no design point that another condition \
                 has not taken (within {CODED_TOLERANCE} coded units)",
                path.display(),
                condition.name,
                coded.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(", ")
            );
        };
        used[k] = true;
        let published_deg = angle.mean.to_degrees();
        let simulated_deg = design[k].mean_deg;
        runs.push(RunComparison {
            run: condition.name.clone(),
            std_order: design[k].std_order,
            coded,
            simulated_deg,
            published_deg,
            published_sd_deg: angle.sd.map(f64::to_degrees),
            published_n: angle.n,
            difference_deg: simulated_deg - published_deg,
        });
    }
    let n = runs.len().max(1) as f64;
    let mean_difference_deg = runs.iter().map(|r| r.difference_deg).sum::<f64>() / n;
    let rms_difference_deg =
        (runs.iter().map(|r| r.difference_deg.powi(2)).sum::<f64>() / n).sqrt();
    let within_two_standard_errors = runs
        .iter()
        .filter(|r| {
            r.published_sd_deg.is_some_and(|sd| {
                r.difference_deg.abs() <= 2.0 * sd / (r.published_n as f64).sqrt()
            })
        })
        .count();
    let order: ModelOrder = config.design.model.parse().unwrap_or(ModelOrder::Quadratic);
    let coded: Vec<Vec<f64>> = runs.iter().map(|r| r.coded.clone()).collect();
    let gaps: Vec<f64> = runs.iter().map(|r| r.difference_deg).collect();
    let gap_model = fit_gap(&config.factor_names(), &coded, &gaps, order);
    Ok(StudyComparison {
        name: observations.name.clone(),
        source: observations.source.clone(),
        file: path.to_path_buf(),
        runs,
        mean_difference_deg,
        rms_difference_deg,
        within_two_standard_errors,
        unmatched_design_rows: design
            .iter()
            .zip(&used)
            .filter(|(_, u)| !**u)
            .map(|(r, _)| r.std_order)
            .collect(),
        gap_model,
    })
}

/// Differences (`gaps`, one per point) fitted with `order` over coded `points` (one row of
/// `names.len()` coordinates each); `None` where the fit is not possible (no more points than
/// terms, or a singular design). Also xtask's diagnosis uses it for the gap over a design
/// (`xtask/src/diagnose/design_gap.rs`).
pub fn fit_gap(
    names: &[String],
    points: &[Vec<f64>],
    gaps: &[f64],
    order: ModelOrder,
) -> Option<GapModel> {
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    let data = Dataset::new(names.to_vec(), "difference", flat, gaps.to_vec()).ok()?;
    let model = data.fit(order).ok()?;
    (model.coefficients().len() < gaps.len()).then(|| GapModel {
        order: order.name().to_owned(),
        coefficients: model.coefficients().to_vec(),
        residual_sd_deg: model.statistics().std_dev,
    })
}

/// The value a condition's changes give to a factor's parameter (the last such change wins, as
/// they are applied in order); `None` when no change sets it.
pub fn factor_value(parameter: &Parameter, changes: &[Change]) -> Option<f64> {
    let same = |a: &str, b: &str| {
        let (x, y) = parameter.materials();
        (a == x && b == y) || (a == y && b == x)
    };
    changes.iter().rev().find_map(|change| match (parameter, change) {
        (Parameter::Restitution(..), Change::Restitution(a, b, v))
        | (Parameter::Friction(..), Change::Friction(a, b, v))
        | (Parameter::RollingFriction(..), Change::RollingFriction(a, b, v))
        | (Parameter::CohesionEnergyDensity(..), Change::Cohesion(a, b, v))
            if same(a, b) =>
        {
            Some(*v)
        }
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observations;
    use crate::testing::{DEFAULT_CONFIG, data};

    fn load_and_compare(
        config: &CalibrationConfig,
        design: &[DesignRow],
        path: &Path,
    ) -> Result<StudyComparison> {
        compare(config, design, &observations::load(path)?, path)
    }

    /// The study's Table 4 as design rows, read from `data/table4.csv` (coded a, b, c, y): an
    /// independent transcription of the same table (its centre points in the same order).
    fn table4_rows() -> Vec<DesignRow> {
        let text = std::fs::read_to_string(data("table4.csv")).unwrap();
        text.lines()
            .skip(1)
            .enumerate()
            .map(|(i, line)| {
                let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
                DesignRow {
                    std_order: i + 1,
                    run_order: i + 1,
                    coded: v[..3].to_vec(),
                    actual: vec![],
                    angles_deg: vec![v[3]],
                    mean_deg: v[3],
                    sd_deg: 0.0,
                    geometric_deg: None,
                    wall_s: 0.0,
                }
            })
            .collect()
    }

    /// The observations file and the CSV transcription agree run by run (to their two decimals):
    /// every condition matches its own row, so the file's levels code to the study's points.
    #[test]
    fn the_table4_observations_match_the_csv_transcription_run_by_run() {
        let config = CalibrationConfig::load(Path::new(DEFAULT_CONFIG)).unwrap();
        let path = data("observations/study-table4.ron");
        let c = load_and_compare(&config, &table4_rows(), &path).unwrap();
        assert_eq!(c.runs.len(), 20);
        assert!(c.unmatched_design_rows.is_empty());
        for (k, run) in c.runs.iter().enumerate() {
            assert_eq!(run.std_order, k + 1, "{}", run.run);
            assert!(run.difference_deg.abs() < 1e-9, "{}: {}", run.run, run.difference_deg);
            assert_eq!(run.published_n, 3);
        }
        assert_eq!(c.within_two_standard_errors, 20);
        // Run 14 (coded c = +1.682): 0.37 codes to 1.7, within the tolerance of 1.682.
        assert!((c.runs[13].coded[2] - 1.7).abs() < 1e-9);
    }

    /// A constant offset shows as the mean difference and the RMS; a run moved by more than
    /// two published standard errors is no longer counted within them.
    #[test]
    fn an_offset_design_gives_its_offset_as_mean_and_rms() {
        let config = CalibrationConfig::load(Path::new(DEFAULT_CONFIG)).unwrap();
        let path = data("observations/study-table4.ron");
        let mut rows = table4_rows();
        for r in &mut rows {
            r.mean_deg -= 10.0;
        }
        let c = load_and_compare(&config, &rows, &path).unwrap();
        assert!((c.mean_difference_deg + 10.0).abs() < 1e-9);
        assert!((c.rms_difference_deg - 10.0).abs() < 1e-9);
        assert_eq!(c.within_two_standard_errors, 0);
    }

    /// A gap that grows along c and bends in b is found as the gap model's C and B² terms, and
    /// nothing else: offset −10° + 2°·c − 1.5°·b² (the study's coded c of run 14 is 1.7, not
    /// 1.682, so the fit sees the points the file gives).
    #[test]
    fn the_gap_model_finds_a_slope_and_a_curvature() {
        let config = CalibrationConfig::load(Path::new(DEFAULT_CONFIG)).unwrap();
        let path = data("observations/study-table4.ron");
        let observations = observations::load(&path).unwrap();
        let mut rows = table4_rows();
        let flat = compare(&config, &rows, &observations, &path).unwrap();
        for (r, run) in rows.iter_mut().zip(&flat.runs) {
            let (b, c) = (run.coded[1], run.coded[2]);
            r.mean_deg += -10.0 + 2.0 * c - 1.5 * b * b;
        }
        let c = compare(&config, &rows, &observations, &path).unwrap();
        let g = c.gap_model.expect("20 runs carry a quadratic");
        assert_eq!(g.order, "Quadratic");
        for k in &g.coefficients {
            let expected = match k.term.as_str() {
                "Intercept" => -10.0,
                "C" => 2.0,
                "B^2" => -1.5,
                _ => 0.0,
            };
            assert!((k.estimate - expected).abs() < 1e-6, "{}: {}", k.term, k.estimate);
        }
        assert!(g.residual_sd_deg < 1e-6);
    }

    /// A condition that leaves a factor unset, or whose point is not in the design, is refused
    /// by name.
    #[test]
    fn a_condition_without_a_factor_or_a_design_point_is_named() {
        let config = CalibrationConfig::load(Path::new(DEFAULT_CONFIG)).unwrap();
        let path = data("observations/study-table4.ron");
        let mut observations = observations::load(&path).unwrap();
        observations.conditions[4].changes.pop();
        let e = compare(&config, &table4_rows(), &observations, &path).unwrap_err();
        let text = format!("{e:#}");
        assert!(text.contains("condition `run-05`") && text.contains("factor c"), "{text}");

        let mut observations = observations::load(&path).unwrap();
        observations.conditions[7].changes[0] =
            Change::Restitution("stalk".into(), "stalk".into(), 0.25);
        let e = compare(&config, &table4_rows(), &observations, &path).unwrap_err();
        assert!(format!("{e:#}").contains("condition `run-08`"), "{e:#}");

        // Seven centre runs against six centre rows: the seventh finds none left.
        let mut observations = observations::load(&path).unwrap();
        let extra = observations.conditions[19].clone();
        observations.conditions.push(extra);
        let e = compare(&config, &table4_rows(), &observations, &path).unwrap_err();
        assert!(format!("{e:#}").contains("another condition"), "{e:#}");
    }
}
