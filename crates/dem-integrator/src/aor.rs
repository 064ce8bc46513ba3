//! The funnel angle-of-repose measurement of the LIGGGHTS cross-code deck (issue #28), exactly as
//! `measure_aor.py` of `/work/shared/bench/liggghts-aor/` makes it, over spheres `(centre,
//! radius)` from any source: one of our runs (`final.csv`), a LIGGGHTS dump (`final.txt`,
//! `snap_*.txt`) or a plain table.
//!
//! # Definitions (`measure_aor.py`, function `measure`)
//! With the settings' defaults (the deck's values, [`AorSettings::default`]):
//! - **pile**: the spheres with `z_min ≤ z < z_max` (0 and 0.10 m: on or above the plate, below
//!   the funnel's outlet) and `√(x² + y²) ≤ plate_radius + r` (0.06 m, about the plate's axis
//!   x = y = 0); their count is **N on the plate**;
//! - the bin width `d = 2 · mean(r)` of the pile (one diameter), unless given;
//! - the **axis** through the pile's mean `(x̄, ȳ)` (its centre of mass for equal spheres; the
//!   script takes the plain mean, and so does this module, whatever the radii);
//! - the **height** `H = max(z + r)` over the pile; the **base radius** `max(ρ + r)`, with `ρ`
//!   the distance from the axis;
//! - an **upper envelope** of coordinate values `c ≥ 0`: bin `k = ⌊c / d⌋` holds the spheres with
//!   `c` in `[k d, (k + 1) d)`, its value is the largest `z + r` among them, its position the
//!   bin centre `(k + ½) d`; bins that hold nothing are left out (not zero, not interpolated);
//! - a **band fit** of an envelope: the least-squares line `h = a + b c` through the bins with
//!   `lo H ≤ h ≤ hi H` (0.2 and 0.8, both ends included; `H` is the whole pile's height, for
//!   every envelope); its angle is `atan |b|`. Fewer than two bins in the band: no angle
//!   (`None`, the script's NaN);
//! - the **radial angle**: the band fit of the envelope of `ρ`;
//! - the **flanks**: for each of the side views `φ = k · 180° / views`, `k = 0 … views − 1`
//!   (0°, 45°, 90°, 135°), `s = (x − x̄) cos φ + (y − ȳ) sin φ`; the `+` flank is the envelope
//!   of `s` over the spheres with `s ≥ 0`, the `−` flank that of `−s` over those with `−s ≥ 0`
//!   (a sphere with `s = 0` belongs to both), each band-fitted. The **flank mean** and **sd**
//!   are the mean and sample standard deviation (`ddof = 1`) of the flank angles that exist
//!   (no mean without one, no sd without two);
//! - the **geometric angle** `atan(H / base radius)`.
//!
//! Angles are reported in degrees (`*_deg`), converted as the script does
//! (`math.degrees(math.atan(…))`); lengths in metres.
//!
//! # Agreement with the script
//! The sums are NumPy's (pairwise summation in blocks of 128 with eight accumulators, which
//! `np.mean` and `np.std` use), so the means, the axis and the bin width carry the script's
//! bits, and a sphere near a bin edge falls into the same bin. The line fit is a centred least
//! squares instead of `np.polyfit`'s SVD: the two agree to round-off (about 1e-14 relative). The
//! unit tests hold this module to the script's printed output to 1e-9 relative, on a synthetic
//! pile and on a pile of our engine.
//!
//! Where the script has no answer this module returns an error instead: an empty pile
//! ([`AorError::EmptyPile`]; the script stops with a NumPy error), a non-finite coordinate or a
//! radius that is not positive ([`AorError::Invalid`]; the script measures NaN).
//!
//! # Readers
//! [`parse_engine_csv`] reads our `final.csv` (the header names the columns; `x`, `y`, `z`, `r`
//! are used, in any order). [`parse_positions`] reads what `load_positions` of the script reads:
//! a LIGGGHTS/LAMMPS text dump (the columns named on its `ITEM: ATOMS` line; `x`, `y`, `z`,
//! `radius` used), or a whitespace table whose first four columns are `x y z radius` (lines
//! starting with `#` skipped). Unlike the script, a dump is read to the end of its first
//! snapshot only and its row count is checked against `ITEM: NUMBER OF ATOMS`, so a truncated
//! or multi-snapshot file is an error rather than a wrong measurement. Every error names the
//! file, the line, the column and the field.
//!
//! # The cross-code comparison
//! [`DeckCase`] and [`PLATE_MUR_CASES`] are the deck's `plate_mur` cases; [`PileFigures`] are the
//! observables compared, [`CaseSummary`] their mean ± sd over seeds, [`compare`] the verdict at
//! the issue's [`Tolerances`], and [`reference_runs`] reads the deck's own `results.json`.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A sphere: centre (m) and radius (m).
pub type SphereAt = (Vector3<f64>, f64);

/// Errors of the readers and the measurement.
#[derive(Debug, thiserror::Error)]
pub enum AorError {
    /// A file's text is not what the reader expects (line and column are 1-based).
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column (characters) of the offending field.
        column: usize,
        /// What is wrong, naming the field.
        message: String,
    },
    /// A file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        message: String,
    },
    /// A setting or an input sphere that cannot be measured (named).
    #[error("invalid {what}: {message}")]
    Invalid {
        /// The setting or the sphere.
        what: String,
        /// What is wrong.
        message: String,
    },
    /// No sphere lies on the plate.
    #[error("no sphere of the {n_in_input} given lies on the plate: there is no pile to measure")]
    EmptyPile {
        /// Spheres in the input.
        n_in_input: usize,
    },
}

/// The thresholds of the measurement; the defaults are `measure_aor.py`'s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AorSettings {
    /// Spheres farther than this plus their radius from the plate's axis x = y = 0 are off the
    /// plate (m); default 0.06 (`plate_r`).
    pub plate_radius: f64,
    /// Spheres whose centre is below this are off the plate (m); default 0.
    pub z_min: f64,
    /// Spheres whose centre is at or above this are not in the pile (m); default 0.10 (`z_max`,
    /// the funnel's outlet is at 0.13).
    pub z_max: f64,
    /// The fitted band, as fractions of the pile height; default (0.2, 0.8) (`lo`, `hi`).
    pub band: (f64, f64),
    /// Number of side views, at `k · 180° / views`; default 4 (0°, 45°, 90°, 135°).
    pub views: usize,
    /// Bin width (m); `None` (the default): the pile's mean sphere diameter.
    pub bin_width: Option<f64>,
}

impl Default for AorSettings {
    fn default() -> Self {
        Self {
            plate_radius: 0.06,
            z_min: 0.0,
            z_max: 0.10,
            band: (0.2, 0.8),
            views: 4,
            bin_width: None,
        }
    }
}

impl AorSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`AorError::Invalid`] naming the setting.
    pub fn validate(&self) -> Result<(), AorError> {
        let bad = |what: &str, message: String| {
            Err(AorError::Invalid { what: format!("setting {what}"), message })
        };
        if !(self.plate_radius.is_finite() && self.plate_radius > 0.0) {
            return bad("plate_radius", format!("{} m must be positive", self.plate_radius));
        }
        if !(self.z_min.is_finite() && self.z_max.is_finite() && self.z_min < self.z_max) {
            return bad(
                "z_min/z_max",
                format!("{} m and {} m must be finite with z_min < z_max", self.z_min, self.z_max),
            );
        }
        let (lo, hi) = self.band;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi) {
            return bad("band", format!("({lo}, {hi}) must satisfy 0 ≤ lo < hi"));
        }
        if self.views == 0 {
            return bad("views", "give at least one side view".into());
        }
        if let Some(w) = self.bin_width
            && !(w.is_finite() && w > 0.0)
        {
            return bad("bin_width", format!("{w} m must be positive"));
        }
        Ok(())
    }
}

/// One side view's flank: its azimuth, side and band fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlankFit {
    /// Azimuth of the view's axis `φ` (degrees).
    pub azimuth_deg: f64,
    /// `+1` for the flank at `s ≥ 0`, `−1` for the one at `s ≤ 0`.
    pub side: i8,
    /// The flank's angle (degrees); `None` with fewer than two bins in the band.
    pub angle_deg: Option<f64>,
    /// Bins in the band.
    pub bins: usize,
}

/// What [`measure`] finds; the fields are those of `measure_aor.py`'s result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AorMeasurement {
    /// Spheres in the pile (`n_on_plate`).
    pub n_on_plate: usize,
    /// Spheres given (`n_in_file`).
    pub n_in_input: usize,
    /// The axis: the pile's mean `(x, y)` (m) (`com_xy_m`).
    pub axis: (f64, f64),
    /// The bin width used (m).
    pub bin_width: f64,
    /// `H = max(z + r)` (m) (`pile_height_m`).
    pub pile_height: f64,
    /// `max(ρ + r)` about the axis (m) (`base_radius_m`).
    pub base_radius: f64,
    /// The band fit of `h(ρ)` (degrees) (`angle_radial_deg`); `None` below two bins.
    pub radial_angle_deg: Option<f64>,
    /// Bins in the radial band (`radial_fit_bins`).
    pub radial_fit_bins: usize,
    /// `h(ρ)`: (bin centre, highest top) of every bin that holds a sphere (m)
    /// (`radial_profile`).
    pub radial_profile: Vec<(f64, f64)>,
    /// The flanks, view by view, `+` before `−` (`flanks`).
    pub flanks: Vec<FlankFit>,
    /// Mean of the flank angles that exist (degrees) (`angle_proj_mean_deg`).
    pub flank_mean_deg: Option<f64>,
    /// Their sample standard deviation (degrees) (`angle_proj_sd_deg`).
    pub flank_sd_deg: Option<f64>,
    /// `atan(H / base radius)` (degrees) (`angle_atan_H_over_R_deg`).
    pub geometric_angle_deg: f64,
}

/// NumPy's pairwise sum of a contiguous `float64` array (`np.add.reduce`), to the bit: below 8
/// values a plain loop, up to 128 eight interleaved accumulators, above that the two halves
/// (the first a multiple of 8 long) summed apart.
pub fn numpy_sum(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 8 {
        let mut sum = 0.0;
        for v in values {
            sum += v;
        }
        sum
    } else if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&values[..8]);
        let whole = n - n % 8;
        let mut i = 8;
        while i < whole {
            for (j, acc) in r.iter_mut().enumerate() {
                *acc += values[i + j];
            }
            i += 8;
        }
        let mut sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for v in &values[whole..] {
            sum += v;
        }
        sum
    } else {
        let mut half = n / 2;
        half -= half % 8;
        numpy_sum(&values[..half]) + numpy_sum(&values[half..])
    }
}

/// `np.mean` (`None` for no values).
pub fn numpy_mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| numpy_sum(values) / values.len() as f64)
}

/// `np.std(ddof=1)`, the sample standard deviation (`None` below two values).
pub fn numpy_sample_sd(values: &[f64]) -> Option<f64> {
    let n = values.len();
    if n < 2 {
        return None;
    }
    let mean = numpy_sum(values) / n as f64;
    let squares: Vec<f64> = values.iter().map(|v| (v - mean) * (v - mean)).collect();
    Some((numpy_sum(&squares) / (n - 1) as f64).max(0.0).sqrt())
}

/// The upper envelope of `coords` (each `≥ 0`, with its sphere top in `tops`): per bin
/// `[k w, (k + 1) w)` that holds a value, `((k + ½) w, max top)`, in ascending order
/// (`envelope` of the script).
pub fn envelope(coords: &[f64], tops: &[f64], width: f64) -> Vec<(f64, f64)> {
    let mut bins: BTreeMap<u64, f64> = BTreeMap::new();
    for (&c, &top) in coords.iter().zip(tops) {
        let k = (c / width).floor().max(0.0) as u64;
        let h = bins.entry(k).or_insert(f64::NEG_INFINITY);
        *h = h.max(top);
    }
    bins.into_iter().map(|(k, h)| ((k as f64 + 0.5) * width, h)).collect()
}

/// The band fit of a profile (`band_fit` of the script): the angle (degrees) of the
/// least-squares line through the bins with `lo H ≤ h ≤ hi H`, and how many there are; no
/// angle below two.
pub fn band_fit(profile: &[(f64, f64)], height: f64, band: (f64, f64)) -> (Option<f64>, usize) {
    let (lo, hi) = (band.0 * height, band.1 * height);
    let inside: Vec<(f64, f64)> =
        profile.iter().copied().filter(|&(_, h)| h >= lo && h <= hi).collect();
    let n = inside.len();
    if n < 2 {
        return (None, n);
    }
    let mx = inside.iter().map(|p| p.0).sum::<f64>() / n as f64;
    let my = inside.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(x, y) in &inside {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
    }
    let slope = sxy / sxx;
    (Some(slope.abs().atan().to_degrees()), n)
}

/// Measures the pile among `spheres` (see the module docs).
///
/// # Errors
/// [`AorError::Invalid`] for invalid settings or a sphere with a non-finite coordinate or a
/// radius that is not positive and finite (by its index), [`AorError::EmptyPile`] when no
/// sphere lies on the plate.
pub fn measure(spheres: &[SphereAt], settings: &AorSettings) -> Result<AorMeasurement, AorError> {
    settings.validate()?;
    for (k, (c, r)) in spheres.iter().enumerate() {
        if !(c.iter().all(|v| v.is_finite()) && r.is_finite() && *r > 0.0) {
            return Err(AorError::Invalid {
                what: format!("sphere {k}"),
                message: format!(
                    "centre ({}, {}, {}) m, radius {r} m: coordinates must be finite and the \
                     radius positive",
                    c.x, c.y, c.z
                ),
            });
        }
    }
    let pile: Vec<&SphereAt> = spheres
        .iter()
        .filter(|(c, r)| {
            c.z < settings.z_max
                && c.z >= settings.z_min
                && c.x.hypot(c.y) <= settings.plate_radius + r
        })
        .collect();
    let n = pile.len();
    if n == 0 {
        return Err(AorError::EmptyPile { n_in_input: spheres.len() });
    }
    let xs: Vec<f64> = pile.iter().map(|s| s.0.x).collect();
    let ys: Vec<f64> = pile.iter().map(|s| s.0.y).collect();
    let radii: Vec<f64> = pile.iter().map(|s| s.1).collect();
    let tops: Vec<f64> = pile.iter().map(|s| s.0.z + s.1).collect();
    let width = match settings.bin_width {
        Some(w) => w,
        None => 2.0 * (numpy_sum(&radii) / n as f64),
    };
    let height = tops.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (xc, yc) = (numpy_sum(&xs) / n as f64, numpy_sum(&ys) / n as f64);
    let rho: Vec<f64> = xs.iter().zip(&ys).map(|(x, y)| (x - xc).hypot(y - yc)).collect();
    let base_radius = rho.iter().zip(&radii).map(|(r, a)| r + a).fold(f64::NEG_INFINITY, f64::max);

    let radial_profile = envelope(&rho, &tops, width);
    let (radial_angle_deg, radial_fit_bins) = band_fit(&radial_profile, height, settings.band);

    let mut flanks = Vec::with_capacity(2 * settings.views);
    let (mut coords, mut flank_tops) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..settings.views {
        let azimuth_deg = 180.0 * k as f64 / settings.views as f64;
        let phi = azimuth_deg.to_radians();
        let (cos, sin) = (phi.cos(), phi.sin());
        let s: Vec<f64> =
            xs.iter().zip(&ys).map(|(x, y)| (x - xc) * cos + (y - yc) * sin).collect();
        for side in [1i8, -1] {
            coords.clear();
            flank_tops.clear();
            for (v, top) in s.iter().zip(&tops) {
                let v = f64::from(side) * v;
                if v >= 0.0 {
                    coords.push(v);
                    flank_tops.push(*top);
                }
            }
            let profile = envelope(&coords, &flank_tops, width);
            let (angle_deg, bins) = band_fit(&profile, height, settings.band);
            flanks.push(FlankFit { azimuth_deg, side, angle_deg, bins });
        }
    }
    let angles: Vec<f64> = flanks.iter().filter_map(|f| f.angle_deg).collect();
    Ok(AorMeasurement {
        n_on_plate: n,
        n_in_input: spheres.len(),
        axis: (xc, yc),
        bin_width: width,
        pile_height: height,
        base_radius,
        radial_angle_deg,
        radial_fit_bins,
        radial_profile,
        flanks,
        flank_mean_deg: numpy_mean(&angles),
        flank_sd_deg: numpy_sample_sd(&angles),
        geometric_angle_deg: (height / base_radius).atan().to_degrees(),
    })
}

/// A cone of spheres whose measured flank angles are exactly `angle` (radians), for tests: the
/// apex sphere on the axis with its top at `base_radius · tan(angle)`, rings of spheres of
/// radius `radius` at `ρ_k = (k + ¼) · 2 radius` (`k ≥ 1`, while the ring lies within
/// `base_radius` and above the floor) whose tops lie on the cone's surface
/// `h(ρ) = (base_radius − ρ) tan(angle)`, with `8 ⌈π ρ_k / (8 radius)⌉` spheres each (a multiple
/// of 8, so that every ring has a sphere on the axis of each of the 4 side views, both sides),
/// and a square lattice of filler spheres whose tops lie at least one bin below the surface.
///
/// With the default settings every bin's highest top, radially and in every view, is then the
/// ring sphere on that bin's axis, `h = H − (k + ¼) d tan(angle)` against the bin centre
/// `(k + ½) d`: a line of slope `−tan(angle)`, so each fit returns `angle` up to round-off.
/// Spheres overlap freely: this is a shape, not a packing.
pub fn synthetic_cone(angle: f64, base_radius: f64, radius: f64) -> Vec<SphereAt> {
    let d = 2.0 * radius;
    let tan = angle.tan();
    let apex = base_radius * tan;
    let surface = |rho: f64| (base_radius - rho) * tan;
    let mut spheres = vec![(Vector3::new(0.0, 0.0, apex - radius), radius)];
    for k in 1.. {
        let rho = (k as f64 + 0.25) * d;
        if rho + radius > base_radius || surface(rho) < d {
            break;
        }
        let count = 8 * (std::f64::consts::PI * rho / (8.0 * radius)).ceil() as usize;
        for j in 0..count {
            let a = std::f64::consts::TAU * j as f64 / count as f64;
            spheres
                .push((Vector3::new(rho * a.cos(), rho * a.sin(), surface(rho) - radius), radius));
        }
    }
    let cells = (base_radius / d).floor() as i64;
    for i in -cells..=cells {
        for j in -cells..=cells {
            let (x, y) = (i as f64 * d, j as f64 * d);
            let rho = x.hypot(y);
            let mut z = radius;
            while z + radius <= surface(rho + d) {
                spheres.push((Vector3::new(x, y, z), radius));
                z += d;
            }
        }
    }
    spheres
}

fn parse_error(path: &str, line: usize, column: usize, message: String) -> AorError {
    AorError::Parse { path: path.to_owned(), line, column, message }
}

/// The fields of a line split at `separator` (`None`: whitespace), each with its 1-based
/// character column.
fn fields(line: &str, separator: Option<char>) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    match separator {
        Some(sep) => {
            let mut column = 1;
            for field in line.split(sep) {
                let lead = field.chars().take_while(|c| c.is_whitespace()).count();
                out.push((column + lead, field.trim()));
                column += field.chars().count() + 1;
            }
        }
        None => {
            let mut start: Option<(usize, usize)> = None;
            for (column, (byte, ch)) in (1..).zip(line.char_indices()) {
                if ch.is_whitespace() {
                    if let Some((col, b)) = start.take() {
                        out.push((col, &line[b..byte]));
                    }
                } else if start.is_none() {
                    start = Some((column, byte));
                }
            }
            if let Some((col, b)) = start {
                out.push((col, &line[b..]));
            }
        }
    }
    out
}

/// Reads the named columns `wanted` (x, y, z, radius) of one data row.
fn sphere_of_row(
    path: &str,
    line_no: usize,
    row: &[(usize, &str)],
    wanted: &[(usize, &str); 4],
    kind: &str,
) -> Result<SphereAt, AorError> {
    let mut v = [0.0; 4];
    for (slot, &(index, name)) in v.iter_mut().zip(wanted) {
        let Some(&(column, text)) = row.get(index) else {
            let column = row.last().map_or(1, |(c, t)| c + t.chars().count());
            return Err(parse_error(
                path,
                line_no,
                column,
                format!(
                    "field `{name}` ({kind} column {}) is missing: the row has {} fields",
                    index + 1,
                    row.len()
                ),
            ));
        };
        let value: f64 = text.parse().map_err(|_| {
            parse_error(path, line_no, column, format!("field `{name}`: `{text}` is not a number"))
        })?;
        if !value.is_finite() || (name.starts_with('r') && value <= 0.0) {
            return Err(parse_error(
                path,
                line_no,
                column,
                format!(
                    "field `{name}`: {text} is not {}",
                    if name.starts_with('r') { "a positive radius" } else { "finite" }
                ),
            ));
        }
        *slot = value;
    }
    Ok((Vector3::new(v[0], v[1], v[2]), v[3]))
}

/// Column indices of `names` in a header, or an error at the header line.
fn header_columns(
    path: &str,
    line_no: usize,
    header: &[(usize, &str)],
    names: [&'static str; 4],
) -> Result<[(usize, &'static str); 4], AorError> {
    let mut out = [(0, ""); 4];
    for (slot, name) in out.iter_mut().zip(names) {
        let index = header.iter().position(|(_, h)| *h == name).ok_or_else(|| {
            let listed: Vec<&str> = header.iter().map(|(_, h)| *h).collect();
            parse_error(
                path,
                line_no,
                1,
                format!("the header names no column `{name}` (it has {listed:?})"),
            )
        })?;
        *slot = (index, name);
    }
    Ok(out)
}

/// Reads our engine's `final.csv` (header `x,y,z,r,vx,vy,vz,body,type`; the columns `x`, `y`,
/// `z`, `r` are found by name). `path` names the file in errors.
///
/// # Errors
/// [`AorError::Parse`] at the line and column of a missing header column, a missing or
/// unreadable field, a non-finite value or a radius that is not positive.
pub fn parse_engine_csv(text: &str, path: &str) -> Result<Vec<SphereAt>, AorError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l));
    let Some((header_line, header)) = lines.by_ref().find(|(_, l)| !l.trim().is_empty()) else {
        return Err(parse_error(path, 1, 1, "empty file: expected the header x,y,z,r,...".into()));
    };
    let header = fields(header, Some(','));
    let wanted = header_columns(path, header_line, &header, ["x", "y", "z", "r"])?;
    let mut spheres = Vec::new();
    for (line_no, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let row = fields(line, Some(','));
        spheres.push(sphere_of_row(path, line_no, &row, &wanted, "CSV")?);
    }
    Ok(spheres)
}

/// Reads positions as `load_positions` of `measure_aor.py` does: a LIGGGHTS/LAMMPS text dump
/// (columns named on `ITEM: ATOMS`; `x`, `y`, `z`, `radius` used; the first snapshot only, its
/// rows counted against `ITEM: NUMBER OF ATOMS`), or else a whitespace table `x y z radius
/// [...]` with `#` comment lines. `path` names the file in errors.
///
/// # Errors
/// [`AorError::Parse`] at the line and column of a missing column, a short row, an unreadable
/// or non-finite value, a radius that is not positive, or a row count that differs from the
/// dump's `NUMBER OF ATOMS`.
pub fn parse_positions(text: &str, path: &str) -> Result<Vec<SphereAt>, AorError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.lines().collect();
    let Some(atoms) = lines.iter().position(|l| l.starts_with("ITEM: ATOMS")) else {
        let mut spheres = Vec::new();
        let wanted = [(0, "x"), (1, "y"), (2, "z"), (3, "radius")];
        for (k, line) in lines.iter().enumerate() {
            if line.trim().is_empty() || line.trim_start().starts_with('#') {
                continue;
            }
            let row = fields(line, None);
            spheres.push(sphere_of_row(path, k + 1, &row, &wanted, "table")?);
        }
        return Ok(spheres);
    };
    let header: Vec<(usize, &str)> = fields(lines[atoms], None).into_iter().skip(2).collect();
    let wanted = header_columns(path, atoms + 1, &header, ["x", "y", "z", "radius"])?;
    let declared = lines[..atoms]
        .iter()
        .rposition(|l| l.starts_with("ITEM: NUMBER OF ATOMS"))
        .map(|k| {
            let line = lines.get(k + 1).copied().unwrap_or("");
            line.trim().parse::<usize>().map(|n| (k + 1, n)).map_err(|_| {
                parse_error(
                    path,
                    k + 2,
                    1,
                    format!("ITEM: NUMBER OF ATOMS is followed by `{}`, not a count", line.trim()),
                )
            })
        })
        .transpose()?;
    let mut spheres = Vec::new();
    let mut end = lines.len();
    for (k, line) in lines.iter().enumerate().skip(atoms + 1) {
        if line.starts_with("ITEM:") {
            end = k;
            break;
        }
        if line.trim().is_empty() {
            continue;
        }
        let row = fields(line, None);
        if row.len() != header.len() {
            let column = row.get(header.len()).or(row.last()).map_or(1, |f| f.0);
            return Err(parse_error(
                path,
                k + 1,
                column,
                format!(
                    "the row has {} fields, ITEM: ATOMS (line {}) names {}",
                    row.len(),
                    atoms + 1,
                    header.len()
                ),
            ));
        }
        spheres.push(sphere_of_row(path, k + 1, &row, &wanted, "ATOMS")?);
    }
    if let Some((count_line, n)) = declared
        && n != spheres.len()
    {
        return Err(parse_error(
            path,
            end.min(lines.len()).max(1),
            1,
            format!(
                "the snapshot has {} rows, ITEM: NUMBER OF ATOMS (line {}) says {n}",
                spheres.len(),
                count_line + 1
            ),
        ));
    }
    Ok(spheres)
}

/// Reads a sphere file: our `final.csv` when its first line reads like a CSV header (it holds a
/// comma), otherwise a dump or table as [`parse_positions`].
///
/// # Errors
/// [`AorError::Io`] when the file cannot be read, otherwise as the reader.
pub fn read_spheres(path: &Path) -> Result<Vec<SphereAt>, AorError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| AorError::Io { path: shown.clone(), message: e.to_string() })?;
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    if first.contains(',') {
        parse_engine_csv(&text, &shown)
    } else {
        parse_positions(&text, &shown)
    }
}

/// One case of the deck's `plate_mur` set: the particle–particle friction and rolling friction,
/// the latter also between particle and plate (`-var murp`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeckCase {
    /// The case's name (`A`, `B`, `C`).
    pub name: &'static str,
    /// Sliding friction between particles (`mus`).
    pub mu_s: f64,
    /// Rolling friction between particles and between particle and plate (`mur`, `murp`).
    pub mu_r: f64,
}

/// The `plate_mur` cases of `run_cases.py` (`CASES`, `SETS["plate_mur"]`).
pub const PLATE_MUR_CASES: [DeckCase; 3] = [
    DeckCase { name: "A", mu_s: 0.5, mu_r: 0.2 },
    DeckCase { name: "B", mu_s: 0.3, mu_r: 0.1 },
    DeckCase { name: "C", mu_s: 0.7, mu_r: 0.3 },
];

/// The insertion seeds of the deck's recorded runs (`results.json`), in the order used.
pub const LIGGGHTS_SEEDS: [u64; 2] = [32_452_843, 49_979_687];

/// The seed of repeat `k` (from 0), for LIGGGHTS's insertion and for our scenario alike: the
/// deck's two recorded seeds ([`LIGGGHTS_SEEDS`]), then the smallest prime above
/// `49 979 687 + 10⁶ (k − 1)` (the deck asks for primes above 10 000).
pub fn deck_seed(k: usize) -> u64 {
    if let Some(&seed) = LIGGGHTS_SEEDS.get(k) {
        return seed;
    }
    let is_prime = |n: u64| n > 1 && (2..).take_while(|d| d * d <= n).all(|d| !n.is_multiple_of(d));
    let mut n = LIGGGHTS_SEEDS[1] + 1_000_000 * (k as u64 - 1) + 1;
    while !is_prime(n) {
        n += 1;
    }
    n
}

/// The observables the cross-code check compares, from one pile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PileFigures {
    /// Spheres on the plate.
    pub n_on_plate: usize,
    /// Pile height (m).
    pub pile_height: f64,
    /// The 8-flank mean (degrees), if any flank has an angle.
    pub flank_mean_deg: Option<f64>,
    /// The flanks' sample standard deviation (degrees), if two have an angle.
    pub flank_sd_deg: Option<f64>,
    /// The radial band-fit angle (degrees), if any.
    pub radial_angle_deg: Option<f64>,
    /// Base radius (m).
    pub base_radius: f64,
}

impl From<&AorMeasurement> for PileFigures {
    fn from(m: &AorMeasurement) -> Self {
        Self {
            n_on_plate: m.n_on_plate,
            pile_height: m.pile_height,
            flank_mean_deg: m.flank_mean_deg,
            flank_sd_deg: m.flank_sd_deg,
            radial_angle_deg: m.radial_angle_deg,
            base_radius: m.base_radius,
        }
    }
}

impl PileFigures {
    /// The figures of an empty plate: nothing on it, no height, no angle.
    pub fn empty() -> Self {
        Self {
            n_on_plate: 0,
            pile_height: 0.0,
            flank_mean_deg: None,
            flank_sd_deg: None,
            radial_angle_deg: None,
            base_radius: 0.0,
        }
    }
}

/// Mean, sample standard deviation and count of some values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (`None` for one value).
    pub sd: Option<f64>,
    /// How many values.
    pub n: usize,
}

impl Spread {
    /// The spread of `values`; `None` when there are none.
    pub fn of(values: &[f64]) -> Option<Self> {
        Some(Self { mean: numpy_mean(values)?, sd: numpy_sample_sd(values), n: values.len() })
    }
}

/// A case's figures over its seeds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseSummary {
    /// Spheres on the plate.
    pub n_on_plate: Spread,
    /// Pile height (m).
    pub pile_height: Spread,
    /// The 8-flank mean (degrees), over the seeds where it exists.
    pub flank_mean_deg: Option<Spread>,
    /// The radial angle (degrees), over the seeds where it exists.
    pub radial_angle_deg: Option<Spread>,
    /// Base radius (m).
    pub base_radius: Spread,
}

impl CaseSummary {
    /// The summary of one case's piles; `None` for no pile.
    pub fn of(piles: &[PileFigures]) -> Option<Self> {
        let take = |f: fn(&PileFigures) -> Option<f64>| -> Vec<f64> {
            piles.iter().filter_map(f).collect()
        };
        Some(Self {
            n_on_plate: Spread::of(&take(|p| Some(p.n_on_plate as f64)))?,
            pile_height: Spread::of(&take(|p| Some(p.pile_height)))?,
            flank_mean_deg: Spread::of(&take(|p| p.flank_mean_deg)),
            radial_angle_deg: Spread::of(&take(|p| p.radial_angle_deg)),
            base_radius: Spread::of(&take(|p| Some(p.base_radius)))?,
        })
    }
}

/// The issue's tolerances (#28): per case, on the means over seeds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// Relative difference of N on the plate; 0.05.
    pub n_on_plate: f64,
    /// Relative difference of the pile height; 0.10.
    pub pile_height: f64,
    /// Difference of the 8-flank mean (degrees); 4.
    pub flank_mean_deg: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self { n_on_plate: 0.05, pile_height: 0.10, flank_mean_deg: 4.0 }
    }
}

impl Tolerances {
    /// The issue's thresholds for the straw-clump version of the deck: straws on the plate and
    /// pile height within 6 %, the 8-flank mean within 4°.
    pub fn clumps() -> Self {
        Self { n_on_plate: 0.06, pile_height: 0.06, flank_mean_deg: 4.0 }
    }
}

/// Ours against the reference on one case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseComparison {
    /// `(ours − reference) / reference` of N on the plate.
    pub n_on_plate_rel: f64,
    /// `(ours − reference) / reference` of the pile height.
    pub pile_height_rel: f64,
    /// `ours − reference` of the 8-flank mean (degrees); `None` when either has none.
    pub flank_mean_diff_deg: Option<f64>,
    /// `ours − reference` of the radial angle (degrees), for information.
    pub radial_angle_diff_deg: Option<f64>,
    /// N within tolerance.
    pub n_on_plate_pass: bool,
    /// Height within tolerance.
    pub pile_height_pass: bool,
    /// Flank mean within tolerance (false when it cannot be compared).
    pub flank_mean_pass: bool,
    /// All three.
    pub pass: bool,
}

/// Compares the means over seeds of ours and the reference at `tolerances`.
pub fn compare(ours: &CaseSummary, reference: &CaseSummary, tol: &Tolerances) -> CaseComparison {
    let rel = |a: &Spread, b: &Spread| (a.mean - b.mean) / b.mean;
    let diff = |a: Option<Spread>, b: Option<Spread>| Some(a?.mean - b?.mean);
    let n_on_plate_rel = rel(&ours.n_on_plate, &reference.n_on_plate);
    let pile_height_rel = rel(&ours.pile_height, &reference.pile_height);
    let flank_mean_diff_deg = diff(ours.flank_mean_deg, reference.flank_mean_deg);
    let n_on_plate_pass = n_on_plate_rel.abs() <= tol.n_on_plate;
    let pile_height_pass = pile_height_rel.abs() <= tol.pile_height;
    let flank_mean_pass = flank_mean_diff_deg.is_some_and(|d| d.abs() <= tol.flank_mean_deg);
    CaseComparison {
        n_on_plate_rel,
        pile_height_rel,
        flank_mean_diff_deg,
        radial_angle_diff_deg: diff(ours.radial_angle_deg, reference.radial_angle_deg),
        n_on_plate_pass,
        pile_height_pass,
        flank_mean_pass,
        pass: n_on_plate_pass && pile_height_pass && flank_mean_pass,
    }
}

/// One run recorded in the deck's `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceRun {
    /// Its key (`plate_mur_A`, `plate_mur_A_seed49979687`).
    pub key: String,
    /// Insertion seed.
    pub seed: u64,
    /// Its figures.
    pub figures: PileFigures,
    /// Simulated time at the stop (s).
    pub sim_time: f64,
}

/// The runs of `set` (`plate_mur`) and `case` (`A`) in the deck's `results.json` text, in the
/// file's order (`path` names it in errors).
///
/// # Errors
/// [`AorError::Parse`] for text that is not JSON (at its line and column) or an entry that
/// lacks a field (named, with the entry's key).
pub fn reference_runs(
    text: &str,
    path: &str,
    set: &str,
    case: &str,
) -> Result<Vec<ReferenceRun>, AorError> {
    let json: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| parse_error(path, e.line(), e.column(), e.to_string()))?;
    let Some(cases) = json.get("cases").and_then(|c| c.as_object()) else {
        return Err(parse_error(path, 1, 1, "no object `cases`".into()));
    };
    let mut runs = Vec::new();
    for (key, e) in cases {
        if e.get("set").and_then(|v| v.as_str()) != Some(set)
            || e.get("case").and_then(|v| v.as_str()) != Some(case)
        {
            continue;
        }
        let missing = |field: &str| {
            parse_error(path, 1, 1, format!("cases.{key}.{field} is missing or not a number"))
        };
        let number =
            |field: &str| e.get(field).and_then(|v| v.as_f64()).ok_or_else(|| missing(field));
        let optional = |field: &str| e.get(field).and_then(|v| v.as_f64());
        runs.push(ReferenceRun {
            key: key.clone(),
            seed: e.get("seed").and_then(|v| v.as_u64()).unwrap_or(LIGGGHTS_SEEDS[0]),
            figures: PileFigures {
                n_on_plate: e
                    .get("n_on_plate")
                    .and_then(|v| v.as_u64())
                    .ok_or_else(|| missing("n_on_plate"))? as usize,
                pile_height: number("pile_height_m")?,
                flank_mean_deg: optional("angle_proj_mean_deg"),
                flank_sd_deg: optional("angle_proj_sd_deg"),
                radial_angle_deg: optional("angle_radial_deg"),
                base_radius: number("base_radius_m")?,
            },
            sim_time: number("sim_time_s")?,
        });
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `np.sum`, `np.mean` and `np.std(ddof=1)` of `v[i] = (1/(i+1)) (−1)^i 10^(i mod 7)`, from
    /// `/usr/bin/python3` with NumPy 1.24.2:
    /// `a = np.array(v); float(np.sum(a)), float(np.mean(a)), float(a.std(ddof=1))`. The lengths
    /// cross the block sizes (8, 128) where pairwise summation and a plain loop part.
    #[test]
    fn numpy_sums_carry_numpys_bits() {
        let powers = [1.0, 10.0, 100.0, 1000.0, 10000.0, 100000.0, 1000000.0];
        let cases: [(usize, f64, f64, f64); 7] = [
            (5, 1779.3333333333333, 355.8666666666667, 926.0712295618637),
            (8, 127969.68452380951, 15996.210565476189, 51606.9965641014),
            (100, 83969.49095725946, 839.6949095725946, 18120.33407582163),
            (128, 84933.49354740794, 663.5429183391245, 16077.472157254453),
            (129, 84934.26874120644, 658.40518404036, 16014.652701895557),
            (1000, 87892.0005434486, 87.89200054344859, 5820.616070490883),
            (2000, 88661.42580306524, 44.33071290153262, 4119.39946952702),
        ];
        for (n, sum, mean, sd) in cases {
            let v: Vec<f64> = (0..n)
                .map(|i| {
                    (1.0 / (i + 1) as f64) * if i % 2 == 1 { -1.0 } else { 1.0 } * powers[i % 7]
                })
                .collect();
            assert_eq!(numpy_sum(&v), sum, "sum of {n}");
            assert_eq!(numpy_mean(&v), Some(mean), "mean of {n}");
            assert_eq!(numpy_sample_sd(&v), Some(sd), "sd of {n}");
        }
        assert_eq!(numpy_sum(&[]), 0.0);
        assert_eq!(numpy_sample_sd(&[1.0]), None);
    }

    /// A byte-order mark before the header (a CSV saved by Excel) is not part of the column `x`.
    #[test]
    fn a_byte_order_mark_before_a_header_is_skipped() -> Result<(), AorError> {
        let plain = "x,y,z,r\n0.0,0.0,0.01,0.002\n";
        let marked = format!("\u{feff}{plain}");
        let (a, b) = (parse_engine_csv(plain, "a.csv")?, parse_engine_csv(&marked, "b.csv")?);
        assert_eq!(a.len(), 1);
        assert_eq!(a, b);
        let dump = "\u{feff}0.0 0.0 0.01 0.002\n";
        assert_eq!(parse_positions(dump, "c.txt")?.len(), 1);
        Ok(())
    }

    #[test]
    fn deck_seeds_are_the_recorded_ones_then_primes() {
        assert_eq!((deck_seed(0), deck_seed(1)), (32_452_843, 49_979_687));
        let (s2, s3) = (deck_seed(2), deck_seed(3));
        assert!(s2 > 50_979_687 && s3 > 51_979_687 && s2 < s3);
        for s in [s2, s3] {
            assert!((2..10_000).all(|d| !s.is_multiple_of(d)), "{s}");
        }
    }

    #[test]
    fn envelope_keeps_only_bins_that_hold_a_sphere() {
        let profile = envelope(&[0.1, 0.15, 0.55, -0.0], &[1.0, 3.0, 2.0, 0.5], 0.2);
        assert_eq!(profile, vec![(0.1, 3.0), (0.5, 2.0)]);
    }

    #[test]
    fn band_fit_needs_two_bins() {
        assert_eq!(band_fit(&[(0.1, 0.5)], 1.0, (0.2, 0.8)), (None, 1));
        let (angle, bins) =
            band_fit(&[(0.0, 0.9), (0.1, 0.7), (0.2, 0.6), (0.3, 0.1)], 1.0, (0.2, 0.8));
        assert_eq!(bins, 2);
        let expected = (1.0f64).atan().to_degrees(); // slope −0.1/0.1
        assert!((angle.unwrap_or(f64::NAN) - expected).abs() < 1e-12);
    }

    #[test]
    fn the_synthetic_cone_measures_its_own_angle() -> Result<(), AorError> {
        for angle_deg in [20.0f64, 30.0, 38.5] {
            let spheres = synthetic_cone(angle_deg.to_radians(), 0.055, 0.0025);
            let m = measure(&spheres, &AorSettings::default())?;
            // Every bin's highest top is a ring sphere on the bin's axis, exactly on the cone:
            // only round-off is left.
            let radial = m.radial_angle_deg.unwrap_or(f64::NAN);
            assert!((radial - angle_deg).abs() < 1e-9, "{angle_deg}: radial {radial}");
            for f in &m.flanks {
                let a = f.angle_deg.unwrap_or(f64::NAN);
                assert!((a - angle_deg).abs() < 1e-9, "{angle_deg}: {f:?}");
            }
            assert!(m.flank_sd_deg.unwrap_or(1.0) < 1e-9);
        }
        Ok(())
    }

    /// A rough pile for the comparison with the script: 2400 spheres of radius 2.5 mm ± 5 %
    /// scattered under a cone of slope 0.55 (28.8°) over a 58 mm base, with a few in the
    /// funnel's region (z ≥ 0.10 m), below the plate (z < 0) and beyond its edge, so that the
    /// selection, empty bins and the band's edges all play a part. Only `+`, `×` and `√` of
    /// PCG draws, so the same bits on every machine.
    fn rough_pile() -> Vec<SphereAt> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(28);
        let (base, slope) = (0.058, 0.55);
        let mut out = Vec::new();
        while out.len() < 2400 {
            let x: f64 = rng.random_range(-0.075..0.075);
            let y: f64 = rng.random_range(-0.075..0.075);
            let r = 0.0025 * (0.95 + 0.1 * rng.random::<f64>());
            let roll: f64 = rng.random();
            let rho = (x * x + y * y).sqrt();
            let z = if roll < 0.02 {
                0.10 + 0.05 * rng.random::<f64>()
            } else if roll < 0.04 {
                -0.015 * rng.random::<f64>() - 1e-4
            } else if rho > base {
                r
            } else {
                r + rng.random::<f64>().sqrt() * ((base - rho) * slope - 2.0 * r).max(0.0)
            };
            out.push((Vector3::new(x + 0.0017, y - 0.0009, z), r));
        }
        out
    }

    /// The cone of [`synthetic_cone`] (30°, 55 mm base, 2.5 mm spheres) as a table the script
    /// reads.
    fn cone_table() -> String {
        use std::fmt::Write as _;
        let mut cone = String::from("# synthetic_cone(30 deg, 0.055, 0.0025): x y z radius\n");
        for (c, r) in synthetic_cone(30f64.to_radians(), 0.055, 0.0025) {
            let _ = writeln!(cone, "{:?} {:?} {:?} {:?}", c.x, c.y, c.z, r);
        }
        cone
    }

    /// The rough pile as a LIGGGHTS dump (`write_dump ... custom id type x y z radius`).
    fn rough_dump() -> String {
        use std::fmt::Write as _;
        let pile = rough_pile();
        let mut dump = format!(
            "ITEM: TIMESTEP\n350000\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n\
             -0.08 0.08\n-0.08 0.08\n-0.02 0.24\nITEM: ATOMS id type x y z radius\n",
            pile.len()
        );
        for (k, (c, r)) in pile.iter().enumerate() {
            let _ = writeln!(dump, "{} 1 {:?} {:?} {:?} {:?}", k + 1, c.x, c.y, c.z, r);
        }
        dump
    }

    /// Writes `cone.txt` and `rough.dump` (the inputs of `agrees_with_measure_aor_py`) into
    /// `$AOR_FIXTURE_DIR` (default: the system's temporary directory).
    #[test]
    #[ignore = "writes the inputs of the recorded measure_aor.py fixtures"]
    fn write_inputs_for_measure_aor_py() -> std::io::Result<()> {
        let dir = std::env::var_os("AOR_FIXTURE_DIR")
            .map_or_else(std::env::temp_dir, std::path::PathBuf::from);
        std::fs::write(dir.join("cone.txt"), cone_table())?;
        std::fs::write(dir.join("rough.dump"), rough_dump())
    }

    /// What `measure_aor.py` printed into its `--json` file for one pile.
    struct Script {
        n_on_plate: usize,
        n_in_file: usize,
        com_xy: (f64, f64),
        height: f64,
        base_radius: f64,
        radial: Option<f64>,
        radial_bins: usize,
        flanks: [(Option<f64>, usize); 8],
        mean: Option<f64>,
        sd: Option<f64>,
        geometric: f64,
        profile_r: &'static [f64],
        profile_h: &'static [f64],
    }

    /// Agreement to 1e-9 relative; lengths near zero (the cone's axis, 1e-19 m) to 1e-15 m.
    fn close(ours: f64, script: f64) -> bool {
        (ours - script).abs() <= 1e-9 * ours.abs().max(script.abs()) + 1e-15
    }

    fn close_option(ours: Option<f64>, script: Option<f64>) -> bool {
        match (ours, script) {
            (Some(a), Some(b)) => close(a, b),
            (None, None) => true,
            _ => false,
        }
    }

    fn check(m: &AorMeasurement, s: &Script) {
        assert_eq!((m.n_on_plate, m.n_in_input), (s.n_on_plate, s.n_in_file));
        assert!(close(m.axis.0, s.com_xy.0) && close(m.axis.1, s.com_xy.1), "{:?}", m.axis);
        assert!(close(m.pile_height, s.height), "H {}", m.pile_height);
        assert!(close(m.base_radius, s.base_radius), "base {}", m.base_radius);
        assert!(close_option(m.radial_angle_deg, s.radial), "radial {:?}", m.radial_angle_deg);
        assert_eq!(m.radial_fit_bins, s.radial_bins);
        assert_eq!(m.flanks.len(), 8);
        for (f, &(angle, bins)) in m.flanks.iter().zip(&s.flanks) {
            assert!(close_option(f.angle_deg, angle) && f.bins == bins, "{f:?} against {angle:?}");
        }
        assert!(close_option(m.flank_mean_deg, s.mean), "mean {:?}", m.flank_mean_deg);
        assert!(close_option(m.flank_sd_deg, s.sd), "sd {:?}", m.flank_sd_deg);
        assert!(close(m.geometric_angle_deg, s.geometric));
        assert_eq!(m.radial_profile.len(), s.profile_r.len());
        for (&(r, h), (&sr, &sh)) in
            m.radial_profile.iter().zip(s.profile_r.iter().zip(s.profile_h))
        {
            assert!(close(r, sr) && close(h, sh), "({r}, {h}) against ({sr}, {sh})");
        }
    }

    /// The measurement against `measure_aor.py` itself, on the deck's copy, run by
    /// `/usr/bin/python3` (3.11, NumPy 1.24.2) on the files written by
    /// `write_inputs_for_measure_aor_py`:
    ///
    /// ```text
    /// AOR_FIXTURE_DIR=/tmp/aorfx cargo test -p dem-integrator --lib \
    ///     aor::tests::write_inputs -- --ignored
    /// python3 /work/shared/bench/liggghts-aor/measure_aor.py /tmp/aorfx/cone.txt --json cone.json
    /// python3 /work/shared/bench/liggghts-aor/measure_aor.py /tmp/aorfx/rough.dump --json rough.json
    /// ```
    ///
    /// The numbers below are those JSON files' (Python's `repr`, so every digit). The piles
    /// are read back through the readers, as the script reads them.
    #[test]
    fn agrees_with_measure_aor_py() -> Result<(), AorError> {
        let a = 30.00000000000001;
        let cone = Script {
            n_on_plate: 790,
            n_in_file: 790,
            com_xy: (-5.62138240316535e-19, 2.108018401187006e-19),
            height: 0.031754264805429415,
            base_radius: 0.04875000000000001,
            radial: Some(a),
            radial_bins: 7,
            flanks: [(Some(a), 7); 8],
            mean: Some(a),
            sd: Some(0.0),
            geometric: 33.07899546167745,
            profile_r: &[
                0.0024999999999999996,
                0.007499999999999999,
                0.012499999999999997,
                0.017499999999999998,
                0.022499999999999996,
                0.027499999999999997,
                0.032499999999999994,
                0.03749999999999999,
                0.042499999999999996,
                0.047499999999999994,
            ],
            profile_h: &[
                0.031754264805429415,
                0.028145825622994256,
                0.025259074277046125,
                0.022372322931097997,
                0.01948557158514987,
                0.016598820239201742,
                0.01371206889325361,
                0.010825317547305485,
                0.007938566201357352,
                0.005051814855409226,
            ],
        };
        let spheres = parse_positions(&cone_table(), "cone.txt")?;
        check(&measure(&spheres, &AorSettings::default())?, &cone);
        let rough = Script {
            n_on_plate: 1275,
            n_in_file: 2400,
            com_xy: (0.0012971668995540404, -3.2998219684320877e-05),
            height: 0.027876388984371215,
            base_radius: 0.06627385505544914,
            radial: Some(28.029714354264296),
            radial_bins: 6,
            flanks: [
                (Some(27.287727185970404), 7),
                (Some(26.347212314981316), 7),
                (Some(26.8037981848575), 7),
                (Some(26.18037063170686), 7),
                (Some(25.309535899986855), 7),
                (Some(25.90268625383067), 7),
                (Some(26.66423246839167), 7),
                (Some(28.7423721848319), 6),
            ],
            mean: Some(26.654741890569646),
            sd: Some(1.0334372500541655),
            geometric: 22.812801463961325,
            profile_r: &[
                0.002504180409594077,
                0.00751254122878223,
                0.012520902047970385,
                0.01752926286715854,
                0.02253762368634669,
                0.027545984505534846,
                0.032554345324723,
                0.037562706143911155,
                0.042571066963099306,
                0.047579427782287464,
                0.052587788601475616,
                0.05759614942066377,
                0.06260451023985192,
            ],
            profile_h: &[
                0.02772258104712681,
                0.027876388984371215,
                0.025635399296760484,
                0.023025455428146765,
                0.020429032897496525,
                0.017724945660733755,
                0.015115958648418306,
                0.012108161841317043,
                0.009756832091247954,
                0.007147183082928267,
                0.005245211876234901,
                0.005248697641378872,
                0.005248837229043572,
            ],
        };
        let spheres = parse_positions(&rough_dump(), "rough.dump")?;
        check(&measure(&spheres, &AorSettings::default())?, &rough);
        Ok(())
    }

    /// The measurement against `measure_aor.py` on a pile of our engine: the `final.csv` of
    /// `cargo xtask run data/liggghts-aor/plate-mur-a.ron --threads 1` (the work tree of
    /// issue #28, with EPSD2 and the mesh rig; seed 32452843, settled at 3.6 s, 1449 spheres
    /// left), kept as `data/liggghts-aor/fixtures/ours-plate-mur-a-32452843.csv`. The script
    /// reads no CSV, so its columns `x y z r` were copied verbatim (the same digits) into a
    /// table first:
    ///
    /// ```text
    /// python3 -c "import csv; rows = list(csv.DictReader(open('ours-plate-mur-a-32452843.csv'))); \
    ///     open('ours.txt', 'w').write(''.join(f\"{r['x']} {r['y']} {r['z']} {r['r']}\\n\" for r in rows))"
    /// python3 /work/shared/bench/liggghts-aor/measure_aor.py ours.txt --json ours.json
    /// ```
    #[test]
    fn agrees_with_measure_aor_py_on_a_pile_of_ours() -> Result<(), AorError> {
        let text =
            include_str!("../../../data/liggghts-aor/fixtures/ours-plate-mur-a-32452843.csv");
        let ours = Script {
            n_on_plate: 1449,
            n_in_file: 1449,
            com_xy: (0.00018825003333378072, 0.00023866703875364932),
            height: 0.028353627349670424,
            base_radius: 0.06292317861908422,
            radial: Some(23.16133877025927),
            radial_bins: 5,
            flanks: [
                (Some(25.139926776686906), 6),
                (Some(29.780025480814572), 6),
                (Some(23.59895843410169), 7),
                (Some(23.977477360965125), 6),
                (Some(29.88435159136357), 6),
                (Some(25.790823687728544), 7),
                (Some(18.430495411134967), 6),
                (Some(20.817315965111437), 8),
            ],
            mean: Some(24.67742183848835),
            sd: Some(3.96736271895844),
            geometric: 24.256662577755026,
            profile_r: &[
                0.0024999999999999996,
                0.007499999999999999,
                0.012499999999999997,
                0.017499999999999998,
                0.022499999999999996,
                0.027499999999999997,
                0.032499999999999994,
                0.03749999999999999,
                0.042499999999999996,
                0.047499999999999994,
                0.05249999999999999,
                0.05749999999999999,
                0.06249999999999999,
            ],
            profile_h: &[
                0.027715690762382592,
                0.0263813288454629,
                0.028353627349670424,
                0.02654786076602049,
                0.02635029449845806,
                0.02303402684722535,
                0.022995234800743277,
                0.02133704913117582,
                0.020652210299009714,
                0.01830791221664967,
                0.016005712847058522,
                0.012965246379625803,
                0.004997647866695355,
            ],
        };
        let spheres = parse_engine_csv(text, "ours-plate-mur-a-32452843.csv")?;
        check(&measure(&spheres, &AorSettings::default())?, &ours);
        Ok(())
    }

    #[test]
    fn an_empty_plate_and_bad_spheres_are_errors() {
        let far = [(Vector3::new(1.0, 0.0, 0.01), 0.0025)];
        assert!(matches!(
            measure(&far, &AorSettings::default()),
            Err(AorError::EmptyPile { n_in_input: 1 })
        ));
        let nan = [(Vector3::new(f64::NAN, 0.0, 0.01), 0.0025)];
        assert!(matches!(measure(&nan, &AorSettings::default()), Err(AorError::Invalid { .. })));
        let bad = AorSettings { band: (0.8, 0.2), ..AorSettings::default() };
        assert!(matches!(measure(&[], &bad), Err(AorError::Invalid { .. })));
    }
}
