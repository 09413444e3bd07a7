//! `[start] choose = "best_run"`: choose the start configuration by the run it gives.
//!
//! A redundant cell can begin a seam in several ways, and the start decides the run more than
//! the controller does. The rule plans the whole seam from every candidate start with the
//! controller being run and keeps the start whose run is best.
//!
//! **Candidates** ([`start_candidates`]): the solutions of the seam's first pose with the tilt
//! joint held at `tilt`, within the joint limits (revolute angles shifted by 2π to fit), highest
//! manipulability first and without duplicates (equal to 1e-6 rad / length unit): every
//! closed-form branch, the samples of a degenerate family, or the distinct numerical solutions
//! (see [`crate::ik::start_candidates`]). The first candidate is the greedy one: the start
//! `choose = "max_manipulability"` takes.
//!
//! **Ranking** ([`RunRank`], best first): the run follows the seam (a start that is off the
//! seam or singular, a run that leaves the seam's tracking bounds or stops on a non-finite rate
//! ranks last); then its [`Standing`] against the problem's run bounds (a run that passes a
//! joint position or rate limit — the projection scheme knows no position limits — or breaks
//! the `[downhand]` bound ranks below every run that holds them); then the largest
//! minimum manipulability over the run; then, on equal minima, the smaller smoothed duration
//! (a run whose smoothing fails ranks after one that smooths); then the candidate order. When
//! no candidate follows the seam the rule fails, naming the greedy candidate's failure.
//!
//! **Cost**: one whole run per candidate, plus smoothing for the tie-break. The candidate runs
//! are independent and run on rayon's pool, each sequential inside, and are collected in
//! candidate order, so the choice and every figure are the same on any number of threads.
//! [`CandidateSmoothing::TiesOnly`] (what the planner uses) smooths only the candidates that
//! tie for the best minimum; [`CandidateSmoothing::All`] (what `compare` uses, for its table)
//! smooths every run that follows the seam. The selection thus costs about one plan per
//! candidate, divided among the cores: 8 plans for example 2 (`cargo bench --bench start`
//! measures it beside a single plan), about 240 for example 1's family from tilt 0 (59 table
//! angles within the limits × 4 branches).

use std::cmp::Ordering;

use rayon::prelude::*;

use crate::controller::{ControllerKind, build_controller};
use crate::downhand::reached_and_left;
use crate::error::{Error, Result};
use crate::ik::{StartCandidate, start_candidates};
use crate::kinematics::{JointKind, JointVector};
use crate::planner::{TrackingLoss, follow_seam};
use crate::robot::{JointLimits, Robot};
use crate::run_problem::{RunProblem, StartRule};
use crate::seam::Seam;
use crate::smoothing::Smoother;
use crate::trajectory::Trajectory;

/// How a run stands against the problem's bounds, worst first. Leaving the seam's tracking
/// bounds is the worst; a bound a run may break and still be drawn (a joint position or rate
/// limit beyond [`LIMIT_TOLERANCE`](crate::robot::LIMIT_TOLERANCE), a `[downhand]` bound the
/// run never reaches or leaves after reaching it) ranks the run [`Standing::BreaksBound`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Standing {
    /// The start is refused or the run does not follow the seam.
    LeavesSeam,
    /// The run follows the seam but breaks a run bound.
    BreaksBound,
    /// The run follows the seam and holds every bound.
    Holds,
}

/// The key by which candidate runs are ranked; greater is better. Compares the [`Standing`],
/// then the minimum manipulability (larger is better), then the smoothed duration (smaller is
/// better; unknown is worst).
#[derive(Debug, Clone, Copy)]
pub struct RunRank {
    /// How the run stands against the seam and the run bounds.
    pub standing: Standing,
    /// The minimum manipulability over the run (length³); −∞ for a run that leaves the seam.
    pub min_manipulability: f64,
    /// The smoothed duration (s), when smoothed successfully.
    pub smoothed_duration: Option<f64>,
}

impl RunRank {
    /// The order by standing and minimum manipulability alone, without the tie-break.
    pub fn cmp_before_tie_break(&self, other: &Self) -> Ordering {
        self.standing
            .cmp(&other.standing)
            .then_with(|| self.min_manipulability.total_cmp(&other.min_manipulability))
    }
}

impl Ord for RunRank {
    fn cmp(&self, other: &Self) -> Ordering {
        let duration = |rank: &Self| rank.smoothed_duration.map_or(f64::INFINITY, |d| d);
        self.cmp_before_tie_break(other).then_with(|| duration(other).total_cmp(&duration(self)))
    }
}

impl PartialOrd for RunRank {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for RunRank {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for RunRank {}

/// The figures of a candidate's run that followed the seam.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFigures {
    /// How it stands against the run bounds.
    pub standing: Standing,
    /// The run bounds it breaks, in words (`position limit: joint 6 `wrist_pitch` up to
    /// 47.8062 deg past its max (step 264)`), when it breaks any.
    pub broken_bound: Option<String>,
    /// The minimum manipulability (length³), ...
    pub min_manipulability: f64,
    /// ... its first step ...
    pub min_step: usize,
    /// ... and its time (s).
    pub min_time: f64,
    /// The largest distance of the tool point from the seam (length unit).
    pub max_position_error: f64,
    /// The largest orientation error (rad).
    pub max_orientation_error: f64,
    /// The smoothed duration (s): `None` when not smoothed (see [`CandidateSmoothing`]) or
    /// when smoothing failed.
    pub smoothed_duration: Option<f64>,
    /// Why smoothing failed, when it did.
    pub smoothing_failure: Option<String>,
}

/// Why a candidate's run did not follow the seam.
#[derive(Debug, Clone, PartialEq)]
pub enum CandidateFailure {
    /// The start itself is refused: off the seam, or singular (unless allowed).
    StartRefused(String),
    /// The tool left the seam's tracking bounds.
    LeavesSeam(TrackingLoss),
    /// The run stopped (a non-finite rate).
    Stopped(String),
}

impl CandidateFailure {
    /// A short account: `leaves the seam at step 342 (t = 13.680 s)`.
    pub fn short(&self) -> String {
        match self {
            // The advice after the semicolon is for a start given by hand.
            Self::StartRefused(reason) => format!("start refused: {}", reason.split(';').next().unwrap_or(reason)),
            Self::LeavesSeam(loss) => {
                format!("leaves the seam at step {} (t = {:.3} s)", loss.first_step, loss.first_time)
            }
            Self::Stopped(reason) => format!("stopped: {reason}"),
        }
    }
}

impl std::fmt::Display for CandidateFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::StartRefused(reason) | Self::Stopped(reason) => write!(f, "{reason}"),
            Self::LeavesSeam(loss) => write!(f, "{loss}"),
        }
    }
}

/// One candidate and what its run gave.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateRun {
    /// The start.
    pub candidate: StartCandidate,
    /// The run's figures, or why it failed.
    pub outcome: Result<RunFigures, CandidateFailure>,
}

impl CandidateRun {
    /// Its ranking key.
    pub fn rank(&self) -> RunRank {
        match &self.outcome {
            Ok(figures) => RunRank {
                standing: figures.standing,
                min_manipulability: figures.min_manipulability,
                smoothed_duration: figures.smoothed_duration,
            },
            Err(_) => RunRank {
                standing: Standing::LeavesSeam,
                min_manipulability: f64::NEG_INFINITY,
                smoothed_duration: None,
            },
        }
    }
}

/// Which candidate runs to smooth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CandidateSmoothing {
    /// Only those that tie for the best minimum manipulability (all the ranking needs).
    TiesOnly,
    /// Every run that follows the seam (for a table of the alternatives).
    All,
}

/// The outcome of the `best_run` rule for one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct StartSelection {
    /// The controller the candidates were run with.
    pub controller: ControllerKind,
    /// Every candidate, the greedy one first, then highest start manipulability first, with its
    /// run.
    pub candidates: Vec<CandidateRun>,
    /// The index of the chosen candidate.
    pub chosen: usize,
    /// The index of the greedy candidate (what `max_manipulability` takes): 0.
    pub greedy: usize,
}

impl StartSelection {
    /// The chosen candidate and its run.
    pub fn chosen_run(&self) -> &CandidateRun {
        &self.candidates[self.chosen]
    }

    /// The greedy candidate and its run.
    pub fn greedy_run(&self) -> &CandidateRun {
        &self.candidates[self.greedy]
    }

    /// The chosen start configuration (rad / length unit, padded).
    pub fn chosen_start(&self) -> JointVector {
        self.chosen_run().candidate.q
    }

    /// `problem` with its start fixed at the chosen configuration: planning it gives the
    /// chosen candidate's run.
    pub fn fixed_problem(&self, problem: &RunProblem) -> RunProblem {
        problem.with_start(self.chosen_start())
    }

    /// How much larger the chosen run's minimum manipulability is than the greedy run's
    /// (length³); `None` when the greedy run does not follow the seam.
    pub fn gain_over_greedy(&self) -> Option<f64> {
        let figures = |run: &CandidateRun| run.outcome.as_ref().ok().map(|f| f.min_manipulability);
        Some(figures(self.chosen_run())? - figures(self.greedy_run())?)
    }
}

/// Runs the `best_run` rule of `problem` (whose start must be [`StartRule::BestRun`]) for
/// controller `kind`: every candidate start's run, ranked (see the module docs).
///
/// Errors name the file: a missing seam, a first pose out of reach or without a solution within
/// the limits (`start.tilt`), a bad controller or smoothing setting, or no candidate that
/// follows the seam (naming the controller and the greedy candidate's failure).
pub fn select_start(problem: &RunProblem, kind: ControllerKind, smoothing: CandidateSmoothing) -> Result<StartSelection> {
    let file = problem.file.clone();
    let seam = &problem.seam;
    let StartRule::BestRun { tilt, .. } = problem.start_rule else {
        return Err(Error::InvalidField {
            file,
            field: String::from("start.choose"),
            reason: String::from("the start rule is not `best_run`"),
        });
    };
    let robot = &problem.robot;
    let candidates = start_candidates(robot, &seam.first_pose(), tilt).map_err(|error| {
        Error::InvalidField { file: file.clone(), field: String::from("start.tilt"), reason: format!("seam.points[0]: {error}") }
    })?;
    let in_run = problem.in_run(kind);
    // Settings errors are the same for every candidate: report them once, before the runs.
    build_controller(kind, robot, seam.task(), &problem.controller).map_err(problem.in_run(kind))?;
    let limits: Vec<JointLimits> = robot.joints.iter().map(|joint| joint.limits).collect();
    let smoother = Smoother::new(&limits, problem.smoothing).map_err(in_run)?;
    let runs: Vec<Result<Result<PlannedCandidate, CandidateFailure>>> = candidates
        .par_iter()
        .map(|candidate| run_candidate(problem, seam, kind, &candidate.q))
        .collect();
    let mut raws = Vec::with_capacity(runs.len());
    let mut candidates: Vec<CandidateRun> = candidates
        .into_iter()
        .zip(runs)
        .map(|(candidate, run)| {
            let (outcome, raw) = match run? {
                Ok(PlannedCandidate { figures, raw }) => (Ok(figures), raw),
                Err(failure) => (Err(failure), Vec::new()),
            };
            raws.push(raw);
            Ok(CandidateRun { candidate, outcome })
        })
        .collect::<Result<_>>()
        .map_err(problem.in_run(kind))?;
    smooth_candidates(&smoother, seam.dt(), &mut candidates, &raws, smoothing);
    let chosen = best_index(&candidates);
    if candidates[chosen].rank().standing == Standing::LeavesSeam {
        let greedy = &candidates[0];
        let reason = greedy.outcome.as_ref().err().map_or_else(String::new, ToString::to_string);
        return Err(Error::Run {
            file,
            controller: kind.name(),
            error: Box::new(Error::InvalidInput {
                what: String::from("start.choose = \"best_run\""),
                reason: format!(
                    "none of the {} candidate starts follows the seam; from the highest-manipulability one ({}): {reason}",
                    candidates.len(),
                    greedy.candidate.label
                ),
            }),
        });
    }
    Ok(StartSelection { controller: kind, candidates, chosen, greedy: 0 })
}

/// The index of the best-ranked candidate, the first of equals.
fn best_index(candidates: &[CandidateRun]) -> usize {
    let mut best = 0;
    for (i, run) in candidates.iter().enumerate().skip(1) {
        if run.rank() > candidates[best].rank() {
            best = i;
        }
    }
    best
}

/// Smooths the candidates `smoothing` asks for (their raw positions in `raws`, sampled every
/// `dt` s), in parallel, recording the duration or the failure.
fn smooth_candidates(
    smoother: &Smoother,
    dt: f64,
    candidates: &mut [CandidateRun],
    raws: &[Vec<JointVector>],
    smoothing: CandidateSmoothing,
) {
    let best = candidates[best_index(candidates)].rank();
    let wanted: Vec<bool> = candidates
        .iter()
        .map(|run| match smoothing {
            CandidateSmoothing::All => run.outcome.is_ok(),
            CandidateSmoothing::TiesOnly => {
                run.outcome.is_ok() && run.rank().cmp_before_tie_break(&best) == Ordering::Equal
            }
        })
        .collect();
    if smoothing == CandidateSmoothing::TiesOnly && wanted.iter().filter(|&&w| w).count() < 2 {
        return;
    }
    candidates.par_iter_mut().zip(raws).zip(&wanted).for_each(|((run, raw), &wanted)| {
        let Ok(figures) = &mut run.outcome else { return };
        if !wanted {
            return;
        }
        match smoother.smooth(raw, dt) {
            Ok(smoothed) => figures.smoothed_duration = Some(smoothed.duration()),
            Err(error) => figures.smoothing_failure = Some(error.to_string()),
        }
    });
}

/// The run bounds `trajectory` breaks, in words: the worst joint position and rate excesses
/// (beyond [`LIMIT_TOLERANCE`](crate::robot::LIMIT_TOLERANCE) of the limit, at least of 1),
/// and a downhand bound the run never reaches or leaves after reaching it (the report's
/// "held"); `None` when it holds them all.
fn broken_bound(robot: &Robot, trajectory: &Trajectory) -> Option<String> {
    let dof = robot.dof();
    let states = trajectory.records.iter().map(|r| (&r.q.as_slice()[..dof], &r.rate.as_slice()[..dof]));
    let (position, rate) = robot.limit_violations(states);
    let mut broken = Vec::new();
    for (violations, what, per) in [(&position, "position limit", ""), (&rate, "rate limit", "/s")] {
        let Some(worst) = violations.worst() else { continue };
        let joint = &robot.joints[worst.joint];
        let (amount, unit) = match joint.kind {
            JointKind::Revolute => (worst.worst.to_degrees(), "deg"),
            JointKind::Prismatic => (worst.worst, robot.length_unit.symbol()),
        };
        broken.push(format!(
            "{what}: joint {} `{}` up to {amount:.4} {unit}{per} past its {} (step {})",
            worst.joint + 1,
            joint.name,
            worst.bound.name(),
            trajectory.records[worst.worst_step].step
        ));
    }
    if let Some(downhand) = &trajectory.downhand {
        let angles: Vec<f64> = trajectory.records.iter().map(|r| r.gravity_angle.unwrap_or(f64::INFINITY)).collect();
        let degrees = |k: usize| angles[k].to_degrees();
        match reached_and_left(&angles, downhand.max_angle) {
            (None, _) => {
                let closest = angles.iter().copied().fold(f64::INFINITY, f64::min);
                broken.push(format!("downhand bound: never reached (closest {:.4} deg)", closest.to_degrees()));
            }
            (Some(_), Some(left)) => broken.push(format!(
                "downhand bound: left at step {} ({:.4} deg from gravity)",
                trajectory.records[left].step,
                degrees(left)
            )),
            (Some(_), None) => {}
        }
    }
    (!broken.is_empty()).then(|| broken.join("; "))
}

/// A candidate's run that followed the seam: its figures and its raw joint positions.
struct PlannedCandidate {
    figures: RunFigures,
    raw: Vec<JointVector>,
}

/// Plans `seam` from `start` with a fresh controller `kind`; the outer error is a settings
/// error, the inner one why this start's run failed.
fn run_candidate(
    problem: &RunProblem,
    seam: &Seam,
    kind: ControllerKind,
    start: &JointVector,
) -> Result<Result<PlannedCandidate, CandidateFailure>> {
    if let Some(reason) = problem.start_fault(start) {
        return Ok(Err(CandidateFailure::StartRefused(reason)));
    }
    let mut controller = build_controller(kind, &problem.robot, seam.task(), &problem.controller)?;
    Ok(match follow_seam(&problem.robot, seam, start, controller.as_mut(), &mut |_| {}) {
        (mut trajectory, None) => {
            if let Some(downhand) = &problem.controller.downhand {
                trajectory.annotate_downhand(downhand, &problem.robot.chain);
            }
            Ok(PlannedCandidate {
                figures: figures_of(&problem.robot, &trajectory),
                raw: trajectory.records.iter().map(|record| record.q).collect(),
            })
        }
        (_, Some(Error::OffSeam(loss))) => Err(CandidateFailure::LeavesSeam(loss)),
        (_, Some(error)) => Err(CandidateFailure::Stopped(error.to_string())),
    })
}

fn figures_of(robot: &Robot, trajectory: &Trajectory) -> RunFigures {
    let records = &trajectory.records;
    let mut lowest = &records[0];
    for record in records {
        if record.manipulability < lowest.manipulability {
            lowest = record;
        }
    }
    let max = |value: fn(&crate::trajectory::StepRecord) -> f64| records.iter().map(value).fold(0.0, f64::max);
    let broken_bound = broken_bound(robot, trajectory);
    RunFigures {
        standing: if broken_bound.is_some() { Standing::BreaksBound } else { Standing::Holds },
        broken_bound,
        min_manipulability: lowest.manipulability,
        min_step: lowest.step,
        min_time: lowest.time,
        max_position_error: max(|r| r.position_error),
        max_orientation_error: max(|r| r.orientation_error),
        smoothed_duration: None,
        smoothing_failure: None,
    }
}
