//! The scenario file's schema: the serde types a RON scenario is read into, and their
//! defaults.

use dem_contact::LawSpec;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::factory::InsertionRegion;

/// A material as written in a scenario: give the Young's or the shear modulus.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Name used by pairs and templates.
    pub name: String,
    /// Density (kg/m³).
    pub density: f64,
    /// Young's modulus (Pa).
    #[serde(default)]
    pub youngs_modulus: Option<f64>,
    /// Shear modulus (Pa), as the study's Table 2 gives it.
    #[serde(default)]
    pub shear_modulus: Option<f64>,
    /// Poisson's ratio.
    pub poisson_ratio: f64,
    /// Yield strength for HSCM (Pa); default: the law's estimate.
    #[serde(default)]
    pub yield_strength: Option<f64>,
}

/// Coefficients of one material pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSpec {
    /// First material.
    pub a: String,
    /// Second material.
    pub b: String,
    /// Coefficient of restitution.
    pub restitution: f64,
    /// Static friction.
    pub friction: f64,
    /// Rolling friction.
    #[serde(default)]
    pub rolling_friction: f64,
    /// Cohesion energy density (J/m³).
    #[serde(default)]
    pub cohesion_energy_density: f64,
}

/// The shape of a particle template.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ShapeSpec {
    /// One sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A solid straw of `balls` spheres (dem-geometry's rule for the ball-count study).
    Straw {
        /// Diameter (m).
        diameter: f64,
        /// Length (m).
        length: f64,
        /// Number of spheres.
        balls: usize,
    },
    /// A hollow straw shell.
    HollowStraw {
        /// Outer diameter (m).
        diameter: f64,
        /// Length (m).
        length: f64,
        /// Wall thickness (m).
        skin: f64,
        /// Sphere radius (m).
        sphere_radius: f64,
    },
    /// A flat film sheet of `nx × ny` spheres.
    Film {
        /// Width along x (m).
        width_x: f64,
        /// Width along y (m).
        width_y: f64,
        /// Spheres along x.
        nx: usize,
        /// Spheres along y.
        ny: usize,
        /// Sphere radius (m).
        sphere_radius: f64,
    },
    /// Spheres from a CSV file `x,y,z,r` (m), relative to the scenario file.
    Csv {
        /// The file.
        path: String,
    },
    /// Spheres listed inline as `(x, y, z, r)` (m).
    Spheres(Vec<(f64, f64, f64, f64)>),
}

/// A particle template.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemplateSpec {
    /// Name used by the factory.
    pub name: String,
    /// Material of all its spheres.
    pub material: String,
    /// Shape.
    pub shape: ShapeSpec,
    /// Mass at scale 1 (kg); default: the material density × the union volume.
    #[serde(default)]
    pub mass: Option<f64>,
}

/// The rig.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RigSpec {
    /// The angle-of-repose rig (funnel over a plate, optional lifted cylinder).
    Repose {
        /// Funnel, if any.
        #[serde(default)]
        funnel: Option<FunnelSpec>,
        /// Height of the funnel outlet above the plate (m).
        #[serde(default = "default_outlet_height")]
        outlet_height: f64,
        /// Plate diameter (m).
        #[serde(default = "default_plate_diameter")]
        plate_diameter: f64,
        /// Lifted cylinder, if any.
        #[serde(default)]
        lifted_cylinder: Option<CylinderSpec>,
        /// Material of every wall that does not name its own.
        wall_material: String,
        /// Material of the funnel (its cone and outlet tube); default `wall_material`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        funnel_material: Option<String>,
        /// Material of the plate; default `wall_material`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        plate_material: Option<String>,
        /// Material of the lifted cylinder; default `wall_material`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cylinder_material: Option<String>,
        /// Bodies below this height are removed (m); default −0.02.
        #[serde(default = "default_sink")]
        sink_below: f64,
    },
    /// A closed box (inner walls), e.g. for the LIGGGHTS decks.
    Box {
        /// Lower corner (m).
        min: (f64, f64, f64),
        /// Upper corner (m).
        max: (f64, f64, f64),
        /// Material of the walls.
        wall_material: String,
    },
    /// A rig of triangle meshes read from STL files: exactly one plate, at most one funnel and
    /// one lifted cylinder, and any number of other walls. What the runner needs is derived from
    /// the meshes (see the module docs): the plate's face height and radius, the funnel's outlet
    /// plane, the lifted cylinder's height.
    Mesh {
        /// The meshes, in the order the walls are added.
        meshes: Vec<MeshPartSpec>,
        /// Bodies below this height are removed (m); default −0.02.
        #[serde(default = "default_sink")]
        sink_below: f64,
        /// Material of every mesh that does not name its own.
        wall_material: String,
    },
}

impl RigSpec {
    /// The rig's default wall material: the one every wall that names none of its own is made
    /// of.
    pub fn wall_material(&self) -> &str {
        match self {
            RigSpec::Repose { wall_material, .. }
            | RigSpec::Box { wall_material, .. }
            | RigSpec::Mesh { wall_material, .. } => wall_material,
        }
    }
}

/// One mesh of a [`RigSpec::Mesh`] rig.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshPartSpec {
    /// The STL file (binary or ASCII), relative to the scenario file's directory.
    pub path: String,
    /// What the mesh is in the test.
    pub role: MeshRole,
    /// Its material; default the rig's `wall_material`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Factor from the file's units to metres (0.001 for an STL in millimetres); default 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// Translation added after scaling (m); default none.
    #[serde(default)]
    pub offset: (f64, f64, f64),
    /// Lifting speed of a [`MeshRole::LiftedCylinder`] (m/s); default 0.05 m/s, as for the
    /// analytic rig's cylinder. Refused on other roles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lift_speed: Option<f64>,
}

/// What a mesh of a [`RigSpec::Mesh`] rig is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MeshRole {
    /// The funnel (cone and outlet tube): its lowest point is the outlet plane.
    Funnel,
    /// The plate the pile forms on: its highest point is the plate's face, its vertex farthest
    /// from the axis x = y = 0 its radius.
    Plate,
    /// The cylinder that is filled and then lifted; its height is its z extent.
    LiftedCylinder,
    /// Any other wall.
    Other,
}

fn default_outlet_height() -> f64 {
    0.13
}
fn default_plate_diameter() -> f64 {
    0.12
}
fn default_sink() -> f64 {
    -0.02
}

/// The funnel of the repose rig.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FunnelSpec {
    /// Upper rim diameter (m).
    pub top_diameter: f64,
    /// Outlet diameter (m).
    pub outlet_diameter: f64,
    /// Cone height (m).
    pub cone_height: f64,
    /// Outlet tube length (m).
    #[serde(default)]
    pub outlet_tube_length: f64,
}

/// The lifted cylinder of the repose rig.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// Inner diameter (m).
    pub diameter: f64,
    /// Height (m).
    pub height: f64,
    /// Lifting speed (m/s).
    #[serde(default = "default_lift_speed")]
    pub lift_speed: f64,
}

pub(super) fn default_lift_speed() -> f64 {
    0.05
}

/// Where the factory generates bodies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RegionSpec {
    /// A box `min`–`max` (m).
    Box {
        /// Lower corner.
        min: (f64, f64, f64),
        /// Upper corner.
        max: (f64, f64, f64),
    },
    /// A vertical cylinder around the z axis through `(x, y)`.
    Cylinder {
        /// Axis position (m).
        x: f64,
        /// Axis position (m).
        y: f64,
        /// Radius (m).
        radius: f64,
        /// Bottom (m).
        z_min: f64,
        /// Top (m).
        z_max: f64,
    },
    /// A horizontal disc (virtual plane) centred at `centre`.
    Disc {
        /// Centre (m).
        centre: (f64, f64, f64),
        /// Radius (m).
        radius: f64,
    },
}

impl RegionSpec {
    /// The region in the engine's terms.
    pub fn to_region(&self) -> InsertionRegion {
        match *self {
            RegionSpec::Box { min, max } => InsertionRegion::Box {
                min: Vector3::new(min.0, min.1, min.2),
                max: Vector3::new(max.0, max.1, max.2),
            },
            RegionSpec::Cylinder { x, y, radius, z_min, z_max } => {
                InsertionRegion::Cylinder { centre: Vector3::new(x, y, 0.0), radius, z_min, z_max }
            }
            RegionSpec::Disc { centre, radius } => {
                InsertionRegion::Disc { centre: Vector3::new(centre.0, centre.1, centre.2), radius }
            }
        }
    }
}

/// A size distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SizeSpec {
    /// Scale 1.
    Fixed,
    /// Scale uniform in `[min, max]`.
    Uniform {
        /// Smallest factor.
        min: f64,
        /// Largest factor.
        max: f64,
    },
    /// Sieve classes `(lower, upper, mass fraction)` in metres; the scale is the sampled size
    /// over the template's sieve size (its middle principal extent).
    Sieve(Vec<(f64, f64, f64)>),
}

/// One particle type of the factory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TypeSpec {
    /// Template name.
    pub template: String,
    /// Relative share of the count.
    #[serde(default = "one")]
    pub ratio: f64,
    /// Size distribution.
    #[serde(default = "fixed")]
    pub size: SizeSpec,
}

fn one() -> f64 {
    1.0
}
fn fixed() -> SizeSpec {
    SizeSpec::Fixed
}
fn yes() -> bool {
    true
}

/// The factory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FactorySpec {
    /// Where bodies appear.
    pub region: RegionSpec,
    /// Types at fixed ratios.
    pub types: Vec<TypeSpec>,
    /// Total bodies.
    pub count: u64,
    /// Bodies per second; absent: all at once as room allows.
    #[serde(default)]
    pub rate: Option<f64>,
    /// Bodies per insertion event instead of a rate (LIGGGHTS `insert/rate/region`'s batch,
    /// `particlerate × insert_every × dt`): every event from `start` inserts this many, the last
    /// one what is left of `count`. Exclusive with `rate`.
    #[serde(default)]
    pub batch: Option<u64>,
    /// First insertion (s).
    #[serde(default)]
    pub start: f64,
    /// Time between insertion events (s).
    #[serde(default = "default_interval")]
    pub interval: f64,
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity: (f64, f64, f64),
    /// Random orientations.
    #[serde(default = "yes")]
    pub random_orientation: bool,
    /// Attempts per body.
    #[serde(default = "default_attempts")]
    pub max_attempts: u32,
}

fn default_interval() -> f64 {
    0.01
}
fn default_attempts() -> u32 {
    200
}

/// Time control.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Time step (s); default: safety factor × critical step.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Fraction of the critical step (default 0.2).
    #[serde(default = "default_safety")]
    pub safety_factor: f64,
    /// Neighbour skin (m); default 0.4 × the smallest sphere radius.
    #[serde(default)]
    pub skin: Option<f64>,
    /// Longest simulated time (s).
    pub max_time: f64,
    /// The pile has settled when the rms body speed stays below this (m/s)...
    #[serde(default = "default_settle_speed")]
    pub settle_speed: f64,
    /// ... for this long (s).
    #[serde(default = "default_settle_duration")]
    pub settle_duration: f64,
    /// Simulated time between checks of the end condition and progress reports (s).
    #[serde(default = "default_check_interval")]
    pub check_interval: f64,
    /// A region that must hold no sphere centre for the pile to count as settled (a `Box` or a
    /// `Cylinder`): LIGGGHTS in.aor's `count(all,funreg) == 0`, the funnel and the stream below
    /// it empty. Absent: no such test.
    #[serde(default)]
    pub settle_empty: Option<RegionSpec>,
    /// What `settle_speed` is compared with (default: the bodies' rms speed).
    #[serde(default)]
    pub settle_measure: SettleMeasure,
    /// Global damping rate (1/s), off by default.
    #[serde(default)]
    pub global_damping: f64,
}

/// The speed the settle test reads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SettleMeasure {
    /// `√(Σ |v_b|² / N)` over the bodies' centres of mass, every body weighing the same.
    #[default]
    BodyRms,
    /// `√(Σ m_s |v_s|² / Σ m_s)` over the spheres, each sphere's weight its volume `r³` (its
    /// mass at a uniform density), `v_s` the velocity of its centre (rotation included): the
    /// `sqrt(2 c_tke / mass(all))` of LIGGGHTS's in.aor, whose atoms are the spheres of a
    /// `fix multisphere` body too. For single spheres of one density it is `BodyRms`'s
    /// mass-weighted twin; for clumps of equal spheres the weights cancel.
    SphereKinetic,
}

fn default_safety() -> f64 {
    0.2
}
fn default_settle_speed() -> f64 {
    0.005
}
fn default_settle_duration() -> f64 {
    0.1
}
fn default_check_interval() -> f64 {
    0.005
}

/// Outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Simulated time between VTU snapshots (s); absent: none.
    #[serde(default)]
    pub vtu_interval: Option<f64>,
    /// Simulated time between checkpoints (s), rounded to a whole number of time steps and kept
    /// apart from the check interval; absent: only at the end.
    #[serde(default)]
    pub checkpoint_interval: Option<f64>,
    /// Radial bins of the surface profile.
    #[serde(default = "default_bins")]
    pub profile_bins: usize,
    /// Azimuth sectors of the surface profile.
    #[serde(default = "default_azimuths")]
    pub azimuths: usize,
}

fn default_bins() -> usize {
    20
}
fn default_azimuths() -> usize {
    8
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            vtu_interval: None,
            checkpoint_interval: None,
            profile_bins: default_bins(),
            azimuths: default_azimuths(),
        }
    }
}

/// A complete scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name for reports.
    pub name: String,
    /// What it is for.
    #[serde(default)]
    pub description: String,
    /// Seed of the factory.
    pub seed: u64,
    /// Materials.
    pub materials: Vec<MaterialSpec>,
    /// Contact law.
    pub law: LawSpec,
    /// Pair coefficients (every pair that can touch).
    pub pairs: Vec<PairSpec>,
    /// Particle templates.
    pub templates: Vec<TemplateSpec>,
    /// Rig.
    pub rig: RigSpec,
    /// Factory.
    pub factory: FactorySpec,
    /// Time control.
    pub time: TimeSpec,
    /// Outputs.
    #[serde(default)]
    pub outputs: OutputSpec,
}
