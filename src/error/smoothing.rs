//! Where and why smoothing failed, and every Ruckig result code mapped to a typed outcome.

use std::fmt;

use ruckig::Result as RuckigResult;

/// The step at which smoothing failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SmoothingStep {
    /// Before any sample: the limits or the settings.
    Setup,
    /// Raw sample `k` (0-based) of the input trajectory.
    Raw(usize),
    /// Output sample `i` (0-based) of the smoothed trajectory, at `t = i · output_period`.
    Output(usize),
}

impl fmt::Display for SmoothingStep {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Setup => f.write_str("setup"),
            Self::Raw(k) => write!(f, "raw sample {k}"),
            Self::Output(i) => write!(f, "output sample {i}"),
        }
    }
}

/// Which of a joint's derivative limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitKind {
    /// Rate (rad/s).
    Velocity,
    /// Acceleration (rad/s²).
    Acceleration,
    /// Jerk (rad/s³).
    Jerk,
}

impl LimitKind {
    /// `velocity`, `acceleration` or `jerk`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Velocity => "velocity",
            Self::Acceleration => "acceleration",
            Self::Jerk => "jerk",
        }
    }
}

/// A failure that Ruckig reported, one variant per error code of `ruckig::Result`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RuckigFailure {
    /// `ErrorInvalidInput` (-100): a NaN, a negative limit, or a target state outside the
    /// limits (a target velocity a rounding error above `max_velocity` is enough).
    #[error("Ruckig rejected the input as invalid (code -100)")]
    InvalidInput,
    /// `ErrorTrajectoryDuration` (-101): the trajectory would last longer than 7600 s.
    #[error("Ruckig's trajectory would exceed its maximal duration of 7600 s (code -101)")]
    TrajectoryDuration,
    /// `ErrorPositionalLimits` (-102): the trajectory leaves the position limits.
    #[error("Ruckig's trajectory exceeds the position limits (code -102)")]
    PositionalLimits,
    /// `ErrorZeroLimits` (-104): a zero acceleration or jerk limit leaves no profile.
    #[error("Ruckig found no profile because of a zero limit (code -104)")]
    ZeroLimits,
    /// `ErrorExecutionTimeCalculation` (-110): no time-optimal profile was found.
    #[error("Ruckig failed to compute the execution time (code -110)")]
    ExecutionTimeCalculation,
    /// `ErrorSynchronizationCalculation` (-111): the joints could not be synchronised.
    #[error("Ruckig failed to synchronise the joints (code -111)")]
    SynchronizationCalculation,
    /// `Error` (-1) or a code this crate does not know.
    #[error("Ruckig reported an unspecified error (code -1)")]
    Unspecified,
}

/// What an online Ruckig `update` reported when it did not fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RuckigProgress {
    /// `Working`: the target state has not been reached yet.
    Working,
    /// `Finished`: the target state has been reached.
    Finished,
}

/// Maps the result of an online `Ruckig::update` to progress or a typed failure.
///
/// Offline `Ruckig::calculate` reports `Working` (not `Finished`) on success; this mapping
/// treats both as non-failures.
pub fn ruckig_outcome(result: RuckigResult) -> Result<RuckigProgress, RuckigFailure> {
    match result {
        RuckigResult::Working => Ok(RuckigProgress::Working),
        RuckigResult::Finished => Ok(RuckigProgress::Finished),
        RuckigResult::ErrorInvalidInput => Err(RuckigFailure::InvalidInput),
        RuckigResult::ErrorTrajectoryDuration => Err(RuckigFailure::TrajectoryDuration),
        RuckigResult::ErrorPositionalLimits => Err(RuckigFailure::PositionalLimits),
        RuckigResult::ErrorZeroLimits => Err(RuckigFailure::ZeroLimits),
        RuckigResult::ErrorExecutionTimeCalculation => Err(RuckigFailure::ExecutionTimeCalculation),
        RuckigResult::ErrorSynchronizationCalculation => Err(RuckigFailure::SynchronizationCalculation),
        RuckigResult::Error => Err(RuckigFailure::Unspecified),
    }
}

/// Why smoothing failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SmoothingFailure {
    /// The raw trajectory has no samples.
    #[error("the raw trajectory is empty")]
    EmptyTrajectory,
    /// The number of joint limits is not a chain size this crate supports.
    #[error("{joints} joint limits given; 1 to {max} are supported")]
    JointCount {
        /// Joints given.
        joints: usize,
        /// [`crate::MAX_JOINTS`].
        max: usize,
    },
    /// A raw joint value is NaN or infinite.
    #[error("q{joint_number} is not finite ({value})", joint_number = joint + 1)]
    NonFinitePosition {
        /// 0-based joint index.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// A velocity, acceleration or jerk limit is zero, negative or not finite.
    #[error("q{joint_number} {kind} limit {value} must be positive and finite", joint_number = joint + 1, kind = kind.name())]
    InvalidLimit {
        /// 0-based joint index.
        joint: usize,
        /// Which limit.
        kind: LimitKind,
        /// The value (rad/s, rad/s², rad/s³).
        value: f64,
    },
    /// A setting or the raw sample period cannot be used (see
    /// [`crate::smoothing::SmootherSettings::check`]).
    #[error("{field} = {value}: {reason}")]
    InvalidSetting {
        /// The setting (`output_period`, `raw_period`, `max_duration`).
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it cannot be used.
        reason: String,
    },
    /// Ruckig reported an error.
    #[error("{0}")]
    Ruckig(RuckigFailure),
    /// The smoothed trajectory would last longer than `max_duration`.
    #[error("the smoothed trajectory would last longer than {max_duration} s")]
    TooLong {
        /// The setting (s).
        max_duration: f64,
    },
    /// Even the most cautious time scaling left a joint above a limit (a numerical failure).
    #[error("q{joint_number} {kind} {value} exceeds its limit {limit}", joint_number = joint + 1, kind = kind.name())]
    LimitExceeded {
        /// 0-based joint index.
        joint: usize,
        /// Which limit.
        kind: LimitKind,
        /// The value reached (rad/s, rad/s², rad/s³).
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// Even the most cautious time scaling moved back along the path: the raw time of a
    /// sample's point of the path is below the previous sample's (a numerical failure; the
    /// profile is built so that it never happens).
    #[error("the path goes back from raw time {previous} s to {path_time} s (the tool would move back along the seam)")]
    PathReverses {
        /// The previous sample's raw time (s).
        previous: f64,
        /// This sample's raw time (s).
        path_time: f64,
    },
}
