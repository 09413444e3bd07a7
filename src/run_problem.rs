//! A run's problem, validated once: the robot, the seam, the start, the controller and the
//! smoothing settings, nothing optional. The problem-file layer ([`crate::problem::Problem`])
//! builds it ([`crate::problem::Problem::run_problem`]); the start rule, the global plan and the
//! pipeline read it. The start checks live here: a run starts on the seam's first pose and,
//! unless the problem allows it, not at a singular configuration.

use crate::controller::{ControllerKind, ControllerSettings};
use crate::error::{Error, Result};
use crate::ik::{SolutionChoice, TILT_JOINT, choose_solution, greedy_start};
use crate::kinematics::{Configuration, JointVector, Pose};
use crate::controller::SINGULAR_TOLERANCE;
use crate::error::tracking::rounded;
use crate::planner::singular_state_phrase;
use crate::robot::Robot;
use crate::seam::Seam;
use crate::smoothing::SmootherSettings;
use crate::task::tracking_error;

/// Tilt step (deg) of the search over the start tilt for `tilt = "any"` (controllers other
/// than `global`, which plans its start).
pub const ANY_TILT_SEARCH_STEP_DEG: f64 = 1.0;

/// How a run chooses its start configuration.
#[derive(Debug, Clone, PartialEq)]
pub enum StartRule {
    /// Start exactly here (rad / length unit, padded), already checked against the limits.
    Joints(JointVector),
    /// The inverse kinematics of the first pose with the tilt at `tilt` (rad) (see
    /// [`choose_solution`]),
    /// the solution picked by `choice` among those within the joint limits.
    InverseKinematics {
        /// The positioner tilt (rad), within its limits.
        tilt: f64,
        /// Which solution.
        choice: SolutionChoice,
    },
    /// `choose = "best_run"`: every solution of the first pose with joint `tilt_joint` held at
    /// `tilt` (rad) is a candidate, and the one whose run with the controller being run is best
    /// is kept ([`crate::start_rule::select_start`]). The closed form when the chain has the
    /// paper's structure, numerical inverse kinematics otherwise.
    BestRun {
        /// The positioner tilt (rad), within its limits.
        tilt: f64,
        /// The joint (0-based) held at `tilt`: [`TILT_JOINT`] for the closed form, the second
        /// positioner joint for numerical inverse kinematics.
        tilt_joint: usize,
    },
    /// As `InverseKinematics`, at the tilt (every [`ANY_TILT_SEARCH_STEP_DEG`] within the tilt
    /// joint's limits) whose chosen solution `choice` prefers; the `global` controller and the
    /// bound search every tilt instead.
    AnyTilt {
        /// Which solution.
        choice: SolutionChoice,
    },
}

impl StartRule {
    /// The start configuration (rad / length unit, padded) for a path whose first tool pose is
    /// `first_pose`.
    ///
    /// For [`StartRule::InverseKinematics`] this fails with [`crate::Error::Unreachable`] when
    /// the pose is out of reach at the tilt (saying by how much) and with
    /// [`crate::Error::NoSolutionWithinLimits`] when no solution fits the joint limits.
    ///
    /// [`StartRule::BestRun`] depends on the controller; without one this is its greedy
    /// candidate, the one with the highest manipulability ([`greedy_start`]); a run chooses
    /// with [`crate::start_rule::select_start`] instead.
    pub fn resolve(&self, robot: &Robot, first_pose: &Pose) -> Result<JointVector> {
        match self {
            Self::Joints(q) => Ok(*q),
            Self::InverseKinematics { tilt, choice } => choose_solution(robot, first_pose, *tilt, choice),
            Self::BestRun { tilt, .. } => {
                greedy_start(robot, first_pose, *tilt)
            }
            Self::AnyTilt { choice } => any_tilt_start(robot, first_pose, choice),
        }
    }

    /// Whether the start is chosen by the run it gives (`choose = "best_run"`), and so depends
    /// on the controller.
    pub fn chosen_by_run(&self) -> bool {
        matches!(self, Self::BestRun { .. })
    }

    /// The problem-file field this rule comes from, for messages: `start.joints`, `start.tilt`.
    pub fn field(&self) -> &'static str {
        match self {
            Self::Joints(_) => "start.joints",
            Self::InverseKinematics { .. } | Self::BestRun { .. } | Self::AnyTilt { .. } => "start.tilt",
        }
    }
}


/// The start for `tilt = "any"`: the solution `choice` prefers over the tilts every
/// [`ANY_TILT_SEARCH_STEP_DEG`] within the tilt joint's limits (by manipulability, or by
/// distance to the `NearestTo` target), or the first tilt's error when no tilt has one.
fn any_tilt_start(robot: &Robot, first_pose: &Pose, choice: &SolutionChoice) -> Result<JointVector> {
    let limits = robot.joints[TILT_JOINT].limits;
    let step = ANY_TILT_SEARCH_STEP_DEG.to_radians();
    let count = ((limits.max - limits.min) / step).floor() as usize;
    let score = |q: &JointVector| match choice {
        SolutionChoice::MaxManipulability => -Configuration::new(&robot.chain, q).manipulability(),
        SolutionChoice::NearestTo(target) => (q - target).rows(0, robot.dof()).norm(),
    };
    let mut best: Option<(f64, JointVector)> = None;
    let mut first_error = None;
    for i in 0..=count {
        match choose_solution(robot, first_pose, limits.min + i as f64 * step, choice) {
            Ok(q) => {
                let value = score(&q);
                if best.is_none_or(|(b, _)| value < b) {
                    best = Some((value, q));
                }
            }
            Err(error) => {
                first_error.get_or_insert(error);
            }
        }
    }
    match (best, first_error) {
        (Some((_, q)), _) => Ok(q),
        (None, Some(error)) => Err(error),
        (None, None) => Err(crate::Error::InvalidInput { what: "start.tilt".into(), reason: "the tilt joint has no range".into() }),
    }
}


/// Everything one controller's run needs, checked: built by
/// [`crate::problem::Problem::run_problem`] (or [`RunProblem::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RunProblem {
    /// The problem file, as named in messages (`problems/x.toml`, `<built-in NAME>`).
    pub file: String,
    /// The file's name without its directory, for report titles.
    pub name: String,
    /// The robot–positioner chain and its limits (a velocity limit on every joint).
    pub robot: Robot,
    /// The seam to follow.
    pub seam: Seam,
    /// How the start is chosen.
    pub start_rule: StartRule,
    /// The start configuration (rad / length unit, padded): the rule's, on the seam and, unless
    /// allowed, not singular. For `best_run`, which depends on the controller, the greedy
    /// candidate, unchecked: [`crate::start_rule::select_start`] checks every candidate.
    pub start: JointVector,
    /// `[start] allow_singular`: run even from a singular start configuration.
    pub allow_singular_start: bool,
    /// Controller settings, with the `[downhand]` bound.
    pub controller: ControllerSettings,
    /// Smoothing settings.
    pub smoothing: SmootherSettings,
}

impl RunProblem {
    /// Checks the parts of a run and resolves its start: errors name `file` and the field at
    /// fault (`limits.velocity` for a joint without a rate limit; the start rule's field for a
    /// first seam pose out of reach, a start off the seam, or a singular start unless
    /// `allow_singular_start`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        file: String,
        name: String,
        robot: Robot,
        seam: Seam,
        start_rule: StartRule,
        allow_singular_start: bool,
        controller: ControllerSettings,
        smoothing: SmootherSettings,
    ) -> Result<Self> {
        let invalid = |file: &str, field: &str, reason: String| Error::InvalidField {
            file: file.to_string(),
            field: field.to_string(),
            reason,
        };
        if let Some(reason) = robot.missing_limit(&["velocity"]) {
            return Err(invalid(&file, "limits.velocity", reason));
        }
        let field = start_rule.field();
        let start = start_rule
            .resolve(&robot, &seam.first_pose())
            .map_err(|error| invalid(&file, field, format!("seam.points[0]: {error}")))?;
        let problem = Self { file, name, robot, seam, start_rule, start, allow_singular_start, controller, smoothing };
        if !problem.start_rule.chosen_by_run()
            && let Some(reason) = problem.start_fault(&problem.start)
        {
            return Err(invalid(&problem.file, field, reason));
        }
        Ok(problem)
    }

    /// The same problem started at `start` (rad / length unit, padded), as if the file gave
    /// `[start] joints`; `start` must be checked with [`Self::start_fault`].
    pub fn with_start(&self, start: JointVector) -> Self {
        Self { start_rule: StartRule::Joints(start), start, ..self.clone() }
    }

    /// Why `start` cannot begin the run along the seam, if it cannot: the tool is off the first
    /// seam pose, or the start is singular and the problem does not allow that.
    pub fn start_fault(&self, start: &JointVector) -> Option<String> {
        let configuration = Configuration::new(&self.robot.chain, start);
        off_seam_start(&self.robot, &self.seam, &configuration).or_else(|| {
            if self.allow_singular_start { None } else { singular_start(&self.robot, &configuration) }
        })
    }

    /// Wraps an error of controller `kind`'s run so that it names the file and the controller.
    pub fn in_run(&self, kind: ControllerKind) -> impl FnOnce(Error) -> Error + use<> {
        let file = self.file.clone();
        move |error| Error::Run { file, controller: kind.name(), error: Box::new(error) }
    }
}

/// Why the tool at the start `configuration` is not on the first seam pose, if it is not.
fn off_seam_start(robot: &Robot, seam: &Seam, configuration: &Configuration) -> Option<String> {
    let (position, orientation) = tracking_error(seam.task(), &configuration.tool_pose(), &seam.first_pose());
    let bounds = seam.bounds();
    let unit = robot.length_unit.symbol();
    if position > bounds.position {
        return Some(format!(
            "the tool point is {position:.4} {unit} from seam.points[0] at the start configuration; seam.max_position_error allows {} {unit}",
            rounded(bounds.position)
        ));
    }
    if orientation > bounds.orientation {
        return Some(format!(
            "the tool is turned {:.3} deg from seam.points[0] at the start configuration; seam.max_orientation_error_deg allows {} deg",
            orientation.to_degrees(),
            rounded(bounds.orientation.to_degrees())
        ));
    }
    None
}

/// Why the start `configuration` is singular, if it is: σ_min and the paper's singular state
/// it is at (or near).
fn singular_start(robot: &Robot, configuration: &Configuration) -> Option<String> {
    let values = configuration.singular_values();
    let (smallest, largest) = (values.smallest(), values.largest());
    if smallest > SINGULAR_TOLERANCE * largest {
        return None;
    }
    let state = singular_state_phrase(robot, configuration)
        .unwrap_or_else(|| String::from("not at one of the paper's singular states"));
    Some(format!(
        "the start configuration is singular: sigma_min = {smallest:.3e} (at most {SINGULAR_TOLERANCE:e} of sigma_max = {largest:.4}), {state}; set `allow_singular = true` in [start] to run from it anyway"
    ))
}
