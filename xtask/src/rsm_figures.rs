//! The pictures of a response-surface analysis as Design-Expert shows them, shared by
//! `cargo xtask rsm --plots` and the calibration report:
//! - for every pair of factors a contour map (`contour-XY`) and a 3-D surface (`surface-XY`),
//!   axes in actual units, the other factors held at the optimum (or the centre without one)
//!   and named in the title, design points and the optimum marked;
//! - residual diagnostics: normal probability plot of the externally studentized residuals
//!   (`residuals-normal`), residuals against predicted (`residuals-vs-predicted`) and against
//!   run (`residuals-vs-run`) with the Bonferroni outlier limits, Cook's distance per run
//!   (`cooks-distance`), the Box–Cox plot (`box-cox`) and predicted against actual
//!   (`predicted-vs-actual`).

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use dem_stats::{BoxCoxOptions, FittedModel, factor_letter, normal_probability};
use plotters::style::RGBColor;
use statrs::distribution::{ContinuousCDF, Normal};

use crate::plots::{
    self, ContourMap, DesignMark, Flag, Grid, Labels, Layer, Mark, Rule, SurfacePoint, SurfaceView,
    XyPlot,
};

/// How a factor is named on the axes.
#[derive(Clone, Debug, Default)]
pub struct FactorAxis {
    /// Its column name (`a`, `mu_s`).
    pub name: String,
    /// What it is (`rolling friction, particle–particle`), if known.
    pub description: Option<String>,
    /// Its unit in actual units (`Pa`, `–`), if known.
    pub unit: Option<String>,
}

/// What to draw: a fitted model, how to name its factors and response, and its optimum.
#[derive(Clone, Debug)]
pub struct Figures<'a> {
    /// The fitted model (its ranges, if any, give the axes in actual units).
    pub model: &'a FittedModel,
    /// One entry per factor, in the model's order.
    pub factors: Vec<FactorAxis>,
    /// The response's name (`angle of repose`).
    pub response: String,
    /// The response's unit (`°`), if known.
    pub response_unit: Option<String>,
    /// The optimum in coded units, if there is one; the held factors sit there.
    pub optimum: Option<Vec<f64>>,
}

/// Coded distance within which a design point counts as lying in a plotted slice.
const SLICE_TOLERANCE: f64 = 0.05;
/// Grid nodes per axis of contour maps and of 3-D surfaces.
const CONTOUR_NODES: usize = 81;
const SURFACE_NODES: usize = 31;

const BLUE: RGBColor = RGBColor(30, 80, 200);
const RED: RGBColor = RGBColor(200, 30, 30);
const GREEN: RGBColor = RGBColor(20, 140, 40);
const GREY: RGBColor = RGBColor(90, 90, 90);

/// Four significant digits, without trailing noise.
fn sig(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    let digits = (3 - value.abs().log10().floor() as i32).clamp(0, 8) as usize;
    let text = format!("{value:.digits$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        text
    }
}

impl Figures<'_> {
    fn letter(&self, i: usize) -> &'static str {
        factor_letter(i).unwrap_or("?")
    }

    /// `A: name`, or `A: description (name)`.
    fn short(&self, i: usize) -> String {
        let f = &self.factors[i];
        match &f.description {
            Some(d) => format!("{}: {d} ({})", self.letter(i), f.name),
            None => format!("{}: {}", self.letter(i), f.name),
        }
    }

    /// The axis title: the short name with the unit, or "(coded)" without ranges.
    fn axis(&self, i: usize) -> String {
        let unit = match (self.model.ranges(), &self.factors[i].unit) {
            (None, _) => " (coded)".to_owned(),
            (Some(_), Some(u)) => format!(" [{u}]"),
            (Some(_), None) => String::new(),
        };
        format!("{}{unit}", self.short(i))
    }

    fn response_label(&self) -> String {
        match &self.response_unit {
            Some(u) => format!("{} [{u}]", self.response),
            None => self.response.clone(),
        }
    }

    fn to_axis(&self, i: usize, coded: f64) -> f64 {
        self.model.ranges().map_or(coded, |r| r[i].to_actual(coded))
    }

    /// The held factors of the (i, j) slice, named with their values, for the title.
    fn held_text(&self, i: usize, j: usize, held: &[f64]) -> String {
        let place = if self.optimum.is_some() { "at the optimum" } else { "at the centre" };
        let parts: Vec<String> = (0..self.model.factors())
            .filter(|&m| m != i && m != j)
            .map(|m| {
                // A dimensionless factor's "–" would read as a dash in the title.
                let unit = match self.factors[m].unit.as_deref() {
                    Some(u) if u != "–" && u != "-" => format!(" {u}"),
                    _ => String::new(),
                };
                if self.model.ranges().is_some() {
                    format!(
                        "{} = {}{unit} (coded {:+.2})",
                        self.short(m),
                        sig(self.to_axis(m, held[m])),
                        held[m]
                    )
                } else {
                    format!("{} = {:+.3} (coded)", self.short(m), held[m])
                }
            })
            .collect();
        if parts.is_empty() { String::new() } else { format!("{}, {place}", parts.join(", ")) }
    }
}

/// Writes every figure into `dir`; returns the files written (PNG and SVG of each).
pub fn write(dir: &Path, figures: &Figures<'_>) -> Result<Vec<PathBuf>> {
    let model = figures.model;
    let k = model.factors();
    if figures.factors.len() != k {
        bail!("{} factor names for a model of {k} factors", figures.factors.len());
    }
    if let Some(optimum) = &figures.optimum
        && optimum.len() != k
    {
        bail!("an optimum of {} coordinates for a model of {k} factors", optimum.len());
    }
    let mut files = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            files.extend(surface_pair(dir, figures, i, j)?);
        }
    }
    files.extend(diagnostics(dir, figures)?);
    Ok(files)
}

fn surface_pair(dir: &Path, f: &Figures<'_>, i: usize, j: usize) -> Result<Vec<PathBuf>> {
    let model = f.model;
    let k = model.factors();
    let held = f.optimum.clone().unwrap_or_else(|| vec![0.0; k]);
    let extent = model.coded_points().iter().fold(1.0_f64, |m, x| m.max(x.abs())).min(1e6);
    let runs: Vec<&[f64]> = model.coded_points().chunks_exact(k).collect();
    let in_slice = |p: &[f64]| {
        (0..k).filter(|&m| m != i && m != j).all(|m| (p[m] - held[m]).abs() <= SLICE_TOLERANCE)
    };
    let grid_of = |nodes: usize| -> Result<Grid> {
        let s = model.response_surface(
            i,
            j,
            &held,
            (-extent, extent),
            (-extent, extent),
            (nodes, nodes),
        )?;
        Ok(Grid {
            xs: s.xs.iter().map(|&x| f.to_axis(i, x)).collect(),
            ys: s.ys.iter().map(|&y| f.to_axis(j, y)).collect(),
            z: s.values.chunks(s.xs.len().max(1)).map(<[f64]>::to_vec).collect(),
        })
    };
    // Design points, replicates merged and counted; projected ones first so slice points sit on top.
    let mut marks: Vec<DesignMark> = Vec::new();
    for p in &runs {
        let (x, y, inside) = (f.to_axis(i, p[i]), f.to_axis(j, p[j]), in_slice(p));
        let scale = |v: f64| 1e-9 * (1.0 + v.abs());
        match marks.iter_mut().find(|m| {
            m.in_slice == inside && (m.x - x).abs() <= scale(x) && (m.y - y).abs() <= scale(y)
        }) {
            Some(m) => m.count += 1,
            None => marks.push(DesignMark { x, y, count: 1, in_slice: inside }),
        }
    }
    // A projected point under a slice point is hidden by it: keep the slice point's count only.
    let slice: Vec<(f64, f64)> = marks.iter().filter(|m| m.in_slice).map(|m| (m.x, m.y)).collect();
    marks.retain(|m| {
        m.in_slice
            || !slice.iter().any(|&(x, y)| {
                (m.x - x).abs() <= 1e-9 * (1.0 + x.abs())
                    && (m.y - y).abs() <= 1e-9 * (1.0 + y.abs())
            })
    });
    marks.sort_by_key(|m| m.in_slice);
    let at_optimum = f.optimum.as_ref().map(|o| -> Result<(f64, f64, f64)> {
        Ok((f.to_axis(i, o[i]), f.to_axis(j, o[j]), model.predict(o)?))
    });
    let at_optimum = at_optimum.transpose()?;
    let held_text = f.held_text(i, j, &held);
    let title = if held_text.is_empty() {
        format!("{} over {} and {}", f.response, f.letter(i), f.letter(j))
    } else {
        format!("{} over {} and {}; {held_text}", f.response, f.letter(i), f.letter(j))
    };
    let (x_label, y_label, z_label) = (f.axis(i), f.axis(j), f.response_label());
    let labels = Labels { title: &title, x: &x_label, y: &y_label };
    let pair = format!("{}{}", f.letter(i), f.letter(j)).to_lowercase();
    let mut files = Vec::new();
    let contour_grid = grid_of(CONTOUR_NODES)?;
    files.extend(plots::contour_map(
        &dir.join(format!("contour-{pair}")),
        &ContourMap {
            labels: labels.clone(),
            grid: &contour_grid,
            colour_label: &z_label,
            points: &marks,
            optimum: at_optimum.map(|(x, y, z)| Flag { x, y, text: format!("optimum {}", sig(z)) }),
        },
    )?);
    let surface_grid = grid_of(SURFACE_NODES)?;
    let mut points = Vec::new();
    for (p, &observed) in runs.iter().zip(model.response()) {
        if in_slice(p) {
            let mut at = held.clone();
            at[i] = p[i];
            at[j] = p[j];
            points.push(SurfacePoint {
                x: f.to_axis(i, p[i]),
                y: f.to_axis(j, p[j]),
                observed,
                predicted: model.predict(&at)?,
            });
        }
    }
    files.extend(plots::surface_3d(
        &dir.join(format!("surface-{pair}")),
        &SurfaceView {
            labels,
            z_label: &z_label,
            grid: &surface_grid,
            points: &points,
            optimum: at_optimum,
        },
    )?);
    Ok(files)
}

/// Sample quantile with linear interpolation between order statistics (Hyndman & Fan type 7).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

fn diagnostics(dir: &Path, f: &Figures<'_>) -> Result<Vec<PathBuf>> {
    let model = f.model;
    let runs = model.diagnostics();
    let limit = model.outlier_limit(0.05);
    let response = f.response_label();
    let mut files = Vec::new();
    let studentized: Vec<(usize, f64, f64)> = runs
        .iter()
        .filter_map(|r| r.externally_studentized.map(|t| (r.run, r.predicted, t)))
        .collect();
    let left_out: Vec<String> = runs
        .iter()
        .filter(|r| r.externally_studentized.is_none())
        .map(|r| r.run.to_string())
        .collect();
    let undefined_note = if left_out.is_empty() {
        Vec::new()
    } else {
        vec![format!("runs {} left out (studentized residual undefined)", left_out.join(", "))]
    };
    let tag = |t: f64, run: usize| {
        if limit.is_some_and(|l| t.abs() > l) { run.to_string() } else { String::new() }
    };
    let limit_rules = |vertical: bool| -> Vec<Rule> {
        let mut rules = vec![Rule { at: 0.0, vertical, label: String::new(), colour: GREY }];
        if let Some(l) = limit {
            for at in [l, -l] {
                rules.push(Rule { at, vertical, label: format!("{:+.3}", at), colour: RED });
            }
        }
        rules
    };
    if !studentized.is_empty() {
        let values: Vec<f64> = studentized.iter().map(|s| s.2).collect();
        let normal = normal_probability(&values)?;
        let standard = Normal::new(0.0, 1.0)?;
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        // The reference line through the quartiles: x = a + b z.
        let (z25, z75) = (standard.inverse_cdf(0.25), standard.inverse_cdf(0.75));
        let (q25, q75) = (quantile(&sorted, 0.25), quantile(&sorted, 0.75));
        let b = (q75 - q25) / (z75 - z25);
        let a = q25 - b * z25;
        // At least ±2.45 so the 1 % and 99 % ticks show.
        let z_top = (normal.iter().map(|p| p.z.abs()).fold(0.0, f64::max) + 0.35).max(2.45);
        let ticks = [1.0, 5.0, 10.0, 20.0, 30.0, 50.0, 70.0, 80.0, 90.0, 95.0, 99.0]
            .iter()
            .map(|&p| (standard.inverse_cdf(p / 100.0), format!("{p}")))
            .collect();
        files.extend(plots::xy_plot(
            &dir.join("residuals-normal"),
            &XyPlot {
                labels: Labels {
                    title: &format!("Normal plot of residuals ({})", f.response),
                    x: "externally studentized residuals",
                    y: "normal % probability",
                },
                layers: vec![
                    Layer {
                        name: String::new(),
                        points: vec![(a - b * z_top, -z_top), (a + b * z_top, z_top)],
                        mark: Mark::Line,
                        colour: RED,
                        tags: Vec::new(),
                    },
                    Layer {
                        name: String::new(),
                        points: normal.iter().map(|p| (p.value, p.z)).collect(),
                        mark: Mark::Points,
                        colour: BLUE,
                        tags: normal.iter().map(|p| tag(p.value, studentized[p.index].0)).collect(),
                    },
                ],
                rules: Vec::new(),
                y_ticks: Some(ticks),
                note: undefined_note.clone(),
                x_integers: false,
                x_range: None,
                y_range: Some((-z_top, z_top)),
            },
        )?);
        for (stem, x_label, x_of) in [
            ("residuals-vs-predicted", format!("predicted {response}"), 0),
            ("residuals-vs-run", "run number".to_owned(), 1),
        ] {
            let title = if x_of == 0 {
                "Externally studentized residuals against predicted"
            } else {
                "Externally studentized residuals against run"
            };
            files.extend(plots::xy_plot(
                &dir.join(stem),
                &XyPlot {
                    labels: Labels { title, x: &x_label, y: "externally studentized residuals" },
                    layers: vec![Layer {
                        name: String::new(),
                        points: studentized
                            .iter()
                            .map(|&(run, p, t)| (if x_of == 0 { p } else { run as f64 }, t))
                            .collect(),
                        mark: Mark::Points,
                        colour: BLUE,
                        tags: studentized.iter().map(|&(run, _, t)| tag(t, run)).collect(),
                    }],
                    rules: limit_rules(false),
                    y_ticks: None,
                    note: undefined_note.clone(),
                    x_integers: x_of == 1,
                    x_range: None,
                    y_range: None,
                },
            )?);
        }
    }
    let cooks: Vec<(f64, f64)> =
        runs.iter().filter_map(|r| r.cooks_distance.map(|d| (r.run as f64, d))).collect();
    if !cooks.is_empty() {
        let top = cooks.iter().map(|c| c.1).fold(1.0, f64::max) * 1.08;
        files.extend(plots::xy_plot(
            &dir.join("cooks-distance"),
            &XyPlot {
                labels: Labels {
                    title: "Cook's distance per run",
                    x: "run number",
                    y: "Cook's distance",
                },
                layers: vec![Layer {
                    name: String::new(),
                    points: cooks.clone(),
                    mark: Mark::Stems,
                    colour: BLUE,
                    tags: cooks
                        .iter()
                        .map(|&(run, d)| if d > 1.0 { format!("{run}") } else { String::new() })
                        .collect(),
                }],
                rules: vec![Rule { at: 1.0, vertical: false, label: "D = 1".into(), colour: RED }],
                y_ticks: None,
                note: Vec::new(),
                x_integers: true,
                x_range: Some((0.0, runs.len() as f64 + 1.0)),
                y_range: Some((0.0, top)),
            },
        )?);
    }
    match model.box_cox(&BoxCoxOptions::default()) {
        Ok(bc) => {
            let (lambda_low, lambda_high) =
                (BoxCoxOptions::default().lambda_low, BoxCoxOptions::default().lambda_high);
            let low = bc.ci_low.map_or_else(|| format!("< {lambda_low}"), |v| format!("{v:.2}"));
            let high = bc.ci_high.map_or_else(|| format!("> {lambda_high}"), |v| format!("{v:.2}"));
            // Room above the threshold line for the note.
            let top = bc.curve.iter().map(|p| p.1).fold(bc.threshold_ln_ss, f64::max);
            let span = top - bc.min_ln_ss;
            let y_range = (bc.min_ln_ss - 0.05 * span, top + 0.3 * span);
            let verdict = if bc.contains(1.0) {
                "λ = 1 is inside the interval: no transform recommended".to_owned()
            } else {
                format!(
                    "λ = 1 is outside the interval: consider the power λ ≈ {:.2}",
                    bc.best_lambda
                )
            };
            let mut rules = vec![
                Rule {
                    at: bc.best_lambda,
                    vertical: true,
                    label: format!("best {:.2}", bc.best_lambda),
                    colour: GREEN,
                },
                Rule { at: 1.0, vertical: true, label: "current 1".into(), colour: BLUE },
                Rule {
                    at: bc.threshold_ln_ss,
                    vertical: false,
                    label: format!("{:.0} % limit", 100.0 * bc.confidence),
                    colour: GREY,
                },
            ];
            for (end, name) in [(bc.ci_low, "low C.I."), (bc.ci_high, "high C.I.")] {
                if let Some(at) = end {
                    rules.push(Rule { at, vertical: true, label: name.into(), colour: RED });
                }
            }
            files.extend(plots::xy_plot(
                &dir.join("box-cox"),
                &XyPlot {
                    labels: Labels {
                        title: &format!("Box–Cox plot for power transforms ({})", f.response),
                        x: "lambda",
                        y: "ln(residual SS)",
                    },
                    layers: vec![Layer {
                        name: String::new(),
                        points: bc.curve.clone(),
                        mark: Mark::Line,
                        colour: BLUE,
                        tags: Vec::new(),
                    }],
                    rules,
                    y_ticks: None,
                    note: vec![
                        format!(
                            "best λ = {:.2}, {:.0} % C.I. [{low}, {high}]",
                            bc.best_lambda,
                            100.0 * bc.confidence,
                        ),
                        verdict,
                    ],
                    x_integers: false,
                    x_range: None,
                    y_range: Some(y_range),
                },
            )?);
        }
        Err(e) => eprintln!("warning: no Box–Cox plot: {e}"),
    }
    let pva: Vec<(f64, f64)> = runs.iter().map(|r| (r.actual, r.predicted)).collect();
    files.extend(plots::predicted_vs_actual(
        &dir.join("predicted-vs-actual"),
        &Labels {
            title: &format!("Predicted against actual ({})", f.response),
            x: &format!("actual {response}"),
            y: &format!("predicted {response}"),
        },
        &pva,
    )?);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_stats::{Dataset, FactorRange, ModelOrder, Table};

    /// Table 4 (coded) given actual units with made-up ranges, fitted quadratic.
    fn table4_actual() -> FittedModel {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/table4.csv");
        let table = Table::parse_csv(&std::fs::read_to_string(path).expect("csv")).expect("csv");
        let coded = Dataset::from_table(&table, None, None).expect("data");
        let ranges = vec![
            FactorRange::new(0.1, 0.3).expect("range"),
            FactorRange::new(0.3, 0.7).expect("range"),
            FactorRange::new(0.05, 0.15).expect("range"),
        ];
        let actual: Vec<f64> = coded
            .coded_points()
            .chunks_exact(3)
            .flat_map(|p| p.iter().zip(&ranges).map(|(&x, r)| r.to_actual(x)).collect::<Vec<_>>())
            .collect();
        Dataset::from_actual(
            coded.factor_names().to_vec(),
            "y",
            actual,
            coded.response().to_vec(),
            ranges,
        )
        .expect("data")
        .fit(ModelOrder::Quadratic)
        .expect("fit")
    }

    /// Every figure is written as PNG and SVG for a three-factor model with an optimum at the
    /// edge of the box.
    #[test]
    fn writes_every_figure() -> Result<()> {
        let model = table4_actual();
        let dir = std::env::temp_dir().join(format!("xtask-rsm-figures-{}", std::process::id()));
        let figures = Figures {
            model: &model,
            factors: ["a", "b", "c"]
                .iter()
                .map(|n| FactorAxis {
                    name: (*n).into(),
                    description: None,
                    unit: Some("–".into()),
                })
                .collect(),
            response: "angle of repose".into(),
            response_unit: Some("°".into()),
            optimum: Some(vec![-0.2, 0.4, 1.0]),
        };
        let files = write(&dir, &figures)?;
        let names: Vec<String> = files
            .iter()
            .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        for stem in [
            "contour-ab",
            "contour-ac",
            "contour-bc",
            "surface-ab",
            "surface-bc",
            "residuals-normal",
            "residuals-vs-predicted",
            "residuals-vs-run",
            "cooks-distance",
            "box-cox",
            "predicted-vs-actual",
        ] {
            for ext in ["png", "svg"] {
                let name = format!("{stem}.{ext}");
                assert!(names.contains(&name), "{name} missing from {names:?}");
                let len = std::fs::metadata(dir.join(&name))?.len();
                assert!(len > 2000, "{name} is only {len} bytes");
            }
        }
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn refuses_mismatched_names() {
        let model = table4_actual();
        let figures = Figures {
            model: &model,
            factors: vec![FactorAxis::default()],
            response: "y".into(),
            response_unit: None,
            optimum: None,
        };
        assert!(write(Path::new("/nonexistent"), &figures).is_err());
    }

    #[test]
    fn values_print_with_four_significant_digits() {
        assert_eq!(sig(0.25), "0.25");
        assert_eq!(sig(0.123456), "0.1235");
        assert_eq!(sig(51.8523), "51.85");
        assert_eq!(sig(12000.0), "12000");
        assert_eq!(sig(0.0), "0");
    }

    #[test]
    fn quartiles_interpolate() {
        let sorted = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&sorted, 0.25), 2.0);
        assert_eq!(quantile(&sorted, 0.5), 3.0);
        assert!((quantile(&[1.0, 2.0], 0.25) - 1.25).abs() < 1e-15);
    }
}
