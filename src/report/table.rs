//! The table of figures, one column per controller, built once from [`RunSummary`]s and laid
//! out by both `report.md` and `report.html`.

use super::cells::{Cell, NOT_APPLICABLE, Row};
use super::format::{figure, joint_amount, joint_label, method_name, percent, steps, time};
use super::{ReportInput, RunSummary, Violations};
use crate::robot::Robot;

/// The whole table: controller names as column heads, then the rows.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct FigureTable {
    pub controllers: Vec<String>,
    pub rows: Vec<Row>,
}

fn good(text: String) -> Cell {
    Cell { text, bad: false }
}

fn count(n: usize) -> Cell {
    Cell { text: n.to_string(), bad: n > 0 }
}

/// `none`, or `N steps; worst q5 elbow 6.018 deg past max at step 594`.
fn violations(robot: &Robot, violations: &Violations, per_second: bool) -> Cell {
    match violations.worst() {
        None => good("none".to_string()),
        Some(worst) => Cell {
            text: format!(
                "{}; worst {} {} past {} at step {}",
                steps(violations.steps),
                joint_label(robot, worst.joint),
                joint_amount(robot, worst.joint, worst.worst, per_second),
                worst.bound.name(),
                worst.worst_step
            ),
            bad: true,
        },
    }
}

impl FigureTable {
    /// The table of `summaries` (one per run of `input`, in order).
    pub(super) fn new(input: &ReportInput<'_>, summaries: &[RunSummary]) -> Self {
        let robot = input.robot;
        let unit = robot.length_unit.symbol();
        let mut rows = Vec::new();
        let figure_row = |rows: &mut Vec<Row>, label: String, cell: &dyn Fn(&RunSummary, usize) -> Cell| {
            let cells = summaries.iter().enumerate().map(|(i, s)| cell(s, i)).collect();
            rows.push(Row::Figure { label, cells, timing: false });
        };
        let run_of = |i: usize| &input.runs[i];

        rows.push(Row::Section("Run"));
        if input.runs.iter().any(|run| run.failure.is_some()) {
            figure_row(&mut rows, "outcome".into(), &|_, i| match &run_of(i).failure {
                None => good("followed the seam".into()),
                Some(failure) => Cell {
                    text: format!("FAILED at step {} (t = {} s): lost the seam", failure.step, time(failure.time)),
                    bad: true,
                },
            });
        }
        figure_row(&mut rows, "control steps".into(), &|s, _| good(s.steps.to_string()));
        figure_row(&mut rows, "duration (s)".into(), &|s, _| good(time(s.duration)));

        rows.push(Row::Section("Manipulability"));
        figure_row(&mut rows, format!("min w ({unit}³)"), &|s, _| good(figure(s.min_manipulability)));
        figure_row(&mut rows, "step of min w".into(), &|s, _| good(s.min_manipulability_step.to_string()));
        figure_row(&mut rows, "time of min w (s)".into(), &|s, i| good(time(run_of(i).t_s[s.min_manipulability_step])));
        figure_row(&mut rows, format!("mean w ({unit}³)"), &|s, _| good(figure(s.mean_manipulability)));
        figure_row(&mut rows, format!("w at start ({unit}³)"), &|s, _| good(figure(s.start_manipulability)));
        figure_row(&mut rows, format!("w at end ({unit}³)"), &|s, _| good(figure(s.end_manipulability)));
        figure_row(&mut rows, "min σ_min".into(), &|s, _| good(figure(s.min_sigma_min)));
        figure_row(&mut rows, "step of min σ_min".into(), &|s, _| good(s.min_sigma_min_step.to_string()));

        rows.push(Row::Section("Tracking"));
        figure_row(&mut rows, format!("max position error ({unit})"), &|s, _| good(figure(s.max_position_error)));
        figure_row(&mut rows, "max orientation error (rad)".into(), &|s, _| good(figure(s.max_orientation_error)));
        figure_row(&mut rows, "max task residual ‖v − J·qd‖".into(), &|s, _| good(figure(s.max_task_residual)));

        rows.push(Row::Section("Joint limits"));
        figure_row(&mut rows, "position-limit violations".into(), &|s, _| violations(robot, &s.position_violations, false));
        figure_row(&mut rows, "rate-limit violations".into(), &|s, _| violations(robot, &s.rate_violations, true));
        figure_row(&mut rows, "peak rate (% of limit)".into(), &|s, _| {
            let peak = s.peak_rate_usage;
            Cell {
                text: format!("{} ({})", percent(peak.value), joint_label(robot, peak.joint)),
                bad: s.rate_violations.steps > 0,
            }
        });
        figure_row(&mut rows, "peak raw rate change (× acceleration limit)".into(), &|s, _| {
            let peak = s.peak_raw_acceleration_usage;
            good(format!("{} ({})", figure(peak.value), joint_label(robot, peak.joint)))
        });

        rows.push(Row::Section("Controller flags (steps)"));
        figure_row(&mut rows, "QP fallback".into(), &|s, _| count(s.fallback_steps.len()));
        figure_row(&mut rows, "acceleration bound dropped".into(), &|s, _| count(s.acceleration_relaxed_steps.len()));
        figure_row(&mut rows, "J⁺v alone exceeds a rate limit".into(), &|s, _| count(s.task_exceeds_rate_limit_steps.len()));
        figure_row(&mut rows, "singular Jacobian".into(), &|s, _| count(s.singular_steps.len()));

        rows.extend(super::downhand::table_rows(summaries));

        rows.push(Row::Section("Solve time per control step (wall time, varies from run to run)"));
        for (label, value) in [
            ("median (µs)", (|s: &RunSummary| s.solve_us_median) as fn(&RunSummary) -> f64),
            ("p99 (µs)", |s| s.solve_us_p99),
            ("max (µs)", |s| s.solve_us_max),
        ] {
            let cells = summaries.iter().map(|s| good(figure(value(s)))).collect();
            rows.push(Row::Figure { label: label.to_string(), cells, timing: true });
        }

        if summaries.iter().any(|s| s.smoothing.is_some()) {
            rows.push(Row::Section("Smoothing (jerk-limited, from rest to rest)"));
            let smoothing_row = |rows: &mut Vec<Row>, label: String, cell: &dyn Fn(&super::SmoothingSummary) -> Cell| {
                let cells = summaries
                    .iter()
                    .map(|s| s.smoothing.as_ref().map_or_else(|| good(NOT_APPLICABLE.to_string()), cell))
                    .collect();
                rows.push(Row::Figure { label, cells, timing: false });
            };
            smoothing_row(&mut rows, "method".into(), &|m| good(method_name(m.method).to_string()));
            smoothing_row(&mut rows, "samples".into(), &|m| good(format!("{} (every {} s)", m.samples, time(m.output_period))));
            smoothing_row(&mut rows, "smoothed duration (s)".into(), &|m| good(time(m.duration)));
            smoothing_row(&mut rows, "added duration (s)".into(), &|m| good(time(m.added_duration)));
            smoothing_row(&mut rows, format!("max deviation from seam ({unit})"), &|m| good(figure(m.max_seam_deviation)));
            smoothing_row(&mut rows, format!("max deviation from raw tool path ({unit})"), &|m| {
                good(figure(m.max_raw_path_deviation))
            });
            smoothing_row(&mut rows, "max orientation deviation from raw (rad)".into(), &|m| {
                good(figure(m.max_orientation_deviation))
            });
            for (label, peak) in [
                ("peak velocity (% of limit)", (|m: &super::SmoothingSummary| m.peak_velocity_usage) as fn(&super::SmoothingSummary) -> super::JointPeak),
                ("peak acceleration (% of limit)", |m| m.peak_acceleration_usage),
                ("peak jerk (% of limit)", |m| m.peak_jerk_usage),
            ] {
                smoothing_row(&mut rows, label.into(), &|m| {
                    let peak = peak(m);
                    Cell {
                        text: format!("{} ({})", percent(peak.value), joint_label(robot, peak.joint)),
                        bad: peak.value > 1.0 + super::LIMIT_TOLERANCE,
                    }
                });
            }
        }
        Self { controllers: input.runs.iter().map(|r| r.controller.clone()).collect(), rows }
    }
}
