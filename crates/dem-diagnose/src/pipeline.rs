//! The simulation half of a diagnosis: the models, their designed simulations per condition,
//! running them through the result store, and the observables of each settled pile.
//!
//! # Designs
//! A model's free factors are the refitted calibrated parameters (coded ±1 = their design range)
//! and the effect's parameter (coded −1 = off, +1 = strongest). Its design at each condition is
//! the full factorial over those factors (2 or 3 levels each) plus `replicates` simulations at the
//! calibrated optimum with the effect off (for a switch: on). Every design point uses the same
//! seed (common random numbers); replicate `r` uses `seed + r`, so the replicates measure the
//! stochastic scatter. Because an effect at *off* leaves the scenario untouched, the effect-off
//! points of every effect's design are the null model's own simulations, found in the store
//! under the same key: designs cost only their effect-on points.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use crate::error::{Context, Error, Result, bail};
use dem_calibrate::error::chain;
use dem_integrator::scenario::{RunResult, Scenario, ShapeSpec};
use serde::{Deserialize, Serialize};

use crate::config::{Calibrated, DiagnoseConfig};
use crate::effects::{Effect, Targets};
use dem_calibrate::changes::{Change, apply_all, pair_mut};
use dem_calibrate::config::{MeasurementConfig, Parameter};
use dem_calibrate::observations::{Observable, band_means};
use dem_calibrate::simulate::{self, PileJob};
use dem_calibrate::{JobRunner, Store};

/// A diagnosis set up against its base scenario.
pub struct Setup {
    /// The configuration.
    pub config: DiagnoseConfig,
    /// The base scenario with the calibrated optimum set and file paths made absolute.
    pub base: Scenario,
    /// What the effects act on.
    pub targets: Targets,
    /// The effects, resolved against the base.
    pub effects: Vec<Effect>,
    /// Indices (into `config.calibrated`) of the refitted parameters.
    pub free: Vec<usize>,
}

/// Sets a pair coefficient.
pub fn set_parameter(s: &mut Scenario, p: &Parameter, value: f64) -> Result<()> {
    let (a, b) = p.materials();
    let pair = pair_mut(s, a, b)?;
    match p {
        Parameter::Restitution(..) => pair.restitution = value,
        Parameter::Friction(..) => pair.friction = value,
        Parameter::RollingFriction(..) => pair.rolling_friction = value,
        Parameter::CohesionEnergyDensity(..) => {
            pair.cohesion_energy_density = value;
            if value > 0.0 {
                s.law.cohesion = dem_contact::CohesionSpec::Linear;
            }
        }
    }
    Ok(())
}

impl Setup {
    /// Reads the base scenario and resolves the effects.
    pub fn new(config: DiagnoseConfig, config_path: &Path) -> Result<Self> {
        let path = config.scenario_path(config_path);
        let loaded = dem_integrator::scenario::LoadedScenario::from_file(&path)
            .map_err(|e| crate::error::invalid!("{e}"))
            .with_context(|| format!("the base scenario of {}", config_path.display()))?;
        let mut base = loaded.scenario.clone();
        for template in &mut base.templates {
            if let ShapeSpec::Csv { path } = &mut template.shape
                && Path::new(path.as_str()).is_relative()
            {
                *path = loaded.base_dir.join(path.as_str()).display().to_string();
            }
        }
        for c in &config.calibrated {
            set_parameter(&mut base, &c.parameter, c.value)
                .with_context(|| format!("calibrated parameter {}", c.name))?;
        }
        let targets = Targets::of(&base)?;
        let mut effects = Vec::new();
        for choice in &config.effects {
            effects.push(
                Effect::resolve(choice.effect, choice.range, &base)
                    .with_context(|| format!("effect {}", choice.effect.name()))?,
            );
        }
        let free = (0..config.calibrated.len())
            .filter(|&i| config.calibrated[i].design_range.is_some())
            .collect();
        Ok(Self { config, base, targets, effects, free })
    }

    /// The null model and one model per effect.
    pub fn models(&self) -> Vec<ModelDef> {
        let mut models = vec![ModelDef { name: "null".into(), effect: None, calibrated: true }];
        for (i, e) in self.effects.iter().enumerate() {
            models.push(ModelDef {
                name: e.kind.name().into(),
                effect: Some(i),
                calibrated: self.config.design.refit_calibrated_with_effects,
            });
        }
        models
    }

    fn calibrated(&self, i: usize) -> &Calibrated {
        &self.config.calibrated[i]
    }

    /// The coded calibrated optimum of each refitted parameter.
    pub fn optimum_coded(&self) -> Vec<f64> {
        self.free.iter().map(|&i| self.calibrated(i).coded(self.calibrated(i).value)).collect()
    }

    /// The actual value of refitted parameter `j` at a coded level (exactly the optimum at its
    /// coded optimum, so that the store keys of runs at the optimum agree).
    pub fn calibrated_actual(&self, j: usize, coded: f64) -> f64 {
        let c = self.calibrated(self.free[j]);
        if coded == c.coded(c.value) { c.value } else { c.actual(coded) }
    }

    /// The refitted calibrated parameters' names.
    pub fn free_names(&self) -> Vec<String> {
        self.free.iter().map(|&i| self.calibrated(i).name.clone()).collect()
    }

    /// A condition's scenario (its changes applied to the base).
    pub fn condition_scenario(&self, name: &str, changes: &[Change]) -> Result<Scenario> {
        Ok(apply_all(&self.base, changes, name)?)
    }
}

/// A model: the calibrated parameters alone (null) or with one effect.
#[derive(Clone, Debug)]
pub struct ModelDef {
    /// `null` or the effect's name.
    pub name: String,
    /// Index of the effect in [`Setup::effects`].
    pub effect: Option<usize>,
    /// Whether the calibrated parameters are free in this model.
    pub calibrated: bool,
}

impl ModelDef {
    fn effect<'a>(&self, setup: &'a Setup) -> Option<&'a Effect> {
        self.effect.map(|i| &setup.effects[i])
    }

    fn free_calibrated(&self, setup: &Setup) -> usize {
        if self.calibrated { setup.free.len() } else { 0 }
    }

    fn has_effect_factor(&self, setup: &Setup) -> bool {
        self.effect(setup).is_some_and(Effect::has_parameter)
    }

    /// Names of the coded factors.
    pub fn factor_names(&self, setup: &Setup) -> Vec<String> {
        let mut names = if self.calibrated { setup.free_names() } else { Vec::new() };
        if self.has_effect_factor(setup)
            && let Some(e) = self.effect(setup)
        {
            names.push(e.kind.parameter().map_or("on", |p| p.0).to_owned());
        }
        names
    }

    /// Number of coded factors.
    pub fn factors(&self, setup: &Setup) -> usize {
        self.free_calibrated(setup) + usize::from(self.has_effect_factor(setup))
    }

    /// Largest degree per factor (levels − 1).
    pub fn degrees(&self, setup: &Setup) -> Vec<usize> {
        let d = &setup.config.design;
        let mut out = vec![d.calibrated_levels - 1; self.free_calibrated(setup)];
        if self.has_effect_factor(setup) {
            out.push(d.effect_levels - 1);
        }
        out
    }

    /// The prior centre: the calibrated optimum, the effect off.
    pub fn origin(&self, setup: &Setup) -> Vec<f64> {
        let mut o = if self.calibrated { setup.optimum_coded() } else { Vec::new() };
        if self.has_effect_factor(setup) {
            o.push(-1.0);
        }
        o
    }

    /// Parameters the score's penalty counts.
    pub fn penalty(&self, setup: &Setup) -> usize {
        self.free_calibrated(setup) + self.effect(setup).map_or(0, |e| e.kind.penalty_parameters())
    }

    /// The design points (coded), without the replicates.
    pub fn design(&self, setup: &Setup) -> Vec<Vec<f64>> {
        let levels = |n: usize| if n == 3 { vec![-1.0, 0.0, 1.0] } else { vec![-1.0, 1.0] };
        let mut axes =
            vec![levels(setup.config.design.calibrated_levels); self.free_calibrated(setup)];
        if self.has_effect_factor(setup) {
            axes.push(levels(setup.config.design.effect_levels));
        }
        let mut points = vec![Vec::new()];
        for axis in &axes {
            points = points
                .into_iter()
                .flat_map(|p| {
                    axis.iter().map(move |&v| {
                        let mut q = p.clone();
                        q.push(v);
                        q
                    })
                })
                .collect();
        }
        if axes.is_empty() { Vec::new() } else { points }
    }

    /// The scenario of a coded point at a condition.
    pub fn scenario(
        &self,
        setup: &Setup,
        condition: &Scenario,
        x: &[f64],
        seed: u64,
    ) -> Result<Scenario> {
        let mut s = condition.clone();
        s.seed = seed;
        let k = self.free_calibrated(setup);
        for (j, (&i, &coded)) in setup.free.iter().zip(x).take(k).enumerate() {
            let c = &setup.config.calibrated[i];
            set_parameter(&mut s, &c.parameter, setup.calibrated_actual(j, coded))?;
        }
        if let Some(e) = self.effect(setup) {
            let value = if e.has_parameter() { e.actual(x[k]) } else { e.max };
            e.apply(&mut s, &setup.targets, value)?;
        }
        Ok(s)
    }
}

/// A condition's planned simulations.
#[derive(Clone, Debug)]
pub struct PlannedCondition {
    /// Name.
    pub name: String,
    /// Changes against the base.
    pub changes: Vec<Change>,
    /// Whether it was observed (otherwise a candidate for the next measurement).
    pub observed: bool,
    /// Radii of its observed profiles, which define the profile bands.
    pub profile_radii: Option<Vec<f64>>,
    /// Jobs at the calibrated optimum with the effects off.
    pub replicates: Vec<usize>,
    /// Per model: the coded points and their jobs (design and replicates).
    pub runs: Vec<Vec<(Vec<f64>, usize)>>,
    /// Per model: which seed each of its runs used (`designs.csv` shows it); `None` without
    /// replicates.
    pub run_seeds: Vec<Option<RunSeeds>>,
}

impl PlannedCondition {
    /// The jobs of each distinct coded point of model `model` (its seeds and replicates at that
    /// point together), in the order the plan lists them.
    pub fn points(&self, model: usize) -> Vec<Vec<usize>> {
        let mut out: Vec<(&[f64], Vec<usize>)> = Vec::new();
        for (x, j) in self.runs.get(model).into_iter().flatten() {
            match out
                .iter_mut()
                .find(|(k, _)| k.iter().map(|v| v.to_bits()).eq(x.iter().map(|v| v.to_bits())))
            {
                Some((_, jobs)) => jobs.push(*j),
                None => out.push((x, vec![*j])),
            }
        }
        out.into_iter().map(|(_, jobs)| jobs).collect()
    }
}

/// Which seed each run of a model used: its runs at the origin with the replicate seeds `seed`,
/// `seed + 1`, …, and the design seed of every design run.
///
/// Every design point runs with the same design seeds, but the runs are independent piles all
/// the same: a seed's deviation does not carry from one design point to another (see
/// [`crate::analysis`]), so nothing is corrected per seed.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSeeds {
    /// Every origin run, one per replicate seed: `replicates[r]` ran with `seed + r`.
    pub replicates: Vec<usize>,
    /// The design seed (index `r`) of each of the model's runs with one, origin runs included.
    pub design_seed_of: BTreeMap<usize, usize>,
}

impl RunSeeds {
    /// The design seed index of job `j`, or `None` for a replicate that is not a design seed's.
    pub fn design_seed(&self, j: usize) -> Option<usize> {
        self.design_seed_of.get(&j).copied()
    }
}

/// Every simulation of a diagnosis (the jobs themselves are in a [`JobList`]).
pub struct Plan {
    /// The conditions.
    pub conditions: Vec<PlannedCondition>,
    /// The models.
    pub models: Vec<ModelDef>,
}

/// A condition to plan for.
#[derive(Clone, Debug)]
pub struct ConditionInput {
    /// Name.
    pub name: String,
    /// Changes.
    pub changes: Vec<Change>,
    /// Observed (or a candidate).
    pub observed: bool,
    /// Observed profile radii.
    pub profile_radii: Option<Vec<f64>>,
}

/// Collects jobs, sharing identical scenarios.
#[derive(Default)]
pub struct JobList {
    /// The jobs.
    pub jobs: Vec<PileJob>,
    index: HashMap<String, usize>,
}

impl JobList {
    /// Adds a job (or finds the identical one); returns its index.
    pub fn add(&mut self, label: String, scenario: Scenario) -> Result<usize> {
        let job = simulate::job(label, scenario)?;
        if let Some(&i) = self.index.get(&job.key) {
            return Ok(i);
        }
        self.index.insert(job.key.clone(), self.jobs.len());
        self.jobs.push(job);
        Ok(self.jobs.len() - 1)
    }
}

impl Plan {
    /// Plans every model at every condition into `jobs`.
    pub fn new(setup: &Setup, inputs: &[ConditionInput], jobs: &mut JobList) -> Result<Self> {
        let models = setup.models();
        let seed = setup.config.design.seed;
        let replicates = setup.config.design.replicates;
        let design_seeds = setup.config.design.seeds.max(1);
        let null = &models[0];
        let mut conditions = Vec::new();
        let record = |replicates: &[usize], mine: &[(Vec<f64>, usize, Option<usize>)]| {
            (!replicates.is_empty()).then(|| RunSeeds {
                replicates: replicates.to_vec(),
                design_seed_of: mine.iter().filter_map(|&(_, j, r)| Some((j, r?))).collect(),
            })
        };
        for input in inputs {
            let scenario = setup.condition_scenario(&input.name, &input.changes)?;
            let origin = null.origin(setup);
            let mut reps = Vec::new();
            for r in 0..replicates {
                let s = null.scenario(setup, &scenario, &origin, seed + r as u64)?;
                reps.push(jobs.add(format!("{} optimum #{}", input.name, r + 1), s)?);
            }
            let mut runs = Vec::new();
            let mut run_seeds = Vec::new();
            for m in &models {
                // (point, job, design seed index; `None` for a replicate of no design seed)
                let mut mine = Vec::new();
                for r in 0..design_seeds {
                    for x in m.design(setup) {
                        let s = m.scenario(setup, &scenario, &x, seed + r as u64).with_context(
                            || format!("condition `{}`, model {}", input.name, m.name),
                        )?;
                        let label = if r == 0 {
                            format!("{} {} {:?}", input.name, m.name, x)
                        } else {
                            format!("{} {} {:?} seed {}", input.name, m.name, x, r + 1)
                        };
                        mine.push((x, jobs.add(label, s)?, Some(r)));
                    }
                }
                let switch = m.effect.is_some_and(|i| !setup.effects[i].has_parameter());
                let o = m.origin(setup);
                let own_reps = if switch {
                    // The effect is on everywhere in this model: its own replicates.
                    let mut own = Vec::new();
                    for r in 0..replicates {
                        let s = m.scenario(setup, &scenario, &o, seed + r as u64)?;
                        let label = format!("{} {} optimum #{}", input.name, m.name, r + 1);
                        own.push(jobs.add(label, s)?);
                    }
                    own
                } else {
                    reps.clone()
                };
                // The origin run of a design seed is that seed's design point at the origin; the
                // other replicates belong to no design seed.
                mine.extend(
                    own_reps
                        .iter()
                        .enumerate()
                        .map(|(r, &j)| (o.clone(), j, (r < design_seeds).then_some(r))),
                );
                // A design point that coincides with a replicate is one run, counted once.
                mine.sort_by_key(|(_, j, _)| *j);
                mine.dedup_by_key(|(_, j, _)| *j);
                run_seeds.push(record(&own_reps, &mine));
                runs.push(mine.into_iter().map(|(x, j, _)| (x, j)).collect());
            }
            conditions.push(PlannedCondition {
                name: input.name.clone(),
                changes: input.changes.clone(),
                observed: input.observed,
                profile_radii: input.profile_radii.clone(),
                replicates: reps,
                runs,
                run_seeds,
            });
        }
        Ok(Self { conditions, models })
    }
}

/// What the diagnosis reads from one settled pile (SI; angles in radians).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PileValues {
    /// The image angle of each silhouette azimuth.
    pub azimuth_angles: Vec<f64>,
    /// Their mean: the pile's angle; `None` when no silhouette could be measured.
    pub angle: Option<f64>,
    /// Why the pile has no image angle (its other observables come from the engine and stand).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unmeasured: Option<String>,
    /// The geometric angle from the surface spheres, where it could be measured.
    pub geometric_angle: Option<f64>,
    /// Pile height above the plate.
    pub height: f64,
    /// Radius holding 95 % of the mass on the plate.
    pub base_radius: f64,
    /// Mass on the plate.
    pub mass: f64,
    /// The funnel's discharge time (s), where the rig has a funnel (absent from values cached
    /// before engine revision 6).
    #[serde(default)]
    pub discharge_time: Option<f64>,
    /// Radial bin centres of the profile.
    pub profile_radii: Vec<f64>,
    /// Profile heights per azimuth sector.
    pub profile_heights: Vec<Vec<f64>>,
    /// The pile reached the funnel outlet (or clogged it).
    pub blocked: bool,
    /// Whether the settle criterion ended the run.
    pub settled: bool,
    /// Wall time of the simulation (s).
    pub wall_s: f64,
}

impl PileValues {
    /// Measures a finished run (silhouettes through dem-repose, observables from the engine).
    /// A pile whose silhouettes cannot be measured keeps its engine observables and says why it
    /// has no angle; only a missing pile or an unreadable store is an error.
    pub fn measure(
        job: &PileJob,
        result: &RunResult,
        dir: &Path,
        m: &MeasurementConfig,
    ) -> Result<Self> {
        let pile = result.pile.as_ref().context("the run has no pile")?;
        // The engine's observables stand whether or not the silhouettes can be measured.
        let mut values = Self {
            azimuth_angles: Vec::new(),
            angle: None,
            unmeasured: None,
            geometric_angle: None,
            height: pile.pile_height,
            base_radius: pile.base_radius,
            mass: pile.mass_on_plate,
            discharge_time: result.discharge.as_ref().map(|d| d.discharge_time),
            profile_radii: pile.profile_radii.clone(),
            profile_heights: pile.profile_heights.clone(),
            blocked: pile.mass_in_funnel > 0.0,
            settled: result.settled,
            wall_s: result.wall_s,
        };
        match simulate::measure(job, result, dir, m, None) {
            Ok(outcome) => {
                values.azimuth_angles =
                    outcome.azimuth_angles_deg.iter().map(|a| a.to_radians()).collect();
                values.angle = Some(outcome.image_angle_deg.to_radians());
                values.geometric_angle = outcome.geometric_angle_deg.map(f64::to_radians);
                values.blocked = outcome.blocked;
            }
            Err(dem_calibrate::Error::Unmeasurable(why)) => values.unmeasured = Some(why),
            Err(e) => return Err(e.into()),
        }
        Ok(values)
    }

    /// The azimuth-mean profile.
    pub fn mean_profile(&self) -> Vec<f64> {
        let n = self.profile_heights.len().max(1) as f64;
        (0..self.profile_radii.len())
            .map(|k| {
                self.profile_heights.iter().map(|h| h.get(k).copied().unwrap_or(0.0)).sum::<f64>()
                    / n
            })
            .collect()
    }

    /// The mean profile interpolated at `radii` (linear; 0 beyond the last bin, the centre bin's
    /// value inside the first).
    pub fn profile_at(&self, radii: &[f64]) -> Vec<f64> {
        let mean = self.mean_profile();
        let r = &self.profile_radii;
        radii
            .iter()
            .map(|&x| {
                if r.is_empty() {
                    return 0.0;
                }
                if x <= r[0] {
                    return mean[0];
                }
                match r.windows(2).position(|w| x >= w[0] && x <= w[1]) {
                    Some(k) => {
                        let t = (x - r[k]) / (r[k + 1] - r[k]);
                        mean[k] * (1.0 - t) + mean[k + 1] * t
                    }
                    None => 0.0,
                }
            })
            .collect()
    }

    /// The value of an observable; profile bands over `radii` (default: the engine's bins).
    pub fn value(&self, o: Observable, radii: Option<&[f64]>) -> Option<f64> {
        let band = |k: usize| {
            let r = radii.unwrap_or(&self.profile_radii);
            band_means(r, &self.profile_at(r))[k]
        };
        match o {
            Observable::Angle => self.angle,
            Observable::Height => Some(self.height),
            Observable::BaseRadius => Some(self.base_radius),
            Observable::Mass => Some(self.mass),
            Observable::ProfileApex => band(0),
            Observable::ProfileFlank => band(1),
            Observable::ProfileToe => band(2),
            Observable::DischargeTime => self.discharge_time,
        }
    }
}

/// The file a pile's values are cached in, per measurement setting.
fn values_file(store: &Store, job: &PileJob, m: &MeasurementConfig) -> Result<PathBuf> {
    let key = Store::key_of(&(m.azimuths, m.image_width_px, m.band))?;
    Ok(store.dir(&job.key).join(format!("diagnose-values-{}.json", &key[..12])))
}

/// Runs every job not in the store through `runner`, then measures every pile here, `workers`
/// at once, from its final state in the store (the values cached beside the run). A runner's dry
/// run is an [`Error::DryRun`].
pub fn run_and_measure(
    store: &Store,
    jobs: &[PileJob],
    runner: &dyn JobRunner,
    workers: usize,
    m: &MeasurementConfig,
) -> Result<Vec<PileValues>> {
    use rayon::prelude::*;
    let results = runner
        .run(store, jobs)?
        .ok_or_else(|| Error::DryRun(format!("{} diagnosis piles", jobs.len())))?;
    if results.len() != jobs.len() {
        bail!("the runner gave {} results for {} piles", results.len(), jobs.len());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workers.max(1))
        .build()
        .context("starting the measurement workers")?;
    let bar = dem_calibrate::progress::Meter::new(
        "measure",
        "piles measured",
        jobs.len() as u64,
        "{prefix:>12} [{bar:40}] {pos}/{len} piles, ETA {eta}",
    );
    let values: Vec<Result<PileValues>> = pool.install(|| {
        jobs.par_iter()
            .zip(&results)
            .map(|(job, result)| {
                let cache = values_file(store, job, m)?;
                if let Ok(bytes) = std::fs::read(&cache)
                    && let Ok(v) = serde_json::from_slice::<PileValues>(&bytes)
                {
                    bar.inc(1);
                    return Ok(v);
                }
                let v = PileValues::measure(job, result, &store.dir(&job.key), m).with_context(
                    || format!("{} ({})", job.label, store.dir(&job.key).display()),
                )?;
                let tmp = cache.with_extension("json.tmp");
                let bytes =
                    serde_json::to_vec(&v).with_context(|| format!("writing {}", tmp.display()))?;
                std::fs::write(&tmp, bytes)
                    .with_context(|| format!("writing {}", tmp.display()))?;
                std::fs::rename(&tmp, &cache)
                    .with_context(|| format!("writing {}", cache.display()))?;
                bar.inc(1);
                Ok(v)
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut out = Vec::new();
    let mut failures = Vec::new();
    for (job, v) in jobs.iter().zip(values) {
        match v {
            Ok(v) => out.push(v),
            Err(e) => failures.push(format!("{}: {}", job.label, chain(&e))),
        }
    }
    if !failures.is_empty() {
        return Err(Error::Unmeasured { failures });
    }
    Ok(out)
}
