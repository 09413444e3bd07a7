//! Small, dependency-free SVG charts: line charts (several series, limit lines with the
//! forbidden side shaded, linear or logarithmic y) and overlaid histograms, with ticks at
//! round values and labels that do not overlap.
//!
//! Each chart is one `<svg>` element with `id`, a `viewBox` (so it scales with the page) and
//! one `<path class="series" data-series="NAME">` per series. A line chart also carries
//! `data-plot-left`, `data-plot-right`, `data-x-min`, `data-x-max` (its x axis in viewBox
//! pixels and data units) and a hidden `<line class="cursor">`, so a script can mark a time on
//! it.

use std::fmt::Write as _;

/// Width of an average character relative to the font size (sans-serif), for layout.
pub(crate) const CHAR_WIDTH: f64 = 0.6;
/// Tick-label font size (viewBox px).
pub(crate) const LABEL_FONT: f64 = 11.0;
/// Title font size (viewBox px).
pub(crate) const TITLE_FONT: f64 = 13.0;
/// Height of one header row (title or legend).
pub(crate) const HEADER_ROW: f64 = 18.0;
/// Pixels per tick the axes aim for.
const X_TICK_SPACING: f64 = 80.0;
const Y_TICK_SPACING: f64 = 30.0;
/// A tight log axis reaches this factor beyond the data on either side.
const LOG_MARGIN: f64 = 1.15;
/// Fraction of the y range left beyond the data (and limit lines) on a linear y axis, so
/// that lines at the extremes and the shaded side of a limit stay visible.
const Y_PADDING: f64 = 0.05;
/// Height of the notes line between the header and the plot.
const NOTE_ROW: f64 = 13.0;

/// How values map to an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScaleKind {
    /// Proportional.
    Linear,
    /// Proportional to `log10`; values ≤ 0 are drawn at the bottom of the axis.
    Log,
}

/// One line of a line chart.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// Legend name.
    pub name: &'a str,
    /// CSS colour.
    pub color: &'a str,
    /// x values (same length as `y`).
    pub x: &'a [f64],
    /// y values, in the chart's display unit.
    pub y: Vec<f64>,
    /// Drawn dashed (a variant of the solid series of the same name).
    pub dashed: bool,
}

/// Which side of a limit line is out of bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Forbidden {
    /// Values above the line are out of bounds.
    Above,
    /// Values below the line are out of bounds.
    Below,
}

/// A horizontal limit line with its forbidden side hatched. It has a style of its own that no
/// series has ([`LIMIT_COLOR`], dotted), is drawn above the series, is labelled in the right
/// margin, where no series can cover the label, and has a "limit" legend entry.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitLine {
    /// y value, in the chart's display unit.
    pub value: f64,
    /// Which limit ("max"), drawn in the right margin just above the line.
    pub name: String,
    /// Its value as text ("270"), drawn in the right margin just below the line.
    pub value_label: String,
    /// The out-of-bounds side.
    pub forbidden: Forbidden,
}

/// A horizontal reference band between two values (a bracket on a figure), shaded under the
/// series, its ends drawn as thin lines, named in the legend (bands of the same name share an
/// entry) and labelled in the right margin.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Lower end, in the chart's display unit.
    pub lo: f64,
    /// Upper end (≥ `lo`), in the chart's display unit.
    pub hi: f64,
    /// Legend name.
    pub name: String,
    /// Short label drawn in the right margin beside the band.
    pub label: String,
}

/// Colour of reference bands: a mid grey, apart from the series' palette and the limits'
/// near-black.
const BAND_COLOR: &str = "#8a8f98";

/// Colour of limit lines, their labels and their hatching: near-black, which no series uses
/// (series take the report's controller palette or greys lighter than this).
pub(crate) const LIMIT_COLOR: &str = "#1b1b1b";
/// Dash pattern of limit lines: dotted, unlike the solid and `5 3`-dashed series.
const LIMIT_DASH: &str = "1.5 2.5";
/// Font size of limit labels (viewBox px).
const LIMIT_FONT: f64 = 10.0;

/// How a legend entry's sample line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stroke {
    /// A solid line (a series).
    Solid,
    /// A dashed line (a variant of a series).
    Dashed,
    /// A limit line's style.
    Limit,
    /// A reference band's shading.
    Band,
}

/// One legend entry: a sample line and a name.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LegendEntry {
    /// The name shown.
    pub(crate) name: String,
    /// CSS colour of the sample line.
    pub(crate) color: String,
    /// Its style.
    pub(crate) stroke: Stroke,
}

/// A chart of series against a shared x axis.
#[derive(Debug, Clone)]
pub struct LineChart<'a> {
    /// Element id.
    pub id: String,
    /// Title above the plot.
    pub title: String,
    /// x-axis title, with unit.
    pub x_title: String,
    /// y-axis title, with unit.
    pub y_title: String,
    /// viewBox width and height (px).
    pub size: (f64, f64),
    /// y-axis scale.
    pub y_scale: ScaleKind,
    /// Whether the y range must include 0 (linear scale only).
    pub y_from_zero: bool,
    /// The smallest y span shown (linear scale), so that numerical noise on a constant
    /// does not fill the chart.
    pub y_min_span: f64,
    /// The lines.
    pub series: Vec<Series<'a>>,
    /// Limit lines; each one's value is included in the y range.
    pub limits: Vec<LimitLine>,
    /// Reference bands, drawn under the series; each one's ends are included in the y range.
    pub bands: Vec<Band>,
    /// Short notes drawn right-aligned just above the plot (e.g. limits outside the range).
    pub notes: Vec<String>,
}

/// Overlaid histograms of several value sets on shared bins.
#[derive(Debug, Clone)]
pub struct Histogram<'a> {
    /// Element id.
    pub id: String,
    /// Title above the plot.
    pub title: String,
    /// x-axis title, with unit.
    pub x_title: String,
    /// y-axis title.
    pub y_title: String,
    /// viewBox width and height (px).
    pub size: (f64, f64),
    /// Logarithmic bins and x axis (values ≤ 0 go into the first bin).
    pub log_x: bool,
    /// Number of bins.
    pub bins: usize,
    /// The value sets.
    pub series: Vec<HistogramSeries<'a>>,
}

/// One value set of a [`Histogram`]; its median is marked with a dashed line.
#[derive(Debug, Clone)]
pub struct HistogramSeries<'a> {
    /// Legend name.
    pub name: &'a str,
    /// CSS colour.
    pub color: &'a str,
    /// The values (x-axis unit).
    pub values: &'a [f64],
    /// The values' median (x-axis unit), marked with a dashed line; the caller computes it, so
    /// that the drawing does not decide which percentile rule a report uses.
    pub median: f64,
}

/// Marks at the times of events (flagged control steps), one row per series, against a time
/// axis shared with the line charts (it carries the same `data-*` attributes and cursor).
#[derive(Debug, Clone)]
pub struct EventStrip<'a> {
    /// Element id.
    pub id: String,
    /// Title above the plot.
    pub title: String,
    /// x-axis title, with unit.
    pub x_title: String,
    /// viewBox width; the height follows from the number of rows.
    pub width: f64,
    /// The x range shown (data units).
    pub x_range: (f64, f64),
    /// The rows, top to bottom.
    pub rows: Vec<EventRow<'a>>,
}

/// One row of an [`EventStrip`].
#[derive(Debug, Clone)]
pub struct EventRow<'a> {
    /// Label drawn left of the row.
    pub label: String,
    /// Series name (`data-series`).
    pub series: &'a str,
    /// CSS colour of the marks.
    pub color: &'a str,
    /// Times of the events (data units).
    pub x: Vec<f64>,
}

/// Escapes text for SVG/HTML text and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// An axis: data range, scale and the ticks to label, mapped onto a pixel interval.
#[derive(Debug, Clone)]
pub(crate) struct Axis {
    kind: ScaleKind,
    lo: f64,
    hi: f64,
    /// `(value, label)`; a `None` label is a minor tick.
    ticks: Vec<(f64, Option<String>)>,
    /// Power of ten divided out of the labels and shown in the axis title (linear only).
    exponent: i32,
    pixel_lo: f64,
    pixel_hi: f64,
}

impl Axis {
    /// An axis over data in `[lo, hi]` with about `target` labelled ticks. A `tight` axis
    /// ends at the data (nearly, for a log scale); otherwise it ends at ticks.
    pub(crate) fn new(kind: ScaleKind, lo: f64, hi: f64, target: usize, tight: bool) -> Self {
        match kind {
            ScaleKind::Linear => Self::linear(lo, hi, target, tight),
            ScaleKind::Log => Self::log(lo, hi, tight),
        }
    }

    fn linear(lo: f64, hi: f64, target: usize, tight: bool) -> Self {
        let (lo, hi) = widen_if_flat(lo, hi);
        let step = nice_step(hi - lo, target.max(2));
        let (first, last) = if tight {
            ((lo / step - 1e-9).ceil(), (hi / step + 1e-9).floor())
        } else {
            ((lo / step + 1e-9).floor(), (hi / step - 1e-9).ceil())
        };
        let (lo, hi) = if tight { (lo, hi) } else { (first * step, last * step) };
        let largest = (first * step).abs().max((last * step).abs()).max(lo.abs()).max(hi.abs());
        let exponent = if !(1e-2..1e5).contains(&largest) { 3 * (largest.log10() / 3.0).floor() as i32 } else { 0 };
        let divisor = 10f64.powi(exponent);
        let decimals = step_decimals(step / divisor);
        let ticks = (first as i64..=last as i64)
            .map(|i| {
                let value = i as f64 * step;
                (value, Some(format_fixed(value / divisor, decimals)))
            })
            .collect();
        Self { kind: ScaleKind::Linear, lo, hi, ticks, exponent, pixel_lo: 0.0, pixel_hi: 1.0 }
    }

    fn log(lo: f64, hi: f64, tight: bool) -> Self {
        let hi = if hi > 0.0 { hi } else { 1.0 };
        let lo = if lo > 0.0 && lo < hi { lo } else { hi / 10.0 };
        let (lo, hi) = if tight {
            (lo / LOG_MARGIN, hi * LOG_MARGIN)
        } else {
            (10f64.powi(lo.log10().floor() as i32), 10f64.powi((hi.log10().ceil() as i32).max(lo.log10().floor() as i32 + 1)))
        };
        let first = lo.log10().floor() as i32;
        let last = hi.log10().ceil() as i32;
        let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
        let decades = (first..=last).filter(|&k| inside(10f64.powi(k))).count() as i32;
        let label_every = decades / 7 + 1;
        let mut ticks = Vec::new();
        for k in first..=last {
            let decade = 10f64.powi(k);
            for m in 1..10 {
                let value = m as f64 * decade;
                if !inside(value) {
                    continue;
                }
                let label = if m == 1 {
                    (k.rem_euclid(label_every) == 0).then(|| power_of_ten_label(k))
                } else {
                    (decades <= 2 && (m == 2 || m == 5) && (-2..=4).contains(&k)).then(|| format_fixed(value, (-k).max(0) as usize))
                };
                ticks.push((value, label));
            }
        }
        Self { kind: ScaleKind::Log, lo, hi, ticks, exponent: 0, pixel_lo: 0.0, pixel_hi: 1.0 }
    }

    pub(crate) fn placed(mut self, pixel_lo: f64, pixel_hi: f64) -> Self {
        self.pixel_lo = pixel_lo;
        self.pixel_hi = pixel_hi;
        self
    }

    /// Pixel position of `value`, clamped to the axis for values a log scale cannot show.
    pub(crate) fn map(&self, value: f64) -> f64 {
        let fraction = match self.kind {
            ScaleKind::Linear => (value - self.lo) / (self.hi - self.lo),
            ScaleKind::Log => (value.max(self.lo).log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10()),
        };
        self.pixel_lo + fraction * (self.pixel_hi - self.pixel_lo)
    }

    fn widest_label(&self) -> usize {
        self.ticks.iter().filter_map(|(_, l)| l.as_ref()).map(|l| l.chars().count()).max().unwrap_or(1)
    }

    /// `title` with the divided-out power of ten, if any.
    fn title(&self, title: &str) -> String {
        match self.exponent {
            0 => title.to_string(),
            e => format!("{title} ×{}", power_of_ten_label(e)),
        }
    }
}

/// `[lo, hi]` widened when it is (almost) a single value, so that it has a visible extent.
fn widen_if_flat(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    let size = lo.abs().max(hi.abs());
    if span > 1e-9 * size && span > 0.0 {
        return (lo, hi);
    }
    let half = if size > 0.0 { 0.1 * size } else { 1.0 };
    (lo - half, hi + half)
}

/// The tick step of 1, 2 or 5 × 10^k that divides `span` into the number of intervals
/// nearest to `target`.
pub(crate) fn nice_step(span: f64, target: usize) -> f64 {
    let rough = span / target.max(1) as f64;
    let power = 10f64.powf(rough.log10().floor());
    let miss = |step: f64| (span / step - target as f64).abs();
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|n| n * power).min_by(|a, b| miss(*a).total_cmp(&miss(*b))).unwrap_or(power)
}

/// Decimal places that show every multiple of `step` exactly.
pub(crate) fn step_decimals(step: f64) -> usize {
    (0..12).find(|&d| ((step * 10f64.powi(d as i32)).round() - step * 10f64.powi(d as i32)).abs() < 1e-6).unwrap_or(12)
}

pub(crate) fn format_fixed(value: f64, decimals: usize) -> String {
    let text = format!("{value:.decimals$}");
    // "-0" and "-0.00" read as a different number than the tick means.
    if text.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { text.trim_start_matches('-').to_string() } else { text }
}

/// `10ᵏ` with a superscript exponent, or a plain number between 0.01 and 10000.
fn power_of_ten_label(k: i32) -> String {
    if (-2..=4).contains(&k) {
        return format_fixed(10f64.powi(k), (-k).max(0) as usize);
    }
    let superscript: String = k
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            digit => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][digit.to_digit(10).unwrap_or(0) as usize],
        })
        .collect();
    format!("10{superscript}")
}

pub(crate) fn text_width(text: &str, font: f64) -> f64 {
    text.chars().count() as f64 * font * CHAR_WIDTH
}

/// The plot rectangle inside a chart and the header rows above it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub(crate) left: f64,
    pub(crate) top: f64,
    pub(crate) right: f64,
    pub(crate) bottom: f64,
}

/// Legend entries laid out after the title; returns the SVG and the number of header rows
/// used.
pub(crate) fn header(title: &str, legend: &[LegendEntry], width: f64) -> (String, usize) {
    let mut svg = format!(
        r#"<text class="title" x="10" y="{:.1}" font-size="{TITLE_FONT}" font-weight="600">{}</text>"#,
        HEADER_ROW - 4.0,
        escape(title)
    );
    let entry_width = |name: &str| 22.0 + text_width(name, LABEL_FONT) + 12.0;
    let legend_width: f64 = legend.iter().map(|e| entry_width(&e.name)).sum();
    let title_end = 10.0 + text_width(title, TITLE_FONT) + 16.0;
    let mut rows = 1;
    let (mut x, mut y) = if title_end + legend_width <= width - 8.0 {
        (width - 8.0 - legend_width, HEADER_ROW - 4.0)
    } else {
        rows += 1;
        (10.0, 2.0 * HEADER_ROW - 4.0)
    };
    for LegendEntry { name, color, stroke } in legend {
        if x + entry_width(name) > width - 4.0 && x > 10.0 {
            rows += 1;
            x = 10.0;
            y += HEADER_ROW;
        }
        let style = match stroke {
            Stroke::Solid => String::from(r#" stroke-width="2.5""#),
            Stroke::Dashed => String::from(r#" stroke-width="2.5" stroke-dasharray="4 3""#),
            Stroke::Limit => format!(r#" stroke-width="1.8" stroke-dasharray="{LIMIT_DASH}""#),
            Stroke::Band => String::from(r#" stroke-width="8" stroke-opacity="0.35""#),
        };
        let _ = write!(
            svg,
            r#"<g class="legend-entry"><line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}"{style}/><text x="{:.1}" y="{:.1}" font-size="{LABEL_FONT}">{}</text></g>"#,
            x,
            y - 4.0,
            x + 18.0,
            y - 4.0,
            escape(color),
            x + 22.0,
            y,
            escape(name)
        );
        x += entry_width(name);
    }
    (svg, rows)
}

/// Gridlines, ticks, labels and axis titles of a plot.
pub(crate) fn axes(svg: &mut String, frame: Frame, x: &Axis, y: &Axis, x_title: &str, y_title: &str, size: (f64, f64)) {
    svg.push_str(r#"<g class="axes">"#);
    for (value, label) in &y.ticks {
        let py = y.map(*value);
        if label.is_some() {
            let _ = write!(svg, r##"<line class="grid" x1="{:.1}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#e3e6ea"/>"##, frame.left, frame.right);
        }
        let tick = if label.is_some() { 5.0 } else { 3.0 };
        let _ = write!(svg, r##"<line x1="{:.1}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#555"/>"##, frame.left - tick, frame.left);
        if let Some(label) = label {
            let _ = write!(svg, r#"<text x="{:.1}" y="{:.1}" font-size="{LABEL_FONT}" text-anchor="end">{}</text>"#, frame.left - 8.0, py + 4.0, escape(label));
        }
    }
    for (value, label) in &x.ticks {
        let px = x.map(*value);
        if label.is_some() {
            let _ = write!(svg, r##"<line class="grid" x1="{px:.1}" y1="{:.1}" x2="{px:.1}" y2="{:.1}" stroke="#eef0f3"/>"##, frame.top, frame.bottom);
        }
        let tick = if label.is_some() { 5.0 } else { 3.0 };
        let _ = write!(svg, r##"<line x1="{px:.1}" y1="{:.1}" x2="{px:.1}" y2="{:.1}" stroke="#555"/>"##, frame.bottom, frame.bottom + tick);
        if let Some(label) = label {
            // A label at the plot's edge would stick out of the chart: align it inwards.
            let half = 0.5 * text_width(label, LABEL_FONT);
            let (x, anchor) = if px + half > size.0 - 2.0 {
                (size.0 - 2.0, "end")
            } else if px - half < 2.0 {
                (2.0, "start")
            } else {
                (px, "middle")
            };
            let _ = write!(svg, r#"<text x="{x:.1}" y="{:.1}" font-size="{LABEL_FONT}" text-anchor="{anchor}">{}</text>"#, frame.bottom + 17.0, escape(label));
        }
    }
    outline(svg, frame, "#888");
    let _ = write!(
        svg,
        r#"<text class="axis-title" x="{:.1}" y="{:.1}" font-size="{LABEL_FONT}" text-anchor="middle">{}</text>"#,
        (frame.left + frame.right) / 2.0,
        size.1 - 6.0,
        escape(&x.title(x_title))
    );
    let middle = (frame.top + frame.bottom) / 2.0;
    let _ = write!(
        svg,
        r#"<text class="axis-title" x="14" y="{middle:.1}" font-size="{LABEL_FONT}" text-anchor="middle" transform="rotate(-90 14 {middle:.1})">{}</text>"#,
        escape(&y.title(y_title))
    );
    svg.push_str("</g>");
}

/// The plot rectangle's outline in CSS colour `stroke`.
pub(crate) fn outline(svg: &mut String, frame: Frame, stroke: &str) {
    let _ = write!(
        svg,
        r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="{}"/>"#,
        frame.left,
        frame.top,
        frame.right - frame.left,
        frame.bottom - frame.top,
        escape(stroke)
    );
}

/// Room right of the plot when nothing is drawn there (viewBox px).
const RIGHT_MARGIN: f64 = 14.0;

/// The plot rectangle for a chart of `size` with `header_rows` header rows, a notes line of
/// `notes_height`, y labels of up to `label_chars` characters and `right_margin` px right of
/// the plot.
fn plot_frame(size: (f64, f64), header_rows: usize, notes_height: f64, label_chars: usize, right_margin: f64) -> Frame {
    Frame {
        left: 24.0 + 8.0 + label_chars as f64 * LABEL_FONT * CHAR_WIDTH + 4.0,
        top: header_rows as f64 * HEADER_ROW + 10.0 + notes_height,
        right: size.0 - right_margin,
        bottom: size.1 - 40.0,
    }
}

fn open_svg(svg: &mut String, id: &str, class: &str, size: (f64, f64), data: &str) {
    let _ = write!(
        svg,
        r#"<svg class="chart {class}" id="{}" viewBox="0 0 {} {}" role="img"{data}>"#,
        escape(id),
        size.0,
        size.1
    );
}

fn clip(svg: &mut String, id: &str, frame: Frame) -> String {
    let clip_id = format!("{}-clip", escape(id));
    let _ = write!(
        svg,
        r#"<defs><clipPath id="{clip_id}"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/></clipPath></defs>"#,
        frame.left,
        frame.top - 1.0,
        frame.right - frame.left,
        frame.bottom - frame.top + 2.0
    );
    clip_id
}

/// The `data-*` attributes that let the page's script map a time onto the plot.
fn time_axis_data(frame: Frame, x_axis: &Axis) -> String {
    format!(
        r#" data-plot-left="{:.1}" data-plot-right="{:.1}" data-x-min="{}" data-x-max="{}""#,
        frame.left, frame.right, x_axis.lo, x_axis.hi
    )
}

/// The hidden vertical line the page's script moves to the current time.
fn time_cursor(svg: &mut String, frame: Frame) {
    let _ = write!(
        svg,
        r##"<line class="cursor" x1="0" y1="{:.1}" x2="0" y2="{:.1}" stroke="#222" stroke-width="1" stroke-opacity="0.55" visibility="hidden"/>"##,
        frame.top,
        frame.bottom
    );
}

fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |range, v| match range {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// The points of a polyline (in pixels) that matter at one-pixel resolution: of each run of
/// consecutive points in the same pixel column, the first, the lowest, the highest and the
/// last, in their order. The drawn line covers the same pixels; a series of many more samples
/// than the chart has columns (a smoothed trajectory) then costs a few points per column.
fn thinned(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let mut kept: Vec<(f64, f64)> = Vec::new();
    let mut column: Vec<(f64, f64)> = Vec::new();
    let flush = |column: &mut Vec<(f64, f64)>, kept: &mut Vec<(f64, f64)>| {
        if column.len() <= 4 {
            kept.append(column);
            return;
        }
        let lowest = (0..column.len()).max_by(|&a, &b| column[a].1.total_cmp(&column[b].1)).unwrap_or(0);
        let highest = (0..column.len()).min_by(|&a, &b| column[a].1.total_cmp(&column[b].1)).unwrap_or(0);
        let mut picks = [0, lowest, highest, column.len() - 1];
        picks.sort_unstable();
        let mut previous = None;
        for i in picks {
            if previous != Some(i) {
                kept.push(column[i]);
            }
            previous = Some(i);
        }
        column.clear();
    };
    for point in points {
        if column.last().is_some_and(|last: &(f64, f64)| last.0.floor() != point.0.floor()) {
            flush(&mut column, &mut kept);
        }
        column.push(point);
    }
    flush(&mut column, &mut kept);
    kept
}

impl LineChart<'_> {
    /// The chart as one `<svg>` element.
    pub fn render(&self) -> String {
        let mut legend: Vec<LegendEntry> = Vec::new();
        for series in self.series.iter().filter(|s| !s.dashed) {
            if !legend.iter().any(|e| e.name == series.name) {
                legend.push(LegendEntry { name: series.name.to_string(), color: series.color.to_string(), stroke: Stroke::Solid });
            }
        }
        if self.series.iter().any(|s| s.dashed) {
            legend.push(LegendEntry { name: "smoothed".to_string(), color: "#777".to_string(), stroke: Stroke::Dashed });
        }
        if !self.limits.is_empty() {
            legend.push(LegendEntry { name: "limit".to_string(), color: LIMIT_COLOR.to_string(), stroke: Stroke::Limit });
        }
        for band in &self.bands {
            if !legend.iter().any(|e| e.name == band.name) {
                legend.push(LegendEntry { name: band.name.clone(), color: BAND_COLOR.to_string(), stroke: Stroke::Band });
            }
        }
        let (header_svg, rows) = header(&self.title, &legend, self.size.0);

        let x_range = min_max(self.series.iter().flat_map(|s| s.x.iter().copied())).unwrap_or((0.0, 1.0));
        let y_values = self.series.iter().flat_map(|s| s.y.iter().copied());
        let y_values: Vec<f64> = match self.y_scale {
            ScaleKind::Linear => y_values
                .chain(self.limits.iter().map(|l| l.value))
                .chain(self.bands.iter().flat_map(|b| [b.lo, b.hi]))
                .collect(),
            ScaleKind::Log => y_values.filter(|&v| v > 0.0).collect(),
        };
        let (mut y_lo, mut y_hi) = min_max(y_values.into_iter()).unwrap_or((0.0, 1.0));

        if self.y_scale == ScaleKind::Linear {
            if y_hi - y_lo < self.y_min_span {
                let middle = 0.5 * (y_lo + y_hi);
                (y_lo, y_hi) = (middle - 0.5 * self.y_min_span, middle + 0.5 * self.y_min_span);
            }
            if self.y_from_zero {
                (y_lo, y_hi) = (y_lo.min(0.0), y_hi.max(0.0));
            }
            // A chart that starts at zero starts exactly there.
            let pad = Y_PADDING * (y_hi - y_lo);
            let at_zero = |v: f64| self.y_from_zero && v == 0.0;
            (y_lo, y_hi) = (if at_zero(y_lo) { y_lo } else { y_lo - pad }, if at_zero(y_hi) { y_hi } else { y_hi + pad });
        }
        let notes_height = if self.notes.is_empty() { 0.0 } else { NOTE_ROW };
        // The limit and band labels' column right of the plot.
        let margin_texts = self.limits.iter().flat_map(|l| [&l.name, &l.value_label]).chain(self.bands.iter().map(|b| &b.label));
        let label_width = margin_texts.map(|t| text_width(t, LIMIT_FONT)).fold(0.0, f64::max);
        let right_margin = if label_width == 0.0 { RIGHT_MARGIN } else { RIGHT_MARGIN.max(label_width + 10.0) };
        let frame0 = plot_frame(self.size, rows, notes_height, 1, right_margin);
        let y_target = ((frame0.bottom - frame0.top) / Y_TICK_SPACING).round() as usize;
        let y_axis = Axis::new(self.y_scale, y_lo, y_hi, y_target, self.y_scale == ScaleKind::Linear);
        let frame = plot_frame(self.size, rows, notes_height, y_axis.widest_label(), right_margin);
        let y_axis = y_axis.placed(frame.bottom, frame.top);
        let x_target = ((frame.right - frame.left) / X_TICK_SPACING).round() as usize;
        let x_axis = Axis::new(ScaleKind::Linear, x_range.0, x_range.1, x_target, true).placed(frame.left, frame.right);

        let data = time_axis_data(frame, &x_axis);
        let mut svg = String::new();
        open_svg(&mut svg, &self.id, "line-chart", self.size, &data);
        let clip_id = clip(&mut svg, &self.id, frame);
        svg.push_str(&header_svg);
        if !self.limits.is_empty() {
            let _ = write!(
                svg,
                r#"<defs><pattern id="{}-hatch" width="6" height="6" patternUnits="userSpaceOnUse" patternTransform="rotate(45)"><line x1="0" y1="0" x2="0" y2="6" stroke="{LIMIT_COLOR}" stroke-opacity="0.16" stroke-width="2"/></pattern></defs>"#,
                escape(&self.id)
            );
        }
        for limit in &self.limits {
            let py = y_axis.map(limit.value);
            let edge = match limit.forbidden {
                Forbidden::Above => frame.top,
                Forbidden::Below => frame.bottom,
            };
            let _ = write!(
                svg,
                r#"<rect class="forbidden" x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="url(#{}-hatch)"/>"#,
                frame.left,
                py.min(edge),
                frame.right - frame.left,
                (py - edge).abs(),
                escape(&self.id)
            );
        }
        // Band labels from the top down, each at least a line below the one above it.
        let mut bands: Vec<&Band> = self.bands.iter().collect();
        bands.sort_by(|a, b| b.hi.total_cmp(&a.hi));
        let mut label_floor = f64::NEG_INFINITY;
        for band in bands {
            let (top, bottom) = (y_axis.map(band.hi), y_axis.map(band.lo));
            let label_y = (0.5 * (top + bottom) + 0.35 * LIMIT_FONT).max(label_floor + LIMIT_FONT + 2.0);
            label_floor = label_y;
            let _ = write!(
                svg,
                r#"<text class="band-label" x="{:.1}" y="{label_y:.1}" font-size="{LIMIT_FONT}" fill="{LIMIT_COLOR}">{}</text>"#,
                frame.right + 5.0,
                escape(&band.label)
            );
            let _ = write!(
                svg,
                r#"<g class="band"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{BAND_COLOR}" fill-opacity="0.35"/><line x1="{:.1}" y1="{top:.1}" x2="{:.1}" y2="{top:.1}" stroke="{BAND_COLOR}"/><line x1="{:.1}" y1="{bottom:.1}" x2="{:.1}" y2="{bottom:.1}" stroke="{BAND_COLOR}"/></g>"#,
                frame.left,
                // At least a pixel high, so that a closed bracket stays visible.
                top.min(bottom - 1.0),
                frame.right - frame.left,
                (bottom - top).max(1.0),
                frame.left,
                frame.right,
                frame.left,
                frame.right
            );
        }
        axes(&mut svg, frame, &x_axis, &y_axis, &self.x_title, &self.y_title, self.size);
        let _ = write!(svg, r#"<g clip-path="url(#{clip_id})">"#);
        for series in &self.series {
            let points = series.x.iter().zip(&series.y).map(|(&x, &y)| (x_axis.map(x), y_axis.map(y)));
            let points = thinned(points);
            let mut d = String::with_capacity(points.len() * 14);
            for (i, (x, y)) in points.into_iter().enumerate() {
                let _ = write!(d, "{}{x:.1},{y:.1}", if i == 0 { 'M' } else { 'L' });
            }
            let dash = if series.dashed { r#" stroke-dasharray="5 3""# } else { "" };
            let _ = write!(
                svg,
                r#"<path class="series" data-series="{}" data-kind="{}" d="{d}" fill="none" stroke="{}" stroke-width="1.6" stroke-linejoin="round"{dash}/>"#,
                escape(series.name),
                if series.dashed { "smoothed" } else { "raw" },
                escape(series.color)
            );
        }
        svg.push_str("</g>");
        // Above the series, in a style of their own, labelled in the right margin.
        for limit in &self.limits {
            let py = y_axis.map(limit.value);
            let _ = write!(
                svg,
                r#"<g class="limit"><line x1="{:.1}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="{LIMIT_COLOR}" stroke-width="1.6" stroke-dasharray="{LIMIT_DASH}"/><text class="limit-label" x="{:.1}" y="{:.1}" font-size="{LIMIT_FONT}" fill="{LIMIT_COLOR}">{}</text><text class="limit-label" x="{:.1}" y="{:.1}" font-size="{LIMIT_FONT}" fill="{LIMIT_COLOR}">{}</text></g>"#,
                frame.left,
                frame.right + 4.0,
                frame.right + 5.0,
                py - 3.0,
                escape(&limit.name),
                frame.right + 5.0,
                py + LIMIT_FONT,
                escape(&limit.value_label)
            );
        }
        if !self.notes.is_empty() {
            let _ = write!(
                svg,
                r##"<text class="note" x="{:.1}" y="{:.1}" font-size="10" fill="#666" text-anchor="end">{}</text>"##,
                frame.right,
                frame.top - 4.0,
                escape(&self.notes.join("; "))
            );
        }
        time_cursor(&mut svg, frame);
        svg.push_str("</svg>");
        svg
    }
}

impl Histogram<'_> {
    /// The chart as one `<svg>` element.
    pub fn render(&self) -> String {
        let legend: Vec<LegendEntry> = self
            .series
            .iter()
            .map(|s| LegendEntry { name: s.name.to_string(), color: s.color.to_string(), stroke: Stroke::Solid })
            .collect();
        let (header_svg, rows) = header(&self.title, &legend, self.size.0);
        let all = self.series.iter().flat_map(|s| s.values.iter().copied());
        let positive = |v: &f64| !self.log_x || *v > 0.0;
        let (lo, hi) = min_max(all.filter(positive)).unwrap_or((1.0, 10.0));
        let (lo, hi) = if self.log_x { (lo, hi.max(lo * 1.5)) } else { widen_if_flat(lo, hi) };
        let bins = self.bins.max(1);
        let edges: Vec<f64> = (0..=bins)
            .map(|i| {
                let f = i as f64 / bins as f64;
                if self.log_x { lo * (hi / lo).powf(f) } else { lo + f * (hi - lo) }
            })
            .collect();
        let bin_of = |v: f64| -> usize {
            let f = if self.log_x { (v.max(lo) / lo).ln() / (hi / lo).ln() } else { (v - lo) / (hi - lo) };
            ((f * bins as f64).floor().max(0.0) as usize).min(bins - 1)
        };
        let counts: Vec<Vec<usize>> = self
            .series
            .iter()
            .map(|s| {
                let mut c = vec![0; bins];
                s.values.iter().for_each(|&v| c[bin_of(v)] += 1);
                c
            })
            .collect();
        let peak = counts.iter().flatten().copied().max().unwrap_or(1).max(1);

        let frame0 = plot_frame(self.size, rows, 0.0, 1, RIGHT_MARGIN);
        let y_target = ((frame0.bottom - frame0.top) / Y_TICK_SPACING).round() as usize;
        let y_axis = Axis::new(ScaleKind::Linear, 0.0, peak as f64, y_target, false);
        let frame = plot_frame(self.size, rows, 0.0, y_axis.widest_label(), RIGHT_MARGIN);
        let y_axis = y_axis.placed(frame.bottom, frame.top);
        let x_kind = if self.log_x { ScaleKind::Log } else { ScaleKind::Linear };
        let x_target = ((frame.right - frame.left) / X_TICK_SPACING).round() as usize;
        let x_axis = Axis::new(x_kind, lo, hi, x_target, true).placed(frame.left, frame.right);

        let mut svg = String::new();
        open_svg(&mut svg, &self.id, "histogram", self.size, "");
        svg.push_str(&header_svg);
        axes(&mut svg, frame, &x_axis, &y_axis, &self.x_title, &self.y_title, self.size);
        for (series, counts) in self.series.iter().zip(&counts) {
            let mut d = format!("M{:.1},{:.1}", x_axis.map(edges[0]), y_axis.map(0.0));
            for (i, &count) in counts.iter().enumerate() {
                let py = y_axis.map(count as f64);
                let _ = write!(d, "L{:.1},{py:.1}L{:.1},{py:.1}", x_axis.map(edges[i]), x_axis.map(edges[i + 1]));
            }
            let _ = write!(d, "L{:.1},{:.1}Z", x_axis.map(edges[bins]), y_axis.map(0.0));
            let _ = write!(
                svg,
                r#"<path class="series" data-series="{}" d="{d}" fill="{color}" fill-opacity="0.18" stroke="{color}" stroke-width="1.5" stroke-linejoin="round"/>"#,
                escape(series.name),
                color = escape(series.color)
            );
        }
        for series in &self.series {
            let px = x_axis.map(series.median);
            let _ = write!(
                svg,
                r#"<line class="median" data-series="{}" x1="{px:.1}" y1="{:.1}" x2="{px:.1}" y2="{:.1}" stroke="{}" stroke-width="1.3" stroke-dasharray="4 3"/>"#,
                escape(series.name),
                frame.top,
                frame.bottom,
                escape(series.color)
            );
        }
        let _ = write!(
            svg,
            r##"<text class="note" x="{:.1}" y="{:.1}" font-size="10" fill="#666">dashed: median</text>"##,
            frame.right - 6.0 - text_width("dashed: median", 10.0),
            frame.top + 13.0
        );
        svg.push_str("</svg>");
        svg
    }
}

/// Height of one row of an [`EventStrip`] (viewBox px).
const EVENT_ROW: f64 = 24.0;

impl EventStrip<'_> {
    /// The chart as one `<svg>` element.
    pub fn render(&self) -> String {
        let (header_svg, header_rows) = header(&self.title, &[], self.width);
        let top = header_rows as f64 * HEADER_ROW + 10.0;
        let height = top + self.rows.len().max(1) as f64 * EVENT_ROW + 40.0;
        let label_chars = self.rows.iter().map(|r| r.label.chars().count()).max().unwrap_or(1);
        let frame = Frame {
            left: 14.0 + label_chars as f64 * LABEL_FONT * CHAR_WIDTH,
            top,
            right: self.width - 14.0,
            bottom: height - 40.0,
        };
        let x_target = ((frame.right - frame.left) / X_TICK_SPACING).round() as usize;
        let x_axis =
            Axis::new(ScaleKind::Linear, self.x_range.0, self.x_range.1, x_target, true).placed(frame.left, frame.right);
        let data = time_axis_data(frame, &x_axis);
        let mut svg = String::new();
        open_svg(&mut svg, &self.id, "line-chart event-strip", (self.width, height), &data);
        svg.push_str(&header_svg);
        for (i, row) in self.rows.iter().enumerate() {
            let (y0, y1) = (frame.top + i as f64 * EVENT_ROW, frame.top + (i + 1) as f64 * EVENT_ROW);
            if i % 2 == 0 {
                let _ = write!(
                    svg,
                    r##"<rect x="{:.1}" y="{y0:.1}" width="{:.1}" height="{EVENT_ROW}" fill="#f3f5f7"/>"##,
                    frame.left,
                    frame.right - frame.left
                );
            }
            let _ = write!(
                svg,
                r#"<text x="{:.1}" y="{:.1}" font-size="{LABEL_FONT}" text-anchor="end">{}</text>"#,
                frame.left - 6.0,
                0.5 * (y0 + y1) + 4.0,
                escape(&row.label)
            );
            let mut d = String::new();
            for &x in &row.x {
                let _ = write!(d, "M{:.1},{:.1}V{:.1}", x_axis.map(x), y0 + 4.0, y1 - 4.0);
            }
            let _ = write!(
                svg,
                r#"<path class="series" data-series="{}" d="{d}" fill="none" stroke="{}" stroke-width="2.5"/>"#,
                escape(row.series),
                escape(row.color)
            );
        }
        // Rows have no y axis: an axis without ticks draws only the frame and the x axis.
        let rows_axis = Axis { kind: ScaleKind::Linear, lo: 0.0, hi: 1.0, ticks: Vec::new(), exponent: 0, pixel_lo: 0.0, pixel_hi: 1.0 };
        axes(&mut svg, frame, &x_axis, &rows_axis, &self.x_title, "", (self.width, height));
        time_cursor(&mut svg, frame);
        svg.push_str("</svg>");
        svg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_one_two_or_five_times_a_power_of_ten_giving_about_the_target_count() {
        // 2.2 in 7: 0.5 gives 4.4 intervals, 0.2 gives 11.
        assert_eq!(nice_step(2.2, 7), 0.5);
        assert_eq!(nice_step(22.0, 4), 5.0);
        assert_eq!(nice_step(800.0, 7), 100.0);
        assert_eq!(nice_step(80.0, 1), 100.0);
        assert!((nice_step(0.13, 10) - 0.01).abs() < 1e-15);
    }

    #[test]
    fn linear_ticks_cover_the_data_at_round_values() {
        let axis = Axis::linear(-0.3, 16.7, 5, false);
        assert!(axis.lo <= -0.3 && axis.hi >= 16.7);
        let labels: Vec<&str> = axis.ticks.iter().filter_map(|(_, l)| l.as_deref()).collect();
        assert_eq!(labels, ["-5", "0", "5", "10", "15", "20"]);
    }

    #[test]
    fn large_values_move_their_power_of_ten_into_the_title() {
        let axis = Axis::linear(0.0, 3.2e9, 4, false);
        assert_eq!(axis.exponent, 9);
        assert_eq!(axis.title("w (mm³)"), "w (mm³) ×10⁹");
        assert!(axis.ticks.iter().all(|(_, l)| l.as_ref().is_some_and(|l| l.len() <= 3)));
    }

    #[test]
    fn a_tight_axis_ends_at_the_data_with_ticks_inside() {
        let axis = Axis::linear(0.0, 15.96, 5, true);
        assert_eq!((axis.lo, axis.hi), (0.0, 15.96));
        let labels: Vec<&str> = axis.ticks.iter().filter_map(|(_, l)| l.as_deref()).collect();
        assert_eq!(labels, ["0", "5", "10", "15"]);
        let log = Axis::log(3.2, 1300.0, true);
        assert!(log.lo < 3.2 && log.lo > 2.7 && log.hi > 1300.0 && log.hi < 1500.0);
        let labels: Vec<&str> = log.ticks.iter().filter_map(|(_, l)| l.as_deref()).collect();
        assert_eq!(labels, ["10", "100", "1000"]);
        let narrow = Axis::log(3.6, 127.0, true);
        let labels: Vec<&str> = narrow.ticks.iter().filter_map(|(_, l)| l.as_deref()).collect();
        assert_eq!(labels, ["5", "10", "20", "50", "100"]);
        assert!(log.ticks.iter().all(|(v, _)| *v >= log.lo && *v <= log.hi));
    }

    #[test]
    fn log_ticks_are_decades() {
        let axis = Axis::log(3e-6, 4e-3, false);
        let labels: Vec<&str> = axis.ticks.iter().filter_map(|(_, l)| l.as_deref()).collect();
        assert_eq!(labels, ["10⁻⁶", "10⁻⁵", "10⁻⁴", "10⁻³", "0.01"]);
    }

    #[test]
    fn thinning_keeps_each_columns_extremes_in_order() {
        // Ten points in column 3, rising then falling; then two points in column 4.
        let mut points: Vec<(f64, f64)> = (0..10).map(|i| (3.0 + 0.05 * i as f64, [5, 4, 2, 1, 3, 6, 9, 8, 7, 7][i] as f64)).collect();
        points.extend([(4.2, 1.0), (4.5, 2.0)]);
        let kept = thinned(points.iter().copied());
        assert_eq!(kept, [points[0], points[3], points[6], points[9], points[10], points[11]]);
        // Sparse points are all kept.
        let sparse: Vec<(f64, f64)> = (0..20).map(|i| (2.0 * i as f64, i as f64)).collect();
        assert_eq!(thinned(sparse.iter().copied()), sparse);
    }

    #[test]
    fn negative_zero_is_printed_as_zero() {
        assert_eq!(format_fixed(-0.0001, 2), "0.00");
        assert_eq!(format_fixed(-1.5, 1), "-1.5");
    }
}
