//! The figures that decide between controllers, computed from one run.

use super::RunSeries;
use crate::robot::Robot;

/// Figures of one run (units as in [`RunSeries`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Smallest manipulability (length³).
    pub min_manipulability: f64,
    /// Step of the smallest manipulability (first one when tied).
    pub min_manipulability_step: usize,
    /// Mean manipulability over the steps (length³).
    pub mean_manipulability: f64,
    /// Largest tool-point position error (length unit).
    pub max_pos_err: f64,
    /// Number of steps at which some joint is outside its position limits.
    pub position_violation_steps: usize,
    /// The worst position-limit excess `(joint index, amount)` (rad / length unit), if any.
    pub worst_position_violation: Option<(usize, f64)>,
    /// Largest `|qd_j| / velocity limit_j` over steps and joints, with that joint's index; a
    /// value above 1 is a rate-limit violation.
    pub peak_rate_usage: (usize, f64),
    /// Median per-step solve time (µs).
    pub solve_us_median: f64,
    /// 99th percentile (nearest rank) of the per-step solve time (µs).
    pub solve_us_p99: f64,
    /// Largest per-step solve time (µs).
    pub solve_us_max: f64,
}

impl RunSummary {
    /// The figures of `run` on `robot`; `run` must be valid (as checked by
    /// [`super::ReportInput::validate`]), in particular non-empty.
    pub fn of(run: &RunSeries, robot: &Robot) -> Self {
        let (min_manipulability_step, min_manipulability) = run
            .manipulability
            .iter()
            .copied()
            .enumerate()
            .fold((0, f64::INFINITY), |best, (i, w)| if w < best.1 { (i, w) } else { best });
        let mean_manipulability = run.manipulability.iter().sum::<f64>() / run.len().max(1) as f64;
        let max_pos_err = run.pos_err.iter().copied().fold(0.0, f64::max);

        let mut position_violation_steps = 0;
        let mut worst_position_violation: Option<(usize, f64)> = None;
        for q in &run.q {
            let violations = robot.position_limit_violations(q);
            position_violation_steps += usize::from(!violations.is_empty());
            for (joint, amount) in violations {
                if worst_position_violation.is_none_or(|(_, worst)| amount > worst) {
                    worst_position_violation = Some((joint, amount));
                }
            }
        }

        let mut peak_rate_usage = (0, 0.0);
        for qd in &run.qd {
            for (j, (rate, joint)) in qd.iter().zip(&robot.joints).enumerate() {
                let usage = rate.abs() / joint.limits.velocity;
                if usage > peak_rate_usage.1 {
                    peak_rate_usage = (j, usage);
                }
            }
        }

        let mut solve = run.solve_us.clone();
        solve.sort_by(f64::total_cmp);
        Self {
            min_manipulability,
            min_manipulability_step,
            mean_manipulability,
            max_pos_err,
            position_violation_steps,
            worst_position_violation,
            peak_rate_usage,
            solve_us_median: nearest_rank_percentile(&solve, 50.0),
            solve_us_p99: nearest_rank_percentile(&solve, 99.0),
            solve_us_max: solve.last().copied().unwrap_or(0.0),
        }
    }
}

/// The `percent`-th percentile of ascending `sorted` values by the nearest-rank rule: the
/// smallest value with at least `percent` % of the values at or below it; 0 when empty.
pub fn nearest_rank_percentile(sorted: &[f64], percent: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (percent / 100.0 * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}
