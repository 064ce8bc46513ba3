//! `cargo xtask rsm`: fit a response surface to a CSV, print Design-Expert-like tables or JSON,
//! and optionally find the settings that best meet a target.
//!
//! `cargo xtask rsm --input FILE.csv [--factors COL,COL,…] [--response COL]
//! [--model quadratic|2fi|linear|mean] [--ranges A=lo:hi,…] [--json]
//! [--target T --lower L --upper U [--bounds A=lo:hi,…] [--seed S]]
//! [--plots DIR [--units NAME=UNIT,…]]`
//!
//! Factors default to every column but the response (default: the last column) and are lettered
//! A, B, C… in the order given. Values are coded units unless `--ranges` gives each factor's −1
//! and +1 levels in actual units; `--bounds` (default: the factorial box) is in the same units as
//! the data. Without `--model` the fit summary's suggestion is used. `--json` prints one object:
//! `{"model", "coefficients", "std_errors", "anova", "fit", "optimum" (with --target)}`; the
//! key names are kept stable because other tools read them.
//!
//! `--plots DIR` writes Design-Expert's pictures there as PNG and SVG (see
//! [`crate::rsm_figures`]): contour maps and 3-D surfaces for every factor pair with the other
//! factors held at the optimum (with `--target`) or the centre, and the residual diagnostics
//! (normal plot, residuals against predicted and run, Cook's distance, Box–Cox, predicted against
//! actual). `--units` names the unit of factors (by letter or column) and of the response (by
//! its column) for the axis titles.

use anyhow::{Context as _, bail};
use dem_stats::{
    AnovaRow, Dataset, FactorRange, FitSummary, FittedModel, Goal, LackOfFitRow, ModelOrder,
    Optimization, OptimizeOptions, ResponseGoal, SearchBox, SequentialRow, Table, factor_letter,
    optimize::optimize, parse_assignments,
};
use serde_json::{Map, Value, json};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Command-line arguments of `cargo xtask rsm`.
#[derive(clap::Args)]
pub struct Args {
    /// CSV file with a header row.
    #[arg(long)]
    input: PathBuf,
    /// Factor columns in order (lettered A, B, …); default: every column but the response.
    #[arg(long, value_delimiter = ',')]
    factors: Option<Vec<String>>,
    /// Response column; default: the last column.
    #[arg(long)]
    response: Option<String>,
    /// Model order: quadratic, 2fi, linear or mean; default: the fit summary's suggestion.
    #[arg(long)]
    model: Option<String>,
    /// The data are in actual units with these −1 and +1 levels: A=lo:hi,B=lo:hi,…
    #[arg(long)]
    ranges: Option<String>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
    /// Response target for the desirability optimisation.
    #[arg(long, allow_negative_numbers = true, requires_all = ["lower", "upper"])]
    target: Option<f64>,
    /// Lower acceptable response (desirability 0 below).
    #[arg(long, allow_negative_numbers = true, requires = "target")]
    lower: Option<f64>,
    /// Upper acceptable response (desirability 0 above).
    #[arg(long, allow_negative_numbers = true, requires = "target")]
    upper: Option<f64>,
    /// Search bounds per factor, in the data's units: A=lo:hi,… (default: the factorial box).
    #[arg(long, requires = "target")]
    bounds: Option<String>,
    /// Seed of the optimisation's random starting points.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the contour, 3-D surface and residual-diagnostic plots (PNG and SVG) here.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Units for the plots' axes: NAME=UNIT,… with factors by letter or column name and the
    /// response by its column name.
    #[arg(long, requires = "plots")]
    units: Option<String>,
}

/// Reads, fits, reports and optionally optimises.
pub fn run(args: Args) -> anyhow::Result<()> {
    let path = args.input.display().to_string();
    let text = std::fs::read_to_string(&args.input).with_context(|| format!("reading {path}"))?;
    let table = Table::parse_csv(&text).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
    let mut data = Dataset::from_table(&table, args.factors.as_deref(), args.response.as_deref())
        .map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
    if let Some(text) = &args.ranges {
        let ranges = factor_ranges(&data, text).context("--ranges")?;
        data = data.coded_from_actual(ranges).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
    }
    let summary = FitSummary::new(&data).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
    let model = match &args.model {
        Some(name) => {
            let order: ModelOrder = name.parse().context("--model")?;
            data.fit(order).map_err(|e| anyhow::anyhow!("{path}: {e}"))?
        }
        // A mean-only model cannot be explored or optimised: take at least the linear one.
        None => {
            let order = summary.suggested.max(ModelOrder::Linear);
            data.fit(order).map_err(|e| anyhow::anyhow!("{path}: {e}"))?
        }
    };
    let optimum = match args.target {
        Some(target) => {
            let (Some(lower), Some(upper)) = (args.lower, args.upper) else {
                bail!("--target needs --lower and --upper");
            };
            let search = search_box(&model, args.bounds.as_deref()).context("--bounds")?;
            let goal = Goal::target(lower, target, upper);
            let options = OptimizeOptions { seed: args.seed, ..OptimizeOptions::default() };
            let result = optimize(
                &[ResponseGoal { model: &model, goal, importance: 1.0 }],
                &search,
                &options,
            )
            .context("optimisation")?;
            for warning in &result.warnings {
                eprintln!("warning: {warning}");
            }
            Some((target, result))
        }
        None => None,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&json_report(&model, optimum.as_ref())?)?);
    } else {
        let mut out = String::new();
        write_fit_summary(&mut out, &summary, args.model.is_none())?;
        write_anova(&mut out, &model)?;
        if let Some((target, result)) = &optimum {
            write_optimum(&mut out, &model, *target, result)?;
        }
        print!("{out}");
    }
    if let Some(dir) = &args.plots {
        let figures = figures(&model, args.units.as_deref(), optimum.as_ref())?;
        let files = crate::rsm_figures::write(dir, &figures)?;
        eprintln!("wrote {} plot files to {}", files.len(), dir.display());
    }
    Ok(())
}

/// What the plots are drawn from: the model, the units from `--units`, the optimum.
fn figures<'a>(
    model: &'a FittedModel,
    units: Option<&str>,
    optimum: Option<&(f64, Optimization)>,
) -> anyhow::Result<crate::rsm_figures::Figures<'a>> {
    let mut factors: Vec<crate::rsm_figures::FactorAxis> = model
        .factor_names()
        .iter()
        .map(|name| crate::rsm_figures::FactorAxis { name: name.clone(), ..Default::default() })
        .collect();
    let mut response_unit = None;
    for item in units.unwrap_or_default().split(',').filter(|s| !s.trim().is_empty()) {
        let Some((name, unit)) = item.split_once('=') else {
            bail!("--units: {item:?} is not NAME=UNIT");
        };
        let unit = Some(unit.trim().to_owned());
        if name.trim() == model.response_name() {
            response_unit = unit;
        } else {
            factors[model.factor_index(name).context("--units")?].unit = unit;
        }
    }
    Ok(crate::rsm_figures::Figures {
        model,
        factors,
        response: model.response_name().to_owned(),
        response_unit,
        optimum: optimum.map(|(_, result)| result.best().coded.clone()),
    })
}

/// One range per factor from `A=lo:hi,…` (every factor needs one).
fn factor_ranges(data: &Dataset, text: &str) -> anyhow::Result<Vec<FactorRange>> {
    let mut ranges: Vec<Option<FactorRange>> = vec![None; data.factors()];
    for (name, low, high) in parse_assignments(text, false)? {
        let index = data.factor_index(&name)?;
        ranges[index] = Some(FactorRange::new(low, high)?);
    }
    ranges
        .into_iter()
        .enumerate()
        .map(|(i, range)| {
            range.ok_or_else(|| {
                anyhow::anyhow!(
                    "no range for factor {} ({:?}); give one for every factor",
                    factor_letter(i).unwrap_or("?"),
                    data.factor_names()[i]
                )
            })
        })
        .collect()
}

/// The search box in coded units: the factorial box, narrowed or widened by `--bounds` (given in
/// the data's units).
fn search_box(model: &FittedModel, bounds: Option<&str>) -> anyhow::Result<SearchBox> {
    let k = model.factors();
    let mut lower = vec![-1.0; k];
    let mut upper = vec![1.0; k];
    if let Some(text) = bounds {
        for (name, low, high) in parse_assignments(text, true)? {
            let index = model.factor_index(&name)?;
            let (low, high) = match model.ranges() {
                Some(ranges) => (ranges[index].to_coded(low), ranges[index].to_coded(high)),
                None => (low, high),
            };
            lower[index] = low;
            upper[index] = high;
        }
    }
    Ok(SearchBox::new(lower, upper)?)
}

fn anova_json(row: &AnovaRow) -> Value {
    json!({"source": row.source, "ss": row.ss, "df": row.df, "ms": row.ms, "f": row.f, "p": row.p})
}

fn letters_map(model: &FittedModel, values: &[f64]) -> anyhow::Result<Map<String, Value>> {
    let mut map = Map::new();
    for (i, value) in values.iter().enumerate().take(model.factors()) {
        map.insert(factor_letter(i)?.to_owned(), json!(value));
    }
    Ok(map)
}

fn json_report(
    model: &FittedModel,
    optimum: Option<&(f64, Optimization)>,
) -> anyhow::Result<Value> {
    let mut coefficients = Map::new();
    let mut std_errors = Map::new();
    for c in model.coefficients() {
        coefficients.insert(c.term.clone(), json!(c.estimate));
        std_errors.insert(c.term.clone(), json!(c.std_error));
    }
    let s = model.statistics();
    let mut report = json!({
        "model": model.order().name(),
        "coefficients": coefficients,
        "std_errors": std_errors,
        "anova": model.anova().iter().map(anova_json).collect::<Vec<_>>(),
        "fit": {
            "r2": s.r2,
            "adj_r2": s.adj_r2,
            "pred_r2": s.pred_r2,
            "press": s.press,
            "cv_percent": s.cv_percent,
            "adeq_precision": s.adeq_precision,
            "std_dev": s.std_dev,
            "mean": s.mean,
        },
    });
    if let (Some((_, result)), Some(object)) = (optimum, report.as_object_mut()) {
        let best = result.best();
        let outcome = result.responses.first();
        let mut entry = json!({
            "coded": letters_map(model, &best.coded)?,
            "predicted": best.predicted.first().copied().unwrap_or_default(),
            "desirability": best.desirability,
            "target_reachable": outcome.is_some_and(|o| o.reachable),
            "best_reachable": outcome.map(|o| o.closest_reachable),
            "reachable_range": outcome.map(|o| [o.min, o.max]),
            "warnings": result.warnings.iter().map(ToString::to_string).collect::<Vec<_>>(),
        });
        if let (Some(ranges), Some(map)) = (model.ranges(), entry.as_object_mut()) {
            let actual: Vec<f64> =
                best.coded.iter().zip(ranges).map(|(&x, r)| r.to_actual(x)).collect();
            map.insert("actual".into(), Value::Object(letters_map(model, &actual)?));
        }
        object.insert("optimum".into(), entry);
    }
    Ok(report)
}

fn p_text(p: Option<f64>) -> String {
    match p {
        Some(p) if p < 1e-4 => "< 0.0001".into(),
        Some(p) => format!("{p:.4}"),
        None => String::new(),
    }
}

fn opt_text(value: Option<f64>, decimals: usize) -> String {
    value.map_or_else(|| "N/A".into(), |v| format!("{v:.decimals$}"))
}

/// One line of a sums-of-squares table (sequential, lack of fit, ANOVA).
struct SsLine<'a> {
    source: &'a str,
    ss: f64,
    df: usize,
    ms: f64,
    f: Option<f64>,
    p: Option<f64>,
}

impl SsLine<'_> {
    /// The header of a sums-of-squares table whose source column is `width` wide.
    fn header(out: &mut String, width: usize) -> std::fmt::Result {
        writeln!(
            out,
            "{:<width$} {:>14} {:>4} {:>12} {:>9} {:>9}",
            "Source", "Sum of Squares", "df", "Mean Square", "F-value", "p-value"
        )
    }

    /// Writes the line, its source column `width` wide, `note` after it.
    fn write(&self, out: &mut String, width: usize, note: &str) -> std::fmt::Result {
        writeln!(
            out,
            "{:<width$} {:>14.4} {:>4} {:>12.4} {:>9} {:>9}{note}",
            self.source,
            self.ss,
            self.df,
            self.ms,
            self.f.map_or_else(String::new, |f| format!("{f:.2}")),
            p_text(self.p)
        )
    }
}

fn write_fit_summary(out: &mut String, summary: &FitSummary, choosing: bool) -> anyhow::Result<()> {
    let suggested = summary.suggested;
    writeln!(out, "Fit Summary\n\nSequential Model Sum of Squares [Type I]")?;
    SsLine::header(out, 18)?;
    for row in &summary.sequential {
        let note = if row.order == Some(suggested) && row.order > Some(ModelOrder::Mean) {
            "  Suggested"
        } else {
            ""
        };
        let SequentialRow { source, ss, df, ms, f, p, .. } = row;
        SsLine { source, ss: *ss, df: *df, ms: *ms, f: *f, p: *p }.write(out, 18, note)?;
    }
    for (order, reason) in &summary.aliased {
        writeln!(out, "{:<18} aliased: {reason}", order.name())?;
    }
    if !summary.lack_of_fit.is_empty() {
        writeln!(out, "\nLack of Fit Tests")?;
        SsLine::header(out, 18)?;
        for LackOfFitRow { source, ss, df, ms, f, p } in &summary.lack_of_fit {
            SsLine { source, ss: *ss, df: *df, ms: *ms, f: *f, p: *p }.write(out, 18, "")?;
        }
    }
    writeln!(out, "\nModel Summary Statistics")?;
    writeln!(
        out,
        "{:<18} {:>10} {:>10} {:>12} {:>13} {:>10}",
        "Source", "Std. Dev.", "R²", "Adjusted R²", "Predicted R²", "PRESS"
    )?;
    for row in &summary.model_summary {
        writeln!(
            out,
            "{:<18} {:>10.4} {:>10.4} {:>12.4} {:>13} {:>10}",
            row.order.name(),
            row.std_dev,
            row.r2,
            row.adj_r2,
            opt_text(row.pred_r2, 4),
            opt_text(row.press, 2)
        )?;
    }
    writeln!(
        out,
        "\nSuggested model: {} (highest order whose added terms are significant at p < 0.05 and not aliased){}",
        suggested.name(),
        if choosing { "; used below" } else { "" }
    )?;
    Ok(())
}

fn write_anova(out: &mut String, model: &FittedModel) -> anyhow::Result<()> {
    let label = |source: &str| -> String {
        // Design-Expert labels main effects "A-name".
        match model.factor_index(source) {
            Ok(i) if factor_letter(i).is_ok_and(|l| l == source) => {
                format!("{source}-{}", model.factor_names()[i])
            }
            _ => source.to_owned(),
        }
    };
    writeln!(
        out,
        "\nANOVA for {} model (response {:?}; Type III - Partial sums of squares)",
        model.order().name(),
        model.response_name()
    )?;
    SsLine::header(out, 14)?;
    for row in model.anova() {
        let verdict = match (row.source.as_str(), row.p) {
            ("Model", Some(p)) => {
                if p < 0.05 {
                    "  significant"
                } else {
                    "  not significant"
                }
            }
            ("Lack of Fit", Some(p)) => {
                if p < 0.05 {
                    "  significant"
                } else {
                    "  not significant"
                }
            }
            _ => "",
        };
        let source = label(&row.source);
        SsLine { source: &source, ss: row.ss, df: row.df, ms: row.ms, f: row.f, p: row.p }
            .write(out, 14, verdict)?;
    }
    let s = model.statistics();
    writeln!(out)?;
    writeln!(out, "{:<10} {:>10.4}    {:<16} {:>8.4}", "Std. Dev.", s.std_dev, "R²", s.r2)?;
    writeln!(out, "{:<10} {:>10.4}    {:<16} {:>8.4}", "Mean", s.mean, "Adjusted R²", s.adj_r2)?;
    writeln!(
        out,
        "{:<10} {:>10}    {:<16} {:>8}",
        "C.V. %",
        opt_text(s.cv_percent, 2),
        "Predicted R²",
        opt_text(s.pred_r2, 4)
    )?;
    writeln!(
        out,
        "{:<10} {:>10}    {:<16} {:>8}",
        "PRESS",
        opt_text(s.press, 2),
        "Adeq Precision",
        opt_text(s.adeq_precision, 4)
    )?;
    writeln!(out, "\nCoefficients in Terms of Coded Factors")?;
    writeln!(
        out,
        "{:<14} {:>12} {:>4} {:>10} {:>11} {:>11} {:>8} {:>9}",
        "Factor", "Coefficient", "df", "Std. Err.", "95% CI Low", "95% CI High", "VIF", "p-value"
    )?;
    for c in model.coefficients() {
        writeln!(
            out,
            "{:<14} {:>12.4} {:>4} {:>10.4} {:>11.4} {:>11.4} {:>8} {:>9}",
            label(&c.term),
            c.estimate,
            1,
            c.std_error,
            c.ci_low,
            c.ci_high,
            c.vif.map_or_else(String::new, |v| format!("{v:.4}")),
            if c.term == "Intercept" { String::new() } else { p_text(c.p) }
        )?;
    }
    writeln!(out, "\nFinal Equation in Terms of Coded Factors:\n  {:.4}", model.coded_equation())?;
    if let Some(equation) = model.actual_equation() {
        writeln!(out, "\nFinal Equation in Terms of Actual Factors:\n  {equation:.6}")?;
    }
    Ok(())
}

fn write_optimum(
    out: &mut String,
    model: &FittedModel,
    target: f64,
    result: &Optimization,
) -> anyhow::Result<()> {
    let best = result.best();
    writeln!(
        out,
        "\nOptimisation: target {target} for {:?} (desirability)",
        model.response_name()
    )?;
    for warning in &result.warnings {
        writeln!(out, "  Warning: {warning}")?;
    }
    writeln!(out, "{:<8} {:>10} {:>12}", "Factor", "Coded", "Actual")?;
    for (i, &x) in best.coded.iter().enumerate() {
        let actual =
            model.ranges().map_or_else(String::new, |r| format!("{:.4}", r[i].to_actual(x)));
        writeln!(
            out,
            "{:<8} {:>10.4} {:>12}",
            format!("{}-{}", factor_letter(i)?, model.factor_names()[i]),
            x,
            actual
        )?;
    }
    let predicted = best.predicted.first().copied().unwrap_or_default();
    writeln!(
        out,
        "Predicted {}: {predicted:.4}   desirability {:.4}",
        model.response_name(),
        best.desirability
    )?;
    if let Some(outcome) = result.responses.first() {
        writeln!(out, "Reachable in the search box: {:.4} to {:.4}", outcome.min, outcome.max)?;
        if outcome.reachable {
            writeln!(out, "Target {target} is reachable inside the bounds.")?;
        } else {
            writeln!(
                out,
                "Target {target} is UNREACHABLE inside the bounds; the best reachable value is {:.4}.",
                outcome.closest_reachable
            )?;
        }
    }
    if result.solutions.len() > 1 {
        writeln!(out, "Other local solutions (coded; predicted; desirability):")?;
        for s in result.solutions.iter().skip(1).take(4) {
            let coords: Vec<String> = s.coded.iter().map(|x| format!("{x:.4}")).collect();
            writeln!(
                out,
                "  [{}]  {:.4}  {:.4}",
                coords.join(", "),
                s.predicted.first().copied().unwrap_or_default(),
                s.desirability
            )?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study_model() -> FittedModel {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/table4.csv");
        let text = std::fs::read_to_string(path).expect("data/table4.csv");
        let table = Table::parse_csv(&text).expect("valid csv");
        Dataset::from_table(&table, None, None)
            .expect("valid data")
            .fit(ModelOrder::Quadratic)
            .expect("fit")
    }

    /// The JSON keys are a stable interface (issue 2): check every one of them.
    #[test]
    fn json_report_has_the_documented_shape() {
        let model = study_model();
        let search = search_box(&model, None).expect("box");
        let goal = Goal::target(40.0, 54.1, 60.0);
        let result = optimize(
            &[ResponseGoal { model: &model, goal, importance: 1.0 }],
            &search,
            &OptimizeOptions::default(),
        )
        .expect("optimum");
        let report = json_report(&model, Some(&(54.1, result))).expect("report");
        let terms = ["Intercept", "A", "B", "C", "AB", "AC", "BC", "A^2", "B^2", "C^2"];
        for key in terms {
            assert!(report["coefficients"][key].is_f64(), "coefficients.{key}");
            assert!(report["std_errors"][key].is_f64(), "std_errors.{key}");
        }
        let sources: Vec<&str> = report["anova"]
            .as_array()
            .expect("array")
            .iter()
            .filter_map(|r| r["source"].as_str())
            .collect();
        let mut expected = vec!["Model"];
        expected.extend(&terms[1..]);
        expected.extend(["Residual", "Lack of Fit", "Pure Error", "Cor Total"]);
        assert_eq!(sources, expected);
        for row in report["anova"].as_array().expect("array") {
            for key in ["ss", "df", "ms", "f", "p"] {
                assert!(row.get(key).is_some(), "anova row key {key}");
            }
        }
        assert!(report["anova"][0]["f"].is_f64() && report["anova"][10]["f"].is_null());
        for key in
            ["r2", "adj_r2", "pred_r2", "press", "cv_percent", "adeq_precision", "std_dev", "mean"]
        {
            assert!(report["fit"][key].is_f64(), "fit.{key}");
        }
        let optimum = &report["optimum"];
        for key in ["A", "B", "C"] {
            assert!(optimum["coded"][key].is_f64(), "optimum.coded.{key}");
        }
        assert!((optimum["predicted"].as_f64().expect("predicted") - 51.85).abs() < 0.005);
        assert!(optimum["desirability"].is_f64());
        assert_eq!(optimum["target_reachable"], Value::Bool(false));
        assert!(json_report(&model, None).expect("report").get("optimum").is_none());
    }

    #[test]
    fn units_name_factors_and_the_response() {
        let model = study_model();
        let f = figures(&model, Some("A=Pa, c=m,y=°"), None).expect("units");
        assert_eq!(f.factors[0].unit.as_deref(), Some("Pa"));
        assert_eq!(f.factors[1].unit, None);
        assert_eq!(f.factors[2].unit.as_deref(), Some("m"));
        assert_eq!(f.response_unit.as_deref(), Some("°"));
        assert!(figures(&model, Some("Q=1"), None).is_err());
        assert!(figures(&model, Some("A"), None).is_err());
    }

    #[test]
    fn bounds_and_ranges_name_unknown_factors() {
        let model = study_model();
        let err = search_box(&model, Some("Q=0:1")).expect_err("unknown factor");
        assert!(err.to_string().contains("\"Q\""), "{err}");
        let narrowed = search_box(&model, Some("a=-0.5:0.5,C=1:1")).expect("box");
        assert_eq!(narrowed.lower(), [-0.5, -1.0, 1.0]);
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/table4.csv");
        let table = Table::parse_csv(&std::fs::read_to_string(path).expect("csv")).expect("csv");
        let data = Dataset::from_table(&table, None, None).expect("data");
        let err = factor_ranges(&data, "A=0.1:0.3,B=0.3:0.7").expect_err("C missing");
        assert!(err.to_string().contains("factor C"), "{err}");
    }
}
