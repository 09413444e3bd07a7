//! Downhand welding: the torch's angle to gravity, its gradient, and the QP's bound on it.
//!
//! The gradient is checked against central differences of the angle itself; the bound against
//! the angles the planner's forward kinematics gives along whole runs of the shipped flange
//! weld (`problems/downhand_flange.toml`), for both tasks, and against a positioner that cannot
//! tilt far enough.

mod common;

use std::path::PathBuf;

use nalgebra::Vector3;
use rp_planner::controller::ControllerKind;
use rp_planner::downhand::{Downhand, DownhandStep, HOLD_TOLERANCE};
use rp_planner::kinematics::Configuration;
use rp_planner::problem::Origin;
use rp_planner::trajectory::Trajectory;
use rp_planner::{Problem, plan};

fn flange_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/downhand_flange.toml")
}

/// The flange problem with `edit` applied to its text (read from beside the shipped file).
fn flange(edit: impl Fn(String) -> String) -> Problem {
    let text = edit(std::fs::read_to_string(flange_path()).expect("shipped"));
    Problem::from_text(&text, Origin::File(flange_path())).expect("valid")
}

fn angles(trajectory: &Trajectory) -> Vec<f64> {
    trajectory.records.iter().map(|r| r.gravity_angle.expect("annotated")).collect()
}

#[test]
fn the_angle_gradient_matches_central_differences() {
    let robot = common::paper_robot();
    let chain = &robot.chain;
    let mut rng = common::rng(16);
    let h = 1e-6;
    for i in 0..200 {
        let q = common::random_q(&mut rng, 7, 3.0);
        let gravity = common::random_q(&mut rng, 3, 1.0);
        let downhand = Downhand {
            gravity: Vector3::new(gravity[0], gravity[1], gravity[2]).normalize(),
            max_angle: 0.1,
            weight: 0.0,
            world_frame: 2,
        };
        let configuration = Configuration::new(chain, &q);
        let (angle, gradient) = downhand.angle_and_gradient(&configuration);
        let (_, cosine_gradient) = downhand.angle_and_cosine_gradient(&configuration);
        assert!((angle - downhand.angle_at(chain, &q)).abs() < 1e-15);
        if angle.sin() < 1e-3 {
            continue;
        }
        for j in 0..7 {
            let (mut plus, mut minus) = (q, q);
            plus[j] += h;
            minus[j] -= h;
            let (up, down) = (downhand.angle_at(chain, &plus), downhand.angle_at(chain, &minus));
            common::assert_close(gradient[j], (up - down) / (2.0 * h), 1e-6, &format!("case {i}: dθ/dq{}", j + 1));
            let difference = (up.cos() - down.cos()) / (2.0 * h);
            common::assert_close(cosine_gradient[j], difference, 1e-6, &format!("case {i}: dcosθ/dq{}", j + 1));
        }
        // The positioner turns the torch and the floor together.
        assert_eq!((gradient[0], gradient[1]), (0.0, 0.0), "case {i}");
    }
}

#[test]
fn the_angle_is_measured_in_the_frame_after_the_positioner() {
    // At tilt 0 frame 2 is the table frame turned by q1 about z: a torch along -z of the
    // table is along gravity [0, 0, -1] whatever q1; turned by beta about y, it is beta off.
    let robot = common::paper_robot();
    let downhand = Downhand { gravity: -Vector3::z(), max_angle: 0.1, weight: 0.0, world_frame: 2 };
    let solutions = rp_planner::ik::ClosedForm::new(&robot.chain).expect("paper chain");
    for beta_deg in [180.0, 150.0, 120.0] {
        let pose = rp_planner::Pose::from_position_euler(Vector3::new(3.0, 1.0, 1.0), 0.3, f64::to_radians(beta_deg), 0.0);
        let found = solutions.solve(&pose, 0.0).expect("reachable");
        assert!(!found.solutions().is_empty(), "beta {beta_deg}");
        for solution in found.solutions() {
            let angle = downhand.angle_at(&robot.chain, &solution.q);
            common::assert_close(angle, f64::to_radians(180.0 - beta_deg), 1e-9, "angle at tilt 0");
        }
    }
}

#[test]
fn qp_reaches_the_bound_and_holds_it_where_pinv_and_projection_do_not() {
    for task in ["pose", "torch_axis"] {
        let problem = flange(|text| text.replace("task = \"pose\"", &format!("task = \"{task}\"")));
        let bound = problem.controller.downhand.expect("[downhand]").max_angle;
        let qp = plan(&problem, ControllerKind::Qp).expect("qp runs");
        let angle = angles(&qp);
        let reached = angle.iter().position(|&a| a <= bound + HOLD_TOLERANCE).expect("qp reaches the bound");
        assert!(reached < 100, "{task}: qp reaches the bound at step {reached}");
        let worst = angle[reached..].iter().copied().fold(0.0, f64::max);
        assert!(worst <= bound + HOLD_TOLERANCE, "{task}: qp leaves the bound: {} deg", worst.to_degrees());
        // Before the bound is reached, every step decreases the angle.
        assert!(angle[..=reached].windows(2).all(|pair| pair[1] < pair[0]), "{task}: not monotone while reaching");
        let flags: Vec<_> = qp.records.iter().filter_map(|r| r.downhand).collect();
        assert_eq!(flags.iter().filter(|&&f| f == DownhandStep::Exceeded).count(), 0, "{task}");
        assert_eq!(flags.iter().filter(|&&f| f == DownhandStep::Reaching).count(), reached - 1, "{task}");
        for kind in [ControllerKind::Pinv, ControllerKind::Projection] {
            let other = angles(&plan(&problem, kind).expect("runs"));
            let end = *other.last().expect("records");
            assert!(end > bound + 1e-2, "{task}: {kind} ends {} deg off gravity", end.to_degrees());
        }
    }
}

#[test]
fn without_the_section_qp_follows_manipulability_off_the_bound() {
    let with = flange(|t| t);
    let downhand = with.controller.downhand.expect("[downhand]");
    let without = flange(|t| {
        let start = t.find("\n[downhand]\n").expect("section");
        let end = t[start..].find("\n[seam]\n").expect("next section") + start;
        format!("{}{}", &t[..start], &t[end..])
    });
    assert!(without.controller.downhand.is_none());
    let free = plan(&without, ControllerKind::Qp).expect("runs");
    assert!(free.downhand.is_none() && free.records.iter().all(|r| r.gravity_angle.is_none() && r.downhand.is_none()));
    let end = downhand.angle_at(&without.robot.chain, &free.records.last().expect("records").q);
    assert!(end > downhand.max_angle + 1e-2, "qp without [downhand] ends {} deg off gravity", end.to_degrees());
    let bounded = plan(&with, ControllerKind::Qp).expect("runs");
    let worst = |t: &Trajectory| t.records.iter().map(|r| r.position_error).fold(0.0, f64::max);
    assert!(worst(&bounded) < 1e-3 && worst(&free) < 1e-3, "{} {}", worst(&bounded), worst(&free));
}

#[test]
fn a_positioner_that_cannot_tilt_far_enough_is_reported_per_step() {
    // The tilt's limits of ±10° keep the torch at least 20° off gravity on this seam.
    let dir = tempfile::tempdir().expect("temp dir");
    let robot_text = std::fs::read_to_string(flange_path().parent().unwrap().join("rhino_xr3_positioner.toml"))
        .expect("robot")
        .replace("min = -135.0, max = 135.0", "min = -10.0, max = 10.0");
    std::fs::write(dir.path().join("robot.toml"), robot_text).expect("write");
    let text = std::fs::read_to_string(flange_path()).expect("shipped").replace("\"rhino_xr3_positioner.toml\"", "\"robot.toml\"");
    let path = dir.path().join("flange_stiff.toml");
    std::fs::write(&path, text).expect("write");
    let problem = Problem::from_file(&path).expect("valid");
    let bound = problem.controller.downhand.expect("[downhand]").max_angle;
    let qp = plan(&problem, ControllerKind::Qp).expect("qp still tracks the seam");
    let angle = angles(&qp);
    assert!(angle.iter().all(|&a| a > bound + 0.25), "the bound cannot be reached");
    for (k, record) in qp.records.iter().enumerate().take(qp.records.len() - 1) {
        let step = record.downhand.expect("every step is classified");
        assert_eq!(step, DownhandStep::of(angle[k], angle[k + 1], bound), "step {k}");
        assert_ne!(step, DownhandStep::Held, "step {k}");
    }
    let mut csv = Vec::new();
    qp.write_csv(&problem.robot, &mut csv).expect("writes");
    let csv = String::from_utf8(csv).expect("utf-8");
    assert!(csv.lines().next().unwrap().contains(",task_residual,gravity_angle_deg,status,"));
    assert!(csv.contains("+downhand_exceeded") || csv.contains("+downhand_reaching"));
}

#[test]
fn the_downhand_map_finds_the_best_tilt_a_fine_scan_finds() {
    use rp_planner::ik::ClosedForm;
    use rp_planner::map::compute_downhand_map;
    use rp_planner::problem::MapProblem;
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/maps/downhand_flange_reach.toml");
    let mut problem = MapProblem::from_file(&path).expect("valid");
    // A coarse grid keeps the test short; the points are the file's own section.
    problem.map.horizontal.points = 5;
    problem.map.vertical.points = 5;
    let reach = problem.downhand.expect("[map.downhand]");
    let map = compute_downhand_map(&problem.robot, &problem.map, &reach).expect("computes");
    let robot = &problem.robot;
    let solver = ClosedForm::new(&robot.chain).expect("paper chain");
    let tilt = robot.joints[1].limits;
    let mut reached = 0;
    for (index, point) in map.points.iter().enumerate() {
        let (pose, _) = problem.map.target([index % 5, index / 5]);
        // An independent scan, 0.1 deg apart, over every branch within the limits.
        let mut best = f64::INFINITY;
        let mut t = tilt.min;
        while t <= tilt.max {
            if let Ok(solutions) = solver.solve(&pose, t) {
                for s in solutions.solutions() {
                    if let Ok(q) = rp_planner::ik::fit_to_limits(robot, &s.q, &s.q) {
                        best = best.min(reach.downhand.angle_at(&robot.chain, &q));
                    }
                }
            }
            t += 0.1f64.to_radians();
        }
        match point {
            None => assert!(best.is_infinite(), "point {index}: the scan reaches {best}"),
            Some(p) => {
                reached += 1;
                assert!(p.angle <= best + 1e-6, "point {index}: map {} deg, scan {} deg", p.angle.to_degrees(), best.to_degrees());
                common::assert_close(p.angle, reach.downhand.angle_at(&robot.chain, &p.q), 1e-12, "angle of the reported q");
                let tool = Configuration::new(&robot.chain, &p.q).tool_pose();
                assert!((tool.position - pose.position).norm() < 1e-8, "point {index}: the reported q misses the pose");
                assert!(robot.position_limit_violations(&p.q.as_slice()[..7]).is_empty(), "point {index}");
            }
        }
    }
    assert!(reached > 0);
}

#[test]
fn the_report_says_who_held_the_bound_from_the_angles_it_shows() {
    use rp_planner::report::{ReportInput, RunSeries, RunSummary, render_html, render_markdown};
    let problem = flange(|t| t);
    let runs: Vec<RunSeries> = ControllerKind::ALL
        .iter()
        .map(|&kind| RunSeries::from_trajectory(&plan(&problem, kind).expect("runs"), None, &problem.robot))
        .collect();
    for run in &runs {
        let summary = RunSummary::of(run, &problem.robot).downhand.expect("downhand figures");
        let angle = &run.downhand.as_ref().expect("series").angle;
        // Recomputed here: the first record within the bound, and whether one after it is not.
        let bound = summary.max_angle + HOLD_TOLERANCE;
        let first = angle.iter().position(|&a| a <= bound);
        assert_eq!(summary.reached_step, first, "{}", run.controller);
        let held = first.is_some_and(|k| angle[k..].iter().all(|&a| a <= bound));
        assert_eq!(summary.held(), held, "{}", run.controller);
        assert_eq!(held, run.controller == "qp", "{}", run.controller);
    }
    let input = ReportInput { title: "flange".into(), robot: &problem.robot, seam: Vec::new(), runs, starts: Vec::new(), bound: None };
    let markdown = render_markdown(&input).expect("renders");
    assert!(markdown.contains("Downhand bound 5.000°: held by qp; not held by pinv (never within it"), "{markdown}");
    let html = render_html(&input).expect("renders");
    assert!(html.contains("id=\"chart-downhand\"") && html.contains("\"gravity\":[0.0,0.0,-1.0]"));
}
