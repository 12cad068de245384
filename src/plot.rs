//! Charts for reports: points and lines against numeric axes, drawn with plotters into SVG or
//! PNG (by the file's extension), the text set in the `DejaVu Sans` font the binary carries, so a
//! plot looks the same on a laptop, a Raspberry Pi and a CI box without fonts.

use std::path::Path;
use std::sync::Once;

use anyhow::{Context as _, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A filled dot per point (one run, a seed).
    Dot,
    /// A cross per point (published values to compare with).
    Cross,
    /// A line through the points in order (a median).
    Line,
}

/// One series of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its legend entry.
    pub label: String,
    /// `(x, y)` in data units.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub mark: Mark,
    /// Index into the palette.
    pub color: usize,
}

/// One chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The caption.
    pub title: String,
    /// The x axis.
    pub x_label: String,
    /// The y axis.
    pub y_label: String,
    /// What it draws.
    pub series: Vec<Series>,
    /// Said in the plot area when no series has a point.
    pub empty_note: String,
    /// The y axis reaches at least this high (the fastest speed tried, say).
    pub y_top: Option<f64>,
    /// The legend in the lower right corner (where rising curves leave room), not the upper.
    pub legend_low: bool,
}

const SIZE: (u32, u32) = (800, 480);
const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(214, 39, 40),
];
const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and known to parse; a failure would leave the text out.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// The axes' ranges: the points' with a margin, from 0 (speeds, times and amounts of data are
/// read against zero).
fn ranges(figure: &Figure) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let points = figure.series.iter().flat_map(|s| s.points.iter());
    let (mut x1, mut y1) = (0.0_f64, 0.0_f64);
    for &(x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    let y1 = y1.max(figure.y_top.unwrap_or(0.0));
    let x1 = if x1 > 0.0 { x1 * 1.08 } else { 1.0 };
    let y1 = if y1 > 0.0 { y1 * 1.12 } else { 1.0 };
    (0.0..x1, 0.0..y1)
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("cannot draw the plot: {e}");
    root.fill(&WHITE).map_err(err)?;
    let (xs, ys) = ranges(figure);
    let mut chart = ChartBuilder::on(root)
        .caption(&figure.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(xs, ys)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(&figure.x_label)
        .y_desc(&figure.y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let mut labelled = false;
    for s in figure.series.iter().filter(|s| !s.points.is_empty()) {
        let color = PALETTE[s.color % PALETTE.len()];
        let points = s.points.iter().copied();
        let drawn = match s.mark {
            Mark::Line => chart.draw_series(LineSeries::new(points, color.stroke_width(2))),
            Mark::Dot => chart.draw_series(points.map(|p| Circle::new(p, 4, color.filled()))),
            Mark::Cross => {
                chart.draw_series(points.map(|p| Cross::new(p, 6, color.stroke_width(2))))
            }
        }
        .map_err(err)?;
        let mark = s.mark;
        drawn.label(s.label.as_str()).legend(
            move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                match mark {
                    Mark::Line => {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                            .into_dyn()
                    }
                    Mark::Dot => Circle::new((x + 9, y), 4, color.filled()).into_dyn(),
                    Mark::Cross => Cross::new((x + 9, y), 6, color.stroke_width(2)).into_dyn(),
                }
            },
        );
        labelled = true;
    }
    if labelled {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(if figure.legend_low {
                SeriesLabelPosition::LowerRight
            } else {
                SeriesLabelPosition::UpperRight
            })
            .draw()
            .map_err(err)?;
    } else {
        let (w, h) = root.dim_in_pixel();
        root.draw(&Text::new(
            figure.empty_note.as_str(),
            (w as i32 / 2 - 160, h as i32 / 2),
            ("sans-serif", 16),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The size of `n` figures stacked.
fn size(n: usize) -> (u32, u32) {
    (SIZE.0, SIZE.1 * n.max(1) as u32)
}

fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figures: &[Figure],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    for (area, figure) in root.split_evenly((figures.len().max(1), 1)).iter().zip(figures) {
        draw(area, figure)?;
    }
    root.present().map_err(|e| anyhow!("cannot draw the plot: {e}"))
}

/// The figures, stacked, as an SVG document.
pub fn svg(figures: &[Figure]) -> anyhow::Result<String> {
    register_font();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size(figures.len())).into_drawing_area();
        draw_all(&root, figures)?;
    }
    Ok(out)
}

/// The figures, stacked, as a PNG file's bytes.
pub fn png(figures: &[Figure]) -> anyhow::Result<Vec<u8>> {
    register_font();
    let (w, h) = size(figures.len());
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_all(&root, figures)?;
    }
    let mut bytes = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut bytes),
        &rgb,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(bytes)
}

/// Writes the figures, stacked, to `path` atomically, as SVG or PNG by its extension.
pub fn write(figures: &[Figure], path: &Path) -> anyhow::Result<()> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    let bytes = match ext.as_deref() {
        Some("svg") => svg(figures)?.into_bytes(),
        Some("png") => png(figures)?,
        _ => bail!("{}: plots are written as .svg or .png", path.display()),
    };
    crate::files::write_atomic(path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}
