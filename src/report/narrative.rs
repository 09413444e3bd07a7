//! What happened in each run, in sentences generated from the data, and how the runs compare.
//! Plain text (no markup), so that Markdown and HTML show the same words.

use std::f64::consts::PI;

use super::format::{figure, join_and, joint_amount, joint_label, method_name, percent, steps, time};
use super::{JointViolation, ReportInput, RunSeries, RunSummary, Violations};
use crate::error::RunFailure;
use crate::kinematics::JointKind;
use crate::robot::Robot;

/// An angle must get this far (rad) from a multiple of 180° on both sides for a pass through
/// it to count, so that round-off around 0 is not reported as motion (0.5°).
const HYSTERESIS: f64 = 0.5 * PI / 180.0;

/// Crossings listed by name before the rest are only counted.
const LISTED_CROSSINGS: usize = 3;

/// The paragraphs of a report.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Narrative {
    /// One paragraph per run, in the order of the runs.
    pub runs: Vec<String>,
    /// How the runs compare (empty for a single run).
    pub comparison: String,
    /// The solve times compared: wall-clock figures, which differ from run to run.
    pub timing: String,
}

/// A joint angle, or a sum of joint angles, whose sine appears in the paper's singular states:
/// its passing through a multiple of 180° is what takes the arm into or past a singular
/// configuration.
#[derive(Debug, Clone, PartialEq)]
struct WatchedAngle {
    /// `q3 waist`, or `q4+q5+q6` for a sum.
    label: String,
    /// The joints summed (0-based).
    joints: Vec<usize>,
}

/// The angles of the paper's singular states (eq. 26–28) on a chain with their roles (see
/// [`Robot::singular_state_axes`]): each revolute positioner joint between the table and the
/// waist (the tilt), the waist, and the sum of the revolute joints between the waist and the
/// wrist roll. None on other chains.
fn watched_angles(robot: &Robot) -> Vec<WatchedAngle> {
    let Some((table, waist, roll)) = robot.singular_state_axes() else {
        return Vec::new();
    };
    let revolute = |j: usize| robot.joints[j].kind == JointKind::Revolute;
    let mut angles: Vec<WatchedAngle> = (table + 1..=waist)
        .filter(|&j| revolute(j))
        .map(|j| WatchedAngle { label: joint_label(robot, j), joints: vec![j] })
        .collect();
    let wrist: Vec<usize> = (waist + 1..roll).collect();
    if !wrist.is_empty() && wrist.iter().all(|&j| revolute(j)) {
        let label = wrist.iter().map(|j| format!("q{}", j + 1)).collect::<Vec<_>>().join("+");
        angles.push(WatchedAngle { label, joints: wrist });
    }
    angles
}

/// A pass of an angle through `multiple · 180°`, first on the new side at record `step`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AngleCrossing {
    step: usize,
    multiple: i64,
}

/// The passes of `values` (rad) through multiples of 180°: a pass counts when the angle goes
/// from more than [`HYSTERESIS`] on one side to more than it on the other; it is dated at the
/// last record before that at which the angle changed sides. Also returns whether the angle
/// never got that far from a multiple at all.
fn angle_crossings(values: &[f64]) -> (Vec<AngleCrossing>, bool) {
    let interval = |v: f64| (v / PI).floor() as i64;
    let mut crossings = Vec::new();
    let mut settled: Option<i64> = None;
    let mut last_change = 0;
    for (k, &v) in values.iter().enumerate() {
        let n = interval(v);
        if k > 0 && n != interval(values[k - 1]) {
            last_change = k;
        }
        let inside = v - n as f64 * PI > HYSTERESIS && (n + 1) as f64 * PI - v > HYSTERESIS;
        if !inside {
            continue;
        }
        if let Some(previous) = settled {
            let passed: Vec<i64> =
                if n > previous { (previous + 1..=n).collect() } else { (n + 1..=previous).rev().collect() };
            crossings.extend(passed.into_iter().map(|multiple| AngleCrossing { step: last_change, multiple }));
        }
        settled = Some(n);
    }
    (crossings, settled.is_none())
}

fn degrees(multiple: i64) -> String {
    let deg = multiple * 180;
    if deg < 0 { format!("−{}°", -deg) } else { format!("{deg}°") }
}

/// A signed number with a real minus sign, for prose.
fn signed(text: String) -> String {
    match text.strip_prefix('-') {
        Some(rest) => format!("−{rest}"),
        None => text,
    }
}

/// Sentences on the watched angles of one run.
fn angle_sentences(robot: &Robot, run: &RunSeries) -> Vec<String> {
    let mut staying = Vec::new();
    let mut sentences = Vec::new();
    for angle in watched_angles(robot) {
        let values: Vec<f64> = run.q.iter().map(|q| angle.joints.iter().map(|&j| q[j]).sum()).collect();
        let (crossings, stays) = angle_crossings(&values);
        if stays {
            staying.push((angle.label, degrees((values[0] / PI).round() as i64)));
            continue;
        }
        if crossings.is_empty() {
            sentences.push(range_sentence(&angle.label, &values));
            continue;
        }
        let listed: Vec<String> = crossings
            .iter()
            .take(LISTED_CROSSINGS)
            .map(|c| format!("through {} at t = {} s (step {})", degrees(c.multiple), time(run.t_s[c.step]), c.step))
            .collect();
        let mut sentence = format!("{} passes {}", angle.label, join_and(&listed));
        if crossings.len() > LISTED_CROSSINGS {
            sentence.push_str(&format!(", {} times in all", crossings.len()));
        }
        sentences.push(sentence);
    }
    if let Some(((label, at), rest)) = staying.split_first() {
        let mut items = vec![format!("{label} stays at {at}")];
        items.extend(rest.iter().map(|(label, at)| format!("{label} at {at}")));
        sentences.insert(0, format!("{} (within 0.5°) throughout", join_and(&items)));
    }
    sentences
}

/// The sentence on an angle that passes no multiple of 180° by more than [`HYSTERESIS`]: its
/// range, and where it comes near a multiple if its range holds one.
fn range_sentence(label: &str, values: &[f64]) -> String {
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let range = |verb: &str| {
        format!("{label} {verb} {}° {} {}°", signed(figure(lo.to_degrees())), if verb == "stays between" { "and" } else { "to" }, signed(figure(hi.to_degrees())))
    };
    // A multiple just outside the range, within the hysteresis, is worth naming too.
    let first_multiple = ((lo - HYSTERESIS) / PI).ceil() as i64;
    if first_multiple as f64 * PI > hi + HYSTERESIS {
        return format!("{} without passing a multiple of 180°", range("stays between"));
    }
    let near = |v: f64| (v - first_multiple as f64 * PI).abs() <= HYSTERESIS;
    let place = if near(values[0]) {
        "it starts"
    } else if near(values[values.len() - 1]) {
        "it ends"
    } else {
        "it comes"
    };
    let turns = if place == "it comes" { " and turns back" } else { "" };
    format!("{} ({place} within 0.5° of {}{turns})", range("ranges from"), degrees(first_multiple))
}

/// `q5 elbow 6.018 deg past its max −200 deg (worst at step 594, t = 23.76 s)`.
fn violation_phrase(robot: &Robot, run: &RunSeries, v: &JointViolation, per_second: bool) -> String {
    let limits = &robot.joints[v.joint].limits;
    let limit = match (per_second, v.bound) {
        (true, super::Bound::Min) => -limits.velocity,
        (true, super::Bound::Max) => limits.velocity,
        (false, super::Bound::Min) => limits.min,
        (false, super::Bound::Max) => limits.max,
    };
    format!(
        "{} by up to {} past its {} {} (at step {}, t = {} s; {} beyond)",
        joint_label(robot, v.joint),
        joint_amount(robot, v.joint, v.worst, per_second),
        v.bound.name(),
        signed(joint_amount(robot, v.joint, limit, per_second)),
        v.worst_step,
        time(run.t_s[v.worst_step]),
        steps(v.steps)
    )
}

fn violation_sentence(robot: &Robot, run: &RunSeries, violations: &Violations, what: &str, per_second: bool) -> Option<String> {
    (!violations.joints.is_empty()).then(|| {
        let joints: Vec<String> = violations.joints.iter().map(|v| violation_phrase(robot, run, v, per_second)).collect();
        format!("It exceeds {what} limits at {}: {}.", steps(violations.steps), join_and(&joints))
    })
}

/// The sentence on the singular states the arm is near at record `step`, if any.
fn singular_sentence(robot: &Robot, run: &RunSeries, step: usize) -> Option<String> {
    let configuration = robot.configuration(&run.q[step]).ok()?;
    let near: Vec<String> = robot
        .singular_states(&configuration)?
        .iter()
        .filter(|check| check.near)
        .map(|check| {
            format!(
                "singular state {} ({}; axes within {}°, lines within {} {})",
                check.state.number(),
                check.state.description(),
                figure(check.angle_rad.to_degrees()),
                figure(check.distance),
                robot.length_unit.symbol()
            )
        })
        .collect();
    (!near.is_empty()).then(|| format!("There the arm is near the paper's {}.", join_and(&near)))
}

/// The paragraph on one run.
fn run_paragraph(robot: &Robot, run: &RunSeries, s: &RunSummary) -> String {
    let unit = robot.length_unit.symbol();
    let last = run.len() - 1;
    let mut out = Vec::new();
    if let Some(failure) = &run.failure {
        out.push(failure_sentence(failure, last));
    }
    let k = s.min_manipulability_step;
    out.push(match k {
        0 => format!(
            "w is smallest at the start, {} {unit}³, and ends at {} {unit}³ (mean {} {unit}³).",
            figure(s.min_manipulability),
            figure(s.end_manipulability),
            figure(s.mean_manipulability)
        ),
        _ if k == last => format!(
            "w falls from {} {unit}³ to its minimum {} {unit}³ at the end (step {k}, t = {} s; mean {} {unit}³).",
            figure(s.start_manipulability),
            figure(s.min_manipulability),
            time(run.t_s[k]),
            figure(s.mean_manipulability)
        ),
        _ => format!(
            "w starts at {} {unit}³, falls to {} {unit}³ at step {k} (t = {} s) and ends at {} {unit}³ (mean {} {unit}³).",
            figure(s.start_manipulability),
            figure(s.min_manipulability),
            time(run.t_s[k]),
            figure(s.end_manipulability),
            figure(s.mean_manipulability)
        ),
    });
    out.extend(singular_sentence(robot, run, k));
    let angles = angle_sentences(robot, run);
    if !angles.is_empty() {
        out.push(format!("Along the path, {}.", join_and(&angles)));
    }
    out.push(format!(
        "It follows the seam within {} {unit} and {} rad; the largest task velocity not achieved (the task residual) is {}.",
        figure(s.max_position_error),
        figure(s.max_orientation_error),
        figure(s.max_task_residual)
    ));
    out.extend(super::downhand::run_sentence(run, s));
    let position = violation_sentence(robot, run, &s.position_violations, "position", false);
    let rate = violation_sentence(robot, run, &s.rate_violations, "rate", true);
    if position.is_none() && rate.is_none() {
        out.push(format!(
            "It stays within every position and rate limit; its fastest joint, {}, runs at up to {} of its rate limit.",
            joint_label(robot, s.peak_rate_usage.joint),
            percent(s.peak_rate_usage.value)
        ));
    }
    out.extend(position);
    out.extend(rate);
    if let Some(&first) = s.fallback_steps.first() {
        let failures: Vec<String> = s.fallback_failures.iter().map(|(name, n)| format!("{name} at {}", steps(*n))).collect();
        out.push(format!(
            "The QP failed at {} ({}), first at step {first}; a fallback step was used there.",
            steps(s.fallback_steps.len()),
            join_and(&failures)
        ));
    }
    if let Some(&first) = s.acceleration_relaxed_steps.first() {
        out.push(format!(
            "An acceleration bound had to be dropped at {} (first at step {first}).",
            steps(s.acceleration_relaxed_steps.len())
        ));
    }
    if let Some(&first) = s.task_exceeds_rate_limit_steps.first() {
        out.push(format!(
            "At {} the task velocity alone needed more than a joint's rate limit (first at step {first}, t = {} s).",
            steps(s.task_exceeds_rate_limit_steps.len()),
            time(run.t_s[first])
        ));
    }
    if let Some(&first) = s.singular_steps.first() {
        out.push(format!(
            "The Jacobian was singular at {} (first at step {first}, t = {} s): the lost direction was {}.",
            steps(s.singular_steps.len()),
            time(run.t_s[first]),
            if run.controller.starts_with("qp") { "damped" } else { "dropped" }
        ));
    }
    if let Some(m) = &s.smoothing {
        let raw = s.duration;
        let stretch = if raw > 0.0 && m.duration > 1.5 * raw {
            format!(", {}× the raw duration", figure(m.duration / raw))
        } else {
            String::new()
        };
        let peak = s.peak_raw_acceleration_usage;
        let raw_change = if peak.value > 1.0 {
            format!(
                "the raw command changes {}'s rate up to {}× as fast as its acceleration limit allows",
                joint_label(robot, peak.joint),
                figure(peak.value)
            )
        } else {
            format!(
                "the raw command's rates change at most {} as fast as an acceleration limit allows ({})",
                percent(peak.value),
                joint_label(robot, peak.joint)
            )
        };
        out.push(format!(
            "Smoothing ({}) takes {} s, {} s longer than the raw {} s{stretch}; {raw_change}. The smoothed tool stays within {} {unit} of the raw tool path and {} {unit} of the seam, using at most {} of a rate limit, {} of an acceleration limit and {} of a jerk limit.",
            method_name(m.method),
            time(m.duration),
            time(m.added_duration),
            time(raw),
            figure(m.max_raw_path_deviation),
            figure(m.max_seam_deviation),
            percent(m.peak_velocity_usage.value),
            percent(m.peak_acceleration_usage.value),
            percent(m.peak_jerk_usage.value)
        ));
    }
    out.join(" ")
}

/// What made a run fail, and what the figures of a failed run cover.
fn failure_sentence(failure: &RunFailure, last: usize) -> String {
    let cause = if failure.cause.is_empty() { String::new() } else { format!(" Blocked {}.", failure.cause) };
    format!(
        "FAILED, {}.{cause} Everything below covers steps 0 to {last}, up to where it failed.",
        failure.reason
    )
}

/// `name value` pairs, ordered by `key` (ascending), joined.
fn ranked(runs: &[RunSeries], summaries: &[RunSummary], key: impl Fn(&RunSummary) -> f64, show: impl Fn(&RunSummary) -> String) -> String {
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| key(&summaries[a]).total_cmp(&key(&summaries[b])));
    let items: Vec<String> = order.iter().map(|&i| format!("{} {}", runs[i].controller, show(&summaries[i]))).collect();
    join_and(&items)
}

fn comparison_paragraph(robot: &Robot, runs: &[RunSeries], summaries: &[RunSummary]) -> String {
    if runs.len() < 2 {
        return String::new();
    }
    let unit = robot.length_unit.symbol();
    let mut out = Vec::new();
    let failed: Vec<String> = runs
        .iter()
        .filter_map(|run| {
            let failure = run.failure.as_ref()?;
            Some(format!("{} (at step {}, t = {} s)", run.controller, failure.step, time(failure.time)))
        })
        .collect();
    if !failed.is_empty() {
        out.push(format!(
            "Lost the seam: {}; its figures cover only the run up to there.",
            join_and(&failed)
        ));
    }
    out.push(format!(
        "Smallest manipulability along the path, lowest first: {} ({unit}³).",
        ranked(runs, summaries, |s| s.min_manipulability, |s| figure(s.min_manipulability))
    ));
    out.push(format!(
        "Mean manipulability: {} ({unit}³).",
        ranked(runs, summaries, |s| -s.mean_manipulability, |s| figure(s.mean_manipulability))
    ));
    let violating: Vec<String> = runs
        .iter()
        .zip(summaries)
        .filter(|(_, s)| s.violates_limits())
        .map(|(run, s)| {
            let mut kinds = Vec::new();
            if s.position_violations.steps > 0 {
                kinds.push(format!("position limits at {}", steps(s.position_violations.steps)));
            }
            if s.rate_violations.steps > 0 {
                kinds.push(format!("rate limits at {}", steps(s.rate_violations.steps)));
            }
            format!("{} ({})", run.controller, join_and(&kinds))
        })
        .collect();
    out.push(match violating.len() {
        0 => "No controller exceeds a position or rate limit.".to_string(),
        n if n == runs.len() => format!("Every controller exceeds a limit: {}.", join_and(&violating)),
        1 => format!("Only {} exceeds a limit.", violating[0]),
        _ => format!("Limits are exceeded by {}.", join_and(&violating)),
    });
    out.push(format!(
        "Largest position error, smallest first: {} ({unit}).",
        ranked(runs, summaries, |s| s.max_position_error, |s| figure(s.max_position_error))
    ));
    let flagged: Vec<String> = runs
        .iter()
        .zip(summaries)
        .filter(|(_, s)| {
            !s.fallback_steps.is_empty() || !s.acceleration_relaxed_steps.is_empty() || !s.singular_steps.is_empty()
        })
        .map(|(run, s)| {
            format!(
                "{} ({} with a QP fallback, {} with an acceleration bound dropped, {} with a singular Jacobian)",
                run.controller,
                steps(s.fallback_steps.len()),
                steps(s.acceleration_relaxed_steps.len()),
                steps(s.singular_steps.len())
            )
        })
        .collect();
    if !flagged.is_empty() {
        out.push(format!("Flagged steps: {}.", join_and(&flagged)));
    }
    out.extend(super::downhand::comparison_sentence(runs, summaries));
    if summaries.iter().all(|s| s.smoothing.is_some()) {
        let added = |s: &RunSummary| s.smoothing.as_ref().map_or(0.0, |m| m.added_duration);
        out.push(format!(
            "Smoothing adds, least first: {} (s).",
            ranked(runs, summaries, added, |s| format!("+{}", time(added(s))))
        ));
    }
    out.join(" ")
}

fn timing_paragraph(runs: &[RunSeries], summaries: &[RunSummary]) -> String {
    let figures = |value: fn(&RunSummary) -> f64| {
        let items: Vec<String> =
            runs.iter().zip(summaries).map(|(run, s)| format!("{} {}", run.controller, figure(value(s)))).collect();
        join_and(&items)
    };
    format!(
        "Timing (wall time of the controller's step on the machine that made this report; it differs from run to run): median {} µs; 99th percentile {} µs; largest {} µs.",
        figures(|s| s.solve_us_median),
        figures(|s| s.solve_us_p99),
        figures(|s| s.solve_us_max)
    )
}

impl Narrative {
    /// The paragraphs for `input`, whose runs have `summaries`.
    pub(super) fn new(input: &ReportInput<'_>, summaries: &[RunSummary]) -> Self {
        let robot = input.robot;
        Self {
            runs: input.runs.iter().zip(summaries).map(|(run, s)| run_paragraph(robot, run, s)).collect(),
            comparison: comparison_paragraph(robot, &input.runs, summaries),
            timing: timing_paragraph(&input.runs, summaries),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg(values: &[f64]) -> Vec<f64> {
        values.iter().map(|v| v.to_radians()).collect()
    }

    #[test]
    fn round_off_around_zero_is_not_a_crossing() {
        let values = [0.0, 1e-13, -2e-13, 3e-12, -1e-12];
        assert_eq!(angle_crossings(&values), (Vec::new(), true));
    }

    #[test]
    fn a_pass_through_zero_is_dated_at_the_first_record_on_the_new_side() {
        let values = deg(&[-3.0, -1.0, -0.2, 0.1, -0.1, 0.3, 0.8, 2.0]);
        let (crossings, stays) = angle_crossings(&values);
        assert!(!stays);
        assert_eq!(crossings, [AngleCrossing { step: 5, multiple: 0 }]);
    }

    #[test]
    fn passes_through_180_and_back_are_both_counted() {
        let values = deg(&[170.0, 179.0, 181.0, 190.0, 185.0, 179.0, 170.0]);
        let (crossings, _) = angle_crossings(&values);
        assert_eq!(crossings, [AngleCrossing { step: 2, multiple: 1 }, AngleCrossing { step: 5, multiple: 1 }]);
    }

    #[test]
    fn the_paper_robot_watches_the_tilt_the_waist_and_the_wrist_sum() {
        let robot = crate::Problem::builtin_default().unwrap().robot;
        let labels: Vec<String> = watched_angles(&robot).into_iter().map(|a| a.label).collect();
        assert_eq!(labels, ["q2 tilt", "q3 waist", "q4+q5+q6"]);
    }
}
