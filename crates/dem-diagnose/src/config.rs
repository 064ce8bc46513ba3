//! The diagnosis configuration: the calibrated model, which effects to try, how to design their
//! simulations, where to look for the next measurement, and (for `--selftest`) how to make
//! synthetic physical tests. Every field is documented in `data/diagnose/study.ron` and
//! `data/diagnose/selftest.ron`; this module is the schema.

use std::path::{Path, PathBuf};

use crate::error::{Result, bail};
use serde::{Deserialize, Serialize};

use crate::effects::EffectKind;
use dem_calibrate::changes::Change;
use dem_calibrate::config::{MeasurementConfig, Parameter};

/// A diagnosis configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiagnoseConfig {
    /// Name; output goes to `target/diagnose/<name>/` unless `--out` is given.
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// The base scenario (relative to this file), before the calibrated values are set.
    pub scenario: PathBuf,
    /// The calibrated parameters: set to their optimum in the base scenario; those with a
    /// `design_range` are refitted.
    pub calibrated: Vec<Calibrated>,
    /// The effects to try (default: those of [`EffectKind::by_default`], the library's first
    /// six, with their default ranges; the others are tried only when listed).
    #[serde(default = "default_effects")]
    pub effects: Vec<EffectChoice>,
    /// How the simulations are designed.
    pub design: DesignSettings,
    /// How simulated piles are measured (silhouettes through dem-repose).
    pub measurement: MeasurementConfig,
    /// Conditions not (yet) tested, searched for the next measurement.
    #[serde(default)]
    pub candidates: Vec<CandidateSpec>,
    /// Instrument uncertainties assumed for a measurement not yet made.
    #[serde(default)]
    pub expected_uncertainty: ExpectedUncertainty,
    /// The self-test (only in a self-test configuration).
    #[serde(default)]
    pub selftest: Option<SelftestSpec>,
}

fn default_effects() -> Vec<EffectChoice> {
    EffectKind::ALL
        .into_iter()
        .filter(|k| k.by_default())
        .map(|effect| EffectChoice { effect, range: None })
        .collect()
}

/// A calibrated parameter.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibrated {
    /// Name in reports (`c`).
    pub name: String,
    /// The scenario parameter it is.
    pub parameter: Parameter,
    /// The calibrated optimum.
    pub value: f64,
    /// The calibration's box `(low, high)`.
    pub bounds: (f64, f64),
    /// The range the refit may explore (coded ±1 of its design); `None` keeps the parameter at
    /// its optimum.
    #[serde(default)]
    pub design_range: Option<(f64, f64)>,
}

impl Calibrated {
    /// Actual value of a coded level.
    pub fn actual(&self, coded: f64) -> f64 {
        let (lo, hi) = self.design_range.unwrap_or((self.value, self.value));
        0.5 * (lo + hi) + 0.5 * coded * (hi - lo)
    }

    /// Coded level of an actual value (0 without a design range).
    pub fn coded(&self, actual: f64) -> f64 {
        match self.design_range {
            Some((lo, hi)) => (2.0 * actual - lo - hi) / (hi - lo),
            None => 0.0,
        }
    }
}

/// An effect to try.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffectChoice {
    /// Which effect (`cohesion`, `elongation`, `polydispersity`, `film`, `rolling_model`,
    /// `wall_friction`, `shortening`, `hollow`, `film_resolution`, `pile_size`,
    /// `rolling_lever`; see [`crate::effects`]).
    pub effect: EffectKind,
    /// `(off, max)` instead of the library's default range (`max` may lie below `off`, e.g.
    /// `elongation` towards shorter straws; a switch's `max` is its on value, which only
    /// `hollow` reads).
    #[serde(default)]
    pub range: Option<(f64, f64)>,
}

/// The simulation design.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSettings {
    /// Levels of each refitted calibrated parameter (2 or 3).
    pub calibrated_levels: usize,
    /// Levels of each effect parameter (2: off and max; 3: off, middle, max). Two levels make
    /// each surrogate a straight line in the effect's strength: an effect whose response bends
    /// (cohesion raises the default's pile steeply at first and then flattens) is then fitted
    /// at the wrong strength, as the study-table4 diagnosis showed (VALIDATION K16); take
    /// three unless the response is known to be linear over the range.
    pub effect_levels: usize,
    /// Whether the calibrated parameters are refitted beside each effect's (a full factorial
    /// over both), or held at their optimum in the effects' designs.
    pub refit_calibrated_with_effects: bool,
    /// Simulations at the calibrated optimum (effects off) per condition, with different seeds:
    /// their scatter is the stochastic part of the budget and the surrogates' pure error.
    pub replicates: usize,
    /// Seed of every design simulation; replicate `r` uses `seed + r`. (The same seed at every
    /// design point does not make the differences between points less noisy: a pile's seed
    /// deviation does not carry from one point to another, see [`crate::analysis`].)
    pub seed: u64,
    /// Seeds each design point runs with: `seed`, `seed + 1`, … (default 1); two halve the
    /// surrogates' variance from seed scatter at twice the designs' cost.
    #[serde(default = "one")]
    pub seeds: usize,
}

fn one() -> usize {
    1
}

/// A condition for the next-measurement search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CandidateSpec {
    /// Name.
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Changes against the base scenario.
    #[serde(default)]
    pub changes: Vec<Change>,
}

/// Instrument uncertainties assumed for measurements not yet made (SI).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectedUncertainty {
    /// Repeats a new test would have.
    pub repeats: usize,
    /// Angle (rad) per repeat.
    pub angle: f64,
    /// Lengths (m) per repeat.
    pub length: f64,
    /// Mass (kg) per repeat.
    pub mass: f64,
    /// Discharge time (s) per repeat.
    #[serde(default = "default_time_uncertainty")]
    pub time: f64,
}

/// 5 ms per discharge time: a 240 frame/s slow-motion video read to about a frame at each end.
fn default_time_uncertainty() -> f64 {
    5e-3
}

impl Default for ExpectedUncertainty {
    /// Three repeats; 1° per angle (the scatter of repeated funnel tests, peer-runs.md), 1 mm per
    /// length, 0.1 g per weighing, 5 ms per discharge time.
    fn default() -> Self {
        Self {
            repeats: 3,
            angle: 1f64.to_radians(),
            length: 1e-3,
            mass: 1e-4,
            time: default_time_uncertainty(),
        }
    }
}

/// The self-test: synthetic physical tests made by the engine with one effect on.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelftestSpec {
    /// The test conditions every case is observed at.
    pub conditions: Vec<CandidateSpec>,
    /// `--quick` sizes.
    pub quick: SelftestSize,
    /// Full sizes.
    pub full: SelftestSize,
    /// Strength of the true effect, as a fraction of its range from off (0) to max (1), drawn
    /// uniformly from this interval.
    pub strength: (f64, f64),
    /// The true calibrated parameters, drawn uniformly from this fraction of their design
    /// half-range around the optimum (the physical material need not sit at the calibration's
    /// optimum).
    pub calibrated_spread: f64,
    /// Measurement noise added to the synthetic observations (`cargo xtask observe --noise`).
    pub noise: String,
    /// What the synthetic tests measure (default: everything the engine can measure).
    #[serde(default = "every_quantity")]
    pub measure: Vec<MeasuredQuantity>,
    /// Seed of the draws and of the synthetic tests.
    pub seed: u64,
}

/// A quantity a physical test measures: a field of an observations file's `measured`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeasuredQuantity {
    /// The angle of repose per repeat and azimuth.
    Angle,
    /// The pile height.
    Height,
    /// The base radius.
    BaseRadius,
    /// The mass on the plate.
    Mass,
    /// The surface profiles h(r).
    Profiles,
    /// The funnel's discharge time.
    DischargeTime,
}

fn every_quantity() -> Vec<MeasuredQuantity> {
    use MeasuredQuantity::*;
    vec![Angle, Height, BaseRadius, Mass, Profiles, DischargeTime]
}

/// Sizes of a self-test.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelftestSize {
    /// Cases per effect.
    pub cases_per_effect: usize,
    /// Null cases (no effect).
    pub null_cases: usize,
    /// Repeats of each synthetic test.
    pub repeats: usize,
    /// Replaces `design.seeds` for this size (the designs are shared by every case, so more
    /// seeds cost the same whatever the number of cases).
    #[serde(default)]
    pub design_seeds: Option<usize>,
}

impl DiagnoseConfig {
    /// Reads and checks a configuration; errors name the file, line, column and field (a check's
    /// error at the line and column of the field it names).
    pub fn load(path: &Path) -> Result<Self> {
        Ok(dem_calibrate::ron_file::load_checked(
            path,
            "diagnosis config",
            &dem_calibrate::ron_file::implicit_some(),
            &[],
            Self::check,
        )?)
    }

    /// Checks what the types cannot.
    pub fn check(&self) -> Result<()> {
        if self.calibrated.is_empty() {
            bail!("field `calibrated`: name at least one calibrated parameter");
        }
        let free = self.calibrated.iter().filter(|c| c.design_range.is_some()).count();
        if free > 2 {
            bail!("field `calibrated`: at most two parameters can be refitted, got {free}");
        }
        for (i, c) in self.calibrated.iter().enumerate() {
            let (lo, hi) = c.bounds;
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                bail!(
                    "field `calibrated[{i}].bounds` ({}): bounds need finite low < high, got \
                     ({lo}, {hi})",
                    c.name
                );
            }
            if let Some((dlo, dhi)) = c.design_range
                && !(dlo.is_finite() && dhi.is_finite() && dlo < dhi)
            {
                bail!(
                    "field `calibrated[{i}].design_range` ({}): design_range needs finite low < \
                     high, got ({dlo}, {dhi})",
                    c.name
                );
            }
            if !c.value.is_finite() {
                bail!("field `calibrated[{i}].value` ({}): the value is not finite", c.name);
            }
        }
        let d = &self.design;
        if !(2..=3).contains(&d.calibrated_levels) {
            bail!("field `design.calibrated_levels`: must be 2 or 3, got {}", d.calibrated_levels);
        }
        if !(2..=3).contains(&d.effect_levels) {
            bail!("field `design.effect_levels`: must be 2 or 3, got {}", d.effect_levels);
        }
        if d.replicates < 2 {
            bail!("field `design.replicates`: at least 2, for the repeat scatter");
        }
        if d.seeds == 0 {
            bail!("field `design.seeds`: at least 1");
        }
        for (i, e) in self.effects.iter().enumerate() {
            if self.effects[..i].iter().any(|o| o.effect == e.effect) {
                bail!("field `effects`: {} is listed twice", e.effect.name());
            }
        }
        if let Some(s) = &self.selftest {
            if s.conditions.len() < 2 {
                bail!("field `selftest.conditions`: held-out scoring needs at least two");
            }
            if s.measure.is_empty() {
                bail!("field `selftest.measure`: the synthetic tests must measure something");
            }
            if !(0.0 <= s.strength.0 && s.strength.0 <= s.strength.1 && s.strength.1 <= 1.0) {
                bail!(
                    "field `selftest.strength`: needs 0 ≤ low ≤ high ≤ 1, got ({}, {})",
                    s.strength.0,
                    s.strength.1
                );
            }
            if !(s.calibrated_spread.is_finite() && s.calibrated_spread >= 0.0) {
                bail!(
                    "field `selftest.calibrated_spread`: needs a finite fraction ≥ 0, got {}",
                    s.calibrated_spread
                );
            }
            for (name, size) in [("quick", &s.quick), ("full", &s.full)] {
                if size.repeats == 0 {
                    bail!("field `selftest.{name}.repeats`: repeats must be ≥ 1");
                }
                if size.design_seeds == Some(0) {
                    bail!("field `selftest.{name}.design_seeds`: at least 1");
                }
            }
        }
        self.measurement.check()?;
        let u = &self.expected_uncertainty;
        if u.repeats == 0 {
            bail!("field `expected_uncertainty.repeats`: a new test needs at least 1 repeat");
        }
        for (field, value) in
            [("angle", u.angle), ("length", u.length), ("mass", u.mass), ("time", u.time)]
        {
            if !(value.is_finite() && value >= 0.0) {
                bail!(
                    "field `expected_uncertainty.{field}`: needs a finite uncertainty ≥ 0, got \
                     {value}"
                );
            }
        }
        Ok(())
    }

    /// The base scenario's path.
    pub fn scenario_path(&self, config_path: &Path) -> PathBuf {
        config_path.parent().unwrap_or(Path::new(".")).join(&self.scenario)
    }
}

#[cfg(test)]
mod tests {
    use crate::error::Context;
    use crate::mock::TestResult;

    use super::*;
    use crate::effects::Effect;
    use crate::pipeline::Setup;

    /// The study's diagnosis configuration.
    const STUDY_CONFIG_PATH: &str =
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/diagnose/study.ron");

    /// The study's configuration with its `effects: [...]` list replaced by `effects` (`""`: no
    /// list at all).
    fn study_with_effects(effects: &str) -> TestResult<DiagnoseConfig> {
        let text = std::fs::read_to_string(STUDY_CONFIG_PATH)?;
        let start = text.find("    effects: [").context("no effects list")?;
        let end = start + text[start..].find("],\n").context("unclosed effects list")? + 3;
        let text = format!("{}{effects}{}", &text[..start], &text[end..]);
        let config: DiagnoseConfig = dem_calibrate::ron_file::parse(
            &text,
            "study (edited)",
            &dem_calibrate::ron_file::implicit_some(),
        )?;
        config.check()?;
        Ok(config)
    }

    #[test]
    fn the_new_effects_are_accepted_by_the_config_and_resolved() -> TestResult<()> {
        let config = study_with_effects(
            "effects: [(effect: elongation, range: Some((1.0, 0.7))), (effect: shortening), \
             (effect: hollow), (effect: hollow_dummy_placeholder)],\n",
        );
        assert!(config.is_err(), "an unknown effect name must be refused");
        let config = study_with_effects(
            "effects: [(effect: elongation, range: Some((1.0, 0.7))), (effect: shortening), \
             (effect: hollow, range: Some((0.0, 0.2))), (effect: film_resolution), \
             (effect: pile_size, range: Some((1.0, 2.0))), (effect: rolling_lever)],\n",
        )?;
        let setup = Setup::new(config, Path::new(STUDY_CONFIG_PATH))?;
        let resolved: Vec<(EffectKind, f64, f64)> =
            setup.effects.iter().map(|e: &Effect| (e.kind, e.off, e.max)).collect();
        assert_eq!(
            resolved,
            [
                (EffectKind::Elongation, 1.0, 0.7),
                (EffectKind::Shortening, 1.0, 0.7),
                (EffectKind::Hollow, 0.0, 0.2),
                (EffectKind::FilmResolution, 2.0, 10.0),
                (EffectKind::PileSize, 1.0, 2.0),
                (EffectKind::RollingLever, 0.0, 1.0),
            ]
        );
        Ok(())
    }

    #[test]
    fn a_config_without_effects_tries_the_default_six() -> TestResult<()> {
        let config = study_with_effects("")?;
        let kinds: Vec<EffectKind> = config.effects.iter().map(|e| e.effect).collect();
        assert_eq!(kinds, EffectKind::ALL[..6]);
        assert_eq!(kinds[5], EffectKind::WallFriction);
        Ok(())
    }
}
