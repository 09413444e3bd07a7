//! Neither the kinematics, nor the inverse kinematics once its output buffer exists, nor any
//! controller step touches the heap, the QP solver's own
//! internals aside: counted with a global allocator that tallies every allocation made on the
//! test's thread.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rp_planner::Problem;
use rp_planner::controller::{ControllerKind, QpSolverKind, StepInput, build_controller};
use nalgebra::Vector3;
use rp_planner::Pose;
use rp_planner::ik::{ClosedForm, IkSolutions, JointBounds, NumericalIkSettings, TILT_JOINT, numerical_ik};
use rp_planner::kinematics::{Configuration, JointVector, forward_kinematics};
use rp_planner::problem::{DEFAULT_RUN_PROBLEM, Origin};

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|count| count.set(count.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, pointer: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(pointer, layout) }
    }

    unsafe fn realloc(&self, pointer: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        ALLOCATIONS.with(|count| count.set(count.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(pointer, layout, size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn controller_steps_do_not_allocate() {
    // The flange weld adds the QP's downhand row (Clarabel only: the active-set solver does
    // not take it).
    let flange = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/downhand_flange.toml");
    let problems = [Problem::load(Origin::Builtin(DEFAULT_RUN_PROBLEM)), Problem::from_file(&flange)];
    for problem in problems.map(|p| p.expect("valid")) {
        controller_steps_of_problem_do_not_allocate(&problem);
    }
}

fn controller_steps_of_problem_do_not_allocate(problem: &Problem) {
    let run_problem = problem.run_problem().expect("seam and start");
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let mut active_set = problem.controller;
    active_set.qp.solver = QpSolverKind::ActiveSet;
    let cases = ControllerKind::ALL
        .map(|kind| (kind, problem.controller, kind.name()))
        .into_iter()
        .chain(problem.controller.downhand.is_none().then_some((ControllerKind::Qp, active_set, "qp active_set")));
    for (kind, settings, name) in cases {
        let mut controller =
            build_controller(kind, &problem.robot, seam.task(), &settings).expect("builds");
        let mut q = start;
        let mut previous_rate = JointVector::zeros();
        let mut per_step = Vec::with_capacity(50);
        for k in 0..50 {
            let desired = seam.desired_pose(k + 1);
            // The step's kinematics, built by the caller, count with the step.
            let before = allocations();
            let configuration = Configuration::new(&problem.robot.chain, &q);
            let input = StepInput {
                chain: &problem.robot.chain,
                configuration: &configuration,
                previous_rate: &previous_rate,
                desired: &desired,
                dt: seam.dt(),
            };
            let output = controller.step(&input);
            per_step.push(allocations() - before);
            q += output.rate * seam.dt();
            previous_rate = output.rate;
        }
        eprintln!("{name}: allocations per step {:?}", &per_step[..5]);
        // The first Clarabel step builds the solver and the second brings in the rate-change
        // term (a new `P`); later steps only update its data and solve, and allocate exactly
        // what a bare re-solve allocates inside Clarabel. The active-set solver allocates
        // nothing, ever.
        let (from, allowed) = match (kind, settings.qp.solver) {
            (ControllerKind::Qp, QpSolverKind::Clarabel) => (2, solver_resolve_allocations()),
            _ => (0, 0),
        };
        assert!(
            per_step[from..].iter().all(|&n| n == allowed),
            "{name}: {per_step:?}, solver alone {allowed}"
        );
    }
}

/// Allocations made by Clarabel's `solve` on a tiny QP whose solver is already built.
fn solver_resolve_allocations() -> usize {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT};
    let p = CscMatrix::new(1, 1, vec![0, 1], vec![0], vec![1.0]);
    let a = CscMatrix::new(1, 1, vec![0, 1], vec![0], vec![1.0]);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .build()
        .expect("settings");
    let mut solver = DefaultSolver::new(&p, &[-1.0], &a, &[0.5], &[NonnegativeConeT(1)], settings)
        .expect("solver");
    solver.solve();
    let before = allocations();
    solver.solve();
    allocations() - before
}

#[test]
fn kinematics_jacobian_gradient_and_singular_values_do_not_allocate() {
    let problems = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let urdf = rp_planner::Problem::from_file(&problems.join("ur10e_positioner.toml")).expect("valid").robot;
    for robot in [common::paper_robot(), urdf] {
        kinematics_path_does_not_allocate(&robot);
    }
}

/// FK, Jacobian, ∇w and singular values of `robot` (a DH table, a URDF chain) at random and
/// near-zero configurations allocate nothing.
fn kinematics_path_does_not_allocate(robot: &rp_planner::Robot) {
    let chain = &robot.chain;
    let mut rng = common::rng(31);
    // Include near-singular configurations, which take the SVD path of the gradient.
    let configurations: Vec<_> = (0..64)
        .map(|i| common::random_q(&mut rng, robot.dof(), if i % 2 == 0 { 3.0 } else { 1e-6 }))
        .collect();
    let before = allocations();
    let mut sink = 0.0;
    for q in &configurations {
        let configuration = Configuration::new(chain, q);
        let (w, gradient) = configuration.manipulability_and_gradient(chain);
        let sigma = configuration.singular_values();
        sink += w + gradient[2] + sigma.smallest() + configuration.manipulability();
    }
    let after = allocations();
    assert!(sink.is_finite());
    assert_eq!(after - before, 0, "heap allocations in the kinematics path of {}", robot.name);
}

#[test]
fn inverse_kinematics_does_not_allocate_per_pose() {
    let robot = common::paper_robot();
    let chain = &robot.chain;
    let mut rng = common::rng(51);
    let poses: Vec<(Pose, f64)> = (0..64)
        .map(|_| {
            let q = common::random_q(&mut rng, 7, 3.0);
            (Pose::from_frame(forward_kinematics(chain, &q).tool()), q[TILT_JOINT])
        })
        .collect();
    let degenerate = Pose::from_position_euler(Vector3::new(4.0, 4.0, 2.0), 0.0, 0.0, 0.0);
    let solver = ClosedForm::new(chain).expect("applies");
    let mut solutions = IkSolutions::new();
    // The first degenerate solve grows the family's buffer; later ones reuse it.
    solver.solve_into(&degenerate, 0.0, &mut solutions).expect("reachable");
    let settings = NumericalIkSettings::default();
    let bounds: Vec<JointBounds> =
        poses.iter().map(|(_, tilt)| JointBounds::from_robot(&robot).with_fixed(TILT_JOINT, *tilt)).collect();

    let before = allocations();
    let mut count = 0;
    for ((pose, tilt), bounds) in poses.iter().zip(&bounds) {
        solver.solve_into(pose, *tilt, &mut solutions).expect("reachable");
        count += solutions.solutions().len();
        count += usize::from(numerical_ik(chain, bounds, pose, None, &settings).converged());
    }
    solver.solve_into(&degenerate, 0.0, &mut solutions).expect("reachable");
    count += solutions.solutions().len();
    let after = allocations();
    assert!(count > 64 * 3);
    assert_eq!(after - before, 0, "heap allocations in the IK path");
}

#[test]
fn seam_poses_on_lines_and_arcs_do_not_allocate() {
    let problem = Problem::from_file(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/arc_rounded_corner.toml"))
        .expect("valid");
    let arc = problem.seam.expect("a seam with arcs");
    assert_eq!(arc.arcs().len(), 1);
    let line = Problem::load(Origin::Builtin(DEFAULT_RUN_PROBLEM)).expect("valid").seam.expect("a straight seam");
    for seam in [&arc, &line] {
        let before = allocations();
        let mut sum = Vector3::zeros();
        for k in 0..=seam.step_count() {
            sum += seam.desired_pose(k).position;
        }
        let per_run = allocations() - before;
        assert!(sum.iter().all(|v| v.is_finite()));
        assert_eq!(per_run, 0, "{} allocations over {} seam poses", per_run, seam.step_count() + 1);
    }
}
