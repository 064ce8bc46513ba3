//! Verification of the contact laws: analytical paths and rebounds for HSCM, cohesion pull-off,
//! EPSD/CDT rolling stop, and a property suite that runs on **every registered combination**
//! (`LawSpec::all_combinations`), so a newly registered law is verified without new tests.

use std::f64::consts::{PI, TAU};

#[cfg(target_arch = "x86_64")]
use dem_contact::Avx;
use dem_contact::impact::{
    ImpactSetup, Partner, PartnerSetup, Sphere, TwoBodySystem, simulate_impact,
};
use dem_contact::material::effective_youngs_modulus;
use dem_contact::{
    BodyPair, CohesionSpec, Composite, ConstantDirectionalTorque, ContactLaw, CoulombSpring, Epsd,
    HertzMindlin, Hooke, Hscm, Kinematics, KinematicsLanes, LANES, LaneArch, LawSpec, LawVisitor,
    LinearCohesion, Material, NoCohesion, NoRolling, NormalModel, PairCoefficients, ParamError,
    Portable, RollingModel, RollingSpec,
};
use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRng, TestRunner};

fn material(youngs_modulus: f64, poisson_ratio: f64, density: f64) -> Material {
    Material { density, youngs_modulus, poisson_ratio, yield_strength: None }
}

fn coefficients(restitution: f64, friction: f64) -> PairCoefficients {
    PairCoefficients { restitution, friction, rolling_friction: 0.0, cohesion_energy_density: 0.0 }
}

fn relative_error(value: f64, expected: f64) -> f64 {
    ((value - expected) / expected).abs()
}

fn at_rest(normal: Vector3<f64>, overlap: f64, bodies: BodyPair) -> Kinematics {
    Kinematics {
        normal,
        overlap,
        bodies,
        relative_velocity: Vector3::zeros(),
        angular_velocity_i: Vector3::zeros(),
        angular_velocity_j: Vector3::zeros(),
        dt: 1e-6,
        centre_offset_i: Vector3::zeros(),
        centre_offset_j: Vector3::zeros(),
    }
}

// ---------------------------------------------------------------------------------------------
// HSCM

/// The closed-form rebound of the HSCM with damping factor ζ (fraction of critical of each
/// branch): loading is a damped oscillator on K1 until the velocity vanishes, unloading one on
/// K2 = K1/e² from rest until the total force reaches zero (it is clipped there). With
/// `φ = atan2(s, ζ)`, `s = sqrt(1 − ζ²)` this gives `e_out = e exp(−2 ζ φ / s)` (and `e` at ζ = 0).
fn hscm_rebound(restitution: f64, damping_factor: f64) -> f64 {
    let s = (1.0 - damping_factor * damping_factor).sqrt();
    let phase = s.atan2(damping_factor);
    restitution * (-2.0 * damping_factor * phase / s).exp()
}

#[test]
fn hscm_head_on_rebound_equals_input_restitution_without_damping() {
    let law = Composite::new(Hscm::new(0.0, 0.95).unwrap(), CoulombSpring, NoCohesion, NoRolling);
    let straw = material(2.7e6, 0.35, 300.0);
    for e in [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95] {
        for partner in [
            PartnerSetup::Wall { material: Material::rigid() },
            PartnerSetup::Sphere { radius: 0.004, material: straw },
        ] {
            let setup = ImpactSetup {
                radius: 0.0025,
                material: straw,
                partner,
                coefficients: coefficients(e, 0.5),
                speed: 1.3,
                incidence_angle: 0.0,
                spin: 0.0,
                dt: None,
            };
            let report = simulate_impact(&law, &setup).unwrap();
            let output = report.summary.normal_restitution;
            // The issue's 1 %; the integrator's error at 200 steps per K2 period is ~0.1 %.
            assert!(relative_error(output, e) < 0.01, "e = {e}: rebound {output}");
            // Force never pulls without cohesion.
            assert_eq!(report.tensile_normal_impulse, 0.0);
        }
    }
}

#[test]
fn hscm_head_on_rebound_with_damping_matches_the_closed_form() {
    for damping_factor in [0.05, 0.2] {
        let law = Composite::new(
            Hscm::new(damping_factor, 0.95).unwrap(),
            CoulombSpring,
            NoCohesion,
            NoRolling,
        );
        for e in [0.05, 0.2, 0.5, 0.8, 0.95] {
            let setup = ImpactSetup {
                radius: 0.005,
                material: material(5e6, 0.3, 1000.0),
                partner: PartnerSetup::Wall { material: material(2e11, 0.3, 7800.0) },
                coefficients: coefficients(e, 0.5),
                speed: 0.7,
                incidence_angle: 0.0,
                spin: 0.0,
                dt: None,
            };
            let output = simulate_impact(&law, &setup).unwrap().summary.normal_restitution;
            let expected = hscm_rebound(e, damping_factor);
            assert!(relative_error(output, expected) < 0.01, "ζ {damping_factor} e {e}: {output}");
        }
    }
}

#[test]
fn hscm_load_unload_reload_traces_k1_then_k2_then_k1() {
    let hscm = Hscm::default();
    let law = Composite::new(hscm, CoulombSpring, NoCohesion, NoRolling);
    let mut straw = material(2.7e6, 0.35, 300.0);
    straw.yield_strength = Some(5e4);
    let e = 0.4;
    let pair = law.pair(&straw, &straw, &coefficients(e, 0.5)).unwrap();
    let bodies = BodyPair { radius_i: 0.003, radius_j: 0.002, mass_i: 1e-5, mass_j: 5e-6 };
    let (k1, k2) = hscm.stiffnesses(&pair.normal, &bodies);
    // K1 = 5 R* min(Y), K2 = K1 / e².
    assert!(relative_error(k1, 5.0 * bodies.effective_radius() * 5e4) < 1e-12);
    assert!(relative_error(k2, k1 / (e * e)) < 1e-12);
    let normal = Vector3::new(0.0, 0.6, 0.8);
    let mut history = Default::default();
    let mut push = |overlap: f64| {
        let result = law.force(&pair, &at_rest(normal, overlap, bodies), &mut history);
        (result.normal_component(&normal), history.0.residual_overlap)
    };
    let peak = 1e-4;
    let residual = peak * (1.0 - e * e);
    // Loading: F = K1 δ.
    for step in 1..=10 {
        let overlap = peak * f64::from(step) / 10.0;
        let (force, _) = push(overlap);
        assert!(relative_error(force, k1 * overlap) < 1e-12);
    }
    // Unloading: F = K2 (δ − δ0), δ0 = δmax (1 − e²); zero below δ0.
    for step in (0..10).rev() {
        let overlap = peak * f64::from(step) / 10.0 + 1e-9;
        let (force, held) = push(overlap);
        assert!(relative_error(held, residual) < 1e-12);
        let expected = (k2 * (overlap - residual)).max(0.0);
        assert!((force - expected).abs() <= 1e-9 * k1 * peak, "{overlap}: {force} vs {expected}");
    }
    // Reloading from 0.5 δmax... first back down to 0.5 δmax was done above; go up again: K2 line
    // up to δmax, then K1 again with δ0 growing.
    for step in 5..=15 {
        let overlap = peak * f64::from(step) / 10.0;
        let (force, held) = push(overlap);
        if overlap <= peak {
            let expected = (k2 * (overlap - residual)).max(0.0);
            assert!((force - expected).abs() <= 1e-9 * k1 * peak, "reload {overlap}");
            assert!(relative_error(held, residual) < 1e-12);
        } else {
            assert!(relative_error(force, k1 * overlap) < 1e-12, "virgin {overlap}");
            assert!(relative_error(held, overlap * (1.0 - e * e)) < 1e-12);
        }
    }
    // Separation forgets the contact: the next touch is on the virgin curve.
    push(-1e-9);
    let (force, _) = push(0.5 * peak);
    assert!(relative_error(force, k1 * 0.5 * peak) < 1e-12);
}

#[test]
fn default_yield_strength_is_the_documented_estimate() {
    let straw = material(2.7e6, 0.35, 300.0);
    assert_eq!(straw.yield_strength_or_estimate(), 0.003 * 2.7e6);
    let hscm = Hscm::default();
    let pair = hscm.pair(&straw, &Material::rigid(), &coefficients(0.5, 0.5)).unwrap();
    assert_eq!(pair.yield_strength, 0.003 * 2.7e6);
}

// ---------------------------------------------------------------------------------------------
// Cohesion

#[test]
fn linear_cohesion_pull_off_equals_its_formula_with_hscm() {
    // Quasi-static load to δmax and unload: the net force is K2 (δ − δ0) − 2π k R* δ above δ0
    // and −2π k R* δ below, so the largest pull is 2π k R* δ0 at δ = δ0 = δmax (1 − e²).
    let law = Composite::new(Hscm::default(), CoulombSpring, LinearCohesion, NoRolling);
    let straw = material(2.7e6, 0.35, 300.0);
    let k = 2.0e4;
    let e = 0.3;
    let pair_coefficients = PairCoefficients { cohesion_energy_density: k, ..coefficients(e, 0.5) };
    let pair = law.pair(&straw, &straw, &pair_coefficients).unwrap();
    let bodies = BodyPair { radius_i: 0.003, radius_j: 0.003, mass_i: 1e-5, mass_j: 1e-5 };
    let normal = Vector3::x();
    let peak = 2e-5;
    let mut history = Default::default();
    let mut largest_pull = 0.0_f64;
    let steps = 2000;
    for step in (0..=steps).chain((0..steps).rev()) {
        let overlap = peak * f64::from(step) / f64::from(steps);
        let result = law.force(&pair, &at_rest(normal, overlap, bodies), &mut history);
        largest_pull = largest_pull.max(-result.normal_component(&normal));
    }
    let residual = peak * (1.0 - e * e);
    let expected = TAU * k * bodies.effective_radius() * residual;
    // The sampled grid has δ0 on a grid point (δ0 = 0.91 δmax): round-off only.
    assert!(relative_error(largest_pull, expected) < 1e-9, "{largest_pull} vs {expected}");
}

#[test]
fn linear_cohesion_pull_off_equals_its_formula_with_hertz() {
    // F(δ) = 4/3 E* sqrt(R*) δ^1.5 − 2π k R* δ; its minimum is at sqrt(δ*) = π k sqrt(R*) / E*,
    // a pull of 2π k R* δ* / 3.
    let law = Composite::new(HertzMindlin, CoulombSpring, LinearCohesion, NoRolling);
    let soft = material(1e6, 0.3, 1000.0);
    let k = 5e4;
    let pair_coefficients =
        PairCoefficients { cohesion_energy_density: k, ..coefficients(0.5, 0.5) };
    let pair = law.pair(&soft, &soft, &pair_coefficients).unwrap();
    let bodies = BodyPair::against_wall(0.004, 2.7e-4);
    let radius = bodies.effective_radius();
    let modulus = effective_youngs_modulus(&soft, &soft);
    let critical = (PI * k * radius.sqrt() / modulus).powi(2);
    let expected = TAU * k * radius * critical / 3.0;
    let normal = -Vector3::z();
    let mut largest_pull = 0.0_f64;
    for step in 1..=4000 {
        let overlap = critical * 3.0 * f64::from(step) / 4000.0;
        let mut history = Default::default();
        let result = law.force(&pair, &at_rest(normal, overlap, bodies), &mut history);
        largest_pull = largest_pull.max(-result.normal_component(&normal));
    }
    // Grid spacing 0.075 % of δ* around a quadratic minimum: error ~1e-6.
    assert!(relative_error(largest_pull, expected) < 1e-5, "{largest_pull} vs {expected}");
}

#[test]
fn cohesion_acts_only_in_contact() {
    let law = Composite::new(Hooke::default(), CoulombSpring, LinearCohesion, NoRolling);
    let glass = material(48e9, 0.2, 2800.0);
    let pair_coefficients =
        PairCoefficients { cohesion_energy_density: 1e5, ..coefficients(0.5, 0.5) };
    let pair = law.pair(&glass, &glass, &pair_coefficients).unwrap();
    let bodies = BodyPair { radius_i: 0.01, radius_j: 0.01, mass_i: 0.01, mass_j: 0.01 };
    assert_eq!(law.interaction_range(&pair, &bodies), 0.0);
    let mut history = Default::default();
    let result = law.force(&pair, &at_rest(Vector3::z(), -1e-12, bodies), &mut history);
    assert_eq!(result.force, Vector3::zeros());
}

// ---------------------------------------------------------------------------------------------
// Rolling

/// A sphere rolling without slip on a plane under gravity until it stops (or `max_time`).
/// Returns (stop time, stop distance, final speed).
fn roll<R: RollingModel, N: NormalModel>(
    normal: N,
    rolling: R,
    rolling_friction: f64,
    max_time: f64,
) -> (Option<f64>, f64, f64) {
    let law = Composite::new(normal, CoulombSpring, NoCohesion, rolling);
    let ball = material(5e6, 0.3, 1000.0);
    let pair_coefficients = PairCoefficients { rolling_friction, ..coefficients(0.5, 0.5) };
    let pair = law.pair(&ball, &Material::rigid(), &pair_coefficients).unwrap();
    let radius = 0.005;
    let mut sphere = Sphere::solid(radius, ball.density);
    sphere.centre = Vector3::new(0.0, 0.0, radius);
    let bodies = BodyPair::against_wall(radius, sphere.mass);
    let dt = law.critical_time_step(&pair, &bodies) / 200.0;
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let mut system = TwoBodySystem::new(&law, pair, sphere, Partner::Wall, gravity, dt).unwrap();
    // Settle onto the plane (the normal dashpot damps the bounce out).
    while system.time < 0.2 {
        system.step().unwrap();
    }
    let speed = 0.1;
    // Rolling without slip about the contact point, at the lever arm the law uses.
    let lever = radius - system.kinematics().overlap;
    system.body.velocity = Vector3::new(speed, 0.0, 0.0);
    system.body.angular_velocity = Vector3::new(0.0, speed / lever, 0.0);
    let start_time = system.time;
    let start_x = system.body.centre.x;
    while system.time - start_time < max_time {
        system.step().unwrap();
        if system.body.velocity.x <= 0.0 {
            return (
                Some(system.time - start_time),
                system.body.centre.x - start_x,
                system.body.velocity.x,
            );
        }
    }
    (None, system.body.centre.x - start_x, system.body.velocity.x)
}

#[test]
fn rolling_resistance_stops_a_sphere_where_the_torque_predicts() {
    // Rolling without slip under a constant resisting torque μr R Fn (Fn = m g): the deceleration
    // is a = μr m g R / (R (m + I/R²)) = 5/7 μr g, so t = v0 / a and s = v0² / (2 a).
    let (speed, rolling_friction, g) = (0.1, 0.1, 9.81);
    let deceleration = 5.0 / 7.0 * rolling_friction * g;
    let expected_time = speed / deceleration;
    let expected_distance = speed * speed / (2.0 * deceleration);
    let check = |name: &str, (time, distance, _): (Option<f64>, f64, f64)| {
        let time = time.unwrap_or(f64::NAN);
        eprintln!("{name}: t {time} vs {expected_time}, s {distance} vs {expected_distance}");
        // The issue's 2 %; the spring-up of EPSD takes θ = δ/(2.25 μr R) ≈ 1e-3 rad, i.e. a few
        // µm of travel out of 7 mm.
        assert!(relative_error(time, expected_time) < 0.02, "{name}: t {time} vs {expected_time}");
        assert!(relative_error(distance, expected_distance) < 0.02, "{name}: s {distance}");
    };
    let max_time = 3.0 * expected_time;
    check("hertz cdt", roll(HertzMindlin, ConstantDirectionalTorque, rolling_friction, max_time));
    check("hertz epsd", roll(HertzMindlin, Epsd::default(), rolling_friction, max_time));
    check("hscm epsd", roll(Hscm::default(), Epsd::default(), rolling_friction, max_time));
    check("hooke epsd", roll(Hooke::default(), Epsd::default(), rolling_friction, max_time));
    check("hertz epsd2", roll(HertzMindlin, Epsd::new(0.0).unwrap(), rolling_friction, max_time));
    check("hertz cdt", roll(HertzMindlin, ConstantDirectionalTorque, rolling_friction, max_time));
}

#[test]
fn without_rolling_friction_a_sphere_rolls_on() {
    for (name, result) in [
        ("epsd", roll(HertzMindlin, Epsd::default(), 0.0, 0.3)),
        ("cdt", roll(HertzMindlin, ConstantDirectionalTorque, 0.0, 0.3)),
        ("none", roll(Hscm::default(), NoRolling, 0.0, 0.3)),
    ] {
        let (time, distance, final_speed) = result;
        assert!(time.is_none(), "{name} stopped");
        // 0.1 % of 0.1 m/s: only the tangential dashpot's tiny losses.
        assert!(relative_error(final_speed, 0.1) < 1e-3, "{name}: {final_speed}");
        assert!(relative_error(distance, 0.03) < 2e-3, "{name}: {distance}");
    }
}

// ---------------------------------------------------------------------------------------------
// Registry and property suite over every registered combination

struct NameOf;
impl LawVisitor for NameOf {
    type Output = &'static str;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> &'static str {
        law.name()
    }
}

#[test]
fn every_registered_combination_dispatches() {
    let all = LawSpec::all_combinations();
    // Rolling: none, cdt with the body and with the sphere lever, epsd, epsd2; two cohesions.
    assert_eq!(all.len(), dem_contact::registry::NORMAL_LAW_NAMES.len() * 5 * 2);
    for spec in &all {
        assert_eq!(spec.dispatch(NameOf).unwrap(), spec.law);
    }
    let unknown = LawSpec::new("jkr").dispatch(NameOf).unwrap_err();
    assert!(matches!(unknown, ParamError::UnknownLaw { .. }), "{unknown}");
    assert!(unknown.to_string().contains("hscm, hertz-mindlin, hooke"));
    let bad = LawSpec { damping_factor: 1.5, ..LawSpec::new("hscm") }.dispatch(NameOf).unwrap_err();
    assert!(bad.to_string().contains("damping_factor"), "{bad}");
}

#[test]
fn law_spec_reads_with_defaults_and_round_trips() {
    let spec: LawSpec = serde_json::from_str(r#"{"law": "hscm", "cohesion": "linear"}"#).unwrap();
    assert_eq!(spec, LawSpec::new("hscm").with_cohesion(CohesionSpec::Linear));
    assert_eq!(spec.damping_factor, 0.05);
    assert_eq!(spec.tangential_stiffness_factor, 0.95);
    let epsd: LawSpec = serde_json::from_str(r#"{"law": "hooke", "rolling": "epsd"}"#).unwrap();
    assert_eq!(epsd.rolling, RollingSpec::Epsd);
    for spec in LawSpec::all_combinations() {
        let text = serde_json::to_string(&spec).unwrap();
        assert_eq!(serde_json::from_str::<LawSpec>(&text).unwrap(), spec);
    }
    assert!(serde_json::from_str::<LawSpec>(r#"{"law": "hscm", "colour": 1}"#).is_err());
}

/// Random inputs for one contact evaluation.
#[derive(Clone, Debug)]
struct Case {
    a: Material,
    b: Material,
    coefficients: PairCoefficients,
    bodies: BodyPair,
    path: Vec<Step>,
}

#[derive(Clone, Debug)]
struct Step {
    normal: Vector3<f64>,
    overlap_fraction: f64,
    relative_velocity: Vector3<f64>,
    angular_velocity_i: Vector3<f64>,
    angular_velocity_j: Vector3<f64>,
}

fn log_uniform(low: f64, high: f64) -> impl Strategy<Value = f64> {
    (low.ln()..high.ln()).prop_map(f64::exp)
}

fn material_strategy() -> impl Strategy<Value = Material> {
    (
        log_uniform(50.0, 2e4),
        log_uniform(1e5, 1e12),
        -0.9..0.49,
        prop::option::of(log_uniform(1e2, 1e9)),
    )
        .prop_map(|(density, youngs_modulus, poisson_ratio, yield_strength)| Material {
            density,
            youngs_modulus,
            poisson_ratio,
            yield_strength,
        })
}

fn vector(scale: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-scale..scale, -scale..scale, -scale..scale).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

fn step_strategy() -> impl Strategy<Value = Step> {
    (vector(1.0), -0.02..0.02, vector(5.0), vector(200.0), vector(200.0)).prop_map(
        |(
            direction,
            overlap_fraction,
            relative_velocity,
            angular_velocity_i,
            angular_velocity_j,
        )| {
            let normal = if direction.norm() > 1e-3 { direction.normalize() } else { Vector3::z() };
            Step {
                normal,
                overlap_fraction,
                relative_velocity,
                angular_velocity_i,
                angular_velocity_j,
            }
        },
    )
}

fn case_strategy() -> impl Strategy<Value = Case> {
    let coefficients = (
        0.05..=1.0,
        0.0..1.0,
        0.0..0.5,
        prop_oneof![Just(0.0), log_uniform(1.0, 1e6)],
    )
        .prop_map(|(restitution, friction, rolling_friction, cohesion_energy_density)| {
            PairCoefficients { restitution, friction, rolling_friction, cohesion_energy_density }
        });
    let bodies = (log_uniform(1e-4, 0.1), log_uniform(1e-4, 0.1), any::<bool>()).prop_map(
        |(radius_i, radius_j, wall)| {
            let mass = |r: f64| 1000.0 * 4.0 / 3.0 * PI * r.powi(3);
            if wall {
                BodyPair::against_wall(radius_i, mass(radius_i))
            } else {
                BodyPair { radius_i, radius_j, mass_i: mass(radius_i), mass_j: mass(radius_j) }
            }
        },
    );
    (
        material_strategy(),
        material_strategy(),
        coefficients,
        bodies,
        prop::collection::vec(step_strategy(), 1..6),
    )
        .prop_map(|(a, b, coefficients, bodies, path)| Case {
            a,
            b,
            coefficients,
            bodies,
            path,
        })
}

fn kinematics_of<L: ContactLaw>(law: &L, pair: &L::Pair, case: &Case, step: &Step) -> Kinematics {
    let min_radius = case.bodies.radius_i.min(case.bodies.radius_j);
    Kinematics {
        normal: step.normal,
        overlap: step.overlap_fraction * min_radius,
        bodies: case.bodies,
        relative_velocity: step.relative_velocity,
        angular_velocity_i: step.angular_velocity_i,
        angular_velocity_j: if case.bodies.radius_j.is_finite() {
            step.angular_velocity_j
        } else {
            Vector3::zeros()
        },
        dt: law.critical_time_step(pair, &case.bodies) / 50.0,
        centre_offset_i: Vector3::zeros(),
        centre_offset_j: Vector3::zeros(),
    }
}

fn close(a: &Vector3<f64>, b: &Vector3<f64>, scale: f64) -> bool {
    (a - b).norm() <= 1e-9 * scale + 1e-300
}

/// The property suite for one law.
struct Properties {
    spec: LawSpec,
}

impl LawVisitor for Properties {
    type Output = Result<(), String>;

    fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<(), String> {
        let spec = self.spec;
        let config = Config { cases: 200, failure_persistence: None, ..Config::default() };
        let mut runner = TestRunner::new_with_rng(
            config.clone(),
            TestRng::deterministic_rng(config.rng_algorithm),
        );
        runner
            .run(&case_strategy(), |case| {
                let pair = law
                    .pair(&case.a, &case.b, &case.coefficients)
                    .map_err(|e| TestCaseError::fail(format!("valid parameters rejected: {e}")))?;
                let swapped_pair = law.pair(&case.b, &case.a, &case.coefficients).unwrap();
                let dt = law.critical_time_step(&pair, &case.bodies);
                prop_assert!(dt.is_finite() && dt > 0.0, "critical time step {dt}");
                // Walk the path, checking each step.
                let mut history = L::History::default();
                for step in &case.path {
                    let kinematics = kinematics_of(&law, &pair, &case, step);
                    let mut swapped_history = history;
                    L::swap_history(&mut swapped_history);
                    // Swap twice is the identity.
                    let mut twice = swapped_history;
                    L::swap_history(&mut twice);
                    prop_assert_eq!(twice, history);
                    let result = law.force(&pair, &kinematics, &mut history);
                    let all = [result.force, result.torque_i, result.torque_j];
                    prop_assert!(all.iter().all(|v| v.iter().all(|x| x.is_finite())), "{result:?}");
                    let force_scale = result.force.norm() + 1e-300;
                    let torque_scale = result.torque_i.norm() + result.torque_j.norm() + 1e-300;
                    // Newton's third law, torques exchanged, history consistent under swap
                    // (sphere–sphere: a wall is always body j by convention).
                    if case.bodies.radius_j.is_finite() {
                        let seen_from_j =
                            law.force(&swapped_pair, &kinematics.swapped(), &mut swapped_history);
                        let expected = result.swapped();
                        prop_assert!(close(&seen_from_j.force, &expected.force, force_scale));
                        prop_assert!(close(
                            &seen_from_j.torque_i,
                            &expected.torque_i,
                            torque_scale
                        ));
                        prop_assert!(close(
                            &seen_from_j.torque_j,
                            &expected.torque_j,
                            torque_scale
                        ));
                        // The history updated from j's side, turned back, is i's history.
                        L::swap_history(&mut swapped_history);
                        // Exact: every operation on the mirrored inputs is a mirrored operation.
                        prop_assert_eq!(swapped_history, history);
                    }
                    let normal = kinematics.normal;
                    let range = law.interaction_range(&pair, &case.bodies);
                    if kinematics.overlap < -range {
                        // Apart beyond the range: nothing, and the contact is forgotten.
                        prop_assert_eq!(result, dem_contact::ContactForce::ZERO);
                        prop_assert_eq!(history, L::History::default());
                        continue;
                    }
                    // Coulomb: |Ft| ≤ μ Fn⁺, Fn the repulsive part (cohesion added back).
                    let attraction = if spec.cohesion == CohesionSpec::Linear {
                        case.coefficients.cohesion_energy_density
                            * LinearCohesion::contact_area(kinematics.overlap, &case.bodies)
                    } else {
                        0.0
                    };
                    let normal_part = result.normal_component(&normal) + attraction;
                    let tangential = result.force + normal * result.force.dot(&normal) * -1.0;
                    let tangential = tangential.norm();
                    let cap = case.coefficients.friction * normal_part.max(0.0);
                    // Round-off of splitting the force into its parts: 1e-12 of its size.
                    prop_assert!(
                        tangential <= cap * (1.0 + 1e-9) + 1e-12 * force_scale,
                        "{tangential} > {cap}"
                    );
                    // HSCM never pulls without cohesion.
                    if spec.law == "hscm" {
                        prop_assert!(normal_part >= -1e-12 * force_scale, "{normal_part}");
                    }
                    // Angular momentum: with no rolling torque or the equal-and-opposite EPSD
                    // one, torque_i + torque_j = d n × F (d the centre distance).
                    if spec.rolling != RollingSpec::Cdt && case.bodies.radius_j.is_finite() {
                        let distance =
                            case.bodies.radius_i + case.bodies.radius_j - kinematics.overlap;
                        let balance = result.torque_i + result.torque_j
                            - normal.cross(&result.force) * distance;
                        prop_assert!(
                            balance.norm() <= 1e-9 * (torque_scale + force_scale * distance)
                        );
                    }
                }
                Ok(())
            })
            .map_err(|e| format!("{}: {e}", spec.law))?;
        // Energy is never created across an impact without cohesion.
        if spec.cohesion == CohesionSpec::None {
            let impacts = (
                material_strategy(),
                0.05..=1.0,
                0.0..1.0,
                0.0..0.5,
                log_uniform(1e-4, 0.05),
                prop::option::of(log_uniform(1e-4, 0.05)),
                log_uniform(0.01, 10.0),
                0.0..1.5,
                -100.0..100.0,
            );
            let config = Config { cases: 40, failure_persistence: None, ..Config::default() };
            let mut runner = TestRunner::new_with_rng(
                config.clone(),
                TestRng::deterministic_rng(config.rng_algorithm),
            );
            runner
                .run(&impacts, |(matter, e, mu, mur, radius, radius2, speed, angle, spin)| {
                    let partner = match radius2 {
                        Some(radius) => PartnerSetup::Sphere { radius, material: matter },
                        None => PartnerSetup::Wall { material: Material::rigid() },
                    };
                    let setup = ImpactSetup {
                        radius,
                        material: matter,
                        partner,
                        coefficients: PairCoefficients {
                            rolling_friction: mur,
                            ..coefficients(e, mu)
                        },
                        speed,
                        incidence_angle: angle,
                        spin: spin / radius * 0.01,
                        dt: None,
                    };
                    let report = match simulate_impact(&law, &setup) {
                        Ok(report) => report,
                        // Far too soft for the speed (overlap beyond a radius): not an impact
                        // the law is meant for; the simulator says so, and the case is skipped.
                        Err(dem_contact::impact::ImpactError::ExcessiveOverlap { .. }) => {
                            return Err(TestCaseError::reject("overlap beyond a radius"));
                        }
                        Err(e) => return Err(TestCaseError::fail(e.to_string())),
                    };
                    // 1e-6 relative: velocity Verlet's energy error at 200 steps per critical
                    // time measured ≤ 1e-7 on the elastic Chung & Ooi impacts.
                    prop_assert!(
                        report.final_kinetic_energy <= report.initial_kinetic_energy * (1.0 + 1e-6),
                        "energy {} -> {}",
                        report.initial_kinetic_energy,
                        report.final_kinetic_energy
                    );
                    Ok(())
                })
                .map_err(|e| format!("{} energy: {e}", spec.law))?;
        }
        Ok(())
    }
}

#[test]
fn property_suite_runs_on_every_registered_combination() {
    for spec in LawSpec::all_combinations() {
        let label = format!("{spec:?}");
        let outcome = spec.clone().dispatch(Properties { spec }).unwrap();
        assert!(outcome.is_ok(), "{label}: {outcome:?}");
    }
}

/// The lane form of every law gives the scalar form's results bit for bit, in arch `A`.
struct LanesMatchScalar<A: LaneArch>(A);

impl<A: LaneArch> LawVisitor for LanesMatchScalar<A> {
    type Output = Result<(), String>;

    fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<(), String> {
        let arch = self.0;
        let config = Config { cases: 100, failure_persistence: None, ..Config::default() };
        let mut runner = TestRunner::new_with_rng(
            config.clone(),
            TestRng::deterministic_rng(config.rng_algorithm),
        );
        let groups = prop::collection::vec(case_strategy(), LANES);
        runner
            .run(&groups, |cases| {
                let pairs: Vec<L::Pair> = cases
                    .iter()
                    .map(|c| law.pair(&c.a, &c.b, &c.coefficients))
                    .collect::<Result<_, _>>()
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                // One time step for the group, as in the engine: the shortest lane's.
                let dt = (0..LANES)
                    .map(|k| law.critical_time_step(&pairs[k], &cases[k].bodies) / 50.0)
                    .fold(f64::INFINITY, f64::min);
                let mut scalar_histories = [L::History::default(); LANES];
                let mut lane_histories = [L::History::default(); LANES];
                let steps = cases.iter().map(|c| c.path.len()).max().unwrap_or(0);
                for s in 0..steps {
                    let contacts: [Kinematics; LANES] = std::array::from_fn(|k| {
                        let case = &cases[k];
                        let step = &case.path[s % case.path.len()];
                        let mut kinematics = kinematics_of(&law, &pairs[k], case, step);
                        kinematics.dt = dt;
                        // The engine passes touching contacts only: within the range, where
                        // apart ones are mirrored into contact.
                        let range = law.interaction_range(&pairs[k], &case.bodies);
                        if kinematics.overlap <= -range {
                            kinematics.overlap = -kinematics.overlap;
                        }
                        // Clump spheres off their bodies' centres in the odd lanes (read by the
                        // body-lever rolling model), single spheres in the even ones.
                        if k % 2 == 1 {
                            let (ri, rj) = (case.bodies.radius_i, case.bodies.radius_j);
                            kinematics.centre_offset_i = Vector3::new(1.7, -0.4, 0.9) * ri;
                            if rj.is_finite() {
                                kinematics.centre_offset_j = Vector3::new(-0.3, 2.1, 0.5) * rj;
                            }
                        }
                        kinematics
                    });
                    let lanes = law.force_lanes(
                        std::array::from_fn(|k| &pairs[k]),
                        &KinematicsLanes::gather(arch, &contacts),
                        &mut lane_histories,
                    );
                    for (k, lane) in lanes.to_array().iter().enumerate() {
                        let scalar = law.force(&pairs[k], &contacts[k], &mut scalar_histories[k]);
                        // Debug prints the shortest text that reads back to the same bits
                        // (−0.0 and 0.0 differ), so equal texts are equal bits.
                        prop_assert_eq!(
                            format!("{lane:?}"),
                            format!("{scalar:?}"),
                            "lane {} step {}",
                            k,
                            s
                        );
                        prop_assert_eq!(
                            format!("{:?}", lane_histories[k]),
                            format!("{:?}", scalar_histories[k]),
                            "history, lane {} step {}",
                            k,
                            s
                        );
                    }
                }
                Ok(())
            })
            .map_err(|e| e.to_string())
    }
}

#[test]
fn lanes_equal_the_scalar_law_bit_for_bit_on_every_registered_combination() {
    for spec in LawSpec::all_combinations() {
        let label = format!("{spec:?}");
        let outcome = spec.clone().dispatch(LanesMatchScalar(Portable)).unwrap();
        assert!(outcome.is_ok(), "portable, {label}: {outcome:?}");
        #[cfg(target_arch = "x86_64")]
        match Avx::try_new() {
            Some(avx) => {
                let outcome = spec.clone().dispatch(LanesMatchScalar(avx)).unwrap();
                assert!(outcome.is_ok(), "AVX, {label}: {outcome:?}");
            }
            None => eprintln!("this CPU has no AVX2: the AVX lanes are not checked"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Bad parameters

struct TryPair(Material, PairCoefficients);
impl LawVisitor for TryPair {
    type Output = Result<(), ParamError>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Result<(), ParamError> {
        law.pair(&self.0, &Material::rigid(), &self.1).map(|_| ())
    }
}

#[test]
fn bad_parameters_are_named_errors_for_every_law() {
    let good = material(1e7, 0.3, 1000.0);
    let good_coefficients = PairCoefficients {
        rolling_friction: 0.1,
        cohesion_energy_density: 10.0,
        ..coefficients(0.5, 0.5)
    };
    let bad_materials = [
        ("density", Material { density: 0.0, ..good }),
        ("density", Material { density: f64::NAN, ..good }),
        ("youngs_modulus", Material { youngs_modulus: -1.0, ..good }),
        ("youngs_modulus", Material { youngs_modulus: f64::NAN, ..good }),
        ("poisson_ratio", Material { poisson_ratio: 0.5, ..good }),
        ("poisson_ratio", Material { poisson_ratio: -1.0, ..good }),
        ("yield_strength", Material { yield_strength: Some(0.0), ..good }),
    ];
    let bad_coefficients = [
        ("restitution", PairCoefficients { restitution: 0.0, ..good_coefficients }),
        ("restitution", PairCoefficients { restitution: 1.01, ..good_coefficients }),
        ("friction", PairCoefficients { friction: -0.1, ..good_coefficients }),
        ("rolling_friction", PairCoefficients { rolling_friction: -0.1, ..good_coefficients }),
        (
            "cohesion_energy_density",
            PairCoefficients { cohesion_energy_density: -1.0, ..good_coefficients },
        ),
        ("friction", PairCoefficients { friction: f64::INFINITY, ..good_coefficients }),
    ];
    for spec in LawSpec::all_combinations() {
        assert_eq!(spec.dispatch(TryPair(good, good_coefficients)).unwrap(), Ok(()));
        let cases = bad_materials
            .iter()
            .map(|(name, m)| (*name, *m, good_coefficients))
            .chain(bad_coefficients.iter().map(|(name, c)| (*name, good, *c)));
        for (name, matter, pair_coefficients) in cases {
            let error = spec.dispatch(TryPair(matter, pair_coefficients)).unwrap().unwrap_err();
            match &error {
                ParamError::OutOfRange { parameter, .. } => assert_eq!(*parameter, name),
                other => panic!("{other}"),
            }
            assert!(error.to_string().contains(name), "{error}");
        }
    }
    // Two rigid bodies have no finite effective modulus.
    let rigid = Material::rigid();
    for spec in LawSpec::all_combinations() {
        let error = spec.dispatch(TryPair(rigid, good_coefficients)).unwrap().unwrap_err();
        assert!(error.to_string().contains("youngs_modulus"));
    }
    // The impact set-up names its own parameters.
    let law = Composite::new(HertzMindlin, CoulombSpring, NoCohesion, NoRolling);
    let setup = ImpactSetup {
        radius: 0.01,
        material: good,
        partner: PartnerSetup::Wall { material: rigid },
        coefficients: good_coefficients,
        speed: 1.0,
        incidence_angle: 0.0,
        spin: 0.0,
        dt: None,
    };
    for (name, bad) in [
        ("radius", ImpactSetup { radius: -0.01, ..setup }),
        (
            "radius2",
            ImpactSetup { partner: PartnerSetup::Sphere { radius: 0.0, material: good }, ..setup },
        ),
        ("speed", ImpactSetup { speed: 0.0, ..setup }),
        ("angle", ImpactSetup { incidence_angle: 2.0, ..setup }),
        ("dt", ImpactSetup { dt: Some(-1.0), ..setup }),
    ] {
        let error = simulate_impact(&law, &bad).unwrap_err();
        assert!(error.to_string().contains(name), "{name}: {error}");
    }
}
