//! Tracking: an online n-joint Ruckig loop whose target, at every raw sample time, is the next
//! raw state (see the module documentation of [`super`]).

use ruckig::{InputParameter, OutputParameter, Ruckig};

use super::{RuckigProgress, SmoothedSample, Smoother, at_rest};
use crate::error::Result;
use crate::kinematics::JointVector;

/// How far inside a limit a target is placed (relative): Ruckig rejects a target velocity that
/// a rounding error puts above `max_velocity`.
pub const LIMIT_HAIR: f64 = 1e-9;

/// A target `(velocity, acceleration)` for one joint that Ruckig accepts and from which
/// coasting at constant acceleration for up to `coast` s (what Ruckig does once it has reached
/// its target) stays within the velocity limit.
///
/// The acceleration is clamped inside `±max_acceleration`; the velocity then inside
/// `±(max_velocity − a²/(2 max_jerk) − max_jerk coast²/2)`, which covers both Ruckig's own
/// check (the velocity a target state had, or will have, where its acceleration is zero) and
/// the largest overshoot of coasting. Units: rad/s, rad/s², rad/s³, s.
pub fn admissible_target(
    velocity: f64,
    acceleration: f64,
    max_velocity: f64,
    max_acceleration: f64,
    max_jerk: f64,
    coast: f64,
) -> (f64, f64) {
    let inside = 1.0 - LIMIT_HAIR;
    let headroom = (max_velocity * inside - 0.5 * max_jerk * coast * coast).max(0.0);
    let largest_acceleration = (max_acceleration * inside).min((2.0 * max_jerk * headroom).sqrt() * inside);
    let acceleration = acceleration.clamp(-largest_acceleration, largest_acceleration);
    let largest_velocity = (headroom - acceleration * acceleration / (2.0 * max_jerk)).max(0.0);
    (velocity.clamp(-largest_velocity, largest_velocity), acceleration)
}

/// Sets `input`'s target to raw sample `k ≥ 1` with central-difference rate and acceleration,
/// or to the last raw sample at rest when `k` is the last.
// `j` indexes the raw samples, Ruckig's target and the limits alike.
#[allow(clippy::needless_range_loop)]
fn set_target(
    input: &mut InputParameter,
    smoother: &Smoother,
    raw: &[JointVector],
    raw_period: f64,
    k: usize,
) {
    let last = raw.len() - 1;
    let limits = &smoother.limits;
    for j in 0..smoother.dof {
        input.target_position[j] = raw[k][j];
        let (velocity, acceleration) = if k >= last {
            (0.0, 0.0)
        } else {
            let (before, here, after) = (raw[k - 1][j], raw[k][j], raw[k + 1][j]);
            admissible_target(
                (after - before) / (2.0 * raw_period),
                (after - 2.0 * here + before) / (raw_period * raw_period),
                limits.velocity[j],
                limits.acceleration[j],
                limits.jerk[j],
                raw_period,
            )
        };
        input.target_velocity[j] = velocity;
        input.target_acceleration[j] = acceleration;
    }
}

/// Smooths `raw` (at least two samples) by tracking it in time.
pub(super) fn smooth(
    smoother: &Smoother,
    raw: &[JointVector],
    raw_period: f64,
) -> Result<Vec<SmoothedSample>> {
    let dof = smoother.dof;
    let period = smoother.settings.output_period;
    let last = raw.len() - 1;
    let raw_duration = last as f64 * raw_period;
    let mut ruckig = Ruckig::new_direct(dof, period);
    let mut input = InputParameter::new(dof);
    let mut output = OutputParameter::new_direct(dof);
    input.current_position.copy_from_slice(&raw[0].as_slice()[..dof]);
    input.max_velocity.copy_from_slice(&smoother.limits.velocity.as_slice()[..dof]);
    input.max_acceleration.copy_from_slice(&smoother.limits.acceleration.as_slice()[..dof]);
    input.max_jerk.copy_from_slice(&smoother.limits.jerk.as_slice()[..dof]);

    let mut samples = vec![at_rest(0.0, 0.0, &raw[0], dof)];
    let mut target = usize::MAX;
    for i in 1.. {
        let now = (i - 1) as f64 * period;
        // The raw sample after `now`; the small offset keeps t = k·dt from rounding below k.
        let next = (((now + 1e-9 * raw_period) / raw_period).floor() as usize + 1).min(last);
        if next != target {
            target = next;
            set_target(&mut input, smoother, raw, raw_period, target);
        }
        let (progress, t) = smoother.advance(&mut ruckig, &mut input, &mut output, i)?;
        let mut sample = at_rest(t, t.min(raw_duration), &JointVector::zeros(), dof);
        sample.q.as_mut_slice()[..dof].copy_from_slice(&output.new_position);
        sample.qd.as_mut_slice()[..dof].copy_from_slice(&output.new_velocity);
        sample.qdd.as_mut_slice()[..dof].copy_from_slice(&output.new_acceleration);
        samples.push(sample);
        if progress == RuckigProgress::Finished && target == last {
            break;
        }
    }
    Ok(samples)
}
