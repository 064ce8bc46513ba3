//! The simulation half of a calibration: one scenario per design point and repeat, run through the
//! engine (or found in the result store), and each settled pile measured from rendered silhouettes
//! with the same image code that reads the physical photos.
//!
//! Every simulation is a standalone scenario file (`runs/<key>/scenario.ron`) that
//! `cargo xtask run` executes on any machine; `<key>` is the SHA-256 of the scenario itself
//! ([`crate::store::Store::key_of`]), so a changed parameter, seed or law is a different run and an
//! unchanged one is never recomputed.

use std::path::{Path, PathBuf};
use std::time::Instant;

use dem_integrator::scenario::{LoadedScenario, RunOptions, RunResult, Scenario, run_scenario};
use dem_repose::{
    Band, BaseChoice, GeometricOptions, MeasureOptions, PileMeasurement, PolarityChoice,
    SilhouetteOptions, Sphere, geometric_angle, measure_pile, render_silhouette,
};
use serde::{Deserialize, Serialize};

use crate::config::{CalibrationConfig, MeasurementConfig, Parameter};
use crate::error::{Context, Error, Result, chain, invalid};
use crate::progress::{self, Meter};
use crate::store::Store;

/// One pile to simulate: a scenario derived from the base, with its store key.
#[derive(Clone, Debug)]
pub struct PileJob {
    /// A label for progress and errors (`design point 7, repeat 1`).
    pub label: String,
    /// The scenario to run.
    pub scenario: Scenario,
    /// Its store key.
    pub key: String,
}

/// What one settled pile measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PileOutcome {
    /// Store key of the simulation.
    pub key: String,
    /// Mean flank angle of each silhouette azimuth (degrees).
    pub azimuth_angles_deg: Vec<f64>,
    /// Left and right flank angles of each azimuth (degrees).
    pub flank_angles_deg: Vec<(f64, f64)>,
    /// The pile's angle: mean over the azimuths (degrees).
    pub image_angle_deg: f64,
    /// The geometric angle from the surface spheres (degrees), the image method's cross-check;
    /// `None` where too few surface spheres lie in the band.
    pub geometric_angle_deg: Option<f64>,
    /// The pile reached within 1 cm of the funnel outlet (or the funnel clogged): its angle is set
    /// by the rig's geometry, not by the material.
    pub blocked: bool,
    /// Pile height above the plate (m).
    pub pile_height_m: f64,
    /// Whether the settle criterion ended the run (otherwise `max_time` did).
    pub settled: bool,
    /// Wall time of the simulation (s), as recorded when it ran.
    pub wall_s: f64,
    /// Spheres on the plate in the final state.
    pub spheres: usize,
    /// Views that could not be measured, with the reason.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failed_views: Vec<String>,
    /// Overlay images written (the silhouettes with the fitted lines drawn on).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub overlays: Vec<PathBuf>,
}

/// The base scenario of a profile, read once.
pub struct BaseScenario {
    loaded: LoadedScenario,
}

impl BaseScenario {
    /// Reads the scenario a profile names (relative to the configuration file).
    pub fn load(config_path: &Path, scenario: &Path) -> Result<Self> {
        let dir = config_path.parent().unwrap_or(Path::new("."));
        Self::from_file(&dir.join(scenario))
    }

    /// Reads a scenario file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let loaded = LoadedScenario::from_file(path).map_err(|e| Error::Engine(e.to_string()))?;
        Ok(Self { loaded })
    }

    /// The scenario as read.
    pub fn scenario(&self) -> &Scenario {
        &self.loaded.scenario
    }

    /// The scenario with the factors set to `actual`, the seed set, and (optionally) another
    /// registered law; relative file paths made absolute so the file stands alone.
    pub fn derive(
        &self,
        config: &CalibrationConfig,
        actual: &[f64],
        seed: u64,
        law: Option<&str>,
    ) -> Result<Scenario> {
        let mut s = self.loaded.standalone();
        s.seed = seed;
        if let Some(name) = law {
            s.law.law = name.to_owned();
        }
        for (factor, &value) in config.factors.iter().zip(actual) {
            let (a, b) = factor.parameter.materials();
            let pair = s
                .pairs
                .iter_mut()
                .find(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a))
                .with_context(|| {
                    format!(
                        "factor {}: the scenario {} has no pair ({a}, {b})",
                        factor.name, self.loaded.path
                    )
                })?;
            match factor.parameter {
                Parameter::Restitution(..) => pair.restitution = value,
                Parameter::Friction(..) => pair.friction = value,
                Parameter::RollingFriction(..) => pair.rolling_friction = value,
                Parameter::CohesionEnergyDensity(..) => pair.cohesion_energy_density = value,
            }
        }
        Ok(s)
    }
}

/// The release and the engine revision that produced a stored result: part of every key, so that
/// results of an older engine are not mistaken for this one's. The release is the workspace's
/// version, which this crate shares with xtask, so the keys are those xtask made before the
/// calibration became a library.
const ENGINE_VERSION: (&str, u32) = (env!("CARGO_PKG_VERSION"), dem_integrator::ENGINE_REVISION);

/// Makes a job of a derived scenario.
pub fn job(label: String, scenario: Scenario) -> Result<PileJob> {
    let key = Store::key_of(&(ENGINE_VERSION, &scenario))?;
    Ok(PileJob { label, scenario, key })
}

/// Writes a job's standalone scenario file into its store directory; returns its path.
pub fn write_scenario_file(store: &Store, job: &PileJob) -> Result<PathBuf> {
    let path = store.dir(&job.key).join("scenario.ron");
    write_scenario(&path, &job.scenario, "")?;
    Ok(path)
}

/// Writes `scenario` as a standalone RON file at `path` (its directory made if missing), after
/// `header` (comment lines, or nothing).
pub fn write_scenario(path: &Path, scenario: &Scenario, header: &str) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let text = header.to_owned() + &scenario_ron(scenario)?;
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// A scenario as the RON text of its standalone file.
pub fn scenario_ron(scenario: &Scenario) -> Result<String> {
    ron::ser::to_string_pretty(scenario, ron::ser::PrettyConfig::default())
        .context("writing a scenario as RON")
}

/// The scenario of the one retry after a blow-up: half the time step (and half the safety factor
/// of an automatic step).
pub fn half_step(scenario: &Scenario) -> Scenario {
    let mut smaller = scenario.clone();
    smaller.time.safety_factor *= 0.5;
    if let Some(dt) = smaller.time.time_step.as_mut() {
        *dt *= 0.5;
    }
    smaller
}

/// Runs one job unless the store has it; a blow-up is retried once with half the time step and
/// then reported, never used. Returns the engine's result.
pub fn simulate(
    store: &Store,
    job: &PileJob,
    threads: usize,
    progress: &mut (dyn FnMut(f64, f64) + Send),
) -> Result<RunResult> {
    if let Some(done) = store.get::<RunResult>(&job.key)? {
        return Ok(done);
    }
    let path = write_scenario_file(store, job)?;
    let out_dir = store.dir(&job.key);
    let attempt = |scenario: &Scenario, progress: &mut (dyn FnMut(f64, f64) + Send)| {
        let text = ron::ser::to_string(scenario).context("serialising a scenario")?;
        let loaded = LoadedScenario::parse(&text, &path.display().to_string(), &out_dir)
            .map_err(|e| Error::Engine(e.to_string()))?;
        let resume = out_dir.join("checkpoint.cbor").is_file();
        let options = RunOptions { threads, out_dir: out_dir.clone(), resume, stop_at: None };
        run_scenario(&loaded, &options, &mut |p| progress(p.time, p.max_time))
            .map_err(|e| Error::Engine(e.to_string()))
    };
    let result = match attempt(&job.scenario, progress) {
        Ok(result) => result,
        Err(first) => {
            // A blow-up (or a checkpoint from an older build) gets one more try from scratch with
            // half the step; the first error is kept in the report if that fails too.
            let first = chain(&first);
            eprintln!("warning: {}: {first}; retrying once with half the time step", job.label);
            std::fs::remove_file(out_dir.join("checkpoint.cbor")).ok();
            attempt(&half_step(&job.scenario), progress).with_context(|| {
                format!("failed twice, not used (first attempt: {first}); second attempt")
            })?
        }
    };
    // The engine wrote result.json itself; storing it again marks the job finished atomically.
    store.put(&job.key, &result)?;
    Ok(result)
}

/// Reads the final spheres of a finished run (`final.csv`: x, y, z, r, …).
pub fn final_spheres(dir: &Path) -> Result<Vec<Sphere>> {
    let path = dir.join("final.csv");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut spheres = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let mut cells = line.split(',').map(str::trim);
        let mut next = |what: &str| -> Result<f64> {
            let cell =
                cells.next().with_context(|| format!("{}:{}: no {what}", path.display(), n + 1))?;
            cell.parse::<f64>().with_context(|| {
                format!("{}:{}: {what} {cell:?} is not a number", path.display(), n + 1)
            })
        };
        let centre = [next("x")?, next("y")?, next("z")?];
        let radius = next("r")?;
        spheres.push(Sphere { centre, radius });
    }
    Ok(spheres)
}

/// Measures a settled pile: silhouettes from `azimuths` directions through dem-repose, and the
/// geometric angle from the surface spheres. Overlays go to `overlay_dir` when given. A pile
/// that cannot be measured fails with [`Error::Unmeasurable`] (the pile itself, not the files or
/// the settings), which a study can report and go on without.
pub fn measure(
    job: &PileJob,
    result: &RunResult,
    dir: &Path,
    m: &MeasurementConfig,
    overlay_dir: Option<&Path>,
) -> Result<PileOutcome> {
    let key = job.key.as_str();
    let pile =
        result.pile.as_ref().context("the scenario's rig has no plate to measure a pile on")?;
    // Spheres still in the funnel (a clogged outlet) are not part of the pile: the engine
    // reports the outlet and the mass above it.
    let ceiling = pile.funnel_outlet_z.unwrap_or(f64::INFINITY);
    let all = final_spheres(dir)?;
    let spheres: Vec<Sphere> = all
        .into_iter()
        .filter(|s| {
            let r = (s.centre[0].powi(2) + s.centre[1].powi(2)).sqrt();
            r <= pile.plate_radius + s.radius
                && s.centre[2] + s.radius > pile.plate_z
                && s.centre[2] < ceiling
        })
        .collect();
    let apex = spheres.iter().map(|s| s.centre[2] + s.radius).fold(f64::NEG_INFINITY, f64::max);
    let blocked = pile.mass_in_funnel > 0.0 || apex > ceiling - 0.01;
    if spheres.is_empty() {
        return Err(Error::Unmeasurable("no spheres on the plate: nothing to measure".into()));
    }
    let band = Band::new(m.band.0, m.band.1).map_err(|e| invalid!("measurement band: {e}"))?;
    // The silhouette spans the pile (the renderer crops to it): the scale follows from the image
    // width, so that small piles get as many edge pixels as large ones.
    let span = spheres
        .iter()
        .map(|s| 2.0 * ((s.centre[0].powi(2) + s.centre[1].powi(2)).sqrt() + s.radius))
        .fold(0.0_f64, f64::max)
        .max(1e-3);
    let silhouette = SilhouetteOptions {
        pixels_per_metre: f64::from(m.image_width_px) / span,
        base_z: pile.plate_z,
        ..SilhouetteOptions::default()
    };
    // The plate's top edge is known exactly in a rendered view, so the base is given rather than
    // detected: a flat first layer of straws would otherwise pass for part of the plate. The row
    // follows the renderer's layout (apex at the top margin, pixel centres at integers).
    let z_top = spheres.iter().map(|s| s.centre[2] + s.radius).fold(f64::NEG_INFINITY, f64::max);
    let base_row =
        (z_top - pile.plate_z) * silhouette.pixels_per_metre + f64::from(silhouette.margin_px);
    let base = BaseChoice::Given { first: [0.0, base_row], second: [100.0, base_row] };
    let options =
        MeasureOptions { band, polarity: PolarityChoice::Dark, base, ..MeasureOptions::default() };
    let mut azimuth_angles_deg = Vec::new();
    let mut flank_angles_deg = Vec::new();
    let mut overlays = Vec::new();
    let mut failures = Vec::new();
    for k in 0..m.azimuths {
        let azimuth_rad = std::f64::consts::PI * k as f64 / m.azimuths as f64;
        let image = render_silhouette(&spheres, &SilhouetteOptions { azimuth_rad, ..silhouette })
            .map_err(|e| invalid!("rendering azimuth {k}: {e}"))?;
        let image = image::DynamicImage::ImageLuma8(image);
        let measured: PileMeasurement = match measure_pile(&image, &options) {
            Ok(m) => m,
            // One view that cannot be measured (a flank with too few edge pixels) is reported and
            // skipped; the pile fails only when no view can be measured.
            Err(e) => {
                failures.push(format!("azimuth {:.0}°: {e}", azimuth_rad.to_degrees()));
                continue;
            }
        };
        // A silhouette has a margin all round, so both flanks are whole; if one is not, the view
        // is reported and skipped like any other unmeasurable one.
        let (Some(left_deg), Some(right_deg)) = (measured.left_deg(), measured.right_deg()) else {
            failures.push(format!(
                "azimuth {:.0}°: a flank is cut by the border",
                azimuth_rad.to_degrees()
            ));
            continue;
        };
        azimuth_angles_deg.push(measured.mean_deg());
        flank_angles_deg.push((left_deg, right_deg));
        if let Some(out) = overlay_dir {
            std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
            let drawn = dem_repose::draw_overlay(&image, &measured);
            let path = out.join(format!(
                "{}-az{:03.0}.png",
                &key[..8.min(key.len())],
                azimuth_rad.to_degrees()
            ));
            drawn.save(&path).with_context(|| format!("writing {}", path.display()))?;
            overlays.push(path);
        }
    }
    if azimuth_angles_deg.is_empty() {
        return Err(Error::Unmeasurable(format!(
            "no silhouette of the pile could be measured: {}",
            failures.join("; ")
        )));
    }
    let geometric = geometric_angle(
        &spheres,
        &GeometricOptions { base_z: pile.plate_z, band, ..GeometricOptions::default() },
    )
    .ok();
    let image_angle_deg = azimuth_angles_deg.iter().sum::<f64>() / azimuth_angles_deg.len() as f64;
    Ok(PileOutcome {
        key: key.to_owned(),
        azimuth_angles_deg,
        flank_angles_deg,
        image_angle_deg,
        geometric_angle_deg: geometric.map(|g| g.angle_rad.to_degrees()),
        blocked,
        failed_views: failures,
        pile_height_m: pile.pile_height,
        settled: result.settled,
        wall_s: result.wall_s,
        spheres: spheres.len(),
        overlays,
    })
}

/// Runs `jobs` (those not in the store) on `workers` parallel simulations of one thread each, with
/// a progress bar for the plan and one per running simulation; returns the results in job order.
/// This is the local runner, [`crate::runner::LocalWorkers`].
/// Any failed simulation fails the whole call (after every other job has finished and been stored).
pub fn run_all(store: &Store, jobs: &[PileJob], workers: usize) -> Result<Vec<RunResult>> {
    let results = run_each(store, jobs, workers);
    let mut out = Vec::with_capacity(results.len());
    let mut failures = Vec::new();
    for (job, r) in jobs.iter().zip(results) {
        match r {
            Ok(r) => out.push(r),
            Err(e) => failures.push(format!("{}: {}", job.label, chain(&e))),
        }
    }
    if !failures.is_empty() {
        return Err(Error::SimulationsFailed { total: jobs.len(), store: store.dir(""), failures });
    }
    Ok(out)
}

/// Like [`run_all`], but returns each job's own outcome, so that a study can report the
/// simulations that failed beside those that finished instead of losing them all.
pub fn run_each(store: &Store, jobs: &[PileJob], workers: usize) -> Vec<Result<RunResult>> {
    let multi = indicatif::MultiProgress::new();
    let plan = Meter::in_group(
        &multi,
        "piles",
        "piles done",
        jobs.len() as u64,
        "{prefix:>12} [{bar:40}] {pos}/{len} piles, ETA {eta}",
    );
    let done_before =
        jobs.iter().filter(|j| store.dir(&j.key).join("result.json").is_file()).count();
    plan.start_at(done_before as u64);
    let started = Instant::now();
    // Plain scoped threads pulling from a shared queue, not a rayon pool: each simulation installs
    // its own one-thread rayon pool, and a worker of an outer rayon pool that waits on an inner
    // pool steals other simulations meanwhile (rayon's cross-pool `install`), which oversubscribes
    // the cores and leaves finished simulations waiting behind whole others.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Result<RunResult>>>> =
        jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1).min(jobs.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { break };
                    let result = run_one(store, job, &multi, &plan);
                    if let Ok(mut slot) = slots[i].lock() {
                        *slot = Some(result);
                    }
                }
            });
        }
    });
    let results = slots
        .into_iter()
        .map(|slot| {
            slot.into_inner()
                .ok()
                .flatten()
                .unwrap_or_else(|| Err(Error::Engine("a simulation worker stopped early".into())))
        })
        .collect::<Vec<_>>();
    plan.set_message(format!("{:.0} s", started.elapsed().as_secs_f64()));
    plan.finish();
    results
}

/// One job of [`run_all`]: the stored result, or a simulation with its own progress bar on a
/// terminal, and a line when it ends elsewhere.
fn run_one(
    store: &Store,
    job: &PileJob,
    multi: &indicatif::MultiProgress,
    plan: &Meter,
) -> Result<RunResult> {
    if let Some(done) = store.get::<RunResult>(&job.key)? {
        return Ok(done);
    }
    let bar = progress::on_terminal().then(|| {
        Meter::in_group(multi, &job.label, "‰", 1000, "{prefix:>12} [{bar:40}] {msg} ETA {eta}")
    });
    let mut report = |t: f64, max: f64| {
        if let Some(bar) = &bar {
            bar.set_message(format!("t = {t:.3} s"));
            if max > 0.0 {
                bar.set_position((1000.0 * t / max).clamp(0.0, 1000.0) as u64);
            }
        }
    };
    let result = simulate(store, job, 1, &mut report);
    match &bar {
        Some(bar) => bar.finish_and_clear(),
        None => plan.say(&match &result {
            Ok(r) => format!(
                "{}: {} at t = {:.3} s in {:.0} s",
                job.label,
                if r.settled { "settled" } else { "max_time reached" },
                r.time,
                r.wall_s
            ),
            Err(e) => format!("{}: failed: {e:#}", job.label),
        }),
    }
    plan.inc(1);
    result
}
