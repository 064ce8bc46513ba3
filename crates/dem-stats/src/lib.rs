//! Design of experiments for calibration: central composite designs, response-surface models,
//! ANOVA as Design-Expert reports it, and desirability optimisation.
//!
//! The pieces, each documented with its equations in its module:
//! - [`design`]: central composite designs for 2–6 factors (rotatable, orthogonal, face-centred
//!   or given α), standard order and a seeded run order;
//! - [`coding`]: coded ↔ actual units and factor letters;
//! - [`table`]: a tiny numeric CSV reader whose errors name line, row and column;
//! - [`terms`] and [`lsq`]: the allocation-light core — model terms, the model matrix, and a
//!   faer QR factorisation that solves, gives leverages and prediction variances;
//! - [`model`]: data sets and fitted models — coefficients with SE, t, p; Type III ANOVA with
//!   lack of fit and pure error; R², adjusted and predicted R², C.V., adequate precision;
//!   prediction with confidence and prediction intervals; coded and actual equations;
//! - [`summary`]: Design-Expert's fit summary (sequential SS, lack-of-fit tests, model
//!   statistics) and the model order it suggests;
//! - [`optimize`]: Derringer–Suich desirability with multistart bounded Nelder–Mead;
//! - [`effects`]: data for one-factor effect curves and two-factor response surfaces;
//! - [`diagnostics`]: studentized residuals, Cook's distance, DFFITS, normal probability
//!   positions and the Box–Cox plot.
//!
//! ```
//! use dem_stats::{CcdSpec, Dataset, ModelOrder};
//! let design = CcdSpec::rotatable(2).build()?;
//! // A response that is an exact quadratic in the coded factors.
//! let y: Vec<f64> = design.points().map(|x| 3.0 + x[0] - 2.0 * x[0] * x[1] + x[1] * x[1]).collect();
//! let data = Dataset::new(vec!["a".into(), "b".into()], "y", design.points_row_major().to_vec(), y)?;
//! let model = data.fit(ModelOrder::Quadratic)?;
//! assert!((model.coefficient("AB").map_or(0.0, |c| c.estimate) + 2.0).abs() < 1e-12);
//! # Ok::<(), dem_stats::StatsError>(())
//! ```

pub mod coding;
pub mod design;
pub mod diagnostics;
pub mod effects;
pub mod error;
pub mod lsq;
pub mod model;
pub mod optimize;
pub mod summary;
pub mod table;
pub mod terms;

pub use coding::{FactorRange, factor_letter, parse_assignments};
pub use design::{AxialDistance, CcdSpec, CentralComposite, PointType, default_centre_points};
pub use diagnostics::{BoxCox, BoxCoxOptions, NormalPoint, RunDiagnostics, normal_probability};
pub use effects::{CurvePoint, Surface};
pub use error::{CellProblem, Result, StatsError};
pub use lsq::LeastSquares;
pub use model::{AnovaRow, Coefficient, Dataset, Equation, FitStatistics, FittedModel, Prediction};
pub use optimize::{
    Goal, NelderMeadOptions, Optimization, OptimizeOptions, ResponseGoal, ResponseOutcome,
    SearchBox, Solution, Warning,
};
pub use summary::{FitSummary, LackOfFitRow, ModelSummaryRow, SequentialRow};
pub use table::Table;
pub use terms::{ModelOrder, Term};
