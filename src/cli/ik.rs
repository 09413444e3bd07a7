//! `rp-planner ik`: every joint configuration that reaches a tool pose with the tilt fixed.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use rp_planner::ik::{
    ClosedForm, IkSolutions, JointBounds, NumericalIkSettings, fit_to_limits, numerical_ik,
    numerical_ik_solutions,
};
use rp_planner::{Configuration, Error, JointKind, JointVector, Pose, Robot};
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

/// What a solver says about one solution, before it is fitted into the limits.
struct Found<'a> {
    q: &'a JointVector,
    branch: String,
    manipulability: f64,
    sigma_min: f64,
    position_error: f64,
    orientation_error: f64,
}

impl SolutionReport {
    fn new(robot: &Robot, found: Found<'_>) -> Self {
        let (q, within_limits) = match fit_to_limits(robot, found.q, found.q) {
            Ok(fitted) => (fitted, true),
            Err(_) => (*found.q, false),
        };
        Self {
            q_rad: q.as_slice()[..robot.dof()].to_vec(),
            within_limits,
            manipulability: found.manipulability,
            sigma_min: found.sigma_min,
            branch: found.branch,
            position_error: found.position_error,
            orientation_error: found.orientation_error,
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
    let tilt = args.tilt.to_radians();
    let mut report = match ClosedForm::new(&robot.chain) {
        Ok(solver) => closed_form_report(robot, &solver, &pose, tilt)?,
        Err(Error::ClosedFormNotApplicable { reason }) => {
            let mut report = numerical_report(robot, &pose, tilt)?;
            report.closed_form_not_applicable = Some(reason);
            report
        }
        Err(other) => return Err(other.into()),
    };
    report.position = position;
    report.euler_zyx_deg = euler_deg;
    report.tilt_deg = args.tilt;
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

fn empty_report(robot: &Robot, method: &'static str) -> IkReport {
    IkReport {
        method,
        length_unit: robot.length_unit.symbol(),
        position: [0.0; 3],
        euler_zyx_deg: [0.0; 3],
        tilt_deg: 0.0,
        solutions: Vec::new(),
        degenerate: false,
        free_joint: None,
        closed_form_not_applicable: None,
        rejected: 0,
    }
}

fn closed_form_report(robot: &Robot, solver: &ClosedForm, pose: &Pose, tilt: f64) -> anyhow::Result<IkReport> {
    let solutions: IkSolutions = solver.solve(pose, tilt).map_err(|error| match error {
        Error::Unreachable(miss) => Error::Unreachable(miss.with_unit(robot.length_unit)),
        other => other,
    })?;
    anyhow::ensure!(
        !solutions.is_empty(),
        "no closed-form branch reproduced the pose to 1e-9 ({} rejected as numerically inaccurate)",
        solutions.rejected()
    );
    let mut report = empty_report(robot, "closed_form");
    report.degenerate = solutions.is_degenerate();
    report.free_joint = solutions.free_joint().map(|j| robot.joints[j].name.clone());
    report.rejected = solutions.rejected();
    for solution in solutions.solutions() {
        let sigma_min = match solution.sigma_min {
            Some(sigma_min) => sigma_min,
            None => Configuration::new(&robot.chain, &solution.q).singular_values().smallest(),
        };
        report.solutions.push(SolutionReport::new(robot, Found {
            q: &solution.q,
            branch: solution.branch.to_string(),
            manipulability: solution.manipulability,
            sigma_min,
            position_error: solution.position_error,
            orientation_error: solution.orientation_error,
        }));
    }
    sort_best_first(&mut report.solutions);
    Ok(report)
}

/// Numerical IK from several seeded starts, the tilt (the second positioner joint) held fixed.
fn numerical_report(robot: &Robot, pose: &Pose, tilt: f64) -> anyhow::Result<IkReport> {
    let tilt_joint = robot
        .joints
        .iter()
        .enumerate()
        .filter(|(_, j)| j.positioner)
        .nth(1)
        .map(|(i, _)| i)
        .with_context(|| format!("--tilt: the robot `{}` has no second positioner joint to tilt", robot.name.escape_debug()))?;
    let bounds = JointBounds::from_robot(robot).with_fixed(tilt_joint, tilt);
    let settings = NumericalIkSettings { seeds: 24, ..NumericalIkSettings::default() };
    let found = numerical_ik_solutions(&robot.chain, &bounds, pose, &settings);
    if found.is_empty() {
        let best = numerical_ik(&robot.chain, &bounds, pose, None, &settings);
        anyhow::bail!(
            "pose out of reach (numerical inverse kinematics, {} starts): the closest configuration misses by {:.4} {} and {:.4} deg",
            settings.seeds,
            best.position_error,
            robot.length_unit,
            best.orientation_error.to_degrees()
        );
    }
    let mut report = empty_report(robot, "numerical");
    for outcome in &found {
        let configuration = Configuration::new(&robot.chain, &outcome.q);
        report.solutions.push(SolutionReport::new(robot, Found {
            q: &outcome.q,
            branch: String::from("numerical"),
            manipulability: configuration.manipulability(),
            sigma_min: configuration.singular_values().smallest(),
            position_error: outcome.position_error,
            orientation_error: outcome.orientation_error,
        }));
    }
    sort_best_first(&mut report.solutions);
    Ok(report)
}

fn sort_best_first(solutions: &mut [SolutionReport]) {
    solutions.sort_by(|a, b| b.manipulability.total_cmp(&a.manipulability));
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
