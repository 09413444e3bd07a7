//! Smoothing benches: a 400-step, 7-joint raw trajectory (seeded sinusoids at dt = 0.04 s,
//! joint rates up to about 0.25 rad/s, moving at both ends) on the paper robot's limits,
//! smoothed at the default 250 Hz output by time scaling and by tracking, and the metrics of the
//! time-scaled result against its own raw tool path.
//!
//! Log (median per call, `cargo bench --bench smoothing`, which also rewrites its section of
//! `results/benchmarks.md`):
//! - 2026-12-13 23:25 UTC, Intel Xeon (2 cores shared with other engineers' builds), first
//!   time-scaling design (one global `s̈` bound): time scaling 3.04 ms (4204 output samples,
//!   0.72 µs each), tracking 7.31 ms, metrics 29.2 ms.
//! - 2026-12-13 23:42 UTC, same machine under load average 5.5: per-interval `s̈` bounds and
//!   braking windows: time scaling 4.64 ms (4206 samples), tracking 10.3 ms (unchanged code, so
//!   the load explains about 40 %), metrics 32.1 ms (dominated by the exact distance of every
//!   output sample to all 400 raw tool-path segments).
//! - 2026-12-14 02:14 UTC, same machine, quiet, same code: time scaling 2.26 ms (4206 samples,
//!   added 0.82 s), tracking 6.30 ms (added 0.62 s), metrics 19.5 ms.
//! - 2026-12-14 02:27 UTC, quiet: time scaling with the speed-cap guard (two offline 1-D
//!   plans whenever the bounds change) 2.32 ms (+3 %, same 4206 samples), tracking 6.28 ms,
//!   metrics 19.6 ms.
//! - 2026-12-14 02:34 UTC, quiet: metrics with bounding spheres per 16 polyline segments, a
//!   search started at the previous sample's segment and the raw-path distance computed only
//!   where it can raise the maximum: 2.77 ms (was 19.6 ms, O(samples × segments); 7.1×).
//!   Time scaling 2.33 ms, tracking 6.37 ms.

mod support;

use criterion::Criterion;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rp_planner::kinematics::forward_kinematics;
use rp_planner::smoothing::{SmoothingMethod, smoothing_metrics};
use rp_planner::{JointLimits, JointVector, Problem, Smoother, SmootherSettings};
use std::hint::black_box;

const RAW_PERIOD: f64 = 0.04;
const STEPS: usize = 400;

/// Three sinusoids per joint with seeded amplitudes and phases, scaled so that each joint's
/// rate peaks near 0.25 rad/s.
fn seeded_raw_trajectory(dof: usize, seed: u64) -> Vec<JointVector> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let waves: Vec<[(f64, f64, f64); 3]> = (0..dof)
        .map(|_| {
            let mut wave =
                || (rng.random_range(0.3..1.0), rng.random_range(0.2..0.8), rng.random_range(0.0..6.3));
            [wave(), wave(), wave()]
        })
        .collect();
    (0..=STEPS)
        .map(|k| {
            let t = k as f64 * RAW_PERIOD;
            let mut q = JointVector::zeros();
            for (j, joint_waves) in waves.iter().enumerate() {
                // Σ a ω ≤ 0.25 rad/s bounds the rate of each joint.
                let rate_bound: f64 = joint_waves.iter().map(|(a, w, _)| a * w).sum();
                let scale = 0.25 / rate_bound;
                q[j] = joint_waves.iter().map(|(a, w, phase)| scale * a * (w * t + phase).sin()).sum();
            }
            q
        })
        .collect()
}

fn smoothing(c: &mut Criterion) {
    let problem = Problem::builtin_default().expect("built-in problem is valid");
    let robot = &problem.robot;
    let limits: Vec<JointLimits> = robot.joints.iter().map(|j| j.limits).collect();
    let raw = seeded_raw_trajectory(robot.dof(), 7);
    let smoother = |method| {
        let settings = SmootherSettings { method, ..SmootherSettings::default() };
        Smoother::new(&limits, settings).expect("valid limits")
    };
    let time_scaling = smoother(SmoothingMethod::TimeScaling);
    let tracking = smoother(SmoothingMethod::Tracking);

    let mut group = c.benchmark_group("smoothing");
    group.sample_size(20);
    group.bench_function("time_scaling_400_steps", |b| {
        b.iter(|| time_scaling.smooth(black_box(&raw), RAW_PERIOD).expect("smooths"))
    });
    group.bench_function("tracking_400_steps", |b| {
        b.iter(|| tracking.smooth(black_box(&raw), RAW_PERIOD).expect("smooths"))
    });
    let smoothed = time_scaling.smooth(&raw, RAW_PERIOD).expect("smooths");
    let seam: Vec<_> = raw.iter().map(|q| forward_kinematics(&robot.chain, q).tool_point()).collect();
    group.bench_function("metrics_400_steps", |b| {
        b.iter(|| {
            smoothing_metrics(&robot.chain, &limits, &raw, black_box(&smoothed), &seam).expect("measures")
        })
    });
    group.finish();
    eprintln!(
        "time scaling: {} samples, added {:.3} s; tracking adds {:.3} s",
        smoothed.samples.len(),
        smoothed.added_duration(),
        tracking.smooth(&raw, RAW_PERIOD).expect("smooths").added_duration()
    );
}

const IDS: &[&str] =
    &["smoothing/time_scaling_400_steps", "smoothing/tracking_400_steps", "smoothing/metrics_400_steps"];

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    smoothing(&mut criterion);
    criterion.final_summary();
    support::record_results("smoothing", IDS);
}
