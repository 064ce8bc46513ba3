//! Hertz–Mindlin (no slip), as in EDEM and LIGGGHTS `model hertz` + `tangential history`.
//!
//! - Normal: `Fn = 4/3 E* sqrt(R*) δ^1.5 − 2 sqrt(5/6) β sqrt(Sn m*) v_n`, `Sn = 2 E* sqrt(R* δ)`,
//!   `β = ln e / sqrt(ln² e + π²)` (Tsuji-type dashpot; with this factor a head-on impact
//!   rebounds with exactly `e` — checked in the Chung & Ooi test 3).
//! - Tangential: stiffness `St = 8 G* sqrt(R* δ)`, dashpot `2 sqrt(5/6) β sqrt(St m*)`, applied to
//!   the spring of [`CoulombSpring`](crate::CoulombSpring) (rotated into the current tangent
//!   plane, capped by `μ Fn`).
//! - The normal force is **not** clipped at zero: clipping the small pull of the dashpot at the
//!   end of an impact would raise the rebound above `e` (to 0.21 for an input of 0.05), so,
//!   as LIGGGHTS does by default, it is left; friction and rolling are capped with `max(Fn, 0)`.
//! - Rolling models read the secant stiffness `kn = 4/3 E* sqrt(R* δ)` (LIGGGHTS convention).
//! - Critical time step: the Rayleigh time `π R sqrt(ρ/G) / (0.1631 ν + 0.8766)` of the smaller
//!   touching sphere, taking the smaller of the two materials' values (rigid ones excluded),
//!   because the pair constants are symmetric and do not know which material is which body's.
//!   The Rayleigh time presumes the touching body is a solid sphere of that radius. A clump
//!   sphere can be lighter than that (overlapping spheres, several spheres on one neighbour,
//!   lever arms: the body's contact mass, see dem-integrator's templates), and a spring's period
//!   goes as `√m`, so the step is shortened by `√(m* / m*ₛ)` when the pair's effective mass `m*`
//!   is below `m*ₛ`, that of solid spheres of the two radii at the smaller of the two
//!   densities. A single solid sphere (of either material) is never shortened.

use crate::laws::require_one_deformable;
use crate::material::{effective_shear_modulus, effective_youngs_modulus};
use crate::registry::{FromSpec, LawSpec};
use crate::{BodyPair, Material, NormalModel, NormalResponse, PairCoefficients, ParamError};

/// `2 sqrt(5/6)`, the dashpot factor of Hertz–Mindlin.
const DASHPOT_FACTOR: f64 = 1.825_741_858_350_553_7;

/// The Hertz–Mindlin no-slip normal law (it carries no settings).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HertzMindlin;

/// Hertz–Mindlin pair constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HertzMindlinPair {
    /// Effective Young's modulus `E*` (Pa).
    pub effective_youngs_modulus: f64,
    /// Effective shear modulus `G*` (Pa).
    pub effective_shear_modulus: f64,
    /// `−2 sqrt(5/6) β` (≥ 0), the dashpot prefactor.
    pub dashpot_prefactor: f64,
    /// Smallest Rayleigh time per unit radius of the two materials (s/m).
    pub rayleigh_time_per_radius: f64,
    /// The smaller of the two densities (kg/m³): the solid sphere the Rayleigh time presumes.
    pub reference_density: f64,
}

impl NormalModel for HertzMindlin {
    type Pair = HertzMindlinPair;
    type History = ();
    const NAME: &'static str = "hertz-mindlin";

    fn pair(
        &self,
        a: &Material,
        b: &Material,
        coefficients: &PairCoefficients,
    ) -> Result<HertzMindlinPair, ParamError> {
        require_one_deformable(a, b)?;
        let rayleigh = match (a.rayleigh_time_per_radius(), b.rayleigh_time_per_radius()) {
            (Some(x), Some(y)) => x.min(y),
            (Some(x), None) | (None, Some(x)) => x,
            (None, None) => f64::INFINITY,
        };
        Ok(HertzMindlinPair {
            effective_youngs_modulus: effective_youngs_modulus(a, b),
            effective_shear_modulus: effective_shear_modulus(a, b),
            dashpot_prefactor: -DASHPOT_FACTOR * coefficients.damping_ratio_beta(),
            rayleigh_time_per_radius: rayleigh,
            reference_density: a.density.min(b.density),
        })
    }

    fn critical_time_step(&self, pair: &HertzMindlinPair, bodies: &BodyPair) -> f64 {
        let rayleigh = pair.rayleigh_time_per_radius * bodies.radius_i.min(bodies.radius_j);
        let solid = |r: f64| pair.reference_density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let solid_pair =
            BodyPair { mass_i: solid(bodies.radius_i), mass_j: solid(bodies.radius_j), ..*bodies };
        let lightness = bodies.effective_mass() / solid_pair.effective_mass();
        if lightness < 1.0 { rayleigh * lightness.sqrt() } else { rayleigh }
    }

    #[inline(always)]
    fn respond(
        &self,
        pair: &HertzMindlinPair,
        overlap: f64,
        approach_speed: f64,
        bodies: &BodyPair,
        _history: &mut (),
    ) -> NormalResponse {
        let effective_mass = bodies.effective_mass();
        let contact_radius = (bodies.effective_radius() * overlap).sqrt();
        let normal_stiffness = 2.0 * pair.effective_youngs_modulus * contact_radius;
        let tangential_stiffness = 8.0 * pair.effective_shear_modulus * contact_radius;
        let secant_stiffness = 2.0 / 3.0 * normal_stiffness;
        let damping = pair.dashpot_prefactor * (normal_stiffness * effective_mass).sqrt();
        NormalResponse {
            force: secant_stiffness * overlap + damping * approach_speed,
            stiffness: secant_stiffness,
            tangential_stiffness,
            tangential_damping: pair.dashpot_prefactor
                * (tangential_stiffness * effective_mass).sqrt(),
        }
    }
}

impl FromSpec for HertzMindlin {
    fn from_spec(_spec: &LawSpec) -> Result<Self, ParamError> {
        Ok(Self)
    }
}
