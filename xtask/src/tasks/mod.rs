//! One module per task. Each has `Args` (clap) and `run(Args) -> anyhow::Result<()>`.

pub mod ball_count;
pub mod bench_pile;
pub mod bench_pour;
pub mod calibrate;
pub mod ccd;
pub mod clump;
pub mod diagnose;
pub mod impact;
pub mod liggghts_aor;
pub mod observe;
pub mod repose;
pub mod rig;
pub mod rsm;
pub mod run;
