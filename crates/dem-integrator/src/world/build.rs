//! Building a world: [`World::new`] (the pair table and the time step), the walls and bodies
//! added to it and the velocities set on them, and the chunks the bodies are cut into.

use dem_contact::{BodyPair, ContactLaw, Material, PairCoefficients};
use dem_geometry::Wall;
use nalgebra::{UnitQuaternion, Vector3};

use super::bodies::inside;
use super::state::{
    BodyDynamics, BodyId, BodyLoad, BodyStatic, PhaseTimings, SphereMotion, SpherePose,
    SphereStatic, WorldConfig, body_energy,
};
use super::{World, WorldWall};
use crate::EngineError;
use crate::neighbour::Incidence;
use crate::template::ParticleTemplate;
use crate::wall_parts::WallParts;

/// The body bounds of chunks of at least `target` spheres ([`WorldConfig::chunk_spheres`]),
/// made greedily from the first body (only the last chunk may hold fewer): the first body of
/// each chunk, then the body count. Greedy from the start, so that appending bodies never moves
/// an existing boundary.
pub(crate) fn chunk_bounds(bodies: &[BodyStatic], target: usize) -> Vec<usize> {
    let mut bounds = vec![0];
    for k in 1..=bodies.len() {
        append_to_chunks(&mut bounds, &bodies[..k], target);
    }
    bounds
}

/// Puts the last of `bodies` into `chunks`, the chunk bounds of the others: into the last
/// chunk, or into a new one if the last holds `target` spheres already (a body's spheres are
/// contiguous, so the count is a difference of first spheres).
fn append_to_chunks(chunks: &mut Vec<usize>, bodies: &[BodyStatic], target: usize) {
    let k = bodies.len() - 1;
    let end = chunks.len() - 1;
    let full = end == 0 || {
        let start = chunks[end - 1];
        (bodies[k].first_sphere - bodies[start].first_sphere) as usize >= target
    };
    if full {
        chunks.push(k + 1);
    } else {
        chunks[end] = k + 1;
    }
}

impl<L: ContactLaw> World<L> {
    /// Builds an empty world.
    ///
    /// `materials` are named; `coefficients` holds the pair coefficients of materials `(a, b)`
    /// with `a ≤ b` (either order is accepted). Every pair of materials used by the templates and
    /// walls must be given. The time step is fixed here from the templates (at their smallest
    /// scale) and the wall materials listed in `wall_materials`.
    ///
    /// # Errors
    /// A missing pair, a parameter the law refuses, an invalid configuration, or a requested time
    /// step above the stable one.
    pub fn new(
        law: L,
        materials: Vec<(String, Material)>,
        coefficients: &[((u16, u16), PairCoefficients)],
        templates: Vec<ParticleTemplate>,
        wall_materials: &[u16],
        config: WorldConfig,
    ) -> Result<Self, EngineError> {
        let n = materials.len();
        if n == 0 || n > u16::MAX as usize {
            return Err(EngineError::invalid("materials", "give between 1 and 65535 materials"));
        }
        check_config(&config)?;
        let names: Vec<String> = materials.iter().map(|(name, _)| name.clone()).collect();
        let mut table: Vec<Option<PairCoefficients>> = vec![None; n * n];
        for &((a, b), c) in coefficients {
            let (a, b) = (a as usize, b as usize);
            if a >= n || b >= n {
                return Err(EngineError::invalid(
                    "pair coefficients",
                    format!("material index ({a}, {b}) out of range: there are {n} materials"),
                ));
            }
            table[a * n + b] = Some(c);
            table[b * n + a] = Some(c);
        }
        for t in &templates {
            for s in &t.spheres {
                if s.material as usize >= n {
                    return Err(EngineError::invalid(
                        format!("template `{}`", t.name),
                        format!("material index {} out of range", s.material),
                    ));
                }
            }
        }
        let mut used: Vec<bool> = vec![false; n];
        for t in &templates {
            for s in &t.spheres {
                used[s.material as usize] = true;
            }
        }
        let particle_used = used.clone();
        for &w in wall_materials {
            if w as usize >= n {
                return Err(EngineError::invalid(
                    "wall material",
                    format!("index {w} out of range"),
                ));
            }
        }
        // Pair constants for every pair that can meet: particle–particle and particle–wall. Pairs
        // that cannot meet get a placeholder copied from a valid pair.
        let mut pair_table: Vec<Option<L::Pair>> = vec![None; n * n];
        let mut can_meet = vec![false; n * n];
        for a in 0..n {
            for b in 0..n {
                let wall_b = wall_materials.contains(&(b as u16));
                let wall_a = wall_materials.contains(&(a as u16));
                can_meet[a * n + b] = (particle_used[a] && (particle_used[b] || wall_b))
                    || (particle_used[b] && wall_a);
            }
        }
        for a in 0..n {
            for b in 0..n {
                if !can_meet[a * n + b] {
                    continue;
                }
                let c = table[a * n + b].ok_or_else(|| EngineError::MissingPair {
                    a: names[a].clone(),
                    b: names[b].clone(),
                })?;
                let p = law.pair(&materials[a].1, &materials[b].1, &c).map_err(|source| {
                    EngineError::Param { a: names[a].clone(), b: names[b].clone(), source }
                })?;
                pair_table[a * n + b] = Some(p);
            }
        }
        let placeholder = pair_table.iter().flatten().next().copied();
        let pair_table: Vec<L::Pair> = match placeholder {
            Some(p) => pair_table.into_iter().map(|x| x.unwrap_or(p)).collect(),
            None if templates.is_empty() => Vec::new(),
            None => return Err(EngineError::invalid("templates", "no material pair can meet")),
        };

        // Smallest radius and lightest contact mass per material, at the templates' smallest
        // scale. The contact mass (not the body's mass) is what a contact on a clump sees when
        // the clump lies on a neighbour through several spheres (see the template module).
        let mut r_min = vec![f64::INFINITY; n];
        let mut m_min = vec![f64::INFINITY; n];
        let mut r_max: f64 = 0.0;
        for t in &templates {
            let s3 = t.min_scale.powi(3);
            let contact_mass = t.contact_mass() * s3;
            for s in &t.spheres {
                let m = s.material as usize;
                r_min[m] = r_min[m].min(s.radius * t.min_scale);
                m_min[m] = m_min[m].min(contact_mass);
                r_max = r_max.max(s.radius * t.max_scale);
            }
        }
        let mut critical = f64::INFINITY;
        let mut critical_pair = String::from("(none)");
        let mut max_range: f64 = 0.0;
        for a in 0..n {
            if !particle_used[a] {
                continue;
            }
            for b in 0..n {
                let p = &pair_table[a * n + b];
                let (bodies, label) = if particle_used[b] {
                    (
                        BodyPair {
                            radius_i: r_min[a],
                            radius_j: r_min[b],
                            mass_i: m_min[a],
                            mass_j: m_min[b],
                        },
                        format!("{}–{}", names[a], names[b]),
                    )
                } else if wall_materials.contains(&(b as u16)) {
                    (
                        BodyPair::against_wall(r_min[a], m_min[a]),
                        format!("{}–{} (wall)", names[a], names[b]),
                    )
                } else {
                    continue;
                };
                let dt = law.critical_time_step(p, &bodies);
                if dt < critical {
                    critical = dt;
                    critical_pair = label;
                }
                let reach = BodyPair { radius_i: r_max, radius_j: r_max, mass_i: 1.0, mass_j: 1.0 };
                max_range = max_range.max(law.interaction_range(p, &reach));
                if wall_materials.contains(&(b as u16)) {
                    max_range = max_range
                        .max(law.interaction_range(p, &BodyPair::against_wall(r_max, 1.0)));
                }
            }
        }
        if !critical.is_nan() && critical <= 0.0 && !templates.is_empty() {
            return Err(EngineError::invalid(
                "contact law",
                format!("critical time step {critical} of pair {critical_pair} is not positive"),
            ));
        }
        let stable = config.safety_factor * critical;
        let dt = match config.time_step {
            Some(dt) => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(EngineError::invalid(
                        "time step",
                        format!("{dt} must be positive"),
                    ));
                }
                if dt > stable {
                    return Err(EngineError::UnstableTimeStep {
                        requested: dt,
                        stable,
                        critical,
                        safety: config.safety_factor,
                        pair: critical_pair,
                    });
                }
                dt
            }
            None if stable.is_finite() => stable,
            None => {
                return Err(EngineError::invalid(
                    "time step",
                    "no templates to derive a step from: give `time_step`",
                ));
            }
        };
        if !max_range.is_finite() || max_range < 0.0 {
            return Err(EngineError::invalid("interaction range", format!("{max_range}")));
        }
        Ok(Self {
            law,
            config,
            dt,
            critical_dt: critical,
            critical_pair,
            material_names: names,
            n_materials: n,
            wall_materials: wall_materials.to_vec(),
            pair_table,
            max_range,
            templates,
            walls: Vec::new(),
            bodies: Vec::new(),
            dynamics: Vec::new(),
            loads: Vec::new(),
            spheres: Vec::new(),
            pose: Vec::new(),
            motion: Vec::new(),
            reference_positions: Vec::new(),
            wall_masks: Vec::new(),
            wall_parts: WallParts::new(),
            keys: Vec::new(),
            histories: Vec::new(),
            active: Vec::new(),
            contact_forces: Vec::new(),
            sphere_sums: Vec::new(),
            touching: 0,
            incidence: Incidence::default(),
            chunks: vec![0],
            wall_entries: Vec::new(),
            wall_spare: Vec::new(),
            pair_scratch: Vec::new(),
            needs_rebuild: true,
            time: 0.0,
            step: 0,
            next_id: 0,
            rebuilds: 0,
            removed: 0,
            removed_mass: 0.0,
            energy_reference: 0.0,
            energy_brought_in: 0.0,
            timings: PhaseTimings::default(),
        })
    }

    /// Adds a wall of material `material` moving at `velocity` (m/s); returns its index.
    ///
    /// # Errors
    /// More than 64 walls, an unknown material, or one whose pairs were not set up in
    /// [`World::new`]'s `wall_materials`.
    pub fn add_wall(
        &mut self,
        name: impl Into<String>,
        shape: Box<dyn Wall>,
        material: u16,
        velocity: Vector3<f64>,
    ) -> Result<usize, EngineError> {
        let name = name.into();
        if self.walls.len() >= 64 {
            return Err(EngineError::invalid(format!("wall `{name}`"), "at most 64 walls"));
        }
        if material as usize >= self.n_materials {
            return Err(EngineError::invalid(
                format!("wall `{name}` material"),
                format!("index {material} out of range"),
            ));
        }
        // Its pairs with the particles exist only if `new` was told of it; otherwise the table
        // holds placeholders from another pair, which would be other physics without a word.
        if !self.wall_materials.contains(&material) {
            return Err(EngineError::invalid(
                format!("wall `{name}` material"),
                format!(
                    "`{}` was not among the wall materials the world was built with",
                    self.material_names[material as usize]
                ),
            ));
        }
        if !velocity.iter().all(|v| v.is_finite()) {
            return Err(EngineError::invalid(format!("wall `{name}` velocity"), "must be finite"));
        }
        self.walls.push(WorldWall {
            name,
            shape,
            material,
            velocity,
            offset: Vector3::zeros(),
            offset_at_build: Vector3::zeros(),
        });
        self.needs_rebuild = true;
        Ok(self.walls.len() - 1)
    }

    /// Changes the prescribed velocity of wall `wall` (e.g. to lift a cylinder).
    ///
    /// # Errors
    /// An unknown wall or a non-finite velocity.
    pub fn set_wall_velocity(
        &mut self,
        wall: usize,
        velocity: Vector3<f64>,
    ) -> Result<(), EngineError> {
        if !velocity.iter().all(|v| v.is_finite()) {
            return Err(EngineError::invalid("wall velocity", "must be finite"));
        }
        let w = self
            .walls
            .get_mut(wall)
            .ok_or_else(|| EngineError::invalid("wall", format!("index {wall} out of range")))?;
        w.velocity = velocity;
        Ok(())
    }

    /// Adds a body made from template `template` at scale `scale`, centre of mass at `position`,
    /// with the given orientation (body → world), velocity and angular velocity (world frame).
    /// The caller is responsible for not overlapping existing bodies (the factory checks).
    ///
    /// # Errors
    /// An unknown template, a scale outside the template's range, a non-finite value, or a
    /// position outside the domain.
    pub fn add_body(
        &mut self,
        template: usize,
        scale: f64,
        position: Vector3<f64>,
        orientation: UnitQuaternion<f64>,
        velocity: Vector3<f64>,
        angular_velocity: Vector3<f64>,
    ) -> Result<BodyId, EngineError> {
        let t = self.templates.get(template).ok_or_else(|| {
            EngineError::invalid("template", format!("index {template} out of range"))
        })?;
        let tolerance = 1e-12 * t.max_scale;
        if !(scale >= t.min_scale - tolerance && scale <= t.max_scale + tolerance) {
            return Err(EngineError::invalid(
                format!("scale of template `{}`", t.name),
                format!("{scale} outside [{}, {}]", t.min_scale, t.max_scale),
            ));
        }
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite(&position) || !finite(&velocity) || !finite(&angular_velocity) {
            return Err(EngineError::invalid(
                "body state",
                "position and velocities must be finite",
            ));
        }
        if !inside(&self.config.domain, &position) {
            return Err(EngineError::invalid(
                "body position",
                format!("({}, {}, {}) is outside the domain", position.x, position.y, position.z),
            ));
        }
        let mass = t.mass * scale.powi(3);
        let moments = t.principal_moments * scale.powi(5);
        let inverse_moments = moments.map(|m| 1.0 / m);
        let rotates = !t.is_single_sphere();
        let orientation = if rotates { orientation } else { UnitQuaternion::identity() };
        let angular_momentum = orientation.transform_vector(
            &orientation.inverse_transform_vector(&angular_velocity).component_mul(&moments),
        );
        let id = self.next_id;
        self.next_id += 1;
        let body_index = self.bodies.len() as u32;
        let first_sphere = self.spheres.len() as u32;
        for s in &t.spheres {
            let offset = s.offset * scale;
            let world = position + orientation.transform_vector(&offset);
            let omega = angular_velocity;
            self.spheres.push(SphereStatic {
                body: body_index,
                offset,
                has_offset: offset != Vector3::zeros(),
            });
            self.pose.push(SpherePose { position: world, radius: s.radius * scale });
            self.motion.push(SphereMotion {
                velocity: velocity + omega.cross(&(world - position)),
                angular_velocity: omega,
                mass,
                body: body_index,
                material: s.material,
            });
            self.reference_positions.push(world);
            self.wall_masks.push(0);
            self.wall_parts.push_empty();
        }
        self.bodies.push(BodyStatic {
            id,
            template: template as u32,
            scale,
            mass,
            inverse_mass: 1.0 / mass,
            inverse_moments,
            first_sphere,
            sphere_count: t.spheres.len() as u32,
            rotates,
        });
        let dynamics = BodyDynamics { position, velocity, angular_momentum, orientation };
        self.energy_brought_in +=
            body_energy(&self.bodies[body_index as usize], &dynamics, &self.config.gravity);
        self.dynamics.push(dynamics);
        self.loads.push(BodyLoad { force: self.config.gravity * mass, torque: Vector3::zeros() });
        self.needs_rebuild = true;
        // Bodies are appended, so existing chunks and their wall contacts stay as they are.
        append_to_chunks(&mut self.chunks, &self.bodies, self.config.chunk_spheres);
        self.wall_entries.resize_with(self.chunks.len() - 1, Vec::new);
        Ok(id)
    }

    /// Sets the state of body `index` (for tests and prescribed motion). Forces are kept.
    ///
    /// # Errors
    /// An unknown body or non-finite values.
    pub fn set_body_velocity(
        &mut self,
        index: usize,
        velocity: Vector3<f64>,
        angular_velocity: Vector3<f64>,
    ) -> Result<(), EngineError> {
        if !velocity.iter().chain(angular_velocity.iter()).all(|x| x.is_finite()) {
            return Err(EngineError::invalid("body velocity", "must be finite"));
        }
        let b = *self
            .bodies
            .get(index)
            .ok_or_else(|| EngineError::invalid("body", format!("index {index} out of range")))?;
        let d = &mut self.dynamics[index];
        let moments = b.inverse_moments.map(|x| 1.0 / x);
        d.velocity = velocity;
        d.angular_momentum = d.orientation.transform_vector(
            &d.orientation.inverse_transform_vector(&angular_velocity).component_mul(&moments),
        );
        Ok(())
    }

    /// The first sphere of each of the bodies `starts`, then the sphere count: the sphere
    /// bounds of pieces of bodies that begin there.
    pub(super) fn sphere_bounds_of(&self, starts: impl Iterator<Item = usize>) -> Vec<usize> {
        starts.map(|b| self.bodies[b].first_sphere as usize).chain([self.spheres.len()]).collect()
    }

    /// First sphere of every body chunk, and the sphere count at the end.
    pub(crate) fn chunk_sphere_bounds(&self) -> Vec<usize> {
        self.sphere_bounds_of(self.chunks[..self.chunks.len() - 1].iter().copied())
    }
}

fn check_config(c: &WorldConfig) -> Result<(), EngineError> {
    if !c.gravity.iter().all(|g| g.is_finite()) {
        return Err(EngineError::invalid("gravity", "must be finite"));
    }
    if !(c.safety_factor > 0.0 && c.safety_factor <= 1.0) {
        return Err(EngineError::invalid(
            "safety_factor",
            format!("{} must be in (0, 1]", c.safety_factor),
        ));
    }
    if !(c.skin.is_finite() && c.skin > 0.0) {
        return Err(EngineError::invalid("skin", format!("{} must be positive", c.skin)));
    }
    if c.chunk_spheres == 0 {
        return Err(EngineError::invalid("chunk_spheres", "0: a chunk must hold spheres"));
    }
    if !(c.global_damping.is_finite() && c.global_damping >= 0.0) {
        return Err(EngineError::invalid(
            "global_damping",
            format!("{} must be ≥ 0", c.global_damping),
        ));
    }
    let d = &c.domain;
    if !(0..3).all(|k| d.min[k].is_finite() && d.max[k].is_finite() && d.min[k] < d.max[k]) {
        return Err(EngineError::invalid("domain", "min must be below max on every axis"));
    }
    if !(c.energy_jump_fraction.is_finite() && c.energy_jump_fraction > 0.0) {
        return Err(EngineError::invalid("energy_jump_fraction", "must be positive"));
    }
    Ok(())
}
