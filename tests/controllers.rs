//! The controllers on the paper's examples, the gain rule of eq. 35, the velocity damper, the
//! QP against its closed form, the task against finite differences, and the QP's fallback.

mod common;

use common::{shipped};

use std::path::PathBuf;

use common::{EXAMPLE1_START, assert_close, paper_robot, rng};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rp_planner::controller::projection::largest_gain;
use rp_planner::controller::{
    Controller, ControllerKind, QpController, QpFailure, StepInput, StepOutcome, build_controller,
};
use rp_planner::kinematics::{
    Configuration, JointVector, Pose, manipulability, rotation_from_euler_zyx,
};
use rp_planner::limits::{JointLimitSet, VelocityDamper};
use rp_planner::problem::Origin;
use rp_planner::task::Task;
use rp_planner::report::{RunSeries, RunSummary};
use rp_planner::{Problem, TaskMode, Trajectory, plan};

/// A problem file beside the shipped ones (so `robot_file` resolves), from text.
fn problem_from_text(text: &str) -> Problem {
    let origin = Origin::File(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join("test.toml"),
    );
    Problem::from_text(text, origin).expect("valid test problem")
}

/// The text of the shipped example 1.
fn example1_text() -> String {
    std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/paper_example1.toml"),
    )
    .expect("readable")
}

fn example1_with(extra: &str) -> Problem {
    let text = example1_text();
    problem_from_text(&format!("{text}\n{extra}"))
}

fn q_column(trajectory: &Trajectory, joint: usize) -> Vec<f64> {
    trajectory.records.iter().map(|r| r.q[joint]).collect()
}

fn manipulabilities(trajectory: &Trajectory) -> Vec<f64> {
    trajectory
        .records
        .iter()
        .map(|r| r.manipulability)
        .collect()
}

fn max_position_error(trajectory: &Trajectory) -> f64 {
    trajectory
        .records
        .iter()
        .map(|r| r.position_error)
        .fold(0.0, f64::max)
}

#[test]
fn every_controller_tracks_both_paper_examples() {
    for name in ["paper_example1.toml", "paper_example2.toml"] {
        let problem = shipped(name);
        for kind in ControllerKind::ALL {
            let trajectory = plan(&problem, kind).expect("runs");
            assert_eq!(
                trajectory.records.len(),
                401,
                "{name} {kind}: 400 steps and the final state"
            );
            let error = max_position_error(&trajectory);
            assert!(error <= 1e-3, "{name} {kind}: position error {error} in");
            let w_min = manipulabilities(&trajectory)
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            assert!(w_min > 0.1, "{name} {kind}: w reached {w_min}");
            // The recorded error is the distance from forward kinematics to the seam.
            let seam = problem.seam.as_ref().expect("seam");
            let last = trajectory.records.last().expect("records");
            let tool = Configuration::new(&problem.robot.chain, &last.q).tool_pose();
            assert_close(
                last.position_error,
                (tool.position - seam.last_pose().position).norm(),
                1e-12,
                "final error",
            );
        }
    }
}

#[test]
fn example1_pinv_meets_the_singularity_and_the_maximisers_avoid_it() {
    let problem = shipped("paper_example1.toml");
    let pinv = plan(&problem, ControllerKind::Pinv).expect("runs");
    let w = manipulabilities(&pinv);
    let w_min = w.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(w_min < 5.0, "pinv: min w {w_min} in^3");
    let q3 = q_column(&pinv, 2);
    assert!(
        q3[0] < 0.0 && q3.iter().any(|&q| q > 0.0),
        "pinv: q3 does not cross 0 deg"
    );
    for kind in [ControllerKind::Projection, ControllerKind::Qp] {
        let trajectory = plan(&problem, kind).expect("runs");
        let w_min = manipulabilities(&trajectory)
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        assert!(w_min > 400.0, "{kind}: min w {w_min} in^3");
        assert!(
            q_column(&trajectory, 2).iter().all(|&q| q < 0.0),
            "{kind}: q3 crosses 0"
        );
    }
}

#[test]
fn example2_maximisation_tilts_positive_and_raises_w() {
    let problem = shipped("paper_example2.toml");
    for kind in [ControllerKind::Projection, ControllerKind::Qp] {
        let trajectory = plan(&problem, kind).expect("runs");
        let tilt = q_column(&trajectory, 1);
        let (first, last) = (tilt[0], tilt[tilt.len() - 1]);
        assert_close(
            first,
            (-45f64).to_radians(),
            1e-12,
            "tilt starts at -45 deg",
        );
        assert!(last > 0.0, "{kind}: tilt ends at {} deg", last.to_degrees());
        let w = manipulabilities(&trajectory);
        assert!(
            w[w.len() - 1] > 1.2 * w[0],
            "{kind}: w {} -> {}",
            w[0],
            w[w.len() - 1]
        );
    }
}

/// Damped Newton on the 6 joints other than the tilt, from `seed`, towards `target`.
fn fixed_tilt_ik(problem: &Problem, target: &Pose, seed: &JointVector) -> Option<JointVector> {
    let chain = &problem.robot.chain;
    let mut q = *seed;
    for _ in 0..200 {
        let configuration = Configuration::new(chain, &q);
        let task = Task::new(TaskMode::Pose, &configuration, target);
        if task.error.norm() < 1e-12 {
            return Some(q);
        }
        let j = configuration.jacobian();
        let columns = [0, 2, 3, 4, 5, 6];
        let j6 = DMatrix::from_fn(6, 6, |r, c| j[(r, columns[c])]);
        let e = DVector::from_column_slice(task.error.as_slice());
        let jt = j6.transpose();
        let step = (&jt * &j6 + DMatrix::identity(6, 6) * 1e-8)
            .lu()
            .solve(&(jt * e))?;
        let scale = (0.5 / step.norm()).min(1.0);
        for (c, &joint) in columns.iter().enumerate() {
            q[joint] += scale * step[c];
        }
    }
    None
}

#[test]
fn example2_start_reaches_the_first_pose_with_the_largest_fixed_tilt_manipulability() {
    let problem = shipped("paper_example2.toml");
    let run_problem = problem.run_problem().expect("seam and start");
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let first = seam.first_pose();
    let configuration = Configuration::new(&problem.robot.chain, &start);
    let task = Task::new(TaskMode::Pose, &configuration, &first);
    assert!(
        task.error.norm() < 1e-9,
        "the start misses the first pose by {}",
        task.error.norm()
    );
    assert_close(start[1], (-45f64).to_radians(), 1e-15, "tilt");
    let w_start = configuration.manipulability();
    let mut random = rng(45);
    let mut found = Vec::new();
    for _ in 0..400 {
        let mut seed = JointVector::zeros();
        for j in [0, 2, 3, 4, 5, 6] {
            seed[j] = random.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        }
        seed[1] = start[1];
        if let Some(q) = fixed_tilt_ik(&problem, &first, &seed) {
            found.push(manipulability(
                Configuration::new(&problem.robot.chain, &q).jacobian(),
            ));
        }
    }
    let w_best = found.iter().copied().fold(0.0, f64::max);
    assert!(
        found.len() > 50,
        "Newton converged from only {} seeds",
        found.len()
    );
    assert!(
        w_best <= w_start * (1.0 + 1e-9),
        "a branch with w = {w_best} beats the start's {w_start}"
    );
    assert!(
        found.iter().any(|w| (w - w_start).abs() < 1e-6 * w_start),
        "the start's branch was not found"
    );
}

#[test]
fn gain_rule_is_the_largest_feasible_gain() {
    let mut random = rng(35);
    for case in 0..2000 {
        let dof = random.random_range(1..=10);
        let (mut a, mut b, mut limit) = (
            JointVector::zeros(),
            JointVector::zeros(),
            JointVector::zeros(),
        );
        for j in 0..dof {
            limit[j] = random.random_range(0.1..2.0);
            a[j] =
                random.random_range(-1.0..1.0) * limit[j] * if case % 10 == 0 { 1.3 } else { 0.99 };
            b[j] = random.random_range(-3.0..3.0);
        }
        let feasible =
            |k: f64| (0..dof).all(|j| (a[j] + k * b[j]).abs() <= limit[j] * (1.0 + 1e-12));
        let gain = largest_gain(&a, &b, &limit, dof);
        if !feasible(0.0) {
            assert_eq!(
                gain, None,
                "case {case}: J⁺v alone exceeds a limit, so no gain"
            );
            continue;
        }
        let gain = gain.expect("feasible at k = 0");
        let (mut low, mut high) = (0.0, 1e3);
        for _ in 0..200 {
            let mid = 0.5 * (low + high);
            if feasible(mid) { low = mid } else { high = mid }
        }
        assert_close(
            gain,
            low,
            1e-9,
            &format!("case {case}: eq. 35 vs bisection"),
        );
    }
}

fn limits_set() -> JointLimitSet {
    JointLimitSet::new(
        &paper_robot(),
        &VelocityDamper {
            influence_distance_deg: 10.0,
            safety_distance_deg: 0.5,
        },
    )
}

#[test]
fn velocity_damper_stops_a_joint_short_of_its_limit() {
    let robot = paper_robot();
    let limits = limits_set();
    let dt = 0.04;
    let j = 3;
    let (max, velocity) = (robot.joints[j].limits.max, robot.joints[j].limits.velocity);
    let safety = 0.5f64.to_radians();
    // Far from the limits: the rate limit alone.
    let mut q = JointVector::zeros();
    let bounds = limits.rate_bounds(&q, None, dt);
    assert_eq!((bounds.lower[j], bounds.upper[j]), (-velocity, velocity));
    // Drive the joint at the largest allowed rate towards its upper limit.
    q[j] = max - 30f64.to_radians();
    let mut last_rate = f64::INFINITY;
    for step in 0..2000 {
        let bounds = limits.rate_bounds(&q, None, dt);
        assert_eq!(
            bounds.lower[j], -velocity,
            "step {step}: moving away is never restricted"
        );
        assert!(bounds.upper[j] <= velocity && bounds.upper[j] >= 0.0);
        assert!(
            bounds.upper[j] <= last_rate + 1e-15,
            "step {step}: the allowed approach rate grows"
        );
        last_rate = bounds.upper[j];
        q[j] += dt * bounds.upper[j];
        assert!(
            q[j] <= max - safety + 1e-12,
            "step {step}: {} deg past the safety distance",
            (q[j] - max + safety).to_degrees()
        );
    }
    assert!(
        max - safety - q[j] < 1e-6,
        "the joint creeps up to the safety distance"
    );
    // Inside the safety distance it may not go further in, nor is it pushed out.
    q[j] = max - 0.1f64.to_radians();
    let bounds = limits.rate_bounds(&q, None, dt);
    assert_eq!(bounds.upper[j], 0.0);
    assert_eq!(bounds.lower[j], -velocity);
}

#[test]
fn acceleration_bounds_are_dropped_only_when_they_empty_the_box() {
    let robot = paper_robot();
    let limits = limits_set();
    let dt = 0.04;
    let j = 2;
    let (velocity, reach) = (
        robot.joints[j].limits.velocity,
        robot.joints[j].limits.acceleration * dt,
    );
    let mut previous = JointVector::zeros();
    previous[j] = 0.5 * velocity;
    let q = JointVector::zeros();
    let bounds = limits.rate_bounds(&q, Some(&previous), dt);
    assert!(!bounds.acceleration_relaxed);
    assert_close(bounds.lower[j], previous[j] - reach, 1e-15, "lower");
    assert_close(
        bounds.upper[j],
        (previous[j] + reach).min(velocity),
        1e-15,
        "upper",
    );
    // Moving at full rate towards a limit it is already at: no rate within a·dt is allowed.
    let mut q = JointVector::zeros();
    q[j] = robot.joints[j].limits.max - 0.1f64.to_radians();
    previous[j] = velocity;
    let bounds = limits.rate_bounds(&q, Some(&previous), dt);
    let without = limits.rate_bounds(&q, None, dt);
    assert!(bounds.acceleration_relaxed);
    assert_eq!(
        (bounds.lower[j], bounds.upper[j]),
        (without.lower[j], without.upper[j])
    );
}

/// Central differences of the manipulability (length³/rad), independent of the analytic
/// gradient the controllers use.
fn numerical_gradient(problem: &Problem, q: &JointVector) -> DVector<f64> {
    let n = problem.robot.dof();
    let chain = &problem.robot.chain;
    DVector::from_fn(n, |i, _| {
        let h = 1e-6;
        let (mut plus, mut minus) = (*q, *q);
        plus[i] += h;
        minus[i] -= h;
        (manipulability(Configuration::new(chain, &plus).jacobian())
            - manipulability(Configuration::new(chain, &minus).jacobian()))
            / (2.0 * h)
    })
}

#[test]
fn qp_matches_the_closed_form_when_no_bound_is_active() {
    // Rates far from every bound: huge rate limits (from a problem without the examples' 0.25 rad/s).
    let text = example1_text().replace("velocity = 14.32394487827058", "velocity = 100000.0");
    let wide = problem_from_text(&format!(
        "{text}\n[controller.qp]\ntolerance = 1e-10\nmanipulability_gain = 1e-5\nfeed_forward = false\nmax_step_deg = 1000.0\n"
    ));
    let run_problem = wide.run_problem().expect("seam and start");
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let settings = wide.controller.qp;
    let desired = seam.desired_pose(1);
    let dt = seam.dt();
    let mut controller = build_controller(
        ControllerKind::Qp,
        &wide.robot,
        TaskMode::Pose,
        &wide.controller,
    )
    .expect("builds");
    let zero = JointVector::zeros();
    let at_start = Configuration::new(&wide.robot.chain, &start);
    let input = StepInput {
        chain: &wide.robot.chain,
        configuration: &at_start,
        previous_rate: &zero,
        desired: &desired,
        dt,
    };
    let output = controller.step(&input);
    assert_eq!(output.status.outcome, StepOutcome::Solved);

    // The closed form, built independently: J from the configuration, the error with
    // nalgebra's own axis-angle, the gradient by finite differences.
    let configuration = Configuration::new(&wide.robot.chain, &start);
    let tool = configuration.tool_pose();
    let j = DMatrix::from_fn(6, 7, |r, c| configuration.jacobian()[(r, c)]);
    let turn = (desired.rotation * tool.rotation.inverse()).scaled_axis();
    let dp = desired.position - tool.position;
    let v = DVector::from_vec(vec![dp.x, dp.y, dp.z, turn.x, turn.y, turn.z]) / dt;
    let gradient = numerical_gradient(&wide, &start);
    let (wt, lambda, alpha) = (
        settings.tracking_weight,
        settings.damping,
        settings.manipulability_gain,
    );
    let lhs = j.transpose() * &j * wt + DMatrix::identity(7, 7) * lambda;
    let rhs = j.transpose() * &v * wt + &gradient * alpha;
    let closed = lhs.lu().solve(&rhs).expect("regular");
    let qp = DVector::from_column_slice(&output.rate.as_slice()[..7]);
    let difference = (&qp - &closed).norm();
    assert!(
        difference <= 1e-6 * closed.norm(),
        "QP {qp} vs closed form {closed}: {difference}"
    );
    // And no bound was active: every rate strictly inside the (huge) limits, far from 0.25.
    let limits = JointLimitSet::new(&wide.robot, &settings.damper());
    let bounds = limits.rate_bounds(&start, None, dt);
    for i in 0..7 {
        assert!(qp[i] < 0.5 * bounds.upper[i] && qp[i] > 0.5 * bounds.lower[i]);
    }
    // The null-space climb is really there: the QP differs from the pseudo-inverse step.
    let pinv = j.clone().pseudo_inverse(1e-12).expect("svd") * &v;
    assert!(
        (&qp - &pinv).norm() > 1e-3 * pinv.norm(),
        "the gradient term had no effect"
    );
    eprintln!(
        "QP vs closed form: {difference:e} (|qd| {:e}); QP vs pinv {:e}",
        closed.norm(),
        (&qp - &pinv).norm()
    );
}

#[test]
fn a_failed_qp_falls_back_to_a_flagged_step_within_the_bounds() {
    let problem = example1_with("[controller.qp]\nmax_iterations = 1\n");
    let trajectory = plan(&problem, ControllerKind::Qp).expect("runs");
    let limits = JointLimitSet::new(&problem.robot, &problem.controller.qp.damper());
    for record in &trajectory.records[..trajectory.records.len() - 1] {
        let status = record.status.expect("a step");
        assert_eq!(
            status.outcome,
            StepOutcome::Fallback(QpFailure::MaxIterations),
            "step {}",
            record.step
        );
        assert_eq!(status.to_string(), "fallback_max_iterations");
        let bounds = limits.rate_bounds(&record.q, None, 0.04);
        for j in 0..7 {
            assert!(
                record.rate[j] <= bounds.upper[j] + 1e-12
                    && record.rate[j] >= bounds.lower[j] - 1e-12
            );
        }
    }
    let series = RunSeries::from_trajectory(&trajectory, None, &problem.robot);
    let summary = RunSummary::of(&series, &problem.robot);
    assert_eq!(summary.fallback_steps, (0..400).collect::<Vec<_>>());
    assert_eq!(summary.fallback_failures, [("max_iterations", 400)]);
    assert_eq!(
        summary.rate_violations.steps + summary.position_violations.steps,
        0
    );
}

#[test]
fn qp_with_acceleration_limits_changes_rates_by_at_most_a_dt() {
    let problem = example1_with("[controller.qp]\nacceleration_limits = true\n");
    let trajectory = plan(&problem, ControllerKind::Qp).expect("runs");
    let mut previous = JointVector::zeros();
    for record in &trajectory.records[..trajectory.records.len() - 1] {
        let status = record.status.expect("a step");
        assert!(
            matches!(
                status.outcome,
                StepOutcome::Solved | StepOutcome::AlmostSolved
            ),
            "step {}: {status}",
            record.step
        );
        if !status.acceleration_relaxed {
            for (j, joint) in problem.robot.joints.iter().enumerate() {
                let change = (record.rate[j] - previous[j]).abs();
                assert!(
                    change <= joint.limits.acceleration * 0.04 * (1.0 + 1e-9),
                    "step {}: joint {j} changes by {change}",
                    record.step
                );
            }
        }
        previous = record.rate;
    }
}

#[test]
fn torch_axis_task_tracks_position_and_approach_axis() {
    let text = example1_text().replace("task = \"pose\"", "task = \"torch_axis\"");
    let torch = problem_from_text(&text);
    for kind in ControllerKind::ALL {
        let trajectory = plan(&torch, kind).expect("runs");
        let seam = torch.seam.as_ref().expect("seam");
        for record in &trajectory.records {
            let tool = Configuration::new(&torch.robot.chain, &record.q).tool_pose();
            let desired = seam.desired_pose(record.step);
            // atan2 rather than `angle` (acos), which is off by ~1e-8 near zero.
            let (a, b) = (tool.approach(), desired.approach());
            let axis_angle = a.cross(&b).norm().atan2(a.dot(&b));
            assert!(
                record.position_error <= 1e-3,
                "{kind} step {}: {}",
                record.step,
                record.position_error
            );
            assert!(
                axis_angle <= 1e-3,
                "{kind} step {}: approach axis {axis_angle} rad off",
                record.step
            );
            assert_close(
                record.orientation_error,
                axis_angle,
                1e-9,
                "recorded approach error",
            );
        }
    }
}

#[test]
fn task_jacobian_is_the_derivative_of_the_task_error() {
    let problem = shipped("paper_example1.toml");
    let chain = &problem.robot.chain;
    let mut random = rng(7);
    for mode in [TaskMode::Pose, TaskMode::TorchAxis] {
        for _ in 0..20 {
            let q = common::random_q(&mut random, 7, 3.0);
            let configuration = Configuration::new(chain, &q);
            // At zero error the error's derivative is exactly −J_task.
            let here = configuration.tool_pose();
            let task = Task::new(mode, &configuration, &here);
            assert!(task.error.norm() < 1e-12);
            for i in 0..7 {
                let h = 1e-6;
                let (mut plus, mut minus) = (q, q);
                plus[i] += h;
                minus[i] -= h;
                let ep = Task::new(mode, &Configuration::new(chain, &plus), &here).error;
                let em = Task::new(mode, &Configuration::new(chain, &minus), &here).error;
                let numerical = (ep - em) / (2.0 * h);
                for r in 0..task.dimension {
                    assert_close(
                        -numerical[r],
                        task.jacobian[(r, i)],
                        1e-6,
                        &format!("{mode:?} row {r} column {i}"),
                    );
                }
            }
        }
    }
}

#[test]
fn example1_start_is_on_the_first_seam_pose() {
    let problem = shipped("paper_example1.toml");
    let run_problem = problem.run_problem().expect("seam and start");
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let expected = rotation_from_euler_zyx(0.0, 0.0, 0.0);
    let tool = Configuration::new(&problem.robot.chain, &start).tool_pose();
    assert!((tool.position - seam.first_pose().position).norm() < 1e-7);
    assert!(tool.rotation.angle_to(&expected) < 1e-7);
    for (i, &value) in EXAMPLE1_START.iter().enumerate() {
        assert_close(start[i], value, 1e-14, "NOTES.md start");
    }
}

#[test]
fn the_reused_qp_solver_agrees_with_a_freshly_built_one() {
    // Some Jacobian entries are exactly 0 (the table axis is the base z axis); had the pattern
    // dropped them, every in-place update would be refused and the steps would fall back. A
    // tight solver tolerance, so that the two solutions (equilibrated differently) must agree
    // closely.
    let problem = example1_with("[controller.qp]\ntolerance = 1e-10\n");
    let run_problem = problem.run_problem().expect("seam and start");
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let settings = problem.controller;
    let limits = || JointLimitSet::new(&problem.robot, &settings.qp.damper());
    let mut reused = QpController::new(TaskMode::Pose, &settings, limits()).expect("builds");
    let mut q = start;
    let zero = JointVector::zeros();
    let mut compared = 0;
    for k in 0..400 {
        let desired = seam.desired_pose(k + 1);
        let configuration = Configuration::new(&problem.robot.chain, &q);
        let input = StepInput {
            chain: &problem.robot.chain,
            configuration: &configuration,
            previous_rate: &zero,
            desired: &desired,
            dt: seam.dt(),
        };
        let output = reused.step(&input);
        assert_eq!(output.status.outcome, StepOutcome::Solved, "step {k}");
        if k % 50 == 49 {
            let mut fresh = QpController::new(TaskMode::Pose, &settings, limits()).expect("builds");
            let expected = fresh.step(&input);
            let difference = (output.rate - expected.rate).norm();
            assert!(
                difference <= 1e-6 * expected.rate.norm().max(1e-3),
                "step {k}: {difference}"
            );
            compared += 1;
        }
        q += output.rate * seam.dt();
    }
    assert_eq!(compared, 8);
    assert!(q[1].abs() > 0.0, "the tilt moved away from 0");
}
