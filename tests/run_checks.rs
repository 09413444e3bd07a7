//! What `run` checks beyond the file's syntax, against independent figures: the chain's reach
//! (a sum of link lengths) bounds every tool position, a seam that leaves the workspace fails
//! where the closed-form inverse kinematics stops finding solutions, and the tracking bound
//! that fails a run is the file's, reported at the step the CSV of an unbounded run shows.

mod common;

use std::path::{Path, PathBuf};

use common::table::Table;
use rand::Rng;
use rp_planner::ik::closed_form_ik;
use rp_planner::kinematics::{Configuration, DhRow, JointKind, Pose};
use rp_planner::planner::{TrackedQuantity, TrackingLoss};
use rp_planner::robot::{Joint, JointLimits};
use rp_planner::{Chain, ControllerKind, Error, LengthUnit, Origin, Problem, Robot, plan};

fn problems_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// A problem from `text`, as if it lay beside the shipped problems.
fn problem_from_text(text: &str) -> Result<Problem, Error> {
    Problem::from_text(text, Origin::File(problems_dir().join("check.toml")))
}

fn random_robot(rng: &mut rand_chacha::ChaCha8Rng, dof: usize) -> Robot {
    let chain = common::random_chain(rng, dof, true);
    let joints = chain
        .joints()
        .iter()
        .enumerate()
        .map(|(i, joint)| Joint {
            name: format!("j{i}"),
            kind: joint.kind,
            positioner: false,
            limits: JointLimits { min: -2.0, max: 1.5, velocity: 1.0, acceleration: 1.0, jerk: 1.0 },
        })
        .collect();
    Robot { name: "random".into(), length_unit: LengthUnit::Metre, chain, joints }
}

#[test]
fn the_reach_bounds_every_tool_position_and_a_stretched_chain_attains_it() {
    // The paper's robot: 3.03 + 11.80 + 5.04 + 9 + 9 + 0.35 + 6.30 in (each row has a or d zero).
    let paper = Problem::builtin_default().expect("built-in").robot;
    common::assert_close(paper.reach(), 44.52, 1e-12, "paper reach");

    let mut rng = common::rng(8);
    for trial in 0..200 {
        let dof = rng.random_range(1..=10);
        let robot = random_robot(&mut rng, dof);
        for _ in 0..20 {
            let q: Vec<f64> = robot.joints.iter().map(|j| rng.random_range(j.limits.min..j.limits.max)).collect();
            let distance = robot.configuration(&q).expect("q").tool_pose().position.norm();
            assert!(distance <= robot.reach() * (1.0 + 1e-12), "trial {trial}: {distance} > {}", robot.reach());
        }
    }
    // A planar chain of revolute rows (alpha = d = 0) stretched out at q = 0 reaches exactly the
    // sum of its |a|.
    let rows: Vec<DhRow> = [0.5, 1.25, 2.0]
        .iter()
        .map(|&a| DhRow { a, alpha: 0.0, d: 0.0, theta_offset: 0.0, kind: JointKind::Revolute })
        .collect();
    let chain = Chain::new(&rows).expect("chain");
    let stretched = Configuration::new(&chain, &chain.joint_vector(&[0.0; 3]).expect("q")).tool_pose().position.norm();
    let robot = Robot {
        name: "planar".into(),
        length_unit: LengthUnit::Metre,
        joints: (0..3)
            .map(|i| Joint {
                name: format!("j{i}"),
                kind: JointKind::Revolute,
                positioner: false,
                limits: JointLimits { min: -1.0, max: 1.0, velocity: 1.0, acceleration: 1.0, jerk: 1.0 },
            })
            .collect(),
        chain,
    };
    common::assert_close(robot.reach(), 3.75, 1e-15, "planar reach");
    common::assert_close(stretched, 3.75, 1e-12, "stretched");
}

/// Whether the closed form finds a solution of `pose` at some tilt on a 1° grid within the
/// tilt's limits (ignoring the other joints' wide limits).
fn reachable_at_some_tilt(robot: &Robot, pose: &Pose) -> bool {
    let tilt = robot.joints[1].limits;
    let (low, high) = (tilt.min.to_degrees().ceil() as i32, tilt.max.to_degrees().floor() as i32);
    (low..=high).any(|deg| {
        closed_form_ik(&robot.chain, pose, f64::from(deg).to_radians()).is_ok_and(|s| !s.solutions().is_empty())
    })
}

#[test]
fn a_seam_that_leaves_the_workspace_fails_where_the_closed_form_stops_finding_solutions() {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs/run_seam_leaves_workspace.toml");
    let text = std::fs::read_to_string(case).expect("case");
    let problem = problem_from_text(&text).expect("valid file");
    let seam = problem.seam.as_ref().expect("seam");
    let error = plan(&problem, ControllerKind::Qp).expect_err("the seam leaves the workspace");
    let Error::Run { error, .. } = &error else { panic!("{error}") };
    let Error::OffSeam(loss) = &**error else { panic!("{error}") };

    // Along the seam, the last step whose pose the closed form reaches at some tilt.
    let steps = seam.step_count();
    let last_reachable = (0..=steps)
        .rev()
        .step_by(5)
        .find(|&k| reachable_at_some_tilt(&problem.robot, &seam.desired_pose(k)))
        .expect("the start is reachable");
    assert!(last_reachable < steps, "the end of the seam is out of reach at every tilt");
    // The run follows the seam to where the workspace ends and fails there: not more than
    // 2 in (100 steps of 0.02 in) before the last reachable pose, and not much after. The
    // bounds let the tool trail by 0.445 in or tilt by 5°, which moves the wrist by at most
    // 2 · 6.3 in · sin(2.5°) = 0.55 in: about 1 in, 50 steps, plus the 5-step grid.
    assert!(
        loss.first_step + 100 >= last_reachable && loss.first_step <= last_reachable + 55,
        "left the seam at step {}, last reachable pose at step {last_reachable}",
        loss.first_step
    );
    assert!(loss.worst_step > loss.first_step && loss.worst_error > loss.first_error);
}

#[test]
fn the_tracking_bound_fails_a_run_at_the_first_step_beyond_it_with_the_worst_error() {
    // The projection scheme leaves up to 4.6e-4 in on example 1. With a bound of 1e-4 in, the
    // run must fail at the first step whose error, in the CSV of an unbounded run, exceeds it.
    let example = std::fs::read_to_string(problems_dir().join("paper_example1.toml")).expect("read");
    let unbounded = problem_from_text(&example.replace("task = \"pose\"", "task = \"pose\"\nmax_position_error = 1e6"))
        .expect("valid");
    let trajectory = plan(&unbounded, ControllerKind::Projection).expect("runs");
    let mut csv = Vec::new();
    trajectory.write_csv(&unbounded.robot, &mut csv).expect("CSV");
    let errors = Table::parse(&csv).numbers("position_error_in");
    let bound = 1e-4;
    let first = errors.iter().position(|&e| e > bound).expect("exceeds 1e-4 somewhere");
    let (worst_step, worst) = errors.iter().enumerate().fold((0, 0.0), |m, (k, &e)| if e > m.1 { (k, e) } else { m });

    let bounded = problem_from_text(&example.replace("task = \"pose\"", "task = \"pose\"\nmax_position_error = 1e-4"))
        .expect("valid");
    let error = plan(&bounded, ControllerKind::Projection).expect_err("beyond the bound");
    let message = error.to_string();
    let Error::Run { error, .. } = error else { panic!("{message}") };
    let Error::OffSeam(loss) = *error else { panic!("{message}") };
    let expected = TrackingLoss {
        quantity: TrackedQuantity::Position,
        first_step: first,
        first_time: first as f64 * 0.04,
        first_error: errors[first],
        worst_step,
        worst_error: worst,
        bound,
        unit: LengthUnit::Inch,
        // What blocked the run is checked in tests/cli_compare.rs.
        cause: loss.cause.clone(),
    };
    assert_eq!(loss, expected);
    assert!(
        message.starts_with(&format!("{}: projection: step {first} (t = ", problems_dir().join("check.toml").display())),
        "{message}"
    );

    // Within the bound the start may be off the seam, and is refused beyond it.
    let off = example.replace("joints = [169.5930330977812,", "joints = [169.6930330977812,");
    assert!(problem_from_text(&off).is_ok_and(|p| plan(&p, ControllerKind::Qp).is_ok()));
    let strict = off.replace("task = \"pose\"", "task = \"pose\"\nmax_position_error = 1e-3");
    let error = plan(&problem_from_text(&strict).expect("valid"), ControllerKind::Qp).expect_err("off the seam");
    assert!(error.to_string().contains("start.joints: the tool point is"), "{error}");
}
