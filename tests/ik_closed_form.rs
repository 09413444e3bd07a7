//! The closed-form fixed-tilt inverse kinematics, checked by forward kinematics computed here,
//! by round trips from random configurations, and by the geometry of the degenerate family.

mod common;

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use common::{EXAMPLE1_START, paper_robot, rng};
use nalgebra::{DMatrix, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rp_planner::ik::{
    ClosedForm, IkSolution, IkSolutions, Metrics, ReachFailure, TILT_JOINT, closed_form_ik, wrap_angle,
};
use rp_planner::kinematics::{Chain, DhRow, JointKind, forward_kinematics, jacobian, singular_values};
use rp_planner::{Error, JointVector, Pose, Robot};

/// Position error (length unit) and orientation error (rad) of `q` against `pose`, computed
/// from the Frobenius distance of the rotations: `‖R_a − R_b‖ = 2√2 sin(θ/2)`.
fn independent_pose_error(chain: &Chain, q: &JointVector, pose: &Pose) -> (f64, f64) {
    let tool = *forward_kinematics(chain, q).tool();
    let position = (tool.translation.vector - pose.position).norm();
    let frobenius = (tool.rotation.matrix() - pose.rotation.matrix()).norm();
    let angle = 2.0 * (frobenius / (2.0 * 2f64.sqrt())).min(1.0).asin();
    (position, angle)
}

/// A configuration uniformly within the robot's limits.
fn random_within_limits(rng: &mut ChaCha8Rng, robot: &Robot) -> JointVector {
    let mut q = JointVector::zeros();
    for (i, joint) in robot.joints.iter().enumerate() {
        q[i] = rng.random_range(joint.limits.min..joint.limits.max);
    }
    q
}

/// Whether two configurations agree to `tolerance` (rad), modulo 2π.
fn same_angles(a: &JointVector, b: &JointVector, dof: usize, tolerance: f64) -> bool {
    (0..dof).all(|i| wrap_angle(a[i] - b[i]).abs() <= tolerance)
}

/// σ_min / σ_max of the Jacobian with the tilt column removed: the conditioning of the
/// fixed-tilt problem (0 where its solutions merge).
fn fixed_tilt_conditioning(chain: &Chain, q: &JointVector) -> f64 {
    let mut j = jacobian(chain, &forward_kinematics(chain, q));
    j.column_mut(TILT_JOINT).fill(0.0);
    let sigma = singular_values(&j, chain.dof());
    // Six of the seven columns remain: the five largest of σ over six.
    sigma.smallest() / sigma.largest()
}

#[derive(Debug, Default)]
struct RoundTrip {
    poses: usize,
    regular: usize,
    found: usize,
    solutions: usize,
    worst_position: f64,
    worst_orientation: f64,
}

/// FK → IK → FK for `count` configurations drawn by `draw`.
fn round_trip(chain: &Chain, count: usize, mut draw: impl FnMut() -> JointVector) -> RoundTrip {
    let solver = ClosedForm::new(chain).expect("the structure applies");
    let mut stats = RoundTrip::default();
    let mut solutions = IkSolutions::new();
    for _ in 0..count {
        let q = draw();
        let pose = Pose::from_frame(forward_kinematics(chain, &q).tool());
        solver.solve_into(&pose, q[TILT_JOINT], &mut solutions).expect("a pose from FK is reachable");
        stats.poses += 1;
        stats.solutions += solutions.solutions().len();
        for solution in solutions.solutions() {
            let (position, orientation) = independent_pose_error(chain, &solution.q, &pose);
            assert!(position <= 1e-9 && orientation <= 1e-9, "{position:e} {orientation:e} at {q:?}");
            assert_eq!(solution.q[TILT_JOINT], q[TILT_JOINT], "the tilt is held");
            stats.worst_position = stats.worst_position.max(position);
            stats.worst_orientation = stats.worst_orientation.max(orientation);
        }
        if fixed_tilt_conditioning(chain, &q) > 1e-6 {
            stats.regular += 1;
            let found = solutions.solutions().iter().any(|s| same_angles(&s.q, &q, 7, 1e-7));
            assert!(found, "original configuration {q:?} not among {} solutions", solutions.solutions().len());
            stats.found += 1;
        }
    }
    stats
}

#[test]
fn round_trip_over_10000_random_configurations_within_limits() {
    let robot = paper_robot();
    let mut rng = rng(3);
    let stats = round_trip(&robot.chain, 10_000, || random_within_limits(&mut rng, &robot));
    eprintln!("paper chain round trip: {stats:?}");
    assert_eq!(stats.poses, 10_000);
    assert!(stats.regular >= 9_900, "almost every random configuration is regular: {stats:?}");
    assert_eq!(stats.found, stats.regular);
    assert!(stats.solutions >= 2 * stats.poses, "several branches per pose: {stats:?}");
}

/// A chain with the paper's structure but random lengths, offsets, first two twists and signs
/// of the ±90° twists.
fn random_structured_chain(rng: &mut ChaCha8Rng) -> Chain {
    let mut length = |lo: f64, hi: f64| rng.random_range(lo..hi) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let (d1, a2, d2, d3) = (length(0.0, 5.0), length(0.0, 15.0), length(0.0, 3.0), length(0.0, 6.0));
    let (a4, a5, a6, d7) = (length(3.0, 12.0), length(3.0, 12.0), length(0.0, 2.0), length(0.0, 8.0));
    let mut sign = || if rng.random_bool(0.5) { FRAC_PI_2 } else { -FRAC_PI_2 };
    let (alpha3, alpha6) = (sign(), sign());
    let alpha1 = rng.random_range(-PI..PI);
    let alpha2 = rng.random_range(-PI..PI);
    let mut offset = || rng.random_range(-PI..PI);
    let row = |a: f64, alpha: f64, d: f64, theta_offset: f64| DhRow { a, alpha, d, theta_offset, kind: JointKind::Revolute };
    Chain::new(&[
        row(0.0, alpha1, d1, offset()),
        row(a2, alpha2, d2, offset()),
        row(0.0, alpha3, d3, offset()),
        row(a4, 0.0, 0.0, offset()),
        row(a5, 0.0, 0.0, offset()),
        row(a6, alpha6, 0.0, offset()),
        row(0.0, 0.0, d7, offset()),
    ])
    .expect("seven rows")
}

#[test]
fn round_trip_on_random_chains_with_the_same_structure() {
    let mut rng = rng(11);
    for _ in 0..20 {
        let chain = random_structured_chain(&mut rng);
        let mut draw_rng = rng.clone();
        let stats = round_trip(&chain, 300, || {
            let mut q = JointVector::zeros();
            for value in q.iter_mut().take(7) {
                *value = draw_rng.random_range(-PI..PI);
            }
            q
        });
        assert!(stats.regular >= 290, "{stats:?} for {chain:?}");
        rng = draw_rng;
    }
}

#[test]
fn chains_of_another_structure_are_refused_with_the_reason() {
    let robot = paper_robot();
    let rows: Vec<DhRow> = robot.chain.dh_rows().expect("a standard DH table").to_vec();
    let altered = |change: &dyn Fn(&mut Vec<DhRow>)| {
        let mut rows = rows.clone();
        change(&mut rows);
        match ClosedForm::new(&Chain::new(&rows).expect("valid chain")) {
            Err(Error::ClosedFormNotApplicable { reason }) => reason,
            other => panic!("expected ClosedFormNotApplicable, got {other:?}"),
        }
    };
    assert!(altered(&|r| { r.pop(); }).contains("6 joints"));
    assert!(altered(&|r| r[4].kind = JointKind::Prismatic).contains("joint 5 is prismatic"));
    assert!(altered(&|r| r[0].a = 1.0).contains("a1"));
    assert!(altered(&|r| r[2].alpha = 1.0).contains("alpha3"));
    assert!(altered(&|r| r[3].alpha = 0.1).contains("alpha4"));
    assert!(altered(&|r| r[4].d = 0.5).contains("d4 and d5"));
    assert!(altered(&|r| r[3].a = 0.0).contains("a4 and a5"));
    assert!(altered(&|r| r[5].d = 0.5).contains("d6"));
    assert!(altered(&|r| r[5].alpha = 0.0).contains("alpha6"));
    // a7 and alpha7 only move the tool off the roll axis: the table equivalent to the joint
    // axes folds them into its tool frame, and the closed form applies.
    for change in [&(|r: &mut Vec<DhRow>| r[6].a = 0.2) as &dyn Fn(&mut Vec<DhRow>), &|r| r[6].alpha = 0.3] {
        let mut changed = rows.clone();
        change(&mut changed);
        assert!(ClosedForm::new(&Chain::new(&changed).expect("valid chain")).is_ok());
    }
    let error = closed_form_ik(&Chain::new(&rows[..6]).expect("valid"), &Pose::from_position_euler(Vector3::zeros(), 0.0, 0.0, 0.0), 0.0);
    assert!(matches!(error, Err(Error::ClosedFormNotApplicable { .. })));
}

fn example1_start_pose() -> Pose {
    Pose::from_position_euler(Vector3::new(4.0, 4.0, 2.0), 0.0, 0.0, 0.0)
}

#[test]
fn the_example_1_start_pose_is_degenerate_and_its_family_is_sampled() {
    let robot = paper_robot();
    let chain = &robot.chain;
    let pose = example1_start_pose();
    let solutions = closed_form_ik(chain, &pose, 0.0).expect("reachable");
    assert!(solutions.is_degenerate());
    assert_eq!(solutions.free_joint(), Some(0), "the table rotation is free");
    let samples = solutions.solutions();
    let mut table_angles: Vec<f64> = samples.iter().map(|s| s.q[0]).collect();
    table_angles.sort_by(f64::total_cmp);
    table_angles.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    assert!(table_angles.len() >= 36, "the family is sampled over many table angles: {}", table_angles.len());
    for sample in samples {
        let (position, orientation) = independent_pose_error(chain, &sample.q, &pose);
        assert!(position <= 1e-9 && orientation <= 1e-9);
        // NOTES.md: the fixed-tilt problem is singular at every point of the family.
        assert!(fixed_tilt_conditioning(chain, &sample.q) < 1e-9, "{:?}", sample.q);
    }
}

#[test]
fn the_notes_start_configuration_lies_on_the_example_1_family() {
    let robot = paper_robot();
    let solver = ClosedForm::new(&robot.chain).expect("applies");
    let notes = robot.chain.joint_vector(&EXAMPLE1_START).expect("7 joints");
    let mut solutions = IkSolutions::new();
    solver.solve_with_table_angle(&example1_start_pose(), 0.0, notes[0], &mut solutions).expect("reachable");
    // NOTES.md gives nine decimals, so the configuration matches to about 1e-9.
    let on_family = solutions.solutions().iter().any(|s| same_angles(&s.q, &notes, 7, 1e-8));
    assert!(on_family, "{:?}", solutions.solutions().iter().map(|s| s.q).collect::<Vec<_>>());
}

#[test]
fn vertical_approach_at_tilt_zero_is_degenerate_and_a_small_tilt_is_not() {
    let robot = paper_robot();
    let pose = Pose::from_position_euler(Vector3::new(5.0, -3.0, 4.0), 60f64.to_radians(), 0.0, 0.0);
    let degenerate = closed_form_ik(&robot.chain, &pose, 0.0).expect("reachable");
    assert!(degenerate.is_degenerate());
    let tilted = closed_form_ik(&robot.chain, &pose, 1e-3).expect("reachable");
    assert!(!tilted.is_degenerate());
    assert!(!tilted.is_empty() && tilted.solutions().len() <= 8);
    for s in tilted.solutions() {
        let (position, orientation) = independent_pose_error(&robot.chain, &s.q, &pose);
        assert!(position <= 1e-9 && orientation <= 1e-9);
    }
}

#[test]
fn a_pose_beyond_the_arm_reports_how_far() {
    let robot = paper_robot();
    let chain = &robot.chain;
    let solver = ClosedForm::new(chain).expect("applies");
    // Elbow straight (θ5 = q5 − 90° = 0): the wrist-pitch axis is at full reach a4 + a5 from
    // the shoulder, along the upper arm. Moving the pose by `delta` along the upper arm keeps
    // it in the arm's plane, so with the same table angle the wrist-pitch axis is exactly
    // `delta` beyond reach.
    let q = chain.joint_vector(&[0.4, 0.3, 0.2, -0.7, FRAC_PI_2, 0.0, 0.1]).expect("7 joints");
    let frames = forward_kinematics(chain, &q);
    let outward = (frames.joint_origin(4) - frames.joint_origin(3)).normalize();
    for delta in [1e-3, 0.75, 6.0] {
        let mut pose = Pose::from_frame(frames.tool());
        pose.position += outward * delta;
        let mut solutions = IkSolutions::new();
        match solver.solve_with_table_angle(&pose, q[TILT_JOINT], q[0], &mut solutions) {
            Err(Error::Unreachable(miss)) => {
                assert_eq!(miss.failure, ReachFailure::BeyondReach);
                assert!((miss.distance - delta).abs() <= 1e-9, "{miss:?} for {delta}");
                assert!(miss.to_string().contains("beyond the reach"));
            }
            other => panic!("expected Unreachable, got {other:?}"),
        }
    }
    // Far from the cell (but still in a plane through the waist axis for this table angle),
    // every branch falls short by the distance from the table origin, give or take
    // everything between it and the wrist-pitch axis, less the arm's reach.
    let rows = chain.dh_rows().expect("a standard DH table");
    let offsets: f64 = [rows[0].d, rows[1].a, rows[2].d, rows[5].a, rows[6].d].iter().map(|v| v.abs()).sum();
    let reach = rows[3].a.abs() + rows[4].a.abs();
    let mut pose = Pose::from_frame(frames.tool());
    pose.position += outward * 40.0;
    let far = pose.position.norm();
    match solver.solve(&pose, q[TILT_JOINT]) {
        Err(Error::Unreachable(miss)) => {
            assert_eq!(miss.failure, ReachFailure::BeyondReach);
            let (low, high) = (far - offsets - reach, far + offsets - reach);
            assert!(miss.distance >= low - 1e-9 && miss.distance <= high + 1e-9, "{miss:?} not in [{low}, {high}]");
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

/// `min over q1 of |(a' × p')_z|` in frame 2, by brute force over the table angle with forward
/// kinematics of the first two joints.
fn arm_plane_misfit(chain: &Chain, pose: &Pose, tilt: f64) -> f64 {
    (0..36_000)
        .map(|i| {
            let mut q = JointVector::zeros();
            q[0] = i as f64 * TAU / 36_000.0;
            q[1] = tilt;
            let frame2 = *forward_kinematics(chain, &q).frame(2);
            let a = frame2.rotation.inverse() * pose.approach();
            let p = frame2.inverse_transform_point(&pose.position.into());
            (a.x * p.y - a.y * p.x).abs()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_pose_no_table_angle_brings_into_the_arm_plane_reports_the_misfit() {
    let robot = paper_robot();
    let chain = &robot.chain;
    let mut rng = rng(5);
    let mut checked = 0;
    for _ in 0..2000 {
        let position = Vector3::new(rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0));
        let pose = Pose::from_position_euler(position, rng.random_range(-PI..PI), rng.random_range(-1.5..1.5), rng.random_range(-PI..PI));
        let tilt = rng.random_range(-2.0..2.0);
        if let Err(Error::Unreachable(miss)) = closed_form_ik(chain, &pose, tilt)
            && miss.failure == ReachFailure::ArmPlane
        {
            let brute = arm_plane_misfit(chain, &pose, tilt);
            assert!((miss.distance - brute).abs() <= 1e-6 * brute.max(1.0), "{miss:?} vs {brute}");
            checked += 1;
            if checked == 5 {
                return;
            }
        }
    }
    panic!("found only {checked} poses out of the arm plane");
}

#[test]
fn angles_are_wrapped_and_solutions_are_ordered_by_manipulability() {
    let robot = paper_robot();
    let mut rng = rng(8);
    for _ in 0..200 {
        let q = random_within_limits(&mut rng, &robot);
        let pose = Pose::from_frame(forward_kinematics(&robot.chain, &q).tool());
        let solutions = closed_form_ik(&robot.chain, &pose, q[TILT_JOINT]).expect("reachable");
        let list = solutions.solutions();
        for s in list {
            for (i, value) in s.q.iter().take(7).enumerate() {
                if i != TILT_JOINT {
                    assert!(*value > -PI && *value <= PI, "{value}");
                }
            }
        }
        assert!(list.windows(2).all(|w| w[0].manipulability >= w[1].manipulability));
        assert_eq!(solutions.best().map(|s| s.manipulability), list.first().map(|s| s.manipulability));
    }
}

#[test]
fn manipulability_and_sigma_min_match_an_independent_svd() {
    let robot = paper_robot();
    let chain = &robot.chain;
    let fast = ClosedForm::new(chain).expect("applies").with_metrics(Metrics::Manipulability);
    let full = ClosedForm::new(chain).expect("applies");
    let mut rng = rng(9);
    for _ in 0..100 {
        let q = random_within_limits(&mut rng, &robot);
        let pose = Pose::from_frame(forward_kinematics(chain, &q).tool());
        let with_sigma = full.solve(&pose, q[TILT_JOINT]).expect("reachable");
        let without = fast.solve(&pose, q[TILT_JOINT]).expect("reachable");
        assert_eq!(with_sigma.solutions().len(), without.solutions().len());
        for (a, b) in with_sigma.solutions().iter().zip(without.solutions()) {
            assert_eq!(a.q, b.q);
            assert_eq!(b.sigma_min, None);
            check_metrics(chain, a);
        }
    }
}

fn check_metrics(chain: &Chain, solution: &IkSolution) {
    let j = jacobian(chain, &forward_kinematics(chain, &solution.q));
    let dynamic = DMatrix::from_fn(6, 7, |r, c| j[(r, c)]);
    let gram = &dynamic * dynamic.transpose();
    let w = gram.determinant().max(0.0).sqrt();
    assert!((solution.manipulability - w).abs() <= 1e-8 * w.max(1.0), "{} vs {w}", solution.manipulability);
    let sigma = dynamic.svd(false, false).singular_values.min();
    let reported = solution.sigma_min.expect("full metrics");
    assert!((reported - sigma).abs() <= 1e-10 * sigma.max(1.0), "{reported} vs {sigma}");
}

#[test]
fn solve_into_reuses_its_buffer_and_agrees_with_solve() {
    let robot = paper_robot();
    let solver = ClosedForm::new(&robot.chain).expect("applies");
    let mut reused = IkSolutions::new();
    let mut rng = rng(10);
    for _ in 0..50 {
        let q = random_within_limits(&mut rng, &robot);
        let pose = Pose::from_frame(forward_kinematics(&robot.chain, &q).tool());
        solver.solve_into(&pose, q[TILT_JOINT], &mut reused).expect("reachable");
        let fresh = solver.solve(&pose, q[TILT_JOINT]).expect("reachable");
        assert_eq!(reused.solutions(), fresh.solutions());
        assert!(!reused.is_degenerate());
    }
    solver.solve_into(&example1_start_pose(), 0.0, &mut reused).expect("reachable");
    assert!(reused.is_degenerate());
}

#[test]
fn the_solver_can_be_shared_between_threads() {
    fn shareable<T: Send + Sync>() {}
    shareable::<ClosedForm>();
    shareable::<IkSolutions>();
}
