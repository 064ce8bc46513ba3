//! The calibration configuration (`data/calibration/default.ron`, or `--config FILE.ron`).
//!
//! Every field is documented in the shipped default file itself; this module is the schema.
//! Unknown fields, wrong types and missing fields are errors naming their line and column.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Context, Result, bail};

/// A whole calibration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationConfig {
    /// Name of the calibration; the output goes to `target/calibrate/<name>/` (with the profile).
    pub name: String,
    /// Design factors, lettered A, B, C… in this order.
    pub factors: Vec<Factor>,
    /// The experimental design.
    pub design: DesignConfig,
    /// The physical angle to calibrate against.
    pub target: TargetConfig,
    /// The optimisation box in actual units, one `(low, high)` per factor; the factorial ±1 box
    /// when absent.
    #[serde(default)]
    pub bounds: Option<Vec<(f64, f64)>>,
    /// How piles are measured.
    pub measurement: MeasurementConfig,
    /// Simulation sizes by profile name (`quick`, `default`, `paper`, …).
    pub profiles: BTreeMap<String, Profile>,
    /// An observations file of published design runs (relative to this file) to compare the
    /// design's responses with, run by run (`study_comparison` in `summary.json`).
    #[serde(default)]
    pub compare_with: Option<PathBuf>,
}

/// One design factor: a pair coefficient of the base scenario.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Factor {
    /// Column name in response files and reports (`a`, `b`, `c`).
    pub name: String,
    /// What it is, for reports.
    pub description: String,
    /// Which scenario parameter it sets.
    pub parameter: Parameter,
    /// Actual value at coded −1.
    pub low: f64,
    /// Actual value at coded +1.
    pub high: f64,
}

/// A scenario parameter a factor can set: a coefficient of one material pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Parameter {
    /// Coefficient of restitution of the pair.
    Restitution(String, String),
    /// Coefficient of static friction of the pair.
    Friction(String, String),
    /// Coefficient of rolling friction of the pair.
    RollingFriction(String, String),
    /// Cohesion energy density of the pair (J/m³).
    CohesionEnergyDensity(String, String),
}

impl Parameter {
    /// The unit of the parameter's actual values, for plot axes: "–" for the dimensionless
    /// coefficients.
    pub fn unit(&self) -> &'static str {
        match self {
            Self::Restitution(..) | Self::Friction(..) | Self::RollingFriction(..) => "–",
            Self::CohesionEnergyDensity(..) => "J/m³",
        }
    }

    /// The two material names.
    pub fn materials(&self) -> (&str, &str) {
        match self {
            Self::Restitution(a, b)
            | Self::Friction(a, b)
            | Self::RollingFriction(a, b)
            | Self::CohesionEnergyDensity(a, b) => (a, b),
        }
    }
}

/// The axial distance of the central composite design.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Alpha {
    /// α = (2^k)^(1/4).
    Rotatable,
    /// α that makes the design orthogonal.
    Orthogonal,
    /// α = 1.
    FaceCentred,
    /// A given α.
    Value(f64),
}

/// The experimental design.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignConfig {
    /// Axial distance.
    pub alpha: Alpha,
    /// Centre points; Design-Expert's default for the factor count when absent.
    #[serde(default)]
    pub centre_points: Option<usize>,
    /// Seed of the randomised run order and of every simulation's particle generation.
    pub seed: u64,
    /// Model order fitted: `"quadratic"`, `"2fi"` or `"linear"`.
    pub model: String,
}

/// The physical angle of repose and the desirability limits around it.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetConfig {
    /// Mean physical angle (degrees).
    pub angle_deg: f64,
    /// Its standard deviation over the physical repeats (degrees).
    pub sd_deg: f64,
    /// Lower desirability limit (degrees).
    pub lower_deg: f64,
    /// Upper desirability limit (degrees).
    pub upper_deg: f64,
}

/// How a settled pile is measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementConfig {
    /// Silhouette azimuths per pile, evenly spaced over 180°.
    pub azimuths: usize,
    /// Silhouette image width in pixels.
    pub image_width_px: u32,
    /// Flank band as fractions of the pile height, `(low, high)`.
    pub band: (f64, f64),
}

impl MeasurementConfig {
    /// Refuses a measurement that cannot be made, naming the field (`measurement.…`) so that
    /// `ron_file::load_checked` locates it; shared by the calibration and diagnosis configs.
    pub fn check(&self) -> Result<()> {
        if self.azimuths == 0 {
            bail!("field `measurement.azimuths`: needs at least 1 silhouette azimuth, got 0");
        }
        if self.image_width_px < 64 {
            bail!(
                "field `measurement.image_width_px`: needs ≥ 64 pixels, got {}",
                self.image_width_px
            );
        }
        let (low, high) = self.band;
        if !(0.0 <= low && low < high && high <= 1.0) {
            bail!("field `measurement.band`: needs 0 ≤ low < high ≤ 1, got ({low}, {high})");
        }
        Ok(())
    }
}

/// The simulation size of one profile.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// What the profile is for.
    pub description: String,
    /// The base scenario, relative to the configuration file.
    pub scenario: PathBuf,
    /// Simulations per design point (different seeds).
    pub repeats: usize,
    /// Verification simulations at the optimum.
    pub verification_repeats: usize,
}

impl CalibrationConfig {
    /// Reads and checks a configuration; errors name the file, line, column and field (a check's
    /// error at the line and column of the field it names).
    pub fn load(path: &Path) -> Result<Self> {
        crate::ron_file::load_checked(
            path,
            "calibration config",
            &crate::ron_file::options(),
            &["profiles"],
            Self::check,
        )
    }

    /// Consistency checks that the types alone cannot express.
    pub fn check(&self) -> Result<()> {
        if !(2..=6).contains(&self.factors.len()) {
            bail!(
                "field `factors`: a central composite design needs 2 to 6 factors, got {}",
                self.factors.len()
            );
        }
        for (i, f) in self.factors.iter().enumerate() {
            if !(f.low.is_finite() && f.high.is_finite() && f.low < f.high) {
                let field = if f.low.is_finite() { "high" } else { "low" };
                bail!(
                    "field `factors[{i}].{field}` ({}): needs finite low < high, got {} and {}",
                    f.name,
                    f.low,
                    f.high
                );
            }
            if self.factors[..i].iter().any(|g| g.name == f.name) {
                bail!("field `factors[{i}]`: the name {:?} is used twice", f.name);
            }
        }
        if let Some(bounds) = &self.bounds {
            if bounds.len() != self.factors.len() {
                bail!(
                    "field `bounds`: one (low, high) per factor, got {} for {} factors",
                    bounds.len(),
                    self.factors.len()
                );
            }
            for (i, &(lo, hi)) in bounds.iter().enumerate() {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    bail!("field `bounds[{i}]`: needs finite low < high, got ({lo}, {hi})");
                }
            }
        }
        match self.design.alpha {
            Alpha::Value(alpha) if !(alpha.is_finite() && alpha > 0.0) => {
                bail!("field `design.alpha`: Value({alpha}) needs a finite α > 0");
            }
            _ => {}
        }
        if self.design.centre_points == Some(0) {
            bail!(
                "field `design.centre_points`: a central composite design needs at least one \
                 centre point (for the pure error); give ≥ 1 or leave it out"
            );
        }
        let t = &self.target;
        for (field, value) in
            [("angle_deg", t.angle_deg), ("lower_deg", t.lower_deg), ("upper_deg", t.upper_deg)]
        {
            if !value.is_finite() {
                bail!("field `target.{field}`: needs a finite angle (degrees), got {value}");
            }
        }
        if !(t.lower_deg < t.angle_deg && t.angle_deg < t.upper_deg) {
            bail!(
                "field `target`: needs lower_deg < angle_deg < upper_deg, got {} < {} < {}",
                t.lower_deg,
                t.angle_deg,
                t.upper_deg
            );
        }
        if !(t.sd_deg.is_finite() && t.sd_deg >= 0.0) {
            bail!("field `target.sd_deg`: needs a finite value ≥ 0, got {}", t.sd_deg);
        }
        self.measurement.check()?;
        for (name, p) in &self.profiles {
            if p.repeats == 0 {
                bail!("field `profiles.{name}.repeats`: simulations per design point must be ≥ 1");
            }
            if p.verification_repeats == 0 {
                bail!("field `profiles.{name}.verification_repeats`: must be ≥ 1");
            }
        }
        Ok(())
    }

    /// A profile by name, with the list of names when it is missing.
    pub fn profile(&self, name: &str) -> Result<&Profile> {
        self.profiles.get(name).with_context(|| {
            format!(
                "no profile {name:?} in the calibration config; it has: {}",
                self.profiles.keys().cloned().collect::<Vec<_>>().join(", ")
            )
        })
    }

    /// The factor names in order (`a`, `b`, `c`).
    pub fn factor_names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.name.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::chain;
    use crate::testing::{DEFAULT_CONFIG, scratch};

    #[test]
    fn config_errors_name_line_and_column() {
        let dir = scratch("config-errors");
        let text = std::fs::read_to_string(DEFAULT_CONFIG)
            .unwrap_or_default()
            .replace("azimuths: 4,", "azimuths: 4, zoom: 2,");
        let path = dir.join("bad.ron");
        std::fs::write(&path, &text).ok();
        let message = match CalibrationConfig::load(&path) {
            Ok(_) => String::new(),
            Err(e) => chain(&e),
        };
        let line = text.lines().position(|l| l.contains("zoom")).map_or(0, |i| i + 1);
        assert!(message.contains(&format!("bad.ron:{line}:")), "{message}");
        assert!(message.contains("zoom"), "{message}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
