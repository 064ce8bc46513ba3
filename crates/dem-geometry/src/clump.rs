//! Rigid clumps of spheres and their mass properties.

use crate::GeometryError;
use crate::wall::Aabb;
use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// One sphere of a clump, in the clump's frame (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    /// Centre (m).
    pub centre: Vector3<f64>,
    /// Radius (m), > 0.
    pub radius: f64,
}

/// Mass properties of the union of a clump's spheres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MassProperties {
    /// Volume of the union (m³).
    pub volume: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the frame the spheres were given in (m).
    pub centre_of_mass: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in the frame the spheres were given in (kg m²).
    pub inertia: Matrix3<f64>,
    /// Principal moments of inertia, ascending (kg m²).
    pub principal_moments: Vector3<f64>,
    /// Rotation taking principal-axis coordinates to the given frame.
    pub principal_axes: UnitQuaternion<f64>,
}

/// A rigid set of spheres with its mass properties.
///
/// Invariant: at least one sphere, all radii positive and finite. The engine uses
/// [`Clump::body_frame_spheres`], whose origin is the centre of mass and whose axes are the
/// principal axes, so that the body-frame inertia is diagonal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clump {
    /// The spheres, in the frame they were given in (m).
    pub spheres: Vec<Sphere>,
    /// Mass properties of their union.
    pub mass_properties: MassProperties,
}

impl Clump {
    /// The spheres in the principal body frame: centred on the centre of mass, rotated onto the
    /// principal axes (ascending moments along x, y, z).
    pub fn body_frame_spheres(&self) -> Vec<Sphere> {
        let mp = &self.mass_properties;
        let to_body = mp.principal_axes.inverse();
        self.spheres
            .iter()
            .map(|s| Sphere { centre: to_body * (s.centre - mp.centre_of_mass), radius: s.radius })
            .collect()
    }
}

/// Smallest density (kg/m³) or mass (kg) accepted, to catch unit slips that would give a zero.
const MIN_POSITIVE: f64 = 1e-300;

/// Mass properties of the union of `spheres`: density × union volume by default; a given `mass`
/// overrides it (the density is then `mass / volume`, uniform over the union).
///
/// The union is integrated by [`crate::mass::union_moments`] to a relative tolerance of
/// [`crate::mass::DEFAULT_TOLERANCE`]. Principal moments are sorted ascending; each principal axis
/// is signed so that its largest component is positive, and the third is flipped if needed to
/// make the frame right-handed, so that the result is reproducible.
pub fn mass_properties(
    spheres: &[Sphere],
    density: f64,
    mass: Option<f64>,
) -> Result<MassProperties, GeometryError> {
    if !(density.is_finite() && density > MIN_POSITIVE) {
        return Err(GeometryError::Parameter {
            parameter: "density",
            value: density,
            message: "must be positive and finite (kg/m³)".into(),
        });
    }
    if let Some(m) = mass
        && !(m.is_finite() && m > MIN_POSITIVE)
    {
        return Err(GeometryError::Parameter {
            parameter: "mass",
            value: m,
            message: "must be positive and finite (kg)".into(),
        });
    }
    let mut moments = crate::mass::union_moments(spheres, crate::mass::DEFAULT_TOLERANCE)?;
    if let [only] = spheres {
        // One sphere, exactly: its centre, 4/3 π r³ and an isotropic tensor, so that its principal
        // frame is the identity and its body-frame offset zero. The integration leaves a centroid
        // 1e-20 m off the centre and an arbitrary frame, which made the engine treat a plain
        // sphere as a rotating clump (engine revision 9).
        let r = only.radius;
        let volume = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        moments.volume = volume;
        moments.centroid = only.centre;
        moments.second_moments = Matrix3::identity() * (volume * r * r / 5.0);
    }
    let mass = mass.unwrap_or(density * moments.volume);
    let density = mass / moments.volume;
    let q = moments.second_moments * density;
    let inertia = Matrix3::identity() * q.trace() - q;
    let (principal_moments, principal_axes) = if spheres.len() == 1 {
        (Vector3::repeat(inertia[(0, 0)]), UnitQuaternion::identity())
    } else {
        principal_frame(&inertia)
    };
    Ok(MassProperties {
        volume: moments.volume,
        mass,
        centre_of_mass: moments.centroid,
        inertia,
        principal_moments,
        principal_axes,
    })
}

/// Principal moments (ascending) and the rotation from principal to given coordinates of a
/// symmetric inertia tensor.
pub fn principal_frame(inertia: &Matrix3<f64>) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let eigen = nalgebra::SymmetricEigen::new(*inertia);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let mut axes = Matrix3::zeros();
    for (column, &k) in order.iter().enumerate() {
        let mut v: Vector3<f64> = eigen.eigenvectors.column(k).into_owned();
        let largest =
            v.iter().copied().fold(0.0_f64, |acc, x| if x.abs() > acc.abs() { x } else { acc });
        if largest < 0.0 {
            v = -v;
        }
        axes.set_column(column, &v);
    }
    if axes.determinant() < 0.0 {
        let flipped = -axes.column(2).into_owned();
        axes.set_column(2, &flipped);
    }
    let moments = Vector3::new(
        eigen.eigenvalues[order[0]],
        eigen.eigenvalues[order[1]],
        eigen.eigenvalues[order[2]],
    );
    let rotation = nalgebra::Rotation3::from_matrix(&axes);
    (moments, UnitQuaternion::from_rotation_matrix(&rotation))
}

impl Clump {
    /// A clump of `spheres` with mass properties of their union at `density` (kg/m³).
    pub fn new(spheres: Vec<Sphere>, density: f64) -> Result<Self, GeometryError> {
        let mass_properties = mass_properties(&spheres, density, None)?;
        Ok(Self { spheres, mass_properties })
    }

    /// A clump of `spheres` with a given total `mass` (kg), uniform over the union.
    pub fn with_mass(spheres: Vec<Sphere>, mass: f64) -> Result<Self, GeometryError> {
        let mass_properties = mass_properties(&spheres, 1.0, Some(mass))?;
        Ok(Self { spheres, mass_properties })
    }

    /// Uniform density of the clump (kg/m³): mass / union volume.
    pub fn density(&self) -> f64 {
        self.mass_properties.mass / self.mass_properties.volume
    }

    /// The clump scaled uniformly about its frame's origin by `factor`, at the same density:
    /// lengths × s, volume and mass × s³, inertia × s⁵.
    pub fn scaled(&self, factor: f64) -> Result<Self, GeometryError> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(GeometryError::Parameter {
                parameter: "scale",
                value: factor,
                message: "must be positive and finite".into(),
            });
        }
        let spheres = scale_spheres(&self.spheres, factor);
        let mp = &self.mass_properties;
        let s3 = factor.powi(3);
        let s5 = factor.powi(5);
        Ok(Self {
            spheres,
            mass_properties: MassProperties {
                volume: mp.volume * s3,
                mass: mp.mass * s3,
                centre_of_mass: mp.centre_of_mass * factor,
                inertia: mp.inertia * s5,
                principal_moments: mp.principal_moments * s5,
                principal_axes: mp.principal_axes,
            },
        })
    }

    /// Axis-aligned bounding box of the spheres in the frame they were given in.
    pub fn bounding_box(&self) -> Aabb {
        sphere_bounds(&self.spheres)
    }

    /// Extents of the clump along its principal axes (m), in the order of the ascending moments.
    /// For a straw, the first is its length.
    pub fn principal_extents(&self) -> Vector3<f64> {
        let b = sphere_bounds(&self.body_frame_spheres());
        b.max - b.min
    }

    /// The sieve size (m): the middle principal extent, the smallest square aperture a particle
    /// passes lying flat. For a straw piece it is its diameter, for a film sheet its width.
    pub fn sieve_size(&self) -> f64 {
        let mut e =
            [self.principal_extents().x, self.principal_extents().y, self.principal_extents().z];
        e.sort_by(f64::total_cmp);
        e[1]
    }
}

/// The spheres scaled uniformly about the origin by `factor` (centres and radii).
pub fn scale_spheres(spheres: &[Sphere], factor: f64) -> Vec<Sphere> {
    spheres
        .iter()
        .map(|s| Sphere { centre: s.centre * factor, radius: s.radius * factor })
        .collect()
}

/// Axis-aligned bounds of a set of spheres (an empty set gives an inverted box at the origin).
pub fn sphere_bounds(spheres: &[Sphere]) -> Aabb {
    if spheres.is_empty() {
        return Aabb { min: Point3::origin(), max: Point3::origin() };
    }
    let mut min = Vector3::repeat(f64::INFINITY);
    let mut max = Vector3::repeat(f64::NEG_INFINITY);
    for s in spheres {
        min = min.inf(&(s.centre - Vector3::repeat(s.radius)));
        max = max.sup(&(s.centre + Vector3::repeat(s.radius)));
    }
    Aabb { min: Point3::from(min), max: Point3::from(max) }
}
