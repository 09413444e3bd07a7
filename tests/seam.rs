//! The seam: constant speed along the polyline, slerped orientation, the step count, and the
//! `[seam]` section's validation.

mod common;

use common::assert_close;
use nalgebra::{UnitQuaternion, Vector3};
use rp_planner::Problem;
use rp_planner::kinematics::{Pose, rotation_vector};
use rp_planner::problem::Origin;
use rp_planner::seam::{Seam, SeamDefect, TaskMode};

fn pose(x: f64, y: f64, z: f64, alpha_deg: f64, beta_deg: f64, gamma_deg: f64) -> Pose {
    Pose::from_position_euler(
        Vector3::new(x, y, z),
        alpha_deg.to_radians(),
        beta_deg.to_radians(),
        gamma_deg.to_radians(),
    )
}

/// An L-shaped seam with a turn of the tool along each leg: 3 in along x, then 4 in along y.
fn l_seam() -> (Vec<Pose>, Seam) {
    let points = vec![
        pose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        pose(3.0, 0.0, 0.0, 30.0, -20.0, 10.0),
        pose(3.0, 4.0, 0.0, -40.0, 15.0, 60.0),
    ];
    let seam = Seam::new(&points, 0.5, 0.04, TaskMode::Pose).expect("valid seam");
    (points, seam)
}

/// Arc length of `p` along the L (independent of the seam's own bookkeeping), and its distance
/// from the polyline.
fn l_arc_length(p: &Vector3<f64>) -> (f64, f64) {
    if p.y.abs() < 1e-12 {
        (p.x, p.z.abs())
    } else {
        (3.0 + p.y, ((p.x - 3.0).powi(2) + p.z.powi(2)).sqrt())
    }
}

#[test]
fn step_count_is_length_over_speed_over_dt_rounded_up() {
    let paper = Seam::new(
        &[
            pose(4.0, 4.0, 2.0, 0.0, 0.0, 0.0),
            pose(4.0, -4.0, 2.0, 0.0, 0.0, 0.0),
        ],
        0.5,
        0.04,
        TaskMode::Pose,
    )
    .expect("valid");
    assert_eq!(paper.step_count(), 400, "8 in at 0.5 in/s every 0.04 s");
    let odd = Seam::new(
        &[
            pose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            pose(1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        ],
        0.3,
        0.1,
        TaskMode::Pose,
    )
    .expect("valid");
    assert_eq!(odd.step_count(), 34, "1/0.3/0.1 = 33.3 steps");
    let last = odd.desired_pose(34);
    assert_close(
        last.position.x,
        1.0,
        1e-15,
        "the last step ends on the last point",
    );
    let (_, seam) = l_seam();
    assert_eq!(seam.step_count(), 350, "7 in at 0.5 in/s every 0.04 s");
}

#[test]
fn position_moves_at_constant_speed_along_the_polyline() {
    let (_, seam) = l_seam();
    for k in 0..=seam.step_count() {
        let p = seam.desired_pose(k).position;
        let (s, off) = l_arc_length(&p);
        assert!(off < 1e-12, "step {k} is {off} off the polyline");
        assert_close(
            s,
            (k as f64 * 0.5 * 0.04).min(7.0),
            1e-12,
            &format!("arc length at step {k}"),
        );
    }
}

#[test]
fn orientation_is_the_slerp_of_each_segment() {
    let (points, seam) = l_seam();
    let to_quaternion = |p: &Pose| UnitQuaternion::from_rotation_matrix(&p.rotation);
    let cases = [
        (0.0, 0, 0.0),
        (3.0, 1, 0.0),
        (7.0, 1, 1.0),
        (1.2, 0, 0.4),
        (5.0, 1, 0.5),
        (3.0 + 4.0 * 0.9, 1, 0.9),
    ];
    for (s, segment, fraction) in cases {
        let expected =
            to_quaternion(&points[segment]).slerp(&to_quaternion(&points[segment + 1]), fraction);
        let got = to_quaternion(&seam.pose_at_arc_length(s));
        assert!(
            got.angle_to(&expected) < 1e-12,
            "s = {s}: {} rad from nalgebra's slerp",
            got.angle_to(&expected)
        );
    }
    // Within a segment the tool turns at a constant rate about a fixed axis.
    let turns: Vec<Vector3<f64>> = (1..70)
        .map(|k| {
            rotation_vector(
                &(seam.desired_pose(k - 1).rotation.inverse() * seam.desired_pose(k).rotation),
            )
        })
        .collect();
    for pair in turns.windows(2) {
        assert!(
            (pair[1] - pair[0]).norm() < 1e-12,
            "the turn per step changes within the first segment"
        );
    }
}

#[test]
fn endpoints_are_the_waypoints() {
    let (points, seam) = l_seam();
    let first = seam.desired_pose(0);
    let last = seam.desired_pose(seam.step_count() + 5);
    for (got, want) in [(first, points[0]), (last, points[2])] {
        assert!((got.position - want.position).norm() < 1e-15);
        assert!(rotation_vector(&(got.rotation.inverse() * want.rotation)).norm() < 1e-12);
    }
}

#[test]
fn degenerate_seams_are_rejected_with_the_waypoint() {
    let a = pose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    assert_eq!(
        Seam::new(&[a], 1.0, 0.1, TaskMode::Pose).unwrap_err(),
        SeamDefect::TooFewPoints
    );
    let same_place = pose(0.0, 0.0, 0.0, 10.0, 0.0, 0.0);
    assert_eq!(
        Seam::new(&[a, same_place], 1.0, 0.1, TaskMode::Pose).unwrap_err(),
        SeamDefect::ZeroLengthSegment(1)
    );
    let half_turn = pose(1.0, 0.0, 0.0, 179.5, 0.0, 0.0);
    assert!(matches!(
        Seam::new(&[a, half_turn], 1.0, 0.1, TaskMode::Pose),
        Err(SeamDefect::RotationTooLarge(1, _))
    ));
}

fn problem_error(extra: &str) -> String {
    let text = format!("robot_file = \"rhino_xr3_positioner.toml\"\n{extra}");
    Problem::from_text(&text, Origin::Builtin("test.toml"))
        .expect_err("invalid")
        .to_string()
}

#[test]
fn bad_sections_name_their_field() {
    let seam = |body: &str| format!("[seam]\n{body}\n");
    let two_points = "points = [[4, 4, 2, 0, 0, 0], [4, -4, 2, 0, 0, 0]]";
    let cases = [
        (
            seam(&format!("{two_points}\nspeed = 0.5\ndt = 0.0")),
            "seam.dt",
        ),
        (
            seam(&format!("{two_points}\nspeed = -1\ndt = 0.04")),
            "seam.speed",
        ),
        (
            seam("points = [[4, 4, 2, 0, 0, 0], [4, 4, 2, 0, 0, 0]]\nspeed = 0.5\ndt = 0.04"),
            "seam.points[1]",
        ),
        (
            seam("points = [[4, 4, 2, 0, 0, 0]]\nspeed = 0.5\ndt = 0.04"),
            "seam.points",
        ),
        (
            seam(&format!(
                "{two_points}\nspeed = 0.5\ndt = 0.04\ntask = \"roll\""
            )),
            "seam.task",
        ),
        (
            seam(&format!("{two_points}\nspeed = 0.5\ndt = 0.04\nsped = 1")),
            "sped",
        ),
        (
            "[controller.qp]\ndamping = 0.0\n".to_string(),
            "controller.qp.damping",
        ),
        (
            "[controller.qp]\ninfluence_distance_deg = 0.2\nsafety_distance_deg = 0.5\n"
                .to_string(),
            "controller.qp.influence_distance_deg",
        ),
        (
            "[controller.projection]\ngain_cap = -1.0\n".to_string(),
            "controller.projection.gain_cap",
        ),
        (
            "[controller]\npseudo_inverse_cutoff = 2.0\n".to_string(),
            "controller.pseudo_inverse_cutoff",
        ),
        ("[controller.qp]\nalpha = 1.0\n".to_string(), "alpha"),
        ("[controller.qp]\ntolerance = 1.5\n".to_string(), "controller.qp.tolerance"),
        ("[controller.qp]\nmax_iterations = 0\n".to_string(), "controller.qp.max_iterations"),
        ("[controller.qp]\nmanipulability_gain = -1.0\n".to_string(), "controller.qp.manipulability_gain"),
        ("[limits]\nvelocity = 0.0\n".to_string(), "limits.velocity"),
    ];
    for (text, field) in cases {
        let message = problem_error(&text);
        assert!(
            message.contains(field),
            "`{text}` gave `{message}`, which does not name `{field}`"
        );
        assert!(!message.contains('\n'), "one line: {message}");
    }
}

#[test]
fn limits_override_every_joint_and_defaults_fill_the_controller() {
    let text = "robot_file = \"rhino_xr3_positioner.toml\"\n[limits]\nvelocity = 14.32394487827058\nacceleration = 90.0\n";
    let problem = Problem::from_text(text, Origin::Builtin("test.toml")).expect("valid");
    for joint in &problem.robot.joints {
        assert_close(joint.limits.velocity, 0.25, 1e-15, "0.25 rad/s");
        assert_close(
            joint.limits.acceleration,
            std::f64::consts::FRAC_PI_2,
            1e-15,
            "90 deg/s^2",
        );
    }
    let original = Problem::builtin_default().expect("valid").robot;
    for (joint, before) in problem.robot.joints.iter().zip(&original.joints) {
        assert_eq!(joint.limits.jerk, before.limits.jerk, "jerk not overridden");
        assert_eq!(
            (joint.limits.min, joint.limits.max),
            (before.limits.min, before.limits.max)
        );
    }
    assert_eq!(
        problem.controller,
        rp_planner::ControllerSettings::default()
    );
}
