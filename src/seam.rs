//! The seam: a polyline of tool poses travelled at constant speed, sampled once per control
//! period.
//!
//! Positions move linearly along each segment at `speed` (length unit/s); the orientation turns
//! about one fixed axis per segment at the rate that makes it arrive with the position (slerp).
//! Step `k` is at time `k · dt` and arc length `min(k · speed · dt, length)`.

use nalgebra::{Rotation3, Vector3};

use crate::kinematics::{Pose, rotation_vector};

/// Largest rotation (rad) between two consecutive seam poses: near a half turn the direction
/// of the slerp is undefined.
pub const MAX_SEGMENT_ROTATION_RAD: f64 = 179.0 * std::f64::consts::PI / 180.0;

/// Which part of the tool pose a step must achieve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskMode {
    /// Position and full orientation: a 6-D task.
    Pose,
    /// Position and approach (torch) axis; the rotation about the torch axis is free: a 5-D task
    /// with one more degree of redundancy.
    TorchAxis,
}

impl TaskMode {
    /// The task dimension `m` (6 or 5).
    pub fn dimension(self) -> usize {
        match self {
            Self::Pose => 6,
            Self::TorchAxis => 5,
        }
    }
}

/// One straight segment of the seam, from waypoint `i` to `i + 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    start: Pose,
    /// End position minus start position (length unit).
    displacement: Vector3<f64>,
    /// Rotation vector of `R_start⁻¹ R_end`, in the start frame (rad).
    turn: Vector3<f64>,
    /// Arc length at the start of the segment (length unit).
    offset: f64,
    /// Length of the segment (length unit, positive).
    length: f64,
}

/// A validated seam: waypoints, speed, control period, task mode and how far a run may stray
/// from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Seam {
    segments: Vec<Segment>,
    last: Pose,
    length: f64,
    speed: f64,
    dt: f64,
    task: TaskMode,
    bounds: TrackingBounds,
}

/// How far the tool may be from the seam pose of a step before a run fails: a seam that
/// leaves the workspace, or that the joint limits do not let a controller follow, shows up as
/// a growing tracking error, and these bounds turn it into an error naming the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingBounds {
    /// Largest distance of the tool point from its seam position (length unit).
    pub position: f64,
    /// Largest orientation error (rad): the rotation angle for the `pose` task, the angle
    /// between approach axes for `torch_axis`.
    pub orientation: f64,
}

impl TrackingBounds {
    /// No bound at all: every tracking error is accepted.
    pub const NONE: Self = Self { position: f64::INFINITY, orientation: f64::INFINITY };
}

/// Why a list of waypoints is not a seam; the index is that of the offending waypoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SeamDefect {
    /// Fewer than two waypoints.
    TooFewPoints,
    /// Waypoint `i` has the same position as waypoint `i − 1`.
    ZeroLengthSegment(usize),
    /// Waypoint `i` is turned by this angle (rad) against waypoint `i − 1`, more than
    /// [`MAX_SEGMENT_ROTATION_RAD`].
    RotationTooLarge(usize, f64),
}

impl Seam {
    /// A seam through `waypoints` (tool poses in the base frame), travelled at `speed`
    /// (length unit/s, positive) and sampled every `dt` (s, positive), with no tracking bounds
    /// ([`TrackingBounds::NONE`]; see [`Seam::with_bounds`]).
    pub fn new(
        waypoints: &[Pose],
        speed: f64,
        dt: f64,
        task: TaskMode,
    ) -> Result<Self, SeamDefect> {
        let (true, Some(last)) = (waypoints.len() >= 2, waypoints.last()) else {
            return Err(SeamDefect::TooFewPoints);
        };
        let mut segments = Vec::with_capacity(waypoints.len() - 1);
        let mut offset = 0.0;
        for (i, pair) in waypoints.windows(2).enumerate() {
            let (start, end) = (pair[0], pair[1]);
            let displacement = end.position - start.position;
            let length = displacement.norm();
            if length == 0.0 {
                return Err(SeamDefect::ZeroLengthSegment(i + 1));
            }
            let turn = rotation_vector(&(start.rotation.inverse() * end.rotation));
            if turn.norm() > MAX_SEGMENT_ROTATION_RAD {
                return Err(SeamDefect::RotationTooLarge(i + 1, turn.norm()));
            }
            segments.push(Segment {
                start,
                displacement,
                turn,
                offset,
                length,
            });
            offset += length;
        }
        Ok(Self {
            segments,
            last: *last,
            length: offset,
            speed,
            dt,
            task,
            bounds: TrackingBounds::NONE,
        })
    }

    /// The same seam with tracking `bounds`.
    pub fn with_bounds(self, bounds: TrackingBounds) -> Self {
        Self { bounds, ..self }
    }

    /// How far a run may stray from the seam.
    pub fn bounds(&self) -> TrackingBounds {
        self.bounds
    }

    /// Total length of the position polyline (length unit).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Travel speed (length unit/s).
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Control period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The task mode.
    pub fn task(&self) -> TaskMode {
        self.task
    }

    /// The number of control steps `N = ceil(length / speed / dt)`; a quotient within a
    /// relative 1e-9 of an integer counts as that integer, so that 8 in at 0.5 in/s and
    /// `dt = 0.04` s gives 400 steps, not 401. Poses are defined for steps `0..=N`.
    pub fn step_count(&self) -> usize {
        let steps = self.length / self.speed / self.dt;
        let nearest = steps.round();
        let steps = if (steps - nearest).abs() <= 1e-9 * nearest.max(1.0) {
            nearest
        } else {
            steps.ceil()
        };
        (steps as usize).max(1)
    }

    /// Duration of the travel, `length / speed` (s).
    pub fn duration(&self) -> f64 {
        self.length / self.speed
    }

    /// The pose at arc length `s` (length unit), clamped to `[0, length]`.
    pub fn pose_at_arc_length(&self, s: f64) -> Pose {
        if s >= self.length {
            return self.last;
        }
        let s = s.max(0.0);
        let index = self
            .segments
            .partition_point(|segment| segment.offset <= s)
            .saturating_sub(1);
        let segment = &self.segments[index];
        let fraction = ((s - segment.offset) / segment.length).clamp(0.0, 1.0);
        Pose {
            position: segment.start.position + segment.displacement * fraction,
            rotation: segment.start.rotation * Rotation3::new(segment.turn * fraction),
        }
    }

    /// The desired pose at step `k` (time `k · dt`); steps past the end stay at the last pose.
    pub fn desired_pose(&self, k: usize) -> Pose {
        self.pose_at_arc_length(k as f64 * self.speed * self.dt)
    }

    /// The waypoint positions, first to last: the position polyline (length unit).
    pub fn waypoint_positions(&self) -> Vec<Vector3<f64>> {
        let mut positions: Vec<Vector3<f64>> =
            self.segments.iter().map(|segment| segment.start.position).collect();
        positions.push(self.last.position);
        positions
    }

    /// The first pose.
    pub fn first_pose(&self) -> Pose {
        self.segments[0].start
    }

    /// The last pose.
    pub fn last_pose(&self) -> Pose {
        self.last
    }
}
