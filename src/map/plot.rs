//! `map.svg`: the contour plot of a manipulability map.
//!
//! Filled bands between the iso-levels on a colour scale (with its legend), labelled iso-lines,
//! the unreachable cells hatched grey, the singular region (`w` below the threshold) filled
//! red with its boundary drawn bold, axes with units and a title naming the case. A section
//! in lengths is drawn to scale (one length unit is as long across as up). The axes, ticks and
//! title come from the crate's SVG primitives (`crate::svg`), shared with the report.

use std::fmt::Write as _;

use super::compute::ManipulabilityMap;
use super::contour::{Field, GridPoint, IsoLine};
use super::definition::{BranchRule, GridAxis, MapKind, Quantity};
use crate::svg::{
    Axis, Frame, HEADER_ROW, LABEL_FONT, ScaleKind, axes, escape, format_fixed, header, nice_step,
    outline, step_decimals, text_width,
};
use crate::units::LengthUnit;

/// Width of the whole picture (px).
const WIDTH: f64 = 760.0;
/// Room left of the plot for the y tick labels and title, right of it for the colour scale.
const LEFT: f64 = 64.0;
const RIGHT: f64 = 120.0;
/// Below the plot: x tick labels and title.
const BOTTOM: f64 = 44.0;
/// The plot's height stays within these (px).
const MIN_PLOT_HEIGHT: f64 = 260.0;
const MAX_PLOT_HEIGHT: f64 = 560.0;
/// About this many iso-levels when the map file names none.
const AUTOMATIC_LEVELS: usize = 9;
/// Iso-line label font size (px) and the clear margin kept around each label.
const ISO_LABEL_FONT: f64 = 10.0;
const LABEL_CLEARANCE: f64 = 4.0;
/// The colour scale's anchors, low to high manipulability: dark blue through teal and green to
/// pale yellow, brightness rising with `w` so that the scale also reads in grey.
const RAMP: [[f64; 3]; 5] = [
    [38.0, 52.0, 120.0],
    [42.0, 112.0, 170.0],
    [52.0, 168.0, 152.0],
    [150.0, 206.0, 100.0],
    [246.0, 232.0, 120.0],
];
const SINGULAR_FILL: &str = "#d62728";
const SINGULAR_OPACITY: f64 = 0.8;
const SINGULAR_LINE: &str = "#a50f15";

/// The colour of fraction `t ∈ [0, 1]` of the scale, as `#rrggbb`.
fn ramp_colour(t: f64) -> String {
    let t = t.clamp(0.0, 1.0) * (RAMP.len() - 1) as f64;
    let k = (t.floor() as usize).min(RAMP.len() - 2);
    let f = t - k as f64;
    let channel = |c: usize| (RAMP[k][c] + f * (RAMP[k + 1][c] - RAMP[k][c])).round() as u8;
    format!("#{:02x}{:02x}{:02x}", channel(0), channel(1), channel(2))
}

/// The iso-levels of a map (length³, increasing, all above 0) and the top of the colour scale.
fn levels(map: &ManipulabilityMap) -> (Vec<f64>, f64) {
    let max = map.max_manipulability();
    if let Some(levels) = &map.definition.levels {
        let top = levels.last().copied().unwrap_or(1.0).max(max);
        return (levels.clone(), top);
    }
    // A map singular everywhere has no levels to draw; rounding noise would make some.
    if max <= map.singular_threshold {
        let step = nice_step(2.0 * map.singular_threshold, 2);
        return (Vec::new(), (2.0 * map.singular_threshold / step).ceil() * step);
    }
    let step = nice_step(max, AUTOMATIC_LEVELS);
    let count = (max / step).ceil() as usize;
    let levels = (1..count).map(|k| k as f64 * step).collect();
    (levels, count as f64 * step)
}

/// Formats a level with as many decimals as its levels need.
fn level_label(value: f64, levels: &[f64]) -> String {
    let step = levels.windows(2).map(|w| w[1] - w[0]).fold(value.abs(), f64::min);
    format_fixed(value, step_decimals(if step > 0.0 { step } else { 1.0 }).min(4))
}

/// The axis title: quantity and unit.
fn axis_title(axis: &GridAxis, unit: LengthUnit) -> String {
    match axis.quantity {
        Quantity::Position(c) => format!("{} ({unit})", c.to_string().to_uppercase()),
        Quantity::Beta => String::from("tool angle β (deg)"),
        Quantity::Tilt => String::from("tilt q2 (deg)"),
    }
}

/// One line naming what the map holds fixed and its branch rule.
fn fixed_description(map: &ManipulabilityMap, unit: LengthUnit) -> String {
    let degrees = |v: f64| format_fixed(v.to_degrees(), 1).trim_end_matches(".0").to_string();
    let length = |v: f64| format_fixed(v, 3).trim_end_matches('0').trim_end_matches('.').to_string();
    let fixed = match map.definition.kind {
        MapKind::Section { fixed, at, orientation: [a, b, g], tilt } => format!(
            "{} = {} {unit}, (α, β, γ) = ({}°, {}°, {}°), tilt {}°",
            fixed.to_string().to_uppercase(),
            length(at),
            degrees(a),
            degrees(b),
            degrees(g),
            degrees(tilt)
        ),
        MapKind::JointOrientation { position, alpha, gamma } => format!(
            "tool point ({}, {}, {}) {unit}, α = {}°, γ = {}°",
            length(position.x),
            length(position.y),
            length(position.z),
            degrees(alpha),
            degrees(gamma)
        ),
    };
    let branch = match map.definition.branch {
        BranchRule::MaxManipulability => "largest w over all branches",
        BranchRule::Continuous { .. } => "branch continuous with the reference configuration",
    };
    match map.definition.family_table_angle {
        Some(q1) => format!("{fixed}; {branch}; a degenerate pose's family taken at q1 = {}°", degrees(q1)),
        None => format!("{fixed}; {branch}"),
    }
}

/// The plot rectangle: a section is drawn to scale, an angle map 4:3.
fn plot_frame(map: &ManipulabilityMap, top: f64) -> Frame {
    let (h, v) = (&map.definition.horizontal, &map.definition.vertical);
    let width = WIDTH - LEFT - RIGHT;
    let aspect = if h.quantity.is_angle() || v.quantity.is_angle() { 0.75 } else { (v.max - v.min) / (h.max - h.min) };
    let height = (width * aspect).clamp(MIN_PLOT_HEIGHT, MAX_PLOT_HEIGHT);
    let width = if h.quantity.is_angle() || v.quantity.is_angle() { width } else { (height / aspect).min(width) };
    let left = LEFT + 0.5 * (WIDTH - LEFT - RIGHT - width);
    Frame { left, top, right: left + width, bottom: top + height }
}

/// Maps grid coordinates to picture pixels.
struct Placement {
    x: Axis,
    y: Axis,
    horizontal: GridAxis,
    vertical: GridAxis,
}

impl Placement {
    fn pixel(&self, [i, j]: GridPoint) -> [f64; 2] {
        let (h, v) = (&self.horizontal, &self.vertical);
        [self.x.map(h.min + i * h.step()), self.y.map(v.min + j * v.step())]
    }

    fn path(&self, polygons: &[Vec<GridPoint>]) -> String {
        let mut d = String::new();
        for polygon in polygons {
            for (k, point) in polygon.iter().enumerate() {
                let [x, y] = self.pixel(*point);
                let _ = write!(d, "{}{x:.1},{y:.1}", if k == 0 { 'M' } else { 'L' });
            }
            d.push('Z');
        }
        d
    }

    fn line_pixels(&self, line: &IsoLine) -> Vec<[f64; 2]> {
        let mut points: Vec<[f64; 2]> = line.points.iter().map(|p| self.pixel(*p)).collect();
        if line.closed {
            points.extend(points.first().copied());
        }
        points
    }
}

fn polyline_path(points: &[[f64; 2]]) -> String {
    let mut d = String::with_capacity(points.len() * 12);
    for (k, [x, y]) in points.iter().enumerate() {
        let _ = write!(d, "{}{x:.1},{y:.1}", if k == 0 { 'M' } else { 'L' });
    }
    d
}

/// A placed iso-line label: centre and the radius kept clear around it.
struct PlacedLabel {
    centre: [f64; 2],
    radius: f64,
}

/// Chooses label positions along the lines of one level so that no two labels overlap and
/// none leaves the plot: the middle of each long enough line first, then points toward its
/// ends; a long line may carry one label per 320 px.
fn place_labels(lines: &[Vec<[f64; 2]>], text: &str, frame: Frame, placed: &mut Vec<PlacedLabel>) -> Vec<([f64; 2], f64)> {
    let width = text_width(text, ISO_LABEL_FONT);
    let radius = 0.5 * width + LABEL_CLEARANCE;
    let mut chosen = Vec::new();
    for points in lines {
        let lengths: Vec<f64> = std::iter::once(0.0)
            .chain(points.windows(2).scan(0.0, |s, w| {
                *s += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                Some(*s)
            }))
            .collect();
        let total = lengths.last().copied().unwrap_or(0.0);
        if total < 2.5 * width {
            continue;
        }
        let at = |s: f64| -> [f64; 2] {
            let k = lengths.partition_point(|&l| l < s).clamp(1, points.len() - 1);
            let span = lengths[k] - lengths[k - 1];
            let t = if span > 0.0 { (s - lengths[k - 1]) / span } else { 0.0 };
            [points[k - 1][0] + t * (points[k][0] - points[k - 1][0]), points[k - 1][1] + t * (points[k][1] - points[k - 1][1])]
        };
        let allowed = 1 + (total / 320.0) as usize;
        let mut on_this_line = 0;
        for fraction in [0.5, 0.3, 0.7, 0.15, 0.85, 0.05, 0.95] {
            if on_this_line == allowed {
                break;
            }
            let s = fraction * total;
            if s < 0.5 * width || s > total - 0.5 * width {
                continue;
            }
            let (a, b, centre) = (at(s - 0.5 * width), at(s + 0.5 * width), at(s));
            let chord = (b[0] - a[0]).hypot(b[1] - a[1]);
            // A tight bend under the text would hide the line's shape.
            if chord < 0.85 * width {
                continue;
            }
            let inside = centre[0] - radius >= frame.left
                && centre[0] + radius <= frame.right
                && centre[1] - radius >= frame.top
                && centre[1] + radius <= frame.bottom;
            let clear = placed.iter().all(|p| (p.centre[0] - centre[0]).hypot(p.centre[1] - centre[1]) >= p.radius + radius);
            if !inside || !clear {
                continue;
            }
            let mut angle = (b[1] - a[1]).atan2(b[0] - a[0]).to_degrees();
            if angle > 90.0 {
                angle -= 180.0;
            } else if angle < -90.0 {
                angle += 180.0;
            }
            placed.push(PlacedLabel { centre, radius });
            chosen.push((centre, angle));
            on_this_line += 1;
        }
    }
    chosen
}

/// The contour plot of `map` as a standalone SVG document.
pub fn render_map_svg(map: &ManipulabilityMap, unit: LengthUnit) -> String {
    let definition = &map.definition;
    let (h, v) = (definition.horizontal, definition.vertical);
    let values: Vec<Option<f64>> = map.points.iter().map(|p| p.manipulability()).collect();
    let field = Field { columns: h.points, rows: v.points, values: &values };
    let (levels, top) = levels(map);
    let threshold = map.singular_threshold;
    let volume = format!("{unit}³");

    let (title_svg, title_rows) = header(&definition.title, &[], WIDTH);
    let subtitle_y = title_rows as f64 * HEADER_ROW + 10.0;
    let legend_y = subtitle_y + 18.0;
    let frame = plot_frame(map, legend_y + 16.0);
    let height = frame.bottom + BOTTOM;
    let size = (WIDTH, height);
    let x_target = ((frame.right - frame.left) / 80.0).round().max(2.0) as usize;
    let y_target = ((frame.bottom - frame.top) / 50.0).round().max(2.0) as usize;
    let placement = Placement {
        x: Axis::new(ScaleKind::Linear, h.min, h.max, x_target, true).placed(frame.left, frame.right),
        y: Axis::new(ScaleKind::Linear, v.min, v.max, y_target, true).placed(frame.bottom, frame.top),
        horizontal: h,
        vertical: v,
    };

    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" class="chart manipulability-map" width="{WIDTH}" height="{height:.0}" viewBox="0 0 {WIDTH} {height:.1}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif" data-singular-threshold="{threshold}" data-reachable="{}" data-points="{}">"#,
        map.reachable_count(),
        map.points.len()
    );
    let _ = write!(
        svg,
        r##"<defs><pattern id="unreachable-hatch" patternUnits="userSpaceOnUse" width="7" height="7" patternTransform="rotate(45)"><rect width="7" height="7" fill="#e4e4e4"/><line x1="0" y1="0" x2="0" y2="7" stroke="#a8a8a8" stroke-width="2"/></pattern><clipPath id="plot-area"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/></clipPath></defs>"##,
        frame.left,
        frame.top,
        frame.right - frame.left,
        frame.bottom - frame.top
    );
    let _ = write!(svg, r##"<rect width="{WIDTH}" height="{height:.1}" fill="#ffffff"/>"##);
    svg.push_str(&title_svg);
    let _ = write!(
        svg,
        r##"<text class="subtitle" x="10" y="{subtitle_y:.1}" font-size="{LABEL_FONT}" fill="#444">{}</text>"##,
        escape(&fixed_description(map, unit))
    );
    axes(&mut svg, frame, &placement.x, &placement.y, &axis_title(&h, unit), &axis_title(&v, unit), size);

    let mut edges = vec![0.0];
    edges.extend(levels.iter().copied());
    edges.push(f64::INFINITY);
    svg.push_str(r#"<g clip-path="url(#plot-area)">"#);
    draw_bands(&mut svg, &field, &placement, &edges);
    draw_unreachable_and_singular(&mut svg, &field, &placement, threshold);
    draw_iso_lines(&mut svg, &field, &placement, &levels, frame);
    svg.push_str("</g>");
    // Drawn again over the bands, which cover the inner half of the axes' outline.
    outline(&mut svg, frame, "#666");

    colour_scale(&mut svg, frame, &edges, top, &levels, &volume);
    let unreachable_text = match definition.family_table_angle {
        Some(q1) => format!(
            "unreachable at q1 = {}° ({} points)",
            format_fixed(q1.to_degrees(), 1).trim_end_matches(".0"),
            map.points.len() - map.reachable_count()
        ),
        None => format!("unreachable ({} points)", map.points.len() - map.reachable_count()),
    };
    legend(&mut svg, legend_y, threshold, &volume, unreachable_text);
    svg.push_str("</svg>\n");
    svg
}

/// The filled bands between consecutive `edges` (length³, increasing, the last infinite).
fn draw_bands(svg: &mut String, field: &Field<'_>, placement: &Placement, edges: &[f64]) {
    svg.push_str(r#"<g id="bands">"#);
    let band_count = edges.len() - 1;
    for (k, band) in edges.windows(2).enumerate() {
        let polygons = field.band(band[0], band[1]);
        if polygons.is_empty() {
            continue;
        }
        let colour = ramp_colour((k as f64 + 0.5) / band_count as f64);
        // The band's own colour as its outline closes the hairline seams between polygons.
        let _ = write!(
            svg,
            r#"<path class="band" data-from="{}" data-to="{}" d="{}" fill="{colour}" stroke="{colour}" stroke-width="0.6" stroke-linejoin="round"/>"#,
            band[0],
            if band[1].is_finite() { band[1].to_string() } else { String::from("inf") },
            placement.path(&polygons)
        );
    }
    svg.push_str("</g>");
}

/// The hatched unreachable cells, and the singular region (`w` below `threshold`, length³)
/// with its boundary.
fn draw_unreachable_and_singular(svg: &mut String, field: &Field<'_>, placement: &Placement, threshold: f64) {
    let _ = write!(
        svg,
        r##"<g id="unreachable"><path class="unreachable" d="{}" fill="url(#unreachable-hatch)" stroke="#c8c8c8" stroke-width="0.4"/></g>"##,
        placement.path(&field.incomplete_cells())
    );
    let _ = write!(
        svg,
        r#"<g id="singular" data-threshold="{threshold}"><path class="singular-region" d="{}" fill="{SINGULAR_FILL}" fill-opacity="{SINGULAR_OPACITY}" stroke="none"/>"#,
        placement.path(&field.band(f64::NEG_INFINITY, threshold))
    );
    for line in field.iso_lines(threshold) {
        let _ = write!(
            svg,
            r#"<path class="singular-curve" d="{}" fill="none" stroke="{SINGULAR_LINE}" stroke-width="2.2" stroke-linejoin="round"/>"#,
            polyline_path(&placement.line_pixels(&line))
        );
    }
    svg.push_str("</g>");
}

/// The iso-lines at `levels` (length³) and their labels, which go last so that no line
/// crosses one.
fn draw_iso_lines(svg: &mut String, field: &Field<'_>, placement: &Placement, levels: &[f64], frame: Frame) {
    svg.push_str(r#"<g id="iso-lines">"#);
    let mut placed: Vec<PlacedLabel> = Vec::new();
    let mut labels = String::new();
    for &level in levels {
        let mut lines: Vec<Vec<[f64; 2]>> = field.iso_lines(level).iter().map(|l| placement.line_pixels(l)).collect();
        if lines.is_empty() {
            continue;
        }
        let d: String = lines.iter().map(|p| polyline_path(p)).collect();
        let _ = write!(
            svg,
            r##"<path class="iso-line" data-level="{level}" d="{d}" fill="none" stroke="#1b1b1b" stroke-opacity="0.75" stroke-width="0.9" stroke-linejoin="round"/>"##
        );
        let text = level_label(level, levels);
        lines.sort_by_key(|line| std::cmp::Reverse(line.len()));
        for ([x, y], angle) in place_labels(&lines, &text, frame, &mut placed) {
            let _ = write!(
                labels,
                r##"<text class="iso-label" data-level="{level}" x="{x:.1}" y="{y:.1}" font-size="{ISO_LABEL_FONT}" text-anchor="middle" dominant-baseline="central" transform="rotate({angle:.1} {x:.1} {y:.1})" fill="#111" stroke="#ffffff" stroke-width="3" stroke-opacity="0.85" paint-order="stroke">{}</text>"##,
                escape(&text)
            );
        }
    }
    svg.push_str("</g>");
    let _ = write!(svg, r#"<g id="iso-labels">{labels}</g>"#);
}

/// The colour scale right of the plot: one block per band, the levels beside it.
fn colour_scale(svg: &mut String, frame: Frame, edges: &[f64], top: f64, levels: &[f64], volume: &str) {
    let x = frame.right + 28.0;
    let width = 16.0;
    let (y0, y1) = (frame.bottom, frame.top + 14.0);
    let y_of = |w: f64| y0 + (w.min(top) / top) * (y1 - y0);
    let _ = write!(
        svg,
        r##"<g id="colour-scale"><text class="scale-title" x="{x:.1}" y="{:.1}" font-size="{LABEL_FONT}">w ({})</text>"##,
        frame.top + 4.0,
        escape(volume)
    );
    let count = edges.len() - 1;
    for (k, band) in edges.windows(2).enumerate() {
        let (from, to) = (y_of(band[0]), y_of(band[1]));
        let _ = write!(
            svg,
            r#"<rect class="scale-band" x="{x:.1}" y="{:.1}" width="{width}" height="{:.1}" fill="{}"/>"#,
            to,
            from - to,
            ramp_colour((k as f64 + 0.5) / count as f64)
        );
    }
    let _ = write!(svg, r##"<rect x="{x:.1}" y="{y1:.1}" width="{width}" height="{:.1}" fill="none" stroke="#666"/>"##, y0 - y1);
    let ticks = std::iter::once(0.0).chain(levels.iter().copied()).chain(std::iter::once(top));
    let mut last_y = f64::INFINITY;
    for value in ticks {
        let y = y_of(value);
        // Skip a label that would touch the one below it.
        if last_y - y < LABEL_FONT {
            continue;
        }
        last_y = y;
        let _ = write!(
            svg,
            r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#444"/><text class="scale-label" x="{:.1}" y="{:.1}" font-size="{LABEL_FONT}">{}</text>"##,
            x + width,
            x + width + 4.0,
            x + width + 7.0,
            y + 4.0,
            escape(&level_label(value, levels))
        );
    }
    svg.push_str("</g>");
}

/// The legend row under the title: unreachable, singular region and curve.
fn legend(svg: &mut String, y: f64, threshold: f64, volume: &str, unreachable: String) {
    let threshold_text = format_fixed(threshold, if threshold >= 10.0 { 1 } else { 3 });
    let entries = [
        (r##"<rect x="{X}" y="{Y}" width="16" height="11" fill="url(#unreachable-hatch)" stroke="#999"/>"##, unreachable),
        (
            r##"<rect x="{X}" y="{Y}" width="16" height="11" fill="{FILL}" fill-opacity="{OPACITY}"/><line x1="{X}" y1="{M}" x2="{E}" y2="{M}" stroke="{LINE}" stroke-width="2.2"/>"##,
            format!("singular: w < {threshold_text} {volume}"),
        ),
        (r##"<line x1="{X}" y1="{M}" x2="{E}" y2="{M}" stroke="#1b1b1b" stroke-width="0.9"/>"##, String::from("iso-lines of w, labelled")),
    ];
    svg.push_str(r#"<g class="legend">"#);
    let mut x = 10.0;
    for (swatch, text) in entries {
        let swatch = swatch
            .replace("{X}", &format!("{x:.1}"))
            .replace("{E}", &format!("{:.1}", x + 16.0))
            .replace("{Y}", &format!("{:.1}", y - 9.0))
            .replace("{M}", &format!("{:.1}", y - 3.5))
            .replace("{FILL}", SINGULAR_FILL)
            .replace("{OPACITY}", &SINGULAR_OPACITY.to_string())
            .replace("{LINE}", SINGULAR_LINE);
        let _ = write!(
            svg,
            r#"<g class="legend-entry">{swatch}<text x="{:.1}" y="{y:.1}" font-size="{LABEL_FONT}">{}</text></g>"#,
            x + 22.0,
            escape(&text)
        );
        x += 22.0 + text_width(&text, LABEL_FONT) + 22.0;
    }
    svg.push_str("</g>");
}
