//! `cargo xtask <task>`: the orchestrator that composes the dem crates into the study's workflow.
//!
//! Each task lives in its own module under `tasks/` with an `Args` struct (its command line) and a
//! `run` function. Adding a task is one module plus one line in [`Task`].

mod calibration;
mod diagnosis;
mod executor;
#[cfg(test)]
mod loader_fuzz;
mod markdown;
mod plots;
mod pour_speed;
mod rsm_figures;
mod tasks;

use clap::{Parser, Subcommand};

/// Calibrate DEM contact parameters of granular agricultural material against angle-of-repose tests.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Run the whole calibration (design, simulations, image analysis, ANOVA, optimum, verification).
    Calibrate(tasks::calibrate::Args),
    /// Ball-count study: angle of repose and run time against spheres per straw.
    BallCount(tasks::ball_count::Args),
    /// Diagnose the sim-to-real gap: where it lies, which unmodelled effect, how far it shrinks.
    Diagnose(tasks::diagnose::Args),
    /// Turn simulation results into an observations file, as if they were measurements.
    Observe(tasks::observe::Args),
    /// Run one scenario file (RON) and write its results, snapshots and checkpoint.
    Run(tasks::run::Args),
    /// Print a central composite design (standard order, with a randomised run order).
    Ccd(tasks::ccd::Args),
    /// Fit a response surface to a CSV, print ANOVA and fit statistics, optionally optimise.
    Rsm(tasks::rsm::Args),
    /// Simulate one two-body impact with a contact law and report what happened.
    Impact(tasks::impact::Args),
    /// Build a sphere clump (straw, hollow straw, film, or from a file) or report its mass properties.
    Clump(tasks::clump::Args),
    /// Write an angle-of-repose rig as STL: the default one, or the one a scenario builds.
    Rig(tasks::rig::Args),
    /// Measure the angle of repose from pile images.
    Repose(tasks::repose::Args),
    /// Benchmark the engine on the LIGGGHTS reference pour decks.
    BenchPour(tasks::bench_pour::Args),
    /// One calibration pile's speed by phase (pour, settle), optionally on 1 and N threads.
    BenchPile(tasks::bench_pile::Args),
    /// The engine against LIGGGHTS 3.8 on the funnel angle-of-repose deck (issue #28).
    LiggghtsAor(tasks::liggghts_aor::Args),
}

/// Whether a panic's message is Rust's "failed printing to stdout: Broken pipe" (`println!`
/// into a pipe whose reader has gone, as `cargo xtask run S.ron --check | head -1`).
fn is_broken_pipe_panic(info: &std::panic::PanicHookInfo<'_>) -> bool {
    let payload = info.payload();
    let message = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("");
    message.starts_with("failed printing to std") && message.contains("Broken pipe")
}

/// Whether an error is, at its root, a write into a closed pipe.
fn is_broken_pipe_error(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The exit status of a process ended by SIGPIPE in a shell (128 + 13), what `head` leaves its
/// writer with when the writer keeps the default signal handling.
const BROKEN_PIPE_STATUS: i32 = 141;

fn main() -> std::process::ExitCode {
    // A reader that stops early (`| head`) is not an error: end quietly with the status a
    // SIGPIPE-killed process gets, instead of a panic or an error message. (Rust ignores
    // SIGPIPE, and restoring its default would need unsafe code, which the workspace forbids.)
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if is_broken_pipe_panic(info) {
            std::process::exit(BROKEN_PIPE_STATUS);
        }
        default_hook(info);
    }));
    match run_task() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if is_broken_pipe_error(&e) => {
            std::process::ExitCode::from(BROKEN_PIPE_STATUS as u8)
        }
        Err(e) => {
            eprintln!("Error: {e:?}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run_task() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.task {
        Task::Calibrate(a) => tasks::calibrate::run(a),
        Task::BallCount(a) => tasks::ball_count::run(a),
        Task::Diagnose(a) => tasks::diagnose::run(a),
        Task::Observe(a) => tasks::observe::run(a),
        Task::Run(a) => tasks::run::run(a),
        Task::Ccd(a) => tasks::ccd::run(a),
        Task::Rsm(a) => tasks::rsm::run(a),
        Task::Impact(a) => tasks::impact::run(a),
        Task::Clump(a) => tasks::clump::run(a),
        Task::Rig(a) => tasks::rig::run(a),
        Task::Repose(a) => tasks::repose::run(a),
        Task::BenchPour(a) => tasks::bench_pour::run(a),
        Task::BenchPile(a) => tasks::bench_pile::run(a),
        Task::LiggghtsAor(a) => tasks::liggghts_aor::run(a),
    }
}
