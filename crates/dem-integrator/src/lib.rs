//! The DEM engine: rigid clumps and spheres, walls, contact laws, neighbour search, time
//! integration, the particle factory, scenarios and the angle-of-repose test.
//!
//! # The step
//! [`World`] is generic over its contact law (`World<L: ContactLaw>`): the force loop is
//! monomorphised, with no dynamic dispatch per contact. One step of length `Δt` is velocity Verlet
//! for translation and the symplectic rotor splitting of [`rotation`] for clumps:
//!
//! 1. half kick `v ← v + F Δt/(2m)`, `L ← L + τ Δt/2` with the forces of the previous step;
//! 2. drift `x ← x + v Δt`, free rotation of each clump over `Δt`; spheres are placed from the
//!    pose (`xₛ = x + q oₛ`, `vₛ = v + ω × (xₛ − x)`);
//! 3. walls advance by their prescribed velocity; the neighbour list is rebuilt if any sphere moved
//!    more than half the skin since the last build (or a wall did);
//! 4. contact forces per pair and per sphere–wall contact, computed in parallel into buffers;
//! 5. the buffers are summed onto spheres and then onto bodies in a fixed order (pairs sorted by
//!    sphere index; see [`neighbour`]), with gravity and the optional global damping, and the
//!    second half kick completes the step.
//!
//! Within [`World::run`], step 5 of one step and steps 1–2 of the next are one pass over the
//! bodies (each body's operations in the same order, so the same bits as [`World::step`] after
//! [`World::step`]); a step that ends with a removal below the sink or an energy check, and the
//! run's last step, are finished on their own.
//!
//! Contact forces use the half-step velocities, as LIGGGHTS' `nve/sphere` and `multisphere` do.
//! No floating-point sum depends on how rayon splits work, so a run is bit-identical on any
//! number of threads.
//!
//! # Time step
//! The stable step is `safety_factor × min critical step`, the minimum taken over every pair of
//! materials present (particles and walls) with the smallest sphere radius and the smallest
//! *contact mass* of each material (see [`World::critical_time_step`]). The contact mass of a
//! template ([`ParticleTemplate::contact_mass`]) is what one contact of unit stiffness sees when
//! the body lies on a plane through every sphere that touches it at once, lever arms included:
//! the body's mass for a single sphere, about `m / N` for a row or a sheet of `N` spheres. Using
//! the whole clump mass instead (revision 1) made the step `√N` too long for multi-sphere clumps,
//! and their piles depended on the step (VALIDATION E18). The default safety factor is 0.2: 20 % of the
//! Rayleigh time for Hertzian laws, the usual recommendation in EDEM's and LIGGGHTS' documentation
//! (the Rayleigh wave must not cross a particle in one step), and 20 % of `π √(m*/k)` for linear
//! springs, which keeps at least 15 steps per contact. A user step above the stable one is refused.

/// The revision of the engine's results: bumped by every change that alters what a scenario
/// simulates to (the time-step rule, the order of force sums, a law's equations), so that stored
/// results of an older engine are recomputed rather than reused. A fingerprint test
/// (`results_change_only_with_the_engine_revision` in `tests/engine.rs`) fails when results
/// change without a bump.
///
/// Each revision's change and the figures it moved are in `CHANGELOG.md` at the workspace root.
pub const ENGINE_REVISION: u32 = 9;

pub mod aor;
mod checkpoint;
pub mod decks;
pub mod factory;
pub mod history_codec;
pub mod neighbour;
pub mod observe;
pub mod output;
pub mod reference_law;
pub mod rotation;
pub mod scenario;
pub mod template;
mod wall_parts;
pub mod world;

pub use template::{ParticleTemplate, TemplateSphere};
pub use world::{
    BlowUp, BodyId, BodyView, Domain, PhaseTimings, SphereView, World, WorldConfig, WorldWall,
};

use dem_contact::ParamError;

/// Errors of the engine and its scenario layer.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// A contact-law parameter refused when mixing two materials.
    #[error("materials `{a}` and `{b}`: {source}")]
    Param {
        /// First material's name.
        a: String,
        /// Second material's name.
        b: String,
        /// The law's complaint.
        source: ParamError,
    },
    /// Two materials that may touch have no pair coefficients.
    #[error("no pair coefficients for materials `{a}` and `{b}`; add a pair entry for them")]
    MissingPair {
        /// First material's name.
        a: String,
        /// Second material's name.
        b: String,
    },
    /// The requested time step exceeds the stable one.
    #[error(
        "time step {requested:e} s exceeds the stable step {stable:e} s (= safety factor {safety} × \
         critical step {critical:e} s of the pair {pair}); use at most {stable:e} s"
    )]
    UnstableTimeStep {
        /// What was asked for (s).
        requested: f64,
        /// `safety × critical` (s).
        stable: f64,
        /// The smallest critical step (s).
        critical: f64,
        /// The safety factor.
        safety: f64,
        /// The material pair that sets the critical step.
        pair: String,
    },
    /// The run became unphysical; the state was left as it was at the last good check.
    #[error("run stopped at step {step} (t = {time:.6} s): {kind}")]
    BlowUp {
        /// The step at which it was detected.
        step: u64,
        /// Simulated time (s).
        time: f64,
        /// What happened.
        kind: BlowUp,
    },
    /// An invalid value given to the engine (named).
    #[error("invalid {what}: {message}")]
    Invalid {
        /// The field or argument.
        what: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The underlying error.
        message: String,
    },
    /// A scenario file could not be parsed (line and column are 1-based).
    #[error("{path}:{line}:{column}: {message}")]
    Scenario {
        /// The scenario file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
}

impl EngineError {
    pub(crate) fn invalid(what: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid { what: what.into(), message: message.into() }
    }
}

/// Runs `work` on a rayon pool of `threads` threads (0: rayon's default). Results do not depend
/// on the count (see the crate docs); only the wall time does.
///
/// # Errors
/// [`EngineError::Invalid`] when the pool cannot be built.
pub fn with_threads<R: Send>(
    threads: usize,
    work: impl FnOnce() -> R + Send,
) -> Result<R, EngineError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EngineError::invalid("threads", e.to_string()))?;
    Ok(pool.install(work))
}
