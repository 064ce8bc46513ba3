//! Fitting models to observations, scoring them on held-out conditions, and ranking them.
//!
//! A *model* predicts each (condition, observable) from a few coded parameters: the calibrated
//! parameters that are refitted and the effect's own (coded −1 = effect off, +1 = strongest).
//! It is fitted by weighted least squares: it minimises
//!
//! ```text
//! Q(x) = Σ (yᵢ − μᵢ(x))² / (σᵢ² + vᵢ)  +  λ Σ (xⱼ − x₀ⱼ)²
//! ```
//!
//! with weights fixed at the model's origin (vᵢ the surrogate's variance there: weights that
//! followed x would let a fit that cannot reach the data drift to where the surrogate is least
//! certain, since a wide prediction makes every residual small) over the coded box [−1, 1]ᵖ
//! (the designed range: surrogates are not extrapolated), where yᵢ is an observed mean with
//! uncertainty σᵢ and μᵢ the surrogate's prediction, and the small ridge term (λ = 0.01, x₀ the calibrated optimum with the effect off) only picks
//! the solution nearest the calibration when the data leave the fit undetermined (it costs at
//! most 0.04 per parameter across the whole box). The minimum is found by a grid over the box
//! followed by dem-stats' bounded Nelder–Mead.
//!
//! # Held-out score
//! Each observed condition in turn is left out, the model is fitted to the others, and the left-out
//! condition's observables are predicted: z = (y − μ)/√(σ² + v). The score is the held-out
//! deviance with a parameter penalty,
//!
//! ```text
//! S = Σ [ z² + ln(1 + v/σ²) ](held out)  +  k ln n
//! ```
//!
//! with k the parameters the model fits (a switch counts as one) and n the number of held-out
//! values: the Bayesian information criterion's penalty on a cross-validated deviance. Cross-
//! validation already punishes a fit that chases noise; the BIC term adds the parsimony that
//! makes the choice consistent (with more data the true model wins with probability → 1, where
//! AIC's 2k keeps a fixed chance of over-fitting), so an effect must buy its parameter with
//! ln n of held-out χ². A difference of less than 2 in S counts as no evidence either way (Kass &
//! Raftery's "not worth more than a bare mention", JASA 1995): such models are reported as not
//! separated.
//!
//! # Is there a model-form gap at all?
//! Two tests, either of which establishes one:
//! - *In sample*: the null model (calibrated parameters only) fitted to every condition leaves a
//!   χ² on n − p degrees of freedom (at least one); a p value below [`ALPHA`] = 0.05 is a
//!   significant model-form gap ([`model_form_test`] gives the χ² distribution's p value).
//! - *Held out*: the best effect's score is more than a threshold below the null model's, with
//!   its parameters determined. The threshold is the larger of [`DECISIVE`] (Kass & Raftery's
//!   "very strong" evidence on the BIC scale) and what noise alone gives: the (1 − α) quantile,
//!   α = [`HELD_OUT_ALPHA`], of the margin over [`NULL_REPLICATES`] data sets drawn under the
//!   null model, every model refitted and rescored on each. The bound alone let one 2.5σ value
//!   name an effect in a null case: with six effects to choose from, the best of six margins is
//!   often large under the null, and the replicates count that look-elsewhere effect.
//!
//! The diagnosis calibrates both tests by the simulation bootstrap ([`crate::bootstrap`]), which
//! redraws the surrogates' piles as well as the observations: the χ² distribution assumes
//! independent values where one pile moves several observables together, and the parametric
//! bootstrap here ([`null_margin_threshold`], the fallback where no pile scatter can be
//! resampled) takes every surrogate as exact. With it, an effect was named in 6 of 30 fresh
//! null cases of the self-test (VALIDATION D2); with the simulation bootstrap in none of them.
//! Together the two tests' false-alarm rate is at most α + [`HELD_OUT_ALPHA`] = 0.06.
//!
//! Without either, no effect is named, whatever the scores say.

use dem_stats::{NelderMeadOptions, optimize::NelderMeadWorkspace, optimize::nelder_mead};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::synthetic::normal;
use dem_calibrate::observations::Observable;

/// Ridge weight pulling undetermined parameters to the calibrated optimum (see the module docs).
pub const RIDGE: f64 = 0.01;

/// A difference of held-out score below this is no evidence between two models.
pub const SEPARATION: f64 = 2.0;

/// The significance level of the model-form test.
pub const ALPHA: f64 = 0.05;

/// A held-out score this far below the null model's is a model-form gap by itself (Kass &
/// Raftery, JASA 1995: a BIC difference over 10 is "very strong" evidence).
pub const DECISIVE: f64 = 10.0;

/// The held-out route's false-alarm rate under the null model (see the module docs).
pub const HELD_OUT_ALPHA: f64 = 0.01;

/// Parametric-bootstrap data sets behind [`null_margin_threshold`]: the 0.99 quantile of 200
/// lies between the second and third largest margins.
pub const NULL_REPLICATES: usize = 200;

/// One observed value to fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Target {
    /// Index of its condition.
    pub condition: usize,
    /// What was observed.
    pub observable: Observable,
    /// The observed mean (SI).
    pub value: f64,
    /// Its standard uncertainty (SI): repeat scatter over √n and the instrument's.
    pub sigma: f64,
}

/// Predictions of a model.
pub trait Model {
    /// Number of coded parameters.
    fn parameters(&self) -> usize;
    /// Parameters counted by the score's penalty.
    fn penalty(&self) -> usize;
    /// Mean and variance at a condition, `None` where the model has no surrogate for it.
    fn predict(&self, condition: usize, observable: Observable, x: &[f64]) -> Option<(f64, f64)>;
    /// The mean alone (what the fit's objective needs); override where it is cheaper.
    fn predict_mean(&self, condition: usize, observable: Observable, x: &[f64]) -> Option<f64> {
        self.predict(condition, observable, x).map(|p| p.0)
    }
    /// The prior centre: calibrated optimum, effects off.
    fn origin(&self) -> Vec<f64>;
}

/// One residual of a fitted or held-out prediction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Residual {
    /// Condition index.
    pub condition: usize,
    /// Observable.
    pub observable: Observable,
    /// Observed (SI).
    pub observed: f64,
    /// Predicted (SI).
    pub predicted: f64,
    /// Observation uncertainty (SI).
    pub sigma_observed: f64,
    /// Combined uncertainty: observation and surrogate (SI).
    pub sigma_total: f64,
}

impl Residual {
    /// Observed minus predicted.
    pub fn gap(&self) -> f64 {
        self.observed - self.predicted
    }
    /// The residual in combined uncertainties.
    pub fn z(&self) -> f64 {
        self.gap() / self.sigma_total
    }
    /// The residual in observation uncertainties (the gap's fixed scale).
    pub fn z_observed(&self) -> f64 {
        self.gap() / self.sigma_observed
    }
}

/// A fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// The coded parameters.
    pub x: Vec<f64>,
    /// χ² of the data (without the ridge term).
    pub chi2: f64,
    /// The residuals at the fit.
    pub residuals: Vec<Residual>,
    /// Standard error of each coded parameter (see [`standard_errors`]); `None` where the
    /// information matrix cannot be inverted.
    pub std_errors: Vec<Option<f64>>,
}

/// A coded standard error below this is a parameter the data determine: two standard errors
/// are within half the designed range, so the data, not the box or the ridge, place it.
pub const DETERMINED_SE: f64 = 0.5;

/// Residuals of `model` at `x` on `targets` (targets without a prediction are skipped).
pub fn residuals(model: &dyn Model, x: &[f64], targets: &[Target]) -> Vec<Residual> {
    targets
        .iter()
        .filter_map(|t| {
            let (mean, var) = model.predict(t.condition, t.observable, x)?;
            Some(Residual {
                condition: t.condition,
                observable: t.observable,
                observed: t.value,
                predicted: mean,
                sigma_observed: t.sigma,
                sigma_total: (t.sigma * t.sigma + var.max(0.0)).sqrt(),
            })
        })
        .collect()
}

/// The weighted sum of squares with weights fixed per target: 1/(σ² + v₀), v₀ the surrogate's
/// variance at the model's origin.
fn objective(
    model: &dyn Model,
    x: &[f64],
    targets: &[Target],
    weights: &[f64],
    origin: &[f64],
) -> f64 {
    let mut sum = 0.0;
    for (t, w) in targets.iter().zip(weights) {
        if let Some(mean) = model.predict_mean(t.condition, t.observable, x) {
            sum += (t.value - mean).powi(2) * w;
        }
    }
    sum + RIDGE * x.iter().zip(origin).map(|(a, b)| (a - b).powi(2)).sum::<f64>()
}

/// Fits a model to targets inside an optional box (coded; default [−1, 1]ᵖ).
pub fn fit(model: &dyn Model, targets: &[Target], bounds: Option<(&[f64], &[f64])>) -> Fit {
    let p = model.parameters();
    let origin = model.origin();
    let (lower, upper) = match bounds {
        Some((lo, hi)) => (lo.to_vec(), hi.to_vec()),
        None => (vec![-1.0; p], vec![1.0; p]),
    };
    let weights: Vec<f64> = targets
        .iter()
        .map(|t| {
            let v = model.predict(t.condition, t.observable, &origin).map_or(0.0, |p| p.1.max(0.0));
            1.0 / (t.sigma * t.sigma + v)
        })
        .collect();
    if p == 0 {
        let r = residuals(model, &[], targets);
        return Fit { x: Vec::new(), chi2: chi2_of(&r), residuals: r, std_errors: Vec::new() };
    }
    // Grid start: 41, 21², 11³ … points.
    let per_axis = match p {
        1 => 41,
        2 => 21,
        3 => 11,
        _ => 5,
    };
    let mut best = origin
        .iter()
        .zip(lower.iter().zip(&upper))
        .map(|(o, (l, h))| o.clamp(*l, *h))
        .collect::<Vec<_>>();
    let mut best_value = objective(model, &best, targets, &weights, &origin);
    let mut index = vec![0usize; p];
    let mut point = vec![0.0; p];
    'grid: loop {
        for j in 0..p {
            point[j] = lower[j] + (upper[j] - lower[j]) * index[j] as f64 / (per_axis - 1) as f64;
        }
        let v = objective(model, &point, targets, &weights, &origin);
        if v < best_value {
            best_value = v;
            best.copy_from_slice(&point);
        }
        for slot in index.iter_mut() {
            *slot += 1;
            if *slot < per_axis {
                continue 'grid;
            }
            *slot = 0;
        }
        break;
    }
    let mut ws = NelderMeadWorkspace::default();
    let options = NelderMeadOptions { initial_step: 0.05, ..NelderMeadOptions::default() };
    let (value, _) = nelder_mead(
        |x| objective(model, x, targets, &weights, &origin),
        &best,
        &lower,
        &upper,
        &options,
        &mut ws,
    );
    let x = if value <= best_value { ws.best().to_vec() } else { best };
    let r = residuals(model, &x, targets);
    let std_errors = standard_errors(model, &x, targets, &weights);
    Fit { x, chi2: chi2_of(&r), residuals: r, std_errors }
}

/// Standard errors of the coded parameters at the fit `x`: the square roots of the diagonal of
///
/// ```text
/// C = s² (JᵀWJ + λI)⁻¹,   s² = max(1, Σ wᵢ rᵢ² / (n − p))  (n > p; else s² = 1)
/// ```
///
/// with J the Jacobian of the predictions (central differences, step 1e-4 coded: the
/// surrogates are polynomials), W the fit's fixed weights and λ = [`RIDGE`], which is the
/// objective's own curvature: the ridge acts as a prior of sd 1/√λ = 10 coded units, so a
/// parameter the data do not constrain gets a standard error near 10, not a singular matrix.
/// s² (the Birge ratio) widens the errors when the model does not fit its data to within their
/// uncertainties, as a misfit means the uncertainties understate the scatter about the model.
/// A parameter at the box's edge keeps its local curvature's error (the bound is not part of
/// it).
pub fn standard_errors(
    model: &dyn Model,
    x: &[f64],
    targets: &[Target],
    weights: &[f64],
) -> Vec<Option<f64>> {
    let p = x.len();
    let h = 1e-4;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut chi2 = 0.0;
    for (t, &w) in targets.iter().zip(weights) {
        let Some(mean) = model.predict_mean(t.condition, t.observable, x) else { continue };
        chi2 += w * (t.value - mean).powi(2);
        let mut row = Vec::with_capacity(p);
        for j in 0..p {
            let (mut up, mut down) = (x.to_vec(), x.to_vec());
            up[j] += h;
            down[j] -= h;
            let d = match (
                model.predict_mean(t.condition, t.observable, &up),
                model.predict_mean(t.condition, t.observable, &down),
            ) {
                (Some(a), Some(b)) => (a - b) / (2.0 * h),
                _ => 0.0,
            };
            row.push(d * w.sqrt());
        }
        rows.push(row);
    }
    let n = rows.len();
    let jacobian = nalgebra::DMatrix::from_fn(n, p, |i, j| rows[i][j]);
    let information =
        jacobian.transpose() * &jacobian + nalgebra::DMatrix::<f64>::identity(p, p) * RIDGE;
    let birge = if n > p { (chi2 / (n - p) as f64).max(1.0) } else { 1.0 };
    match information.try_inverse() {
        Some(c) => {
            (0..p).map(|j| Some((birge * c[(j, j)]).sqrt()).filter(|v| v.is_finite())).collect()
        }
        None => vec![None; p],
    }
}

/// χ² of residuals in combined uncertainties.
pub fn chi2_of(residuals: &[Residual]) -> f64 {
    residuals.iter().map(|r| r.z().powi(2)).sum()
}

/// The Gaussian deviance of residuals: Σ z² + ln(σ²_total/σ²_observed), i.e. −2 ln of the
/// predictive density up to a constant that is the same for every model. The log term is what
/// keeps a vague prediction (a noisy surrogate) from looking good by its width alone.
pub fn deviance_of(residuals: &[Residual]) -> f64 {
    residuals.iter().map(|r| r.z().powi(2) + 2.0 * (r.sigma_total / r.sigma_observed).ln()).sum()
}

/// The gap: root mean square of the residuals in observation uncertainties (`None` if empty).
pub fn gap_of(residuals: &[Residual]) -> Option<f64> {
    (!residuals.is_empty()).then(|| {
        (residuals.iter().map(|r| r.z_observed().powi(2)).sum::<f64>() / residuals.len() as f64)
            .sqrt()
    })
}

/// Leave-one-condition-out: each condition of `targets` predicted by a fit to the others.
/// `None` when there are fewer than two conditions.
pub fn held_out(model: &dyn Model, targets: &[Target]) -> Option<Vec<Residual>> {
    let mut conditions: Vec<usize> = targets.iter().map(|t| t.condition).collect();
    conditions.sort_unstable();
    conditions.dedup();
    if conditions.len() < 2 {
        return None;
    }
    let mut out = Vec::new();
    for &c in &conditions {
        let train: Vec<Target> = targets.iter().filter(|t| t.condition != c).cloned().collect();
        let test: Vec<Target> = targets.iter().filter(|t| t.condition == c).cloned().collect();
        let f = fit(model, &train, None);
        out.extend(residuals(model, &f.x, &test));
    }
    Some(out)
}

/// Upper-tail probability of χ² on `dof` degrees of freedom.
pub fn chi2_p_value(chi2: f64, dof: usize) -> f64 {
    match ChiSquared::new(dof.max(1) as f64) {
        Ok(d) => 1.0 - d.cdf(chi2.max(0.0)),
        Err(_) => f64::NAN,
    }
}

/// A model's assessment.
#[derive(Clone, Debug, Serialize)]
pub struct Assessment {
    /// The fit to every condition.
    pub fit: Fit,
    /// Held-out residuals (`None` with a single condition).
    pub held_out: Option<Vec<Residual>>,
    /// The held-out score S (`None` without held-out residuals).
    pub score: Option<f64>,
    /// Parameters counted by the penalty.
    pub penalty_parameters: usize,
    /// Whether the data determine the model's parameters: more fitted values than parameters.
    pub determined: bool,
}

/// Fits and scores a model.
pub fn assess(model: &dyn Model, targets: &[Target]) -> Assessment {
    let fit = fit(model, targets, None);
    let held_out = held_out(model, targets);
    let score = held_out
        .as_ref()
        .filter(|r| !r.is_empty())
        .map(|r| deviance_of(r) + model.penalty() as f64 * (r.len() as f64).ln());
    Assessment {
        determined: fit.residuals.len() > model.parameters(),
        fit,
        held_out,
        score,
        penalty_parameters: model.penalty(),
    }
}

/// The model-form test on the null model's fit: (χ², degrees of freedom, p value).
pub fn model_form_test(null: &Assessment, parameters: usize) -> (f64, usize, f64) {
    let n = null.fit.residuals.len();
    let dof = n.saturating_sub(parameters).max(1);
    (null.fit.chi2, dof, chi2_p_value(null.fit.chi2, dof))
}

/// The null score less the best effect's (index 0 is the null model), when both are scored.
pub fn margin_of(assessments: &[Assessment]) -> Option<f64> {
    let null = assessments.first()?.score?;
    let best = assessments[1..].iter().filter_map(|a| a.score).min_by(f64::total_cmp)?;
    Some(null - best).filter(|m| m.is_finite())
}

/// [`NULL_REPLICATES`] draws of `draw`, replicate `b` with its own generator seeded from `seed`
/// and `b`: deterministic on any number of threads.
pub fn null_replicates<T: Send>(seed: u64, draw: impl Fn(&mut Pcg64) -> T + Sync) -> Vec<T> {
    (0..NULL_REPLICATES as u64)
        .into_par_iter()
        .map(|b| draw(&mut Pcg64::seed_from_u64(seed.wrapping_add(b.wrapping_mul(0x9E37_79B9)))))
        .collect()
}

/// The (1 − [`HELD_OUT_ALPHA`]) quantile of the margins noise gave, linear between order
/// statistics; `None` when fewer than half of the [`NULL_REPLICATES`] gave one.
pub fn noise_quantile(mut margins: Vec<f64>) -> Option<f64> {
    if margins.len() * 2 < NULL_REPLICATES {
        return None;
    }
    margins.sort_by(f64::total_cmp);
    let position = (1.0 - HELD_OUT_ALPHA) * (margins.len() - 1) as f64;
    let (k, t) = (position.floor() as usize, position.fract());
    let upper = margins[(k + 1).min(margins.len() - 1)];
    Some(margins[k] * (1.0 - t) + upper * t)
}

/// The held-out margin that noise alone exceeds with probability [`HELD_OUT_ALPHA`] if the null
/// model (`models[0]`, fitted at `null_x`) and every surrogate were exact: [`NULL_REPLICATES`]
/// data sets, each target replaced by the null prediction plus Gaussian noise of variance σ² + v,
/// every model assessed on each; the (1 − α) quantile of their margins ([`noise_quantile`]).
/// `None` when the null model cannot predict every target or fewer than half the replicates
/// give a margin. The diagnosis uses it only where the simulation bootstrap, which also redraws
/// the surrogates, has no pile scatter to draw from (see [`crate::bootstrap`]).
pub fn null_margin_threshold(
    models: &[&(dyn Model + Sync)],
    null_x: &[f64],
    targets: &[Target],
    seed: u64,
) -> Option<f64> {
    let null = models.first()?;
    let mean_sd: Vec<(f64, f64)> = targets
        .iter()
        .map(|t| {
            let (mean, v) = null.predict(t.condition, t.observable, null_x)?;
            Some((mean, (t.sigma * t.sigma + v.max(0.0)).sqrt()))
        })
        .collect::<Option<_>>()?;
    let margins = null_replicates(seed, |rng| {
        let replicate: Vec<Target> = targets
            .iter()
            .zip(&mean_sd)
            .map(|(t, &(mean, sd))| Target { value: mean + sd * normal(rng), ..t.clone() })
            .collect();
        let assessed: Vec<Assessment> = models.iter().map(|m| assess(*m, &replicate)).collect();
        margin_of(&assessed)
    });
    noise_quantile(margins.into_iter().flatten().collect())
}

/// The outcome of ranking.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ranking {
    /// Model indices (into the list given, 0 = null) ordered by score, best first; models
    /// without a score are left out.
    pub order: Vec<usize>,
    /// Whether the null model leaves a significant model-form gap (by either test).
    pub significant_gap: bool,
    /// Whether only the held-out test found it (the in-sample χ² did not).
    pub gap_held_out_only: bool,
    /// The null model's score less the best effect's, when both are scored.
    pub held_out_margin: Option<f64>,
    /// The margin noise alone exceeds 1 % of the time ([`null_margin_threshold`]), where it was
    /// drawn (only when the held-out route alone would establish the gap).
    pub noise_margin: Option<f64>,
    /// The named model: `None` for the null (no significant gap, or no effect beats the null).
    pub named: Option<usize>,
    /// Models whose score is within [`SEPARATION`] of the best (the best included); every scored
    /// model when the best is [`undetermined`](Self::undetermined).
    pub not_separated: Vec<usize>,
    /// The best-scored model when the data do not determine its parameters (no more fitted
    /// values than parameters): its score says nothing, so it is not named and the data cannot
    /// separate the models.
    pub undetermined: Option<usize>,
}

/// Ranks assessments (index 0 is the null model). The in-sample route needs the null fit's
/// model-form p value (`in_sample_p`: from [`model_form_test`] or a bootstrap) below [`ALPHA`];
/// the held-out route a margin over `held_out_threshold` (at least [`DECISIVE`];
/// [`null_margin_threshold`] or the simulation bootstrap gives the noise's).
pub fn rank(assessments: &[Assessment], in_sample_p: f64, held_out_threshold: f64) -> Ranking {
    let held_out_threshold = held_out_threshold.max(DECISIVE);
    let in_sample = in_sample_p < ALPHA;
    let mut order: Vec<usize> =
        (0..assessments.len()).filter(|&i| assessments[i].score.is_some()).collect();
    order.sort_by(|&a, &b| {
        let (sa, sb) = (
            assessments[a].score.unwrap_or(f64::INFINITY),
            assessments[b].score.unwrap_or(f64::INFINITY),
        );
        sa.total_cmp(&sb)
    });
    let best = order.first().copied();
    let best_score = best.and_then(|b| assessments[b].score).unwrap_or(f64::INFINITY);
    let undetermined = best.filter(|&b| !assessments[b].determined);
    let not_separated: Vec<usize> = if undetermined.is_some() {
        order.clone()
    } else {
        order
            .iter()
            .copied()
            .filter(|&i| assessments[i].score.is_some_and(|s| s - best_score < SEPARATION))
            .collect()
    };
    let held_out_margin = margin_of(assessments);
    let held_out = best.is_some_and(|b| b != 0)
        && undetermined.is_none()
        && held_out_margin.is_some_and(|m| m > held_out_threshold);
    let significant_gap = in_sample || held_out;
    let named = match best {
        Some(b) if b != 0 && significant_gap && undetermined.is_none() => Some(b),
        _ => None,
    };
    Ranking {
        order,
        significant_gap,
        gap_held_out_only: significant_gap && !in_sample,
        held_out_margin,
        noise_margin: None,
        named,
        not_separated,
        undetermined,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Analytic surfaces: three conditions, two observables; the null model has one calibrated
    /// parameter θ; effect k adds φ with a signature `sig[k][condition][observable]`.
    struct Analytic {
        effect: Option<usize>,
    }

    const SIG: [[[f64; 2]; 3]; 2] =
        [[[1.0, 0.2], [0.1, 1.0], [0.5, -0.5]], [[-0.3, 0.8], [1.0, 0.1], [0.2, 0.9]]];

    fn base(c: usize, o: usize, theta: f64) -> f64 {
        let slope = [[1.0, 0.5], [0.8, 0.6], [1.2, 0.4]][c][o];
        10.0 + c as f64 + o as f64 + slope * theta
    }

    fn obs(o: Observable) -> usize {
        usize::from(o != Observable::Angle)
    }

    impl Model for Analytic {
        fn parameters(&self) -> usize {
            1 + usize::from(self.effect.is_some())
        }
        fn penalty(&self) -> usize {
            self.parameters()
        }
        fn predict(&self, c: usize, o: Observable, x: &[f64]) -> Option<(f64, f64)> {
            let mut y = base(c, obs(o), x[0]);
            if let Some(k) = self.effect {
                y += SIG[k][c][obs(o)] * 0.5 * (x[1] + 1.0) * 4.0;
            }
            Some((y, 0.01))
        }
        fn origin(&self) -> Vec<f64> {
            let mut o = vec![0.0];
            if self.effect.is_some() {
                o.push(-1.0);
            }
            o
        }
    }

    fn targets(truth: Option<usize>, seed: u64) -> Vec<Target> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let model = Analytic { effect: truth };
        let x = if truth.is_some() { vec![0.3, 0.4] } else { vec![0.3] };
        let mut out = Vec::new();
        for c in 0..3 {
            for o in [Observable::Angle, Observable::Height] {
                let (y, _) = model.predict(c, o, &x).unwrap_or((0.0, 0.0));
                let noise = 0.1 * normal(&mut rng);
                out.push(Target { condition: c, observable: o, value: y + noise, sigma: 0.1 });
            }
        }
        out
    }

    /// The analytic null model is linear in θ, so its standard error has a closed form:
    /// s²/(Σ slope²·w + λ) with w = 1/(σ² + v) = 1/(0.01 + 0.01); and over fresh noise the
    /// truth θ = 0.3 lies within two standard errors of the fit in about 95 % of data sets
    /// (more, as the weights count the surrogate's variance that this noise does not have):
    /// 300 sets, at least 90 % (the binomial sd of a 95 % share over 300 is 1.3 %).
    #[test]
    fn standard_errors_match_the_linear_closed_form_and_cover_the_truth() {
        let model = Analytic { effect: None };
        let t = targets(None, 3);
        let f = fit(&model, &t, None);
        let w = 1.0 / (0.1f64.powi(2) + 0.01);
        let slopes: f64 = (0..3)
            .flat_map(|c| (0..2).map(move |o| base(c, o, 1.0) - base(c, o, 0.0)))
            .map(|s| s * s)
            .sum();
        let chi2: f64 = t
            .iter()
            .map(|x| {
                w * (x.value - model.predict_mean(x.condition, x.observable, &f.x).unwrap()).powi(2)
            })
            .sum();
        let birge = (chi2 / 5.0).max(1.0);
        let expected = (birge / (slopes * w + RIDGE)).sqrt();
        let se = f.std_errors[0].expect("a determined parameter");
        assert!((se - expected).abs() < 1e-6 * expected, "{se} against {expected}");
        let covered = (0..300u64)
            .filter(|&seed| {
                let f = fit(&model, &targets(None, 1000 + seed), None);
                (f.x[0] - 0.3).abs() <= 2.0 * f.std_errors[0].unwrap()
            })
            .count();
        assert!(covered >= 270, "{covered} of 300");
        // A parameter the data cannot see gets the ridge's prior sd, 1/√λ = 10 (widened by
        // the misfit's Birge ratio), never a determined one.
        struct Blind;
        impl Model for Blind {
            fn parameters(&self) -> usize {
                1
            }
            fn penalty(&self) -> usize {
                1
            }
            fn predict(&self, _: usize, _: Observable, _: &[f64]) -> Option<(f64, f64)> {
                Some((1.0, 0.0))
            }
            fn origin(&self) -> Vec<f64> {
                vec![0.0]
            }
        }
        let blind = fit(&Blind, &t, None).std_errors[0].unwrap();
        assert!(blind >= 10.0 - 1e-9, "{blind}");
    }

    /// The χ² test's p value of the analytic null model (one parameter).
    fn chi2_p(a: &[Assessment]) -> f64 {
        model_form_test(&a[0], 1).2
    }

    const MODELS: [Analytic; 3] =
        [Analytic { effect: None }, Analytic { effect: Some(0) }, Analytic { effect: Some(1) }];

    /// Assesses and ranks the three analytic models, the held-out route's threshold from the
    /// bootstrap.
    fn assess_all(t: &[Target]) -> (Vec<Assessment>, Ranking) {
        let a: Vec<Assessment> = MODELS.iter().map(|m| assess(m, t)).collect();
        let refs: Vec<&(dyn Model + Sync)> = MODELS.iter().map(|m| m as _).collect();
        let threshold = null_margin_threshold(&refs, &a[0].fit.x, t, 5).unwrap_or(DECISIVE);
        let r = rank(&a, chi2_p(&a), threshold);
        (a, r)
    }

    #[test]
    fn the_null_margin_threshold_is_what_noise_exceeds_once_in_a_hundred() {
        let refs: Vec<&(dyn Model + Sync)> = MODELS.iter().map(|m| m as _).collect();
        let t = targets(None, 20);
        let a: Vec<Assessment> = MODELS.iter().map(|m| assess(m, &t)).collect();
        let threshold = null_margin_threshold(&refs, &a[0].fit.x, &t, 9).unwrap();
        // The same seed gives the same threshold (parallel replicates, ordered collection).
        assert_eq!(null_margin_threshold(&refs, &a[0].fit.x, &t, 9), Some(threshold));
        // On 100 fresh null data sets the margin exceeds it about once (α = 0.01): 5 or more
        // has a binomial probability of 0.3 % (the threshold itself is a bootstrap estimate,
        // hence the slack).
        let margins: Vec<f64> = (100..200)
            .filter_map(|seed| {
                let fresh = targets(None, seed);
                let b: Vec<Assessment> = MODELS.iter().map(|m| assess(m, &fresh)).collect();
                margin_of(&b)
            })
            .collect();
        let exceed = margins.iter().filter(|&&m| m > threshold).count();
        assert!(exceed < 5, "{exceed} of 100 null margins above {threshold}");
        // And it is not vacuous: some null margins come within a factor of two of it.
        let below_half = margins.iter().filter(|&&m| m > 0.5 * threshold).count();
        assert!(below_half > 0, "every null margin is far below {threshold}");
    }

    #[test]
    fn the_true_effect_is_named_and_its_held_out_gap_shrinks() {
        for (truth, seed) in [(0, 1), (1, 2), (0, 3), (1, 4)] {
            let t = targets(Some(truth), seed);
            let (a, r) = assess_all(&t);
            assert!(r.significant_gap, "truth {truth}: {r:?}");
            assert_eq!(r.named, Some(truth + 1), "truth {truth}: {r:?}");
            let before = gap_of(a[0].held_out.as_deref().unwrap_or(&[])).unwrap_or(0.0);
            let after = gap_of(a[truth + 1].held_out.as_deref().unwrap_or(&[])).unwrap_or(0.0);
            assert!(after < 0.4 * before, "truth {truth}: {before} → {after}");
            // The fit recovers the effect's strength (coded 0.4) within a few noise widths.
            assert!((a[truth + 1].fit.x[1] - 0.4).abs() < 0.1, "{:?}", a[truth + 1].fit.x);
        }
    }

    #[test]
    fn without_an_effect_no_gap_is_reported() {
        for seed in 10..14 {
            let t = targets(None, seed);
            let (_, r) = assess_all(&t);
            assert_eq!(r.named, None, "seed {seed}: {r:?}");
        }
    }

    /// A hand-made assessment: χ² and score, with `n` fitted values for `p` parameters.
    fn made(chi2: f64, score: f64, n: usize, p: usize) -> Assessment {
        let residual = Residual {
            condition: 0,
            observable: Observable::Angle,
            observed: 1.0,
            predicted: 0.0,
            sigma_observed: 1.0,
            sigma_total: 1.0,
        };
        Assessment {
            fit: Fit {
                x: vec![0.0; p],
                chi2,
                residuals: vec![residual; n],
                std_errors: vec![None; p],
            },
            held_out: Some(Vec::new()),
            score: Some(score),
            penalty_parameters: p,
            determined: n > p,
        }
    }

    #[test]
    fn a_decisive_held_out_score_is_a_gap_without_the_chi2_test() {
        // χ² 10 on 5 degrees of freedom (p ≈ 0.08): no gap in sample.
        let a = [made(10.0, 40.0, 6, 1), made(5.0, 40.0 - DECISIVE - 0.5, 6, 2)];
        let r = rank(&a, chi2_p(&a), DECISIVE);
        assert!(r.significant_gap && r.gap_held_out_only, "{r:?}");
        assert_eq!(r.named, Some(1), "{r:?}");
        // Strong but not decisive: nothing is named.
        let a = [made(10.0, 40.0, 6, 1), made(5.0, 40.0 - DECISIVE + 0.5, 6, 2)];
        let r = rank(&a, chi2_p(&a), DECISIVE);
        assert!(!r.significant_gap && !r.gap_held_out_only, "{r:?}");
        assert_eq!(r.named, None, "{r:?}");
        // Decisive but undetermined: still nothing.
        let a = [made(10.0, 40.0, 2, 1), made(0.0, 5.0, 2, 2)];
        assert_eq!(rank(&a, chi2_p(&a), DECISIVE).named, None);
    }

    #[test]
    fn an_effect_the_data_cannot_determine_is_not_named() {
        // Two values, a significant gap; the effect (two parameters) scores far better than the
        // null (one), but two values cannot determine two parameters.
        let a = [made(30.0, 40.0, 2, 1), made(0.0, 5.0, 2, 2)];
        let r = rank(&a, chi2_p(&a), DECISIVE);
        assert!(r.significant_gap);
        assert_eq!(r.named, None, "{r:?}");
        assert_eq!(r.undetermined, Some(1), "{r:?}");
        assert_eq!(r.not_separated, vec![1, 0], "{r:?}");
        // With a third value the same scores name the effect.
        let a = [made(30.0, 40.0, 3, 1), made(0.0, 5.0, 3, 2)];
        let r = rank(&a, chi2_p(&a), DECISIVE);
        assert_eq!((r.named, r.undetermined), (Some(1), None), "{r:?}");
    }

    #[test]
    fn too_few_values_for_the_effects_name_none() {
        // Two conditions, one observable each: the null model's one parameter is determined,
        // an effect's two are not, whatever its held-out score.
        for (truth, seed) in [(0, 1), (1, 2), (0, 3)] {
            let t: Vec<Target> = targets(Some(truth), seed)
                .into_iter()
                .filter(|t| t.condition < 2 && t.observable == Observable::Angle)
                .collect();
            let (a, r) = assess_all(&t);
            assert!(a[0].determined && !a[1].determined && !a[2].determined);
            assert_eq!(r.named, None, "truth {truth}: {r:?}");
            if r.order.first().is_some_and(|&b| b != 0) {
                assert_eq!(r.undetermined, r.order.first().copied(), "{r:?}");
                assert_eq!(r.not_separated, r.order, "{r:?}");
            }
        }
    }

    #[test]
    fn one_condition_cannot_be_scored() {
        let t: Vec<Target> = targets(Some(0), 5).into_iter().filter(|t| t.condition == 0).collect();
        let (a, r) = assess_all(&t);
        assert!(a.iter().all(|x| x.score.is_none()));
        assert_eq!(r.named, None);
        assert!(r.order.is_empty());
    }
}
