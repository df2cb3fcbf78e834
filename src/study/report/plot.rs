//! The report's figures: panels of line series drawn with `plotters` into PNG files, text in
//! the shipped DejaVu Sans (registered once, so no system font library is needed), and the
//! numbers of every figure written beside it as CSV.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The font every figure's text is drawn in (DejaVu Sans 2.37, Bitstream Vera licence,
/// `assets/fonts/LICENSE-DejaVu.txt`).
const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The family name the figures ask for.
const FAMILY: &str = "sans-serif";

/// Drawing a figure failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The shipped font did not load.
    #[error("the shipped font does not load")]
    Font,
    /// plotters reported an error.
    #[error("{path}: drawing failed: {message}")]
    Draw {
        /// The figure.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// The figure's data could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// Registers the shipped font under the family the figures use (once per process).
pub fn register_font() -> Result<(), PlotError> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        ok = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok();
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// One line of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Dashed (limits, references of the paper) or solid.
    pub dashed: bool,
    /// The points (x, y).
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A solid line.
    pub fn line(label: &str, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            color,
            dashed: false,
            points,
        }
    }

    /// A dashed line.
    pub fn dashed(label: &str, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            dashed: true,
            ..Self::line(label, color, points)
        }
    }
}

/// One chart of a figure.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Logarithmic y axis (all values must be positive).
    pub log_y: bool,
    /// The lines.
    pub series: Vec<Series>,
}

impl Panel {
    /// A panel with a linear y axis.
    pub fn new(title: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_y: false,
            series,
        }
    }
}

/// Colours of the report: reference, frequency splitting, benchmark, limits, extra.
pub mod colors {
    use plotters::style::RGBColor;
    /// The reference signal.
    pub const REFERENCE: RGBColor = RGBColor(20, 20, 20);
    /// Frequency splitting.
    pub const FS: RGBColor = RGBColor(31, 119, 180);
    /// The benchmark.
    pub const BENCHMARK: RGBColor = RGBColor(214, 39, 40);
    /// Limits.
    pub const LIMIT: RGBColor = RGBColor(127, 127, 127);
    /// A further series.
    pub const EXTRA: RGBColor = RGBColor(44, 160, 44);
    /// Another further series.
    pub const EXTRA2: RGBColor = RGBColor(255, 127, 14);
}

/// Range of the values with a 5 % margin (a flat or empty series gets a unit range).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 + 1e-3 * hi.abs().max(lo.abs()));
    (lo - pad, hi + pad)
}

/// Draws `panels` in a grid of `cols` columns into a PNG at `path` (`width` pixels wide,
/// 330 pixels per row) under `title`, and writes the plotted numbers to the same path with
/// `.csv` (columns panel, series, x, y).
pub fn figure(
    path: &Path,
    title: &str,
    panels: &[Panel],
    cols: usize,
    width: u32,
) -> Result<(), PlotError> {
    register_font()?;
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let height = 60 + 330 * rows as u32;
    let draw_err = |e: String| PlotError::Draw {
        path: path.into(),
        message: e,
    };
    {
        let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
        let root = root
            .titled(title, (FAMILY, 26))
            .map_err(|e| draw_err(e.to_string()))?;
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_panel(area, panel).map_err(draw_err)?;
        }
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    write_csv(&path.with_extension("csv"), panels)
}

fn draw_panel(area: &DrawingArea<BitMapBackend, Shift>, p: &Panel) -> Result<(), String> {
    // x spans the data exactly (time axes start at the drive's start).
    let (x0, x1) = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let ys = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1));
    let mut chart = ChartBuilder::on(area);
    chart
        .caption(&p.title, (FAMILY, 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(64);
    if p.log_y {
        let (lo, hi) = ys
            .filter(|v| *v > 0.0 && v.is_finite())
            .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
        let (lo, hi) = if lo > hi {
            (1e-3, 1.0)
        } else {
            (lo / 2.0, hi * 2.0)
        };
        let mut c = chart
            .build_cartesian_2d(x0..x1, (lo..hi).log_scale())
            .map_err(|e| e.to_string())?;
        c.configure_mesh()
            .x_desc(&p.x_label)
            .y_desc(&p.y_label)
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| e.to_string())?;
        for s in &p.series {
            let pts = s.points.iter().copied().filter(|q| q.1 > 0.0);
            draw_series(&mut c, s, pts)?;
        }
        legend(&mut c)
    } else {
        let (lo, hi) = range(ys);
        let mut c = chart
            .build_cartesian_2d(x0..x1, lo..hi)
            .map_err(|e| e.to_string())?;
        c.configure_mesh()
            .x_desc(&p.x_label)
            .y_desc(&p.y_label)
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| e.to_string())?;
        for s in &p.series {
            draw_series(&mut c, s, s.points.iter().copied())?;
        }
        legend(&mut c)
    }
}

fn draw_series<'a, X, Y>(
    c: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
    s: &Series,
    pts: impl Iterator<Item = (f64, f64)> + Clone,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let color = s.color;
    let style = ShapeStyle::from(&color).stroke_width(2);
    let anno = if s.dashed {
        c.draw_series(DashedLineSeries::new(pts, 6, 4, style))
            .map_err(|e| e.to_string())?
    } else {
        c.draw_series(LineSeries::new(pts, style))
            .map_err(|e| e.to_string())?
    };
    anno.label(s.label.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    Ok(())
}

fn legend<'a, X, Y>(
    c: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.4))
        .label_font((FAMILY, 12))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())
}

fn write_csv(path: &Path, panels: &[Panel]) -> Result<(), PlotError> {
    let io = |source: std::io::Error| PlotError::Io {
        path: path.into(),
        source,
    };
    let mut w = csv::Writer::from_path(path).map_err(|e| io(e.into()))?;
    w.write_record(["panel", "series", "x", "y"])
        .map_err(|e| io(e.into()))?;
    for p in panels {
        for s in &p.series {
            for (x, y) in &s.points {
                w.write_record([&p.title, &s.label, &format!("{x}"), &format!("{y}")])
                    .map_err(|e| io(e.into()))?;
            }
        }
    }
    w.flush().map_err(io)
}
