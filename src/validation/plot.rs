//! PNG line charts of probes against the experiment, drawn with `plotters` on a bitmap and
//! encoded with `png`. Text uses DejaVu Sans embedded in the program, so no system font is
//! needed.

use super::ValidationError;
use crate::math::Real;
use crate::output::write_atomic_with;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::io;
use std::path::Path;
use std::sync::Once;

/// Width of a chart in pixels.
pub const WIDTH: u32 = 960;

/// Height of a chart in pixels.
pub const HEIGHT: u32 = 540;

/// How a curve is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// The measurement compared with: a black line.
    Measured,
    /// Another measurement series: a grey line.
    OtherMeasured,
    /// The simulation: a red line.
    Simulated,
    /// Measured points: blue dots.
    Points,
}

/// One curve of a chart. Non-finite values break the line.
#[derive(Clone, Debug)]
pub struct Curve<'a> {
    /// Legend text.
    pub label: String,
    /// Times.
    pub t: &'a [Real],
    /// Values.
    pub v: &'a [Real],
    /// How it is drawn.
    pub style: Style,
}

/// A shaded band between two curves over the same times.
#[derive(Clone, Debug)]
pub struct Area<'a> {
    /// Legend text.
    pub label: String,
    /// Times.
    pub t: &'a [Real],
    /// Lower edge.
    pub lower: &'a [Real],
    /// Upper edge.
    pub upper: &'a [Real],
}

/// A chart: title, axis labels, curves, an optional band.
#[derive(Clone, Debug)]
pub struct Chart<'a> {
    /// Title above the chart.
    pub title: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the vertical axis.
    pub y_label: String,
    /// The horizontal range; `None` spans every curve.
    pub x_range: Option<(Real, Real)>,
    /// The curves, drawn in order.
    pub curves: Vec<Curve<'a>>,
    /// A band drawn below the curves.
    pub area: Option<Area<'a>>,
}

fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        // DejaVu Sans is a valid TrueType font, so registering it cannot fail.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Largest number of samples a band is reduced to before it is drawn (by the lowest lower and
/// highest upper value in each of that many time buckets), about two per pixel column.
const AREA_SAMPLES: usize = 2 * WIDTH as usize;

fn finite_span(values: impl Iterator<Item = Real>) -> Option<(Real, Real)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

/// Pads a range by 5 % on each side, or to a unit width if it is empty.
fn padded((lo, hi): (Real, Real)) -> (Real, Real) {
    if hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (lo - 0.5, hi + 0.5)
    }
}

/// A run of points of a curve, drawn as one line.
type Segment = Vec<(Real, Real)>;

/// The runs of consecutive samples of a curve with finite values and time in `[a, b]`, each
/// extended by its neighbouring samples so that lines reach the chart's edges.
fn segments(t: &[Real], v: &[Real], a: Real, b: Real) -> Vec<Segment> {
    let n = t.len().min(v.len());
    let inside = |i: usize| t[i] >= a && t[i] <= b;
    let mut out = Vec::new();
    let mut current: Segment = Vec::new();
    for i in 0..n {
        let near = inside(i) || (i + 1 < n && inside(i + 1)) || (i > 0 && inside(i - 1));
        if near && v[i].is_finite() && t[i].is_finite() {
            current.push((t[i], v[i]));
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The band reduced to at most [`AREA_SAMPLES`] buckets within `[a, b]`, as a closed polygon.
fn area_polygon(area: &Area, a: Real, b: Real) -> Vec<(Real, Real)> {
    let n = area.t.len().min(area.lower.len()).min(area.upper.len());
    let idx: Vec<usize> = (0..n)
        .filter(|&i| {
            area.t[i] >= a
                && area.t[i] <= b
                && area.lower[i].is_finite()
                && area.upper[i].is_finite()
        })
        .collect();
    if idx.is_empty() {
        return Vec::new();
    }
    let per = idx.len().div_ceil(AREA_SAMPLES);
    let (mut low, mut high) = (Vec::new(), Vec::new());
    for chunk in idx.chunks(per) {
        let t = area.t[chunk[chunk.len() / 2]];
        let lo = chunk
            .iter()
            .map(|&i| area.lower[i])
            .fold(Real::INFINITY, Real::min);
        let hi = chunk
            .iter()
            .map(|&i| area.upper[i])
            .fold(Real::NEG_INFINITY, Real::max);
        low.push((t, lo));
        high.push((t, hi));
    }
    high.reverse();
    low.extend(high);
    low
}

/// Draws `chart` and writes it to `path` as an RGB PNG of [`WIDTH`] x [`HEIGHT`] pixels,
/// atomically (see [`write_atomic_with`]).
pub fn draw_png(path: &Path, chart: &Chart) -> Result<(), ValidationError> {
    register_font();
    let plot_error = |e: &dyn std::fmt::Display| ValidationError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let all_t = chart.curves.iter().flat_map(|c| c.t.iter().copied());
    let (x0, x1) = match chart.x_range {
        Some(r) => r,
        None => finite_span(all_t).unwrap_or((0.0, 1.0)),
    };
    let (x0, x1) = if x1 > x0 {
        (x0, x1)
    } else {
        (x0 - 0.5, x0 + 0.5)
    };
    let lines: Vec<(Style, &str, Vec<Segment>)> = chart
        .curves
        .iter()
        .map(|c| (c.style, c.label.as_str(), segments(c.t, c.v, x0, x1)))
        .collect();
    let polygon = chart
        .area
        .as_ref()
        .map(|a| area_polygon(a, x0, x1))
        .unwrap_or_default();
    let visible = lines
        .iter()
        .flat_map(|(_, _, segs)| segs.iter().flatten())
        .chain(&polygon)
        .filter(|p| p.0 >= x0 && p.0 <= x1)
        .map(|p| p.1);
    let (y0, y1) = padded(finite_span(visible).unwrap_or((0.0, 1.0)));

    let mut buffer = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(&e))?;
        let mut ctx = ChartBuilder::on(&root)
            .caption(&chart.title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| plot_error(&e))?;
        ctx.configure_mesh()
            .x_desc(&chart.x_label)
            .y_desc(&chart.y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| plot_error(&e))?;
        if let Some(area) = &chart.area {
            if !polygon.is_empty() {
                let fill = RGBColor(120, 170, 230).mix(0.45);
                ctx.draw_series(std::iter::once(Polygon::new(
                    polygon.clone(),
                    fill.filled(),
                )))
                .map_err(|e| plot_error(&e))?
                .label(area.label.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], fill.filled()));
            }
        }
        for (style, label, segs) in &lines {
            let color = match style {
                Style::Measured => BLACK,
                Style::OtherMeasured => RGBColor(150, 150, 150),
                Style::Simulated => RGBColor(210, 30, 30),
                Style::Points => RGBColor(30, 80, 200),
            };
            for (i, seg) in segs.iter().enumerate() {
                if *style == Style::Points {
                    let anno = ctx
                        .draw_series(seg.iter().map(|&p| Circle::new(p, 5, color.filled())))
                        .map_err(|e| plot_error(&e))?;
                    if i == 0 {
                        anno.label(*label)
                            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
                    }
                } else {
                    let anno = ctx
                        .draw_series(LineSeries::new(seg.iter().copied(), color.stroke_width(2)))
                        .map_err(|e| plot_error(&e))?;
                    if i == 0 {
                        anno.label(*label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                    }
                }
            }
        }
        ctx.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| plot_error(&e))?;
        root.present().map_err(|e| plot_error(&e))?;
    }
    write_atomic_with(path, |w| {
        let mut encoder = png::Encoder::new(w, WIDTH, HEIGHT);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(io::Error::other)?;
        writer.write_image_data(&buffer).map_err(io::Error::other)?;
        writer.finish().map_err(io::Error::other)
    })?;
    Ok(())
}
