//! The angle of repose from pile images, photographed and simulated alike.
//!
//! One measurement code reads both the photos of physical piles and the rendered silhouettes of
//! simulated ones, so that the comparison between them is fair and the method's own error is a known
//! term of the sim-to-real gap budget.
//!
//! # Pipeline ([`measure_pile`])
//! Images whose longer side exceeds [`MeasureOptions::max_working_side`] (1600 px) are analysed
//! downscaled; every result is reported in original pixels.
//! 1. **Grey channel**: luma (BT.709 weights) or one of R, G, B, whichever separates two classes
//!    best by Otsu's criterion η = σ²_between/σ²_total (a colour channel must beat luma by 0.02: a
//!    brown pile on a blue board separates in a colour channel even when the luma does not).
//! 2. **Background flattening**: illumination is taken as multiplicative, `I = L(x, y)·ρ`, so
//!    `ln I = P₂(x, y) + δ·[upper class] + c` with `P₂` a quadratic surface. `P₂`, δ and c are fitted
//!    by least squares on a ≈20 000-pixel grid, classes split by Otsu in `ln I`; within each of three
//!    rounds the fit is trimmed six times (residuals beyond max(3σ, 0.02), σ = 1.4826·MAD), and the
//!    image is divided by `exp(P₂ − c)`. Segmentation and base detection use this image; the edges
//!    are located on the image flattened again from the pixels above the found base only, where
//!    nothing but pile and background is seen (a plate or table is a third albedo that bends `P₂`).
//!    Otsu's threshold on the flattened image (smoothed, σ = 1 px) gives the pile mask, cleaned by a
//!    morphological opening then closing (radius `min(W, H)/400`, at least 1 px).
//! 3. **Pile class** (dark and light backdrops alike): the background is first taken to be the
//!    Otsu class holding most of the *border* pixels (the top row and the first and last columns
//!    over the top 60 % of the rows; the bottom is left out, where a table or the plate may fill
//!    the sides), the pile the other class. If no pile stands on a base in that polarity (steps 4–5),
//!    the other polarity is tried: a dark board in front of a light wall puts the wall's class on
//!    the top row although the pile stands against the board. A pile clear of the border in either
//!    polarity wins over a pile cut by it in either; the preferred polarity's error is reported
//!    when neither finds a pile. [`PolarityChoice::Dark`] or [`PolarityChoice::Light`] forces one.
//! 4. **Base line**: a Hough transform of near-horizontal edges (`|∂I/∂y| ≥ 2|∂I/∂x|`, above a noise
//!    threshold) for camera rolls within ±[`MeasureOptions::max_roll_rad`] (3°) gives up to 12
//!    candidate lines, strongest first; a line that comes within 6 px of a stronger one anywhere across
//!    the image is suppressed (edges of a level scene are parallel). The base is the strongest
//!    candidate on which a pile stands: the largest pile-class region touching it from above that
//!    (a) is at least 2 % of the image height (and 8 px) tall, (b) touches the line along at least
//!    half its widest width, (c) narrows upwards (widths at 15, 40, 65 % of its height strictly
//!    decreasing, the last under 85 % of the first), and (d) does not reach the image border. From
//!    there the base moves down to a lower candidate carrying a taller such region that keeps
//!    widening below the current line (≥ 0.25 px per row and ≥ 3 px): a backdrop edge crossing
//!    behind the pile. Then it moves up to a higher candidate when the region below it is a rectangle
//!    of near-constant width that steps inwards across it: a plate that segments as pile. The chosen
//!    line is refined to sub-pixel precision (per column the |∂I/∂y| maximum within ±4 then ±2 px,
//!    parabolic interpolation, Huber line fit), giving the roll and its standard error. The base can
//!    also be given ([`BaseChoice::Given`]).
//! 5. **Pile region**: the largest pile-class region on the base. A region that reaches the top
//!    border through a narrow neck (narrowest row between 30 and 90 % of its height under 35 % of its
//!    widest, and staying that narrow over at least 5 % of the height above it: a cone cut by the top
//!    border keeps narrowing) is cut at the neck: a funnel outlet buried in the apex (fixed-funnel
//!    test). Regions clear of the border are preferred; only when none qualifies on any base is a
//!    region reaching the left, right or top border measured (one spanning the frame from side to
//!    side only if it narrows upwards like a pile: otherwise it is a band, table or backdrop).
//! 6. **Cut piles**: a flank is *whole* when none of its band's height rows (step 7, ±1 row)
//!    reaches the image border on its side. Whole flanks are measured; a cut one is left out
//!    ([`PileMeasurement::left`]/[`PileMeasurement::right`] `None`, [`MeasureWarning::FlankCut`]) and
//!    the mean is the other flank's. A border reaching only rows below the band gives
//!    [`MeasureWarning::ToeCut`] (rows within 3 px of the base are the base edge's blur and do not
//!    count); an apex in the top row gives [`MeasureWarning::ApexCut`] and the height is the visible
//!    one. No whole flank, or an apex cut by a side border (the height, hence the band, unknown), is
//!    [`ReposeError::PileCutByBorder`], naming the borders. Region shape tests (step 5's "narrows
//!    upwards") count heights from the lowest row above every cut row.
//! 7. **Flank bands**: the pile height `H` is the apex height above the base. Each flank is measured
//!    between `lo·H` and `hi·H` ([`Band`], default 0.20–0.80: the rounded apex and the flared toe are
//!    left out; piles whose toe or apex deviations reach further need a narrower band).
//! 8. **Sub-pixel edges**: rough edge points are the region's outermost pixel per height row; then,
//!    three times, profiles ±12 px long are laid across the current line (along the base for flanks
//!    steeper than 45°, one per pixel of height; normal to it otherwise, one per pixel along it) and
//!    the edge position is the integral estimator `t* = ∫ f(t) dt − w`, with
//!    `f = (I − I_out)/(I_in − I_out)` over `t ∈ [−w, w]` and the levels the medians of the outer
//!    5 px at each end. It is exact for any symmetric blur of a step (area conservation) and averages
//!    texture noise instead of picking one threshold crossing. Profiles with a level contrast under
//!    30 % of the global one, or whose edge falls outside the central ±6 px, are dropped.
//! 9. **Fits**: ordinary least squares and a Huber M-estimate (k = 1.345, MAD scale, iteratively
//!    reweighted) of the measured coordinate on the controlled one. The reported angle is the Huber
//!    fit's ([`FlankFit::angle_rad`]), with R² of that line; the least-squares angle is kept alongside.
//!    The uncertainty is the slope's standard error, inflated by `(1 + ρ₁)/(1 − ρ₁)` for the lag-1
//!    autocorrelation ρ₁ of the residuals (neighbouring profiles share blur and texture), propagated
//!    through the arctangent and combined in quadrature with the base roll's standard error (a roll
//!    error adds to one flank and subtracts from the other, so it cancels in the mean angle).
//!    A flank needs [`MIN_EDGE_POINTS`] (20) edge points, else [`ReposeError::TooFewEdgePoints`].
//!
//! # Known limits
//! Shadows cast on the background beside the pile segment as pile; a backdrop band that segments as
//! pile merges with the pile's foot and is cut off as a band, so the base lands on its upper edge
//! (give the base); a pile as wide as a plate that segments as pile puts the base at the plate's
//! bottom edge (angles unaffected while the plate is under 25 % of the pile height; the height is
//! not). Lines parallel to the true base leave the angles unchanged but shift the band. With the
//! apex cut, the band is a fraction of the visible height: when much of the pile is out of frame
//! its lower limit can reach the flared toe (a narrower band helps).
//!
//! # Simulated piles ([`silhouette`])
//! [`render_silhouette`] draws an orthographic side view of a set of spheres from any azimuth, with an
//! anti-aliased plate and background, i.e. the same kind of image the pipeline reads.
//! [`geometric_angle`] measures the angle straight from the surface spheres (highest sphere top per
//! azimuthal sector and radial bin, fitted in the same height band), so the image method's bias on
//! simulated piles is known.
//!
//! # Combining ([`combine`])
//! Several azimuths of one pile and repeated piles combine into a mean ± sample standard deviation,
//! as the study did ([`combine_piles`]).
//!
//! # Files and batches
//! [`measure_file`] reads and measures one file; every error it returns names the file
//! ([`ReposeError::InFile`] wraps a measurement error), so a batch can report each failure and go
//! on. [`draw_overlay`] writes the angles on the overlay ([`overlay_label`]) in a built-in 5×7
//! bitmap font.
//!
//! Coordinates are image pixels (x right, y down) unless stated; angles are radians inside, degrees
//! only in names that say so. The library reads no files except through [`open_image`].

mod base;
pub mod combine;
mod error;
mod fit;
mod grey;
mod load;
mod measure;
pub mod overlay;
pub mod silhouette;

pub use combine::{MeanSd, combine_piles, mean_sd};
pub use error::{Border, Flank, ReposeError};
pub use fit::LineFit;
pub use load::{decode_image, measure_file, open_image};
pub use measure::{
    Band, BaseChoice, BaseLine, FlankFit, MIN_EDGE_POINTS, MeasureOptions, MeasureWarning,
    PileMeasurement, Polarity, PolarityChoice, Sampling, measure_pile,
};
pub use overlay::{draw_overlay, overlay_label};
pub use silhouette::{
    GeometricAngle, GeometricOptions, SilhouetteOptions, Sphere, geometric_angle, render_silhouette,
};
