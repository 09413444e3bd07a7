//! The loop: state → controller → integrate → [`Trajectory`].
//!
//! Identical for every controller: at step `k` the controller sees `q_k`, the previous rate
//! and the seam pose of step `k + 1`, returns `qd_k`, and `q_{k+1} = q_k + dt · qd_k`. The
//! recorded errors compare `q_k` with the seam pose of step `k`.
//!
//! What the loop guarantees, whatever the controller does:
//!
//! - (checked before it, by [`crate::run_problem::RunProblem`]: the start is on the seam,
//!   within the seam's [`TrackingBounds`], and, unless the problem allows it, not singular);
//! - every step whose Jacobian is singular (`σ_min ≤ SINGULAR_TOLERANCE · σ_max`) says so in
//!   its status (the controllers cope: the pseudo-inverse drops the lost direction, the QP is
//!   damped);
//! - a non-finite rate stops the run with [`Error::NonFinite`] naming the step;
//! - a tool that strays from the seam by more than the bounds fails the run with
//!   [`Error::OffSeam`], naming the first step beyond the bound and the worst one, so that a
//!   seam that leaves the workspace part-way is an error rather than a trajectory that
//!   quietly misses it.

mod diagnosis;

use std::time::Instant;

use crate::controller::{Controller, SINGULAR_TOLERANCE, StepInput};
use crate::error::Error;
use crate::kinematics::{Configuration, JointVector};
use crate::robot::Robot;
use crate::seam::{Seam, TrackingBounds};
use crate::task::tracking_error;
use crate::trajectory::{StepRecord, Trajectory};
use crate::units::LengthUnit;

pub use crate::error::tracking::{BlockingCause, LimitContact, TrackedQuantity, TrackingLoss};
pub use diagnosis::{POSITION_CONTACT, RATE_CONTACT, diagnose};
pub(crate) use diagnosis::singular_state_phrase;


/// Watches one tracking error against its bound.
#[derive(Debug, Clone, Copy)]
struct Watch {
    quantity: TrackedQuantity,
    bound: f64,
    first: Option<(usize, f64, f64)>,
    worst: (usize, f64),
}

impl Watch {
    fn new(quantity: TrackedQuantity, bound: f64) -> Self {
        Self { quantity, bound, first: None, worst: (0, 0.0) }
    }

    fn observe(&mut self, step: usize, time: f64, error: f64) {
        if error > self.worst.1 {
            self.worst = (step, error);
        }
        if self.first.is_none() && error > self.bound {
            self.first = Some((step, time, error));
        }
    }

    fn loss(&self, unit: LengthUnit, cause: impl FnOnce(usize) -> BlockingCause) -> Option<TrackingLoss> {
        let (first_step, first_time, first_error) = self.first?;
        Some(TrackingLoss {
            quantity: self.quantity,
            first_step,
            first_time,
            first_error,
            worst_step: self.worst.0,
            worst_error: self.worst.1,
            bound: self.bound,
            unit,
            cause: Box::new(cause(first_step)),
        })
    }
}

/// Watches both tracking errors; reports the one that left its bound first (position on a
/// tie).
#[derive(Debug, Clone, Copy)]
struct TrackingWatch {
    position: Watch,
    orientation: Watch,
    unit: LengthUnit,
}

impl TrackingWatch {
    fn new(bounds: TrackingBounds, unit: LengthUnit) -> Self {
        Self {
            position: Watch::new(TrackedQuantity::Position, bounds.position),
            orientation: Watch::new(TrackedQuantity::Orientation, bounds.orientation),
            unit,
        }
    }

    fn observe(&mut self, record: &StepRecord) {
        self.position.observe(record.step, record.time, record.position_error);
        self.orientation.observe(record.step, record.time, record.orientation_error);
    }

    /// The loss of the error that left its bound first, with what blocked the controller
    /// there (diagnosed from `records`).
    fn loss(&self, robot: &Robot, seam: &Seam, records: &[StepRecord]) -> Option<TrackingLoss> {
        let first = |watch: &Watch| watch.first.map_or(usize::MAX, |(step, _, _)| step);
        let watch = if first(&self.orientation) < first(&self.position) { &self.orientation } else { &self.position };
        watch.loss(self.unit, |step| diagnose(robot, seam, records, step))
    }
}

/// Follows `seam` from `start` (rad / length unit, padded) with `controller`, calling
/// `on_step(k)` after each step `k` (`0..=`[`Seam::step_count`]) has been recorded. Returns the
/// trajectory and, when the run failed, why: [`Error::NonFinite`] at the first step whose rate
/// is not finite (the trajectory ends there), [`Error::OffSeam`] when a tracking error exceeds
/// the seam's bounds (checked over the whole seam, so that it can say how far off the tool
/// got; the trajectory is cut after the first step beyond the bound).
pub fn follow_seam(
    robot: &Robot,
    seam: &Seam,
    start: &JointVector,
    controller: &mut dyn Controller,
    on_step: &mut dyn FnMut(usize),
) -> (Trajectory, Option<Error>) {
    let chain = &robot.chain;
    let n = robot.dof();
    let steps = seam.step_count();
    let dt = seam.dt();
    let mut records = Vec::with_capacity(steps + 1);
    let mut watch = TrackingWatch::new(seam.bounds(), robot.length_unit);
    let mut q = *start;
    let mut previous_rate = JointVector::zeros();
    let mut desired_now = seam.desired_pose(0);
    for k in 0..=steps {
        // One configuration per step serves the record and the controller; its cost counts in
        // the step's `solve_us` (kinematics, gradient, solve), the record's figures do not.
        let started = Instant::now();
        let configuration = Configuration::new(chain, &q);
        let kinematics_time = started.elapsed();
        let (position_error, orientation_error) =
            tracking_error(seam.task(), &configuration.tool_pose(), &desired_now);
        let singular_values = configuration.singular_values();
        let sigma_min = singular_values.smallest();
        let mut record = StepRecord {
            step: k,
            time: k as f64 * dt,
            q,
            rate: JointVector::zeros(),
            manipulability: configuration.manipulability(),
            sigma_min,
            position_error,
            orientation_error,
            task_residual: 0.0,
            status: None,
            iterations: 0,
            solve_us: 0.0,
            gravity_angle: None,
            downhand: None,
        };
        watch.observe(&record);
        if k < steps {
            let desired = seam.desired_pose(k + 1);
            let input = StepInput {
                chain,
                configuration: &configuration,
                previous_rate: &previous_rate,
                desired: &desired,
                dt,
            };
            let stepped = Instant::now();
            let mut output = controller.step(&input);
            record.solve_us = (kinematics_time + stepped.elapsed()).as_secs_f64() * 1e6;
            if let Some(j) = (0..n).find(|&j| !output.rate[j].is_finite()) {
                records.push(record);
                let error = Error::NonFinite { step: k, what: format!("the rate of joint {}", j + 1) };
                return lost(controller, records, &watch, robot, seam, error);
            }
            output.status.singular = sigma_min <= SINGULAR_TOLERANCE * singular_values.largest();
            record.rate = output.rate;
            record.task_residual = output.task_residual;
            record.status = Some(output.status);
            record.iterations = output.iterations;
            q += output.rate * dt;
            previous_rate = output.rate;
            desired_now = desired;
        }
        records.push(record);
        on_step(k);
    }
    let trajectory = Trajectory { controller: controller.kind(), label: controller.label(), records, downhand: None };
    match watch.loss(robot, seam, &trajectory.records) {
        Some(loss) => cut(trajectory, loss),
        None => (trajectory, None),
    }
}

/// The run as far as it got and its failure: the tracking loss when the tool had already
/// left the seam, else `error`.
fn lost(
    controller: &dyn Controller,
    records: Vec<StepRecord>,
    watch: &TrackingWatch,
    robot: &Robot,
    seam: &Seam,
    error: Error,
) -> (Trajectory, Option<Error>) {
    let trajectory = Trajectory { controller: controller.kind(), label: controller.label(), records, downhand: None };
    match watch.loss(robot, seam, &trajectory.records) {
        Some(loss) => cut(trajectory, loss),
        None => (trajectory, Some(error)),
    }
}

/// `trajectory` cut after the first step beyond the tracking bound, and the loss.
fn cut(mut trajectory: Trajectory, loss: TrackingLoss) -> (Trajectory, Option<Error>) {
    trajectory.records.truncate(loss.first_step + 1);
    (trajectory, Some(Error::OffSeam(loss)))
}
