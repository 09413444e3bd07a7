//! Kinematics checked against independent references: finite differences, hand-computed poses,
//! identities of the paper's chain.

mod common;

use common::{EXAMPLE1_START, assert_close, paper_robot, random_chain, random_q, rng};
use nalgebra::{Rotation3, Vector3};
use rp_planner::kinematics::{
    Chain, Configuration, forward_kinematics, manipulability, rotation_from_euler_zyx,
    rotation_vector,
};
use rp_planner::JointVector;

const STEP: f64 = 1e-6;

/// The 6-vector `[dp; dθ]` between two tool frames: position difference and the rotation
/// vector of `R_plus R_minusᵀ`, both in the base frame.
fn pose_difference(chain: &Chain, plus: &JointVector, minus: &JointVector) -> [f64; 6] {
    let a = forward_kinematics(chain, plus);
    let b = forward_kinematics(chain, minus);
    let dp = a.tool_point() - b.tool_point();
    let dr = rotation_vector(&(a.tool().rotation * b.tool().rotation.inverse()));
    [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z]
}

fn check_jacobian_by_finite_differences(chain: &Chain, q: &JointVector) {
    let configuration = Configuration::new(chain, q);
    for i in 0..chain.dof() {
        let (mut plus, mut minus) = (*q, *q);
        plus[i] += STEP;
        minus[i] -= STEP;
        let difference = pose_difference(chain, &plus, &minus);
        for (r, d) in difference.iter().enumerate() {
            let numeric = d / (2.0 * STEP);
            assert_close(configuration.jacobian()[(r, i)], numeric, 1e-7, &format!("J[{r},{i}]"));
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    let robot = paper_robot();
    let mut rng = rng(1);
    for _ in 0..50 {
        check_jacobian_by_finite_differences(&robot.chain, &random_q(&mut rng, 7, 3.0));
    }
    for seed in 0..20 {
        let mut rng = common::rng(100 + seed);
        let dof = 3 + (seed as usize % 8);
        let chain = random_chain(&mut rng, dof, true);
        check_jacobian_by_finite_differences(&chain, &random_q(&mut rng, dof, 2.0));
    }
}

fn check_hessian_by_finite_differences(chain: &Chain, q: &JointVector) {
    let configuration = Configuration::new(chain, q);
    let hessian = configuration.hessian(chain);
    for i in 0..chain.dof() {
        let (mut plus, mut minus) = (*q, *q);
        plus[i] += STEP;
        minus[i] -= STEP;
        let numeric = (Configuration::new(chain, &plus).jacobian()
            - Configuration::new(chain, &minus).jacobian())
            / (2.0 * STEP);
        for r in 0..6 {
            for c in 0..chain.dof() {
                assert_close(hessian.slice(i)[(r, c)], numeric[(r, c)], 1e-6, &format!("H[{i}][{r},{c}]"));
            }
        }
    }
}

#[test]
fn hessian_matches_finite_differences_of_the_jacobian() {
    let robot = paper_robot();
    let mut rng = rng(2);
    for _ in 0..30 {
        check_hessian_by_finite_differences(&robot.chain, &random_q(&mut rng, 7, 3.0));
    }
    for seed in 0..20 {
        let mut rng = common::rng(200 + seed);
        let dof = 2 + (seed as usize % 9);
        let chain = random_chain(&mut rng, dof, true);
        check_hessian_by_finite_differences(&chain, &random_q(&mut rng, dof, 2.0));
    }
}

fn check_gradient_by_finite_differences(chain: &Chain, q: &JointVector, step: f64, tolerance: f64) {
    let configuration = Configuration::new(chain, q);
    let (w, gradient) = configuration.manipulability_and_gradient(chain);
    assert_close(w, configuration.manipulability(), 1e-12, "w from both paths");
    for i in 0..chain.dof() {
        let (mut plus, mut minus) = (*q, *q);
        plus[i] += step;
        minus[i] -= step;
        let numeric = (Configuration::new(chain, &plus).manipulability()
            - Configuration::new(chain, &minus).manipulability())
            / (2.0 * step);
        let scale = gradient.amax().max(1e-3);
        assert!(
            (gradient[i] - numeric).abs() <= tolerance * scale,
            "dw/dq{i}: analytic {} vs numeric {numeric} (w = {w})",
            gradient[i]
        );
    }
}

#[test]
fn manipulability_gradient_matches_finite_differences() {
    let robot = paper_robot();
    let mut rng = rng(3);
    for _ in 0..200 {
        check_gradient_by_finite_differences(&robot.chain, &random_q(&mut rng, 7, 3.0), STEP, 1e-6);
    }
    for seed in 0..20 {
        let mut rng = common::rng(300 + seed);
        let dof = 6 + (seed as usize % 5);
        let chain = random_chain(&mut rng, dof, true);
        check_gradient_by_finite_differences(&chain, &random_q(&mut rng, dof, 2.0), STEP, 1e-6);
    }
}

#[test]
fn manipulability_gradient_is_accurate_near_singularities() {
    // Within 1e-3 rad of the state-2 singularity q = 0, where w is small and the Cholesky path
    // hands over to the SVD path. w varies on the scale of 1e-3 rad here, so the finite
    // difference needs a smaller step to be a fair reference.
    let robot = paper_robot();
    let mut rng = rng(4);
    for _ in 0..50 {
        let q = random_q(&mut rng, 7, 1e-3);
        check_gradient_by_finite_differences(&robot.chain, &q, 1e-8, 1e-5);
    }
    // Within 1e-5 rad the Cholesky pivots differ by more than 1e6 and the SVD path is taken;
    // w curves on the scale of the distance to the singularity, hence the tiny step.
    for _ in 0..50 {
        let q = random_q(&mut rng, 7, 1e-5);
        check_gradient_by_finite_differences(&robot.chain, &q, 1e-9, 1e-5);
    }
}

#[test]
fn table_rotation_and_wrist_roll_do_not_change_manipulability() {
    let robot = paper_robot();
    let mut rng = rng(5);
    for _ in 0..200 {
        let q = random_q(&mut rng, 7, 3.0);
        let (w, gradient) = Configuration::new(&robot.chain, &q).manipulability_and_gradient(&robot.chain);
        assert!(gradient[0].abs() <= 1e-9 * w.max(1.0), "dw/dq1 = {}", gradient[0]);
        assert!(gradient[6].abs() <= 1e-9 * w.max(1.0), "dw/dq7 = {}", gradient[6]);
    }
}

#[test]
fn manipulability_equals_product_of_singular_values_and_abs_det_when_square() {
    let robot = paper_robot();
    let mut rng = rng(6);
    for _ in 0..100 {
        let configuration = Configuration::new(&robot.chain, &random_q(&mut rng, 7, 3.0));
        let product: f64 = configuration.singular_values().values().iter().product();
        assert_close(configuration.manipulability(), product, 1e-9, "w = Π σ");
    }
    let chain = random_chain(&mut rng, 6, false);
    for _ in 0..50 {
        let configuration = Configuration::new(&chain, &random_q(&mut rng, 6, 3.0));
        let square = configuration.jacobian().fixed_columns::<6>(0).into_owned();
        assert_close(configuration.manipulability(), square.determinant().abs(), 1e-9, "w = |det J|");
    }
}

#[test]
fn padding_columns_do_not_change_manipulability() {
    let robot = paper_robot();
    let q = robot.chain.joint_vector(&EXAMPLE1_START).unwrap();
    let configuration = Configuration::new(&robot.chain, &q);
    let exact = configuration.jacobian().columns(0, 7).into_owned();
    let gram = &exact * exact.transpose();
    assert_close(manipulability(configuration.jacobian()), gram.determinant().sqrt(), 1e-10, "w");
}

#[test]
fn forward_kinematics_by_hand() {
    let robot = paper_robot();
    // q = 0 (hand-multiplied from Table 1): the upper arm and the tool point along -z of the
    // table frame. Tool point = (a2 + a6, 0, d1 - d3... ) worked out frame by frame:
    // o2 = (-11.80, 0, -3.03), o3 = o2 + 5.04 z = (-11.80, 0, 2.01), the shoulder turns +90°,
    // so o4 = o3 - 9 z, o5 = o4 + 9 x, o6 = o5 + 0.35 x, and the tool 6.30 further down.
    let zero = Configuration::new(&robot.chain, &JointVector::zeros());
    let p = zero.tool_pose().position;
    assert_close(p.x, -11.80 + 9.0 + 0.35, 1e-12, "x");
    assert_close(p.y, 0.0, 1e-12, "y");
    assert_close(p.z, -3.03 + 5.04 - 9.0 - 6.30, 1e-12, "z");
    assert_close(zero.tool_pose().approach().z, -1.0, 1e-12, "approach along -z");

    // The start of example 1 reaches X_i = [4, 4, 2 in, 0, 0, 0] (NOTES.md).
    let start = robot.configuration(&EXAMPLE1_START).unwrap();
    let pose = start.tool_pose();
    assert!((pose.position - Vector3::new(4.0, 4.0, 2.0)).norm() < 1e-8, "{:?}", pose.position);
    assert!(rotation_vector(&pose.rotation).norm() < 1e-8);

    // Shoulder at +90° lays the arm horizontal: rotating joint 4 by π/2 about the y axis of
    // frame 3 (which is the table's +y at q = 0) moves o5 from (-2.8, 0, -6.99) to the
    // horizontal: o5 = o3 + 9·(rotated -z) = (-11.80 - 9, 0, 2.01)?  Checked numerically below
    // against the closed form of the planar arm: elbow radius from the shoulder is 9.
    let mut q = JointVector::zeros();
    q[3] = std::f64::consts::FRAC_PI_2;
    let frames = forward_kinematics(&robot.chain, &q);
    let shoulder = frames.joint_origin(3);
    let elbow = frames.joint_origin(4);
    assert_close((elbow - shoulder).norm(), 9.0, 1e-12, "upper arm length");
    assert_close(elbow.z, shoulder.z, 1e-12, "upper arm horizontal at q4 = 90°");
}

#[test]
fn euler_angles_round_trip() {
    let mut rng = rng(7);
    use rand::Rng;
    for _ in 0..1000 {
        let (a, b, g) = (rng.random_range(-3.1..3.1), rng.random_range(-1.5..1.5), rng.random_range(-3.1..3.1));
        let r = rotation_from_euler_zyx(a, b, g);
        let expected = Rotation3::from_axis_angle(&Vector3::z_axis(), a)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), b)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), g);
        assert!(rotation_vector(&(r * expected.inverse())).norm() < 1e-12);
        let [a2, b2, g2] = rp_planner::kinematics::euler_zyx(&r);
        assert!(rotation_vector(&(rotation_from_euler_zyx(a2, b2, g2) * r.inverse())).norm() < 1e-12);
        assert_close(a2, a, 1e-9, "alpha");
        assert_close(b2, b, 1e-9, "beta");
        assert_close(g2, g, 1e-9, "gamma");
    }
    // Gimbal lock keeps the rotation.
    let r = rotation_from_euler_zyx(0.3, std::f64::consts::FRAC_PI_2, 0.2);
    let [a, b, g] = rp_planner::kinematics::euler_zyx(&r);
    assert!(rotation_vector(&(rotation_from_euler_zyx(a, b, g) * r.inverse())).norm() < 1e-9);
}
