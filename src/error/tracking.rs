//! How a run lost the seam, as plain data: where the tool first passed the tracking bound,
//! how far off it got ([`TrackingLoss`]), and what blocked the controller there
//! ([`BlockingCause`], diagnosed by [`crate::planner::diagnose`]).

use std::fmt;

use crate::units::LengthUnit;

/// One joint at or beyond a position limit.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitContact {
    /// 0-based joint index.
    pub joint: usize,
    /// `q<i> <name>`.
    pub label: String,
    /// Whether it is the maximum (else the minimum).
    pub max: bool,
    /// The limit (rad / length unit).
    pub limit: f64,
    /// The joint's value (rad / length unit).
    pub value: f64,
    /// Whether the joint is revolute (its values print in degrees).
    pub revolute: bool,
}

/// What blocked a controller at the step where it lost the seam.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockingCause {
    /// The step looked at.
    pub step: usize,
    /// Joints at or beyond a position limit there.
    pub position_limits: Vec<LimitContact>,
    /// Labels (`q<i> <name>`) of the joints commanded at or above their rate limit at the
    /// step or the one before.
    pub rate_saturated: Vec<String>,
    /// Smallest singular value of the Jacobian at the step.
    pub sigma_min: f64,
    /// Largest singular value.
    pub sigma_max: f64,
    /// Whether the Jacobian counts as singular there
    /// (`σ_min ≤` [`crate::controller::SINGULAR_TOLERANCE`] `· σ_max`).
    pub singular: bool,
    /// The paper's singular state the configuration is at or near, in words.
    pub singular_state: Option<String>,
    /// Why the seam pose of the step is out of reach, when it is at every tilt.
    pub out_of_reach: Option<String>,
}

impl BlockingCause {
    /// Whether nothing was found that blocks the controller: no limit, a regular Jacobian away
    /// from the paper's singular states, the pose in reach.
    pub fn is_clear(&self) -> bool {
        self.position_limits.is_empty()
            && self.rate_saturated.is_empty()
            && !self.singular
            && self.singular_state.is_none()
            && self.out_of_reach.is_none()
    }
}

impl fmt::Display for LimitContact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let side = if self.max { "max" } else { "min" };
        let beyond = if self.max { self.value > self.limit } else { self.value < self.limit };
        let at = if beyond { "beyond" } else { "at" };
        if self.revolute {
            write!(f, "{} {at} its {side} {:.4} deg ({:.4} deg)", self.label, self.limit.to_degrees(), self.value.to_degrees())
        } else {
            write!(f, "{} {at} its {side} {:.4} ({:.4})", self.label, self.limit, self.value)
        }
    }
}

impl fmt::Display for BlockingCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = Vec::new();
        if let Some(reach) = &self.out_of_reach {
            parts.push(reach.clone());
        }
        if !self.position_limits.is_empty() {
            let limits: Vec<String> = self.position_limits.iter().map(ToString::to_string).collect();
            parts.push(format!("position limit: {}", limits.join(", ")));
        }
        if !self.rate_saturated.is_empty() {
            parts.push(format!("at or above the rate limit: {}", self.rate_saturated.join(", ")));
        }
        let ratio = if self.sigma_max > 0.0 { self.sigma_min / self.sigma_max } else { 0.0 };
        let regular = if self.singular { "singular" } else { "regular" };
        let state = self.singular_state.as_ref().map(|s| format!(", {s}")).unwrap_or_default();
        parts.push(format!("sigma_min = {:.3e} ({ratio:.1e} of sigma_max, {regular}){state}", self.sigma_min));
        if self.is_clear() {
            parts.push("no limit, singularity or reach blocks it: the controller's own step falls behind".into());
        }
        write!(f, "at step {}: {}", self.step, parts.join("; "))
    }
}

/// `value` rounded to 6 significant digits, so that a bound derived from the robot prints as
/// a person would write it.
pub(crate) fn rounded(value: f64) -> f64 {
    if value == 0.0 || !value.is_finite() {
        return value;
    }
    let scale = 10f64.powi(6 - value.abs().log10().ceil() as i32);
    (value * scale).round() / scale
}

/// Which tracking error left its bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackedQuantity {
    /// The distance of the tool point from its seam position.
    Position,
    /// The orientation error.
    Orientation,
}

/// The tool left the seam: where it first passed the bound, how far off it got, and what
/// blocked the controller there.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingLoss {
    /// Which error.
    pub quantity: TrackedQuantity,
    /// The first step beyond the bound.
    pub first_step: usize,
    /// Its time (s).
    pub first_time: f64,
    /// The error there (length unit, or rad).
    pub first_error: f64,
    /// The step with the largest error, over the whole run.
    pub worst_step: usize,
    /// The largest error (length unit, or rad).
    pub worst_error: f64,
    /// The bound (length unit, or rad).
    pub bound: f64,
    /// The length unit.
    pub unit: LengthUnit,
    /// What blocked the controller at the first step beyond the bound (boxed: it lists
    /// joints, and errors stay small).
    pub cause: Box<BlockingCause>,
}

impl TrackingLoss {
    /// Where and by how much the tool left the seam, on one line, without the cause.
    pub fn summary(&self) -> String {
        let (what, field, unit, scale) = match self.quantity {
            TrackedQuantity::Position => ("the tool point is", "max_position_error", self.unit.symbol(), 1.0),
            TrackedQuantity::Orientation => {
                ("the tool is turned", "max_orientation_error_deg", "deg", 180.0 / std::f64::consts::PI)
            }
        };
        format!(
            "step {} (t = {:.3} s): {what} {:.4} {unit} off the seam, beyond seam.{field} = {} {unit}, and up to {:.4} {unit} (step {})",
            self.first_step,
            self.first_time,
            self.first_error * scale,
            rounded(self.bound * scale),
            self.worst_error * scale,
            self.worst_step,
        )
    }
}

impl fmt::Display for TrackingLoss {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}; blocked {}", self.summary(), self.cause)
    }
}

