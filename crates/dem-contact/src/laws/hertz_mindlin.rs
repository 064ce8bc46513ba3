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
//!   touching sphere. Between two particles it takes the smaller of the two materials' values
//!   (rigid ones excluded), because the pair constants are symmetric and a caller may pass the
//!   bodies either way round. Against a wall (body *j* infinite, made of the pair's second
//!   material, as the engine calls it) only the particle's material counts: the Rayleigh time is
//!   the time a surface wave takes to cross a *moving* sphere, and a wall has none. This is
//!   EDEM's rule (its Rayleigh step is computed from particle materials only); taking a steel
//!   wall's Rayleigh time instead would step about 50× shorter than a straw needs, for nothing:
//!   the contact's stiffness `E*` is set by the soft particle either way.
//!   The Rayleigh time presumes the touching body is a solid sphere of that radius. A clump
//!   sphere can be lighter than that (overlapping spheres, several spheres on one neighbour,
//!   lever arms: the body's contact mass, see dem-integrator's templates), and a spring's period
//!   goes as `√m`, so the step is shortened by `√(m* / m*ₛ)` when the pair's effective mass `m*`
//!   is below `m*ₛ`, that of solid spheres of the two radii at the smaller of the two particle
//!   densities (the particle's own density against a wall). A single solid sphere (of either
//!   material) is never shortened.

use crate::lanes::{BodyPairs, LANES, LaneArch, Lanes, NormalResponses};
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
    /// Rayleigh time per unit radius of the first and second material (s/m; infinite for a
    /// rigid one).
    pub rayleigh_time_per_radius: [f64; 2],
    /// Densities of the first and second material (kg/m³): the solid spheres the Rayleigh time
    /// presumes.
    pub density: [f64; 2],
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
        let rayleigh = |m: &Material| m.rayleigh_time_per_radius().unwrap_or(f64::INFINITY);
        Ok(HertzMindlinPair {
            effective_youngs_modulus: effective_youngs_modulus(a, b),
            effective_shear_modulus: effective_shear_modulus(a, b),
            dashpot_prefactor: -DASHPOT_FACTOR * coefficients.damping_ratio_beta(),
            rayleigh_time_per_radius: [rayleigh(a), rayleigh(b)],
            density: [a.density, b.density],
        })
    }

    fn critical_time_step(&self, pair: &HertzMindlinPair, bodies: &BodyPair) -> f64 {
        let [rayleigh_a, rayleigh_b] = pair.rayleigh_time_per_radius;
        let against_wall = bodies.j_is_wall();
        // A rigid particle on a deformable wall has no Rayleigh time of its own: the wall's is
        // the only scale left.
        let (per_radius, density) = if against_wall && rayleigh_a.is_finite() {
            (rayleigh_a, pair.density[0])
        } else {
            (rayleigh_a.min(rayleigh_b), pair.density[0].min(pair.density[1]))
        };
        let rayleigh = per_radius * bodies.radius_i.min(bodies.radius_j);
        let solid = |r: f64| density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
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

    #[inline(always)]
    fn respond_lanes<A: LaneArch>(
        &self,
        pairs: [&HertzMindlinPair; LANES],
        overlap: Lanes<A>,
        approach_speed: Lanes<A>,
        bodies: &BodyPairs<A>,
        _histories: &mut [(); LANES],
    ) -> NormalResponses<A> {
        let arch = overlap.arch();
        let youngs = Lanes::from_fn(arch, |k| pairs[k].effective_youngs_modulus);
        let shear = Lanes::from_fn(arch, |k| pairs[k].effective_shear_modulus);
        let prefactor = Lanes::from_fn(arch, |k| pairs[k].dashpot_prefactor);
        let effective_mass = bodies.effective_mass();
        let contact_radius = (bodies.effective_radius() * overlap).sqrt();
        let normal_stiffness = 2.0 * youngs * contact_radius;
        let tangential_stiffness = 8.0 * shear * contact_radius;
        let secant_stiffness = 2.0 / 3.0 * normal_stiffness;
        let damping = prefactor * (normal_stiffness * effective_mass).sqrt();
        NormalResponses {
            force: secant_stiffness * overlap + damping * approach_speed,
            stiffness: secant_stiffness,
            tangential_stiffness,
            tangential_damping: prefactor * (tangential_stiffness * effective_mass).sqrt(),
        }
    }
}

impl FromSpec for HertzMindlin {
    fn from_spec(_spec: &LawSpec) -> Result<Self, ParamError> {
        Ok(Self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Rayleigh time `π R sqrt(ρ/G) / (0.1631 ν + 0.8766)` written out independently.
    fn rayleigh(m: &Material, radius: f64) -> f64 {
        std::f64::consts::PI * radius * (m.density / m.shear_modulus()).sqrt()
            / (0.1631 * m.poisson_ratio + 0.8766)
    }

    fn solid_sphere_mass(m: &Material, radius: f64) -> f64 {
        m.density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
    }

    fn coefficients() -> PairCoefficients {
        PairCoefficients {
            restitution: 0.5,
            friction: 0.5,
            rolling_friction: 0.0,
            cohesion_energy_density: 0.0,
        }
    }

    /// The study's straw (G 1 MPa) and steel (G 79 GPa), their pair in that order, and a 2.5 mm
    /// sphere radius.
    fn straw_steel() -> Result<(Material, Material, HertzMindlinPair, f64), ParamError> {
        let straw = Material::from_shear_modulus(300.0, 1.0e6, 0.35);
        let steel = Material::from_shear_modulus(7800.0, 7.9e10, 0.3);
        let pair = HertzMindlin.pair(&straw, &steel, &coefficients())?;
        Ok((straw, steel, pair, 0.0025))
    }

    #[test]
    fn against_a_wall_only_the_particle_material_sets_the_step() -> Result<(), ParamError> {
        let (straw, steel, pair, r) = straw_steel()?;
        let wall = BodyPair::against_wall(r, solid_sphere_mass(&straw, r));
        let dt = HertzMindlin.critical_time_step(&pair, &wall);
        // Same formula, same inputs: only rounding separates them.
        assert!((dt / rayleigh(&straw, r) - 1.0).abs() < 1e-12, "{dt}");
        // The steel wall's own Rayleigh time is far shorter; it must not be taken.
        assert!(rayleigh(&steel, r) < dt / 40.0);
        Ok(())
    }

    #[test]
    fn between_particles_the_faster_material_sets_the_step() -> Result<(), ParamError> {
        let (straw, steel, pair, r) = straw_steel()?;
        let bodies = BodyPair {
            radius_i: r,
            radius_j: r,
            mass_i: solid_sphere_mass(&straw, r),
            mass_j: solid_sphere_mass(&steel, r),
        };
        let dt = HertzMindlin.critical_time_step(&pair, &bodies);
        assert!((dt / rayleigh(&steel, r) - 1.0).abs() < 1e-12, "{dt}");
        let swapped = HertzMindlin.pair(&steel, &straw, &coefficients())?;
        assert_eq!(dt, HertzMindlin.critical_time_step(&swapped, &bodies.swapped()));
        Ok(())
    }

    #[test]
    fn a_light_clump_sphere_on_a_wall_steps_shorter_by_root_mass() -> Result<(), ParamError> {
        let (straw, _, pair, r) = straw_steel()?;
        let quarter = BodyPair::against_wall(r, solid_sphere_mass(&straw, r) / 4.0);
        let dt = HertzMindlin.critical_time_step(&pair, &quarter);
        assert!((dt / (rayleigh(&straw, r) / 2.0) - 1.0).abs() < 1e-12, "{dt}");
        Ok(())
    }

    #[test]
    fn a_rigid_particle_on_a_soft_wall_takes_the_wall_material() -> Result<(), ParamError> {
        let rubber = Material::from_shear_modulus(1100.0, 1.0e6, 0.45);
        let r = 0.003;
        let pair = HertzMindlin.pair(&Material::rigid(), &rubber, &coefficients())?;
        let dt = HertzMindlin
            .critical_time_step(&pair, &BodyPair::against_wall(r, solid_sphere_mass(&rubber, r)));
        assert!((dt / rayleigh(&rubber, r) - 1.0).abs() < 1e-12, "{dt}");
        Ok(())
    }
}
