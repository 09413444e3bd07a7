//! Any text given to the problem-file parser and validator either yields a problem whose
//! numbers are all finite, or a typed error with a one-line message; it never panics. A valid
//! problem with a seam and a start is then run for a few control steps by every controller
//! and smoothed (bounded work: at most `STEPS` steps and `MAX_SMOOTHED_SECONDS` of output), and
//! nothing it produces may be NaN or infinite.

#![no_main]

use libfuzzer_sys::fuzz_target;
use rp_planner::controller::build_controller;
use rp_planner::planner::follow_seam;
use rp_planner::{ControllerKind, JointLimits, Origin, Problem, Seam, Smoother, SmootherSettings};

/// Control steps run per controller.
const STEPS: f64 = 5.0;
/// Longest smoothed trajectory computed (s).
const MAX_SMOOTHED_SECONDS: f64 = 2.0;

fn assert_one_line(error: &rp_planner::Error) {
    let message = error.to_string();
    assert!(!message.contains('\n'), "one-line message: {message:?}");
}

/// The first `STEPS` steps of `seam` as a seam of its own, or `None` when they cover no
/// distance a seam can have.
fn first_steps(seam: &Seam) -> Option<Seam> {
    let reach = (STEPS * seam.speed() * seam.dt()).min(seam.length());
    let end = seam.pose_at_arc_length(reach);
    Seam::new(&[seam.first_pose(), end], seam.speed(), seam.dt(), seam.task()).ok().map(|s| s.with_bounds(seam.bounds()))
}

fn run_a_few_steps(problem: &Problem) {
    let run_problem = match problem.run_problem() {
        Ok(found) => found,
        Err(error) => return assert_one_line(&error),
    };
    let (seam, start) = (&run_problem.seam, run_problem.start);
    assert!(start.iter().all(|q| q.is_finite()), "start {start:?}");
    let Some(short) = first_steps(seam) else { return };
    let robot = &problem.robot;
    for kind in ControllerKind::ALL {
        let mut controller = match build_controller(kind, robot, short.task(), &problem.controller) {
            Ok(controller) => controller,
            Err(error) => return assert_one_line(&error),
        };
        let trajectory = match follow_seam(robot, &short, &start, controller.as_mut(), &mut |_| {}) {
            (trajectory, None) => trajectory,
            (_, Some(error)) => {
                assert_one_line(&error);
                continue;
            }
        };
        for record in &trajectory.records {
            let scalars = [
                record.manipulability,
                record.sigma_min,
                record.position_error,
                record.orientation_error,
                record.task_residual,
            ];
            for value in record.q.iter().chain(record.rate.iter()).chain(&scalars) {
                assert!(value.is_finite(), "{kind} step {}: {record:?}", record.step);
            }
        }
        trajectory.write_csv(robot, &mut std::io::sink()).expect("a planned trajectory writes");
        let limits: Vec<JointLimits> = robot.joints.iter().map(|j| j.limits).collect();
        let settings = SmootherSettings {
            max_duration: problem.smoothing.max_duration.min(MAX_SMOOTHED_SECONDS),
            ..problem.smoothing
        };
        let smoother = match Smoother::new(&limits, settings) {
            Ok(smoother) => smoother,
            Err(error) => return assert_one_line(&error),
        };
        let raw: Vec<_> = trajectory.records.iter().map(|r| r.q).collect();
        match smoother.smooth(&raw, short.dt()) {
            Ok(smoothed) => {
                for sample in &smoothed.samples {
                    let values = sample.q.iter().chain(sample.qd.iter()).chain(sample.qdd.iter());
                    assert!(values.copied().all(f64::is_finite), "{kind}: smoothed sample {sample:?}");
                }
            }
            Err(error) => assert_one_line(&error),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match Problem::from_text(text, Origin::Builtin("fuzz.toml")) {
        Ok(problem) => {
            let robot = &problem.robot;
            for joint in &robot.joints {
                let l = joint.limits;
                assert!(l.min < l.max && l.velocity > 0.0 && l.acceleration > 0.0 && l.jerk > 0.0);
            }
            // The kinematics of a validated robot are finite wherever its joints may go.
            let q: Vec<f64> = robot.joints.iter().map(|j| 0.5 * (j.limits.min + j.limits.max)).collect();
            let configuration = robot.configuration(&q).expect("joint count matches");
            let (w, gradient) = configuration.manipulability_and_gradient(&robot.chain);
            assert!(w.is_finite() && gradient.iter().all(|g| g.is_finite()));
            if let Some(seam) = &problem.seam {
                assert!(seam.length() > 0.0 && seam.speed() > 0.0 && seam.dt() > 0.0);
                assert!(seam.step_count() >= 1);
            }
            run_a_few_steps(&problem);
        }
        Err(error) => assert_one_line(&error),
    }
});
