//! Tests of the world: the storage order, spatial sorting over chunks and threads, and runs
//! against single steps, bit for bit.

use super::*;
use dem_contact::{
    Composite, CoulombSpring, Epsd, HertzMindlin, Material, NoCohesion, PairCoefficients,
};
use nalgebra::{Point3, UnitQuaternion};

use crate::EngineError;
use dem_geometry::primitives::Plane;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

type Law = Composite<HertzMindlin, CoulombSpring, NoCohesion, Epsd>;

/// 640 spheres of two sizes on a jittered lattice in a 40 mm box, moving at random: contacts
/// (sphere–sphere and sphere–wall, with tangential and rolling springs) within a few steps,
/// chunks of 256 spheres (three without doublets). With `doublets`, every second body is a
/// clump of two small spheres instead of one small sphere, so that bodies have different
/// sphere counts and a spatial sort moves the chunks' sphere boundaries.
fn packed_world_of(sort_interval: u64, doublets: bool) -> World<Law> {
    let law = Composite::new(HertzMindlin, CoulombSpring, NoCohesion, Epsd::default());
    let material = Material {
        density: 1000.0,
        youngs_modulus: 5e6,
        poisson_ratio: 0.45,
        yield_strength: None,
    };
    let pair = PairCoefficients {
        restitution: 0.3,
        friction: 0.5,
        rolling_friction: 0.2,
        cohesion_energy_density: 0.0,
    };
    let second = if doublets {
        let sphere =
            |x: f64| dem_geometry::Sphere { centre: Vector3::new(x, 0.0, 0.0), radius: 0.0012 };
        let clump = dem_geometry::Clump::new(vec![sphere(-0.0012), sphere(0.0012)], 1000.0);
        ParticleTemplate::from_clump("doublet", &clump.unwrap(), 0).unwrap()
    } else {
        ParticleTemplate::sphere("small", 0.0015, 1000.0, 0).unwrap()
    };
    let templates = vec![ParticleTemplate::sphere("large", 0.0025, 1000.0, 0).unwrap(), second];
    let config = WorldConfig {
        skin: 0.0005,
        domain: Domain { min: Vector3::repeat(-0.1), max: Vector3::repeat(0.1) },
        sort_interval,
        chunk_spheres: 256,
        ..WorldConfig::default()
    };
    let mut world = World::new(
        law,
        vec![("grain".into(), material)],
        &[((0, 0), pair)],
        templates,
        &[0],
        config,
    )
    .unwrap();
    for (point, normal) in [
        (Point3::new(0.0, 0.0, 0.0), Vector3::z()),
        (Point3::new(-0.02, 0.0, 0.0), Vector3::x()),
        (Point3::new(0.02, 0.0, 0.0), -Vector3::x()),
        (Point3::new(0.0, -0.02, 0.0), Vector3::y()),
        (Point3::new(0.0, 0.02, 0.0), -Vector3::y()),
    ] {
        let plane = Plane::new(point, normal).unwrap();
        world.add_wall("wall", Box::new(plane), 0, Vector3::zeros()).unwrap();
    }
    let mut rng = Pcg64::seed_from_u64(3);
    // Inserted in random order, as a factory does.
    let mut cells: Vec<usize> = (0..640).collect();
    for k in (1..cells.len()).rev() {
        cells.swap(k, rng.random_range(0..=k));
    }
    for (k, cell) in cells.into_iter().enumerate() {
        let (x, y, z) = (cell % 8, (cell / 8) % 8, cell / 64);
        let jitter = Vector3::from_fn(|_, _| rng.random_range(-2e-4..2e-4));
        let position = Vector3::new(
            -0.0182 + 0.0052 * x as f64,
            -0.0182 + 0.0052 * y as f64,
            0.0026 + 0.0052 * z as f64,
        ) + jitter;
        let velocity = Vector3::from_fn(|_, _| rng.random_range(-0.1..0.1));
        let spin = Vector3::from_fn(|_, _| rng.random_range(-20.0..20.0));
        world.add_body(k % 2, 1.0, position, UnitQuaternion::identity(), velocity, spin).unwrap();
    }
    world
}

fn packed_world(sort_interval: u64) -> World<Law> {
    packed_world_of(sort_interval, false)
}

/// Every body's (position, velocity, angular momentum), by id.
fn states(world: &World<Law>) -> Vec<(u64, [Vector3<f64>; 3])> {
    let mut out: Vec<_> = world
        .bodies()
        .map(|b| (b.id(), [b.position(), b.velocity(), b.angular_momentum()]))
        .collect();
    out.sort_by_key(|s| s.0);
    out
}

/// Largest difference of position (m), velocity (m/s) and angular momentum (relative to the
/// largest one) between two worlds with the same bodies.
fn largest_difference(a: &World<Law>, b: &World<Law>) -> [f64; 3] {
    let (a, b) = (states(a), states(b));
    assert_eq!(a.len(), b.len());
    let l_max = a.iter().map(|s| s.1[2].norm()).fold(0.0, f64::max);
    let mut worst = [0.0f64; 3];
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.0, y.0);
        for (k, w) in worst.iter_mut().enumerate() {
            let scale = if k == 2 { l_max } else { 1.0 };
            *w = w.max((x.1[k] - y.1[k]).norm() / scale);
        }
    }
    worst
}

#[test]
fn reversing_the_storage_order_changes_only_round_off() {
    let mut straight = packed_world(0);
    let mut reversed = packed_world(0);
    straight.run(2000).unwrap();
    reversed.run(2000).unwrap();
    assert!(straight.contacts() > 200, "the pack must be in contact: {}", straight.contacts());
    // Pairs pulled apart by the dashpot at the end of an impact touch with a zero (fresh)
    // history; after a re-ordering only the pairs with a history are marked.
    let fresh = <Law as ContactLaw>::History::default();
    let with_history = straight.histories.iter().filter(|h| **h != fresh).count();
    // Every pair turns round: every history goes through `swap_history`.
    let order: Vec<u32> = (0..reversed.body_count() as u32).rev().collect();
    reversed.rearrange(&order);
    assert_eq!(reversed.body(0).unwrap().id(), straight.body(639).unwrap().id());
    assert_eq!(reversed.active.iter().filter(|a| **a).count(), with_history);
    straight.run(50).unwrap();
    reversed.run(50).unwrap();
    assert_eq!(straight.contacts(), reversed.contacts());
    let [dx, dv, dl] = largest_difference(&straight, &reversed);
    // Summation order and the pair's i/j roles differ: round-off (1e-16 relative) grows
    // through 50 steps of stiff contacts, still orders of magnitude below any physics.
    assert!(dx < 1e-14 && dv < 1e-11 && dl < 1e-9, "Δx {dx:e} m, Δv {dv:e} m/s, ΔL {dl:e}");
}

#[test]
fn spatial_sorting_changes_only_round_off_and_orders_the_bodies() {
    let mut plain = packed_world(0);
    let mut sorted = packed_world(1);
    // A short horizon: over thousands of steps of a dense pack round-off differences grow
    // exponentially (granular dynamics is chaotic) and any two summation orders part.
    plain.run(400).unwrap();
    sorted.run(400).unwrap();
    assert!(sorted.rebuilds() >= 3, "{} rebuilds", sorted.rebuilds());
    let [dx, dv, dl] = largest_difference(&plain, &sorted);
    assert!(dx < 1e-12 && dv < 1e-9 && dl < 1e-7, "Δx {dx:e} m, Δv {dv:e} m/s, ΔL {dl:e}");
    // Neighbours in space are neighbours in memory: the mean index distance of a listed
    // pair's spheres is far below that of the lattice order.
    let spread = |w: &World<Law>| {
        w.keys.iter().map(|&k| (k & 0xffff_ffff) - (k >> 32)).sum::<u64>() as f64
            / w.keys.len() as f64
    };
    assert!(spread(&sorted) < 0.5 * spread(&plain), "{} vs {}", spread(&sorted), spread(&plain));
}

#[test]
fn spatial_sorting_of_bodies_with_different_sphere_counts_keeps_every_wall_contact() {
    // Sorting bodies of one and two spheres moves the first sphere of every body chunk, so
    // the force pass after a sort must take the chunks' sphere ranges from the new order:
    // with the old ranges a sphere near a chunk border looks for its wall contacts in the
    // wrong chunk, restarts their tangential and rolling springs, and the runs part by far
    // more than round-off.
    let mut plain = packed_world_of(0, true);
    let mut sorted = packed_world_of(1, true);
    plain.run(400).unwrap();
    sorted.run(400).unwrap();
    assert!(sorted.rebuilds() >= 3, "{} rebuilds", sorted.rebuilds());
    let on_walls = |w: &World<Law>| w.wall_entries.iter().map(Vec::len).sum::<usize>();
    assert!(on_walls(&sorted) > 15, "{} wall contacts", on_walls(&sorted));
    assert_eq!(on_walls(&plain), on_walls(&sorted));
    let [dx, dv, dl] = largest_difference(&plain, &sorted);
    // The tolerance of the single-sphere sort test above: round-off only.
    assert!(dx < 1e-12 && dv < 1e-9 && dl < 1e-7, "Δx {dx:e} m, Δv {dv:e} m/s, ΔL {dl:e}");
}

#[test]
fn sorted_runs_over_several_chunks_are_bit_identical_on_one_and_two_threads() {
    let run = |threads: usize| {
        crate::with_threads(threads, || {
            let mut world = packed_world(2);
            world.run(600).unwrap();
            assert!(world.rebuilds() > 4);
            state_bits(&world)
        })
        .unwrap()
    };
    assert_eq!(run(1), run(2));
}

/// Every body's id and the bits of its state.
fn state_bits(world: &World<Law>) -> Vec<u64> {
    states(world)
        .into_iter()
        .flat_map(|(id, s)| {
            std::iter::once(id)
                .chain(s.iter().flat_map(|v| v.iter().map(|x| x.to_bits())).collect::<Vec<_>>())
        })
        .collect()
}

#[test]
fn a_run_gives_the_bits_of_as_many_single_steps_with_removals_and_energy_checks() {
    // `run` joins the end of one step and the start of the next in one pass, except where a
    // step ends with a removal or an energy check: both kinds of step occur here (small
    // spheres and doublets reaching the floor sink below 2.4 mm; a check every 7 steps).
    let make = || {
        let mut world = packed_world_of(2, true);
        world.config.sink_below = Some(0.0024);
        world.config.energy_check_interval = 7;
        // The jittered lattice starts with overlaps whose release is a jump by the check's
        // measure; only the checks' place in the step matters here.
        world.config.energy_jump_fraction = 100.0;
        world
    };
    let (mut batched, mut single) = (make(), make());
    batched.run(400).unwrap();
    for _ in 0..400 {
        single.step().unwrap();
    }
    assert!(batched.removed().0 > 0, "no body sank");
    assert_eq!(batched.removed(), single.removed());
    assert_eq!(state_bits(&batched), state_bits(&single));
    assert_eq!(batched.time().to_bits(), single.time().to_bits());
}

#[test]
fn a_run_stops_at_the_energy_jump_that_as_many_single_steps_stop_at() {
    // The test above cannot see a check that `run` skips or makes on a half-finished state:
    // a check that passes changes no bit. Here the checks fail: the lattice's overlaps are
    // released as a jump, and a tight allowance makes that a blow-up. `run` must stop at the
    // same check, with the same energies to the bit, as single steps do (a skipped check
    // would let it run on), and report the energy of the finished step (a check made before
    // the step's second half kick would report another).
    let make = || {
        let mut world = packed_world_of(2, true);
        world.config.energy_check_interval = 7;
        world.config.energy_jump_fraction = 1e-3;
        world
    };
    let (mut batched, mut single) = (make(), make());
    let batched_error = batched.run(400).expect_err("the tight allowance must be exceeded");
    let single_error =
        (0..400).find_map(|_| single.step().err()).expect("the tight allowance must be exceeded");
    let stopped = |e: &EngineError| match e {
        EngineError::BlowUp {
            step, kind: BlowUp::EnergyJump { before, after, allowed }, ..
        } => (*step, before.to_bits(), after.to_bits(), allowed.to_bits()),
        other => panic!("not an energy jump: {other}"),
    };
    let (step, _, after, _) = stopped(&single_error);
    assert!(step.is_multiple_of(7), "stopped at step {step}, not at a check");
    assert_eq!(stopped(&batched_error), stopped(&single_error));
    assert_eq!(state_bits(&batched), state_bits(&single));
    // `step` is `run(1)`, so the two above share the check's place in the step. Against a
    // run without checks (a check changes no bit): the energy reported is that of the
    // finished step, and the world is left at its end.
    let mut unchecked = make();
    unchecked.config.energy_check_interval = 0;
    unchecked.run(step).unwrap();
    assert_eq!(after, unchecked.mechanical_energy().to_bits());
    assert_eq!(state_bits(&batched), state_bits(&unchecked));
}
