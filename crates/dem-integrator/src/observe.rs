//! Observables of a pile on a round plate, computed from particle positions.
//!
//! With the plate's face at `z₀` and radius `R`, a body is *on the plate* when its centre of mass
//! is above `z₀ − r_max` and within `R` of the axis, and below the funnel's outlet when the rig
//! has a funnel (what stays in the funnel is reported apart, as `mass_in_funnel`: a funnel that
//! arches or clogs leaves no valid pile). Then:
//! - **mass on the plate**: the sum of their masses;
//! - **pile height**: the highest sphere top `z + r − z₀` among their spheres;
//! - **base radius**: the radius around the axis that holds 95 % of their mass (the outermost
//!   5 % are the loose particles that every pile sheds);
//! - **surface profile** `h(r)` per azimuth sector: the highest sphere top whose centre falls in
//!   each radial bin of width `R / bins` and sector of `360° / azimuths`;
//! - **profile angle** per sector: the slope of a least-squares line through `h(r)` over the flank
//!   `0.25 r_b ≤ r ≤ 0.85 r_b` (`r_b` the base radius), `atan(−slope)`; their mean and standard
//!   deviation are reported. The image-based angle of `dem-repose` (silhouettes and flank fits)
//!   remains the reference; this one needs no rendering;
//! - **geometric angle**: `atan(height / base radius)`, the cone that has the pile's height and
//!   base.
//!
//! With a funnel, the run also records its **discharge** ([`Discharge`]): at every check the mass
//! that has passed the outlet plane `z_o`, `M(t) = Σ m (bodies with centre below z_o) + the mass
//! removed below the sink` (nothing is inserted below the outlet). With `M_end` the last value,
//! `t_q` is the first time `M` reaches `q M_end`, linearly interpolated between checks; the
//! **discharge time** is `t₉₅ − t₅`, the time over which the middle 90 % of the mass passes, and
//! the **mass flow rate** `0.9 M_end / (t₉₅ − t₅)`. The 5 % and 95 % points, not the first and
//! last body, because a few straws that bounce or hang in the cone would decide those alone; a
//! video or a logging balance under the plate gives the same two readings of a physical test.

use serde::{Deserialize, Serialize};

use crate::World;
use dem_contact::ContactLaw;

/// What was measured on a pile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PileObservables {
    /// Plate face height (m).
    pub plate_z: f64,
    /// Plate radius (m).
    pub plate_radius: f64,
    /// Bodies on the plate.
    pub bodies_on_plate: usize,
    /// Mass on the plate (kg).
    pub mass_on_plate: f64,
    /// Height of the funnel's outlet (m), if the rig has a funnel: bodies above it are in the
    /// funnel, not the pile (an image measurement crops there too).
    #[serde(default)]
    pub funnel_outlet_z: Option<f64>,
    /// Mass of the bodies whose centre is above the funnel's outlet (kg): a clogged funnel.
    #[serde(default)]
    pub mass_in_funnel: f64,
    /// Pile height above the plate (m).
    pub pile_height: f64,
    /// Radius holding 95 % of the mass on the plate (m).
    pub base_radius: f64,
    /// `atan(height / base radius)` (degrees); `None` on an empty plate.
    pub geometric_angle_deg: Option<f64>,
    /// Mean of the per-sector profile angles (degrees); `None` when no sector has enough bins.
    pub profile_angle_deg: Option<f64>,
    /// Standard deviation of the per-sector profile angles (degrees); `None` as above.
    pub profile_angle_sd_deg: Option<f64>,
    /// The profile angle of each sector (degrees; `None` where a sector has too few bins).
    /// Never NaN, so that results survive a JSON round trip.
    pub profile_angles_deg: Vec<Option<f64>>,
    /// Radial bin centres (m).
    pub profile_radii: Vec<f64>,
    /// `h(r)` per sector (m above the plate; 0 where a bin is empty).
    pub profile_heights: Vec<Vec<f64>>,
}

/// Where a pile is measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plate {
    /// Height of the plate's face (m).
    pub z: f64,
    /// Plate radius (m).
    pub radius: f64,
    /// Height of the funnel's outlet (m), if there is a funnel.
    pub funnel_outlet_z: Option<f64>,
}

/// Measures the pile on `plate`.
pub fn observe_pile<L: ContactLaw>(
    world: &World<L>,
    plate: Plate,
    bins: usize,
    azimuths: usize,
) -> PileObservables {
    let Plate { z: plate_z, radius: plate_radius, funnel_outlet_z } = plate;
    let bins = bins.max(1);
    let azimuths = azimuths.max(1);
    let r_max = world.spheres().map(|s| s.radius).fold(0.0, f64::max);
    let outlet = funnel_outlet_z.unwrap_or(f64::INFINITY);
    let in_funnel = |p: &nalgebra::Vector3<f64>| p.z > outlet;
    let mass_in_funnel = body_mass_where(world, in_funnel);
    let on_plate: Vec<bool> = world
        .bodies()
        .map(|b| {
            let p = b.position();
            p.z > plate_z - r_max && p.x.hypot(p.y) <= plate_radius && !in_funnel(&p)
        })
        .collect();
    let index_of_id: std::collections::HashMap<u64, usize> =
        world.bodies().enumerate().map(|(k, b)| (b.id(), k)).collect();
    let mut mass = 0.0;
    let mut radial_mass: Vec<(f64, f64)> = Vec::new();
    for (b, &on) in world.bodies().zip(&on_plate) {
        if on {
            mass += b.mass();
            let p = b.position();
            radial_mass.push((p.x.hypot(p.y), b.mass()));
        }
    }
    radial_mass.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut base_radius = 0.0;
    let mut running = 0.0;
    for (r, m) in &radial_mass {
        running += m;
        base_radius = *r;
        if running >= 0.95 * mass {
            break;
        }
    }
    let width = plate_radius / bins as f64;
    let mut profile = vec![vec![0.0f64; bins]; azimuths];
    let mut height: f64 = 0.0;
    for s in world.spheres() {
        let Some(&k) = index_of_id.get(&s.body_id) else { continue };
        if !on_plate[k] {
            continue;
        }
        let top = s.position.z + s.radius - plate_z;
        height = height.max(top);
        let r = s.position.x.hypot(s.position.y);
        let bin = ((r / width) as usize).min(bins - 1);
        let angle = s.position.y.atan2(s.position.x).rem_euclid(std::f64::consts::TAU);
        let sector = ((angle / std::f64::consts::TAU * azimuths as f64) as usize).min(azimuths - 1);
        profile[sector][bin] = profile[sector][bin].max(top);
    }
    let radii: Vec<f64> = (0..bins).map(|b| (b as f64 + 0.5) * width).collect();
    let angles: Vec<Option<f64>> = profile
        .iter()
        .map(|h| {
            let points: Vec<(f64, f64)> = radii
                .iter()
                .zip(h)
                .filter(|(r, hh)| {
                    **r >= 0.25 * base_radius && **r <= 0.85 * base_radius && **hh > 0.0
                })
                .map(|(r, hh)| (*r, *hh))
                .collect();
            if points.len() < 3 {
                return None;
            }
            let n = points.len() as f64;
            let mr = points.iter().map(|p| p.0).sum::<f64>() / n;
            let mh = points.iter().map(|p| p.1).sum::<f64>() / n;
            let sxy: f64 = points.iter().map(|p| (p.0 - mr) * (p.1 - mh)).sum();
            let sxx: f64 = points.iter().map(|p| (p.0 - mr) * (p.0 - mr)).sum();
            let angle = (-sxy / sxx).atan().to_degrees();
            angle.is_finite().then_some(angle)
        })
        .collect();
    let valid: Vec<f64> = angles.iter().flatten().copied().collect();
    let (mean, sd) = mean_sd(&valid);
    let (mean, sd) = (mean.is_finite().then_some(mean), sd.is_finite().then_some(sd));
    PileObservables {
        plate_z,
        plate_radius,
        bodies_on_plate: on_plate.iter().filter(|x| **x).count(),
        mass_on_plate: mass,
        funnel_outlet_z,
        mass_in_funnel,
        pile_height: height,
        base_radius,
        geometric_angle_deg: (base_radius > 0.0)
            .then(|| (height / base_radius).atan().to_degrees()),
        profile_angle_deg: mean,
        profile_angle_sd_deg: sd,
        profile_angles_deg: angles,
        profile_radii: radii,
        profile_heights: profile,
    }
}

/// The funnel's discharge over a run (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Discharge {
    /// Height of the outlet plane (m).
    pub outlet_z: f64,
    /// Mass that had passed the outlet at the end of the run (kg).
    pub passed_mass: f64,
    /// When 5 % of it had passed (s).
    pub t05: f64,
    /// When 95 % of it had passed (s).
    pub t95: f64,
    /// `t95 − t05` (s).
    pub discharge_time: f64,
    /// `0.9 passed_mass / discharge_time` (kg/s).
    pub mass_flow_rate: f64,
    /// The passed mass at every check: (time s, mass kg).
    pub series: Vec<(f64, f64)>,
}

/// Mass that has passed below `outlet_z` (kg): the bodies whose centre is below it, and those
/// removed below the sink (which fell past it).
pub fn mass_passed<L: ContactLaw>(world: &World<L>, outlet_z: f64) -> f64 {
    body_mass_where(world, |p| p.z < outlet_z) + world.removed().1
}

/// The mass of the bodies whose centre satisfies `at` (kg), summed in body order.
fn body_mass_where<L: ContactLaw>(
    world: &World<L>,
    at: impl Fn(&nalgebra::Vector3<f64>) -> bool,
) -> f64 {
    world.bodies().filter(|b| at(&b.position())).map(|b| b.mass()).fold(0.0, |a, m| a + m)
}

/// The discharge from the passed mass sampled over a run; `None` when nothing passed, or when
/// all of it had passed by the first sample (no interval to read the two points from).
pub fn discharge(outlet_z: f64, series: &[(f64, f64)]) -> Option<Discharge> {
    let &(_, passed_mass) = series.last()?;
    if passed_mass.is_nan() || passed_mass <= 0.0 {
        return None;
    }
    let crossing = |q: f64| {
        let level = q * passed_mass;
        let k = series.iter().position(|&(_, m)| m >= level)?;
        let (t1, m1) = series[k];
        let Some(&(t0, m0)) = k.checked_sub(1).map(|p| &series[p]) else { return Some(t1) };
        Some(t0 + (t1 - t0) * (level - m0) / (m1 - m0))
    };
    let (t05, t95) = (crossing(0.05)?, crossing(0.95)?);
    let discharge_time = t95 - t05;
    (discharge_time > 0.0).then(|| Discharge {
        outlet_z,
        passed_mass,
        t05,
        t95,
        discharge_time,
        mass_flow_rate: 0.9 * passed_mass / discharge_time,
        series: series.to_vec(),
    })
}

/// Mean and sample standard deviation (NaN for an empty set, sd 0 for one value).
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() == 1 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Root-mean-square speed of the bodies' centres (m/s); 0 for an empty world.
pub fn rms_speed<L: ContactLaw>(world: &World<L>) -> f64 {
    let n = world.body_count();
    if n == 0 {
        return 0.0;
    }
    (world.bodies().map(|b| b.velocity().norm_squared()).sum::<f64>() / n as f64).sqrt()
}

/// `√(Σ r_s³ |v_s|² / Σ r_s³)` over the spheres: the rms speed of the sphere centres, each
/// weighted by its volume (LIGGGHTS's `sqrt(2 KE / M)` over atoms, for one density). Zero
/// without spheres.
pub fn sphere_kinetic_speed<L: ContactLaw>(world: &World<L>) -> f64 {
    let (mut weighted, mut weight) = (0.0, 0.0);
    for s in world.spheres() {
        let w = s.radius * s.radius * s.radius;
        weighted += w * s.velocity.norm_squared();
        weight += w;
    }
    if weight > 0.0 { (weighted / weight).sqrt() } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discharge_reads_the_5_and_95_percent_points_between_checks() {
        // A steady flow of 1 kg/s from t = 1 s to 2 s, sampled every 0.25 s: the passed mass
        // reaches 0.05 kg at 1.05 s and 0.95 kg at 1.95 s, between samples.
        let series: Vec<(f64, f64)> = (0..=12)
            .map(|k| {
                let t = 0.25 * k as f64;
                (t, (t - 1.0).clamp(0.0, 1.0))
            })
            .collect();
        let d = discharge(0.05, &series).expect("a discharge");
        // Linear interpolation on a linear ramp is exact up to round-off.
        assert!((d.t05 - 1.05).abs() < 1e-12 && (d.t95 - 1.95).abs() < 1e-12, "{d:?}");
        assert!((d.discharge_time - 0.9).abs() < 1e-12);
        assert!((d.mass_flow_rate - 1.0).abs() < 1e-12);
        assert_eq!(d.series.len(), 13);
    }

    #[test]
    fn no_discharge_when_nothing_passed_or_all_at_one_check() {
        assert!(discharge(0.0, &[]).is_none());
        assert!(discharge(0.0, &[(0.0, 0.0), (1.0, 0.0)]).is_none());
        // Everything between two checks: both points interpolate inside the same interval, so
        // the time is still resolved.
        let d = discharge(0.0, &[(0.0, 0.0), (1.0, 2.0)]).expect("resolved by interpolation");
        assert!((d.discharge_time - 0.9).abs() < 1e-12);
        // Everything already through at the first check: no interval to read it from.
        assert!(discharge(0.0, &[(0.5, 2.0), (1.0, 2.0)]).is_none());
    }
}
