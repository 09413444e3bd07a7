//! Controller benches on the paper's example 1 (built-in `paper_example1.toml`): one step of
//! each controller at the example-1 start, in motion (the previous rate that of a first QP
//! step; kinematics, gradient and solve; the QP's solver built beforehand and reused, as in a
//! run), the QP on Clarabel (`qp`) and on the active-set solver (`qp_active_set`), and a whole
//! 400-step run of each (controller construction, every step and the records).
//!
//! `cargo bench --bench controllers` also rewrites its section of `results/benchmarks.md`.
//!
//! Log:
//! - 2026-12-13, Intel Xeon, 2 cores shared with other builds (load average 3-6, so MADs are
//!   wide): pinv step 3.54 µs, projection step 4.92 µs (target < 10 µs), qp step 28.6 µs
//!   (5.8× projection; target < 8×), whole 400-step runs 3.2 / 2.9 / 13.8 ms. Before switching
//!   Clarabel's iterative refinement off the qp step measured 35–52 µs (9–11× projection).
//! - 2026-12-14 02:11 UTC, same machine, quiet (nothing else running), QP manipulability gain
//!   3e-6 (the default since the merge): pinv step 3.40 µs, projection step 4.35 µs, qp step
//!   25.9 µs (5.9× projection), 400-step runs 2.48 / 2.76 / 9.86 ms.
//! - 2026-12-14 03:21 UTC, quiet, after the planner stopped computing each step's forward
//!   kinematics and Jacobian twice (the controller now takes the planner's configuration; the
//!   step benches build it inside the timed closure): steps 3.41 / 4.29 / 24.6 µs, 400-step
//!   runs 2.34 / 2.73 / 9.82 ms (pinv run −5.7 %).
//! - 2026-12-20 11:20 UTC, load average 7-11 (other builds; every figure 3-16× the quiet ones):
//!   the flange weld's qp step at step 300 162 µs without `[downhand]`, 160 µs with it; the
//!   1047-step run 228 ms without, 244 ms with (+7 %). Paired `run` medians of `solve_us`, five
//!   alternating runs each under the same load: 28.3-29.0 µs without, 48.0-48.8 µs with (1.7×):
//!   Clarabel takes 8 iterations instead of 5 while the bound is active (6.0 vs 5.7 µs each).
//! - 2026-12-22 10:50 UTC, load average 4-5 (other sessions' builds), after Clarabel was
//!   handed the n-variable box QP (cost ×100, absolute gap 1e-5, no equilibration: 4
//!   iterations): pinv step 6.08 µs, projection 5.32 µs, qp (Clarabel) 19.99 µs (3.76×
//!   projection), qp_active_set 3.94 µs (0.74×); 400-step runs 4.43 / 5.18 / 14.68 / 3.52 ms.
//!   The same session's `run` on example 2 (median `solve_us`, three alternating runs):
//!   projection 5.2 µs, qp on Clarabel 19.9-20.0 µs (3.8×; the slack formulation before it
//!   25.4-25.5 µs, 4.8-4.9×), qp on the active set 2.7 µs (0.51×).
//!   A second bench run at 11:22 UTC (load 2.5-3.6, every figure noisier): steps 6.23 / 8.33 /
//!   31.12 / 4.24 µs (qp 3.74× projection, qp_active_set 0.51×), 400-step runs 4.38 / 5.25 /
//!   10.28 / 3.51 ms. qp / projection came out 3.7-3.8× in both runs; qp_active_set /
//!   projection moved between 0.51× and 0.74× with the load.

mod support;

use criterion::Criterion;
use rp_planner::controller::{
    Controller, ControllerKind, ControllerSettings, QpSolverKind, StepInput, build_controller,
};
use rp_planner::kinematics::{Configuration, JointVector};
use rp_planner::problem::{DEFAULT_RUN_PROBLEM, Origin};
use rp_planner::{Problem, plan};
use std::hint::black_box;

fn controllers(c: &mut Criterion) {
    let problem =
        Problem::load(Origin::Builtin(DEFAULT_RUN_PROBLEM)).expect("built-in problem is valid");
    let run_problem = problem.run_problem().expect("example 1 has a seam and a start");
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let desired = seam.desired_pose(1);
    let chain = &problem.robot.chain;
    // A step in motion, as every step of a run but the first: the previous rate is the QP's
    // first step from the start (a step from rest solves the QP twice, for its feed-forward).
    let previous_rate = {
        let configuration = Configuration::new(chain, &start);
        let input = StepInput {
            chain,
            configuration: &configuration,
            previous_rate: &JointVector::zeros(),
            desired: &desired,
            dt: seam.dt(),
        };
        build_controller(ControllerKind::Qp, &problem.robot, seam.task(), &problem.controller)
            .expect("controller builds")
            .step(&input)
            .rate
    };
    // A step as a run takes it: the configuration (forward kinematics and Jacobian) at `q`,
    // then the controller's gradient and solve.
    let step = |controller: &mut dyn Controller, q: &JointVector| {
        let configuration = Configuration::new(chain, q);
        let input = StepInput {
            chain,
            configuration: &configuration,
            previous_rate: &previous_rate,
            desired: &desired,
            dt: seam.dt(),
        };
        controller.step(&input)
    };
    let mut active_set = problem.clone();
    active_set.controller.qp.solver = QpSolverKind::ActiveSet;
    for (name, kind, settings) in variants(&problem.controller, &active_set.controller) {
        let mut controller =
            build_controller(kind, &problem.robot, seam.task(), &settings).expect("controller builds");
        // The first step builds the QP solver; a run reuses it for every later step.
        step(controller.as_mut(), &start);
        c.bench_function(&format!("{name}_step"), |b| {
            b.iter(|| step(controller.as_mut(), black_box(&start)))
        });
    }
    for (name, kind, settings) in variants(&problem.controller, &active_set.controller) {
        let problem = if settings == problem.controller { &problem } else { &active_set };
        c.bench_function(&format!("{name}_run_400_steps"), |b| {
            b.iter(|| plan(black_box(problem), kind).expect("example 1 runs"))
        });
    }
    downhand(c);
}

/// The QP on the flange weld (`problems/downhand_flange.toml`) with and without its
/// `[downhand]` bound: one step at step 300 of the bounded run (the bound active) and the
/// whole 1047-step run.
fn downhand(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/downhand_flange.toml");
    let with = Problem::from_file(&path).expect("shipped flange problem is valid");
    let mut without = with.clone();
    without.controller.downhand = None;
    let with_run = with.run_problem().expect("flange has a seam and a start");
    let seam = &with_run.seam;
    let q = plan(&with, ControllerKind::Qp).expect("flange runs").records[300].q;
    let desired = seam.desired_pose(301);
    let previous_rate = JointVector::zeros();
    let chain = &with.robot.chain;
    for (name, problem) in [("qp_flange_step", &without), ("qp_flange_step_downhand", &with)] {
        let mut controller = build_controller(ControllerKind::Qp, &problem.robot, seam.task(), &problem.controller)
            .expect("controller builds");
        let step = |controller: &mut dyn Controller| {
            let configuration = Configuration::new(chain, black_box(&q));
            let input = StepInput { chain, configuration: &configuration, previous_rate: &previous_rate, desired: &desired, dt: seam.dt() };
            controller.step(&input)
        };
        step(controller.as_mut());
        c.bench_function(name, |b| b.iter(|| step(controller.as_mut())));
    }
    for (name, problem) in [("qp_flange_run", &without), ("qp_flange_run_downhand", &with)] {
        c.bench_function(name, |b| b.iter(|| plan(black_box(problem), ControllerKind::Qp).expect("flange runs")));
    }
}

/// Every controller with the problem's settings (the QP on Clarabel), then the QP on the
/// active-set solver: bench name, kind, settings.
fn variants(
    settings: &ControllerSettings,
    active_set: &ControllerSettings,
) -> Vec<(String, ControllerKind, ControllerSettings)> {
    ControllerKind::ALL
        .iter()
        .map(|&kind| (kind.name().to_string(), kind, *settings))
        .chain([("qp_active_set".to_string(), ControllerKind::Qp, *active_set)])
        .collect()
}

const IDS: &[&str] = &[
    "pinv_step",
    "projection_step",
    "qp_step",
    "qp_active_set_step",
    "pinv_run_400_steps",
    "projection_run_400_steps",
    "qp_run_400_steps",
    "qp_active_set_run_400_steps",
    "qp_flange_step",
    "qp_flange_step_downhand",
    "qp_flange_run",
    "qp_flange_run_downhand",
];

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    controllers(&mut criterion);
    criterion.final_summary();
    support::record_results("controllers", IDS);
}
