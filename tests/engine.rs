//! Verification of the engine (issue 5) against analytic solutions and conservation laws.
//!
//! Most tests use the engine's independent linear reference law
//! ([`dem_integrator::reference_law`]), whose closed-form impact and rest solutions make the
//! checks exact, and a half-space wall written here, so that they test the engine alone.

use dem_contact::{
    BodyPair, ContactForce, ContactLaw, Kinematics, LawSpec, Material, PairCoefficients,
    ParamError, RollingSpec,
};
use dem_geometry::{Aabb, Wall, WallContact};
use dem_integrator::reference_law::{LinearPair, LinearSpringLaw};
use dem_integrator::{
    BlowUp, Domain, EngineError, ParticleTemplate, TemplateSphere, World, WorldConfig,
};
use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

const G: f64 = 9.81;

/// The half-space `n · x ≥ d` (points with `n·x < d` are inside the wall).
#[derive(Debug)]
struct HalfSpace {
    normal: Unit<Vector3<f64>>,
    offset: f64,
}

impl HalfSpace {
    fn new(normal: Vector3<f64>, point_on: Vector3<f64>) -> Self {
        let normal = Unit::new_normalize(normal);
        Self { offset: normal.dot(&point_on), normal }
    }
}

impl Wall for HalfSpace {
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>) {
        let distance = self.normal.dot(&centre.coords) - self.offset;
        if distance <= reach {
            out.push(WallContact {
                point: centre - self.normal.into_inner() * distance,
                normal: self.normal,
                distance,
                feature: 0,
            });
        }
    }

    fn aabb(&self) -> Aabb {
        Aabb { min: Point3::new(-1e3, -1e3, -1e3), max: Point3::new(1e3, 1e3, 1e3) }
    }
}

fn grain() -> Material {
    Material { density: 1000.0, youngs_modulus: 1e7, poisson_ratio: 0.3, yield_strength: None }
}

fn coefficients(restitution: f64, friction: f64, rolling: f64) -> PairCoefficients {
    PairCoefficients {
        restitution,
        friction,
        rolling_friction: rolling,
        cohesion_energy_density: 0.0,
    }
}

const RADIUS: f64 = 0.0025;

fn sphere_template() -> ParticleTemplate {
    ParticleTemplate::sphere("sphere", RADIUS, 1000.0, 0).unwrap()
}

/// A rigid template from spheres placed symmetrically about the origin along the coordinate
/// axes (so the axes are principal), with the sum-of-spheres mass properties.
fn symmetric_clump(name: &str, centres: &[Vector3<f64>], radius: f64) -> ParticleTemplate {
    let ms = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    let com: Vector3<f64> = centres.iter().sum::<Vector3<f64>>() / centres.len() as f64;
    assert!(com.norm() < 1e-15, "clump must be centred");
    let mut moments = Vector3::zeros();
    for c in centres {
        moments +=
            Vector3::new(c.y * c.y + c.z * c.z, c.x * c.x + c.z * c.z, c.x * c.x + c.y * c.y) * ms;
        moments += Vector3::repeat(0.4 * ms * radius * radius);
    }
    ParticleTemplate {
        name: name.into(),
        spheres: centres
            .iter()
            .map(|&offset| TemplateSphere { offset, radius, material: 0 })
            .collect(),
        mass: ms * centres.len() as f64,
        principal_moments: moments,
        min_scale: 1.0,
        max_scale: 1.0,
    }
}

/// Seven spheres of radius 2.5 mm on a 5 mm line: the LIGGGHTS straw7 template.
fn straw7() -> ParticleTemplate {
    let centres: Vec<Vector3<f64>> =
        (0..7).map(|k| Vector3::new((k as f64 - 3.0) * 0.0025 / 3.0, 0.0, 0.0)).collect();
    symmetric_clump("straw7", &centres, RADIUS)
}

/// Four spheres in a 6 mm square: a body that cannot roll.
fn sled() -> ParticleTemplate {
    let s = 0.003;
    let centres = [
        Vector3::new(s, s, 0.0),
        Vector3::new(-s, s, 0.0),
        Vector3::new(s, -s, 0.0),
        Vector3::new(-s, -s, 0.0),
    ];
    symmetric_clump("sled", &centres, RADIUS)
}

struct Setup {
    law: LinearSpringLaw,
    templates: Vec<ParticleTemplate>,
    dt: f64,
    gravity: Vector3<f64>,
    pair: PairCoefficients,
    wall_pair: PairCoefficients,
    domain: Domain,
}

impl Setup {
    fn new(templates: Vec<ParticleTemplate>, dt: f64) -> Self {
        Self {
            law: LinearSpringLaw { normal_stiffness: 1e4, tangential_ratio: 2.0 / 7.0 },
            templates,
            dt,
            gravity: Vector3::new(0.0, 0.0, -G),
            pair: coefficients(0.5, 0.5, 0.0),
            wall_pair: coefficients(0.5, 0.5, 0.0),
            domain: Domain { min: Vector3::repeat(-1.0), max: Vector3::repeat(1.0) },
        }
    }

    fn build(&self, floor: bool) -> World<LinearSpringLaw> {
        let config = WorldConfig {
            gravity: self.gravity,
            time_step: Some(self.dt),
            safety_factor: 1.0,
            skin: 0.0005,
            domain: self.domain,
            // Small chunks, so that these worlds of a few hundred spheres span several (the
            // determinism and restart tests then cross chunk borders).
            chunk_spheres: 64,
            ..WorldConfig::default()
        };
        let mut world = World::new(
            self.law,
            vec![("grain".into(), grain()), ("steel".into(), grain())],
            &[((0, 0), self.pair), ((0, 1), self.wall_pair)],
            self.templates.clone(),
            &[1],
            config,
        )
        .unwrap();
        if floor {
            world
                .add_wall(
                    "floor",
                    Box::new(HalfSpace::new(Vector3::z(), Vector3::zeros())),
                    1,
                    Vector3::zeros(),
                )
                .unwrap();
        }
        world
    }
}

fn sphere_mass() -> f64 {
    1000.0 * 4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3)
}

#[test]
fn free_fall_matches_the_parabola() {
    let setup = Setup::new(vec![sphere_template()], 1e-5);
    let mut world = setup.build(false);
    world
        .add_body(
            0,
            1.0,
            Vector3::new(0.0, 0.0, 0.5),
            UnitQuaternion::identity(),
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::zeros(),
        )
        .unwrap();
    world.run(20_000).unwrap();
    let t = world.time();
    let b = world.body(0).unwrap();
    // Velocity Verlet integrates constant acceleration exactly; only round-off remains
    // (20 000 steps × ~1e-16 relative ≈ 1e-12).
    assert!((b.position().z - (0.5 - 0.5 * G * t * t)).abs() < 1e-11, "z {}", b.position().z);
    assert!((b.position().x - 0.1 * t).abs() < 1e-12);
    assert!((b.velocity().z + G * t).abs() < 1e-11);
}

/// The closed-form rebound of a linear spring–dashpot whose force is clamped at zero: the contact
/// ends when `kₙ δ + c δ̇ = 0`, at `ω_d t* = π − atan(2 a ω_d / (ω₀² − 2a²))`, `a = ζ ω₀`.
fn analytic_rebound(mass: f64, kn: f64, e: f64, v0: f64) -> (f64, f64) {
    let ln_e = e.ln();
    let zeta = -ln_e / (std::f64::consts::PI.powi(2) + ln_e * ln_e).sqrt();
    let w0 = (kn / mass).sqrt();
    let a = zeta * w0;
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let t_end = (std::f64::consts::PI - (2.0 * a * wd / (w0 * w0 - 2.0 * a * a)).atan()) / wd;
    let rate = v0 / wd * (-a * t_end).exp() * (wd * (wd * t_end).cos() - a * (wd * t_end).sin());
    (-rate / v0, t_end)
}

#[test]
fn bounce_rebounds_with_the_analytic_restitution_and_duration() {
    for &e in &[0.3, 0.5, 0.9] {
        let mass = sphere_mass();
        let kn = 1e4;
        let (expected_e, expected_t) = analytic_rebound(mass, kn, e, 1.0);
        let dt = expected_t / 1000.0;
        let mut setup = Setup::new(vec![sphere_template()], dt);
        setup.gravity = Vector3::zeros();
        setup.wall_pair = coefficients(e, 0.5, 0.0);
        let mut world = setup.build(true);
        let z0 = RADIUS + 1e-6;
        world
            .add_body(
                0,
                1.0,
                Vector3::new(0.0, 0.0, z0),
                UnitQuaternion::identity(),
                Vector3::new(0.0, 0.0, -1.0),
                Vector3::zeros(),
            )
            .unwrap();
        let (mut start, mut end) = (None, None);
        for _ in 0..5000 {
            world.step().unwrap();
            let touching = world.body(0).unwrap().force().norm() > 0.0;
            if touching && start.is_none() {
                start = Some(world.time());
            }
            if !touching && start.is_some() && end.is_none() {
                end = Some(world.time());
            }
        }
        let v = world.body(0).unwrap().velocity();
        // Tolerances: the dashpot sees half-step velocities and the contact starts and ends on a
        // step, so e carries an O(dt/t_c) = 1e-3 error and the duration ±2 steps.
        assert!((v.z / expected_e - 1.0).abs() < 3e-3, "e {e}: rebound {} vs {expected_e}", v.z);
        let duration = end.unwrap() - start.unwrap();
        assert!(
            (duration - expected_t).abs() < 2.5 * dt,
            "e {e}: duration {duration} vs {expected_t}"
        );
        assert!(v.x == 0.0 && v.y == 0.0);
    }
}

#[test]
fn bounce_under_gravity_reaches_e_squared_height() {
    let e = 0.7;
    let setup = {
        let mut s = Setup::new(vec![sphere_template()], 2e-6);
        s.wall_pair = coefficients(e, 0.5, 0.0);
        s
    };
    let mut world = setup.build(true);
    let drop = 0.05;
    world
        .add_body(
            0,
            1.0,
            Vector3::new(0.0, 0.0, RADIUS + drop),
            UnitQuaternion::identity(),
            Vector3::zeros(),
            Vector3::zeros(),
        )
        .unwrap();
    let mut apex: f64 = 0.0;
    let mut bounced = false;
    for _ in 0..200_000 {
        world.step().unwrap();
        let b = world.body(0).unwrap();
        if b.velocity().z > 0.0 {
            bounced = true;
        }
        if bounced {
            apex = apex.max(b.position().z - RADIUS);
        }
        if bounced && b.velocity().z < 0.0 && b.position().z > RADIUS + 0.001 {
            break;
        }
    }
    // The clamped dashpot lets go before the overlap closes, so the effective restitution is the
    // closed-form one of `analytic_rebound`, slightly above the nominal e. Impact speed
    // √(2 g h) = 0.99 m/s against g t_c ≈ 0.007 m/s gained during the contact: e² h holds to ~1 %.
    let (effective, _) = analytic_rebound(sphere_mass(), 1e4, e, 1.0);
    let expected = effective * effective * drop;
    assert!((apex / expected - 1.0).abs() < 0.015, "apex {apex} vs {expected}");
}

#[test]
fn a_sphere_at_rest_on_a_plane_sits_at_m_g_over_k_and_does_not_drift() {
    let setup = Setup::new(vec![sphere_template()], 5e-6);
    let mut world = setup.build(true);
    let start = Vector3::new(0.01, -0.02, RADIUS + 1e-4);
    world
        .add_body(0, 1.0, start, UnitQuaternion::identity(), Vector3::zeros(), Vector3::zeros())
        .unwrap();
    world.run(100_000).unwrap();
    let b = world.body(0).unwrap();
    let overlap = RADIUS - b.position().z;
    let expected = sphere_mass() * G / 1e4;
    // After 0.5 s (≈ 300 damped periods at ζ = 0.22) the oscillation has decayed below round-off.
    assert!((overlap / expected - 1.0).abs() < 1e-9, "overlap {overlap} vs {expected}");
    assert_eq!(b.position().x, start.x);
    assert_eq!(b.position().y, start.y);
    assert!(b.velocity().norm() < 1e-12);
}

#[test]
fn a_clump_settled_on_a_plane_does_not_creep() {
    // A flat four-sphere sled (a straw lying on its side would roll on for ever without rolling
    // resistance), dropped tilted, sliding and spinning.
    let setup = Setup::new(vec![sled()], 5e-6);
    let mut world = setup.build(true);
    let tilt = UnitQuaternion::from_euler_angles(0.0, 0.08, 0.3);
    world
        .add_body(
            0,
            1.0,
            Vector3::new(0.0, 0.0, 0.004),
            tilt,
            Vector3::new(0.02, 0.01, 0.0),
            Vector3::new(0.0, 0.5, 0.0),
        )
        .unwrap();
    world.run(50_000).unwrap();
    let before = world.body(0).unwrap();
    let (p0, q0) = (before.position(), before.orientation());
    world.run(100_000).unwrap();
    let after = world.body(0).unwrap();
    // Settled on its side on the plane, the clump must not move over the next 1e5 steps (0.5 s):
    // a creeping integrator or a leaking tangential spring would show here. 1e-9 m is 4e-7 of the
    // sphere radius; the residual is round-off of the elastic balance.
    let drift = (after.position() - p0).norm();
    assert!(drift < 1e-9, "drift {drift} m");
    assert!(after.orientation().angle_to(&q0) < 1e-7);
    assert!(after.velocity().norm() < 1e-8, "v {}", after.velocity().norm());
    assert!((after.position().z - RADIUS).abs() < 1e-5, "resting flat at z {}", after.position().z);
}

#[test]
fn a_torque_free_tumbling_clump_conserves_angular_momentum_and_energy() {
    let (a, b, c) = (0.004, 0.007, 0.011);
    let centres = [
        Vector3::new(a, 0.0, 0.0),
        Vector3::new(-a, 0.0, 0.0),
        Vector3::new(0.0, b, 0.0),
        Vector3::new(0.0, -b, 0.0),
        Vector3::new(0.0, 0.0, c),
        Vector3::new(0.0, 0.0, -c),
    ];
    let mut setup = Setup::new(vec![symmetric_clump("jack", &centres, 0.002)], 1e-5);
    setup.gravity = Vector3::zeros();
    let mut world = setup.build(false);
    let q = UnitQuaternion::from_euler_angles(0.4, 0.2, -0.7);
    // Spin mostly about the intermediate axis: the unstable, tumbling case.
    let omega = q.transform_vector(&Vector3::new(0.5, 40.0, 0.3));
    world.add_body(0, 1.0, Vector3::zeros(), q, Vector3::zeros(), omega).unwrap();
    let l0 = world.angular_momentum();
    let e0 = world.kinetic_energy();
    let mut max_e: f64 = 0.0;
    let mut flipped = false;
    let axis0 = q.transform_vector(&Vector3::y());
    for _ in 0..100 {
        world.run(1000).unwrap();
        max_e = max_e.max((world.kinetic_energy() / e0 - 1.0).abs());
        let axis = world.body(0).unwrap().orientation().transform_vector(&Vector3::y());
        flipped |= axis.dot(&axis0) < -0.5;
    }
    let l = world.angular_momentum();
    // The splitting conserves L exactly in exact arithmetic: only round-off of the quaternion
    // products enters ω, and L itself is never touched without torque.
    assert!((l - l0).norm() / l0.norm() < 1e-13, "L drift {}", (l - l0).norm() / l0.norm());
    // Second-order symplectic: energy error O((|ω| dt)²) = O(2e-7), bounded, no drift.
    assert!(max_e < 1e-5, "energy error {max_e}");
    assert!(flipped, "the intermediate-axis spin should tumble within 1 s");
    // Rigidity: sphere-to-sphere distances unchanged.
    let s: Vec<_> = world.spheres().map(|s| s.position).collect();
    assert!(((s[0] - s[1]).norm() - 2.0 * a).abs() < 1e-15);
    assert!(((s[4] - s[2]).norm() - (b * b + c * c).sqrt()).abs() < 1e-15);
}

#[test]
fn clump_clump_collisions_conserve_momentum() {
    let mut setup = Setup::new(vec![straw7()], 2e-6);
    setup.gravity = Vector3::zeros();
    setup.pair = coefficients(0.4, 0.6, 0.0);
    let mut world = setup.build(false);
    let q1 = UnitQuaternion::from_euler_angles(0.1, 0.3, 0.2);
    let q2 = UnitQuaternion::from_euler_angles(1.2, -0.4, 0.9);
    world
        .add_body(
            0,
            1.0,
            Vector3::new(-0.006, 0.001, 0.0005),
            q1,
            Vector3::new(0.5, 0.0, 0.05),
            Vector3::new(3.0, -20.0, 5.0),
        )
        .unwrap();
    world
        .add_body(
            0,
            1.0,
            Vector3::new(0.006, -0.001, -0.0005),
            q2,
            Vector3::new(-0.4, 0.1, 0.0),
            Vector3::new(-7.0, 2.0, 30.0),
        )
        .unwrap();
    let p0 = world.linear_momentum();
    let l0 = world.angular_momentum();
    let e0 = world.kinetic_energy();
    let mut touched = false;
    for _ in 0..20_000 {
        world.step().unwrap();
        touched |= world.body(0).unwrap().force().norm() > 0.0;
    }
    assert!(touched, "the clumps must collide");
    let p = world.linear_momentum();
    let l = world.angular_momentum();
    // Newton's third law per contact and a fixed summation order: round-off only.
    assert!((p - p0).norm() < 1e-14 * (1.0 + p0.norm()), "Δp {}", (p - p0).norm());
    // Torques: the reference law's lever arms match the engine's contact point, so angular
    // momentum about the origin is conserved to round-off as well.
    assert!(
        (l - l0).norm() < 1e-12 * l0.norm().max(1e-9),
        "ΔL {} of {}",
        (l - l0).norm(),
        l0.norm()
    );
    assert!(world.kinetic_energy() < e0, "a dissipative collision must lose energy");
}

/// A box of spheres and straws falling onto a floor between four side walls.
fn pour_world(setup: &Setup, seed: u64) -> World<LinearSpringLaw> {
    let mut world = setup.build(true);
    let side = 0.02;
    for (n, p) in [
        (Vector3::x(), Vector3::new(-side, 0.0, 0.0)),
        (-Vector3::x(), Vector3::new(side, 0.0, 0.0)),
        (Vector3::y(), Vector3::new(0.0, -side, 0.0)),
        (-Vector3::y(), Vector3::new(0.0, side, 0.0)),
    ] {
        world.add_wall("side", Box::new(HalfSpace::new(n, p)), 1, Vector3::zeros()).unwrap();
    }
    let mut rng = Pcg64::seed_from_u64(seed);
    // A jittered lattice: 8 mm spacing leaves room for a straw's 7.5 mm length in any orientation.
    let mut k = 0;
    for z in 0..12 {
        for y in 0..4 {
            for x in 0..4 {
                let jitter =
                    Vector3::new(rng.random_range(-3e-4..3e-4), rng.random_range(-3e-4..3e-4), 0.0);
                let p = Vector3::new(
                    -0.012 + 0.008 * x as f64,
                    -0.012 + 0.008 * y as f64,
                    0.005 + 0.008 * z as f64,
                ) + jitter;
                let template = usize::from(k % 3 == 0);
                let q = UnitQuaternion::from_euler_angles(
                    rng.random_range(0.0..std::f64::consts::TAU),
                    rng.random_range(0.0..std::f64::consts::TAU),
                    rng.random_range(0.0..std::f64::consts::TAU),
                );
                let v = Vector3::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1), 0.0);
                world.add_body(template, 1.0, p, q, v, Vector3::zeros()).unwrap();
                k += 1;
            }
        }
    }
    world
}

fn state_bits(world: &World<LinearSpringLaw>) -> Vec<u64> {
    world
        .bodies()
        .flat_map(|b| {
            let q = b.orientation();
            b.position()
                .iter()
                .chain(b.velocity().iter())
                .chain(b.angular_momentum().iter())
                .copied()
                .chain(q.coords.iter().copied())
                .collect::<Vec<_>>()
        })
        .map(f64::to_bits)
        .collect()
}

fn pour_setup() -> Setup {
    let mut s = Setup::new(vec![sphere_template(), straw7()], 1e-5);
    s.pair = coefficients(0.4, 0.5, 0.05);
    s.domain =
        Domain { min: Vector3::new(-0.05, -0.05, -0.01), max: Vector3::new(0.05, 0.05, 0.2) };
    s
}

#[test]
fn runs_are_bit_identical_on_one_and_two_threads() {
    let setup = pour_setup();
    let run = |threads: usize| {
        dem_integrator::with_threads(threads, || {
            let mut world = pour_world(&setup, 11);
            world.run(20_000).unwrap();
            assert!(world.contacts() > 50, "the pour must be in contact: {}", world.contacts());
            state_bits(&world)
        })
        .unwrap()
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn a_restart_from_a_checkpoint_continues_bit_for_bit() {
    let setup = pour_setup();
    let mut straight = pour_world(&setup, 5);
    straight.run(10_000).unwrap();
    let mut bytes = Vec::new();
    straight.write_checkpoint(&mut bytes, "memory").unwrap();
    straight.run(10_000).unwrap();

    let mut resumed = pour_world(&setup, 999); // different bodies: the checkpoint replaces them
    resumed.read_checkpoint(bytes.as_slice(), "memory").unwrap();
    resumed.run(10_000).unwrap();
    assert!(straight.contacts() > 50);
    assert_eq!(state_bits(&straight), state_bits(&resumed));
    assert_eq!(straight.rebuilds(), resumed.rebuilds());
}

/// A flat four-sphere sled on a plane under gravity tilted by `theta`: it cannot roll, so it
/// sticks when tan θ < μ and slides with `a = g (sin θ − μ cos θ)` when tan θ > μ.
fn sled_on_incline(theta: f64, mu: f64) -> (f64, f64) {
    let mut setup = Setup::new(vec![sled()], 5e-6);
    setup.gravity = Vector3::new(G * theta.sin(), 0.0, -G * theta.cos());
    setup.wall_pair = coefficients(0.3, mu, 0.0);
    let mut world = setup.build(true);
    world
        .add_body(
            0,
            1.0,
            Vector3::new(0.0, 0.0, RADIUS),
            UnitQuaternion::identity(),
            Vector3::zeros(),
            Vector3::zeros(),
        )
        .unwrap();
    world.run(20_000).unwrap();
    let x0 = world.body(0).unwrap().position().x;
    let v0 = world.body(0).unwrap().velocity().x;
    world.run(20_000).unwrap();
    let b = world.body(0).unwrap();
    let elapsed = 20_000.0 * 5e-6;
    (b.position().x - x0, (b.velocity().x - v0) / elapsed)
}

#[test]
fn a_sled_sticks_below_and_slides_above_the_friction_angle() {
    let mu: f64 = 0.5;
    let critical = mu.atan();
    for &theta in &[critical - 0.05, critical - 0.01] {
        let (dx, _) = sled_on_incline(theta, mu);
        // Stuck: only the elastic settling of the tangential springs, far below a micrometre.
        assert!(dx.abs() < 1e-8, "θ {theta}: moved {dx} m");
    }
    for &theta in &[critical + 0.02, critical + 0.1] {
        let (_, a) = sled_on_incline(theta, mu);
        let expected = G * (theta.sin() - mu * theta.cos());
        // Gross sliding: the cap μ Fₙ with Fₙ = m g cos θ at rest normally; 1 % covers the
        // residual normal oscillation.
        assert!((a / expected - 1.0).abs() < 0.01, "θ {theta}: a {a} vs {expected}");
    }
}

/// The reference law, but claiming a critical step 1000 times too long.
#[derive(Debug, Clone, Copy)]
struct Overconfident(LinearSpringLaw);

impl ContactLaw for Overconfident {
    type History = <LinearSpringLaw as ContactLaw>::History;
    type Pair = LinearPair;
    fn name(&self) -> &'static str {
        "overconfident"
    }
    fn pair(
        &self,
        a: &Material,
        b: &Material,
        c: &PairCoefficients,
    ) -> Result<LinearPair, ParamError> {
        self.0.pair(a, b, c)
    }
    fn critical_time_step(&self, p: &LinearPair, bodies: &BodyPair) -> f64 {
        1000.0 * self.0.critical_time_step(p, bodies)
    }
    fn force(&self, p: &LinearPair, k: &Kinematics, h: &mut Self::History) -> ContactForce {
        self.0.force(p, k, h)
    }
}

#[test]
fn an_unstable_step_is_refused_with_the_numbers() {
    let setup = Setup::new(vec![sphere_template()], 1e-5);
    let config = WorldConfig { time_step: Some(1e-3), ..WorldConfig::default() };
    let err = World::new(
        setup.law,
        vec![("grain".into(), grain())],
        &[((0, 0), setup.pair)],
        setup.templates.clone(),
        &[],
        config,
    )
    .unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, EngineError::UnstableTimeStep { .. }), "{text}");
    assert!(text.contains("1e-3") && text.contains("grain–grain"), "{text}");
}

#[test]
fn a_missing_material_pair_is_named() {
    let setup = Setup::new(vec![sphere_template()], 1e-5);
    let err = World::new(
        setup.law,
        vec![("grain".into(), grain()), ("steel".into(), grain())],
        &[((0, 0), setup.pair)],
        setup.templates.clone(),
        &[1],
        WorldConfig::default(),
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "no pair coefficients for materials `grain` and `steel`; add a pair entry for them"
    );
}

#[test]
fn a_blow_up_is_detected_and_reported() {
    let setup = pour_setup();
    let config = WorldConfig {
        time_step: Some(2e-3),
        domain: setup.domain,
        energy_check_interval: 10,
        ..WorldConfig::default()
    };
    let mut world = World::new(
        Overconfident(LinearSpringLaw { normal_stiffness: 1e6, tangential_ratio: 2.0 / 7.0 }),
        vec![("grain".into(), grain())],
        &[((0, 0), setup.pair)],
        vec![sphere_template()],
        &[0],
        config,
    )
    .unwrap();
    world
        .add_wall(
            "floor",
            Box::new(HalfSpace::new(Vector3::z(), Vector3::zeros())),
            0,
            Vector3::zeros(),
        )
        .unwrap();
    for k in 0..10 {
        world
            .add_body(
                0,
                1.0,
                Vector3::new(0.0, 0.0, 0.003 + 0.0049 * k as f64),
                UnitQuaternion::identity(),
                Vector3::zeros(),
                Vector3::zeros(),
            )
            .unwrap();
    }
    let err = world.run(10_000).unwrap_err();
    match &err {
        EngineError::BlowUp {
            kind: BlowUp::EnergyJump { .. } | BlowUp::LeftDomain { .. } | BlowUp::NotFinite { .. },
            ..
        } => {}
        other => panic!("unexpected {other}"),
    }
}

#[test]
fn a_body_leaving_the_domain_stops_the_run() {
    let mut setup = Setup::new(vec![sphere_template()], 1e-5);
    setup.domain = Domain { min: Vector3::repeat(-0.1), max: Vector3::repeat(0.1) };
    let mut world = setup.build(false);
    world
        .add_body(
            0,
            1.0,
            Vector3::new(0.0, 0.0, 0.05),
            UnitQuaternion::identity(),
            Vector3::new(5.0, 0.0, 0.0),
            Vector3::zeros(),
        )
        .unwrap();
    let err = world.run(10_000).unwrap_err();
    assert!(
        matches!(err, EngineError::BlowUp { kind: BlowUp::LeftDomain { body: 0, .. }, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("left the domain"));
}

// ---------------------------------------------------------------------------------------------
// Scenarios

use dem_contact::LawVisitor;
use dem_integrator::scenario::{LoadedScenario, RunOptions, build, run_scenario};
use dem_verification::data_path;

/// Builds a scenario's world with its law and returns (templates, walls, time step).
struct BuildOnly<'a>(&'a LoadedScenario);

impl LawVisitor for BuildOnly<'_> {
    type Output = Result<(usize, usize, f64), EngineError>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
        let (world, _, _) = build(law, self.0)?;
        Ok((world.templates().len(), world.walls().len(), world.time_step()))
    }
}

#[test]
fn every_shipped_scenario_parses_and_builds() {
    let mut seen = 0;
    let dirs = [data_path("scenarios"), data_path("liggghts-aor")];
    for entry in dirs.iter().flat_map(|dir| std::fs::read_dir(dir).unwrap()) {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        let loaded = LoadedScenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let (templates, walls, dt) = loaded
            .scenario
            .law
            .dispatch(BuildOnly(&loaded))
            .unwrap()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(templates >= 1 && walls >= 1 && dt > 0.0, "{}", path.display());
        seen += 1;
    }
    // 8 in data/scenarios, 9 for the LIGGGHTS deck (3 mesh, 3 analytic, 3 straw).
    assert!(seen >= 17, "only {seen} scenarios");
}

fn small_scenario_text() -> String {
    std::fs::read_to_string(data_path("scenarios/funnel-spheres-small.ron")).unwrap()
}

fn parse_error(text: &str) -> (usize, usize, String) {
    match LoadedScenario::parse(text, "test.ron", std::path::Path::new(".")) {
        Err(EngineError::Scenario { line, column, message, .. }) => (line, column, message),
        other => panic!("expected a scenario error, got {other:?}"),
    }
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn scenario_errors_name_line_and_column() {
    let good = small_scenario_text();
    // An unknown field.
    let text = good.replace("seed: 7,", "seed: 7,\n    colour: \"red\",");
    let (line, _, message) = parse_error(&text);
    assert_eq!(line, line_of(&text, "colour"));
    assert!(message.contains("colour"), "{message}");
    // A wrong type.
    let text = good.replace("count: 300,", "count: \"many\",");
    let (line, column, message) = parse_error(&text);
    assert_eq!(line, line_of(&text, "count: \"many\""));
    assert!(column > 1, "{message}");
    // A missing material pair: points at the pairs list.
    let text = good.replace(
        "        (a: \"grain\", b: \"steel\", restitution: 0.5, friction: 0.5, rolling_friction: 0.3),\n",
        "",
    );
    let (line, column, message) = parse_error(&text);
    assert_eq!((line, column), (line_of(&text, "pairs:"), 5));
    assert!(message.contains("`grain`–`steel`"), "{message}");
    // An unknown template name.
    let text = good.replace("types: [(template: \"ball\")]", "types: [(template: \"bal\")]");
    let (line, _, message) = parse_error(&text);
    assert_eq!(line, line_of(&text, "\"bal\""));
    assert!(message.contains("unknown template `bal`"), "{message}");
}

fn run_small(
    out: &std::path::Path,
    threads: usize,
    stop_at: Option<f64>,
    resume: bool,
) -> Result<dem_integrator::scenario::RunResult, EngineError> {
    let loaded =
        LoadedScenario::from_file(&data_path("scenarios/funnel-spheres-small.ron")).unwrap();
    let options = RunOptions { threads, out_dir: out.to_path_buf(), resume, stop_at };
    run_scenario(&loaded, &options, &mut |_| {})
}

#[test]
fn a_funnel_pour_forms_a_pile_and_resumes_bit_for_bit_on_another_thread_count() {
    let base = std::env::temp_dir().join(format!("peanut-dem-engine-{}", std::process::id()));
    let (straight, split) = (base.join("straight"), base.join("split"));
    let full = run_small(&straight, 1, None, false).unwrap();
    // Interrupted at 0.3 s (during the pour) on two threads, then resumed.
    let stopped = run_small(&split, 2, Some(0.3), false).unwrap_err();
    assert!(stopped.to_string().contains("stopped at"), "{stopped}");
    let resumed = run_small(&split, 2, None, true).unwrap();
    let a = std::fs::read_to_string(straight.join("final.csv")).unwrap();
    let b = std::fs::read_to_string(split.join("final.csv")).unwrap();
    assert!(a == b, "final states differ");
    assert_eq!(full.steps, resumed.steps);

    assert!(full.settled, "the pile must settle within max_time");
    let pile = full.pile.unwrap();
    // Bodies are conserved: every inserted body is still in the world or was removed below the
    // sink; and most of the mass ends on the plate.
    assert_eq!(full.bodies as u64 + full.removed, full.inserted);
    assert_eq!(full.inserted, 300);
    let inserted_mass =
        full.inserted as f64 * 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.0025f64.powi(3);
    assert!(pile.mass_on_plate + full.removed_mass <= inserted_mass * (1.0 + 1e-12));
    assert!(pile.mass_on_plate > 0.8 * inserted_mass);
    // Spheres flow freely through this funnel: none is left above its outlet.
    assert_eq!(pile.mass_in_funnel, 0.0);
    // The discharge: recorded through the interruption (the resumed run reports the same bits),
    // all of the inserted mass through the outlet (none is left above it), and none of it sooner
    // than free fall from the lowest insertion height (z = 0.19 m, at rest) to the outlet
    // (z = 0.13 m): √(2 × 0.06 / 9.81) = 0.1106 s.
    let discharge = full.discharge.clone().expect("a funnel pour has a discharge");
    assert_eq!(Some(&discharge), resumed.discharge.as_ref(), "the resumed run's discharge");
    assert!((discharge.passed_mass - inserted_mass).abs() <= 1e-12 * inserted_mass);
    assert!(discharge.t05 >= (2.0f64 * 0.06 / 9.81).sqrt(), "{}", discharge.t05);
    assert!(discharge.t05 < discharge.t95 && discharge.t95 <= full.time, "{discharge:?}");
    // 300 rolling-resistant spheres make a low heap, a few layers high; LIGGGHTS gave 19°–30° for
    // 4000 of them (peer-runs.md). A sensible range for this small pile: 8°–35°, and more than
    // one and a half sphere diameters high (a heap, not a monolayer).
    assert!(pile.pile_height > 0.0075, "height {}", pile.pile_height);
    let angle = pile.geometric_angle_deg.unwrap_or(f64::NAN);
    assert!((8.0..35.0).contains(&angle), "angle {angle}");
    let _ = std::fs::remove_dir_all(&base);
}

/// Issue #31: a checkpoint is written at every multiple of its interval, on its own clock. With
/// checks every 0.05 s and checkpoints every 0.03 s, the first checkpoint is due at 0.03 s and must
/// be on disk at the first check; when it was saved inside the check, the first came at 0.15 s
/// (the least common multiple), and a run killed before that could not resume.
#[test]
fn checkpoints_keep_their_own_clock() {
    let out = dem_verification::temp_dir("engine", "checkpoint-clock");
    let mut loaded =
        LoadedScenario::from_file(&data_path("scenarios/funnel-spheres-small.ron")).unwrap();
    loaded.scenario.time.check_interval = 0.05;
    loaded.scenario.time.max_time = 0.06;
    loaded.scenario.outputs.checkpoint_interval = Some(0.03);
    let options = RunOptions { threads: 1, out_dir: out.clone(), resume: false, stop_at: None };
    let checkpoint = out.join("checkpoint.cbor");
    let mut seen_at_first_check = None;
    run_scenario(&loaded, &options, &mut |p| {
        seen_at_first_check.get_or_insert((p.time, checkpoint.is_file()));
    })
    .unwrap();
    let (time, seen) = seen_at_first_check.expect("at least one check");
    assert!((time - 0.05).abs() < 1e-3, "the first check at {time} s");
    assert!(seen, "no checkpoint on disk at the first check (t = {time} s)");
    let _ = std::fs::remove_dir_all(&out);
}

/// The numbers of a VTU `DataArray` named `name` in `text`.
fn vtu_array(text: &str, name: &str) -> Vec<f64> {
    let start = text.find(&format!("Name=\"{name}\"")).unwrap_or_else(|| panic!("no {name}"));
    let body = &text[start..];
    let body = &body[body.find('>').unwrap() + 1..];
    let body = &body[..body.find("</DataArray>").unwrap()];
    body.split_whitespace().map(|x| x.parse().unwrap()).collect()
}

/// Issue #31: ParaView plays a pour in its rig: `series.pvd` lists every snapshot and the final
/// state with increasing times and the walls beside each; the walls' VTU holds the funnel and the
/// plate as triangles; each sphere carries velocity, spin and its body's force. At rest the force
/// is the balance of contacts and gravity: near zero against the weight.
#[test]
fn a_run_writes_a_paraview_series_with_walls_spin_and_force() {
    let out = dem_verification::temp_dir("engine", "paraview");
    let mut loaded =
        LoadedScenario::from_file(&data_path("scenarios/funnel-spheres-small.ron")).unwrap();
    loaded.scenario.outputs.vtu_interval = Some(0.25);
    let options = RunOptions { threads: 2, out_dir: out.clone(), resume: false, stop_at: None };
    let result = run_scenario(&loaded, &options, &mut |_| {}).unwrap();
    assert!(result.settled);
    let pvd = std::fs::read_to_string(out.join("series.pvd")).unwrap();
    let mut times = Vec::new();
    for line in pvd.lines().filter(|l| l.contains("<DataSet")) {
        let field = |key: &str| {
            let from = line.find(&format!("{key}=\"")).unwrap() + key.len() + 2;
            line[from..from + line[from..].find('"').unwrap()].to_owned()
        };
        assert!(out.join(field("file")).is_file(), "{line}");
        if field("part") == "0" {
            times.push(field("timestep").parse::<f64>().unwrap());
        } else {
            assert_eq!(field("file"), "walls.vtu");
        }
    }
    let snapshots = (result.time / 0.25).floor() as usize;
    assert_eq!(times.len(), snapshots + 1, "{pvd}");
    assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
    // Snapshots fall on whole steps: within a time step of their interval's multiples.
    assert!((times[0] - 0.25).abs() <= result.time_step, "{times:?}");
    assert!((times[snapshots] - result.time).abs() < 1e-12, "{times:?}");
    assert!(pvd.contains("file=\"final.vtu\""));

    // The walls: the cone, the tube and the plate, 64 segments around each.
    let walls = std::fs::read_to_string(out.join("walls.vtu")).unwrap();
    let cells = vtu_array(&walls, "wall");
    assert_eq!(cells.len(), 2 * 64 + 2 * 64 + 64, "cone, tube and plate triangles");
    let points = vtu_array(&walls, "connectivity").len();
    assert_eq!(points, 3 * cells.len());

    let last = std::fs::read_to_string(out.join("final.vtu")).unwrap();
    let n = result.spheres;
    let (velocity, spin, force) =
        (vtu_array(&last, "velocity"), vtu_array(&last, "spin"), vtu_array(&last, "body_force"));
    assert_eq!((velocity.len(), spin.len(), force.len()), (3 * n, 3 * n, 3 * n));
    assert!(spin.iter().all(|w| w.is_finite()) && spin.iter().any(|w| *w != 0.0));
    // Settled: the mean net force on a sphere is under 5 % of its weight.
    let weight = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.0025f64.powi(3) * 9.81;
    let mean: f64 =
        force.chunks(3).map(|f| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()).sum::<f64>()
            / n as f64;
    assert!(mean < 0.05 * weight, "mean net force {mean:e} N against a weight of {weight:e} N");
    // During the pour, spheres in the free-falling stream feel their weight alone, straight down.
    let pouring = std::fs::read_to_string(out.join("snapshot-00000.vtu")).unwrap();
    let falling = vtu_array(&pouring, "body_force")
        .chunks(3)
        .filter(|f| f[0] == 0.0 && f[1] == 0.0 && (f[2] + weight).abs() < 1e-9 * weight)
        .count();
    assert!(falling >= 10, "{falling} spheres in free fall at t = 0.25 s");
    let _ = std::fs::remove_dir_all(&out);
}

/// FNV-1a, to fingerprint a final state without a hashing dependency.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The engine-revision fingerprint of the frozen scenario run for 0.3 s, with its own law or
/// with `law` in its place: (revision, steps, FNV-1a of the final state's CSV).
fn fingerprint(law: Option<LawSpec>, tag: &str) -> (u32, u64, u64) {
    fingerprint_of("fingerprint.scenario.ron", 0.3, law, tag)
}

/// As [`fingerprint`], of the frozen scenario `file` in `tests/` run for `seconds`.
fn fingerprint_of(file: &str, seconds: f64, law: Option<LawSpec>, tag: &str) -> (u32, u64, u64) {
    let frozen = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let mut loaded = LoadedScenario::from_file(&frozen).unwrap();
    loaded.scenario.time.max_time = seconds;
    if let Some(law) = law {
        loaded.scenario.law = law;
    }
    let out =
        std::env::temp_dir().join(format!("peanut-dem-revision-{tag}-{}", std::process::id()));
    let options = RunOptions { threads: 2, out_dir: out.clone(), resume: false, stop_at: None };
    let result = run_scenario(&loaded, &options, &mut |_| {}).unwrap();
    let state = std::fs::read(out.join("final.csv")).unwrap();
    assert!(
        result.inserted >= 100,
        "only {} bodies inserted: the fingerprint would see little",
        result.inserted
    );
    let _ = std::fs::remove_dir_all(&out);
    (dem_integrator::ENGINE_REVISION, result.steps, fnv1a(&state))
}

#[test]
fn results_change_only_with_the_engine_revision() {
    // A frozen copy of the ball-count study's 7-ball straw pour (HSCM, funnel, plate) for 0.3 s:
    // enough insertions, contacts and wall hits that any change to the time-step rule, the force sums
    // or a law shows in the bits. When this fails after a deliberate change, bump
    // `dem_integrator::ENGINE_REVISION` (stored calibration results are keyed on it) and record
    // the new fingerprint here.
    assert_eq!(
        fingerprint(None, "hscm"),
        (9, 4549, 3_117_975_792_781_718_272),
        "results changed: bump ENGINE_REVISION and record (revision, steps, hash) here"
    );
}

#[test]
fn mixed_body_results_change_only_with_the_engine_revision() {
    // Straws of 7 spheres and films of 25 poured together: with bodies of different sphere
    // counts the spatial sort moves the chunks' sphere boundaries, a path the same-sized
    // bodies of the other two fingerprints never take (revision 4 fixed a bug there, which
    // the first 0.3 s do not reach: by 0.8 s revision 3 gave hash 18374314884158167905,
    // revision 4 2862170168020961086).
    assert_eq!(
        fingerprint_of("fingerprint-mixed.scenario.ron", 0.8, None, "mixed"),
        (9, 66_120, 2_644_250_985_227_579_334),
        "results changed: bump ENGINE_REVISION and record (revision, steps, hash) here"
    );
}

#[test]
fn hertz_mindlin_results_change_only_with_the_engine_revision() {
    // The same pour with the alternative law, Hertz–Mindlin with EPSD rolling (the benchmark
    // decks' law): its normal, tangential and rolling code and its time-step rule are not on
    // the HSCM path, so they need a fingerprint of their own.
    assert_eq!(
        fingerprint(Some(LawSpec::new("hertz-mindlin").with_rolling(RollingSpec::Epsd)), "hm"),
        (9, 17_276, 13_027_634_254_560_249_618),
        "results changed: bump ENGINE_REVISION and record (revision, steps, hash) here"
    );
}

#[test]
fn the_sphere_lever_reproduces_revision_7_cdt_results_to_the_bit() {
    // Revision 8 gave `cdt` EDEM's lever (contact point to centre of mass); `rolling_lever:
    // sphere` keeps the old one, and must give revision 7's fingerprint of the HSCM pour, bit
    // for bit (its hash at revision 7: 11890119164579297926).
    let old = LawSpec::new("hscm")
        .with_rolling(RollingSpec::Cdt)
        .with_rolling_lever(dem_contact::RollingLever::Sphere);
    let (_, steps, hash) = fingerprint(Some(old), "sphere-lever");
    assert_eq!((steps, hash), (4549, 11_890_119_164_579_297_926));
}

#[test]
fn epsd2_results_change_only_with_the_engine_revision() {
    // LIGGGHTS' epsd2 with Hertz–Mindlin (the LIGGGHTS decks' law since revision 8).
    assert_eq!(
        fingerprint(Some(LawSpec::new("hertz-mindlin").with_rolling(RollingSpec::Epsd2)), "epsd2"),
        (9, 17_276, 6_693_510_515_574_670_574),
        "results changed: bump ENGINE_REVISION and record (revision, steps, hash) here"
    );
}

#[test]
fn sphere_results_change_only_with_the_engine_revision() {
    // 300 single spheres through the funnel (Hertz–Mindlin, epsd), for 0.3 s: a plain sphere takes
    // the body pass's path without rotation, which no clump takes. Added at revision 9, which made
    // a one-sphere clump's mass properties exact (revision 8 gave 7752 steps, hash
    // 3211087388827496555: each sphere rotated as a clump about a centroid 1e-20 m off).
    assert_eq!(
        fingerprint_of("fingerprint-spheres.scenario.ron", 0.3, None, "spheres"),
        (9, 7752, 15_992_613_571_362_034_587),
        "results changed: bump ENGINE_REVISION and record (revision, steps, hash) here"
    );
}

#[test]
fn mesh_wall_results_change_only_with_the_engine_revision() {
    // The LIGGGHTS deck's 4000 spheres through its STL funnel onto its STL plate, for 0.6 s
    // (900 inserted, the stream on the plate): mesh walls' contacts, which the analytic rigs of
    // the other fingerprints never search. Recorded at revision 9 by the build before the
    // per-sphere triangle lists (session 24), which left it unchanged to the bit.
    assert_eq!(
        fingerprint_of("fingerprint-mesh.scenario.ron", 0.6, None, "mesh"),
        (9, 60_000, 5_328_609_676_502_470_781),
        "results changed: bump ENGINE_REVISION and record (revision, steps, hash) here"
    );
}

#[test]
fn a_mesh_wall_pour_resumes_bit_for_bit() {
    // The triangle lists are not in a checkpoint: a restart makes them again, with a skin more
    // reach, at the restored positions. Stopped at 0.305 s on one thread (between two
    // insertions, whose new bodies would force a rebuild at once) and resumed on two, the pour
    // must end in the fingerprint's state.
    let frozen =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fingerprint-mesh.scenario.ron");
    let loaded = LoadedScenario::from_file(&frozen).unwrap();
    let out = dem_verification::temp_dir("engine", "mesh-resume");
    let stop = RunOptions { threads: 1, out_dir: out.clone(), resume: false, stop_at: Some(0.305) };
    let stopped = run_scenario(&loaded, &stop, &mut |_| {}).unwrap_err();
    assert!(stopped.to_string().contains("stopped at"), "{stopped}");
    let resume = RunOptions { threads: 2, out_dir: out.clone(), resume: true, stop_at: None };
    let result = run_scenario(&loaded, &resume, &mut |_| {}).unwrap();
    let state = std::fs::read(out.join("final.csv")).unwrap();
    assert_eq!((result.steps, fnv1a(&state)), (60_000, 5_328_609_676_502_470_781));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_wall_of_a_material_the_world_was_not_built_for_is_refused() {
    // The world was built with wall material 1 ("steel") only: a wall of material 0 would meet
    // the particles through placeholder pair constants, so it is refused by name.
    let mut world = Setup::new(vec![sphere_template()], 1e-5).build(false);
    let wall = Box::new(HalfSpace::new(Vector3::z(), Vector3::zeros()));
    let error = world.add_wall("floor", wall, 0, Vector3::zeros()).unwrap_err().to_string();
    assert!(error.contains("floor") && error.contains("grain"), "{error}");
    let wall = Box::new(HalfSpace::new(Vector3::z(), Vector3::zeros()));
    assert!(world.add_wall("floor", wall, 1, Vector3::zeros()).is_ok());
}
