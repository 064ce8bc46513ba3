//! Pictures for reports: every plot is written twice, as PNG (to look at) and SVG (to edit).
//!
//! The text is drawn with DejaVu Sans, embedded in the binary (its licence is in
//! `xtask/assets/DejaVuSans-LICENSE.txt`), so plots render the same on a machine without fonts.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const SIZE: (u32, u32) = (900, 650);

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TrueType file; a failure here would only lose the text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One named curve of a line plot, optionally with a band (lower, upper) or error bars per point.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// The points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Optional (lower, upper) per point, drawn as error bars.
    pub error: Option<Vec<(f64, f64)>>,
}

/// Axis titles and the plot's title.
#[derive(Clone, Debug)]
pub struct Labels<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// Horizontal axis.
    pub x: &'a str,
    /// Vertical axis.
    pub y: &'a str,
}

/// A scalar field on a regular grid, for contour maps.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Cell-centre x values, ascending.
    pub xs: Vec<f64>,
    /// Cell-centre y values, ascending.
    pub ys: Vec<f64>,
    /// Values, `z[j][i]` at `(xs[i], ys[j])`.
    pub z: Vec<Vec<f64>>,
}

fn both(stem: &Path) -> (PathBuf, PathBuf) {
    (stem.with_extension("png"), stem.with_extension("svg"))
}

/// Something that can draw itself on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

fn draw_both(stem: &Path, figure: &impl Figure) -> Result<Vec<PathBuf>> {
    register_font();
    let (png, svg) = both(stem);
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    {
        let root = BitMapBackend::new(&png, SIZE).into_drawing_area();
        figure.draw(&root).with_context(|| format!("drawing {}", png.display()))?;
    }
    {
        let root = SVGBackend::new(&svg, SIZE).into_drawing_area();
        figure.draw(&root).with_context(|| format!("drawing {}", svg.display()))?;
    }
    Ok(vec![png, svg])
}

fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-9 + hi.abs() * 1e-6);
    (lo - pad, hi + pad)
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("{e}")
}

/// A chart on a white `root`, titled `title` in `title_size` points, over `x` × `y`, with its
/// mesh and axis titles drawn.
fn chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    title_size: u32,
    labels: &Labels<'_>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", title_size))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    chart.configure_mesh().x_desc(labels.x).y_desc(labels.y).draw().map_err(err)?;
    Ok(chart)
}

/// Predicted against actual with the line y = x (Design-Expert's diagnostic plot).
pub fn predicted_vs_actual(
    stem: &Path,
    labels: &Labels<'_>,
    points: &[(f64, f64)],
) -> Result<Vec<PathBuf>> {
    struct Scatter<'a>(&'a Labels<'a>, &'a [(f64, f64)]);
    impl Figure for Scatter<'_> {
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
        where
            DB::ErrorType: 'static,
        {
            let (lo, hi) = span(self.1.iter().flat_map(|&(a, p)| [a, p]));
            scatter_body(root, self.0, self.1, lo, hi)
        }
    }
    draw_both(stem, &Scatter(labels, points))
}

fn scatter_body<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    labels: &Labels<'_>,
    points: &[(f64, f64)],
    lo: f64,
    hi: f64,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut chart = chart(root, labels.title, 24, labels, lo..hi, lo..hi)?;
    chart.draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.stroke_width(1))).map_err(err)?;
    chart
        .draw_series(points.iter().map(|&(x, y)| Circle::new((x, y), 5, BLUE.filled())))
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Curves with optional error bars (effect plots, the ball-count study).
pub fn lines(stem: &Path, labels: &Labels<'_>, series: &[Series]) -> Result<Vec<PathBuf>> {
    struct Lines<'a>(&'a Labels<'a>, &'a [Series]);
    impl Figure for Lines<'_> {
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
        where
            DB::ErrorType: 'static,
        {
            let series = self.1;
            let xs = span(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
            let ys = span(series.iter().flat_map(|s| {
                s.points
                    .iter()
                    .map(|p| p.1)
                    .chain(s.error.iter().flat_map(|e| e.iter().flat_map(|&(l, u)| [l, u])))
            }));
            lines_body(root, self.0, series, xs, ys)
        }
    }
    draw_both(stem, &Lines(labels, series))
}

fn lines_body<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    labels: &Labels<'_>,
    series: &[Series],
    xs: (f64, f64),
    ys: (f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut chart = chart(root, labels.title, 24, labels, xs.0..xs.1, ys.0..ys.1)?;
    for (k, s) in series.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), colour.stroke_width(2)))
            .map_err(err)?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart
            .draw_series(s.points.iter().map(|&(x, y)| Circle::new((x, y), 4, colour.filled())))
            .map_err(err)?;
        if let Some(bars) = &s.error {
            chart
                .draw_series(s.points.iter().zip(bars).map(|(&(x, _), &(l, u))| {
                    PathElement::new([(x, l), (x, u)], colour.stroke_width(1))
                }))
                .map_err(err)?;
        }
    }
    if series.len() > 1 || series.iter().any(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Design-Expert's colour ramp (blue, cyan, green, yellow, red) at `t` in [0, 1].
pub fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (38.0, 62.0, 200.0),
        (0.0, 170.0, 222.0),
        (70.0, 190.0, 80.0),
        (245.0, 220.0, 40.0),
        (215.0, 40.0, 30.0),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Round contour levels strictly inside (lo, hi), about `target` of them, with a step of 1, 2,
/// 2.5 or 5 times a power of ten; and the number of decimals that labels them exactly.
pub fn nice_levels(lo: f64, hi: f64, target: usize) -> (Vec<f64>, usize) {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || target == 0 {
        return (Vec::new(), 0);
    }
    let raw = (hi - lo) / target as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let (mantissa, step) = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| (m, m * magnitude))
        .find(|&(_, s)| s >= raw)
        .unwrap_or((10.0, 10.0 * magnitude));
    let decimals = (-(step.log10().floor())).max(0.0) as usize + usize::from(mantissa == 2.5);
    let first = (lo / step).ceil();
    let levels = (0..1000)
        .map(|k| (first + k as f64) * step)
        .skip_while(|&l| l <= lo)
        .take_while(|&l| l < hi)
        .collect();
    (levels, decimals)
}

/// The segments of the contour line at `level` through a grid, by marching squares (linear
/// interpolation along cell edges; saddles resolved by the cell's mean value).
pub fn contour_segments(grid: &Grid, level: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    let z = |i: usize, j: usize| grid.z.get(j).and_then(|row| row.get(i)).copied();
    for j in 0..grid.ys.len().saturating_sub(1) {
        for i in 0..grid.xs.len().saturating_sub(1) {
            let (Some(z00), Some(z10), Some(z11), Some(z01)) =
                (z(i, j), z(i + 1, j), z(i + 1, j + 1), z(i, j + 1))
            else {
                continue;
            };
            if ![z00, z10, z11, z01].iter().all(|v| v.is_finite()) {
                continue;
            }
            let (x0, x1, y0, y1) = (grid.xs[i], grid.xs[i + 1], grid.ys[j], grid.ys[j + 1]);
            let cut =
                |a: f64, b: f64| ((a >= level) != (b >= level)).then(|| (level - a) / (b - a));
            // Edges: bottom (00→10), right (10→11), top (01→11), left (00→01).
            let edges = [
                cut(z00, z10).map(|t| (x0 + t * (x1 - x0), y0)),
                cut(z10, z11).map(|t| (x1, y0 + t * (y1 - y0))),
                cut(z01, z11).map(|t| (x0 + t * (x1 - x0), y1)),
                cut(z00, z01).map(|t| (x0, y0 + t * (y1 - y0))),
            ];
            match edges {
                [Some(a), Some(b), Some(c), Some(d)] => {
                    let centre_above = (z00 + z10 + z11 + z01) / 4.0 >= level;
                    if centre_above == (z00 >= level) {
                        out.push([a, b]);
                        out.push([c, d]);
                    } else {
                        out.push([d, a]);
                        out.push([b, c]);
                    }
                }
                _ => {
                    let crossings: Vec<(f64, f64)> = edges.into_iter().flatten().collect();
                    if let [a, b] = crossings[..] {
                        out.push([a, b]);
                    }
                }
            }
        }
    }
    out
}

/// A design point on a contour map, in the map's units.
#[derive(Clone, Debug)]
pub struct DesignMark {
    /// Horizontal position.
    pub x: f64,
    /// Vertical position.
    pub y: f64,
    /// How many runs sit there (replicates are labelled with their count).
    pub count: usize,
    /// Whether the point's other factors are at the plotted slice's levels (otherwise it is
    /// projected onto the slice and drawn hollow).
    pub in_slice: bool,
}

/// A flagged point (the optimum) with its caption.
#[derive(Clone, Debug)]
pub struct Flag {
    /// Horizontal position.
    pub x: f64,
    /// Vertical position.
    pub y: f64,
    /// Caption beside the flag.
    pub text: String,
}

/// A two-factor contour map as Design-Expert draws it.
#[derive(Clone, Debug)]
pub struct ContourMap<'a> {
    /// Title and axis titles.
    pub labels: Labels<'a>,
    /// The response on a regular grid (at least 2 × 2).
    pub grid: &'a Grid,
    /// The colour bar's title (the response and its unit).
    pub colour_label: &'a str,
    /// Design points.
    pub points: &'a [DesignMark],
    /// The optimum, if there is one.
    pub optimum: Option<Flag>,
}

fn check_grid(grid: &Grid) -> Result<()> {
    if grid.xs.len() < 2 || grid.ys.len() < 2 || grid.z.len() != grid.ys.len() {
        return Err(anyhow!("a surface grid must be at least 2 × 2 with one row of z per y"));
    }
    if grid.z.iter().any(|row| row.len() != grid.xs.len()) {
        return Err(anyhow!("every row of a surface grid needs one z per x"));
    }
    if !grid.z.iter().flatten().any(|z| z.is_finite()) {
        return Err(anyhow!("a surface grid has no finite value"));
    }
    Ok(())
}

/// A filled contour map with labelled contour lines, a colour bar, the design points and the
/// optimum flagged.
pub fn contour_map(stem: &Path, map: &ContourMap<'_>) -> Result<Vec<PathBuf>> {
    check_grid(map.grid)?;
    struct Map<'a>(&'a ContourMap<'a>);
    impl Figure for Map<'_> {
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
        where
            DB::ErrorType: 'static,
        {
            contour_body(root, self.0)
        }
    }
    draw_both(stem, &Map(map))
}

/// Width of the colour-bar column on the right of contour and surface plots (pixels).
const BAR_COLUMN: i32 = 130;

fn label_style<'a>(size: u32) -> TextStyle<'a> {
    ("sans-serif", size).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center))
}

fn contour_body<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &ContourMap<'_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let grid = map.grid;
    let (zlo, zhi) = finite_range(grid.z.iter().flatten().copied());
    let width = root.dim_in_pixel().0 as i32;
    let (main, bar) = root.split_horizontally(width - BAR_COLUMN);
    root.fill(&WHITE).map_err(err)?;
    let (x0, x1) = (grid.xs[0], grid.xs[grid.xs.len() - 1]);
    let (y0, y1) = (grid.ys[0], grid.ys[grid.ys.len() - 1]);
    let size = title_size(map.labels.title, main.dim_in_pixel().0, 18);
    let mut chart = ChartBuilder::on(&main)
        .caption(map.labels.title, ("sans-serif", size))
        .margin(18)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    // Cells between grid nodes, each coloured by the mean of its corners.
    let cells = (0..grid.ys.len() - 1).flat_map(|j| {
        (0..grid.xs.len() - 1).map(move |i| {
            let z =
                (grid.z[j][i] + grid.z[j][i + 1] + grid.z[j + 1][i] + grid.z[j + 1][i + 1]) / 4.0;
            let colour = ramp((z - zlo) / (zhi - zlo));
            Rectangle::new(
                [(grid.xs[i], grid.ys[j]), (grid.xs[i + 1], grid.ys[j + 1])],
                colour.filled(),
            )
        })
    });
    chart.draw_series(cells).map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(map.labels.x)
        .y_desc(map.labels.y)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(err)?;
    let (levels, decimals) = nice_levels(zlo, zhi, 10);
    let mut placed: Vec<(f64, f64)> = Vec::new();
    let normal = |(x, y): (f64, f64)| ((x - x0) / (x1 - x0), (y - y0) / (y1 - y0));
    let avoid: Vec<(f64, f64)> = map
        .points
        .iter()
        .map(|p| normal((p.x, p.y)))
        .chain(map.optimum.iter().map(|f| normal((f.x, f.y))))
        .collect();
    let mut labels = Vec::new();
    for &level in &levels {
        let segments = contour_segments(grid, level);
        chart
            .draw_series(
                segments
                    .iter()
                    .map(|s| PathElement::new(s.to_vec(), BLACK.mix(0.8).stroke_width(1))),
            )
            .map_err(err)?;
        // The label goes at the segment farthest from the edges and from other labels.
        let best = segments
            .iter()
            .map(|[a, b]| ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0))
            .filter_map(|mid| {
                let (u, v) = normal(mid);
                let edge = u.min(1.0 - u).min(v).min(1.0 - v);
                let crowd = placed
                    .iter()
                    .chain(&avoid)
                    .map(|&(pu, pv)| ((pu - u).powi(2) + (pv - v).powi(2)).sqrt())
                    .fold(f64::INFINITY, f64::min);
                (edge > 0.04).then_some((mid, edge.min(0.25) + crowd.min(0.3)))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((mid, _)) = best {
            placed.push(normal(mid));
            labels.push((mid, trim_zeros(format!("{level:.decimals$}"))));
        }
    }
    for (at, text) in labels {
        let w = 4 + 7 * text.chars().count() as i32;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(at)
                    + Rectangle::new([(-w / 2, -9), (w / 2, 9)], WHITE.mix(0.75).filled())
                    + Text::new(text, (0, 0), label_style(13)),
            ))
            .map_err(err)?;
    }
    for p in map.points {
        let (colour, filled) = if p.in_slice { (RED, true) } else { (RGBColor(60, 60, 60), false) };
        let dot = if filled { colour.filled() } else { colour.stroke_width(2) };
        let count = if p.count > 1 { p.count.to_string() } else { String::new() };
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((p.x, p.y))
                    + Circle::new((0, 0), 5, dot)
                    + Circle::new((0, 0), 5, BLACK.stroke_width(1))
                    + Text::new(count, (7, -16), ("sans-serif", 14).into_font().color(&colour)),
            ))
            .map_err(err)?;
    }
    if let Some(flag) = &map.optimum {
        flag_element(&mut chart, (flag.x, flag.y), &flag.text)?;
    }
    let (_, plot_rows) = chart.plotting_area().get_pixel_range();
    colour_bar(&bar, plot_rows, (zlo, zhi), map.colour_label, true)?;
    root.present().map_err(err)?;
    Ok(())
}

fn finite_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * (1.0 + hi.abs()) {
        return (lo - 0.5, hi + 0.5);
    }
    (lo, hi)
}

/// A flag at `at` (a staff and a red pennant) with a boxed caption.
fn flag_element<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    at: (f64, f64),
    text: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let w = 8 + 7 * text.chars().count() as i32;
    // The caption goes to the side with more room.
    let (px, _) = chart.backend_coord(&at);
    let (columns, _) = chart.plotting_area().get_pixel_range();
    let right = px + 20 + w < columns.end;
    let (bx0, bx1) = if right { (18, 18 + w) } else { (-18 - w, -18) };
    chart
        .draw_series(std::iter::once(
            EmptyElement::at(at)
                + PathElement::new([(0, 0), (0, -30)], BLACK.stroke_width(2))
                + Polygon::new(vec![(0, -30), (16, -24), (0, -18)], RED.filled())
                + Circle::new((0, 0), 4, BLACK.filled())
                + Rectangle::new([(bx0, -42), (bx1, -22)], WHITE.mix(0.85).filled())
                + Rectangle::new([(bx0, -42), (bx1, -22)], BLACK.stroke_width(1))
                + Text::new(text.to_owned(), ((bx0 + bx1) / 2, -32), label_style(13)),
        ))
        .map_err(err)?;
    Ok(())
}

/// The colour bar in the right-hand column `area`, spanning the pixel rows `rows` of the plot,
/// with its title and, for contour maps, a key to the design-point marks.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rows: std::ops::Range<i32>,
    (zlo, zhi): (f64, f64),
    title: &str,
    key: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let height = (rows.end - rows.start).max(40);
    let strip = area.clone().shrink((8, rows.start), (BAR_COLUMN - 8, height / 2 + height / 4));
    let mut bar = ChartBuilder::on(&strip)
        .y_label_area_size(0)
        .right_y_label_area_size(62)
        .build_cartesian_2d(0.0..1.0, zlo..zhi)
        .map_err(err)?;
    let steps = 100;
    bar.draw_series((0..steps).map(|s| {
        let a = zlo + (zhi - zlo) * s as f64 / steps as f64;
        let b = zlo + (zhi - zlo) * (s + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], ramp((s as f64 + 0.5) / steps as f64).filled())
    }))
    .map_err(err)?;
    let (_, decimals) = nice_levels(zlo, zhi, 8);
    let format = move |v: &f64| trim_zeros(format!("{v:.decimals$}"));
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(8)
        .y_label_formatter(&format)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, zlo), (1.0, zhi)],
        BLACK.stroke_width(1),
    )))
    .map_err(err)?;
    let under = rows.start + height / 2 + height / 4 + 14;
    let left = 10;
    let small = ("sans-serif", 13).into_font().color(&BLACK);
    let mut line = under;
    for piece in wrap(title, 16) {
        area.draw(&Text::new(piece, (left, line), small.clone())).map_err(err)?;
        line += 16;
    }
    if key {
        line += 8;
        area.draw(&(EmptyElement::at((left + 6, line + 7)) + Circle::new((0, 0), 5, RED.filled())))
            .map_err(err)?;
        area.draw(&Text::new("design point", (left + 18, line), small.clone())).map_err(err)?;
        line += 18;
        area.draw(
            &(EmptyElement::at((left + 6, line + 7))
                + Circle::new((0, 0), 5, RGBColor(60, 60, 60).stroke_width(2))),
        )
        .map_err(err)?;
        area.draw(&Text::new("other level,", (left + 18, line), small.clone())).map_err(err)?;
        area.draw(&Text::new("projected", (left + 18, line + 15), small.clone())).map_err(err)?;
        line += 34;
        area.draw(
            &(EmptyElement::at((left + 4, line + 14))
                + PathElement::new([(0, 0), (0, -16)], BLACK.stroke_width(2))
                + Polygon::new(vec![(0, -16), (10, -12), (0, -8)], RED.filled())),
        )
        .map_err(err)?;
        area.draw(&Text::new("optimum", (left + 18, line), small)).map_err(err)?;
    }
    Ok(())
}

/// The caption size (at most `largest` points) at which `title` fits in `width` pixels, taking a
/// DejaVu Sans character as 0.56 of the font size on average.
fn title_size(title: &str, width: u32, largest: u32) -> u32 {
    let chars = title.chars().count().max(1) as f64;
    let fitting = (f64::from(width) - 30.0) / (0.56 * chars);
    (fitting.floor() as u32).clamp(10, largest)
}

/// "14.0" → "14", "12.50" → "12.5": a number's text without trailing zeros after the point.
fn trim_zeros(text: String) -> String {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        text
    }
}

/// Splits `text` into lines of at most about `width` characters at spaces.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split_whitespace() {
        match lines.last_mut() {
            Some(line) if line.chars().count() + 1 + word.chars().count() <= width => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_owned()),
        }
    }
    lines
}

/// A design point in a 3-D surface view: where it is, what was observed and what the surface
/// predicts there.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// First factor.
    pub x: f64,
    /// Second factor.
    pub y: f64,
    /// The observed response.
    pub observed: f64,
    /// The surface's value at (x, y).
    pub predicted: f64,
}

/// A shaded 3-D view of a response surface.
#[derive(Clone, Debug)]
pub struct SurfaceView<'a> {
    /// Title and the two factor axes' titles.
    pub labels: Labels<'a>,
    /// The vertical axis's title (the response and its unit).
    pub z_label: &'a str,
    /// The surface on a regular grid (at least 2 × 2).
    pub grid: &'a Grid,
    /// Design points of the slice, drawn above (red) or below (pink) the surface.
    pub points: &'a [SurfacePoint],
    /// The optimum (x, y, ŷ), if there is one.
    pub optimum: Option<(f64, f64, f64)>,
}

/// A projected 3-D surface: shaded quadrilaterals with their mesh, drawn back to front, the
/// design points of the slice with drop lines to the surface, and the optimum.
pub fn surface_3d(stem: &Path, view: &SurfaceView<'_>) -> Result<Vec<PathBuf>> {
    check_grid(view.grid)?;
    struct View<'a>(&'a SurfaceView<'a>);
    impl Figure for View<'_> {
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
        where
            DB::ErrorType: 'static,
        {
            surface_body(root, self.0)
        }
    }
    draw_both(stem, &View(view))
}

fn surface_body<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    view: &SurfaceView<'_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let grid = view.grid;
    let (zlo, zhi) = finite_range(grid.z.iter().flatten().copied());
    let (vlo, vhi) = finite_range(
        grid.z.iter().flatten().copied().chain(view.points.iter().map(|p| p.observed)),
    );
    let width = root.dim_in_pixel().0 as i32;
    let (main, bar) = root.split_horizontally(width - BAR_COLUMN);
    root.fill(&WHITE).map_err(err)?;
    let (x0, x1) = (grid.xs[0], grid.xs[grid.xs.len() - 1]);
    let (y0, y1) = (grid.ys[0], grid.ys[grid.ys.len() - 1]);
    let size = title_size(view.labels.title, main.dim_in_pixel().0, 18);
    let mut chart = ChartBuilder::on(&main)
        .caption(view.labels.title, ("sans-serif", size))
        .margin(24)
        .build_cartesian_3d(x0..x1, vlo..vhi, y0..y1)
        .map_err(err)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.75;
        p.pitch = 0.42;
        p.scale = 0.78;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.06))
        .bold_grid_style(BLACK.mix(0.15))
        .max_light_lines(1)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    let mut quads = Vec::new();
    for j in 0..grid.ys.len() - 1 {
        for i in 0..grid.xs.len() - 1 {
            let corner = |a: usize, b: usize| (grid.xs[a], grid.z[b][a], grid.ys[b]);
            let c = [corner(i, j), corner(i + 1, j), corner(i + 1, j + 1), corner(i, j + 1)];
            if c.iter().any(|p| !p.1.is_finite()) {
                continue;
            }
            let mean = c.iter().map(|p| p.1).sum::<f64>() / 4.0;
            let centre = ((c[0].0 + c[2].0) / 2.0, mean, (c[0].2 + c[2].2) / 2.0);
            let depth = chart.as_coord_spec().projected_depth(&centre.0, &centre.1, &centre.2);
            quads.push((depth, c, mean));
        }
    }
    quads.sort_by_key(|q| std::cmp::Reverse(q.0));
    for (_, c, mean) in &quads {
        let colour = ramp((mean - zlo) / (zhi - zlo));
        chart
            .draw_series(std::iter::once(Polygon::new(c.to_vec(), colour.filled())))
            .map_err(err)?;
        let mut outline = c.to_vec();
        outline.push(c[0]);
        chart
            .draw_series(std::iter::once(PathElement::new(
                outline,
                BLACK.mix(0.35).stroke_width(1),
            )))
            .map_err(err)?;
    }
    for p in view.points {
        let above = p.observed >= p.predicted;
        let colour = if above { RED } else { RGBColor(240, 140, 170) };
        chart
            .draw_series(std::iter::once(PathElement::new(
                [(p.x, p.predicted, p.y), (p.x, p.observed, p.y)],
                colour.stroke_width(2),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Circle::new((p.x, p.observed, p.y), 5, colour.filled())))
            .map_err(err)?;
    }
    if let Some((x, y, z)) = view.optimum {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((x, z, y))
                    + PathElement::new([(0, 0), (0, -30)], BLACK.stroke_width(2))
                    + Polygon::new(vec![(0, -30), (16, -24), (0, -18)], RED.filled())
                    + Circle::new((0, 0), 4, BLACK.filled()),
            ))
            .map_err(err)?;
    }
    // Axis titles beside the base edges of the box.
    let style = label_style(15);
    let dx = (x1 - x0) * 0.32;
    let dy = (y1 - y0) * 0.32;
    for (at, text) in [
        (((x0 + x1) / 2.0, vlo, y1 + dy), view.labels.x),
        ((x1 + dx, vlo, (y0 + y1) / 2.0), view.labels.y),
        ((x0, vhi + 0.08 * (vhi - vlo), y1), view.z_label),
    ] {
        chart
            .draw_series(std::iter::once(Text::new(text.to_owned(), at, style.clone())))
            .map_err(err)?;
    }
    let (_, rows) = chart.plotting_area().get_pixel_range();
    let rows = rows.start + 40..rows.end - 60;
    colour_bar(&bar, rows, (zlo, zhi), view.z_label, false)?;
    let small = ("sans-serif", 13).into_font().color(&BLACK);
    if !view.points.is_empty() {
        let base = root.dim_in_pixel().1 as i32 - 70;
        let left = width - BAR_COLUMN + 10;
        root.draw(&(EmptyElement::at((left + 6, base + 7)) + Circle::new((0, 0), 5, RED.filled())))
            .map_err(err)?;
        root.draw(&Text::new("above surface", (left + 18, base), small.clone())).map_err(err)?;
        root.draw(
            &(EmptyElement::at((left + 6, base + 25))
                + Circle::new((0, 0), 5, RGBColor(240, 140, 170).filled())),
        )
        .map_err(err)?;
        root.draw(&Text::new("below surface", (left + 18, base + 18), small)).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// How a layer of an [`XyPlot`] is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// Filled circles.
    Points,
    /// A solid polyline.
    Line,
    /// Vertical stems from 0 with a dot on top (Cook's distance per run).
    Stems,
}

/// One layer of an [`XyPlot`].
#[derive(Clone, Debug)]
pub struct Layer {
    /// Legend entry (empty: no entry).
    pub name: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// How they are drawn.
    pub mark: Mark,
    /// Colour.
    pub colour: RGBColor,
    /// Optional text beside each point (empty strings draw nothing).
    pub tags: Vec<String>,
}

/// A labelled horizontal or vertical reference line.
#[derive(Clone, Debug)]
pub struct Rule {
    /// Where it crosses its axis.
    pub at: f64,
    /// Vertical (at an x value) or horizontal (at a y value).
    pub vertical: bool,
    /// Its label, drawn at the line's end.
    pub label: String,
    /// Colour.
    pub colour: RGBColor,
}

/// A general x–y diagnostic plot: layers of points, lines or stems, reference lines, optional
/// custom y ticks (a probability scale) and a note.
#[derive(Clone, Debug)]
pub struct XyPlot<'a> {
    /// Title and axis titles.
    pub labels: Labels<'a>,
    /// What is drawn.
    pub layers: Vec<Layer>,
    /// Reference lines.
    pub rules: Vec<Rule>,
    /// Custom y ticks (value, text); the default numeric ticks when `None`.
    pub y_ticks: Option<Vec<(f64, String)>>,
    /// Lines of text in the plot's upper-left corner.
    pub note: Vec<String>,
    /// Label the x axis with integers (run numbers).
    pub x_integers: bool,
    /// Fixed x range (default: the data's span, padded).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (default: the data's span, padded).
    pub y_range: Option<(f64, f64)>,
}

/// Draws an [`XyPlot`].
pub fn xy_plot(stem: &Path, plot: &XyPlot<'_>) -> Result<Vec<PathBuf>> {
    struct Xy<'a>(&'a XyPlot<'a>);
    impl Figure for Xy<'_> {
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
        where
            DB::ErrorType: 'static,
        {
            xy_body(root, self.0)
        }
    }
    draw_both(stem, &Xy(plot))
}

fn xy_body<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plot: &XyPlot<'_>) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let xs = plot.x_range.unwrap_or_else(|| {
        span(
            plot.layers
                .iter()
                .flat_map(|l| l.points.iter().map(|p| p.0))
                .chain(plot.rules.iter().filter(|r| r.vertical).map(|r| r.at)),
        )
    });
    let ys = plot.y_range.unwrap_or_else(|| {
        let stems = plot.layers.iter().any(|l| l.mark == Mark::Stems).then_some(0.0);
        span(
            plot.layers
                .iter()
                .flat_map(|l| l.points.iter().map(|p| p.1))
                .chain(plot.rules.iter().filter(|r| !r.vertical).map(|r| r.at))
                .chain(stems),
        )
    });
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(root)
        .caption(plot.labels.title, ("sans-serif", 20))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)
        .map_err(err)?;
    let integers = |v: &f64| format!("{v:.0}");
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(plot.labels.x)
            .y_desc(plot.labels.y)
            .light_line_style(BLACK.mix(0.04))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16));
        if plot.y_ticks.is_some() {
            mesh.disable_y_mesh().y_labels(0);
        }
        if plot.x_integers {
            mesh.x_label_formatter(&integers);
        }
        mesh.draw().map_err(err)?;
    }
    if let Some(ticks) = &plot.y_ticks {
        let (columns, _) = chart.plotting_area().get_pixel_range();
        for (y, text) in ticks.iter().filter(|(y, _)| (ys.0..=ys.1).contains(y)) {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    [(xs.0, *y), (xs.1, *y)],
                    BLACK.mix(0.1).stroke_width(1),
                )))
                .map_err(err)?;
            let (_, py) = chart.backend_coord(&(xs.0, *y));
            let style = ("sans-serif", 14)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Right, VPos::Center));
            root.draw(&Text::new(text.clone(), (columns.start - 8, py), style)).map_err(err)?;
            root.draw(&PathElement::new([(columns.start - 5, py), (columns.start, py)], BLACK))
                .map_err(err)?;
        }
    }
    let mut verticals = 0;
    for rule in &plot.rules {
        let (a, b) = if rule.vertical {
            ((rule.at, ys.0), (rule.at, ys.1))
        } else {
            ((xs.0, rule.at), (xs.1, rule.at))
        };
        chart
            .draw_series(DashedLineSeries::new([a, b], 6, 4, rule.colour.stroke_width(2)))
            .map_err(err)?;
        let style = ("sans-serif", 13).into_font().color(&rule.colour);
        // Labels of vertical rules are staggered so that close lines stay readable.
        let (anchor, offset) = if rule.vertical {
            verticals += 1;
            (b, (4, 4 + 16 * (verticals - 1)))
        } else {
            (b, (-8, -16))
        };
        let style = if rule.vertical {
            style.pos(Pos::new(HPos::Left, VPos::Top))
        } else {
            style.pos(Pos::new(HPos::Right, VPos::Top))
        };
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(anchor) + Text::new(rule.label.clone(), offset, style),
            ))
            .map_err(err)?;
    }
    let mut legend = false;
    for layer in &plot.layers {
        let colour = layer.colour;
        let drawn = match layer.mark {
            Mark::Points => chart
                .draw_series(layer.points.iter().map(|&p| Circle::new(p, 5, colour.filled())))
                .map_err(err)?,
            Mark::Line => chart
                .draw_series(LineSeries::new(layer.points.iter().copied(), colour.stroke_width(2)))
                .map_err(err)?,
            Mark::Stems => {
                chart
                    .draw_series(layer.points.iter().map(|&(x, y)| {
                        PathElement::new([(x, 0.0), (x, y)], colour.stroke_width(3))
                    }))
                    .map_err(err)?;
                chart
                    .draw_series(layer.points.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                    .map_err(err)?
            }
        };
        if !layer.name.is_empty() {
            legend = true;
            let mark = layer.mark;
            drawn.label(layer.name.clone()).legend(move |(x, y)| {
                if mark == Mark::Points {
                    EmptyElement::at((x + 10, y)) + Circle::new((0, 0), 5, colour.filled())
                } else {
                    EmptyElement::at((x, y)) + Circle::new((0, 0), 0, colour.filled())
                }
            });
        }
        let tag_style = ("sans-serif", 12).into_font().color(&BLACK);
        chart
            .draw_series(layer.points.iter().zip(&layer.tags).filter(|(_, t)| !t.is_empty()).map(
                |(&p, t)| EmptyElement::at(p) + Text::new(t.clone(), (7, -14), tag_style.clone()),
            ))
            .map_err(err)?;
    }
    if legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
    }
    let (columns, rows) = chart.plotting_area().get_pixel_range();
    let style = ("sans-serif", 14).into_font().color(&BLACK);
    for (k, line) in plot.note.iter().enumerate() {
        root.draw(&Text::new(
            line.clone(),
            (columns.start + 10, rows.start + 8 + 18 * k as i32),
            style.clone(),
        ))
        .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_png_and_svg() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("xtask-plots-{}", std::process::id()));
        let labels = Labels { title: "t", x: "x", y: "y" };
        let files = predicted_vs_actual(&dir.join("pva"), &labels, &[(1.0, 1.1), (2.0, 1.9)])?;
        let series = [Series {
            name: "s".into(),
            points: vec![(1.0, 2.0), (2.0, 3.0)],
            error: Some(vec![(1.5, 2.5), (2.5, 3.5)]),
        }];
        let more = lines(&dir.join("lines"), &labels, &series)?;
        let grid = Grid {
            xs: vec![0.0, 1.0],
            ys: vec![0.0, 1.0],
            z: vec![vec![0.0, 1.0], vec![1.0, 2.0]],
        };
        let marks = [DesignMark { x: 0.5, y: 0.5, count: 3, in_slice: true }];
        let flag = Some(Flag { x: 0.2, y: 0.8, text: "optimum".into() });
        let map = ContourMap {
            labels: labels.clone(),
            grid: &grid,
            colour_label: "z",
            points: &marks,
            optimum: flag,
        };
        let maps = contour_map(&dir.join("map"), &map)?;
        let view = SurfaceView {
            labels: labels.clone(),
            z_label: "z",
            grid: &grid,
            points: &[SurfacePoint { x: 0.5, y: 0.5, observed: 1.5, predicted: 1.0 }],
            optimum: Some((0.2, 0.8, 1.0)),
        };
        let views = surface_3d(&dir.join("view"), &view)?;
        let xy = XyPlot {
            labels: labels.clone(),
            layers: vec![Layer {
                name: "d".into(),
                points: vec![(1.0, 0.2), (2.0, 0.5)],
                mark: Mark::Stems,
                colour: BLUE,
                tags: vec![String::new(), "2".into()],
            }],
            rules: vec![Rule { at: 1.0, vertical: false, label: "D = 1".into(), colour: RED }],
            y_ticks: Some(vec![(0.5, "half".into())]),
            note: vec!["note".into()],
            x_integers: true,
            x_range: None,
            y_range: None,
        };
        let stems = xy_plot(&dir.join("xy"), &xy)?;
        for f in files.iter().chain(&more).chain(&maps).chain(&views).chain(&stems) {
            let len = std::fs::metadata(f)?.len();
            assert!(len > 500, "{} is only {len} bytes", f.display());
        }
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn bad_grids_are_refused() {
        let labels = Labels { title: "t", x: "x", y: "y" };
        let grid = Grid { xs: vec![0.0, 1.0], ys: vec![0.0], z: vec![vec![0.0, 1.0]] };
        let map = ContourMap { labels, grid: &grid, colour_label: "z", points: &[], optimum: None };
        assert!(contour_map(Path::new("/nonexistent/map"), &map).is_err());
    }

    #[test]
    fn long_titles_get_a_smaller_font() {
        assert_eq!(title_size("short", 770, 18), 18);
        let long = "x".repeat(95);
        let size = title_size(&long, 770, 18);
        assert!((10..18).contains(&size) && 0.56 * 95.0 * f64::from(size) <= 740.0, "{size}");
    }

    #[test]
    fn levels_are_round_and_inside() {
        let (levels, decimals) = nice_levels(39.3, 55.1, 8);
        assert_eq!(levels, [40.0, 42.0, 44.0, 46.0, 48.0, 50.0, 52.0, 54.0]);
        assert_eq!(decimals, 0);
        let (levels, decimals) = nice_levels(0.0, 1.0, 4);
        assert_eq!(levels, [0.25, 0.5, 0.75]);
        assert_eq!(decimals, 2);
        assert!(nice_levels(1.0, 1.0, 5).0.is_empty());
    }

    /// A plane z = x + y on the unit square: the level-1 contour is the diagonal x + y = 1, so
    /// every segment end lies on it (linear interpolation is exact for a plane).
    #[test]
    fn contour_segments_trace_a_plane_exactly() {
        let xs: Vec<f64> = (0..5).map(|i| f64::from(i) / 4.0).collect();
        let z = xs.iter().map(|y| xs.iter().map(|x| x + y).collect()).collect();
        let grid = Grid { xs: xs.clone(), ys: xs, z };
        let segments = contour_segments(&grid, 1.1);
        assert!(!segments.is_empty());
        for s in &segments {
            for (x, y) in s {
                assert!((x + y - 1.1).abs() < 1e-12, "({x}, {y})");
            }
        }
    }
}
