//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod limits;
pub mod solvers;
pub mod table;

use std::path::PathBuf;
use std::process::Command;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rp_planner::kinematics::{Chain, DhRow, JointKind};
use rp_planner::{JointVector, Problem, Robot, Trajectory};

/// The paper's start configuration of example 1 (rad), from `shared/paper/NOTES.md`.
pub const EXAMPLE1_START: [f64; 7] =
    [2.959956816, 0.0, -0.496848139, -1.859838490, -3.019204306, 1.737450142, 0.678483977];

/// The repository's root directory.
pub fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped problem `problems/<name>`, read from disk and validated.
pub fn shipped(name: &str) -> Problem {
    Problem::from_file(&repository().join("problems").join(name)).expect("shipped problem is valid")
}

/// The `rp-planner` binary, as a command to add arguments to.
pub fn binary() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rp-planner"))
}

/// The smallest manipulability over `trajectory`'s records (length³).
pub fn min_w(trajectory: &Trajectory) -> f64 {
    trajectory.records.iter().map(|r| r.manipulability).fold(f64::INFINITY, f64::min)
}

/// The paper's Table 1 rewritten in Craig's convention: row i holds `a_{i-1}, alpha_{i-1}`.
pub const MODIFIED_DH: &str = r#"
[robot]
name = "paper, modified DH"
length_unit = "in"
convention = "modified"
joints = [
  { name = "table_rotary", positioner = true, a = 0.0, alpha = 0.0, d = -3.03, limits = { min = -360, max = 360, velocity = 40, acceleration = 80, jerk = 400 } },
  { name = "tilt", positioner = true, a = 0.0, alpha = 90.0, d = 0.0, limits = { min = -135, max = 135, velocity = 30, acceleration = 60, jerk = 300 } },
  { name = "waist", a = -11.80, alpha = -90.0, d = 5.04, limits = { min = -270, max = 270, velocity = 45, acceleration = 90, jerk = 450 } },
  { name = "shoulder", a = 0.0, alpha = -90.0, d = 0.0, theta_offset = 90.0, limits = { min = -270, max = 270, velocity = 45, acceleration = 90, jerk = 450 } },
  { name = "elbow", a = 9.0, alpha = 0.0, d = 0.0, theta_offset = -90.0, limits = { min = -270, max = 270, velocity = 45, acceleration = 90, jerk = 450 } },
  { name = "wrist_pitch", a = 9.0, alpha = 0.0, d = 0.0, limits = { min = -270, max = 270, velocity = 60, acceleration = 120, jerk = 600 } },
  { name = "wrist_roll", a = 0.35, alpha = -90.0, d = 6.30, limits = { min = -270, max = 270, velocity = 60, acceleration = 120, jerk = 600 } },
]
"#;

/// The built-in paper robot.
pub fn paper_robot() -> Robot {
    Problem::builtin_default().expect("built-in problem is valid").robot
}

/// A seeded random generator, so that failures reproduce.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random joint vector with every entry in `[-range, range]`.
pub fn random_q(rng: &mut ChaCha8Rng, dof: usize, range: f64) -> JointVector {
    let mut q = JointVector::zeros();
    for value in q.iter_mut().take(dof) {
        *value = rng.random_range(-range..range);
    }
    q
}

/// A random chain of `dof` joints, some prismatic when `with_prismatic`.
pub fn random_chain(rng: &mut ChaCha8Rng, dof: usize, with_prismatic: bool) -> Chain {
    let rows: Vec<DhRow> = (0..dof)
        .map(|_| DhRow {
            a: rng.random_range(-1.0..1.0),
            alpha: rng.random_range(-3.0..3.0),
            d: rng.random_range(-1.0..1.0),
            theta_offset: rng.random_range(-3.0..3.0),
            kind: if with_prismatic && rng.random_bool(0.3) {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            },
        })
        .collect();
    Chain::new(&rows).expect("valid chain")
}

/// Asserts `|a - b| <= tolerance · max(1, |a|, |b|)`.
#[track_caller]
pub fn assert_close(a: f64, b: f64, tolerance: f64, what: &str) {
    let scale = 1f64.max(a.abs()).max(b.abs());
    assert!((a - b).abs() <= tolerance * scale, "{what}: {a} vs {b} (tolerance {tolerance})");
}
