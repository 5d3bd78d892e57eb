//! What both figures share: the look (fonts, colours, grid), ranges of finite data,
//! lines broken at missing values and the time axis.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// A chart with f64 axes.
pub type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Font family of every text (the renderer maps it to an installed font).
pub const FONT: &str = "sans-serif";

/// Caption, label and tick sizes, px.
pub const CAPTION_PX: u32 = 22;
pub const LABEL_PX: u32 = 17;
pub const TICK_PX: u32 = 15;
pub const LEGEND_PX: u32 = 15;

/// A colour per controller name (fixed, so figures of different runs compare).
pub fn controller_colour(name: &str, i: usize) -> RGBColor {
    match name {
        "rbc" => RGBColor(90, 90, 90),
        "rbc-reset" => RGBColor(230, 145, 30),
        "exmpc" => RGBColor(31, 100, 200),
        "lbmpc" => RGBColor(210, 40, 40),
        _ => series_colour(i + 5),
    }
}

/// The i-th colour of a qualitative palette (zones, outputs).
pub fn series_colour(i: usize) -> RGBColor {
    const P: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    P[i % P.len()]
}

/// (min, max) of the finite values of every series, padded by `pad` of the span (and
/// widened to `min_span` around its centre); `(0, 1)` without finite data.
pub fn finite_range<'a>(
    series: impl IntoIterator<Item = &'a [f64]>,
    pad: f64,
    min_span: f64,
) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &v in s.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    if hi - lo < min_span {
        let c = 0.5 * (lo + hi);
        lo = c - 0.5 * min_span;
        hi = c + 0.5 * min_span;
    }
    let p = pad * (hi - lo);
    (lo - p, hi + p)
}

/// The finite (x, y) runs of a series: a missing value breaks the line.
pub fn segments(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            cur.push((a, b));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Draws `y(x)` as a line in `style`, with a legend entry `label` if given.
pub fn line<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x: &[f64],
    y: &[f64],
    style: ShapeStyle,
    label: Option<&str>,
) -> Result<(), String> {
    let mut first = true;
    for seg in segments(x, y) {
        let drawn = chart
            .draw_series(LineSeries::new(seg, style))
            .map_err(|e| e.to_string())?;
        if first {
            if let Some(l) = label {
                drawn.label(l).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], style.stroke_width(3))
                });
            }
            first = false;
        }
    }
    Ok(())
}

/// One line per named series in palette order, with the legend at the upper right.
pub fn named_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x: &[f64],
    series: &[(String, Vec<f64>)],
) -> Result<(), String> {
    for (i, (name, y)) in series.iter().enumerate() {
        line(chart, x, y, series_colour(i).stroke_width(2), Some(name))?;
    }
    legend(chart, SeriesLabelPosition::UpperRight)
}

/// Fills the region between `lo(x)` and `hi(x)` (a band that may change over time).
pub fn band<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x: &[f64],
    lo: &[f64],
    hi: &[f64],
    colour: RGBAColor,
    label: Option<&str>,
) -> Result<(), String> {
    let mut first = true;
    let upper = segments(x, hi);
    for seg in upper {
        let (x0, x1) = (seg[0].0, seg[seg.len() - 1].0);
        let mut pts = seg.clone();
        let mut lower: Vec<(f64, f64)> = x
            .iter()
            .zip(lo)
            .filter(|(a, b)| **a >= x0 && **a <= x1 && b.is_finite())
            .map(|(a, b)| (*a, *b))
            .collect();
        lower.reverse();
        pts.extend(lower);
        let drawn = chart
            .draw_series(std::iter::once(Polygon::new(pts, colour.filled())))
            .map_err(|e| e.to_string())?;
        if first {
            if let Some(l) = label {
                drawn.label(l).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 22, y + 6)], colour.filled())
                });
            }
            first = false;
        }
    }
    Ok(())
}

/// The time axis of a span of `hours`: hours up to two days, days beyond.
#[derive(Debug, Clone, Copy)]
pub struct TimeAxis {
    /// Divide hours by this for the axis value.
    pub hours_per_unit: f64,
    /// The axis title's unit.
    pub unit: &'static str,
}

impl TimeAxis {
    /// The axis for a span of `hours`.
    pub fn for_span(hours: f64) -> Self {
        if hours <= 48.0 {
            Self {
                hours_per_unit: 1.0,
                unit: "h",
            }
        } else {
            Self {
                hours_per_unit: 24.0,
                unit: "d",
            }
        }
    }

    /// Axis values of times `t_s` measured from `t0_s`.
    pub fn values(&self, t_s: &[f64], t0_s: f64) -> Vec<f64> {
        t_s.iter()
            .map(|t| (t - t0_s) / 3600.0 / self.hours_per_unit)
            .collect()
    }
}

/// The axes of every panel: a faint grid, ticks and axis titles.
pub fn mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x_desc: &str,
    y_desc: &str,
) -> Result<(), String> {
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.08))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, TICK_PX))
        .axis_desc_style((FONT, LABEL_PX))
        .draw()
        .map_err(|e| e.to_string())
}

/// A tick label: at most two decimals, none for whole numbers, never "-0".
pub fn tick(v: &f64) -> String {
    let r = (v * 100.0).round() / 100.0 + 0.0;
    if r.fract() == 0.0 {
        format!("{r:.0}")
    } else {
        format!("{r}")
    }
}

/// The legend of a panel at `pos`.
pub fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    pos: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font((FONT, LEGEND_PX))
        .draw()
        .map_err(|e| e.to_string())
}
