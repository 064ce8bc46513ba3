//! The configuration boundary: a runtime description of a law, matched once per run.
//!
//! The engine never sees this in its hot loop. It implements [`LawVisitor`], and
//! [`LawSpec::dispatch`] calls it back with the concrete, monomorphised law: one of the
//! registered normal laws, composed with the Coulomb spring, the chosen cohesion and the chosen
//! rolling model. Every registered combination is listed by [`LawSpec::all_combinations`], which
//! the verification suite runs over, so a newly registered law is verified without new tests.
//!
//! # Adding a law
//! Write the normal model in one file (implement [`NormalModel`] and [`FromSpec`]), then add
//! its type to the one list in `registered_normal_laws!` below. A law can also be used directly,
//! without registering it:
//!
//! ```
//! use dem_contact::{
//!     BodyPair, Composite, ContactLaw, CoulombSpring, Kinematics, Material, NoCohesion,
//!     NoRolling, NormalModel, NormalResponse, PairCoefficients, ParamError,
//! };
//! use nalgebra::Vector3;
//!
//! /// An undamped linear spring whose stiffness is E* times the effective radius.
//! #[derive(Clone, Copy, Debug)]
//! struct ModulusSpring;
//!
//! impl NormalModel for ModulusSpring {
//!     type Pair = f64; // E*
//!     type History = ();
//!     const NAME: &'static str = "modulus-spring";
//!
//!     fn pair(&self, a: &Material, b: &Material, _: &PairCoefficients) -> Result<f64, ParamError> {
//!         Ok(dem_contact::material::effective_youngs_modulus(a, b))
//!     }
//!     fn critical_time_step(&self, e_star: &f64, bodies: &BodyPair) -> f64 {
//!         std::f64::consts::TAU * (bodies.effective_mass() / (e_star * bodies.effective_radius())).sqrt()
//!     }
//!     fn respond(&self, e_star: &f64, overlap: f64, _: f64, bodies: &BodyPair, _: &mut ()) -> NormalResponse {
//!         let k = e_star * bodies.effective_radius();
//!         NormalResponse { force: k * overlap, stiffness: k, tangential_stiffness: 0.5 * k, tangential_damping: 0.0 }
//!     }
//! }
//!
//! let law = Composite::new(ModulusSpring, CoulombSpring, NoCohesion, NoRolling);
//! let steel = Material { density: 7800.0, youngs_modulus: 2.0e11, poisson_ratio: 0.3, yield_strength: None };
//! let coefficients = PairCoefficients { restitution: 1.0, friction: 0.3, rolling_friction: 0.0, cohesion_energy_density: 0.0 };
//! let pair = law.pair(&steel, &steel, &coefficients)?;
//! let kinematics = Kinematics {
//!     normal: Vector3::z(),
//!     overlap: 1e-6,
//!     bodies: BodyPair { radius_i: 0.01, radius_j: 0.01, mass_i: 0.03, mass_j: 0.03 },
//!     relative_velocity: Vector3::zeros(),
//!     angular_velocity_i: Vector3::zeros(),
//!     angular_velocity_j: Vector3::zeros(),
//!     dt: 1e-7,
//!     centre_offset_i: Vector3::zeros(),
//!     centre_offset_j: Vector3::zeros(),
//! };
//! let mut history = Default::default();
//! let result = law.force(&pair, &kinematics, &mut history);
//! assert!(result.force.z < 0.0); // body i is pushed away from j
//! # Ok::<(), ParamError>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::laws::cohesion::{LinearCohesion, NoCohesion};
use crate::laws::rolling::{
    ConstantDirectionalTorque, ConstantDirectionalTorqueSphereLever, Epsd, Epsd2, NoRolling,
};
use crate::laws::tangential::CoulombSpring;
use crate::material::{require_in_closed_open, require_non_negative, require_positive};
use crate::{CohesionModel, Composite, ContactLaw, NormalModel, ParamError, RollingModel};

/// The registered normal laws: **one line per law**. Everything else (dispatch, the list of
/// names, the verification suite) is generated from this list.
macro_rules! registered_normal_laws {
    ($apply:ident) => {
        $apply! {
            crate::laws::hscm::Hscm,
            crate::laws::hertz_mindlin::HertzMindlin,
            crate::laws::hooke::Hooke,
        }
    };
}

macro_rules! law_names {
    ($($law:ty),* $(,)?) => { &[$(<$law as NormalModel>::NAME),*] };
}

/// Names of the registered normal laws, in registration order.
pub const NORMAL_LAW_NAMES: &[&str] = registered_normal_laws!(law_names);

/// A normal model that can be built from a [`LawSpec`] (needed to register it).
pub trait FromSpec: Sized {
    /// Reads this model's settings from the spec.
    ///
    /// # Errors
    /// [`ParamError`] naming the offending setting.
    fn from_spec(spec: &LawSpec) -> Result<Self, ParamError>;
}

/// Called back with the concrete law a [`LawSpec`] describes.
pub trait LawVisitor {
    /// What the visit returns (for the engine: the finished run).
    type Output;
    /// Runs with the concrete law.
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output;
}

/// Which rolling-resistance model a law uses (the equations each reproduces, and their sources,
/// are in [`crate::laws::rolling`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RollingSpec {
    /// No rolling resistance.
    #[default]
    None,
    /// Constant directional torque: EDEM's Standard Rolling Friction (lever: [`RollingLever`]).
    Cdt,
    /// Elastic–plastic spring–dashpot: Ai et al. 2011, LIGGGHTS `epsd`, EDEM Type C
    /// (`k_r = 2.25 k_n μr² R*²`, viscous ratio `rolling_viscous_damping`).
    Epsd,
    /// LIGGGHTS `epsd2` (`k_r = k_t R*²`, no dashpot, cap `μr R* |Fn|`).
    Epsd2,
}

impl RollingSpec {
    /// Every rolling model.
    pub const ALL: [Self; 4] = [Self::None, Self::Cdt, Self::Epsd, Self::Epsd2];

    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => NoRolling::NAME,
            Self::Cdt => ConstantDirectionalTorque::NAME,
            Self::Epsd => Epsd::NAME,
            Self::Epsd2 => Epsd2::NAME,
        }
    }
}

/// The lever of the constant directional torque (`rolling: cdt`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RollingLever {
    /// The distance from the contact point to the particle's centre of mass, as EDEM defines
    /// its Standard Rolling Friction (the default).
    #[default]
    Body,
    /// The touching sphere's radius: this project's engine revisions ≤ 7, kept so that their
    /// results can be reproduced; not EDEM's model for multi-sphere particles.
    Sphere,
}

impl RollingLever {
    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Body => "body",
            Self::Sphere => "sphere",
        }
    }
}

impl std::str::FromStr for RollingSpec {
    type Err = ParamError;
    fn from_str(name: &str) -> Result<Self, ParamError> {
        Self::ALL.into_iter().find(|spec| spec.name() == name).ok_or_else(|| {
            ParamError::UnknownLaw {
                name: name.to_owned(),
                registered: Self::ALL.map(Self::name).join(", "),
            }
        })
    }
}

/// Which cohesion model a law uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CohesionSpec {
    /// No cohesion.
    #[default]
    None,
    /// Linear cohesion, `F = 2π k R* δ`.
    Linear,
}

impl CohesionSpec {
    /// Every cohesion model.
    pub const ALL: [Self; 2] = [Self::None, Self::Linear];

    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => NoCohesion::NAME,
            Self::Linear => LinearCohesion::NAME,
        }
    }
}

impl std::str::FromStr for CohesionSpec {
    type Err = ParamError;
    fn from_str(name: &str) -> Result<Self, ParamError> {
        Self::ALL.into_iter().find(|spec| spec.name() == name).ok_or_else(|| {
            ParamError::UnknownLaw {
                name: name.to_owned(),
                registered: Self::ALL.map(Self::name).join(", "),
            }
        })
    }
}

fn default_damping_factor() -> f64 {
    0.05
}
fn default_tangential_stiffness_factor() -> f64 {
    0.95
}
fn default_rolling_viscous_damping() -> f64 {
    0.3
}
fn default_characteristic_velocity() -> f64 {
    1.0
}
fn is_body_lever(lever: &RollingLever) -> bool {
    *lever == RollingLever::Body
}

/// A contact law as named in a configuration file.
///
/// Only `law` is required; every other field has the default shown.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawSpec {
    /// Normal (and tangential) law name: one of [`NORMAL_LAW_NAMES`]
    /// (`"hscm"`, `"hertz-mindlin"`, `"hooke"`).
    pub law: String,
    /// Rolling-resistance model (default none).
    #[serde(default)]
    pub rolling: RollingSpec,
    /// The lever of `rolling: cdt` (default `body`, EDEM's); `sphere` only with `cdt`.
    #[serde(default, skip_serializing_if = "is_body_lever")]
    pub rolling_lever: RollingLever,
    /// Cohesion model (default none); its energy density is a pair coefficient.
    #[serde(default)]
    pub cohesion: CohesionSpec,
    /// HSCM damping factor, fraction of critical damping in `[0, 1)` (default 0.05).
    #[serde(default = "default_damping_factor")]
    pub damping_factor: f64,
    /// HSCM tangential stiffness factor, `kt = factor × K1`, `> 0` (default 0.95).
    #[serde(default = "default_tangential_stiffness_factor")]
    pub tangential_stiffness_factor: f64,
    /// `epsd`'s viscous damping ratio `η_r ≥ 0` (default 0.3, Ai et al.'s recommendation);
    /// `epsd2` has no dashpot.
    #[serde(default = "default_rolling_viscous_damping")]
    pub rolling_viscous_damping: f64,
    /// Hooke characteristic impact speed (m/s) that sets its stiffness (default 1).
    #[serde(default = "default_characteristic_velocity")]
    pub characteristic_velocity: f64,
}

impl Default for LawSpec {
    /// HSCM with EDEM's defaults, no rolling resistance, no cohesion.
    fn default() -> Self {
        Self::new("hscm")
    }
}

impl LawSpec {
    /// The named normal law with every other setting at its default.
    pub fn new(law: impl Into<String>) -> Self {
        Self {
            law: law.into(),
            rolling: RollingSpec::None,
            rolling_lever: RollingLever::Body,
            cohesion: CohesionSpec::None,
            damping_factor: default_damping_factor(),
            tangential_stiffness_factor: default_tangential_stiffness_factor(),
            rolling_viscous_damping: default_rolling_viscous_damping(),
            characteristic_velocity: default_characteristic_velocity(),
        }
    }

    /// The same spec with another rolling model.
    pub fn with_rolling(mut self, rolling: RollingSpec) -> Self {
        self.rolling = rolling;
        self
    }

    /// The same spec with another cohesion model.
    pub fn with_cohesion(mut self, cohesion: CohesionSpec) -> Self {
        self.cohesion = cohesion;
        self
    }

    /// The same spec with another lever for `cdt`.
    pub fn with_rolling_lever(mut self, lever: RollingLever) -> Self {
        self.rolling_lever = lever;
        self
    }

    /// Every registered combination (normal law × rolling model, `cdt` with each lever ×
    /// cohesion), default settings.
    pub fn all_combinations() -> Vec<Self> {
        let mut all = Vec::new();
        for law in NORMAL_LAW_NAMES {
            for rolling in RollingSpec::ALL {
                let levers: &[RollingLever] = if rolling == RollingSpec::Cdt {
                    &[RollingLever::Body, RollingLever::Sphere]
                } else {
                    &[RollingLever::Body]
                };
                for &lever in levers {
                    for cohesion in CohesionSpec::ALL {
                        all.push(
                            Self::new(*law)
                                .with_rolling(rolling)
                                .with_rolling_lever(lever)
                                .with_cohesion(cohesion),
                        );
                    }
                }
            }
        }
        all
    }

    /// The whole law in one line, for `result.json`, `--check` and reports: the normal law with
    /// its settings, the tangential law, the cohesion and the rolling model's full set-up
    /// ([`RollingModel::describe`]).
    ///
    /// # Errors
    /// As [`LawSpec::dispatch`].
    pub fn describe(&self) -> Result<String, ParamError> {
        struct Describe;
        impl LawVisitor for Describe {
            type Output = String;
            fn visit<L: ContactLaw + 'static>(self, law: L) -> String {
                law.describe()
            }
        }
        let settings = match self.law.as_str() {
            "hscm" => format!(
                " (damping_factor {}, tangential_stiffness_factor {})",
                self.damping_factor, self.tangential_stiffness_factor
            ),
            "hooke" => format!(" (characteristic_velocity {} m/s)", self.characteristic_velocity),
            _ => String::new(),
        };
        let text = self.dispatch(Describe)?;
        Ok(match text.split_once(" + ") {
            Some((normal, rest)) => format!("{normal}{settings} + {rest}"),
            None => text,
        })
    }

    /// Checks the settings that do not belong to one normal law.
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] naming the setting.
    pub fn validate(&self) -> Result<(), ParamError> {
        require_in_closed_open("damping_factor", self.damping_factor, 0.0, 1.0, "[0, 1)")?;
        require_positive("tangential_stiffness_factor", self.tangential_stiffness_factor)?;
        require_non_negative("rolling_viscous_damping", self.rolling_viscous_damping)?;
        require_positive("characteristic_velocity", self.characteristic_velocity)?;
        if self.rolling_lever == RollingLever::Sphere && self.rolling != RollingSpec::Cdt {
            return Err(ParamError::Combination {
                setting: "rolling_lever",
                message: "`sphere` goes only with `rolling: cdt` (the other rolling models use R*)",
            });
        }
        Ok(())
    }

    /// Calls `visitor` with the concrete law this spec names.
    ///
    /// # Errors
    /// [`ParamError::UnknownLaw`] when the name is not registered, [`ParamError::OutOfRange`]
    /// for a setting outside its range.
    pub fn dispatch<V: LawVisitor>(&self, visitor: V) -> Result<V::Output, ParamError> {
        self.validate()?;
        macro_rules! try_each {
            ($($law:ty),* $(,)?) => {
                $(
                    if self.law == <$law as NormalModel>::NAME {
                        let normal = <$law as FromSpec>::from_spec(self)?;
                        return self.with_rolling_model(normal, visitor);
                    }
                )*
            };
        }
        registered_normal_laws!(try_each);
        Err(ParamError::UnknownLaw {
            name: self.law.clone(),
            registered: NORMAL_LAW_NAMES.join(", "),
        })
    }

    fn with_rolling_model<N: NormalModel, V: LawVisitor>(
        &self,
        normal: N,
        visitor: V,
    ) -> Result<V::Output, ParamError> {
        match self.rolling {
            RollingSpec::None => Ok(self.with_cohesion_model(normal, NoRolling, visitor)),
            RollingSpec::Cdt => Ok(match self.rolling_lever {
                RollingLever::Body => {
                    self.with_cohesion_model(normal, ConstantDirectionalTorque, visitor)
                }
                RollingLever::Sphere => {
                    self.with_cohesion_model(normal, ConstantDirectionalTorqueSphereLever, visitor)
                }
            }),
            RollingSpec::Epsd => {
                let rolling = Epsd::new(self.rolling_viscous_damping)?;
                Ok(self.with_cohesion_model(normal, rolling, visitor))
            }
            RollingSpec::Epsd2 => Ok(self.with_cohesion_model(normal, Epsd2, visitor)),
        }
    }

    fn with_cohesion_model<N: NormalModel, R: RollingModel, V: LawVisitor>(
        &self,
        normal: N,
        rolling: R,
        visitor: V,
    ) -> V::Output {
        match self.cohesion {
            CohesionSpec::None => {
                visitor.visit(Composite::new(normal, CoulombSpring, NoCohesion, rolling))
            }
            CohesionSpec::Linear => {
                visitor.visit(Composite::new(normal, CoulombSpring, LinearCohesion, rolling))
            }
        }
    }
}
