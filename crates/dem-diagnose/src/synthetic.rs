//! Simulated piles written as if they were measurements: what `cargo xtask observe` and the
//! self-test's synthetic physical tests produce.
//!
//! Each pile becomes one repeat: its silhouette angles per azimuth, its height, base radius,
//! mass on the plate, surface profile (the engine's radial bins and azimuth sectors) and, with a
//! funnel, the funnel's discharge time, each with optional Gaussian measurement noise of a given
//! standard deviation per value
//! (`--noise angle=1deg,height=1mm,base_radius=2mm,mass=0.1g,profile=1mm,discharge=5ms`; a
//! missing entry is noise-free). Units in the file: degrees, millimetres, grams, seconds.

use crate::error::{Result, bail};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::config::MeasuredQuantity;
use crate::pipeline::PileValues;
use dem_calibrate::observations::{Measured, Profile, Quantity};
use dem_calibrate::units::Dimension;

/// Measurement noise: one standard deviation per value (SI).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Noise {
    /// Per angle (rad).
    pub angle: f64,
    /// Per height (m).
    pub height: f64,
    /// Per base radius (m).
    pub base_radius: f64,
    /// Per weighing (kg).
    pub mass: f64,
    /// Per profile height (m).
    pub profile: f64,
    /// Per discharge time (s).
    pub discharge: f64,
}

impl Noise {
    /// Parses `name=value+unit,…` (names: angle, height, base_radius, mass, profile,
    /// discharge).
    pub fn parse(spec: &str) -> Result<Self> {
        let mut noise = Self::default();
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let Some((name, value)) = item.split_once('=') else {
                bail!("noise `{item}`: expected name=value with a unit, e.g. angle=1deg");
            };
            let value = value.trim();
            let split = value
                .find(|c: char| {
                    !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-' || c == '+')
                })
                .unwrap_or(value.len());
            let (number, unit) = value.split_at(split);
            let number: f64 = number.parse().map_err(|_| {
                crate::error::invalid!("noise `{item}`: `{number}` is not a number")
            })?;
            if !(number.is_finite() && number >= 0.0) {
                bail!("noise `{item}`: the sd must be ≥ 0");
            }
            let (slot, dimension) = match name.trim() {
                "angle" => (&mut noise.angle, Dimension::Angle),
                "height" => (&mut noise.height, Dimension::Length),
                "base_radius" => (&mut noise.base_radius, Dimension::Length),
                "mass" => (&mut noise.mass, Dimension::Mass),
                "profile" => (&mut noise.profile, Dimension::Length),
                "discharge" => (&mut noise.discharge, Dimension::Time),
                other => bail!(
                    "noise `{item}`: unknown quantity `{other}` (angle, height, base_radius, mass, profile, discharge)"
                ),
            };
            let f = dimension
                .factor(unit.trim())
                .map_err(|e| crate::error::invalid!("noise `{item}`: {e}"))?;
            *slot = number * f;
        }
        Ok(noise)
    }
}

/// A standard normal draw (Box–Muller).
pub fn normal(rng: &mut Pcg64) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The random streams of measurement noise: one for the quantities measured since the first
/// release, one of its own for the discharge time, so that adding the discharge (engine
/// revision 6) left every other value's noise, for the same seed, as it was.
#[derive(Clone, Debug)]
pub struct NoiseDraws {
    /// Angles, heights, base radii, masses and profiles.
    pub pile: Pcg64,
    /// Discharge times.
    pub discharge: Pcg64,
}

impl NoiseDraws {
    /// Both streams from one seed (the pile stream is `Pcg64::seed_from_u64(seed)`).
    pub fn new(seed: u64) -> Self {
        // "disch" in ASCII: any constant gives a stream unrelated to the pile stream's.
        const DISCHARGE: u64 = 0x64_6973_6368;
        Self { pile: Pcg64::seed_from_u64(seed), discharge: Pcg64::seed_from_u64(seed ^ DISCHARGE) }
    }
}

/// `v` with Gaussian noise of standard deviation `sd` (none drawn when `sd` is 0).
fn jitter(v: f64, sd: f64, rng: &mut Pcg64) -> f64 {
    if sd > 0.0 { v + sd * normal(rng) } else { v }
}

/// The measurements of a set of repeated piles, with noise.
pub fn measured(piles: &[&PileValues], noise: &Noise, draws: &mut NoiseDraws) -> Measured {
    let rng = &mut draws.pile;
    let mut noisy = |v: f64, sd: f64| jitter(v, sd, rng);
    // A pile whose silhouettes could not be measured has no angle: like a photo that could not be
    // read, its repeat is missing from the angles only.
    let angles: Vec<Vec<f64>> = piles
        .iter()
        .filter(|p| !p.azimuth_angles.is_empty())
        .map(|p| p.azimuth_angles.iter().map(|a| noisy(*a, noise.angle).to_degrees()).collect())
        .collect();
    let height = piles.iter().map(|p| noisy(p.height, noise.height) * 1e3).collect();
    let base_radius = piles.iter().map(|p| noisy(p.base_radius, noise.base_radius) * 1e3).collect();
    let mass = piles.iter().map(|p| noisy(p.mass, noise.mass) * 1e3).collect();
    let profiles = piles
        .iter()
        .map(|p| Profile {
            unit: "mm".into(),
            radii: p.profile_radii.iter().map(|r| r * 1e3).collect(),
            heights: p
                .profile_heights
                .iter()
                .map(|h| h.iter().map(|v| (noisy(*v, noise.profile)).max(0.0) * 1e3).collect())
                .collect(),
        })
        .collect();
    // A pile without a discharge (no funnel, or nothing passed) is left out of the times, as
    // one without a silhouette is of the angles.
    let discharge: Vec<f64> = piles
        .iter()
        .filter_map(|p| p.discharge_time)
        .map(|t| jitter(t, noise.discharge, &mut draws.discharge).max(0.0))
        .collect();
    Measured {
        angle: (!angles.is_empty()).then(|| Quantity::PerAzimuth {
            unit: "deg".into(),
            values: angles,
            uncertainty: 0.0,
        }),
        height: Some(Quantity::Values { unit: "mm".into(), values: height, uncertainty: 0.0 }),
        base_radius: Some(Quantity::Values {
            unit: "mm".into(),
            values: base_radius,
            uncertainty: 0.0,
        }),
        mass: Some(Quantity::Values { unit: "g".into(), values: mass, uncertainty: 0.0 }),
        discharge_time: (!discharge.is_empty()).then(|| Quantity::Values {
            unit: "s".into(),
            values: discharge,
            uncertainty: 0.0,
        }),
        profiles,
        photos: Vec::new(),
    }
}

/// `measured` with only the quantities in `which` (the rest left out, as a test that did not
/// measure them).
pub fn only(mut measured: Measured, which: &[MeasuredQuantity]) -> Measured {
    let keeps = |q: MeasuredQuantity| which.contains(&q);
    if !keeps(MeasuredQuantity::Angle) {
        measured.angle = None;
    }
    if !keeps(MeasuredQuantity::Height) {
        measured.height = None;
    }
    if !keeps(MeasuredQuantity::BaseRadius) {
        measured.base_radius = None;
    }
    if !keeps(MeasuredQuantity::Mass) {
        measured.mass = None;
    }
    if !keeps(MeasuredQuantity::Profiles) {
        measured.profiles.clear();
    }
    if !keeps(MeasuredQuantity::DischargeTime) {
        measured.discharge_time = None;
    }
    measured
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mock::TestResult;

    #[test]
    fn noise_specs_parse_with_units_and_bad_ones_are_named() -> TestResult<()> {
        let n = Noise::parse("angle=1deg, height=1.5mm,mass=0.1g")?;
        assert!((n.angle - 1f64.to_radians()).abs() < 1e-15);
        assert!((n.height - 1.5e-3).abs() < 1e-15 && (n.mass - 1e-4).abs() < 1e-15);
        assert_eq!(n.profile, 0.0);
        let e = dem_calibrate::error::chain(&Noise::parse("height=1deg").unwrap_err());
        assert!(e.contains("an angle"), "{e}");
        let e = dem_calibrate::error::chain(&Noise::parse("colour=1mm").unwrap_err());
        assert!(e.contains("colour"), "{e}");
        Ok(())
    }

    #[test]
    fn a_test_keeps_only_what_it_measures_and_the_rest_keeps_its_noise() {
        let pile = PileValues {
            azimuth_angles: vec![0.7, 0.72],
            angle: Some(0.71),
            unmeasured: None,
            geometric_angle: None,
            height: 0.03,
            base_radius: 0.05,
            mass: 0.01,
            discharge_time: Some(0.12),
            profile_radii: vec![0.01, 0.02],
            profile_heights: vec![vec![0.02, 0.01]],
            blocked: false,
            settled: true,
            wall_s: 0.0,
        };
        let noise = Noise::parse("angle=1deg,height=1mm,discharge=5ms").unwrap_or_default();
        let draw = || measured(&[&pile], &noise, &mut NoiseDraws::new(7));
        let all = draw();
        let some = only(draw(), &[MeasuredQuantity::Height, MeasuredQuantity::DischargeTime]);
        assert!(some.angle.is_none() && some.base_radius.is_none() && some.mass.is_none());
        assert!(some.profiles.is_empty());
        // What is kept is what was drawn with everything measured, to the bit.
        assert_eq!(some.height, all.height);
        assert_eq!(some.discharge_time, all.discharge_time);
        assert!(all.angle.is_some() && !all.profiles.is_empty());
    }
}
