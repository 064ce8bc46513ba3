//! Sphere layouts of the study's particles: straw (solid, by ball count), hollow straw, film.
//!
//! All builders return spheres centred on the origin; a straw's axis is x and a film sheet lies in
//! the xy plane. Every length is in metres.
//!
//! # Placement rules
//!
//! **Row** (`StrawModel::Row(n)`, the study's 3-, 4-, 5-, 7- and 16-ball straws and the LIGGGHTS
//! `straw7.multisphere` template): `n` equal spheres of radius `d/2` with centres evenly spaced on
//! the axis from `−(L/2 − d/2)` to `L/2 − d/2`, so that the tips are `L` apart. As `n` grows the
//! row tends to a capsule (a cylinder of length `L − d` with hemispherical ends), whose volume is
//! `1 − d/(3L)` of the cylinder's: rows converge towards the cylinder but not onto it.
//!
//! **Resolved** (`StrawModel::Resolved(J)`): layers of one axis sphere plus `J` concentric rings,
//! all spheres of radius `a = R/(J+1)` (`R = d/2`). Ring `j` has radius `j a`, so the outer ring
//! is tangent to the cylinder inside and the radial pitch equals `a`. Ring `j` holds the smallest
//! number of spheres whose chord is at most `0.87 a` (`m_j = ⌈π / asin(0.435/j)⌉`); layers are
//! spaced evenly from `−(L/2 − a)` to `L/2 − a` with the smallest count whose pitch is at most
//! `a`, and every other layer's rings are turned by half their angular pitch. For the study's
//! straw (d = 5 mm, L = 10 mm) `J = 2` gives 11 layers × (1 + 7 + 15) = 253 balls, its resolved
//! model; `J = 1, 3, 4` give 56, 675 and 1406. The union's bumps scale with `a`, so this family
//! converges onto the cylinder as `J` grows.
//!
//! **Hollow straw** ([`hollow_straw`]): a tube of spheres of radius `r` whose skin (outer minus
//! inner radius) is `skin`: `k = round(skin / 2r)` radial layers from `R − r` inwards to
//! `R − skin + r`; each ring holds `round(2πρ / p)` spheres and the rings are spaced evenly along
//! the axis from `−(L/2 − r)` to `L/2 − r` with `round((L − 2r)/p) + 1` rings, the target pitch
//! being `p = 0.7 × 2r`; alternate rings are turned by half their pitch. The ends are open. The
//! study's straw (d = 5 mm, L = 7 mm, skin 1 mm, r = 0.5 mm) gives 10 rings × 18 = 180 spheres, the
//! study's count.
//!
//! **Film** ([`film_sheet`]): an `nx × ny` square grid of spheres of radius `r` filling a
//! `wx × wy` rectangle in the xy plane (centres at the cell centres), one sphere thick. The study's
//! 10 × 10 mm sheet of 100 spheres of 0.5 mm has neighbours just touching.

use crate::GeometryError;
use crate::clump::Sphere;
use nalgebra::Vector3;
use std::f64::consts::{PI, TAU};

/// How a solid straw is approximated by spheres.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrawModel {
    /// `n` spheres of radius d/2 on the axis.
    Row(usize),
    /// Layers of an axis sphere and `J` rings of spheres of radius R/(J+1).
    Resolved(usize),
}

impl StrawModel {
    /// The model the study's ball-count series uses for `balls` spheres: a resolved model if one
    /// with `J = 1..=6` has exactly that count for this straw, otherwise a row.
    pub fn for_ball_count(diameter: f64, length: f64, balls: usize) -> Self {
        for rings in 1..=6 {
            if resolved_count(diameter, length, rings) == Some(balls) {
                return StrawModel::Resolved(rings);
            }
        }
        StrawModel::Row(balls)
    }
}

fn check_length(name: &'static str, value: f64) -> Result<(), GeometryError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(GeometryError::Parameter {
            parameter: name,
            value,
            message: "must be positive and finite (m)".into(),
        })
    }
}

fn check_straw(diameter: f64, length: f64) -> Result<(), GeometryError> {
    check_length("diameter", diameter)?;
    check_length("length", length)?;
    if length < diameter {
        return Err(GeometryError::Parameter {
            parameter: "length",
            value: length,
            message: format!("must be at least the diameter {diameter} for a sphere straw"),
        });
    }
    Ok(())
}

/// Most spheres one shape builder will make. The study's finest straw has 253 and its film
/// 100; a count far above this is a slip in a file (a million-sphere clump would also make every
/// contact search over it crawl), and refusing it before allocating keeps a typo from aborting
/// the process for want of memory.
pub const MAX_SPHERES_PER_CLUMP: usize = 100_000;

/// Refuses a shape whose sphere count, computed in floating point so that it cannot overflow,
/// exceeds [`MAX_SPHERES_PER_CLUMP`].
fn check_count(parameter: &'static str, value: f64, count: f64) -> Result<(), GeometryError> {
    if count.is_finite() && count <= MAX_SPHERES_PER_CLUMP as f64 {
        Ok(())
    } else {
        Err(GeometryError::Parameter {
            parameter,
            value,
            message: format!(
                "would make {count:.3e} spheres, more than the {MAX_SPHERES_PER_CLUMP} one clump \
                 may have"
            ),
        })
    }
}

/// Evenly spaced positions from −half to half (one position: 0).
fn spaced(count: usize, half: f64) -> impl Iterator<Item = f64> {
    (0..count).map(move |i| {
        if count == 1 { 0.0 } else { -half + 2.0 * half * i as f64 / (count - 1) as f64 }
    })
}

/// Spheres of a solid straw of `diameter` × `length` built with `model`.
pub fn straw(diameter: f64, length: f64, model: StrawModel) -> Result<Vec<Sphere>, GeometryError> {
    check_straw(diameter, length)?;
    match model {
        StrawModel::Row(n) => {
            if n == 0 {
                return Err(GeometryError::Parameter {
                    parameter: "balls",
                    value: 0.0,
                    message: "a straw needs at least one sphere".into(),
                });
            }
            check_count("balls", n as f64, n as f64)?;
            let radius = diameter / 2.0;
            Ok(spaced(n, length / 2.0 - radius)
                .map(|x| Sphere { centre: Vector3::new(x, 0.0, 0.0), radius })
                .collect())
        }
        StrawModel::Resolved(rings) => {
            if rings == 0 || rings > 64 {
                return Err(GeometryError::Parameter {
                    parameter: "rings",
                    value: rings as f64,
                    message: "a resolved straw needs 1 to 64 rings".into(),
                });
            }
            let (radius, ring_counts, layers) = resolved_layout(diameter, length, rings);
            let per_layer = 1 + ring_counts.iter().sum::<usize>();
            check_count("length", length, layers as f64 * per_layer as f64)?;
            let mut spheres = Vec::new();
            for (layer, x) in spaced(layers, length / 2.0 - radius).enumerate() {
                spheres.push(Sphere { centre: Vector3::new(x, 0.0, 0.0), radius });
                for (j, &count) in ring_counts.iter().enumerate() {
                    let rho = (j + 1) as f64 * radius;
                    let pitch = TAU / count as f64;
                    let turn = if layer % 2 == 1 { 0.5 * pitch } else { 0.0 };
                    for k in 0..count {
                        let angle = turn + pitch * k as f64;
                        spheres.push(Sphere {
                            centre: Vector3::new(x, rho * angle.cos(), rho * angle.sin()),
                            radius,
                        });
                    }
                }
            }
            Ok(spheres)
        }
    }
}

/// Sphere radius, ring counts and layer count of the resolved rule.
fn resolved_layout(diameter: f64, length: f64, rings: usize) -> (f64, Vec<usize>, usize) {
    let radius = diameter / 2.0 / (rings + 1) as f64;
    let counts =
        (1..=rings).map(|j| (PI / (0.435 / j as f64).asin() - 1e-9).ceil() as usize).collect();
    let span = length - 2.0 * radius;
    let layers = (((span / radius) - 1e-9).ceil().max(0.0) as usize).saturating_add(1);
    (radius, counts, layers)
}

/// Number of spheres of the resolved rule with `rings` rings, if the straw is valid.
pub fn resolved_count(diameter: f64, length: f64, rings: usize) -> Option<usize> {
    if check_straw(diameter, length).is_err() || rings == 0 || rings > 64 {
        return None;
    }
    let (_, counts, layers) = resolved_layout(diameter, length, rings);
    Some(layers.saturating_mul(1 + counts.iter().sum::<usize>()))
}

/// Spheres of a hollow straw (open tube): outer `diameter`, `length`, wall thickness `skin`,
/// spheres of `sphere_radius` (see the module docs for the rule).
pub fn hollow_straw(
    diameter: f64,
    length: f64,
    skin: f64,
    sphere_radius: f64,
) -> Result<Vec<Sphere>, GeometryError> {
    check_length("diameter", diameter)?;
    check_length("length", length)?;
    check_length("skin", skin)?;
    check_length("sphere_radius", sphere_radius)?;
    let outer = diameter / 2.0;
    if skin < 2.0 * sphere_radius * (1.0 - 1e-9) || skin > outer {
        return Err(GeometryError::Parameter {
            parameter: "skin",
            value: skin,
            message: format!(
                "must lie between the sphere diameter {} and the straw radius {outer}",
                2.0 * sphere_radius
            ),
        });
    }
    if length < 2.0 * sphere_radius {
        return Err(GeometryError::Parameter {
            parameter: "length",
            value: length,
            message: "must be at least one sphere diameter".into(),
        });
    }
    let pitch = 0.7 * 2.0 * sphere_radius;
    let radial_layers_f = (skin / (2.0 * sphere_radius)).round().max(1.0);
    let rings_f = ((length - 2.0 * sphere_radius) / pitch).round() + 1.0;
    let per_ring_f = (TAU * (outer - sphere_radius) / pitch).round().max(3.0);
    check_count("sphere_radius", sphere_radius, radial_layers_f * rings_f * per_ring_f)?;
    let radial_layers = radial_layers_f as usize;
    let rings = rings_f as usize;
    let mut spheres = Vec::new();
    for q in 0..radial_layers {
        let rho = if radial_layers == 1 {
            outer - sphere_radius
        } else {
            outer
                - sphere_radius
                - q as f64 * (skin - 2.0 * sphere_radius) / (radial_layers - 1) as f64
        };
        let per_ring = ((TAU * rho / pitch).round() as usize).max(3);
        let angular = TAU / per_ring as f64;
        for (ring, x) in spaced(rings, length / 2.0 - sphere_radius).enumerate() {
            let turn = if ring % 2 == 1 { 0.5 * angular } else { 0.0 };
            for k in 0..per_ring {
                let angle = turn + angular * k as f64;
                spheres.push(Sphere {
                    centre: Vector3::new(x, rho * angle.cos(), rho * angle.sin()),
                    radius: sphere_radius,
                });
            }
        }
    }
    Ok(spheres)
}

/// Spheres of a flat film sheet `width_x × width_y` in the xy plane: an `nx × ny` grid of
/// spheres of `sphere_radius` at the cell centres.
pub fn film_sheet(
    width_x: f64,
    width_y: f64,
    nx: usize,
    ny: usize,
    sphere_radius: f64,
) -> Result<Vec<Sphere>, GeometryError> {
    check_length("width_x", width_x)?;
    check_length("width_y", width_y)?;
    check_length("sphere_radius", sphere_radius)?;
    if nx == 0 || ny == 0 {
        return Err(GeometryError::Parameter {
            parameter: "nx/ny",
            value: (nx.min(ny)) as f64,
            message: "a film needs at least one sphere each way".into(),
        });
    }
    check_count("nx/ny", nx.max(ny) as f64, nx as f64 * ny as f64)?;
    let (px, py) = (width_x / nx as f64, width_y / ny as f64);
    let mut spheres = Vec::with_capacity(nx * ny);
    for i in 0..nx {
        for j in 0..ny {
            spheres.push(Sphere {
                centre: Vector3::new(
                    -width_x / 2.0 + px * (i as f64 + 0.5),
                    -width_y / 2.0 + py * (j as f64 + 0.5),
                    0.0,
                ),
                radius: sphere_radius,
            });
        }
    }
    Ok(spheres)
}

/// The study's calibration straw: hollow, d = 5 mm, L = 1.4 d, skin 1 mm, spheres of 0.5 mm
/// (180 spheres).
pub fn study_hollow_straw() -> Result<Vec<Sphere>, GeometryError> {
    hollow_straw(5e-3, 7e-3, 1e-3, 0.5e-3)
}

/// The study's residual film: a 10 × 10 mm sheet of 10 × 10 spheres of radius 0.5 mm.
pub fn study_film() -> Result<Vec<Sphere>, GeometryError> {
    film_sheet(10e-3, 10e-3, 10, 10, 0.5e-3)
}

/// Volume and principal moments of a solid cylinder of unit density: (V, I_axial, I_transverse),
/// `V = πR²L`, `I_axial = V R²/2`, `I_transverse = V (3R² + L²)/12`.
pub fn cylinder_reference(diameter: f64, length: f64) -> (f64, f64, f64) {
    let r = diameter / 2.0;
    let v = PI * r * r * length;
    (v, v * r * r / 2.0, v * (3.0 * r * r + length * length) / 12.0)
}

/// Relative errors of a straw clump against the true cylinder (signed: clump / cylinder − 1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CylinderErrors {
    /// Number of spheres.
    pub spheres: usize,
    /// Volume error.
    pub volume: f64,
    /// Length error (extent along the axis).
    pub length: f64,
    /// Error of the moment about the axis, per unit density.
    pub axial_inertia: f64,
    /// Error of the moment about a transverse axis (mean of the two), per unit density.
    pub transverse_inertia: f64,
}

/// Errors of a straw clump built along x against the cylinder it approximates.
pub fn cylinder_errors(
    spheres: &[Sphere],
    diameter: f64,
    length: f64,
) -> Result<CylinderErrors, GeometryError> {
    let mp = crate::clump::mass_properties(spheres, 1.0, None)?;
    let (v, ia, it) = cylinder_reference(diameter, length);
    let bounds = crate::clump::sphere_bounds(spheres);
    Ok(CylinderErrors {
        spheres: spheres.len(),
        volume: mp.volume / v - 1.0,
        length: (bounds.max.x - bounds.min.x) / length - 1.0,
        axial_inertia: mp.inertia[(0, 0)] / ia - 1.0,
        transverse_inertia: 0.5 * (mp.inertia[(1, 1)] + mp.inertia[(2, 2)]) / it - 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shape_of_too_many_spheres_is_refused_before_it_is_allocated() {
        // Each of these once asked for terabytes (a mutated scenario's `balls: 99999999999`).
        let refused = [
            straw(5e-3, 10e-3, StrawModel::Row(99_999_999_999)),
            straw(5e-3, 1e308, StrawModel::Resolved(2)),
            hollow_straw(5e-3, 7e-3, 1e-3, 1e-320),
            hollow_straw(5e-3, 1e308, 1e-3, 0.5e-3),
            film_sheet(0.01, 0.01, 1 << 40, 1 << 40, 1e-4),
        ];
        for r in refused {
            let e = r.unwrap_err().to_string();
            assert!(e.contains("more than the 100000 one clump may have"), "{e}");
        }
        assert_eq!(
            straw(5e-3, 10e-3, StrawModel::Row(MAX_SPHERES_PER_CLUMP)).unwrap().len(),
            100_000
        );
    }

    #[test]
    fn study_counts() {
        assert_eq!(straw(5e-3, 10e-3, StrawModel::Resolved(2)).unwrap().len(), 253);
        assert_eq!(StrawModel::for_ball_count(5e-3, 10e-3, 253), StrawModel::Resolved(2));
        assert_eq!(StrawModel::for_ball_count(5e-3, 10e-3, 7), StrawModel::Row(7));
        assert_eq!(study_hollow_straw().unwrap().len(), 180);
        assert_eq!(study_film().unwrap().len(), 100);
    }

    #[test]
    fn row_of_seven_matches_the_liggghts_template() {
        // straw7.multisphere: x = −2.5 … 2.5 mm in steps of 0.833 mm, r = 2.5 mm.
        let s = straw(5e-3, 10e-3, StrawModel::Row(7)).unwrap();
        for (i, sphere) in s.iter().enumerate() {
            let expected = -2.5e-3 + i as f64 * 5e-3 / 6.0;
            assert!((sphere.centre.x - expected).abs() < 1e-12);
            assert_eq!(sphere.radius, 2.5e-3);
        }
    }
}
