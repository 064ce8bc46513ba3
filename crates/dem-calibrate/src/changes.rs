//! What a test condition changes in the base scenario.
//!
//! A condition is the base scenario plus a list of [`Change`]s, applied in order. The named
//! changes cover what physical tests usually vary (drop height, rig, film content, size
//! fraction, pair coefficients); [`Change::Set`] reaches any field of the scenario by its path,
//! so that a condition can express anything a scenario can.
//!
//! # Paths
//! A path is a dot-separated list of field names as they are written in a scenario file
//! (`rig.outlet_height`, `time.max_time`, `factory.count`). Inside a list, a segment is an index
//! (`materials.0.density`) or the `name` (templates, materials) or `template` (factory types) of
//! an element (`templates.straw.shape.balls`, `factory.types.film.ratio`); material pairs are
//! named `a-b` in either order (`pairs.stalk-steel.friction`). Enum variants are stepped through
//! (`rig.outlet_height` reaches into `Repose(…)`). Every segment must exist: an unknown one is an
//! error naming the condition, the path and the fields that do exist. Values are SI.

use dem_integrator::scenario::{
    CylinderSpec, FunnelSpec, PairSpec, RegionSpec, RigSpec, Scenario, ShapeSpec, SizeSpec,
};
use serde::{Deserialize, Serialize};

use crate::error::{Context, Result, bail};

/// One change of a test condition against the base scenario (values in SI units).
///
/// A misspelt field inside a struct variant (`Set`) is an error, not silently ignored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Change {
    /// Height of the funnel outlet above the plate (m): the drop height of a poured test.
    OutletHeight(f64),
    /// Plate diameter (m).
    PlateDiameter(f64),
    /// Another rig: a funnel, or a cylinder filled on the plate and lifted.
    Rig(RigChange),
    /// Film content: the film template's share of all bodies by count (0 ≤ x < 1).
    FilmRatio(f64),
    /// Every straw-like type's size scale uniform in `[min, max]`.
    SizeScale(f64, f64),
    /// Every straw-like type's sizes from sieve classes `(lower, upper, mass fraction)` (m).
    Sieve(Vec<(f64, f64, f64)>),
    /// Bodies inserted.
    Count(u64),
    /// Static friction of the pair `(a, b)`.
    Friction(String, String, f64),
    /// Rolling friction of the pair `(a, b)`.
    RollingFriction(String, String, f64),
    /// Restitution of the pair `(a, b)`.
    Restitution(String, String, f64),
    /// Linear cohesion energy density of the pair `(a, b)` (J/m³); switches the law's linear
    /// cohesion on when positive.
    Cohesion(String, String, f64),
    /// Any field of the scenario, by its path (see the module docs), set to a RON value.
    Set {
        /// Dot-separated path, e.g. `rig.outlet_height`.
        path: String,
        /// The new value (numbers, strings, lists, `Some(…)`/`None`, structs as `(field: …)`).
        value: ron::Value,
    },
}

/// A rig that replaces the base scenario's. Unknown fields are an error: a misspelt optional
/// field (`lift_sped`) would otherwise silently fall back to its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RigChange {
    /// A funnel pour (the lifted cylinder, if any, is removed; the factory keeps its region).
    Funnel {
        /// Upper rim diameter (m).
        top_diameter: f64,
        /// Outlet diameter (m).
        outlet_diameter: f64,
        /// Cone height (m).
        cone_height: f64,
        /// Outlet tube length (m).
        #[serde(default)]
        outlet_tube_length: f64,
        /// Outlet height above the plate (m).
        outlet_height: f64,
    },
    /// A cylinder standing on the plate, filled by the factory inside it and lifted once the
    /// fill has settled (the funnel is removed).
    LiftedCylinder {
        /// Inner diameter (m).
        diameter: f64,
        /// Height (m).
        height: f64,
        /// Lifting speed (m/s).
        #[serde(default = "default_lift_speed")]
        lift_speed: f64,
    },
}

fn default_lift_speed() -> f64 {
    0.05
}

impl Change {
    /// A short description for reports.
    pub fn describe(&self) -> String {
        match self {
            Self::OutletHeight(h) => format!("outlet {:.0} mm above the plate", h * 1e3),
            Self::PlateDiameter(d) => format!("plate {:.0} mm", d * 1e3),
            Self::Rig(RigChange::Funnel { outlet_height, .. }) => {
                format!("funnel, outlet {:.0} mm", outlet_height * 1e3)
            }
            Self::Rig(RigChange::LiftedCylinder { diameter, height, .. }) => {
                format!("lifted cylinder {:.0} × {:.0} mm", diameter * 1e3, height * 1e3)
            }
            Self::FilmRatio(x) => format!("film {:.1} % by count", x * 100.0),
            Self::SizeScale(a, b) => format!("size scale {a}–{b}"),
            Self::Sieve(c) => format!("{} sieve classes", c.len()),
            Self::Count(n) => format!("{n} bodies"),
            Self::Friction(a, b, v) => format!("μs({a}, {b}) = {v}"),
            Self::RollingFriction(a, b, v) => format!("μr({a}, {b}) = {v}"),
            Self::Restitution(a, b, v) => format!("e({a}, {b}) = {v}"),
            Self::Cohesion(a, b, v) => format!("cohesion({a}, {b}) = {v} J/m³"),
            Self::Set { path, value } => format!("{path} = {}", ron_text(value)),
        }
    }
}

fn ron_text(value: &ron::Value) -> String {
    ron::to_string(value).unwrap_or_else(|_| "?".into())
}

/// Applies `changes` in order to a copy of `base`. Errors name the condition and the change.
pub fn apply_all(base: &Scenario, changes: &[Change], condition: &str) -> Result<Scenario> {
    let mut s = base.clone();
    for change in changes {
        apply(&mut s, change).with_context(|| {
            format!("condition `{condition}`: change `{}` cannot be applied", change.describe())
        })?;
    }
    Ok(s)
}

fn positive(what: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        bail!("{what} must be positive and finite, got {v}")
    }
}

/// The pair `(a, b)` of a scenario in either order.
pub fn pair_mut<'a>(s: &'a mut Scenario, a: &str, b: &str) -> Result<&'a mut PairSpec> {
    let known: Vec<String> = s.pairs.iter().map(|p| format!("{}-{}", p.a, p.b)).collect();
    s.pairs
        .iter_mut()
        .find(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a))
        .with_context(|| format!("the scenario has no pair ({a}, {b}); pairs are {known:?}"))
}

/// Whether a template is film-like (a flat sheet).
pub fn is_film(shape: &ShapeSpec) -> bool {
    matches!(shape, ShapeSpec::Film { .. })
}

/// Half the largest extent of a template at scale 1 (m), for fitting a fill region.
fn half_extent(shape: &ShapeSpec) -> f64 {
    match shape {
        ShapeSpec::Sphere { radius } => *radius,
        ShapeSpec::Straw { length, .. } | ShapeSpec::HollowStraw { length, .. } => 0.5 * length,
        ShapeSpec::Film { width_x, width_y, .. } => 0.5 * width_x.hypot(*width_y),
        ShapeSpec::Csv { .. } => 0.005,
        ShapeSpec::Spheres(list) => {
            list.iter().map(|(x, y, z, r)| (x * x + y * y + z * z).sqrt() + r).fold(0.0, f64::max)
        }
    }
}

fn largest_scale(size: &SizeSpec, reference: f64) -> f64 {
    match size {
        SizeSpec::Fixed => 1.0,
        SizeSpec::Uniform { max, .. } => *max,
        SizeSpec::Sieve(classes) => {
            classes.iter().map(|c| c.1).fold(0.0, f64::max) / reference.max(1e-9)
        }
    }
}

/// Applies one change.
pub fn apply(s: &mut Scenario, change: &Change) -> Result<()> {
    match change {
        Change::OutletHeight(h) => {
            positive("the outlet height", *h)?;
            match &mut s.rig {
                RigSpec::Repose { funnel: Some(_), outlet_height, .. } => *outlet_height = *h,
                _ => bail!("the scenario's rig has no funnel"),
            }
        }
        Change::PlateDiameter(d) => {
            positive("the plate diameter", *d)?;
            match &mut s.rig {
                RigSpec::Repose { plate_diameter, .. } => *plate_diameter = *d,
                RigSpec::Box { .. } => bail!("the scenario's rig is a box, not a repose rig"),
                RigSpec::Mesh { .. } => {
                    bail!("the scenario's rig is made of meshes, not an analytic repose rig")
                }
            }
        }
        Change::Rig(rig) => apply_rig(s, rig)?,
        Change::FilmRatio(x) => {
            if !(x.is_finite() && (0.0..1.0).contains(x)) {
                bail!("the film ratio must be in [0, 1), got {x}");
            }
            let film: Vec<String> =
                s.templates.iter().filter(|t| is_film(&t.shape)).map(|t| t.name.clone()).collect();
            if film.is_empty() {
                bail!("the scenario has no film template (a `Film` shape)");
            }
            let others: f64 = s
                .factory
                .types
                .iter()
                .filter(|t| !film.contains(&t.template))
                .map(|t| t.ratio)
                .sum();
            let film_types = s.factory.types.iter().filter(|t| film.contains(&t.template)).count();
            if film_types == 0 {
                bail!("the factory makes no film (no type uses template {film:?})");
            }
            let share = x / (1.0 - x) * others / film_types as f64;
            for t in s.factory.types.iter_mut().filter(|t| film.contains(&t.template)) {
                t.ratio = share;
            }
        }
        Change::SizeScale(lo, hi) => {
            positive("the smallest scale", *lo)?;
            if !(hi >= lo && hi.is_finite()) {
                bail!("the largest scale must be at least the smallest, got {lo}–{hi}");
            }
            for_straw_types(s, |t| t.size = SizeSpec::Uniform { min: *lo, max: *hi })?;
        }
        Change::Sieve(classes) => {
            if classes.is_empty() {
                bail!("no sieve classes");
            }
            for (lower, upper, fraction) in classes {
                if !(lower.is_finite() && *lower >= 0.0 && upper > lower && *fraction >= 0.0) {
                    bail!("sieve class ({lower}, {upper}, {fraction}) is not a valid class");
                }
            }
            for_straw_types(s, |t| t.size = SizeSpec::Sieve(classes.clone()))?;
        }
        Change::Count(n) => {
            if *n == 0 {
                bail!("the count must be positive");
            }
            s.factory.count = *n;
        }
        Change::Friction(a, b, v) => pair_mut(s, a, b)?.friction = *v,
        Change::RollingFriction(a, b, v) => pair_mut(s, a, b)?.rolling_friction = *v,
        Change::Restitution(a, b, v) => pair_mut(s, a, b)?.restitution = *v,
        Change::Cohesion(a, b, v) => {
            if !(v.is_finite() && *v >= 0.0) {
                bail!("the cohesion energy density must be ≥ 0, got {v}");
            }
            pair_mut(s, a, b)?.cohesion_energy_density = *v;
            if *v > 0.0 {
                s.law.cohesion = dem_contact::CohesionSpec::Linear;
            }
        }
        Change::Set { path, value } => set_path(s, path, value)?,
    }
    Ok(())
}

fn for_straw_types(
    s: &mut Scenario,
    mut f: impl FnMut(&mut dem_integrator::scenario::TypeSpec),
) -> Result<()> {
    let straws: Vec<String> =
        s.templates.iter().filter(|t| !is_film(&t.shape)).map(|t| t.name.clone()).collect();
    let mut any = false;
    for t in s.factory.types.iter_mut().filter(|t| straws.contains(&t.template)) {
        f(t);
        any = true;
    }
    if !any {
        bail!("the factory makes no straw-like (non-film) particles");
    }
    Ok(())
}

fn apply_rig(s: &mut Scenario, rig: &RigChange) -> Result<()> {
    let RigSpec::Repose { funnel, outlet_height, lifted_cylinder, .. } = &mut s.rig else {
        bail!("the scenario's rig is a box, not a repose rig");
    };
    match rig {
        RigChange::Funnel {
            top_diameter,
            outlet_diameter,
            cone_height,
            outlet_tube_length,
            outlet_height: h,
        } => {
            for (what, v) in [
                ("top_diameter", *top_diameter),
                ("outlet_diameter", *outlet_diameter),
                ("cone_height", *cone_height),
                ("outlet_height", *h),
            ] {
                positive(what, v)?;
            }
            *funnel = Some(FunnelSpec {
                top_diameter: *top_diameter,
                outlet_diameter: *outlet_diameter,
                cone_height: *cone_height,
                outlet_tube_length: *outlet_tube_length,
            });
            *outlet_height = *h;
            *lifted_cylinder = None;
        }
        RigChange::LiftedCylinder { diameter, height, lift_speed } => {
            positive("diameter", *diameter)?;
            positive("height", *height)?;
            positive("lift_speed", *lift_speed)?;
            *funnel = None;
            *lifted_cylinder = Some(CylinderSpec {
                diameter: *diameter,
                height: *height,
                lift_speed: *lift_speed,
            });
            // The factory fills the cylinder: a region inside it, clear of its wall and the plate
            // by the largest particle's half extent.
            let reach = s
                .factory
                .types
                .iter()
                .filter_map(|t| {
                    let template = s.templates.iter().find(|x| x.name == t.template)?;
                    let extent = half_extent(&template.shape);
                    Some(extent * largest_scale(&t.size, 2.0 * extent))
                })
                .fold(0.0, f64::max);
            let radius = 0.5 * diameter - reach;
            if radius <= 0.0 {
                bail!(
                    "a cylinder of {:.1} mm is too narrow for particles {:.1} mm across",
                    diameter * 1e3,
                    2e3 * reach
                );
            }
            s.factory.region = RegionSpec::Cylinder {
                x: 0.0,
                y: 0.0,
                radius,
                z_min: reach + 0.001,
                z_max: (height - reach).max(reach + 0.002),
            };
            s.factory.velocity = (0.0, 0.0, 0.0);
        }
    }
    Ok(())
}

/// Sets the field at `path` (see the module docs) to `value`, through the scenario's value tree.
pub fn set_path(s: &mut Scenario, path: &str, value: &ron::Value) -> Result<()> {
    let mut tree = serde_json::to_value(&*s).context("serialising the scenario")?;
    let new = serde_json::to_value(value)
        .with_context(|| format!("the value {} has no tree form", ron_text(value)))?;
    {
        let segments: Vec<&str> = path.split('.').collect();
        if segments.iter().any(|x| x.is_empty()) {
            bail!("path `{path}` has an empty segment");
        }
        let slot = walk(&mut tree, &segments, path)?;
        *slot = new;
    }
    *s = serde_json::from_value(tree).with_context(|| {
        format!("setting `{path}` to {} does not give a valid scenario", ron_text(value))
    })?;
    Ok(())
}

fn walk<'a>(
    node: &'a mut serde_json::Value,
    segments: &[&str],
    path: &str,
) -> Result<&'a mut serde_json::Value> {
    use serde_json::Value;
    let Some((first, rest)) = segments.split_first() else { return Ok(node) };
    let here = &path[..path.len() - rest.iter().map(|r| r.len() + 1).sum::<usize>()];
    // Step through an externally tagged enum variant (`{"Repose": {...}}`) transparently.
    let variant = matches!(node, Value::Object(map)
        if map.len() == 1
            && !map.contains_key(*first)
            && map.keys().next().is_some_and(|k| k.starts_with(|c: char| c.is_ascii_uppercase())));
    if variant && let Value::Object(map) = node {
        let inner = map.values_mut().next().context("an empty variant")?;
        return walk(inner, segments, path);
    }
    match node {
        Value::Object(map) => {
            if !map.contains_key(*first) {
                let known: Vec<&String> = map.keys().collect();
                bail!(
                    "unknown path `{path}`: no field `{first}` at `{here}`; fields are {known:?}"
                );
            }
            let next = map.get_mut(*first).context("a field vanished")?;
            if next.is_null() && !rest.is_empty() {
                bail!("`{here}` is None in the scenario: set the whole value, not a field of it");
            }
            walk(next, rest, path)
        }
        Value::Array(items) => {
            let index = match first.parse::<usize>() {
                Ok(i) if i < items.len() => i,
                Ok(i) => bail!(
                    "unknown path `{path}`: index {i} at `{here}`, the list has {} elements",
                    items.len()
                ),
                Err(_) => {
                    let named = |v: &Value, key: &str| {
                        v.get(key).and_then(Value::as_str).map(str::to_owned)
                    };
                    let names: Vec<String> = items
                        .iter()
                        .filter_map(|v| {
                            named(v, "name")
                                .or_else(|| named(v, "template"))
                                .or_else(|| Some(format!("{}-{}", named(v, "a")?, named(v, "b")?)))
                        })
                        .collect();
                    let wanted = *first;
                    let pos = items.iter().position(|v| {
                        named(v, "name").as_deref() == Some(wanted)
                            || named(v, "template").as_deref() == Some(wanted)
                            || match (named(v, "a"), named(v, "b")) {
                                (Some(a), Some(b)) => {
                                    wanted == format!("{a}-{b}") || wanted == format!("{b}-{a}")
                                }
                                _ => false,
                            }
                    });
                    match pos {
                        Some(i) => i,
                        None => bail!(
                            "unknown path `{path}`: no element `{first}` in `{here}`; elements are {names:?}"
                        ),
                    }
                }
            };
            walk(&mut items[index], rest, path)
        }
        _ => bail!("unknown path `{path}`: `{here}` is a value, not a structure"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::full;

    fn base() -> Scenario {
        crate::testing::quick_scenario()
    }

    fn value(text: &str) -> ron::Value {
        match ron::from_str(text) {
            Ok(v) => v,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn paths_reach_fields_through_variants_and_names() -> Result<()> {
        let mut s = base();
        set_path(&mut s, "rig.outlet_height", &value("0.1"))?;
        assert!(matches!(s.rig, RigSpec::Repose { outlet_height, .. } if outlet_height == 0.1));
        set_path(&mut s, "templates.straw.shape.balls", &value("5"))?;
        assert!(matches!(s.templates[0].shape, ShapeSpec::Straw { balls: 5, .. }));
        set_path(&mut s, "pairs.steel-stalk.friction", &value("0.8"))?;
        assert_eq!(pair_mut(&mut s, "stalk", "steel")?.friction, 0.8);
        set_path(&mut s, "factory.types.film.ratio", &value("12.0"))?;
        assert_eq!(s.factory.types[1].ratio, 12.0);
        set_path(&mut s, "time.max_time", &value("2.5"))?;
        assert_eq!(s.time.max_time, 2.5);
        Ok(())
    }

    #[test]
    fn unknown_paths_and_bad_values_are_named() {
        let mut s = base();
        let e = full(set_path(&mut s, "rig.outlet_heigth", &value("0.1")).unwrap_err());
        assert!(e.contains("outlet_heigth") && e.contains("outlet_height"), "{e}");
        let e = full(set_path(&mut s, "pairs.stalk-glass.friction", &value("1")).unwrap_err());
        assert!(e.contains("stalk-glass"), "{e}");
        let e = full(set_path(&mut s, "rig.outlet_height", &value("\"high\"")).unwrap_err());
        assert!(e.contains("valid scenario"), "{e}");
        let e = full(
            apply_all(&s, &[Change::Friction("stalk".into(), "glass".into(), 0.1)], "c1")
                .unwrap_err(),
        );
        assert!(e.contains("condition `c1`") && e.contains("glass"), "{e}");
    }

    #[test]
    fn named_changes_change_what_they_say() -> Result<()> {
        let b = base();
        let s = apply_all(&b, &[Change::FilmRatio(0.05)], "f")?;
        let (straw, film) = (s.factory.types[0].ratio, s.factory.types[1].ratio);
        assert_eq!(straw, b.factory.types[0].ratio, "the straws' ratio is kept");
        assert!((film / (film + straw) - 0.05).abs() < 1e-12);
        let s = apply_all(
            &b,
            &[Change::Rig(RigChange::LiftedCylinder {
                diameter: 0.06,
                height: 0.08,
                lift_speed: 0.05,
            })],
            "lc",
        )?;
        assert!(matches!(s.rig, RigSpec::Repose { funnel: None, lifted_cylinder: Some(_), .. }));
        assert!(
            matches!(s.factory.region, RegionSpec::Cylinder { radius, .. } if radius > 0.0 && radius < 0.03)
        );
        let s = apply_all(&b, &[Change::Cohesion("stalk".into(), "stalk".into(), 500.0)], "c")?;
        assert_eq!(s.law.cohesion, dem_contact::CohesionSpec::Linear);
        assert_eq!(apply_all(&b, &[], "none")?, b);
        Ok(())
    }
}
