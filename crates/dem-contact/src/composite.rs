//! A contact law composed of a normal, a tangential, a cohesion and a rolling model.
//!
//! For one contact with overlap `δ`, unit normal `n` (from *i* to *j*), relative contact-point
//! velocity `v` (of *i* minus *j*):
//! - apart beyond the cohesion range (`δ ≤ −range`): no force, and the history is reset, so the
//!   next touch starts fresh (this is where HSCM forgets its residual overlap);
//! - apart within the range: only the cohesive attraction acts;
//! - in contact: the normal model gives `Fn` (pushing *i* away from *j*) and the tangential
//!   stiffness and damping; the tangential model gives `Ft`; the cohesion model an attraction
//!   `Fc`; the force on *i* is `(Fc − Fn) n + Ft`; the torques of `Ft` about the centres are
//!   `a_i n × Ft` and `a_j n × Ft` with the [`lever_arms`] (none on a wall); the rolling model
//!   adds its torques.

use nalgebra::Vector3;

use crate::kinematics::lever_arms;
use crate::lanes::{
    ContactForces, KinematicsLanes, LANES, LaneArch, Vector3s, force_lane_by_lane, unzip3,
};
use crate::{
    BodyPair, CohesionModel, ContactForce, ContactLaw, Kinematics, Material, NormalModel,
    PairCoefficients, ParamError, RollingModel, TangentialModel,
};

/// A law built from one model of each kind; its history is the tuple of theirs.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Composite<N, T, C, R> {
    /// The normal model.
    pub normal: N,
    /// The tangential (friction) model.
    pub tangential: T,
    /// The cohesion model.
    pub cohesion: C,
    /// The rolling-resistance model.
    pub rolling: R,
}

/// The mixed pair constants of a [`Composite`] law, one part per sub-model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompositePair<N, T, C, R> {
    /// The normal model's constants.
    pub normal: N,
    /// The tangential model's constants.
    pub tangential: T,
    /// The cohesion model's constants.
    pub cohesion: C,
    /// The rolling model's constants.
    pub rolling: R,
}

impl<N, T, C, R> Composite<N, T, C, R>
where
    N: NormalModel,
    T: TangentialModel,
    C: CohesionModel,
    R: RollingModel,
{
    /// Composes the four parts.
    pub fn new(normal: N, tangential: T, cohesion: C, rolling: R) -> Self {
        Self { normal, tangential, cohesion, rolling }
    }
}

type PairOf<N, T, C, R> = CompositePair<
    <N as NormalModel>::Pair,
    <T as TangentialModel>::Pair,
    <C as CohesionModel>::Pair,
    <R as RollingModel>::Pair,
>;

impl<N, T, C, R> ContactLaw for Composite<N, T, C, R>
where
    N: NormalModel,
    T: TangentialModel,
    C: CohesionModel,
    R: RollingModel,
{
    type History = (N::History, T::History, R::History);
    type Pair = PairOf<N, T, C, R>;
    const USES_BODY_LEVER: bool = R::USES_BODY_LEVER;

    fn name(&self) -> &'static str {
        N::NAME
    }

    /// The full combination with the rolling model's set-up, e.g. `"hscm + coulomb-spring +
    /// cohesion linear + rolling epsd (…)"` ([`RollingModel::describe`]).
    fn describe(&self) -> String {
        format!(
            "{} + {} + cohesion {} + rolling {}",
            N::NAME,
            T::NAME,
            C::NAME,
            self.rolling.describe()
        )
    }

    fn pair(
        &self,
        a: &Material,
        b: &Material,
        coefficients: &PairCoefficients,
    ) -> Result<Self::Pair, ParamError> {
        a.validate()?;
        b.validate()?;
        coefficients.validate()?;
        Ok(CompositePair {
            normal: self.normal.pair(a, b, coefficients)?,
            tangential: self.tangential.pair(coefficients)?,
            cohesion: self.cohesion.pair(coefficients)?,
            rolling: self.rolling.pair(coefficients)?,
        })
    }

    fn interaction_range(&self, pair: &Self::Pair, bodies: &BodyPair) -> f64 {
        self.cohesion.interaction_range(&pair.cohesion, bodies)
    }

    fn critical_time_step(&self, pair: &Self::Pair, bodies: &BodyPair) -> f64 {
        self.normal.critical_time_step(&pair.normal, bodies)
    }

    #[inline(always)]
    fn force(
        &self,
        pair: &Self::Pair,
        kinematics: &Kinematics,
        history: &mut Self::History,
    ) -> ContactForce {
        let overlap = kinematics.overlap;
        let bodies = &kinematics.bodies;
        let normal_direction = kinematics.normal;
        if overlap <= 0.0 {
            *history = Default::default();
            let attraction = self.cohesion.attraction(&pair.cohesion, overlap, bodies);
            return ContactForce {
                force: normal_direction * attraction,
                torque_i: Vector3::zeros(),
                torque_j: Vector3::zeros(),
            };
        }
        let (normal_history, tangential_history, rolling_history) = history;
        let response = self.normal.respond(
            &pair.normal,
            overlap,
            kinematics.approach_speed(),
            bodies,
            normal_history,
        );
        let tangential =
            self.tangential.force(&pair.tangential, &response, kinematics, tangential_history);
        let attraction = self.cohesion.attraction(&pair.cohesion, overlap, bodies);
        let rolling = self.rolling.torque(&pair.rolling, &response, kinematics, rolling_history);
        let (lever_i, lever_j) = lever_arms(bodies, overlap);
        let arm_torque = normal_direction.cross(&tangential);
        let torque_j = if lever_j.is_finite() { arm_torque * lever_j } else { Vector3::zeros() };
        ContactForce {
            force: normal_direction * (attraction - response.force) + tangential,
            torque_i: arm_torque * lever_i + rolling.torque_i,
            torque_j: torque_j + rolling.torque_j,
        }
    }

    /// Each sub-model in lanes. A group with a lane apart (within a cohesion range, a rare
    /// case) goes lane by lane through [`ContactLaw::force`] instead: the sub-models are
    /// defined for touching contacts only.
    #[inline(always)]
    fn force_lanes<A: LaneArch>(
        &self,
        pairs: [&Self::Pair; LANES],
        kinematics: &KinematicsLanes<A>,
        histories: &mut [Self::History; LANES],
    ) -> ContactForces<A> {
        let overlap = kinematics.overlap;
        if overlap.le(overlap.splat_like(0.0)).any() {
            return force_lane_by_lane(self, pairs, kinematics, histories);
        }
        let bodies = &kinematics.bodies;
        let normal_direction = kinematics.normal;
        let (mut normal_histories, mut tangential_histories, mut rolling_histories) =
            unzip3(histories);
        let response = self.normal.respond_lanes(
            pairs.map(|p| &p.normal),
            overlap,
            kinematics.approach_speed(),
            bodies,
            &mut normal_histories,
        );
        let tangential = self.tangential.force_lanes(
            pairs.map(|p| &p.tangential),
            &response,
            kinematics,
            &mut tangential_histories,
        );
        let attraction =
            self.cohesion.attraction_lanes(pairs.map(|p| &p.cohesion), overlap, bodies);
        let rolling = self.rolling.torque_lanes(
            pairs.map(|p| &p.rolling),
            &response,
            kinematics,
            &mut rolling_histories,
        );
        for (k, history) in histories.iter_mut().enumerate() {
            *history = (normal_histories[k], tangential_histories[k], rolling_histories[k]);
        }
        let (lever_i, lever_j) = bodies.lever_arms(overlap);
        let arm_torque = normal_direction.cross(&tangential);
        let torque_j = lever_j
            .is_finite()
            .select3(arm_torque.scale(lever_j), Vector3s::zeros(kinematics.arch()));
        ContactForces {
            force: normal_direction.scale(attraction - response.force) + tangential,
            torque_i: arm_torque.scale(lever_i) + rolling.torque_i,
            torque_j: torque_j + rolling.torque_j,
        }
    }

    fn swap_history(history: &mut Self::History) {
        N::swap_history(&mut history.0);
        T::swap_history(&mut history.1);
        R::swap_history(&mut history.2);
    }
}
