//! `cargo xtask clump` (issue #4): build a sphere clump or report the mass properties of one.
//!
//! ```text
//! cargo xtask clump --model straw --balls N [--diameter D --length L] [--scale S] [--out PATH]
//! cargo xtask clump --model straw-shell [--diameter D --length L --skin T --sphere-radius R]
//! cargo xtask clump --model film
//! cargo xtask clump --file PATH [--file-scale F] [--scale S] [--out PATH]
//! cargo xtask clump --info PATH.csv [--density RHO] [--mass M] [--json]
//! cargo xtask clump --series [--json]
//! ```
//!
//! Lengths are metres. `--out` writes CSV (`.csv`) or a LIGGGHTS multisphere template (any other
//! extension, in metres: use `scale 1`); without it the CSV goes to stdout. Input files ending in
//! `.csv` are CSV in metres, others LIGGGHTS templates multiplied by `--file-scale` (0.001 for
//! the millimetre templates of the LIGGGHTS examples). `--series` prints the ball-count series'
//! errors against the true cylinder.

use anyhow::{Context, bail};
use dem_geometry::shapes::{self, StrawModel};
use dem_geometry::{Clump, Sphere, io};
use std::path::{Path, PathBuf};

use crate::markdown::Table;

/// The built-in particle models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Model {
    /// A solid straw of `--balls` spheres (rows; the resolved 253-ball model at 5 × 10 mm).
    Straw,
    /// The study's hollow straw: a shell of 0.5 mm spheres (180 for 5 mm × 7 mm, 1 mm skin).
    StrawShell,
    /// The study's residual film: a 10 × 10 mm sheet of 100 spheres of 0.5 mm.
    Film,
}

/// Command-line arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in model to build.
    #[arg(long, value_enum, conflicts_with_all = ["file", "info", "series"])]
    model: Option<Model>,
    /// Spheres per straw (`--model straw`).
    #[arg(long)]
    balls: Option<usize>,
    /// Straw diameter (m); default 5 mm.
    #[arg(long)]
    diameter: Option<f64>,
    /// Straw length (m); default 10 mm for a straw, 1.4 × diameter for a shell.
    #[arg(long)]
    length: Option<f64>,
    /// Shell wall thickness (m), `--model straw-shell`.
    #[arg(long, default_value_t = 1e-3)]
    skin: f64,
    /// Sphere radius of a shell (m), `--model straw-shell`.
    #[arg(long, default_value_t = 0.5e-3)]
    sphere_radius: f64,
    /// Read the clump from a CSV or LIGGGHTS template file.
    #[arg(long, conflicts_with_all = ["info", "series"])]
    file: Option<PathBuf>,
    /// Factor applied to a LIGGGHTS template's values when reading it (its `scale`).
    #[arg(long, default_value_t = 1.0)]
    file_scale: f64,
    /// Uniform scale factor applied to the clump.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Where to write the spheres (`.csv`, or a LIGGGHTS template otherwise).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Report the mass properties of the union of the spheres in this file.
    #[arg(long, conflicts_with = "series")]
    info: Option<PathBuf>,
    /// Density (kg/m³) for `--info`.
    #[arg(long, default_value_t = 1000.0)]
    density: f64,
    /// Total mass (kg) for `--info`; overrides density × volume.
    #[arg(long)]
    mass: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Print the ball-count series' errors against the true 5 × 10 mm cylinder.
    #[arg(long)]
    series: bool,
}

fn read_spheres(path: &Path, file_scale: f64) -> anyhow::Result<Vec<Sphere>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let name = path.display().to_string();
    let is_csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let spheres = if is_csv {
        io::read_csv(&text, &name)?
    } else {
        io::read_liggghts_multisphere(&text, &name, file_scale)?
    };
    Ok(spheres)
}

fn write_spheres(spheres: &[Sphere], out: Option<&Path>) -> anyhow::Result<()> {
    match out {
        None => print!("{}", io::write_csv(spheres)),
        Some(path) => {
            let is_csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
            let text = if is_csv {
                io::write_csv(spheres)
            } else {
                io::write_liggghts_multisphere(spheres, 1.0)
            };
            if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("creating {}", parent.display()))?;
            }
            std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
            eprintln!("wrote {} spheres to {}", spheres.len(), path.display());
        }
    }
    Ok(())
}

fn info(args: &Args, path: &Path) -> anyhow::Result<()> {
    let spheres = read_spheres(path, args.file_scale)?;
    let spheres = dem_geometry::clump::scale_spheres(&spheres, args.scale);
    let clump = match args.mass {
        Some(m) => Clump::with_mass(spheres, m)?,
        None => Clump::new(spheres, args.density)?,
    };
    let mp = &clump.mass_properties;
    let b = clump.bounding_box();
    if args.json {
        let value = serde_json::json!({
            "spheres": clump.spheres.len(),
            "volume_m3": mp.volume,
            "mass_kg": mp.mass,
            "centre_of_mass_m": [mp.centre_of_mass.x, mp.centre_of_mass.y, mp.centre_of_mass.z],
            "inertia_principal_kg_m2": [
                mp.principal_moments.x, mp.principal_moments.y, mp.principal_moments.z
            ],
            "bounding_box_m": [[b.min.x, b.min.y, b.min.z], [b.max.x, b.max.y, b.max.z]],
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        let axes = mp.principal_axes.to_rotation_matrix();
        println!("{}: {} spheres", path.display(), clump.spheres.len());
        println!("  volume of the union   {:.6e} m³", mp.volume);
        println!(
            "  mass                  {:.6e} kg (density {:.1} kg/m³)",
            mp.mass,
            clump.density()
        );
        println!(
            "  centre of mass        [{:.6e}, {:.6e}, {:.6e}] m",
            mp.centre_of_mass.x, mp.centre_of_mass.y, mp.centre_of_mass.z
        );
        println!(
            "  principal moments     [{:.6e}, {:.6e}, {:.6e}] kg m²",
            mp.principal_moments.x, mp.principal_moments.y, mp.principal_moments.z
        );
        for k in 0..3 {
            let a = axes.matrix().column(k);
            println!("  principal axis {}      [{:+.6}, {:+.6}, {:+.6}]", k + 1, a.x, a.y, a.z);
        }
        println!(
            "  bounding box          [{:.6e}, {:.6e}, {:.6e}] .. [{:.6e}, {:.6e}, {:.6e}] m",
            b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
        );
        println!("  sieve size            {:.6e} m", clump.sieve_size());
    }
    Ok(())
}

fn series(json: bool) -> anyhow::Result<()> {
    let (d, l) = (5e-3, 10e-3);
    let mut rows = Vec::new();
    for balls in [3usize, 4, 5, 7, 16, 253] {
        let model = StrawModel::for_ball_count(d, l, balls);
        let spheres = shapes::straw(d, l, model)?;
        rows.push((format!("{model:?}"), shapes::cylinder_errors(&spheres, d, l)?));
    }
    for rings in [1usize, 3, 4] {
        let spheres = shapes::straw(d, l, StrawModel::Resolved(rings))?;
        rows.push((format!("Resolved({rings})"), shapes::cylinder_errors(&spheres, d, l)?));
    }
    if json {
        let value: Vec<_> = rows
            .iter()
            .map(|(model, e)| serde_json::json!({ "model": model, "errors": e }))
            .collect();
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!("straw 5 mm × 10 mm: errors of the sphere union against the cylinder (signed %)");
        let mut table = Table::new([
            "model",
            "spheres",
            "volume",
            "length",
            "axial inertia",
            "transverse inertia",
        ]);
        for (model, e) in &rows {
            table.row([
                model.clone(),
                e.spheres.to_string(),
                format!("{:+.2}", 100.0 * e.volume),
                format!("{:+.2}", 100.0 * e.length),
                format!("{:+.2}", 100.0 * e.axial_inertia),
                format!("{:+.2}", 100.0 * e.transverse_inertia),
            ]);
        }
        print!("{}", table.render());
        println!("(inertia per unit density, so it includes the volume deficit)");
    }
    Ok(())
}

/// Runs the task.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.series {
        return series(args.json);
    }
    if let Some(path) = &args.info {
        return info(&args, path);
    }
    let spheres = match (&args.model, &args.file) {
        (Some(Model::Straw), _) => {
            let Some(balls) = args.balls else {
                bail!("`--model straw` needs `--balls N` (the study used 3, 4, 5, 7, 16, 253)");
            };
            let d = args.diameter.unwrap_or(5e-3);
            let l = args.length.unwrap_or(10e-3);
            let model = StrawModel::for_ball_count(d, l, balls);
            let spheres = shapes::straw(d, l, model)?;
            let e = shapes::cylinder_errors(&spheres, d, l)?;
            eprintln!(
                "straw {model:?}: {} spheres; vs the cylinder: volume {:+.2} %, length {:+.2} %, \
                 axial inertia {:+.2} %, transverse inertia {:+.2} %",
                spheres.len(),
                100.0 * e.volume,
                100.0 * e.length,
                100.0 * e.axial_inertia,
                100.0 * e.transverse_inertia
            );
            spheres
        }
        (Some(Model::StrawShell), _) => {
            let d = args.diameter.unwrap_or(5e-3);
            let l = args.length.unwrap_or(1.4 * d);
            shapes::hollow_straw(d, l, args.skin, args.sphere_radius)?
        }
        (Some(Model::Film), _) => shapes::study_film()?,
        (None, Some(path)) => read_spheres(path, args.file_scale)?,
        (None, None) => {
            bail!(
                "give one of `--model straw|straw-shell|film`, `--file PATH`, `--info PATH` or `--series`"
            )
        }
    };
    if !(args.scale.is_finite() && args.scale > 0.0) {
        bail!("`--scale` must be positive and finite, got {}", args.scale);
    }
    let spheres = dem_geometry::clump::scale_spheres(&spheres, args.scale);
    // Validates the spheres (non-empty, positive radii) before writing them.
    dem_geometry::mass::validate_spheres(&spheres)?;
    write_spheres(&spheres, args.out.as_deref())
}
