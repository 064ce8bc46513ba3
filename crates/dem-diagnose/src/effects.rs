//! The library of candidate unmodelled effects.
//!
//! Each effect is a switchable extension of a scenario with at most one continuous parameter:
//! at its *off* value it leaves the scenario exactly as it was (so that its designed simulations
//! share their effect-off runs with the null model's through the result store), and anywhere
//! else it changes what the effect is about. The particle materials it acts on are read from
//! the scenario: the *straw* material is that of the first non-film template, the *film*
//! template the first `Film` shape, the wall material the rig's.
//!
//! | effect | parameter (SI) | off | what it changes |
//! |---|---|---|---|
//! | `cohesion` | linear cohesion energy density (J/m³) | 0 | moisture: straw–straw and straw–film pairs get `cohesion_energy_density`, the law linear cohesion |
//! | `elongation` | aspect factor (–) | 1 | straws `s` times more elongated at equal volume: length × s^⅔, diameter × s^−⅓, balls added to keep the row pitch per diameter; `s < 1` makes them shorter (see `shortening`) |
//! | `polydispersity` | added half-width of the size scale (–) | 0 | every straw type's scale spread widened by this (uniform about its centre; sieve classes' outer bounds moved out) |
//! | `film` | added film share by count (–) | 0 | residual film the model does not know about, added to the condition's share |
//! | `rolling_model` | none (a switch) | base model | the other rolling-resistance model (CDT ↔ EPSD; none → EPSD) |
//! | `wall_friction` | straw–wall static friction (–) | the scenario's | particle–wall friction, plate and funnel alike |
//! | `shortening` | aspect factor (–) | 1 | `elongation`'s rule towards shorter, thicker straws (default down to 0.7: our 5 × 10 mm straw's aspect 2 to the study's 1.4), balls removed to keep the row pitch (at least 2 balls) |
//! | `hollow` | none (a switch; its on value is the sphere radius over the diameter, default 0.1) | 0 (solid) | every solid `Straw` template becomes a `HollowStraw` tube of the same outer size, spheres of radius 0.1 d, skin 0.2 d (the study's 0.5 mm and 1 mm on 5 mm); **costly**: about 250 spheres per 5 × 10 mm straw instead of 4 |
//! | `film_resolution` | film spheres per side `n` (–) | the scenario's `nx` | every `Film` template becomes `n × n` spheres over the same width, radius width/(2n) (the study: 10 × 10 of 0.5 mm on 10 mm); rounded to an integer ≥ 1 |
//! | `pile_size` | factor on the body count (–) | 1 | `factory.count` × the factor (rounded, ≥ 1) at the same type ratios; `time.max_time` stretched by the same ratio of counts |
//! | `rolling_lever` | none (a switch) | the scenario's lever | `rolling: cdt`'s lever: `body` (EDEM's, the distance to the particle's centre of mass) ↔ `sphere` (the touching element's radius); refused for any other rolling model |
//!
//! The default ranges are documented at [`EffectKind::default_range`]; a diagnosis
//! configuration can narrow or widen them. A configuration that lists no effects tries those
//! of [`EffectKind::by_default`], the library's first six: the five added later are costly
//! (`hollow`, `film_resolution`, `pile_size`), need a particular scenario (`rolling_lever`:
//! `cdt`) or duplicate a rule in the other direction (`shortening`), and are tried when listed.
//!
//! # The effects added for the study's particles
//!
//! They were added to diagnose why the default calibration model (solid four-ball 5 × 10 mm
//! straws scaled 0.8–1.2, films of 2 × 2 spheres, 1000 straws) stands its piles lower than the
//! study's EDEM model (hollow 5 × 7 mm straws of 180 spheres, films of 10 × 10 spheres, 8000
//! straws): each switches one of those differences on and nothing else.
//!
//! - **`shortening`** is `elongation`'s rule with a factor below 1 (either effect accepts a factor
//!   on either side of 1; they are two effects so that one diagnosis can try both directions). The
//!   length must stay at least the diameter: a factor that would make a straw shorter than it is
//!   thick is refused (on a 5 × 7 mm straw, factors below 1/1.4 ≈ 0.714).
//! - **`hollow`** keeps each straw's outer diameter and length and the material's density, so the
//!   straw's mass falls to its shell's (a template's given `mass`, if any, is kept): the study does
//!   not give its straws' density, and the lighter, hollow straw is part of what the effect is. On
//!   the 5 × 10 mm straw the union's volume falls from 160 mm³ (four balls) to 101 mm³ (the shell
//!   of 252 spheres; the study's 5 × 7 mm shell of 180: 71 mm³). Skin and sphere radius scale with
//!   the straw's diameter (skin = 2 × sphere radius: one layer of spheres through the wall, as the
//!   study's). The effect is a switch, not a continuous parameter: the solid straw is not the limit
//!   of any hollow one, so a response surface through "off" and hollow levels would interpolate
//!   across a jump. Its on value (the design's max) is the sphere radius over the diameter:
//!   `range: Some((0.0, 0.1))` is the study's proportion and the default; `0.2` (skin 0.4 d) gives
//!   a coarser, much cheaper shell (49 spheres per 5 × 10 mm straw against 252, 148 mm³); at most
//!   0.25 (the skin then reaches the axis). Cost: the sphere count grows about 60-fold (the quick
//!   scenario's 200 bodies: 49 392 spheres against 800), and a pile's cost goes with it; the time
//!   step hardly moves (`cargo xtask run --check`: set by the film on the steel, 31.7 µs either
//!   way; without film the straws set it, 69 → 58 µs). Use a small base scenario.
//! - **`film_resolution`** rounds its value to the nearest integer and takes at least 1 (so 6.4 is
//!   6 and 0.3 is 1); at most 100. A sheet that is not square keeps its proportion of spheres
//!   (`ny = round(n × ny/nx)`, at least 1) and takes the radius of the smaller cell's half pitch.
//!   The sheet is one sphere thick, so a finer sheet is thinner: at the film's density its mass
//!   goes as 1/n (the 10 × 10 sheet weighs a fifth of the 2 × 2 one), as the study's own sheet is
//!   lighter than ours (52 against 262 mm³). Its smaller spheres set a smaller stable step (the
//!   film on the steel sets it, see `data/calibration/default.scenario.ron`): on the quick scenario
//!   31.7 µs at 2 × 2 and 6.3 µs at 10 × 10, so 10 × 10 costs about five times the run time.
//! - **`pile_size`** scales the count and keeps the types' ratios, the insertion rate (so the pour
//!   lasts longer at the same stream density), the factory region and the rig: a funnel that backs
//!   up or a plate that a bigger pile overflows (a fixed-base pile) is part of the range the user
//!   chooses. `time.max_time` is stretched by the ratio of the counts (never shortened) so that a
//!   longer pour is not cut off; a settled pile ends at its settle criterion, so this changes no
//!   settled run. The cost grows at least as the count.
//! - **`rolling_lever`** flips `cdt`'s lever: EDEM's Standard Rolling Friction uses the distance
//!   from the contact to the particle's centre of mass (`body`, this engine's default since
//!   revision 8); `sphere` is the touching element's own radius (revisions ≤ 7). On elongated
//!   clumps the body lever is mostly the longer one (much longer on a hollow shell of small
//!   spheres). Any other rolling model has no lever: resolving the effect on it is an error.

use crate::error::{Context, Result, bail};
use dem_contact::{CohesionSpec, RollingLever, RollingSpec};
use dem_integrator::scenario::{Scenario, ShapeSpec, SizeSpec};
use serde::{Deserialize, Serialize};

use dem_calibrate::changes::{is_film, pair_mut};

/// The kinds of effect in the library.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EffectKind {
    /// Moisture: linear cohesion between particles.
    Cohesion,
    /// Particle elongation at equal volume (aspect ratio and ball count).
    Elongation,
    /// Size polydispersity: a wider size spread.
    Polydispersity,
    /// Residual film content.
    Film,
    /// The other rolling-resistance model.
    RollingModel,
    /// Particle–wall friction.
    WallFriction,
    /// Shorter, thicker straws at equal volume (elongation's rule with a factor below 1).
    Shortening,
    /// Hollow straws (tubes of small spheres) instead of solid ones.
    Hollow,
    /// The film sheet's spheres per side.
    FilmResolution,
    /// The pile's size: a factor on the number of bodies.
    PileSize,
    /// The lever of the `cdt` rolling model: body ↔ sphere.
    RollingLever,
}

/// Most film spheres per side `film_resolution` accepts (10 000 spheres per sheet).
const MAX_FILM_SPHERES_PER_SIDE: f64 = 100.0;

impl EffectKind {
    /// Every effect of the library.
    pub const ALL: [Self; 11] = [
        Self::Cohesion,
        Self::Elongation,
        Self::Polydispersity,
        Self::Film,
        Self::RollingModel,
        Self::WallFriction,
        Self::Shortening,
        Self::Hollow,
        Self::FilmResolution,
        Self::PileSize,
        Self::RollingLever,
    ];

    /// Whether a diagnosis configuration that lists no effects tries this one: the library's
    /// first six do; the later ones are costly, need a `cdt` scenario or mirror `elongation`
    /// (see the module docs) and are tried only when listed.
    pub fn by_default(self) -> bool {
        !matches!(
            self,
            Self::Shortening
                | Self::Hollow
                | Self::FilmResolution
                | Self::PileSize
                | Self::RollingLever
        )
    }

    /// The effect's name in files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cohesion => "cohesion",
            Self::Elongation => "elongation",
            Self::Polydispersity => "polydispersity",
            Self::Film => "film",
            Self::RollingModel => "rolling_model",
            Self::WallFriction => "wall_friction",
            Self::Shortening => "shortening",
            Self::Hollow => "hollow",
            Self::FilmResolution => "film_resolution",
            Self::PileSize => "pile_size",
            Self::RollingLever => "rolling_lever",
        }
    }

    /// The parameter's name and unit, `None` for a switch.
    pub fn parameter(self) -> Option<(&'static str, &'static str)> {
        match self {
            Self::Cohesion => Some(("cohesion_energy_density", "J/m³")),
            Self::Elongation | Self::Shortening => Some(("aspect_factor", "–")),
            Self::Polydispersity => Some(("added_half_width", "–")),
            Self::Film => Some(("added_film_share", "–")),
            Self::RollingModel | Self::Hollow | Self::RollingLever => None,
            Self::WallFriction => Some(("wall_friction", "–")),
            Self::FilmResolution => Some(("film_spheres_per_side", "–")),
            Self::PileSize => Some(("count_factor", "–")),
        }
    }

    /// The default (off, strongest) values of the parameter. `off` of wall friction and of the
    /// film resolution is `None`: the scenario's own straw–wall friction and film spheres per
    /// side. Ranges: cohesion up to 500 J/m³ (on the study's soft straws, shear modulus 1 MPa,
    /// HSCM overlaps are large: 300 J/m³ already raises a small pile's angle by about 12° and
    /// 1000 J/m³ stands it near 58°; 4000 J/m³ blows up); elongation up to twice the aspect
    /// ratio (the study's sieve fraction holds pieces from 2 to 10 mm); size half-width up to
    /// +0.4 (the study scaled straws 0.5–1.5×); film up to +10 % by count (5× the study's 2 %);
    /// wall friction up to 0.9 (dry straw on rough steel); shortening down to 0.7 of the aspect
    /// ratio (our 5 × 10 mm straws, aspect 2, to the study's 5 × 7 mm, aspect 1.4); hollow on
    /// at spheres of 0.1 × the diameter (the study's 0.5 mm spheres and 1 mm skin on its 5 mm
    /// straw); film resolution up to 10 spheres per side (the study's 10 × 10 sheet of 0.5 mm
    /// spheres); pile size up to 3× the count (towards the study's 8000 straws from our 1000 at
    /// three times the cost; a bigger factor is the user's to afford); the rolling lever
    /// (a switch) has no range.
    pub fn default_range(self) -> (Option<f64>, f64) {
        match self {
            Self::Cohesion => (Some(0.0), 500.0),
            Self::Elongation => (Some(1.0), 2.0),
            Self::Polydispersity => (Some(0.0), 0.4),
            Self::Film => (Some(0.0), 0.10),
            Self::RollingModel => (None, 1.0),
            Self::WallFriction => (None, 0.9),
            Self::Shortening => (Some(1.0), 0.7),
            Self::Hollow => (Some(0.0), 0.1),
            Self::FilmResolution => (None, 10.0),
            Self::PileSize => (Some(1.0), 3.0),
            Self::RollingLever => (None, 1.0),
        }
    }

    /// Parameters the effect adds to a fit, for the score's penalty: a switch counts as one (a
    /// choice made from the data).
    pub fn penalty_parameters(self) -> usize {
        1
    }

    /// The off value a given range must start from, where the effect's meaning fixes it (the
    /// identity of a factor, the solid straw, the scenario's own film); `None`: any off.
    fn required_off(self, base: &Scenario) -> Result<Option<f64>> {
        Ok(match self {
            Self::Shortening | Self::PileSize => Some(1.0),
            Self::Hollow => Some(0.0),
            Self::FilmResolution => Some(film_spheres_per_side(base)?),
            _ => None,
        })
    }
}

/// The first film template's spheres along x, the off value of `film_resolution`.
fn film_spheres_per_side(s: &Scenario) -> Result<f64> {
    s.templates
        .iter()
        .find_map(|t| match t.shape {
            ShapeSpec::Film { nx, .. } => Some(nx as f64),
            _ => None,
        })
        .context("effect film_resolution: the scenario has no Film template to resolve")
}

/// An effect with its parameter range resolved against a base scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Effect {
    /// Which effect.
    pub kind: EffectKind,
    /// The parameter's value that leaves the scenario unchanged.
    pub off: f64,
    /// The strongest value considered (the design's +1 level).
    pub max: f64,
}

/// The materials and templates the effects act on.
#[derive(Clone, Debug)]
pub struct Targets {
    /// Material of the straw-like particles.
    pub straw: String,
    /// Material of the film, if any.
    pub film_material: Option<String>,
    /// The wall material.
    pub wall: String,
}

impl Targets {
    /// Reads the targets from a scenario.
    pub fn of(s: &Scenario) -> Result<Self> {
        let Some(straw) = s.templates.iter().find(|t| !is_film(&t.shape)) else {
            bail!("the scenario has no straw-like (non-film) template for the effects to act on");
        };
        let film_material =
            s.templates.iter().find(|t| is_film(&t.shape)).map(|t| t.material.clone());
        let wall = s.rig.wall_material().to_owned();
        Ok(Self { straw: straw.material.clone(), film_material, wall })
    }
}

impl Effect {
    /// The effect with its range: `range` overrides the default `(off, max)`; the off value of
    /// wall friction is the base scenario's straw–wall friction, that of the film resolution
    /// its first film's spheres per side. `max` may lie below `off` (`elongation` towards
    /// shorter straws). A given range of `shortening`, `pile_size` (off 1), `hollow` (off 0) or
    /// `film_resolution` (off the scenario's own) must start from that off value, and every
    /// effect must change the base scenario at its max.
    pub fn resolve(kind: EffectKind, range: Option<(f64, f64)>, base: &Scenario) -> Result<Self> {
        let targets = Targets::of(base)?;
        let (default_off, default_max) = kind.default_range();
        let (off, max) = match (range, default_off) {
            (Some(r), _) => r,
            (None, Some(off)) => (off, default_max),
            (None, None) if kind == EffectKind::WallFriction => {
                let mut probe = base.clone();
                (pair_mut(&mut probe, &targets.straw, &targets.wall)?.friction, default_max)
            }
            (None, None) if kind == EffectKind::FilmResolution => {
                (film_spheres_per_side(base)?, default_max)
            }
            (None, None) => (0.0, 1.0),
        };
        if !(off.is_finite() && max.is_finite()) || off == max {
            bail!("effect {}: the range ({off}, {max}) is empty or not finite", kind.name());
        }
        if let Some(required) = kind.required_off(base)?
            && off != required
        {
            bail!(
                "effect {}: the range's off value must be {required} (the scenario unchanged), \
                 got ({off}, {max})",
                kind.name()
            );
        }
        let effect = Self { kind, off, max };
        // Check that the effect can act on this scenario at all, and that it does.
        let mut probe = base.clone();
        effect.apply(&mut probe, &targets, max)?;
        if probe == *base {
            bail!("effect {}: at its max {max} it changes nothing in this scenario", kind.name());
        }
        Ok(effect)
    }

    /// Whether the effect has a continuous parameter.
    pub fn has_parameter(&self) -> bool {
        self.kind.parameter().is_some()
    }

    /// The parameter's value at a coded level (−1 = off, +1 = max).
    pub fn actual(&self, coded: f64) -> f64 {
        self.off + 0.5 * (coded + 1.0) * (self.max - self.off)
    }

    /// Applies the effect at `value` (a switch is on for any value but `off`; `hollow` reads
    /// its sphere radius over the diameter from it). At `off` the scenario is left untouched.
    pub fn apply(&self, s: &mut Scenario, targets: &Targets, value: f64) -> Result<()> {
        if value == self.off {
            return Ok(());
        }
        let name = self.kind.name();
        if !value.is_finite() {
            bail!("effect {name}: the value {value} is not finite");
        }
        match self.kind {
            EffectKind::Cohesion => {
                if value < 0.0 {
                    bail!("cohesion energy density {value} < 0");
                }
                pair_mut(s, &targets.straw, &targets.straw)?.cohesion_energy_density = value;
                if let Some(film) = &targets.film_material {
                    pair_mut(s, &targets.straw, film)?.cohesion_energy_density = value;
                }
                s.law.cohesion = if value > 0.0 { CohesionSpec::Linear } else { s.law.cohesion };
            }
            EffectKind::Elongation | EffectKind::Shortening => elongate(s, name, value)?,
            EffectKind::Polydispersity => {
                if value < 0.0 {
                    bail!("added half-width {value} < 0");
                }
                let straws: Vec<String> = s
                    .templates
                    .iter()
                    .filter(|t| !is_film(&t.shape))
                    .map(|t| t.name.clone())
                    .collect();
                for t in s.factory.types.iter_mut().filter(|t| straws.contains(&t.template)) {
                    t.size = match &t.size {
                        SizeSpec::Fixed => SizeSpec::Uniform { min: 1.0 - value, max: 1.0 + value },
                        SizeSpec::Uniform { min, max } => {
                            let (c, h) = (0.5 * (min + max), 0.5 * (max - min));
                            SizeSpec::Uniform { min: c - h - value, max: c + h + value }
                        }
                        SizeSpec::Sieve(classes) => {
                            let mut classes = classes.clone();
                            if let Some(first) = classes.first_mut() {
                                first.0 *= 1.0 - value;
                            }
                            if let Some(last) = classes.last_mut() {
                                last.1 *= 1.0 + value;
                            }
                            SizeSpec::Sieve(classes)
                        }
                    };
                    if let SizeSpec::Uniform { min, .. } = t.size
                        && min <= 0.05
                    {
                        bail!("size spread +{value} leaves a scale of {min:.2}: too wide");
                    }
                }
            }
            EffectKind::Film => {
                if !(0.0..0.9).contains(&value) {
                    bail!("added film share {value} is outside [0, 0.9)");
                }
                let film: Vec<String> = s
                    .templates
                    .iter()
                    .filter(|t| is_film(&t.shape))
                    .map(|t| t.name.clone())
                    .collect();
                if film.is_empty() {
                    bail!("the film effect needs a Film template in the scenario");
                }
                let total: f64 = s.factory.types.iter().map(|t| t.ratio).sum();
                let film_now: f64 = s
                    .factory
                    .types
                    .iter()
                    .filter(|t| film.contains(&t.template))
                    .map(|t| t.ratio)
                    .sum();
                let film_types =
                    s.factory.types.iter().filter(|t| film.contains(&t.template)).count();
                if film_types == 0 {
                    bail!("the factory makes no film");
                }
                let share = (film_now / total + value).min(0.95);
                let others = total - film_now;
                let ratio = share / (1.0 - share) * others / film_types as f64;
                for t in s.factory.types.iter_mut().filter(|t| film.contains(&t.template)) {
                    t.ratio = ratio;
                }
            }
            EffectKind::RollingModel => {
                s.law.rolling = match s.law.rolling {
                    RollingSpec::Epsd | RollingSpec::Epsd2 => RollingSpec::Cdt,
                    RollingSpec::Cdt | RollingSpec::None => RollingSpec::Epsd,
                };
                // The lever is a setting of cdt alone (EDEM's body lever when switching to it).
                s.law.rolling_lever = dem_contact::RollingLever::Body;
            }
            EffectKind::WallFriction => {
                if !(0.0..=2.0).contains(&value) {
                    bail!("wall friction {value} is outside [0, 2]");
                }
                pair_mut(s, &targets.straw, &targets.wall)?.friction = value;
            }
            EffectKind::Hollow => hollow(s, value)?,
            EffectKind::FilmResolution => film_resolution(s, value)?,
            EffectKind::PileSize => pile_size(s, value)?,
            EffectKind::RollingLever => {
                if s.law.rolling != RollingSpec::Cdt {
                    bail!(
                        "effect rolling_lever: the field `law.rolling` is `{}`, and only `cdt` \
                         has a lever (body or sphere) to switch",
                        s.law.rolling.name()
                    );
                }
                s.law.rolling_lever = match s.law.rolling_lever {
                    RollingLever::Body => RollingLever::Sphere,
                    RollingLever::Sphere => RollingLever::Body,
                };
            }
        }
        Ok(())
    }
}

/// `elongation` and `shortening`: every straw `s` times as elongated at equal volume.
fn elongate(s: &mut Scenario, name: &str, factor: f64) -> Result<()> {
    if factor <= 0.0 {
        bail!("effect {name}: aspect factor {factor} ≤ 0");
    }
    let mut any = false;
    for t in &mut s.templates {
        match &mut t.shape {
            ShapeSpec::Straw { diameter, length, balls } => {
                let (d0, l0) = (*diameter, *length);
                let (d, l) = elongated(name, &t.name, d0, l0, factor)?;
                // Keep the row's pitch per diameter: (L − d)/(n − 1) ∝ d; at least two balls.
                if *balls > 1 && l0 > d0 {
                    let pitch = (l0 - d0) / (*balls as f64 - 1.0) / d0;
                    *balls = 1 + ((l - d) / (pitch * d)).round().max(1.0) as usize;
                }
                *diameter = d;
                *length = l;
                any = true;
            }
            ShapeSpec::HollowStraw { diameter, length, skin, sphere_radius } => {
                let (d, l) = elongated(name, &t.name, *diameter, *length, factor)?;
                dem_geometry::shapes::hollow_straw(d, l, *skin, *sphere_radius).map_err(|e| {
                    crate::error::invalid!("effect {name}: hollow template `{}`: {e}", t.name)
                })?;
                *diameter = d;
                *length = l;
                any = true;
            }
            _ => {}
        }
    }
    if !any {
        bail!("effect {name} needs a Straw or HollowStraw template");
    }
    Ok(())
}

/// `hollow`: every solid straw a tube of spheres of `ratio` × its diameter, skin twice that.
/// A straw's diameter and length made `factor` times more elongated at equal volume (`d ×
/// factor^−⅓`, `l × factor^⅔`), for solid and hollow straws alike; refused when the straw would be
/// shorter than it is thick.
fn elongated(name: &str, template: &str, d0: f64, l0: f64, factor: f64) -> Result<(f64, f64)> {
    let d = d0 * factor.powf(-1.0 / 3.0);
    let l = l0 * factor.powf(2.0 / 3.0);
    if l < d {
        bail!(
            "effect {name}: aspect factor {factor} makes template `{template}` ({:.2} × {:.2} mm) \
             {:.2} mm long at {:.2} mm thick: a straw must be at least as long as its diameter \
             (factor ≥ {:.3})",
            d0 * 1e3,
            l0 * 1e3,
            l * 1e3,
            d * 1e3,
            d0 / l0
        );
    }
    Ok((d, l))
}

fn hollow(s: &mut Scenario, ratio: f64) -> Result<()> {
    if !(ratio > 0.0 && ratio <= 0.25) {
        bail!(
            "effect hollow: the on value {ratio} (sphere radius over the straw's diameter) must lie \
             in (0, 0.25]: the skin, twice the sphere radius, cannot pass the axis"
        );
    }
    let mut any = false;
    for t in &mut s.templates {
        if let ShapeSpec::Straw { diameter, length, .. } = t.shape {
            let sphere_radius = ratio * diameter;
            let skin = 2.0 * sphere_radius;
            dem_geometry::shapes::hollow_straw(diameter, length, skin, sphere_radius).map_err(
                |e| {
                    crate::error::invalid!(
                        "effect hollow: template `{}` cannot be hollow: {e}",
                        t.name
                    )
                },
            )?;
            t.shape = ShapeSpec::HollowStraw { diameter, length, skin, sphere_radius };
            any = true;
        }
    }
    if !any {
        bail!("effect hollow needs a solid Straw template");
    }
    Ok(())
}

/// `film_resolution`: every film sheet `n × n` spheres over its width.
fn film_resolution(s: &mut Scenario, value: f64) -> Result<()> {
    if !(value > 0.0 && value <= MAX_FILM_SPHERES_PER_SIDE) {
        bail!(
            "effect film_resolution: {value} spheres per side is outside (0, \
             {MAX_FILM_SPHERES_PER_SIDE}]"
        );
    }
    let n = value.round().max(1.0) as usize;
    let mut any = false;
    for t in &mut s.templates {
        if let ShapeSpec::Film { width_x, width_y, nx, ny, sphere_radius } = &mut t.shape {
            let new_ny = ((n as f64 * *ny as f64 / (*nx).max(1) as f64).round() as usize).max(1);
            *sphere_radius = (*width_x / (2.0 * n as f64)).min(*width_y / (2.0 * new_ny as f64));
            *nx = n;
            *ny = new_ny;
            dem_geometry::shapes::film_sheet(*width_x, *width_y, *nx, *ny, *sphere_radius)
                .map_err(|e| {
                    crate::error::invalid!("effect film_resolution: template `{}`: {e}", t.name)
                })?;
            any = true;
        }
    }
    if !any {
        bail!("effect film_resolution needs a Film template");
    }
    Ok(())
}

/// `pile_size`: `factory.count` × `factor`, `time.max_time` stretched with it.
fn pile_size(s: &mut Scenario, factor: f64) -> Result<()> {
    if factor <= 0.0 {
        bail!("effect pile_size: the count factor {factor} must be positive");
    }
    let before = s.factory.count;
    if before == 0 {
        bail!("effect pile_size: the field `factory.count` is 0, so there is no pile to scale");
    }
    let after = (before as f64 * factor).round();
    if after > u32::MAX as f64 {
        bail!(
            "effect pile_size: factor {factor} makes `factory.count` {after:.0} from {before}: too \
             many bodies"
        );
    }
    let after = (after as u64).max(1);
    s.factory.count = after;
    if after > before {
        s.time.max_time *= after as f64 / before as f64;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mock::TestResult;

    /// The quick-profile base scenario (`data/calibration/quick.scenario.ron`).
    fn base() -> Scenario {
        let path =
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/calibration/quick.scenario.ron");
        match dem_integrator::scenario::LoadedScenario::from_file(std::path::Path::new(path)) {
            Ok(l) => l.scenario,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn off_leaves_the_scenario_untouched_and_on_changes_it() -> TestResult<()> {
        let b = base();
        let targets = Targets::of(&b)?;
        for kind in EffectKind::ALL {
            let effect = Effect::resolve(kind, None, &b)?;
            let mut s = b.clone();
            effect.apply(&mut s, &targets, effect.off)?;
            assert_eq!(s, b, "{} at off", kind.name());
            effect.apply(&mut s, &targets, effect.max)?;
            assert_ne!(s, b, "{} at max", kind.name());
        }
        Ok(())
    }

    #[test]
    fn names_are_the_serde_names_and_the_default_set_is_the_first_six() -> TestResult<()> {
        for kind in EffectKind::ALL {
            assert_eq!(ron::to_string(&kind)?, kind.name());
            assert_eq!(ron::from_str::<EffectKind>(kind.name())?, kind);
            assert_eq!(kind.penalty_parameters(), 1);
        }
        let default: Vec<EffectKind> =
            EffectKind::ALL.into_iter().filter(|k| k.by_default()).collect();
        assert_eq!(default, EffectKind::ALL[..6]);
        Ok(())
    }

    /// The first template's straw `(diameter, length, balls)`.
    fn straw(s: &Scenario) -> TestResult<(f64, f64, usize)> {
        match s.templates[0].shape {
            ShapeSpec::Straw { diameter, length, balls } => Ok((diameter, length, balls)),
            _ => bail!("not a straw"),
        }
    }

    #[test]
    fn elongation_keeps_the_volume_and_the_pitch() -> TestResult<()> {
        let b = base();
        let targets = Targets::of(&b)?;
        let effect = Effect::resolve(EffectKind::Elongation, None, &b)?;
        let mut s = b.clone();
        effect.apply(&mut s, &targets, 2.0)?;
        let ((d0, l0, n0), (diameter, length, balls)) = (straw(&b)?, straw(&s)?);
        assert!((d0 * d0 * l0 - diameter * diameter * length).abs() < 1e-15);
        assert!(((length / diameter) / (l0 / d0) - 2.0).abs() < 1e-12);
        assert!(balls > n0);
        Ok(())
    }

    #[test]
    fn shortening_and_elongation_below_one_shorten_at_equal_volume() -> TestResult<()> {
        let b = base();
        let targets = Targets::of(&b)?;
        let (d0, l0, _) = straw(&b)?;
        let shortening = Effect::resolve(EffectKind::Shortening, None, &b)?;
        assert_eq!((shortening.off, shortening.max), (1.0, 0.7));
        let elongation = Effect::resolve(EffectKind::Elongation, Some((1.0, 0.7)), &b)?;
        for effect in [shortening, elongation] {
            let mut s = b.clone();
            effect.apply(&mut s, &targets, effect.max)?;
            let (d, l, balls) = straw(&s)?;
            assert!((d0 * d0 * l0 - d * d * l).abs() < 1e-15, "{:?}", effect.kind);
            assert!(((l / d) / (l0 / d0) - 0.7).abs() < 1e-12, "{:?}", effect.kind);
            // 5 × 10 mm, 4 balls → 5.63 × 7.88 mm: the row pitch per diameter keeps 2 balls.
            assert_eq!(balls, 2);
            assert!(d > d0 && l < l0);
        }
        // Shorter than thick is refused, naming the effect and the template.
        let too_short = Effect::resolve(EffectKind::Shortening, Some((1.0, 0.4)), &b);
        let message = dem_calibrate::error::chain(&too_short.err().context("0.4 was accepted")?);
        assert!(message.contains("shortening") && message.contains("`straw`"), "{message}");
        // A range must start at the unchanged straw.
        assert!(Effect::resolve(EffectKind::Shortening, Some((0.9, 0.7)), &b).is_err());
        Ok(())
    }

    #[test]
    fn hollow_makes_tubes_of_the_studys_proportions() -> TestResult<()> {
        let b = base();
        let targets = Targets::of(&b)?;
        let effect = Effect::resolve(EffectKind::Hollow, None, &b)?;
        assert!(!effect.has_parameter());
        let mut s = b.clone();
        effect.apply(&mut s, &targets, effect.max)?;
        let (d0, l0, _) = straw(&b)?;
        let ShapeSpec::HollowStraw { diameter, length, skin, sphere_radius } = s.templates[0].shape
        else {
            bail!("not hollow");
        };
        assert_eq!((diameter, length), (d0, l0));
        assert!((skin - d0 / 5.0).abs() < 1e-15 && (sphere_radius - d0 / 10.0).abs() < 1e-15);
        // 14 rings of 18 spheres on the 5 × 10 mm straw (the study's 5 × 7 mm: 180).
        let spheres = dem_geometry::shapes::hollow_straw(diameter, length, skin, sphere_radius)?;
        assert_eq!(spheres.len(), 252);
        // The film and everything else untouched.
        assert_eq!(s.templates[1], b.templates[1]);
        assert_eq!((&s.materials, &s.factory), (&b.materials, &b.factory));
        // Off is the solid straw; the on value cannot pass the axis.
        assert!(Effect::resolve(EffectKind::Hollow, Some((0.1, 0.2)), &b).is_err());
        let wide = Effect::resolve(EffectKind::Hollow, Some((0.0, 0.3)), &b);
        assert!(
            dem_calibrate::error::chain(&wide.err().context("0.3 was accepted")?)
                .contains("hollow")
        );
        Ok(())
    }

    #[test]
    fn film_resolution_refines_the_sheet_over_its_width() -> TestResult<()> {
        let b = base();
        let targets = Targets::of(&b)?;
        let effect = Effect::resolve(EffectKind::FilmResolution, None, &b)?;
        assert_eq!((effect.off, effect.max), (2.0, 10.0));
        let film = |s: &Scenario| -> Result<_> {
            match s.templates[1].shape {
                ShapeSpec::Film { width_x, width_y, nx, ny, sphere_radius } => {
                    Ok((width_x, width_y, nx, ny, sphere_radius))
                }
                _ => bail!("not a film"),
            }
        };
        let (w, wy, _, _, _) = film(&b)?;
        assert_eq!(w, wy);
        for (value, n) in [(10.0, 10), (6.4, 6), (0.3, 1)] {
            let mut s = b.clone();
            effect.apply(&mut s, &targets, value)?;
            let (width_x, width_y, nx, ny, r) = film(&s)?;
            assert_eq!((width_x, width_y, nx, ny), (w, w, n, n), "{value}");
            assert_eq!(r, w / (2.0 * n as f64), "{value}");
            assert_eq!(s.templates[0], b.templates[0]);
        }
        // At 10: 100 spheres of width/20 (the study's 10 × 10 mm sheet of 0.5 mm).
        let mut s = b.clone();
        effect.apply(&mut s, &targets, 10.0)?;
        let (width_x, width_y, nx, ny, r) = film(&s)?;
        let sheet = dem_geometry::shapes::film_sheet(width_x, width_y, nx, ny, r)?;
        assert_eq!(sheet.len(), 100);
        assert!((r - 0.5e-3).abs() < 1e-15);
        // A given range starts at the scenario's own sheet; no film, no effect.
        assert!(Effect::resolve(EffectKind::FilmResolution, Some((4.0, 10.0)), &b).is_err());
        assert!(effect.apply(&mut b.clone(), &targets, 1000.0).is_err());
        let mut no_film = b.clone();
        no_film.templates.retain(|t| !is_film(&t.shape));
        no_film.factory.types.retain(|t| t.template != "film");
        let refused = Effect::resolve(EffectKind::FilmResolution, None, &no_film);
        let message = dem_calibrate::error::chain(&refused.err().context("no film was accepted")?);
        assert!(message.contains("film_resolution"), "{message}");
        Ok(())
    }

    #[test]
    fn pile_size_scales_the_count_at_the_same_ratios() -> TestResult<()> {
        let b = base();
        let targets = Targets::of(&b)?;
        let effect = Effect::resolve(EffectKind::PileSize, None, &b)?;
        assert_eq!((effect.off, effect.max), (1.0, 3.0));
        let mut s = b.clone();
        effect.apply(&mut s, &targets, 2.0)?;
        assert_eq!(s.factory.count, 2 * b.factory.count);
        assert_eq!(s.factory.types, b.factory.types);
        assert_eq!(s.time.max_time, 2.0 * b.time.max_time);
        // Rounded, at least one body; a smaller pile keeps the time budget.
        let mut s = b.clone();
        effect.apply(&mut s, &targets, 1e-6)?;
        assert_eq!((s.factory.count, s.time.max_time), (1, b.time.max_time));
        let mut s = b.clone();
        effect.apply(&mut s, &targets, 1.504)?;
        assert_eq!(s.factory.count, 301);
        assert!(effect.apply(&mut b.clone(), &targets, -1.0).is_err());
        assert!(effect.apply(&mut b.clone(), &targets, 1e30).is_err());
        Ok(())
    }

    #[test]
    fn rolling_lever_flips_body_and_sphere_and_needs_cdt() -> TestResult<()> {
        let b = base();
        assert_eq!((b.law.rolling, b.law.rolling_lever), (RollingSpec::Cdt, RollingLever::Body));
        let targets = Targets::of(&b)?;
        let effect = Effect::resolve(EffectKind::RollingLever, None, &b)?;
        assert!(!effect.has_parameter());
        let mut s = b.clone();
        effect.apply(&mut s, &targets, effect.max)?;
        assert_eq!(s.law.rolling_lever, RollingLever::Sphere);
        let mut back = s.clone();
        Effect::resolve(EffectKind::RollingLever, None, &s)?.apply(&mut back, &targets, 1.0)?;
        assert_eq!(back, b);
        for rolling in [RollingSpec::Epsd, RollingSpec::Epsd2, RollingSpec::None] {
            let mut other = b.clone();
            other.law.rolling = rolling;
            let refused = Effect::resolve(EffectKind::RollingLever, None, &other);
            let message =
                dem_calibrate::error::chain(&refused.err().context("a non-cdt law was accepted")?);
            assert!(message.contains("rolling_lever") && message.contains("cdt"), "{message}");
        }
        Ok(())
    }
}
