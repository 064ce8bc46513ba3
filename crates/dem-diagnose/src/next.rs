//! The next measurement: among the planned conditions' observables not yet measured, the one
//! whose predictions best separate the models the data cannot yet tell apart.

use std::collections::BTreeMap;

use crate::analysis::NextMeasurement;
use crate::fit::{self, Assessment, Model, Target};
use crate::models::Single;
use crate::pipeline::{Plan, Setup};
use crate::surfaces::Surfaces;
use dem_calibrate::observations::Observable;

/// A candidate measurement: condition, observable, separation, predictions per model.
type Candidate = (usize, Observable, f64, BTreeMap<String, (f64, f64)>);

/// The expected uncertainty of a measurement not yet made (SI).
fn expected_sigma(setup: &Setup, surfaces: &Surfaces, o: Observable) -> f64 {
    let e = &setup.config.expected_uncertainty;
    let instrument = match o {
        Observable::Angle => e.angle,
        Observable::Mass => e.mass,
        Observable::DischargeTime => e.time,
        _ => e.length,
    };
    let scatter = surfaces.stochastic_sd(o).unwrap_or(0.0);
    ((instrument * instrument + scatter * scatter) / e.repeats.max(1) as f64).sqrt()
}

/// The measurement that best tells apart the models the ranking leaves together: the leader and
/// its nearest rivals, or every pair of the models the scores cannot separate.
#[allow(clippy::too_many_arguments)]
pub(crate) fn next_measurement(
    setup: &Setup,
    plan: &Plan,
    surfaces: &Surfaces,
    models: &[Single<'_>],
    assessments: &[Assessment],
    ranking: &fit::Ranking,
    closes: &[bool],
    targets: &[Target],
) -> NextMeasurement {
    // The models to tell apart, and which pairs count. Several models the scores cannot
    // separate: every pair among them. Otherwise the leader (the named or best-scored model; with
    // nothing scored, the best fit among those that reproduce the data) against its nearest
    // rivals: the other models that reproduce the data, else the next two by score or by fit.
    let by_fit = {
        let mut v: Vec<usize> = (0..models.len()).collect();
        v.sort_by(|&a, &b| assessments[a].fit.chi2.total_cmp(&assessments[b].fit.chi2));
        v
    };
    let (between, all_pairs): (Vec<usize>, bool) = if ranking.not_separated.len() >= 2 {
        (ranking.not_separated.clone(), true)
    } else {
        let order: Vec<usize> = if ranking.order.is_empty() {
            let mut o: Vec<usize> = by_fit.iter().copied().filter(|&i| closes[i]).collect();
            o.extend(by_fit.iter().copied().filter(|&i| !closes[i]));
            o
        } else {
            ranking.order.clone()
        };
        let leader = order[0];
        let mut rivals: Vec<usize> = order[1..].iter().copied().filter(|&i| closes[i]).collect();
        for &i in &order[1..] {
            if rivals.len() >= 2 {
                break;
            }
            if !rivals.contains(&i) {
                rivals.push(i);
            }
        }
        let mut b = vec![leader];
        b.extend(rivals);
        (b, false)
    };
    let names: Vec<String> = between.iter().map(|&i| plan.models[i].name.clone()).collect();
    let mut best: Option<Candidate> = None;
    // Candidates every compared model predicts (a discharge time needs a funnel).
    let mut candidates = 0;
    for ci in 0..plan.conditions.len() {
        for o in Observable::ALL {
            if targets.iter().any(|t| t.condition == ci && t.observable == o) {
                continue;
            }
            let preds: Vec<Option<(f64, f64)>> =
                between.iter().map(|&m| models[m].predict(ci, o, &assessments[m].fit.x)).collect();
            if preds.iter().any(Option::is_none) {
                continue;
            }
            candidates += 1;
            let preds: Vec<(f64, f64)> = preds.into_iter().flatten().collect();
            let meas = expected_sigma(setup, surfaces, o);
            let mut separation = f64::INFINITY;
            for i in 0..preds.len() {
                if !all_pairs && i > 0 {
                    break;
                }
                for j in i + 1..preds.len() {
                    let d = (preds[i].0 - preds[j].0).abs()
                        / (preds[i].1 + preds[j].1 + 2.0 * meas * meas).sqrt().max(1e-300);
                    separation = separation.min(d);
                }
            }
            if best.as_ref().is_none_or(|b| separation > b.2) {
                let p = between
                    .iter()
                    .zip(&preds)
                    .map(|(&m, &(v, var))| {
                        (plan.models[m].name.clone(), (o.show(v), o.show(var.sqrt())))
                    })
                    .collect();
                best = Some((ci, o, separation, p));
            }
        }
    }
    match best {
        Some((ci, o, sep, predictions)) => {
            let c = &plan.conditions[ci];
            let reason = if sep >= 2.0 {
                format!(
                    "their predictions differ by at least {sep:.1} combined uncertainties there \
                     (the largest separation among {candidates} candidate measurements)"
                )
            } else {
                format!(
                    "the best candidate separates them by only {sep:.1} combined uncertainties: \
                     more repeats, or a condition outside the candidates, are needed"
                )
            };
            NextMeasurement {
                condition: Some(c.name.clone()),
                changes: c.changes.iter().map(|x| x.describe()).collect(),
                observable: Some(o),
                separation: Some(sep),
                between: names,
                predictions,
                reason,
            }
        }
        None => NextMeasurement {
            condition: None,
            changes: Vec::new(),
            observable: None,
            separation: None,
            between: names,
            predictions: BTreeMap::new(),
            reason: "no candidate measurement: every observable of every planned condition is \
                     already measured; add candidate conditions to the configuration"
                .into(),
        },
    }
}
