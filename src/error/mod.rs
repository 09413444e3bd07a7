//! The crate's error type, at the bottom of the house: it and its payloads ([`reach`],
//! [`smoothing`], [`tracking`]) are plain data and import nothing above them.
//!
//! Errors are for misuse and bad input: a malformed problem file, a joint vector of the wrong
//! length, an unreachable pose. A solver that stops early is *not* an error; its outcome is a
//! status carried beside the result.

pub mod reach;
pub mod smoothing;
pub mod tracking;

use std::path::PathBuf;

/// Everything that can go wrong in the library, with the field or step that caused it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {action}", path = path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What was being done ("cannot read", "cannot write", ...).
        action: &'static str,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },

    /// A problem file is not valid TOML, or does not match the schema
    /// (unknown key, wrong type, missing field).
    #[error("{file}: {field}{at}: {message}", at = line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    Parse {
        /// The file name as given by the user, or `<built-in ...>`.
        file: String,
        /// Dotted path of the offending field (`robot.joints[2].limits`), or `<document>`.
        field: String,
        /// 1-based line of the error, when known.
        line: Option<usize>,
        /// What is wrong, on one line.
        message: String,
    },

    /// A problem file parsed, but a value is inconsistent or out of range.
    #[error("{file}: {field}: {reason}")]
    InvalidField {
        /// The file name as given by the user, or `<built-in ...>`.
        file: String,
        /// Dotted path of the offending field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },

    /// A vector has the wrong number of entries.
    #[error("{what} has {input} values, but {required} are required")]
    SizeMismatch {
        /// What the vector is ("joint vector", "pose").
        what: &'static str,
        /// The number of values given.
        input: usize,
        /// The number of values required.
        required: usize,
    },

    /// A command-line or batch value could not be understood.
    #[error("{what}: {reason}")]
    InvalidInput {
        /// Which argument, line or column.
        what: String,
        /// What is wrong with it.
        reason: String,
    },

    /// The closed-form inverse kinematics does not apply to a chain (its structure differs
    /// from the paper's robot–positioner chain).
    #[error("the closed-form inverse kinematics does not apply to this chain: {reason}")]
    ClosedFormNotApplicable {
        /// Which row or parameter differs, on one line.
        reason: String,
    },

    /// A tool pose cannot be reached; says by how much.
    #[error("{0}")]
    Unreachable(reach::OutOfReach),

    /// Inverse kinematics found solutions, but none fits the joint limits, even after shifting
    /// revolute joints by multiples of 2π.
    #[error("none of the {solutions} inverse-kinematics solutions fits the joint limits; the closest misses {closest}")]
    NoSolutionWithinLimits {
        /// How many solutions were tried.
        solutions: usize,
        /// The closest miss: joint name and by how much, with its unit.
        closest: String,
    },

    /// A computed value is NaN or infinite; nothing is written for the run.
    #[error("step {step}: {what} is not finite")]
    NonFinite {
        /// The control step at which it happened (0-based).
        step: usize,
        /// Which quantity ("qd of joint 3", "manipulability").
        what: String,
    },

    /// The QP solver could not be set up (bad settings or data shape); a failed *solve* is a
    /// step status, not this error.
    #[error("QP solver setup: {reason}")]
    SolverSetup {
        /// The solver's message.
        reason: String,
    },

    /// Smoothing a raw trajectory failed at a step.
    #[error("smoothing, {step}: {reason}")]
    Smoothing {
        /// Where: setup, a raw sample or an output sample.
        step: smoothing::SmoothingStep,
        /// Why.
        reason: smoothing::SmoothingFailure,
    },

    /// One controller's run of a problem failed at a step, or while smoothing; names the file
    /// and the controller, the inner error says where and why.
    #[error("{file}: {controller}: {error}")]
    Run {
        /// The problem file, as named in messages.
        file: String,
        /// The name of the controller that was running (`qp`).
        controller: &'static str,
        /// What went wrong.
        error: Box<Error>,
    },

    /// The tool strayed from the seam by more than the seam's tracking bound.
    #[error("{0}")]
    OffSeam(tracking::TrackingLoss),

    /// Writing to an output stream (not a named file) failed.
    #[error("cannot write {what}")]
    Write {
        /// What was being written ("smoothed CSV").
        what: &'static str,
        /// The reason.
        #[source]
        source: std::io::Error,
    },
}

/// How one controller's run failed part-way, as a comparison reports it (plain data: the run
/// itself is kept up to the failing step).
#[derive(Debug, Clone, PartialEq)]
pub struct RunFailure {
    /// The failing control step, the last one kept.
    pub step: usize,
    /// Its time (s).
    pub time: f64,
    /// What failed, on one line ("step 342 (t = 13.680 s): the tool point is … off the seam …").
    pub reason: String,
    /// What blocked the controller at that step, on one line (joints at position or rate
    /// limits, σ_min and the singular state, reach); empty when not diagnosed.
    pub cause: String,
}

impl RunFailure {
    /// The report's view of `error`, the failure of a run whose last kept step is `step` at
    /// `time` s.
    pub fn of(error: &Error, step: usize, time: f64) -> Self {
        let inner = match error {
            Error::Run { error, .. } => error.as_ref(),
            other => other,
        };
        match inner {
            Error::OffSeam(loss) => Self { step, time, reason: loss.summary(), cause: loss.cause.to_string() },
            other => Self { step, time, reason: other.to_string(), cause: String::new() },
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
