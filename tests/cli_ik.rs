//! `rp-planner ik`, run as a binary in a temporary directory.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::paper_robot;
use rp_planner::ik::{TILT_JOINT, wrap_angle};
use rp_planner::kinematics::{euler_zyx, forward_kinematics};
use rp_planner::problem::builtin_file;
use rp_planner::{JointVector, Problem, Robot};
use serde_json::Value;

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rp-planner"))
        .current_dir(dir)
        .arg("ik")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn json(output: &Output) -> Value {
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).expect("valid JSON")
}

/// `"x,y,z,alpha,beta,gamma"` (length unit, deg) of the tool pose at `q`, to full precision.
fn pose_argument(robot: &Robot, q: &JointVector) -> String {
    let tool = *forward_kinematics(&robot.chain, q).tool();
    let p = tool.translation.vector;
    let [a, b, c] = euler_zyx(&tool.rotation).map(f64::to_degrees);
    format!("{:.17},{:.17},{:.17},{a:.17},{b:.17},{c:.17}", p.x, p.y, p.z)
}

fn q_of(solution: &Value) -> JointVector {
    let values: Vec<f64> = solution["q_rad"].as_array().expect("q_rad").iter().map(|v| v.as_f64().expect("number")).collect();
    let mut q = JointVector::zeros();
    q.as_mut_slice()[..values.len()].copy_from_slice(&values);
    q
}

#[track_caller]
fn assert_same_pose(robot: &Robot, a: &JointVector, b: &JointVector) {
    let (fa, fb) = (forward_kinematics(&robot.chain, a), forward_kinematics(&robot.chain, b));
    assert!((fa.tool_point() - fb.tool_point()).norm() <= 1e-9);
    assert!((fa.tool().rotation.matrix() - fb.tool().rotation.matrix()).norm() <= 1e-9);
}

#[test]
fn json_lists_every_solution_best_first_and_each_reaches_the_pose() {
    let dir = tempfile::tempdir().expect("temp dir");
    let robot = paper_robot();
    let q = robot.chain.joint_vector(&[0.6, -0.35, 1.0, -0.8, 0.5, 1.2, -0.4]).expect("7 joints");
    let tilt = format!("{:.17}", q[TILT_JOINT].to_degrees());
    let report = json(&run(dir.path(), &["--pose", &pose_argument(&robot, &q), "--tilt", &tilt, "--json"]));
    assert_eq!(report["method"], "closed_form");
    assert_eq!(report["degenerate"], false);
    assert_eq!(report["length_unit"], "in");
    let solutions = report["solutions"].as_array().expect("solutions");
    assert!(solutions.len() >= 2 && solutions.len() <= 8);
    let mut previous = f64::INFINITY;
    let mut found = false;
    for solution in solutions {
        let candidate = q_of(solution);
        assert_same_pose(&robot, &candidate, &q);
        let w = solution["manipulability"].as_f64().expect("w");
        assert!(w <= previous, "best first");
        previous = w;
        assert!(solution["sigma_min"].as_f64().expect("sigma_min") > 0.0);
        assert!(solution["branch"].as_str().expect("branch").starts_with("table"));
        assert_eq!(solution["within_limits"], true);
        found |= (0..7).all(|i| wrap_angle(candidate[i] - q[i]).abs() < 1e-7);
    }
    assert!(found, "the configuration the pose came from is among the solutions");
}

#[test]
fn the_example_1_start_pose_is_reported_degenerate() {
    let dir = tempfile::tempdir().expect("temp dir");
    let report = json(&run(dir.path(), &["--pose", "4,4,2,0,0,0", "--tilt", "0", "--json"]));
    assert_eq!(report["degenerate"], true);
    assert_eq!(report["free_joint"], "table_rotary");
    let solutions = report["solutions"].as_array().expect("solutions");
    assert!(solutions.len() >= 72, "{}", solutions.len());
    let robot = paper_robot();
    let pose_q = robot.chain.joint_vector(&common::EXAMPLE1_START).expect("7 joints");
    for solution in solutions {
        // Every sample reaches the pose the NOTES start configuration reaches (to its nine digits).
        let (a, b) = (forward_kinematics(&robot.chain, &q_of(solution)), forward_kinematics(&robot.chain, &pose_q));
        assert!((a.tool_point() - b.tool_point()).norm() < 1e-7);
    }
    let text = run(dir.path(), &["--pose", "4,4,2,0,0,0", "--tilt", "0"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("DEGENERATE"));
}

#[test]
fn text_output_has_one_line_per_solution() {
    let dir = tempfile::tempdir().expect("temp dir");
    let args = ["--pose", "4,4,2,0,-45,0", "--tilt", "-45"];
    let report = json(&run(dir.path(), &[&args[..], &["--json"]].concat()));
    let output = run(dir.path(), &args);
    assert!(output.status.success());
    let text = String::from_utf8(output.stdout).expect("utf-8");
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("table")).collect();
    let solutions = report["solutions"].as_array().expect("solutions");
    assert_eq!(lines.len(), solutions.len());
    for (line, solution) in lines.iter().zip(solutions) {
        assert!(line.starts_with(solution["branch"].as_str().expect("branch")));
        let first: f64 = line.split_whitespace().nth(1).expect("q1").parse().expect("deg");
        let q1 = solution["q_rad"][0].as_f64().expect("q1").to_degrees();
        assert!((first - q1).abs() < 1e-4, "{first} vs {q1}");
    }
    assert!(text.contains("sigma_min") && text.contains("shoulder"));
}

#[test]
fn an_unreachable_pose_exits_non_zero_with_how_far() {
    let dir = tempfile::tempdir().expect("temp dir");
    let output = run(dir.path(), &["--pose", "40,4,2,0,0,0", "--tilt", "0"]);
    assert!(!output.status.success());
    let message = String::from_utf8(output.stderr).expect("utf-8");
    assert_eq!(message.lines().count(), 1, "{message}");
    assert!(message.contains("out of reach") && message.contains(" in "), "{message}");
    assert!(output.stdout.is_empty());
}

#[test]
fn bad_arguments_name_the_argument() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (pose, expected) in [("1,2,3,4,5", "6"), ("1,2,x,0,0,0", "value 3"), ("1,2,3,0,0,inf", "not finite")] {
        let output = run(dir.path(), &["--pose", pose, "--tilt", "0"]);
        assert!(!output.status.success());
        let message = String::from_utf8_lossy(&output.stderr);
        assert!(message.contains("--pose") && message.contains(expected), "{message}");
    }
}

#[test]
fn a_chain_without_the_closed_form_is_solved_numerically() {
    let dir = tempfile::tempdir().expect("temp dir");
    let text = builtin_file("rhino_xr3_positioner.toml").expect("shipped").replacen("a = 0.35\nalpha = -90.0", "a = 0.35\nalpha = -60.0", 1);
    let file = dir.path().join("bent_wrist.toml");
    std::fs::write(&file, text).expect("write");
    let robot = Problem::from_file(&file).expect("valid").robot;
    let q = robot.chain.joint_vector(&[0.3, 0.2, 0.9, -0.7, 0.6, 1.0, 0.3]).expect("7 joints");
    let tilt = format!("{:.17}", q[TILT_JOINT].to_degrees());
    let report = json(&run(
        dir.path(),
        &["--problem", "bent_wrist.toml", "--pose", &pose_argument(&robot, &q), "--tilt", &tilt, "--json"],
    ));
    assert_eq!(report["method"], "numerical");
    let solutions = report["solutions"].as_array().expect("solutions");
    assert!(!solutions.is_empty());
    for solution in solutions {
        let candidate = q_of(solution);
        assert_same_pose(&robot, &candidate, &q);
        assert!((candidate[TILT_JOINT] - q[TILT_JOINT]).abs() < 1e-12);
        assert_eq!(solution["branch"], "numerical");
    }
}

#[test]
fn within_limits_follows_the_problem_limits() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("tight.toml");
    std::fs::write(&file, builtin_file("rhino_xr3_positioner_tight.toml").expect("shipped")).expect("write");
    let robot = Problem::from_file(&file).expect("valid").robot;
    let report = json(&run(dir.path(), &["--problem", "tight.toml", "--pose", "4,4,2,0,-45,0", "--tilt", "-45", "--json"]));
    let solutions = report["solutions"].as_array().expect("solutions");
    let mut inside = 0;
    for solution in solutions {
        let q = q_of(solution);
        let fits = robot.joints.iter().enumerate().all(|(i, j)| q[i] >= j.limits.min && q[i] <= j.limits.max);
        assert_eq!(solution["within_limits"].as_bool(), Some(fits));
        inside += usize::from(fits);
    }
    assert!(inside >= 1 && inside < solutions.len(), "the tight limits keep some solutions and drop others");
}
