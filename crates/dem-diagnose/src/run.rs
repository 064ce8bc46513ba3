//! Running a diagnosis of an observations file end to end.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Context, Result, bail};

use crate::analysis::{Diagnosis, diagnose};
use crate::config::DiagnoseConfig;
use crate::pipeline::{ConditionInput, JobList, PileValues, Plan, Setup, run_and_measure};
use crate::surfaces::Surfaces;
use dem_calibrate::observations::{self, Observable, Observations};
use dem_calibrate::{JobRunner, Store};

/// What a diagnosis reads besides its observations, and how it measures.
#[derive(Clone, Debug)]
pub struct Options {
    /// The diagnosis configuration file (its directory resolves the base scenario's path).
    pub config: PathBuf,
    /// A calibrate `summary.json` whose optimum replaces the configured calibrated values.
    pub calibration: Option<PathBuf>,
    /// Piles measured at once on this machine, once the runner has finished them (the
    /// simulations run where the runner runs them).
    pub measure_workers: usize,
}

/// A diagnosis and what its report shows beside it: each stage's result.
pub struct Diagnosed {
    /// The configuration set up against its base scenario, with the effects resolved.
    pub setup: Setup,
    /// The observations diagnosed.
    pub observations: Observations,
    /// Every simulation, by condition and model.
    pub plan: Plan,
    /// What was read from each settled pile, in job order.
    pub piles: Vec<PileValues>,
    /// The diagnosis (`summary.json`).
    pub diagnosis: Diagnosis,
    /// Wall time from the start to the diagnosis (s).
    pub wall_s: f64,
}

/// Reads a configuration and applies a calibrate summary's optimum to it.
pub fn load_config(options: &Options) -> Result<DiagnoseConfig> {
    let mut config = DiagnoseConfig::load(&options.config)?;
    if let Some(path) = &options.calibration {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the calibration summary {}", path.display()))?;
        let summary: dem_calibrate::Calibration = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a calibrate summary.json", path.display()))?;
        for c in &mut config.calibrated {
            let Some(&v) = summary.optimum.actual.get(&c.name) else {
                bail!(
                    "{}: the optimum has no factor `{}` (the configuration's calibrated name)",
                    path.display(),
                    c.name
                );
            };
            c.value = v;
        }
    }
    Ok(config)
}

/// The conditions to plan: the observed ones, then the candidates not already observed.
pub fn inputs(config: &DiagnoseConfig, obs: &Observations) -> Vec<ConditionInput> {
    let mut out: Vec<ConditionInput> = obs
        .conditions
        .iter()
        .map(|c| ConditionInput {
            name: c.name.clone(),
            changes: c.changes.clone(),
            observed: true,
            profile_radii: c.profile_radii.clone(),
        })
        .collect();
    for c in &config.candidates {
        if !out.iter().any(|o| o.name == c.name) {
            out.push(ConditionInput {
                name: c.name.clone(),
                changes: c.changes.clone(),
                observed: false,
                profile_radii: None,
            });
        }
    }
    out
}

/// Checks that the base scenario can express every condition: each observed one (errors name
/// the observations file, the condition and the change) and each candidate of the configuration
/// (errors name the configuration file and the candidate).
pub fn check_conditions(setup: &Setup, obs: &Observations, config_path: &Path) -> Result<()> {
    let file = obs.path.as_ref().map_or_else(|| obs.name.clone(), |p| p.display().to_string());
    for c in &obs.conditions {
        let scenario =
            setup.condition_scenario(&c.name, &c.changes).with_context(|| file.clone())?;
        let has_funnel = matches!(
            scenario.rig,
            dem_integrator::scenario::RigSpec::Repose { funnel: Some(_), .. }
        );
        if c.values.contains_key(&Observable::DischargeTime) && !has_funnel {
            bail!(
                "{file}: condition `{}` gives a discharge_time, but its rig has no funnel: the \
                 engine measures a discharge only through a funnel's outlet",
                c.name
            );
        }
    }
    for c in &setup.config.candidates {
        setup
            .condition_scenario(&c.name, &c.changes)
            .with_context(|| format!("{}, field `candidates`", config_path.display()))?;
    }
    Ok(())
}

/// Diagnoses an observations file: its conditions planned against the configuration's models
/// (observations → plan), the piles simulated into `store` and measured, their surrogates fitted,
/// the parameters refitted and the models ranked (fits → diagnosis). The piles the store lacks
/// run through `runner`; they are measured here. Writes nothing but the store; the report is the
/// caller's. A runner's dry run is an [`crate::Error::DryRun`].
pub fn diagnose_file(
    options: &Options,
    observations_path: &Path,
    runner: &dyn JobRunner,
    store: &Store,
) -> Result<Diagnosed> {
    let started = Instant::now();
    // Observations and plan: everything that can be refused is, before anything is simulated.
    let config = load_config(options)?;
    let obs = observations::load(observations_path)?;
    let setup = Setup::new(config, &options.config)?;
    check_conditions(&setup, &obs, &options.config)?;
    let mut jobs = JobList::default();
    let plan = Plan::new(&setup, &inputs(&setup.config, &obs), &mut jobs)?;
    let stored = jobs.jobs.iter().filter(|j| store.contains(&j.key)).count();
    eprintln!(
        "diagnose {} on {}: {} conditions ({} observed) × {} models = {} simulations, {} already in the store; {}",
        setup.config.name,
        obs.name,
        plan.conditions.len(),
        obs.conditions.len(),
        plan.models.len(),
        jobs.jobs.len(),
        stored,
        runner.describe()
    );
    // Piles: simulated where the runner runs them, measured here.
    let piles = run_and_measure(
        store,
        &jobs.jobs,
        runner,
        options.measure_workers,
        &setup.config.measurement,
    )?;
    // Surrogates, then the fits and the diagnosis on them.
    let surfaces = Surfaces::fit(&setup, &plan, &piles);
    let diagnosis = diagnose(&setup, &plan, &surfaces, &obs, jobs.jobs.len())?;
    let wall_s = started.elapsed().as_secs_f64();
    Ok(Diagnosed { setup, observations: obs, plan, piles, diagnosis, wall_s })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mock;
    use crate::mock::TestResult;
    use dem_calibrate::observations::{check, parse};

    /// A calibrate `summary.json`, read as the typed `Calibration`, sets the calibrated values to
    /// its optimum (the study's Table 4 analysed by the library and written as `calibrate` writes
    /// it); a file that is not one is named.
    #[test]
    fn a_calibration_summary_sets_the_calibrated_values() -> TestResult<()> {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
        let config_path = &data.join("calibration/default.ron");
        let config = dem_calibrate::CalibrationConfig::load(config_path)?;
        let table4 = data.join("table4.csv");
        let responses = dem_calibrate::read_responses(&config, &table4)?;
        let calibration =
            dem_calibrate::analyse_responses(&config, config_path, &responses, &table4)?;
        let dir = std::env::temp_dir().join(format!("diagnose-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let summary = dir.join("summary.json");
        std::fs::write(&summary, serde_json::to_string_pretty(&calibration)?)?;
        let options = Options {
            config: data.join("diagnose/study.ron"),
            calibration: Some(summary.clone()),
            measure_workers: 1,
        };
        let loaded = load_config(&options)?;
        assert_eq!(loaded.calibrated.len(), 3);
        for c in &loaded.calibrated {
            assert_eq!(Some(&c.value), calibration.optimum.actual.get(&c.name), "{}", c.name);
        }
        std::fs::write(&summary, "{\"optimum\": 3}")?;
        let e = load_config(&options)
            .map(|_| ())
            .map_err(|e| dem_calibrate::error::chain(&e))
            .unwrap_err();
        assert!(e.contains("not a calibrate summary.json"), "{e}");
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    fn observations(changes: &str) -> TestResult<Observations> {
        let text = format!(
            "ObservationsFile(name: \"t\", conditions: [(name: \"odd\", changes: [{changes}], \
             measured: (angle: Summary(unit: \"deg\", mean: 40.0, sd: 1.0, n: 3)))])"
        );
        let mut obs = check(&parse(&text, "odd.ron")?, Path::new("."))?;
        obs.path = Some(PathBuf::from("odd.ron"));
        Ok(obs)
    }

    fn error(setup: &Setup, changes: &str) -> TestResult<String> {
        let obs = observations(changes)?;
        Ok(match check_conditions(setup, &obs, Path::new(mock::CONFIG_PATH)) {
            Ok(()) => String::new(),
            Err(e) => dem_calibrate::error::chain(&e),
        })
    }

    #[test]
    fn conditions_the_scenario_cannot_express_are_named() -> TestResult<()> {
        let setup = mock::setup_from(mock::CONFIG)?;
        assert_eq!(error(&setup, "OutletHeight(0.1)")?, "");
        for (changes, says) in [
            // A pair of materials the scenario does not have.
            (r#"Friction("stalk", "glass", 0.4)"#, "no pair (stalk, glass)"),
            // A field that does not exist.
            (r#"Set(path: "rig.outlet_heigth", value: 0.1)"#, "no field `outlet_heigth`"),
            // A drop height once the funnel is gone.
            ("Rig(LiftedCylinder(diameter: 0.08, height: 0.1)), OutletHeight(0.05)", "no funnel"),
            // A value of the wrong type for its field.
            (r#"Set(path: "factory.count", value: "many")"#, "valid scenario"),
        ] {
            let e = error(&setup, changes)?;
            assert!(e.starts_with("odd.ron: condition `odd`: change"), "{changes}: {e}");
            assert!(e.contains(says), "{changes}: {e}");
        }
        Ok(())
    }

    #[test]
    fn a_discharge_time_needs_a_funnel() -> TestResult<()> {
        let setup = mock::setup_from(mock::CONFIG)?;
        let timed = |changes: &str| -> TestResult<String> {
            let text = format!(
                "ObservationsFile(name: \"t\", conditions: [(name: \"odd\", changes: [{changes}], \
                 measured: (discharge_time: Values(unit: \"ms\", values: [120.0, 130.0])))])"
            );
            let mut obs = check(&parse(&text, "odd.ron")?, Path::new("."))?;
            obs.path = Some(PathBuf::from("odd.ron"));
            let c = &obs.conditions[0];
            // Read in SI and compared like any other observable.
            assert!((c.values[&Observable::DischargeTime].mean - 0.125).abs() < 1e-15);
            Ok(match check_conditions(&setup, &obs, Path::new(mock::CONFIG_PATH)) {
                Ok(()) => String::new(),
                Err(e) => dem_calibrate::error::chain(&e),
            })
        };
        assert_eq!(timed("OutletHeight(0.1)")?, "");
        let e = timed("Rig(LiftedCylinder(diameter: 0.08, height: 0.1))")?;
        assert!(e.starts_with("odd.ron: condition `odd` gives a discharge_time"), "{e}");
        assert!(e.contains("no funnel"), "{e}");
        Ok(())
    }

    #[test]
    fn candidates_the_scenario_cannot_express_name_the_configuration() -> TestResult<()> {
        let text = mock::CONFIG.replace(
            "effects: [",
            r#"candidates: [(name: "wet", changes: [Cohesion("stalk", "clay", 100.0)])], effects: ["#,
        );
        let setup = mock::setup_from(&text)?;
        let e = error(&setup, "")?;
        assert!(e.contains("mock.ron, field `candidates`: condition `wet`"), "{e}");
        assert!(e.contains("no pair (stalk, clay)"), "{e}");
        Ok(())
    }
}
