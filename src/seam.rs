//! The seam: tool poses joined by straight segments and circular arcs, travelled at constant
//! speed, sampled once per control period.
//!
//! Positions move along each segment at `speed` (length unit/s): on a straight line, or on the
//! circle through three consecutive waypoints when the middle one is an arc's via point. The
//! orientation turns about one fixed axis per segment (waypoint to waypoint) at the rate that
//! makes it arrive with the position: a slerp by the fraction of the segment's arc length.
//! Step `k` is at time `k · dt` and arc length `min(k · speed · dt, length)`; positions on an
//! arc are evaluated on the circle itself, not on a chord.

use nalgebra::{Rotation3, Vector3};

use crate::kinematics::{Pose, rotation_vector};
use crate::task::TaskMode;

/// Largest rotation (rad) between two consecutive seam poses: near a half turn the direction
/// of the slerp is undefined.
pub const MAX_SEGMENT_ROTATION_RAD: f64 = 179.0 * std::f64::consts::PI / 180.0;

/// Most times the circle's radius may exceed the longer of an arc's two chords: beyond it the
/// three points are as good as collinear and the circle is ill-conditioned.
pub const MAX_ARC_RADIUS_PER_CHORD: f64 = 1e6;

/// The circle of one arc of the seam: from waypoint `via − 1` through `via` to `via + 1`,
/// turning counterclockwise about `axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircularArc {
    /// Index of the waypoint the arc passes through (its middle point).
    pub via: usize,
    /// Centre of the circle (length unit).
    pub center: Vector3<f64>,
    /// First waypoint minus the centre (length unit; its norm is the radius).
    pub start_radial: Vector3<f64>,
    /// Unit normal of the circle's plane; the arc turns counterclockwise about it.
    pub axis: Vector3<f64>,
    /// Angle swept from the first to the last waypoint (rad, in `(0, 2π)`).
    pub sweep: f64,
}

impl CircularArc {
    /// The radius (length unit).
    pub fn radius(&self) -> f64 {
        self.start_radial.norm()
    }

    /// The arc length (length unit).
    pub fn length(&self) -> f64 {
        self.radius() * self.sweep
    }

    /// The largest distance (length unit) of a point of the arc from `point`: the circle's
    /// farthest point from it when the arc contains that point, else the farther end.
    pub fn farthest_distance_from(&self, point: &Vector3<f64>) -> f64 {
        let piece = ArcPiece::new(self.center, self.start_radial, self.axis, self.sweep);
        piece.farthest_distance_from(point)
    }
}

/// The part of an arc's circle between two consecutive waypoints.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ArcPiece {
    center: Vector3<f64>,
    /// Start position minus the centre (length unit).
    radial: Vector3<f64>,
    /// `axis × radial`: the start tangent scaled to the radius (length unit).
    tangential: Vector3<f64>,
    /// Angle swept (rad, in `(0, 2π)`).
    sweep: f64,
}

impl ArcPiece {
    fn new(center: Vector3<f64>, radial: Vector3<f64>, axis: Vector3<f64>, sweep: f64) -> Self {
        Self { center, radial, tangential: axis.cross(&radial), sweep }
    }

    /// The position at `fraction` of the sweep (length unit).
    fn position(&self, fraction: f64) -> Vector3<f64> {
        let (sin, cos) = (self.sweep * fraction).sin_cos();
        self.center + self.radial * cos + self.tangential * sin
    }

    fn length(&self) -> f64 {
        self.radial.norm() * self.sweep
    }

    /// `|center + radial cos φ + tangential sin φ − point|` is largest where
    /// `A cos φ + B sin φ` is, `A = (center − point)·radial`, `B = (center − point)·tangential`:
    /// at `φ = atan2(B, A)` if the piece reaches it, else at an end.
    fn farthest_distance_from(&self, point: &Vector3<f64>) -> f64 {
        let offset = self.center - point;
        let (a, b) = (offset.dot(&self.radial), offset.dot(&self.tangential));
        let peak = b.atan2(a).rem_euclid(std::f64::consts::TAU);
        let extreme = if peak <= self.sweep {
            a.hypot(b)
        } else {
            let (sin, cos) = self.sweep.sin_cos();
            a.max(a * cos + b * sin)
        };
        let squared = offset.norm_squared() + self.radial.norm_squared() + 2.0 * extreme;
        squared.max(0.0).sqrt()
    }
}

/// How a segment gets from its start to its end position.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Course {
    /// A straight line: end position minus start position (length unit).
    Line(Vector3<f64>),
    /// A piece of an arc's circle.
    Arc(ArcPiece),
}

/// One segment of the seam, from waypoint `i` to `i + 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    start: Pose,
    course: Course,
    /// Rotation vector of `R_start⁻¹ R_end`, in the start frame (rad).
    turn: Vector3<f64>,
    /// Arc length at the start of the segment (length unit).
    offset: f64,
    /// Length of the segment along its course (length unit, positive).
    length: f64,
}

/// A validated seam: waypoints, speed, control period, task mode and how far a run may stray
/// from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Seam {
    segments: Vec<Segment>,
    arcs: Vec<CircularArc>,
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
    /// Entry `entry` of the arc list names waypoint `via`, which is not an interior waypoint
    /// (`1 ≤ via ≤ n − 2`).
    ArcViaOutOfRange {
        /// Index into the arc list.
        entry: usize,
        /// The waypoint index it gives.
        via: usize,
    },
    /// Entry `entry` of the arc list does not come at least two waypoints after the previous
    /// entry: the list must increase, and two arcs cannot share a segment.
    ArcsOverlap {
        /// Index into the arc list.
        entry: usize,
    },
    /// The arc through waypoint `via` starts and ends at the same position: three points on a
    /// circle must be distinct (a full circle takes two arcs).
    ArcEndsCoincide(usize),
    /// The three waypoints of the arc through waypoint `via` are collinear, or so nearly that
    /// the circle's radius would exceed [`MAX_ARC_RADIUS_PER_CHORD`] times the longer chord.
    CollinearArc(usize),
}

impl Seam {
    /// A seam through `waypoints` (tool poses in the base frame) joined by straight segments,
    /// travelled at `speed` (length unit/s, positive) and sampled every `dt` (s, positive), with
    /// no tracking bounds ([`TrackingBounds::NONE`]; see [`Seam::with_bounds`]).
    pub fn new(
        waypoints: &[Pose],
        speed: f64,
        dt: f64,
        task: TaskMode,
    ) -> Result<Self, SeamDefect> {
        Self::with_arcs(waypoints, &[], speed, dt, task)
    }

    /// [`Seam::new`] with circular arcs: each waypoint index `i` in `arc_via` (increasing, at
    /// least two apart, `1 ≤ i ≤ n − 2`) makes waypoints `i − 1`, `i`, `i + 1` one arc of the
    /// circle through them; the other segments are straight.
    pub fn with_arcs(
        waypoints: &[Pose],
        arc_via: &[usize],
        speed: f64,
        dt: f64,
        task: TaskMode,
    ) -> Result<Self, SeamDefect> {
        let (true, Some(last)) = (waypoints.len() >= 2, waypoints.last()) else {
            return Err(SeamDefect::TooFewPoints);
        };
        let mut turns = Vec::with_capacity(waypoints.len() - 1);
        for (i, pair) in waypoints.windows(2).enumerate() {
            let (start, end) = (pair[0], pair[1]);
            if (end.position - start.position).norm() == 0.0 {
                return Err(SeamDefect::ZeroLengthSegment(i + 1));
            }
            let turn = rotation_vector(&(start.rotation.inverse() * end.rotation));
            if turn.norm() > MAX_SEGMENT_ROTATION_RAD {
                return Err(SeamDefect::RotationTooLarge(i + 1, turn.norm()));
            }
            turns.push(turn);
        }
        let arcs = circular_arcs(waypoints, arc_via)?;
        let mut segments = Vec::with_capacity(waypoints.len() - 1);
        // Segment `i` is the first piece of an arc through waypoint `i + 1`, or its second
        // piece when the arc is through `i`.
        let mut arc_of_segment = vec![None; waypoints.len() - 1];
        for arc in &arcs {
            arc_of_segment[arc.via - 1] = Some(arc);
            arc_of_segment[arc.via] = Some(arc);
        }
        let mut offset = 0.0;
        for (i, ((pair, turn), arc)) in waypoints.windows(2).zip(turns).zip(arc_of_segment).enumerate() {
            let (start, end) = (pair[0], pair[1]);
            let course = match arc {
                Some(arc) => Course::Arc(arc_piece(arc, waypoints, i)),
                None => Course::Line(end.position - start.position),
            };
            let length = match &course {
                Course::Line(displacement) => displacement.norm(),
                Course::Arc(piece) => piece.length(),
            };
            segments.push(Segment { start, course, turn, offset, length });
            offset += length;
        }
        Ok(Self {
            segments,
            arcs,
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

    /// Total length of the position path, lines and arcs (length unit).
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
        let position = match &segment.course {
            Course::Line(displacement) => segment.start.position + displacement * fraction,
            Course::Arc(piece) => piece.position(fraction),
        };
        Pose { position, rotation: segment.start.rotation * Rotation3::new(segment.turn * fraction) }
    }

    /// The desired pose at step `k` (time `k · dt`); steps past the end stay at the last pose.
    pub fn desired_pose(&self, k: usize) -> Pose {
        self.pose_at_arc_length(k as f64 * self.speed * self.dt)
    }

    /// The arcs of the seam, in order.
    pub fn arcs(&self) -> &[CircularArc] {
        &self.arcs
    }

    /// Points along the position path, first to last (length unit): the waypoints, and on
    /// every arc as many equally spaced points between them as keep each chord within
    /// `max_chord_error` (length unit, positive) of the circle. For a seam without arcs these
    /// are exactly the waypoints.
    pub fn path_polyline(&self, max_chord_error: f64) -> Vec<Vector3<f64>> {
        /// Most points per arc piece, whatever the tolerance.
        const MAX_POINTS_PER_PIECE: f64 = 1e5;
        let mut points = Vec::with_capacity(self.segments.len() + 1);
        for segment in &self.segments {
            match &segment.course {
                Course::Line(_) => points.push(segment.start.position),
                Course::Arc(piece) => {
                    // A chord spanning angle Δ is at most R (1 − cos(Δ/2)) from the circle.
                    let radius = piece.radial.norm();
                    let step = 2.0 * (1.0 - max_chord_error / radius).clamp(-1.0, 1.0).acos();
                    let count = (piece.sweep / step).ceil().clamp(1.0, MAX_POINTS_PER_PIECE) as usize;
                    points.push(segment.start.position);
                    points.extend((1..count).map(|k| piece.position(k as f64 / count as f64)));
                }
            }
        }
        points.push(self.last.position);
        points
    }

    /// The waypoint positions, first to last (length unit); arcs run between them (see
    /// [`Seam::path_polyline`]).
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

/// The circles of the arcs through `arc_via` (waypoint indices), checked.
fn circular_arcs(waypoints: &[Pose], arc_via: &[usize]) -> Result<Vec<CircularArc>, SeamDefect> {
    let mut arcs = Vec::with_capacity(arc_via.len());
    for (entry, &via) in arc_via.iter().enumerate() {
        if via == 0 || via + 1 >= waypoints.len() {
            return Err(SeamDefect::ArcViaOutOfRange { entry, via });
        }
        if entry > 0 && via < arc_via[entry - 1] + 2 {
            return Err(SeamDefect::ArcsOverlap { entry });
        }
        let [first, middle, last] = [via - 1, via, via + 1].map(|i| waypoints[i].position);
        if first == last {
            return Err(SeamDefect::ArcEndsCoincide(via));
        }
        let (to_middle, to_last) = (middle - first, last - first);
        let normal = to_middle.cross(&to_last);
        if normal.norm_squared() == 0.0 {
            return Err(SeamDefect::CollinearArc(via));
        }
        // Circumcentre of the triangle, relative to its first corner.
        let center = first
            + (to_last * to_middle.norm_squared() - to_middle * to_last.norm_squared()).cross(&normal)
                / (2.0 * normal.norm_squared());
        let start_radial = first - center;
        let longer_chord = to_middle.norm().max((last - middle).norm());
        let radius = start_radial.norm();
        if radius.is_nan() || radius > MAX_ARC_RADIUS_PER_CHORD * longer_chord {
            return Err(SeamDefect::CollinearArc(via));
        }
        let axis = normal.normalize();
        // Going counterclockwise about `axis` from the first point, the middle one comes first.
        let sweep = turning_angle(&start_radial, &(last - center), &axis);
        arcs.push(CircularArc { via, center, start_radial, axis, sweep });
    }
    Ok(arcs)
}

/// The counterclockwise angle about `axis` from `from` to `to` (rad, in `[0, 2π)`).
fn turning_angle(from: &Vector3<f64>, to: &Vector3<f64>, axis: &Vector3<f64>) -> f64 {
    axis.dot(&from.cross(to)).atan2(from.dot(to)).rem_euclid(std::f64::consts::TAU)
}

/// The piece of `arc` from waypoint `i` to `i + 1` (`i` is `arc.via − 1` or `arc.via`).
fn arc_piece(arc: &CircularArc, waypoints: &[Pose], i: usize) -> ArcPiece {
    let radial = waypoints[i].position - arc.center;
    let sweep = turning_angle(&radial, &(waypoints[i + 1].position - arc.center), &arc.axis);
    ArcPiece::new(arc.center, radial, arc.axis, sweep)
}
