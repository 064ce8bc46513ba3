//! The statistical half of a calibration: fit the response surface to the design's responses,
//! ANOVA, and the desirability optimum for the physical angle (the study's Tables 4–6).

use std::collections::BTreeMap;

use dem_stats::{
    AnovaRow, Dataset, FactorRange, FitStatistics, FitSummary, FittedModel, Goal, ModelOrder,
    OptimizeOptions, ResponseGoal, SearchBox, optimize::optimize,
};
use serde::{Deserialize, Serialize};

use crate::config::CalibrationConfig;
use crate::error::{Context, Result, invalid};

/// The optimum for the target angle (`summary.json`'s `optimum`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimumEntry {
    /// Factor values in actual units, by factor name.
    pub actual: BTreeMap<String, f64>,
    /// Factor values in coded units, by factor name.
    pub coded: BTreeMap<String, f64>,
    /// The model's prediction there (degrees).
    pub predicted_deg: f64,
    /// Its desirability.
    pub desirability: f64,
    /// Whether the target lies inside what the model can reach in the box.
    pub target_reachable: bool,
    /// The reachable value closest to the target (degrees).
    pub best_reachable_deg: f64,
    /// The model's range over the box (degrees).
    pub reachable_range_deg: (f64, f64),
    /// Warnings (extrapolation beyond the design region).
    pub warnings: Vec<String>,
}

/// The whole statistical analysis.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The fitted model.
    pub model: FittedModel,
    /// Design-Expert's fit summary (sequential SS), which suggests an order.
    pub summary: FitSummary,
    /// The optimum.
    pub optimum: OptimumEntry,
    /// The optimum in coded units, in factor order.
    pub optimum_coded: Vec<f64>,
    /// The optimum in actual units, in factor order.
    pub optimum_actual: Vec<f64>,
    /// Factor ranges (±1 levels).
    pub ranges: Vec<FactorRange>,
}

impl Analysis {
    /// Coefficients by term name (`Intercept`, `A`, `AB`, `A^2`, …).
    pub fn coefficients(&self) -> BTreeMap<String, f64> {
        self.model.coefficients().iter().map(|c| (c.term.clone(), c.estimate)).collect()
    }

    /// ANOVA rows in Design-Expert's order (serialised with the keys of `cargo xtask rsm --json`).
    pub fn anova(&self) -> &[AnovaRow] {
        self.model.anova()
    }

    /// Fit statistics.
    pub fn fit(&self) -> &FitStatistics {
        self.model.statistics()
    }
}

/// The factor ranges of a configuration (±1 levels in actual units).
pub fn factor_ranges(config: &CalibrationConfig) -> Result<Vec<FactorRange>> {
    config
        .factors
        .iter()
        .map(|f| FactorRange::new(f.low, f.high).map_err(|e| invalid!("factor {}: {e}", f.name)))
        .collect()
}

/// Fits, analyses and optimises the responses of a design given in coded units.
pub fn analyse(
    config: &CalibrationConfig,
    coded: &[Vec<f64>],
    responses: &[f64],
) -> Result<Analysis> {
    let ranges = factor_ranges(config)?;
    let names = config.factor_names();
    let actual: Vec<f64> = coded
        .iter()
        .flat_map(|row| row.iter().zip(&ranges).map(|(&x, r)| r.to_actual(x)))
        .collect();
    let data =
        Dataset::from_actual(names.clone(), "angle", actual, responses.to_vec(), ranges.clone())
            .map_err(|e| invalid!("responses: {e}"))?;
    let summary = FitSummary::new(&data).map_err(|e| invalid!("fit summary: {e}"))?;
    let order: ModelOrder =
        config.design.model.parse().map_err(|e| invalid!("field `design.model`: {e}"))?;
    let model = data.fit(order).map_err(|e| invalid!("fitting the {order:?} model: {e}"))?;

    let (lower, upper): (Vec<f64>, Vec<f64>) = match &config.bounds {
        Some(bounds) => bounds
            .iter()
            .zip(&ranges)
            .map(|(&(lo, hi), r)| (r.to_coded(lo), r.to_coded(hi)))
            .unzip(),
        None => (vec![-1.0; ranges.len()], vec![1.0; ranges.len()]),
    };
    let search = SearchBox::new(lower, upper).map_err(|e| invalid!("field `bounds`: {e}"))?;
    let t = &config.target;
    let goal = Goal::target(t.lower_deg, t.angle_deg, t.upper_deg);
    let options = OptimizeOptions { seed: config.design.seed, ..OptimizeOptions::default() };
    let result =
        optimize(&[ResponseGoal { model: &model, goal, importance: 1.0 }], &search, &options)
            .context("optimising for the target angle")?;
    let best = result.best();
    let outcome = result.responses.first().context("the optimiser reported no response")?;
    let optimum_coded = best.coded.clone();
    let optimum_actual: Vec<f64> =
        optimum_coded.iter().zip(&ranges).map(|(&x, r)| r.to_actual(x)).collect();
    let by_name = |values: &[f64]| -> BTreeMap<String, f64> {
        names.iter().cloned().zip(values.iter().copied()).collect()
    };
    let optimum = OptimumEntry {
        actual: by_name(&optimum_actual),
        coded: by_name(&optimum_coded),
        predicted_deg: *best.predicted.first().context("the optimiser returned no prediction")?,
        desirability: best.desirability,
        target_reachable: outcome.reachable,
        best_reachable_deg: outcome.closest_reachable,
        reachable_range_deg: (outcome.min, outcome.max),
        warnings: result.warnings.iter().map(ToString::to_string).collect(),
    };
    Ok(Analysis { model, summary, optimum, optimum_coded, optimum_actual, ranges })
}
