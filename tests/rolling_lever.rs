//! EDEM's rolling lever on multi-sphere particles, in the engine (issue #28).
//!
//! EDEM's Standard Rolling Friction acts on body *i* as `τ = −μr Fn R_i ω̂_i`, with `R_i` "the
//! distance of the contact point from the center of mass" (Altair EDEM help). These tests put
//! clumps into the engine in configurations whose lever can be worked out by hand, let the engine
//! compute one step's contacts through a recording wrapper of the shipped law, and compare the
//! torque the law returned with `μr Fn |r_contact − r_COM|`.

use std::sync::Mutex;

use dem_contact::{
    BodyPair, Composite, ConstantDirectionalTorque, ContactForce, ContactLaw, CoulombSpring,
    HertzMindlin, Kinematics, Material, NoCohesion, PairCoefficients, ParamError,
};
use dem_geometry::primitives::Plane;
use dem_integrator::{Domain, ParticleTemplate, TemplateSphere, World, WorldConfig};
use nalgebra::{Point3, UnitQuaternion, Vector3};

type Cdt = Composite<HertzMindlin, CoulombSpring, NoCohesion, ConstantDirectionalTorque>;

/// The shipped Hertz–Mindlin + CDT law, recording every contact it evaluates.
#[derive(Default)]
struct Recording {
    law: Cdt,
    seen: Mutex<Vec<(Kinematics, ContactForce)>>,
}

impl ContactLaw for Recording {
    type History = <Cdt as ContactLaw>::History;
    type Pair = <Cdt as ContactLaw>::Pair;
    const USES_BODY_LEVER: bool = <Cdt as ContactLaw>::USES_BODY_LEVER;

    fn name(&self) -> &'static str {
        "recording cdt"
    }

    fn pair(
        &self,
        a: &Material,
        b: &Material,
        c: &PairCoefficients,
    ) -> Result<Self::Pair, ParamError> {
        self.law.pair(a, b, c)
    }

    fn critical_time_step(&self, pair: &Self::Pair, bodies: &BodyPair) -> f64 {
        self.law.critical_time_step(pair, bodies)
    }

    fn force(&self, pair: &Self::Pair, k: &Kinematics, h: &mut Self::History) -> ContactForce {
        let result = self.law.force(pair, k, h);
        self.seen.lock().unwrap().push((*k, result));
        result
    }
}

const RADIUS: f64 = 0.001;
/// Centre-to-centre spacing of the straw's three spheres (m): the end spheres lie `SPACING`
/// from the centre of mass.
const SPACING: f64 = 0.002;
const ROLLING_FRICTION: f64 = 0.3;

/// Three spheres of 1 mm on a line along x, 2 mm apart.
fn straw3() -> ParticleTemplate {
    let ms = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3);
    let offsets = [-SPACING, 0.0, SPACING].map(|x| Vector3::new(x, 0.0, 0.0));
    let ix = 3.0 * 0.4 * ms * RADIUS * RADIUS;
    let iyz = ix + 2.0 * ms * SPACING * SPACING;
    ParticleTemplate {
        name: "straw3".into(),
        spheres: offsets
            .iter()
            .map(|&offset| TemplateSphere { offset, radius: RADIUS, material: 0 })
            .collect(),
        mass: 3.0 * ms,
        principal_moments: Vector3::new(ix, iyz, iyz),
        min_scale: 1.0,
        max_scale: 1.0,
    }
}

fn world(floor: bool) -> World<Recording> {
    let material =
        Material { density: 1000.0, youngs_modulus: 5e6, poisson_ratio: 0.3, yield_strength: None };
    // No friction: the contact force is normal, so `Fn` is read off it directly.
    let pair = PairCoefficients {
        restitution: 0.5,
        friction: 0.0,
        rolling_friction: ROLLING_FRICTION,
        cohesion_energy_density: 0.0,
    };
    let config = WorldConfig {
        gravity: Vector3::zeros(),
        time_step: Some(1e-7),
        domain: Domain { min: Vector3::repeat(-0.1), max: Vector3::repeat(0.1) },
        ..WorldConfig::default()
    };
    let mut world = World::new(
        Recording::default(),
        vec![("straw".into(), material), ("plate".into(), material)],
        &[((0, 0), pair), ((0, 1), pair)],
        vec![straw3()],
        &[1],
        config,
    )
    .unwrap();
    if floor {
        let plane = Plane::new(Point3::origin(), Vector3::z()).unwrap();
        world.add_wall("floor", Box::new(plane), 1, Vector3::zeros()).unwrap();
    }
    world
}

/// The recorded contacts of one step; the spins are tiny, so that the bodies turn by less than
/// 1e-10 rad before the forces are computed and the hand-worked geometry holds to that.
fn one_step(mut world: World<Recording>) -> Vec<(Kinematics, ContactForce)> {
    world.step().unwrap();
    let seen = world.law().seen.lock().unwrap().clone();
    assert!(!seen.is_empty(), "no contact was evaluated");
    seen
}

/// `τ_i = −μr Fn L ω̂_i`, with `Fn` the normal force's size (there is no friction).
fn check(k: &Kinematics, f: &ContactForce, lever_i: f64, lever_j: Option<f64>) {
    let fn_ = f.force.norm();
    let spin = |w: &Vector3<f64>| w / w.norm();
    let expected_i = -spin(&k.angular_velocity_i) * (ROLLING_FRICTION * fn_ * lever_i);
    // 1e-9: the bodies turn by ω Δt ≈ 1e-10 rad during the step, which moves the contact
    // point relative to the hand-worked geometry by that fraction of the lever.
    assert!(
        (f.torque_i - expected_i).norm() <= 1e-9 * expected_i.norm(),
        "torque on i {:?}, expected {expected_i:?}",
        f.torque_i
    );
    if let Some(lever_j) = lever_j {
        let expected_j = -spin(&k.angular_velocity_j) * (ROLLING_FRICTION * fn_ * lever_j);
        assert!(
            (f.torque_j - expected_j).norm() <= 1e-9 * expected_j.norm(),
            "torque on j {:?}, expected {expected_j:?}",
            f.torque_j
        );
    }
}

#[test]
fn a_straw_on_a_plane_touching_by_an_end_sphere_has_the_lever_to_its_centre_of_mass() {
    // Tilted 30° about y, so that the +x end sphere is lowest, and 1 µm into the plane z = 0:
    // that sphere's centre is at o = (L cos θ, 0, −L sin θ) from the body's centre, the contact
    // point at o − (R − δ) z, and the lever is √(L² cos² θ + (L sin θ + R − δ)²) = 2.6450 mm
    // (the sphere's radius, 1 mm, was the old lever).
    let theta = 30f64.to_radians();
    let overlap = 1e-6;
    let height = SPACING * theta.sin() + RADIUS - overlap;
    let mut world = world(true);
    world
        .add_body(
            0,
            1.0,
            Vector3::new(0.0, 0.0, height),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), theta),
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, 1e-3),
        )
        .unwrap();
    let seen = one_step(world);
    assert_eq!(seen.len(), 1, "only the end sphere touches");
    let (k, f) = &seen[0];
    let arm = RADIUS - k.overlap;
    let lever = ((SPACING * theta.cos()).powi(2) + (SPACING * theta.sin() + arm).powi(2)).sqrt();
    assert!((lever - 2.6450e-3).abs() < 1e-7, "{lever}");
    assert!((k.overlap - overlap).abs() < 1e-12, "{}", k.overlap);
    check(k, f, lever, None);
}

#[test]
fn a_straw_lying_across_another_has_the_lever_to_each_centre_of_mass() {
    // Straw A along x at the origin; straw B along y above it, placed so that B's −y end
    // sphere rests on A's +x end sphere with 1 µm overlap. Each contact point lies
    // R − δ/2 above (below) its sphere's centre, and that sphere is L = 2 mm from its body's
    // centre along the straw, so both levers are √(L² + (R − δ/2)²) = 2.2358 mm.
    let overlap = 1e-6;
    let mut world = world(false);
    let spin_a = Vector3::new(0.0, 1e-3, 0.0);
    let spin_b = Vector3::new(1e-3, 0.0, 2e-4);
    world
        .add_body(0, 1.0, Vector3::zeros(), UnitQuaternion::identity(), Vector3::zeros(), spin_a)
        .unwrap();
    let along_y = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
    world
        .add_body(
            0,
            1.0,
            Vector3::new(SPACING, SPACING, 2.0 * RADIUS - overlap),
            along_y,
            Vector3::zeros(),
            spin_b,
        )
        .unwrap();
    let seen = one_step(world);
    // The engine evaluates sphere pairs four at a time and fills a short group's empty lanes
    // with its first pair (their results are dropped), so the one contact may be seen 4 times.
    assert!(seen.iter().all(|c| c == &seen[0]), "only the two end spheres touch");
    let (k, f) = &seen[0];
    let arm = RADIUS - k.overlap / 2.0;
    let lever = (SPACING * SPACING + arm * arm).sqrt();
    assert!((lever - 2.2358e-3).abs() < 1e-7, "{lever}");
    check(k, f, lever, Some(lever));
    // Both bodies spin, each braked about its own spin axis.
    let (spin_i, spin_j) = (k.angular_velocity_i, k.angular_velocity_j);
    assert!(spin_i.norm() > 0.0 && spin_j.norm() > 0.0);
}
