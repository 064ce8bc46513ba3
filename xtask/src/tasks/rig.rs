//! `cargo xtask rig` (issue #4): write the angle-of-repose rig as STL.
//!
//! ```text
//! cargo xtask rig --stl PATH [--segments N] [--lifted-cylinder] [--ascii]
//! cargo xtask rig --stl PATH --scenario S.ron [--segments N] [--ascii]
//! ```
//!
//! The default rig is the peer-run funnel (cone 90 → 30 mm over 50 mm, 20 mm outlet tube ending
//! 130 mm above a 120 mm plate); see `dem_geometry::rig`. With `--scenario`, the rig that
//! scenario builds (an analytic repose rig, a box or a rig of meshes: every wall, as the engine
//! sees it) is written instead, all walls in one STL
//! (`dem_integrator::scenario::rig_meshes`). Coordinates are metres, z up, the plate at z = 0
//! for the analytic rigs.

use anyhow::Context;
use dem_geometry::TriangleMesh;
use dem_geometry::rig::ReposeRig;
use dem_integrator::scenario::{LoadedScenario, rig_meshes};
use std::path::PathBuf;

/// Command-line arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Where to write the STL.
    #[arg(long)]
    stl: PathBuf,
    /// Facets around every round part.
    #[arg(long, default_value_t = 96)]
    segments: usize,
    /// Write the lifted-cylinder variant (a 50 × 100 mm tube on the plate, no funnel).
    #[arg(long, conflicts_with = "scenario")]
    lifted_cylinder: bool,
    /// Write the rig this scenario builds (analytic or meshes) instead of the default rig.
    #[arg(long, value_name = "S.ron")]
    scenario: Option<PathBuf>,
    /// Write ASCII STL instead of binary.
    #[arg(long)]
    ascii: bool,
}

/// Runs the task.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (mesh, summary) = match &args.scenario {
        Some(path) => {
            let loaded = LoadedScenario::from_file(path).map_err(|e| anyhow::anyhow!("{e}"))?;
            let parts = rig_meshes(&loaded, args.segments).map_err(|e| anyhow::anyhow!("{e}"))?;
            let summary = parts
                .iter()
                .map(|(name, material, mesh)| format!("{name} ({material}, {})", mesh.len()))
                .collect::<Vec<_>>()
                .join(", ");
            let meshes: Vec<TriangleMesh> = parts.into_iter().map(|(_, _, mesh)| mesh).collect();
            let mesh = TriangleMesh::merged(&meshes)
                .with_context(|| format!("merging the walls of {}", path.display()))?;
            (mesh, format!("the rig of {}: {summary}", path.display()))
        }
        None => {
            let rig = if args.lifted_cylinder {
                ReposeRig::lifted_cylinder_variant()
            } else {
                ReposeRig::default()
            };
            let summary = format!(
                "plate radius {} m at z = {} m, {}",
                rig.plate_radius(),
                rig.plate_z(),
                rig.funnel_top_z()
                    .map_or("no funnel".to_owned(), |z| format!("funnel top at z = {z} m"))
            );
            (rig.to_mesh(args.segments)?, summary)
        }
    };
    if let Some(parent) = args.stl.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    let file = std::fs::File::create(&args.stl)
        .with_context(|| format!("creating {}", args.stl.display()))?;
    let mut writer = std::io::BufWriter::new(file);
    if args.ascii {
        mesh.write_stl_ascii(&mut writer, "repose_rig")
    } else {
        mesh.write_stl_binary(&mut writer)
    }
    .with_context(|| format!("writing {}", args.stl.display()))?;
    std::io::Write::flush(&mut writer)
        .with_context(|| format!("writing {}", args.stl.display()))?;
    eprintln!("wrote {} triangles to {} ({summary})", mesh.len(), args.stl.display());
    Ok(())
}
