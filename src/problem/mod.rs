//! Problem files: TOML text → serde spec → validated [`Problem`].
//!
//! A problem file holds the robot (inline as `[robot]`, or `robot_file = "..."` relative to the
//! problem file) and, for the commands that need them, the seam and the controller settings.
//! Angles in files are in degrees, lengths in the robot's declared `length_unit`; inside the
//! library angles are in radians.

mod builtin;
mod controller_spec;
mod downhand_spec;
mod limits_spec;
mod map_spec;
mod parse;
mod robot_spec;
mod seam_spec;
mod smoothing_spec;
mod start_spec;

use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use builtin::{BUILTIN_FILES, DEFAULT_PROBLEM, DEFAULT_RUN_PROBLEM, builtin_file};
pub use robot_spec::{JointSpec, LimitSpec, RobotSpec, ToolSpec};
pub use downhand_spec::{DownhandReachSpec, DownhandSpec};
pub use limits_spec::LimitsSpec;
pub use parse::{MAX_INPUT_BYTES, read_input_file};
pub use map_spec::{MapFileSpec, MapProblem};
pub use seam_spec::SeamSpec;
pub use start_spec::{StartRule, StartSpec, TiltSpec};

use crate::controller::qp::DOWNHAND_NEEDS_CLARABEL;
use crate::controller::{ControllerSettings, QpSolverKind};
use crate::error::{Error, Result};
use crate::kinematics::{Configuration, JointKind, JointVector};
use crate::robot::Robot;
use crate::run_problem::RunProblem;
use crate::seam::Seam;
use crate::smoothing::SmootherSettings;
use parse::{Checker, parse_toml};

/// Where a problem file came from: a path on disk or a file compiled into the binary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A file on disk.
    File(PathBuf),
    /// One of [`BUILTIN_FILES`], by name.
    Builtin(&'static str),
}

impl Origin {
    /// The name used in messages: the path as given, or `<built-in NAME>`.
    pub fn display_name(&self) -> String {
        match self {
            Self::File(path) => path.display().to_string(),
            Self::Builtin(name) => format!("<built-in {name}>"),
        }
    }

    /// The file's name without its directory (`paper_example1.toml`), or the built-in name.
    pub fn file_name(&self) -> String {
        match self {
            Self::File(path) => path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned()),
            Self::Builtin(name) => (*name).to_string(),
        }
    }

    /// Reads the file's text (at most [`MAX_INPUT_BYTES`]).
    fn read(&self) -> Result<String> {
        match self {
            Self::File(path) => read_input_file(path),
            Self::Builtin(name) => Ok(builtin_file(name).unwrap_or_default().to_string()),
        }
    }

    /// The origin of a file named `relative` beside this one.
    fn sibling(&self, relative: &str, check: Checker<'_>, field: &str) -> Result<Origin> {
        match self {
            Self::File(path) => {
                let dir = path.parent().unwrap_or_else(|| Path::new(""));
                Ok(Self::File(dir.join(relative)))
            }
            Self::Builtin(_) => BUILTIN_FILES
                .iter()
                .find(|(name, _)| *name == relative)
                .map(|(name, _)| Self::Builtin(name))
                .ok_or_else(|| check.error(field, format!("no built-in file named `{relative}`"))),
        }
    }
}

/// The whole problem file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemSpec {
    /// The robot, inline.
    pub robot: Option<RobotSpec>,
    /// Or a file (relative to this one) whose `[robot]` section is the robot.
    pub robot_file: Option<String>,
    /// Where a run starts.
    pub start: Option<StartSpec>,
    /// The path to follow.
    pub seam: Option<SeamSpec>,
    /// Controller settings; every field has a default.
    #[serde(default)]
    pub controller: ControllerSettings,
    /// Overrides of the robot's rate limits, for every joint.
    pub limits: Option<LimitsSpec>,
    /// Smoothing settings; every field has a default.
    #[serde(default)]
    pub smoothing: SmootherSettings,
    /// The downhand bound, when the file asks for one.
    pub downhand: Option<DownhandSpec>,
}


/// A validated problem: every value finite, every range consistent, angles in rad.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Where it was read from.
    pub origin: Origin,
    /// The robot–positioner chain and its limits.
    pub robot: Robot,
    /// Where a run starts, when the file says.
    pub start: Option<StartRule>,
    /// `[start] allow_singular`: run even from a singular start configuration.
    pub allow_singular_start: bool,
    /// The seam to follow, when the file has one.
    pub seam: Option<Seam>,
    /// Controller settings (defaults where the file says nothing), with the `[downhand]`
    /// bound in [`ControllerSettings::downhand`].
    pub controller: ControllerSettings,
    /// Smoothing settings (defaults where the file says nothing).
    pub smoothing: SmootherSettings,
    /// Values that are valid but look like a unit slip (a rate limit in rad/s where deg/s are
    /// read, a start in rad), one line each naming the file and the field; the commands print
    /// them on stderr.
    pub warnings: Vec<String>,
}

impl Problem {
    /// Reads and validates a problem file from disk.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::load(Origin::File(path.to_path_buf()))
    }

    /// The built-in default problem (the paper's robot–positioner system).
    pub fn builtin_default() -> Result<Self> {
        Self::load(Origin::Builtin(DEFAULT_PROBLEM))
    }

    /// Reads and validates the problem at `origin`.
    pub fn load(origin: Origin) -> Result<Self> {
        let text = origin.read()?;
        Self::from_text(&text, origin)
    }

    /// Validates problem-file `text` that came from `origin` (used to resolve `robot_file`).
    pub fn from_text(text: &str, origin: Origin) -> Result<Self> {
        let file = origin.display_name();
        let check = Checker { file: &file };
        let spec: ProblemSpec = parse_toml(text, &file)?;
        let mut robot = load_robot(spec.robot.as_ref(), spec.robot_file.as_deref(), &origin, check)?;
        let robot_file = match &spec.robot_file {
            Some(relative) => origin.sibling(relative, check, "robot_file")?.display_name(),
            None => file.clone(),
        };
        let mut warnings = limits_spec::check_robot_limits(Checker { file: &robot_file }, &robot, spec.limits.as_ref())?;
        if let Some(limits) = &spec.limits {
            warnings.extend(limits.apply(check, &mut robot)?);
        }
        let start = spec.start.as_ref().map(|s| s.validate(check, &robot)).transpose()?;
        let seam = spec.seam.as_ref().map(|s| s.validate(check, &robot, &origin)).transpose()?;
        spec.controller.validate(check)?;
        spec.smoothing.validate(check)?;
        let mut controller = spec.controller;
        controller.downhand = spec.downhand.map(|d| d.validate(check, &robot)).transpose()?;
        if controller.downhand.is_some() && controller.qp.solver == QpSolverKind::ActiveSet {
            return Err(check.error("controller.qp.solver", DOWNHAND_NEEDS_CLARABEL));
        }
        let allow_singular_start = spec.start.as_ref().is_some_and(|s| s.allow_singular);
        if let (Some(StartRule::Joints(q)), Some(seam), Some(values)) =
            (&start, &seam, spec.start.as_ref().and_then(|s| s.joints.as_deref()))
        {
            warnings.extend(start_in_radians(check, &robot, seam, q, values));
        }
        Ok(Self {
            origin,
            robot,
            start,
            allow_singular_start,
            seam,
            controller,
            smoothing: spec.smoothing,
            warnings,
        })
    }
}

impl Problem {
    /// What a run of this problem needs, checked once (see [`RunProblem::new`]): errors name
    /// the file and the section or field at fault (a missing `[seam]` or `[start]`, a joint
    /// without a rate limit, a first seam pose out of reach, a start off the seam or singular).
    pub fn run_problem(&self) -> Result<RunProblem> {
        let file = self.origin.display_name();
        let missing = |section: &str| Error::InvalidField {
            file: file.clone(),
            field: section.to_string(),
            reason: format!("missing: `run` needs a [{section}] section"),
        };
        let seam = self.seam.clone().ok_or_else(|| missing("seam"))?;
        let start = self.start.clone().ok_or_else(|| missing("start"))?;
        RunProblem::new(
            file.clone(),
            self.origin.file_name(),
            self.robot.clone(),
            seam,
            start,
            self.allow_singular_start,
            self.controller,
            self.smoothing,
        )
    }
}

/// The warning for a `[start] joints` written in rad: read as degrees (as documented) the tool
/// misses the first seam pose, read as rad it is on it.
fn start_in_radians(check: Checker<'_>, robot: &Robot, seam: &Seam, q: &JointVector, values: &[f64]) -> Option<String> {
    let on_seam = |q: &JointVector| {
        let (position, orientation) =
            crate::task::tracking_error(seam.task(), &Configuration::new(&robot.chain, q).tool_pose(), &seam.first_pose());
        (position <= seam.bounds().position && orientation <= seam.bounds().orientation, position)
    };
    let mut as_radians = *q;
    for (i, (value, joint)) in values.iter().zip(&robot.joints).enumerate() {
        if joint.kind == JointKind::Revolute {
            as_radians[i] = *value;
        }
    }
    let (on, off_by) = on_seam(q);
    (!on && on_seam(&as_radians).0).then(|| {
        check
            .error(
                "start.joints",
                format!(
                    "read as degrees, as [start] joints are, the tool is {off_by:.4} {} from seam.points[0]; read as rad it is on the seam: were the values written in rad?",
                    robot.length_unit
                ),
            )
            .to_string()
    })
}

/// The robot of a file at `origin`: inline (`robot`) or read from `robot_file` (relative to
/// the file); exactly one must be given.
pub(crate) fn load_robot(
    robot: Option<&RobotSpec>,
    robot_file: Option<&str>,
    origin: &Origin,
    check: Checker<'_>,
) -> Result<Robot> {
    match (robot, robot_file) {
        (Some(robot), None) => robot.validate(check, "robot", origin),
        (None, Some(relative)) => {
            let robot_origin = origin.sibling(relative, check, "robot_file")?;
            let robot_name = robot_origin.display_name();
            let robot_text = robot_origin.read().map_err(|e| match e {
                Error::Io { source, .. } => {
                    check.error("robot_file", format!("cannot read {robot_name}: {source}"))
                }
                other => other,
            })?;
            // The robot file is read with the same schema as a problem file given directly (a
            // robot file may be a whole problem; only its robot is used): an unknown key or
            // section is an error here too.
            let robot_check = Checker { file: &robot_name };
            let robot_spec: ProblemSpec = parse_toml(&robot_text, &robot_name)?;
            match &robot_spec.robot {
                Some(robot) => robot.validate(robot_check, "robot", &robot_origin),
                None => Err(robot_check.error("robot", "missing: a file named by robot_file must have a [robot] section")),
            }
        }
        (Some(_), Some(_)) => Err(check.error("robot_file", "give either [robot] or robot_file, not both")),
        (None, None) => Err(check.error("robot", "missing: give a [robot] section or robot_file")),
    }
}
