//! Trajectories for robot controllers: the smoothed trajectory as JSON shaped like a ROS
//! `trajectory_msgs/JointTrajectory`.
//!
//! ```json
//! {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
//!  "joint_names": ["table_rotary", ...],
//!  "points": [
//! {"positions": [...], "velocities": [...], "accelerations": [...], "effort": [], "time_from_start": {"sec": 0, "nanosec": 4000000}},
//! ...]}
//! ```
//!
//! Field names and nesting are the message's (`builtin_interfaces/Duration` for
//! `time_from_start`, a zero `header.stamp`: start at once), values in SI units: revolute
//! joints in rad, rad/s, rad/s²; prismatic joints converted from the robot's length unit to m,
//! m/s, m/s². One point per smoothed sample, one line per point.

use std::io::Write;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::kinematics::JointKind;
use crate::output::OutputFile;
use crate::trajectory::ControllerRun;
use crate::robot::Robot;
use crate::smoothing::SmoothedTrajectory;

/// A trajectory format for robot controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// `<controller>_smoothed.json`, a ROS `trajectory_msgs/JointTrajectory` as JSON.
    RosJson,
}

/// `builtin_interfaces/Duration` (and `Time`): whole seconds and nanoseconds in `[0, 1e9)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct RosDuration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, `0 ≤ nanosec < 1e9`.
    pub nanosec: u32,
}

impl RosDuration {
    /// `seconds` (s, non-negative, below 2³¹) rounded to the nearest nanosecond; `None`
    /// outside that range.
    pub fn from_seconds(seconds: f64) -> Option<Self> {
        let nanoseconds = (seconds * 1e9).round();
        if !(0.0..f64::from(i32::MAX) * 1e9).contains(&nanoseconds) {
            return None;
        }
        let nanoseconds = nanoseconds as u64;
        let sec = i32::try_from(nanoseconds / 1_000_000_000).ok()?;
        let nanosec = u32::try_from(nanoseconds % 1_000_000_000).ok()?;
        Some(Self { sec, nanosec })
    }
}

/// `std_msgs/Header`.
#[derive(Serialize)]
struct Header {
    stamp: RosDuration,
    frame_id: &'static str,
}

/// `trajectory_msgs/JointTrajectoryPoint`.
#[derive(Serialize)]
struct Point<'a> {
    positions: &'a [f64],
    velocities: &'a [f64],
    accelerations: &'a [f64],
    effort: [f64; 0],
    time_from_start: RosDuration,
}

/// The files `format` adds to a run's outputs: `<controller>_smoothed.json` for
/// [`ExportFormat::RosJson`] when the run was smoothed, nothing when it was not.
pub fn export_files(run: &ControllerRun, robot: &Robot, format: Option<ExportFormat>) -> Result<Vec<OutputFile>> {
    let (Some(ExportFormat::RosJson), Some(smoothed)) = (format, &run.smoothed) else {
        return Ok(Vec::new());
    };
    let mut contents = Vec::new();
    write_ros_json(&mut contents, &smoothed.trajectory, robot)?;
    Ok(vec![OutputFile { name: format!("{}_smoothed.json", run.trajectory.controller), contents }])
}

/// Writes `trajectory` (of `robot`) as a ROS `JointTrajectory` in JSON (see the module docs).
/// Fails, having written a partial document, on a non-finite value, a time that does not
/// increase by at least a nanosecond, or a write error; render into a buffer first.
pub fn write_ros_json<W: Write>(mut writer: W, trajectory: &SmoothedTrajectory, robot: &Robot) -> Result<()> {
    let write_error = |source| Error::Write { what: "ROS trajectory JSON", source };
    let dof = trajectory.dof;
    if dof != robot.dof() {
        return Err(Error::SizeMismatch { what: "smoothed trajectory joints", input: dof, required: robot.dof() });
    }
    // Radians stay; lengths go from the robot's unit to metres.
    let to_si: Vec<f64> = robot
        .joints
        .iter()
        .map(|joint| match joint.kind {
            JointKind::Revolute => 1.0,
            JointKind::Prismatic => robot.length_unit.metres(),
        })
        .collect();
    let header = Header { stamp: RosDuration { sec: 0, nanosec: 0 }, frame_id: "" };
    let names: Vec<&str> = robot.joints.iter().map(|joint| joint.name.as_str()).collect();
    write!(writer, "{{\"header\": ").map_err(write_error)?;
    serde_json::to_writer(&mut writer, &header).map_err(|e| write_error(e.into()))?;
    write!(writer, ",\n\"joint_names\": ").map_err(write_error)?;
    serde_json::to_writer(&mut writer, &names).map_err(|e| write_error(e.into()))?;
    write!(writer, ",\n\"points\": [").map_err(write_error)?;
    let mut values = vec![0.0; 3 * dof];
    let mut previous: Option<RosDuration> = None;
    for (i, sample) in trajectory.samples.iter().enumerate() {
        let not_finite = |what: String| Error::NonFinite {
            step: i,
            what: format!("{what} at smoothed sample {i} (t = {:.6} s)", sample.t),
        };
        for (k, series) in [&sample.q, &sample.qd, &sample.qdd].into_iter().enumerate() {
            for j in 0..dof {
                let value = series[j] * to_si[j];
                if !value.is_finite() {
                    let quantity = ["position", "velocity", "acceleration"][k];
                    return Err(not_finite(format!("the {quantity} of joint `{}`", names[j])));
                }
                values[k * dof + j] = value;
            }
        }
        let time = RosDuration::from_seconds(sample.t).ok_or_else(|| not_finite("the time".into()))?;
        if previous.is_some_and(|before| (before.sec, before.nanosec) >= (time.sec, time.nanosec)) {
            return Err(Error::InvalidInput {
                what: format!("smoothed sample {i} (t = {} s)", sample.t),
                reason: "its time, in whole nanoseconds, does not come after the previous sample's".into(),
            });
        }
        previous = Some(time);
        let point = Point {
            positions: &values[..dof],
            velocities: &values[dof..2 * dof],
            accelerations: &values[2 * dof..],
            effort: [],
            time_from_start: time,
        };
        writer.write_all(if i == 0 { b"\n" } else { b",\n" }).map_err(write_error)?;
        serde_json::to_writer(&mut writer, &point).map_err(|e| write_error(e.into()))?;
    }
    writer.write_all(b"]}\n").map_err(write_error)?;
    Ok(())
}
