//! Simulated piles written as if they were measurements: what `cargo xtask observe` and the
//! self-test's synthetic physical tests produce.
//!
//! Each pile becomes one repeat: its silhouette angles per azimuth, its height, base radius,
//! mass on the plate and surface profile (the engine's radial bins and azimuth sectors), each
//! with optional Gaussian measurement noise of a given standard deviation per value
//! (`--noise angle=1deg,height=1mm,base_radius=2mm,mass=0.1g,profile=1mm`; a missing entry is
//! noise-free). Units in the file: degrees, millimetres, grams.

use anyhow::{Result, bail};
use rand::Rng;
use rand_pcg::Pcg64;

use super::observations::{Measured, Profile, Quantity};
use super::pipeline::PileValues;
use super::units::Dimension;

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
}

impl Noise {
    /// Parses `name=value+unit,…` (names: angle, height, base_radius, mass, profile).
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
            let number: f64 = number
                .parse()
                .map_err(|_| anyhow::anyhow!("noise `{item}`: `{number}` is not a number"))?;
            if !(number.is_finite() && number >= 0.0) {
                bail!("noise `{item}`: the sd must be ≥ 0");
            }
            let (slot, dimension) = match name.trim() {
                "angle" => (&mut noise.angle, Dimension::Angle),
                "height" => (&mut noise.height, Dimension::Length),
                "base_radius" => (&mut noise.base_radius, Dimension::Length),
                "mass" => (&mut noise.mass, Dimension::Mass),
                "profile" => (&mut noise.profile, Dimension::Length),
                other => bail!(
                    "noise `{item}`: unknown quantity `{other}` (angle, height, base_radius, mass, profile)"
                ),
            };
            let f = dimension
                .factor(unit.trim())
                .map_err(|e| anyhow::anyhow!("noise `{item}`: {e}"))?;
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

/// The measurements of a set of repeated piles, with noise.
pub fn measured(piles: &[&PileValues], noise: &Noise, rng: &mut Pcg64) -> Measured {
    let mut jitter = |v: f64, sd: f64| if sd > 0.0 { v + sd * normal(rng) } else { v };
    // A pile whose silhouettes could not be measured has no angle: like a photo that could not be
    // read, its repeat is missing from the angles only.
    let angles: Vec<Vec<f64>> = piles
        .iter()
        .filter(|p| !p.azimuth_angles.is_empty())
        .map(|p| p.azimuth_angles.iter().map(|a| jitter(*a, noise.angle).to_degrees()).collect())
        .collect();
    let height = piles.iter().map(|p| jitter(p.height, noise.height) * 1e3).collect();
    let base_radius =
        piles.iter().map(|p| jitter(p.base_radius, noise.base_radius) * 1e3).collect();
    let mass = piles.iter().map(|p| jitter(p.mass, noise.mass) * 1e3).collect();
    let profiles = piles
        .iter()
        .map(|p| Profile {
            unit: "mm".into(),
            radii: p.profile_radii.iter().map(|r| r * 1e3).collect(),
            heights: p
                .profile_heights
                .iter()
                .map(|h| h.iter().map(|v| (jitter(*v, noise.profile)).max(0.0) * 1e3).collect())
                .collect(),
        })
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
        discharge_time: None,
        profiles,
        photos: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_specs_parse_with_units_and_bad_ones_are_named() -> Result<()> {
        let n = Noise::parse("angle=1deg, height=1.5mm,mass=0.1g")?;
        assert!((n.angle - 1f64.to_radians()).abs() < 1e-15);
        assert!((n.height - 1.5e-3).abs() < 1e-15 && (n.mass - 1e-4).abs() < 1e-15);
        assert_eq!(n.profile, 0.0);
        let e = format!("{:#}", Noise::parse("height=1deg").unwrap_err());
        assert!(e.contains("an angle"), "{e}");
        let e = format!("{:#}", Noise::parse("colour=1mm").unwrap_err());
        assert!(e.contains("colour"), "{e}");
        Ok(())
    }
}
