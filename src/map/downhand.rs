//! The positioner's downhand reach: over a work-space section, the smallest angle between the
//! torch axis and gravity that any positioner tilt (within its limits) and any closed-form
//! inverse-kinematics branch (within the joint limits) gives for the section's tool pose.
//!
//! In the world frame the torch's direction depends on the arm joints only, and the seam pose
//! fixes them given the positioner's joints, so at one tool pose (table frame) the angle is a
//! function of the tilt and the branch. Every point scans the tilt joint's range in steps of
//! `tilt_step`, then refines the best step by golden-section search over the neighbouring
//! steps (the angle is smooth in the tilt along a branch). A degenerate family (the table
//! angle free) has one angle for the whole family: the table turns about the world's axis
//! through gravity's frame only at tilt 0, where the family arises.
//!
//! Written next to the manipulability map of the same file as `downhand.csv` and
//! `downhand.svg`.

use std::fmt::Write as _;
use std::io::Write;

use rayon::prelude::*;

use super::definition::{MapDefinition, MapKind};
use crate::search::golden_section_min;
use crate::downhand::Downhand;
use crate::error::{Error, Result};
use crate::ik::{ClosedForm, IkSolutions, Metrics, TILT_JOINT, fit_to_limits};
use crate::kinematics::{Configuration, JointVector, Pose};
use crate::output::csv_write_error;
use crate::robot::Robot;
use crate::units::LengthUnit;

/// Golden-section iterations of the refinement: the bracket shrinks to 0.618¹⁶ ≈ 4.6e-4 of
/// two tilt steps.
const REFINE_ITERATIONS: usize = 16;

/// What a downhand map asks for: gravity and the bound (the weight is unused) and the tilt
/// scan's step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DownhandReach {
    /// Gravity, its world frame and the bound drawn on the plot.
    pub downhand: Downhand,
    /// Step of the tilt scan (rad).
    pub tilt_step: f64,
}

/// The best a grid point reaches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DownhandPoint {
    /// The smallest angle between torch axis and gravity (rad).
    pub angle: f64,
    /// The configuration that gives it (rad / length unit, padded), within the joint limits;
    /// its tilt is `q[1]`.
    pub q: JointVector,
    /// Manipulability there (length³).
    pub manipulability: f64,
}

/// A computed downhand map: one entry per grid point (row by row, as
/// [`super::ManipulabilityMap::points`]), `None` where no tilt reaches the pose.
#[derive(Debug, Clone, PartialEq)]
pub struct DownhandMap {
    /// The section.
    pub definition: MapDefinition,
    /// What was asked.
    pub reach: DownhandReach,
    /// The best point per grid point.
    pub points: Vec<Option<DownhandPoint>>,
}

/// Computes the downhand reach of `definition`'s section for `robot`. Fails with
/// [`Error::InvalidInput`] for a β–tilt map (its tilt is an axis, not free).
pub fn compute_downhand_map(robot: &Robot, definition: &MapDefinition, reach: &DownhandReach) -> Result<DownhandMap> {
    if !matches!(definition.kind, MapKind::Section { .. }) {
        return Err(Error::InvalidInput {
            what: "map.downhand".into(),
            reason: "needs a [map.section]: the tilt is what it searches".into(),
        });
    }
    let solver = ClosedForm::new(&robot.chain)?.with_metrics(Metrics::Manipulability);
    let columns = definition.horizontal.points;
    let points = (0..definition.len())
        .into_par_iter()
        .map_init(IkSolutions::new, |solutions, index| {
            let (pose, _) = definition.target([index % columns, index / columns]);
            best_point(robot, &solver, solutions, &pose, reach)
        })
        .collect();
    Ok(DownhandMap { definition: definition.clone(), reach: *reach, points })
}

/// The smallest angle at `pose` over the tilt's range.
fn best_point(robot: &Robot, solver: &ClosedForm, solutions: &mut IkSolutions, pose: &Pose, reach: &DownhandReach) -> Option<DownhandPoint> {
    let limits = robot.joints[TILT_JOINT].limits;
    let steps = ((limits.max - limits.min) / reach.tilt_step).ceil().max(1.0) as usize;
    let tilt_at = |k: usize| (limits.min + k as f64 * reach.tilt_step).min(limits.max);
    let mut evaluate = |tilt: f64| best_at_tilt(robot, solver, solutions, pose, tilt, &reach.downhand);
    let (mut best_k, mut best) = (0, None::<(f64, JointVector)>);
    for k in 0..=steps {
        if let Some(found) = evaluate(tilt_at(k))
            && best.is_none_or(|b| found.0 < b.0)
        {
            (best_k, best) = (k, Some(found));
        }
    }
    let mut best = best?;
    // Golden section on [tilt(k−1), tilt(k+1)], keeping the best value seen.
    let bracket = (tilt_at(best_k.saturating_sub(1)), tilt_at((best_k + 1).min(steps)));
    let value = |found: &Option<(f64, JointVector)>| found.map_or(f64::INFINITY, |f| f.0);
    if let Some(refined) = golden_section_min(bracket, REFINE_ITERATIONS, &mut evaluate, value)
        && refined.0 < best.0
    {
        best = refined;
    }
    let (angle, q) = best;
    Some(DownhandPoint { angle, q, manipulability: Configuration::new(&robot.chain, &q).manipulability() })
}

/// The smallest angle over the solutions of `pose` at `tilt` within the joint limits.
fn best_at_tilt(
    robot: &Robot,
    solver: &ClosedForm,
    solutions: &mut IkSolutions,
    pose: &Pose,
    tilt: f64,
    downhand: &Downhand,
) -> Option<(f64, JointVector)> {
    solver.solve_into(pose, tilt, solutions).ok()?;
    solutions
        .solutions()
        .iter()
        .filter_map(|s| fit_to_limits(robot, &s.q, &s.q).ok())
        .map(|q| (downhand.angle_at(&robot.chain, &q), q))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

impl DownhandMap {
    /// How many grid points some tilt reaches.
    pub fn reachable_count(&self) -> usize {
        self.points.iter().filter(|p| p.is_some()).count()
    }

    /// How many reachable points some tilt brings within the bound.
    pub fn within_bound_count(&self) -> usize {
        self.points.iter().flatten().filter(|p| p.angle <= self.reach.downhand.max_angle).count()
    }
}

/// Writes `map` as CSV: the two section coordinates, `best_angle_deg`, `tilt_deg`, the joint
/// values, `manipulability`, `within_bound` and `status` (`reachable`, `unreachable`); an
/// unreachable point has empty number fields.
pub fn write_downhand_csv(map: &DownhandMap, robot: &Robot, out: &mut dyn Write) -> Result<()> {
    let write_error = csv_write_error("downhand map CSV");
    let unit = robot.length_unit.symbol();
    let (h, v) = (&map.definition.horizontal, &map.definition.vertical);
    let mut header = vec![format!("{}_{unit}", h.quantity.name()), format!("{}_{unit}", v.quantity.name())];
    header.extend(["best_angle_deg".to_string(), "tilt_deg".to_string()]);
    header.extend((1..=robot.dof()).map(|i| format!("q{i}_{}", if robot.joints[i - 1].kind == crate::JointKind::Revolute { "rad" } else { unit })));
    header.extend(["manipulability", "within_bound", "status"].map(String::from));
    let mut writer = csv::Writer::from_writer(out);
    writer.write_record(&header).map_err(write_error)?;
    for (index, point) in map.points.iter().enumerate() {
        let mut row = vec![h.value(index % h.points).to_string(), v.value(index / h.points).to_string()];
        match point {
            Some(p) => {
                row.extend([p.angle.to_degrees().to_string(), p.q[TILT_JOINT].to_degrees().to_string()]);
                row.extend(p.q.iter().take(robot.dof()).map(f64::to_string));
                row.extend([p.manipulability.to_string(), (p.angle <= map.reach.downhand.max_angle).to_string(), "reachable".into()]);
            }
            None => {
                row.extend(std::iter::repeat_n(String::new(), robot.dof() + 3));
                row.extend(["false".to_string(), "unreachable".to_string()]);
            }
        }
        writer.write_record(&row).map_err(write_error)?;
    }
    writer.flush().map_err(|source| write_error(source.into()))?;
    Ok(())
}

/// Plot size (px) and margins.
const WIDTH: f64 = 640.0;
const MARGIN: (f64, f64, f64, f64) = (70.0, 150.0, 60.0, 50.0);
/// Angles at or above this are drawn in the last colour (deg).
const TOP_ANGLE_DEG: f64 = 90.0;

/// The downhand map as an SVG picture: one cell per grid point, coloured by the best angle
/// (green within the bound, then yellow to red up to 90°), unreachable cells grey, the
/// section drawn to scale, with axes in `unit` and a legend.
pub fn render_downhand_svg(map: &DownhandMap, unit: LengthUnit) -> String {
    let (h, v) = (map.definition.horizontal, map.definition.vertical);
    let (left, right, top, bottom) = MARGIN;
    let plot_width = WIDTH - left - right;
    let span = |a: &super::GridAxis| (a.max - a.min).abs().max(1e-12);
    let plot_height = (plot_width * span(&v) / span(&h)).clamp(120.0, 900.0);
    let height = top + plot_height + bottom;
    let x_of = |x: f64| left + (x - h.min) / span(&h) * plot_width;
    let y_of = |y: f64| top + plot_height - (y - v.min) / span(&v) * plot_height;
    let bound = map.reach.downhand.max_angle.to_degrees();
    let mut svg = String::new();
    let _ = write!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" class="chart downhand-map" width="{WIDTH}" height="{height:.0}" viewBox="0 0 {WIDTH} {height:.1}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif" data-bound-deg="{bound}" data-reachable="{}" data-within="{}"><rect width="{WIDTH}" height="{height:.1}" fill="#ffffff"/>"##,
        map.reachable_count(),
        map.within_bound_count()
    );
    let _ = write!(
        svg,
        r##"<text x="{left}" y="22" font-size="14" font-weight="bold">{}</text><text x="{left}" y="40" font-size="11" fill="#555">Downhand reach: smallest torch-to-gravity angle over the positioner's tilt (bound {bound}°)</text>"##,
        escape(&map.definition.title)
    );
    let (dx, dy) = (plot_width / h.points.max(1) as f64, plot_height / v.points.max(1) as f64);
    for (index, point) in map.points.iter().enumerate() {
        let (x, y) = (h.value(index % h.points), v.value(index / h.points));
        let fill = point.map_or("#d9d9d9".to_string(), |p| color(p.angle.to_degrees(), bound));
        let _ = write!(
            svg,
            r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="{fill}"><title>{x}, {y}: {}</title></rect>"#,
            x_of(x) - dx / 2.0,
            y_of(y) - dy / 2.0,
            dx + 0.3,
            dy + 0.3,
            point.map_or("unreachable".to_string(), |p| format!("{:.2}° at tilt {:.1}°", p.angle.to_degrees(), p.q[TILT_JOINT].to_degrees()))
        );
    }
    let _ = write!(
        svg,
        r##"<rect x="{:.1}" y="{top:.1}" width="{plot_width:.1}" height="{plot_height:.1}" fill="none" stroke="#333"/>"##,
        left - dx / 2.0
    );
    for (value, label) in [(h.min, h.min), (h.max, h.max), ((h.min + h.max) / 2.0, (h.min + h.max) / 2.0)] {
        let _ = write!(svg, r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">{label}</text>"#, x_of(value), top + plot_height + 16.0);
    }
    for value in [v.min, v.max, (v.min + v.max) / 2.0] {
        let _ = write!(svg, r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{value}</text>"#, left - dx / 2.0 - 6.0, y_of(value) + 4.0);
    }
    let _ = write!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{} ({unit})</text><text x="18" y="{:.1}" font-size="12" text-anchor="middle" transform="rotate(-90 18 {:.1})">{} ({unit})</text>"#,
        left + plot_width / 2.0,
        top + plot_height + 36.0,
        h.quantity.name(),
        top + plot_height / 2.0,
        top + plot_height / 2.0,
        v.quantity.name()
    );
    let legend_x = WIDTH - right + 30.0;
    for (k, (angle, label)) in [(0.0, "0°".to_string()), (bound, format!("{bound}° (bound)")), (30.0, "30°".into()), (60.0, "60°".into()), (TOP_ANGLE_DEG, "≥ 90°".into())].into_iter().enumerate() {
        let y = top + 10.0 + 24.0 * k as f64;
        let _ = write!(
            svg,
            r##"<rect x="{legend_x}" y="{y}" width="16" height="16" fill="{}" stroke="#555"/><text x="{}" y="{}" font-size="11">{label}</text>"##,
            color(angle, bound),
            legend_x + 22.0,
            y + 12.0
        );
    }
    let y = top + 10.0 + 24.0 * 5.0;
    let _ = write!(svg, r##"<rect x="{legend_x}" y="{y}" width="16" height="16" fill="#d9d9d9" stroke="#555"/><text x="{}" y="{}" font-size="11">no tilt reaches</text>"##, legend_x + 22.0, y + 12.0);
    svg.push_str("</svg>\n");
    svg
}

/// Green within the bound, then yellow → red up to [`TOP_ANGLE_DEG`].
fn color(angle_deg: f64, bound_deg: f64) -> String {
    if angle_deg <= bound_deg {
        return "#1a9850".into();
    }
    let t = ((angle_deg - bound_deg) / (TOP_ANGLE_DEG - bound_deg)).clamp(0.0, 1.0);
    let (r, g, b) = (254.0 - 39.0 * t, 224.0 - 176.0 * t, 139.0 - 100.0 * t);
    format!("#{:02x}{:02x}{:02x}", r as u8, g as u8, b as u8)
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
