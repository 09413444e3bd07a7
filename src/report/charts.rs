//! The report's charts, built from a validated [`ReportInput`] with the crate's SVG primitives (`crate::svg`).
//!
//! Revolute joints are shown in degrees (deg, deg/s), prismatic ones in the length unit.

use crate::svg::{EventRow, EventStrip, Forbidden, Histogram, HistogramSeries, LimitLine, LineChart, ScaleKind, Series};
use super::{ReportInput, RunSeries, SmoothedSeries, StepFlags, nearest_rank_percentile, world_frame_index};
use crate::kinematics::JointKind;
use crate::robot::Joint;

/// Colour of the `index`-th run, the same in every chart and the 3-D view (Tableau 10).
pub(super) fn controller_color(index: usize) -> &'static str {
    const PALETTE: [&str; 8] = ["#4e79a7", "#e15759", "#59a14f", "#f28e2b", "#b07aa1", "#76b7b2", "#9c755f", "#edc948"];
    PALETTE[index % PALETTE.len()]
}

/// Size of the full-width charts (viewBox px).
pub(super) const WIDE: (f64, f64) = (980.0, 300.0);
/// Size of the half-width charts.
const HALF: (f64, f64) = (480.0, 280.0);
/// Size of the per-joint charts.
const SMALL: (f64, f64) = (320.0, 220.0);
/// Bins of the solve-time histogram.
const SOLVE_TIME_BINS: usize = 40;
/// A tracking-error chart whose positive values span more than this ratio uses a log axis.
const LOG_RATIO: f64 = 1e3;

/// Every chart of the page, as SVG elements.
#[derive(Debug, Clone)]
pub(super) struct Charts {
    /// Manipulability along the path, every run on one chart.
    pub manipulability: String,
    /// The positioner joint next to the ground (the tilt), when there is a positioner.
    pub tilt: Option<String>,
    /// Tool position error.
    pub tracking: String,
    /// The task residual `‖v − J·qd‖`: task velocity not achieved.
    pub task_residual: String,
    /// The flagged control steps, when any step of any run was flagged.
    pub flags: Option<String>,
    /// Smoothed time against raw time, when a run was smoothed.
    pub smoothing_time: Option<String>,
    /// The smoothed tool point's distance from the seam, when a run was smoothed.
    pub seam_deviation: Option<String>,
    /// The torch's angle to gravity against the `[downhand]` bound, when a run has one.
    pub downhand: Option<String>,
    /// Per-step solve time histogram.
    pub solve_time: String,
    /// One chart per joint: position against its limits.
    pub joints: Vec<String>,
    /// One chart per joint: rate against its limit.
    pub rates: Vec<String>,
}

impl Charts {
    pub(super) fn new(input: &ReportInput<'_>) -> Self {
        let robot = input.robot;
        let unit = robot.length_unit.symbol();
        let runs = &input.runs;
        let manipulability = LineChart {
            id: "chart-manipulability".into(),
            title: "Manipulability along the path".into(),
            x_title: "time (s)".into(),
            y_title: format!("w ({unit}³)"),
            size: WIDE,
            y_scale: ScaleKind::Linear,
            y_from_zero: true,
            y_min_span: 0.0,
            series: run_series(runs, |run| run.manipulability.clone()),
            limits: Vec::new(),
            bands: Vec::new(),
            notes: Vec::new(),
        }
        .render();

        let tilt = world_frame_index(robot).checked_sub(1).map(|j| {
            let title = format!("Positioner tilt: q{} {}", j + 1, robot.joints[j].name);
            joint_position_chart(input, j, "chart-tilt", title, HALF)
        });

        let tracking = error_chart(
            "chart-tracking",
            "Tool position error",
            "time (s)",
            &format!("|p − p_d| ({unit})"),
            run_series(runs, |run| run.position_error.clone()),
        );
        let task_residual = error_chart(
            "chart-task-residual",
            "Task residual ‖v − J·qd‖ (task velocity not achieved)",
            "time (s)",
            "‖v − J·qd‖",
            // The final record has no command, so no residual of its own.
            runs.iter()
                .enumerate()
                .map(|(i, run)| {
                    let commanded = run.flags.iter().rposition(Option::is_some).map_or(run.len(), |last| last + 1);
                    let (name, color) = (run.controller.as_str(), controller_color(i));
                    Series { name, color, x: &run.t_s[..commanded], y: run.task_residual[..commanded].to_vec(), dashed: false }
                })
                .collect(),
        );
        let commanded: Vec<Vec<f64>> = runs.iter().map(RunSeries::commanded_solve_us).collect();
        let solve_time = Histogram {
            id: "chart-solve-time".into(),
            title: "Per-step solve time".into(),
            x_title: "solve time per step (µs, log scale)".into(),
            y_title: "steps".into(),
            size: WIDE,
            log_x: true,
            bins: SOLVE_TIME_BINS,
            series: runs
                .iter()
                .enumerate()
                .map(|(i, run)| HistogramSeries {
                    name: &run.controller,
                    color: controller_color(i),
                    values: &commanded[i],
                    median: median(&commanded[i]),
                })
                .collect(),
        }
        .render();

        let joints = (0..robot.dof())
            .map(|j| {
                let title = format!("q{} {}", j + 1, robot.joints[j].name);
                joint_position_chart(input, j, &format!("chart-joint-{}", j + 1), title, SMALL)
            })
            .collect();
        let rates = (0..robot.dof()).map(|j| joint_rate_chart(input, j)).collect();
        Self {
            manipulability,
            tilt,
            tracking,
            task_residual,
            flags: flag_strip(runs),
            smoothing_time: smoothing_time_chart(runs),
            seam_deviation: seam_deviation_chart(input),
            downhand: downhand_chart(input),
            solve_time,
            joints,
            rates,
        }
    }
}

/// A chart of non-negative errors of every run, on a log axis when they span more than
/// [`LOG_RATIO`].
fn error_chart(id: &str, title: &str, x_title: &str, y_title: &str, series: Vec<Series<'_>>) -> String {
    let errors = series.iter().flat_map(|s| s.y.iter().copied());
    let (smallest, largest) =
        errors.filter(|&e| e > 0.0).fold((f64::INFINITY, 0.0f64), |(lo, hi), e| (lo.min(e), hi.max(e)));
    let log = largest > LOG_RATIO * smallest;
    LineChart {
        id: id.into(),
        title: title.into(),
        x_title: x_title.into(),
        y_title: format!("{y_title}{}", if log { ", log scale" } else { "" }),
        size: HALF,
        y_scale: if log { ScaleKind::Log } else { ScaleKind::Linear },
        y_from_zero: true,
        y_min_span: 0.0,
        series,
        limits: Vec::new(),
        bands: Vec::new(),
        notes: Vec::new(),
    }
    .render()
}

/// Whether a step carries one kind of flag.
type FlagTest = fn(&StepFlags) -> bool;

/// The kinds of flag a step can carry, with their row labels.
const FLAG_KINDS: [(&str, FlagTest); 4] = [
    ("QP fallback", |f| f.fallback.is_some()),
    ("acceleration bound dropped", |f| f.acceleration_relaxed),
    ("J⁺v exceeds a rate limit", |f| f.task_exceeds_rate_limit),
    ("singular Jacobian", |f| f.singular),
];

/// One row per run and kind of flag that occurs, marking the times of the flagged steps.
fn flag_strip(runs: &[RunSeries]) -> Option<String> {
    let mut rows = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        for (kind, flagged) in FLAG_KINDS {
            let x: Vec<f64> = run
                .flags
                .iter()
                .zip(&run.t_s)
                .filter(|(flags, _)| flags.as_ref().is_some_and(flagged))
                .map(|(_, &t)| t)
                .collect();
            if !x.is_empty() {
                rows.push(EventRow { label: format!("{}: {kind}", run.controller), series: &run.controller, color: controller_color(i), x });
            }
        }
        if let Some(failure) = &run.failure {
            let label = format!("{}: FAILED, lost the seam", run.controller);
            rows.push(EventRow { label, series: &run.controller, color: controller_color(i), x: vec![failure.time] });
        }
    }
    if rows.is_empty() {
        return None;
    }
    let times = runs.iter().flat_map(|run| run.t_s.iter().copied());
    let x_range = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| (lo.min(t), hi.max(t)));
    Some(
        EventStrip {
            id: "chart-flags".into(),
            title: "Flagged control steps".into(),
            x_title: "time (s)".into(),
            width: WIDE.0,
            x_range,
            rows,
        }
        .render(),
    )
}

/// One series per smoothed run: `values` of its smoothed trajectory against the raw time of
/// each sample's path point.
fn smoothed_series<'a>(runs: &'a [RunSeries], values: impl Fn(&SmoothedSeries) -> Vec<f64>) -> Vec<Series<'a>> {
    runs.iter()
        .enumerate()
        .filter_map(|(i, run)| {
            let smoothed = run.smoothed.as_ref()?;
            let (name, color, x) = (run.controller.as_str(), controller_color(i), smoothed.joints.path_t_s.as_slice());
            Some(Series { name, color, x, y: values(smoothed), dashed: false })
        })
        .collect()
}

/// The smoothed trajectories' own time against the raw time of their path point: a slope of
/// 1 is the raw timing, steeper is slower.
fn smoothing_time_chart(runs: &[RunSeries]) -> Option<String> {
    let series = smoothed_series(runs, |smoothed| smoothed.joints.t_s.clone());
    let first = series.first()?;
    let reference = Series { name: "raw timing", color: "#9aa3ab", x: first.x, y: first.x.to_vec(), dashed: false };
    let series = std::iter::once(reference).chain(series).collect();
    Some(
        LineChart {
            id: "chart-smoothing-time".into(),
            title: "Smoothed time along the path".into(),
            x_title: "raw time of the path point (s)".into(),
            y_title: "smoothed time (s)".into(),
            size: HALF,
            y_scale: ScaleKind::Linear,
            y_from_zero: true,
            y_min_span: 0.0,
            series,
            limits: Vec::new(),
            bands: Vec::new(),
            notes: Vec::new(),
        }
        .render(),
    )
}

/// The smoothed tool point's distance from the seam, against the raw time of its path point.
fn seam_deviation_chart(input: &ReportInput<'_>) -> Option<String> {
    let unit = input.robot.length_unit.symbol();
    let series = smoothed_series(&input.runs, |smoothed| smoothed.metrics.seam_deviation.clone());
    if series.is_empty() {
        return None;
    }
    Some(error_chart(
        "chart-seam-deviation",
        "Smoothed tool point's distance from the seam",
        "raw time of the path point (s)",
        &format!("distance ({unit})"),
        series,
    ))
}

/// One solid series per run with `values` against its time.
pub(super) fn run_series<'a>(runs: &'a [RunSeries], values: impl Fn(&RunSeries) -> Vec<f64>) -> Vec<Series<'a>> {
    runs.iter()
        .enumerate()
        .map(|(i, run)| Series { name: &run.controller, color: controller_color(i), x: &run.t_s, y: values(run), dashed: false })
        .collect()
}

/// Converts joint values of `joint` to the unit its charts show (deg or length unit).
fn display(joint: &Joint) -> impl Fn(f64) -> f64 {
    let revolute = joint.kind == JointKind::Revolute;
    move |v| if revolute { v.to_degrees() } else { v }
}

fn position_unit(joint: &Joint, length_unit: &str) -> String {
    match joint.kind {
        JointKind::Revolute => "deg".to_string(),
        JointKind::Prismatic => length_unit.to_string(),
    }
}

/// Runs' (and smoothed runs') joint-`j` column of `rows` (picked by `pick`), in display units.
fn joint_series<'a>(
    input: &'a ReportInput<'_>,
    j: usize,
    pick: impl Fn(&'a RunSeries) -> [(&'a [f64], &'a [Vec<f64>]); 2],
) -> Vec<Series<'a>> {
    let to_display = display(&input.robot.joints[j]);
    let mut series = Vec::new();
    for (i, run) in input.runs.iter().enumerate() {
        for (k, (t, rows)) in pick(run).into_iter().enumerate() {
            if t.is_empty() {
                continue;
            }
            let y = rows.iter().map(|row| to_display(row[j])).collect();
            series.push(Series { name: &run.controller, color: controller_color(i), x: t, y, dashed: k == 1 });
        }
    }
    series
}

fn joint_position_chart(input: &ReportInput<'_>, j: usize, id: &str, title: String, size: (f64, f64)) -> String {
    let joint = &input.robot.joints[j];
    let to_display = display(joint);
    let series = joint_series(input, j, |run| {
        let smoothed = run.smoothed.as_ref().map(|s| (s.joints.path_t_s.as_slice(), s.joints.q.as_slice())).unwrap_or((&[], &[]));
        [(run.t_s.as_slice(), run.q.as_slice()), smoothed]
    });
    let unit = position_unit(joint, input.robot.length_unit.symbol());
    let (limits, notes) = limits_near_data(&series, to_display(joint.limits.min), to_display(joint.limits.max), &unit);
    LineChart {
        id: id.to_string(),
        title,
        x_title: "time (s)".into(),
        y_title: format!("position ({unit})"),
        size,
        y_scale: ScaleKind::Linear,
        y_from_zero: false,
        y_min_span: min_span(input, joint),
        series,
        limits,
        bands: Vec::new(),
        notes,
    }
    .render()
}

fn joint_rate_chart(input: &ReportInput<'_>, j: usize) -> String {
    let joint = &input.robot.joints[j];
    let to_display = display(joint);
    let series = joint_series(input, j, |run| {
        let smoothed = run.smoothed.as_ref().map(|s| (s.joints.path_t_s.as_slice(), s.joints.qd.as_slice())).unwrap_or((&[], &[]));
        [(run.t_s.as_slice(), run.qd.as_slice()), smoothed]
    });
    let unit = format!("{}/s", position_unit(joint, input.robot.length_unit.symbol()));
    let limit = to_display(joint.limits.velocity);
    let (limits, notes) = limits_near_data(&series, -limit, limit, &unit);
    LineChart {
        id: format!("chart-rate-{}", j + 1),
        title: format!("q{} {} rate", j + 1, joint.name),
        x_title: "time (s)".into(),
        y_title: format!("rate ({unit})"),
        size: SMALL,
        y_scale: ScaleKind::Linear,
        y_from_zero: true,
        y_min_span: min_span(input, joint),
        series,
        limits,
        bands: Vec::new(),
        notes,
    }
    .render()
}

/// The smallest y span of a joint's charts: 2 deg (deg/s) for a revolute joint, 1 % of the
/// robot's length scale for a prismatic one.
fn min_span(input: &ReportInput<'_>, joint: &Joint) -> f64 {
    match joint.kind {
        JointKind::Revolute => 2.0,
        JointKind::Prismatic => 0.01 * input.robot.length_scale(),
    }
}

/// The limit lines worth drawing for `series`: a limit far from the data (further than the
/// data's own span, or a tenth of the allowed range when that is larger) would squash the
/// data into a thin band, so it is named in a note instead.
fn limits_near_data(series: &[Series<'_>], min: f64, max: f64, unit: &str) -> (Vec<LimitLine>, Vec<String>) {
    let values = series.iter().flat_map(|s| s.y.iter().copied());
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let reach = (hi - lo).max(0.1 * (max - min));
    let mut limits = Vec::new();
    let mut off_chart = Vec::new();
    for (value, name, forbidden, distance) in
        [(min, "min", Forbidden::Below, lo - min), (max, "max", Forbidden::Above, max - hi)]
    {
        if distance <= reach {
            limits.push(LimitLine { value, name: name.to_string(), value_label: round_label(value), forbidden });
        } else {
            off_chart.push((name, value));
        }
    }
    let note = match off_chart.as_slice() {
        [] => None,
        [(name, value)] => Some(format!("{name} {} {unit} off-chart", round_label(*value))),
        _ if min == -max => Some(format!("limits ±{} {unit} off-chart", round_label(max))),
        _ => Some(format!("limits {} … {} {unit} off-chart", round_label(min), round_label(max))),
    };
    (limits, note.into_iter().collect())
}

/// A limit value shown with at most 3 decimals and no trailing zeros.
pub(super) fn round_label(value: f64) -> String {
    let text = format!("{value:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0".to_string() } else { text.to_string() }
}

/// The nearest-rank median of `values` (as the summary's solve-time median); 0 when empty.
fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    nearest_rank_percentile(&sorted, 50.0)
}

/// The angle of every run with a downhand series, against the bound.
fn downhand_chart(input: &ReportInput<'_>) -> Option<String> {
    let bound = input.runs.iter().find_map(|r| r.downhand.as_ref())?.max_angle;
    let series = input
        .runs
        .iter()
        .enumerate()
        .filter_map(|(i, run)| {
            let d = run.downhand.as_ref()?;
            let y = d.angle.iter().map(|a| a.to_degrees()).collect();
            Some(Series { name: run.controller.as_str(), color: controller_color(i), x: &run.t_s, y, dashed: false })
        })
        .collect();
    Some(
        LineChart {
            id: "chart-downhand".into(),
            title: "Torch axis to gravity".into(),
            x_title: "time (s)".into(),
            y_title: "angle (deg)".into(),
            size: (980.0, 300.0),
            y_scale: ScaleKind::Linear,
            y_from_zero: true,
            y_min_span: 0.0,
            series,
            limits: vec![LimitLine {
                value: bound.to_degrees(),
                name: "max".into(),
                value_label: format!("{}°", round_label(bound.to_degrees())),
                forbidden: Forbidden::Above,
            }],
            bands: Vec::new(),
            notes: Vec::new(),
        }
        .render(),
    )
}
