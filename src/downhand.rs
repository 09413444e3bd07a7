//! Downhand welding: the angle between the torch axis and gravity, as a task of the QP.
//!
//! A weld is best made flat ("downhand"): the torch axis (the tool's z axis, pointing into the
//! work) along gravity. Gravity is given in the world frame, the frame after the chain's
//! leading positioner joints (frame 2 of the paper's table → rotary → tilt → arm chain; see
//! [`crate::robot::Robot::world_frame`]): it is fixed to the floor, and the positioner turns
//! the workpiece under the torch.
//!
//! With `u` the torch axis and `g₀ = R_w g` gravity, both in the table (base) frame,
//!
//! ```text
//! θ = ∠(u, g₀) = atan2(‖u × g₀‖, u·g₀)
//! ∂cos θ/∂q_j = J_ω,jᵀ (u × g₀)    for joints after the world frame, 0 for the positioner's
//! ∂θ/∂q_j     = −∂cos θ/∂q_j / sin θ
//! ```
//!
//! (a joint before the world frame turns `u` and `g₀` together). The torch's direction in the
//! world thus depends on the arm joints alone; the positioner enters through the seam, which
//! is fixed to the table: turning the table makes the arm turn to keep tracking.
//!
//! In the QP ([`crate::controller::qp`]) the bound becomes one soft inequality row with a slack
//! `σ ≥ 0` (rad/s) of linear cost [`BOUND_PENALTY`] `· σ`:
//!
//! ```text
//! ∇θᵀ qd − σ ≤ (θ_max − θ) / dt
//! ```
//!
//! the linearised `θ_{k+1} ≤ θ_max`. Within the bound the row stops the angle from growing past
//! it; outside, the right side is negative and the penalty pulls `θ` down as fast as the rate
//! and position bounds allow (the damping `λ‖qd‖²` is the only other cost of speed). A linear
//! penalty is exact: whenever the bound can be held with a tracking slack `‖s‖` below
//! `BOUND_PENALTY · ‖∇θ‖ / w_t` (1e-4 length unit/s or rad/s with the defaults), it is held, so
//! it ranks above the manipulability ascent (`α ∇w`, 3e-3 at most on the paper's chain) and
//! below tracking: where the seam makes the bound impossible the slack absorbs it, and the step
//! is reported ([`DownhandStep::Exceeded`]). The optional `weight` adds `−weight · ∇cos θᵀ qd`
//! to the cost, a pull toward gravity inside the bound that, like the manipulability ascent,
//! vanishes where it is reached (`∇cos θ = 0` at `θ = 0`).

use nalgebra::Vector3;

use crate::kinematics::{Chain, Configuration, Frames, JointVector, forward_kinematics};

/// Linear cost of the bound's slack `σ` (s/rad): large against the manipulability ascent and
/// the damping, small against the tracking weight (see the module docs).
pub const BOUND_PENALTY: f64 = 0.1;

/// A step counts as holding the bound when it ends within `max_angle + HOLD_TOLERANCE` (rad,
/// 0.01°): the row is the linearised bound, and one step's second-order error is of order
/// `dt² ‖qd‖²` (0.0057° at 0.25 rad/s per joint and dt = 0.04 s); the next step corrects it.
pub const HOLD_TOLERANCE: f64 = 1.745_329_251_994_33e-4;

/// A step approaches the bound when it decreases the angle by more than this (rad): well below
/// any real approach (a rate-limited one decreases it by 1e-3 rad per step), well above the
/// round-off of a step that holds it.
pub const MIN_DECREASE: f64 = 1e-9;

/// Below this `sin θ` the angle's gradient is taken as zero: at `θ = 0` (and `π`) its
/// direction is undefined.
const MIN_SINE: f64 = 1e-9;

/// `[downhand]`, validated: gravity, the bound and the pull toward gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Downhand {
    /// Unit direction of gravity in the world frame (frame [`Self::world_frame`]).
    pub gravity: Vector3<f64>,
    /// `θ_max`: the largest angle between the torch axis and gravity (rad).
    pub max_angle: f64,
    /// The pull toward gravity: weight of `−∇cos θᵀ qd` in the QP cost (s); 0 for none.
    pub weight: f64,
    /// The index of the world frame among the chain's frames `0..=n`: the number of leading
    /// positioner joints.
    pub world_frame: usize,
}

/// The bound's row for one QP step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DownhandRow {
    /// `θ(q_k)` (rad).
    pub angle: f64,
    /// `∇θ` (rad/rad, rad per length unit; padded), zero where `sin θ` vanishes.
    pub gradient: JointVector,
    /// The right side `(θ_max − θ)/dt` (rad/s).
    pub bound: f64,
    /// The pull's linear cost `−weight · ∇cos θ` (s/rad; padded).
    pub pull: JointVector,
}

/// What one step `q_k → q_{k+1}` did to the angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DownhandStep {
    /// It ends within the bound (and [`HOLD_TOLERANCE`]).
    Held,
    /// It ends outside the bound and decreases the angle (by more than [`MIN_DECREASE`]).
    Reaching,
    /// It ends outside the bound without decreasing the angle: it left the bound, or stays
    /// outside it without approaching.
    Exceeded,
}

/// Where a run of torch angles `angle` (rad, one per record) reaches the bound `max_angle`
/// (rad) and where it leaves it again: the first record within the bound (and
/// [`HOLD_TOLERANCE`]), and the first record past it from then on. A run holds the bound when
/// it reaches it and never leaves.
pub fn reached_and_left(angle: &[f64], max_angle: f64) -> (Option<usize>, Option<usize>) {
    let within = |a: f64| a <= max_angle + HOLD_TOLERANCE;
    let reached = angle.iter().position(|&a| within(a));
    let left = reached.and_then(|first| (first..angle.len()).find(|&k| !within(angle[k])));
    (reached, left)
}

impl DownhandStep {
    /// The step from angle `now` to angle `next` (rad) against the bound `max_angle` (rad).
    pub fn of(now: f64, next: f64, max_angle: f64) -> Self {
        if next <= max_angle + HOLD_TOLERANCE {
            Self::Held
        } else if next < now - MIN_DECREASE {
            Self::Reaching
        } else {
            Self::Exceeded
        }
    }

    /// The suffix of the CSV status (`+downhand_reaching`, `+downhand_exceeded`; empty when
    /// held).
    pub fn status_suffix(self) -> &'static str {
        match self {
            Self::Held => "",
            Self::Reaching => "+downhand_reaching",
            Self::Exceeded => "+downhand_exceeded",
        }
    }
}

impl Downhand {
    /// Gravity in the table (base) frame at `frames`: `R_w g`.
    pub fn gravity_in_table(&self, frames: &Frames) -> Vector3<f64> {
        frames.frame(self.world_frame).rotation * self.gravity
    }

    /// `θ`, the angle between the torch axis and gravity at `frames` (rad, in `[0, π]`).
    pub fn angle(&self, frames: &Frames) -> f64 {
        let torch = frames.tool().rotation.matrix().column(2).into_owned();
        let gravity = self.gravity_in_table(frames);
        torch.cross(&gravity).norm().atan2(torch.dot(&gravity))
    }

    /// `θ` at the joint vector `q` (rad / length unit, padded) of `chain` (rad).
    pub fn angle_at(&self, chain: &Chain, q: &JointVector) -> f64 {
        self.angle(&forward_kinematics(chain, q))
    }

    /// `θ` (rad) and `∇cos θ` (1/rad, 1/length unit; padded) at `configuration`.
    pub fn angle_and_cosine_gradient(&self, configuration: &Configuration) -> (f64, JointVector) {
        let frames = configuration.frames();
        let torch = frames.tool().rotation.matrix().column(2).into_owned();
        let gravity = self.gravity_in_table(frames);
        let normal = torch.cross(&gravity);
        let angle = normal.norm().atan2(torch.dot(&gravity));
        let angular = configuration.jacobian().fixed_rows::<3>(3);
        let mut gradient = JointVector::zeros();
        for j in self.world_frame..configuration.dof() {
            gradient[j] = angular.column(j).dot(&normal);
        }
        (angle, gradient)
    }

    /// `θ` (rad) and `∇θ` (rad/rad, rad per length unit; padded) at `configuration`; the
    /// gradient is zero where `sin θ < 1e-9` (its direction is undefined there).
    pub fn angle_and_gradient(&self, configuration: &Configuration) -> (f64, JointVector) {
        let (angle, cosine_gradient) = self.angle_and_cosine_gradient(configuration);
        (angle, angle_gradient(angle, &cosine_gradient))
    }

    /// The QP row of one step of `dt` (s) from `configuration` (see the module docs).
    pub fn row(&self, configuration: &Configuration, dt: f64) -> DownhandRow {
        let (angle, cosine_gradient) = self.angle_and_cosine_gradient(configuration);
        DownhandRow {
            angle,
            gradient: angle_gradient(angle, &cosine_gradient),
            bound: (self.max_angle - angle) / dt,
            pull: cosine_gradient * -self.weight,
        }
    }
}

/// `∇θ = −∇cos θ / sin θ`, zero where `sin θ` vanishes.
fn angle_gradient(angle: f64, cosine_gradient: &JointVector) -> JointVector {
    let sine = angle.sin();
    if sine < MIN_SINE { JointVector::zeros() } else { cosine_gradient * (-1.0 / sine) }
}
