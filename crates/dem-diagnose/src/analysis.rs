//! The statistical half of a diagnosis: surrogates from the designed simulations, the gap
//! budget, where the gap lies, the effect ranking, how far the gap shrinks, and the next
//! measurement.
//!
//! # Uncertainties
//! - *Observation*: σ² = s²/n + u², with s the repeat standard deviation pooled over the
//!   conditions that have repeats, but at least the simulations' repeat scatter (a physical pile
//!   scatters at least as much as a simulated one; a condition with one repeat borrows the pooled
//!   value; with no repeats anywhere the simulations' scatter stands in), n the repeats, and u
//!   the instrument uncertainty the file declares.
//! - *Stochastic*: the repeat scatter of the simulations at the calibrated optimum (the
//!   `replicates`), pooled over conditions (pure error).
//! - *Surrogate*: each surrogate's prediction variance (see [`crate::surrogate`]), and at the
//!   optimum its difference from the replicates' mean. The runs enter the fit as they are,
//!   independent piles: the design points share their seeds, but a seed's deviation does not
//!   carry from one design point to another (over the full self-test's 513 pairs of design
//!   points the correlation of two points' seed deviations averages −0.01 to +0.05 for every
//!   observable but the mass, +0.22; VALIDATION D8; each report shows it), so the seeds are no
//!   common random numbers to correct for.
//! - *Image method*: the mean difference between the silhouette angle and the geometric angle
//!   over every simulated pile, reported beside the angle (photos and silhouettes are measured by
//!   the same code, so it is not added to the observation's uncertainty).
//!
//! # Budget
//! Per condition and observable at the calibrated optimum: the gap (observed − the replicates'
//! mean); the part a refit of the calibrated parameters inside the calibration box removes; the
//! part the box itself costs (refit over the whole design range instead); and the model-form
//! residual that is left, flagged where it exceeds twice its combined uncertainty.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::error::bail;
use crate::fit::{self, Assessment, Model, Residual, Target};
use crate::pipeline::{PileValues, Plan, Setup};
use crate::surrogate::Surrogate;
use dem_calibrate::observations::{Observable, Observations};

/// Every job's observables, read at its condition's profile bands: `responses[job]` (empty for
/// a job of no condition, such as a self-test's synthetic physical tests).
pub type Responses = Vec<BTreeMap<Observable, f64>>;

/// Surrogates of every model at every condition.
pub struct Surfaces {
    /// `fits[condition][model]`: one surrogate per observable.
    pub fits: Vec<Vec<BTreeMap<Observable, Surrogate>>>,
    /// Pooled repeat variance of the simulations per observable, with its degrees of freedom.
    pub pure_error: BTreeMap<Observable, (f64, usize)>,
    /// Mean and sd of the replicates per condition and observable.
    pub optimum: Vec<BTreeMap<Observable, (f64, f64, usize)>>,
    /// Image-method check: mean and sd of silhouette − geometric angle (rad), piles.
    pub image_check: Option<(f64, f64, usize)>,
    /// Mean sd between silhouette azimuths at the optimum (rad), per condition.
    pub azimuth_sd: Vec<Option<f64>>,
    /// Surrogates that could not be fitted.
    pub warnings: Vec<String>,
    /// Piles that reached the funnel outlet.
    pub blocked: usize,
    /// Piles that hit `max_time` unsettled.
    pub unsettled: usize,
    /// What the surrogates were fitted to (the simulation bootstrap refits them to redrawn
    /// responses, see [`crate::bootstrap`]).
    pub responses: Responses,
    /// Per observable: how far a seed's deviation carries between design points, and the
    /// pairs of points behind it (see [`seed_correlation`]; empty with fewer than three seeds).
    pub seed_correlation: BTreeMap<Observable, (f64, usize)>,
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var =
        if v.len() > 1 { v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, var.sqrt())
}

/// How far a seed's deviation carries from one design point to another: per observable, the
/// mean over pairs of design points (one model, one condition) of the correlation between their
/// deviations from their own mean over the design seeds, and the number of pairs. Independent
/// piles give about 0, a seed offset shared by every point (common random numbers) 1. Needs
/// three design seeds or more (with two, every deviation pair is ±1); a pair of points shared by
/// several models counts once.
fn seed_correlation(plan: &Plan, responses: &Responses) -> BTreeMap<Observable, (f64, usize)> {
    let mut sums: BTreeMap<Observable, (f64, usize)> = BTreeMap::new();
    for c in &plan.conditions {
        let mut seen = std::collections::BTreeSet::new();
        for (model, seeds) in c.run_seeds.iter().enumerate() {
            let Some(seeds) = seeds else { continue };
            // Each design point's jobs in design-seed order (runs of no design seed left out).
            let points: Vec<BTreeMap<usize, usize>> = c
                .points(model)
                .into_iter()
                .map(|jobs| {
                    jobs.into_iter().filter_map(|j| Some((seeds.design_seed(j)?, j))).collect()
                })
                .collect();
            let count = points.iter().map(BTreeMap::len).max().unwrap_or(0);
            if count < 3 {
                continue;
            }
            let complete: Vec<Vec<usize>> = points
                .into_iter()
                .filter(|s| s.len() == count)
                .map(|s| s.into_values().collect())
                .collect();
            // The pairs of points not yet counted under an earlier model.
            let mut pairs = Vec::new();
            for a in 0..complete.len() {
                for b in a + 1..complete.len() {
                    let (lo, hi) = if complete[a] <= complete[b] { (a, b) } else { (b, a) };
                    if seen.insert((complete[lo].clone(), complete[hi].clone())) {
                        pairs.push((a, b));
                    }
                }
            }
            for o in Observable::ALL {
                let deviations: Vec<Option<Vec<f64>>> = complete
                    .iter()
                    .map(|jobs| {
                        let v: Vec<f64> = jobs
                            .iter()
                            .map(|&j| responses[j].get(&o).copied())
                            .collect::<Option<_>>()?;
                        let mean = v.iter().sum::<f64>() / v.len() as f64;
                        let d: Vec<f64> = v.iter().map(|x| x - mean).collect();
                        (d.iter().any(|x| *x != 0.0)).then_some(d)
                    })
                    .collect();
                for &(a, b) in &pairs {
                    let (Some(da), Some(db)) = (&deviations[a], &deviations[b]) else {
                        continue;
                    };
                    let dot: f64 = da.iter().zip(db).map(|(x, y)| x * y).sum();
                    let norm = |d: &[f64]| d.iter().map(|x| x * x).sum::<f64>().sqrt();
                    let e = sums.entry(o).or_insert((0.0, 0));
                    e.0 += dot / (norm(da) * norm(db));
                    e.1 += 1;
                }
            }
        }
    }
    sums.into_iter().map(|(o, (sum, n))| (o, (sum / n as f64, n))).collect()
}

/// The observables of every job of the plan's conditions.
fn responses_of(plan: &Plan, values: &[PileValues]) -> Responses {
    let mut out = vec![BTreeMap::new(); values.len()];
    for c in &plan.conditions {
        let radii = c.profile_radii.as_deref();
        let jobs = c.replicates.iter().chain(c.runs.iter().flatten().map(|(_, j)| j));
        for &j in jobs {
            let Some(v) = values.get(j) else { continue };
            if out[j].is_empty() {
                out[j] = Observable::ALL
                    .into_iter()
                    .filter_map(|o| Some((o, v.value(o, radii)?)))
                    .collect();
            }
        }
    }
    out
}

impl Surfaces {
    /// Fits every surrogate of the plan from the piles' values (indexed like the jobs).
    pub fn fit(setup: &Setup, plan: &Plan, values: &[PileValues]) -> Self {
        let mut out = Self::from_responses(setup, plan, responses_of(plan, values));
        for c in &plan.conditions {
            let sds: Vec<f64> = c
                .replicates
                .iter()
                .filter(|&&j| values[j].azimuth_angles.len() > 1)
                .map(|&j| mean_sd(&values[j].azimuth_angles).1)
                .collect();
            out.azimuth_sd
                .push((!sds.is_empty()).then(|| sds.iter().sum::<f64>() / sds.len() as f64));
        }
        let mut warnings = Vec::new();
        for c in &plan.conditions {
            let mut jobs: Vec<usize> = c.runs.iter().flatten().map(|(_, j)| *j).collect();
            jobs.sort_unstable();
            jobs.dedup();
            let why: Vec<&str> =
                jobs.iter().filter_map(|&j| values[j].unmeasured.as_deref()).collect();
            if let Some(first) = why.first() {
                warnings.push(format!(
                    "condition `{}`: {} of {} simulated piles have no image angle and are left \
                     out of its angle surrogates (their other observables stand); the first: {first}",
                    c.name,
                    why.len(),
                    jobs.len()
                ));
            }
        }
        warnings.append(&mut out.warnings);
        out.warnings = warnings;
        let diffs: Vec<f64> =
            values.iter().filter_map(|v| Some(v.angle? - v.geometric_angle?)).collect();
        out.image_check = (diffs.len() >= 2).then(|| {
            let (m, s) = mean_sd(&diffs);
            (m, s, diffs.len())
        });
        out.blocked = values.iter().filter(|v| v.blocked).count();
        out.unsettled = values.iter().filter(|v| !v.settled).count();
        out.seed_correlation = seed_correlation(plan, &out.responses);
        out
    }

    /// Fits every surrogate of the plan to a table of responses (the pile-level fields, the
    /// image check, azimuth scatter and run health, stay empty: [`Surfaces::fit`] fills them).
    pub fn from_responses(setup: &Setup, plan: &Plan, responses: Responses) -> Self {
        let mut pure: BTreeMap<Observable, (f64, usize)> = BTreeMap::new();
        let mut optimum = Vec::new();
        for c in &plan.conditions {
            let mut here = BTreeMap::new();
            for o in Observable::ALL {
                let v: Vec<f64> =
                    c.replicates.iter().filter_map(|&j| responses[j].get(&o).copied()).collect();
                if v.len() < 2 {
                    continue;
                }
                let (m, sd) = mean_sd(&v);
                let e = pure.entry(o).or_insert((0.0, 0));
                e.0 += sd * sd * (v.len() - 1) as f64;
                e.1 += v.len() - 1;
                here.insert(o, (m, sd, v.len()));
            }
            optimum.push(here);
        }
        let pure_error: BTreeMap<Observable, (f64, usize)> =
            pure.into_iter().map(|(o, (ss, df))| (o, (ss / df.max(1) as f64, df))).collect();
        let mut warnings = Vec::new();
        let mut fits = Vec::new();
        for c in &plan.conditions {
            let mut per_model = Vec::new();
            for (mi, m) in plan.models.iter().enumerate() {
                let degrees = m.degrees(setup);
                let mut per_obs = BTreeMap::new();
                for o in Observable::ALL {
                    let noise = pure_error.get(&o).map_or(0.0, |p| p.0);
                    let mut points = Vec::new();
                    let mut y = Vec::new();
                    for (x, j) in &c.runs[mi] {
                        if let Some(v) = responses[*j].get(&o) {
                            points.push(x.clone());
                            y.push(*v);
                        }
                    }
                    if points.is_empty() {
                        // Not simulated here (a discharge time without a funnel): nothing to
                        // warn of unless it was observed, which the comparison reports.
                        continue;
                    }
                    match Surrogate::fit(&points, &y, &degrees, noise) {
                        Ok(s) => {
                            per_obs.insert(o, s);
                        }
                        Err(e) => warnings.push(format!(
                            "condition `{}`, model {}, {}: no surrogate ({})",
                            c.name,
                            m.name,
                            o.name(),
                            dem_calibrate::error::chain(&e)
                        )),
                    }
                }
                per_model.push(per_obs);
            }
            fits.push(per_model);
        }
        Self {
            fits,
            pure_error,
            optimum,
            image_check: None,
            azimuth_sd: Vec::new(),
            warnings,
            blocked: 0,
            unsettled: 0,
            responses,
            seed_correlation: BTreeMap::new(),
        }
    }

    /// The simulations' repeat sd of an observable.
    pub fn stochastic_sd(&self, o: Observable) -> Option<f64> {
        self.pure_error.get(&o).map(|p| p.0.sqrt())
    }
}

/// One model of the plan as the fit sees it.
pub struct Single<'a> {
    surfaces: &'a Surfaces,
    model: usize,
    parameters: usize,
    penalty: usize,
    origin: Vec<f64>,
}

impl<'a> Single<'a> {
    /// Model `model` of the plan.
    pub fn new(setup: &Setup, plan: &Plan, surfaces: &'a Surfaces, model: usize) -> Self {
        let m = &plan.models[model];
        Self {
            surfaces,
            model,
            parameters: m.factors(setup),
            penalty: m.penalty(setup),
            origin: m.origin(setup),
        }
    }
}

impl Model for Single<'_> {
    fn parameters(&self) -> usize {
        self.parameters
    }
    fn penalty(&self) -> usize {
        self.penalty
    }
    fn predict(&self, condition: usize, observable: Observable, x: &[f64]) -> Option<(f64, f64)> {
        self.surfaces.fits.get(condition)?.get(self.model)?.get(&observable).map(|s| s.predict(x))
    }
    fn predict_mean(&self, condition: usize, observable: Observable, x: &[f64]) -> Option<f64> {
        let surrogate = self.surfaces.fits.get(condition)?.get(self.model)?.get(&observable)?;
        Some(surrogate.predict_mean(x))
    }
    fn origin(&self) -> Vec<f64> {
        self.origin.clone()
    }
}

/// A model held at its origin (no parameter fitted): the null model at the calibrated optimum,
/// the "before" of effects whose designs hold the calibrated parameters there.
pub struct AtOrigin<'a>(pub &'a Single<'a>);

impl Model for AtOrigin<'_> {
    fn parameters(&self) -> usize {
        0
    }
    fn penalty(&self) -> usize {
        0
    }
    fn predict(&self, condition: usize, observable: Observable, _: &[f64]) -> Option<(f64, f64)> {
        self.0.predict(condition, observable, &self.0.origin)
    }
    fn origin(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// Two effects together, assuming their changes add (no interaction between them):
/// f₁₂(θ, φ₁, φ₂) = f₁(θ, φ₁) + f₂(θ, φ₂) − f₀(θ), variances added.
pub struct Additive<'a> {
    surfaces: &'a Surfaces,
    models: [usize; 2],
    /// For each part, the indices of its factors in the combined vector.
    maps: [Vec<usize>; 2],
    /// The null model's factors in the combined vector (`None`: held at the optimum).
    null_map: Vec<Option<usize>>,
    null_origin: Vec<f64>,
    origin: Vec<f64>,
    penalty: usize,
}

impl<'a> Additive<'a> {
    /// Models `a` and `b` of the plan together.
    pub fn new(setup: &Setup, plan: &Plan, surfaces: &'a Surfaces, a: usize, b: usize) -> Self {
        let names_a = plan.models[a].factor_names(setup);
        let names_b = plan.models[b].factor_names(setup);
        let mut names = names_a.clone();
        let mut origin = plan.models[a].origin(setup);
        let ob = plan.models[b].origin(setup);
        for (n, o) in names_b.iter().zip(&ob) {
            if !names.contains(n) {
                names.push(n.clone());
                origin.push(*o);
            }
        }
        let map = |list: &[String]| -> Vec<usize> {
            list.iter().filter_map(|n| names.iter().position(|m| m == n)).collect()
        };
        let null_names = plan.models[0].factor_names(setup);
        let null_map = null_names.iter().map(|n| names.iter().position(|m| m == n)).collect();
        let penalty = plan.models[a].penalty(setup) + plan.models[b].penalty(setup)
            - if plan.models[a].calibrated && plan.models[b].calibrated {
                setup.free.len()
            } else {
                0
            };
        Self {
            surfaces,
            models: [a, b],
            maps: [map(&names_a), map(&names_b)],
            null_map,
            null_origin: plan.models[0].origin(setup),
            origin,
            penalty,
        }
    }
}

impl Model for Additive<'_> {
    fn parameters(&self) -> usize {
        self.origin.len()
    }
    fn penalty(&self) -> usize {
        self.penalty
    }
    fn predict(&self, condition: usize, observable: Observable, x: &[f64]) -> Option<(f64, f64)> {
        let fits = self.surfaces.fits.get(condition)?;
        let mut mean = 0.0;
        let mut var = 0.0;
        for (m, map) in self.models.iter().zip(&self.maps) {
            let xs: Vec<f64> = map.iter().map(|&i| x[i]).collect();
            let (a, v) = fits.get(*m)?.get(&observable)?.predict(&xs);
            mean += a;
            var += v;
        }
        let xn: Vec<f64> = self
            .null_map
            .iter()
            .zip(&self.null_origin)
            .map(|(i, o)| i.map_or(*o, |i| x[i]))
            .collect();
        let (a, v) = fits.first()?.get(&observable)?.predict(&xn);
        Some((mean - a, var + v))
    }
    fn origin(&self) -> Vec<f64> {
        self.origin.clone()
    }
}

/// The fitted targets of a set of observations against a plan's conditions.
pub fn targets(plan: &Plan, surfaces: &Surfaces, obs: &Observations) -> crate::Result<Vec<Target>> {
    let mut pooled: BTreeMap<Observable, (f64, usize)> = BTreeMap::new();
    for c in &obs.conditions {
        for (o, v) in &c.values {
            if let Some(sd) = v.sd {
                let e = pooled.entry(*o).or_insert((0.0, 0));
                e.0 += sd * sd * (v.n - 1) as f64;
                e.1 += v.n - 1;
            }
        }
    }
    let mut out = Vec::new();
    for c in &obs.conditions {
        let Some(index) = plan.conditions.iter().position(|p| p.name == c.name) else {
            bail!("condition `{}` is not in the plan", c.name);
        };
        for (o, v) in &c.values {
            // The physical repeat scatter cannot be below the piles' own stochastic scatter
            // (the same process, plus measurement noise): a few repeats that happen to agree
            // must not make the observation look more precise than a pile can be.
            let simulated = surfaces.stochastic_sd(*o).unwrap_or(0.0);
            let s = match pooled.get(o) {
                Some((ss, df)) if *df > 0 => (ss / *df as f64).sqrt().max(simulated),
                _ => simulated,
            };
            let sigma = (s * s / v.n as f64 + v.systematic * v.systematic).sqrt();
            if sigma.is_nan() || sigma <= 0.0 {
                bail!(
                    "condition `{}`, {}: no uncertainty can be given to it (one repeat, no scatter \
                     anywhere, no instrument uncertainty)",
                    c.name,
                    o.name()
                );
            }
            out.push(Target { condition: index, observable: *o, value: v.mean, sigma });
        }
    }
    Ok(out)
}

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
fn parameter_errors(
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
fn determined_names(names: &[String], coded: &[Option<f64>]) -> Vec<String> {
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
pub fn diagnose(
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

    // Budget at the calibrated optimum.
    let null = &models[0];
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
    let in_box = fit::fit(null, &targets, Some((&box_lo, &box_hi)));
    let design = &assessments[0].fit;
    let mut rows = Vec::new();
    let mut where_ = Vec::new();
    for t in &targets {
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
        let f = |v: f64| show(o, v);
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
        .map(|(o, (v, df))| (o.name().to_owned(), (show(*o, v.sqrt()), *df)))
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
        model_form_bootstrap: calibration.as_ref().map(|c| (c.in_sample_p, c.replicates)),
        seed_correlation: surfaces
            .seed_correlation
            .iter()
            .map(|(o, r)| (o.name().to_owned(), *r))
            .collect(),
    };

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

#[allow(clippy::too_many_arguments)]
fn next_measurement(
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

#[allow(clippy::too_many_arguments)]
fn findings(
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

#[cfg(test)]
mod tests {
    use super::{Surfaces, diagnose};
    use crate::mock;
    use crate::mock::TestResult;
    use dem_calibrate::observations::Observable;

    /// A summary quantity (mean, sd, 4 repeats) in SI.
    fn summary(unit: &str, mean: f64, sd: f64) -> String {
        format!("Summary(unit: \"{unit}\", mean: {mean}, sd: {sd}, n: 4)")
    }

    /// What condition `i` measures when cohesion is on at half strength and c at coded 0.2:
    /// the angle, and the height too when `height`.
    fn measured(i: usize, height: bool) -> (usize, Vec<(&'static str, String)>) {
        let (a, h) = mock::formula(i, 0.2, Some(("cohesion", 0.5)));
        let mut m = vec![("angle", summary("rad", a, 0.004))];
        if height {
            m.push(("height", summary("m", h, 0.0002)));
        }
        (i, m)
    }

    /// The mock setup and three conditions measured with cohesion on (`measured`).
    fn three_conditions(
        height: bool,
    ) -> TestResult<(crate::pipeline::Setup, dem_calibrate::observations::Observations)> {
        let setup = mock::setup_from(mock::CONFIG)?;
        let obs = mock::observations(&(0..3).map(|i| measured(i, height)).collect::<Vec<_>>())?;
        Ok((setup, obs))
    }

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

    #[test]
    fn every_run_enters_the_surrogates_as_it_is() -> TestResult<()> {
        let text =
            mock::CONFIG.replace("replicates: 3, seed: 1", "replicates: 3, seed: 1, seeds: 2");
        let setup = mock::setup_from(&text)?;
        let obs = mock::observations(&(0..3).map(|i| measured(i, false)).collect::<Vec<_>>())?;
        let (plan, _, mut values) = mock::planned(&setup, &obs)?;
        let cohesion = plan.models.iter().position(|m| m.name == "cohesion").unwrap_or(0);
        // The first seed's pile at the origin lies 0.03 rad high. The runs are independent, so
        // that stays at the origin: the cohesion surrogate moves there by the pile's share of
        // the origin's runs and nowhere by a seed correction.
        let mut origin_runs = 0;
        for c in &plan.conditions {
            let high = c.replicates[0];
            values[high].angle = values[high].angle.map(|a| a + 0.03);
            let seeds =
                c.run_seeds[cohesion].as_ref().ok_or_else(|| crate::error::invalid!("no seeds"))?;
            assert_eq!(seeds.design_seed(high), Some(0), "{seeds:?}");
            origin_runs = c.runs[cohesion].iter().filter(|(_, j)| c.replicates.contains(j)).count();
        }
        assert_eq!(origin_runs, 3, "every replicate is one of the cohesion model's runs");
        let surfaces = Surfaces::fit(&setup, &plan, &values);
        let clean = {
            let (plan, _, values) = mock::planned(&setup, &obs)?;
            Surfaces::fit(&setup, &plan, &values)
        };
        let c = setup.optimum_coded()[0];
        for i in 0..plan.conditions.len() {
            let shifted = &surfaces.fits[i][cohesion][&Observable::Angle];
            let plain = &clean.fits[i][cohesion][&Observable::Angle];
            // Least squares moves the prediction at a run by its leverage times the change: at
            // the origin the leverage of one of its runs, far from it much less, and the level
            // of the whole surface not by the 0.03 a seed correction would carry everywhere.
            let at = |x: &[f64]| shifted.predict(x).0 - plain.predict(x).0;
            let (origin, far) = (at(&[c, -1.0]), at(&[1.0, 1.0]));
            assert!(origin > 0.0 && origin < 0.03 / 2.0, "condition {i}: {origin}");
            assert!(far.abs() < origin, "condition {i}: {far} against {origin}");
        }
        // Any number of design seeds is accepted; none is not.
        let text =
            mock::CONFIG.replace("replicates: 3, seed: 1", "replicates: 3, seed: 1, seeds: 4");
        assert!(mock::setup_from(&text).is_ok());
        let text =
            mock::CONFIG.replace("replicates: 3, seed: 1", "replicates: 3, seed: 1, seeds: 0");
        let err = mock::setup_from(&text)
            .err()
            .map(|e| dem_calibrate::error::chain(&e))
            .unwrap_or_default();
        assert!(err.contains("design.seeds"), "{err}");
        Ok(())
    }

    #[test]
    fn the_seed_correlation_tells_a_shared_seed_offset_from_independent_piles() -> TestResult<()> {
        use rand::SeedableRng;
        let text =
            mock::CONFIG.replace("replicates: 3, seed: 1", "replicates: 3, seed: 1, seeds: 3");
        let setup = mock::setup_from(&text)?;
        let obs = mock::observations(&(0..3).map(|i| measured(i, false)).collect::<Vec<_>>())?;
        let (plan, _, values) = mock::planned(&setup, &obs)?;
        let seed_of = |j: usize| {
            plan.conditions
                .iter()
                .flat_map(|c| c.run_seeds.iter().flatten())
                .find_map(|s| s.design_seed(j))
        };
        let correlation = |shared: f64| {
            let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
            let mut piles = values.clone();
            for (j, v) in piles.iter_mut().enumerate() {
                // Seed r's offset (shared by all its runs) plus each pile's own scatter.
                let offset = seed_of(j).map_or(0.0, |r| [0.004, -0.001, -0.003][r]);
                let own = 0.004 * crate::synthetic::normal(&mut rng);
                v.angle = v.angle.map(|a| a + shared * offset + own);
            }
            Surfaces::fit(&setup, &plan, &piles).seed_correlation[&Observable::Angle]
        };
        // Independent piles: each pair's correlation has mean 0 and sd 1/√2 (two degrees of
        // freedom), so over the design's pairs (more than 100, not all independent) the mean
        // stays well inside ±0.25.
        let (independent, pairs) = correlation(0.0);
        assert!(pairs > 100, "{pairs} pairs");
        assert!(independent.abs() < 0.25, "{independent}");
        // A seed offset 10× the piles' own scatter: close to 1 (0.99 expected).
        let (shared, _) = correlation(10.0);
        assert!(shared > 0.9, "{shared}");
        // Two design seeds are too few to say.
        let text =
            mock::CONFIG.replace("replicates: 3, seed: 1", "replicates: 3, seed: 1, seeds: 2");
        let setup = mock::setup_from(&text)?;
        let (plan, _, values) = mock::planned(&setup, &obs)?;
        assert!(Surfaces::fit(&setup, &plan, &values).seed_correlation.is_empty());
        Ok(())
    }

    #[test]
    fn a_pile_without_an_angle_is_reported_not_fatal() -> TestResult<()> {
        let (setup, obs) = three_conditions(true)?;
        let (plan, jobs, mut values) = mock::planned(&setup, &obs)?;
        // One design pile of the cohesion model at the first condition cannot be measured.
        let cohesion = plan.models.iter().position(|m| m.name == "cohesion").unwrap_or(0);
        let (_, lost) = plan.conditions[0].runs[cohesion]
            .iter()
            .find(|(x, _)| x.last() == Some(&1.0))
            .cloned()
            .ok_or_else(|| crate::error::invalid!("no effect-on design point"))?;
        values[lost].angle = None;
        values[lost].azimuth_angles.clear();
        values[lost].unmeasured = Some("no silhouette of the pile could be measured".into());
        let surfaces = Surfaces::fit(&setup, &plan, &values);
        // The angle surrogate is fitted from the other runs; the height keeps every run.
        assert!(surfaces.fits[0][cohesion].contains_key(&Observable::Angle));
        assert!(surfaces.fits[0][cohesion].contains_key(&Observable::Height));
        let d = diagnose(&setup, &plan, &surfaces, &obs, jobs)?;
        assert!(
            d.notes.iter().any(|n| n.contains("1 of") && n.contains("no image angle")),
            "{:#?}",
            d.notes
        );
        assert_eq!(d.top_effect.as_deref(), Some("cohesion"), "{:#?}", d.findings);
        Ok(())
    }
}
