//! Inverse-kinematics benches on the paper's chain: the closed form (all branches, verified by
//! forward kinematics) with and without σ_min, a degenerate pose's family, and the numerical
//! solver with the tilt fixed, from random starts and from a nearby start.
//!
//! Each closed-form and numerical figure is per pose, cycling over 64 poses from seeded random
//! configurations within the limits (about 6 solutions per pose); the start for the nearby-start
//! figure is the configuration the pose came from, every joint but the tilt 0.05 rad off.
//! Log (median, `cargo bench --bench ik`, which also rewrites its section of
//! `results/benchmarks.md`):
//! - 2026-12-13, shared 2-core Xeon VM under load (load average about 3):
//!   closed_form_w_and_sigma_min 18.8 µs, closed_form_w_only 4.78 µs,
//!   closed_form_degenerate_family_w_only (example-1 start, 236 samples) 146 µs,
//!   numerical_random_starts 27.6 µs, numerical_from_a_nearby_start 4.79 µs.
//!   σ_min costs one singular value decomposition of the Jacobian (about 3 µs) per solution, hence
//!   `Metrics::Manipulability` for bulk use.
//! - 2026-12-14 02:12 UTC, same machine, quiet: closed_form_w_and_sigma_min 19.0 µs,
//!   closed_form_w_only 4.07 µs, degenerate family 139 µs, numerical_random_starts 26.6 µs,
//!   numerical_from_a_nearby_start 4.63 µs.

mod support;

use std::hint::black_box;

use criterion::Criterion;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rp_planner::ik::{ClosedForm, IkSolutions, JointBounds, Metrics, NumericalIkSettings, TILT_JOINT, numerical_ik};
use rp_planner::kinematics::forward_kinematics;
use rp_planner::{JointVector, Pose, Problem};

fn ik(c: &mut Criterion) {
    let robot = Problem::builtin_default().expect("built-in problem is valid").robot;
    let chain = &robot.chain;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let configurations: Vec<JointVector> = (0..64)
        .map(|_| {
            let mut q = JointVector::zeros();
            for (i, joint) in robot.joints.iter().enumerate() {
                q[i] = rng.random_range(joint.limits.min..joint.limits.max);
            }
            q
        })
        .collect();
    let poses: Vec<(Pose, f64)> = configurations
        .iter()
        .map(|q| (Pose::from_frame(forward_kinematics(chain, q).tool()), q[TILT_JOINT]))
        .collect();

    let full = ClosedForm::new(chain).expect("the closed form applies");
    let fast = full.clone().with_metrics(Metrics::Manipulability);
    let mut out = IkSolutions::new();
    let mut i = 0;
    c.bench_function("closed_form_w_and_sigma_min", |b| {
        b.iter(|| {
            let (pose, tilt) = &poses[i % poses.len()];
            i += 1;
            full.solve_into(black_box(pose), *tilt, &mut out).expect("reachable");
        })
    });
    c.bench_function("closed_form_w_only", |b| {
        b.iter(|| {
            let (pose, tilt) = &poses[i % poses.len()];
            i += 1;
            fast.solve_into(black_box(pose), *tilt, &mut out).expect("reachable");
        })
    });
    let example1 = Pose::from_position_euler(nalgebra::Vector3::new(4.0, 4.0, 2.0), 0.0, 0.0, 0.0);
    c.bench_function("closed_form_degenerate_family_w_only", |b| {
        b.iter(|| fast.solve_into(black_box(&example1), 0.0, &mut out).expect("reachable"))
    });

    let settings = NumericalIkSettings::default();
    let bounds: Vec<JointBounds> =
        poses.iter().map(|(_, tilt)| JointBounds::from_robot(&robot).with_fixed(TILT_JOINT, *tilt)).collect();
    c.bench_function("numerical_random_starts", |b| {
        b.iter(|| {
            let k = i % poses.len();
            i += 1;
            numerical_ik(chain, &bounds[k], black_box(&poses[k].0), None, &settings)
        })
    });
    let near: Vec<JointVector> = configurations.iter().map(|q| q.map(|v| v + 0.05)).collect();
    c.bench_function("numerical_from_a_nearby_start", |b| {
        b.iter(|| {
            let k = i % poses.len();
            i += 1;
            let mut start = near[k];
            start[TILT_JOINT] = poses[k].1;
            numerical_ik(chain, &bounds[k], black_box(&poses[k].0), Some(&start), &settings)
        })
    });
}

const IDS: &[&str] = &[
    "closed_form_w_and_sigma_min",
    "closed_form_w_only",
    "closed_form_degenerate_family_w_only",
    "numerical_random_starts",
    "numerical_from_a_nearby_start",
];

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    ik(&mut criterion);
    criterion.final_summary();
    support::record_results("ik", IDS);
}
