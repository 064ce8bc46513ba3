//! Material properties, pair coefficients and their validation.

use serde::{Deserialize, Serialize};

/// Bulk properties of one material (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density (kg/m³).
    pub density: f64,
    /// Young's modulus (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio, in (−1, 0.5).
    pub poisson_ratio: f64,
    /// Yield strength for the hysteretic law (Pa); `None` uses the law's documented estimate.
    #[serde(default)]
    pub yield_strength: Option<f64>,
}

impl Material {
    /// A material given by its shear modulus, as the study's Table 2 does: `E = 2 G (1 + ν)`.
    pub fn from_shear_modulus(density: f64, shear_modulus: f64, poisson_ratio: f64) -> Self {
        Self {
            density,
            youngs_modulus: 2.0 * shear_modulus * (1.0 + poisson_ratio),
            poisson_ratio,
            yield_strength: None,
        }
    }

    /// Shear modulus `G = E / (2 (1 + ν))` (Pa).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// Interaction coefficients of one pair of materials (the study gives these per pair).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairCoefficients {
    /// Coefficient of restitution, in (0, 1].
    pub restitution: f64,
    /// Coefficient of static (Coulomb) friction, ≥ 0.
    pub friction: f64,
    /// Coefficient of rolling friction, ≥ 0 (its meaning depends on the rolling model).
    #[serde(default)]
    pub rolling_friction: f64,
    /// Cohesion energy density (J/m³), ≥ 0; used only by a cohesive law.
    #[serde(default)]
    pub cohesion_energy_density: f64,
}

/// A parameter outside its allowed range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A numeric parameter outside its allowed range (or not finite).
    #[error("parameter `{parameter}` = {value} is outside its allowed range {allowed}")]
    OutOfRange {
        /// The parameter's name, as in the configuration.
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words or interval notation.
        allowed: &'static str,
    },
    /// Settings that do not go together.
    #[error("`{setting}`: {message}")]
    Combination {
        /// The setting that does not fit the others, as in the configuration.
        setting: &'static str,
        /// Why, and what goes with it.
        message: &'static str,
    },
    /// A law or sub-model name that is not registered.
    #[error("unknown contact law `{name}`; registered: {registered}")]
    UnknownLaw {
        /// The name given.
        name: String,
        /// The registered names, comma separated.
        registered: String,
    },
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn require_positive(parameter: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError::OutOfRange { parameter, value, allowed: "(0, ∞), finite" })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn require_non_negative(parameter: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ParamError::OutOfRange { parameter, value, allowed: "[0, ∞), finite" })
    }
}

/// Checks that `value` lies in the closed-open interval `[low, high)`.
pub(crate) fn require_in_closed_open(
    parameter: &'static str,
    value: f64,
    low: f64,
    high: f64,
    allowed: &'static str,
) -> Result<f64, ParamError> {
    if value.is_finite() && value >= low && value < high {
        Ok(value)
    } else {
        Err(ParamError::OutOfRange { parameter, value, allowed })
    }
}

impl Material {
    /// The yield-strength estimate used when none is given: `Y = 0.003 E` (Pa).
    ///
    /// The study's rule for `Y` (its Equation 3) is garbled in the extracted text (`2E/(525 √R)`
    /// is not even dimensionally a stress); the one legible part says that `0.003 E` is used as a
    /// substitute. We use that substitute as the default everywhere and report it (see
    /// [`Material::yield_strength_or_estimate`]), so a user who knows `Y` sets it explicitly.
    pub const YIELD_STRENGTH_FRACTION_OF_MODULUS: f64 = 0.003;

    /// Checks every property against its allowed range.
    ///
    /// A Young's modulus of `+∞` is accepted and means a rigid body (a rigid wall in the
    /// Chung & Ooi benchmarks): it drops out of the effective moduli.
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] naming the first offending property.
    pub fn validate(&self) -> Result<(), ParamError> {
        require_positive("density", self.density)?;
        if self.youngs_modulus.is_nan() || self.youngs_modulus <= 0.0 {
            return Err(ParamError::OutOfRange {
                parameter: "youngs_modulus",
                value: self.youngs_modulus,
                allowed: "(0, ∞] (∞ = rigid)",
            });
        }
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            return Err(ParamError::OutOfRange {
                parameter: "poisson_ratio",
                value: self.poisson_ratio,
                allowed: "(-1, 0.5)",
            });
        }
        if let Some(yield_strength) = self.yield_strength
            && (yield_strength.is_nan() || yield_strength <= 0.0)
        {
            return Err(ParamError::OutOfRange {
                parameter: "yield_strength",
                value: yield_strength,
                allowed: "(0, ∞]",
            });
        }
        Ok(())
    }

    /// The yield strength (Pa) the hysteretic law uses: the given one, or
    /// [`Material::YIELD_STRENGTH_FRACTION_OF_MODULUS`] × E.
    pub fn yield_strength_or_estimate(&self) -> f64 {
        self.yield_strength
            .unwrap_or(Self::YIELD_STRENGTH_FRACTION_OF_MODULUS * self.youngs_modulus)
    }

    /// `(1 − ν²) / E` (1/Pa): this material's share of `1/E*`; zero for a rigid body.
    pub fn normal_compliance(&self) -> f64 {
        (1.0 - self.poisson_ratio * self.poisson_ratio) / self.youngs_modulus
    }

    /// `2 (2 − ν)(1 + ν) / E` (1/Pa): this material's share of `1/G*`; zero for a rigid body.
    pub fn tangential_compliance(&self) -> f64 {
        2.0 * (2.0 - self.poisson_ratio) * (1.0 + self.poisson_ratio) / self.youngs_modulus
    }

    /// The Rayleigh-wave time per unit radius `π sqrt(ρ / G) / (0.1631 ν + 0.8766)` (s/m),
    /// or `None` for a rigid body (which carries no elastic wave).
    pub fn rayleigh_time_per_radius(&self) -> Option<f64> {
        let shear = self.shear_modulus();
        shear.is_finite().then(|| {
            std::f64::consts::PI * (self.density / shear).sqrt()
                / (0.1631 * self.poisson_ratio + 0.8766)
        })
    }
}

/// Effective Young's modulus `E* = (Σ (1 − ν²)/E)^-1` (Pa) of two materials.
pub fn effective_youngs_modulus(a: &Material, b: &Material) -> f64 {
    1.0 / (a.normal_compliance() + b.normal_compliance())
}

/// Effective shear modulus `G* = (Σ 2 (2 − ν)(1 + ν)/E)^-1` (Pa) of two materials.
pub fn effective_shear_modulus(a: &Material, b: &Material) -> f64 {
    1.0 / (a.tangential_compliance() + b.tangential_compliance())
}

impl PairCoefficients {
    /// Checks every coefficient against its allowed range.
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] naming the first offending coefficient.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(ParamError::OutOfRange {
                parameter: "restitution",
                value: self.restitution,
                allowed: "(0, 1]",
            });
        }
        require_non_negative("friction", self.friction)?;
        require_non_negative("rolling_friction", self.rolling_friction)?;
        require_non_negative("cohesion_energy_density", self.cohesion_energy_density)?;
        Ok(())
    }

    /// The damping ratio `β = ln e / sqrt(ln² e + π²)` (≤ 0) that gives restitution `e` to a
    /// linear spring–dashpot (and, with the `2 sqrt(5/6)` factor, to Hertz–Mindlin).
    pub fn damping_ratio_beta(&self) -> f64 {
        let log_e = self.restitution.ln();
        log_e / (log_e * log_e + std::f64::consts::PI * std::f64::consts::PI).sqrt()
    }
}

impl Material {
    /// A rigid body (infinite Young's modulus): the plane of the Chung & Ooi benchmarks.
    /// Its density and Poisson ratio do not enter any law.
    pub fn rigid() -> Self {
        Self {
            density: 1.0,
            youngs_modulus: f64::INFINITY,
            poisson_ratio: 0.0,
            yield_strength: None,
        }
    }
}
