//! The runner: options, progress, the runner's state and checkpoints, and the run of a
//! scenario to its result.

use std::path::PathBuf;
use std::time::Instant;

use dem_contact::{ContactLaw, LawSpec, LawVisitor};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::build::build;
use super::load::LoadedScenario;
use super::schema::{RegionSpec, SettleMeasure};
use crate::factory::FactoryState;
use crate::observe::{
    Discharge, PileObservables, Plate, discharge, mass_passed, observe_pile, rms_speed,
    sphere_kinetic_speed,
};
use crate::output::{
    SeriesStep, pvd_string, walls_vtu_string, write_atomically, write_csv, write_vtu,
};
use crate::{EngineError, World};

/// How to run a scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Output directory (created).
    pub out_dir: PathBuf,
    /// Continue from `out_dir/checkpoint.cbor`.
    pub resume: bool,
    /// Stop (with a checkpoint) after this much simulated time, for testing resumption.
    pub stop_at: Option<f64>,
}

/// What a progress report says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Simulated time (s).
    pub time: f64,
    /// The scenario's maximum time (s).
    pub max_time: f64,
    /// Bodies in the world.
    pub bodies: usize,
    /// Spheres in the world.
    pub spheres: usize,
    /// Touching contacts.
    pub contacts: usize,
    /// Bodies inserted of the total.
    pub inserted: (u64, u64),
    /// Current rms speed (m/s).
    pub rms_speed: f64,
    /// The time step (s).
    pub time_step: f64,
}

/// The run's phase (part of the checkpoint).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Inserting and pouring.
    Filling,
    /// Lifting the cylinder.
    Lifting,
    /// Waiting for the final pile to settle.
    Settling,
    /// Done.
    Finished,
}

/// The runner's state besides the world (part of the checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunnerState {
    /// Phase.
    pub phase: Phase,
    /// Since when the rms speed has been below the threshold (s), if it is.
    pub calm_since: Option<f64>,
    /// When the pile settled (s).
    pub settled_at: Option<f64>,
    /// Next VTU snapshot index.
    pub next_snapshot: u64,
    /// Factory progress.
    pub factory: FactoryState,
    /// The mass passed below the funnel's outlet at every check so far: (time s, mass kg)
    /// ([`crate::observe::Discharge`]; empty without a funnel, and in checkpoints of revision 5).
    #[serde(default)]
    pub passed: Vec<(f64, f64)>,
}

/// The result of a run (written as `result.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Scenario name.
    pub scenario: String,
    /// The law, as dispatched.
    pub law: String,
    /// Simulated time (s).
    pub time: f64,
    /// Steps.
    pub steps: u64,
    /// Time step (s).
    pub time_step: f64,
    /// Critical time step (s).
    pub critical_time_step: f64,
    /// The material pair that sets the critical step (empty in results written before it was
    /// recorded).
    #[serde(default)]
    pub critical_pair: String,
    /// Whether the settle criterion was met (otherwise `max_time` ended the run).
    pub settled: bool,
    /// Settling time: when the settle criterion was first met (s).
    pub settling_time: Option<f64>,
    /// Bodies inserted.
    pub inserted: u64,
    /// Bodies removed below the sink, and their mass (kg).
    pub removed: u64,
    /// Mass removed (kg).
    pub removed_mass: f64,
    /// Bodies at the end.
    pub bodies: usize,
    /// Spheres at the end.
    pub spheres: usize,
    /// Wall-clock time of this invocation (s).
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// The pile, if the rig has a plate.
    pub pile: Option<PileObservables>,
    /// The funnel's discharge, if the rig has a funnel and anything passed its outlet (absent
    /// from results of revision 5).
    #[serde(default)]
    pub discharge: Option<Discharge>,
    /// Output files written (relative to the output directory).
    pub files: Vec<String>,
}

#[derive(Serialize, Deserialize)]
struct CheckpointFile {
    scenario: String,
    runner: RunnerState,
    world: Vec<u8>,
}

/// Runs a scenario, reporting progress through `progress` at every check.
///
/// # Errors
/// Any error of building the world, a blow-up (the last good checkpoint stays on disk), or
/// I/O.
pub fn run_scenario(
    loaded: &LoadedScenario,
    options: &RunOptions,
    progress: &mut (dyn FnMut(&Progress) + Send),
) -> Result<RunResult, EngineError> {
    std::fs::create_dir_all(&options.out_dir).map_err(|e| EngineError::Io {
        path: options.out_dir.display().to_string(),
        message: e.to_string(),
    })?;
    let visitor = RunVisitor { loaded, options, progress };
    let law = &loaded.scenario.law;
    crate::with_threads(options.threads, || law.dispatch(visitor))?
        .map_err(|e| loaded.error_at("law", format!("law: {e}")))?
}

struct RunVisitor<'a> {
    loaded: &'a LoadedScenario,
    options: &'a RunOptions,
    progress: &'a mut (dyn FnMut(&Progress) + Send),
}

impl LawVisitor for RunVisitor<'_> {
    type Output = Result<RunResult, EngineError>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
        run_with_law(law, self.loaded, self.options, self.progress)
    }
}

/// Why a checkpoint (a file of `len` bytes, when known) could not be decoded, as a sentence
/// (ciborium's own messages are Rust debug text).
pub(crate) fn unreadable_checkpoint(
    e: &ciborium::de::Error<std::io::Error>,
    len: Option<usize>,
) -> String {
    use ciborium::de::Error;
    let what = match e {
        Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => match len {
            Some(len) => format!("it ends too early (truncated at byte {len}?)"),
            None => "its engine state ends too early (truncated?)".to_owned(),
        },
        Error::Io(io) => format!("reading it failed: {io}"),
        Error::Syntax(offset) => format!("it is not CBOR (bad data at byte {offset})"),
        Error::Semantic(Some(offset), message) => {
            format!("its data do not fit a checkpoint at byte {offset}: {message}")
        }
        Error::Semantic(None, message) => format!("its data do not fit a checkpoint: {message}"),
        Error::RecursionLimitExceeded => "it nests too deeply to be a checkpoint".to_owned(),
    };
    format!(
        "is not a readable checkpoint: {what}; delete it and run without --resume to start over"
    )
}

fn run_with_law<L: ContactLaw + 'static>(
    law: L,
    loaded: &LoadedScenario,
    options: &RunOptions,
    progress: &mut (dyn FnMut(&Progress) + Send),
) -> Result<RunResult, EngineError> {
    let started = Instant::now();
    let s = &loaded.scenario;
    let (mut world, mut factory, rig) = build(law, loaded)?;
    let law_name = describe(&s.law);
    let checkpoint_path = options.out_dir.join("checkpoint.cbor");
    let mut state = RunnerState {
        phase: Phase::Filling,
        calm_since: None,
        settled_at: None,
        next_snapshot: 0,
        factory: factory.state().clone(),
        passed: Vec::new(),
    };
    if options.resume {
        let bytes = std::fs::read(&checkpoint_path).map_err(|e| EngineError::Io {
            path: checkpoint_path.display().to_string(),
            message: e.to_string(),
        })?;
        let file: CheckpointFile =
            ciborium::from_reader(bytes.as_slice()).map_err(|e| EngineError::Io {
                path: checkpoint_path.display().to_string(),
                message: unreadable_checkpoint(&e, Some(bytes.len())),
            })?;
        if file.scenario != loaded.text {
            return Err(EngineError::Io {
                path: checkpoint_path.display().to_string(),
                message: "the checkpoint was written for a different scenario text".into(),
            });
        }
        world.read_checkpoint(file.world.as_slice(), &checkpoint_path.display().to_string())?;
        factory.set_state(file.runner.factory.clone())?;
        state = file.runner;
    }
    let dt = world.time_step();
    let settle_empty = s.time.settle_empty.as_ref().map(RegionSpec::to_region);
    let check_every = ((s.time.check_interval / dt).round() as u64).max(1);
    let vtu_every = s.outputs.vtu_interval.map(|t| ((t / dt).round() as u64).max(1));
    let checkpoint_every = s.outputs.checkpoint_interval.map(|t| ((t / dt).round() as u64).max(1));
    let max_steps = (s.time.max_time / dt).ceil() as u64;
    let stop_steps = options.stop_at.map(|t| (t / dt).round() as u64);
    let mut files: Vec<String> = Vec::new();
    // ParaView's view of the rig: one walls file if no wall moves, one per snapshot if one does.
    let moving_walls = rig.lift.is_some();
    let has_walls = walls_vtu_string(&world).is_some();
    let write_walls = |world: &World<L>, name: &str| -> Result<(), EngineError> {
        match walls_vtu_string(world) {
            Some(text) => write_atomically(&options.out_dir.join(name), text.as_bytes()),
            None => Ok(()),
        }
    };
    if has_walls && !moving_walls {
        write_walls(&world, "walls.vtu")?;
        files.push("walls.vtu".into());
    }
    let walls_of = |name: String| has_walls.then_some(name);
    let static_walls = || walls_of("walls.vtu".into());
    // The series of snapshots so far: snapshot k at step (k + 1) × vtu_every, which holds across
    // a resumption, since its count is part of the runner's state.
    let snapshots = |count: u64| -> Vec<SeriesStep> {
        let every = vtu_every.unwrap_or(0);
        (0..count)
            .map(|k| SeriesStep {
                time: ((k + 1) * every) as f64 * dt,
                spheres: format!("snapshot-{k:05}.vtu"),
                walls: if moving_walls {
                    walls_of(format!("walls-{k:05}.vtu"))
                } else {
                    static_walls()
                },
            })
            .collect()
    };
    let save = |world: &World<L>, state: &RunnerState| -> Result<(), EngineError> {
        let mut bytes = Vec::new();
        world.write_checkpoint(&mut bytes, &checkpoint_path.display().to_string())?;
        let file =
            CheckpointFile { scenario: loaded.text.clone(), runner: state.clone(), world: bytes };
        let mut out = Vec::new();
        ciborium::into_writer(&file, &mut out).map_err(|e| EngineError::Io {
            path: checkpoint_path.display().to_string(),
            message: e.to_string(),
        })?;
        write_atomically(&checkpoint_path, &out)
    };
    while state.phase != Phase::Finished && world.steps() < max_steps {
        if stop_steps.is_some_and(|stop| world.steps() >= stop) {
            state.factory = factory.state().clone();
            save(&world, &state)?;
            return Err(EngineError::invalid(
                "run",
                format!("stopped at t = {} s as asked (checkpoint written)", world.time()),
            ));
        }
        if state.phase == Phase::Filling {
            factory.insert_due(&mut world)?;
        }
        // As many steps as can go in one `World::run` (the bits of as many `World::step`s, with
        // one pass over the bodies between two steps instead of two): up to the next step the
        // loop looks at (a check, a snapshot, a requested stop, the end), and short of the next
        // insertion event by a step's margin, since the factory reads it off the clock, a sum
        // of steps.
        let step = world.steps();
        let to_multiple = |every: u64| every - step % every;
        let mut steps = (max_steps - step).min(to_multiple(check_every));
        for every in [vtu_every, checkpoint_every].into_iter().flatten() {
            steps = steps.min(to_multiple(every));
        }
        if let Some(stop) = stop_steps {
            steps = steps.min(stop - step);
        }
        if state.phase == Phase::Filling && !factory.done() {
            let ahead = (factory.state().next_time - world.time()) / dt - 0.5;
            let clear = if ahead.is_finite() && ahead >= 3.0 { ahead as u64 - 1 } else { 1 };
            steps = steps.min(clear);
        }
        if let Err(e) = world.run(steps.max(1)) {
            let hint = if checkpoint_path.exists() {
                format!("; the last good state is in {}", checkpoint_path.display())
            } else {
                String::new()
            };
            return Err(EngineError::Invalid { what: "run".into(), message: format!("{e}{hint}") });
        }
        let step = world.steps();
        if let Some(every) = vtu_every
            && step % every == 0
        {
            let name = format!("snapshot-{:05}.vtu", state.next_snapshot);
            write_vtu(&world, &options.out_dir.join(&name))?;
            if moving_walls {
                write_walls(&world, &format!("walls-{:05}.vtu", state.next_snapshot))?;
            }
            state.next_snapshot += 1;
            files.push(name);
            let pvd = pvd_string(&snapshots(state.next_snapshot));
            write_atomically(&options.out_dir.join("series.pvd"), pvd.as_bytes())?;
        }
        if step % check_every == 0 {
            if let Some(outlet) = rig.funnel_outlet_z {
                state.passed.push((world.time(), mass_passed(&world, outlet)));
            }
            let speed = match s.time.settle_measure {
                SettleMeasure::BodyRms => rms_speed(&world),
                SettleMeasure::SphereKinetic => sphere_kinetic_speed(&world),
            };
            let emptied = settle_empty
                .as_ref()
                .is_none_or(|region| !world.sphere_positions().any(|(p, _)| region.contains(&p)));
            let calm = speed < s.time.settle_speed && factory.done() && emptied;
            state.calm_since = if calm { state.calm_since.or(Some(world.time())) } else { None };
            let settled =
                state.calm_since.is_some_and(|t0| world.time() - t0 >= s.time.settle_duration);
            match (state.phase, rig.lift) {
                (Phase::Filling, Some((wall, speed, _))) if settled => {
                    world.set_wall_velocity(wall, Vector3::new(0.0, 0.0, speed))?;
                    state.phase = Phase::Lifting;
                    state.calm_since = None;
                }
                (Phase::Filling, None) if settled => {
                    state.settled_at = state.calm_since;
                    state.phase = Phase::Finished;
                }
                (Phase::Lifting, Some((wall, _, height)))
                    if world.walls()[wall].offset.z > height + 0.01 =>
                {
                    world.set_wall_velocity(wall, Vector3::zeros())?;
                    state.phase = Phase::Settling;
                    state.calm_since = None;
                }
                (Phase::Settling, _) if settled => {
                    state.settled_at = state.calm_since;
                    state.phase = Phase::Finished;
                }
                _ => {}
            }
            progress(&Progress {
                time: world.time(),
                max_time: s.time.max_time,
                bodies: world.body_count(),
                spheres: world.sphere_count(),
                contacts: world.contacts(),
                inserted: (factory.inserted(), factory.config().count),
                rms_speed: speed,
                time_step: dt,
            });
        }
        // On its own clock, after the check of the same step so that it holds that check's
        // outcome: a checkpoint at every multiple of its interval, whatever the check interval.
        if let Some(every) = checkpoint_every
            && step % every == 0
        {
            state.factory = factory.state().clone();
            save(&world, &state)?;
        }
    }
    state.factory = factory.state().clone();
    save(&world, &state)?;
    files.push("checkpoint.cbor".into());
    write_csv(&world, &options.out_dir.join("final.csv"))?;
    files.push("final.csv".into());
    // The settled state for ParaView, whatever the snapshot interval.
    write_vtu(&world, &options.out_dir.join("final.vtu"))?;
    files.push("final.vtu".into());
    let mut series = snapshots(state.next_snapshot);
    if series.last().is_none_or(|last| world.steps() as f64 * dt > last.time * (1.0 + 1e-12)) {
        let walls = if moving_walls {
            write_walls(&world, "walls-final.vtu")?;
            walls_of("walls-final.vtu".into())
        } else {
            static_walls()
        };
        series.push(SeriesStep { time: world.time(), spheres: "final.vtu".into(), walls });
    }
    write_atomically(&options.out_dir.join("series.pvd"), pvd_string(&series).as_bytes())?;
    files.push("series.pvd".into());
    let pile = rig.plate.map(|(z, r)| {
        let plate = Plate { z, radius: r, funnel_outlet_z: rig.funnel_outlet_z };
        observe_pile(&world, plate, s.outputs.profile_bins, s.outputs.azimuths)
    });
    let (removed, removed_mass) = world.removed();
    let result = RunResult {
        scenario: s.name.clone(),
        law: law_name,
        time: world.time(),
        steps: world.steps(),
        time_step: dt,
        critical_time_step: world.critical_time_step(),
        critical_pair: world.critical_pair().to_owned(),
        settled: state.phase == Phase::Finished,
        settling_time: state.settled_at,
        inserted: factory.inserted(),
        removed,
        removed_mass,
        bodies: world.body_count(),
        spheres: world.sphere_count(),
        wall_s: started.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
        pile,
        discharge: rig.funnel_outlet_z.and_then(|z| discharge(z, &state.passed)),
        files,
    };
    let json = serde_json::to_string_pretty(&result)
        .map_err(|e| EngineError::Io { path: "result.json".into(), message: e.to_string() })?;
    write_atomically(&options.out_dir.join("result.json"), json.as_bytes())?;
    Ok(result)
}

/// The law's whole set-up (sub-models, their references, settings and caps) for `result.json`.
pub(super) fn describe(spec: &LawSpec) -> String {
    spec.describe().unwrap_or_else(|e| format!("{} (not dispatchable: {e})", spec.law))
}
