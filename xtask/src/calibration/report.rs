//! What a calibration leaves behind: `report.md` for people, `summary.json` for tools, and plots.
//!
//! `summary.json` is the library's [`Calibration`] serialised as it is; the report and the plots
//! also need the fitted model behind it ([`Calibration::analysis`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dem_calibrate::analysis::Analysis;
use dem_calibrate::comparison::StudyComparison;
use dem_calibrate::{Calibration, CalibrationConfig};

use crate::markdown::Table;
use crate::plots::{self, Labels, Series};

/// Everything the report is made of.
struct ReportInput<'a> {
    /// The configuration.
    config: &'a CalibrationConfig,
    /// The calibration.
    calibration: &'a Calibration,
    /// Its fitted model.
    analysis: &'a Analysis,
}

/// Writes `summary.json`, the plots and `report.md` into `dir`; returns the files written. The
/// calibration must carry its fitted model (one computed in this process does).
pub fn write(
    dir: &Path,
    config: &CalibrationConfig,
    calibration: &Calibration,
) -> Result<Vec<PathBuf>> {
    let analysis = calibration
        .analysis
        .as_ref()
        .context("the calibration carries no fitted model to draw (was it read from JSON?)")?;
    let input = ReportInput { config, calibration, analysis };
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut files = Vec::new();
    let json = dir.join("summary.json");
    std::fs::write(&json, serde_json::to_string_pretty(calibration)?)
        .with_context(|| format!("writing {}", json.display()))?;
    files.push(json);
    files.extend(write_plots(dir, &input)?);
    let md = dir.join("report.md");
    std::fs::write(&md, markdown(&input, &files)?)
        .with_context(|| format!("writing {}", md.display()))?;
    files.push(md);
    Ok(files)
}

fn write_plots(dir: &Path, input: &ReportInput<'_>) -> Result<Vec<PathBuf>> {
    let model = &input.analysis.model;
    let config = input.config;
    let mut files = Vec::new();
    // One-factor effects over the axial range, the others at the centre (the study's Figure 8).
    let k = config.factors.len();
    let alpha = input
        .calibration
        .design
        .iter()
        .flat_map(|r| r.coded.iter())
        .fold(1.0_f64, |m, x| m.max(x.abs()));
    let held = vec![0.0; k];
    let mut series = Vec::new();
    for (i, f) in config.factors.iter().enumerate() {
        let curve = model.effect_curve(i, &held, -alpha, alpha, 41)?;
        series.push(Series {
            name: format!("{} ({})", f.name, f.description),
            points: curve.iter().map(|p| (p.x, p.predicted)).collect(),
            error: None,
        });
    }
    files.extend(plots::lines(
        &dir.join("effects"),
        &Labels {
            title: "One-factor effects (others at the centre)",
            x: "coded level",
            y: "angle of repose (°)",
        },
        &series,
    )?);

    // Contour maps and 3-D surfaces for every pair of factors, the rest at the optimum
    // (Figures 9–10), and the residual diagnostics, drawn as `cargo xtask rsm --plots` does.
    let figures = crate::rsm_figures::Figures {
        model,
        factors: config
            .factors
            .iter()
            .map(|f| crate::rsm_figures::FactorAxis {
                name: f.name.clone(),
                description: Some(f.description.clone()),
                unit: Some(f.parameter.unit().to_owned()),
            })
            .collect(),
        response: "angle of repose".into(),
        response_unit: Some("°".into()),
        optimum: Some(input.analysis.optimum_coded.clone()),
    };
    files.extend(crate::rsm_figures::write(dir, &figures)?);
    Ok(files)
}

fn p_text(p: Option<f64>) -> String {
    match p {
        Some(p) if p < 1e-4 => "< 0.0001".into(),
        Some(p) => format!("{p:.4}"),
        None => String::new(),
    }
}

fn opt(value: Option<f64>, decimals: usize) -> String {
    value.map_or_else(|| "n/a".into(), |v| format!("{v:.decimals$}"))
}

fn markdown(input: &ReportInput<'_>, files: &[PathBuf]) -> Result<String> {
    let config = input.config;
    let a = input.analysis;
    let mut out = String::new();
    writeln!(
        out,
        "# Calibration report: {} ({} profile)\n",
        config.name, input.calibration.profile
    )?;
    for note in &input.calibration.notes {
        writeln!(out, "> {note}\n")?;
    }
    if let Some(law) = &input.calibration.law {
        writeln!(out, "Contact law: {law}.\n")?;
    }
    writeln!(out, "## Factors\n")?;
    let mut factors = Table::new(["factor", "parameter", "−1", "+1"]);
    for f in &config.factors {
        factors.row([f.name.clone(), f.description.clone(), f.low.to_string(), f.high.to_string()]);
    }
    out.push_str(&factors.render());
    writeln!(out, "\n## Design and responses (cf. the study's Table 4)\n")?;
    let names = config.factor_names();
    let mut headers = vec!["std".to_owned(), "run".to_owned()];
    headers.extend(names.iter().map(|n| format!("{n} (coded)")));
    headers.extend(names.iter().cloned());
    headers
        .extend(["angle (°)", "sd (°)", "geometric (°)", "repeats", "wall (s)"].map(str::to_owned));
    let mut design = Table::new(headers);
    for r in &input.calibration.design {
        let mut cells = vec![r.std_order.to_string(), r.run_order.to_string()];
        cells.extend(r.coded.iter().map(|x| format!("{x:.3}")));
        cells.extend(r.actual.iter().map(|x| format!("{x:.4}")));
        cells.extend([
            format!("{:.2}", r.mean_deg),
            format!("{:.2}", r.sd_deg),
            opt(r.geometric_deg, 2),
            r.angles_deg.len().to_string(),
            format!("{:.1}", r.wall_s),
        ]);
        design.row(cells);
    }
    out.push_str(&design.render());
    if let Some(c) = &input.calibration.study_comparison {
        out.push_str(&comparison_markdown(c)?);
    }
    writeln!(
        out,
        "\n## ANOVA for the {} model (Type III sums of squares; cf. Table 5)\n",
        a.model.order().name()
    )?;
    let mut anova = Table::new(["source", "sum of squares", "df", "mean square", "F", "p"]);
    for r in a.anova() {
        anova.row([
            r.source.clone(),
            format!("{:.3}", r.ss),
            r.df.to_string(),
            format!("{:.3}", r.ms),
            opt(r.f, 3),
            p_text(r.p),
        ]);
    }
    out.push_str(&anova.render());
    let s = a.fit();
    let mut statistics = Table::new(["statistic", "value"]);
    for (name, value) in [
        ("std. dev.", format!("{:.4}", s.std_dev)),
        ("mean", format!("{:.4}", s.mean)),
        ("C.V. %", opt(s.cv_percent, 2)),
        ("R²", format!("{:.4}", s.r2)),
        ("adjusted R²", format!("{:.4}", s.adj_r2)),
        ("predicted R²", opt(s.pred_r2, 4)),
        ("PRESS", opt(s.press, 2)),
        ("adequate precision", opt(s.adeq_precision, 3)),
    ] {
        statistics.row([name.to_owned(), value]);
    }
    writeln!(out)?;
    out.push_str(&statistics.render());
    writeln!(
        out,
        "\nFit summary: the sequential sums of squares suggest the **{}** model.\n",
        a.summary.suggested.name()
    )?;
    writeln!(out, "## Equations\n\nCoded: `{:.4}`\n", a.model.coded_equation())?;
    if let Some(eq) = a.model.actual_equation() {
        writeln!(out, "Actual units: `{eq:.6}`\n")?;
    }
    let o = &a.optimum;
    let t = &config.target;
    writeln!(
        out,
        "## Optimum for the physical angle {:.1}° ± {:.1}° (cf. Table 6)\n",
        t.angle_deg, t.sd_deg
    )?;
    let mut optimum = Table::new(["factor", "coded", "actual"]);
    for (i, n) in names.iter().enumerate() {
        optimum.row([
            n.clone(),
            format!("{:.4}", a.optimum_coded[i]),
            format!("{:.4}", a.optimum_actual[i]),
        ]);
    }
    out.push_str(&optimum.render());
    writeln!(
        out,
        "\nPredicted angle there: **{:.2}°** (desirability {:.3}).",
        o.predicted_deg, o.desirability
    )?;
    if o.target_reachable {
        writeln!(out, "The target is reachable inside the optimisation box.")?;
    } else {
        writeln!(
            out,
            "**The target {:.2}° is not reachable inside the optimisation box**: the model ranges over \
             {:.2}°…{:.2}° there, and the best reachable value is {:.2}°, {:.2}° short of the target.",
            t.angle_deg,
            o.reachable_range_deg.0,
            o.reachable_range_deg.1,
            o.best_reachable_deg,
            (t.angle_deg - o.best_reachable_deg).abs()
        )?;
    }
    for w in &o.warnings {
        writeln!(out, "\nWarning: {w}")?;
    }
    writeln!(out, "\n## Verification at the optimum\n")?;
    match &input.calibration.verification {
        Some(v) => {
            let angles: Vec<String> = v.angles_deg.iter().map(|x| format!("{x:.2}")).collect();
            writeln!(
                out,
                "Re-simulated angles: {} → **{:.2}° ± {:.2}°** against the physical {:.2}°: relative error \
                 **{:.2} %**. The gap to the physical angle is {:+.2}°; the repeat scatter is {:.2}°.",
                angles.join(", "),
                v.mean_deg,
                v.sd_deg,
                v.target_deg,
                v.relative_error_percent,
                v.mean_deg - v.target_deg,
                v.sd_deg
            )?;
            for o in &v.overlays {
                writeln!(out, "\n![verification pile]({})", o.display())?;
            }
        }
        None => writeln!(out, "Not run (responses were given, no simulation).")?,
    }
    let total: f64 = input.calibration.design.iter().map(|r| r.wall_s).sum();
    writeln!(out, "\n## Run time\n\nDesign simulations: {total:.0} s wall in all.")?;
    writeln!(out, "\n## Plots\n")?;
    for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "png")) {
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        writeln!(out, "![{name}]({name})\n")?;
    }
    Ok(out)
}

/// The responses beside the published runs, run by run, with the offset and RMS.
fn comparison_markdown(c: &StudyComparison) -> Result<String> {
    let mut out = String::new();
    writeln!(
        out,
        "\n## Against {} ({})\n\nEach published run beside this design's response at the same \
         point (difference = ours − published; se = published sd/√n, n as the file assumes).\n",
        c.name, c.source
    )?;
    let mut table = Table::new([
        "run",
        "std",
        "coded",
        "ours (°)",
        "published (°)",
        "sd (°)",
        "n",
        "difference (°)",
    ]);
    for r in &c.runs {
        let coded: Vec<String> = r.coded.iter().map(|x| format!("{x:.2}")).collect();
        table.row([
            r.run.clone(),
            r.std_order.to_string(),
            coded.join(", "),
            format!("{:.2}", r.simulated_deg),
            format!("{:.2}", r.published_deg),
            opt(r.published_sd_deg, 2),
            r.published_n.to_string(),
            format!("{:+.2}", r.difference_deg),
        ]);
    }
    out.push_str(&table.render());
    writeln!(
        out,
        "\nMean difference **{:+.2}°**, RMS **{:.2}°**; {} of {} runs within two published standard \
         errors.",
        c.mean_difference_deg,
        c.rms_difference_deg,
        c.within_two_standard_errors,
        c.runs.len()
    )?;
    if !c.unmatched_design_rows.is_empty() {
        let rows: Vec<String> = c.unmatched_design_rows.iter().map(usize::to_string).collect();
        writeln!(out, "\nDesign rows with no published run: {}.", rows.join(", "))?;
    }
    if let Some(g) = &c.gap_model {
        writeln!(
            out,
            "\nWhere the gap lies: the differences fitted with the {} model over the coded points \
             (the intercept is the offset at the centre, the main effects its slopes across the \
             box, the squares its curvature; residual sd {:.2}°).\n",
            g.order, g.residual_sd_deg
        )?;
        let mut gap = Table::new(["term", "estimate (°)", "std. error (°)", "p"]);
        for k in &g.coefficients {
            gap.row([
                k.term.clone(),
                format!("{:+.2}", k.estimate),
                format!("{:.2}", k.std_error),
                p_text(k.p),
            ]);
        }
        out.push_str(&gap.render());
    }
    Ok(out)
}
