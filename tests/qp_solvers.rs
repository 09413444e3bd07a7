//! The QP's two solvers: the active-set solver against Clarabel on every step of the shipped
//! problems, against brute-force enumeration of active sets and the KKT conditions on random
//! box QPs; its iteration limit and fallback; the secondary-objective hook.

mod common;

use std::path::PathBuf;

use common::solvers::compare_solvers;
use nalgebra::DMatrix;
use rand::Rng;
use rp_planner::controller::active_set::{ActiveSetFailure, ActiveSetSolver};
use rp_planner::controller::box_qp::{BoxQp, JointMatrix};
use rp_planner::controller::clarabel_solver::ClarabelSolver;
use rp_planner::controller::{
    Controller, ControllerKind, QpController, QpFailure, QpSolverKind, SecondaryObjective, StepInput,
    StepOutcome,
};
use rp_planner::kinematics::{Configuration, JointVector};
use rp_planner::limits::JointLimitSet;
use rp_planner::{Problem, plan};

fn shipped(name: &str) -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems").join(name);
    Problem::from_file(&path).expect("shipped problem is valid")
}

#[test]
fn active_set_gives_clarabels_rates_on_every_step_of_the_shipped_problems() {
    for name in ["paper_example1.toml", "paper_example2.toml", "tight_example1.toml"] {
        let agreement = compare_solvers(&shipped(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        eprintln!("{name}: {agreement:?}");
        assert!(agreement.steps >= 400);
        assert!(agreement.worst <= 1e-6, "{name}: {agreement:?}");
        assert_eq!(agreement.steps_beyond_1e6, 0, "{name}: {agreement:?}");
        assert!(agreement.worst_kkt <= 1e-9, "{name}: {agreement:?}");
        assert_eq!(agreement.reference_failed, 0, "{name}: {agreement:?}");
        assert!(agreement.worst_objective_excess <= 1e-12, "{name}: {agreement:?}");
    }
}

/// A random strictly convex box QP of `n` variables: `H = MᵀM + εI`, bounds around 0 (some
/// pinned to a point, some excluding 0).
fn random_box_qp(rng: &mut rand_chacha::ChaCha8Rng, n: usize) -> BoxQp {
    let mut qp = BoxQp::zeros(n);
    let m = DMatrix::from_fn(n + 1, n, |_, _| rng.random_range(-1.0..1.0));
    let h = m.transpose() * m + DMatrix::identity(n, n) * 1e-3;
    let mut hessian = JointMatrix::zeros();
    for r in 0..n {
        for c in 0..n {
            hessian[(r, c)] = h[(r, c)];
        }
    }
    qp.hessian = hessian;
    for j in 0..n {
        qp.linear[j] = rng.random_range(-3.0..3.0);
        let (a, b) = (rng.random_range(-1.5..1.0), rng.random_range(0.0..1.5));
        qp.lower[j] = a;
        qp.upper[j] = if rng.random_bool(0.05) { a } else { a + b };
    }
    qp
}

/// The optimum by enumeration: every assignment of each variable to free / lower / upper,
/// the equality-constrained minimiser of each (dense LU), the one that is feasible and meets
/// the KKT conditions.
fn brute_force(qp: &BoxQp) -> JointVector {
    let n = qp.dof;
    let mut best: Option<(f64, JointVector)> = None;
    for code in 0..3usize.pow(n as u32) {
        let mut x = JointVector::zeros();
        let mut free = Vec::new();
        let mut c = code;
        for j in 0..n {
            match c % 3 {
                0 => free.push(j),
                1 => x[j] = qp.lower[j],
                _ => x[j] = qp.upper[j],
            }
            c /= 3;
        }
        if !free.is_empty() {
            let h = DMatrix::from_fn(free.len(), free.len(), |a, b| qp.hessian[(free[a], free[b])]);
            let rhs = nalgebra::DVector::from_fn(free.len(), |a, _| {
                let row = free[a];
                -(qp.linear[row] + (0..n).filter(|k| !free.contains(k)).map(|k| qp.hessian[(row, k)] * x[k]).sum::<f64>())
            });
            let y = h.lu().solve(&rhs).expect("positive definite");
            for (a, &j) in free.iter().enumerate() {
                x[j] = y[a];
            }
        }
        let feasible = (0..n).all(|j| x[j] >= qp.lower[j] - 1e-12 && x[j] <= qp.upper[j] + 1e-12);
        if feasible {
            // Among feasible candidates the optimum has the lowest cost.
            let cost = qp.objective(&x);
            if best.is_none_or(|(b, _)| cost < b) {
                best = Some((cost, x));
            }
        }
    }
    best.expect("the box is not empty").1
}

#[test]
fn active_set_finds_the_enumerated_optimum_of_small_random_box_qps() {
    let mut rng = common::rng(1201);
    let mut solver = ActiveSetSolver::new(100);
    let mut warm_started = 0;
    for trial in 0..600 {
        let n = 1 + trial % 5;
        let qp = random_box_qp(&mut rng, n);
        let expected = brute_force(&qp);
        // Alternately cold and warm (from the previous, unrelated problem's working set).
        if trial % 2 == 0 {
            solver = ActiveSetSolver::new(100);
        } else {
            warm_started += 1;
        }
        let solution = solver.solve(&qp).unwrap_or_else(|e| panic!("trial {trial}: {e:?}"));
        let difference = (solution.x - expected).amax();
        assert!(difference <= 1e-9, "trial {trial} (n = {n}): {} vs {expected}, {difference}", solution.x);
        assert!(qp.kkt_violation(&solution.x) <= 1e-12, "trial {trial}");
        assert!(solution.iterations >= 1);
    }
    assert_eq!(warm_started, 300);
}

#[test]
fn active_set_meets_the_kkt_conditions_on_drifting_seven_variable_box_qps() {
    // A sequence of slowly changing programs, as along a seam: each solve warm-starts from the
    // last; the solutions meet the KKT conditions and usually take one iteration.
    let mut rng = common::rng(1202);
    let mut solver = ActiveSetSolver::new(50);
    let mut qp = random_box_qp(&mut rng, 7);
    let mut single = 0;
    for step in 0..500 {
        for j in 0..7 {
            qp.linear[j] += rng.random_range(-0.02..0.02);
        }
        let solution = solver.solve(&qp).unwrap_or_else(|e| panic!("step {step}: {e:?}"));
        assert!(qp.kkt_violation(&solution.x) <= 1e-12, "step {step}");
        // Perturbing the solution within the box never lowers the cost (a second check on
        // optimality, by sampling).
        let cost = qp.objective(&solution.x);
        for _ in 0..5 {
            let mut other = solution.x;
            for j in 0..7 {
                other[j] += rng.random_range(-0.01..0.01);
            }
            assert!(qp.objective(&qp.clamp(&other)) >= cost - 1e-12, "step {step}");
        }
        single += usize::from(solution.iterations == 1);
    }
    eprintln!("one-iteration solves: {single} of 500");
    assert!(single > 250, "warm starts rarely help: {single} of 500");
}

#[test]
fn the_iteration_limit_is_reported_not_hidden() {
    // The unconstrained minimum (−g/h) lies outside the box in both variables: a cold solve
    // needs a second iteration to learn that, so with a limit of 1 it fails, honestly.
    let mut qp = BoxQp::zeros(2);
    qp.hessian[(0, 0)] = 1.0;
    qp.hessian[(1, 1)] = 1.0;
    qp.linear[0] = -10.0;
    qp.linear[1] = 10.0;
    qp.lower[0] = -1.0;
    qp.lower[1] = -1.0;
    qp.upper[0] = 1.0;
    qp.upper[1] = 1.0;
    assert_eq!(ActiveSetSolver::new(1).solve(&qp), Err(ActiveSetFailure::MaxIterations));
    let solution = ActiveSetSolver::new(10).solve(&qp).expect("solves");
    assert_eq!((solution.x[0], solution.x[1]), (1.0, -1.0));
    assert_eq!(solution.iterations, 3, "two blocked moves, then the multipliers check");
    qp.linear[0] = f64::NAN;
    assert_eq!(ActiveSetSolver::new(10).solve(&qp), Err(ActiveSetFailure::NonFinite));

    // Through the controller: steps that need more than one iteration fall back, flagged.
    let text = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/paper_example1.toml")).expect("readable");
    let origin = rp_planner::Origin::File(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/test.toml"));
    let limited = Problem::from_text(&format!("{text}\n[controller.qp]\nsolver = \"active_set\"\nmax_iterations = 1\n"), origin)
        .expect("valid");
    let trajectory = plan(&limited, ControllerKind::Qp).expect("tracks with fallbacks");
    let statuses: Vec<_> = trajectory.records.iter().filter_map(|r| r.status).collect();
    let fallbacks = statuses.iter().filter(|s| s.outcome == StepOutcome::Fallback(QpFailure::MaxIterations)).count();
    assert!(fallbacks > 0, "some step needs a second iteration");
    for record in &trajectory.records {
        if record.status.is_some_and(|s| matches!(s.outcome, StepOutcome::Fallback(_))) {
            assert_eq!(record.iterations, 0);
        } else if record.status.is_some() {
            assert_eq!(record.iterations, 1, "step {}", record.step);
        }
    }
}

#[test]
fn secondary_objectives_replace_the_manipulability_ascent() {
    let problem = shipped("paper_example1.toml");
    let run_problem = problem.run_problem().expect("seam and start");
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let mut settings = problem.controller;
    settings.qp.solver = QpSolverKind::ActiveSet;
    let limits = JointLimitSet::new(&problem.robot, &settings.qp.damper());
    let chain = &problem.robot.chain;
    let configuration = Configuration::new(chain, &start);
    let previous = JointVector::from_fn(|j, _| if j < 7 { 0.01 * (j as f64 - 3.0) } else { 0.0 });
    let desired = seam.desired_pose(1);
    let input = StepInput { chain, configuration: &configuration, previous_rate: &previous, desired: &desired, dt: seam.dt() };
    let mut controller = QpController::new(seam.task(), &settings, limits).expect("builds");

    // The ascent α∇w supplied by the caller is the default step.
    let default = controller.step(&input);
    let (_, gradient) = configuration.manipulability_and_gradient(chain);
    let ascent = controller.step_with(&input, &SecondaryObjective::Ascent(gradient * settings.qp.manipulability_gain));
    assert!((default.rate - ascent.rate).amax() <= 1e-12, "{} vs {}", default.rate, ascent.rate);

    // A pull on the tilt's rate: the program gains ½κ(qd₂ − r)², its exact optimum (by
    // enumeration) is the step, and the tilt rate moves towards r.
    let target = default.rate[1] + 0.01;
    let weight = 1e3;
    let pulled = controller.step_with(&input, &SecondaryObjective::JointRate { joint: 1, rate: target, weight });
    let program = controller.last_program();
    let base = settings.qp.damping + settings.qp.rate_change_weight;
    assert!((program.diagonal[1] - base - weight).abs() < 1e-9 && (program.diagonal[0] - base).abs() < 1e-15);
    let expected = brute_force(&program.box_qp());
    assert!((pulled.rate - expected).amax() <= 1e-9, "{} vs {expected}", pulled.rate);
    assert!((pulled.rate[1] - target).abs() < (default.rate[1] - target).abs() - 1e-3, "tilt rate {} vs {target}", pulled.rate[1]);
    let (position, _) = rp_planner::task::tracking_error(
        seam.task(),
        &Configuration::new(chain, &(start + pulled.rate * seam.dt())).tool_pose(),
        &desired,
    );
    assert!(position < 1e-4, "the pull does not cost tracking: {position}");
}

#[test]
fn clarabels_iteration_column_is_its_own_count_and_its_limit_a_flagged_fallback() {
    // At every step in motion the controller's reported iterations are those of a freshly built
    // Clarabel on the same program (Clarabel has no warm start, so a reused solver must take
    // exactly as many), and the rate is the same.
    let problem = shipped("paper_example1.toml");
    let run_problem = problem.run_problem().expect("seam and start");
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let settings = problem.controller;
    assert_eq!(settings.qp.solver, QpSolverKind::Clarabel);
    let limits = JointLimitSet::new(&problem.robot, &settings.qp.damper());
    let chain = &problem.robot.chain;
    let mut controller = QpController::new(seam.task(), &settings, limits).expect("builds");
    let (mut q, mut previous) = (start, JointVector::zeros());
    let mut counts = std::collections::BTreeMap::new();
    for k in 0..seam.step_count() {
        let configuration = Configuration::new(chain, &q);
        let desired = seam.desired_pose(k + 1);
        let input = StepInput { chain, configuration: &configuration, previous_rate: &previous, desired: &desired, dt: seam.dt() };
        let output = controller.step(&input);
        assert_eq!(output.status.outcome, StepOutcome::Solved, "step {k}");
        if k > 0 {
            let mut fresh = ClarabelSolver::new(problem.robot.dof(), false, &settings.qp).expect("builds");
            let (rate, _, iterations) = fresh.solve(controller.last_program()).expect("solves");
            assert_eq!(iterations, output.iterations, "step {k}");
            assert!((rate - output.rate).amax() <= 1e-15, "step {k}");
            *counts.entry(iterations).or_insert(0) += 1;
        }
        q += output.rate * seam.dt();
        previous = output.rate;
    }
    eprintln!("iterations per step in motion: {counts:?}");

    // A limit below what some steps need: those steps fall back, flagged, with no iterations
    // reported (or are almost solved, when Clarabel's reduced accuracy is met at the limit); the
    // others report at most the limit per solve (two solves from rest).
    let text = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/paper_example1.toml")).expect("readable");
    let origin = rp_planner::Origin::File(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/test.toml"));
    let limit = 2;
    assert!(*counts.keys().min().expect("steps") > limit);
    let limited = Problem::from_text(&format!("{text}\n[controller.qp]\nmax_iterations = {limit}\n"), origin).expect("valid");
    let trajectory = plan(&limited, ControllerKind::Qp).expect("tracks with fallbacks");
    let mut fallbacks = 0;
    for record in trajectory.records.iter().filter(|r| r.status.is_some()) {
        let status = record.status.expect("filtered");
        if status.outcome == StepOutcome::Fallback(QpFailure::MaxIterations) {
            fallbacks += 1;
            assert_eq!(record.iterations, 0, "step {}", record.step);
        } else {
            // At its limit Clarabel reports reduced accuracy when that much is met.
            assert!(matches!(status.outcome, StepOutcome::Solved | StepOutcome::AlmostSolved), "step {}", record.step);
            let solves = if record.step == 0 { 2 } else { 1 };
            assert!((1..=solves * limit).contains(&record.iterations), "step {}: {}", record.step, record.iterations);
        }
    }
    assert!(fallbacks > 0, "some step needs {} iterations", limit + 1);
}
