//! The models as the fit sees them: one model of the plan ([`Single`]), one held at its origin
//! ([`AtOrigin`]), two effects together ([`Additive`]), and the observations they are fitted to
//! ([`targets`]).

use std::collections::BTreeMap;

use crate::error::bail;
use crate::fit::{Model, Target};
use crate::pipeline::{Plan, Setup};
use crate::surfaces::Surfaces;
use dem_calibrate::observations::{Observable, Observations};

/// One model of the plan as the fit sees it.
pub(crate) struct Single<'a> {
    surfaces: &'a Surfaces,
    model: usize,
    parameters: usize,
    penalty: usize,
    origin: Vec<f64>,
}

impl<'a> Single<'a> {
    /// Model `model` of the plan.
    pub(crate) fn new(setup: &Setup, plan: &Plan, surfaces: &'a Surfaces, model: usize) -> Self {
        let m = &plan.models[model];
        Self {
            surfaces,
            model,
            parameters: m.factors(setup),
            penalty: m.penalty(setup),
            origin: m.origin(setup),
        }
    }
}

impl Model for Single<'_> {
    fn parameters(&self) -> usize {
        self.parameters
    }
    fn penalty(&self) -> usize {
        self.penalty
    }
    fn predict(&self, condition: usize, observable: Observable, x: &[f64]) -> Option<(f64, f64)> {
        self.surfaces.fits.get(condition)?.get(self.model)?.get(&observable).map(|s| s.predict(x))
    }
    fn predict_mean(&self, condition: usize, observable: Observable, x: &[f64]) -> Option<f64> {
        let surrogate = self.surfaces.fits.get(condition)?.get(self.model)?.get(&observable)?;
        Some(surrogate.predict_mean(x))
    }
    fn origin(&self) -> Vec<f64> {
        self.origin.clone()
    }
}

/// A model held at its origin (no parameter fitted): the null model at the calibrated optimum,
/// the "before" of effects whose designs hold the calibrated parameters there.
pub(crate) struct AtOrigin<'a>(pub &'a Single<'a>);

impl Model for AtOrigin<'_> {
    fn parameters(&self) -> usize {
        0
    }
    fn penalty(&self) -> usize {
        0
    }
    fn predict(&self, condition: usize, observable: Observable, _: &[f64]) -> Option<(f64, f64)> {
        self.0.predict(condition, observable, &self.0.origin)
    }
    fn origin(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// Two effects together, assuming their changes add (no interaction between them):
/// f₁₂(θ, φ₁, φ₂) = f₁(θ, φ₁) + f₂(θ, φ₂) − f₀(θ), variances added.
pub(crate) struct Additive<'a> {
    surfaces: &'a Surfaces,
    models: [usize; 2],
    /// For each part, the indices of its factors in the combined vector.
    maps: [Vec<usize>; 2],
    /// The null model's factors in the combined vector (`None`: held at the optimum).
    null_map: Vec<Option<usize>>,
    null_origin: Vec<f64>,
    origin: Vec<f64>,
    penalty: usize,
}

impl<'a> Additive<'a> {
    /// Models `a` and `b` of the plan together.
    pub(crate) fn new(
        setup: &Setup,
        plan: &Plan,
        surfaces: &'a Surfaces,
        a: usize,
        b: usize,
    ) -> Self {
        let names_a = plan.models[a].factor_names(setup);
        let names_b = plan.models[b].factor_names(setup);
        let mut names = names_a.clone();
        let mut origin = plan.models[a].origin(setup);
        let ob = plan.models[b].origin(setup);
        for (n, o) in names_b.iter().zip(&ob) {
            if !names.contains(n) {
                names.push(n.clone());
                origin.push(*o);
            }
        }
        let map = |list: &[String]| -> Vec<usize> {
            list.iter().filter_map(|n| names.iter().position(|m| m == n)).collect()
        };
        let null_names = plan.models[0].factor_names(setup);
        let null_map = null_names.iter().map(|n| names.iter().position(|m| m == n)).collect();
        let penalty = plan.models[a].penalty(setup) + plan.models[b].penalty(setup)
            - if plan.models[a].calibrated && plan.models[b].calibrated {
                setup.free.len()
            } else {
                0
            };
        Self {
            surfaces,
            models: [a, b],
            maps: [map(&names_a), map(&names_b)],
            null_map,
            null_origin: plan.models[0].origin(setup),
            origin,
            penalty,
        }
    }
}

impl Model for Additive<'_> {
    fn parameters(&self) -> usize {
        self.origin.len()
    }
    fn penalty(&self) -> usize {
        self.penalty
    }
    fn predict(&self, condition: usize, observable: Observable, x: &[f64]) -> Option<(f64, f64)> {
        let fits = self.surfaces.fits.get(condition)?;
        let mut mean = 0.0;
        let mut var = 0.0;
        for (m, map) in self.models.iter().zip(&self.maps) {
            let xs: Vec<f64> = map.iter().map(|&i| x[i]).collect();
            let (a, v) = fits.get(*m)?.get(&observable)?.predict(&xs);
            mean += a;
            var += v;
        }
        let xn: Vec<f64> = self
            .null_map
            .iter()
            .zip(&self.null_origin)
            .map(|(i, o)| i.map_or(*o, |i| x[i]))
            .collect();
        let (a, v) = fits.first()?.get(&observable)?.predict(&xn);
        Some((mean - a, var + v))
    }
    fn origin(&self) -> Vec<f64> {
        self.origin.clone()
    }
}

/// The fitted targets of a set of observations against a plan's conditions.
pub(crate) fn targets(
    plan: &Plan,
    surfaces: &Surfaces,
    obs: &Observations,
) -> crate::Result<Vec<Target>> {
    let mut pooled: BTreeMap<Observable, (f64, usize)> = BTreeMap::new();
    for c in &obs.conditions {
        for (o, v) in &c.values {
            if let Some(sd) = v.sd {
                let e = pooled.entry(*o).or_insert((0.0, 0));
                e.0 += sd * sd * (v.n - 1) as f64;
                e.1 += v.n - 1;
            }
        }
    }
    let mut out = Vec::new();
    for c in &obs.conditions {
        let Some(index) = plan.conditions.iter().position(|p| p.name == c.name) else {
            bail!("condition `{}` is not in the plan", c.name);
        };
        for (o, v) in &c.values {
            // The physical repeat scatter cannot be below the piles' own stochastic scatter
            // (the same process, plus measurement noise): a few repeats that happen to agree
            // must not make the observation look more precise than a pile can be.
            let simulated = surfaces.stochastic_sd(*o).unwrap_or(0.0);
            let s = match pooled.get(o) {
                Some((ss, df)) if *df > 0 => (ss / *df as f64).sqrt().max(simulated),
                _ => simulated,
            };
            let sigma = (s * s / v.n as f64 + v.systematic * v.systematic).sqrt();
            if sigma.is_nan() || sigma <= 0.0 {
                bail!(
                    "condition `{}`, {}: no uncertainty can be given to it (one repeat, no scatter \
                     anywhere, no instrument uncertainty)",
                    c.name,
                    o.name()
                );
            }
            out.push(Target { condition: index, observable: *o, value: v.mean, sigma });
        }
    }
    Ok(out)
}
