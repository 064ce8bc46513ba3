//! Pairwise contact laws for the discrete element method.
//!
//! This crate is where the contact physics lives. It knows nothing of neighbour search, particle
//! storage or files: it takes the kinematics of one contact and returns the force and torques.
//!
//! # The seam
//! A contact law implements [`ContactLaw`]. The engine is generic over its law, so the force loop is
//! monomorphised and there is no dynamic dispatch per contact. A runtime choice of law exists only
//! at the configuration boundary (see [`registry`]), where it is matched once per run.
//!
//! # Conventions (also in `ARCHITECTURE.md`)
//! - SI units throughout.
//! - The unit normal `n` points from body *i* to body *j*.
//! - The overlap `δ` is positive when the bodies interpenetrate and negative when they are apart
//!   (a cohesive law may still act while `-δ <` [`ContactLaw::interaction_range`]).
//! - The relative velocity is that of body *i*'s contact point minus body *j*'s, so `v · n > 0`
//!   means approach.
//! - [`ContactForce::force`] acts on body *i*; body *j* receives its opposite (Newton's third law).
//! - A wall is body *j* with infinite radius and infinite mass.
//! - Torques are about the centres of the touching spheres; the tangential force acts at the
//!   contact point given by [`lever_arms`], and [`Kinematics::between`] takes contact-point
//!   velocities at the same arms, so torque and work agree.
//!
//! # The laws
//! A law is a [`Composite`] of a [`NormalModel`] ([`Hscm`], [`HertzMindlin`], [`Hooke`]), a
//! [`TangentialModel`] ([`CoulombSpring`]), a [`CohesionModel`] ([`NoCohesion`],
//! [`LinearCohesion`]) and a [`RollingModel`] ([`NoRolling`], [`ConstantDirectionalTorque`],
//! [`Epsd`]). Each module states its equations and sources; choices the sources leave open are
//! written down where they are made. [`impact`] simulates a two-body impact with any law.

pub mod composite;
pub mod impact;
pub mod kinematics;
pub mod lanes;
pub mod laws;
pub mod material;
pub mod registry;
pub mod submodels;

pub use composite::{Composite, CompositePair};
pub use kinematics::{BodyMotion, BodyPair, ContactForce, Kinematics, lever_arms};
#[cfg(target_arch = "x86_64")]
pub use lanes::Avx;
pub use lanes::{
    BodyPairs, ContactForces, KinematicsLanes, LANES, LaneArch, Lanes, Mask, NormalResponses,
    Portable, RollingTorques, Vector3s,
};
pub use laws::cohesion::{LinearCohesion, NoCohesion};
pub use laws::hertz_mindlin::HertzMindlin;
pub use laws::hooke::Hooke;
pub use laws::hscm::Hscm;
pub use laws::rolling::{
    ConstantDirectionalTorque, ConstantDirectionalTorqueSphereLever, Epsd, Epsd2, NoRolling,
};
pub use laws::tangential::CoulombSpring;
pub use material::{Material, PairCoefficients, ParamError};
pub use registry::{CohesionSpec, FromSpec, LawSpec, LawVisitor, RollingLever, RollingSpec};
pub use submodels::{
    CohesionModel, NormalModel, NormalResponse, RollingModel, RollingTorque, TangentialModel,
};

/// A pairwise contact law.
///
/// Implementors hold law-wide settings (`self`), mix the two materials' properties and the pair's
/// coefficients once into [`ContactLaw::Pair`], and keep per-contact state in
/// [`ContactLaw::History`], which starts as `Default::default()` at first touch.
pub trait ContactLaw: Send + Sync {
    /// Per-contact state (tangential spring, residual overlap, rolling spring, ...).
    /// `Default` is a fresh contact.
    type History: Copy + Default + Send + Sync + std::fmt::Debug + PartialEq;
    /// Material-pair constants, mixed once when the world is built.
    type Pair: Copy + Send + Sync + std::fmt::Debug;

    /// A short stable name (used in reports and the registry).
    fn name(&self) -> &'static str;

    /// The law's whole set-up in one line (sub-models, their references and settings); the
    /// name by default.
    fn describe(&self) -> String {
        self.name().to_owned()
    }

    /// Whether [`ContactLaw::force`] reads [`Kinematics::centre_offset_i`] and `_j`; the engine
    /// computes them only for such a law (and leaves them zero otherwise).
    const USES_BODY_LEVER: bool = false;

    /// Mixes two materials and their pair coefficients into the constants this law needs.
    /// For a particle–wall pair the engine passes the particle's material as `a` and the wall's
    /// as `b`, and later calls [`critical_time_step`](Self::critical_time_step) with the
    /// particle as body *i*.
    ///
    /// # Errors
    /// [`ParamError`] naming the offending parameter and its allowed range.
    fn pair(
        &self,
        a: &Material,
        b: &Material,
        coefficients: &PairCoefficients,
    ) -> Result<Self::Pair, ParamError>;

    /// Distance beyond touching (m) at which the law still acts (for cohesion); the neighbour
    /// search widens its skin by the largest such range.
    fn interaction_range(&self, _pair: &Self::Pair, _bodies: &BodyPair) -> f64 {
        0.0
    }

    /// The critical time step (s) of this law for the given pair of bodies: the Rayleigh time for
    /// Hertzian laws, the spring period for linear and hysteretic ones.
    fn critical_time_step(&self, pair: &Self::Pair, bodies: &BodyPair) -> f64;

    /// The force on body *i* and the torques on both bodies for one contact, updating its history.
    fn force(
        &self,
        pair: &Self::Pair,
        kinematics: &Kinematics,
        history: &mut Self::History,
    ) -> ContactForce;

    /// [`ContactLaw::force`] for [`LANES`] contacts at once, each lane with its own pair
    /// constants and history; every lane must be touching (overlap > 0, or within
    /// [`ContactLaw::interaction_range`]).
    ///
    /// The results must equal `force`'s on each lane, bit for bit (the verification suite checks
    /// it). The default calls `force` lane by lane, so a law need not write this; one whose
    /// arithmetic is worth running in vector lanes overrides it ([`lanes`] explains how to keep
    /// the bits).
    #[inline(always)]
    fn force_lanes<A: LaneArch>(
        &self,
        pairs: [&Self::Pair; LANES],
        kinematics: &KinematicsLanes<A>,
        histories: &mut [Self::History; LANES],
    ) -> ContactForces<A> {
        lanes::force_lane_by_lane(self, pairs, kinematics, histories)
    }

    /// The contact was stored as (i, j) and is now seen as (j, i): turn the vector parts of the
    /// history round. Applying it twice must be the identity.
    fn swap_history(_history: &mut Self::History) {}
}
