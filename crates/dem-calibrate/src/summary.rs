//! What a calibration finds, as one typed value: [`Calibration`] is `summary.json`.
//!
//! Serialised with `serde_json::to_string_pretty` it is that file byte for byte (its fields are
//! in the file's order); read back with `serde_json::from_str` it is the calibration again, but
//! for the fitted model itself ([`Calibration::analysis`] is then `None`: refit it from the
//! design rows with [`analyse`](crate::analysis::analyse) when needed).

use std::collections::BTreeMap;
use std::path::PathBuf;

use dem_stats::{AnovaRow, FitStatistics};
use serde::{Deserialize, Serialize};

use crate::analysis::{Analysis, OptimumEntry};
use crate::comparison::StudyComparison;
use crate::config::CalibrationConfig;

/// One design point with its responses (a row of the study's Table 4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignRow {
    /// Standard order (1-based).
    pub std_order: usize,
    /// Randomised run order (1-based).
    pub run_order: usize,
    /// Coded factor values.
    pub coded: Vec<f64>,
    /// Actual factor values.
    pub actual: Vec<f64>,
    /// Angle of each repeat (degrees).
    pub angles_deg: Vec<f64>,
    /// Mean angle (degrees): the response.
    pub mean_deg: f64,
    /// Standard deviation over the repeats (degrees; 0 for one repeat).
    pub sd_deg: f64,
    /// Mean geometric angle from the surface spheres (degrees), when simulated.
    pub geometric_deg: Option<f64>,
    /// Wall time of the simulations (s); 0 when the responses were given.
    pub wall_s: f64,
}

/// The verification simulations at the optimum (the study's Table 6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// Angle of each verification pile (degrees).
    pub angles_deg: Vec<f64>,
    /// Their mean (degrees).
    pub mean_deg: f64,
    /// Their standard deviation (degrees).
    pub sd_deg: f64,
    /// The physical angle (degrees).
    pub target_deg: f64,
    /// |mean − target| / target × 100.
    pub relative_error_percent: f64,
    /// Pile images with the fitted lines drawn on, relative to the output directory.
    pub overlays: Vec<PathBuf>,
}

impl Verification {
    /// Summarises verification angles against the target.
    pub fn new(angles_deg: Vec<f64>, target_deg: f64, overlays: Vec<PathBuf>) -> Self {
        let (mean_deg, sd_deg) = mean_sd(&angles_deg);
        let relative_error_percent = 100.0 * (mean_deg - target_deg).abs() / target_deg;
        Self { angles_deg, mean_deg, sd_deg, target_deg, relative_error_percent, overlays }
    }
}

/// Mean and sample standard deviation (0 for fewer than two values).
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    (mean, sd)
}

/// A whole calibration: the design with its responses, the fit and its ANOVA, the optimum, its
/// verification and the comparison with published runs — `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Calibration {
    /// The configuration's name.
    pub name: String,
    /// The profile simulated (`responses` when the responses were given).
    pub profile: String,
    /// The factor names in order (`a`, `b`, `c`).
    pub factors: Vec<String>,
    /// The design in standard order, with its responses.
    pub design: Vec<DesignRow>,
    /// The responses (each row's mean angle, degrees), in standard order.
    pub responses: Vec<f64>,
    /// The fitted model's order by name (`Quadratic`, …).
    pub model: String,
    /// Coefficients in coded units by term name (`Intercept`, `A`, `AB`, `A^2`, …).
    pub coefficients: BTreeMap<String, f64>,
    /// The ANOVA in Design-Expert's order.
    #[serde(deserialize_with = "crate::stats_serde::anova_rows")]
    pub anova: Vec<AnovaRow>,
    /// The fit statistics.
    #[serde(deserialize_with = "crate::stats_serde::fit_statistics")]
    pub fit: FitStatistics,
    /// The desirability optimum for the physical angle.
    pub optimum: OptimumEntry,
    /// The re-simulations at the optimum (`None` when nothing was simulated).
    pub verification: Option<Verification>,
    /// Remarks for the reader (what was skipped, unsettled or blocked piles).
    pub notes: Vec<String>,
    /// The contact law's whole set-up as the engine ran it (`None` when nothing was simulated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<String>,
    /// The responses against published runs (the configuration's `compare_with`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_comparison: Option<StudyComparison>,
    /// The fitted model and fit summary behind these numbers, for the report's equations and
    /// plots: present in a calibration computed in this process, `None` in one read back from
    /// `summary.json`.
    #[serde(skip)]
    pub analysis: Option<Analysis>,
}

impl Calibration {
    /// The calibration of `config` from its design and their analysis, without verification,
    /// notes, law or comparison (the callers add those they have).
    pub fn new(
        config: &CalibrationConfig,
        profile: &str,
        design: Vec<DesignRow>,
        analysis: Analysis,
    ) -> Self {
        Self {
            name: config.name.clone(),
            profile: profile.to_owned(),
            factors: config.factor_names(),
            responses: design.iter().map(|r| r.mean_deg).collect(),
            design,
            model: analysis.model.order().name().to_owned(),
            coefficients: analysis.coefficients(),
            anova: analysis.anova().to_vec(),
            fit: *analysis.fit(),
            optimum: analysis.optimum.clone(),
            verification: None,
            notes: Vec::new(),
            law: None,
            study_comparison: None,
            analysis: Some(analysis),
        }
    }

    /// The optimum in actual units, in factor order (`None` for a factor the optimum lacks,
    /// which only a hand-edited summary can have).
    pub fn optimum_actual(&self) -> Vec<Option<f64>> {
        self.factors.iter().map(|name| self.optimum.actual.get(name).copied()).collect()
    }
}
