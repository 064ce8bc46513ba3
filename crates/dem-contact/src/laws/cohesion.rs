//! Cohesion added in the normal direction.
//!
//! # Linear cohesion (EDEM "linear cohesion", LIGGGHTS `cohesion sjkr`)
//! `F = k A`, `k` the cohesion energy density (J/m³), `A` the contact area. We take
//! `A = 2π R* δ`: the small-overlap limit of the intersection circle of the two undeformed
//! spheres (`π a²` with `a² = 2 R* δ` for sphere–sphere, `2 R δ − δ²` → `2 R δ` for a wall),
//! which is what LIGGGHTS `sjkr` computes for small overlaps. Being linear in `δ`, it gives the
//! closed-form pull-off `F = 2π k R* δ` that the tests check. It acts only in contact
//! (`δ > 0`), so the interaction range is zero. (EDEM's V1/V2 differ from this by constant
//! factors: `k` values do not transfer between codes.)

use crate::lanes::{BodyPairs, LANES, LaneArch, Lanes};
use crate::material::require_non_negative;
use crate::{BodyPair, CohesionModel, PairCoefficients, ParamError};

/// No cohesion.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NoCohesion;

impl CohesionModel for NoCohesion {
    type Pair = ();
    const NAME: &'static str = "none";

    fn pair(&self, _coefficients: &PairCoefficients) -> Result<(), ParamError> {
        Ok(())
    }

    #[inline(always)]
    fn attraction(&self, _pair: &(), _overlap: f64, _bodies: &BodyPair) -> f64 {
        0.0
    }

    #[inline(always)]
    fn attraction_lanes<A: LaneArch>(
        &self,
        _pairs: [&(); LANES],
        overlap: Lanes<A>,
        _bodies: &BodyPairs<A>,
    ) -> Lanes<A> {
        overlap.splat_like(0.0)
    }
}

/// Linear cohesion, `F = 2π k R* δ` for `δ > 0`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LinearCohesion;

impl LinearCohesion {
    /// The contact area `A = 2π R* δ` (m²) the attraction is proportional to.
    #[inline(always)]
    pub fn contact_area(overlap: f64, bodies: &BodyPair) -> f64 {
        std::f64::consts::TAU * bodies.effective_radius() * overlap.max(0.0)
    }
}

impl CohesionModel for LinearCohesion {
    type Pair = f64;
    const NAME: &'static str = "linear";

    fn pair(&self, coefficients: &PairCoefficients) -> Result<f64, ParamError> {
        require_non_negative("cohesion_energy_density", coefficients.cohesion_energy_density)
    }

    #[inline(always)]
    fn attraction(&self, energy_density: &f64, overlap: f64, bodies: &BodyPair) -> f64 {
        energy_density * Self::contact_area(overlap, bodies)
    }

    #[inline(always)]
    fn attraction_lanes<A: LaneArch>(
        &self,
        densities: [&f64; LANES],
        overlap: Lanes<A>,
        bodies: &BodyPairs<A>,
    ) -> Lanes<A> {
        let energy_density = Lanes::from_fn(overlap.arch(), |k| *densities[k]);
        let area = std::f64::consts::TAU
            * bodies.effective_radius()
            * overlap.max(overlap.splat_like(0.0));
        energy_density * area
    }
}
