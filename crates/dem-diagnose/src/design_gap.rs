//! Where the gap lies across a design box (issue #29): when the observed conditions set the
//! calibrated parameters themselves — a design's runs, such as the study's Table 4
//! (`data/observations/study-table4.ron`) — the angle differences of a model fitted to every
//! condition, simulated − observed, are fitted over the calibrated parameters' coded values with
//! the design's quadratic, as the calibration's comparison with published runs does
//! ([`dem_calibrate::comparison`]): the intercept is the offset at the box's centre, the
//! linear terms its slopes and the squares its curvature, each with its standard error.
//!
//! Coded ±1 is each calibrated parameter's `bounds` (the calibration's box); a condition that
//! does not set a parameter has it at its configured value. Parameters that take one value in
//! every condition are left out of the fit. The order is the highest of quadratic, two-factor
//! interaction and linear that leaves residual degrees of freedom. Only the angle is fitted (the
//! observable a design's responses are).

use serde::Serialize;

use dem_stats::ModelOrder;

use crate::fit::Residual;
use crate::pipeline::Setup;
use dem_calibrate::comparison::{GapModel, factor_value, fit_gap};
use dem_calibrate::observations::{Observable, Observations};

/// One model's angle differences over the design.
#[derive(Clone, Debug, Serialize)]
pub struct DesignGap {
    /// The model (`null` or the effect's name), fitted to every condition.
    pub model: String,
    /// The calibrated parameters that vary over the conditions, in the fit's order.
    pub factors: Vec<String>,
    /// Conditions with an observed angle.
    pub conditions: usize,
    /// Mean difference, simulated − observed (degrees).
    pub mean_deg: f64,
    /// Root mean square difference (degrees).
    pub rms_deg: f64,
    /// The differences fitted over the coded design; `None` with too few conditions.
    pub fit: Option<GapModel>,
}

/// The gap over the design of every model in `residuals`; empty when no calibrated parameter
/// varies between the observed conditions (the conditions are not a design over them).
pub fn design_gaps(
    setup: &Setup,
    observations: &Observations,
    residuals: &[(String, Vec<Residual>)],
) -> Vec<DesignGap> {
    let calibrated = &setup.config.calibrated;
    let coded: Vec<Vec<f64>> = observations
        .conditions
        .iter()
        .map(|condition| {
            calibrated
                .iter()
                .map(|c| {
                    let value = factor_value(&c.parameter, &condition.changes).unwrap_or(c.value);
                    let (lo, hi) = c.bounds;
                    (2.0 * value - lo - hi) / (hi - lo)
                })
                .collect()
        })
        .collect();
    let varied: Vec<usize> = (0..calibrated.len())
        .filter(|&j| {
            let column = coded.iter().map(|row| row[j]);
            let (lo, hi) = column
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
            hi - lo > 1e-9
        })
        .collect();
    if varied.is_empty() {
        return Vec::new();
    }
    let names: Vec<String> = varied.iter().map(|&j| calibrated[j].name.clone()).collect();
    residuals
        .iter()
        .map(|(model, rs)| {
            let angles: Vec<&Residual> = rs
                .iter()
                .filter(|r| r.observable == Observable::Angle && r.condition < coded.len())
                .collect();
            let points: Vec<Vec<f64>> = angles
                .iter()
                .map(|r| varied.iter().map(|&j| coded[r.condition][j]).collect())
                .collect();
            let gaps: Vec<f64> = angles.iter().map(|r| -r.gap().to_degrees()).collect();
            let n = gaps.len().max(1) as f64;
            let fit = [ModelOrder::Quadratic, ModelOrder::TwoFactorInteraction, ModelOrder::Linear]
                .into_iter()
                .find_map(|order| fit_gap(&names, &points, &gaps, order));
            DesignGap {
                model: model.clone(),
                factors: names.clone(),
                conditions: gaps.len(),
                mean_deg: gaps.iter().sum::<f64>() / n,
                rms_deg: (gaps.iter().map(|g| g * g).sum::<f64>() / n).sqrt(),
                fit,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mock;
    use crate::mock::TestResult;
    use dem_calibrate::observations::{check, parse};
    use std::path::Path;

    /// Five levels of the mock's one calibrated parameter `c` over its bounds, with residuals
    /// made from a known gap of −10° + 2°·c − 1.5°·c² (c coded).
    #[test]
    fn a_known_gap_over_the_design_comes_back_term_by_term() -> TestResult<()> {
        let setup = mock::setup_from(mock::CONFIG)?;
        let c = setup
            .config
            .calibrated
            .iter()
            .find(|c| matches!(c.parameter, dem_calibrate::config::Parameter::RollingFriction(..)))
            .expect("the mock calibrates a rolling friction")
            .clone();
        let (material_a, material_b) = c.parameter.materials();
        let (lo, hi) = c.bounds;
        let levels = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let conditions: Vec<String> = levels
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let v = 0.5 * (lo + hi) + 0.5 * x * (hi - lo);
                format!(
                    "(name: \"p{i}\", changes: [RollingFriction(\"{material_a}\", \"{material_b}\", {v})], \
                     measured: (angle: Summary(unit: \"deg\", mean: 40.0, sd: 1.0, n: 3)))"
                )
            })
            .collect();
        let text =
            format!("ObservationsFile(name: \"d\", conditions: [{}])", conditions.join(", "));
        let obs = check(&parse(&text, "d.ron")?, Path::new("."))?;
        let truth = |x: f64| -10.0 + 2.0 * x - 1.5 * x * x;
        let residuals: Vec<Residual> = levels
            .iter()
            .enumerate()
            .map(|(i, &x)| Residual {
                condition: i,
                observable: Observable::Angle,
                observed: 40f64.to_radians(),
                predicted: (40.0 + truth(x)).to_radians(),
                sigma_observed: 1f64.to_radians(),
                sigma_total: 1f64.to_radians(),
            })
            .collect();
        let gaps = design_gaps(&setup, &obs, &[("null".into(), residuals)]);
        assert_eq!(gaps.len(), 1);
        let g = &gaps[0];
        assert_eq!(g.factors, vec![c.name.clone()]);
        let fit = g.fit.as_ref().expect("five points fit a quadratic in one factor");
        let coefficient = |term: &str| {
            fit.coefficients.iter().find(|k| k.term == term).map(|k| k.estimate).unwrap()
        };
        // Terms are lettered by the fit's factor order: A is the one varied factor.
        assert!((coefficient("Intercept") + 10.0).abs() < 1e-9, "{fit:?}");
        assert!((coefficient("A") - 2.0).abs() < 1e-9, "{fit:?}");
        assert!((coefficient("A^2") + 1.5).abs() < 1e-9, "{fit:?}");
        let mean = levels.iter().map(|&x| truth(x)).sum::<f64>() / 5.0;
        assert!((g.mean_deg - mean).abs() < 1e-9);
        // Conditions that set no calibrated parameter are no design.
        let flat = check(
            &parse(
                "ObservationsFile(name: \"f\", conditions: [(name: \"x\", measured: (angle: \
                 Summary(unit: \"deg\", mean: 40.0, sd: 1.0, n: 3)))])",
                "f.ron",
            )?,
            Path::new("."),
        )?;
        assert!(design_gaps(&setup, &flat, &[]).is_empty());
        Ok(())
    }
}
