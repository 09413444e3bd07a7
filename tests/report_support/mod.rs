//! Report inputs for the report tests: runs made here from the real kinematics, so that the
//! report is exercised on data shaped like the planner's.
#![allow(dead_code)]

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Rotation3};
use rp_planner::kinematics::rotation_vector;
use rp_planner::report::{JointTrajectory, ReportInput, RunSeries, SmoothedSeries, StepFlags};
use rp_planner::smoothing::{LimitUsage, SmoothingMethod, SmoothingMetrics};
use rp_planner::{Problem, Robot};

/// The paper's start configuration of example 1 (rad), from `shared/paper/NOTES.md`.
pub const EXAMPLE1_START: [f64; 7] =
    [2.959956816, 0.0, -0.496848139, -1.859838490, -3.019204306, 1.737450142, 0.678483977];

/// The paper's control period (s) and step count.
pub const DT: f64 = 0.04;
pub const STEPS: usize = 400;

/// The built-in paper robot.
pub fn paper_robot() -> Robot {
    Problem::builtin_default().expect("built-in problem is valid").robot
}

/// The paper's example-1 seam in the table frame (in): a straight line from (4, 4, 2) to
/// (4, −4, 2).
pub fn paper_seam() -> Vec<[f64; 3]> {
    vec![[4.0, 4.0, 2.0], [4.0, -4.0, 2.0]]
}

/// A smooth joint motion around the example-1 start: `q_j(t) = q0_j + a_j sin(ω_j t + φ_j)`,
/// with its exact derivative as rates, the robot's real manipulability and σ_min at each step,
/// and made-up but positive errors, slacks and solve times; every step carries a command with
/// nothing flagged. `variant` changes amplitudes and phases.
pub fn smooth_run(robot: &Robot, controller: &str, variant: usize, steps: usize) -> RunSeries {
    let dof = robot.dof();
    let amplitude = |j: usize| 0.15 + 0.05 * ((j + variant) % 4) as f64;
    let omega = |j: usize| 0.3 + 0.07 * j as f64 + 0.05 * variant as f64;
    let phase = |j: usize| 0.4 * j as f64 + variant as f64;
    let t_s: Vec<f64> = (0..steps).map(|k| k as f64 * DT).collect();
    let q: Vec<Vec<f64>> = t_s
        .iter()
        .map(|&t| (0..dof).map(|j| EXAMPLE1_START[j] + amplitude(j) * (omega(j) * t + phase(j)).sin()).collect())
        .collect();
    let qd: Vec<Vec<f64>> = t_s
        .iter()
        .map(|&t| (0..dof).map(|j| amplitude(j) * omega(j) * (omega(j) * t + phase(j)).cos()).collect())
        .collect();
    let configurations: Vec<_> = q.iter().map(|q| robot.configuration(q).expect("dof matches")).collect();
    let manipulability = configurations.iter().map(|c| c.manipulability()).collect();
    let sigma_min = configurations.iter().map(|c| c.singular_values().smallest()).collect();
    let position_error = t_s.iter().map(|&t| 1e-5 * (1.5 + (0.7 * t + variant as f64).sin())).collect();
    let orientation_error = t_s.iter().map(|&t| 1e-7 * (1.5 + (0.3 * t + variant as f64).cos())).collect();
    let task_residual = t_s.iter().map(|&t| 1e-9 * (2.0 + (1.1 * t).sin())).collect();
    let solve_us = (0..steps).map(|k| 4.0 * (1.0 + variant as f64) * (1.0 + 0.5 * ((k * 7919) % 101) as f64 / 101.0)).collect();
    RunSeries {
        controller: controller.to_string(),
        t_s,
        q,
        qd,
        manipulability,
        sigma_min,
        position_error,
        orientation_error,
        task_residual,
        solve_us,
        flags: vec![Some(StepFlags::default()); steps],
        smoothed: None,
        failure: None,
        downhand: None,
    }
}

/// A resampled copy of `run`'s joints at half its period, as a stand-in smoothed trajectory
/// (linear interpolation of q; rates by central differences; path time = time), with made-up
/// but consistent smoothing metrics.
pub fn resampled(run: &RunSeries) -> SmoothedSeries {
    let dt = 0.5 * (run.t_s[1] - run.t_s[0]);
    let samples = 2 * run.len() - 1;
    let t_s: Vec<f64> = (0..samples).map(|k| run.t_s[0] + k as f64 * dt).collect();
    let q: Vec<Vec<f64>> = (0..samples)
        .map(|k| {
            let (i, odd) = (k / 2, k % 2 == 1);
            if odd { run.q[i].iter().zip(&run.q[i + 1]).map(|(a, b)| 0.5 * (a + b)).collect() } else { run.q[i].clone() }
        })
        .collect();
    let qd = (0..samples)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(samples - 1));
            q[b].iter().zip(&q[a]).map(|(qb, qa)| (qb - qa) / ((b - a) as f64 * dt)).collect()
        })
        .collect();
    let seam_deviation: Vec<f64> = (0..samples).map(|k| 1e-6 * (1.0 + (k % 7) as f64)).collect();
    let dof = run.q[0].len();
    let duration = t_s[samples - 1] - t_s[0];
    let metrics = SmoothingMetrics {
        max_seam_deviation: seam_deviation.iter().copied().fold(0.0, f64::max),
        seam_deviation,
        max_raw_path_deviation: 2e-6,
        max_path_aligned_deviation: 3e-6,
        max_time_aligned_deviation: 4e-6,
        max_orientation_deviation: 1e-7,
        raw_duration: duration,
        smoothed_duration: duration,
        added_duration: 0.0,
        limit_usage: LimitUsage { velocity: vec![0.5; dof], acceleration: vec![0.25; dof], jerk: vec![0.125; dof] },
    };
    SmoothedSeries {
        method: SmoothingMethod::TimeScaling,
        joints: JointTrajectory { path_t_s: t_s.clone(), t_s, q, qd },
        metrics,
    }
}

/// Resolved-rate tracking of the paper's example-1 line (0.5 in/s, orientation fixed at
/// (0, 0, 0)) from its start, with the plain pseudo-inverse when `maximise` is false and the
/// paper's null-space manipulability gradient with the largest gain that keeps every joint
/// within `rate_limit` (rad/s) when true. Solve times are the measured wall time of each step.
pub fn tracking_run(robot: &Robot, controller: &str, maximise: bool, rate_limit: f64) -> RunSeries {
    let dof = robot.dof();
    let seam = paper_seam();
    let (start, end) = (nalgebra::Vector3::from(seam[0]), nalgebra::Vector3::from(seam[1]));
    let mut q = EXAMPLE1_START.to_vec();
    let mut run = RunSeries {
        controller: controller.to_string(),
        t_s: Vec::new(),
        q: Vec::new(),
        qd: Vec::new(),
        manipulability: Vec::new(),
        sigma_min: Vec::new(),
        position_error: Vec::new(),
        orientation_error: Vec::new(),
        task_residual: Vec::new(),
        solve_us: Vec::new(),
        flags: Vec::new(),
        smoothed: None,
        failure: None,
        downhand: None,
    };
    for k in 0..STEPS {
        let clock = Instant::now();
        let configuration = robot.configuration(&q).expect("dof matches");
        let desired = |step: usize| start + (end - start) * (step.min(STEPS - 1) as f64 / (STEPS - 1) as f64);
        let tool = configuration.tool_pose();
        let position_error = desired(k + 1) - tool.position;
        let orientation_error = rotation_vector(&(Rotation3::identity() * tool.rotation.inverse()));
        let v = DVector::from_iterator(6, position_error.iter().chain(orientation_error.iter()).map(|e| e / DT));
        let j = DMatrix::from_fn(6, dof, |r, c| configuration.jacobian()[(r, c)]);
        let pinv = j.clone().pseudo_inverse(1e-12).expect("SVD converges");
        let mut qd = &pinv * &v;
        let (w, gradient) = configuration.manipulability_and_gradient(&robot.chain);
        if maximise {
            let projector = DMatrix::identity(dof, dof) - &pinv * &j;
            let direction = projector * DVector::from_iterator(dof, gradient.iter().take(dof).copied());
            let gain = (0..dof)
                .filter(|&i| direction[i].abs() > 1e-15)
                .map(|i| (rate_limit - qd[i] * direction[i].signum()) / direction[i].abs())
                .fold(f64::INFINITY, f64::min)
                .max(0.0);
            if gain.is_finite() {
                qd += direction * gain;
            }
        }
        run.solve_us.push(clock.elapsed().as_secs_f64() * 1e6);
        run.t_s.push(k as f64 * DT);
        run.q.push(q.clone());
        run.qd.push(qd.iter().copied().collect());
        run.manipulability.push(w);
        run.sigma_min.push(configuration.singular_values().smallest());
        run.position_error.push((desired(k) - tool.position).norm());
        run.orientation_error.push(orientation_error.norm());
        run.task_residual.push((&v - &j * &qd).norm());
        run.flags.push(Some(StepFlags::default()));
        for (value, rate) in q.iter_mut().zip(qd.iter()) {
            *value += DT * rate;
        }
    }
    run
}

/// A report of `runs` for the paper robot with the paper's seam.
pub fn paper_report<'a>(robot: &'a Robot, runs: Vec<RunSeries>) -> ReportInput<'a> {
    ReportInput { title: "Paper example 1: seam (4, 4, 2) → (4, −4, 2) in".to_string(), robot, seam: paper_seam(), runs, starts: Vec::new(), bound: None }
}
