//! Test support: a small diagnosis on the quick-profile scenario whose piles are not simulated
//! but computed from a known formula, so that the whole statistical half (surrogates, budget,
//! ranking, findings) runs in milliseconds.
//!
//! The formula (SI): the null model's angle is `0.60 + 0.03·i + 0.05·c` and its height
//! `0.030 + 0.001·i + 0.002·c` at condition `i` and coded calibrated parameter `c`; an effect at
//! strength `s` (0 = off, 1 = strongest) adds its signature: cohesion `0.08·s·(1 + 0.5·i)` to the
//! angle and `0.006·s` to the height, wall friction `0.06·s·(1 − 0.4·i)` to the angle and
//! `−0.002·s·i` to the height. Replicates scatter by ±0.004 rad and ±0.2 mm.

use std::path::Path;

use crate::error::{Context, Result};

use crate::analysis::{Diagnosis, diagnose};
use crate::config::DiagnoseConfig;
use crate::pipeline::{ConditionInput, JobList, PileValues, Plan, Setup};
use crate::run::inputs;
use crate::surfaces::Surfaces;
use dem_calibrate::observations::{Observations, check, parse};

/// A test's result: any error fails it with its message.
pub type TestResult<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

/// The mock diagnosis: c refitted beside each of two effects, three levels each.
pub const CONFIG: &str = r#"(
    name: "mock",
    scenario: "../calibration/quick.scenario.ron",
    calibrated: [(name: "c", parameter: RollingFriction("stalk", "stalk"), value: 0.3, bounds: (0.1, 0.5), design_range: (0.1, 0.5))],
    effects: [(effect: cohesion), (effect: wall_friction)],
    design: (calibrated_levels: 3, effect_levels: 3, refit_calibrated_with_effects: true, replicates: 3, seed: 1),
    measurement: (azimuths: 4, image_width_px: 200, band: (0.2, 0.8)),
)"#;

/// The path the mock configuration is read as (its scenario is relative to it).
pub const CONFIG_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/diagnose/mock.ron");

/// The changes of condition `i` (the plate diameter, so that every condition is its own
/// scenario).
pub fn changes(i: usize) -> String {
    if i == 0 { String::new() } else { format!("PlateDiameter({})", 0.12 + 0.02 * i as f64) }
}

/// The mock setup from configuration text.
pub fn setup_from(text: &str) -> Result<Setup> {
    let config: DiagnoseConfig = dem_calibrate::ron_file::parse(
        text,
        "mock.ron",
        &dem_calibrate::ron_file::implicit_some(),
    )?;
    config.check()?;
    Setup::new(config, Path::new(CONFIG_PATH))
}

/// Angle and height of a pile by the formula of the module docs.
pub fn formula(i: usize, c: f64, effect: Option<(&str, f64)>) -> (f64, f64) {
    let i = i as f64;
    let mut angle = 0.60 + 0.03 * i + 0.05 * c;
    let mut height = 0.030 + 0.001 * i + 0.002 * c;
    match effect {
        Some(("cohesion", s)) => {
            angle += 0.08 * s * (1.0 + 0.5 * i);
            height += 0.006 * s;
        }
        Some(("wall_friction", s)) => {
            angle += 0.06 * s * (1.0 - 0.4 * i);
            height -= 0.002 * s * i;
        }
        _ => {}
    }
    (angle, height)
}

fn pile(angle: f64, height: f64) -> PileValues {
    PileValues {
        azimuth_angles: vec![angle; 4],
        angle: Some(angle),
        unmeasured: None,
        geometric_angle: None,
        height,
        base_radius: 0.05,
        mass: 0.01,
        discharge_time: None,
        profile_radii: Vec::new(),
        profile_heights: Vec::new(),
        blocked: false,
        settled: true,
        wall_s: 0.0,
    }
}

/// The piles of every job of a plan, by the formula.
pub fn values(setup: &Setup, plan: &Plan, jobs: usize) -> Result<Vec<PileValues>> {
    let mut out: Vec<Option<PileValues>> = vec![None; jobs];
    for (i, c) in plan.conditions.iter().enumerate() {
        for (m, runs) in plan.models.iter().zip(&c.runs) {
            let k = if m.calibrated { setup.free.len() } else { 0 };
            for (x, j) in runs {
                let effect = m.effect.map(|_| (m.name.as_str(), 0.5 * (x[k] + 1.0)));
                let (angle, height) = formula(i, x[0], effect);
                out[*j] = Some(pile(angle, height));
            }
        }
        for (r, &j) in c.replicates.iter().enumerate() {
            let (angle, height) = formula(i, setup.optimum_coded()[0], None);
            let sign = [0.0, 1.0, -1.0][r % 3];
            out[j] = Some(pile(angle + sign * 0.004, height + sign * 0.0002));
        }
    }
    out.into_iter().collect::<Option<Vec<_>>>().context("a job without a pile")
}

/// An observations file: `(condition, [(observable field, RON quantity)])`.
pub fn observations(conditions: &[(usize, Vec<(&str, String)>)]) -> Result<Observations> {
    let mut text = String::from("ObservationsFile(name: \"mock\", conditions: [\n");
    for (i, measured) in conditions {
        let fields: Vec<String> = measured.iter().map(|(k, v)| format!("{k}: {v}")).collect();
        text.push_str(&format!(
            "    (name: \"c{i}\", changes: [{}], measured: ({})),\n",
            changes(*i),
            fields.join(", ")
        ));
    }
    text.push_str("])\n");
    Ok(check(&parse(&text, "mock-observations.ron")?, Path::new("."))?)
}

/// Plans the diagnosis of `obs` and "simulates" every job by the formula: the plan, the number
/// of jobs and their piles.
pub fn planned(setup: &Setup, obs: &Observations) -> Result<(Plan, usize, Vec<PileValues>)> {
    let mut jobs = JobList::default();
    let planned: Vec<ConditionInput> = inputs(&setup.config, obs);
    let plan = Plan::new(setup, &planned, &mut jobs)?;
    let values = values(setup, &plan, jobs.jobs.len())?;
    Ok((plan, jobs.jobs.len(), values))
}

/// Plans, "simulates" by the formula and diagnoses `obs`.
pub fn diagnosis(setup: &Setup, obs: &Observations) -> Result<Diagnosis> {
    let (plan, jobs, values) = planned(setup, obs)?;
    let surfaces = Surfaces::fit(setup, &plan, &values);
    diagnose(setup, &plan, &surfaces, obs, jobs)
}

/// A summary quantity (mean, sd, 4 repeats) in SI.
pub fn summary(unit: &str, mean: f64, sd: f64) -> String {
    format!("Summary(unit: \"{unit}\", mean: {mean}, sd: {sd}, n: 4)")
}

/// What condition `i` measures when cohesion is on at half strength and c at coded 0.2:
/// the angle, and the height too when `height`.
pub fn measured(i: usize, height: bool) -> (usize, Vec<(&'static str, String)>) {
    let (a, h) = formula(i, 0.2, Some(("cohesion", 0.5)));
    let mut m = vec![("angle", summary("rad", a, 0.004))];
    if height {
        m.push(("height", summary("m", h, 0.0002)));
    }
    (i, m)
}

/// The mock setup and three conditions measured with cohesion on (`measured`).
pub fn three_conditions(height: bool) -> Result<(Setup, Observations)> {
    let setup = setup_from(CONFIG)?;
    let obs = observations(&(0..3).map(|i| measured(i, height)).collect::<Vec<_>>())?;
    Ok((setup, obs))
}
