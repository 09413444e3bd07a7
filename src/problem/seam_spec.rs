//! The `[seam]` section: the path the tool must follow, its points inline or from a CSV file.

use std::io::Read;

use serde::Deserialize;

use super::Origin;
use super::parse::Checker;
use crate::error::{Error, Result};
use crate::kinematics::Pose;
use crate::robot::Robot;
use crate::seam::{Seam, SeamDefect, TrackingBounds};
use crate::task::TaskMode;

/// Largest |coordinate| of a seam point (length unit).
const MAX_COORDINATE: f64 = 1e6;
/// Largest |Euler angle| of a seam point (deg).
const MAX_ANGLE_DEG: f64 = 3600.0;
/// Most control steps a run may take: the trajectory is held in memory, about 250 bytes a
/// step, and smoothed after.
const MAX_STEPS: usize = 1_000_000;
/// Most seam points (about 250 bytes each in memory); a seam with more points than steps is
/// sampled more coarsely than it is given anyway.
const MAX_POINTS: usize = 1_000_000;
/// Largest `points_file` read (bytes): 64 MiB.
const MAX_POINTS_FILE_BYTES: u64 = 64 << 20;
/// The header a `points_file` must have: position (length unit), ZYX Euler angles (deg).
pub const POINTS_FILE_COLUMNS: [&str; 6] = ["x", "y", "z", "alpha", "beta", "gamma"];
/// Default `max_position_error`, as a fraction of the robot's length scale (sum of |a| and
/// |d|): 0.45 in for the paper's robot, some thousand times what the controllers leave on its
/// examples, so only a seam the robot cannot follow trips it.
const DEFAULT_POSITION_BOUND_FRACTION: f64 = 0.01;
/// Default `max_orientation_error_deg` (deg).
const DEFAULT_ORIENTATION_BOUND_DEG: f64 = 5.0;

/// `[seam]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeamSpec {
    /// Waypoints `[x, y, z, alpha, beta, gamma]`: tool point (length unit) and ZYX Euler
    /// angles (deg), `R = Rz(alpha) Ry(beta) Rx(gamma)`, in the base (table) frame. Exactly
    /// one of `points` and `points_file` is given.
    pub points: Option<Vec<[f64; 6]>>,
    /// A CSV file of waypoints, relative to the problem file: header
    /// `x,y,z,alpha,beta,gamma`, then one point per row, in the units of `points`.
    pub points_file: Option<String>,
    /// Waypoint indices (0-based, increasing, at least two apart, `1 ≤ i ≤ n − 2`) through
    /// which the seam runs on a circular arc, from point `i − 1` through `i` to `i + 1`.
    #[serde(default)]
    pub arc_via: Vec<usize>,
    /// Travel speed along the position path (length unit/s).
    pub speed: f64,
    /// Control period (s).
    pub dt: f64,
    /// `pose` (6-D, default) or `torch_axis` (5-D: rotation about the torch axis free).
    #[serde(default = "pose_task")]
    pub task: TaskMode,
    /// A run fails when the tool point is farther than this from its seam position at any
    /// step (length unit); default 1 % of the robot's length scale (sum of |a| and |d|).
    pub max_position_error: Option<f64>,
    /// A run fails when the orientation error exceeds this at any step (deg); default 5.
    pub max_orientation_error_deg: Option<f64>,
}

fn pose_task() -> TaskMode {
    TaskMode::Pose
}

/// Where the seam's points came from, to name a point in messages.
enum PointSource {
    /// `seam.points` in the problem file.
    Inline,
    /// `seam.points_file`: the file's name and the row of every point (numbered as a
    /// spreadsheet shows them: the header is row 1).
    File { name: String, rows: Vec<u64> },
}

impl PointSource {
    /// The field of point `i`.
    fn point(&self, i: usize) -> String {
        match self {
            Self::Inline => format!("seam.points[{i}]"),
            Self::File { name, rows } => format!("seam.points_file: {name} row {}", rows[i]),
        }
    }

    /// The field of value `c` (0–5) of point `i`.
    fn value(&self, i: usize, c: usize) -> String {
        match self {
            Self::Inline => format!("seam.points[{i}][{c}]"),
            Self::File { .. } => format!("{}, column {}", self.point(i), POINTS_FILE_COLUMNS[c]),
        }
    }

    /// Point `i` named inside a message about another point.
    fn reference(&self, i: usize) -> String {
        match self {
            Self::Inline => format!("seam.points[{i}]"),
            Self::File { rows, .. } => format!("row {}", rows[i]),
        }
    }

    /// Point `i` named in a message about an arc (the file named too).
    fn standalone(&self, i: usize) -> String {
        match self {
            Self::Inline => format!("seam.points[{i}]"),
            Self::File { name, rows } => format!("row {} of {name}", rows[i]),
        }
    }

    /// The three points of the arc through point `via`.
    fn arc_points(&self, via: usize) -> String {
        match self {
            Self::Inline => format!("seam.points[{}], seam.points[{via}] and seam.points[{}]", via - 1, via + 1),
            Self::File { name, rows } => format!("rows {}, {} and {} of {name}", rows[via - 1], rows[via], rows[via + 1]),
        }
    }

    /// The field of the whole list.
    fn list(&self) -> String {
        match self {
            Self::Inline => "seam.points".into(),
            Self::File { name, .. } => format!("seam.points_file: {name}"),
        }
    }
}

impl SeamSpec {
    /// Validates the section for `robot`, reading `points_file` beside the problem file at
    /// `origin`, and converts the angles to rad.
    pub(crate) fn validate(&self, check: Checker<'_>, robot: &Robot, origin: &Origin) -> Result<Seam> {
        let (points, source) = match (&self.points, &self.points_file) {
            (Some(points), None) => (points.clone(), PointSource::Inline),
            (None, Some(relative)) => read_points_file(check, origin, relative)?,
            (Some(_), Some(_)) => {
                return Err(check.error("seam.points_file", "give either seam.points or seam.points_file, not both"));
            }
            (None, None) => return Err(check.error("seam.points", "missing: give seam.points or seam.points_file")),
        };
        if points.len() > MAX_POINTS {
            return Err(check.error(source.list(), format!("{} points; at most {MAX_POINTS} are supported", points.len())));
        }
        let mut poses = Vec::with_capacity(points.len());
        for (i, point) in points.iter().enumerate() {
            for (c, &value) in point.iter().enumerate() {
                let magnitude = if c < 3 { MAX_COORDINATE } else { MAX_ANGLE_DEG };
                check.finite(&source.value(i, c), value, magnitude)?;
            }
            let [x, y, z, alpha, beta, gamma] = *point;
            let position = nalgebra::Vector3::new(x, y, z);
            check_reach(check, robot, &source.point(i), position.norm(), "")?;
            poses.push(Pose::from_position_euler(position, alpha.to_radians(), beta.to_radians(), gamma.to_radians()));
        }
        let speed = check.positive("seam.speed", self.speed, MAX_COORDINATE)?;
        let dt = check.positive("seam.dt", self.dt, 60.0)?;
        let seam = Seam::with_arcs(&poses, &self.arc_via, speed, dt, self.task)
            .map_err(|defect| self.defect_error(check, &source, defect))?;
        for (entry, arc) in seam.arcs().iter().enumerate() {
            let distance = arc.farthest_distance_from(&nalgebra::Vector3::zeros());
            let what = format!("the arc through {} comes ", source.standalone(arc.via));
            check_reach(check, robot, &format!("seam.arc_via[{entry}]"), distance, &what)?;
        }
        let steps = seam.length() / speed / dt;
        if steps > MAX_STEPS as f64 {
            return Err(check.error(
                "seam.dt",
                format!("the seam takes {steps:.0} steps of dt; at most {MAX_STEPS} are supported"),
            ));
        }
        Ok(seam.with_bounds(self.bounds(check, robot)?))
    }

    /// The message of a seam defect, naming the point or the `arc_via` entry.
    fn defect_error(&self, check: Checker<'_>, source: &PointSource, defect: SeamDefect) -> Error {
        let arc_entry = |via: usize| {
            let entry = self.arc_via.iter().position(|&i| i == via).unwrap_or_default();
            format!("seam.arc_via[{entry}]")
        };
        match defect {
            SeamDefect::TooFewPoints => check.error(source.list(), "give at least two points"),
            SeamDefect::ZeroLengthSegment(i) => check.error(
                source.point(i),
                format!("same position as {}: segments must have a length", source.reference(i - 1)),
            ),
            SeamDefect::RotationTooLarge(i, angle) => check.error(
                source.point(i),
                format!(
                    "turned {:.3} deg against the previous point; at most {:.0} deg per segment",
                    angle.to_degrees(),
                    crate::seam::MAX_SEGMENT_ROTATION_RAD.to_degrees()
                ),
            ),
            SeamDefect::ArcViaOutOfRange { entry, via } => check.error(
                format!("seam.arc_via[{entry}]"),
                format!(
                    "{via} is not an interior point: an arc runs through point i from i - 1 to i + 1, so 1 <= i <= {} for these {} points",
                    self.point_count(source).saturating_sub(2),
                    self.point_count(source)
                ),
            ),
            SeamDefect::ArcsOverlap { entry } => check.error(
                format!("seam.arc_via[{entry}]"),
                format!(
                    "{} follows {}: the list must increase by at least 2, two arcs cannot share a segment",
                    self.arc_via[entry],
                    self.arc_via[entry - 1]
                ),
            ),
            SeamDefect::ArcEndsCoincide(via) => check.error(
                arc_entry(via),
                format!(
                    "the arc through {} starts and ends at the same position ({}): a full circle takes two arcs, e.g. points A, B, C, D, A with arc_via = [1, 3]",
                    source.standalone(via),
                    source.arc_points(via)
                ),
            ),
            SeamDefect::CollinearArc(via) => check.error(
                arc_entry(via),
                format!(
                    "{} are collinear (or so nearly that the circle through them has a radius over {:.0e} times the longer chord): no arc; make them straight segments",
                    source.arc_points(via),
                    crate::seam::MAX_ARC_RADIUS_PER_CHORD
                ),
            ),
        }
    }

    fn point_count(&self, source: &PointSource) -> usize {
        match source {
            PointSource::Inline => self.points.as_ref().map_or(0, Vec::len),
            PointSource::File { rows, .. } => rows.len(),
        }
    }

    fn bounds(&self, check: Checker<'_>, robot: &Robot) -> Result<TrackingBounds> {
        let position = match self.max_position_error {
            Some(value) => check.positive("seam.max_position_error", value, MAX_COORDINATE)?,
            None => DEFAULT_POSITION_BOUND_FRACTION * robot.length_scale(),
        };
        let orientation = match self.max_orientation_error_deg {
            Some(value) => check.positive("seam.max_orientation_error_deg", value, 180.0)?,
            None => DEFAULT_ORIENTATION_BOUND_DEG,
        };
        Ok(TrackingBounds { position, orientation: orientation.to_radians() })
    }
}

/// The points of `points_file` (beside the problem file at `origin`), as numbers; the checks
/// of their values are those of inline points.
fn read_points_file(check: Checker<'_>, origin: &Origin, relative: &str) -> Result<(Vec<[f64; 6]>, PointSource)> {
    let file = origin.sibling(relative, check, "seam.points_file")?;
    let name = file.display_name();
    let field = format!("seam.points_file: {name}");
    let bytes = read_capped(&file).map_err(|reason| check.error(&field, reason))?;
    let mut reader = csv::ReaderBuilder::new().flexible(true).trim(csv::Trim::All).from_reader(bytes.as_slice());
    let header = reader.headers().map_err(|e| check.error(format!("{field} row 1"), csv_reason(&e)))?;
    if header.iter().ne(POINTS_FILE_COLUMNS) {
        return Err(check.error(
            format!("{field} row 1"),
            format!(
                "the header must be `{}` (lengths in the robot's unit, angles in deg), got `{}`",
                POINTS_FILE_COLUMNS.join(","),
                header.iter().collect::<Vec<_>>().join(",")
            ),
        ));
    }
    let mut points = Vec::new();
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let row = e.position().map_or_else(String::new, |p| format!(" row {}", p.line()));
            check.error(format!("{field}{row}"), csv_reason(&e))
        })?;
        let row = record.position().map_or(0, csv::Position::line);
        let at = format!("{field} row {row}");
        if record.len() != POINTS_FILE_COLUMNS.len() {
            return Err(check.error(at, format!("{} values, but the header has {}", record.len(), POINTS_FILE_COLUMNS.len())));
        }
        if points.len() == MAX_POINTS {
            return Err(check.error(at, format!("more than {MAX_POINTS} points; at most {MAX_POINTS} are supported")));
        }
        let mut point = [0.0; 6];
        for ((value, text), column) in point.iter_mut().zip(record.iter()).zip(POINTS_FILE_COLUMNS) {
            *value = text
                .parse()
                .map_err(|_| check.error(format!("{at}, column {column}"), format!("`{}` is not a number", text.escape_debug())))?;
        }
        points.push(point);
        rows.push(row);
    }
    Ok((points, PointSource::File { name, rows }))
}

/// The bytes of `file`, or why not: it cannot be read, or it is larger than
/// [`MAX_POINTS_FILE_BYTES`].
fn read_capped(file: &Origin) -> std::result::Result<Vec<u8>, String> {
    let too_large = |size: u64| {
        format!("{size} bytes; a seam file may have at most {} MiB ({MAX_POINTS_FILE_BYTES} bytes)", MAX_POINTS_FILE_BYTES >> 20)
    };
    match file {
        Origin::Builtin(name) => Ok(super::builtin_file(name).unwrap_or_default().as_bytes().to_vec()),
        Origin::File(path) => {
            let opened = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
            let size = opened.metadata().map_err(|e| format!("cannot read: {e}"))?.len();
            if size > MAX_POINTS_FILE_BYTES {
                return Err(too_large(size));
            }
            let mut bytes = Vec::with_capacity(size as usize);
            // The file may have grown since its size was read: read one byte past the cap.
            opened.take(MAX_POINTS_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(|e| format!("cannot read: {e}"))?;
            if bytes.len() as u64 > MAX_POINTS_FILE_BYTES {
                return Err(too_large(bytes.len() as u64));
            }
            Ok(bytes)
        }
    }
}

/// A CSV reader's error on one line, without its position (the caller names the row).
fn csv_reason(error: &csv::Error) -> String {
    match error.kind() {
        csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".into(),
        csv::ErrorKind::Io(e) => format!("cannot read: {e}"),
        _ => error.to_string().split_whitespace().collect::<Vec<_>>().join(" "),
    }
}

/// A seam point beyond [`Robot::reach`] is out of reach whatever the configuration. A straight
/// segment is farthest from the origin at a waypoint, an arc possibly between its waypoints, so
/// checking every waypoint and every arc's farthest point checks the whole seam. `distance` is
/// that of the point from the base origin (length unit); `what` starts the message.
fn check_reach(check: Checker<'_>, robot: &Robot, field: &str, distance: f64, what: &str) -> Result<()> {
    let reach = robot.reach();
    if distance > reach {
        let unit = robot.length_unit.symbol();
        return Err(check.error(
            field,
            format!(
                "out of reach: {what}{distance:.4} {unit} from the base origin, {:.4} {unit} beyond the {reach:.4} {unit} that the chain can reach at most (the sum of its link lengths)",
                distance - reach
            ),
        ));
    }
    Ok(())
}
