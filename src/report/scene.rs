//! The 3-D view's data: frame poses in the world frame, computed once here so that the page
//! needs no kinematics of its own.

use serde::Serialize;

use super::{ReportInput, RunSeries, charts::controller_color};
use crate::error::Result;
use crate::kinematics::{Frame, forward_kinematics};
use crate::robot::Robot;

/// Rotation entries of embedded frames are rounded to this (dimensionless).
pub const FRAME_ROTATION_QUANTUM: f64 = 1e-6;

/// Decimal places of embedded rotation entries (see [`FRAME_ROTATION_QUANTUM`]).
const ROTATION_DECIMALS: i32 = 6;

/// Embedded lengths are rounded to this fraction of the robot's length scale (or finer, to a
/// power of ten): far below a pixel, and it keeps the page small.
const LENGTH_RESOLUTION: f64 = 1e-6;

/// The index of the view's world frame ([`Robot::world_frame`]). See the module docs of
/// [`super`].
pub fn world_frame_index(robot: &Robot) -> usize {
    robot.world_frame()
}

/// The poses of frames `0..=n` at `q` (rad / length unit) relative to the world frame of
/// [`world_frame_index`]: `T_w⁻¹ T_i`, where `T_i` is frame `i` in the table frame.
///
/// Frame 0 is the table (base) frame itself, on which the page draws the table and the seam:
/// for a DH table that is the first joint's frame; for a URDF chain, whose first joint frame
/// may be turned against the table (a positioner joint traversed against its direction has
/// its axis reversed), it replaces that frame.
pub fn world_frames(robot: &Robot, q: &[f64]) -> Result<Vec<Frame>> {
    let frames = forward_kinematics(&robot.chain, &robot.chain.joint_vector(q)?);
    let world_inverse = frames.frame(world_frame_index(robot)).inverse();
    let mut world: Vec<Frame> = frames.as_slice().iter().map(|frame| world_inverse * frame).collect();
    world[0] = world_inverse;
    Ok(world)
}

/// The rounding step of embedded lengths for `robot` (length unit): a power of ten at most
/// `1e-6` of its length scale.
pub fn frame_length_quantum(robot: &Robot) -> f64 {
    10f64.powi(-length_decimals(robot))
}

fn length_decimals(robot: &Robot) -> i32 {
    -(robot.length_scale() * LENGTH_RESOLUTION).log10().floor() as i32
}

/// `value` rounded to `decimals` decimal places, computed so that the shortest decimal
/// printing of the result is short (dividing an integer by an exact power of ten).
fn round_to(value: f64, decimals: i32) -> f64 {
    if decimals >= 0 {
        let scale = 10f64.powi(decimals);
        (value * scale).round() / scale
    } else {
        let scale = 10f64.powi(-decimals);
        (value / scale).round() * scale
    }
}

/// Everything the viewer script reads, as embedded JSON.
#[derive(Debug, Serialize)]
pub(super) struct SceneData<'a> {
    title: &'a str,
    length_unit: &'static str,
    robot: RobotData<'a>,
    /// Index of the world frame among frames `0..=n`.
    world_frame: usize,
    /// The chain's length scale (length unit): the sum of |a| + |d| over DH rows.
    length_scale: f64,
    /// Radius of the drawn table disc (length unit).
    table_radius: f64,
    /// The seam in the table frame (length unit).
    seam: &'a [[f64; 3]],
    /// Unit gravity in the world frame, when a run has a `[downhand]` bound.
    gravity: Option<[f64; 3]>,
    runs: Vec<RunData<'a>>,
}

#[derive(Debug, Serialize)]
struct RobotData<'a> {
    name: &'a str,
    joints: Vec<JointData<'a>>,
}

#[derive(Debug, Serialize)]
struct JointData<'a> {
    name: &'a str,
    positioner: bool,
    prismatic: bool,
    /// Position limits (rad / length unit).
    min: f64,
    max: f64,
    /// Rate limit (rad/s / length unit per s).
    velocity: f64,
}

#[derive(Debug, Serialize)]
struct RunData<'a> {
    controller: &'a str,
    color: &'static str,
    t_s: &'a [f64],
    q: &'a [Vec<f64>],
    manipulability: &'a [f64],
    position_error: &'a [f64],
    /// Per step, per frame `0..=n`: `[origin xyz, x axis xyz, z axis xyz]` in the world frame,
    /// rounded (see [`frame_length_quantum`], [`FRAME_ROTATION_QUANTUM`]).
    frames: Vec<Vec<[f64; 9]>>,
    /// Per step, the tool point in the table frame, rounded like the frame origins.
    tool_table: Vec<[f64; 3]>,
}

impl<'a> SceneData<'a> {
    /// The scene of a validated `input`.
    pub(super) fn new(input: &'a ReportInput<'a>) -> Result<Self> {
        let robot = input.robot;
        let joints = robot
            .joints
            .iter()
            .map(|joint| JointData {
                name: &joint.name,
                positioner: joint.positioner,
                prismatic: joint.kind == crate::kinematics::JointKind::Prismatic,
                min: joint.limits.min,
                max: joint.limits.max,
                velocity: joint.limits.velocity,
            })
            .collect();
        let runs = input
            .runs
            .iter()
            .enumerate()
            .map(|(i, run)| RunData::new(robot, run, controller_color(i)))
            .collect::<Result<_>>()?;
        Ok(Self {
            title: &input.title,
            length_unit: robot.length_unit.symbol(),
            robot: RobotData { name: &robot.name, joints },
            world_frame: world_frame_index(robot),
            length_scale: robot.length_scale(),
            table_radius: table_radius(robot, &input.seam),
            seam: &input.seam,
            gravity: input.runs.iter().find_map(|run| run.downhand.as_ref().map(|d| d.gravity)),
            runs,
        })
    }

    /// The JSON text, safe to place inside a `<script>` element.
    pub(super) fn to_script_json(&self) -> Result<String> {
        let json = serde_json::to_string(self).map_err(|e| crate::error::Error::InvalidInput {
            what: "report data".to_string(),
            reason: e.to_string(),
        })?;
        // `<` only occurs inside JSON strings, where the escape means the same character.
        Ok(json.replace('<', "\\u003c"))
    }
}

impl<'a> RunData<'a> {
    fn new(robot: &Robot, run: &'a RunSeries, color: &'static str) -> Result<Self> {
        let decimals = length_decimals(robot);
        let mut frames = Vec::with_capacity(run.len());
        let mut tool_table = Vec::with_capacity(run.len());
        for q in &run.q {
            let table_frames = forward_kinematics(&robot.chain, &robot.chain.joint_vector(q)?);
            let tool = table_frames.tool_point();
            tool_table.push([tool.x, tool.y, tool.z].map(|v| round_to(v, decimals)));
            frames.push(world_frames(robot, q)?.iter().map(|frame| embedded_frame(frame, decimals)).collect());
        }
        Ok(Self {
            controller: &run.controller,
            color,
            t_s: &run.t_s,
            q: &run.q,
            manipulability: &run.manipulability,
            position_error: &run.position_error,
            frames,
            tool_table,
        })
    }
}

fn embedded_frame(frame: &Frame, length_decimals: i32) -> [f64; 9] {
    let origin = frame.translation.vector;
    let rotation = frame.rotation.matrix();
    let (x, z) = (rotation.column(0), rotation.column(2));
    let length = |v: f64| round_to(v, length_decimals);
    let direction = |v: f64| round_to(v, ROTATION_DECIMALS);
    [
        length(origin.x),
        length(origin.y),
        length(origin.z),
        direction(x[0]),
        direction(x[1]),
        direction(x[2]),
        direction(z[0]),
        direction(z[1]),
        direction(z[2]),
    ]
}

/// A table disc that holds the seam with a margin, and is not tiny next to the robot
/// (length unit).
fn table_radius(robot: &Robot, seam: &[[f64; 3]]) -> f64 {
    let seam_radius = seam.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
    (1.25 * seam_radius).max(0.12 * robot.length_scale())
}
