//! Observations files: physical tests, each a condition (what differs from the base scenario)
//! and what was measured there.
//!
//! The format is RON, documented field by field in `data/observations/README.md`; the study's
//! own data is `data/observations/study.ron`. Every measured value names its unit (`"deg"`,
//! `"mm"`, `"g"`, …), checked against the quantity's dimension; values are converted to SI on
//! reading. A quantity is given as the values of each repeat, as values per repeat and azimuth
//! (angles read from photos at several azimuths), or as a summary (mean, sd, number of repeats)
//! when only that was published. Errors name the file, line and column, or the condition and
//! field.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::changes::Change;
use crate::error::{Context, Error, Result, bail, chain, invalid};
use crate::units::Dimension;

/// An observations file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationsFile {
    /// Name for reports.
    pub name: String,
    /// What the tests were.
    #[serde(default)]
    pub description: String,
    /// Where the data come from.
    #[serde(default)]
    pub source: String,
    /// The test conditions.
    pub conditions: Vec<ConditionSpec>,
}

/// One test condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConditionSpec {
    /// Name, unique in the file.
    pub name: String,
    /// What the condition is.
    #[serde(default)]
    pub description: String,
    /// What differs from the base scenario, applied in order.
    #[serde(default)]
    pub changes: Vec<Change>,
    /// What was measured.
    pub measured: Measured,
}

/// What was measured in one condition (every field optional).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measured {
    /// Angle of repose (an angle): per repeat, per repeat and azimuth, or a summary.
    #[serde(default)]
    pub angle: Option<Quantity>,
    /// Pile height above the plate (a length).
    #[serde(default)]
    pub height: Option<Quantity>,
    /// Base radius of the pile (a length): the radius that holds 95 % of its mass.
    #[serde(default)]
    pub base_radius: Option<Quantity>,
    /// Mass of the pile on the plate (a mass).
    #[serde(default)]
    pub mass: Option<Quantity>,
    /// The funnel's discharge time (a time): from 5 % to 95 % of the mass through its outlet,
    /// as the engine measures it (`dem_integrator::observe::Discharge`).
    #[serde(default)]
    pub discharge_time: Option<Quantity>,
    /// Surface profiles h(r), one per repeat.
    #[serde(default)]
    pub profiles: Vec<Profile>,
    /// Pile photos (paths relative to this file), per repeat and azimuth, measured with
    /// dem-repose; they give the angle (do not give `angle` as well).
    #[serde(default)]
    pub photos: Vec<Vec<String>>,
}

/// A measured quantity with its unit. Unknown fields are an error: a misspelt `uncertainty`
/// would otherwise silently read as 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Quantity {
    /// One value per repeat.
    Values {
        /// Unit of the values.
        unit: String,
        /// The values.
        values: Vec<f64>,
        /// Standard uncertainty of the instrument (a bias common to all repeats), same unit.
        #[serde(default)]
        uncertainty: f64,
    },
    /// Values per repeat and azimuth (e.g. angles from photos at several azimuths).
    PerAzimuth {
        /// Unit of the values.
        unit: String,
        /// `values[repeat][azimuth]`.
        values: Vec<Vec<f64>>,
        /// Standard uncertainty of the instrument, same unit.
        #[serde(default)]
        uncertainty: f64,
    },
    /// Only the summary is known.
    Summary {
        /// Unit of mean and sd.
        unit: String,
        /// Mean over the repeats.
        mean: f64,
        /// Standard deviation between repeats.
        sd: f64,
        /// Number of repeats.
        n: usize,
        /// Standard uncertainty of the instrument, same unit.
        #[serde(default)]
        uncertainty: f64,
    },
}

/// A surface profile of one repeat: heights above the plate at given radii, per azimuth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Unit of radii and heights (a length).
    pub unit: String,
    /// Radii from the pile axis, ascending.
    pub radii: Vec<f64>,
    /// `heights[azimuth][radius]`.
    pub heights: Vec<Vec<f64>>,
}

/// The observables the diagnosis compares, all in SI.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Observable {
    /// Angle of repose (rad).
    Angle,
    /// Pile height (m).
    Height,
    /// Base radius (m).
    BaseRadius,
    /// Mass on the plate (kg).
    Mass,
    /// Mean profile height over the inner third of the profiled radii (m).
    ProfileApex,
    /// … the middle third (m).
    ProfileFlank,
    /// … the outer third (m).
    ProfileToe,
    /// The funnel's discharge time: from 5 % to 95 % of the mass that passes its outlet (s;
    /// `dem_integrator::observe::Discharge`).
    DischargeTime,
}

impl Observable {
    /// Every observable.
    pub const ALL: [Self; 8] = [
        Self::Angle,
        Self::Height,
        Self::BaseRadius,
        Self::Mass,
        Self::ProfileApex,
        Self::ProfileFlank,
        Self::ProfileToe,
        Self::DischargeTime,
    ];

    /// Name in reports and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Angle => "angle",
            Self::Height => "height",
            Self::BaseRadius => "base_radius",
            Self::Mass => "mass",
            Self::ProfileApex => "profile_apex",
            Self::ProfileFlank => "profile_flank",
            Self::ProfileToe => "profile_toe",
            Self::DischargeTime => "discharge_time",
        }
    }

    /// The unit shown in reports and its factor from SI.
    pub fn display_unit(self) -> (&'static str, f64) {
        match self {
            Self::Angle => ("°", 180.0 / std::f64::consts::PI),
            Self::Mass => ("g", 1e3),
            Self::DischargeTime => ("ms", 1e3),
            _ => ("mm", 1e3),
        }
    }

    /// A value in the report's unit.
    pub fn show(self, si: f64) -> f64 {
        si * self.display_unit().1
    }

    /// The part of the pile the observable describes.
    pub fn region(self) -> &'static str {
        match self {
            Self::Angle => "flanks",
            Self::Height | Self::ProfileApex => "apex",
            Self::ProfileFlank => "flanks",
            Self::BaseRadius | Self::ProfileToe => "toe",
            Self::Mass => "whole pile",
            Self::DischargeTime => "funnel flow",
        }
    }
}

/// One observed value of a condition: the mean over its repeats, in SI.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservedValue {
    /// Mean over the repeats.
    pub mean: f64,
    /// Standard deviation between repeats (`None` for a single repeat).
    pub sd: Option<f64>,
    /// Number of repeats.
    pub n: usize,
    /// The instrument's standard uncertainty (a bias common to the repeats).
    pub systematic: f64,
    /// Mean standard deviation between azimuths within a repeat, where azimuths were given.
    pub azimuth_sd: Option<f64>,
}

/// A condition as the diagnosis uses it.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// Name.
    pub name: String,
    /// Changes against the base scenario.
    pub changes: Vec<Change>,
    /// Observed values (empty for a candidate condition of the next-measurement search).
    pub values: BTreeMap<Observable, ObservedValue>,
    /// Radii of the observed profiles (m), which define the profile bands.
    pub profile_radii: Option<Vec<f64>>,
    /// The observed profile averaged over azimuths and repeats (m), at `profile_radii`.
    pub profile_mean: Option<Vec<f64>>,
}

/// A parsed, checked observations file.
#[derive(Clone, Debug)]
pub struct Observations {
    /// The file's name field.
    pub name: String,
    /// Its description.
    pub description: String,
    /// Its source.
    pub source: String,
    /// The conditions.
    pub conditions: Vec<Condition>,
    /// Where it was read from.
    pub path: Option<PathBuf>,
}

/// Parses RON text (errors with `path:line:column`), for tests and tools that need no file;
/// [`load`] reads a file the same way.
pub fn parse(text: &str, path: &str) -> Result<ObservationsFile> {
    crate::ron_file::parse(text, path, &crate::ron_file::implicit_some())
}

/// Reads and checks an observations file; a check's error about a condition's field is at that
/// field's line and column (`path:line:column: condition `…`, field `…`: …`).
pub fn load(path: &Path) -> Result<Observations> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the observations file {}", path.display()))?;
    let origin = path.display().to_string();
    let file: ObservationsFile =
        crate::ron_file::parse(&text, &origin, &crate::ron_file::implicit_some())?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut obs = check(&file, dir).map_err(|e| locate(&text, &origin, &file, &chain(&e)))?;
    obs.path = Some(path.to_path_buf());
    Ok(obs)
}

/// A check's error located in the file's `text`: a message about ``condition `NAME`, field
/// `FIELD` `` at that field of that condition's `measured` (the condition's entry if the field is
/// not written there), any other at the file.
fn locate(text: &str, origin: &str, file: &ObservationsFile, message: &str) -> Error {
    use dem_integrator::scenario::{Step, ron_position};
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let name = message
        .split_once("condition `")
        .and_then(|(_, rest)| rest.split_once('`'))
        .map(|(name, _)| name);
    let field = message
        .split_once("field `")
        .and_then(|(_, rest)| rest.split_once('`'))
        .map(|(field, _)| field);
    let k = name.and_then(|name| file.conditions.iter().position(|c| c.name == name));
    let position = k.and_then(|k| {
        let mut steps = vec![Step::Field("conditions"), Step::Item(k)];
        if let Some(field) = field {
            steps.extend([Step::Field("measured"), Step::Field(field)]);
        }
        ron_position(text, &steps)
    });
    match position {
        Some((line, column)) => invalid!("{origin}:{line}:{column}: {message}"),
        None => invalid!("{origin}: {message}"),
    }
}

/// Writes an observations file as RON.
pub fn write(path: &Path, file: &ObservationsFile, header: &str) -> Result<()> {
    let body =
        ron::ser::to_string_pretty(file, ron::ser::PrettyConfig::default().struct_names(true))
            .context("writing observations as RON")?;
    let text = format!("{header}{body}\n");
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

fn finite(values: &[f64], what: &str) -> Result<()> {
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        bail!("{what}: value {v} is not finite");
    }
    Ok(())
}

fn mean_sd(values: &[f64]) -> (f64, Option<f64>) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, None);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, Some(var.sqrt()))
}

/// Converts a quantity to an observed value in SI, checking its unit against `dimension`.
pub fn convert(q: &Quantity, dimension: Dimension, what: &str) -> Result<ObservedValue> {
    let unit = match q {
        Quantity::Values { unit, .. }
        | Quantity::PerAzimuth { unit, .. }
        | Quantity::Summary { unit, .. } => unit,
    };
    let f = dimension.factor(unit).map_err(|e| invalid!("{what}: {e}"))?;
    let (Quantity::Values { uncertainty, .. }
    | Quantity::PerAzimuth { uncertainty, .. }
    | Quantity::Summary { uncertainty, .. }) = q;
    if !uncertainty.is_finite() {
        bail!("{what}: the uncertainty {uncertainty} is not finite");
    }
    if *uncertainty < 0.0 {
        bail!(
            "{what}: the uncertainty {uncertainty} is negative (give a standard uncertainty ≥ 0)"
        );
    }
    match q {
        Quantity::Values { values, uncertainty, .. } => {
            if values.is_empty() {
                bail!("{what}: no values");
            }
            finite(values, what)?;
            let (mean, sd) = mean_sd(values);
            Ok(ObservedValue {
                mean: mean * f,
                sd: sd.map(|s| s * f),
                n: values.len(),
                systematic: uncertainty.abs() * f,
                azimuth_sd: None,
            })
        }
        Quantity::PerAzimuth { values, uncertainty, .. } => {
            if values.is_empty() || values.iter().any(Vec::is_empty) {
                bail!("{what}: a repeat without values");
            }
            let mut repeat_means = Vec::new();
            let mut within = Vec::new();
            for (k, r) in values.iter().enumerate() {
                finite(r, &format!("{what}, repeat {}", k + 1))?;
                let (m, sd) = mean_sd(r);
                repeat_means.push(m);
                within.extend(sd);
            }
            let (mean, sd) = mean_sd(&repeat_means);
            let azimuth_sd =
                (!within.is_empty()).then(|| within.iter().sum::<f64>() / within.len() as f64 * f);
            Ok(ObservedValue {
                mean: mean * f,
                sd: sd.map(|s| s * f),
                n: values.len(),
                systematic: uncertainty.abs() * f,
                azimuth_sd,
            })
        }
        Quantity::Summary { mean, sd, n, uncertainty, .. } => {
            finite(&[*mean, *sd], what)?;
            if *n == 0 {
                bail!("{what}: n = 0 repeats");
            }
            if *sd < 0.0 {
                bail!("{what}: negative sd {sd}");
            }
            Ok(ObservedValue {
                mean: mean * f,
                sd: (*n > 1).then_some(sd * f),
                n: *n,
                systematic: uncertainty.abs() * f,
                azimuth_sd: None,
            })
        }
    }
}

/// The band means of a profile at `radii` (m): mean height over the inner, middle and outer
/// third of `[0, max radius]`; `None` for a band with no radius in it.
pub fn band_means(radii: &[f64], heights: &[f64]) -> [Option<f64>; 3] {
    let top = radii.iter().copied().fold(0.0, f64::max);
    let mut sums = [(0.0, 0usize); 3];
    for (&r, &h) in radii.iter().zip(heights) {
        let band = ((3.0 * r / top.max(1e-12)) as usize).min(2);
        sums[band].0 += h;
        sums[band].1 += 1;
    }
    sums.map(|(s, n)| (n > 0).then(|| s / n as f64))
}

/// Radii, the mean profile, and the band values of a condition's profiles.
type ProfileSummary = (Vec<f64>, Vec<f64>, [Option<ObservedValue>; 3]);

fn profile_values(profiles: &[Profile], what: &str) -> Result<ProfileSummary> {
    let mut radii_si: Option<Vec<f64>> = None;
    let mut overall: Vec<f64> = Vec::new();
    let mut per_band: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for (k, p) in profiles.iter().enumerate() {
        let what = format!("{what}, repeat {}", k + 1);
        let f = Dimension::Length.factor(&p.unit).map_err(|e| invalid!("{what}: {e}"))?;
        finite(&p.radii, &what)?;
        if p.radii.len() < 3 {
            bail!("{what}: a profile needs at least 3 radii, got {}", p.radii.len());
        }
        if p.radii.windows(2).any(|w| w[1] <= w[0]) || p.radii[0] < 0.0 {
            bail!("{what}: radii must be ≥ 0 and ascending");
        }
        if p.heights.is_empty() {
            bail!("{what}: no azimuths");
        }
        let radii: Vec<f64> = p.radii.iter().map(|r| r * f).collect();
        match &radii_si {
            None => radii_si = Some(radii.clone()),
            Some(first)
                if first.len() != radii.len()
                    || first.iter().zip(&radii).any(|(a, b)| (a - b).abs() > 1e-9) =>
            {
                bail!("{what}: every repeat must be profiled at the same radii")
            }
            Some(_) => {}
        }
        let mut mean = vec![0.0; radii.len()];
        for (a, h) in p.heights.iter().enumerate() {
            if h.len() != radii.len() {
                bail!("{what}, azimuth {}: {} heights for {} radii", a + 1, h.len(), radii.len());
            }
            finite(h, &what)?;
            for (m, v) in mean.iter_mut().zip(h) {
                *m += v * f / p.heights.len() as f64;
            }
        }
        if overall.is_empty() {
            overall = vec![0.0; mean.len()];
        }
        for (o, m) in overall.iter_mut().zip(&mean) {
            *o += m / profiles.len() as f64;
        }
        for (band, value) in band_means(&radii, &mean).into_iter().enumerate() {
            if let Some(v) = value {
                per_band[band].push(v);
            }
        }
    }
    let radii = radii_si.unwrap_or_default();
    let values = per_band.map(|v| {
        (!v.is_empty()).then(|| {
            let (mean, sd) = mean_sd(&v);
            ObservedValue { mean, sd, n: v.len(), systematic: 0.0, azimuth_sd: None }
        })
    });
    Ok((radii, overall, values))
}

/// Measures photos with dem-repose: one angle per photo.
fn photo_angles(photos: &[Vec<String>], dir: &Path, what: &str) -> Result<Quantity> {
    let options = dem_repose::MeasureOptions::default();
    let mut values = Vec::new();
    for (k, repeat) in photos.iter().enumerate() {
        if repeat.is_empty() {
            bail!("{what}, repeat {}: no photos", k + 1);
        }
        let mut angles = Vec::new();
        for p in repeat {
            let path = dir.join(p);
            let image = dem_repose::open_image(&path)
                .map_err(|e| invalid!("{what}: {}: {e}", path.display()))?;
            let m = dem_repose::measure_pile(&image, &options)
                .map_err(|e| invalid!("{what}: {}: {e}", path.display()))?;
            angles.push(m.mean_deg());
        }
        values.push(angles);
    }
    Ok(Quantity::PerAzimuth { unit: "deg".into(), values, uncertainty: 0.0 })
}

/// Checks a parsed file and converts it to SI (photos relative to `dir`).
pub fn check(file: &ObservationsFile, dir: &Path) -> Result<Observations> {
    if file.conditions.is_empty() {
        bail!("no conditions: an observations file needs at least one");
    }
    let mut conditions = Vec::new();
    for (k, c) in file.conditions.iter().enumerate() {
        if c.name.trim().is_empty() {
            bail!("condition {} has an empty name", k + 1);
        }
        if file.conditions[..k].iter().any(|o| o.name == c.name) {
            bail!("condition `{}` is defined twice", c.name);
        }
        let what = |field: &str| format!("condition `{}`, field `{field}`", c.name);
        let m = &c.measured;
        let mut values = BTreeMap::new();
        let angle = match (&m.angle, m.photos.is_empty()) {
            (Some(_), false) => {
                bail!("{}: give the angle or photos, not both", what("photos"))
            }
            (Some(q), true) => Some(q.clone()),
            (None, false) => Some(photo_angles(&m.photos, dir, &what("photos"))?),
            (None, true) => None,
        };
        for (observable, q, dim, field) in [
            (Observable::Angle, angle.as_ref(), Dimension::Angle, "angle"),
            (Observable::Height, m.height.as_ref(), Dimension::Length, "height"),
            (Observable::BaseRadius, m.base_radius.as_ref(), Dimension::Length, "base_radius"),
            (Observable::Mass, m.mass.as_ref(), Dimension::Mass, "mass"),
            (
                Observable::DischargeTime,
                m.discharge_time.as_ref(),
                Dimension::Time,
                "discharge_time",
            ),
        ] {
            if let Some(q) = q {
                values.insert(observable, convert(q, dim, &what(field))?);
            }
        }
        let mut profile_radii = None;
        let mut profile_mean = None;
        if !m.profiles.is_empty() {
            let (radii, mean, bands) = profile_values(&m.profiles, &what("profiles"))?;
            profile_mean = Some(mean);
            for (o, v) in
                [Observable::ProfileApex, Observable::ProfileFlank, Observable::ProfileToe]
                    .into_iter()
                    .zip(bands)
            {
                if let Some(v) = v {
                    values.insert(o, v);
                }
            }
            profile_radii = Some(radii);
        }
        if values.is_empty() {
            bail!("condition `{}` measured nothing the diagnosis can compare", c.name);
        }
        conditions.push(Condition {
            name: c.name.clone(),
            changes: c.changes.clone(),
            values,
            profile_radii,
            profile_mean,
        });
    }
    Ok(Observations {
        name: file.name.clone(),
        description: file.description.clone(),
        source: file.source.clone(),
        conditions,
        path: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::full;

    const GOOD: &str = r#"ObservationsFile(
    name: "t",
    conditions: [
        (
            name: "funnel",
            changes: [OutletHeight(0.1), Set(path: "time.max_time", value: 2.0)],
            measured: (
                angle: PerAzimuth(unit: "deg", values: [[50.0, 52.0], [54.0, 56.0]]),
                height: Values(unit: "mm", values: [40.0, 42.0], uncertainty: 0.5),
                mass: Summary(unit: "g", mean: 6.0, sd: 0.2, n: 3),
                profiles: [(unit: "mm", radii: [0.0, 10.0, 20.0, 30.0, 40.0, 50.0], heights: [[40.0, 35.0, 25.0, 15.0, 5.0, 0.0]])],
            ),
        ),
    ],
)"#;

    #[test]
    fn a_good_file_reads_in_si() -> Result<()> {
        let obs = check(&parse(GOOD, "good.ron")?, Path::new("."))?;
        let c = &obs.conditions[0];
        let angle = &c.values[&Observable::Angle];
        assert!((angle.mean - 53.0f64.to_radians()).abs() < 1e-12);
        assert!((angle.azimuth_sd.unwrap_or(0.0) - 2f64.sqrt().to_radians()).abs() < 1e-12);
        assert_eq!(angle.n, 2);
        let h = &c.values[&Observable::Height];
        assert!((h.mean - 0.041).abs() < 1e-12 && (h.systematic - 0.0005).abs() < 1e-15);
        assert!((c.values[&Observable::Mass].mean - 0.006).abs() < 1e-15);
        assert!((c.values[&Observable::ProfileApex].mean - 0.0375).abs() < 1e-12);
        assert_eq!(c.changes.len(), 2);
        Ok(())
    }

    #[test]
    fn mismatched_units_name_the_condition_and_field() {
        let bad = GOOD.replace("unit: \"mm\", values: [40.0", "unit: \"deg\", values: [40.0");
        let e = full(
            check(&parse(&bad, "bad.ron").unwrap_or_else(|e| panic!("{e}")), Path::new("."))
                .unwrap_err(),
        );
        assert!(e.contains("condition `funnel`, field `height`") && e.contains("an angle"), "{e}");
    }

    fn check_error(text: &str) -> String {
        match parse(text, "bad.ron").and_then(|f| check(&f, Path::new("."))) {
            Ok(_) => String::new(),
            Err(e) => full(e),
        }
    }

    #[test]
    fn every_mismatched_unit_names_its_condition_and_field() {
        for (from, to, field, says) in [
            ("unit: \"deg\", values: [[50.0", "unit: \"mm\", values: [[50.0", "angle", "a length"),
            ("unit: \"g\", mean: 6.0", "unit: \"mm\", mean: 6.0", "mass", "a length"),
            ("(unit: \"mm\", radii:", "(unit: \"g\", radii:", "profiles`, repeat 1", "a mass"),
            ("unit: \"deg\", values: [[50.0", "unit: \"inch\", values: [[50.0", "angle", "`inch`"),
        ] {
            let bad = GOOD.replace(from, to);
            assert_ne!(bad, GOOD, "{from}");
            let e = check_error(&bad);
            assert!(e.contains(&format!("condition `funnel`, field `{field}")), "{field}: {e}");
            assert!(e.contains(says), "{field}: {e}");
        }
        let timed = GOOD.replace(
            "measured: (",
            "measured: (discharge_time: Values(unit: \"deg\", values: [3.0]), ",
        );
        let e = check_error(&timed);
        assert!(e.contains("field `discharge_time`") && e.contains("a time"), "{e}");
    }

    #[test]
    fn a_unit_error_read_from_a_file_names_the_file() -> crate::testing::TestResult {
        let dir = std::env::temp_dir().join(format!("observations-units-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let path = dir.join("units.ron");
        std::fs::write(&path, GOOD.replace("unit: \"g\"", "unit: \"deg\""))?;
        let e = full(load(&path).unwrap_err());
        assert!(e.starts_with(&path.display().to_string()), "{e}");
        assert!(e.contains("condition `funnel`, field `mass`") && e.contains("a mass"), "{e}");
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn a_non_finite_uncertainty_is_named() {
        let bad = GOOD.replace("uncertainty: 0.5", "uncertainty: NaN");
        assert_ne!(bad, GOOD);
        let e = check_error(&bad);
        assert!(e.contains("field `height`: the uncertainty NaN is not finite"), "{e}");
    }

    #[test]
    fn syntax_errors_name_line_and_column() {
        let bad = GOOD.replace("OutletHeight(0.1)", "OutletHieght(0.1)");
        let e = full(parse(&bad, "bad.ron").unwrap_err());
        let line = bad.lines().position(|l| l.contains("OutletHieght")).map_or(0, |i| i + 1);
        assert!(e.starts_with(&format!("bad.ron:{line}:")), "{e}");
        assert!(e.contains("OutletHieght"), "{e}");
    }

    /// A misspelt field inside a quantity, a `Set` change or a rig change must not be dropped
    /// silently (it would leave an uncertainty at 0 or a lift speed at its default).
    #[test]
    fn misspelt_fields_inside_variants_are_errors_with_their_line() {
        let rig = GOOD.replace(
            "OutletHeight(0.1), ",
            "Rig(LiftedCylinder(diameter: 0.1, height: 0.1, lift_sped: 0.01)), ",
        );
        for (bad, word) in [
            (GOOD.replace("uncertainty: 0.5", "uncertanity: 0.5"), "uncertanity"),
            (GOOD.replace("n: 3)", "n: 3, sdev: 0.1)"), "sdev"),
            (GOOD.replace("value: 2.0)", "value: 2.0, vaule: 1.0)"), "vaule"),
            (rig, "lift_sped"),
        ] {
            let e = full(parse(&bad, "bad.ron").unwrap_err());
            let line = bad.lines().position(|l| l.contains(word)).map_or(0, |i| i + 1);
            assert!(e.starts_with(&format!("bad.ron:{line}:")), "{word}: {e}");
            assert!(e.contains(word), "{word}: {e}");
        }
    }
}
