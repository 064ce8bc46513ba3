//! Reading a scenario: [`LoadedScenario`], its parsing, the checks of its names and values,
//! and the positions its errors point at.

use std::path::{Path, PathBuf};

use super::schema::{RegionSpec, RigSpec, Scenario, ShapeSpec, SizeSpec};
use super::spans::{Step, line_column, locate, ron_offset};
use crate::EngineError;

/// A scenario with the text and path it came from (for error positions and relative paths).
#[derive(Clone, Debug)]
pub struct LoadedScenario {
    /// The scenario.
    pub scenario: Scenario,
    /// Its source text.
    pub text: String,
    /// Its path (or `<input>`).
    pub path: String,
    /// Directory relative paths are resolved from.
    pub base_dir: PathBuf,
}

impl LoadedScenario {
    /// Parses scenario text (`path` names it in errors).
    ///
    /// # Errors
    /// [`EngineError::Scenario`] with the line and column of a syntax error, an unknown field, a
    /// wrong type, or a name that does not resolve.
    pub fn parse(text: &str, path: &str, base_dir: &Path) -> Result<Self, EngineError> {
        // A byte-order mark (some Windows editors write one) is not part of the scenario.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let options = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
        let scenario: Scenario = options.from_str(text).map_err(|e| EngineError::Scenario {
            path: path.to_owned(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        let loaded = Self {
            scenario,
            text: text.to_owned(),
            path: path.to_owned(),
            base_dir: base_dir.to_owned(),
        };
        loaded.check_names()?;
        loaded.check_values()?;
        Ok(loaded)
    }

    /// Reads and parses a scenario file.
    ///
    /// # Errors
    /// [`EngineError::Io`] if unreadable, otherwise as [`LoadedScenario::parse`].
    pub fn from_file(path: &Path) -> Result<Self, EngineError> {
        let text = std::fs::read_to_string(path).map_err(|e| EngineError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::parse(&text, &path.display().to_string(), &base)
    }

    /// The scenario as a file that stands alone anywhere: relative template paths
    /// (`Csv { path }`) and mesh paths of a [`RigSpec::Mesh`] rig resolved against the directory
    /// it was read from.
    pub fn standalone(&self) -> Scenario {
        let mut s = self.scenario.clone();
        let resolve = |path: &mut String| {
            if Path::new(path.as_str()).is_relative() {
                *path = self.base_dir.join(path.as_str()).display().to_string();
            }
        };
        for template in &mut s.templates {
            if let ShapeSpec::Csv { path } = &mut template.shape {
                resolve(path);
            }
        }
        if let RigSpec::Mesh { meshes, .. } = &mut s.rig {
            for part in meshes {
                resolve(&mut part.path);
            }
        }
        s
    }

    /// An error at the first mention of `needle`.
    pub fn error_at(&self, needle: &str, message: impl Into<String>) -> EngineError {
        let (line, column) = locate(&self.text, needle);
        EngineError::Scenario { path: self.path.clone(), line, column, message: message.into() }
    }

    /// An error at byte `offset` of the text, by its line and column.
    pub(super) fn error_at_offset(&self, offset: usize, message: impl Into<String>) -> EngineError {
        let (line, column) = line_column(&self.text, offset);
        EngineError::Scenario { path: self.path.clone(), line, column, message: message.into() }
    }

    /// Byte offset of the value at `steps` from the file's top-level struct (fields by name, list
    /// elements by index): where the last field's name is written (a list element's start), as
    /// deep as the text can be followed; `None` if not even the first step is found.
    fn value_offset(&self, steps: &[Step<'_>]) -> Option<usize> {
        ron_offset(&self.text, steps)
    }

    /// An error at the value at `steps` (see [`LoadedScenario::value_offset`]); where the text
    /// cannot be followed, at the first mention of the last field's name.
    pub(super) fn error_at_value(
        &self,
        steps: &[Step<'_>],
        message: impl Into<String>,
    ) -> EngineError {
        match self.value_offset(steps) {
            Some(offset) => self.error_at_offset(offset, message),
            None => {
                let last = steps.iter().rev().find_map(|s| match s {
                    Step::Field(key) | Step::Key(key) => Some(*key),
                    Step::Item(_) => None,
                });
                self.error_at(last.unwrap_or(""), message)
            }
        }
    }

    /// Checks every number of the scenario that the engine cannot work with, each error at the
    /// value's line and column and naming its field: materials (density, moduli, Poisson's
    /// ratio, yield strength), the factory (count, rate, batch, start, interval, velocity, the
    /// region, ratios), time control and outputs. What depends on the built templates (a region
    /// too small for the bodies) and on the law (pair coefficients) is checked by [`build`].
    ///
    /// # Errors
    /// [`EngineError::Scenario`] for the first value out of range.
    ///
    /// [`build`]: fn@super::build
    pub fn check_values(&self) -> Result<(), EngineError> {
        use Step::{Field, Item};
        let s = &self.scenario;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        for (k, m) in s.materials.iter().enumerate() {
            let at = |field: &'static str, message: String| {
                self.error_at_value(&[Field("materials"), Item(k), Field(field)], message)
            };
            let name = &m.name;
            if !positive(m.density) {
                return Err(at(
                    "density",
                    format!(
                        "material `{name}` density: {} must be positive and finite (kg/m³)",
                        m.density
                    ),
                ));
            }
            for (field, value) in
                [("youngs_modulus", m.youngs_modulus), ("shear_modulus", m.shear_modulus)]
            {
                if let Some(value) = value
                    && !positive(value)
                {
                    return Err(at(
                        field,
                        format!(
                            "material `{name}` {field}: {value} must be positive and finite (Pa)"
                        ),
                    ));
                }
            }
            if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
                return Err(at(
                    "poisson_ratio",
                    format!(
                        "material `{name}` poisson_ratio: {} must lie in (-1, 0.5)",
                        m.poisson_ratio
                    ),
                ));
            }
            if let Some(y) = m.yield_strength
                && !positive(y)
            {
                return Err(at(
                    "yield_strength",
                    format!(
                        "material `{name}` yield_strength: {y} must be positive and finite (Pa)"
                    ),
                ));
            }
        }
        let f = &s.factory;
        let factory = |steps: &[Step<'_>], message: String| {
            let mut path = vec![Field("factory")];
            path.extend_from_slice(steps);
            self.error_at_value(&path, message)
        };
        if f.count == 0 {
            return Err(factory(
                &[Field("count")],
                "factory count: 0 bodies inserts nothing; give at least 1".into(),
            ));
        }
        if f.batch.is_some() && f.rate.is_some() {
            return Err(factory(
                &[Field("batch")],
                "factory: give either `rate` (bodies per second) or `batch` (bodies per event), not both".into(),
            ));
        }
        if f.batch == Some(0) {
            return Err(factory(
                &[Field("batch")],
                "factory: `batch: Some(0)` inserts nothing".into(),
            ));
        }
        if let Some(rate) = f.rate
            && !positive(rate)
        {
            return Err(factory(
                &[Field("rate")],
                format!("factory rate: {rate} bodies per second must be positive and finite"),
            ));
        }
        if !positive(f.interval) {
            return Err(factory(
                &[Field("interval")],
                format!("factory interval: {} s must be positive and finite", f.interval),
            ));
        }
        if !(f.start.is_finite() && f.start >= 0.0) {
            return Err(factory(
                &[Field("start")],
                format!("factory start: {} s must be finite and not negative", f.start),
            ));
        }
        if f.start >= s.time.max_time && s.time.max_time > 0.0 {
            return Err(factory(
                &[Field("start")],
                format!(
                    "factory start: {} s is not before time max_time {} s, so nothing would be \
                     inserted",
                    f.start, s.time.max_time
                ),
            ));
        }
        let (vx, vy, vz) = f.velocity;
        if !(vx.is_finite() && vy.is_finite() && vz.is_finite()) {
            return Err(factory(
                &[Field("velocity")],
                format!("factory velocity: ({vx}, {vy}, {vz}) must be finite (m/s)"),
            ));
        }
        if let Some(problem) = f.region.to_region().problem() {
            return Err(factory(&[Field("region")], format!("factory region: {problem}")));
        }
        if f.types.is_empty() {
            return Err(factory(
                &[Field("types")],
                "factory types: give at least one particle type".into(),
            ));
        }
        for (k, ty) in f.types.iter().enumerate() {
            if !positive(ty.ratio) {
                return Err(factory(
                    &[Field("types"), Item(k), Field("ratio")],
                    format!(
                        "factory type `{}` ratio: {} must be positive and finite",
                        ty.template, ty.ratio
                    ),
                ));
            }
            if let SizeSpec::Uniform { min, max } = ty.size
                && !(positive(min) && positive(max) && min <= max)
            {
                return Err(factory(
                    &[Field("types"), Item(k), Field("size")],
                    format!(
                        "factory type `{}` size: Uniform min {min} and max {max} must be positive \
                         and finite, min not above max",
                        ty.template
                    ),
                ));
            }
        }
        let t = &s.time;
        let time = |field: &'static str, message: String| {
            self.error_at_value(&[Field("time"), Field(field)], message)
        };
        if !positive(t.max_time) {
            return Err(time(
                "max_time",
                format!("time max_time: {} s must be positive and finite", t.max_time),
            ));
        }
        if let Some(dt) = t.time_step
            && !positive(dt)
        {
            return Err(time(
                "time_step",
                format!("time time_step: {dt} s must be positive and finite"),
            ));
        }
        if !(t.safety_factor > 0.0 && t.safety_factor <= 1.0) {
            return Err(time(
                "safety_factor",
                format!(
                    "time safety_factor: {} must lie in (0, 1] (a fraction of the critical step)",
                    t.safety_factor
                ),
            ));
        }
        if let Some(skin) = t.skin
            && !positive(skin)
        {
            return Err(time("skin", format!("time skin: {skin} m must be positive and finite")));
        }
        if !positive(t.settle_speed) {
            return Err(time(
                "settle_speed",
                format!("time settle_speed: {} m/s must be positive and finite", t.settle_speed),
            ));
        }
        if !(t.settle_duration.is_finite() && t.settle_duration >= 0.0) {
            return Err(time(
                "settle_duration",
                format!(
                    "time settle_duration: {} s must be finite and not negative",
                    t.settle_duration
                ),
            ));
        }
        if !positive(t.check_interval) {
            return Err(time(
                "check_interval",
                format!("time check_interval: {} s must be positive and finite", t.check_interval),
            ));
        }
        if !(t.global_damping.is_finite() && t.global_damping >= 0.0) {
            return Err(time(
                "global_damping",
                format!(
                    "time global_damping: {} 1/s must be finite and not negative",
                    t.global_damping
                ),
            ));
        }
        if let Some(empty) = &t.settle_empty {
            let message = match empty {
                RegionSpec::Disc { .. } => {
                    Some("a Disc holds no volume: give a Box or a Cylinder".to_owned())
                }
                other => other.to_region().problem(),
            };
            if let Some(message) = message {
                return Err(time("settle_empty", format!("time settle_empty: {message}")));
            }
        }
        let o = &s.outputs;
        let output = |field: &'static str, message: String| {
            self.error_at_value(&[Field("outputs"), Field(field)], message)
        };
        for (field, value) in
            [("vtu_interval", o.vtu_interval), ("checkpoint_interval", o.checkpoint_interval)]
        {
            if let Some(value) = value
                && !positive(value)
            {
                return Err(output(
                    field,
                    format!(
                        "outputs {field}: {value} s must be positive and finite (leave it out for \
                         none)"
                    ),
                ));
            }
        }
        if o.profile_bins == 0 {
            return Err(output(
                "profile_bins",
                "outputs profile_bins: 0 radial bins hold no profile; give at least 1".into(),
            ));
        }
        if o.azimuths == 0 {
            return Err(output(
                "azimuths",
                "outputs azimuths: 0 sectors hold no profile; give at least 1".into(),
            ));
        }
        Ok(())
    }

    /// Where a law's complaint about the pair of materials `a` and `b` belongs: a material
    /// property (density, modulus, Poisson's ratio, yield strength) at that field of the first
    /// of the two materials whose value it is, anything else at the pair's entry in `pairs`.
    pub(super) fn param_steps(
        &self,
        a: &str,
        b: &str,
        source: &dem_contact::ParamError,
    ) -> Vec<Step<'static>> {
        let s = &self.scenario;
        if let dem_contact::ParamError::OutOfRange { parameter, value, .. } = source {
            let field: Option<&'static str> = match *parameter {
                "density" => Some("density"),
                "poisson_ratio" | "poisson" => Some("poisson_ratio"),
                "yield_strength" => Some("yield_strength"),
                "youngs_modulus" | "youngs" | "shear_modulus" => Some("youngs_modulus"),
                _ => None,
            };
            if let Some(field) = field {
                let owner = [a, b].into_iter().find_map(|name| {
                    let k = s.materials.iter().position(|m| m.name == name)?;
                    let m = &s.materials[k];
                    let own = match field {
                        "density" => m.density,
                        "poisson_ratio" => m.poisson_ratio,
                        "yield_strength" => m.yield_strength.unwrap_or(f64::NAN),
                        _ => m.youngs_modulus.or(m.shear_modulus).unwrap_or(f64::NAN),
                    };
                    (own == *value || (own.is_nan() && value.is_nan())).then_some(k)
                });
                if let Some(k) = owner {
                    let field = match field {
                        "youngs_modulus" if s.materials[k].youngs_modulus.is_none() => {
                            "shear_modulus"
                        }
                        other => other,
                    };
                    return vec![Step::Field("materials"), Step::Item(k), Step::Field(field)];
                }
            }
        }
        match s.pairs.iter().position(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a)) {
            Some(k) => vec![Step::Field("pairs"), Step::Item(k)],
            None => vec![Step::Field("pairs")],
        }
    }

    pub(super) fn material_index(&self, name: &str, field: &str) -> Result<u16, EngineError> {
        self.scenario.materials.iter().position(|m| m.name == name).map(|k| k as u16).ok_or_else(
            || {
                let known: Vec<&str> =
                    self.scenario.materials.iter().map(|m| m.name.as_str()).collect();
                self.error_at(
                    &format!("\"{name}\""),
                    format!("{field}: unknown material `{name}`; materials are {known:?}"),
                )
            },
        )
    }

    pub(super) fn template_index(&self, name: &str) -> Result<usize, EngineError> {
        self.scenario.templates.iter().position(|t| t.name == name).ok_or_else(|| {
            let known: Vec<&str> =
                self.scenario.templates.iter().map(|t| t.name.as_str()).collect();
            self.error_at(
                &format!("\"{name}\""),
                format!("factory type: unknown template `{name}`; templates are {known:?}"),
            )
        })
    }

    /// Checks that every name resolves and every pair that can touch has coefficients.
    fn check_names(&self) -> Result<(), EngineError> {
        let s = &self.scenario;
        for (k, m) in s.materials.iter().enumerate() {
            if s.materials[..k].iter().any(|o| o.name == m.name) {
                return Err(self.error_at(
                    &format!("\"{}\"", m.name),
                    format!("material `{}` is defined twice", m.name),
                ));
            }
            if m.youngs_modulus.is_some() == m.shear_modulus.is_some() {
                return Err(self.error_at(
                    &format!("\"{}\"", m.name),
                    format!(
                        "material `{}`: give exactly one of youngs_modulus and shear_modulus",
                        m.name
                    ),
                ));
            }
        }
        for p in &s.pairs {
            self.material_index(&p.a, "pair")?;
            self.material_index(&p.b, "pair")?;
        }
        for t in &s.templates {
            self.material_index(&t.material, &format!("template `{}`", t.name))?;
        }
        for (part, key, label, name) in self.rig_material_fields() {
            if !s.materials.iter().any(|m| m.name == name) {
                let known: Vec<&str> = s.materials.iter().map(|m| m.name.as_str()).collect();
                return Err(self.rig_error(
                    part,
                    Some(key),
                    format!("{label}: unknown material `{name}`; materials are {known:?}"),
                ));
            }
        }
        self.check_mesh_rig()?;
        for t in &s.factory.types {
            self.template_index(&t.template)?;
        }
        // Every particle material against every particle material and every wall material in
        // use.
        let mut used: Vec<&str> = s.templates.iter().map(|t| t.material.as_str()).collect();
        used.sort_unstable();
        used.dedup();
        let walls = self.rig_wall_materials();
        let has = |a: &str, b: &str| {
            s.pairs.iter().any(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a))
        };
        for (k, a) in used.iter().enumerate() {
            for b in used[k..].iter().copied().chain(walls.iter().copied()) {
                if !has(a, b) {
                    return Err(self.error_at(
                        "pairs",
                        format!("missing material pair `{a}`–`{b}`: add a pair entry for it"),
                    ));
                }
            }
        }
        Ok(())
    }
}
