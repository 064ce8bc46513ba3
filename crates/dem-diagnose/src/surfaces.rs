//! The surrogates of a plan: every model's response surface at every condition, fitted to the
//! piles' observables, with the simulations' repeat scatter, the image-method check and how far
//! a seed's deviation carries between design points.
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

use std::collections::BTreeMap;

use crate::pipeline::{PileValues, Plan, Setup};
use crate::surrogate::Surrogate;
use dem_calibrate::observations::Observable;

/// Every job's observables, read at its condition's profile bands: `responses[job]` (empty for
/// a job of no condition, such as a self-test's synthetic physical tests).
pub(crate) type Responses = Vec<BTreeMap<Observable, f64>>;

/// Surrogates of every model at every condition.
pub(crate) struct Surfaces {
    /// `fits[condition][model]`: one surrogate per observable.
    pub(crate) fits: Vec<Vec<BTreeMap<Observable, Surrogate>>>,
    /// Pooled repeat variance of the simulations per observable, with its degrees of freedom.
    pub(crate) pure_error: BTreeMap<Observable, (f64, usize)>,
    /// Mean and sd of the replicates per condition and observable.
    pub(crate) optimum: Vec<BTreeMap<Observable, (f64, f64, usize)>>,
    /// Image-method check: mean and sd of silhouette − geometric angle (rad), piles.
    pub(crate) image_check: Option<(f64, f64, usize)>,
    /// Mean sd between silhouette azimuths at the optimum (rad), per condition.
    pub(crate) azimuth_sd: Vec<Option<f64>>,
    /// Surrogates that could not be fitted.
    pub(crate) warnings: Vec<String>,
    /// Piles that reached the funnel outlet.
    pub(crate) blocked: usize,
    /// Piles that hit `max_time` unsettled.
    pub(crate) unsettled: usize,
    /// What the surrogates were fitted to (the simulation bootstrap refits them to redrawn
    /// responses, see [`crate::bootstrap`]).
    pub(crate) responses: Responses,
    /// Per observable: how far a seed's deviation carries between design points, and the
    /// pairs of points behind it (see [`seed_correlation`]; empty with fewer than three seeds).
    pub(crate) seed_correlation: BTreeMap<Observable, (f64, usize)>,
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
    pub(crate) fn fit(setup: &Setup, plan: &Plan, values: &[PileValues]) -> Self {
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
    pub(crate) fn from_responses(setup: &Setup, plan: &Plan, responses: Responses) -> Self {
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
    pub(crate) fn stochastic_sd(&self, o: Observable) -> Option<f64> {
        self.pure_error.get(&o).map(|p| p.0.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::Surfaces;
    use crate::analysis::diagnose;
    use crate::mock::{self, TestResult, measured, three_conditions};
    use dem_calibrate::observations::Observable;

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
