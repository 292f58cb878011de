//! Bode plots of the OMCT, one figure per test (gain in dB above, phase in degrees below,
//! against frequency on a log axis), PNG and SVG, with plotters.
//!
//! The text is drawn with the bundled DejaVu Sans (`server/tools/assets/`, Bitstream Vera
//! licence) registered with plotters' `ab_glyph` renderer by `motiond_tools::plot`, whose PNG
//! and SVG writer this uses too, so the PNGs render on a machine without system fonts. The phase is drawn as reported, in
//! (−180°, 180°], on a fixed ±180° axis: twelve points a factor 1.58 apart do not sample a
//! resonance like Table V's (ξ = 0.028) finely enough to unwrap it unambiguously, so two
//! neighbouring points more than 180° apart are not joined by a line.

use std::path::{Path, PathBuf};

use motiond_tools::plot::{write_png_and_svg, Drawing, FAMILY};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::OmctError;
use crate::omct::Test;
use crate::report::Report;

/// Size of one figure, pixels.
const SIZE: (u32, u32) = (900, 700);

/// Lowest gain drawn, dB (a zero gain would be −∞).
const MIN_DB: f64 = -80.0;

const LINE: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
const FLAGGED: RGBColor = RGBColor(0xd6, 0x27, 0x28);

fn draw_error<E: std::fmt::Display>(e: E) -> OmctError {
    OmctError::Plot(e.to_string())
}

/// The points of one test as `(ω, gain dB, phase °, clean)`.
fn series(report: &Report, test: Test) -> Vec<(f64, f64, f64, bool)> {
    report
        .test(test)
        .map(|p| {
            let db = (20.0 * p.gain.log10()).max(MIN_DB);
            (p.frequency_radps, db, p.phase_deg, p.clean())
        })
        .collect()
}

/// One test's Bode plot.
struct Bode<'a> {
    report: &'a Report,
    test: Test,
}

impl Drawing for Bode<'_> {
    type Error = OmctError;

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), OmctError>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self.report, self.test)
    }
}

/// Write `DIR/bode_<test>.png` and `.svg` for every test; returns the paths written.
pub fn write_all(report: &Report, dir: &Path) -> Result<Vec<PathBuf>, OmctError> {
    let mut written = Vec::with_capacity(2 * Test::ALL.len());
    for test in Test::ALL {
        let stem = format!("bode_{}", test.name());
        written.extend(write_png_and_svg(&Bode { report, test }, dir, &stem, SIZE)?);
    }
    Ok(written)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    report: &Report,
    test: Test,
) -> Result<(), OmctError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_error)?;
    let title = format!(
        "OMCT {} — {}{}",
        test.title(),
        report.system,
        if report.servo { " (servo)" } else { "" }
    );
    let body = root.titled(&title, (FAMILY, 20)).map_err(draw_error)?;
    let (top, bottom) = body.split_vertically(SIZE.1 as i32 / 2 - 10);
    let pts = series(report, test);
    let (w0, w1) = (0.08f64, 20.0f64);
    let range = |v: &mut dyn Iterator<Item = f64>, pad: f64, min_span: f64| {
        let (lo, hi) = v
            .filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            });
        if lo > hi {
            return (-1.0, 1.0);
        }
        let mid = 0.5 * (lo + hi);
        let half = (0.5 * (hi - lo)).max(0.5 * min_span) + pad;
        (mid - half, mid + half)
    };
    let (g0, g1) = range(&mut pts.iter().map(|p| p.1), 3.0, 12.0);
    let (p0, p1) = (-180.0, 180.0);
    panel(
        &top,
        &pts.iter().map(|p| (p.0, p.1, p.3)).collect::<Vec<_>>(),
        (w0, w1),
        (g0, g1),
        &format!("gain (dB of {})", test.gain_unit()),
        Some(0.0),
        f64::INFINITY,
    )?;
    panel(
        &bottom,
        &pts.iter().map(|p| (p.0, p.2, p.3)).collect::<Vec<_>>(),
        (w0, w1),
        (p0, p1),
        "phase (°)",
        Some(0.0),
        180.0,
    )?;
    Ok(())
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    pts: &[(f64, f64, bool)],
    x: (f64, f64),
    y: (f64, f64),
    y_desc: &str,
    reference: Option<f64>,
    max_joined_step: f64,
) -> Result<(), OmctError>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d((x.0..x.1).log_scale(), y.0..y.1)
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .x_desc("ω (rad/s)")
        .y_desc(y_desc)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .draw()
        .map_err(draw_error)?;
    if let Some(r) = reference {
        if r >= y.0 && r <= y.1 {
            chart
                .draw_series(DashedLineSeries::new(
                    [(x.0, r), (x.1, r)],
                    4,
                    4,
                    BLACK.mix(0.5).stroke_width(1),
                ))
                .map_err(draw_error)?;
        }
    }
    for w in pts.windows(2) {
        if (w[1].1 - w[0].1).abs() <= max_joined_step {
            chart
                .draw_series(LineSeries::new(
                    [(w[0].0, w[0].1), (w[1].0, w[1].1)],
                    LINE.stroke_width(2),
                ))
                .map_err(draw_error)?;
        }
    }
    chart
        .draw_series(pts.iter().map(|p| {
            let color = if p.2 { LINE } else { FLAGGED };
            Circle::new((p.0, p.1), 4, color.filled())
        }))
        .map_err(draw_error)?;
    Ok(())
}
