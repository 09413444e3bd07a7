//! The closed form on chains that are not a standard DH table but have the paper's structure
//! (the paper's cell as URDF, in modified DH, with a bent torch, a base offset, reversed joint
//! axes), through the standard-DH table equivalent to their joint axes. Checked against the
//! closed form of the paper's own DH table (problems/rhino_xr3_positioner.toml), against
//! Table 1 itself, and by forward kinematics computed here.

mod common;

use common::MODIFIED_DH;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use common::{paper_robot, random_chain, random_q, rng};
use nalgebra::{Rotation3, Translation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rp_planner::ik::{ClosedForm, IkSolutions, wrap_angle};
use rp_planner::kinematics::{Chain, ChainJoint, Frame, Transform, equivalent_dh, forward_kinematics};
use rp_planner::problem::Origin;
use rp_planner::{Error, JointVector, Pose, Problem, Robot};

fn problems_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

fn robot_in_problems(name: &str, text: &str) -> Robot {
    Problem::from_text(text, Origin::File(problems_dir().join(name))).unwrap_or_else(|e| panic!("{e}")).robot
}

fn shipped_robot(name: &str) -> Robot {
    Problem::from_file(&problems_dir().join(name)).unwrap_or_else(|e| panic!("{e}")).robot
}

/// `Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll)`, angles in deg.
fn transform(xyz: [f64; 3], rpy_deg: [f64; 3]) -> Frame {
    let [roll, pitch, yaw] = rpy_deg.map(f64::to_radians);
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), pitch)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), roll);
    Frame::from_parts(Translation3::new(xyz[0], xyz[1], xyz[2]), rotation)
}

fn pose_of(frame: &Frame) -> Pose {
    Pose { position: frame.translation.vector, rotation: frame.rotation }
}

fn frame_of(pose: &Pose) -> Frame {
    Frame::from_parts(pose.position.into(), pose.rotation)
}

/// Position (length unit) and rotation-matrix (entries) differences of `q`'s tool frame on
/// `chain` from `pose`, by forward kinematics.
fn miss(chain: &Chain, q: &JointVector, pose: &Pose) -> (f64, f64) {
    let tool = forward_kinematics(chain, q).tool().to_owned();
    ((tool.translation.vector - pose.position).norm(), (tool.rotation.matrix() - pose.rotation.matrix()).abs().max())
}

/// Every closed-form solution of `pose` at `tilt`, or `None` when out of reach.
fn solutions(solver: &ClosedForm, pose: &Pose, tilt: f64) -> Option<IkSolutions> {
    match solver.solve(pose, tilt) {
        Ok(found) => Some(found),
        Err(Error::Unreachable(_)) => None,
        Err(other) => panic!("{other}"),
    }
}

/// Asserts that two solution sets hold the same joint vectors (after `map` on each of `b`'s),
/// each to 1e-9 rad modulo 2π, and returns how many.
#[track_caller]
fn assert_same_solutions(a: &IkSolutions, b: &IkSolutions, map: &dyn Fn(&JointVector) -> JointVector) -> usize {
    let (a, b) = (a.solutions(), b.solutions());
    assert_eq!(a.len(), b.len(), "solution counts");
    let close = |x: &JointVector, y: &JointVector| (0..7).all(|i| wrap_angle(x[i] - y[i]).abs() <= 1e-9);
    for s in b {
        let mapped = map(&s.q);
        assert!(a.iter().any(|r| close(&r.q, &mapped)), "{mapped:?} is not among {:?}", a.iter().map(|r| r.q).collect::<Vec<_>>());
    }
    for r in a {
        assert!(b.iter().any(|s| close(&r.q, &map(&s.q))), "{:?} has no counterpart", r.q);
    }
    a.len()
}

/// Sampled targets of the paper's chain: the tool poses of random configurations, with their
/// tilts, two regular poses given directly and example 1's start pose, whose solutions form a
/// family in the table angle.
fn sampled_targets(rng: &mut ChaCha8Rng, count: usize) -> Vec<(Pose, f64)> {
    let dh = paper_robot();
    let mut targets = Vec::new();
    for _ in 0..count {
        let q = random_q(rng, 7, PI);
        targets.push((pose_of(forward_kinematics(&dh.chain, &q).tool()), q[1]));
    }
    for (position, euler, tilt) in [([10.0, 3.0, 6.0], [20.0, -60.0, 10.0], 15.0), ([4.0, 4.0, 2.0], [0.0, -45.0, 0.0], -45.0), ([4.0, 4.0, 2.0], [0.0, 0.0, 0.0], 0.0)] {
        let [a, b, c] = euler.map(f64::to_radians);
        targets.push((Pose::from_position_euler(Vector3::from(position), a, b, c), f64::to_radians(tilt)));
    }
    targets
}

/// Checks the closed form of `chain` against the paper's DH closed form: at each sampled DH
/// target `P` (and tilt) the chain's target is `from_dh(P)`, and its solutions must be the DH
/// table's carried by `map`; every solution is checked by forward kinematics on `chain`.
/// Returns the number of solutions.
fn agrees_with_the_dh_closed_form(chain: &Chain, from_dh: &dyn Fn(&Pose) -> Pose, map: &dyn Fn(&JointVector) -> JointVector, seed: u64) -> usize {
    let dh = ClosedForm::new(&paper_robot().chain).expect("the paper's table");
    let solver = ClosedForm::new(chain).unwrap_or_else(|e| panic!("{e}"));
    let mut rng = rng(seed);
    let mut total = 0;
    for (dh_pose, tilt) in sampled_targets(&mut rng, 60) {
        let target = from_dh(&dh_pose);
        match (solutions(&dh, &dh_pose, tilt), solutions(&solver, &target, tilt)) {
            (Some(a), Some(b)) => {
                assert_eq!((a.is_degenerate(), a.free_joint()), (b.is_degenerate(), b.free_joint()), "{dh_pose:?}");
                total += assert_same_solutions(&b, &a, map);
                for s in b.solutions() {
                    let (position, rotation) = miss(chain, &s.q, &target);
                    assert!(position <= 1e-9 && rotation <= 1e-9, "FK misses by {position:e}, {rotation:e}");
                }
            }
            (None, None) => {}
            _ => panic!("reachable for one chain only: {dh_pose:?}"),
        }
    }
    total
}

#[test]
fn the_equivalent_table_of_the_paper_chain_rebuilt_from_its_joints_is_table_1() {
    let dh = paper_robot();
    let rebuilt = Chain::from_joints(dh.chain.joints(), dh.chain.tool()).expect("7 joints");
    assert!(rebuilt.dh_rows().is_none(), "only the joints and the tool are kept");
    let table = equivalent_dh(&rebuilt);
    let expected = dh.chain.dh_rows().expect("a DH table");
    for (i, (row, want)) in table.rows().iter().zip(expected).enumerate() {
        for (value, wanted, what) in [(row.a, want.a, "a"), (row.alpha, want.alpha, "alpha"), (row.d, want.d, "d")] {
            assert!((value - wanted).abs() <= 1e-12, "row {}: {what} {value} against {wanted}", i + 1);
        }
        assert!(wrap_angle(row.theta_offset - want.theta_offset).abs() <= 1e-12, "row {} theta offset", i + 1);
    }
    assert!(table.is_plain(), "B = E = I and no reversed axis: {table:?}");
}

#[test]
fn the_equivalent_table_reproduces_random_chains_with_parallel_and_reversed_axes() {
    let mut rng = rng(21);
    let mut worst: f64 = 0.0;
    for case in 0..60 {
        let chain = random_chain(&mut rng, 3 + case % 8, case % 3 == 0);
        // Make some consecutive axes parallel or antiparallel (and some coincident).
        let mut joints: Vec<ChainJoint> = chain.joints().to_vec();
        for joint in joints.iter_mut().skip(1) {
            match rng.random_range(0..4) {
                0 => joint.fixed.rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), rng.random_range(-PI..PI)),
                1 => joint.fixed.rotation = Rotation3::from_axis_angle(&Vector3::x_axis(), PI),
                2 => {
                    joint.fixed.rotation = Rotation3::identity();
                    joint.fixed.translation.vector = Vector3::new(0.0, 0.0, rng.random_range(-1.0..1.0));
                }
                _ => {}
            }
        }
        let chain = Chain::from_joints(&joints, chain.tool()).expect("valid");
        let table = equivalent_dh(&chain);
        for _ in 0..20 {
            let q = random_q(&mut rng, chain.dof(), PI);
            let (a, b) = (*forward_kinematics(&chain, &q).tool(), table.tool_frame(&q));
            worst = worst.max((a.to_homogeneous() - b.to_homogeneous()).abs().max());
        }
    }
    println!("equivalent table vs chain: largest tool-frame difference {worst:.1e}");
    assert!(worst <= 1e-11, "{worst:e}");
}

#[test]
fn the_paper_cell_as_urdf_gives_the_dh_tables_closed_form_solutions() {
    let urdf = shipped_robot("rhino_xr3_positioner_urdf.toml");
    assert!(urdf.chain.dh_rows().is_none(), "a URDF chain is not a DH table");
    let count = agrees_with_the_dh_closed_form(&urdf.chain, &|p| *p, &|q| *q, 1);
    println!("URDF cell: {count} closed-form solutions, each equal to the DH table's");
    assert!(count >= 200, "{count}");
}

#[test]
fn the_paper_robot_in_modified_dh_gives_the_same_closed_form_solutions() {
    let modified = robot_in_problems("modified.toml", MODIFIED_DH);
    let count = agrees_with_the_dh_closed_form(&modified.chain, &|p| *p, &|q| *q, 2);
    assert!(count >= 200, "{count}");
}

#[test]
fn a_bent_torch_and_a_base_offset_keep_the_closed_form() {
    let dh = paper_robot();
    // A torch 30 deg off the roll axis with its tip off it, and the table frame moved.
    let tool = transform([0.8, -0.5, 2.0], [10.0, 30.0, -20.0]);
    let base = transform([3.0, -2.0, 1.5], [40.0, -15.0, 70.0]);
    let mut joints: Vec<ChainJoint> = dh.chain.joints().to_vec();
    joints[0].fixed = base * joints[0].fixed;
    let chain = Chain::from_joints(&joints, &(*dh.chain.tool() * tool)).expect("7 joints");
    // T_chain(q) = base · T_dh(q) · tool: the DH target P is the chain's base · P · tool.
    let from_dh = |p: &Pose| pose_of(&(base * frame_of(p) * tool));
    let count = agrees_with_the_dh_closed_form(&chain, &from_dh, &|q| *q, 3);
    assert!(count >= 200, "{count}");
    // And through a problem file: a tool offset off the roll axis, DH and URDF robots alike.
    let tool_line = "tool = { xyz = [0.4, -0.7, 1.9], rpy_deg = [12.0, -35.0, 80.0] }";
    for file in ["rhino_xr3_positioner.toml", "rhino_xr3_positioner_urdf.toml"] {
        let text = std::fs::read_to_string(problems_dir().join(file)).expect("shipped");
        let text = text.replacen("length_unit = \"in\"", &format!("length_unit = \"in\"\n{tool_line}"), 1);
        let robot = robot_in_problems(file, &text);
        let tool = transform([0.4, -0.7, 1.9], [12.0, -35.0, 80.0]);
        let from_dh = move |p: &Pose| pose_of(&(frame_of(p) * tool));
        assert!(agrees_with_the_dh_closed_form(&robot.chain, &from_dh, &|q| *q, 4) >= 200);
    }
}

#[test]
fn reversed_joint_axes_keep_the_closed_form_with_the_joint_values_negated() {
    let dh = paper_robot();
    // Reverse the table, waist and elbow axes: joint i's frame turned by Rx(π), the next fixed
    // transform turned back, so that q_i now turns the other way.
    let flip = Transform::rotation(Vector3::x() * PI);
    let reversed = [0usize, 2, 4];
    let mut joints: Vec<ChainJoint> = dh.chain.joints().to_vec();
    let mut tool = *dh.chain.tool();
    for &i in &reversed {
        joints[i].fixed *= flip;
        if i + 1 < joints.len() { joints[i + 1].fixed = flip * joints[i + 1].fixed } else { tool = flip * tool }
    }
    let chain = Chain::from_joints(&joints, &tool).expect("7 joints");
    let negate = |q: &JointVector| {
        let mut q = *q;
        for &i in &reversed {
            q[i] = -q[i];
        }
        q
    };
    // Independent check of the construction: FK of the reversed chain at q is FK of the
    // table at q with those joints negated.
    let mut rng = rng(5);
    for _ in 0..20 {
        let q = random_q(&mut rng, 7, PI);
        let (a, b) = (*forward_kinematics(&chain, &q).tool(), *forward_kinematics(&dh.chain, &negate(&q)).tool());
        assert!((a.to_homogeneous() - b.to_homogeneous()).abs().max() <= 1e-12);
    }
    let table = equivalent_dh(&chain);
    assert_eq!(table.signs()[4], -1.0, "the elbow, parallel to the shoulder, is reversed in the table: {:?}", table.signs());
    let count = agrees_with_the_dh_closed_form(&chain, &|p| *p, &negate, 6);
    assert!(count >= 200, "{count}");
}

#[test]
fn chains_of_another_structure_say_why_in_one_line() {
    let ur10e = shipped_robot("ur10e_positioner.toml");
    let reason = |chain: &Chain| match ClosedForm::new(chain) {
        Err(Error::ClosedFormNotApplicable { reason }) => reason,
        other => panic!("expected ClosedFormNotApplicable, got {other:?}"),
    };
    let text = reason(&ur10e.chain);
    assert!(text.contains("8 joints") && !text.contains('\n'), "{text}");
    // A bent wrist (60 deg between pitch and roll axes) in modified DH: refused on alpha6 of
    // the equivalent table.
    let bent = MODIFIED_DH.replace("a = 0.35, alpha = -90.0", "a = 0.35, alpha = -60.0");
    assert_ne!(bent, MODIFIED_DH);
    let text = reason(&robot_in_problems("bent.toml", &bent).chain);
    assert!(text.contains("alpha6") && text.contains("equivalent"), "{text}");
    // An elbow axis tilted off the shoulder's: not parallel any more.
    let tilted = MODIFIED_DH.replace("{ name = \"wrist_pitch\", a = 9.0, alpha = 0.0", "{ name = \"wrist_pitch\", a = 9.0, alpha = 0.5");
    assert_ne!(tilted, MODIFIED_DH);
    assert!(reason(&robot_in_problems("tilted.toml", &tilted).chain).contains("alpha4 and alpha5"));
}
