//! Friction: a tangential spring–dashpot capped by Coulomb's law.
//!
//! The spring `ξ` (displacement of body *i*'s contact point relative to *j*'s) is rotated into
//! the current tangent plane each step, keeping its length, then grows by `v_t dt`. The trial
//! force is `−kt ξ − ct v_t` with `kt`, `ct` from the normal model. If it exceeds `μ Fn⁺`
//! (`Fn⁺ = max(Fn, 0)`, cohesion not included) the force is scaled onto the cap and the spring
//! is reset so that it alone carries the cap, `ξ = −Ft / kt` (slip; the dashpot does not
//! accumulate in the spring). This is Mindlin's no-slip spring with the total tangential force
//! limited by Coulomb friction, as EDEM's Hertz–Mindlin (no slip) documents it.
//!
//! LIGGGHTS `tangential history` (LIGGGHTS-PUBLIC `src/tangential_model_history.h`) differs in
//! three conventions, which this model does not follow:
//! - it adds `v_t dt` to the stored spring first and then *projects* the sum onto the tangent
//!   plane (the normal part is dropped and the length is not restored); here the stored spring
//!   is rotated, length kept, before the increment;
//! - it caps the *spring* force `kt |ξ|` at `μ |Fn|` and adds the dashpot only while the spring
//!   sticks (the total may then exceed `μ |Fn|`, and a slipping contact has no dashpot); here the
//!   total `−kt ξ − ct v_t` is capped;
//! - its cap takes `|Fn|` (the normal force with its damping, also while it pulls); here `Fn⁺`.
//!
//! The differences act only near the Coulomb limit and at the end of impacts; VALIDATION's
//! LIGGGHTS funnel cross-check (issue #28) measures what they leave between the two codes.

use nalgebra::Vector3;

use crate::lanes::{self, KinematicsLanes, LANES, LaneArch, Lanes, NormalResponses, Vector3s};
use crate::material::require_non_negative;
use crate::submodels::rotate_into_plane;
use crate::{Kinematics, NormalResponse, PairCoefficients, ParamError, TangentialModel};

/// The Coulomb-capped tangential spring–dashpot.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CoulombSpring;

/// The tangential spring of one contact.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TangentialSpring {
    /// Accumulated tangential displacement `ξ` of body *i* relative to *j* (m).
    pub displacement: Vector3<f64>,
}

impl TangentialModel for CoulombSpring {
    type Pair = f64;
    type History = TangentialSpring;
    const NAME: &'static str = "coulomb-spring";

    fn pair(&self, coefficients: &PairCoefficients) -> Result<f64, ParamError> {
        require_non_negative("friction", coefficients.friction)
    }

    #[inline(always)]
    fn force(
        &self,
        friction: &f64,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        history: &mut TangentialSpring,
    ) -> Vector3<f64> {
        let tangential_velocity = kinematics.tangential_velocity();
        let displacement = rotate_into_plane(history.displacement, &kinematics.normal)
            + tangential_velocity * kinematics.dt;
        let trial = -displacement * normal.tangential_stiffness
            - tangential_velocity * normal.tangential_damping;
        let cap = friction * normal.compressive_force();
        let trial_squared = trial.norm_squared();
        if trial_squared > cap * cap {
            let capped = trial * (cap / trial_squared.sqrt());
            history.displacement = if normal.tangential_stiffness > 0.0 {
                -capped / normal.tangential_stiffness
            } else {
                Vector3::zeros()
            };
            capped
        } else {
            history.displacement = displacement;
            trial
        }
    }

    #[inline(always)]
    fn force_lanes<A: LaneArch>(
        &self,
        frictions: [&f64; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        histories: &mut [TangentialSpring; LANES],
    ) -> Vector3s<A> {
        let arch = kinematics.arch();
        let friction = Lanes::from_fn(arch, |k| *frictions[k]);
        let spring = Vector3s::from_fn(arch, |k| histories[k].displacement);
        let tangential_velocity = kinematics.tangential_velocity();
        let displacement = lanes::rotate_into_plane(spring, &kinematics.normal)
            + tangential_velocity.scale(Lanes::splat(arch, kinematics.dt));
        let trial = (-displacement).scale(normal.tangential_stiffness)
            - tangential_velocity.scale(normal.tangential_damping);
        let cap = friction * normal.compressive_force();
        let trial_squared = trial.norm_squared();
        let slipping = trial_squared.gt(cap * cap);
        let capped = trial.scale(cap / trial_squared.sqrt());
        let stiff = normal.tangential_stiffness.gt(Lanes::splat(arch, 0.0));
        let reset =
            stiff.select3((-capped).divide(normal.tangential_stiffness), Vector3s::zeros(arch));
        let kept = slipping.select3(reset, displacement);
        for (history, displacement) in histories.iter_mut().zip(kept.to_array()) {
            history.displacement = displacement;
        }
        slipping.select3(capped, trial)
    }

    fn swap_history(history: &mut TangentialSpring) {
        history.displacement = -history.displacement;
    }
}
