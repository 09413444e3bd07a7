//! How the report writes numbers, joints and steps, the same in Markdown and HTML.

use crate::kinematics::JointKind;
use crate::robot::Robot;
use crate::smoothing::SmoothingMethod;

/// `value` with `digits` significant digits: plain for magnitudes from 0.001 to 99 999,
/// otherwise `1.234e-5`. Both forms parse back as `f64`.
pub(super) fn significant(value: f64, digits: usize) -> String {
    if value == 0.0 {
        return "0".to_string();
    }
    let mut magnitude = value.abs().log10().floor() as i32;
    // Rounding to `digits` may carry into the next power of ten (99.996 → 100.0).
    let scale = 10f64.powi(digits as i32 - 1 - magnitude);
    if (value.abs() * scale).round() >= 10f64.powi(digits as i32) {
        magnitude += 1;
    }
    if !(-3..5).contains(&magnitude) {
        return format!("{value:.prec$e}", prec = digits.saturating_sub(1));
    }
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    format!("{value:.decimals$}")
}

/// Significant digits of the report's figures.
pub(super) const DIGITS: usize = 4;

/// A figure with [`DIGITS`] significant digits.
pub(super) fn figure(value: f64) -> String {
    significant(value, DIGITS)
}

/// A time (s), rounded to the microsecond and written in its shortest form (`13.68`).
pub(super) fn time(t: f64) -> String {
    let rounded = (t * 1e6).round() / 1e6;
    if rounded == 0.0 { "0".to_string() } else { rounded.to_string() }
}

/// A fraction as a percentage with [`DIGITS`] significant digits (`75.12 %`).
pub(super) fn percent(fraction: f64) -> String {
    format!("{} %", figure(100.0 * fraction))
}

/// `q5 elbow`: the joint's number (1-based) and name.
pub(super) fn joint_label(robot: &Robot, joint: usize) -> String {
    format!("q{} {}", joint + 1, robot.joints[joint].name)
}

/// The unit joint amounts are shown in: `deg` for revolute joints (converted from rad), the
/// length unit for prismatic ones; `per_second` appends `/s`.
pub(super) fn joint_unit(robot: &Robot, joint: usize, per_second: bool) -> String {
    let unit = match robot.joints[joint].kind {
        JointKind::Revolute => "deg",
        JointKind::Prismatic => robot.length_unit.symbol(),
    };
    if per_second { format!("{unit}/s") } else { unit.to_string() }
}

/// A joint amount (rad / length unit, or per s) in the unit of [`joint_unit`], without the unit.
pub(super) fn joint_value(robot: &Robot, joint: usize, value: f64) -> f64 {
    match robot.joints[joint].kind {
        JointKind::Revolute => value.to_degrees(),
        JointKind::Prismatic => value,
    }
}

/// A joint amount with its unit: `6.018 deg`, `1.5 deg/s`, `0.25 in`.
pub(super) fn joint_amount(robot: &Robot, joint: usize, value: f64, per_second: bool) -> String {
    format!("{} {}", figure(joint_value(robot, joint, value)), joint_unit(robot, joint, per_second))
}

/// Ascending steps as ranges: `3, 7–9, 12`; at most `max_ranges` ranges, then `…`.
pub(super) fn step_ranges(steps: &[usize], max_ranges: usize) -> String {
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    for &step in steps {
        match ranges.last_mut() {
            Some((_, end)) if *end + 1 == step => *end = step,
            _ => ranges.push((step, step)),
        }
    }
    let mut parts: Vec<String> = ranges
        .iter()
        .take(max_ranges)
        .map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}–{b}") })
        .collect();
    if ranges.len() > max_ranges {
        parts.push(format!("… ({} ranges in all)", ranges.len()));
    }
    parts.join(", ")
}

/// `1 step` or `n steps`.
pub(super) fn steps(n: usize) -> String {
    if n == 1 { "1 step".to_string() } else { format!("{n} steps") }
}

/// `a`, `a and b`, `a, b and c`.
pub(super) fn join_and(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [only] => only.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

/// The name of a smoothing method as the report writes it.
pub(super) fn method_name(method: SmoothingMethod) -> &'static str {
    match method {
        SmoothingMethod::TimeScaling => "time scaling",
        SmoothingMethod::Tracking => "tracking",
    }
}

/// Escapes text for a Markdown table cell or paragraph: `\` and `|` (which would end a cell).
pub(super) fn markdown_escape(text: &str) -> String {
    text.replace('\\', "\\\\").replace('|', "\\|")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_keep_four_significant_digits_and_parse_back() {
        for (value, text) in
            [(0.718_46, "0.7185"), (649.26, "649.3"), (1.619e-5, "1.619e-5"), (12_345.6, "12346"), (123_456.0, "1.235e5")]
        {
            assert_eq!(figure(value), text);
            let back: f64 = text.parse().unwrap();
            assert!((back - value).abs() <= 5e-4 * value.abs());
        }
        assert_eq!(figure(-0.5), "-0.5000");
        assert_eq!(figure(99.999_99), "100.0");
        assert_eq!(figure(9.999_9e-5), "1.000e-4");
    }

    #[test]
    fn steps_are_grouped_into_ranges() {
        assert_eq!(step_ranges(&[3, 7, 8, 9, 12], 5), "3, 7–9, 12");
        assert_eq!(step_ranges(&[1, 3, 5], 2), "1, 3, … (3 ranges in all)");
        assert_eq!(step_ranges(&[], 2), "");
    }

    #[test]
    fn times_are_short() {
        assert_eq!(time(13.680000000000001), "13.68");
        assert_eq!(time(0.0), "0");
        assert_eq!(time(236.44), "236.44");
    }
}
