//! The self-test's own report: `summary.json` and `report.md` over every case (confusion table,
//! parameter recovery, the cases).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use dem_diagnose::recovery::{self, RecoverySummary};
use dem_diagnose::selftest::{SelftestSummary, confusion_table, percent};

use crate::markdown::Table;

/// Writes the self-test's `summary.json` (the typed [`SelftestSummary`]) and `report.md` into
/// `out`; each case's own report is [`super::report::write`]'s, in its directory.
pub fn write(out: &Path, s: &SelftestSummary) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(s)?)
        .with_context(|| format!("writing {}", path.display()))?;
    let mut md = String::new();
    let _ = writeln!(md, "# Diagnosis self-test ({})\n", s.size);
    let _ = writeln!(
        md,
        "{} cases, {} simulations, {:.0} s. True effect named first in {} of the effect cases; null cases without a significant gap: {} of {}; median held-out shrink with the named effect: {}.\n",
        s.cases.len(),
        s.simulations,
        s.wall_s,
        percent(s.accuracy),
        s.null_cases_without_gap.0,
        s.null_cases_without_gap.1,
        s.median_held_out_shrink.map_or("–".into(), |m| format!("{:.0} %", 100.0 * m))
    );
    let _ = writeln!(
        md,
        "## Confusion (rows: true effect, columns: named effect)\n\n```\n{}```\n",
        confusion_table(s)
    );
    md.push_str(&recovery_markdown(&s.parameter_recovery));
    let _ = writeln!(md, "## Cases\n");
    let mut cases = Table::new([
        "#",
        "true effect",
        "strength",
        "named",
        "significant gap",
        "held-out gap before → after",
        "ranking",
    ]);
    let two = |v: Option<f64>| v.map_or("–".into(), |v| format!("{v:.2}"));
    for (k, c) in s.cases.iter().enumerate() {
        cases.row([
            (k + 1).to_string(),
            c.true_effect.as_deref().unwrap_or("none").to_owned(),
            two(c.strength),
            c.named_effect.as_deref().unwrap_or("none").to_owned(),
            (if c.significant_gap { "yes" } else { "no" }).to_owned(),
            format!("{} → {}", two(c.held_out_gap_before), two(c.held_out_gap_after)),
            c.ranking.join(" < "),
        ]);
    }
    md.push_str(&cases.render());
    let path = out.join("report.md");
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))
}

/// The recovery section of the self-test's report.
fn recovery_markdown(r: &RecoverySummary) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Refitted parameters against their truths\n\nEvery value the true model refits (the null model's for a null case), against the value the synthetic tests were made with: recovered when within two standard errors. {} of {} ({}; target {}: {}); among the values the diagnosis called determined {} of {}.\n",
        r.recovered.0,
        r.recovered.1,
        r.share.map_or("–".into(), percent),
        percent(recovery::RECOVERY_TARGET),
        if r.meets_target { "met" } else { "**not met**" },
        r.determined.0,
        r.determined.1,
    );
    let mut t = Table::new(["parameter", "recovered", "mean (fitted − truth)/se"]);
    for (name, (hit, all)) in &r.by_parameter {
        t.row([
            name.clone(),
            format!("{hit} of {all}"),
            r.mean_standardised_error.get(name).map_or("–".into(), |m| format!("{m:+.2}")),
        ]);
    }
    md.push_str(&t.render());
    let _ = writeln!(md);
    md
}
