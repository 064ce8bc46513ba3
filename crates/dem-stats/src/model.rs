//! Response-surface data sets and fitted polynomial models with Design-Expert's ANOVA.
//!
//! A model of order p terms is fitted by QR ([`crate::lsq`]) in coded units. With n runs,
//! residuals e = y − ŷ and MS_res = SS_res/(n − p):
//! - coefficient standard errors SE(βⱼ) = √(MS_res · [(XᵀX)⁻¹]ⱼⱼ), t = βⱼ/SE, two-sided p from
//!   Student's t with n − p df; 95 % limits βⱼ ± t₀.₀₂₅ SE; VIF = [(XᵀX)⁻¹]ⱼⱼ · Σ(xⱼ − x̄ⱼ)²;
//! - Type III (partial) term sums of squares SSⱼ = βⱼ² / [(XᵀX)⁻¹]ⱼⱼ, the rise in SS_res when
//!   term j alone is dropped (Searle, *Linear Models*, §5.5); they need not add up to SS_model;
//! - SS_model = SS_total − SS_res (corrected), df p − 1; F = MS/MS_res, p from the F upper tail;
//! - pure error from replicated settings SS_PE = Σ (y − ȳ_cell)², df Σ(n_cell − 1); lack of fit
//!   SS_res − SS_PE, F_LOF = MS_LOF/MS_PE;
//! - R² = 1 − SS_res/SS_total; adjusted R² = 1 − (SS_res/(n − p))/(SS_total/(n − 1));
//!   PRESS = Σ (eᵢ/(1 − hᵢᵢ))², predicted R² = 1 − PRESS/SS_total;
//!   C.V. % = 100·√MS_res/ȳ; adequate precision = (max ŷ − min ŷ)/√(p·MS_res/n)
//!   (Design-Expert's definitions, `shared/reference/statistics.md`);
//! - prediction at x: ŷ = xᵀβ, SE_mean = √(MS_res·xᵀ(XᵀX)⁻¹x), SE_pred = √(MS_res(1 + xᵀ(XᵀX)⁻¹x)),
//!   intervals ŷ ± t_{1−α/2, n−p}·SE.
//!
//! Undefined quantities (an F ratio with zero error, PRESS with a leverage of one) are `None`,
//! never NaN.

use crate::coding::{FactorRange, MAX_FACTORS, factor_letter};
use crate::error::{Result, StatsError, require_finite};
use crate::lsq::LeastSquares;
use crate::table::Table;
use crate::terms::{ModelOrder, Term, model_matrix};
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

/// Two settings are replicates when every coded coordinate agrees within this (coded units are
/// O(1); actual→coded conversion of equal actual values gives bit-equal results, so any
/// tolerance above rounding works).
const REPLICATE_TOLERANCE: f64 = 1e-9;

/// A response-surface data set: factor settings in coded units and one response.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    factor_names: Vec<String>,
    response_name: String,
    /// Row-major coded settings, one row per run.
    points: Vec<f64>,
    response: Vec<f64>,
    ranges: Option<Vec<FactorRange>>,
}

impl Dataset {
    /// A data set from coded settings (row-major, `factor_names.len()` values per run).
    pub fn new(
        factor_names: Vec<String>,
        response_name: impl Into<String>,
        coded_points: Vec<f64>,
        response: Vec<f64>,
    ) -> Result<Self> {
        let k = factor_names.len();
        if k == 0 || k > MAX_FACTORS {
            return Err(StatsError::InvalidArgument(format!(
                "a data set needs 1 to {MAX_FACTORS} factors, got {k}"
            )));
        }
        if coded_points.len() != k * response.len() {
            return Err(StatsError::DimensionMismatch {
                what: format!("factor values for {} runs of {k} factors", response.len()),
                expected: k * response.len(),
                found: coded_points.len(),
            });
        }
        for (run, point) in coded_points.chunks_exact(k).enumerate() {
            for (name, &value) in factor_names.iter().zip(point) {
                require_finite(&format!("run {}, factor {name:?}", run + 1), value)?;
            }
        }
        for (run, &value) in response.iter().enumerate() {
            require_finite(&format!("run {}, response", run + 1), value)?;
        }
        Ok(Self {
            factor_names,
            response_name: response_name.into(),
            points: coded_points,
            response,
            ranges: None,
        })
    }

    /// A data set from actual settings, coded with one range per factor (the ±1 levels).
    pub fn from_actual(
        factor_names: Vec<String>,
        response_name: impl Into<String>,
        actual_points: Vec<f64>,
        response: Vec<f64>,
        ranges: Vec<FactorRange>,
    ) -> Result<Self> {
        if ranges.len() != factor_names.len() {
            return Err(StatsError::DimensionMismatch {
                what: "factor ranges".into(),
                expected: factor_names.len(),
                found: ranges.len(),
            });
        }
        let k = factor_names.len().max(1);
        let coded = actual_points
            .chunks(k)
            .flat_map(|point| point.iter().zip(&ranges).map(|(&x, r)| r.to_coded(x)))
            .collect();
        let mut data = Self::new(factor_names, response_name, coded, response)?;
        data.ranges = Some(ranges);
        Ok(data)
    }

    /// Picks factor and response columns from a table of coded values. Factors default to every
    /// column but the response; the response defaults to the last column.
    pub fn from_table(
        table: &Table,
        factors: Option<&[String]>,
        response: Option<&str>,
    ) -> Result<Self> {
        let columns = table.columns();
        let response_name = match response {
            Some(name) => name.to_owned(),
            None => columns
                .last()
                .cloned()
                .ok_or_else(|| StatsError::InvalidArgument("the table has no columns".into()))?,
        };
        let response_index = table.column_index(&response_name)?;
        let factor_names: Vec<String> = match factors {
            Some(names) => names.to_vec(),
            None => columns.iter().filter(|c| **c != response_name).cloned().collect(),
        };
        let mut factor_indices = Vec::with_capacity(factor_names.len());
        for name in &factor_names {
            let index = table.column_index(name)?;
            if index == response_index {
                return Err(StatsError::InvalidArgument(format!(
                    "column {name:?} cannot be both a factor and the response"
                )));
            }
            if factor_indices.contains(&index) {
                return Err(StatsError::InvalidArgument(format!(
                    "factor column {name:?} is listed twice"
                )));
            }
            factor_indices.push(index);
        }
        let mut points = Vec::with_capacity(table.len() * factor_names.len());
        let mut y = Vec::with_capacity(table.len());
        for row in table.rows() {
            points.extend(factor_indices.iter().filter_map(|&i| row.get(i).copied()));
            y.extend(row.get(response_index).copied());
        }
        Self::new(factor_names, response_name, points, y)
    }

    /// Treats the current factor values as actual units and codes them with `ranges`.
    pub fn coded_from_actual(self, ranges: Vec<FactorRange>) -> Result<Self> {
        Self::from_actual(self.factor_names, self.response_name, self.points, self.response, ranges)
    }

    /// The factor column names, in order (lettered A, B, …).
    pub fn factor_names(&self) -> &[String] {
        &self.factor_names
    }

    /// The response's name.
    pub fn response_name(&self) -> &str {
        &self.response_name
    }

    /// Number of factors.
    pub fn factors(&self) -> usize {
        self.factor_names.len()
    }

    /// Number of runs.
    pub fn runs(&self) -> usize {
        self.response.len()
    }

    /// Coded settings, row-major.
    pub fn coded_points(&self) -> &[f64] {
        &self.points
    }

    /// The response values.
    pub fn response(&self) -> &[f64] {
        &self.response
    }

    /// The factor ranges if the data came in actual units.
    pub fn ranges(&self) -> Option<&[FactorRange]> {
        self.ranges.as_deref()
    }

    /// The index of a factor named by its letter (`A`) or its column name (`a`).
    pub fn factor_index(&self, name: &str) -> Result<usize> {
        find_factor(&self.factor_names, name)
    }

    /// Fits a model of the given order.
    pub fn fit(&self, order: ModelOrder) -> Result<FittedModel> {
        FittedModel::fit(self, order)
    }
}

/// Finds a factor by letter (exact, upper case) or by column name.
pub(crate) fn find_factor(names: &[String], name: &str) -> Result<usize> {
    let trimmed = name.trim();
    if let Some(index) = names.iter().position(|n| n == trimmed) {
        return Ok(index);
    }
    if let Some(index) =
        (0..names.len()).find(|&i| factor_letter(i).is_ok_and(|letter| letter == trimmed))
    {
        return Ok(index);
    }
    let mut available: Vec<String> =
        (0..names.len()).filter_map(|i| factor_letter(i).ok().map(str::to_owned)).collect();
    available.extend(names.iter().cloned());
    Err(StatsError::UnknownFactor { name: trimmed.to_owned(), available })
}

/// One row of an ANOVA table.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AnovaRow {
    /// "Model", a term name, "Residual", "Lack of Fit", "Pure Error" or "Cor Total".
    pub source: String,
    /// Sum of squares.
    pub ss: f64,
    /// Degrees of freedom.
    pub df: usize,
    /// Mean square SS/df (0 when df = 0).
    pub ms: f64,
    /// F ratio, when it is defined.
    pub f: Option<f64>,
    /// Upper-tail p value of F, when F is defined.
    pub p: Option<f64>,
}

/// Fit statistics as Design-Expert reports them under the ANOVA.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FitStatistics {
    /// √MS_res.
    pub std_dev: f64,
    /// Mean response.
    pub mean: f64,
    /// 100·std_dev/mean; `None` when the mean is 0.
    pub cv_percent: Option<f64>,
    /// R².
    pub r2: f64,
    /// Adjusted R².
    pub adj_r2: f64,
    /// Predicted R²; `None` when PRESS is undefined.
    pub pred_r2: Option<f64>,
    /// PRESS; `None` when a run has leverage 1.
    pub press: Option<f64>,
    /// Adequate precision (signal to noise); `None` with zero residual error.
    pub adeq_precision: Option<f64>,
}

/// One coefficient with its inference.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Coefficient {
    /// Term name (`Intercept`, `A`, `AB`, `A^2`).
    pub term: String,
    /// Estimate in coded units.
    pub estimate: f64,
    /// Standard error.
    pub std_error: f64,
    /// t statistic; `None` with zero residual error.
    pub t: Option<f64>,
    /// Two-sided p value of t.
    pub p: Option<f64>,
    /// Lower 95 % confidence limit.
    pub ci_low: f64,
    /// Upper 95 % confidence limit.
    pub ci_high: f64,
    /// Variance inflation factor (`None` for the intercept).
    pub vif: Option<f64>,
}

/// A model equation: response = Σ coefficient · term.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Equation {
    /// The response's name.
    pub response: String,
    /// (term label, coefficient) pairs; the intercept's label is empty.
    pub terms: Vec<(String, f64)>,
}

impl std::fmt::Display for Equation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} =", self.response)?;
        for (label, coefficient) in &self.terms {
            let width = f.precision().unwrap_or(5);
            if label.is_empty() {
                write!(f, " {coefficient:+.width$}")?;
            } else {
                write!(f, " {coefficient:+.width$} * {label}")?;
            }
        }
        Ok(())
    }
}

/// A prediction with its confidence and prediction intervals.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Prediction {
    /// ŷ.
    pub mean: f64,
    /// Standard error of the mean response at the point.
    pub se_mean: f64,
    /// Confidence interval of the mean response.
    pub ci: (f64, f64),
    /// Standard error of a single new observation.
    pub se_pred: f64,
    /// Prediction interval of a single new observation.
    pub pi: (f64, f64),
}

/// A fitted polynomial response surface with its ANOVA.
#[derive(Debug, Clone)]
pub struct FittedModel {
    order: ModelOrder,
    terms: Vec<Term>,
    term_names: Vec<String>,
    factor_names: Vec<String>,
    response_name: String,
    ranges: Option<Vec<FactorRange>>,
    points: Vec<f64>,
    response: Vec<f64>,
    lsq: LeastSquares,
    beta: Vec<f64>,
    coefficients: Vec<Coefficient>,
    fitted: Vec<f64>,
    leverage: Vec<f64>,
    residual_ss: f64,
    residual_df: usize,
    total_ss: f64,
    pure_error: Option<(f64, usize)>,
    anova: Vec<AnovaRow>,
    statistics: FitStatistics,
}

/// Upper-tail p value of F(d1, d2) at `f`, `None` when undefined.
pub(crate) fn f_p_value(f: Option<f64>, d1: usize, d2: usize) -> Option<f64> {
    let f = f?;
    let distribution = FisherSnedecor::new(d1 as f64, d2 as f64).ok()?;
    let p = distribution.sf(f);
    p.is_finite().then_some(p.clamp(0.0, 1.0))
}

/// The F ratio MS/MS_error, `None` when it is undefined (no error df or zero error).
pub(crate) fn f_ratio(ms: f64, df: usize, ms_error: f64, df_error: usize) -> Option<f64> {
    let f = ms / ms_error;
    (df > 0 && df_error > 0 && ms_error > 0.0 && f.is_finite()).then_some(f)
}

/// Student's t quantile t_{1−α/2, df}; `None` when df = 0 or the level is outside (0, 1).
pub(crate) fn t_quantile(confidence: f64, df: usize) -> Option<f64> {
    if df == 0 || !(confidence > 0.0 && confidence < 1.0) {
        return None;
    }
    let t = StudentsT::new(0.0, 1.0, df as f64).ok()?.inverse_cdf(0.5 + 0.5 * confidence);
    t.is_finite().then_some(t)
}

/// Pure-error SS and df from replicated settings, `None` without replicates.
pub(crate) fn pure_error(points: &[f64], response: &[f64], factors: usize) -> Option<(f64, usize)> {
    let runs = response.len();
    let point = |i: usize| points.get(i * factors..(i + 1) * factors).unwrap_or(&[]);
    let same = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(a, b)| (a - b).abs() <= REPLICATE_TOLERANCE * (1.0 + a.abs().max(b.abs())))
    };
    // Each cell is (its first run, all its runs).
    let mut cells: Vec<(usize, Vec<usize>)> = Vec::new();
    for i in 0..runs {
        match cells.iter_mut().find(|(first, _)| same(point(*first), point(i))) {
            Some((_, members)) => members.push(i),
            None => cells.push((i, vec![i])),
        }
    }
    let mut ss = 0.0;
    let mut df = 0;
    for (_, members) in cells.iter().filter(|(_, m)| m.len() > 1) {
        let values: Vec<f64> = members.iter().filter_map(|&i| response.get(i).copied()).collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        ss += values.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
        df += values.len() - 1;
    }
    (df > 0).then_some((ss, df))
}

fn check_factor_columns(data: &Dataset) -> Result<()> {
    let k = data.factors();
    let column = |j: usize| data.points.iter().skip(j).step_by(k);
    for j in 0..k {
        let first = column(j).next().copied().unwrap_or(0.0);
        let spread = column(j).map(|v| (v - first).abs()).fold(0.0, f64::max);
        if spread <= REPLICATE_TOLERANCE * (1.0 + first.abs()) {
            return Err(StatsError::ConstantFactor {
                factor: factor_letter(j)?.to_owned(),
                column: data.factor_names[j].clone(),
                value: first,
            });
        }
        for i in 0..j {
            let same = column(i)
                .zip(column(j))
                .all(|(a, b)| (a - b).abs() <= REPLICATE_TOLERANCE * (1.0 + a.abs().max(b.abs())));
            if same {
                return Err(StatsError::DuplicateFactors {
                    first: factor_letter(i)?.to_owned(),
                    first_column: data.factor_names[i].clone(),
                    second: factor_letter(j)?.to_owned(),
                    second_column: data.factor_names[j].clone(),
                });
            }
        }
    }
    Ok(())
}

impl FittedModel {
    /// Fits `order` to `data` by QR and computes its ANOVA and fit statistics.
    pub fn fit(data: &Dataset, order: ModelOrder) -> Result<Self> {
        let k = data.factors();
        let n = data.runs();
        let terms = order.terms(k);
        let p = terms.len();
        if n < p + 1 {
            return Err(StatsError::TooFewRuns {
                model: order.name().to_owned(),
                terms: p,
                needed: p + 1,
                runs: n,
            });
        }
        let y = &data.response;
        let mean = y.iter().sum::<f64>() / n as f64;
        let total_ss: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
        let scale = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        // A response whose spread is at rounding level of its size carries no information.
        if total_ss <= (1e-12 * scale).powi(2) * n as f64 {
            return Err(StatsError::ConstantResponse {
                response: data.response_name.clone(),
                value: y.first().copied().unwrap_or(0.0),
            });
        }
        if order >= ModelOrder::Linear {
            check_factor_columns(data)?;
        }
        let term_names = terms.iter().map(Term::name).collect::<Result<Vec<_>>>()?;
        let x = model_matrix(&terms, &data.points, k);
        let lsq =
            LeastSquares::new(x.as_ref()).map_err(|deficiency| StatsError::SingularDesign {
                model: order.name().to_owned(),
                term: term_names.get(deficiency.column).cloned().unwrap_or_default(),
            })?;
        let mut beta = vec![0.0; p];
        lsq.solve_into(y, &mut beta);
        let mut leverage = vec![0.0; n];
        lsq.leverage_into(&mut leverage);
        let mut row = vec![0.0; p];
        let fitted: Vec<f64> = data
            .points
            .chunks_exact(k)
            .map(|point| {
                crate::terms::fill_model_row(&terms, point, &mut row);
                row.iter().zip(&beta).map(|(a, b)| a * b).sum()
            })
            .collect();
        let residual_ss: f64 = y.iter().zip(&fitted).map(|(a, b)| (a - b).powi(2)).sum();
        let residual_df = n - p;
        let ms_res = residual_ss / residual_df as f64;
        let t_critical = t_quantile(0.95, residual_df).unwrap_or(0.0);

        let mut coefficients = Vec::with_capacity(p);
        let mut term_rows = Vec::with_capacity(p.saturating_sub(1));
        for (j, (name, &estimate)) in term_names.iter().zip(&beta).enumerate() {
            let c_jj = lsq.inverse_gram_diagonal(j);
            let std_error = (ms_res * c_jj).sqrt();
            let t = (std_error > 0.0).then(|| estimate / std_error).filter(|t| t.is_finite());
            let p_value = t.and_then(|t| {
                let dist = StudentsT::new(0.0, 1.0, residual_df as f64).ok()?;
                let p = 2.0 * dist.sf(t.abs());
                p.is_finite().then_some(p.clamp(0.0, 1.0))
            });
            let vif = (j > 0).then(|| {
                let values: Vec<f64> = x.col(j).iter().copied().collect();
                let column_mean = values.iter().sum::<f64>() / n as f64;
                c_jj * values.iter().map(|v| (v - column_mean).powi(2)).sum::<f64>()
            });
            coefficients.push(Coefficient {
                term: name.clone(),
                estimate,
                std_error,
                t,
                p: p_value,
                ci_low: estimate - t_critical * std_error,
                ci_high: estimate + t_critical * std_error,
                vif,
            });
            if j > 0 {
                let ss = estimate * estimate / c_jj;
                let f = f_ratio(ss, 1, ms_res, residual_df);
                term_rows.push(AnovaRow {
                    source: name.clone(),
                    ss,
                    df: 1,
                    ms: ss,
                    f,
                    p: f_p_value(f, 1, residual_df),
                });
            }
        }

        let model_ss = (total_ss - residual_ss).max(0.0);
        let model_df = p - 1;
        let model_ms = if model_df > 0 { model_ss / model_df as f64 } else { 0.0 };
        let model_f = f_ratio(model_ms, model_df, ms_res, residual_df);
        let mut anova = vec![AnovaRow {
            source: "Model".into(),
            ss: model_ss,
            df: model_df,
            ms: model_ms,
            f: model_f,
            p: f_p_value(model_f, model_df, residual_df),
        }];
        anova.extend(term_rows);
        anova.push(AnovaRow {
            source: "Residual".into(),
            ss: residual_ss,
            df: residual_df,
            ms: ms_res,
            f: None,
            p: None,
        });
        let pure = pure_error(&data.points, y, k);
        if let Some((pe_ss, pe_df)) = pure
            && residual_df > pe_df
        {
            let lof_ss = (residual_ss - pe_ss).max(0.0);
            let lof_df = residual_df - pe_df;
            let lof_ms = lof_ss / lof_df as f64;
            let pe_ms = pe_ss / pe_df as f64;
            let lof_f = f_ratio(lof_ms, lof_df, pe_ms, pe_df);
            anova.push(AnovaRow {
                source: "Lack of Fit".into(),
                ss: lof_ss,
                df: lof_df,
                ms: lof_ms,
                f: lof_f,
                p: f_p_value(lof_f, lof_df, pe_df),
            });
            anova.push(AnovaRow {
                source: "Pure Error".into(),
                ss: pe_ss,
                df: pe_df,
                ms: pe_ms,
                f: None,
                p: None,
            });
        }
        anova.push(AnovaRow {
            source: "Cor Total".into(),
            ss: total_ss,
            df: n - 1,
            ms: total_ss / (n - 1) as f64,
            f: None,
            p: None,
        });

        let press = leverage
            .iter()
            .zip(y.iter().zip(&fitted))
            .map(|(&h, (&yi, &fi))| {
                let denominator = 1.0 - h;
                (denominator > 1e-10).then(|| ((yi - fi) / denominator).powi(2))
            })
            .sum::<Option<f64>>();
        let std_dev = ms_res.sqrt();
        let fitted_range = fitted.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v))
            - fitted.iter().fold(f64::INFINITY, |m, v| m.min(*v));
        let adeq = fitted_range / (p as f64 * ms_res / n as f64).sqrt();
        let cv = 100.0 * std_dev / mean;
        let statistics = FitStatistics {
            std_dev,
            mean,
            cv_percent: cv.is_finite().then_some(cv),
            r2: 1.0 - residual_ss / total_ss,
            adj_r2: 1.0 - ms_res / (total_ss / (n - 1) as f64),
            pred_r2: press.map(|press| 1.0 - press / total_ss),
            press,
            adeq_precision: (ms_res > 0.0 && adeq.is_finite()).then_some(adeq),
        };
        Ok(Self {
            order,
            terms,
            term_names,
            factor_names: data.factor_names.clone(),
            response_name: data.response_name.clone(),
            ranges: data.ranges.clone(),
            points: data.points.clone(),
            response: y.clone(),
            lsq,
            beta,
            coefficients,
            fitted,
            leverage,
            residual_ss,
            residual_df,
            total_ss,
            pure_error: pure,
            anova,
            statistics,
        })
    }

    /// The model order.
    pub fn order(&self) -> ModelOrder {
        self.order
    }

    /// The model terms.
    pub fn terms(&self) -> &[Term] {
        &self.terms
    }

    /// The term names, in order.
    pub fn term_names(&self) -> &[String] {
        &self.term_names
    }

    /// Number of factors.
    pub fn factors(&self) -> usize {
        self.factor_names.len()
    }

    /// Factor column names.
    pub fn factor_names(&self) -> &[String] {
        &self.factor_names
    }

    /// The response's name.
    pub fn response_name(&self) -> &str {
        &self.response_name
    }

    /// Factor ranges if the data came in actual units.
    pub fn ranges(&self) -> Option<&[FactorRange]> {
        self.ranges.as_deref()
    }

    /// Coded settings of the runs, row-major.
    pub fn coded_points(&self) -> &[f64] {
        &self.points
    }

    /// The observed responses.
    pub fn response(&self) -> &[f64] {
        &self.response
    }

    /// The index of a factor by letter or column name.
    pub fn factor_index(&self, name: &str) -> Result<usize> {
        find_factor(&self.factor_names, name)
    }

    /// Coefficient estimates in coded units, in term order.
    pub fn coefficient_values(&self) -> &[f64] {
        &self.beta
    }

    /// Coefficients with standard errors, t, p, 95 % limits and VIF.
    pub fn coefficients(&self) -> &[Coefficient] {
        &self.coefficients
    }

    /// The coefficient of a term by name (`A`, `AB`, `A^2`, `Intercept`).
    pub fn coefficient(&self, term: &str) -> Option<&Coefficient> {
        self.coefficients.iter().find(|c| c.term == term)
    }

    /// Fitted values at the runs.
    pub fn fitted(&self) -> &[f64] {
        &self.fitted
    }

    /// Hat-matrix diagonal (leverages) of the runs.
    pub fn leverage(&self) -> &[f64] {
        &self.leverage
    }

    /// Residual sum of squares and its degrees of freedom.
    pub fn residual(&self) -> (f64, usize) {
        (self.residual_ss, self.residual_df)
    }

    /// Corrected total sum of squares.
    pub fn total_ss(&self) -> f64 {
        self.total_ss
    }

    /// Pure-error SS and df when the data have replicates.
    pub fn pure_error(&self) -> Option<(f64, usize)> {
        self.pure_error
    }

    /// The ANOVA rows: Model, each term, Residual, Lack of Fit and Pure Error (with replicates),
    /// Cor Total.
    pub fn anova(&self) -> &[AnovaRow] {
        &self.anova
    }

    /// One ANOVA row by source name.
    pub fn anova_row(&self, source: &str) -> Option<&AnovaRow> {
        self.anova.iter().find(|row| row.source == source)
    }

    /// Fit statistics (R², adjusted and predicted R², PRESS, C.V., adequate precision …).
    pub fn statistics(&self) -> &FitStatistics {
        &self.statistics
    }

    /// The least-squares factorisation (for prediction variances of the design).
    pub fn least_squares(&self) -> &LeastSquares {
        &self.lsq
    }

    /// ŷ at a coded point without checking its length (the hot path of optimisation and plots).
    #[inline]
    pub(crate) fn predict_unchecked(&self, coded: &[f64]) -> f64 {
        self.terms.iter().zip(&self.beta).map(|(term, b)| b * term.value(coded)).sum()
    }

    fn check_point(&self, coded: &[f64]) -> Result<()> {
        if coded.len() != self.factors() {
            return Err(StatsError::DimensionMismatch {
                what: "coordinates of the point".into(),
                expected: self.factors(),
                found: coded.len(),
            });
        }
        for (name, &value) in self.factor_names.iter().zip(coded) {
            require_finite(&format!("factor {name:?} of the point"), value)?;
        }
        Ok(())
    }

    /// ŷ at a coded point.
    pub fn predict(&self, coded: &[f64]) -> Result<f64> {
        self.check_point(coded)?;
        Ok(self.predict_unchecked(coded))
    }

    /// ŷ at a point in actual units (needs the model's ranges).
    pub fn predict_actual(&self, actual: &[f64]) -> Result<f64> {
        let coded = self.to_coded(actual)?;
        self.predict(&coded)
    }

    /// Converts a point in actual units to coded units with the model's ranges.
    pub fn to_coded(&self, actual: &[f64]) -> Result<Vec<f64>> {
        let ranges = self.ranges.as_deref().ok_or_else(|| {
            StatsError::InvalidArgument(
                "the model was fitted in coded units: it has no factor ranges".into(),
            )
        })?;
        if actual.len() != ranges.len() {
            return Err(StatsError::DimensionMismatch {
                what: "coordinates of the point".into(),
                expected: ranges.len(),
                found: actual.len(),
            });
        }
        Ok(actual.iter().zip(ranges).map(|(&x, r)| r.to_coded(x)).collect())
    }

    /// The prediction variance factor xᵀ(XᵀX)⁻¹x at a coded point (in units of σ²).
    pub fn variance_factor(&self, coded: &[f64]) -> Result<f64> {
        self.check_point(coded)?;
        let row: Vec<f64> = self.terms.iter().map(|t| t.value(coded)).collect();
        Ok(self.lsq.variance_factor(&row))
    }

    /// ŷ with confidence and prediction intervals at a coded point (`confidence` e.g. 0.95).
    pub fn predict_with_intervals(&self, coded: &[f64], confidence: f64) -> Result<Prediction> {
        let mean = self.predict(coded)?;
        let t = t_quantile(confidence, self.residual_df).ok_or_else(|| {
            StatsError::InvalidArgument(format!(
                "confidence level must lie strictly between 0 and 1, got {confidence}"
            ))
        })?;
        let ms_res = self.residual_ss / self.residual_df as f64;
        let factor = self.variance_factor(coded)?;
        let se_mean = (ms_res * factor).sqrt();
        let se_pred = (ms_res * (1.0 + factor)).sqrt();
        Ok(Prediction {
            mean,
            se_mean,
            ci: (mean - t * se_mean, mean + t * se_mean),
            se_pred,
            pi: (mean - t * se_pred, mean + t * se_pred),
        })
    }

    /// The equation in coded factors (letters A, B, …).
    pub fn coded_equation(&self) -> Equation {
        Equation {
            response: self.response_name.clone(),
            terms: self
                .term_names
                .iter()
                .zip(&self.beta)
                .map(|(name, &b)| {
                    let label = if name == "Intercept" { String::new() } else { name.clone() };
                    (label, b)
                })
                .collect(),
        }
    }

    /// The equation in actual units with the model's own ranges, if it has them.
    pub fn actual_equation(&self) -> Option<Equation> {
        self.ranges.as_deref().and_then(|r| self.actual_equation_for(r).ok())
    }

    /// The equation in actual units for given ranges (one per factor), found by substituting
    /// xᵢ = (Xᵢ − mᵢ)/hᵢ and collecting terms:
    /// - Xᵢ²: βᵢᵢ/hᵢ²; XᵢXⱼ: βᵢⱼ/(hᵢhⱼ);
    /// - Xᵢ: βᵢ/hᵢ − 2βᵢᵢmᵢ/hᵢ² − Σ_{j≠i} βᵢⱼmⱼ/(hᵢhⱼ);
    /// - constant: β₀ − Σβᵢmᵢ/hᵢ + Σβᵢᵢmᵢ²/hᵢ² + Σ_{i<j} βᵢⱼmᵢmⱼ/(hᵢhⱼ).
    pub fn actual_equation_for(&self, ranges: &[FactorRange]) -> Result<Equation> {
        if ranges.len() != self.factors() {
            return Err(StatsError::DimensionMismatch {
                what: "factor ranges".into(),
                expected: self.factors(),
                found: ranges.len(),
            });
        }
        let m: Vec<f64> = ranges.iter().map(FactorRange::centre).collect();
        let h: Vec<f64> = ranges.iter().map(FactorRange::half_range).collect();
        let mut actual = vec![0.0; self.terms.len()];
        let position = |wanted: Term| self.terms.iter().position(|t| *t == wanted);
        for (term, &b) in self.terms.iter().zip(&self.beta) {
            match *term {
                Term::Intercept => {
                    if let Some(slot) = actual.get_mut(0) {
                        *slot += b;
                    }
                }
                Term::Linear(i) => {
                    if let Some(slot) = position(*term).and_then(|p| actual.get_mut(p)) {
                        *slot += b / h[i];
                    }
                    actual[0] -= b * m[i] / h[i];
                }
                Term::Interaction(i, j) => {
                    let hij = h[i] * h[j];
                    if let Some(slot) = position(*term).and_then(|p| actual.get_mut(p)) {
                        *slot += b / hij;
                    }
                    if let Some(slot) = position(Term::Linear(i)).and_then(|p| actual.get_mut(p)) {
                        *slot -= b * m[j] / hij;
                    }
                    if let Some(slot) = position(Term::Linear(j)).and_then(|p| actual.get_mut(p)) {
                        *slot -= b * m[i] / hij;
                    }
                    actual[0] += b * m[i] * m[j] / hij;
                }
                Term::Square(i) => {
                    let hii = h[i] * h[i];
                    if let Some(slot) = position(*term).and_then(|p| actual.get_mut(p)) {
                        *slot += b / hii;
                    }
                    if let Some(slot) = position(Term::Linear(i)).and_then(|p| actual.get_mut(p)) {
                        *slot -= 2.0 * b * m[i] / hii;
                    }
                    actual[0] += b * m[i] * m[i] / hii;
                }
            }
        }
        let name = |i: usize| self.factor_names.get(i).cloned().unwrap_or_default();
        let terms = self
            .terms
            .iter()
            .zip(actual)
            .map(|(term, coefficient)| {
                let label = match *term {
                    Term::Intercept => String::new(),
                    Term::Linear(i) => name(i),
                    Term::Interaction(i, j) => format!("{} * {}", name(i), name(j)),
                    Term::Square(i) => format!("{}^2", name(i)),
                };
                (label, coefficient)
            })
            .collect();
        Ok(Equation { response: self.response_name.clone(), terms })
    }
}
