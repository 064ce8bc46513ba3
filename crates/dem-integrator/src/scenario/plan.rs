//! What a scenario's world will step with, without running it: the time-step plan and the
//! run's cost.

use dem_contact::{ContactLaw, LawVisitor};
use serde::Serialize;

use super::build::build;
use super::load::LoadedScenario;
use super::run::describe;
use crate::EngineError;

/// What a scenario's world will step with, without running it (`cargo xtask run --check`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TimeStepPlan {
    /// The law, as dispatched.
    pub law: String,
    /// The time step (s).
    pub time_step: f64,
    /// The smallest critical step (s).
    pub critical_time_step: f64,
    /// The material pair that sets it.
    pub critical_pair: String,
    /// Per template: name, spheres, mass and contact mass at its smallest scale (kg).
    pub templates: Vec<TemplatePlan>,
    /// What the run costs at most, in steps and spheres.
    pub cost: RunCost,
}

/// The size of a run, for an estimate of its wall time: at most `max_steps` steps with at most
/// `spheres` spheres. The product over-counts a pour, whose spheres arrive over its fill and
/// which may settle before `max_time`; it is the bound a user budgets with.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunCost {
    /// Steps to `max_time`.
    pub max_steps: u64,
    /// Spheres once every body is inserted: the factory's count times the mean spheres per body,
    /// weighted by the types' ratios.
    pub spheres: f64,
    /// `max_steps × spheres`.
    pub sphere_steps: f64,
}

/// One template's part of a [`TimeStepPlan`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TemplatePlan {
    /// Template name.
    pub name: String,
    /// Number of spheres.
    pub spheres: usize,
    /// Body mass at the smallest scale (kg).
    pub mass: f64,
    /// Contact mass at the smallest scale (kg): what sets the critical step.
    pub contact_mass: f64,
}

/// Builds a scenario's world and reports its time step and what sets it.
///
/// # Errors
/// As [`build`].
pub fn time_step_plan(loaded: &LoadedScenario) -> Result<TimeStepPlan, EngineError> {
    struct PlanVisitor<'a>(&'a LoadedScenario);
    impl LawVisitor for PlanVisitor<'_> {
        type Output = Result<TimeStepPlan, EngineError>;
        fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
            let (world, _, _) = build(law, self.0)?;
            let templates = world
                .templates()
                .iter()
                .map(|t| {
                    let s3 = t.min_scale.powi(3);
                    TemplatePlan {
                        name: t.name.clone(),
                        spheres: t.spheres.len(),
                        mass: t.mass * s3,
                        contact_mass: t.contact_mass() * s3,
                    }
                })
                .collect();
            let factory = &self.0.scenario.factory;
            let spheres_of = |name: &str| {
                world.templates().iter().find(|t| t.name == name).map_or(0, |t| t.spheres.len())
            };
            let ratios: f64 = factory.types.iter().map(|t| t.ratio).sum();
            let per_body = if ratios > 0.0 {
                factory.types.iter().map(|t| t.ratio * spheres_of(&t.template) as f64).sum::<f64>()
                    / ratios
            } else {
                0.0
            };
            let max_steps = (self.0.scenario.time.max_time / world.time_step()).ceil() as u64;
            let spheres = factory.count as f64 * per_body;
            Ok(TimeStepPlan {
                law: describe(&self.0.scenario.law),
                cost: RunCost { max_steps, spheres, sphere_steps: max_steps as f64 * spheres },
                time_step: world.time_step(),
                critical_time_step: world.critical_time_step(),
                critical_pair: world.critical_pair().to_owned(),
                templates,
            })
        }
    }
    loaded
        .scenario
        .law
        .dispatch(PlanVisitor(loaded))
        .map_err(|e| loaded.error_at("law", format!("law: {e}")))?
}
