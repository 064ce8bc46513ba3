//! Rolling resistance.
//!
//! `μr` values do not transfer between these models or between codes: a result must say which
//! model it used (the composite's [`describe`](crate::Composite::describe) does).
//!
//! # Constant directional torque (CDT, EDEM "standard")
//! `τ_k = −μr Fn⁺ R_k ω̂_k` on each sphere `k` about its centre, `ω̂_k` its unit angular velocity
//! (zero torque on a body at rest and on a wall). Cheap, but it chatters at rest: nothing stops
//! the torque from reversing the spin within one step.
//!
//! # Elastic–plastic spring–dashpot (EPSD, EDEM "type C", LIGGGHTS `epsd`/`epsd2`; Ai et al. 2011)
//! - Relative rolling rate `ω_r = ω_i − ω_j` without its normal (torsion) part.
//! - Spring torque `M_k` on body *i* (history), rotated into the current tangent plane, grows by
//!   `−kr ω_r dt`, with `kr = 2.25 kn μr² R*²` (LIGGGHTS `epsd2`; `kn` from the normal model).
//! - Capped at full mobilisation `μr R* Fn⁺` (LIGGGHTS caps with `|Fn| R* μr`).
//! - Viscous part `M_d = −C_r ω_r`, `C_r = η_r 2 sqrt(I_r kr)`, switched off at full
//!   mobilisation (Ai's `f = 0`); `1/I_r = Σ 1/(I_k + m_k R_k²)` with the solid-sphere
//!   `I_k = 2/5 m_k R_k²` (so `I_k + m_k R_k² = 7/5 m_k R_k²`), a wall contributing nothing.
//!   `η_r = 0` is LIGGGHTS `epsd2` (no viscous torque); Ai et al. recommend `η_r = 0.3`.
//!   Our choice: the total (spring plus dashpot) is capped at `μr R* Fn⁺` as well, so the
//!   torque never exceeds full mobilisation (without it a rising normal force briefly put a
//!   fast-rolling sphere into the elastic regime and the dashpot stopped it 2 % early).
//! - Body *j* receives `−(M_k + M_d)`.
//! - The rolling spring is softer than the normal one, `kr / I_r ≤ 1.6 μr² kn / m*`, so for
//!   `μr < 0.79` the normal law's time step also bounds it.

use nalgebra::Vector3;

use crate::lanes::{
    self, KinematicsLanes, LANES, LaneArch, Lanes, NormalResponses, RollingTorques, Vector3s,
};
use crate::material::require_non_negative;
use crate::submodels::rotate_into_plane;
use crate::{
    Kinematics, NormalResponse, PairCoefficients, ParamError, RollingModel, RollingTorque,
};

/// No rolling resistance.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NoRolling;

impl RollingModel for NoRolling {
    type Pair = ();
    type History = ();
    const NAME: &'static str = "none";

    fn pair(&self, _coefficients: &PairCoefficients) -> Result<(), ParamError> {
        Ok(())
    }

    #[inline(always)]
    fn torque(
        &self,
        _pair: &(),
        _normal: &NormalResponse,
        _kinematics: &Kinematics,
        _history: &mut (),
    ) -> RollingTorque {
        RollingTorque::default()
    }

    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        _pairs: [&(); LANES],
        _normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        _histories: &mut [(); LANES],
    ) -> RollingTorques<A> {
        RollingTorques::zeros(kinematics.arch())
    }
}

/// The constant directional torque model (EDEM "standard" rolling friction).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ConstantDirectionalTorque;

/// `ω / |ω|`, or zero for a body that does not turn.
#[inline(always)]
fn unit_or_zero(vector: &Vector3<f64>) -> Vector3<f64> {
    let length = vector.norm();
    if length > 0.0 { vector / length } else { Vector3::zeros() }
}

impl RollingModel for ConstantDirectionalTorque {
    type Pair = f64;
    type History = ();
    const NAME: &'static str = "cdt";

    fn pair(&self, coefficients: &PairCoefficients) -> Result<f64, ParamError> {
        require_non_negative("rolling_friction", coefficients.rolling_friction)
    }

    #[inline(always)]
    fn torque(
        &self,
        rolling_friction: &f64,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        _history: &mut (),
    ) -> RollingTorque {
        let magnitude = rolling_friction * normal.compressive_force();
        let bodies = &kinematics.bodies;
        let torque_j = if bodies.radius_j.is_finite() {
            -unit_or_zero(&kinematics.angular_velocity_j) * (magnitude * bodies.radius_j)
        } else {
            Vector3::zeros()
        };
        RollingTorque {
            torque_i: -unit_or_zero(&kinematics.angular_velocity_i) * (magnitude * bodies.radius_i),
            torque_j,
        }
    }

    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        rolling_frictions: [&f64; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        _histories: &mut [(); LANES],
    ) -> RollingTorques<A> {
        let arch = kinematics.arch();
        let rolling_friction = Lanes::from_fn(arch, |k| *rolling_frictions[k]);
        let magnitude = rolling_friction * normal.compressive_force();
        let bodies = &kinematics.bodies;
        let torque_j = bodies.radius_j.is_finite().select3(
            (-unit_or_zero_lanes(&kinematics.angular_velocity_j))
                .scale(magnitude * bodies.radius_j),
            Vector3s::zeros(arch),
        );
        RollingTorques {
            torque_i: (-unit_or_zero_lanes(&kinematics.angular_velocity_i))
                .scale(magnitude * bodies.radius_i),
            torque_j,
        }
    }
}

/// [`unit_or_zero`] lane by lane.
#[inline(always)]
fn unit_or_zero_lanes<A: LaneArch>(vector: &Vector3s<A>) -> Vector3s<A> {
    let length = vector.norm_squared().sqrt();
    length.gt(length.splat_like(0.0)).select3(vector.divide(length), Vector3s::zeros(vector.arch()))
}

/// The elastic–plastic spring–dashpot rolling model with viscous damping ratio `η_r`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Epsd {
    viscous_damping: f64,
}

impl Default for Epsd {
    /// `η_r = 0.3`, the value Ai et al. (2011) recommend.
    fn default() -> Self {
        Self { viscous_damping: 0.3 }
    }
}

impl Epsd {
    /// The LIGGGHTS `epsd2` stiffness prefactor.
    pub const STIFFNESS_PREFACTOR: f64 = 2.25;

    /// An EPSD model with viscous damping ratio `η_r ≥ 0` (0 reproduces LIGGGHTS `epsd2`).
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] naming `rolling_viscous_damping`.
    pub fn new(viscous_damping: f64) -> Result<Self, ParamError> {
        require_non_negative("rolling_viscous_damping", viscous_damping)?;
        Ok(Self { viscous_damping })
    }

    /// The viscous damping ratio `η_r`.
    pub fn viscous_damping(&self) -> f64 {
        self.viscous_damping
    }
}

/// The rolling spring of one contact.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RollingSpring {
    /// Spring torque on body *i* (N m).
    pub torque: Vector3<f64>,
}

impl RollingModel for Epsd {
    type Pair = f64;
    type History = RollingSpring;
    const NAME: &'static str = "epsd";

    fn pair(&self, coefficients: &PairCoefficients) -> Result<f64, ParamError> {
        require_non_negative("rolling_friction", coefficients.rolling_friction)
    }

    #[inline(always)]
    fn torque(
        &self,
        rolling_friction: &f64,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        history: &mut RollingSpring,
    ) -> RollingTorque {
        let bodies = &kinematics.bodies;
        let normal_direction = &kinematics.normal;
        let relative_spin = kinematics.angular_velocity_i - kinematics.angular_velocity_j;
        let rolling_rate = relative_spin - normal_direction * relative_spin.dot(normal_direction);
        let effective_radius = bodies.effective_radius();
        let stiffness = Self::STIFFNESS_PREFACTOR
            * normal.stiffness
            * rolling_friction
            * rolling_friction
            * effective_radius
            * effective_radius;
        let spring = rotate_into_plane(history.torque, normal_direction)
            - rolling_rate * (stiffness * kinematics.dt);
        let cap = rolling_friction * effective_radius * normal.compressive_force();
        let spring_squared = spring.norm_squared();
        let total = if spring_squared > cap * cap {
            history.torque = spring * (cap / spring_squared.sqrt());
            history.torque
        } else if self.viscous_damping == 0.0 {
            // LIGGGHTS `epsd2`: no dashpot, the spring is the torque (and is within the cap).
            history.torque = spring;
            spring
        } else {
            history.torque = spring;
            let inverse_inertia = 1.0 / (1.4 * bodies.mass_i * bodies.radius_i * bodies.radius_i)
                + 1.0 / (1.4 * bodies.mass_j * bodies.radius_j * bodies.radius_j);
            let damping = self.viscous_damping * 2.0 * (stiffness / inverse_inertia).sqrt();
            let total = spring - rolling_rate * damping;
            // The dashpot may not lift the torque above full mobilisation either: when the
            // normal force rises, the spring drops below the cap while the sphere still rolls
            // fast, and an uncapped dashpot would then brake it far harder than μr R* Fn.
            let total_squared = total.norm_squared();
            if total_squared > cap * cap { total * (cap / total_squared.sqrt()) } else { total }
        };
        RollingTorque { torque_i: total, torque_j: -total }
    }

    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        rolling_frictions: [&f64; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        histories: &mut [RollingSpring; LANES],
    ) -> RollingTorques<A> {
        let arch = kinematics.arch();
        let rolling_friction = Lanes::from_fn(arch, |k| *rolling_frictions[k]);
        let bodies = &kinematics.bodies;
        let normal_direction = &kinematics.normal;
        let relative_spin = kinematics.angular_velocity_i - kinematics.angular_velocity_j;
        let rolling_rate =
            relative_spin - normal_direction.scale(relative_spin.dot(normal_direction));
        let effective_radius = bodies.effective_radius();
        let stiffness = Self::STIFFNESS_PREFACTOR
            * normal.stiffness
            * rolling_friction
            * rolling_friction
            * effective_radius
            * effective_radius;
        let history = Vector3s::from_fn(arch, |k| histories[k].torque);
        let spring = lanes::rotate_into_plane(history, normal_direction)
            - rolling_rate.scale(stiffness * kinematics.dt);
        let cap = rolling_friction * effective_radius * normal.compressive_force();
        let spring_squared = spring.norm_squared();
        let slipping = spring_squared.gt(cap * cap);
        let capped = spring.scale(cap / spring_squared.sqrt());
        let kept = slipping.select3(capped, spring);
        for (history, torque) in histories.iter_mut().zip(kept.to_array()) {
            history.torque = torque;
        }
        let total = if self.viscous_damping == 0.0 {
            kept
        } else {
            let inverse_inertia = 1.0 / (1.4 * bodies.mass_i * bodies.radius_i * bodies.radius_i)
                + 1.0 / (1.4 * bodies.mass_j * bodies.radius_j * bodies.radius_j);
            let damping = self.viscous_damping * 2.0 * (stiffness / inverse_inertia).sqrt();
            let damped = spring - rolling_rate.scale(damping);
            let damped_squared = damped.norm_squared();
            let over = damped_squared.gt(cap * cap);
            let damped = over.select3(damped.scale(cap / damped_squared.sqrt()), damped);
            slipping.select3(capped, damped)
        };
        RollingTorques { torque_i: total, torque_j: -total }
    }

    fn swap_history(history: &mut RollingSpring) {
        history.torque = -history.torque;
    }
}
