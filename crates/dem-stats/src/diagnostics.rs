//! Residual diagnostics as Design-Expert shows them: studentized residuals, Cook's distance,
//! DFFITS, normal probability positions and the Box–Cox plot.
//!
//! With n runs, p model terms, residuals eᵢ = yᵢ − ŷᵢ, leverages hᵢ (the hat-matrix diagonal)
//! and s² = SS_res/(n − p) (Montgomery, Peck & Vining, *Introduction to Linear Regression
//! Analysis*, §4.2; Cook & Weisberg, *Residuals and Influence in Regression*, §2.2):
//! - internally studentized residual rᵢ = eᵢ / (s √(1 − hᵢ));
//! - the leave-one-out variance s₍ᵢ₎² = ((n − p) s² − eᵢ²/(1 − hᵢ)) / (n − p − 1), and the
//!   externally studentized residual tᵢ = eᵢ / (s₍ᵢ₎ √(1 − hᵢ)) = rᵢ √((n − p − 1)/(n − p − rᵢ²));
//! - Cook's distance Dᵢ = rᵢ² hᵢ / (p (1 − hᵢ)), equal to Σⱼ (ŷⱼ − ŷⱼ₍ᵢ₎)² / (p s²) with
//!   ŷ₍ᵢ₎ the fit without run i;
//! - DFFITSᵢ = tᵢ √(hᵢ/(1 − hᵢ)).
//!
//! A quantity is `None` where it is undefined: a run with leverage 1 (the fit passes through it
//! whatever its value), zero residual error, or — for tᵢ — no error left once run i is dropped.
//!
//! Normal probability positions use Blom's plotting position pᵢ = (i − 3/8)/(n + 1/4) for the
//! i-th smallest of n values, plotted at the standard normal quantile Φ⁻¹(pᵢ).
//!
//! The Box–Cox plot (Box & Cox 1964; Montgomery, *Design and Analysis of Experiments*, §15.1.1)
//! refits the model to the geometric-mean-scaled power transform
//! y⁽λ⁾ = (y^λ − 1)/(λ ẏ^(λ−1)) for λ ≠ 0 and ẏ ln y for λ = 0, ẏ the geometric mean of y, so
//! that residual sums of squares are comparable across λ. The best λ minimises ln SS_res(λ); the
//! approximate 100(1 − α) % interval is every λ with
//! SS_res(λ) ≤ SS_min (1 + t²_{α/2,ν}/ν), ν the residual degrees of freedom. The transform needs
//! y + k > 0 for the shift k (Design-Expert adds such a constant when a response is not positive).

use crate::error::{Result, StatsError, require_finite};
use crate::model::{FittedModel, t_quantile};
use statrs::distribution::{ContinuousCDF, Normal};

/// Leverages this close to 1 count as 1: the run's residual carries no information.
const LEVERAGE_ONE: f64 = 1e-10;

/// The residual diagnostics of one run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RunDiagnostics {
    /// The run's position in the data (1-based, as Design-Expert numbers runs).
    pub run: usize,
    /// The observed response.
    pub actual: f64,
    /// The fitted value ŷ.
    pub predicted: f64,
    /// The raw residual e = y − ŷ.
    pub residual: f64,
    /// The leverage h (hat-matrix diagonal).
    pub leverage: f64,
    /// The internally studentized residual e/(s√(1 − h)).
    pub internally_studentized: Option<f64>,
    /// The externally studentized residual e/(s₍ᵢ₎√(1 − h)).
    pub externally_studentized: Option<f64>,
    /// Cook's distance.
    pub cooks_distance: Option<f64>,
    /// DFFITS.
    pub dffits: Option<f64>,
}

/// One point of a normal probability plot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NormalPoint {
    /// The value's position in the input (0-based).
    pub index: usize,
    /// The value.
    pub value: f64,
    /// Blom's plotting position (i − 3/8)/(n + 1/4), in (0, 1).
    pub probability: f64,
    /// The standard normal quantile of the plotting position.
    pub z: f64,
}

/// The normal probability plot positions of `values`, sorted by value (ties keep input order).
/// Fails on an empty input or a non-finite value.
pub fn normal_probability(values: &[f64]) -> Result<Vec<NormalPoint>> {
    if values.is_empty() {
        return Err(StatsError::InvalidArgument(
            "a normal probability plot needs at least one value".into(),
        ));
    }
    for (i, &v) in values.iter().enumerate() {
        require_finite(&format!("value {} of the normal probability plot", i + 1), v)?;
    }
    let normal = standard_normal()?;
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let n = values.len() as f64;
    Ok(order
        .into_iter()
        .enumerate()
        .map(|(rank, index)| {
            let probability = (rank as f64 + 1.0 - 0.375) / (n + 0.25);
            NormalPoint {
                index,
                value: values[index],
                probability,
                z: normal.inverse_cdf(probability),
            }
        })
        .collect())
}

/// The standard normal distribution.
pub(crate) fn standard_normal() -> Result<Normal> {
    Normal::new(0.0, 1.0)
        .map_err(|e| StatsError::InvalidArgument(format!("normal distribution: {e}")))
}

/// The λ range and resolution of a Box–Cox plot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxCoxOptions {
    /// Smallest λ (Design-Expert: −3).
    pub lambda_low: f64,
    /// Largest λ (Design-Expert: 3).
    pub lambda_high: f64,
    /// Number of evenly spaced λ on the curve (at least 3).
    pub points: usize,
    /// Confidence level of the λ interval (0.95).
    pub confidence: f64,
    /// The constant k added to the response before transforming (0 for a positive response).
    pub shift: f64,
}

impl Default for BoxCoxOptions {
    fn default() -> Self {
        Self { lambda_low: -3.0, lambda_high: 3.0, points: 121, confidence: 0.95, shift: 0.0 }
    }
}

/// A Box–Cox plot: ln SS_res of the model refitted to the transformed response, against λ.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BoxCox {
    /// (λ, ln SS_res(λ)) at evenly spaced λ.
    pub curve: Vec<(f64, f64)>,
    /// The λ that minimises ln SS_res (refined between grid points).
    pub best_lambda: f64,
    /// ln SS_res at the best λ.
    pub min_ln_ss: f64,
    /// ln SS_res at λ = 1 (the untransformed response), when 1 is inside the λ range.
    pub current_ln_ss: Option<f64>,
    /// The interval's threshold ln(SS_min (1 + t²/ν)).
    pub threshold_ln_ss: f64,
    /// Lower end of the λ interval; `None` when the curve stays below the threshold down to the
    /// range's start.
    pub ci_low: Option<f64>,
    /// Upper end of the λ interval; `None` when the curve stays below the threshold up to the
    /// range's end.
    pub ci_high: Option<f64>,
    /// The confidence level of the interval.
    pub confidence: f64,
    /// The constant k added to the response.
    pub shift: f64,
}

impl BoxCox {
    /// Whether λ lies inside the interval (an open end extends to the range's edge).
    pub fn contains(&self, lambda: f64) -> bool {
        let low = self.ci_low.unwrap_or(f64::NEG_INFINITY);
        let high = self.ci_high.unwrap_or(f64::INFINITY);
        (low..=high).contains(&lambda)
    }
}

impl FittedModel {
    /// The residual diagnostics of every run, in data order.
    pub fn diagnostics(&self) -> Vec<RunDiagnostics> {
        let (residual_ss, residual_df) = self.residual();
        let p = self.term_names().len() as f64;
        let df = residual_df as f64;
        let s2 = residual_ss / df;
        let s = s2.sqrt();
        self.response()
            .iter()
            .zip(self.fitted())
            .zip(self.leverage())
            .enumerate()
            .map(|(i, ((&actual, &predicted), &h))| {
                let residual = actual - predicted;
                let free = 1.0 - h;
                let defined = free > LEVERAGE_ONE && s > 0.0 && s.is_finite();
                let internal = defined.then(|| residual / (s * free.sqrt()));
                let external = internal.and_then(|r| {
                    let loo_df = df - 1.0;
                    let loo_s2 = (df * s2 - residual * residual / free) / loo_df;
                    // s₍ᵢ₎² at rounding level of s² means the fit without run i is exact.
                    (loo_df > 0.0 && loo_s2 > 1e-12 * s2).then(|| r * (s2 / loo_s2).sqrt())
                });
                let cooks = internal.map(|r| r * r * h / (p * free));
                let dffits = external.map(|t| t * (h / free).sqrt());
                RunDiagnostics {
                    run: i + 1,
                    actual,
                    predicted,
                    residual,
                    leverage: h,
                    internally_studentized: internal,
                    externally_studentized: external,
                    cooks_distance: cooks,
                    dffits,
                }
            })
            .collect()
    }

    /// The Bonferroni outlier limit for externally studentized residuals: t_{1 − α/(2n), n − p − 1},
    /// the two-sided level α shared among the n runs (Design-Expert's red lines on the residual
    /// plots use α = 0.05). `None` when no error is left once a run is dropped or α is outside
    /// (0, 1].
    pub fn outlier_limit(&self, alpha: f64) -> Option<f64> {
        let (_, df) = self.residual();
        let n = self.response().len() as f64;
        if !(alpha > 0.0 && alpha <= 1.0) || df < 2 {
            return None;
        }
        t_quantile(1.0 - alpha / n, df - 1)
    }

    /// ln SS_res of the model's terms refitted to the Box–Cox transform of (y + k) with
    /// parameter `lambda` (see the module documentation), given the geometric mean of y + k.
    fn box_cox_ln_ss(&self, lambda: f64, shifted: &[f64], geometric_mean: f64) -> f64 {
        let transformed: Vec<f64> = shifted
            .iter()
            .map(|&y| {
                if lambda == 0.0 {
                    geometric_mean * y.ln()
                } else {
                    // expm1 keeps (y^λ − 1)/λ accurate for λ near 0.
                    (lambda * y.ln()).exp_m1() / (lambda * geometric_mean.powf(lambda - 1.0))
                }
            })
            .collect();
        let lsq = self.least_squares();
        let mut beta = vec![0.0; lsq.terms()];
        lsq.solve_into(&transformed, &mut beta);
        let k = self.factors();
        let ss: f64 = self
            .coded_points()
            .chunks_exact(k)
            .zip(&transformed)
            .map(|(point, &y)| {
                let fit: f64 =
                    self.terms().iter().zip(&beta).map(|(t, b)| b * t.value(point)).sum();
                (y - fit).powi(2)
            })
            .sum();
        ss.ln()
    }

    /// The Box–Cox plot of the model: ln SS_res against λ with the best λ and its interval.
    ///
    /// Fails when y + k is not positive for every run, when the options are invalid, or when the
    /// model fits some transform exactly (ln 0).
    pub fn box_cox(&self, options: &BoxCoxOptions) -> Result<BoxCox> {
        let BoxCoxOptions { lambda_low, lambda_high, points, confidence, shift } = *options;
        require_finite("Box–Cox lambda_low", lambda_low)?;
        require_finite("Box–Cox lambda_high", lambda_high)?;
        require_finite("Box–Cox shift", shift)?;
        if points < 3 || lambda_low >= lambda_high {
            return Err(StatsError::InvalidArgument(format!(
                "a Box–Cox plot needs at least 3 points over lambda_low < lambda_high, got {points} over {lambda_low}..{lambda_high}"
            )));
        }
        let (_, df) = self.residual();
        let t = t_quantile(confidence, df).ok_or_else(|| {
            StatsError::InvalidArgument(format!(
                "Box–Cox confidence must lie strictly between 0 and 1, got {confidence}"
            ))
        })?;
        let shifted: Vec<f64> = self.response().iter().map(|y| y + shift).collect();
        if let Some((run, y)) = shifted.iter().enumerate().find(|(_, y)| **y <= 0.0) {
            return Err(StatsError::InvalidArgument(format!(
                "the Box–Cox transform needs a positive response: run {} has y + k = {y} (add a constant k with the shift)",
                run + 1
            )));
        }
        let geometric_mean =
            (shifted.iter().map(|y| y.ln()).sum::<f64>() / shifted.len() as f64).exp();
        let ln_ss = |lambda: f64| self.box_cox_ln_ss(lambda, &shifted, geometric_mean);
        let step = (lambda_high - lambda_low) / (points - 1) as f64;
        let curve: Vec<(f64, f64)> = (0..points)
            .map(|i| {
                let lambda = lambda_low + step * i as f64;
                (lambda, ln_ss(lambda))
            })
            .collect();
        if let Some(&(lambda, _)) = curve.iter().find(|(_, v)| !v.is_finite()) {
            return Err(StatsError::InvalidArgument(format!(
                "the model fits the Box–Cox transform with λ = {lambda} exactly (zero residual SS): there is no curve to plot"
            )));
        }
        let (best_index, _) = curve
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.1.total_cmp(&b.1.1))
            .ok_or_else(|| StatsError::InvalidArgument("empty Box–Cox curve".into()))?;
        let lo = curve[best_index.saturating_sub(1)].0;
        let hi = curve[(best_index + 1).min(points - 1)].0;
        let best_lambda = golden_minimum(&ln_ss, lo, hi);
        let min_ln_ss = ln_ss(best_lambda).min(curve[best_index].1);
        let best_lambda =
            if min_ln_ss < curve[best_index].1 { best_lambda } else { curve[best_index].0 };
        let threshold_ln_ss = min_ln_ss + (t * t / df as f64).ln_1p();
        let crossing =
            |inner: f64, outer: f64| bisect_crossing(&ln_ss, threshold_ln_ss, inner, outer);
        let ci_low = curve[..=best_index]
            .iter()
            .rev()
            .find(|(_, v)| *v > threshold_ln_ss)
            .map(|&(lambda, _)| crossing(best_lambda, lambda));
        let ci_high = curve[best_index..]
            .iter()
            .find(|(_, v)| *v > threshold_ln_ss)
            .map(|&(lambda, _)| crossing(best_lambda, lambda));
        let current_ln_ss = (lambda_low..=lambda_high).contains(&1.0).then(|| ln_ss(1.0));
        Ok(BoxCox {
            curve,
            best_lambda,
            min_ln_ss,
            current_ln_ss,
            threshold_ln_ss,
            ci_low,
            ci_high,
            confidence,
            shift,
        })
    }
}

/// The minimum of `f` on [lo, hi] by golden-section search (60 steps shrink the bracket by
/// 0.618⁶⁰ ≈ 3e-13).
fn golden_minimum(f: &impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let ratio = 0.5 * (5.0_f64.sqrt() - 1.0);
    let mut a = hi - ratio * (hi - lo);
    let mut b = lo + ratio * (hi - lo);
    let (mut fa, mut fb) = (f(a), f(b));
    for _ in 0..60 {
        if fa < fb {
            hi = b;
            b = a;
            fb = fa;
            a = hi - ratio * (hi - lo);
            fa = f(a);
        } else {
            lo = a;
            a = b;
            fa = fb;
            b = lo + ratio * (hi - lo);
            fb = f(b);
        }
    }
    0.5 * (lo + hi)
}

/// The point between `inner` (f below `level`) and `outer` (f above) where f crosses `level`, by
/// bisection to rounding.
fn bisect_crossing(f: &impl Fn(f64) -> f64, level: f64, mut inner: f64, mut outer: f64) -> f64 {
    for _ in 0..80 {
        let mid = 0.5 * (inner + outer);
        if f(mid) > level {
            outer = mid;
        } else {
            inner = mid;
        }
    }
    0.5 * (inner + outer)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Dataset, ModelOrder, Table};

    fn table4() -> Dataset {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/table4.csv");
        let text = std::fs::read_to_string(path).expect("data/table4.csv");
        Dataset::from_table(&Table::parse_csv(&text).expect("csv"), None, None).expect("data")
    }

    /// A straight line through (0, 0), (1, 1), (2, 1), (3, 3), worked by hand: ŷ = −0.1 + 0.9x,
    /// e = (0.1, 0.2, −0.7, 0.4), SS_res = 0.7, s² = 0.35, h = (0.7, 0.3, 0.3, 0.7), so
    /// r₁² = 0.01/(0.35·0.3) = 2/21 and D₁ = (2/21)(0.7)/(2·0.3) = 1/9; r₃² = 0.49/(0.35·0.7) = 2
    /// and D₃ = 2·0.3/(2·0.7) = 3/7. Without run 3 the other three points are collinear, so its
    /// externally studentized residual is undefined.
    #[test]
    fn straight_line_diagnostics_match_hand_values() {
        let data = Dataset::new(
            vec!["x".into()],
            "y",
            vec![-1.5, -0.5, 0.5, 1.5],
            vec![0.0, 1.0, 1.0, 3.0],
        )
        .expect("data");
        let d = data.fit(ModelOrder::Linear).expect("fit").diagnostics();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        for (run, e) in d.iter().zip([0.1, 0.2, -0.7, 0.4]) {
            assert!(close(run.residual, e), "{run:?}");
        }
        assert!(close(d[0].leverage, 0.7) && close(d[1].leverage, 0.3));
        assert!(close(d[0].internally_studentized.unwrap().powi(2), 2.0 / 21.0));
        assert!(close(d[0].cooks_distance.unwrap(), 1.0 / 9.0));
        assert!(close(d[2].internally_studentized.unwrap(), -(2.0_f64).sqrt()));
        assert!(close(d[2].cooks_distance.unwrap(), 3.0 / 7.0));
        assert_eq!(d[2].externally_studentized, None);
        assert_eq!(d[2].dffits, None);
        // Run 1: s₍₁₎² = (0.7 − 0.01/0.3)/1 = 2/3, t₁ = 0.1/√(2/3 · 0.3).
        assert!(close(d[0].externally_studentized.unwrap(), 0.1 / (0.2_f64).sqrt()));
    }

    /// Cook's distance and the externally studentized residual against a direct leave-one-out
    /// refit of the study's quadratic to Table 4, run by run: Dᵢ = Σⱼ(ŷⱼ − ŷⱼ₍ᵢ₎)²/(p s²) and
    /// tᵢ = eᵢ/(s₍ᵢ₎√(1 − hᵢ)) with s₍ᵢ₎ from the refit. Both routes are O(1) numbers computed
    /// from well-conditioned QR fits, so they agree to 1e-9 relative.
    #[test]
    fn influence_matches_leave_one_out_refits() {
        let data = table4();
        let model = data.fit(ModelOrder::Quadratic).expect("fit");
        let k = data.factors();
        let p = model.term_names().len() as f64;
        let (ss, df) = model.residual();
        let s2 = ss / df as f64;
        for (i, run) in model.diagnostics().iter().enumerate() {
            let keep = |j: &usize| *j != i;
            let points: Vec<f64> = (0..data.runs())
                .filter(keep)
                .flat_map(|j| data.coded_points()[j * k..(j + 1) * k].to_vec())
                .collect();
            let y: Vec<f64> = (0..data.runs()).filter(keep).map(|j| data.response()[j]).collect();
            let without = Dataset::new(data.factor_names().to_vec(), "y", points, y)
                .expect("data")
                .fit(ModelOrder::Quadratic)
                .expect("refit");
            let shift: f64 = data
                .coded_points()
                .chunks_exact(k)
                .zip(model.fitted())
                .map(|(x, f)| (f - without.predict(x).expect("predict")).powi(2))
                .sum();
            let cooks = shift / (p * s2);
            let got = run.cooks_distance.expect("defined");
            assert!(
                (got - cooks).abs() <= 1e-9 * cooks.max(1e-3),
                "run {}: {got} vs {cooks}",
                i + 1
            );
            let (loo_ss, loo_df) = without.residual();
            let t = run.residual / ((loo_ss / loo_df as f64).sqrt() * (1.0 - run.leverage).sqrt());
            let got = run.externally_studentized.expect("defined");
            assert!((got - t).abs() <= 1e-9 * t.abs().max(1.0), "run {}: {got} vs {t}", i + 1);
            let r = run.residual / (s2 * (1.0 - run.leverage)).sqrt();
            assert!((run.internally_studentized.expect("defined") - r).abs() < 1e-12);
        }
    }

    /// With α = 0.05·n the Bonferroni level per run is 0.05, so the limit is the table value
    /// t_{0.975, 9} = 2.262157 for Table 4's quadratic (n = 20, p = 10).
    #[test]
    fn outlier_limit_is_bonferroni_t() {
        let model = table4().fit(ModelOrder::Quadratic).expect("fit");
        let unshared = model.outlier_limit(1.0).expect("limit");
        assert!((unshared - 2.262_157).abs() < 1e-6, "{unshared}");
        let limit = model.outlier_limit(0.05).expect("limit");
        // Between the table values t_{0.9975, 9} = 3.690 and t_{0.999, 9} = 4.297.
        assert!(limit > 3.690 && limit < 4.297, "{limit}");
        assert_eq!(model.outlier_limit(0.0), None);
    }

    #[test]
    fn normal_positions_are_blom_quantiles() {
        let points = normal_probability(&[3.0, -1.0, 2.0]).expect("points");
        let order: Vec<usize> = points.iter().map(|p| p.index).collect();
        assert_eq!(order, [1, 2, 0]);
        assert!((points[0].probability - 0.625 / 3.25).abs() < 1e-15);
        assert!(points[1].z.abs() < 1e-12 && (points[0].z + points[2].z).abs() < 1e-12);
        // Φ⁻¹(0.625/3.25 = 0.19231) = −0.86942 (standard normal tables).
        assert!((points[0].z + 0.869_42).abs() < 1e-4, "{}", points[0].z);
        assert!(normal_probability(&[]).is_err());
        assert!(normal_probability(&[1.0, f64::NAN]).is_err());
    }

    /// The Box–Cox curve against a direct computation: transform y by hand, fit a fresh model
    /// and take ln SS_res. Same arithmetic through a second QR, so 1e-9 absolute on ln SS.
    #[test]
    fn box_cox_matches_direct_refits() {
        let data = table4();
        let model = data.fit(ModelOrder::Quadratic).expect("fit");
        let plot = model.box_cox(&BoxCoxOptions::default()).expect("box-cox");
        let y = data.response();
        let gm = (y.iter().map(|v| v.ln()).sum::<f64>() / y.len() as f64).exp();
        for &(lambda, ln_ss) in plot.curve.iter().step_by(20) {
            let transformed: Vec<f64> = y
                .iter()
                .map(|v| {
                    if lambda.abs() < 1e-12 {
                        gm * v.ln()
                    } else {
                        (v.powf(lambda) - 1.0) / (lambda * gm.powf(lambda - 1.0))
                    }
                })
                .collect();
            let refit = Dataset::new(
                data.factor_names().to_vec(),
                "t",
                data.coded_points().to_vec(),
                transformed,
            )
            .expect("data")
            .fit(ModelOrder::Quadratic)
            .expect("fit");
            let direct = refit.residual().0.ln();
            assert!((direct - ln_ss).abs() < 1e-9, "λ = {lambda}: {ln_ss} vs {direct}");
        }
        // At λ = 1 the transform is y − 1: the residual SS of the model itself.
        let current = plot.current_ln_ss.expect("1 is in range");
        assert!((current - model.residual().0.ln()).abs() < 1e-9);
        // The threshold is ln SS_min + ln(1 + t²/ν) with t_{0.025, 10} = 2.228139.
        let t: f64 = 2.228_139;
        let expected = plot.min_ln_ss + (1.0 + t * t / 10.0).ln();
        assert!((plot.threshold_ln_ss - expected).abs() < 1e-6);
        assert!(plot.curve.iter().all(|&(_, v)| v >= plot.min_ln_ss - 1e-12));
        for end in [plot.ci_low, plot.ci_high].into_iter().flatten() {
            let at = model.box_cox_ln_ss(end, y, gm);
            assert!((at - plot.threshold_ln_ss).abs() < 1e-9, "interval end {end}");
        }
    }

    /// A response that is exp(linear) up to small noise: the log transform (λ = 0) is inside the
    /// interval and the best λ is close to it.
    #[test]
    fn box_cox_finds_the_log_transform() {
        let xs: Vec<f64> = (0..16).map(|i| -1.5 + 0.2 * i as f64).collect();
        let y: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| (1.0 + 1.2 * x + 0.01 * ((i * 7) % 5) as f64 - 0.02).exp())
            .collect();
        let model = Dataset::new(vec!["x".into()], "y", xs, y)
            .expect("data")
            .fit(ModelOrder::Linear)
            .expect("fit");
        let plot = model.box_cox(&BoxCoxOptions::default()).expect("box-cox");
        assert!(plot.contains(0.0) && !plot.contains(1.0), "{plot:?}");
        assert!(plot.best_lambda.abs() < 0.1, "{}", plot.best_lambda);
    }

    #[test]
    fn box_cox_refuses_bad_input() {
        let model = table4().fit(ModelOrder::Quadratic).expect("fit");
        let shifted = BoxCoxOptions { shift: -45.0, ..BoxCoxOptions::default() };
        let err = model.box_cox(&shifted).expect_err("non-positive");
        assert!(err.to_string().contains("positive"), "{err}");
        let narrow = BoxCoxOptions { points: 2, ..BoxCoxOptions::default() };
        assert!(model.box_cox(&narrow).is_err());
        let level = BoxCoxOptions { confidence: 1.0, ..BoxCoxOptions::default() };
        assert!(model.box_cox(&level).is_err());
    }
}
