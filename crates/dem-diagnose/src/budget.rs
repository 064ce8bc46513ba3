//! The gap budget at the calibrated optimum, and where the gap lies.
//!
//! # Budget
//! Per condition and observable at the calibrated optimum: the gap (observed − the replicates'
//! mean); the part a refit of the calibrated parameters inside the calibration box removes; the
//! part the box itself costs (refit over the whole design range instead); and the model-form
//! residual that is left, flagged where it exceeds twice its combined uncertainty.
//!
//! Where the gap lies: every model-form residual with its combined uncertainty and the part of
//! the pile it belongs to, and the azimuthal asymmetry where photos or angles per azimuth were
//! given, significant entries first.

use std::collections::BTreeMap;

use crate::analysis::{Budget, BudgetRow, WhereEntry, determined_names, parameter_errors};
use crate::fit::{self, Model, Residual, Target};
use crate::models::Single;
use crate::pipeline::{Plan, Setup};
use crate::surfaces::Surfaces;
use dem_calibrate::observations::{Observable, Observations};

/// The budget of the null model fitted over the design range (`design`) against `targets`,
/// and where its gap lies; `model_form_test` and `model_form_bootstrap` are the null model's
/// tests, reported in the budget.
#[allow(clippy::too_many_arguments)]
pub(crate) fn budget(
    setup: &Setup,
    plan: &Plan,
    surfaces: &Surfaces,
    obs: &Observations,
    null: &Single<'_>,
    targets: &[Target],
    design: &fit::Fit,
    model_form_test: (f64, usize, f64),
    model_form_bootstrap: Option<(f64, usize)>,
) -> (Budget, Vec<WhereEntry>) {
    let origin = null.origin();
    let box_lo: Vec<f64> = setup
        .free
        .iter()
        .map(|&i| setup.config.calibrated[i].coded(setup.config.calibrated[i].bounds.0).max(-1.0))
        .collect();
    let box_hi: Vec<f64> = setup
        .free
        .iter()
        .map(|&i| setup.config.calibrated[i].coded(setup.config.calibrated[i].bounds.1).min(1.0))
        .collect();
    let in_box = fit::fit(null, targets, Some((&box_lo, &box_hi)));
    let mut rows = Vec::new();
    let mut where_ = Vec::new();
    for t in targets {
        let o = t.observable;
        let c = &plan.conditions[t.condition];
        let opt = surfaces.optimum[t.condition].get(&o);
        let at_opt = null.predict(t.condition, o, &origin);
        let residual = |f: &fit::Fit| {
            f.residuals.iter().find(|r| r.condition == t.condition && r.observable == o).cloned()
        };
        let r_box = residual(&in_box);
        let r_design = residual(design);
        let combined = r_design.as_ref().map(|r| r.sigma_total);
        let model_form = r_design.as_ref().map(Residual::gap);
        let significant = match (model_form, combined) {
            (Some(m), Some(u)) => m.abs() > 2.0 * u,
            _ => false,
        };
        let f = |v: f64| o.show(v);
        rows.push(BudgetRow {
            condition: c.name.clone(),
            observable: o,
            unit: o.display_unit().0.into(),
            observed: f(t.value),
            measurement: f(t.sigma),
            simulated: opt.map(|x| f(x.0)),
            stochastic: opt.map(|x| f(x.1 / (x.2 as f64).sqrt())),
            gap: opt.map(|x| f(t.value - x.0)),
            surrogate_error: opt.zip(at_opt).map(|(x, s)| f(s.0 - x.0)),
            surrogate: at_opt.map(|s| f(s.1.sqrt())),
            after_refit_in_box: r_box.as_ref().map(|r| f(r.gap())),
            after_refit: model_form.map(f),
            calibration_bounds: r_box
                .as_ref()
                .zip(r_design.as_ref())
                .map(|(a, b)| f(a.gap().abs() - b.gap().abs())),
            model_form: model_form.map(f),
            combined: combined.map(f),
            significant,
        });
        if let (Some(m), Some(u)) = (model_form, combined) {
            where_.push(WhereEntry {
                condition: c.name.clone(),
                observable: o.name().into(),
                region: o.region().into(),
                residual: f(m),
                uncertainty: f(u),
                significant,
            });
        }
    }
    // Azimuthal asymmetry, where photos or angles per azimuth were given: the observed spread
    // between azimuths against the silhouettes' at the optimum (an F test of the variances).
    for c in &obs.conditions {
        let Some(index) = plan.conditions.iter().position(|p| p.name == c.name) else { continue };
        let (Some(v), Some(sim)) = (c.values.get(&Observable::Angle), surfaces.azimuth_sd[index])
        else {
            continue;
        };
        let Some(observed) = v.azimuth_sd else { continue };
        let azimuths = setup.config.measurement.azimuths.max(2);
        let df_sim = (azimuths - 1) * setup.config.design.replicates;
        let df_obs = (azimuths - 1) * v.n;
        let f_stat = (observed / sim.max(1e-12)).powi(2);
        let p = statrs::distribution::FisherSnedecor::new(df_obs as f64, df_sim as f64)
            .map(|d| 1.0 - statrs::distribution::ContinuousCDF::cdf(&d, f_stat))
            .unwrap_or(f64::NAN);
        where_.push(WhereEntry {
            condition: c.name.clone(),
            observable: "azimuthal_asymmetry".into(),
            region: "between azimuths".into(),
            residual: (observed - sim).to_degrees(),
            uncertainty: sim.to_degrees(),
            significant: p < fit::ALPHA,
        });
    }
    where_.sort_by(|a, b| {
        b.significant.cmp(&a.significant).then(
            (b.residual.abs() / b.uncertainty.max(1e-300))
                .total_cmp(&(a.residual.abs() / a.uncertainty.max(1e-300))),
        )
    });
    let refit_params = |x: &[f64]| -> BTreeMap<String, f64> {
        setup
            .free_names()
            .into_iter()
            .enumerate()
            .map(|(j, n)| (n, setup.calibrated_actual(j, x[j])))
            .collect()
    };
    let stochastic = surfaces
        .pure_error
        .iter()
        .map(|(o, (v, df))| (o.name().to_owned(), (o.show(v.sqrt()), *df)))
        .collect();
    let budget = Budget {
        rows,
        image_method_deg: surfaces.image_check.map(|(m, s, n)| (m.to_degrees(), s.to_degrees(), n)),
        stochastic,
        refit_in_box: refit_params(&in_box.x),
        refit: refit_params(&design.x),
        refit_standard_errors: parameter_errors(setup, plan, 0, &design.std_errors),
        refit_determined: determined_names(&setup.free_names(), &design.std_errors),
        model_form_test,
        model_form_bootstrap,
        seed_correlation: surfaces
            .seed_correlation
            .iter()
            .map(|(o, r)| (o.name().to_owned(), *r))
            .collect(),
    };

    (budget, where_)
}
