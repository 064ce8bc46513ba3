//! `cargo xtask ball-count`: the study's ball-count experiment (its Figure 6).
//!
//! A 5 × 10 mm straw is modelled with 3, 4, 5, 7, 16 and 253 spheres (dem-geometry's rules) and
//! poured through the funnel with the study's straw–straw (e, μs, μr = 0.20, 0.50, 0.20) and
//! straw–steel (0.50, 0.50, 0.01) coefficients (`data/scenarios/ball-count-7.ron` is the base).
//! Each pile is measured like a calibration pile (silhouettes at four azimuths through dem-repose,
//! the geometric measure beside it). The report gives the angle (mean ± sd over the repeats) and the
//! wall time against the ball count, and names the smallest ball count whose angle lies within
//! `--tolerance` of the finest model's, with the standard error of that difference: where the
//! repeats scatter more than the tolerance, the report says the data cannot resolve it.
//! Simulations are kept in the result store, so a rerun only computes what is missing.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use dem_integrator::scenario::ShapeSpec;
use serde::Serialize;

use crate::markdown::Table;
use crate::plots::{self, Labels, Series};
use dem_calibrate::Store;
use dem_calibrate::config::MeasurementConfig;
use dem_calibrate::simulate::{self, BaseScenario};
use dem_calibrate::summary::mean_sd;

/// Command-line arguments of `cargo xtask ball-count`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Spheres per straw, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = vec![3, 4, 5, 7, 16, 253])]
    balls: Vec<usize>,
    /// Straws poured per pile (the study used 3000; the default keeps the run under 20 minutes on
    /// two cores).
    #[arg(long, default_value_t = 300)]
    particles: u64,
    /// Piles per ball count (different seeds; three give each model's scatter two degrees of
    /// freedom and still finish in under 20 minutes on two cores).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// An angle within this many degrees of the finest model's counts as converged.
    #[arg(long, default_value_t = 1.0)]
    tolerance: f64,
    /// Output directory (default `target/ball-count/`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Simulations in parallel (default: the number of cores).
    #[arg(long)]
    workers: Option<usize>,
}

#[derive(Serialize)]
struct Row {
    balls: usize,
    angles_deg: Vec<f64>,
    /// Mean image angle over the piles that finished; `None` when none did.
    mean_deg: Option<f64>,
    sd_deg: Option<f64>,
    geometric_deg: Option<f64>,
    wall_s: Option<f64>,
    spheres: usize,
    /// Piles that failed twice (blow-up, then the half-step retry), with the engine's error.
    failures: Vec<String>,
}

/// Runs the study.
pub fn run(args: Args) -> Result<()> {
    if args.balls.is_empty() || args.repeats == 0 || args.particles == 0 {
        bail!("--balls, --repeats and --particles must not be empty or zero");
    }
    if !(args.tolerance.is_finite() && args.tolerance > 0.0) {
        bail!("--tolerance must be a positive number of degrees, got {}", args.tolerance);
    }
    let out =
        args.out.clone().unwrap_or_else(|| super::calibrate::workspace_target().join("ball-count"));
    let store = Store::open(&out.join("runs"))?;
    let base_path =
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/scenarios/ball-count-7.ron"));
    let base = BaseScenario::from_file(&base_path)?;
    let mut jobs = Vec::new();
    for &balls in &args.balls {
        for repeat in 0..args.repeats {
            let mut s = base.scenario().clone();
            let template =
                s.templates.first_mut().context("the base scenario has no particle template")?;
            let ShapeSpec::Straw { balls: n, .. } = &mut template.shape else {
                bail!("{}: the first template is not a Straw", base_path.display());
            };
            *n = balls;
            s.factory.count = args.particles;
            s.seed = 1 + repeat as u64;
            s.name = format!("ball-count-{balls}");
            s.outputs.vtu_interval = None;
            jobs.push((balls, simulate::job(format!("{balls} balls #{}", repeat + 1), s)?));
        }
    }
    // The finest models first: their piles take most of the time, and one of them started last
    // would run alone while the other workers idle.
    jobs.sort_by_key(|(balls, _)| std::cmp::Reverse(*balls));
    let workers =
        args.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    eprintln!(
        "ball-count: {} models × {} repeats of {} straws, {workers} in parallel, store {}",
        args.balls.len(),
        args.repeats,
        args.particles,
        store.dir("").display()
    );
    let only: Vec<_> = jobs.iter().map(|(_, j)| j.clone()).collect();
    // A model whose piles blow up is reported beside the others instead of losing the study.
    let results = simulate::run_each(&store, &only, workers);
    let measurement = MeasurementConfig { azimuths: 4, image_width_px: 800, band: (0.2, 0.8) };
    let mut rows = Vec::new();
    for &balls in &args.balls {
        let mut angles = Vec::new();
        let mut geometric = Vec::new();
        let mut wall = Vec::new();
        let mut spheres = 0;
        let mut failures = Vec::new();
        for ((b, job), result) in jobs.iter().zip(&results) {
            if *b != balls {
                continue;
            }
            let result = match result {
                Ok(r) => r,
                Err(e) => {
                    failures.push(format!("{}: {}", job.label, dem_calibrate::error::chain(e)));
                    continue;
                }
            };
            // A pile that cannot be measured is reported like a failed one, not the end of the
            // study; a store that cannot be read still is.
            let o = match simulate::measure(job, result, &store.dir(&job.key), &measurement, None) {
                Ok(o) => o,
                Err(dem_calibrate::Error::Unmeasurable(why)) => {
                    failures.push(format!("{}: not measurable: {why}", job.label));
                    continue;
                }
                Err(e) => return Err(anyhow::Error::from(e).context(job.label.clone())),
            };
            angles.push(o.image_angle_deg);
            geometric.extend(o.geometric_angle_deg);
            wall.push(o.wall_s);
            spheres = result.spheres;
        }
        let stat = |v: &[f64]| (!v.is_empty()).then(|| mean_sd(v));
        rows.push(Row {
            balls,
            mean_deg: stat(&angles).map(|m| m.0),
            sd_deg: stat(&angles).map(|m| m.1),
            geometric_deg: stat(&geometric).map(|m| m.0),
            wall_s: stat(&wall).map(|m| m.0),
            spheres,
            angles_deg: angles,
            failures,
        });
    }
    let failed: Vec<&String> = rows.iter().flat_map(|r| &r.failures).collect();
    let finest = rows
        .iter()
        .filter(|r| r.mean_deg.is_some())
        .max_by_key(|r| r.balls)
        .context("no ball-count model finished a pile")?;
    let finest_angle = finest.mean_deg.unwrap_or(f64::NAN);
    let finest_balls = finest.balls;
    let converged = rows
        .iter()
        .filter(|r| r.mean_deg.is_some_and(|m| (m - finest_angle).abs() <= args.tolerance))
        .min_by_key(|r| r.balls);
    // The standard error of the converged model's difference from the finest, from both models'
    // repeat scatter: a difference inside the tolerance means little when it is larger.
    let standard_error = |r: &Row| Some(r.sd_deg? / (r.angles_deg.len() as f64).sqrt());
    let difference_se = converged
        .filter(|r| r.angles_deg.len() > 1 && finest.angles_deg.len() > 1)
        .and_then(|r| Some(standard_error(r)?.hypot(standard_error(finest)?)));
    let converged = converged.map(|r| r.balls);

    let mut md = String::new();
    writeln!(md, "# Ball-count study (cf. the study's Figure 6)\n")?;
    writeln!(
        md,
        "{} straws of 5 × 10 mm per pile, {} repeats, HSCM + CDT rolling, the study's coefficients.\n",
        args.particles, args.repeats
    )?;
    let mut table = Table::new([
        "balls",
        "angle (°)",
        "sd (°)",
        "geometric (°)",
        "wall per pile (s)",
        "time vs previous",
        "spheres",
    ]);
    let mut previous: Option<f64> = None;
    let cell =
        |v: Option<f64>, d: usize| v.map_or_else(|| "failed".to_owned(), |v| format!("{v:.d$}"));
    for r in &rows {
        let ratio = match (previous, r.wall_s) {
            (Some(p), Some(w)) => format!("{:+.1} %", 100.0 * (w / p - 1.0)),
            _ => "–".to_owned(),
        };
        table.row([
            r.balls.to_string(),
            cell(r.mean_deg, 2),
            cell(r.sd_deg, 2),
            cell(r.geometric_deg, 2),
            cell(r.wall_s, 1),
            ratio,
            r.spheres.to_string(),
        ]);
        previous = r.wall_s.or(previous);
    }
    md.push_str(&table.render());
    match converged {
        Some(n) => {
            writeln!(
                md,
                "\nThe smallest ball count within {:.2}° of the finest model ({finest_balls} balls, {finest_angle:.2}°) is **{n}**.",
                args.tolerance
            )?;
            match difference_se {
                Some(se) if 2.0 * se > args.tolerance => writeln!(
                    md,
                    "But the piles scatter: the difference's standard error is ±{se:.2}°, so these repeats cannot resolve {:.2}° (about {:.0} repeats per model, or larger piles, would).",
                    args.tolerance,
                    (args.repeats as f64 * (2.0 * se / args.tolerance).powi(2)).ceil()
                )?,
                Some(se) => writeln!(md, "The difference's standard error is ±{se:.2}°.")?,
                None => {
                    writeln!(md, "With one pile per model the difference has no standard error.")?
                }
            }
        }
        None => {
            writeln!(md, "\nNo ball count is within {:.2}° of the finest model.", args.tolerance)?
        }
    }
    if !failed.is_empty() {
        writeln!(
            md,
            "\n**{} pile(s) failed twice and are left out** (the finest model is the finest that finished):\n",
            failed.len()
        )?;
        for f in &failed {
            writeln!(md, "- {f}")?;
        }
    }
    writeln!(
        md,
        "\nWall times are per pile with {workers} piles running at once; compare them with each other, not with a lone run."
    )?;
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("report.md"), &md)?;
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "particles": args.particles,
            "repeats": args.repeats,
            "tolerance_deg": args.tolerance,
            "rows": rows,
            "converged_balls": converged,
            "converged_difference_se_deg": difference_se,
        }))?,
    )?;
    let angle_series = Series {
        name: "image angle ± sd".into(),
        points: rows.iter().filter_map(|r| Some(((r.balls as f64).ln(), r.mean_deg?))).collect(),
        error: Some(
            rows.iter()
                .filter_map(|r| Some((r.mean_deg? - r.sd_deg?, r.mean_deg? + r.sd_deg?)))
                .collect(),
        ),
    };
    plots::lines(
        &out.join("angle-vs-balls"),
        &Labels {
            title: "Angle of repose against spheres per straw",
            x: "ln(spheres per straw)",
            y: "angle (°)",
        },
        &[angle_series],
    )?;
    let time_series = Series {
        name: "wall time per pile".into(),
        points: rows.iter().filter_map(|r| Some(((r.balls as f64).ln(), r.wall_s?))).collect(),
        error: None,
    };
    plots::lines(
        &out.join("time-vs-balls"),
        &Labels {
            title: "Run time against spheres per straw",
            x: "ln(spheres per straw)",
            y: "wall time (s)",
        },
        &[time_series],
    )?;
    print!("{md}");
    println!("\nwrote {}", out.join("report.md").display());
    if !failed.is_empty() {
        bail!("{} of {} piles failed twice; the report lists them", failed.len(), jobs.len());
    }
    Ok(())
}
