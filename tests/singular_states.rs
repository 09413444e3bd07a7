//! The paper's singular states (eq. 26–28), verified numerically on the paper's chain.

mod common;

use std::f64::consts::PI;

use common::{paper_robot, random_q, rng};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rp_planner::kinematics::{Configuration, PaperSingularState, SingularStateCheck};
use rp_planner::{JointVector, Robot};

fn check(robot: &Robot, q: &JointVector, state: PaperSingularState) -> SingularStateCheck {
    let configuration = Configuration::new(&robot.chain, q);
    let checks = robot.singular_states(&configuration).expect("the paper's chain has the roles");
    *checks.iter().find(|c| c.state == state).unwrap()
}

/// A configuration on state 2: s2 = s3 = s456 = 0, the other joints random.
fn state2_configuration(rng: &mut rand_chacha::ChaCha8Rng) -> JointVector {
    let mut q = random_q(rng, 7, PI);
    q[1] = if rng.random_bool(0.5) { 0.0 } else { PI };
    q[2] = if rng.random_bool(0.5) { 0.0 } else { PI };
    q[5] = (if rng.random_bool(0.5) { 0.0 } else { PI }) - q[3] - q[4];
    q
}

#[test]
fn state_2_is_a_rank_5_singularity_and_is_recognised() {
    let robot = paper_robot();
    let mut rng = rng(11);
    for _ in 0..200 {
        let q = state2_configuration(&mut rng);
        let configuration = Configuration::new(&robot.chain, &q);
        let sigma = configuration.singular_values();
        assert_eq!(sigma.rank(), 5, "q = {q:?}, σ = {:?}", sigma.values());
        assert!(sigma.smallest() < 1e-9, "σ_min = {}", sigma.smallest());
        assert!(configuration.manipulability() < 1e-7);
        let state = check(&robot, &q, PaperSingularState::ParallelCoplanarAxes);
        assert!(state.at && state.near, "{state:?}");

        // Nearby, moving any of the three defining joints restores full rank (unless the arm
        // also happens to be near state 1, where moving the tilt alone leaves it nearly singular).
        if check(&robot, &q, PaperSingularState::WaistRollCollinear).near {
            continue;
        }
        for joint in [1, 2, 3] {
            let mut moved = q;
            moved[joint] += 0.05;
            let moved_configuration = Configuration::new(&robot.chain, &moved);
            assert_eq!(moved_configuration.singular_values().rank(), 6);
            let smallest = moved_configuration.singular_values().smallest();
            assert!(smallest > 1e-4, "joint {joint}: σ_min = {smallest}, q = {moved:?}");
            assert!(!check(&robot, &moved, PaperSingularState::ParallelCoplanarAxes).at);
        }
    }
}

/// Gauss–Newton on `residual` from random starts; returns a configuration where it vanishes.
fn solve(robot: &Robot, seed: u64, residual: impl Fn(&Configuration) -> Vec<f64>) -> JointVector {
    let mut rng = rng(seed);
    for _ in 0..200 {
        let mut q = random_q(&mut rng, 7, PI);
        for _ in 0..100 {
            let r0 = DVector::from_vec(residual(&Configuration::new(&robot.chain, &q)));
            if r0.norm() < 1e-13 {
                return q;
            }
            let mut jac = DMatrix::zeros(r0.len(), 7);
            for i in 0..7 {
                let mut plus = q;
                plus[i] += 1e-7;
                let r = DVector::from_vec(residual(&Configuration::new(&robot.chain, &plus)));
                jac.set_column(i, &((r - &r0) / 1e-7));
            }
            let step = jac.pseudo_inverse(1e-12).unwrap() * &r0;
            for i in 0..7 {
                q[i] -= step[i];
            }
        }
    }
    panic!("no configuration found");
}

/// `axis_a × axis_b` and the offset of line b from line a, perpendicular to axis a.
fn collinearity_residual(configuration: &Configuration, a: usize, b: usize) -> Vec<f64> {
    let frames = configuration.frames();
    let (za, zb) = (frames.joint_axis(a), frames.joint_axis(b));
    let offset = (frames.joint_origin(b) - frames.joint_origin(a)).cross(&za);
    let cross = za.cross(&zb);
    vec![cross.x, cross.y, cross.z, offset.x, offset.y, offset.z]
}

#[test]
fn state_1_waist_roll_collinear_loses_rank_in_the_arm_only() {
    let robot = paper_robot();
    for seed in 0..10 {
        let q = solve(&robot, 1000 + seed, |c| collinearity_residual(c, 2, 6));
        let configuration = Configuration::new(&robot.chain, &q);
        let arm = configuration.jacobian().columns(2, 5).into_owned();
        let arm_sigma = arm.svd(false, false).singular_values;
        assert!(arm_sigma.min() < 1e-9, "arm block σ = {arm_sigma:?}");
        let sigma = configuration.singular_values();
        assert_eq!(sigma.rank(), 6, "the positioner keeps the system at full rank");
        // The printed condition: s456 = 0 (the roll axis parallel to the waist axis).
        assert!((q[3] + q[4] + q[5]).sin().abs() < 1e-9);
        let state = check(&robot, &q, PaperSingularState::WaistRollCollinear);
        assert!(state.at, "{state:?}");
    }
}

#[test]
fn state_3_table_roll_collinear_is_a_rank_5_singularity() {
    let robot = paper_robot();
    for seed in 0..10 {
        let q = solve(&robot, 2000 + seed, |c| collinearity_residual(c, 0, 6));
        let configuration = Configuration::new(&robot.chain, &q);
        let sigma = configuration.singular_values();
        assert_eq!(sigma.rank(), 5, "σ = {:?}", sigma.values());
        // What survives of the printed condition: s3 = 0 and |s456| = |s2|.
        assert!(q[2].sin().abs() < 1e-9, "s3 = {}", q[2].sin());
        assert!(((q[3] + q[4] + q[5]).sin().abs() - q[1].sin().abs()).abs() < 1e-9);
        let state = check(&robot, &q, PaperSingularState::TableRollCollinear);
        assert!(state.at, "{state:?}");
    }
}

#[test]
fn regular_configurations_are_not_at_any_state() {
    let robot = paper_robot();
    let mut rng = rng(12);
    for _ in 0..500 {
        let q = random_q(&mut rng, 7, PI);
        let configuration = Configuration::new(&robot.chain, &q);
        if configuration.singular_values().smallest() > 1e-3 {
            let checks = robot.singular_states(&configuration).unwrap();
            assert!(checks.iter().all(|c| !c.at || c.state == PaperSingularState::WaistRollCollinear));
        }
    }
}
