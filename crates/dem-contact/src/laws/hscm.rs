//! The hysteretic spring contact model (HSCM, Walton–Braun type), as EDEM describes it.
//!
//! # Normal force
//! With overlap `δ`, residual (plastic) overlap `δ0` held per contact, `R*` and `m*` the
//! effective radius and mass:
//! - loading stiffness `K1 = 5 R* min(Yi, Yj)` (Walton 2006; EDEM), `Y` each material's yield
//!   strength (default estimate `0.003 E`, see [`Material::yield_strength_or_estimate`]);
//! - unloading/reloading stiffness `K2 = K1 / e²`, from `e = sqrt(K1 / K2)`;
//! - on the virgin curve (`K1 δ ≤ K2 (δ − δ0)`): `F = K1 δ` and `δ0 = δ (1 − K1/K2)`;
//! - below it: `F = K2 (δ − δ0)` with `δ0` unchanged (unloading, or reloading up to the
//!   previous maximum, where the two lines meet and loading continues on `K1`);
//! - `δ ≤ δ0`: `F = 0`; the contact is open but `δ0` is remembered until the bodies separate
//!   (`δ ≤ 0`), after which a new contact starts on the virgin curve (EDEM: old contact spots
//!   are not remembered).
//!
//! The rule is written as `F_el = min(K1 δ, K2 (δ − δ0))⁺` and `δ0 = max(δ0, δ (1 − e²))`, which is
//! the source's three-case law without its lost second condition.
//!
//! # Choices where the sources are silent (documented here, tested in `tests/contact_laws.rs`)
//! - **Damping factor** `ζ` (default 0.05, EDEM's): a viscous normal dashpot
//!   `c_n = 2 ζ sqrt(m* k)`, `k` the stiffness of the branch in use (`K1` on the virgin curve, `K2`
//!   below it), i.e. `ζ` is the fraction of critical damping of that branch. It acts only while
//!   the elastic force is positive and the total never pulls (`F = max(F_el + c_n v_n, 0)`).
//!   It dissipates on top of the hysteresis, so with `ζ > 0` the rebound is below `e`; the
//!   rebound is exactly `e` with `ζ = 0`, and the closed form for `ζ > 0` is in the tests.
//! - **Tangential stiffness factor** `f_t` (default 0.95): a linear tangential spring of
//!   stiffness `k_t = f_t K1` with dashpot `c_t = 2 ζ sqrt(m* k_t)`, capped by Coulomb `μ F_n`
//!   (see [`CoulombSpring`](crate::CoulombSpring)).
//! - **Rolling stiffness basis**: rolling models read `kn = K1`.
//! - **Critical time step**: the period of the stiffest branch, `2π sqrt(m* / K2)`.

use crate::lanes::{BodyPairs, LANES, LaneArch, Lanes, NormalResponses};
use crate::laws::require_one_deformable;
use crate::material::{require_in_closed_open, require_positive};
use crate::registry::{FromSpec, LawSpec};
use crate::{BodyPair, Material, NormalModel, NormalResponse, PairCoefficients, ParamError};

/// The hysteretic spring normal law with its damping and tangential stiffness factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hscm {
    damping_factor: f64,
    tangential_stiffness_factor: f64,
}

impl Default for Hscm {
    /// EDEM's defaults, which the study kept: damping factor 0.05, stiffness factor 0.95.
    fn default() -> Self {
        Self { damping_factor: 0.05, tangential_stiffness_factor: 0.95 }
    }
}

impl Hscm {
    /// An HSCM law with the given damping factor (fraction of critical, in `[0, 1)`) and
    /// tangential stiffness factor (`> 0`).
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] naming `damping_factor` or `tangential_stiffness_factor`.
    pub fn new(damping_factor: f64, tangential_stiffness_factor: f64) -> Result<Self, ParamError> {
        require_in_closed_open("damping_factor", damping_factor, 0.0, 1.0, "[0, 1)")?;
        require_positive("tangential_stiffness_factor", tangential_stiffness_factor)?;
        Ok(Self { damping_factor, tangential_stiffness_factor })
    }

    /// The damping factor `ζ`.
    pub fn damping_factor(&self) -> f64 {
        self.damping_factor
    }

    /// The tangential stiffness factor `f_t`.
    pub fn tangential_stiffness_factor(&self) -> f64 {
        self.tangential_stiffness_factor
    }

    /// The loading and unloading stiffnesses `(K1, K2)` (N/m) of a contact.
    pub fn stiffnesses(&self, pair: &HscmPair, bodies: &BodyPair) -> (f64, f64) {
        let loading = 5.0 * bodies.effective_radius() * pair.yield_strength;
        (loading, loading / pair.restitution_squared)
    }
}

/// HSCM pair constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HscmPair {
    /// `min(Yi, Yj)` (Pa).
    pub yield_strength: f64,
    /// `e² = K1 / K2`.
    pub restitution_squared: f64,
}

/// HSCM per-contact history.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HscmHistory {
    /// Residual (plastic) overlap `δ0` (m).
    pub residual_overlap: f64,
}

impl NormalModel for Hscm {
    type Pair = HscmPair;
    type History = HscmHistory;
    const NAME: &'static str = "hscm";

    fn pair(
        &self,
        a: &Material,
        b: &Material,
        coefficients: &PairCoefficients,
    ) -> Result<HscmPair, ParamError> {
        require_one_deformable(a, b)?;
        let yield_strength = a.yield_strength_or_estimate().min(b.yield_strength_or_estimate());
        Ok(HscmPair {
            yield_strength: require_positive("yield_strength", yield_strength)?,
            restitution_squared: coefficients.restitution * coefficients.restitution,
        })
    }

    fn critical_time_step(&self, pair: &HscmPair, bodies: &BodyPair) -> f64 {
        let (_, unloading) = self.stiffnesses(pair, bodies);
        std::f64::consts::TAU * (bodies.effective_mass() / unloading).sqrt()
    }

    #[inline(always)]
    fn respond(
        &self,
        pair: &HscmPair,
        overlap: f64,
        approach_speed: f64,
        bodies: &BodyPair,
        history: &mut HscmHistory,
    ) -> NormalResponse {
        let effective_mass = bodies.effective_mass();
        let (loading, unloading) = self.stiffnesses(pair, bodies);
        let virgin_force = loading * overlap;
        let unloading_force = unloading * (overlap - history.residual_overlap);
        let on_virgin_curve = virgin_force <= unloading_force;
        if on_virgin_curve {
            history.residual_overlap = overlap * (1.0 - pair.restitution_squared);
        }
        let (elastic, branch_stiffness) =
            if on_virgin_curve { (virgin_force, loading) } else { (unloading_force, unloading) };
        let damping = 2.0 * self.damping_factor * (effective_mass * branch_stiffness).sqrt();
        let force = if elastic > 0.0 { (elastic + damping * approach_speed).max(0.0) } else { 0.0 };
        let tangential_stiffness = self.tangential_stiffness_factor * loading;
        NormalResponse {
            force,
            stiffness: loading,
            tangential_stiffness,
            tangential_damping: 2.0
                * self.damping_factor
                * (effective_mass * tangential_stiffness).sqrt(),
        }
    }

    #[inline(always)]
    fn respond_lanes<A: LaneArch>(
        &self,
        pairs: [&HscmPair; LANES],
        overlap: Lanes<A>,
        approach_speed: Lanes<A>,
        bodies: &BodyPairs<A>,
        histories: &mut [HscmHistory; LANES],
    ) -> NormalResponses<A> {
        let arch = overlap.arch();
        let yield_strength = Lanes::from_fn(arch, |k| pairs[k].yield_strength);
        let restitution_squared = Lanes::from_fn(arch, |k| pairs[k].restitution_squared);
        let residual_overlap = Lanes::from_fn(arch, |k| histories[k].residual_overlap);
        let effective_mass = bodies.effective_mass();
        let loading = 5.0 * bodies.effective_radius() * yield_strength;
        let unloading = loading / restitution_squared;
        let virgin_force = loading * overlap;
        let unloading_force = unloading * (overlap - residual_overlap);
        let on_virgin_curve = virgin_force.le(unloading_force);
        let residual_overlap = on_virgin_curve
            .select(overlap * (1.0 - restitution_squared), residual_overlap)
            .to_array();
        for (history, residual) in histories.iter_mut().zip(residual_overlap) {
            history.residual_overlap = residual;
        }
        let elastic = on_virgin_curve.select(virgin_force, unloading_force);
        let branch_stiffness = on_virgin_curve.select(loading, unloading);
        let damping = 2.0 * self.damping_factor * (effective_mass * branch_stiffness).sqrt();
        let zero = overlap.splat_like(0.0);
        let force = elastic.gt(zero).select((elastic + damping * approach_speed).max(zero), zero);
        let tangential_stiffness = self.tangential_stiffness_factor * loading;
        NormalResponses {
            force,
            stiffness: loading,
            tangential_stiffness,
            tangential_damping: 2.0
                * self.damping_factor
                * (effective_mass * tangential_stiffness).sqrt(),
        }
    }
}

impl FromSpec for Hscm {
    fn from_spec(spec: &LawSpec) -> Result<Self, ParamError> {
        Self::new(spec.damping_factor, spec.tangential_stiffness_factor)
    }
}
