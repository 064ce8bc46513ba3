//! The findings: what a diagnosis says in plain words, from the budget, the ranking, the
//! effects and the next measurement.

use crate::analysis::{Budget, EffectResult, NextMeasurement};
use crate::fit::{self, Target};
use crate::pipeline::{Plan, Setup};

/// What the diagnosis found, in plain words, one finding a line.
#[allow(clippy::too_many_arguments)]
pub(crate) fn findings(
    setup: &Setup,
    plan: &Plan,
    targets: &[Target],
    budget: &Budget,
    ranking: &fit::Ranking,
    closes: &[bool],
    effects: &[EffectResult],
    next: &NextMeasurement,
    conditions: usize,
) -> Vec<String> {
    let mut out = Vec::new();
    let observables: Vec<String> = {
        let mut v: Vec<&str> = targets.iter().map(|t| t.observable.name()).collect();
        v.sort_unstable();
        v.dedup();
        v.into_iter().map(str::to_owned).collect()
    };
    let refit = if setup.free.is_empty() {
        "nothing is refitted (no calibrated parameter has a design range)".to_owned()
    } else {
        format!(
            "the refit has {} calibrated parameter(s) ({})",
            setup.free.len(),
            setup.free_names().join(", ")
        )
    };
    out.push(format!(
        "The data: {} observed value(s) at {conditions} condition(s) ({}); {refit}, and each \
         effect adds one.",
        targets.len(),
        observables.join(", "),
    ));
    // With nothing to refit, the model-form residual is the gap itself.
    let after = if setup.free.is_empty() {
        "with nothing refitted".to_owned()
    } else {
        format!("after refitting {} over its design range", setup.free_names().join(", "))
    };
    for r in &budget.rows {
        if let (Some(sim), Some(gap)) = (r.simulated, r.gap) {
            out.push(format!(
                "At the calibrated optimum, {} at `{}`: observed {:.3} ± {:.3} {u}, simulated {:.3} ± {:.3} {u} (gap {:+.3} {u}); {after} the model-form residual is {:+.3} ± {:.3} {u}{}.",
                r.observable.name(),
                r.condition,
                r.observed,
                r.measurement,
                sim,
                r.stochastic.unwrap_or(0.0),
                gap,
                r.model_form.unwrap_or(f64::NAN),
                r.combined.unwrap_or(f64::NAN),
                if r.significant { ", significant" } else { ", within its uncertainty" },
                u = r.unit,
            ));
        }
    }
    let (chi2, dof, p_chi2) = budget.model_form_test;
    let test = match budget.model_form_bootstrap {
        Some((p, n)) => format!(
            "χ² = {chi2:.1} on {dof} degrees of freedom; p = {p:.3} by the simulation bootstrap \
             ({n} replicates, surrogates redrawn), {p_chi2:.3} by the χ² distribution"
        ),
        None => format!("χ² = {chi2:.1} on {dof} degrees of freedom, p = {p_chi2:.3}"),
    };
    let best_effect = ranking.order.iter().copied().find(|&i| i != 0);
    out.push(if ranking.gap_held_out_only {
        let margin = ranking.held_out_margin.unwrap_or(f64::NAN);
        format!(
            "The calibrated parameters alone fit the data within the combined uncertainty \
             ({test}), but on held-out conditions {} predicts {margin:.1} better in score (over \
             {:.0}: very strong evidence; {}): a model-form gap that the in-sample test, with its \
             wide surrogate uncertainties, cannot show.",
            best_effect.map_or("an effect", |b| plan.models[b].name.as_str()),
            fit::DECISIVE,
            match ranking.noise_margin {
                Some(q) =>
                    format!("data drawn under the null model exceed {q:.1} only 1 % of the time"),
                None => "the noise's margin could not be drawn".to_owned(),
            }
        )
    } else if ranking.significant_gap {
        format!(
            "The calibrated parameters alone cannot reproduce the data: a significant model-form \
             gap ({test})."
        )
    } else {
        let held_out = match (best_effect, ranking.held_out_margin, ranking.noise_margin) {
            (Some(b), Some(m), Some(q)) if m > fit::DECISIVE => format!(
                "; on held-out conditions {} predicts {m:.1} better in score, very strong \
                 evidence on the BIC scale but short of the {q:.1} that data drawn under the null \
                 model exceed 1 % of the time (six effects to choose from make a large best \
                 margin likely)",
                plan.models[b].name
            ),
            (Some(b), Some(m), _) if m > 0.0 => format!(
                "; on held-out conditions {} predicts {m:.1} better in score, short of the {:.0} \
                 of very strong evidence",
                plan.models[b].name,
                fit::DECISIVE
            ),
            _ => String::new(),
        };
        format!(
            "No significant model-form gap: the calibrated parameters alone reproduce the data \
             within the noise ({test}){held_out}."
        )
    });
    if conditions < 2 {
        let can: Vec<&str> = (1..plan.models.len())
            .filter(|&i| closes[i])
            .map(|i| plan.models[i].name.as_str())
            .collect();
        let cannot: Vec<&str> = (1..plan.models.len())
            .filter(|&i| !closes[i])
            .map(|i| plan.models[i].name.as_str())
            .collect();
        out.push(format!(
            "With one condition there is nothing to hold out, so no effect can be scored and the \
             data cannot separate the effects: any one-parameter effect can be tuned to one \
             value. What the data can say: effects that can reproduce the observation inside \
             their ranges: {}; effects that cannot, even at their strongest: {}.",
            if can.is_empty() { "none".to_owned() } else { can.join(", ") },
            if cannot.is_empty() { "none".to_owned() } else { cannot.join(", ") },
        ));
    } else if let Some(named) = ranking.named {
        out.push(format!(
            "The effect that explains the gap best on held-out conditions: {}.",
            plan.models[named].name
        ));
        if ranking.not_separated.len() > 1 {
            let others: Vec<&str> = ranking
                .not_separated
                .iter()
                .filter(|&&i| i != named)
                .map(|&i| plan.models[i].name.as_str())
                .collect();
            out.push(format!(
                "It is not separated from {} (held-out scores within 2): the data cannot tell \
                 them apart.",
                others.join(", ")
            ));
        }
        if let Some(e) = effects.iter().find(|e| e.name == plan.models[named].name) {
            out.push(format!(
                "With it the held-out gap goes from {:.2} to {:.2} observation uncertainties (RMS), \
                 the fitted gap from {:.2} to {:.2}; what remains is {}.",
                e.held_out_gap_before.unwrap_or(f64::NAN),
                e.held_out_gap_after.unwrap_or(f64::NAN),
                e.gap_before.unwrap_or(f64::NAN),
                e.gap_after.unwrap_or(f64::NAN),
                if e.remaining_within_noise { "within the noise" } else { "still beyond the noise" }
            ));
        }
    } else if let Some(best) = ranking.undetermined.filter(|_| ranking.significant_gap) {
        out.push(format!(
            "The data cannot separate the effects: the best held-out score is {}'s, but its {} \
             parameter(s) are fitted to only {} observed value(s), which cannot determine them, \
             so no effect is named. More observed values (other observables or conditions) are \
             needed.",
            plan.models[best].name,
            plan.models[best].factors(setup),
            targets.len()
        ));
    } else if ranking.significant_gap {
        let undetermined: Vec<&str> =
            effects.iter().filter(|e| !e.determined).map(|e| e.name.as_str()).collect();
        out.push(if undetermined.is_empty() {
            "No effect of the library improves the held-out residual by more than its penalty: \
             the gap is real but none of these effects explains it."
                .into()
        } else {
            format!(
                "No effect improves the held-out residual by more than its penalty, but the {} \
                 observed value(s) cannot determine the parameters of {}, so the data cannot \
                 separate them from the calibrated model alone nor rule them out. More observed \
                 values (other observables or conditions) are needed.",
                targets.len(),
                undetermined.join(", ")
            )
        });
    } else {
        out.push("No effect is named: there is no significant gap to explain.".into());
    }
    if let (Some(c), Some(o)) = (&next.condition, next.observable) {
        out.push(format!(
            "Measure next: {} at `{c}` ({}), to tell apart {}: {}.",
            o.name(),
            if next.changes.is_empty() {
                "the base condition".to_owned()
            } else {
                next.changes.join(", ")
            },
            next.between.join(", "),
            next.reason
        ));
    } else {
        out.push(format!("Next measurement: {}", next.reason));
    }
    out
}
