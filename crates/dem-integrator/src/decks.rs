//! The LIGGGHTS reference pour decks (`benches/liggghts/in.pour` and `in.pour-clumps`), rebuilt
//! exactly for benchmarking: the same box, materials, law, time step, skin and insertion volume.
//!
//! - Box `[−0.05, 0.05]² × [0, 0.40]` m with five Hertz walls (four sides and the floor; the top
//!   is open), skin 1 mm, time step 1e-5 s, gravity 9.81 m/s² downwards.
//! - One material: E = 5 MPa, ν = 0.45, ρ = 1000 kg/m³; particle–particle and particle–wall
//!   e = 0.3, μ = 0.5, μr = 0.2; Hertz–Mindlin with tangential history and LIGGGHTS' `epsd2`
//!   rolling model (`rolling: epsd2`, [`dem_contact::Epsd2`]). (Engine revisions ≤ 7 used `epsd`'s
//!   stiffness without its dashpot here, which is not `epsd2`.) The tangential law keeps its
//!   own conventions ([`dem_contact::laws::tangential`] lists where they differ from LIGGGHTS').
//! - `n` monodisperse spheres of radius 2.5 mm (or `n` seven-sphere straws of the
//!   `straw7.multisphere` template: radius 2.5 mm, centres 0.8333 mm apart on a line, density
//!   1000) placed at rest, without overlap, uniformly in `[−0.048, 0.048]² × [0.005, 0.395]`.
//!
//! LIGGGHTS then runs one step, removes the insertion fix and runs `STEPS` steps; the benchmark
//! times the `STEPS` steps.

use dem_contact::{ContactLaw, LawSpec, Material, PairCoefficients, RollingSpec};
use dem_geometry::primitives::Plane;
use dem_geometry::{Clump, Sphere};
use nalgebra::{Point3, Vector3};

use crate::factory::{Factory, FactoryConfig, InsertionRegion, ParticleType, SizeDistribution};
use crate::{Domain, EngineError, ParticleTemplate, World, WorldConfig};

/// The numbers of the LIGGGHTS pour decks, as `benches/liggghts/in.pour` and `in.pour-clumps`
/// state them; a test reads both files and checks every one.
struct PourNumbers {
    /// `region reg block` (m): the box the walls bound.
    box_min: [f64; 3],
    box_max: [f64; 3],
    /// `region ins block` (m): where the bodies are inserted.
    insert_min: [f64; 3],
    insert_max: [f64; 3],
    /// `neighbor` (m).
    skin: f64,
    /// `timestep` (s).
    time_step: f64,
    /// `fix gravi` (m/s²).
    gravity: f64,
    youngs_modulus: f64,
    poisson_ratio: f64,
    restitution: f64,
    friction: f64,
    rolling_friction: f64,
    /// `density constant` (kg/m³).
    density: f64,
    /// The sphere radius of both decks (m).
    radius: f64,
    /// `maxattempt` of `fix insert/pack`.
    max_attempts: u32,
}

const POUR: PourNumbers = PourNumbers {
    box_min: [-0.05, -0.05, 0.0],
    box_max: [0.05, 0.05, 0.40],
    insert_min: [-0.048, -0.048, 0.005],
    insert_max: [0.048, 0.048, 0.395],
    skin: 0.001,
    time_step: 1e-5,
    gravity: 9.81,
    youngs_modulus: 5e6,
    poisson_ratio: 0.45,
    restitution: 0.3,
    friction: 0.5,
    rolling_friction: 0.2,
    density: 1000.0,
    radius: 0.0025,
    max_attempts: 200,
};

/// The contact law of the decks: Hertz–Mindlin with LIGGGHTS' `epsd2` rolling model.
pub fn pour_law() -> LawSpec {
    LawSpec::new("hertz-mindlin").with_rolling(RollingSpec::Epsd2)
}

/// The straw7 template: seven spheres of radius 2.5 mm with centres from −2.5 to 2.5 mm on x.
pub fn straw7() -> Result<Clump, EngineError> {
    let spheres = (0..7)
        .map(|k| Sphere {
            centre: Vector3::new((k as f64 - 3.0) * POUR.radius / 3.0, 0.0, 0.0),
            radius: POUR.radius,
        })
        .collect();
    Clump::new(spheres, POUR.density)
        .map_err(|e| EngineError::invalid("straw7 template", e.to_string()))
}

/// Builds the deck with up to `n` bodies (spheres, or straws if `clumps`), inserted with `seed`.
///
/// # Errors
/// A law that refuses the deck's parameters.
pub fn pour_deck<L: ContactLaw>(
    law: L,
    n: u64,
    clumps: bool,
    seed: u64,
) -> Result<World<L>, EngineError> {
    let material = Material {
        density: POUR.density,
        youngs_modulus: POUR.youngs_modulus,
        poisson_ratio: POUR.poisson_ratio,
        yield_strength: None,
    };
    let pair = PairCoefficients {
        restitution: POUR.restitution,
        friction: POUR.friction,
        rolling_friction: POUR.rolling_friction,
        cohesion_energy_density: 0.0,
    };
    let template = if clumps {
        ParticleTemplate::from_clump("straw7", &straw7()?, 0)?
    } else {
        ParticleTemplate::sphere("sphere", POUR.radius, POUR.density, 0)?
    };
    let config = WorldConfig {
        time_step: Some(POUR.time_step),
        skin: POUR.skin,
        gravity: Vector3::new(0.0, 0.0, -POUR.gravity),
        domain: Domain {
            min: Vector3::new(-0.06, -0.06, -0.01),
            max: Vector3::new(0.06, 0.06, 0.45),
        },
        ..WorldConfig::default()
    };
    let mut world = World::new(
        law,
        vec![("particle".into(), material)],
        &[((0, 0), pair)],
        vec![template],
        &[0],
        config,
    )?;
    let ([x0, y0, z0], [x1, y1, _]) = (POUR.box_min, POUR.box_max);
    // Four sides and the floor; the top is open.
    let planes = [
        (Point3::new(x0, 0.0, 0.0), Vector3::x()),
        (Point3::new(x1, 0.0, 0.0), -Vector3::x()),
        (Point3::new(0.0, y0, 0.0), Vector3::y()),
        (Point3::new(0.0, y1, 0.0), -Vector3::y()),
        (Point3::new(0.0, 0.0, z0), Vector3::z()),
    ];
    for (k, (point, normal)) in planes.into_iter().enumerate() {
        let plane = Plane::new(point, normal)
            .map_err(|e| EngineError::invalid("deck wall", e.to_string()))?;
        world.add_wall(format!("wall{k}"), Box::new(plane), 0, Vector3::zeros())?;
    }
    let mut factory = Factory::new(FactoryConfig {
        region: InsertionRegion::Box {
            min: Vector3::from(POUR.insert_min),
            max: Vector3::from(POUR.insert_max),
        },
        types: vec![ParticleType { template: 0, ratio: 1.0, size: SizeDistribution::Fixed }],
        count: n,
        rate: None,
        batch: None,
        start: 0.0,
        interval: 1.0,
        velocity: Vector3::zeros(),
        random_orientation: true,
        max_attempts: POUR.max_attempts,
        seed,
    })?;
    // Like LIGGGHTS (`maxattempt 200`), this places fewer than `n` when the region is too full:
    // 20 000 spheres ask for a volume fraction of 0.36, beyond what random sequential addition
    // reaches with 200 attempts (LIGGGHTS 3.8 places 17 674 of them).
    factory.insert_due(&mut world)?;
    // LIGGGHTS' `run 1` with the insertion fix.
    world.step()?;
    Ok(world)
}

/// The study's materials (straw G = 1 MPa, ν = 0.35, 300 kg/m³; film G = 8.962 MPa,
/// ν = 0.4076, 920 kg/m³; steel), centre-point pair coefficients and templates (hollow straw
/// scaled 0.5–1.5×, film sheet), in a world with a floor at z = 0 and no other wall.
fn study_world<L: ContactLaw>(law: L, config: WorldConfig) -> Result<World<L>, EngineError> {
    let straw = Clump::new(dem_geometry::shapes::study_hollow_straw().map_err(geometry)?, 300.0)
        .map_err(geometry)?;
    let film = Clump::new(dem_geometry::shapes::study_film().map_err(geometry)?, 920.0)
        .map_err(geometry)?;
    let materials = vec![
        ("stalk".to_string(), Material::from_shear_modulus(300.0, 1.0e6, 0.35)),
        ("film".to_string(), Material::from_shear_modulus(920.0, 8.962e6, 0.4076)),
        ("steel".to_string(), Material::from_shear_modulus(7800.0, 7.9e10, 0.3)),
    ];
    let c = |restitution, friction, rolling_friction| PairCoefficients {
        restitution,
        friction,
        rolling_friction,
        cohesion_energy_density: 0.0,
    };
    let pairs = [
        ((0, 0), c(0.2, 0.5, 0.2)),
        ((1, 1), c(0.2, 0.71, 0.65)),
        ((0, 1), c(0.3, 0.6, 0.2)),
        ((1, 2), c(0.1, 0.71, 0.65)),
        ((0, 2), c(0.5, 0.5, 0.01)),
    ];
    let templates = vec![
        ParticleTemplate::from_clump("straw", &straw, 0)?.with_scale_range(0.5, 1.5)?,
        ParticleTemplate::from_clump("film", &film, 1)?,
    ];
    let mut world = World::new(law, materials, &pairs, templates, &[2], config)?;
    world.add_wall(
        "floor",
        Box::new(plane(Point3::origin(), Vector3::z())?),
        2,
        Vector3::zeros(),
    )?;
    Ok(world)
}

fn geometry(e: dem_geometry::GeometryError) -> EngineError {
    EngineError::invalid("study shapes", e.to_string())
}

fn plane(point: Point3<f64>, normal: Vector3<f64>) -> Result<Plane, EngineError> {
    Plane::new(point, normal).map_err(geometry)
}

/// `straws` study straws (uniform scale 0.5–1.5) and `films` films at rest, without overlap, at
/// random orientations, uniformly in `region`.
fn insert_study_bodies<L: ContactLaw>(
    world: &mut World<L>,
    straws: u64,
    films: u64,
    region: InsertionRegion,
    seed: u64,
) -> Result<(), EngineError> {
    let mut types = vec![ParticleType {
        template: 0,
        ratio: straws as f64,
        size: SizeDistribution::UniformScale { min: 0.5, max: 1.5 },
    }];
    if films > 0 {
        types.push(ParticleType {
            template: 1,
            ratio: films as f64,
            size: SizeDistribution::Fixed,
        });
    }
    let mut factory = Factory::new(FactoryConfig {
        region,
        types,
        count: straws + films,
        rate: None,
        batch: None,
        start: 0.0,
        interval: 1.0,
        velocity: Vector3::zeros(),
        random_orientation: true,
        max_attempts: 1000,
        seed,
    })?;
    factory.insert_due(world)?;
    Ok(())
}

/// The study's full-scale calibration system for the memory check: 8000 hollow straws of 180
/// spheres (scaled 0.5–1.5×) and 152 films of 100 spheres (dem-geometry's study shapes), at
/// the study's fixed ratio, dispersed at rest in a 0.3 × 0.3 × 0.4 m box above a floor, with the
/// calibration scenario's materials (straw G = 1 MPa, ν = 0.35, 300 kg/m³; film G = 8.962 MPa,
/// ν = 0.4076, 920 kg/m³; steel floor) and centre-point pair coefficients.
///
/// # Errors
/// A law that refuses the parameters, or a shape dem-geometry cannot build.
pub fn study_scale_world<L: ContactLaw>(law: L, seed: u64) -> Result<World<L>, EngineError> {
    let config = WorldConfig {
        skin: 0.0002,
        domain: Domain { min: Vector3::new(-0.2, -0.2, -0.01), max: Vector3::new(0.2, 0.2, 0.5) },
        ..WorldConfig::default()
    };
    let mut world = study_world(law, config)?;
    let region = InsertionRegion::Box {
        min: Vector3::new(-0.15, -0.15, 0.005),
        max: Vector3::new(0.15, 0.15, 0.4),
    };
    insert_study_bodies(&mut world, 8000, 152, region, seed)?;
    Ok(world)
}

/// Straws and films per tile of [`study_scale_tiled_world`]: 152 tiles of 53 straws and one
/// film hold 8056 straws and 152 films, the study's system with 0.7 % more straws.
pub const STUDY_TILE: (u64, u64) = (53, 1);
/// Tiles of [`study_scale_tiled_world`], one per film of the study.
pub const STUDY_TILES: usize = 152;
/// Half the width of a tile's square footprint (m): 53 straws of mean bulk volume about
/// 0.43 cm³ fill it to a bed about 25 mm deep.
pub const STUDY_TILE_HALF_WIDTH: f64 = 0.015;

/// One tile of the dense study system: [`STUDY_TILE`] bodies at rest in
/// `[−w, w]² × [5, 100] mm` (`w` = [`STUDY_TILE_HALF_WIDTH`] less 1 mm) inside a square box of
/// four steel side walls at ±`w` and the floor, to be settled into a bed by the caller. Same
/// materials, templates and skin as [`study_scale_world`].
///
/// # Errors
/// As [`study_scale_world`].
pub fn study_scale_tile<L: ContactLaw>(law: L, seed: u64) -> Result<World<L>, EngineError> {
    let w = STUDY_TILE_HALF_WIDTH;
    let config = WorldConfig {
        skin: 0.0002,
        domain: Domain { min: Vector3::new(-w, -w, -0.01), max: Vector3::new(w, w, 0.2) },
        ..WorldConfig::default()
    };
    let mut world = study_world(law, config)?;
    let sides = [
        (Point3::new(-w, 0.0, 0.0), Vector3::x()),
        (Point3::new(w, 0.0, 0.0), -Vector3::x()),
        (Point3::new(0.0, -w, 0.0), Vector3::y()),
        (Point3::new(0.0, w, 0.0), -Vector3::y()),
    ];
    for (k, (point, normal)) in sides.into_iter().enumerate() {
        world.add_wall(format!("side{k}"), Box::new(plane(point, normal)?), 2, Vector3::zeros())?;
    }
    let inner = w - 0.001;
    let region = InsertionRegion::Box {
        min: Vector3::new(-inner, -inner, 0.005),
        max: Vector3::new(inner, inner, 0.1),
    };
    let (straws, films) = STUDY_TILE;
    insert_study_bodies(&mut world, straws, films, region, seed)?;
    Ok(world)
}

/// The study's full-scale system as a dense bed: the bodies of a settled
/// [`study_scale_tile`] repeated on a grid of [`STUDY_TILES`] square tiles (13 per row) side
/// by side on the floor, at rest, without the tile's side walls, so that every straw has the
/// neighbours and contacts of a settled bed (across the tiles' seams too). Its neighbour list
/// and contact history are what a pile at full scale holds, which the dispersed
/// [`study_scale_world`] lacks.
///
/// # Errors
/// A tile body that is not a study template, or as [`study_scale_world`].
pub fn study_scale_tiled_world<L: ContactLaw>(
    law: L,
    tile: &World<impl ContactLaw>,
) -> Result<World<L>, EngineError> {
    const PER_ROW: usize = 13;
    let pitch = 2.0 * STUDY_TILE_HALF_WIDTH;
    let rows = STUDY_TILES.div_ceil(PER_ROW);
    let half_x = 0.5 * pitch * PER_ROW as f64;
    let half_y = 0.5 * pitch * rows as f64;
    let config = WorldConfig {
        skin: 0.0002,
        domain: Domain {
            min: Vector3::new(-half_x - 0.01, -half_y - 0.01, -0.01),
            max: Vector3::new(half_x + 0.01, half_y + 0.01, 0.2),
        },
        ..WorldConfig::default()
    };
    let mut world = study_world(law, config)?;
    for k in 0..STUDY_TILES {
        let centre = Vector3::new(
            -half_x + pitch * ((k % PER_ROW) as f64 + 0.5),
            -half_y + pitch * ((k / PER_ROW) as f64 + 0.5),
            0.0,
        );
        for body in tile.bodies() {
            world.add_body(
                body.template(),
                body.scale(),
                body.position() + centre,
                body.orientation(),
                Vector3::zeros(),
                Vector3::zeros(),
            )?;
        }
    }
    Ok(world)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_contact::LawVisitor;

    /// Builds one (unsettled) tile, then the tiled world from it with a second law.
    struct Tile;

    impl LawVisitor for Tile {
        type Output = Result<(), EngineError>;
        fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<(), EngineError> {
            let tile = study_scale_tile(law, 7)?;
            let (straws, films) = STUDY_TILE;
            assert_eq!(tile.body_count() as u64, straws + films);
            LawSpec::new("hscm").dispatch(Tiled { tile: &tile }).expect("hscm is registered")
        }
    }

    struct Tiled<'a, T: ContactLaw> {
        tile: &'a World<T>,
    }

    impl<T: ContactLaw> LawVisitor for Tiled<'_, T> {
        type Output = Result<(), EngineError>;
        fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<(), EngineError> {
            let tile = self.tile;
            let world = study_scale_tiled_world(law, tile)?;
            assert_eq!(world.body_count(), STUDY_TILES * tile.body_count());
            // The study's system: at least 8000 straws and exactly 152 films.
            let films = world.bodies().filter(|b| b.template() == 1).count();
            assert_eq!(films, 152);
            assert!(world.body_count() - films >= 8000);
            // Body n is tile body n mod 54 shifted to the centre of a cell of the 13 × 12 grid
            // (centres half-odd pitches from the grid's lower edge), at the same height and
            // scale.
            let pitch = 2.0 * STUDY_TILE_HALF_WIDTH;
            for (n, body) in world.bodies().enumerate() {
                let original = tile.body(n % tile.body_count()).expect("a tile body");
                let shift = body.position() - original.position();
                for (d, cells) in [(shift.x, 13.0), (shift.y, 12.0)] {
                    let from_edge = (d + 0.5 * pitch * cells) / pitch - 0.5;
                    assert!(
                        (from_edge - from_edge.round()).abs() < 1e-9,
                        "shift {d} is off the grid"
                    );
                    assert!((0.0..cells).contains(&from_edge.round()), "shift {d} is off the grid");
                }
                assert_eq!(shift.z, 0.0);
                assert_eq!(body.scale(), original.scale());
            }
            Ok(())
        }
    }

    /// The numbers after `key` on the first line of `deck` that contains it.
    fn after(deck: &str, key: &str) -> Vec<f64> {
        let line = deck.lines().find(|l| l.contains(key)).unwrap_or_else(|| panic!("no {key}"));
        let rest = &line[line.find(key).expect("found") + key.len()..];
        rest.split_whitespace().map_while(|w| w.parse().ok()).collect()
    }

    #[test]
    fn the_decks_are_built_with_the_numbers_of_the_liggghts_input_files() {
        let spheres = include_str!("../../../benches/liggghts/in.pour");
        let clumps = include_str!("../../../benches/liggghts/in.pour-clumps");
        for deck in [spheres, clumps] {
            let reg = after(deck, "region          reg block");
            assert_eq!(reg, [-0.05, 0.05, -0.05, 0.05, 0.0, 0.40]);
            let [x0, y0, z0] = POUR.box_min;
            let [x1, y1, z1] = POUR.box_max;
            assert_eq!(reg, [x0, x1, y0, y1, z0, z1]);
            let [a, b, c] = POUR.insert_min;
            let [d, e, f] = POUR.insert_max;
            assert_eq!(after(deck, "region ins block"), [a, d, b, e, c, f]);
            assert_eq!(after(deck, "neighbor"), [POUR.skin]);
            assert_eq!(after(deck, "timestep"), [POUR.time_step]);
            assert_eq!(after(deck, "all gravity"), [POUR.gravity]);
            assert_eq!(after(deck, "gravity 9.81 vector"), [0.0, 0.0, -1.0]);
            assert_eq!(after(deck, "youngsModulus peratomtype"), [POUR.youngs_modulus]);
            assert_eq!(after(deck, "poissonsRatio peratomtype"), [POUR.poisson_ratio]);
            assert_eq!(
                after(deck, "coefficientRestitution peratomtypepair"),
                [1.0, POUR.restitution]
            );
            assert_eq!(after(deck, "coefficientFriction peratomtypepair"), [1.0, POUR.friction]);
            assert_eq!(
                after(deck, "coefficientRollingFriction peratomtypepair"),
                [1.0, POUR.rolling_friction]
            );
            assert_eq!(after(deck, "density constant"), [POUR.density]);
            assert_eq!(after(deck, "maxattempt"), [f64::from(POUR.max_attempts)]);
            assert!(deck.contains("rolling_friction epsd2"), "the decks' rolling model");
            for wall in
                ["xplane -0.05", "xplane  0.05", "yplane -0.05", "yplane  0.05", "zplane  0.00"]
            {
                assert!(deck.contains(wall), "{wall}");
            }
        }
        assert_eq!(after(spheres, "radius constant"), [POUR.radius]);
        // The clump template: the file's millimetres, scaled by the deck's `scale 0.001`.
        assert_eq!(after(clumps, "scale"), [0.001]);
        let file = include_str!("../../../benches/liggghts/straw7.multisphere");
        let straw = straw7().unwrap();
        let rows: Vec<Vec<f64>> = file
            .lines()
            .map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), straw.spheres.len());
        for (row, sphere) in rows.iter().zip(&straw.spheres) {
            // The file prints six decimals of millimetres.
            let centre = Vector3::new(row[0], row[1], row[2]) * 1e-3;
            assert!((centre - sphere.centre).norm() < 1e-9, "{row:?}");
            assert!((row[3] * 1e-3 - sphere.radius).abs() < 1e-15, "{row:?}");
        }
    }

    #[test]
    fn the_dense_study_system_repeats_one_tile_on_a_grid() {
        LawSpec::new("hscm").dispatch(Tile).unwrap().unwrap();
    }
}
