//! Whether the self-test's refitted parameters come back (issue #29, step 4).
//!
//! A user takes the values a diagnosis refits beside an effect as the corrected calibration, so
//! the self-test checks them against the truths it drew: for each case, every parameter the
//! true model refits — the calibrated parameters it frees and the effect's own strength; for a
//! null case the null model's calibrated parameters — is compared with its true value. A value
//! is *recovered* when the truth lies within two of its standard errors
//! ([`crate::fit::standard_errors`]), which for a calibrated error should hold in about 95 % of
//! cases; the issue asks at least [`RECOVERY_TARGET`]. Cases where the diagnosis did not fit
//! the true model (an effect without a score) count as not recovered, and a parameter without
//! a standard error as not recovered either: nothing is dropped from the denominator.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::analysis::Diagnosis;

/// The share of refitted values whose truth must lie within two standard errors.
pub const RECOVERY_TARGET: f64 = 0.8;

/// One refitted parameter against its truth.
#[derive(Clone, Debug, Serialize)]
pub struct ParameterRecovery {
    /// The parameter's name (a calibrated parameter's, or the effect's parameter).
    pub name: String,
    /// The value the synthetic tests were made with (actual units).
    pub truth: f64,
    /// The refitted value (`None`: the model was not fitted).
    pub fitted: Option<f64>,
    /// Its standard error (actual units).
    pub standard_error: Option<f64>,
    /// Whether the diagnosis said the data determine it.
    pub determined: bool,
    /// |fitted − truth| ≤ 2 standard errors.
    pub recovered: bool,
}

/// The refitted values of the true model of a case against `truths` (by parameter name).
/// `true_effect` is the effect's name, `None` for a null case.
pub fn recovered(
    d: &Diagnosis,
    true_effect: Option<&str>,
    truths: &BTreeMap<String, f64>,
) -> Vec<ParameterRecovery> {
    let (values, errors, determined) = match true_effect {
        None => (
            Some(&d.budget.refit),
            Some(&d.budget.refit_standard_errors),
            d.budget.refit_determined.as_slice(),
        ),
        Some(name) => match d.effects.iter().find(|e| e.name == name) {
            Some(e) => {
                (Some(&e.parameters), Some(&e.standard_errors), e.determined_parameters.as_slice())
            }
            None => (None, None, &[][..]),
        },
    };
    truths
        .iter()
        .filter(|(name, _)| values.is_none_or(|v| v.contains_key(*name)))
        .map(|(name, &truth)| {
            let fitted = values.and_then(|v| v.get(name).copied());
            let standard_error = errors.and_then(|e| e.get(name).copied());
            let recovered = match (fitted, standard_error) {
                (Some(f), Some(se)) => (f - truth).abs() <= 2.0 * se,
                _ => false,
            };
            ParameterRecovery {
                name: name.clone(),
                truth,
                fitted,
                standard_error,
                determined: determined.contains(name),
                recovered,
            }
        })
        .collect()
}

/// The self-test's recovery over every case.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RecoverySummary {
    /// Refitted values recovered, of all.
    pub recovered: (usize, usize),
    /// Their share (`None` without any refitted value).
    pub share: Option<f64>,
    /// Recovered of all, per parameter name.
    pub by_parameter: BTreeMap<String, (usize, usize)>,
    /// Recovered of all among the values the diagnosis called determined.
    pub determined: (usize, usize),
    /// Mean of (fitted − truth) / standard error per parameter: a bias the errors do not
    /// cover shows as a mean far from 0.
    pub mean_standardised_error: BTreeMap<String, f64>,
    /// Whether the share meets [`RECOVERY_TARGET`].
    pub meets_target: bool,
}

/// Sums the cases' recoveries.
pub fn summarise<'a>(cases: impl IntoIterator<Item = &'a [ParameterRecovery]>) -> RecoverySummary {
    let mut s = RecoverySummary::default();
    let mut standardised: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for r in cases.into_iter().flatten() {
        let hit = usize::from(r.recovered);
        s.recovered.0 += hit;
        s.recovered.1 += 1;
        let p = s.by_parameter.entry(r.name.clone()).or_default();
        p.0 += hit;
        p.1 += 1;
        if r.determined {
            s.determined.0 += hit;
            s.determined.1 += 1;
        }
        if let (Some(f), Some(se)) = (r.fitted, r.standard_error)
            && se > 0.0
        {
            let e = standardised.entry(r.name.clone()).or_default();
            e.0 += (f - r.truth) / se;
            e.1 += 1;
        }
    }
    s.share = (s.recovered.1 > 0).then(|| s.recovered.0 as f64 / s.recovered.1 as f64);
    s.mean_standardised_error =
        standardised.into_iter().map(|(k, (sum, n))| (k, sum / n as f64)).collect();
    s.meets_target = s.share.is_some_and(|v| v >= RECOVERY_TARGET);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(name: &str, truth: f64, fitted: Option<f64>, se: Option<f64>) -> ParameterRecovery {
        let recovered = matches!((fitted, se), (Some(f), Some(s)) if (f - truth).abs() <= 2.0 * s);
        ParameterRecovery {
            name: name.into(),
            truth,
            fitted,
            standard_error: se,
            determined: se.is_some_and(|s| s < 0.1),
            recovered,
        }
    }

    #[test]
    fn every_refitted_value_counts_and_a_bias_shows() {
        let cases = [
            vec![r("c", 0.3, Some(0.31), Some(0.02)), r("k", 100.0, Some(180.0), Some(30.0))],
            vec![r("c", 0.3, Some(0.2), Some(0.02)), r("k", 100.0, None, None)],
            vec![r("c", 0.3, Some(0.25), Some(0.02))],
        ];
        let s = summarise(cases.iter().map(Vec::as_slice));
        // c: 1 of 3 within 2 se; k: 0 of 2 (one out by 2.7 se, one not fitted).
        assert_eq!(s.recovered, (1, 5));
        assert_eq!(s.by_parameter["c"], (1, 3));
        assert_eq!(s.by_parameter["k"], (0, 2));
        assert_eq!(s.determined, (1, 3));
        assert!(!s.meets_target);
        // c comes back low: mean of (+0.5, −5, −2.5) standard errors.
        assert!((s.mean_standardised_error["c"] + 7.0 / 3.0).abs() < 1e-12);
        assert_eq!(summarise(std::iter::empty()).share, None);
    }
}
