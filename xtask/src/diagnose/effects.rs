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
//! | `elongation` | aspect factor (–) | 1 | straws `s` times more elongated at equal volume: length × s^⅔, diameter × s^−⅓, balls added to keep the row pitch per diameter |
//! | `polydispersity` | added half-width of the size scale (–) | 0 | every straw type's scale spread widened by this (uniform about its centre; sieve classes' outer bounds moved out) |
//! | `film` | added film share by count (–) | 0 | residual film the model does not know about, added to the condition's share |
//! | `rolling_model` | none (a switch) | base model | the other rolling-resistance model (CDT ↔ EPSD; none → EPSD) |
//! | `wall_friction` | straw–wall static friction (–) | the scenario's | particle–wall friction, plate and funnel alike |
//!
//! The default ranges are documented at [`EffectKind::default_range`]; a diagnosis
//! configuration can narrow or widen them.

use anyhow::{Result, bail};
use dem_contact::{CohesionSpec, RollingSpec};
use dem_integrator::scenario::{Scenario, ShapeSpec, SizeSpec};
use serde::{Deserialize, Serialize};

use super::changes::{is_film, pair_mut};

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
}

impl EffectKind {
    /// Every effect of the library.
    pub const ALL: [Self; 6] = [
        Self::Cohesion,
        Self::Elongation,
        Self::Polydispersity,
        Self::Film,
        Self::RollingModel,
        Self::WallFriction,
    ];

    /// The effect's name in files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cohesion => "cohesion",
            Self::Elongation => "elongation",
            Self::Polydispersity => "polydispersity",
            Self::Film => "film",
            Self::RollingModel => "rolling_model",
            Self::WallFriction => "wall_friction",
        }
    }

    /// The parameter's name and unit, `None` for a switch.
    pub fn parameter(self) -> Option<(&'static str, &'static str)> {
        match self {
            Self::Cohesion => Some(("cohesion_energy_density", "J/m³")),
            Self::Elongation => Some(("aspect_factor", "–")),
            Self::Polydispersity => Some(("added_half_width", "–")),
            Self::Film => Some(("added_film_share", "–")),
            Self::RollingModel => None,
            Self::WallFriction => Some(("wall_friction", "–")),
        }
    }

    /// The default (off, strongest) values of the parameter. `off` of wall friction is `None`:
    /// the scenario's own straw–wall friction. Ranges: cohesion up to 500 J/m³ (on the study's
    /// soft straws, shear modulus 1 MPa, HSCM overlaps are large: 300 J/m³ already raises a
    /// small pile's angle by about 12° and 1000 J/m³ stands it near 58°; 4000 J/m³ blows up);
    /// elongation up to twice the aspect ratio (the study's sieve fraction holds pieces from
    /// 2 to 10 mm); size half-width up to +0.4 (the study scaled straws 0.5–1.5×); film up to
    /// +10 % by count (5× the study's 2 %); wall friction up to 0.9 (dry straw on rough steel).
    pub fn default_range(self) -> (Option<f64>, f64) {
        match self {
            Self::Cohesion => (Some(0.0), 500.0),
            Self::Elongation => (Some(1.0), 2.0),
            Self::Polydispersity => (Some(0.0), 0.4),
            Self::Film => (Some(0.0), 0.10),
            Self::RollingModel => (None, 1.0),
            Self::WallFriction => (None, 0.9),
        }
    }

    /// Parameters the effect adds to a fit, for the score's penalty: a switch counts as one (a
    /// choice made from the data).
    pub fn penalty_parameters(self) -> usize {
        1
    }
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
    /// wall friction is the base scenario's straw–wall friction.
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
            (None, None) => (0.0, 1.0),
        };
        if !(off.is_finite() && max.is_finite()) || off == max {
            bail!("effect {}: the range ({off}, {max}) is empty or not finite", kind.name());
        }
        let effect = Self { kind, off, max };
        // Check that the effect can act on this scenario at all.
        let mut probe = base.clone();
        effect.apply(&mut probe, &targets, max)?;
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

    /// Applies the effect at `value` (a switch is on for any value but `off`). At `off` the
    /// scenario is left untouched.
    pub fn apply(&self, s: &mut Scenario, targets: &Targets, value: f64) -> Result<()> {
        if value == self.off {
            return Ok(());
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
            EffectKind::Elongation => {
                if value <= 0.0 {
                    bail!("aspect factor {value} ≤ 0");
                }
                let mut any = false;
                for t in &mut s.templates {
                    match &mut t.shape {
                        ShapeSpec::Straw { diameter, length, balls } => {
                            let (d0, l0) = (*diameter, *length);
                            let d = d0 * value.powf(-1.0 / 3.0);
                            let l = (l0 * value.powf(2.0 / 3.0)).max(d);
                            // Keep the row's pitch per diameter: (L − d)/(n − 1) ∝ d.
                            if *balls > 1 && l0 > d0 {
                                let pitch = (l0 - d0) / (*balls as f64 - 1.0) / d0;
                                *balls = 1 + ((l - d) / (pitch * d)).round().max(1.0) as usize;
                            }
                            *diameter = d;
                            *length = l;
                            any = true;
                        }
                        ShapeSpec::HollowStraw { diameter, length, .. } => {
                            *diameter *= value.powf(-1.0 / 3.0);
                            *length = (*length * value.powf(2.0 / 3.0)).max(*diameter);
                            any = true;
                        }
                        _ => {}
                    }
                }
                if !any {
                    bail!("elongation needs a Straw or HollowStraw template");
                }
            }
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
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::changes::quick_scenario as base;

    #[test]
    fn off_leaves_the_scenario_untouched_and_on_changes_it() -> Result<()> {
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
    fn elongation_keeps_the_volume_and_the_pitch() -> Result<()> {
        let b = base();
        let targets = Targets::of(&b)?;
        let effect = Effect::resolve(EffectKind::Elongation, None, &b)?;
        let mut s = b.clone();
        effect.apply(&mut s, &targets, 2.0)?;
        let (
            ShapeSpec::Straw { diameter: d0, length: l0, balls: n0 },
            ShapeSpec::Straw { diameter, length, balls },
        ) = (&b.templates[0].shape, &s.templates[0].shape)
        else {
            bail!("not straws");
        };
        assert!((d0 * d0 * l0 - diameter * diameter * length).abs() < 1e-15);
        assert!(((length / diameter) / (l0 / d0) - 2.0).abs() < 1e-12);
        assert!(*balls > *n0);
        Ok(())
    }
}
