//! The figures that decide between controllers, computed from one run. This is the one place
//! they are computed: the console summary, `report.md` and `report.html` all print these.

use super::RunSeries;
use crate::robot::Robot;
use crate::smoothing::SmoothingMethod;

pub use crate::robot::{Bound, JointViolation, LIMIT_TOLERANCE, Violations};

/// The largest of a per-joint figure, and which joint has it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointPeak {
    /// The joint (0-based).
    pub joint: usize,
    /// The value (a fraction of the limit for usages).
    pub value: f64,
}

impl JointPeak {
    fn of(values: impl IntoIterator<Item = f64>) -> Self {
        values.into_iter().enumerate().fold(Self::default(), |peak, (joint, value)| {
            if value > peak.value { Self { joint, value } } else { peak }
        })
    }
}

/// What smoothing cost, from [`super::SmoothedSeries::metrics`].
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothingSummary {
    /// How it was smoothed.
    pub method: SmoothingMethod,
    /// Number of samples.
    pub samples: usize,
    /// Time between samples (s); 0 for a single sample.
    pub output_period: f64,
    /// Duration of the smoothed trajectory (s).
    pub duration: f64,
    /// How much longer than the raw trajectory it takes (s).
    pub added_duration: f64,
    /// Largest distance of the smoothed tool point from the seam (length unit).
    pub max_seam_deviation: f64,
    /// Largest distance of the smoothed tool point from the raw tool path (length unit).
    pub max_raw_path_deviation: f64,
    /// Largest tool rotation away from the raw tool frame at the same path point (rad).
    pub max_orientation_deviation: f64,
    /// Peak |rate| / velocity limit, over joints.
    pub peak_velocity_usage: JointPeak,
    /// Peak |acceleration| / acceleration limit, over joints.
    pub peak_acceleration_usage: JointPeak,
    /// Peak |jerk| / jerk limit, over joints (jerk as the mean over each output period).
    pub peak_jerk_usage: JointPeak,
}

/// Figures of one run (units as in [`RunSeries`]; "steps" are record indices).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Number of control steps (records with a command of their own).
    pub steps: usize,
    /// Time from the first to the last record (s).
    pub duration: f64,
    /// Smallest manipulability (length³).
    pub min_manipulability: f64,
    /// Record of the smallest manipulability (first one when tied).
    pub min_manipulability_step: usize,
    /// Mean manipulability over the records (length³).
    pub mean_manipulability: f64,
    /// Manipulability at the first and at the last record (length³).
    pub start_manipulability: f64,
    /// See [`Self::start_manipulability`].
    pub end_manipulability: f64,
    /// Smallest σ_min of the Jacobian, and its record.
    pub min_sigma_min: f64,
    /// See [`Self::min_sigma_min`].
    pub min_sigma_min_step: usize,
    /// Largest tool-point position error (length unit).
    pub max_position_error: f64,
    /// Largest tool orientation error (rad).
    pub max_orientation_error: f64,
    /// Largest task velocity not achieved, `‖v − J qd‖`.
    pub max_task_residual: f64,
    /// Joint position limit violations (rad / length unit), beyond [`LIMIT_TOLERANCE`].
    pub position_violations: Violations,
    /// Joint rate limit violations (rad/s / length unit per s), beyond [`LIMIT_TOLERANCE`].
    pub rate_violations: Violations,
    /// Largest `|qd_j| / velocity limit_j` over records and joints; above 1 is a violation.
    pub peak_rate_usage: JointPeak,
    /// Largest `|qd_j,k − qd_j,k−1| / (t_k − t_k−1) / acceleration limit_j` between consecutive
    /// control steps: how much faster than its acceleration limit the raw command changes,
    /// which is what smoothing has to slow down for.
    pub peak_raw_acceleration_usage: JointPeak,
    /// Records whose solver failed and used a fallback step.
    pub fallback_steps: Vec<usize>,
    /// The failures behind [`Self::fallback_steps`] and how often each occurred, in order of
    /// first occurrence.
    pub fallback_failures: Vec<(&'static str, usize)>,
    /// Records that dropped an acceleration bound.
    pub acceleration_relaxed_steps: Vec<usize>,
    /// Records whose task velocity alone needed more than a rate limit.
    pub task_exceeds_rate_limit_steps: Vec<usize>,
    /// Records whose Jacobian was singular.
    pub singular_steps: Vec<usize>,
    /// Median per-step solve time over the control steps (µs, nearest rank).
    pub solve_us_median: f64,
    /// 99th percentile (nearest rank) of the per-step solve time (µs).
    pub solve_us_p99: f64,
    /// Largest per-step solve time (µs).
    pub solve_us_max: f64,
    /// What smoothing cost, when the run was smoothed.
    pub smoothing: Option<SmoothingSummary>,
    /// The torch's angle to gravity against the `[downhand]` bound, when the run has one.
    pub downhand: Option<super::DownhandSummary>,
}

/// The first index of the smallest value, and the value; `(0, +∞)` when empty.
fn argmin(values: &[f64]) -> (usize, f64) {
    values.iter().copied().enumerate().fold((0, f64::INFINITY), |best, (i, v)| if v < best.1 { (i, v) } else { best })
}

fn largest(values: &[f64]) -> f64 {
    values.iter().copied().fold(0.0, f64::max)
}

impl RunSummary {
    /// The figures of `run` on `robot`; `run` must be valid (as checked by
    /// [`super::ReportInput::validate`]), in particular non-empty.
    pub fn of(run: &RunSeries, robot: &Robot) -> Self {
        let dof = robot.dof();
        let limits = |j: usize| &robot.joints[j].limits;
        let (min_manipulability_step, min_manipulability) = argmin(&run.manipulability);
        let (min_sigma_min_step, min_sigma_min) = argmin(&run.sigma_min);

        let (position_violations, rate_violations) =
            robot.limit_violations(run.q.iter().zip(&run.qd).map(|(q, qd)| (q.as_slice(), qd.as_slice())));
        let peak_rate_usage = JointPeak::of(
            (0..dof).map(|j| run.qd.iter().map(|qd| qd[j].abs() / limits(j).velocity).fold(0.0, f64::max)),
        );
        let peak_raw_acceleration_usage = JointPeak::of((0..dof).map(|j| {
            (1..run.len())
                .filter(|&k| run.flags[k].is_some() && run.flags[k - 1].is_some())
                .map(|k| {
                    let change = (run.qd[k][j] - run.qd[k - 1][j]).abs() / (run.t_s[k] - run.t_s[k - 1]);
                    change / limits(j).acceleration
                })
                .fold(0.0, f64::max)
        }));

        let steps_where = |flagged: fn(&super::StepFlags) -> bool| -> Vec<usize> {
            run.flags.iter().enumerate().filter(|(_, f)| f.as_ref().is_some_and(flagged)).map(|(k, _)| k).collect()
        };
        let mut fallback_failures: Vec<(&'static str, usize)> = Vec::new();
        for failure in run.flags.iter().flatten().filter_map(|f| f.fallback) {
            match fallback_failures.iter_mut().find(|(name, _)| *name == failure) {
                Some((_, count)) => *count += 1,
                None => fallback_failures.push((failure, 1)),
            }
        }

        let mut solve = run.commanded_solve_us();
        solve.sort_by(f64::total_cmp);
        Self {
            steps: run.flags.iter().filter(|f| f.is_some()).count(),
            duration: run.t_s[run.len() - 1] - run.t_s[0],
            min_manipulability,
            min_manipulability_step,
            mean_manipulability: run.manipulability.iter().sum::<f64>() / run.len().max(1) as f64,
            start_manipulability: run.manipulability[0],
            end_manipulability: run.manipulability[run.len() - 1],
            min_sigma_min,
            min_sigma_min_step,
            max_position_error: largest(&run.position_error),
            max_orientation_error: largest(&run.orientation_error),
            max_task_residual: largest(&run.task_residual),
            position_violations,
            rate_violations,
            peak_rate_usage,
            peak_raw_acceleration_usage,
            fallback_steps: steps_where(|f| f.fallback.is_some()),
            fallback_failures,
            acceleration_relaxed_steps: steps_where(|f| f.acceleration_relaxed),
            task_exceeds_rate_limit_steps: steps_where(|f| f.task_exceeds_rate_limit),
            singular_steps: steps_where(|f| f.singular),
            solve_us_median: nearest_rank_percentile(&solve, 50.0),
            solve_us_p99: nearest_rank_percentile(&solve, 99.0),
            solve_us_max: solve.last().copied().unwrap_or(0.0),
            smoothing: run.smoothed.as_ref().map(SmoothingSummary::of),
            downhand: run.downhand.as_ref().map(super::DownhandSummary::of),
        }
    }

    /// Whether any position or rate limit was exceeded.
    pub fn violates_limits(&self) -> bool {
        self.position_violations.steps + self.rate_violations.steps > 0
    }
}

impl SmoothingSummary {
    fn of(smoothed: &super::SmoothedSeries) -> Self {
        let m = &smoothed.metrics;
        let t = &smoothed.joints.t_s;
        Self {
            method: smoothed.method,
            samples: t.len(),
            output_period: if t.len() > 1 { t[1] - t[0] } else { 0.0 },
            duration: m.smoothed_duration,
            added_duration: m.added_duration,
            max_seam_deviation: m.max_seam_deviation,
            max_raw_path_deviation: m.max_raw_path_deviation,
            max_orientation_deviation: m.max_orientation_deviation,
            peak_velocity_usage: JointPeak::of(m.limit_usage.velocity.iter().copied()),
            peak_acceleration_usage: JointPeak::of(m.limit_usage.acceleration.iter().copied()),
            peak_jerk_usage: JointPeak::of(m.limit_usage.jerk.iter().copied()),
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
