//! `cargo xtask repose IMAGE... [--json] [--overlay DIR] [--pile auto|dark|light] [--band LO:HI]`:
//! the angle of repose of the pile in each image (issues #6, #31).
//!
//! Per image: `{"image", "left_deg", "right_deg", "mean_deg", "left_r2", "right_r2",
//! "base_roll_deg", "warnings"}` (one object for one image, an array for several) on stdout with
//! `--json`, a table otherwise; a flank cut by the image border is `null` (JSON) or `cut` (table) and
//! the mean is the other flank's, with a warning. The mean ± sample sd over the measured images goes
//! to stderr with `--json` (so stdout stays one JSON value) and to stdout without it. `--base YL:YR`
//! gives the base line as its rows at the image's left and right edges instead of detecting it.
//!
//! A batch measures every image it can: an image that cannot be read or measured is reported on
//! stderr with its file name, the others are still printed and their overlays written, and the task
//! exits non-zero at the end naming the failed files. Overlay names are unique (see
//! [`overlay_names`]).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use dem_repose::{
    Band, BaseChoice, FlankFit, MeasureOptions, PileMeasurement, PolarityChoice, draw_overlay,
    mean_sd, measure_file, open_image,
};

/// Which class of the image is the pile.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum PileArg {
    /// The background is the class filling the top rows.
    Auto,
    /// The pile is darker than its background.
    Dark,
    /// The pile is lighter than its background.
    Light,
}

/// Command-line arguments of `cargo xtask repose`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Pile images (PNG or JPEG; EXIF orientation is applied).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write `<stem>_overlay.png` for each image into this directory (inputs sharing a stem get
    /// their parent directory's name in front, then their position if that still collides).
    #[arg(long, value_name = "DIR")]
    pub overlay: Option<PathBuf>,
    /// Which class is the pile.
    #[arg(long, value_enum, default_value = "auto")]
    pub pile: PileArg,
    /// Fitted band as fractions of the pile height, `LO:HI` (default 0.2:0.8: apex and toe excluded).
    #[arg(long, value_name = "LO:HI", value_parser = parse_band)]
    pub band: Option<Band>,
    /// Base line given as its rows (pixels, y down) at the image's left and right edges, `YL:YR`.
    #[arg(long, value_name = "YL:YR", value_parser = parse_pair)]
    pub base: Option<(f64, f64)>,
}

fn parse_pair(text: &str) -> Result<(f64, f64), String> {
    let (a, b) =
        text.split_once(':').ok_or_else(|| format!("`{text}`: expected two numbers as A:B"))?;
    let parse = |s: &str, which: &str| {
        s.trim().parse::<f64>().map_err(|e| format!("`{text}`: {which} value `{s}`: {e}"))
    };
    Ok((parse(a, "first")?, parse(b, "second")?))
}

fn parse_band(text: &str) -> Result<Band, String> {
    let (lo, hi) = parse_pair(text)?;
    Band::new(lo, hi).map_err(|e| e.to_string())
}

/// `None` as JSON null, else the value.
fn json_deg(value: Option<f64>) -> serde_json::Value {
    value.map_or(serde_json::Value::Null, serde_json::Value::from)
}

fn record(path: &Path, m: &PileMeasurement) -> serde_json::Value {
    serde_json::json!({
        "image": path.display().to_string(),
        "left_deg": json_deg(m.left_deg()),
        "right_deg": json_deg(m.right_deg()),
        "mean_deg": m.mean_deg(),
        "left_r2": json_deg(m.left.as_ref().map(|f| f.r_squared)),
        "right_r2": json_deg(m.right.as_ref().map(|f| f.r_squared)),
        "base_roll_deg": m.base_roll_deg(),
        "warnings": m.warnings.iter().map(ToString::to_string).collect::<Vec<_>>(),
    })
}

/// One flank in the table: `left 35.21° ± 0.12° (R² 0.9990)` or `left cut`.
fn flank_text(name: &str, flank: Option<&FlankFit>) -> String {
    match flank {
        Some(f) => format!(
            "{name} {:.2}° ± {:.2}° (R² {:.4})",
            f.angle_rad.to_degrees(),
            f.angle_sd_rad.to_degrees(),
            f.r_squared
        ),
        None => format!("{name} cut"),
    }
}

/// Overlay file names, one per input, unique and deterministic: `<stem>_overlay.png`; inputs
/// sharing a stem get their parent directory's name in front (`<parent>_<stem>_overlay.png`);
/// names that still collide get the input's 1-based position (`<parent>_<stem>_<k>_overlay.png`).
pub fn overlay_names(paths: &[PathBuf]) -> Vec<String> {
    let stem = |p: &Path| {
        p.file_stem().map_or_else(|| "image".to_owned(), |s| s.to_string_lossy().into_owned())
    };
    let parent = |p: &Path| {
        p.parent()
            .and_then(|d| d.file_name())
            .map_or_else(|| "root".to_owned(), |s| s.to_string_lossy().into_owned())
    };
    let count = |names: &[String], name: &str| names.iter().filter(|n| *n == name).count();
    let stems: Vec<String> = paths.iter().map(|p| stem(p)).collect();
    let mut names: Vec<String> = paths
        .iter()
        .zip(&stems)
        .map(|(p, s)| if count(&stems, s) > 1 { format!("{}_{s}", parent(p)) } else { s.clone() })
        .collect();
    let first_pass = names.clone();
    for (k, name) in names.iter_mut().enumerate() {
        if count(&first_pass, name) > 1 {
            *name = format!("{name}_{}", k + 1);
        }
    }
    // A suffixed name can still meet another input's stem (`a_2` beside `a`, `a`): suffix again.
    for k in 0..names.len() {
        while count(&names, &names[k]) > 1 {
            names[k] = format!("{}_{}", names[k], k + 1);
        }
    }
    names.into_iter().map(|n| format!("{n}_overlay.png")).collect()
}

/// Measures every image, prints the results and their mean ± sd, writes overlays if asked. An
/// image that cannot be measured is reported by name on stderr and the others still are; the task
/// fails at the end if any image did.
pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(dir) = &args.overlay {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--overlay: cannot create directory {}", dir.display()))?;
    }
    let overlay_files = overlay_names(&args.images);
    let mut records = Vec::new();
    let mut means = Vec::new();
    let mut table = String::new();
    let mut failures = Vec::new();
    for (path, overlay_file) in args.images.iter().zip(&overlay_files) {
        let mut options = MeasureOptions {
            polarity: match args.pile {
                PileArg::Auto => PolarityChoice::Auto,
                PileArg::Dark => PolarityChoice::Dark,
                PileArg::Light => PolarityChoice::Light,
            },
            band: args.band.unwrap_or_default(),
            ..MeasureOptions::default()
        };
        if let Some((left, right)) = args.base {
            // The right edge's column is only known once the image is read.
            let width = open_image(path).map(|image| image.width()).unwrap_or(2);
            let x_right = f64::from(width.max(2) - 1);
            options.base = BaseChoice::Given { first: [0.0, left], second: [x_right, right] };
        }
        let (image, m) = match measure_file(path, &options) {
            Ok(found) => found,
            Err(e) => {
                eprintln!("error: {e}");
                failures.push(path.clone());
                continue;
            }
        };
        if let Some(dir) = &args.overlay {
            let out = dir.join(overlay_file);
            if let Err(e) = draw_overlay(&image, &m).save(&out) {
                eprintln!("error: {}: cannot write overlay {}: {e}", path.display(), out.display());
                failures.push(path.clone());
            }
        }
        let warnings: String = m.warnings.iter().map(|w| format!("; warning: {w}")).collect();
        table += &format!(
            "{}: {}, {}, mean {:.2}° ± {:.2}°, base roll {:+.2}°, height {:.0} px{warnings}\n",
            path.display(),
            flank_text("left", m.left.as_ref()),
            flank_text("right", m.right.as_ref()),
            m.mean_deg(),
            m.mean_angle_sd_rad.to_degrees(),
            m.base_roll_deg(),
            m.height_px,
        );
        records.push(record(path, &m));
        means.push(m.mean_deg());
    }
    if args.images.is_empty() {
        bail!("no images given");
    }
    let summary_line = match mean_sd(&means) {
        Ok(summary) => format!(
            "mean over {} image(s): {:.2}° ± {:.2}° (sample sd)",
            summary.n, summary.mean, summary.sd
        ),
        Err(_) => "no image could be measured".to_owned(),
    };
    if args.json {
        if !records.is_empty() {
            let value = if args.images.len() == 1 {
                records.remove(0)
            } else {
                serde_json::Value::Array(records)
            };
            println!("{}", serde_json::to_string_pretty(&value)?);
        }
        eprintln!("{summary_line}");
    } else {
        print!("{table}");
        println!("{summary_line}");
    }
    if !failures.is_empty() {
        let names: Vec<String> = failures.iter().map(|p| p.display().to_string()).collect();
        bail!(
            "{} of {} image(s) could not be measured: {}",
            failures.len(),
            args.images.len(),
            names.join(", ")
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(paths: &[&str]) -> Vec<String> {
        overlay_names(&paths.iter().map(PathBuf::from).collect::<Vec<_>>())
    }

    #[test]
    fn overlay_names_are_unique_and_deterministic() {
        assert_eq!(
            names(&["a/pile.jpg", "b/other.png"]),
            ["pile_overlay.png", "other_overlay.png"]
        );
        assert_eq!(
            names(&["day1/pile.jpg", "day2/pile.jpg", "x.png"]),
            ["day1_pile_overlay.png", "day2_pile_overlay.png", "x_overlay.png"]
        );
        // Same stem and same parent name (or the same file twice): the position decides.
        assert_eq!(
            names(&["a/d/pile.jpg", "b/d/pile.png", "pile"]),
            ["d_pile_1_overlay.png", "d_pile_2_overlay.png", "root_pile_overlay.png"]
        );
        let tricky = names(&["a/x.jpg", "b/x.jpg", "a_x.jpg", "c/a/x.jpg"]);
        let mut unique = tricky.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), tricky.len(), "{tricky:?}");
        assert_eq!(tricky, names(&["a/x.jpg", "b/x.jpg", "a_x.jpg", "c/a/x.jpg"]));
    }
}
