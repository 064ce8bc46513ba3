//! `cargo xtask diagnose --selftest`: the diagnosis checked on data whose effect is withheld.
//!
//! For each effect of the library (and for null cases without one), synthetic "physical"
//! observations are made by the engine: the base scenario with the calibrated parameters drawn
//! near their optimum and the effect switched on at a strength drawn from the configured
//! fraction of its range, at every self-test condition, `repeats` piles each with seeds no design
//! simulation uses, measured like the design piles and written as an observations file with
//! measurement noise (exactly what `cargo xtask observe --noise` writes). The diagnosis sees only
//! that file. Every case shares the same designed simulations (same conditions, same designs)
//! through the result store, which is what makes the budget affordable.
//!
//! Reported: a confusion table (true effect against named effect), per case the held-out gap
//! before (null model) and after adding the named effect (the null's own when none is named),
//! the accuracy (share of effect cases whose true effect is named first), the null cases'
//! outcome, and the median held-out shrink `1 − after/before` over the effect cases.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Context, Result, bail};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;
use statrs::statistics::{Data, OrderStatistics};

use crate::analysis::{Diagnosis, diagnose};
use crate::config::{CandidateSpec, SelftestSpec};
use crate::pipeline::{
    ConditionInput, JobList, PileValues, Plan, Setup, run_and_measure, set_parameter,
};
use crate::recovery::{self, ParameterRecovery, RecoverySummary};
use crate::run::{Options, load_config};
use crate::surfaces::Surfaces;
use crate::synthetic::{Noise, NoiseDraws, measured, only};
use dem_calibrate::observations::{self, ConditionSpec, Observations, ObservationsFile};
use dem_calibrate::{JobRunner, Store};

/// One self-test case.
#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    /// The effect switched on (`None`: a null case).
    pub true_effect: Option<String>,
    /// Its strength as a fraction of its range (off 0, max 1).
    pub strength: Option<f64>,
    /// Its parameter's value (actual units).
    pub value: Option<f64>,
    /// The true calibrated parameters (actual).
    pub calibrated: Vec<f64>,
    /// What the diagnosis named first (`None`: no significant gap / no effect).
    pub named_effect: Option<String>,
    /// Whether the null model left a significant model-form gap.
    pub significant_gap: bool,
    /// Held-out gap of the null model (RMS in observation uncertainties).
    pub held_out_gap_before: Option<f64>,
    /// … after adding the named effect (the null's when none is named).
    pub held_out_gap_after: Option<f64>,
    /// The ranking (model names, best first).
    pub ranking: Vec<String>,
    /// Each value the true model refits against its truth ([`crate::recovery`]).
    pub recovery: Vec<ParameterRecovery>,
    /// Where the case's files are.
    pub dir: PathBuf,
}

/// The self-test's summary (`summary.json`).
#[derive(Clone, Debug, Serialize)]
pub struct SelftestSummary {
    /// Every case.
    pub cases: Vec<CaseResult>,
    /// Share of effect cases whose true effect was named first.
    pub accuracy: f64,
    /// Median of `1 − after/before` over the effect cases.
    pub median_held_out_shrink: Option<f64>,
    /// Null cases reported without a significant model-form gap, of all null cases.
    pub null_cases_without_gap: (usize, usize),
    /// `confusion[true][named]` counts; labels in `labels` (`none` first).
    pub confusion: Vec<Vec<usize>>,
    /// Row and column labels of the confusion table.
    pub labels: Vec<String>,
    /// Simulations (design and synthetic tests).
    pub simulations: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// `quick` or `full`.
    pub size: String,
    /// How many refitted values came back within two standard errors of their truth.
    pub parameter_recovery: RecoverySummary,
}

/// The self-test's two sizes (`selftest.quick` and `selftest.full` of the configuration).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SelftestSize {
    /// The small self-test (under 15 minutes on 2 cores).
    Quick,
    /// The whole self-test.
    Full,
}

/// One case's diagnosis, for its report.
pub struct CaseDiagnosis {
    /// The case's directory (`<out>/cases/<NN>-<true effect>`), which holds its observations
    /// file.
    pub dir: PathBuf,
    /// The synthetic observations the diagnosis saw.
    pub observations: Observations,
    /// The case's diagnosis.
    pub diagnosis: Diagnosis,
}

/// A self-test and what its reports show: the summary, each case's diagnosis, and what they
/// share (the setup, the plan of the design simulations, every pile).
pub struct Selftest {
    /// The summary (`summary.json`).
    pub summary: SelftestSummary,
    /// Each case's diagnosis, in case order.
    pub cases: Vec<CaseDiagnosis>,
    /// The configuration set up against its base scenario.
    pub setup: Setup,
    /// The design simulations, by condition and model.
    pub plan: Plan,
    /// Every pile (design and synthetic tests), in job order.
    pub piles: Vec<PileValues>,
}

struct Case {
    effect: Option<usize>,
    strength: Option<f64>,
    value: Option<f64>,
    calibrated: Vec<f64>,
    /// Job indices per condition and repeat.
    jobs: Vec<Vec<usize>>,
}

fn draw_cases(setup: &Setup, spec: &SelftestSpec, quick: bool, rng: &mut Pcg64) -> Vec<Case> {
    let size = if quick { &spec.quick } else { &spec.full };
    let mut truths: Vec<Option<usize>> = Vec::new();
    for e in 0..setup.effects.len() {
        truths.extend(std::iter::repeat_n(Some(e), size.cases_per_effect));
    }
    truths.extend(std::iter::repeat_n(None, size.null_cases));
    truths
        .into_iter()
        .map(|effect| {
            let calibrated = setup
                .free
                .iter()
                .map(|&i| {
                    let c = &setup.config.calibrated[i];
                    let (lo, hi) = c.design_range.unwrap_or((c.value, c.value));
                    let half = 0.5 * (hi - lo);
                    let u: f64 = rng.random_range(-1.0..=1.0);
                    (c.value + u * spec.calibrated_spread * half).clamp(lo, hi)
                })
                .collect();
            let (strength, value) = match effect.map(|e| &setup.effects[e]) {
                Some(e) if e.has_parameter() => {
                    let u = if spec.strength.1 > spec.strength.0 {
                        rng.random_range(spec.strength.0..=spec.strength.1)
                    } else {
                        spec.strength.0
                    };
                    (Some(u), Some(e.off + u * (e.max - e.off)))
                }
                _ => (None, None),
            };
            Case { effect, strength, value, calibrated, jobs: Vec::new() }
        })
        .collect()
}

/// Runs the self-test: its cases drawn, their synthetic tests simulated beside the design
/// simulations into `store` through `runner` (measured here), each case's observations written
/// under `out/cases/` and diagnosed.
/// The reports are the caller's.
pub fn selftest(
    options: &Options,
    size: SelftestSize,
    out: &Path,
    runner: &dyn JobRunner,
    store: &Store,
) -> Result<Selftest> {
    let started = Instant::now();
    let quick = size == SelftestSize::Quick;
    let mut config = load_config(options)?;
    let Some(spec) = config.selftest.clone() else {
        bail!("{}: no `selftest` section", options.config.display());
    };
    let size = if quick { &spec.quick } else { &spec.full };
    if let Some(seeds) = size.design_seeds {
        config.design.seeds = seeds;
        config
            .check()
            .with_context(|| format!("{}: selftest design_seeds", options.config.display()))?;
    }
    let noise = Noise::parse(&spec.noise).context("field `selftest.noise`")?;
    let setup = Setup::new(config, &options.config)?;
    let inputs: Vec<ConditionInput> = spec
        .conditions
        .iter()
        .map(|c: &CandidateSpec| ConditionInput {
            name: c.name.clone(),
            changes: c.changes.clone(),
            observed: true,
            profile_radii: None,
        })
        .collect();
    let mut jobs = JobList::default();
    let plan = Plan::new(&setup, &inputs, &mut jobs)?;
    let design_jobs = jobs.jobs.len();
    let mut rng = Pcg64::seed_from_u64(spec.seed);
    let mut cases = draw_cases(&setup, &spec, quick, &mut rng);
    for (k, case) in cases.iter_mut().enumerate() {
        for (ci, input) in inputs.iter().enumerate() {
            let scenario = setup.condition_scenario(&input.name, &input.changes)?;
            let mut repeats = Vec::new();
            for r in 0..size.repeats {
                let mut s = scenario.clone();
                // Seeds far from the designs' (`design.seed + r`), distinct per case and repeat.
                s.seed =
                    spec.seed.wrapping_mul(7919).wrapping_add((k as u64 + 1) * 1000 + r as u64);
                for (j, &i) in setup.free.iter().enumerate() {
                    set_parameter(
                        &mut s,
                        &setup.config.calibrated[i].parameter,
                        case.calibrated[j],
                    )?;
                }
                if let Some(e) = case.effect.map(|e| &setup.effects[e]) {
                    e.apply(&mut s, &setup.targets, case.value.unwrap_or(e.max))?;
                }
                let label = format!(
                    "case {} {} {} #{}",
                    k + 1,
                    case.effect.map_or("null", |e| setup.effects[e].kind.name()),
                    inputs[ci].name,
                    r + 1
                );
                repeats.push(jobs.add(label, s)?);
            }
            case.jobs.push(repeats);
        }
    }
    let stored = jobs.jobs.iter().filter(|j| store.contains(&j.key)).count();
    eprintln!(
        "diagnose --selftest{}: {} cases; {} design simulations ({} conditions × {} models) + {} synthetic tests = {} piles, {} already in the store; {}",
        if quick { " --quick" } else { "" },
        cases.len(),
        design_jobs,
        plan.conditions.len(),
        plan.models.len(),
        jobs.jobs.len() - design_jobs,
        jobs.jobs.len(),
        stored,
        runner.describe()
    );
    let values = run_and_measure(
        store,
        &jobs.jobs,
        runner,
        options.measure_workers,
        &setup.config.measurement,
    )?;
    let surfaces = Surfaces::fit(&setup, &plan, &values);
    let mut results = Vec::new();
    let mut diagnoses = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let truth = case.effect.map(|e| setup.effects[e].kind.name().to_owned());
        let dir =
            out.join("cases").join(format!("{:02}-{}", k + 1, truth.as_deref().unwrap_or("null")));
        let mut case_draws = NoiseDraws::new(spec.seed.wrapping_add(k as u64 + 1));
        let file = ObservationsFile {
            name: format!("selftest case {}", k + 1),
            description: format!(
                "synthetic tests: true effect {} (strength {}), calibrated {:?}",
                truth.as_deref().unwrap_or("none"),
                case.strength.map_or("–".into(), |s| format!("{s:.3}")),
                case.calibrated
            ),
            source: "cargo xtask diagnose --selftest".into(),
            conditions: spec
                .conditions
                .iter()
                .zip(&case.jobs)
                .map(|(c, js)| ConditionSpec {
                    name: c.name.clone(),
                    description: c.description.clone(),
                    changes: c.changes.clone(),
                    // Every quantity is drawn, kept or not, so that the noise of those kept
                    // does not depend on which the others are.
                    measured: only(
                        measured(
                            &js.iter().map(|&j| &values[j]).collect::<Vec<_>>(),
                            &noise,
                            &mut case_draws,
                        ),
                        &spec.measure,
                    ),
                })
                .collect(),
        };
        let path = dir.join("observations.ron");
        observations::write(
            &path,
            &file,
            "// Synthetic physical tests of the diagnosis self-test.\n",
        )?;
        let mut obs = observations::load(&path)?;
        obs.path = Some(path);
        let d = diagnose(&setup, &plan, &surfaces, &obs, jobs.jobs.len())?;
        let mut truths: std::collections::BTreeMap<String, f64> =
            setup.free_names().into_iter().zip(case.calibrated.iter().copied()).collect();
        if let (Some(e), Some(v)) = (case.effect.map(|e| &setup.effects[e]), case.value)
            && let Some((name, _)) = e.kind.parameter()
        {
            truths.insert(name.to_owned(), v);
        }
        let recovery = recovery::recovered(&d, truth.as_deref(), &truths);
        let null_gap = d.effects.first().and_then(|e| e.held_out_gap_before);
        let after = match &d.top_effect {
            Some(name) => {
                d.effects.iter().find(|e| &e.name == name).and_then(|e| e.held_out_gap_after)
            }
            None => null_gap,
        };
        results.push(CaseResult {
            true_effect: truth,
            strength: case.strength,
            value: case.value,
            calibrated: case.calibrated.clone(),
            named_effect: d.top_effect.clone(),
            significant_gap: d.significant_gap,
            held_out_gap_before: null_gap,
            held_out_gap_after: after,
            ranking: {
                let mut r: Vec<(f64, String)> = d
                    .effects
                    .iter()
                    .filter_map(|e| Some((e.score?, e.name.clone())))
                    .chain(d.null_score.map(|s| (s, "null".to_owned())))
                    .collect();
                r.sort_by(|a, b| a.0.total_cmp(&b.0));
                r.into_iter().map(|(s, n)| format!("{n} {s:.0}")).collect()
            },
            recovery,
            dir: dir.clone(),
        });
        diagnoses.push(CaseDiagnosis { dir, observations: obs, diagnosis: d });
    }
    let mut labels = vec!["none".to_owned()];
    labels.extend(setup.effects.iter().map(|e| e.kind.name().to_owned()));
    let index = |n: &Option<String>| {
        n.as_ref().and_then(|n| labels.iter().position(|l| l == n)).unwrap_or(0)
    };
    let mut confusion = vec![vec![0usize; labels.len()]; labels.len()];
    for r in &results {
        confusion[index(&r.true_effect)][index(&r.named_effect)] += 1;
    }
    let effect_cases: Vec<&CaseResult> =
        results.iter().filter(|r| r.true_effect.is_some()).collect();
    let correct = effect_cases.iter().filter(|r| r.named_effect == r.true_effect).count();
    let accuracy =
        if effect_cases.is_empty() { f64::NAN } else { correct as f64 / effect_cases.len() as f64 };
    let shrinks: Vec<f64> = effect_cases
        .iter()
        .filter_map(|r| Some(1.0 - r.held_out_gap_after? / r.held_out_gap_before?))
        .filter(|s| s.is_finite())
        .collect();
    let median = (!shrinks.is_empty()).then(|| Data::new(shrinks).median());
    let nulls: Vec<&CaseResult> = results.iter().filter(|r| r.true_effect.is_none()).collect();
    let parameter_recovery = recovery::summarise(results.iter().map(|r| r.recovery.as_slice()));
    let summary = SelftestSummary {
        parameter_recovery,
        accuracy,
        median_held_out_shrink: median,
        null_cases_without_gap: (
            nulls.iter().filter(|r| r.named_effect.is_none() && !r.significant_gap).count(),
            nulls.len(),
        ),
        confusion,
        labels,
        simulations: jobs.jobs.len(),
        wall_s: started.elapsed().as_secs_f64(),
        size: if quick { "quick".into() } else { "full".into() },
        cases: results,
    };
    Ok(Selftest { summary, cases: diagnoses, setup, plan, piles: values })
}

/// The confusion table as text.
pub fn confusion_table(s: &SelftestSummary) -> String {
    let width = s.labels.iter().map(String::len).max().unwrap_or(4).max(10);
    let mut t = String::new();
    let _ = write!(t, "{:>width$} │", "true \\ named");
    for l in &s.labels {
        let _ = write!(t, " {:>w$}", l, w = l.len().max(4));
    }
    t.push('\n');
    for (i, row) in s.confusion.iter().enumerate() {
        let _ = write!(t, "{:>width$} │", s.labels[i]);
        for (j, n) in row.iter().enumerate() {
            let _ = write!(t, " {:>w$}", n, w = s.labels[j].len().max(4));
        }
        t.push('\n');
    }
    t
}

/// A share as a whole percentage, "–" when there is none (no effect cases).
pub fn percent(share: f64) -> String {
    if share.is_finite() { format!("{:.0} %", 100.0 * share) } else { "–".into() }
}
