//! Reading back dem-stats' result types from `summary.json`.
//!
//! dem-stats serialises its tables but does not deserialise them (it reads no files), so a
//! [`Calibration`](crate::Calibration) read back from its JSON takes them through these mirrors:
//! the same fields in the same order (serde's `remote` derive checks them against the originals),
//! used for deserialising only, so that what is written is exactly dem-stats' own serialisation.

use dem_stats::{AnovaRow, Coefficient, FitStatistics};
use serde::{Deserialize, Deserializer};

#[derive(Deserialize)]
#[serde(remote = "AnovaRow")]
struct AnovaRowDef {
    source: String,
    ss: f64,
    df: usize,
    ms: f64,
    f: Option<f64>,
    p: Option<f64>,
}

#[derive(Deserialize)]
#[serde(remote = "FitStatistics")]
struct FitStatisticsDef {
    std_dev: f64,
    mean: f64,
    cv_percent: Option<f64>,
    r2: f64,
    adj_r2: f64,
    pred_r2: Option<f64>,
    press: Option<f64>,
    adeq_precision: Option<f64>,
}

#[derive(Deserialize)]
#[serde(remote = "Coefficient")]
struct CoefficientDef {
    term: String,
    estimate: f64,
    std_error: f64,
    t: Option<f64>,
    p: Option<f64>,
    ci_low: f64,
    ci_high: f64,
    vif: Option<f64>,
}

#[derive(Deserialize)]
struct AnovaRowIn(#[serde(with = "AnovaRowDef")] AnovaRow);

#[derive(Deserialize)]
struct CoefficientIn(#[serde(with = "CoefficientDef")] Coefficient);

/// An ANOVA table as `summary.json` holds it.
pub(crate) fn anova_rows<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<AnovaRow>, D::Error> {
    Ok(Vec::<AnovaRowIn>::deserialize(d)?.into_iter().map(|r| r.0).collect())
}

/// Fit statistics as `summary.json` holds them.
pub(crate) fn fit_statistics<'de, D: Deserializer<'de>>(d: D) -> Result<FitStatistics, D::Error> {
    FitStatisticsDef::deserialize(d)
}

/// Coefficients with their inference as `summary.json` holds them.
pub(crate) fn coefficients<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Coefficient>, D::Error> {
    Ok(Vec::<CoefficientIn>::deserialize(d)?.into_iter().map(|c| c.0).collect())
}
