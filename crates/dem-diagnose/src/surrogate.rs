//! Response surfaces of one observable at one condition, over a model's coded parameters.
//!
//! A surrogate is a polynomial of total degree ≤ 2 in the coded factors (intercept, linear
//! terms, two-factor interactions, and squares of the factors designed on three levels), fitted by
//! least squares with dem-stats' QR core ([`dem_stats::LeastSquares`]). Its prediction variance
//! at `x` is `xᵀ(XᵀX)⁻¹x · σ²`, with σ² the larger of the simulations' pooled repeat variance
//! (pure error, passed in) and the fit's own residual mean square when it has at least two
//! residual degrees of freedom (lack of fit then shows up as a wider band, not a false precision).
//! The runs are taken as independent (see [`crate::analysis`] on why the shared design seeds
//! are no common random numbers). With the pure error given, a saturated design (as many runs as
//! terms) is enough.

use crate::error::{Result, bail};
use dem_stats::LeastSquares;
use faer::Mat;

/// A fitted surrogate.
#[derive(Clone, Debug)]
pub struct Surrogate {
    /// Exponents of each term, per factor.
    terms: Vec<Vec<u8>>,
    beta: Vec<f64>,
    lsq: LeastSquares,
    sigma2: f64,
}

fn terms_for(degrees: &[usize]) -> Vec<Vec<u8>> {
    let k = degrees.len();
    let mut terms = vec![vec![0u8; k]];
    for i in 0..k {
        if degrees[i] >= 1 {
            let mut t = vec![0u8; k];
            t[i] = 1;
            terms.push(t);
        }
    }
    for i in 0..k {
        for j in i + 1..k {
            if degrees[i] >= 1 && degrees[j] >= 1 {
                let mut t = vec![0u8; k];
                t[i] = 1;
                t[j] = 1;
                terms.push(t);
            }
        }
    }
    for i in 0..k {
        if degrees[i] >= 2 {
            let mut t = vec![0u8; k];
            t[i] = 2;
            terms.push(t);
        }
    }
    terms
}

/// The value of one term (the exponent of each factor) at `x`.
fn term(t: &[u8], x: &[f64]) -> f64 {
    t.iter().zip(x).map(|(&e, &v)| v.powi(i32::from(e))).product()
}

fn row(terms: &[Vec<u8>], x: &[f64], out: &mut Vec<f64>) {
    out.clear();
    out.extend(terms.iter().map(|t| term(t, x)));
}

impl Surrogate {
    /// Fits `y` at coded `points` with a polynomial whose degree in factor `i` is at most
    /// `degrees[i]` (levels − 1), total degree ≤ 2. `noise_variance` is the pure-error variance
    /// of one simulation. Needs more runs than terms, or as many when the pure error is known.
    pub fn fit(
        points: &[Vec<f64>],
        y: &[f64],
        degrees: &[usize],
        noise_variance: f64,
    ) -> Result<Self> {
        let terms = terms_for(degrees);
        let (n, p) = (points.len(), terms.len());
        if y.len() != n {
            bail!("{} responses for {n} runs", y.len());
        }
        if n < p || (n == p && noise_variance <= 0.0) {
            bail!("a surrogate with {p} terms needs more than {p} runs, got {n}");
        }
        if let Some(bad) = points.iter().find(|x| x.len() != degrees.len()) {
            bail!("a run has {} factors, the surrogate {}", bad.len(), degrees.len());
        }
        if y.iter().chain(points.iter().flatten()).any(|v| !v.is_finite()) {
            bail!("a run's response or setting is not finite");
        }
        let mut buffer = Vec::with_capacity(p);
        let mut x = Mat::<f64>::zeros(n, p);
        for (i, point) in points.iter().enumerate() {
            row(&terms, point, &mut buffer);
            for (j, v) in buffer.iter().enumerate() {
                x[(i, j)] = *v;
            }
        }
        let Ok(lsq) = LeastSquares::new(x.as_ref()) else {
            bail!("the design cannot separate the surrogate's {p} terms (rank deficient)");
        };
        let mut beta = vec![0.0; p];
        lsq.solve_into(y, &mut beta);
        let mut ss = 0.0;
        for (point, &yi) in points.iter().zip(y) {
            row(&terms, point, &mut buffer);
            let fit: f64 = buffer.iter().zip(&beta).map(|(a, b)| a * b).sum();
            ss += (yi - fit).powi(2);
        }
        let df = n - p;
        let residual_ms = (df >= 2).then(|| ss / df as f64);
        let sigma2 = noise_variance.max(residual_ms.unwrap_or(0.0));
        Ok(Self { terms, beta, lsq, sigma2 })
    }

    /// Prediction (mean, variance of the mean) at coded `x`.
    pub fn predict(&self, x: &[f64]) -> (f64, f64) {
        let mut buffer = Vec::with_capacity(self.terms.len());
        row(&self.terms, x, &mut buffer);
        let mean = buffer.iter().zip(&self.beta).map(|(a, b)| a * b).sum();
        (mean, self.lsq.variance_factor(&buffer) * self.sigma2)
    }

    /// The prediction's mean alone, without allocating: what a fit's objective needs (the same
    /// bits as [`Surrogate::predict`]'s mean).
    pub fn predict_mean(&self, x: &[f64]) -> f64 {
        self.terms.iter().map(|t| term(t, x)).zip(&self.beta).map(|(a, b)| a * b).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mock::TestResult;

    #[test]
    fn an_exact_quadratic_is_recovered_with_its_variance() -> TestResult<()> {
        let mut points = Vec::new();
        let mut y = Vec::new();
        for a in [-1.0, 0.0, 1.0] {
            for b in [-1.0, 1.0] {
                points.push(vec![a, b]);
                y.push(2.0 + a - 0.5 * b + 0.25 * a * b + 0.75 * a * a);
            }
        }
        points.push(vec![0.0, -1.0]);
        y.push(2.5);
        let s = Surrogate::fit(&points, &y, &[2, 1], 0.01)?;
        let (m, v) = s.predict(&[0.5, 0.2]);
        assert!((m - (2.0 + 0.5 - 0.1 + 0.025 + 0.1875)).abs() < 1e-12, "{m}");
        assert_eq!(s.predict_mean(&[0.5, 0.2]).to_bits(), m.to_bits());
        assert!(v > 0.0 && v < 0.01, "{v}");
        // Only two levels of b: a b² term is not part of the model, and asking for it fails.
        assert!(Surrogate::fit(&points, &y, &[2, 2], 0.01).is_err());
        Ok(())
    }

    #[test]
    fn a_saturated_design_needs_the_pure_error() -> TestResult<()> {
        let points = vec![vec![-1.0], vec![0.0], vec![1.0]];
        let y = vec![1.0, 2.0, 4.0];
        assert!(Surrogate::fit(&points, &y, &[2], 0.0).is_err());
        let s = Surrogate::fit(&points, &y, &[2], 0.01)?;
        let (m, v) = s.predict(&[0.0]);
        // Saturated: the fit passes through every run, and a run's variance is the pure error.
        assert!((m - 2.0).abs() < 1e-12 && (v - 0.01).abs() < 1e-12, "{m} {v}");
        Ok(())
    }
}
