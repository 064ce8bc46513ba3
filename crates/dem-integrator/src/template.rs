//! Particle templates: the rigid shapes bodies are made from.
//!
//! A template holds its spheres in the principal body frame (centre of mass at the origin, axes
//! along the principal axes, so the inertia tensor is diagonal), its mass and principal moments.
//! A body is a template scaled by a factor `s`: sphere offsets and radii scale by `s`, the mass by
//! `s³` and the moments by `s⁵` (uniform density).
//!
//! # Contact mass (for the critical time step)
//! A rigid clump touching a flat neighbour through several of its spheres at once is stiffer
//! than one sphere on the same neighbour, and a contact far from the centre of mass also turns
//! the body, so the mass a contact "sees" is below the clump's mass. With unit normal springs on
//! the spheres of a contact set `S` (normal `n`, lever arm `dᵢ × n` for a sphere at offset `dᵢ`)
//! the squared frequencies are the eigenvalues of `M⁻¹ K`, `K = Σᵢ∈S Jᵢᵀ Jᵢ`,
//! `Jᵢ = [nᵀ, (dᵢ × n)ᵀ]`, `M = diag(m, m, m, I₁, I₂, I₃)`. [`ParticleTemplate::contact_mass`]
//! is `1 / λ_max`, maximised over the planes the body can lie on: for each direction `n`, `S` is
//! every sphere whose support `dᵢ · n + rᵢ` is within 2 % of the smallest radius of the largest
//! (the overlap scale of a resting contact). For one sphere it is the sphere's mass; for a row
//! of `N` equal spheres lying on a plane about `m / N`; for a flat sheet of `N` spheres `m / N`.
//! Directions: a Fibonacci set of 2000, the 26 directions of the principal-axes cube, and for
//! every sphere its offset with each principal component removed in turn (so a row parallel to
//! an axis is caught exactly, whatever its azimuth).

use dem_geometry::Clump;
use nalgebra::{Matrix6, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::EngineError;

/// Spheres whose support along a direction is within this fraction of the smallest radius of
/// the largest support count as touching the same plane (the overlap scale of a resting contact).
const CONTACT_SET_TOLERANCE: f64 = 0.02;

/// One sphere of a template, in the principal body frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TemplateSphere {
    /// Centre relative to the centre of mass, along the principal axes (m).
    pub offset: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
    /// Index of the sphere's material in the world's material table.
    pub material: u16,
}

/// A rigid particle shape with its mass properties and the range of scale factors it is used at.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleTemplate {
    /// A name for reports and outputs.
    pub name: String,
    /// The spheres (at least one).
    pub spheres: Vec<TemplateSphere>,
    /// Mass at scale 1 (kg).
    pub mass: f64,
    /// Principal moments of inertia at scale 1 (kg m²).
    pub principal_moments: Vector3<f64>,
    /// Smallest scale factor the template will be used at (for the critical time step).
    pub min_scale: f64,
    /// Largest scale factor the template will be used at (for the neighbour grid).
    pub max_scale: f64,
}

impl ParticleTemplate {
    /// A single solid sphere of radius `radius` (m) and density `density` (kg/m³).
    ///
    /// # Errors
    /// [`EngineError::Invalid`] for a non-positive or non-finite radius or density.
    pub fn sphere(
        name: impl Into<String>,
        radius: f64,
        density: f64,
        material: u16,
    ) -> Result<Self, EngineError> {
        let name = name.into();
        positive(&format!("template `{name}` radius"), radius)?;
        positive(&format!("template `{name}` density"), density)?;
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        let moment = 0.4 * mass * radius * radius;
        Ok(Self {
            name,
            spheres: vec![TemplateSphere { offset: Vector3::zeros(), radius, material }],
            mass,
            principal_moments: Vector3::repeat(moment),
            min_scale: 1.0,
            max_scale: 1.0,
        })
    }

    /// A template from a dem-geometry clump (its mass properties are used as they are), every
    /// sphere of material `material`.
    ///
    /// # Errors
    /// [`EngineError::Invalid`] for an empty clump, a non-positive radius, mass or moment.
    pub fn from_clump(
        name: impl Into<String>,
        clump: &Clump,
        material: u16,
    ) -> Result<Self, EngineError> {
        let name = name.into();
        let mp = &clump.mass_properties;
        if clump.spheres.is_empty() {
            return Err(EngineError::invalid(
                format!("template `{name}`"),
                "the clump has no spheres",
            ));
        }
        positive(&format!("template `{name}` mass"), mp.mass)?;
        for k in 0..3 {
            positive(&format!("template `{name}` principal moment {k}"), mp.principal_moments[k])?;
        }
        let spheres = clump
            .body_frame_spheres()
            .into_iter()
            .map(|s| {
                positive(&format!("template `{name}` sphere radius"), s.radius)?;
                Ok(TemplateSphere { offset: s.centre, radius: s.radius, material })
            })
            .collect::<Result<Vec<_>, EngineError>>()?;
        Ok(Self {
            name,
            spheres,
            mass: mp.mass,
            principal_moments: mp.principal_moments,
            min_scale: 1.0,
            max_scale: 1.0,
        })
    }

    /// The same template used at scale factors in `[min, max]`.
    ///
    /// # Errors
    /// [`EngineError::Invalid`] unless `0 < min ≤ max` and both are finite.
    pub fn with_scale_range(mut self, min: f64, max: f64) -> Result<Self, EngineError> {
        positive(&format!("template `{}` minimum scale", self.name), min)?;
        positive(&format!("template `{}` maximum scale", self.name), max)?;
        if min > max {
            return Err(EngineError::invalid(
                format!("template `{}` scale range", self.name),
                format!("minimum {min} exceeds maximum {max}"),
            ));
        }
        self.min_scale = min;
        self.max_scale = max;
        Ok(self)
    }

    /// Whether the template is a single sphere at its centre of mass with isotropic inertia, so
    /// that its orientation need not be tracked.
    pub fn is_single_sphere(&self) -> bool {
        let m = &self.principal_moments;
        self.spheres.len() == 1
            && self.spheres[0].offset == Vector3::zeros()
            && m.x == m.y
            && m.y == m.z
    }

    /// The smallest mass a normal contact of unit stiffness sees on this body, at scale 1 (kg):
    /// the body lying on a plane through as many spheres as touch it at once, in the worst
    /// orientation (see the module docs). At scale `s` it is `s³` times this, like the mass.
    /// Equals [`mass`](Self::mass) for a single sphere.
    pub fn contact_mass(&self) -> f64 {
        if self.spheres.len() == 1 && self.spheres[0].offset == Vector3::zeros() {
            // Every normal passes through the centre of mass: nothing turns.
            return self.mass;
        }
        let r_min = self.spheres.iter().map(|s| s.radius).fold(f64::INFINITY, f64::min);
        let tolerance = CONTACT_SET_TOLERANCE * r_min;
        let inv_sqrt_moment = self.principal_moments.map(|i| 1.0 / i.sqrt());
        let inv_sqrt_mass = 1.0 / self.mass.sqrt();
        let mut largest: f64 = 0.0;
        let mut consider = |n: Vector3<f64>| {
            let norm = n.norm();
            if !norm.is_finite() || norm <= 0.0 {
                return;
            }
            let n = n / norm;
            let support = |s: &TemplateSphere| s.offset.dot(&n) + s.radius;
            let top = self.spheres.iter().map(support).fold(f64::NEG_INFINITY, f64::max);
            let mut stiffness = Matrix6::<f64>::zeros();
            for s in self.spheres.iter().filter(|s| top - support(s) <= tolerance) {
                let lever = s.offset.cross(&n);
                let u = Vector6::new(
                    n.x * inv_sqrt_mass,
                    n.y * inv_sqrt_mass,
                    n.z * inv_sqrt_mass,
                    lever.x * inv_sqrt_moment.x,
                    lever.y * inv_sqrt_moment.y,
                    lever.z * inv_sqrt_moment.z,
                );
                stiffness += u * u.transpose();
            }
            let eigen = stiffness.symmetric_eigenvalues();
            largest = largest.max(eigen.max());
        };
        let count = 2000;
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for k in 0..count {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / count as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * k as f64;
            consider(Vector3::new(rho * phi.cos(), rho * phi.sin(), z));
        }
        for x in -1..=1 {
            for y in -1..=1 {
                for z in -1..=1 {
                    consider(Vector3::new(x as f64, y as f64, z as f64));
                }
            }
        }
        for s in &self.spheres {
            for axis in 0..3 {
                let mut d = s.offset;
                d[axis] = 0.0;
                consider(d);
                consider(-d);
            }
            consider(s.offset);
        }
        if largest > 0.0 { 1.0 / largest } else { self.mass }
    }

    /// Radius of the sphere about the centre of mass that encloses every sphere, at scale 1 (m).
    pub fn bounding_radius(&self) -> f64 {
        self.spheres.iter().map(|s| s.offset.norm() + s.radius).fold(0.0, f64::max)
    }
}

fn positive(what: &str, value: f64) -> Result<(), EngineError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(EngineError::invalid(what, format!("{value} must be positive and finite")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row_of_four(radius: f64, density: f64) -> ParticleTemplate {
        // Four touching spheres along x at ±r, ±3r: the inertia of four solid spheres.
        let ms = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        let xs = [-3.0 * radius, -radius, radius, 3.0 * radius];
        let own = 0.4 * ms * radius * radius;
        let ix = 4.0 * own;
        let iy = xs.iter().map(|x| ms * x * x).sum::<f64>() + 4.0 * own;
        ParticleTemplate {
            name: "row".into(),
            spheres: xs
                .iter()
                .map(|&x| TemplateSphere { offset: Vector3::new(x, 0.0, 0.0), radius, material: 0 })
                .collect(),
            mass: 4.0 * ms,
            principal_moments: Vector3::new(ix, iy, iy),
            min_scale: 1.0,
            max_scale: 1.0,
        }
    }

    #[test]
    fn a_centred_sphere_sees_its_own_mass() {
        let t = ParticleTemplate::sphere("s", 0.002, 1000.0, 0).unwrap();
        assert_eq!(t.contact_mass(), t.mass);
    }

    #[test]
    fn a_row_lying_on_a_plane_sees_a_quarter_of_its_mass() {
        // Analytically: normal along z touches all four; the translational mode has
        // λ = 4/m and the rocking mode Σx²/I_y < 4/m, and an end contact with its lever arm
        // gives 1/m + 9r²/I_y < 4/m, so contact mass = m/4 (exact up to rounding).
        let t = row_of_four(0.001, 300.0);
        let ratio = t.contact_mass() / (t.mass / 4.0);
        assert!((ratio - 1.0).abs() < 1e-12, "ratio {ratio}");
    }

    #[test]
    fn contact_mass_scales_like_the_mass_and_never_exceeds_it() {
        let small = row_of_four(0.001, 300.0);
        let large = row_of_four(0.002, 300.0);
        let ratio = large.contact_mass() / small.contact_mass();
        assert!((ratio - 8.0).abs() < 1e-9, "ratio {ratio}");
        assert!(small.contact_mass() <= small.mass);
    }

    #[test]
    fn an_off_centre_single_sphere_is_lighter_than_its_body() {
        let mut t = ParticleTemplate::sphere("s", 0.001, 1000.0, 0).unwrap();
        t.spheres[0].offset = Vector3::new(0.002, 0.0, 0.0);
        let expected = 1.0 / (1.0 / t.mass + 0.002f64.powi(2) / t.principal_moments.y);
        let ratio = t.contact_mass() / expected;
        assert!((ratio - 1.0).abs() < 1e-9, "ratio {ratio}");
    }
}
