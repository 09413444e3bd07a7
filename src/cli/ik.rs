//! `rp-planner ik`: every joint configuration that reaches a tool pose with the tilt fixed.

use std::fmt::Write as _;
use std::path::PathBuf;

use rp_planner::ik::{IkMethod, PoseSolution, pose_solutions};
use rp_planner::{JointKind, Pose, Robot};
use serde::Serialize;

/// Largest |angle| accepted in `--pose` and `--tilt` (deg): ten turns, as in problem files.
const MAX_ANGLE_DEG: f64 = 3600.0;
/// Largest |coordinate| accepted in `--pose` (length unit), as in problem files.
const MAX_LENGTH: f64 = 1e6;

/// Arguments of `rp-planner ik`.
#[derive(Debug, clap::Args)]
pub struct IkArgs {
    /// Problem or robot file (TOML); the built-in paper system when omitted.
    #[arg(long)]
    problem: Option<PathBuf>,
    /// Tool pose `"x,y,z,alpha,beta,gamma"`: position in the robot's length unit, ZYX Euler
    /// angles `R = Rz(alpha) Ry(beta) Rx(gamma)` in degrees, both in the table frame.
    #[arg(long, allow_hyphen_values = true)]
    pose: String,
    /// Positioner tilt (deg), held fixed.
    #[arg(long, allow_hyphen_values = true)]
    tilt: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// The `--json` schema.
#[derive(Debug, Serialize)]
struct IkReport {
    /// `closed_form`, or `numerical` for chains the closed form does not apply to.
    method: &'static str,
    /// The length unit of the pose and of `manipulability`'s length³.
    length_unit: &'static str,
    /// The pose as given: `[x, y, z]` (length unit).
    position: [f64; 3],
    /// The pose as given: `[alpha, beta, gamma]` (deg).
    euler_zyx_deg: [f64; 3],
    /// The tilt as given (deg).
    tilt_deg: f64,
    /// Best (highest manipulability) first.
    solutions: Vec<SolutionReport>,
    /// Whether the solutions form a continuum; `solutions` then samples it.
    degenerate: bool,
    /// The joint that parametrises a degenerate family, by name.
    free_joint: Option<String>,
    /// Why the closed form does not apply, for the `numerical` method.
    #[serde(skip_serializing_if = "Option::is_none")]
    closed_form_not_applicable: Option<String>,
    /// Closed-form branches dropped because forward kinematics did not reproduce the pose to
    /// 1e-9 (they occur only at numerically ill-conditioned poses).
    rejected: usize,
}

/// One solution of the `--json` schema.
#[derive(Debug, Serialize)]
struct SolutionReport {
    /// Joint values (rad / length unit), revolute angles shifted by 2π into the limits where a
    /// shift fits, otherwise in `(−π, π]`.
    q_rad: Vec<f64>,
    /// Whether every joint is within its limits.
    within_limits: bool,
    /// `sqrt(det(J Jᵀ))` of the whole chain (length³).
    manipulability: f64,
    /// Smallest singular value of the whole chain's Jacobian.
    sigma_min: f64,
    /// `table±/facing|over/elbow±` (`free` marks a family's parameter), or `numerical`.
    branch: String,
    /// Distance of the reached tool point from the pose (length unit).
    position_error: f64,
    /// Angle between the reached and the asked orientation (rad).
    orientation_error: f64,
}

impl SolutionReport {
    fn new(robot: &Robot, solution: &PoseSolution) -> Self {
        Self {
            q_rad: solution.q.as_slice()[..robot.dof()].to_vec(),
            within_limits: solution.within_limits,
            manipulability: solution.manipulability,
            sigma_min: solution.sigma_min,
            branch: solution.branch.clone(),
            position_error: solution.position_error,
            orientation_error: solution.orientation_error,
        }
    }
}

/// Runs `ik`.
pub fn run(args: &IkArgs) -> anyhow::Result<()> {
    let problem = super::load_problem(args.problem.as_deref())?;
    let robot = &problem.robot;
    let (position, euler_deg) = parse_pose(&args.pose)?;
    anyhow::ensure!(args.tilt.is_finite(), "--tilt: `{}` is not a finite angle", args.tilt);
    anyhow::ensure!(
        args.tilt.abs() <= MAX_ANGLE_DEG,
        "--tilt: {} deg is out of range (|tilt| <= {MAX_ANGLE_DEG} deg, ten turns)",
        super::show(args.tilt)
    );
    let pose = Pose::from_position_euler(
        position.into(),
        euler_deg[0].to_radians(),
        euler_deg[1].to_radians(),
        euler_deg[2].to_radians(),
    );
    let found = pose_solutions(robot, &pose, args.tilt.to_radians())?;
    let (method, closed_form_not_applicable) = match found.method {
        IkMethod::ClosedForm => ("closed_form", None),
        IkMethod::Numerical(reason) => ("numerical", Some(reason)),
    };
    let report = IkReport {
        method,
        length_unit: robot.length_unit.symbol(),
        position,
        euler_zyx_deg: euler_deg,
        tilt_deg: args.tilt,
        solutions: found.solutions.iter().map(|solution| SolutionReport::new(robot, solution)).collect(),
        degenerate: found.free_joint.is_some(),
        free_joint: found.free_joint.map(|j| robot.joints[j].name.clone()),
        closed_form_not_applicable,
        rejected: found.rejected,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", to_text(robot, &report));
    }
    Ok(())
}

/// Parses `"x,y,z,alpha,beta,gamma"`.
fn parse_pose(text: &str) -> anyhow::Result<([f64; 3], [f64; 3])> {
    let values = text
        .split(',')
        .enumerate()
        .map(|(i, field)| {
            let field = field.trim();
            let value: f64 =
                field.parse().map_err(|_| anyhow::anyhow!("--pose: value {} `{field}` is not a number", i + 1))?;
            anyhow::ensure!(value.is_finite(), "--pose: value {} `{field}` is not finite", i + 1);
            Ok(value)
        })
        .collect::<anyhow::Result<Vec<f64>>>()?;
    let [x, y, z, alpha, beta, gamma] = values[..] else {
        anyhow::bail!("--pose: {} values given, but x,y,z,alpha,beta,gamma are 6", values.len());
    };
    for (i, value) in values.iter().enumerate() {
        let (limit, unit) = if i < 3 { (MAX_LENGTH, "length units") } else { (MAX_ANGLE_DEG, "deg, ten turns") };
        anyhow::ensure!(
            value.abs() <= limit,
            "--pose: value {} {} is out of range (|value| <= {} {unit})",
            i + 1,
            super::show(*value),
            super::show(limit)
        );
    }
    Ok(([x, y, z], [alpha, beta, gamma]))
}

fn to_text(robot: &Robot, report: &IkReport) -> String {
    let unit = report.length_unit;
    let mut out = String::new();
    let [x, y, z] = report.position;
    let [alpha, beta, gamma] = report.euler_zyx_deg;
    let _ = writeln!(out, "robot      {} ({} joints, lengths in {unit})", robot.name, robot.dof());
    let _ = writeln!(
        out,
        "pose       x {x} y {y} z {z} {unit}, alpha {alpha} beta {beta} gamma {gamma} deg; tilt {} deg",
        report.tilt_deg
    );
    let method = match (report.method, &report.closed_form_not_applicable) {
        ("closed_form", _) => String::from("closed form, every branch checked by forward kinematics"),
        (_, Some(reason)) => format!("numerical (the closed form does not apply: {reason})"),
        _ => String::from("numerical (the closed form does not apply to this chain)"),
    };
    let _ = writeln!(out, "method     {method}");
    if let Some(joint) = &report.free_joint {
        let _ = writeln!(
            out,
            "DEGENERATE the solutions form a one-parameter family in `{joint}`; {} samples follow",
            report.solutions.len()
        );
    }
    if report.rejected > 0 {
        let _ = writeln!(out, "rejected   {} branches failed the forward-kinematics check", report.rejected);
    }
    // Each joint column as wide as its whole name (at least 10), values right-aligned under it.
    let widths: Vec<usize> = robot.joints.iter().map(|j| j.name.chars().count().max(10)).collect();
    let branch_width = report.solutions.iter().map(|s| s.branch.chars().count()).max().unwrap_or(0).max(24);
    let names: Vec<String> = robot.joints.iter().zip(&widths).map(|(j, &w)| format!("{:>w$}", j.name)).collect();
    let _ = writeln!(out, "{:<branch_width$} {} {:>12} {:>12}  limits", "branch", names.join(" "), "w", "sigma_min");
    for solution in &report.solutions {
        let values: Vec<String> = solution
            .q_rad
            .iter()
            .zip(&robot.joints)
            .zip(&widths)
            .map(|((&q, joint), &w)| {
                let value = match joint.kind {
                    JointKind::Revolute => q.to_degrees(),
                    JointKind::Prismatic => q,
                };
                format!("{:>w$.4}", without_negative_zero(value, 4))
            })
            .collect();
        let _ = writeln!(
            out,
            "{:<branch_width$} {} {:>12.6} {:>12.6e}  {}",
            solution.branch,
            values.join(" "),
            solution.manipulability,
            solution.sigma_min,
            if solution.within_limits { "ok" } else { "OUTSIDE" }
        );
    }
    let _ = writeln!(out, "(joint values in deg, prismatic in {unit}; w in {unit}^3)");
    out
}

/// `value`, or +0 when it would print as `-0.000…` with `decimals` decimals.
fn without_negative_zero(value: f64, decimals: i32) -> f64 {
    if value < 0.0 && value > -0.5 * 10f64.powi(-decimals) { 0.0 } else { value }
}
