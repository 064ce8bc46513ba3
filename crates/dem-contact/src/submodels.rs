//! The four parts a contact law is composed of, and what passes between them.
//!
//! A [`Composite`](crate::Composite) law is built from one model of each kind:
//! - a [`NormalModel`] (HSCM, Hertz–Mindlin, Hooke): the normal force, and the tangential
//!   stiffness and damping that go with it (they depend on the normal law's stiffness);
//! - a [`TangentialModel`] (the Coulomb-capped spring): the friction force;
//! - a [`CohesionModel`] (none, linear): an attraction added in the normal direction;
//! - a [`RollingModel`] (none, CDT, EPSD): a torque resisting rolling.
//!
//! Each part has its own mixed pair constants and its own per-contact history; the composite's
//! are the tuples of theirs, so a new part is one file and composes with all the others.

use std::fmt::Debug;

use nalgebra::Vector3;

use crate::lanes::{
    BodyPairs, KinematicsLanes, LANES, LaneArch, Lanes, NormalResponses, RollingTorques, Vector3s,
};
use crate::{BodyPair, Kinematics, Material, PairCoefficients, ParamError};

/// Bounds every per-contact history type satisfies.
pub trait HistoryState: Copy + Default + Send + Sync + Debug + PartialEq + 'static {}
impl<T: Copy + Default + Send + Sync + Debug + PartialEq + 'static> HistoryState for T {}

/// Bounds every mixed pair-constant type satisfies.
pub trait PairState: Copy + Send + Sync + Debug + 'static {}
impl<T: Copy + Send + Sync + Debug + 'static> PairState for T {}

/// What a normal model tells the other parts about one contact at one step.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NormalResponse {
    /// Normal force on body *i* pushing it away from *j* (N), elastic plus viscous. Laws whose
    /// restitution relies on it (Hertz–Mindlin, Hooke) may return a small negative (pulling)
    /// value at the end of an impact; HSCM never does.
    pub force: f64,
    /// The normal stiffness `kn` (N/m) as the rolling spring reads it (LIGGGHTS convention:
    /// the secant `Fn/δ` for Hertz, the spring constant for linear and hysteretic laws).
    pub stiffness: f64,
    /// Tangential spring stiffness `kt` (N/m).
    pub tangential_stiffness: f64,
    /// Tangential dashpot coefficient (N s/m).
    pub tangential_damping: f64,
}

impl NormalResponse {
    /// The force that caps friction and rolling torque: the normal force, never below zero (N).
    #[inline(always)]
    pub fn compressive_force(&self) -> f64 {
        self.force.max(0.0)
    }
}

/// The normal part of a contact law, which also sets the tangential stiffness and damping.
pub trait NormalModel: Copy + Send + Sync + Debug + 'static {
    /// Mixed material-pair constants.
    type Pair: PairState;
    /// Per-contact history (e.g. the residual overlap); `Default` is a fresh contact.
    type History: HistoryState;
    /// The name under which the model is registered, e.g. `"hscm"`.
    const NAME: &'static str;

    /// Mixes two materials and the pair coefficients (against a wall: the particle's material
    /// first, as [`ContactLaw::pair`](crate::ContactLaw::pair) documents).
    ///
    /// # Errors
    /// [`ParamError`] naming the offending parameter and its range.
    fn pair(
        &self,
        a: &Material,
        b: &Material,
        coefficients: &PairCoefficients,
    ) -> Result<Self::Pair, ParamError>;

    /// Critical time step (s) for the two bodies.
    fn critical_time_step(&self, pair: &Self::Pair, bodies: &BodyPair) -> f64;

    /// The normal response at overlap `overlap > 0` and approach speed `approach_speed`
    /// (`v · n`, positive while approaching), updating the history.
    fn respond(
        &self,
        pair: &Self::Pair,
        overlap: f64,
        approach_speed: f64,
        bodies: &BodyPair,
        history: &mut Self::History,
    ) -> NormalResponse;

    /// [`NormalModel::respond`] for [`LANES`] contacts, bit for bit the same on each lane
    /// (see [`crate::lanes`]); the default calls it lane by lane.
    #[inline(always)]
    fn respond_lanes<A: LaneArch>(
        &self,
        pairs: [&Self::Pair; LANES],
        overlap: Lanes<A>,
        approach_speed: Lanes<A>,
        bodies: &BodyPairs<A>,
        histories: &mut [Self::History; LANES],
    ) -> NormalResponses<A> {
        let (overlaps, speeds) = (overlap.to_array(), approach_speed.to_array());
        let pairs_of_bodies = bodies.to_array();
        let responses = std::array::from_fn(|k| {
            self.respond(pairs[k], overlaps[k], speeds[k], &pairs_of_bodies[k], &mut histories[k])
        });
        NormalResponses::gather(overlap.arch(), &responses)
    }

    /// Turns the history round for the pair seen as (j, i); twice is the identity.
    fn swap_history(_history: &mut Self::History) {}
}

/// The tangential (friction) part of a contact law.
pub trait TangentialModel: Copy + Send + Sync + Debug + 'static {
    /// Mixed pair constants (e.g. the friction coefficient).
    type Pair: PairState;
    /// Per-contact history (e.g. the tangential spring); `Default` is a fresh contact.
    type History: HistoryState;
    /// A short name for reports.
    const NAME: &'static str;

    /// Reads the pair coefficients it needs.
    ///
    /// # Errors
    /// [`ParamError`] naming the offending coefficient.
    fn pair(&self, coefficients: &PairCoefficients) -> Result<Self::Pair, ParamError>;

    /// The tangential force on body *i* (N), perpendicular to `kinematics.normal`.
    fn force(
        &self,
        pair: &Self::Pair,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        history: &mut Self::History,
    ) -> Vector3<f64>;

    /// [`TangentialModel::force`] for [`LANES`] contacts, bit for bit the same on each lane
    /// (see [`crate::lanes`]); the default calls it lane by lane.
    #[inline(always)]
    fn force_lanes<A: LaneArch>(
        &self,
        pairs: [&Self::Pair; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        histories: &mut [Self::History; LANES],
    ) -> Vector3s<A> {
        let (responses, contacts) = (normal.to_array(), kinematics.to_array());
        Vector3s::from_fn(kinematics.arch(), |k| {
            self.force(pairs[k], &responses[k], &contacts[k], &mut histories[k])
        })
    }

    /// Turns the history round for the pair seen as (j, i); twice is the identity.
    fn swap_history(_history: &mut Self::History) {}
}

/// An attraction in the normal direction, added to any normal model.
pub trait CohesionModel: Copy + Send + Sync + Debug + 'static {
    /// Mixed pair constants (e.g. the cohesion energy density).
    type Pair: PairState;
    /// A short name for reports and configuration, e.g. `"linear"`.
    const NAME: &'static str;

    /// Reads the pair coefficients it needs.
    ///
    /// # Errors
    /// [`ParamError`] naming the offending coefficient.
    fn pair(&self, coefficients: &PairCoefficients) -> Result<Self::Pair, ParamError>;

    /// Distance beyond touching (m) over which the attraction still acts.
    fn interaction_range(&self, _pair: &Self::Pair, _bodies: &BodyPair) -> f64 {
        0.0
    }

    /// The attraction (N, ≥ 0) pulling body *i* towards *j* at `overlap` (negative: apart).
    fn attraction(&self, pair: &Self::Pair, overlap: f64, bodies: &BodyPair) -> f64;

    /// [`CohesionModel::attraction`] for [`LANES`] contacts, bit for bit the same on each lane
    /// (see [`crate::lanes`]); the default calls it lane by lane.
    #[inline(always)]
    fn attraction_lanes<A: LaneArch>(
        &self,
        pairs: [&Self::Pair; LANES],
        overlap: Lanes<A>,
        bodies: &BodyPairs<A>,
    ) -> Lanes<A> {
        let (overlaps, pairs_of_bodies) = (overlap.to_array(), bodies.to_array());
        Lanes::from_fn(overlap.arch(), |k| {
            self.attraction(pairs[k], overlaps[k], &pairs_of_bodies[k])
        })
    }
}

/// Torques on the two bodies from a rolling model.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RollingTorque {
    /// Torque on body *i* (N m).
    pub torque_i: Vector3<f64>,
    /// Torque on body *j* (N m).
    pub torque_j: Vector3<f64>,
}

/// A torque that resists rolling.
pub trait RollingModel: Copy + Send + Sync + Debug + 'static {
    /// Mixed pair constants (e.g. the rolling friction coefficient).
    type Pair: PairState;
    /// Per-contact history (e.g. the rolling spring torque); `Default` is a fresh contact.
    type History: HistoryState;
    /// A short name for reports and configuration, e.g. `"epsd"`.
    const NAME: &'static str;
    /// Whether the model reads [`Kinematics::centre_offset_i`] and `_j` (its lever is the
    /// distance from the contact point to the particle's centre of mass); the engine fills them
    /// only then.
    const USES_BODY_LEVER: bool = false;

    /// The whole set-up in one line for reports, `--check` and `result.json`: the name, the
    /// reference whose equations it reproduces, its settings and its caps.
    fn describe(&self) -> String {
        Self::NAME.to_owned()
    }

    /// Reads the pair coefficients it needs.
    ///
    /// # Errors
    /// [`ParamError`] naming the offending coefficient.
    fn pair(&self, coefficients: &PairCoefficients) -> Result<Self::Pair, ParamError>;

    /// The rolling torques for a touching contact.
    fn torque(
        &self,
        pair: &Self::Pair,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        history: &mut Self::History,
    ) -> RollingTorque;

    /// [`RollingModel::torque`] for [`LANES`] contacts, bit for bit the same on each lane
    /// (see [`crate::lanes`]); the default calls it lane by lane.
    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        pairs: [&Self::Pair; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        histories: &mut [Self::History; LANES],
    ) -> RollingTorques<A> {
        let (responses, contacts) = (normal.to_array(), kinematics.to_array());
        let torques = std::array::from_fn(|k| {
            self.torque(pairs[k], &responses[k], &contacts[k], &mut histories[k])
        });
        RollingTorques::gather(kinematics.arch(), &torques)
    }

    /// Turns the history round for the pair seen as (j, i); twice is the identity.
    fn swap_history(_history: &mut Self::History) {}
}

/// Rotates a history vector into the plane perpendicular to `normal`, keeping its length.
///
/// Used for the tangential and rolling springs, whose contact plane turns as the bodies move.
#[inline(always)]
pub fn rotate_into_plane(vector: Vector3<f64>, normal: &Vector3<f64>) -> Vector3<f64> {
    let length_squared = vector.norm_squared();
    let projected = vector - normal * vector.dot(normal);
    let projected_squared = projected.norm_squared();
    // Rescale only a modest tilt (the normal turns by a small angle per step); a vector that
    // was nearly along the normal has no meaningful in-plane direction to stretch.
    if projected_squared > 0.25 * length_squared {
        projected * (length_squared / projected_squared).sqrt()
    } else {
        projected
    }
}
