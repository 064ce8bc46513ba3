//! The measurement pipeline: image → base line → pile region → flank edges → fitted angles.
//! The steps and their equations are described in the crate documentation.

use image::{DynamicImage, GenericImageView, GrayImage, Luma};
use imageproc::region_labelling::{Connectivity, connected_components};

use crate::base::{self, Gradients, Line};
use crate::error::{Border, Flank, ReposeError};
use crate::fit::{self, LineFit};
use crate::grey::{self, Grey};

/// The fewest edge points a flank needs (in its band, at the working resolution) for a fit. With one
/// point per pixel row or column this means a flank at least 20 px long in the band: below that one
/// pixel of edge error is over 3° of angle, not a measurement worth reporting.
pub const MIN_EDGE_POINTS: usize = 20;

/// Minimum 1–99 % grey-level spread (0–1 scale) after flattening for an image to be segmented: about
/// 13 grey levels of 255, above what smoothed sensor noise alone produces.
const MIN_SPREAD: f64 = 0.05;

/// Smallest image side accepted, in pixels.
const MIN_SIDE: u32 = 32;

/// Which class of the segmented image is the pile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Polarity {
    /// The pile is darker than its background.
    Dark,
    /// The pile is lighter than its background.
    Light,
}

impl Polarity {
    /// The opposite polarity.
    pub fn other(self) -> Self {
        match self {
            Polarity::Dark => Polarity::Light,
            Polarity::Light => Polarity::Dark,
        }
    }
}

/// How the pile's class is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum PolarityChoice {
    /// The background is the class holding most of the border pixels (top row, side columns over
    /// the top 60 %); if no pile stands on a base in that polarity, the other one is tried (see
    /// the crate docs).
    #[default]
    Auto,
    /// The pile is the dark class.
    Dark,
    /// The pile is the light class.
    Light,
}

/// The height band of each flank that is fitted, as fractions of the pile height above the base.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Band {
    /// Lower fraction (default 0.20: leaves out the toe, where piles flare onto the plate).
    pub lo: f64,
    /// Upper fraction (default 0.80: leaves out the rounded apex under the funnel).
    pub hi: f64,
}

impl Default for Band {
    fn default() -> Self {
        Self { lo: 0.20, hi: 0.80 }
    }
}

impl Band {
    /// A band `lo..hi` with `0 ≤ lo < hi ≤ 1` and `hi − lo ≥ 0.1`.
    pub fn new(lo: f64, hi: f64) -> Result<Self, ReposeError> {
        let band = Self { lo, hi };
        band.validate()?;
        Ok(band)
    }

    fn validate(&self) -> Result<(), ReposeError> {
        if !(self.lo >= 0.0 && self.hi <= 1.0 && self.hi - self.lo >= 0.1) {
            return Err(ReposeError::InvalidOption {
                field: "band",
                reason: format!(
                    "{}:{} must satisfy 0 ≤ lo < hi ≤ 1 with hi − lo ≥ 0.1",
                    self.lo, self.hi
                ),
            });
        }
        Ok(())
    }
}

/// Where the base line comes from.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum BaseChoice {
    /// Detected as the plate's top edge.
    #[default]
    Detect,
    /// Given by two points on it, in original image pixels (x right, y down).
    Given {
        /// A point on the base line.
        first: [f64; 2],
        /// Another point on it, at a different x.
        second: [f64; 2],
    },
}

/// Options of [`measure_pile`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeasureOptions {
    /// Which class is the pile.
    pub polarity: PolarityChoice,
    /// The fitted height band.
    pub band: Band,
    /// Detected or given base line.
    pub base: BaseChoice,
    /// Largest camera roll searched for the base line, radians (default 3°).
    pub max_roll_rad: f64,
    /// Images with a longer side are downscaled to this many pixels for the analysis (default 1600);
    /// results are reported in original pixels.
    pub max_working_side: u32,
    /// Fewest edge points per flank (default [`MIN_EDGE_POINTS`]).
    pub min_edge_points: usize,
    /// Half-length of the edge profiles in working pixels (default 12; edge levels are taken over
    /// the outer 5 px at each end, so the blur's half-width must stay under about 6 px).
    pub profile_half_width_px: f64,
    /// Gaussian smoothing before segmentation and edge location, working pixels (default 1.0).
    pub smoothing_sigma_px: f32,
}

impl Default for MeasureOptions {
    fn default() -> Self {
        Self {
            polarity: PolarityChoice::Auto,
            band: Band::default(),
            base: BaseChoice::Detect,
            max_roll_rad: 3.0f64.to_radians(),
            max_working_side: 1600,
            min_edge_points: MIN_EDGE_POINTS,
            profile_half_width_px: 12.0,
            smoothing_sigma_px: 1.0,
        }
    }
}

impl MeasureOptions {
    fn validate(&self) -> Result<(), ReposeError> {
        self.band.validate()?;
        let bad = |field: &'static str, reason: &str| {
            Err(ReposeError::InvalidOption { field, reason: reason.to_owned() })
        };
        if !(self.max_roll_rad > 0.0 && self.max_roll_rad <= 20f64.to_radians()) {
            return bad("max_roll_rad", "must be in (0, 20°]");
        }
        if self.max_working_side < 64 {
            return bad("max_working_side", "must be at least 64 px");
        }
        if self.min_edge_points < 5 {
            return bad("min_edge_points", "must be at least 5");
        }
        if !(self.profile_half_width_px >= 6.0 && self.profile_half_width_px <= 100.0) {
            return bad("profile_half_width_px", "must be in [6, 100] px");
        }
        if !(self.smoothing_sigma_px >= 0.0 && self.smoothing_sigma_px <= 10.0) {
            return bad("smoothing_sigma_px", "must be in [0, 10] px");
        }
        if let BaseChoice::Given { first, second } = self.base
            && !(first.iter().chain(&second).all(|v| v.is_finite())
                && (second[0] - first[0]).abs() >= 1.0)
        {
            return bad("base", "needs two finite points at least 1 px apart in x");
        }
        Ok(())
    }
}

/// The base line in original image pixels.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BaseLine {
    /// The line's point at the image's left edge (x = 0).
    pub left: [f64; 2],
    /// The line's point at the image's right edge (x = width − 1).
    pub right: [f64; 2],
    /// Camera roll: the base's angle to the image rows, positive when it rises to the right, rad.
    pub roll_rad: f64,
    /// Standard error of the roll (0 for a given base), rad.
    pub roll_sd_rad: f64,
}

/// How a flank's edge profiles were laid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Sampling {
    /// Profiles along the base, one per pixel of height (flanks steeper than 45°).
    AlongBase,
    /// Profiles normal to the base, one per pixel along it (flanks of 45° or less).
    AcrossBase,
}

/// One flank's fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FlankFit {
    /// Which flank.
    pub flank: Flank,
    /// The reported angle to the base (the Huber fit's), rad.
    pub angle_rad: f64,
    /// Its standard uncertainty (fit, with residual autocorrelation, and base roll), rad.
    pub angle_sd_rad: f64,
    /// Fit quality R² of the reported line.
    pub r_squared: f64,
    /// The ordinary least-squares angle, rad.
    pub least_squares_angle_rad: f64,
    /// Edge points fitted.
    pub points: usize,
    /// Profile direction.
    pub sampling: Sampling,
    /// The edge points, original image pixels.
    pub edge_points: Vec<[f64; 2]>,
    /// The fitted line from the band's bottom to its top, original image pixels.
    pub line: [[f64; 2]; 2],
}

/// The result of measuring one pile image.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PileMeasurement {
    /// The left flank; `None` when the image border cuts it within its band (see `warnings`).
    pub left: Option<FlankFit>,
    /// The right flank; `None` when the image border cuts it within its band (see `warnings`).
    pub right: Option<FlankFit>,
    /// Mean of the measured flank angles (the one whole flank's angle when only one is), rad.
    pub mean_angle_rad: f64,
    /// Its standard uncertainty (the base roll cancels in a two-flank mean; a single flank keeps
    /// it), rad.
    pub mean_angle_sd_rad: f64,
    /// The base line used.
    pub base: BaseLine,
    /// The pile's apex height above the base, original pixels.
    pub height_px: f64,
    /// The band used.
    pub band: Band,
    /// The pile's class.
    pub polarity: Polarity,
    /// The band's lower and upper limit lines across the pile, original pixels.
    pub band_lines: [[[f64; 2]; 2]; 2],
    /// Boundary pixels of the pile region, original pixels.
    pub contour: Vec<[f32; 2]>,
    /// Original image width and height.
    pub image_size: [u32; 2],
    /// What limits this measurement (a flank or the apex cut by the image border), empty when
    /// the pile is whole in the frame.
    pub warnings: Vec<MeasureWarning>,
}

/// A limitation of one measurement that does not prevent it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum MeasureWarning {
    /// The image border cuts the pile below `flank`'s band (its toe): that flank is still
    /// measured, from its whole band.
    ToeCut {
        /// The flank whose toe is cut.
        flank: Flank,
        /// The border that cuts it.
        border: Border,
    },
    /// The image border cuts `flank` within its band: that flank is not measured and the mean
    /// angle is the other flank's alone.
    FlankCut {
        /// The flank left out.
        flank: Flank,
        /// The border that cuts it.
        border: Border,
    },
    /// The apex is cut by the top border: the height is the visible height, so the band is a
    /// fraction of it rather than of the true apex height. (An apex cut by a side border is
    /// refused: nothing tells how high the pile is.)
    ApexCut,
}

impl std::fmt::Display for MeasureWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeasureWarning::ToeCut { flank, border } => write!(
                f,
                "the {border} border cuts the {flank} flank's toe (below the band): measured from \
                 its whole band"
            ),
            MeasureWarning::FlankCut { flank, border } => write!(
                f,
                "the {border} border cuts the {flank} flank within its band: not measured, the \
                 angle is the other flank's"
            ),
            MeasureWarning::ApexCut => f.write_str(
                "the apex is cut by the top border: height and band are taken from the visible \
                 height",
            ),
        }
    }
}

impl PileMeasurement {
    /// Left flank angle in degrees (`None` when that flank is cut by the border).
    pub fn left_deg(&self) -> Option<f64> {
        self.left.as_ref().map(|f| f.angle_rad.to_degrees())
    }
    /// Right flank angle in degrees (`None` when that flank is cut by the border).
    pub fn right_deg(&self) -> Option<f64> {
        self.right.as_ref().map(|f| f.angle_rad.to_degrees())
    }
    /// Whether both flanks were measured.
    pub fn both_flanks(&self) -> bool {
        self.left.is_some() && self.right.is_some()
    }
    /// Mean angle in degrees.
    pub fn mean_deg(&self) -> f64 {
        self.mean_angle_rad.to_degrees()
    }
    /// Camera roll in degrees.
    pub fn base_roll_deg(&self) -> f64 {
        self.base.roll_rad.to_degrees()
    }
}

/// The base's frame in working pixels: `u` along the base (rightwards), `v` height above it.
#[derive(Debug, Clone, Copy)]
struct Frame {
    origin: [f64; 2],
    along: [f64; 2],
    up: [f64; 2],
}

impl Frame {
    fn from_line(line: &Line) -> Self {
        let norm = (1.0 + line.slope * line.slope).sqrt();
        Self {
            origin: [line.x_c, line.y_c],
            along: [1.0 / norm, line.slope / norm],
            up: [line.slope / norm, -1.0 / norm],
        }
    }
    fn uv(&self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.origin[0], y - self.origin[1]);
        (dx * self.along[0] + dy * self.along[1], dx * self.up[0] + dy * self.up[1])
    }
    fn xy(&self, u: f64, v: f64) -> (f64, f64) {
        (
            self.origin[0] + u * self.along[0] + v * self.up[0],
            self.origin[1] + u * self.along[1] + v * self.up[1],
        )
    }
}

/// The pile-class region standing on a base: membership, size and per-height-row extents.
#[derive(Clone)]
struct Region {
    member: Vec<bool>,
    area: usize,
    height: f64,
    /// For each integer height row `k` (v in [k, k+1)): the extreme `u` of its pixels.
    rows: Vec<Option<(f64, f64)>>,
    /// The first image border the region reaches (raster order), if any.
    border: Option<Border>,
    /// Per height row: whether the row has a pixel in the image's first column.
    cut_left: Vec<bool>,
    /// Per height row: whether the row has a pixel in the image's last column.
    cut_right: Vec<bool>,
    /// Whether the region has a pixel in the image's top row.
    touches_top: bool,
    /// Pixels within 2.5 px above the base.
    touching: usize,
    /// Width of the widest height row.
    widest: f64,
}

impl Region {
    /// Stands on the base along at least half its widest width (not just a corner cut by a
    /// slanted line).
    fn stands_on_base(&self) -> bool {
        self.touching as f64 >= 0.5 * self.widest
    }

    /// Narrows upwards like a pile: widths at 15, 40 and 65 % of the height strictly decrease, the
    /// last below 85 % of the first (a plate or a backdrop band keeps its width). Heights count
    /// from the lowest row above every row the image border cuts (whose widths are not the pile's).
    fn is_hill(&self) -> bool {
        let first_whole = (0..self.rows.len())
            .rev()
            .find(|&k| {
                self.cut_left.get(k).is_some_and(|&c| c)
                    || self.cut_right.get(k).is_some_and(|&c| c)
            })
            .map_or(0, |k| k + 1);
        let span = self.height - first_whole as f64;
        let width = |f: f64| {
            let k = first_whole + (f * span) as usize;
            (k.saturating_sub(1)..=k + 1)
                .filter_map(|j| self.width_at(j))
                .fold(None, |m: Option<f64>, w| Some(m.map_or(w, |m| m.max(w))))
        };
        match (width(0.15), width(0.40), width(0.65)) {
            (Some(a), Some(b), Some(c)) => a > b && b > c && c <= 0.85 * a,
            _ => false,
        }
    }

    fn width_at(&self, k: usize) -> Option<f64> {
        self.rows.get(k).copied().flatten().map(|(a, b)| b - a)
    }

    /// Whether a height row in `rows` reaches the image border on the side of `flank`.
    fn flank_cut_within(&self, flank: Flank, rows: std::ops::RangeInclusive<usize>) -> bool {
        let cut = match flank {
            Flank::Left => &self.cut_left,
            Flank::Right => &self.cut_right,
        };
        rows.filter_map(|k| cut.get(k)).any(|&c| c)
    }

    /// The border on the side of `flank`.
    fn flank_border(flank: Flank) -> Border {
        match flank {
            Flank::Left => Border::Left,
            Flank::Right => Border::Right,
        }
    }

    /// The image borders the region reaches: left, right, top, in that order.
    fn borders(&self) -> Vec<Border> {
        let mut sides = Vec::new();
        if self.cut_left.iter().any(|&c| c) {
            sides.push(Border::Left);
        }
        if self.cut_right.iter().any(|&c| c) {
            sides.push(Border::Right);
        }
        if self.touches_top {
            sides.push(Border::Top);
        }
        sides
    }
}

/// The pile-class components standing on a base, by how they meet the image border.
struct RegionsOn {
    /// The best region clear of the image border (the largest, or a pile cut from a funnel).
    clear: Option<Region>,
    /// The largest region reaching the left, right or top border (but not both sides).
    cut: Option<Region>,
    /// The largest region spanning the frame from side to side (a band, or a pile cut on both
    /// sides): never measured, only named in errors.
    spanning: Option<Region>,
}

impl RegionsOn {
    /// The region of the given kind: clear of the border, or cut by it.
    /// A region spanning the frame counts as cut when it narrows upwards like a pile (its toes cut
    /// by both sides); a band keeps its width.
    fn of_kind(self, kind: RegionKind) -> Option<Region> {
        match kind {
            RegionKind::Clear => self.clear,
            RegionKind::Cut => {
                let spanning = self.spanning.filter(Region::is_hill);
                match (self.cut, spanning) {
                    (Some(c), Some(s)) => Some(if s.area > c.area { s } else { c }),
                    (c, s) => c.or(s),
                }
            }
        }
    }
}

/// Which regions a search accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RegionKind {
    /// Only regions clear of the image border.
    Clear,
    /// Only regions reaching the left, right or top border (measured from their whole flanks).
    Cut,
}

/// The pile-class components touching the base from above (see [`RegionsOn`]).
fn regions_on(mask: &GrayImage, frame: &Frame) -> RegionsOn {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let mut clipped = GrayImage::new(w as u32, h as u32);
    let mut vs = vec![0.0f64; w * h];
    for y in 0..h {
        for x in 0..w {
            let (_, v) = frame.uv(x as f64, y as f64);
            vs[y * w + x] = v;
            if v > 0.0 && mask.get_pixel(x as u32, y as u32)[0] > 0 {
                clipped.put_pixel(x as u32, y as u32, Luma([255]));
            }
        }
    }
    let labels = connected_components(&clipped, Connectivity::Eight, Luma([0u8]));
    let count = labels.pixels().map(|p| p[0]).max().unwrap_or(0) as usize;
    let mut area = vec![0usize; count + 1];
    let mut touching = vec![0usize; count + 1];
    let mut border: Vec<Option<Border>> = vec![None; count + 1];
    let mut sides = vec![(false, false); count + 1];
    for y in 0..h {
        for x in 0..w {
            let l = labels.get_pixel(x as u32, y as u32)[0] as usize;
            if l == 0 {
                continue;
            }
            area[l] += 1;
            if vs[y * w + x] <= 2.5 {
                touching[l] += 1;
            }
            if x == 0 {
                sides[l].0 = true;
            }
            if x + 1 == w {
                sides[l].1 = true;
            }
            if border[l].is_none() {
                border[l] = if x == 0 {
                    Some(Border::Left)
                } else if x + 1 == w {
                    Some(Border::Right)
                } else if y == 0 {
                    Some(Border::Top)
                } else {
                    None
                };
            }
        }
    }
    let spans = |l: usize| sides[l].0 && sides[l].1;
    let largest = |want_border: bool| {
        (1..=count)
            .filter(|&l| touching[l] > 0 && !spans(l))
            .filter(|&l| border[l].is_some() == want_border)
            .max_by_key(|&l| area[l])
    };
    // A region spanning the image from side to side is a band (table, backdrop), not a pile.
    let spanning_label =
        (1..=count).filter(|&l| touching[l] > 0 && spans(l)).max_by_key(|&l| area[l]);
    let build = |label: usize| {
        let mut member = vec![false; w * h];
        let mut height: f64 = 0.0;
        let mut rows: Vec<Option<(f64, f64)>> = Vec::new();
        let mut cut_left: Vec<bool> = Vec::new();
        let mut cut_right: Vec<bool> = Vec::new();
        let mut touches_top = false;
        for y in 0..h {
            for x in 0..w {
                if labels.get_pixel(x as u32, y as u32)[0] as usize != label {
                    continue;
                }
                member[y * w + x] = true;
                let (u, v) = frame.uv(x as f64, y as f64);
                height = height.max(v);
                let k = v.floor() as usize;
                if rows.len() <= k {
                    rows.resize(k + 1, None);
                    cut_left.resize(k + 1, false);
                    cut_right.resize(k + 1, false);
                }
                rows[k] = Some(match rows[k] {
                    None => (u, u),
                    Some((a, b)) => (a.min(u), b.max(u)),
                });
                cut_left[k] |= x == 0;
                cut_right[k] |= x + 1 == w;
                touches_top |= y == 0;
            }
        }
        let widest = rows.iter().flatten().map(|(a, b)| b - a).fold(0.0, f64::max);
        Region {
            member,
            area: area[label],
            height,
            rows,
            border: border[label],
            cut_left,
            cut_right,
            touches_top,
            touching: touching[label],
            widest,
        }
    };
    let clear = largest(false).map(&build);
    let cut = largest(true).map(&build);
    let spanning = spanning_label.map(&build);
    // A pile joined to a funnel (or its stand) reaching the top border: cut at the neck.
    let trimmed = cut
        .as_ref()
        .filter(|r| r.border == Some(Border::Top))
        .and_then(|r| trim_neck(r, frame, w, h));
    let clear = match (clear, trimmed) {
        (Some(c), Some(t)) if t.area > c.area => Some(t),
        (None, Some(t)) => Some(t),
        (c, _) => c,
    };
    RegionsOn { clear, cut, spanning }
}

/// Cuts a region at its narrowest row between 30 % and 90 % of its height when that row is under 35 %
/// of the widest and the region stays that narrow (or widens) over at least 5 % of its height (10
/// rows) above it: a funnel outlet buried in the apex, as in the fixed-funnel test, and not a cone
/// whose apex is cut by the top border (which keeps narrowing up to it). Keeps what lies below.
/// `None` if there is no such neck or the rest still touches a border.
fn trim_neck(region: &Region, frame: &Frame, w: usize, h: usize) -> Option<Region> {
    // The top 10 % (at least 10 rows) is left out: rows there are cut short by the image border.
    let n = (region.height - (0.1 * region.height).max(10.0)).max(0.0) as usize;
    let lo = (0.3 * region.height) as usize;
    let narrowest = (lo..n).filter_map(|k| region.width_at(k)).fold(f64::INFINITY, f64::min);
    if narrowest.is_nan() || narrowest > 0.35 * region.widest {
        return None;
    }
    // The lowest row as narrow as the neck (within 5 % + 2 px): the junction of pile and funnel.
    let tolerance = 1.05 * narrowest + 2.0;
    let neck = (lo..n).find(|&k| region.width_at(k).is_some_and(|wk| wk <= tolerance))?;
    // A tube (or a widening funnel) above the neck, not the narrowing tip of a cut cone.
    let stretch = (0.05 * region.height).max(10.0) as usize;
    // (A cone's widths fall steadily, so its rows within the tolerance all lie just under `n`.)
    if n < neck + stretch {
        return None;
    }
    let mut member = region.member.clone();
    let mut height: f64 = 0.0;
    let mut area = 0;
    let mut border = None;
    for y in 0..h {
        for x in 0..w {
            if !member[y * w + x] {
                continue;
            }
            let (_, v) = frame.uv(x as f64, y as f64);
            if v >= neck as f64 + 1.0 {
                member[y * w + x] = false;
                continue;
            }
            area += 1;
            height = height.max(v);
            if x == 0 {
                border = Some(Border::Left);
            } else if x + 1 == w {
                border = Some(Border::Right);
            } else if y == 0 {
                border = Some(Border::Top);
            }
        }
    }
    if border.is_some() {
        return None;
    }
    let mut rows = region.rows.clone();
    rows.truncate(neck + 1);
    Some(Region {
        member,
        area,
        height,
        rows,
        border: None,
        cut_left: vec![false; neck + 1],
        cut_right: vec![false; neck + 1],
        touches_top: false,
        touching: region.touching,
        widest: region.widest,
    })
}

/// Whether the region standing on the lower line ends in a plate below `rise` (the upper
/// candidate's height above it): a rectangle of near-constant width, then a step inwards.
fn plate_shoulder(region: &Region, rise: f64) -> bool {
    if rise < 2.0 || rise > 0.5 * region.height {
        return false;
    }
    let top = (rise - 2.0).floor().max(1.0) as usize;
    let mut widths: Vec<f64> = (1..=top).filter_map(|k| region.width_at(k)).collect();
    if widths.is_empty() {
        return false;
    }
    let (min, max) =
        widths.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let median = fit::median_of(&mut widths);
    let above = (rise + 2.0).round() as usize;
    let Some(width_above) = region.width_at(above) else { return false };
    max - min <= 0.03 * median + 3.0 && width_above <= 0.97 * median - 3.0
}

/// Whether the region standing on a lower line keeps widening downwards over its bottom `drop`
/// rows (a flank crossing a backdrop edge), rather than keeping its width (a plate).
fn flank_continues(region: &Region, drop: f64) -> bool {
    let top = (drop - 1.0).floor().max(1.0) as usize;
    match (region.width_at(1), region.width_at(top), region.width_at(top + 2)) {
        (Some(bottom), Some(upper), Some(above)) => {
            // At least 0.25 px of widening per row (flanks under ≈83°) and 3 px in all.
            bottom > upper + (0.25 * (top as f64 - 1.0)).max(3.0) && above < bottom
        }
        _ => false,
    }
}

struct DetectedBase {
    frame: Frame,
    line: Line,
    slope_se: f64,
}

fn detect_base(
    grad: &Gradients,
    mask: &GrayImage,
    opts: &MeasureOptions,
    min_height: f64,
    kind: RegionKind,
) -> Result<DetectedBase, ReposeError> {
    let candidates = base::hough_candidates(grad, opts.max_roll_rad, 12);
    if candidates.is_empty() {
        return Err(ReposeError::NoBaseLine { max_roll_deg: opts.max_roll_rad.to_degrees() });
    }
    let qualifies = |r: &Region| r.height >= min_height && r.stands_on_base() && r.is_hill();
    let region_on = |line: &Line| regions_on(mask, &Frame::from_line(line)).of_kind(kind);
    // Candidates come strongest first: start from the best-supported line with a pile on it.
    let mut cut: Option<(usize, Vec<Border>)> = None;
    let mut start = None;
    for (i, line) in candidates.iter().enumerate() {
        let found = regions_on(mask, &Frame::from_line(line));
        let others = [&found.cut, &found.spanning];
        for r in others.into_iter().flatten().filter(|r| qualifies(r)) {
            if cut.as_ref().is_none_or(|(a, _)| r.area > *a) {
                cut = Some((r.area, r.borders()));
            }
        }
        if let Some(r) = found.of_kind(kind).filter(&qualifies) {
            start = Some((i, r));
            break;
        }
    }
    let Some((mut current, mut region)) = start else {
        return Err(match cut {
            Some((_, sides)) if kind == RegionKind::Clear => ReposeError::PileCutByBorder { sides },
            _ => ReposeError::NoPile {
                reason: format!(
                    "no hill-shaped pile-class region at least {min_height:.0} px tall stands on \
                     any of the {} near-horizontal edges found",
                    candidates.len()
                ),
            },
        });
    };
    let mut seen = vec![false; candidates.len()];
    seen[current] = true;
    // Walk down past backdrop edges crossing behind the pile: a lower candidate on which a taller
    // pile stands, widening below the current line as a flank does (not a rectangle, which would be
    // a plate), is the base.
    loop {
        let line = candidates[current];
        let frame = Frame::from_line(&line);
        let mut below: Vec<(f64, usize)> = candidates
            .iter()
            .enumerate()
            .filter(|(i, _)| !seen[*i])
            .map(|(i, other)| (-frame.uv(line.x_c, other.y_c).1, i))
            .filter(|(drop, _)| *drop > 0.0)
            .collect();
        below.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut moved = false;
        for &(drop, next) in &below {
            let Some(r) = region_on(&candidates[next]) else {
                continue;
            };
            if qualifies(&r) && r.height > region.height + 0.5 * drop && flank_continues(&r, drop) {
                seen[next] = true;
                current = next;
                region = r;
                moved = true;
                break;
            }
        }
        if !moved {
            break;
        }
    }
    // Walk up past plates that segment as pile: from the current line, the nearest higher
    // candidate across which the region steps inwards from a rectangle becomes the base.
    loop {
        let line = candidates[current];
        let frame = Frame::from_line(&line);
        let mut above: Vec<(f64, usize)> = candidates
            .iter()
            .enumerate()
            .filter(|(i, _)| !seen[*i])
            .map(|(i, other)| (frame.uv(line.x_c, other.y_c).1, i))
            .filter(|(rise, _)| *rise > 0.0)
            .collect();
        above.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut moved = false;
        for &(rise, next) in &above {
            if !plate_shoulder(&region, rise) {
                continue;
            }
            seen[next] = true;
            if let Some(r) = region_on(&candidates[next])
                && r.height >= min_height
                && r.is_hill()
            {
                current = next;
                region = r;
                moved = true;
                break;
            }
        }
        if !moved {
            break;
        }
    }
    let hough_line = candidates[current];
    let (line, slope_se) = base::refine(grad, hough_line)
        // Without sub-pixel support the Hough bin (0.1° wide) is the precision: its uniform sd.
        .unwrap_or((hough_line, 0.1f64.to_radians() / 12f64.sqrt()));
    Ok(DetectedBase { frame: Frame::from_line(&line), line, slope_se })
}

/// One edge location along a profile: the integral estimator of the crate docs. `centre` and
/// `outward` are in working pixels; returns the signed offset `t*` along `outward`.
fn edge_offset(
    g: &Grey,
    centre: (f64, f64),
    outward: (f64, f64),
    half: f64,
    contrast: f64,
) -> Option<f64> {
    const STEP: f64 = 0.5;
    let n = (2.0 * half / STEP).round() as usize;
    let mut samples = Vec::with_capacity(n + 1);
    for i in 0..=n {
        let t = -half + i as f64 * STEP;
        samples.push(g.bilinear(centre.0 + t * outward.0, centre.1 + t * outward.1)?);
    }
    let level_len = ((5.0 / STEP).round() as usize).min(n / 3).max(1);
    let mut inside: Vec<f64> = samples[..=level_len].to_vec();
    let mut outside: Vec<f64> = samples[n - level_len..].to_vec();
    let (lin, lout) = (fit::median_of(&mut inside), fit::median_of(&mut outside));
    let delta = lin - lout;
    if delta.abs() < 0.3 * contrast {
        return None;
    }
    // Trapezoidal ∫ f dt over [−half, half].
    let f: Vec<f64> = samples.iter().map(|p| (p - lout) / delta).collect();
    let integral: f64 = f.windows(2).map(|p| 0.5 * (p[0] + p[1]) * STEP).sum();
    let t = integral - half;
    let core = half - level_len as f64 * STEP - 1.0;
    (t.abs() <= core).then_some(t)
}

/// A flank line in the base frame, parametrised by the controlled coordinate of its sampling:
/// `u = a + b·v` (along-base sampling) or `v = a + b·u` (across-base sampling).
#[derive(Debug, Clone, Copy)]
struct FlankLine {
    sampling: Sampling,
    a: f64,
    b: f64,
}

impl FlankLine {
    /// `du/dv` of the line.
    fn du_dv(&self) -> f64 {
        match self.sampling {
            Sampling::AlongBase => self.b,
            Sampling::AcrossBase => 1.0 / self.b,
        }
    }
    fn u_at(&self, v: f64) -> f64 {
        match self.sampling {
            Sampling::AlongBase => self.a + self.b * v,
            Sampling::AcrossBase => (v - self.a) / self.b,
        }
    }
    fn angle(&self) -> f64 {
        match self.sampling {
            Sampling::AlongBase => 1.0f64.atan2(self.b.abs()),
            Sampling::AcrossBase => self.b.abs().atan(),
        }
    }
    /// d(angle)/d(slope) magnitude.
    fn angle_per_slope(&self) -> f64 {
        1.0 / (1.0 + self.b * self.b)
    }
    fn resampled(&self, sampling: Sampling) -> Self {
        if sampling == self.sampling {
            return *self;
        }
        // Invert the line: u = a + b v  <=>  v = -a/b + u/b.
        Self { sampling, a: -self.a / self.b, b: 1.0 / self.b }
    }
}

struct FlankResult {
    line: FlankLine,
    huber: LineFit,
    least_squares: LineFit,
    points_uv: Vec<(f64, f64)>,
}

#[allow(clippy::too_many_arguments)]
fn fit_flank(
    g: &Grey,
    frame: &Frame,
    region: &Region,
    flank: Flank,
    band: (f64, f64),
    opts: &MeasureOptions,
    contrast: f64,
) -> Result<FlankResult, ReposeError> {
    let too_few = |found: usize| ReposeError::TooFewEdgePoints {
        flank,
        found,
        required: opts.min_edge_points,
        lo: opts.band.lo,
        hi: opts.band.hi,
    };
    let rising = |du_dv: f64| match flank {
        Flank::Left => du_dv > 0.0,
        Flank::Right => du_dv < 0.0,
    };
    // Rough points: the region's outermost pixel per height row.
    let (k_lo, k_hi) = (band.0.ceil() as usize, band.1.floor() as usize);
    let (mut vs, mut us) = (Vec::new(), Vec::new());
    for k in k_lo..=k_hi.min(region.rows.len().saturating_sub(1)) {
        if let Some((a, b)) = region.rows[k] {
            vs.push(k as f64 + 0.5);
            us.push(if flank == Flank::Left { a } else { b });
        }
    }
    if vs.len() < opts.min_edge_points {
        return Err(too_few(vs.len()));
    }
    let rough = fit::huber(&vs, &us).ok_or_else(|| too_few(vs.len()))?;
    if !rising(rough.slope) {
        return Err(ReposeError::FlankNotRising { flank, slope: rough.slope });
    }
    let mut line = FlankLine { sampling: Sampling::AlongBase, a: rough.intercept, b: rough.slope };
    let sampling = if line.angle() > std::f64::consts::FRAC_PI_4 {
        Sampling::AlongBase
    } else {
        Sampling::AcrossBase
    };
    line = line.resampled(sampling);
    let out_sign = if flank == Flank::Left { -1.0 } else { 1.0 };
    let half = opts.profile_half_width_px;
    let mut result = None;
    for _pass in 0..3 {
        let mut points = Vec::new();
        match sampling {
            Sampling::AlongBase => {
                let outward = (frame.along[0] * out_sign, frame.along[1] * out_sign);
                for k in k_lo..=k_hi {
                    let v = k as f64;
                    let u_c = line.u_at(v);
                    if let Some(t) = edge_offset(g, frame.xy(u_c, v), outward, half, contrast) {
                        points.push((u_c + out_sign * t, v));
                    }
                }
            }
            Sampling::AcrossBase => {
                let outward = (frame.up[0], frame.up[1]);
                let (ua, ub) = (line.u_at(band.0), line.u_at(band.1));
                let (u0, u1) = (ua.min(ub).ceil() as i64, ua.max(ub).floor() as i64);
                for u in u0..=u1 {
                    let u = u as f64;
                    let v_c = line.a + line.b * u;
                    if let Some(t) = edge_offset(g, frame.xy(u, v_c), outward, half, contrast) {
                        points.push((u, v_c + t));
                    }
                }
            }
        }
        if points.len() < opts.min_edge_points {
            return Err(too_few(points.len()));
        }
        let (controlled, measured): (Vec<f64>, Vec<f64>) = match sampling {
            Sampling::AlongBase => points.iter().map(|&(u, v)| (v, u)).unzip(),
            Sampling::AcrossBase => points.iter().copied().unzip(),
        };
        let huber = fit::huber(&controlled, &measured).ok_or_else(|| too_few(points.len()))?;
        let least_squares =
            fit::least_squares(&controlled, &measured).ok_or_else(|| too_few(points.len()))?;
        line = FlankLine { sampling, a: huber.intercept, b: huber.slope };
        if !rising(line.du_dv()) {
            return Err(ReposeError::FlankNotRising { flank, slope: line.b });
        }
        result = Some(FlankResult { line, huber, least_squares, points_uv: points });
    }
    result.ok_or_else(|| too_few(0))
}

/// Measures the angle of repose of the pile in `image` (see the crate docs for the method).
pub fn measure_pile(
    image: &DynamicImage,
    opts: &MeasureOptions,
) -> Result<PileMeasurement, ReposeError> {
    opts.validate()?;
    let (w0, h0) = image.dimensions();
    if w0 < MIN_SIDE || h0 < MIN_SIDE {
        return Err(ReposeError::ImageTooSmall { width: w0, height: h0, min: MIN_SIDE });
    }
    let scale = (f64::from(w0.max(h0)) / f64::from(opts.max_working_side)).max(1.0);
    let resized;
    let work = if scale > 1.0 {
        let (ww, wh) =
            ((f64::from(w0) / scale).round() as u32, (f64::from(h0) / scale).round() as u32);
        resized = image.resize_exact(
            ww.max(MIN_SIDE),
            wh.max(MIN_SIDE),
            image::imageops::FilterType::Triangle,
        );
        &resized
    } else {
        image
    };
    let (ww, wh) = work.dimensions();
    let (sx, sy) = (f64::from(w0) / f64::from(ww), f64::from(h0) / f64::from(wh));
    let to_original = |(x, y): (f64, f64)| [(x + 0.5) * sx - 0.5, (y + 0.5) * sy - 0.5];

    let raw = grey::best_channel(work);
    let g = grey::flatten(&raw).smoothed(opts.smoothing_sigma_px);
    let spread = g.percentile(0.99) - g.percentile(0.01);
    if spread.is_nan() || spread < MIN_SPREAD {
        return Err(ReposeError::UniformImage { spread, min: MIN_SPREAD });
    }
    let split = grey::otsu(g.data.iter().copied())
        .ok_or(ReposeError::UniformImage { spread, min: MIN_SPREAD })?;
    let contrast = split.high_mean - split.low_mean;

    let border_upper = border_upper_fraction(&g, split.threshold);
    let preferred = if border_upper >= 0.5 { Polarity::Dark } else { Polarity::Light };
    let polarities: Vec<Polarity> = match opts.polarity {
        PolarityChoice::Dark => vec![Polarity::Dark],
        PolarityChoice::Light => vec![Polarity::Light],
        PolarityChoice::Auto => vec![preferred, preferred.other()],
    };
    // Morphological opening then closing removes texture specks and fills pinholes.
    let radius = ((ww.min(wh) as f64 / 400.0).round() as u8).max(1);
    let mask_of = |polarity: Polarity| {
        let mut mask = GrayImage::new(ww, wh);
        for (i, p) in mask.pixels_mut().enumerate() {
            let upper = g.data[i] > split.threshold;
            if upper == (polarity == Polarity::Light) {
                *p = Luma([255]);
            }
        }
        imageproc::morphology::close(
            &imageproc::morphology::open(&mask, imageproc::distance_transform::Norm::L2, radius),
            imageproc::distance_transform::Norm::L2,
            radius,
        )
    };
    let masks: Vec<(Polarity, GrayImage)> = polarities.iter().map(|&p| (p, mask_of(p))).collect();
    let min_height = (0.02 * f64::from(wh)).max(8.0);

    let grad = Gradients::new(&g, contrast);
    let given_line = match opts.base {
        BaseChoice::Detect => None,
        BaseChoice::Given { first, second } => {
            let to_work = |p: [f64; 2]| ((p[0] + 0.5) / sx - 0.5, (p[1] + 0.5) / sy - 0.5);
            let (a, b) = (to_work(first), to_work(second));
            let slope = (b.1 - a.1) / (b.0 - a.0);
            let x_c = (f64::from(ww) - 1.0) / 2.0;
            Some(Line { x_c, y_c: a.1 + slope * (x_c - a.0), slope })
        }
    };
    // A pile clear of the border in either polarity beats one cut by it; the preferred polarity
    // (from the border statistics) is tried first each time. The first error is the one reported.
    let mut first_error = None;
    let mut located = None;
    'search: for kind in [RegionKind::Clear, RegionKind::Cut] {
        for (polarity, mask) in &masks {
            match locate_pile(&grad, mask, opts, min_height, kind, given_line) {
                Ok(found) => {
                    located = Some((*polarity, found));
                    break 'search;
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
    }
    let Some((polarity, Located { frame, line, slope_se, region })) = located else {
        return Err(first_error.unwrap_or(ReposeError::NoPile {
            reason: "no pile-class region stands on the base line".to_owned(),
        }));
    };
    let height = region.height;
    let band = (opts.band.lo * height, opts.band.hi * height);
    let (k_lo, k_hi) = (band.0.ceil() as usize, band.1.floor() as usize);
    let mut warnings = Vec::new();
    // An apex cut by a side border leaves the height, hence every band, unknown: refused.
    let top_row = region.rows.len().saturating_sub(1);
    let apex_rows = top_row.saturating_sub(1)..=top_row;
    if region.flank_cut_within(Flank::Left, apex_rows.clone())
        || region.flank_cut_within(Flank::Right, apex_rows)
    {
        return Err(ReposeError::PileCutByBorder { sides: region.borders() });
    }
    if region.touches_top {
        warnings.push(MeasureWarning::ApexCut);
    }
    let mut whole = Vec::new();
    for flank in [Flank::Left, Flank::Right] {
        let border = Region::flank_border(flank);
        if region.flank_cut_within(flank, k_lo.saturating_sub(1)..=k_hi + 1) {
            warnings.push(MeasureWarning::FlankCut { flank, border });
        } else {
            // Rows within 3 px of the base are the base edge's blur, not the pile's toe.
            if region.flank_cut_within(flank, 3..=k_lo) {
                warnings.push(MeasureWarning::ToeCut { flank, border });
            }
            whole.push(flank);
        }
    }
    if whole.is_empty() {
        return Err(ReposeError::PileCutByBorder { sides: region.borders() });
    }
    // Edges are located on an image flattened from above the base only: below it, the plate and
    // the table are albedos the two-class illumination model does not know.
    let g = grey::flatten_where(&raw, |x, y| frame.uv(x as f64, y as f64).1 > 2.0)
        .smoothed(opts.smoothing_sigma_px);
    let fit_whole = |flank: Flank| {
        whole
            .contains(&flank)
            .then(|| fit_flank(&g, &frame, &region, flank, band, opts, contrast))
            .transpose()
    };
    let left = fit_whole(Flank::Left)?;
    let right = fit_whole(Flank::Right)?;

    let roll_sd = slope_se / (1.0 + line.slope * line.slope);
    let build = |flank: Flank, r: &FlankResult| {
        let fit_sd = r.huber.slope_se * r.line.angle_per_slope();
        let ls_line = FlankLine {
            sampling: r.line.sampling,
            a: r.least_squares.intercept,
            b: r.least_squares.slope,
        };
        let end = |v: f64| to_original(frame.xy(r.line.u_at(v), v));
        (
            FlankFit {
                flank,
                angle_rad: r.line.angle(),
                angle_sd_rad: fit_sd.hypot(roll_sd),
                r_squared: r.huber.r_squared,
                least_squares_angle_rad: ls_line.angle(),
                points: r.points_uv.len(),
                sampling: r.line.sampling,
                edge_points: r
                    .points_uv
                    .iter()
                    .map(|&(u, v)| to_original(frame.xy(u, v)))
                    .collect(),
                line: [end(band.0), end(band.1)],
            },
            fit_sd,
        )
    };
    let left = left.map(|r| build(Flank::Left, &r));
    let right = right.map(|r| build(Flank::Right, &r));
    // Both flanks: the roll cancels in the mean. One flank: its own uncertainty, roll included.
    let (mean_angle_rad, mean_angle_sd_rad) = match (&left, &right) {
        (Some((l, l_sd)), Some((r, r_sd))) => {
            (0.5 * (l.angle_rad + r.angle_rad), 0.5 * l_sd.hypot(*r_sd))
        }
        (Some((only, _)), None) | (None, Some((only, _))) => (only.angle_rad, only.angle_sd_rad),
        (None, None) => return Err(ReposeError::PileCutByBorder { sides: region.borders() }),
    };

    let (w, h) = (ww as usize, wh as usize);
    let mut contour = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if !region.member[y * w + x] {
                continue;
            }
            let inner = x > 0
                && y > 0
                && x + 1 < w
                && y + 1 < h
                && region.member[y * w + x - 1]
                && region.member[y * w + x + 1]
                && region.member[(y - 1) * w + x]
                && region.member[(y + 1) * w + x];
            if !inner {
                let p = to_original((x as f64, y as f64));
                contour.push([p[0] as f32, p[1] as f32]);
            }
        }
    }
    let (u_min, u_max) = region
        .rows
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(l, r)| (a.min(l), b.max(r)));
    let band_line =
        |v: f64| [to_original(frame.xy(u_min - 10.0, v)), to_original(frame.xy(u_max + 10.0, v))];
    let p = to_original((0.0, line.y_at(0.0)));
    let q = to_original((f64::from(ww) - 1.0, line.y_at(f64::from(ww) - 1.0)));
    let slope_original = (q[1] - p[1]) / (q[0] - p[0]);
    let base_left = [0.0, p[1] - slope_original * p[0]];
    let base_right = [f64::from(w0) - 1.0, p[1] + slope_original * (f64::from(w0) - 1.0 - p[0])];
    let roll_rad = (-(base_right[1] - base_left[1])).atan2(base_right[0] - base_left[0]);
    Ok(PileMeasurement {
        mean_angle_rad,
        mean_angle_sd_rad,
        left: left.map(|f| f.0),
        right: right.map(|f| f.0),
        base: BaseLine { left: base_left, right: base_right, roll_rad, roll_sd_rad: roll_sd },
        height_px: height * sy,
        band: opts.band,
        polarity,
        band_lines: [band_line(band.0), band_line(band.1)],
        contour,
        image_size: [w0, h0],
        warnings,
    })
}

/// The fraction of the border pixels in Otsu's upper class: the top row and the first and last
/// columns over the top 60 % of the rows (below, a table or the plate may fill the sides).
fn border_upper_fraction(g: &Grey, threshold: f32) -> f64 {
    let (w, h) = (g.width, g.height);
    let side_rows = ((0.6 * h as f64).ceil() as usize).clamp(1, h);
    let mut upper = 0usize;
    let mut total = 0usize;
    let mut count = |v: f32| {
        total += 1;
        if v > threshold {
            upper += 1;
        }
    };
    for x in 0..w {
        count(g.at(x, 0));
    }
    for y in 1..side_rows {
        count(g.at(0, y));
        count(g.at(w - 1, y));
    }
    if total == 0 { 0.5 } else { upper as f64 / total as f64 }
}

/// A located pile: the base (frame, line, roll standard error) and the region standing on it.
struct Located {
    frame: Frame,
    line: Line,
    slope_se: f64,
    region: Region,
}

/// Finds the base (detected, or `given`) and the pile region of the given kind standing on it in
/// one polarity's mask.
fn locate_pile(
    grad: &Gradients,
    mask: &GrayImage,
    opts: &MeasureOptions,
    min_height: f64,
    kind: RegionKind,
    given: Option<Line>,
) -> Result<Located, ReposeError> {
    let (frame, line, slope_se) = match given {
        Some(line) => (Frame::from_line(&line), line, 0.0),
        None => {
            let d = detect_base(grad, mask, opts, min_height, kind)?;
            (d.frame, d.line, d.slope_se)
        }
    };
    let found = regions_on(mask, &frame);
    let cut_tall = found
        .cut
        .iter()
        .chain(&found.spanning)
        .filter(|r| r.height >= min_height)
        .max_by_key(|r| r.area)
        .map(Region::borders);
    match found.of_kind(kind) {
        Some(region) if region.height >= min_height => {
            Ok(Located { frame, line, slope_se, region })
        }
        other => Err(match (kind, cut_tall) {
            (RegionKind::Clear, Some(sides)) => ReposeError::PileCutByBorder { sides },
            _ => ReposeError::NoPile {
                reason: match other {
                    Some(r) => format!(
                        "the region on the base is only {:.0} px tall (working resolution), \
                         {min_height:.0} px needed",
                        r.height
                    ),
                    None => "no pile-class region stands on the base line".to_owned(),
                },
            },
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{DynamicImage, GrayImage, Luma};
    use proptest::prelude::*;

    /// An anti-aliased (4×4 sub-samples) dark triangle with flanks `left`/`right` degrees on a
    /// grey plate against a light background, base at row 150 of a 400×200 image.
    fn triangle(left: f64, right: f64) -> DynamicImage {
        let (tl, tr) = (left.to_radians().tan(), right.to_radians().tan());
        // Apex and height off the sub-sample grid, so no edge runs exactly through sample points.
        let (base, apex_x, height) = (150.0, 200.3137, 90.271);
        let img = GrayImage::from_fn(400, 200, |x, y| {
            let mut sum = 0.0;
            for j in 0..4 {
                for i in 0..4 {
                    let xs = f64::from(x) - 0.5 + (f64::from(i) + 0.5) / 4.0;
                    let ys = f64::from(y) - 0.5 + (f64::from(j) + 0.5) / 4.0;
                    let z = base - ys;
                    let d = xs - apex_x;
                    let top = (height + d * tl).min(height - d * tr);
                    sum += if ys >= base {
                        140.0
                    } else if z < top {
                        40.0
                    } else {
                        220.0
                    };
                }
            }
            Luma([(sum / 16.0) as u8])
        });
        DynamicImage::ImageLuma8(img)
    }

    #[test]
    fn ideal_triangle_angles_and_base() {
        let m = measure_pile(&triangle(35.0, 55.0), &MeasureOptions::default()).unwrap();
        // Exact anti-aliased edges: the only error is 1/16-level quantisation, far below 0.05°.
        assert!((m.left_deg().unwrap() - 35.0).abs() < 0.05, "{}", m.left_deg().unwrap());
        assert!((m.right_deg().unwrap() - 55.0).abs() < 0.05, "{}", m.right_deg().unwrap());
        assert!(
            m.base_roll_deg().abs() < 0.02 && (m.base.left[1] - 150.0).abs() < 0.1,
            "{:?}",
            m.base
        );
        assert!((m.height_px - 90.271).abs() < 1.5, "{}", m.height_px);
        assert_eq!(m.polarity, Polarity::Dark);
        assert!(m.warnings.is_empty(), "{:?}", m.warnings);
        assert_eq!(m.left.as_ref().unwrap().sampling, Sampling::AcrossBase);
        assert_eq!(m.right.as_ref().unwrap().sampling, Sampling::AlongBase);
    }

    #[test]
    fn given_base_and_forced_polarity() {
        let opts = MeasureOptions {
            base: BaseChoice::Given { first: [0.0, 150.0], second: [399.0, 150.0] },
            polarity: PolarityChoice::Dark,
            ..MeasureOptions::default()
        };
        let m = measure_pile(&triangle(45.0, 45.0), &opts).unwrap();
        assert!((m.mean_deg() - 45.0).abs() < 0.05, "{}", m.mean_deg());
        // The wrong polarity makes the background the "pile": it spans the frame, so no pile.
        let wrong = MeasureOptions { polarity: PolarityChoice::Light, ..opts };
        assert!(measure_pile(&triangle(45.0, 45.0), &wrong).is_err());
    }

    #[test]
    fn options_are_validated() {
        let img = triangle(40.0, 40.0);
        for opts in [
            MeasureOptions { band: Band { lo: 0.8, hi: 0.2 }, ..Default::default() },
            MeasureOptions { max_roll_rad: -1.0, ..Default::default() },
            MeasureOptions { min_edge_points: 0, ..Default::default() },
            MeasureOptions { profile_half_width_px: f64::NAN, ..Default::default() },
            MeasureOptions {
                base: BaseChoice::Given { first: [3.0, 1.0], second: [3.0, 9.0] },
                ..Default::default()
            },
        ] {
            assert!(matches!(measure_pile(&img, &opts), Err(ReposeError::InvalidOption { .. })));
        }
        assert!(Band::new(0.2, 0.25).is_err() && Band::new(0.1, 0.9).is_ok());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Arbitrary small images never panic: they measure or return an error.
        #[test]
        fn arbitrary_images_do_not_panic(w in 32u32..72, h in 32u32..72, seed in any::<u64>(), blocks in 1u32..6) {
            let mut state = seed | 1;
            let mut next = || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; state };
            let cells: Vec<u8> = (0..blocks * blocks).map(|_| (next() % 256) as u8).collect();
            let img = GrayImage::from_fn(w, h, |x, y| {
                let c = (y * blocks / h) * blocks + x * blocks / w;
                Luma([cells[c as usize].wrapping_add((next() % 8) as u8)])
            });
            let _ = measure_pile(&DynamicImage::ImageLuma8(img), &MeasureOptions::default());
        }
    }
}
