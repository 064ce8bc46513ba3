//! The simulation bootstrap behind both model-form tests: the χ² and the held-out margin that
//! noise alone gives when the surrogates are themselves fitted to noisy piles.
//!
//! The parametric bootstrap of [`fit::null_margin_threshold`] takes every surrogate as exact and
//! draws data around the null model's prediction with independent Gaussian noise. On the
//! self-test's null cases it understated the margins that noise gives (an effect was named in 6
//! of 30 fresh null cases with it, in none with this bootstrap; VALIDATION D2): an effect
//! model's surrogate is fitted to other piles than the null model's, so its own estimation error
//! is a fixed pattern in each condition that a held-out fit can exploit, and one pile's scatter
//! moves several observables together (height, apex and angle; mass and toe), which independent
//! noise does not.
//!
//! This bootstrap redraws both. Its world:
//! - *Truth*: each design point's mean response over its seeds (the job's group: every job of
//!   one model at one coded point of one condition; a job shared by several models belongs to
//!   the first). The physical tests' truth is the null model's surrogate at its fit, which
//!   interpolates the null model's point means.
//! - *Pile scatter*: whole residual vectors, one pile's deviations of every observable from its
//!   point's mean (scaled by √(n/(n − 1)) to the scatter of one pile), pooled per condition
//!   (a low pour onto a wide plate scatters differently from a funnel pour). Resampling vectors
//!   keeps the correlation between observables and needs no model of it. A condition with fewer
//!   than [`MIN_POOL`] such piles (one design seed leaves only the replicates) draws independent
//!   Gaussian scatter at the sd pooled over all conditions instead.
//!
//! Each replicate gives every simulated job its point's mean plus a resampled residual vector,
//! refits every surrogate (`Surfaces::from_responses`), draws each condition's observations as
//! the truth plus its uncertainty σ times one resampled vector standardised by the pool's sd
//! per observable (heavy tails kept: a pile whose base radius a few runaway straws stretch),
//! assesses every model and keeps the null fit's χ² and the margin. The in-sample test's p
//! value is the share of replicates with a χ² at least the data's; the held-out threshold is
//! the (1 − α) quantile of the margins ([`fit::noise_quantile`]). Both tests then hold their
//! false-alarm rates under correlated observables and estimated surrogates, which the χ²
//! distribution and the parametric bootstrap assume away.
//!
//! What it does not see: a truth that no polynomial of the design's degree follows between the
//! design points (the null model's quadratic through three levels has no residual degrees of
//! freedom to show it).

use std::collections::BTreeMap;

use rand::Rng;
use rand_pcg::Pcg64;

use crate::fit::{self, Assessment, Model, Target};
use crate::models::Single;
use crate::pipeline::{Plan, Setup};
use crate::surfaces::{Responses, Surfaces};
use crate::synthetic::normal;
use dem_calibrate::observations::Observable;

/// The jobs of one design point, and their mean response.
struct Group {
    jobs: Vec<usize>,
    mean: BTreeMap<Observable, f64>,
}

/// A condition with fewer piles of scatter than this draws Gaussian scatter instead (see
/// [`NullWorld`]): the tail that decides a 5 % test is about one pile in twenty, which a smaller
/// pool cannot show.
pub const MIN_POOL: usize = 20;

/// The bootstrap's world (see the module docs). A condition whose pool has fewer than
/// [`MIN_POOL`] piles (one design seed: only its replicates) draws independent Gaussian scatter
/// per observable with the sd pooled over every condition's piles instead of resampling them.
pub struct NullWorld {
    /// Per condition: its groups.
    groups: Vec<Vec<Group>>,
    /// Per condition: the residual vectors of its piles (empty where it draws Gaussian scatter).
    pools: Vec<Vec<BTreeMap<Observable, f64>>>,
    /// Per condition: the sd of each observable over its pool.
    pool_sd: Vec<BTreeMap<Observable, f64>>,
    /// The sd of each observable over every condition's piles.
    pooled_sd: BTreeMap<Observable, f64>,
}

/// The root mean square of each observable over residual vectors (present in at least two).
fn rms_of<'a>(
    vectors: impl Iterator<Item = &'a BTreeMap<Observable, f64>> + Clone,
) -> BTreeMap<Observable, f64> {
    let mut sd = BTreeMap::new();
    for o in Observable::ALL {
        let v: Vec<f64> = vectors.clone().filter_map(|d| d.get(&o).copied()).collect();
        if v.len() >= 2 {
            let ss: f64 = v.iter().map(|x| x * x).sum();
            sd.insert(o, (ss / v.len() as f64).sqrt());
        }
    }
    sd
}

impl NullWorld {
    /// The world of a plan's simulations; `None` when no condition has pile scatter (no design
    /// point or replicate with two piles).
    pub fn new(plan: &Plan, responses: &Responses) -> Option<Self> {
        let mut groups = Vec::new();
        let mut pools = Vec::new();
        let mut assigned = vec![false; responses.len()];
        for c in &plan.conditions {
            // Each model's design points, then the replicates no model lists, each less the
            // jobs an earlier group already holds.
            let mut here: Vec<Vec<usize>> = Vec::new();
            let points = (0..c.runs.len()).flat_map(|model| c.points(model));
            for candidates in points.chain(std::iter::once(c.replicates.clone())) {
                let jobs: Vec<usize> = candidates
                    .into_iter()
                    .filter(|&j| j < responses.len() && !assigned[j])
                    .collect();
                for &j in &jobs {
                    assigned[j] = true;
                }
                if !jobs.is_empty() {
                    here.push(jobs);
                }
            }
            let mut pool = Vec::new();
            let mut condition_groups = Vec::new();
            for jobs in here {
                let mut mean = BTreeMap::new();
                let mut count = BTreeMap::new();
                for &j in &jobs {
                    for (o, v) in &responses[j] {
                        *mean.entry(*o).or_insert(0.0) += v;
                        *count.entry(*o).or_insert(0usize) += 1;
                    }
                }
                for (o, m) in &mut mean {
                    *m /= count[o] as f64;
                }
                for &j in &jobs {
                    let deviation: BTreeMap<Observable, f64> = responses[j]
                        .iter()
                        .filter(|(o, _)| count[*o] >= 2)
                        .map(|(o, v)| {
                            let n = count[o] as f64;
                            (*o, (v - mean[o]) * (n / (n - 1.0)).sqrt())
                        })
                        .collect();
                    if !deviation.is_empty() {
                        pool.push(deviation);
                    }
                }
                condition_groups.push(Group { jobs, mean });
            }
            groups.push(condition_groups);
            pools.push(pool);
        }
        let pooled_sd = rms_of(pools.iter().flatten());
        if pooled_sd.is_empty() {
            return None;
        }
        for pool in &mut pools {
            if pool.len() < MIN_POOL {
                pool.clear();
            }
        }
        let pool_sd = pools.iter().map(|p| rms_of(p.iter())).collect();
        Some(Self { groups, pools, pool_sd, pooled_sd })
    }

    /// One replicate's responses: every grouped job its point's mean plus a resampled pile (or
    /// Gaussian scatter, see [`MIN_POOL`]).
    pub fn redraw(&self, responses: &Responses, rng: &mut Pcg64) -> Responses {
        let mut out = responses.clone();
        for (groups, pool) in self.groups.iter().zip(&self.pools) {
            for g in groups {
                for &j in &g.jobs {
                    if pool.is_empty() {
                        for (o, v) in &mut out[j] {
                            let sd = self.pooled_sd.get(o).copied().unwrap_or(0.0);
                            *v = g.mean[o] + sd * normal(rng);
                        }
                        continue;
                    }
                    let deviation = &pool[rng.random_range(0..pool.len())];
                    for (o, v) in &mut out[j] {
                        *v = g.mean[o] + deviation.get(o).copied().unwrap_or(0.0);
                    }
                }
            }
        }
        out
    }

    /// One replicate's observations: each target's truth plus its σ times a resampled pile of
    /// its condition in the pool's sds (Gaussian where the pile lacks the observable or the
    /// condition has no pool).
    pub fn observe(&self, targets: &[Target], truth: &[f64], rng: &mut Pcg64) -> Vec<Target> {
        let draws: Vec<Option<&BTreeMap<Observable, f64>>> = self
            .pools
            .iter()
            .map(|p| (!p.is_empty()).then(|| &p[rng.random_range(0..p.len())]))
            .collect();
        targets
            .iter()
            .zip(truth)
            .map(|(t, &mean)| {
                let standard = draws
                    .get(t.condition)
                    .copied()
                    .flatten()
                    .and_then(|d| d.get(&t.observable))
                    .zip(self.pool_sd.get(t.condition).and_then(|s| s.get(&t.observable)))
                    .filter(|(_, sd)| **sd > 0.0)
                    .map(|(v, sd)| v / sd);
                let z = standard.unwrap_or_else(|| normal(rng));
                Target { value: mean + t.sigma * z, ..t.clone() }
            })
            .collect()
    }
}

/// What noise alone gives when the null model holds, from the simulation bootstrap.
#[derive(Clone, Debug, PartialEq)]
pub struct NullCalibration {
    /// The in-sample test's p value: the share of replicates whose null fit leaves a χ² at least
    /// the data's, (1 + k)/(1 + n) (never 0: 1/(1 + n) is "below any replicate").
    pub in_sample_p: f64,
    /// The held-out margin that noise exceeds with probability [`fit::HELD_OUT_ALPHA`]; `None`
    /// without held-out conditions.
    pub held_out_threshold: Option<f64>,
    /// Replicates that gave a null fit.
    pub replicates: usize,
}

/// Calibrates both model-form tests by the simulation bootstrap (see the module docs): the
/// data's null fit is `null_fit`. `None` where the plan has no pile scatter to resample or the
/// null model cannot predict every target; the caller then falls back to the χ² distribution
/// and the parametric bootstrap ([`fit::null_margin_threshold`]).
pub(crate) fn calibrate(
    setup: &Setup,
    plan: &Plan,
    surfaces: &Surfaces,
    targets: &[Target],
    null_fit: &fit::Fit,
    seed: u64,
) -> Option<NullCalibration> {
    let world = NullWorld::new(plan, &surfaces.responses)?;
    let null = Single::new(setup, plan, surfaces, 0);
    let truth: Vec<f64> = targets
        .iter()
        .map(|t| null.predict_mean(t.condition, t.observable, &null_fit.x))
        .collect::<Option<_>>()?;
    let draws = fit::null_replicates(seed, |rng| {
        let redrawn = Surfaces::from_responses(setup, plan, world.redraw(&surfaces.responses, rng));
        let observed = world.observe(targets, &truth, rng);
        let assessed: Vec<Assessment> = (0..plan.models.len())
            .map(|i| fit::assess(&Single::new(setup, plan, &redrawn, i), &observed))
            .collect();
        // A replicate whose null model lost a surrogate fits fewer values: not comparable.
        let complete = assessed[0].fit.residuals.len() == null_fit.residuals.len();
        (complete.then_some(assessed[0].fit.chi2), fit::margin_of(&assessed))
    });
    let chi2: Vec<f64> = draws.iter().filter_map(|d| d.0).collect();
    if chi2.is_empty() {
        return None;
    }
    let beyond = chi2.iter().filter(|&&c| c >= null_fit.chi2).count();
    Some(NullCalibration {
        in_sample_p: (1 + beyond) as f64 / (1 + chi2.len()) as f64,
        held_out_threshold: fit::noise_quantile(draws.iter().filter_map(|d| d.1).collect()),
        replicates: chi2.len(),
    })
}

#[cfg(test)]
mod tests {
    use crate::mock::TestResult;
    use rand::SeedableRng;

    use super::*;
    use crate::mock;

    /// The mock diagnosis with `design_seeds`, every pile scattered by N(0, 0.004 rad) in
    /// angle and N(0, 0.2 mm) in height (the mock's own replicate spread), and the surfaces
    /// fitted to it.
    fn noisy_with(design_seeds: usize, seed: u64) -> TestResult<(Setup, Plan, Surfaces)> {
        let text = mock::CONFIG.replace(
            "replicates: 3, seed: 1",
            &format!("replicates: 3, seed: 1, seeds: {design_seeds}"),
        );
        let setup = mock::setup_from(&text)?;
        let conditions: Vec<_> = (0..3)
            .map(|i| {
                (i, vec![("angle", "Summary(unit: \"rad\", mean: 0.6, sd: 0.004, n: 4)".into())])
            })
            .collect();
        let obs = mock::observations(&conditions)?;
        let (plan, _, mut values) = mock::planned(&setup, &obs)?;
        let mut rng = Pcg64::seed_from_u64(seed);
        for (i, c) in plan.conditions.iter().enumerate() {
            for &j in &c.replicates {
                let (angle, height) = mock::formula(i, setup.optimum_coded()[0], None);
                values[j].angle = Some(angle);
                values[j].height = height;
            }
        }
        for v in &mut values {
            v.angle = v.angle.map(|a| a + 0.004 * normal(&mut rng));
            v.height += 0.0002 * normal(&mut rng);
        }
        let surfaces = Surfaces::fit(&setup, &plan, &values);
        Ok((setup, plan, surfaces))
    }

    /// Two design seeds: enough piles of scatter to resample in every condition.
    fn noisy(seed: u64) -> TestResult<(Setup, Plan, Surfaces)> {
        noisy_with(2, seed)
    }

    /// Angle and height of the three conditions as measured (4 repeats: σ = s/2) with c at
    /// coded `c` and the effect, if any.
    fn measured(c: f64, effect: Option<(&str, f64)>, rng: &mut Pcg64) -> Vec<Target> {
        let mut out = Vec::new();
        for i in 0..3 {
            let (angle, height) = mock::formula(i, c, effect);
            for (observable, value, sigma) in
                [(Observable::Angle, angle, 0.002), (Observable::Height, height, 0.0001)]
            {
                let value = value + sigma * normal(rng);
                out.push(Target { condition: i, observable, value, sigma });
            }
        }
        out
    }

    fn calibrated(
        world: &(Setup, Plan, Surfaces),
        targets: &[Target],
    ) -> TestResult<NullCalibration> {
        let (setup, plan, surfaces) = world;
        let null = fit::assess(&Single::new(setup, plan, surfaces, 0), targets);
        Ok(calibrate(setup, plan, surfaces, targets, &null.fit, 7).ok_or("no calibration")?)
    }

    #[test]
    fn a_redrawn_job_is_its_points_mean_plus_one_whole_pile_of_scatter() -> TestResult<()> {
        let (_, plan, surfaces) = noisy(1)?;
        let world = NullWorld::new(&plan, &surfaces.responses)
            .ok_or_else(|| crate::error::invalid!("no world"))?;
        // Every job of a condition is in exactly one group; the cohesion model's runs with
        // cohesion off are the null model's, and counted once.
        for (c, groups) in plan.conditions.iter().zip(&world.groups) {
            let mut jobs: Vec<usize> = groups.iter().flat_map(|g| g.jobs.clone()).collect();
            let before = jobs.len();
            jobs.sort_unstable();
            jobs.dedup();
            assert_eq!(jobs.len(), before, "a job in two groups");
            let mut planned: Vec<usize> = c.runs.iter().flatten().map(|(_, j)| *j).collect();
            planned.extend(&c.replicates);
            planned.sort_unstable();
            planned.dedup();
            assert_eq!(jobs, planned);
            assert!(groups.iter().all(|g| g.jobs.len() >= 2), "two seeds at every point");
        }
        let redrawn = world.redraw(&surfaces.responses, &mut Pcg64::seed_from_u64(3));
        for (groups, pool) in world.groups.iter().zip(&world.pools) {
            for g in groups {
                for &j in &g.jobs {
                    // The angle's and the height's deviations come from the same pile.
                    let deviation = |o: Observable| redrawn[j][&o] - g.mean[&o];
                    let same_pile = pool.iter().any(|d| {
                        [Observable::Angle, Observable::Height]
                            .iter()
                            .all(|o| (d[o] - deviation(*o)).abs() < 1e-15)
                    });
                    assert!(same_pile, "job {j}");
                }
            }
        }
        Ok(())
    }

    /// Over 40 trials, each with fresh noisy designs (`design_seeds`) and fresh null data with c
    /// drawn in ±0.5: how many in-sample p values fall below 0.05, how many held-out margins
    /// exceed their thresholds, and how many p values fall below 0.5.
    fn null_trials(design_seeds: usize) -> TestResult<(usize, usize, usize)> {
        let mut rng = Pcg64::seed_from_u64(11);
        let (mut low_p, mut over, mut below_half) = (0, 0, 0);
        for trial in 0..40 {
            let world = noisy_with(design_seeds, 100 + trial)?;
            let c: f64 = rng.random_range(-0.5..0.5);
            let targets = measured(c, None, &mut rng);
            let calibration = calibrated(&world, &targets)?;
            low_p += usize::from(calibration.in_sample_p < fit::ALPHA);
            below_half += usize::from(calibration.in_sample_p < 0.5);
            let (setup, plan, surfaces) = &world;
            let assessed: Vec<Assessment> = (0..plan.models.len())
                .map(|i| fit::assess(&Single::new(setup, plan, surfaces, i), &targets))
                .collect();
            let threshold = calibration.held_out_threshold.unwrap_or(f64::INFINITY);
            over += usize::from(fit::margin_of(&assessed).is_some_and(|m| m > threshold));
        }
        Ok((low_p, over, below_half))
    }

    #[test]
    fn under_the_null_model_the_tests_keep_their_false_alarm_rates() -> TestResult<()> {
        // The in-sample p value is then uniform, so about 5 % fall below 0.05, and the held-out
        // margin exceeds its threshold about 1 % of the time. Out of 40 trials, 7 or more below
        // 0.05 has a binomial probability of 1.4 % at the design rate, 3 or more margins over
        // the threshold 0.8 %. Not vacuous: about half the p values lie below 0.5. Two design
        // seeds resample whole piles; one leaves only the replicates (three piles per
        // condition, fewer than `MIN_POOL`), and Gaussian scatter is drawn instead.
        for design_seeds in [2, 1] {
            let (low_p, over, below_half) = null_trials(design_seeds)?;
            assert!(low_p < 7, "{design_seeds} seeds: {low_p} of 40 p values below 0.05");
            assert!(over < 3, "{design_seeds} seeds: {over} of 40 margins above the threshold");
            assert!(
                (10..=30).contains(&below_half),
                "{design_seeds} seeds: {below_half} below 0.5"
            );
        }
        let (_, plan, surfaces) = noisy_with(1, 3)?;
        let world = NullWorld::new(&plan, &surfaces.responses)
            .ok_or_else(|| crate::error::invalid!("no world"))?;
        assert!(world.pools.iter().all(Vec::is_empty), "one design seed: no pool to resample");
        assert!(world.pooled_sd[&Observable::Angle] > 0.0);
        Ok(())
    }

    #[test]
    fn a_strong_effect_is_beyond_every_replicate() -> TestResult<()> {
        let world = noisy(5)?;
        let mut rng = Pcg64::seed_from_u64(2);
        let targets = measured(0.2, Some(("cohesion", 0.8)), &mut rng);
        let calibration = calibrated(&world, &targets)?;
        // No replicate's null fit leaves a χ² as large: p is 1/(1 + replicates).
        assert_eq!(calibration.in_sample_p, 1.0 / (1 + calibration.replicates) as f64);
        assert_eq!(calibration.replicates, fit::NULL_REPLICATES);
        // Deterministic in its seed.
        assert_eq!(calibrated(&world, &targets)?, calibration);
        Ok(())
    }
}
