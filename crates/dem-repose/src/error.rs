//! Errors of the repose measurement: every one names what was wrong and where.

use std::fmt;

/// One flank of the pile as seen in the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Flank {
    /// The flank on the image's left (rising to the right).
    Left,
    /// The flank on the image's right (falling to the right).
    Right,
}

impl fmt::Display for Flank {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Flank::Left => "left",
            Flank::Right => "right",
        })
    }
}

/// An image border.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Border {
    /// Column 0.
    Left,
    /// The last column.
    Right,
    /// Row 0.
    Top,
}

impl fmt::Display for Border {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Border::Left => "left",
            Border::Right => "right",
            Border::Top => "top",
        })
    }
}

/// "left", "left and top", "left, right and top".
fn border_list(sides: &[Border]) -> String {
    let names: Vec<String> = sides.iter().map(Border::to_string).collect();
    match names.as_slice() {
        [] => "outer".to_owned(),
        [only] => only.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// What can go wrong when reading an image, measuring a pile or rendering spheres.
#[derive(Debug, thiserror::Error)]
pub enum ReposeError {
    /// The file could not be read at all.
    #[error("{name}: cannot read the file: {source}")]
    Io {
        /// The file's name as given.
        name: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not a decodable PNG or JPEG (unknown format, corrupt or truncated).
    #[error("{name}: cannot decode the image (not a PNG/JPEG, corrupt or truncated): {source}")]
    Decode {
        /// The file's (or buffer's) name.
        name: String,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },
    /// The image is smaller than the pipeline can work with.
    #[error("image is {width}×{height} px; at least {min}×{min} px are needed")]
    ImageTooSmall {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// The minimum side in pixels.
        min: u32,
    },
    /// The image has no contrast worth segmenting (blank, uniform, or a lighting gradient only).
    #[error(
        "image is blank or uniform: grey-level spread after background flattening is {spread:.4} \
         of full scale, below the {min:.4} needed to tell a pile from its background"
    )]
    UniformImage {
        /// The 1st–99th percentile spread of the flattened, smoothed grey level (0–1 scale).
        spread: f64,
        /// The minimum spread accepted.
        min: f64,
    },
    /// No near-horizontal edge could serve as the plate's top edge.
    #[error(
        "no base line found: no near-horizontal edge (camera roll within ±{max_roll_deg:.1}°) with a \
         pile standing on it; give the base line explicitly"
    )]
    NoBaseLine {
        /// The roll range searched, in degrees.
        max_roll_deg: f64,
    },
    /// A base was found or given but no pile stands on it.
    #[error("no pile found: {reason}")]
    NoPile {
        /// Why the region found does not qualify.
        reason: String,
    },
    /// The pile reaches the image border so that neither flank is whole within its band.
    #[error(
        "the pile is cut by the image's {} border so that no flank is whole within its band: \
         nothing to measure; reframe the photo",
        border_list(.sides)
    )]
    PileCutByBorder {
        /// The borders the pile reaches (left, right, top, in that order).
        sides: Vec<Border>,
    },
    /// Measuring one file failed: the file's name and the measurement's error.
    #[error("{name}: {source}")]
    InFile {
        /// The file's name as given.
        name: String,
        /// What went wrong in it.
        #[source]
        source: Box<ReposeError>,
    },
    /// A flank has too few edge points in its band to fit a line.
    #[error(
        "{flank} flank: only {found} edge points between {lo:.2} and {hi:.2} of the pile height; \
         at least {required} are needed (pile too small in the image, or band too narrow)"
    )]
    TooFewEdgePoints {
        /// The flank.
        flank: Flank,
        /// Points found.
        found: usize,
        /// Points required ([`crate::MIN_EDGE_POINTS`] unless configured).
        required: usize,
        /// Band lower fraction.
        lo: f64,
        /// Band upper fraction.
        hi: f64,
    },
    /// The fitted flank does not rise towards the apex.
    #[error(
        "{flank} flank does not rise towards the apex (fitted slope {slope:.3}): not a pile outline"
    )]
    FlankNotRising {
        /// The flank.
        flank: Flank,
        /// The fitted slope in the flank's own parametrisation.
        slope: f64,
    },
    /// An option is out of its range.
    #[error("invalid option `{field}`: {reason}")]
    InvalidOption {
        /// The option's name.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A sphere has a non-finite position or a non-positive radius.
    #[error("sphere {index}: {reason}")]
    InvalidSphere {
        /// Index in the input slice.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// Nothing to render or measure.
    #[error("no spheres given (or none above the base)")]
    NoSpheres,
    /// Values cannot be combined.
    #[error("cannot combine measurements: {reason}")]
    Combine {
        /// Why.
        reason: String,
    },
}
