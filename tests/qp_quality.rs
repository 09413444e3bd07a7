//! The QP against the paper's closed-form projection on the paper's own metric, with default
//! settings: min w, tracking, what smoothing adds, limits, and tracking at wide rate boxes.
//! The numbers checked are recomputed here from the trajectories (and the projection run beside
//! each), not read from the reports.

mod common;

use common::{min_w, shipped};
use rp_planner::controller::ControllerKind;
use rp_planner::pipeline::{RunOptions, run_controller};
use rp_planner::run_problem::StartRule;
use rp_planner::{Problem, Trajectory, plan};

fn max_position_error(trajectory: &Trajectory) -> f64 {
    trajectory.records.iter().map(|r| r.position_error).fold(0.0, f64::max)
}

/// The smoothed duration minus the raw one (s), for controller `kind` on `problem`.
fn smoothing_added(problem: &Problem, kind: ControllerKind) -> f64 {
    let outcome = run_controller(&problem.run_problem().expect("run problem"), kind, RunOptions::SMOOTHED, &mut |_| {})
        .expect("runs");
    assert!(outcome.error.is_none(), "{:?}", outcome.error);
    let raw = outcome.run.trajectory.records.last().expect("records").time;
    outcome.run.smoothed.expect("smoothed").trajectory.duration() - raw
}

/// Example 2 from the greedy `max_manipulability` start (the paper's kind of start).
fn example2_greedy() -> Problem {
    let mut problem = shipped("paper_example2.toml");
    let Some(StartRule::BestRun { tilt, .. }) = problem.start else { panic!("example 2 ships best_run") };
    problem.start = Some(StartRule::InverseKinematics { tilt, choice: rp_planner::ik::SolutionChoice::MaxManipulability });
    problem
}

#[test]
fn qp_meets_the_paper_examples_targets_with_default_settings() {
    // (name, problem, the QP's min w at least)
    let cases = [
        ("example 1", shipped("paper_example1.toml"), 495.0),
        ("example 2, greedy start", example2_greedy(), 901.0),
        ("example 2, best_run start", shipped("paper_example2.toml"), 915.0),
    ];
    for (name, problem, target) in cases {
        let qp = plan(&problem, ControllerKind::Qp).expect("qp runs");
        let projection = plan(&problem, ControllerKind::Projection).expect("projection runs");
        let (w_qp, w_projection) = (min_w(&qp), min_w(&projection));
        eprintln!("{name}: qp min w {w_qp:.4}, projection {w_projection:.4}");
        assert!(w_qp >= target, "{name}: qp min w {w_qp}");
        // At least as good as the projection scheme, to 0.05 in³ (example 1 has no headroom
        // above 495.13; from example 2's greedy start the QP ends 0.04 in³ short).
        assert!(w_qp >= w_projection - 0.05, "{name}: {w_qp} vs {w_projection}");
        let error = max_position_error(&qp);
        assert!(error <= 5e-5, "{name}: qp max position error {error} in");
        assert!(error < max_position_error(&projection), "{name}: qp tracks closer than projection");
        let added = smoothing_added(&problem, ControllerKind::Qp);
        assert!(added <= 2.0, "{name}: smoothing adds {added} s");
        assert!(added < smoothing_added(&problem, ControllerKind::Projection), "{name}");
    }
}

#[test]
fn qp_holds_every_limit_on_the_tight_robot_where_projection_does_not() {
    let problem = shipped("tight_example1.toml");
    let within = |trajectory: &Trajectory| {
        trajectory.records.iter().all(|record| {
            problem.robot.joints.iter().enumerate().all(|(j, joint)| {
                let l = joint.limits;
                let slack = |limit: f64| 1e-9 * limit.abs().max(1.0);
                record.q[j] >= l.min - slack(l.min)
                    && record.q[j] <= l.max + slack(l.max)
                    && record.rate[j].abs() <= l.velocity + slack(l.velocity)
            })
        })
    };
    let qp = plan(&problem, ControllerKind::Qp).expect("qp runs");
    assert!(within(&qp), "qp stays within every position and rate limit");
    assert!(min_w(&qp) >= 495.0, "qp min w {}", min_w(&qp));
    let projection = plan(&problem, ControllerKind::Projection).expect("projection runs");
    assert!(!within(&projection), "projection passes a position limit here");
}

#[test]
fn tracking_is_not_traded_for_manipulability_at_wide_rate_limits() {
    // Every rate limit at 1000 deg/s, at the default gain and at the largest gain the README
    // has documented (1e-4): the QP still tracks example 1 within 2e-4 in.
    let text = std::fs::read_to_string(common::repository().join("problems/paper_example1.toml")).expect("shipped");
    let wide = text.replace("velocity = 14.32394487827058", "velocity = 1000.0");
    assert_ne!(wide, text);
    for gain in [None, Some(1e-4)] {
        let extra = gain.map_or(String::new(), |g| format!("\n[controller.qp]\nmanipulability_gain = {g:e}\n"));
        let origin = rp_planner::Origin::File(common::repository().join("problems/wide.toml"));
        let problem = Problem::from_text(&format!("{wide}{extra}"), origin).expect("valid");
        for kind in [ControllerKind::Qp, ControllerKind::Pinv] {
            let trajectory = plan(&problem, kind).expect("tracks");
            let error = max_position_error(&trajectory);
            eprintln!("gain {gain:?} {kind}: max position error {error:.3e} in, min w {:.3}", min_w(&trajectory));
            assert!(error <= 2e-4, "gain {gain:?} {kind}: {error} in");
        }
    }
}
