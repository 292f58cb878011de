//! Plots of a replay or a recording, PNG and SVG (plotters), in the style of the seed's
//! figures:
//!
//! - `fig5_cues`: the cue at the centroid (what the aircraft does) against the cue felt in the
//!   cab, six channels (seed Figure 5: f_x, f_y, f_z, p, q, r);
//! - `fig6_pose`: commanded against measured pose of the base, six channels (seed Figure 6);
//! - `actuator_lengths`: the six actuator lengths against `l_min` / `l_max`.
//!
//! The text is drawn with a bundled font (DejaVu Sans, `server/tools/assets/`, Bitstream Vera
//! licence) registered with plotters' `ab_glyph` renderer, so PNGs render on a machine with
//! no system fonts.

pub mod figures;
pub mod table;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

pub use figures::{actuator_lengths, fig5_cues, fig6_pose, Limits};
pub use table::Table;

/// The bundled font (DejaVu Sans).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Font family name the plots ask for (the bundled font, once [`register_font`] ran).
pub const FAMILY: &str = "sans-serif";

/// Why a plot could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("reading CSV: {0}")]
    Csv(#[from] csv::Error),
    #[error("the input has no column `{name}`")]
    MissingColumn { name: String },
    #[error("the input has no rows")]
    Empty,
    #[error("the bundled font could not be loaded")]
    Font,
    #[error("drawing: {0}")]
    Draw(String),
}

/// One curve of a panel.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Values (already in the panel's unit), one per time sample; NaN leaves a gap.
    pub y: Vec<f64>,
    /// Drawn dashed.
    pub dashed: bool,
}

/// A horizontal reference line (a limit).
#[derive(Debug, Clone)]
pub struct Level {
    /// Legend text.
    pub label: String,
    /// Value in the panel's unit.
    pub value: f64,
}

/// One chart of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Y axis description with unit.
    pub y_label: String,
    /// Curves.
    pub lines: Vec<Line>,
    /// Reference levels.
    pub levels: Vec<Level>,
}

/// A figure: a title and a grid of panels sharing the time axis.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem (`fig5_cues` …).
    pub stem: String,
    /// Title drawn at the top.
    pub title: String,
    /// Rows × columns of the grid.
    pub grid: (usize, usize),
    /// Time, s.
    pub t: Vec<f64>,
    /// Panels, row-major.
    pub panels: Vec<Panel>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
];
const LEVEL_COLOR: RGBColor = RGBColor(0x60, 0x60, 0x60);

/// Largest number of points drawn per curve (longer curves are decimated by min/max buckets,
/// so peaks survive).
const MAX_POINTS: usize = 3000;

/// Register the bundled font with plotters (once per process).
pub fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font(FAMILY, FontStyle::Bold, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Something drawn the same way on either backend (a figure, a Bode plot).
pub trait Drawing {
    /// The drawing's error; a [`PlotError`] of the writing converts into it.
    type Error: From<PlotError>;

    /// Draw on `root`.
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), Self::Error>
    where
        DB::ErrorType: 'static;
}

/// Write `drawing` as `DIR/<stem>.png` and `DIR/<stem>.svg` at `size` pixels (the bundled
/// font registered, `dir` created); returns the two paths.
pub fn write_png_and_svg<D: Drawing>(
    drawing: &D,
    dir: &Path,
    stem: &str,
    size: (u32, u32),
) -> Result<[PathBuf; 2], D::Error> {
    register_font()?;
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        drawing.draw_on(&root)?;
        root.present().map_err(draw_error)?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        drawing.draw_on(&root)?;
        root.present().map_err(draw_error)?;
    }
    Ok([png, svg])
}

impl Drawing for Figure {
    type Error = PlotError;

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self)
    }
}

/// Write `figure` as `DIR/<stem>.png` and `DIR/<stem>.svg`; returns the paths written.
pub fn write(figure: &Figure, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let size = if figure.grid == (1, 1) {
        (1200, 640)
    } else {
        (600 * figure.grid.1 as u32, 40 + 330 * figure.grid.0 as u32)
    };
    Ok(write_png_and_svg(figure, dir, &figure.stem, size)?.to_vec())
}

fn draw_error<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_error)?;
    let body = root
        .titled(&figure.title, (FAMILY, 24))
        .map_err(draw_error)?;
    let areas = body.split_evenly(figure.grid);
    for (area, panel) in areas.iter().zip(figure.panels.iter()) {
        draw_panel(area, &figure.t, panel)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    t: &[f64],
    panel: &Panel,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let (t0, t1) = finite_range(t.iter().copied()).unwrap_or((0.0, 1.0));
    let values = panel
        .lines
        .iter()
        .flat_map(|l| l.y.iter().copied())
        .chain(panel.levels.iter().map(|l| l.value));
    let (y0, y1) = padded(finite_range(values).unwrap_or((-1.0, 1.0)));
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FAMILY, 17))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(62)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-9), y0..y1)
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(panel.y_label.as_str())
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(draw_error)?;
    for (k, line) in panel.lines.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let style = color.stroke_width(if line.dashed { 2 } else { 1 });
        let mut labelled = false;
        for run in finite_runs(t, &line.y) {
            let points = decimate(&run);
            let anno = if line.dashed {
                chart
                    .draw_series(DashedLineSeries::new(points, 6, 4, style))
                    .map_err(draw_error)?
            } else {
                chart
                    .draw_series(LineSeries::new(points, style))
                    .map_err(draw_error)?
            };
            if !labelled && !line.label.is_empty() {
                labelled = true;
                anno.label(line.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
        }
    }
    for level in &panel.levels {
        let style = LEVEL_COLOR.stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(
                [(t0, level.value), (t1, level.value)],
                3,
                3,
                style,
            ))
            .map_err(draw_error)?
            .label(level.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font((FAMILY, 12))
        .draw()
        .map_err(draw_error)?;
    Ok(())
}

/// Smallest and largest finite value.
fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// 5 % padding, and a minimum span so a flat curve is still visible.
fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    let span = (hi - lo).max(1e-6 * lo.abs().max(hi.abs())).max(1e-9);
    let pad = 0.05 * span + if hi - lo < 1e-9 { 1e-3 } else { 0.0 };
    (lo - pad, hi + pad)
}

/// The stretches of `(t, y)` where both are finite.
fn finite_runs(t: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for (&ti, &yi) in t.iter().zip(y.iter()) {
        if ti.is_finite() && yi.is_finite() {
            run.push((ti, yi));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// At most [`MAX_POINTS`] points: each bucket keeps its minimum and maximum, in time order.
fn decimate(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if points.len() <= MAX_POINTS {
        return points.to_vec();
    }
    let buckets = MAX_POINTS / 2;
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for chunk in points.chunks(size) {
        let (mut lo, mut hi) = (0, 0);
        for (k, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = k;
            }
            if p.1 > chunk[hi].1 {
                hi = k;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes_and_bounds_size() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|k| (k as f64, if k == 54_321 { 10.0 } else { (k as f64).sin() }))
            .collect();
        let d = decimate(&pts);
        assert!(d.len() <= MAX_POINTS + 1, "{} points", d.len());
        assert!(d.iter().any(|p| p.1 == 10.0));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn runs_split_at_gaps() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        let runs = finite_runs(&t, &y);
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }

    #[test]
    fn writes_png_and_svg_with_text() {
        let dir = std::env::temp_dir().join(format!("motiond-plot-test-{}", std::process::id()));
        let t: Vec<f64> = (0..500).map(|k| k as f64 * 0.01).collect();
        let figure = Figure {
            stem: "test".into(),
            title: "Test figure".into(),
            grid: (1, 1),
            t: t.clone(),
            panels: vec![Panel {
                title: "sine".into(),
                y_label: "y (m)".into(),
                lines: vec![Line {
                    label: "sin".into(),
                    y: t.iter().map(|v| v.sin()).collect(),
                    dashed: false,
                }],
                levels: vec![Level {
                    label: "limit".into(),
                    value: 0.9,
                }],
            }],
        };
        let files = write(&figure, &dir).unwrap();
        let png = std::fs::metadata(&files[0]).unwrap().len();
        assert!(png > 5_000, "png is {png} bytes");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("Test figure") && svg.contains("y (m)"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
