//! The statistical half of a diagnosis and its result: `diagnose` fits every model to the
//! observations on the surrogates (the crate's `surfaces`, the models in `models`), tests the
//! null model's form, ranks the effects by their held-out scores, and puts together the
//! [`Diagnosis`]: the gap budget and where the gap lies (`budget`), how far the gap shrinks with
//! each effect, the next measurement (`next`) and the findings in words (`findings`).
//!

use std::collections::BTreeMap;

use serde::Serialize;

use crate::budget;
use crate::findings::findings;
use crate::fit::{self, Assessment, Model, Residual};
use crate::models::{Additive, AtOrigin, Single, targets};
use crate::next::next_measurement;
use crate::pipeline::{Plan, Setup};
use crate::surfaces::Surfaces;
use dem_calibrate::observations::{Observable, Observations};

/// One row of the gap budget (values in the report's units).
#[derive(Clone, Debug, Serialize)]
pub struct BudgetRow {
    /// Condition.
    pub condition: String,
    /// Observable.
    pub observable: Observable,
    /// Unit of every value in the row.
    pub unit: String,
    /// Observed mean.
    pub observed: f64,
    /// Its uncertainty (measurement: repeat scatter and instrument).
    pub measurement: f64,
    /// Simulated at the calibrated optimum: the replicates' mean.
    pub simulated: Option<f64>,
    /// Its uncertainty (stochastic: replicate sd over √n).
    pub stochastic: Option<f64>,
    /// Observed − simulated.
    pub gap: Option<f64>,
    /// Surrogate at the optimum minus the replicates' mean.
    pub surrogate_error: Option<f64>,
    /// The surrogate's prediction uncertainty at the optimum.
    pub surrogate: Option<f64>,
    /// Gap left after refitting the calibrated parameters inside the calibration box.
    pub after_refit_in_box: Option<f64>,
    /// Gap left after refitting them over their whole design range.
    pub after_refit: Option<f64>,
    /// The part of the gap the calibration box costs: |in box| − |design range|.
    pub calibration_bounds: Option<f64>,
    /// What is left: the model-form residual.
    pub model_form: Option<f64>,
    /// Its combined uncertainty.
    pub combined: Option<f64>,
    /// Whether the model-form residual exceeds twice its combined uncertainty.
    pub significant: bool,
}

/// The gap budget.
#[derive(Clone, Debug, Serialize)]
pub struct Budget {
    /// Rows per condition and observable.
    pub rows: Vec<BudgetRow>,
    /// Silhouette − geometric angle over every simulated pile: mean, sd (degrees), piles.
    pub image_method_deg: Option<(f64, f64, usize)>,
    /// Simulation repeat sd per observable (report units) and its degrees of freedom.
    pub stochastic: BTreeMap<String, (f64, usize)>,
    /// The calibrated parameters refitted inside their box (actual values).
    pub refit_in_box: BTreeMap<String, f64>,
    /// … and over their design range.
    pub refit: BTreeMap<String, f64>,
    /// Standard errors of `refit` (actual units; see [`fit::standard_errors`]), where the
    /// information matrix could be inverted.
    pub refit_standard_errors: BTreeMap<String, f64>,
    /// The refitted parameters the data determine (see [`EffectResult::determined_parameters`]).
    pub refit_determined: Vec<String>,
    /// The model-form test: χ², degrees of freedom, p value from the χ² distribution.
    pub model_form_test: (f64, usize, f64),
    /// Its p value by the simulation bootstrap, and the replicates behind it (the p value the
    /// ranking uses, where it could be drawn; see [`crate::bootstrap`]).
    pub model_form_bootstrap: Option<(f64, usize)>,
    /// Per observable: the mean correlation of seed deviations between design points, and the
    /// pairs of points (about 0: the runs are independent, as the surrogates assume).
    pub seed_correlation: BTreeMap<String, (f64, usize)>,
}

/// Where the gap lies.
#[derive(Clone, Debug, Serialize)]
pub struct WhereEntry {
    /// Condition.
    pub condition: String,
    /// Observable (or `azimuthal_asymmetry`).
    pub observable: String,
    /// Part of the pile.
    pub region: String,
    /// Model-form residual (report units).
    pub residual: f64,
    /// Its combined uncertainty.
    pub uncertainty: f64,
    /// Whether it is significant.
    pub significant: bool,
}

/// How one observable's gap changes (report units: RMS over conditions).
#[derive(Clone, Debug, Serialize)]
pub struct ObservableGap {
    /// Observable.
    pub observable: Observable,
    /// Unit.
    pub unit: String,
    /// Fitted conditions, null model.
    pub before: f64,
    /// Fitted conditions, with the effect.
    pub after: f64,
    /// Held-out conditions, null model.
    pub held_out_before: Option<f64>,
    /// Held-out conditions, with the effect.
    pub held_out_after: Option<f64>,
    /// RMS combined uncertainty of the residuals with the effect.
    pub uncertainty: f64,
}

/// One effect's result.
#[derive(Clone, Debug, Serialize)]
pub struct EffectResult {
    /// The effect (or `a + b`).
    pub name: String,
    /// Fitted parameters (actual units), the calibrated ones included.
    pub parameters: BTreeMap<String, f64>,
    /// Standard errors of `parameters` (actual units), where the information matrix could be
    /// inverted: a refitted calibrated value is a corrected calibration only within them.
    pub standard_errors: BTreeMap<String, f64>,
    /// The parameters the data determine: coded standard error below
    /// [`fit::DETERMINED_SE`] (two of them inside half the designed range).
    pub determined_parameters: Vec<String>,
    /// Held-out score S (lower is better); `None` with one condition.
    pub score: Option<f64>,
    /// Gap on the fitted conditions without the effect (RMS in observation uncertainties).
    pub gap_before: Option<f64>,
    /// … with the effect.
    pub gap_after: Option<f64>,
    /// Gap on held-out conditions without the effect.
    pub held_out_gap_before: Option<f64>,
    /// … with the effect.
    pub held_out_gap_after: Option<f64>,
    /// Per observable.
    pub by_observable: Vec<ObservableGap>,
    /// Whether what remains is within the noise (χ² test at 5 %).
    pub remaining_within_noise: bool,
    /// Whether the data determine its parameters.
    pub determined: bool,
}

/// The next measurement.
#[derive(Clone, Debug, Serialize)]
pub struct NextMeasurement {
    /// The condition (`None`: nothing to propose).
    pub condition: Option<String>,
    /// Its changes against the base scenario.
    pub changes: Vec<String>,
    /// What to measure there.
    pub observable: Option<Observable>,
    /// The smallest separation between the candidates' predictions, in combined uncertainties.
    pub separation: Option<f64>,
    /// The models to be told apart.
    pub between: Vec<String>,
    /// Each model's prediction and uncertainty (report units).
    pub predictions: BTreeMap<String, (f64, f64)>,
    /// Why (or why nothing).
    pub reason: String,
}

/// A whole diagnosis.
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    /// The diagnosis' name.
    pub name: String,
    /// The observations' name.
    pub observations: String,
    /// The gap budget.
    pub budget: Budget,
    /// Where the gap lies (significant entries first).
    #[serde(rename = "where")]
    pub where_: Vec<WhereEntry>,
    /// Where the angle's gap lies across the design box, per model fitted to every condition,
    /// when the conditions set the calibrated parameters (a design's runs); else empty.
    pub design_gap: Vec<crate::design_gap::DesignGap>,
    /// The effects, best score first (unscored ones last).
    pub effects: Vec<EffectResult>,
    /// The named effect, `None` when there is no significant model-form gap or no effect
    /// improves the held-out residual by more than its penalty.
    pub top_effect: Option<String>,
    /// The top two effects together (additive), when two effects are scored.
    pub top_two: Option<EffectResult>,
    /// Whether the null model leaves a significant model-form gap.
    pub significant_gap: bool,
    /// The null model's held-out score.
    pub null_score: Option<f64>,
    /// Models whose scores are within 2 of the best: not separated by the data.
    pub not_separated: Vec<String>,
    /// The next measurement.
    pub next_measurement: NextMeasurement,
    /// Findings in plain words.
    pub findings: Vec<String>,
    /// Simulations used.
    pub simulations: usize,
    /// Notes (surrogates that failed, unused inputs).
    pub notes: Vec<String>,
    /// Residuals of the null model and the named (or best-scored) effect on every observed
    /// value, fitted to all conditions (for plots).
    #[serde(skip)]
    pub residuals: Vec<(String, Vec<Residual>)>,
    /// The best-scored model's index in the plan.
    #[serde(skip)]
    pub best_model: Option<usize>,
    /// Fitted coded parameters of each model of the plan.
    #[serde(skip)]
    pub fitted: Vec<Vec<f64>>,
}

fn show(o: Observable, v: f64) -> f64 {
    o.show(v)
}

fn rms(v: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = v.collect();
    (!v.is_empty()).then(|| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt())
}

fn by_observable(before: &Assessment, after: &Assessment) -> Vec<ObservableGap> {
    let mut out = Vec::new();
    for o in Observable::ALL {
        let pick = |r: &[Residual]| -> Vec<Residual> {
            r.iter().filter(|x| x.observable == o).cloned().collect()
        };
        let b = pick(&before.fit.residuals);
        if b.is_empty() {
            continue;
        }
        let a = pick(&after.fit.residuals);
        let hb = before.held_out.as_deref().map(pick);
        let ha = after.held_out.as_deref().map(pick);
        let g = |r: &[Residual]| rms(r.iter().map(|x| show(o, x.gap()))).unwrap_or(f64::NAN);
        out.push(ObservableGap {
            observable: o,
            unit: o.display_unit().0.into(),
            before: g(&b),
            after: g(&a),
            held_out_before: hb.as_deref().filter(|r| !r.is_empty()).map(g),
            held_out_after: ha.as_deref().filter(|r| !r.is_empty()).map(g),
            uncertainty: rms(a.iter().map(|x| show(o, x.sigma_total))).unwrap_or(f64::NAN),
        });
    }
    out
}

fn parameters(setup: &Setup, plan: &Plan, model: usize, x: &[f64]) -> BTreeMap<String, f64> {
    let m = &plan.models[model];
    let names = m.factor_names(setup);
    let mut out = BTreeMap::new();
    let k = if m.calibrated { setup.free.len() } else { 0 };
    for (j, name) in names.iter().enumerate() {
        let v = if j < k {
            setup.calibrated_actual(j, x[j])
        } else if let Some(e) = m.effect.map(|i| &setup.effects[i]) {
            e.actual(x[j])
        } else {
            x[j]
        };
        out.insert(name.clone(), v);
    }
    out
}

/// The standard errors of a plan model's parameters in actual units, by name (the coded error
/// times the coded-to-actual slope, which is linear for calibrated parameters and effects).
pub(crate) fn parameter_errors(
    setup: &Setup,
    plan: &Plan,
    model: usize,
    coded: &[Option<f64>],
) -> BTreeMap<String, f64> {
    let m = &plan.models[model];
    let k = if m.calibrated { setup.free.len() } else { 0 };
    let mut out = BTreeMap::new();
    for (j, name) in m.factor_names(setup).iter().enumerate() {
        let Some(se) = coded.get(j).copied().flatten() else { continue };
        let slope = if j < k {
            let c = &setup.config.calibrated[setup.free[j]];
            0.5 * (c.actual(1.0) - c.actual(-1.0))
        } else if let Some(e) = m.effect.map(|i| &setup.effects[i]) {
            0.5 * (e.actual(1.0) - e.actual(-1.0))
        } else {
            1.0
        };
        out.insert(name.clone(), se * slope.abs());
    }
    out
}

/// Names of the parameters whose coded standard error is below [`fit::DETERMINED_SE`].
pub(crate) fn determined_names(names: &[String], coded: &[Option<f64>]) -> Vec<String> {
    names
        .iter()
        .zip(coded)
        .filter(|(_, se)| se.is_some_and(|v| v < fit::DETERMINED_SE))
        .map(|(n, _)| n.clone())
        .collect()
}

fn effect_result(
    name: String,
    params: BTreeMap<String, f64>,
    (standard_errors, determined_parameters): (BTreeMap<String, f64>, Vec<String>),
    null: &Assessment,
    a: &Assessment,
    parameters_fitted: usize,
) -> EffectResult {
    let n = a.fit.residuals.len();
    let dof = n.saturating_sub(parameters_fitted).max(1);
    EffectResult {
        name,
        parameters: params,
        standard_errors,
        determined_parameters,
        score: a.score,
        gap_before: fit::gap_of(&null.fit.residuals),
        gap_after: fit::gap_of(&a.fit.residuals),
        held_out_gap_before: null.held_out.as_deref().and_then(fit::gap_of),
        held_out_gap_after: a.held_out.as_deref().and_then(fit::gap_of),
        by_observable: by_observable(null, a),
        remaining_within_noise: fit::chi2_p_value(a.fit.chi2, dof) >= fit::ALPHA,
        determined: a.determined,
    }
}

/// Runs the diagnosis of `obs` on fitted surfaces.
pub(crate) fn diagnose(
    setup: &Setup,
    plan: &Plan,
    surfaces: &Surfaces,
    obs: &Observations,
    simulations: usize,
) -> crate::Result<Diagnosis> {
    let targets = targets(plan, surfaces, obs)?;
    let models: Vec<Single<'_>> =
        (0..plan.models.len()).map(|i| Single::new(setup, plan, surfaces, i)).collect();
    let assessments: Vec<Assessment> = models.iter().map(|m| fit::assess(m, &targets)).collect();
    let null_parameters = models[0].parameters();
    let model_form_test = fit::model_form_test(&assessments[0], null_parameters);
    // Both model-form tests are calibrated by the simulation bootstrap where the plan has pile
    // scatter to resample; otherwise the χ² distribution and, only where the held-out route
    // alone would establish the gap, the parametric bootstrap.
    let seed = setup.config.design.seed;
    let calibration =
        crate::bootstrap::calibrate(setup, plan, surfaces, &targets, &assessments[0].fit, seed);
    let in_sample_p = calibration.as_ref().map_or(model_form_test.2, |c| c.in_sample_p);
    let noise_margin = match &calibration {
        Some(c) => c.held_out_threshold,
        None if fit::rank(&assessments, in_sample_p, fit::DECISIVE).gap_held_out_only => {
            let refs: Vec<&(dyn fit::Model + Sync)> =
                models.iter().map(|m| m as &(dyn fit::Model + Sync)).collect();
            fit::null_margin_threshold(&refs, &assessments[0].fit.x, &targets, seed)
        }
        None => None,
    };
    let mut ranking = fit::rank(&assessments, in_sample_p, noise_margin.unwrap_or(fit::DECISIVE));
    ranking.noise_margin = noise_margin;

    let (budget, where_) = budget::budget(
        setup,
        plan,
        surfaces,
        obs,
        &models[0],
        &targets,
        &assessments[0].fit,
        model_form_test,
        calibration.as_ref().map(|c| (c.in_sample_p, c.replicates)),
    );

    // Effects, each against the null model with the same calibrated parameters free.
    let fixed_null = fit::assess(&AtOrigin(&models[0]), &targets);
    let mut effects = Vec::new();
    for i in 1..plan.models.len() {
        let before = if plan.models[i].calibrated { &assessments[0] } else { &fixed_null };
        effects.push((
            i,
            effect_result(
                plan.models[i].name.clone(),
                parameters(setup, plan, i, &assessments[i].fit.x),
                (
                    parameter_errors(setup, plan, i, &assessments[i].fit.std_errors),
                    determined_names(
                        &plan.models[i].factor_names(setup),
                        &assessments[i].fit.std_errors,
                    ),
                ),
                before,
                &assessments[i],
                models[i].parameters(),
            ),
        ));
    }
    effects.sort_by(|a, b| {
        let s = |e: &EffectResult| e.score.unwrap_or(f64::INFINITY);
        s(&a.1).total_cmp(&s(&b.1))
    });
    let scored: Vec<usize> = effects.iter().filter(|e| e.1.score.is_some()).map(|e| e.0).collect();
    let top_two = (scored.len() >= 2).then(|| {
        let (a, b) = (scored[0], scored[1]);
        let model = Additive::new(setup, plan, surfaces, a, b);
        let assessed = fit::assess(&model, &targets);
        let mut params = BTreeMap::new();
        let mut errors = BTreeMap::new();
        let names_a = plan.models[a].factor_names(setup);
        let mut names = names_a.clone();
        for n in plan.models[b].factor_names(setup) {
            if !names.contains(&n) {
                names.push(n);
            }
        }
        for (j, n) in names.iter().enumerate() {
            let v = assessed.fit.x[j];
            let to_actual = |v: f64| {
                if let Some(k) = setup.free_names().iter().position(|f| f == n) {
                    setup.calibrated_actual(k, v)
                } else {
                    let m = if names_a.contains(n) { a } else { b };
                    plan.models[m].effect.map_or(v, |e| setup.effects[e].actual(v))
                }
            };
            params.insert(n.clone(), to_actual(v));
            if let Some(se) = assessed.fit.std_errors.get(j).copied().flatten() {
                errors.insert(n.clone(), se * 0.5 * (to_actual(1.0) - to_actual(-1.0)).abs());
            }
        }
        let determined = determined_names(&names, &assessed.fit.std_errors);
        let name = format!("{} + {}", plan.models[a].name, plan.models[b].name);
        effect_result(
            name,
            params,
            (errors, determined),
            &assessments[0],
            &assessed,
            model.parameters(),
        )
    });
    let top_effect = ranking.named.map(|i| plan.models[i].name.clone());
    let not_separated: Vec<String> =
        ranking.not_separated.iter().map(|&i| plan.models[i].name.clone()).collect();

    // Which models can reproduce every observation inside their ranges (χ² test of the fit).
    let closes: Vec<bool> = assessments
        .iter()
        .zip(&models)
        .map(|(a, m)| {
            let dof = a.fit.residuals.len().saturating_sub(m.parameters()).max(1);
            fit::chi2_p_value(a.fit.chi2, dof) >= fit::ALPHA
        })
        .collect();

    let next =
        next_measurement(setup, plan, surfaces, &models, &assessments, &ranking, &closes, &targets);
    let conditions_observed = obs.conditions.len();
    let findings = findings(
        setup,
        plan,
        &targets,
        &budget,
        &ranking,
        &closes,
        &effects.iter().map(|e| e.1.clone()).collect::<Vec<_>>(),
        &next,
        conditions_observed,
    );
    let best_model = ranking.named.or_else(|| ranking.order.iter().copied().find(|&i| i != 0));
    let mut residuals = vec![("null".to_owned(), assessments[0].fit.residuals.clone())];
    if let Some(b) = best_model {
        residuals.push((plan.models[b].name.clone(), assessments[b].fit.residuals.clone()));
    }
    let all_fits: Vec<(String, Vec<Residual>)> = plan
        .models
        .iter()
        .zip(&assessments)
        .map(|(m, a)| (m.name.clone(), a.fit.residuals.clone()))
        .collect();
    let design_gap = crate::design_gap::design_gaps(setup, obs, &all_fits);
    let mut notes = surfaces.warnings.clone();
    if surfaces.blocked > 0 {
        notes.push(format!(
            "{} simulated piles reached the funnel outlet: their observables are set by the rig \
             as much as by the material (peer-runs.md)",
            surfaces.blocked
        ));
    }
    if surfaces.unsettled > 0 {
        notes.push(format!("{} simulated piles hit max_time before settling", surfaces.unsettled));
    }
    Ok(Diagnosis {
        name: setup.config.name.clone(),
        observations: obs.name.clone(),
        budget,
        where_,
        design_gap,
        effects: effects.into_iter().map(|e| e.1).collect(),
        top_effect,
        top_two,
        significant_gap: ranking.significant_gap,
        null_score: assessments[0].score,
        not_separated,
        next_measurement: next,
        findings,
        simulations,
        notes,
        residuals,
        best_model,
        fitted: assessments.iter().map(|a| a.fit.x.clone()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use crate::mock::{self, TestResult, measured, three_conditions};

    #[test]
    fn with_enough_values_the_true_effect_is_named() -> TestResult<()> {
        let (setup, obs) = three_conditions(true)?;
        let d = mock::diagnosis(&setup, &obs)?;
        assert!(d.significant_gap, "{:#?}", d.findings);
        assert_eq!(d.top_effect.as_deref(), Some("cohesion"), "{:#?}", d.findings);
        Ok(())
    }

    #[test]
    fn too_few_values_for_an_effect_cannot_separate() -> TestResult<()> {
        // Two conditions, one angle each: two values for c and an effect's parameter.
        let setup = mock::setup_from(mock::CONFIG)?;
        let obs = mock::observations(&[measured(0, false), measured(1, false)])?;
        let d = mock::diagnosis(&setup, &obs)?;
        assert_eq!(d.top_effect, None, "{:#?}", d.findings);
        assert!(d.effects.iter().all(|e| !e.determined), "{:#?}", d.effects);
        assert!(
            d.findings.iter().any(|f| f.contains("cannot separate") && f.contains("parameter")),
            "{:#?}",
            d.findings
        );
        Ok(())
    }

    #[test]
    fn one_condition_cannot_separate_the_effects() -> TestResult<()> {
        let setup = mock::setup_from(mock::CONFIG)?;
        let obs = mock::observations(&[measured(0, true)])?;
        let d = mock::diagnosis(&setup, &obs)?;
        assert_eq!(d.top_effect, None, "{:#?}", d.findings);
        assert!(d.effects.iter().all(|e| e.score.is_none()), "{:#?}", d.effects);
        assert!(d.findings.iter().any(|f| f.contains("cannot separate")), "{:#?}", d.findings);
        Ok(())
    }
}
