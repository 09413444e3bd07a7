//! The `global` controller: the QP following the programme's plan stays within every limit,
//! tracks the seam, reaches close to the plan's own min w (inside the bracket), does better
//! than the step-by-step QP from the same start tilt, and smooths cheaply.

mod common;

use common::{min_w, shipped};


use rp_planner::controller::ControllerKind;
use rp_planner::global::plan_global;
use rp_planner::pipeline::smooth_trajectory;
use rp_planner::plan;

#[test]
fn global_run_on_example2_is_within_every_limit_and_near_its_plan() {
    let problem = shipped("paper_example2.toml");
    let run_problem = problem.run_problem().expect("a run problem");
    let (trajectory, failure, bound) = plan_global(&run_problem, &mut |_| {}).expect("global run");
    assert!(failure.is_none(), "{failure:?}");
    assert_eq!(trajectory.controller, ControllerKind::Global);
    let robot = &problem.robot;
    let seam = problem.seam.as_ref().expect("seam");
    assert_eq!(trajectory.records.len(), seam.step_count() + 1);
    for record in &trajectory.records {
        for (j, joint) in robot.joints.iter().enumerate() {
            let limits = joint.limits;
            assert!(record.rate[j].abs() <= limits.velocity * (1.0 + 1e-9), "step {}: joint {} rate {}", record.step, j + 1, record.rate[j]);
            assert!(record.q[j] >= limits.min && record.q[j] <= limits.max, "step {}: joint {} at {}", record.step, j + 1, record.q[j]);
        }
        assert!(record.position_error <= 2e-4, "step {}: position error {}", record.step, record.position_error);
        assert!(record.status.is_none_or(|s| !matches!(s.outcome, rp_planner::controller::StepOutcome::Fallback(_))));
    }
    // The run starts where the plan does, and the plan's min w is a feasible grid path's.
    let start: Vec<f64> = trajectory.records[0].q.as_slice()[..7].to_vec();
    for (a, b) in start.iter().zip(&bound.path.nodes[0].q) {
        assert!((a - b).abs() < 1e-12 || ((a - b).abs() - std::f64::consts::TAU).abs() < 1e-9);
    }
    let global = min_w(&trajectory);
    assert!(global <= bound.upper * (1.0 + 1e-5), "global {global} above the upper bound {}", bound.upper);
    assert!(global >= 0.995 * bound.lower, "global {global} loses more than 0.5 % against its plan's {}", bound.lower);
    // Better than the step-by-step QP from the greedy start at the same tilt ...
    let mut greedy = problem.clone();
    greedy.start = Some(rp_planner::problem::StartRule::InverseKinematics {
        tilt: (-45.0f64).to_radians(),
        choice: rp_planner::ik::SolutionChoice::MaxManipulability,
    });
    let qp = min_w(&plan(&greedy, ControllerKind::Qp).expect("qp run"));
    assert!(global > qp, "global {global} not above qp {qp} from the greedy start");
    // ... and no run, not even the QP from the start best_run picks (915.8 in^3, above the
    // global run's own), exceeds the plan's certified upper bound.
    let best_run = min_w(&plan(&problem, ControllerKind::Qp).expect("qp run"));
    assert!(best_run <= bound.upper, "qp from the best_run start {best_run} above the upper bound {}", bound.upper);

    let smoothed = smooth_trajectory(&run_problem, &trajectory).expect("smoothing");
    assert!(smoothed.metrics.added_duration <= 2.0, "smoothing adds {} s", smoothed.metrics.added_duration);
}
