//! The seam: constant speed along the polyline, slerped orientation, the step count, and the
//! `[seam]` section's validation.

mod common;

use common::assert_close;
use nalgebra::{UnitQuaternion, Vector3};
use rp_planner::Problem;
use rp_planner::kinematics::{Pose, rotation_vector};
use rp_planner::problem::Origin;
use rp_planner::seam::{Seam, SeamDefect};
use rp_planner::task::TaskMode;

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

/// A circle of radius 3 about (1.5, -0.5, 2) in a tilted plane: its centre, radius, unit
/// normal and the point at angle `phi` (rad) from its reference direction.
struct Circle {
    center: Vector3<f64>,
    radius: f64,
    u: Vector3<f64>,
    v: Vector3<f64>,
}

impl Circle {
    fn tilted() -> Self {
        let rotation = nalgebra::Rotation3::from_euler_angles(0.3, -0.4, 0.7);
        Self {
            center: Vector3::new(1.5, -0.5, 2.0),
            radius: 3.0,
            u: rotation * Vector3::x(),
            v: rotation * Vector3::y(),
        }
    }

    fn normal(&self) -> Vector3<f64> {
        self.u.cross(&self.v)
    }

    fn at(&self, phi: f64) -> Vector3<f64> {
        self.center + self.radius * (phi.cos() * self.u + phi.sin() * self.v)
    }

    fn pose(&self, phi: f64, alpha_deg: f64, beta_deg: f64, gamma_deg: f64) -> Pose {
        let p = self.at(phi);
        pose(p.x, p.y, p.z, alpha_deg, beta_deg, gamma_deg)
    }

    /// Relative distance of `p` from the circle: off the radius, and off the plane.
    fn relative_error(&self, p: &Vector3<f64>) -> f64 {
        let offset = p - self.center;
        let radial = ((offset.norm() - self.radius) / self.radius).abs();
        radial.max((offset.dot(&self.normal()) / self.radius).abs())
    }
}

/// Angle between two vectors (rad), accurate for small angles.
fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// A straight lead-in, an arc A → B → C (via B, 2.4 rad of the tilted circle) and a straight
/// lead-out, the tool turning along each segment.
fn line_arc_line() -> (Circle, Vec<Pose>, Seam) {
    let circle = Circle::tilted();
    let lead_in = circle.at(0.2) - Vector3::new(2.0, 0.5, -0.3);
    let lead_out = circle.at(2.6) + Vector3::new(-0.4, -1.5, 0.8);
    let points = vec![
        pose(lead_in.x, lead_in.y, lead_in.z, 0.0, 0.0, 0.0),
        circle.pose(0.2, 20.0, -10.0, 5.0),
        circle.pose(1.3, 60.0, -30.0, 10.0),
        circle.pose(2.6, 90.0, -20.0, -15.0),
        pose(lead_out.x, lead_out.y, lead_out.z, 100.0, 0.0, 0.0),
    ];
    let seam = Seam::with_arcs(&points, &[2], 0.5, 0.04, TaskMode::Pose).expect("valid seam");
    (circle, points, seam)
}

#[test]
fn an_arc_between_lines_is_sampled_on_the_circle_at_constant_speed() {
    let (circle, points, seam) = line_arc_line();
    let lead_in = (points[1].position - points[0].position).norm();
    let arc = circle.radius * (2.6 - 0.2);
    let lead_out = (points[4].position - points[3].position).norm();
    assert_close(seam.length(), lead_in + arc + lead_out, 1e-14, "length: lines plus r times the angle");
    let step = 0.5 * 0.04;
    let (mut worst_position, mut worst_radial) = (0.0f64, 0.0f64);
    let mut on_arc = Vec::new();
    for k in 0..=seam.step_count() {
        let s = (k as f64 * step).min(seam.length());
        let expected = if s <= lead_in {
            points[0].position + (points[1].position - points[0].position) * (s / lead_in)
        } else if s <= lead_in + arc {
            on_arc.push(k);
            circle.at(0.2 + (s - lead_in) / circle.radius)
        } else {
            points[3].position + (points[4].position - points[3].position) * ((s - lead_in - arc) / lead_out)
        };
        let got = seam.desired_pose(k).position;
        worst_position = worst_position.max((got - expected).norm() / circle.radius);
        if on_arc.last() == Some(&k) {
            worst_radial = worst_radial.max(circle.relative_error(&got));
        }
    }
    assert!(on_arc.len() > 300, "{} steps on the arc", on_arc.len());
    // Consecutive steps on the arc are `speed dt` apart along it, and the chord turns by the
    // same angle at every step, across the via point too: the tangent has no kink.
    let (mut worst_spacing, mut worst_turn) = (0.0f64, 0.0f64);
    let position = |k: usize| seam.desired_pose(k).position;
    for window in on_arc.windows(3) {
        let [a, b, c] = [window[0], window[1], window[2]].map(position);
        let along = circle.radius * angle_between(&(a - circle.center), &(b - circle.center));
        worst_spacing = worst_spacing.max((along - step).abs() / step);
        let turn = angle_between(&(b - a), &(c - b));
        worst_turn = worst_turn.max((turn - step / circle.radius).abs());
    }
    eprintln!(
        "line-arc-line: position vs closed form {worst_position:.2e} r, off the circle {worst_radial:.2e} r, \
         spacing {worst_spacing:.2e} of speed dt, chord turn {worst_turn:.2e} rad"
    );
    assert!(worst_position <= 1e-12, "position {worst_position:e} r from the closed form");
    assert!(worst_radial <= 1e-12, "a sample is {worst_radial:e} r off the circle");
    assert!(worst_spacing <= 1e-10, "arc-length spacing off by {worst_spacing:e}");
    assert!(worst_turn <= 1e-10, "the chord turns unevenly by {worst_turn:e} rad");
}

#[test]
fn orientation_along_an_arc_is_the_slerp_by_arc_length_of_each_piece() {
    let (circle, points, seam) = line_arc_line();
    let lead_in = (points[1].position - points[0].position).norm();
    let quaternion = |p: &Pose| UnitQuaternion::from_rotation_matrix(&p.rotation);
    let pieces = [(0.2, 1.3, 1), (1.3, 2.6, 2)];
    let mut worst = 0.0f64;
    for (from, to, first) in pieces {
        let start = lead_in + circle.radius * (from - 0.2);
        let length = circle.radius * (to - from);
        for i in 0..=50 {
            let fraction = i as f64 / 50.0;
            let expected = quaternion(&points[first]).slerp(&quaternion(&points[first + 1]), fraction);
            let got = quaternion(&seam.pose_at_arc_length(start + fraction * length));
            worst = worst.max(got.angle_to(&expected));
        }
    }
    assert!(worst < 1e-12, "{worst} rad from nalgebra's slerp");
}

#[test]
fn a_full_circle_as_two_arcs_has_the_circumference_and_stays_on_it() {
    let circle = Circle::tilted();
    let quarter = std::f64::consts::FRAC_PI_2;
    let points: Vec<Pose> =
        (0..5).map(|i| circle.pose(i as f64 * quarter, 90.0 * i as f64, -45.0, 0.0)).collect();
    let seam = Seam::with_arcs(&points, &[1, 3], 0.5, 0.04, TaskMode::Pose).expect("valid");
    let circumference = std::f64::consts::TAU * circle.radius;
    assert_close(seam.length(), circumference, 1e-14, "length is 2 pi r");
    assert_eq!(seam.step_count(), (circumference / 0.02).ceil() as usize);
    assert_eq!(seam.arcs().len(), 2);
    for arc in seam.arcs() {
        assert!((arc.center - circle.center).norm() < 1e-14 * circle.radius, "centre {:?}", arc.center);
        assert_close(arc.radius(), circle.radius, 1e-14, "radius");
        assert!((arc.axis - circle.normal()).norm() < 1e-14, "turns counterclockwise about the normal");
        assert_close(arc.sweep, std::f64::consts::PI, 1e-14, "half a turn each");
    }
    let mut worst = 0.0f64;
    for k in 0..=seam.step_count() {
        let p = seam.desired_pose(k).position;
        worst = worst.max(circle.relative_error(&p));
        let expected = circle.at((k as f64 * 0.02).min(circumference) / circle.radius);
        worst = worst.max((p - expected).norm() / circle.radius);
    }
    eprintln!("full circle: {} steps, largest distance from the closed form {worst:.2e} r", seam.step_count());
    assert!(worst <= 1e-12, "{worst:e} r off");
    let end = seam.desired_pose(seam.step_count());
    assert!((end.position - points[0].position).norm() < 1e-15);
    // Through the via points (steps 235, 706) and the junction of the arcs (471) it turns about the
    // circle's normal at one rate: 90 deg a quarter.
    let turn = |k: usize| {
        rotation_vector(&(seam.desired_pose(k).rotation.inverse() * seam.desired_pose(k + 1).rotation)).norm()
    };
    for k in [0, 200, 235, 470, 471, 706, 941] {
        assert_close(turn(k), 0.02 / circle.radius, 1e-9, &format!("turn of step {k}"));
    }
}

#[test]
fn bad_arcs_are_rejected_with_their_via_point() {
    let circle = Circle::tilted();
    let on = |phi: f64| circle.pose(phi, 0.0, 0.0, 0.0);
    let line = |x: f64| pose(x, 0.0, 0.0, 0.0, 0.0, 0.0);
    let four = [on(0.0), on(0.5), on(1.0), on(1.5)];
    let cases: Vec<(Vec<Pose>, Vec<usize>, SeamDefect)> = vec![
        (four.to_vec(), vec![0], SeamDefect::ArcViaOutOfRange { entry: 0, via: 0 }),
        (four.to_vec(), vec![1, 3], SeamDefect::ArcViaOutOfRange { entry: 1, via: 3 }),
        (four.to_vec(), vec![1, 2], SeamDefect::ArcsOverlap { entry: 1 }),
        (four.to_vec(), vec![2, 1], SeamDefect::ArcsOverlap { entry: 1 }),
        (four.to_vec(), vec![1, 1], SeamDefect::ArcsOverlap { entry: 1 }),
        (vec![line(0.0), line(1.0), line(3.0)], vec![1], SeamDefect::CollinearArc(1)),
        // The middle point beyond the ends: collinear too, no circle passes through them.
        (vec![line(0.0), line(3.0), line(1.0)], vec![1], SeamDefect::CollinearArc(1)),
        // Nearly collinear: the circle's radius would be about 1e8 times the chords.
        (vec![line(0.0), pose(1.0, 1e-8, 0.0, 0.0, 0.0, 0.0), line(2.0)], vec![1], SeamDefect::CollinearArc(1)),
        (vec![line(0.0), line(1.0), line(0.0)], vec![1], SeamDefect::ArcEndsCoincide(1)),
    ];
    for (points, via, defect) in cases {
        assert_eq!(Seam::with_arcs(&points, &via, 0.5, 0.04, TaskMode::Pose).unwrap_err(), defect, "arc_via {via:?}");
    }
    // Within the bound: a radius 1e4 times the chords is still an arc, sampled on its circle.
    let flat = [line(0.0), pose(1.0, 1e-4, 0.0, 0.0, 0.0, 0.0), line(2.0)];
    let seam = Seam::with_arcs(&flat, &[1], 0.5, 0.04, TaskMode::Pose).expect("an arc");
    let radius = seam.arcs()[0].radius();
    let center = seam.arcs()[0].center;
    assert_close(radius, (1.0 + 1e-8) / 2e-4, 1e-9, "circumradius (a^2 + h^2) / 2h");
    for k in 0..=seam.step_count() {
        let off = ((seam.desired_pose(k).position - center).norm() - radius).abs() / radius;
        assert!(off < 1e-12, "step {k}: {off:e}");
    }
}

#[test]
fn an_arcs_farthest_distance_is_the_densely_sampled_maximum() {
    use rand::Rng;
    let mut rng = common::rng(15);
    for case in 0..200 {
        let mut random_point = || Vector3::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
        let points: Vec<Pose> = (0..3).map(|_| {
            let p = random_point();
            pose(p.x, p.y, p.z, 0.0, 0.0, 0.0)
        }).collect();
        let from = random_point();
        let Ok(seam) = Seam::with_arcs(&points, &[1], 1.0, 0.01, TaskMode::Pose) else { continue };
        let arc = seam.arcs()[0];
        let samples = 100_000;
        let sampled = (0..=samples)
            .map(|i| (seam.pose_at_arc_length(seam.length() * i as f64 / samples as f64).position - from).norm())
            .fold(0.0, f64::max);
        let analytic = arc.farthest_distance_from(&from);
        // Between samples the distance can rise by at most the sagitta of one sample's chord
        // (plus the distance's own first-order change over half a sample).
        let gap = arc.radius() * arc.sweep / samples as f64;
        assert!(analytic >= sampled - 1e-12, "case {case}: {analytic} below the sampled {sampled}");
        assert!(analytic - sampled <= gap, "case {case}: {analytic} vs sampled {sampled} (gap {gap})");
    }
}

#[test]
fn the_path_polyline_is_the_waypoints_for_lines_and_fine_chords_for_arcs() {
    let (_, seam) = l_seam();
    assert_eq!(seam.path_polyline(1e-6), seam.waypoint_positions());
    let (circle, points, seam) = line_arc_line();
    for tolerance in [1e-3, 1e-6, 1e-9] {
        let polyline = seam.path_polyline(tolerance);
        assert_eq!(polyline.first(), Some(&points[0].position));
        assert_eq!(polyline.last(), Some(&points[4].position));
        let on_circle: Vec<&Vector3<f64>> =
            polyline.iter().filter(|p| circle.relative_error(p) < 1e-12).collect();
        let mut worst = 0.0f64;
        for pair in on_circle.windows(2) {
            let midpoint = (pair[0] + pair[1]) / 2.0;
            worst = worst.max(circle.radius - (midpoint - circle.center).norm());
        }
        // The chord's midpoint is its farthest point from the circle: within the tolerance,
        // and not far inside it (no more points than needed).
        assert!(worst <= tolerance, "chord {worst:e} from the arc, tolerance {tolerance:e}");
        assert!(worst >= tolerance / 4.0, "chord {worst:e}: far finer than {tolerance:e}");
        assert!(on_circle.len() >= 3);
    }
}
