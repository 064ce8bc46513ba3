//! What several integration tests of the tasks share.

/// A funnel pour of 40 bodies of one template, small enough to run in about a second: the
/// scenario text, named `name`, with the template `template` of shape `shape` (RON) made of
/// the material "grain".
pub fn tiny_pour(name: &str, seed: u64, template: &str, shape: &str) -> String {
    format!(
        r#"Scenario(
    name: "{name}",
    seed: {seed},
    materials: [
        (name: "grain", density: 1000.0, youngs_modulus: 5.0e6, poisson_ratio: 0.3),
        (name: "steel", density: 7800.0, youngs_modulus: 2.0e11, poisson_ratio: 0.3),
    ],
    law: (law: "hertz-mindlin", rolling: epsd),
    pairs: [
        (a: "grain", b: "grain", restitution: 0.3, friction: 0.5, rolling_friction: 0.2),
        (a: "grain", b: "steel", restitution: 0.5, friction: 0.5, rolling_friction: 0.2),
    ],
    templates: [(name: "{template}", material: "grain", shape: {shape})],
    rig: Repose(
        funnel: (top_diameter: 0.09, outlet_diameter: 0.04, cone_height: 0.03, outlet_tube_length: 0.01),
        outlet_height: 0.06,
        plate_diameter: 0.08,
        wall_material: "steel",
    ),
    factory: (region: Disc(centre: (0.0, 0.0, 0.12), radius: 0.03), types: [(template: "{template}")], count: 40),
    time: (max_time: 0.6, settle_speed: 0.02, settle_duration: 0.05),
)"#
    )
}
