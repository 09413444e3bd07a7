//! Why a controller lost the seam: what blocked it at the first step beyond the tracking bound.
//!
//! Looked at, for every controller alike, from the recorded state at that step and the
//! commands that led to it:
//!
//! - joints at (within [`POSITION_CONTACT`] of) or beyond a position limit;
//! - joints whose commanded rate, at the step or the one before, is at (within
//!   [`RATE_CONTACT`] of) or above its rate limit;
//! - the smallest singular value of the Jacobian, relative to the largest, and the paper's
//!   singular state the configuration is at or near;
//! - reach: for chains the closed form applies to, whether the seam pose of the step has any
//!   inverse-kinematics solution at some tilt within the tilt joint's limits (a 1° grid).

use crate::error::tracking::{BlockingCause, LimitContact};
use crate::ik::{TILT_JOINT, closed_form_ik};
use crate::kinematics::{Configuration, JointKind};
use crate::robot::Robot;
use crate::seam::Seam;
use crate::trajectory::StepRecord;

use crate::controller::SINGULAR_TOLERANCE;

/// A joint counts as at a position limit within this of it: 1° (revolute), or 1 % of its range
/// (prismatic, and revolute joints with a range below 100°). Above the QP's default safety
/// distance of 0.5°, where its velocity damper stops a joint.
pub const POSITION_CONTACT: f64 = 1.0;

/// A joint counts as at its rate limit at `(1 − RATE_CONTACT)` of it: the projection scheme
/// and the QP put a joint on its limit up to round-off.
pub const RATE_CONTACT: f64 = 1e-6;

/// Tilt grid of the reach check (deg).
const TILT_GRID_DEG: f64 = 1.0;

/// What blocked the run of `records` at step `step` of `seam`.
pub fn diagnose(robot: &Robot, seam: &Seam, records: &[StepRecord], step: usize) -> BlockingCause {
    let record = &records[step];
    let configuration = Configuration::new(&robot.chain, &record.q);
    let values = configuration.singular_values();
    let label = |j: usize| format!("q{} {}", j + 1, robot.joints[j].name);

    let position_limits = robot
        .joints
        .iter()
        .enumerate()
        .filter_map(|(j, joint)| {
            let limits = joint.limits;
            let revolute = joint.kind == JointKind::Revolute;
            let range = limits.max - limits.min;
            let contact = if revolute { POSITION_CONTACT.to_radians().min(0.01 * range) } else { 0.01 * range };
            let value = record.q[j];
            let (max, limit) = if limits.max - value <= value - limits.min { (true, limits.max) } else { (false, limits.min) };
            ((limit - value).abs() <= contact || value > limits.max || value < limits.min)
                .then(|| LimitContact { joint: j, label: label(j), max, limit, value, revolute })
        })
        .collect();

    let commanded: Vec<&StepRecord> =
        records[step.saturating_sub(1)..=step].iter().filter(|r| r.status.is_some()).collect();
    let rate_saturated = (0..robot.dof())
        .filter(|&j| {
            let limit = robot.joints[j].limits.velocity;
            commanded.iter().any(|r| r.rate[j].abs() >= limit * (1.0 - RATE_CONTACT))
        })
        .map(label)
        .collect();

    let singular_state = singular_state_phrase(robot, &configuration);
    BlockingCause {
        step,
        position_limits,
        rate_saturated,
        sigma_min: values.smallest(),
        sigma_max: values.largest(),
        singular: values.smallest() <= SINGULAR_TOLERANCE * values.largest(),
        singular_state,
        out_of_reach: out_of_reach(robot, seam, step, record.q[TILT_JOINT.min(robot.dof() - 1)]),
    }
}

/// `at (near) the paper's singular state N (description)` for the state `configuration` is at
/// (else near), if any; `None` also for chains without the paper's states.
pub(crate) fn singular_state_phrase(robot: &Robot, configuration: &Configuration) -> Option<String> {
    let checks: Vec<_> = robot.singular_states(configuration).into_iter().flatten().collect();
    let phrase = |c: &crate::kinematics::SingularStateCheck, how: &str| {
        format!("{how} the paper's singular state {} ({})", c.state.number(), c.state.description())
    };
    checks
        .iter()
        .find(|c| c.at)
        .map(|c| phrase(c, "at"))
        .or_else(|| checks.iter().find(|c| c.near).map(|c| phrase(c, "near")))
}

/// Why the seam pose of `step` is out of reach at every tilt within the tilt joint's limits,
/// with the closed form's reason at the current `tilt` (rad); `None` when it is reachable at
/// some tilt, or when the closed form does not apply to the chain.
fn out_of_reach(robot: &Robot, seam: &Seam, step: usize, tilt: f64) -> Option<String> {
    let pose = seam.desired_pose(step);
    let reason = match closed_form_ik(&robot.chain, &pose, tilt) {
        Ok(solutions) if !solutions.solutions().is_empty() => return None,
        Ok(_) => "no solution at the current tilt".to_string(),
        Err(crate::Error::Unreachable(reason)) => reason.to_string(),
        Err(_) => return None,
    };
    let limits = robot.joints.get(TILT_JOINT)?.limits;
    let (low, high) = (limits.min.to_degrees(), limits.max.to_degrees());
    let count = ((high - low) / TILT_GRID_DEG).floor() as usize;
    let reachable = (0..=count).any(|i| {
        let tilt = (low + i as f64 * TILT_GRID_DEG).to_radians();
        closed_form_ik(&robot.chain, &pose, tilt).is_ok_and(|s| !s.solutions().is_empty())
    });
    (!reachable).then(|| {
        format!(
            "the seam pose of step {step} is out of reach at every tilt within limits (at the current tilt {:.2} deg: {reason})",
            tilt.to_degrees()
        )
    })
}
