//! The particle factory: bodies generated over time in a region, never overlapping.
//!
//! Each insertion event (every `interval` seconds from `start`) inserts what is due: with a
//! `batch`, that many (the last event fewer; LIGGGHTS `insert/rate/region`, whose batch is
//! `particlerate × insert_every × dt`; a body that finds no room waits, and since every later
//! event still inserts at most `batch`, the pour ends later); with a `rate`, `⌊rate (t − start)⌋ + 1` minus what was inserted
//! (one at `start`, then the rate; a shortfall is made up at the next event); with neither,
//! everything still missing up to `count` (LIGGGHTS `insert/pack` style). A candidate body gets a particle type chosen so
//! that the counts follow the fixed ratios (the type furthest behind its share), a scale from its
//! size distribution (fixed, uniform, or sieve classes), a uniformly random orientation
//! (Shoemake's method) and a centre of mass uniform in the region, shrunk by the body's bounding
//! radius so that the whole body lies inside. It is accepted only if none of its spheres overlaps
//! an existing sphere, a body inserted in the same event, or a wall; otherwise another candidate
//! is drawn, up to `max_attempts` per body. What cannot be placed waits for the next event (with
//! a rate, the event stops at the first body that does not fit; without one, every due body gets
//! its attempts, as LIGGGHTS `insert/pack` does).
//!
//! Without a rate or a batch, a region that holds fewer bodies than `count` would have every later
//! event retry every missing body, for minutes of wall time and nothing inserted: once
//! [`MAX_FAILED_BODIES`] bodies in a row (across events) have found no room, the factory stops
//! with an error naming its region and count. With a rate or a batch, a body that finds no room
//! costs one body's attempts per event and waits, as in LIGGGHTS (a pour whose funnel backs up
//! resumes when it drains), so no limit applies there.
//!
//! Randomness is re-seeded per event from `(seed, event number)`, so the factory's whole state is
//! a few counters: a resumed run inserts exactly what an uninterrupted one does.

use std::collections::HashMap;

use dem_contact::ContactLaw;
use dem_geometry::WallContact;
use dem_geometry::distribution::SieveDistribution;
use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::{EngineError, World};

/// Bodies in a row (across events) that may find no room, each after its `max_attempts`, before
/// a factory without a rate or a batch gives up with an error (see the module docs).
pub const MAX_FAILED_BODIES: u64 = 1000;

/// Where bodies are generated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum InsertionRegion {
    /// An axis-aligned box (m).
    Box {
        /// Lower corner.
        min: Vector3<f64>,
        /// Upper corner.
        max: Vector3<f64>,
    },
    /// A vertical cylinder on the z axis through `centre` (m).
    Cylinder {
        /// A point of the axis (x, y used).
        centre: Vector3<f64>,
        /// Radius.
        radius: f64,
        /// Bottom.
        z_min: f64,
        /// Top.
        z_max: f64,
    },
    /// A horizontal disc at height `z` (a "virtual plane" as in EDEM): centres lie on it.
    Disc {
        /// Centre (m).
        centre: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
}

impl InsertionRegion {
    /// A uniform point for a body of bounding radius `margin` (whole body inside), or `None` if
    /// the body does not fit.
    fn sample(&self, rng: &mut Pcg64, margin: f64) -> Option<Vector3<f64>> {
        let uniform = |rng: &mut Pcg64, lo: f64, hi: f64| -> Option<f64> {
            if hi < lo {
                None
            } else if hi == lo {
                Some(lo)
            } else {
                Some(rng.random_range(lo..hi))
            }
        };
        match *self {
            Self::Box { min, max } => Some(Vector3::new(
                uniform(rng, min.x + margin, max.x - margin)?,
                uniform(rng, min.y + margin, max.y - margin)?,
                uniform(rng, min.z + margin, max.z - margin)?,
            )),
            Self::Cylinder { centre, radius, z_min, z_max } => {
                let (x, y) = disc_point(rng, radius - margin)?;
                Some(Vector3::new(
                    centre.x + x,
                    centre.y + y,
                    uniform(rng, z_min + margin, z_max - margin)?,
                ))
            }
            Self::Disc { centre, radius } => {
                let (x, y) = disc_point(rng, radius - margin)?;
                Some(Vector3::new(centre.x + x, centre.y + y, centre.z))
            }
        }
    }

    /// Whether `p` lies in the region (boundaries included; a disc holds no volume, so nothing).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        match *self {
            InsertionRegion::Box { min, max } => (0..3).all(|k| p[k] >= min[k] && p[k] <= max[k]),
            InsertionRegion::Cylinder { centre, radius, z_min, z_max } => {
                let (dx, dy) = (p.x - centre.x, p.y - centre.y);
                p.z >= z_min && p.z <= z_max && dx * dx + dy * dy <= radius * radius
            }
            InsertionRegion::Disc { .. } => false,
        }
    }

    /// Checks the region's dimensions: finite, a box's `min` below its `max` on every axis, a
    /// cylinder's or disc's radius positive, a cylinder's `z_min` not above its `z_max`.
    ///
    /// # Errors
    /// [`EngineError::Invalid`] with a sentence saying which dimension is wrong.
    pub fn validate(&self) -> Result<(), EngineError> {
        self.problem().map_or(Ok(()), |message| Err(EngineError::invalid("region", message)))
    }

    /// What is wrong with the region, as a sentence (`None` if nothing).
    pub fn problem(&self) -> Option<String> {
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        let triple = |v: &Vector3<f64>| format!("({}, {}, {})", v.x, v.y, v.z);
        match self {
            Self::Box { min, max } => {
                if !(finite(min) && finite(max)) {
                    Some(format!(
                        "a Box needs finite corners; min is {} and max {}",
                        triple(min),
                        triple(max)
                    ))
                } else if let Some(k) = (0..3).find(|&k| min[k] > max[k]) {
                    let axis = ["x", "y", "z"][k];
                    Some(format!(
                        "a Box's min must not exceed its max on any axis; on {axis} min is {} \
                         and max {}",
                        min[k], max[k]
                    ))
                } else {
                    None
                }
            }
            Self::Cylinder { centre, radius, z_min, z_max } => {
                if !(finite(centre) && z_min.is_finite() && z_max.is_finite()) {
                    Some("a Cylinder needs a finite axis position, z_min and z_max".into())
                } else if !(radius.is_finite() && *radius > 0.0) {
                    Some(format!(
                        "a Cylinder's radius must be positive and finite; it is {radius} m"
                    ))
                } else if z_min > z_max {
                    Some(format!(
                        "a Cylinder's z_min must not exceed its z_max; they are {z_min} m and \
                         {z_max} m"
                    ))
                } else {
                    None
                }
            }
            Self::Disc { centre, radius } => {
                if !finite(centre) {
                    Some(format!("a Disc needs a finite centre; it is {}", triple(centre)))
                } else if !(radius.is_finite() && *radius > 0.0) {
                    Some(format!("a Disc's radius must be positive and finite; it is {radius} m"))
                } else {
                    None
                }
            }
        }
    }

    /// The region in words, for messages: `Box min (x, y, z) max (x, y, z)` and the like (m).
    pub fn describe(&self) -> String {
        let triple = |v: &Vector3<f64>| format!("({}, {}, {})", v.x, v.y, v.z);
        match self {
            Self::Box { min, max } => format!("Box min {} max {}", triple(min), triple(max)),
            Self::Cylinder { centre, radius, z_min, z_max } => format!(
                "Cylinder at x = {}, y = {}, radius {radius}, z {z_min} to {z_max}",
                centre.x, centre.y
            ),
            Self::Disc { centre, radius } => {
                format!("Disc centre {} radius {radius}", triple(centre))
            }
        }
    }

    /// Whether a body of bounding radius `margin` fits wholly inside the region (for a disc: its
    /// centre on the disc), i.e. whether the factory can place it there at all.
    pub fn fits(&self, margin: f64) -> bool {
        match *self {
            Self::Box { min, max } => (0..3).all(|k| max[k] - min[k] >= 2.0 * margin),
            Self::Cylinder { radius, z_min, z_max, .. } => {
                radius >= margin && z_max - z_min >= 2.0 * margin
            }
            Self::Disc { radius, .. } => radius >= margin,
        }
    }
}

fn disc_point(rng: &mut Pcg64, radius: f64) -> Option<(f64, f64)> {
    if radius < 0.0 {
        return None;
    }
    let r = radius * rng.random::<f64>().sqrt();
    let a = std::f64::consts::TAU * rng.random::<f64>();
    Some((r * a.cos(), r * a.sin()))
}

/// How a particle type's size varies.
#[derive(Clone, Debug, PartialEq)]
pub enum SizeDistribution {
    /// Every body at scale 1.
    Fixed,
    /// Scale uniform in `[min, max]`.
    UniformScale {
        /// Smallest factor.
        min: f64,
        /// Largest factor.
        max: f64,
    },
    /// Sizes from sieve classes; the scale is the sampled size over the template's
    /// `reference_size` (its sieve size at scale 1, m).
    Sieve {
        /// The classes.
        distribution: SieveDistribution,
        /// The template's size at scale 1 (m).
        reference_size: f64,
    },
}

impl SizeDistribution {
    /// Smallest and largest scale factor this distribution gives.
    pub fn scale_range(&self) -> (f64, f64) {
        match self {
            Self::Fixed => (1.0, 1.0),
            Self::UniformScale { min, max } => (*min, *max),
            Self::Sieve { distribution, reference_size } => {
                let lo =
                    distribution.classes().iter().map(|c| c.lower).fold(f64::INFINITY, f64::min);
                let hi = distribution.classes().iter().map(|c| c.upper).fold(0.0, f64::max);
                (lo / reference_size, hi / reference_size)
            }
        }
    }

    fn sample(&self, rng: &mut Pcg64) -> f64 {
        match self {
            Self::Fixed => 1.0,
            Self::UniformScale { min, max } => {
                if max > min {
                    rng.random_range(*min..*max)
                } else {
                    *min
                }
            }
            Self::Sieve { distribution, reference_size } => {
                distribution.sample(rng) / reference_size
            }
        }
    }
}

/// One particle type of the factory.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleType {
    /// Index of the template in the world.
    pub template: usize,
    /// Relative share of the count (e.g. 8000 straws to 152 films).
    pub ratio: f64,
    /// Size distribution.
    pub size: SizeDistribution,
}

/// The factory's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct FactoryConfig {
    /// Where bodies appear.
    pub region: InsertionRegion,
    /// The particle types at fixed ratios.
    pub types: Vec<ParticleType>,
    /// Total number of bodies to insert.
    pub count: u64,
    /// Bodies per second; `None` inserts everything as soon as it fits.
    pub rate: Option<f64>,
    /// Bodies per event (LIGGGHTS `insert/rate/region`'s batch); exclusive with `rate`.
    pub batch: Option<u64>,
    /// First insertion time (s).
    pub start: f64,
    /// Time between insertion events (s).
    pub interval: f64,
    /// Initial velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Random orientations (otherwise the template's).
    pub random_orientation: bool,
    /// Candidates drawn per body before waiting for the next event.
    pub max_attempts: u32,
    /// Seed.
    pub seed: u64,
}

/// The factory's progress (all of its state: see the module docs).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FactoryState {
    /// Insertion events so far.
    pub events: u64,
    /// Bodies inserted per type.
    pub inserted: Vec<u64>,
    /// Time of the next event (s).
    pub next_time: f64,
    /// Bodies in a row that found no room (reset by every body inserted); see
    /// [`MAX_FAILED_BODIES`]. Absent from older checkpoints: 0.
    #[serde(default)]
    pub failed_in_a_row: u64,
}

/// The particle factory.
#[derive(Clone, Debug)]
pub struct Factory {
    config: FactoryConfig,
    state: FactoryState,
}

impl Factory {
    /// A factory that has inserted nothing yet.
    ///
    /// # Errors
    /// An invalid region, ratio, interval, rate or type list.
    pub fn new(config: FactoryConfig) -> Result<Self, EngineError> {
        config.region.validate()?;
        if config.types.is_empty() {
            return Err(EngineError::invalid("factory types", "give at least one particle type"));
        }
        for (k, t) in config.types.iter().enumerate() {
            if !(t.ratio.is_finite() && t.ratio > 0.0) {
                return Err(EngineError::invalid(
                    format!("factory type {k} ratio"),
                    format!("{} must be positive", t.ratio),
                ));
            }
        }
        if !(config.interval.is_finite() && config.interval > 0.0) {
            return Err(EngineError::invalid(
                "factory interval",
                format!("{} s must be positive", config.interval),
            ));
        }
        if let Some(rate) = config.rate
            && !(rate.is_finite() && rate > 0.0)
        {
            return Err(EngineError::invalid(
                "factory rate",
                format!("{rate} per second must be positive"),
            ));
        }
        if config.batch.is_some() && config.rate.is_some() {
            return Err(EngineError::invalid(
                "factory batch",
                "give either a rate (bodies per second) or a batch (bodies per event), not both",
            ));
        }
        if config.batch == Some(0) {
            return Err(EngineError::invalid(
                "factory batch",
                "0 bodies per event inserts nothing",
            ));
        }
        if !config.start.is_finite() || !config.velocity.iter().all(|v| v.is_finite()) {
            return Err(EngineError::invalid("factory", "start and velocity must be finite"));
        }
        let state = FactoryState {
            events: 0,
            inserted: vec![0; config.types.len()],
            next_time: config.start,
            failed_in_a_row: 0,
        };
        Ok(Self { config, state })
    }

    /// The settings.
    pub fn config(&self) -> &FactoryConfig {
        &self.config
    }

    /// The progress.
    pub fn state(&self) -> &FactoryState {
        &self.state
    }

    /// Restores progress saved from [`Factory::state`].
    ///
    /// # Errors
    /// A state for a different number of types.
    pub fn set_state(&mut self, state: FactoryState) -> Result<(), EngineError> {
        if state.inserted.len() != self.config.types.len() {
            return Err(EngineError::invalid(
                "factory state",
                "saved for a different number of particle types",
            ));
        }
        self.state = state;
        Ok(())
    }

    /// Bodies inserted so far.
    pub fn inserted(&self) -> u64 {
        self.state.inserted.iter().sum()
    }

    /// Whether every body has been inserted.
    pub fn done(&self) -> bool {
        self.inserted() >= self.config.count
    }

    /// Runs the insertion event if one is due at the world's time; returns the bodies inserted.
    ///
    /// # Errors
    /// A body the world refuses (outside the domain, scale out of the template's range).
    pub fn insert_due<L: ContactLaw>(&mut self, world: &mut World<L>) -> Result<u64, EngineError> {
        if self.done() || world.time() + 0.5 * world.time_step() < self.state.next_time {
            return Ok(0);
        }
        let event = self.state.events;
        self.state.events += 1;
        self.state.next_time = self.config.start + self.config.interval * self.state.events as f64;
        let target = match (self.config.batch, self.config.rate) {
            (Some(batch), _) => self.inserted().saturating_add(batch).min(self.config.count),
            (None, None) => self.config.count,
            (None, Some(rate)) => {
                ((rate * (world.time() - self.config.start)).floor().max(0.0) as u64 + 1)
                    .min(self.config.count)
            }
        };
        let due = target.saturating_sub(self.inserted());
        if due == 0 {
            return Ok(0);
        }
        let mut rng =
            Pcg64::seed_from_u64(self.config.seed ^ event.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let margin = self
            .config
            .types
            .iter()
            .map(|t| {
                let template = &world.templates()[t.template.min(world.templates().len() - 1)];
                template.bounding_radius() * t.size.scale_range().1
            })
            .fold(0.0, f64::max);
        let r_max = world
            .templates()
            .iter()
            .flat_map(|t| t.spheres.iter().map(move |s| s.radius * t.max_scale))
            .fold(0.0, f64::max);
        let mut grid = OverlapGrid::new(2.0 * r_max.max(1e-9));
        let (lo, hi) = self.region_bounds(margin);
        for (p, r) in world.sphere_positions() {
            if (0..3).all(|k| p[k] >= lo[k] - 2.0 * r_max && p[k] <= hi[k] + 2.0 * r_max) {
                grid.insert(p, r);
            }
        }
        let mut inserted = 0;
        let mut found: Vec<WallContact> = Vec::new();
        let mut spheres: Vec<(Vector3<f64>, f64)> = Vec::new();
        'bodies: for _ in 0..due {
            let kind = self.next_type();
            let t = self.config.types[kind].clone();
            let template = world.templates().get(t.template).cloned().ok_or_else(|| {
                EngineError::invalid(
                    "factory type template",
                    format!("index {} out of range", t.template),
                )
            })?;
            for _ in 0..self.config.max_attempts.max(1) {
                let scale = t.size.sample(&mut rng).clamp(template.min_scale, template.max_scale);
                let orientation = if self.config.random_orientation {
                    random_rotation(&mut rng)
                } else {
                    UnitQuaternion::identity()
                };
                let Some(centre) =
                    self.config.region.sample(&mut rng, template.bounding_radius() * scale)
                else {
                    continue;
                };
                spheres.clear();
                spheres.extend(template.spheres.iter().map(|s| {
                    (centre + orientation.transform_vector(&(s.offset * scale)), s.radius * scale)
                }));
                let clear_of_walls = spheres.iter().all(|(p, r)| {
                    world.walls().iter().all(|w| {
                        found.clear();
                        w.shape.contacts_within(&Point3::from(p - w.offset), *r, &mut found);
                        found.is_empty()
                    })
                });
                if !clear_of_walls || spheres.iter().any(|(p, r)| grid.overlaps(p, *r)) {
                    continue;
                }
                world.add_body(
                    t.template,
                    scale,
                    centre,
                    orientation,
                    self.config.velocity,
                    Vector3::zeros(),
                )?;
                for (p, r) in &spheres {
                    grid.insert(*p, *r);
                }
                self.state.inserted[kind] += 1;
                self.state.failed_in_a_row = 0;
                inserted += 1;
                continue 'bodies;
            }
            // No room now. With a rate or a batch, wait for the next event; without either
            // (fill once, as LIGGGHTS `insert/pack`), go on with the next body as LIGGGHTS does,
            // up to MAX_FAILED_BODIES in a row.
            if self.config.rate.is_some() || self.config.batch.is_some() {
                break;
            }
            self.state.failed_in_a_row += 1;
            if self.state.failed_in_a_row >= MAX_FAILED_BODIES {
                return Err(EngineError::invalid(
                    "factory",
                    format!(
                        "the region ({}) holds no more bodies: {} of count {} inserted, and the \
                         last {MAX_FAILED_BODIES} bodies found no room in {} attempts each; \
                         enlarge the region, lower `count`, or give a `rate` so that bodies wait \
                         for room",
                        self.config.region.describe(),
                        self.inserted(),
                        self.config.count,
                        self.config.max_attempts.max(1)
                    ),
                ));
            }
        }
        Ok(inserted)
    }

    /// The type furthest behind its share of the count (lowest index on ties).
    fn next_type(&self) -> usize {
        let total: f64 = self.config.types.iter().map(|t| t.ratio).sum();
        let n = (self.inserted() + 1) as f64;
        let mut best = 0;
        let mut best_deficit = f64::NEG_INFINITY;
        for (k, t) in self.config.types.iter().enumerate() {
            let deficit = n * t.ratio / total - self.state.inserted[k] as f64;
            if deficit > best_deficit {
                best = k;
                best_deficit = deficit;
            }
        }
        best
    }

    fn region_bounds(&self, margin: f64) -> (Vector3<f64>, Vector3<f64>) {
        let _ = margin;
        match self.config.region {
            InsertionRegion::Box { min, max } => (min, max),
            InsertionRegion::Cylinder { centre, radius, z_min, z_max } => (
                Vector3::new(centre.x - radius, centre.y - radius, z_min),
                Vector3::new(centre.x + radius, centre.y + radius, z_max),
            ),
            InsertionRegion::Disc { centre, radius } => (
                Vector3::new(centre.x - radius, centre.y - radius, centre.z - margin),
                Vector3::new(centre.x + radius, centre.y + radius, centre.z + margin),
            ),
        }
    }
}

/// A uniformly random rotation (Shoemake, "Uniform random rotations", Graphics Gems III, 1992).
pub fn random_rotation<R: Rng>(rng: &mut R) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let tau = std::f64::consts::TAU;
    UnitQuaternion::new_normalize(Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    ))
}

type CellKey = (i64, i64, i64);

/// A hash grid of spheres for overlap checks at insertion.
struct OverlapGrid {
    cell: f64,
    cells: HashMap<CellKey, Vec<(Vector3<f64>, f64)>>,
}

impl OverlapGrid {
    fn new(cell: f64) -> Self {
        Self { cell, cells: HashMap::new() }
    }

    fn key(&self, p: &Vector3<f64>) -> CellKey {
        let f = |x: f64| (x / self.cell).floor() as i64;
        (f(p.x), f(p.y), f(p.z))
    }

    fn insert(&mut self, p: Vector3<f64>, r: f64) {
        let key = self.key(&p);
        self.cells.entry(key).or_default().push((p, r));
    }

    /// Whether a sphere at `p` of radius `r ≤ cell/2` overlaps any stored sphere.
    fn overlaps(&self, p: &Vector3<f64>, r: f64) -> bool {
        let (x, y, z) = self.key(p);
        let reach = ((r + 0.5 * self.cell) / self.cell).ceil() as i64;
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    if let Some(list) = self.cells.get(&(x + dx, y + dy, z + dz))
                        && list.iter().any(|(q, s)| (q - p).norm_squared() < (r + s) * (r + s))
                    {
                        return true;
                    }
                }
            }
        }
        false
    }
}
