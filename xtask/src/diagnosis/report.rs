//! What a diagnosis leaves behind: `report.md`, `summary.json` and plots (residuals per
//! condition, profile overlays before and after, the effect ranking).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::markdown::Table;
use crate::plots::{self, Labels, Series};
use dem_calibrate::observations::{Observable, Observations};
use dem_diagnose::analysis::{Diagnosis, EffectResult};
use dem_diagnose::pipeline::{PileValues, Plan, Setup};

fn opt(v: Option<f64>, digits: usize) -> String {
    v.filter(|x| x.is_finite()).map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// The header of the effect tables.
const EFFECT_COLUMNS: [&str; 6] = [
    "effect",
    "fitted parameters",
    "score",
    "gap, fitted",
    "gap, held out",
    "remainder within noise",
];

fn effect_row(table: &mut Table, e: &EffectResult) {
    let params: Vec<String> = e
        .parameters
        .iter()
        .map(|(k, v)| {
            let se = e.standard_errors.get(k).map_or(String::new(), |s| format!(" ± {s:.2e}"));
            let free = if e.determined_parameters.contains(k) { "" } else { " (not determined)" };
            format!("{k} = {v:.4}{se}{free}")
        })
        .collect();
    table.row([
        format!("{}{}", e.name, if e.determined { "" } else { " (undetermined)" }),
        params.join(", "),
        opt(e.score, 1),
        format!("{} → {}", opt(e.gap_before, 2), opt(e.gap_after, 2)),
        format!("{} → {}", opt(e.held_out_gap_before, 2), opt(e.held_out_gap_after, 2)),
        (if e.remaining_within_noise { "yes" } else { "no" }).to_owned(),
    ]);
}

/// Writes `report.md`, `summary.json` and plots into `out`; returns the files written.
pub fn write(
    out: &Path,
    setup: &Setup,
    plan: &Plan,
    values: &[PileValues],
    diagnosis: &Diagnosis,
    obs: &Observations,
    wall_s: f64,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut files = Vec::new();
    let summary = out.join("summary.json");
    std::fs::write(&summary, serde_json::to_string_pretty(diagnosis)?)
        .with_context(|| format!("writing {}", summary.display()))?;
    files.push(summary);
    files.push(write_designs(out, plan, values)?);
    files.extend(plot_residuals(out, plan, diagnosis)?);
    files.extend(plot_ranking(out, diagnosis)?);
    files.extend(plot_profiles(out, setup, plan, values, diagnosis, obs)?);

    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Diagnosis `{}`: observations `{}`\n",
        diagnosis.name, diagnosis.observations
    );
    if !setup.config.description.is_empty() {
        let _ = writeln!(md, "{}\n", setup.config.description);
    }
    if let Some(p) = &obs.path {
        let _ =
            writeln!(md, "Observations: `{}` ({}). {}\n", p.display(), obs.description, obs.source);
    }
    let mut conditions = Table::new(["condition", "tested", "changes against the base scenario"]);
    for c in &plan.conditions {
        let changes: Vec<String> = c.changes.iter().map(|x| x.describe()).collect();
        conditions.row([
            c.name.as_str(),
            if c.observed { "observed" } else { "candidate for the next test" },
            &if changes.is_empty() { "none".to_owned() } else { changes.join("; ") },
        ]);
    }
    md.push_str(&conditions.render());
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "{} simulations ({} conditions × {} models, shared through the result store), {:.0} s of wall time.\n",
        diagnosis.simulations,
        plan.conditions.len(),
        plan.models.len(),
        wall_s
    );
    let _ = writeln!(md, "## Findings\n");
    for f in &diagnosis.findings {
        let _ = writeln!(md, "- {f}");
    }
    let b = &diagnosis.budget;
    let _ = writeln!(md, "\n## Gap budget at the calibrated optimum\n");
    let _ = writeln!(
        md,
        "Calibrated optimum: {}. Refitted inside the calibration box: {}; over the design range: {}.\n",
        setup
            .config
            .calibrated
            .iter()
            .map(|c| format!("{} = {}", c.name, c.value))
            .collect::<Vec<_>>()
            .join(", "),
        fmt_map(&b.refit_in_box),
        fmt_errors(&b.refit, &b.refit_standard_errors)
    );
    let mut budget = Table::new([
        "condition",
        "observable",
        "observed ± measurement",
        "simulated ± stochastic",
        "gap",
        "surrogate error ± sd",
        "after refit in box",
        "bounds cost",
        "model form ± combined",
        "significant",
    ]);
    for r in &b.rows {
        budget.row([
            r.condition.clone(),
            format!("{} ({})", r.observable.name(), r.unit),
            format!("{:.3} ± {:.3}", r.observed, r.measurement),
            format!("{} ± {}", opt(r.simulated, 3), opt(r.stochastic, 3)),
            opt(r.gap, 3),
            format!("{} ± {}", opt(r.surrogate_error, 3), opt(r.surrogate, 3)),
            opt(r.after_refit_in_box, 3),
            opt(r.calibration_bounds, 3),
            format!("{} ± {}", opt(r.model_form, 3), opt(r.combined, 3)),
            (if r.significant { "**yes**" } else { "no" }).to_owned(),
        ]);
    }
    md.push_str(&budget.render());
    if let Some((m, s, n)) = b.image_method_deg {
        let _ = writeln!(
            md,
            "\nImage method against the geometric measure over {n} simulated piles: {m:+.2}° ± {s:.2}° (silhouette − geometric). Photos and silhouettes are read by the same code, so this bias is not added to the observations' uncertainty."
        );
    }
    let stoch: Vec<String> =
        b.stochastic.iter().map(|(k, (v, df))| format!("{k} {v:.3} ({df} df)")).collect();
    let _ = writeln!(
        md,
        "\nSimulation repeat scatter (sd of one pile, pooled over conditions): {}.",
        stoch.join(", ")
    );
    if !b.seed_correlation.is_empty() {
        let seeds: Vec<String> = b
            .seed_correlation
            .iter()
            .map(|(k, (r, n))| format!("{k} {r:+.2} ({n} pairs)"))
            .collect();
        let _ = writeln!(
            md,
            "\nHow far a seed's deviation carries between design points (mean correlation; 0 for independent piles, 1 for a shared seed offset): {}.",
            seeds.join(", ")
        );
    }
    let (chi2, dof, p) = b.model_form_test;
    let bootstrap = b.model_form_bootstrap.map_or(String::new(), |(q, n)| {
        format!(" by the χ² distribution; p = {q:.3} by the simulation bootstrap ({n} replicates, which the ranking uses)")
    });
    let _ = writeln!(
        md,
        "\nModel-form test of the null model: χ² = {chi2:.2} on {dof} df, p = {p:.3}{bootstrap}.\n"
    );

    let _ = writeln!(md, "## Where the gap lies\n");
    if diagnosis.where_.is_empty() {
        let _ = writeln!(md, "Nothing to locate.\n");
    } else {
        let mut where_ = Table::new([
            "condition",
            "observable",
            "part of the pile",
            "model-form residual",
            "uncertainty",
            "significant",
        ]);
        for w in &diagnosis.where_ {
            where_.row([
                w.condition.clone(),
                w.observable.clone(),
                w.region.clone(),
                format!("{:+.3}", w.residual),
                format!("{:.3}", w.uncertainty),
                (if w.significant { "**yes**" } else { "no" }).to_owned(),
            ]);
        }
        md.push_str(&where_.render());
        let _ = writeln!(md);
    }
    md.push_str(&design_gap_markdown(diagnosis));
    let _ = writeln!(md, "## Effects, best held-out score first\n");
    let _ = writeln!(
        md,
        "Score S = held-out deviance Σ[z² + ln(1 + v/σ²)] + k ln n (lower is better; a difference under 2 separates nothing). Gaps are RMS residuals in observation uncertainties, before (null model) → after (with the effect), on the fitted and on held-out conditions.\n"
    );
    let mut effects = Table::new(EFFECT_COLUMNS);
    for e in &diagnosis.effects {
        effect_row(&mut effects, e);
    }
    md.push_str(&effects.render());
    if let Some(t) = &diagnosis.top_two {
        let _ = writeln!(
            md,
            "\nTop two together (additive: their changes are assumed not to interact):\n"
        );
        let mut top_two = Table::new(EFFECT_COLUMNS);
        effect_row(&mut top_two, t);
        md.push_str(&top_two.render());
    }
    let _ = writeln!(
        md,
        "\nTop effect: **{}**. Not separated by the data: {}.\n",
        diagnosis.top_effect.as_deref().unwrap_or("none"),
        if diagnosis.not_separated.is_empty() {
            "–".to_owned()
        } else {
            diagnosis.not_separated.join(", ")
        }
    );
    let shown: Vec<&EffectResult> = diagnosis
        .effects
        .iter()
        .filter(|e| Some(&e.name) == diagnosis.top_effect.as_ref())
        .chain(diagnosis.top_two.iter())
        .collect();
    for e in shown {
        let _ = writeln!(md, "### How far the gap shrinks with {}\n", e.name);
        let mut shrink = Table::new([
            "observable",
            "fitted: before → after",
            "held out: before → after",
            "combined uncertainty",
        ]);
        for g in &e.by_observable {
            shrink.row([
                format!("{} ({})", g.observable.name(), g.unit),
                format!("{:.3} → {:.3}", g.before, g.after),
                format!("{} → {}", opt(g.held_out_before, 3), opt(g.held_out_after, 3)),
                format!("{:.3}", g.uncertainty),
            ]);
        }
        md.push_str(&shrink.render());
        let _ = writeln!(md);
    }
    let n = &diagnosis.next_measurement;
    let _ = writeln!(md, "## What to measure next\n");
    match (&n.condition, n.observable) {
        (Some(c), Some(o)) => {
            let _ = writeln!(
                md,
                "Measure **{}** at **{c}** ({}). Between {}: {}.\n",
                o.name(),
                if n.changes.is_empty() {
                    "the base condition".into()
                } else {
                    n.changes.join(", ")
                },
                n.between.join(", "),
                n.reason
            );
            let mut predictions =
                Table::new(["model".to_owned(), format!("predicted ({})", o.display_unit().0)]);
            for (m, (v, s)) in &n.predictions {
                predictions.row([m.clone(), format!("{v:.3} ± {s:.3}")]);
            }
            md.push_str(&predictions.render());
        }
        _ => {
            let _ = writeln!(md, "{}", n.reason);
        }
    }
    if !diagnosis.notes.is_empty() {
        let _ = writeln!(md, "\n## Notes\n");
        for note in &diagnosis.notes {
            let _ = writeln!(md, "- {note}");
        }
    }
    let _ = writeln!(md, "\n## Files\n");
    for f in &files {
        if let Ok(rel) = f.strip_prefix(out) {
            let _ = writeln!(md, "- `{}`", rel.display());
        }
    }
    let report = out.join("report.md");
    std::fs::write(&report, md).with_context(|| format!("writing {}", report.display()))?;
    files.push(report);
    Ok(files)
}

/// Every designed simulation's observables (`designs.csv`: condition, model, coded point, seed
/// offset from `design.seed`, values in report units), so that the surrogates can be checked by
/// hand.
fn write_designs(out: &Path, plan: &Plan, values: &[PileValues]) -> Result<PathBuf> {
    let mut text = String::from("condition,model,point,seed");
    for o in Observable::ALL {
        let _ = write!(text, ",{} ({})", o.name(), o.display_unit().0);
    }
    text.push_str(",blocked,settled\n");
    for c in &plan.conditions {
        for ((m, runs), seeds) in plan.models.iter().zip(&c.runs).zip(&c.run_seeds) {
            for (x, j) in runs {
                let v = &values[*j];
                let point: Vec<String> = x.iter().map(|p| format!("{p:+.3}")).collect();
                // A design seed's index, else the replicate's (replicate r ran with seed + r).
                let seed = seeds
                    .as_ref()
                    .and_then(|a| {
                        a.design_seed(*j).or_else(|| a.replicates.iter().position(|r| r == j))
                    })
                    .map_or(String::new(), |r| r.to_string());
                let _ = write!(text, "{},{},{},{seed}", c.name, m.name, point.join(" "));
                for o in Observable::ALL {
                    let shown = v.value(o, c.profile_radii.as_deref()).map(|y| o.show(y));
                    let _ = write!(text, ",{}", shown.map_or(String::new(), |y| format!("{y:.4}")));
                }
                let _ = writeln!(text, ",{},{}", v.blocked, v.settled);
            }
        }
    }
    let path = out.join("designs.csv");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// The angle's gap over the design box per model (nothing when the conditions are no design).
fn design_gap_markdown(d: &Diagnosis) -> String {
    let Some(first) = d.design_gap.first() else { return String::new() };
    let mut md = String::new();
    let letters: Vec<String> = first
        .factors
        .iter()
        .enumerate()
        .map(|(i, f)| format!("{} = {f}", (b'A' + i as u8) as char))
        .collect();
    let _ = writeln!(
        md,
        "### Across the design box\n\nThe conditions set the calibrated parameters ({}; coded ±1 = the calibration's bounds). Each model is fitted to every condition; its angle differences, simulated − observed, are fitted over the coded design: the intercept is the offset at the box's centre, the main effects its slopes, the squares its curvature (° ± standard error; p in brackets).\n",
        letters.join(", ")
    );
    let terms: Vec<String> = first
        .fit
        .as_ref()
        .map(|f| f.coefficients.iter().map(|k| k.term.clone()).collect())
        .unwrap_or_default();
    let mut header = vec!["model".to_owned(), "mean".to_owned(), "RMS".to_owned()];
    header.extend(terms.iter().cloned());
    header.push("residual sd".to_owned());
    let mut table = Table::new(header);
    for g in &d.design_gap {
        let mut row =
            vec![g.model.clone(), format!("{:+.2}", g.mean_deg), format!("{:.2}", g.rms_deg)];
        for t in &terms {
            let k = g.fit.as_ref().and_then(|f| f.coefficients.iter().find(|k| &k.term == t));
            row.push(k.map_or("–".into(), |k| {
                format!("{:+.2} ± {:.2} ({})", k.estimate, k.std_error, opt(k.p, 3))
            }));
        }
        row.push(g.fit.as_ref().map_or("–".into(), |f| format!("{:.2}", f.residual_sd_deg)));
        table.row(row);
    }
    md.push_str(&table.render());
    let _ = writeln!(md);
    md
}

/// `name = value ± standard error` for each entry (no error where none was computed).
fn fmt_errors(
    values: &std::collections::BTreeMap<String, f64>,
    errors: &std::collections::BTreeMap<String, f64>,
) -> String {
    if values.is_empty() {
        return "nothing refitted".into();
    }
    values
        .iter()
        .map(|(k, v)| match errors.get(k) {
            Some(se) => format!("{k} = {v:.4} ± {se:.2e}"),
            None => format!("{k} = {v:.4}"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn fmt_map(m: &std::collections::BTreeMap<String, f64>) -> String {
    if m.is_empty() {
        return "nothing refitted".into();
    }
    m.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect::<Vec<_>>().join(", ")
}

fn plot_residuals(out: &Path, plan: &Plan, d: &Diagnosis) -> Result<Vec<PathBuf>> {
    let mut series = Vec::new();
    let mut keys: Vec<(usize, Observable)> = Vec::new();
    for (_, r) in &d.residuals {
        for x in r {
            if !keys.contains(&(x.condition, x.observable)) {
                keys.push((x.condition, x.observable));
            }
        }
    }
    if keys.is_empty() {
        return Ok(Vec::new());
    }
    for (name, r) in &d.residuals {
        let mut points = Vec::new();
        let mut error = Vec::new();
        for x in r {
            let Some(k) = keys.iter().position(|k| *k == (x.condition, x.observable)) else {
                continue;
            };
            points.push((k as f64 + 1.0, x.z()));
            error.push((x.z() - 1.0, x.z() + 1.0));
        }
        series.push(Series {
            name: format!("{name} (fitted to all conditions)"),
            points,
            error: Some(error),
        });
    }
    let legend: Vec<String> = keys
        .iter()
        .enumerate()
        .map(|(i, (c, o))| format!("{} {}:{}", i + 1, plan.conditions[*c].name, o.name()))
        .collect();
    let title = format!("Residuals in combined uncertainties ({})", legend.join(", "));
    let title = if title.len() > 110 {
        "Residuals in combined uncertainties (see report.md)".to_owned()
    } else {
        title
    };
    plots::lines(
        &out.join("residuals"),
        &Labels {
            title: &title,
            x: "condition : observable (index)",
            y: "(observed − predicted) / σ",
        },
        &series,
    )
}

fn plot_ranking(out: &Path, d: &Diagnosis) -> Result<Vec<PathBuf>> {
    let scored: Vec<(f64, f64)> = d
        .effects
        .iter()
        .filter_map(|e| e.score)
        .enumerate()
        .map(|(i, s)| (i as f64 + 1.0, s))
        .collect();
    if scored.is_empty() {
        return Ok(Vec::new());
    }
    let names: Vec<String> = d
        .effects
        .iter()
        .filter(|e| e.score.is_some())
        .enumerate()
        .map(|(i, e)| format!("{} {}", i + 1, e.name))
        .collect();
    let title = format!("Held-out score by rank: {}", names.join(", "));
    plots::lines(
        &out.join("ranking"),
        &Labels { title: &title, x: "rank", y: "held-out χ² + k ln n" },
        &[Series { name: "effects".into(), points: scored, error: None }],
    )
}

/// Observed profiles against the simulation at the calibrated optimum (before) and the
/// design simulation nearest to the best model's fitted parameters (after).
fn plot_profiles(
    out: &Path,
    setup: &Setup,
    plan: &Plan,
    values: &[PileValues],
    d: &Diagnosis,
    obs: &Observations,
) -> Result<Vec<PathBuf>> {
    let _ = setup;
    let mut files = Vec::new();
    for c in &obs.conditions {
        let (Some(radii), Some(mean)) = (&c.profile_radii, &c.profile_mean) else { continue };
        let Some(ci) = plan.conditions.iter().position(|p| p.name == c.name) else { continue };
        let pc = &plan.conditions[ci];
        let mm = |v: &[f64]| -> Vec<(f64, f64)> {
            radii.iter().zip(v).map(|(r, h)| (r * 1e3, h * 1e3)).collect()
        };
        let mut series = vec![Series { name: "observed".into(), points: mm(mean), error: None }];
        if let Some(&j) = pc.replicates.first() {
            series.push(Series {
                name: "simulated at the calibrated optimum".into(),
                points: mm(&values[j].profile_at(radii)),
                error: None,
            });
        }
        if let Some(b) = d.best_model
            && let Some(x) = d.fitted.get(b)
        {
            let nearest = pc.runs[b]
                .iter()
                .min_by(|(a, _), (c, _)| {
                    let da: f64 = a.iter().zip(x).map(|(p, q)| (p - q).powi(2)).sum();
                    let dc: f64 = c.iter().zip(x).map(|(p, q)| (p - q).powi(2)).sum();
                    da.total_cmp(&dc)
                })
                .map(|(_, j)| *j);
            if let Some(j) = nearest {
                series.push(Series {
                    name: format!("simulated with {} (nearest design point)", plan.models[b].name),
                    points: mm(&values[j].profile_at(radii)),
                    error: None,
                });
            }
        }
        let safe: String =
            c.name.chars().map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '-' }).collect();
        let title = format!("Profile h(r) at {}", c.name);
        files.extend(plots::lines(
            &out.join(format!("profile-{safe}")),
            &Labels { title: &title, x: "r (mm)", y: "h (mm)" },
            &series,
        )?);
    }
    Ok(files)
}
