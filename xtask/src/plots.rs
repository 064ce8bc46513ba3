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

/// A filled contour map of a two-factor response surface, with the value range in the title.
pub fn contour(stem: &Path, labels: &Labels<'_>, grid: &Grid) -> Result<Vec<PathBuf>> {
    if grid.xs.len() < 2 || grid.ys.len() < 2 || grid.z.len() != grid.ys.len() {
        return Err(anyhow!("contour grid must be at least 2 × 2 and z must have one row per y"));
    }
    struct Contour<'a>(&'a Labels<'a>, &'a Grid);
    impl Figure for Contour<'_> {
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
        where
            DB::ErrorType: 'static,
        {
            contour_body(root, self.0, self.1)
        }
    }
    draw_both(stem, &Contour(labels, grid))
}

fn contour_body<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    labels: &Labels<'_>,
    grid: &Grid,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (zlo, zhi) = span(grid.z.iter().flatten().copied());
    let x0 = grid.xs[0];
    let x1 = grid.xs[grid.xs.len() - 1];
    let y0 = grid.ys[0];
    let y1 = grid.ys[grid.ys.len() - 1];
    let dx = (x1 - x0) / (grid.xs.len() - 1) as f64;
    let dy = (y1 - y0) / (grid.ys.len() - 1) as f64;
    let title = format!("{} ({zlo:.1} … {zhi:.1})", labels.title);
    let mut chart = chart(
        root,
        &title,
        22,
        labels,
        x0 - dx / 2.0..x1 + dx / 2.0,
        y0 - dy / 2.0..y1 + dy / 2.0,
    )?;
    let levels = 12.0;
    let cells = grid.ys.iter().enumerate().flat_map(|(j, &y)| {
        grid.xs.iter().enumerate().map(move |(i, &x)| {
            let z = grid.z[j].get(i).copied().unwrap_or(f64::NAN);
            // Banded colours make the contour lines visible without a line tracer.
            let t = ((z - zlo) / (zhi - zlo)).clamp(0.0, 1.0);
            let band = (t * levels).floor() / levels;
            let colour = ViridisRGB::get_color(band as f32);
            Rectangle::new(
                [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                colour.filled(),
            )
        })
    });
    chart.draw_series(cells).map_err(err)?;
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
        let maps = contour(&dir.join("map"), &labels, &grid)?;
        for f in files.iter().chain(&more).chain(&maps) {
            let len = std::fs::metadata(f)?.len();
            assert!(len > 500, "{} is only {len} bytes", f.display());
        }
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }
}
