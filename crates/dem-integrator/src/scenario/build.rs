//! Building a scenario's world, factory and rig for a concrete contact law.

use std::sync::Arc;

use dem_contact::{ContactLaw, PairCoefficients};
use dem_geometry::Wall;
use dem_geometry::primitives::AnyWall;
use nalgebra::Vector3;

use super::load::LoadedScenario;
use super::schema::RegionSpec;
use super::spans::Step;
use crate::factory::{Factory, FactoryConfig, ParticleType};
use crate::{Domain, EngineError, ParticleTemplate, World, WorldConfig};

/// A wall as the world keeps it: boxes and meshes as themselves, the rig's round parts as the
/// [`AnyWall`] they always were (so that the walls of a scenario are those of earlier revisions).
fn boxed_wall(wall: AnyWall) -> Box<dyn Wall> {
    match wall {
        AnyWall::Box(b) => Box::new(b),
        AnyWall::Mesh(m) => Box::new(Arc::unwrap_or_clone(m)),
        other => Box::new(other),
    }
}

/// Builds the world, factory and rig of a scenario for a concrete law.
///
/// # Errors
/// As [`run_scenario`].
///
/// [`run_scenario`]: super::run_scenario
pub fn build<L: ContactLaw>(
    law: L,
    loaded: &LoadedScenario,
) -> Result<(World<L>, Factory, RigInfo), EngineError> {
    let s = &loaded.scenario;
    loaded.check_values()?;
    let materials = loaded.materials()?;
    let mut coefficients = Vec::new();
    for p in &s.pairs {
        let a = loaded.material_index(&p.a, "pair")?;
        let b = loaded.material_index(&p.b, "pair")?;
        coefficients.push((
            (a, b),
            PairCoefficients {
                restitution: p.restitution,
                friction: p.friction,
                rolling_friction: p.rolling_friction,
                cohesion_energy_density: p.cohesion_energy_density,
            },
        ));
    }
    let (templates, types) = loaded.templates()?;
    let rig = loaded.rig_walls()?;
    // Every wall's material, and each material once in the order of the walls: World::new sets
    // up their pairs and takes them into the time step.
    let mut wall_materials: Vec<u16> = Vec::new();
    let mut materials_of_walls = Vec::with_capacity(rig.walls.len());
    for w in &rig.walls {
        let index = loaded.material_index(&w.material, "rig")?;
        if !wall_materials.contains(&index) {
            wall_materials.push(index);
        }
        materials_of_walls.push(index);
    }
    let r_min = templates
        .iter()
        .flat_map(|t| t.spheres.iter().map(move |x| x.radius * t.min_scale))
        .fold(f64::INFINITY, f64::min);
    let f = &s.factory;
    let region = f.region.to_region();
    if let Some((name, margin)) = smallest_body(&templates, &types)
        && !region.fits(margin)
    {
        return Err(loaded.error_at_value(
            &[Step::Field("factory"), Step::Field("region")],
            format!(
                "factory region: {} cannot hold a body of template `{name}` (bounding radius \
                 {margin} m at its smallest scale), so nothing would be inserted; enlarge the \
                 region",
                region.describe()
            ),
        ));
    }
    let region_top = match f.region {
        RegionSpec::Box { max, .. } => max.2,
        RegionSpec::Cylinder { z_max, .. } => z_max,
        RegionSpec::Disc { centre, .. } => centre.2,
    };
    let height = rig.top.max(region_top) + 0.05;
    // The domain is a blow-up guard, not a container: a straw flung off the plate's free edge at a
    // few m/s travels tens of centimetres sideways before it sinks below `sink_below`, and must
    // not stop the run. Half a metre beyond the rig is out of reach of anything physical.
    let half = rig.half_width.max(0.05) * 2.0 + 0.5;
    let sink = rig.sink_below;
    let config = WorldConfig {
        time_step: s.time.time_step,
        safety_factor: s.time.safety_factor,
        skin: s.time.skin.unwrap_or(0.4 * r_min),
        global_damping: s.time.global_damping,
        domain: Domain {
            min: Vector3::new(-half, -half, sink.map_or(-0.05, |z| z - 0.05)),
            max: Vector3::new(half, half, height),
        },
        sink_below: sink,
        ..WorldConfig::default()
    };
    let mut world = World::new(law, materials, &coefficients, templates, &wall_materials, config)
        .map_err(|e| match e {
        EngineError::Param { ref a, ref b, ref source } => {
            let message = e.to_string();
            loaded.error_at_value(&loaded.param_steps(a, b, source), message)
        }
        EngineError::MissingPair { .. } => loaded.error_at("pairs", e.to_string()),
        EngineError::UnstableTimeStep { .. } => {
            let message = format!("time time_step: {e}");
            loaded.error_at_value(&[Step::Field("time"), Step::Field("time_step")], message)
        }
        other => other,
    })?;
    let mut lifted = None;
    for (w, material) in rig.walls.into_iter().zip(materials_of_walls) {
        let index = world.add_wall(w.name, boxed_wall(w.wall), material, Vector3::zeros())?;
        if w.lifted {
            lifted = Some(index);
        }
    }
    let factory = Factory::new(FactoryConfig {
        region,
        types,
        count: f.count,
        rate: f.rate,
        batch: f.batch,
        start: f.start,
        interval: f.interval,
        velocity: Vector3::new(f.velocity.0, f.velocity.1, f.velocity.2),
        random_orientation: f.random_orientation,
        max_attempts: f.max_attempts,
        seed: s.seed,
    })
    .map_err(|e| loaded.error_at("factory", e.to_string()))?;
    Ok((
        world,
        factory,
        RigInfo {
            plate: rig.plate,
            funnel_outlet_z: rig.funnel_outlet_z,
            lift: rig.lift.zip(lifted).map(|((speed, height), wall)| (wall, speed, height)),
        },
    ))
}

/// The template name and bounding radius (m) of the smallest body the factory's types can make.
fn smallest_body(templates: &[ParticleTemplate], types: &[ParticleType]) -> Option<(String, f64)> {
    types
        .iter()
        .filter_map(|ty| {
            let t = templates.get(ty.template)?;
            Some((t.name.clone(), t.bounding_radius() * ty.size.scale_range().0))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// What the runner needs to know about the rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigInfo {
    /// Plate face height and radius (m).
    pub plate: Option<(f64, f64)>,
    /// Height of the funnel's outlet (m), if the rig has a funnel: bodies above it are in the
    /// funnel, not on the pile.
    pub funnel_outlet_z: Option<f64>,
    /// Lifted cylinder: wall index, speed (m/s), height (m).
    pub lift: Option<(usize, f64, f64)>,
}
