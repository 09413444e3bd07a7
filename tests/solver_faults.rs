//! Solver faults: a QP that Clarabel cannot solve, a Ruckig error part-way through smoothing,
//! and a Jacobian that is exactly singular in the middle of a run. Each gives the documented
//! fallback or a typed error naming the step, and `run`'s summary says so.
//!
//! (`tests/controllers.rs` checks the QP fallback step itself against the rate bounds, with
//! every step failing; here the failures come part-way, and the binary's summary is read.)

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::table::Table;
use nalgebra::{DMatrix, DVector, Vector3};
use rp_planner::controller::{
    Controller, ControllerKind, StepInput, StepOutcome, StepOutput, StepStatus, build_controller,
};
use rp_planner::kinematics::{Configuration, JointVector, Pose};
use rp_planner::limits::JointLimitSet;
use rp_planner::controller::SINGULAR_TOLERANCE;
use rp_planner::planner::follow_seam;
use rp_planner::smoothing::{RuckigFailure, SmoothingFailure, SmoothingMethod, SmoothingStep};
use rp_planner::task::Task;
use rp_planner::{Error, JointLimits, Problem, Seam, Smoother, SmootherSettings, TaskMode};

fn problems_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// The shipped problem `shipped` with `extra` appended, written into `dir` as `name` beside
/// copies of the robot files.
fn shipped_with(dir: &Path, shipped: &str, name: &str, extra: &str) -> PathBuf {
    for robot in ["rhino_xr3_positioner.toml", "rhino_xr3_positioner_tight.toml"] {
        std::fs::copy(problems_dir().join(robot), dir.join(robot)).expect("copy robot");
    }
    let text = std::fs::read_to_string(problems_dir().join(shipped)).expect("read shipped problem");
    let path = dir.join(name);
    std::fs::write(&path, format!("{text}\n{extra}\n")).expect("write problem");
    path
}

fn run(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rp-planner")).args(args).current_dir(dir).output().expect("binary runs")
}

/// The lines of `stdout` that belong to controller `name`'s summary.
fn summary_of<'a>(stdout: &'a str, name: &str) -> Vec<&'a str> {
    stdout
        .lines()
        .skip_while(|line| !line.starts_with(&format!("{name}: ")))
        .enumerate()
        .take_while(|(i, line)| *i == 0 || line.starts_with("  "))
        .map(|(_, line)| line)
        .collect()
}

#[test]
fn qp_failures_part_way_fall_back_step_by_step_and_the_summary_names_the_first() {
    // Two active-set iterations (Cholesky solves) are enough for most steps of the tight
    // example and too few for some near its end, where the working set changes by more than
    // one joint: the failures come part-way through, at steps only the CSV says. (Clarabel
    // needs its 4 iterations on every step at the default tolerance, so an iteration limit
    // there fails every step or none.)
    let dir = tempfile::tempdir().expect("temp dir");
    let file = shipped_with(dir.path(), "tight_example1.toml", "few_iterations.toml", "[controller.qp]\nsolver = \"active_set\"\nmax_iterations = 2");
    let output = run(&["run", file.to_str().expect("utf-8"), "--out", "out", "--no-smooth"], dir.path());
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let stdout = String::from_utf8_lossy(&output.stdout);

    let csv = Table::read(&dir.path().join("out").join("qp.csv"));
    let status = csv.column("status");
    let iterations = csv.column("iterations");
    let fallbacks: Vec<usize> =
        (0..csv.rows.len()).filter(|&r| csv.rows[r][status].starts_with("fallback_")).collect();
    let steps = csv.rows.len() - 1;
    assert!(!fallbacks.is_empty() && fallbacks[0] > 0, "fallback steps {fallbacks:?}");
    for &r in &fallbacks {
        assert_eq!(csv.rows[r][status], "fallback_max_iterations", "row {r}");
        assert_eq!(csv.rows[r][iterations], "0", "a fallback step reports no solver iterations");
    }
    let solved = (0..steps).filter(|&r| ["solved", "almost_solved"].contains(&csv.rows[r][status].as_str())).count();
    assert_eq!(solved + fallbacks.len(), steps, "every step is either solved or a fallback");

    // The fallback steps keep every limit (independently of the summary: from the CSV and the
    // problem's limits).
    let problem = Problem::from_file(&file).expect("valid");
    for (j, joint) in problem.robot.joints.iter().enumerate() {
        let l = joint.limits;
        for (k, q) in csv.numbers(&format!("q{}_rad", j + 1)).iter().enumerate() {
            assert!(*q >= l.min && *q <= l.max, "q{} at step {k}", j + 1);
        }
        for &r in &fallbacks {
            let rate = csv.number(r, csv.column(&format!("qd{}_rad_s", j + 1)));
            assert!(rate.abs() <= l.velocity * (1.0 + 1e-12), "qd{} at fallback step {r}", j + 1);
        }
    }

    let summary = summary_of(&stdout, "qp");
    let expected = format!(
        "  QP fallback     {} steps, first at step {} (max_iterations)",
        fallbacks.len(),
        fallbacks[0]
    );
    assert!(summary.iter().any(|line| line.starts_with(&expected)), "expected `{expected}` in\n{stdout}");
    assert!(summary.iter().any(|line| line.starts_with("  status ") && line.contains(&format!("{} fallback", fallbacks.len()))));
}

/// A raw trajectory of two joints at rest for `still` samples, then jumping by `jump` (rad)
/// and staying there.
fn jumping_raw(still: usize, total: usize, jump: f64) -> Vec<JointVector> {
    (0..total)
        .map(|k| {
            let mut q = JointVector::zeros();
            if k >= still {
                q[0] = jump;
                q[1] = -jump;
            }
            q
        })
        .collect()
}

#[test]
fn a_ruckig_error_mid_trajectory_names_its_output_sample() {
    // Tracking aims, from output sample i on, at the raw sample after (i - 1) · period. The raw
    // trajectory below is still until raw sample K = 10 and then jumps by 1e4 rad, which at
    // 1 rad/s takes 1e4 s, beyond Ruckig's 7600 s: Ruckig fails at the first output sample whose
    // target is raw sample K, i = 1 + (K - 1) · raw_period / period = 1 + 9 · 0.04 / 0.004 = 91.
    let (raw_period, period) = (0.04, 0.004);
    let raw = jumping_raw(10, 20, 1e4);
    let limits = vec![JointLimits { min: -1e5, max: 1e5, velocity: 1.0, acceleration: 2.0, jerk: 10.0 }; 2];
    let settings = SmootherSettings { method: SmoothingMethod::Tracking, output_period: period, ..SmootherSettings::default() };
    let smoother = Smoother::new(&limits, settings).expect("valid limits");
    let error = smoother.smooth(&raw, raw_period).expect_err("the jump cannot be tracked");
    match &error {
        Error::Smoothing { step: SmoothingStep::Output(i), reason: SmoothingFailure::Ruckig(RuckigFailure::TrajectoryDuration) } => {
            assert_eq!(*i, 91, "{error}")
        }
        other => panic!("expected Ruckig's duration error at an output sample, got {other}"),
    }
    assert!(error.to_string().starts_with("smoothing, output sample 91: "), "{error}");
    // Everything before the jump is smoothed without complaint.
    let before = smoother.smooth(&raw[..10], raw_period).expect("the still part smooths");
    assert!(before.samples.iter().all(|s| s.q[0] == 0.0 && s.q[1] == 0.0));
}

#[test]
fn a_ruckig_error_in_run_keeps_the_raw_csv_and_the_summary_says_where() {
    // pinv ignores the limits, so the raw trajectory moves at example 1's pace (up to 0.04
    // rad/s); the smoother, tracking it with every joint limited to 1e-4 deg/s, falls behind,
    // and Ruckig fails once the lag would take longer than its 7600 s to make up.
    let dir = tempfile::tempdir().expect("temp dir");
    let limits = "velocity = 1e-4\nacceleration = 1e-3\njerk = 1e-2";
    let text = std::fs::read_to_string(problems_dir().join("paper_example1.toml"))
        .expect("read")
        .replace("velocity = 14.32394487827058     # deg/s = 0.25 rad/s: our choice (the paper names no rate limit)", limits);
    assert!(text.contains(limits), "example 1's [limits] line moved");
    std::fs::copy(problems_dir().join("rhino_xr3_positioner.toml"), dir.path().join("rhino_xr3_positioner.toml")).expect("copy");
    let text = if text.contains("\n[smoothing]\n") {
        text.replace("\n[smoothing]\n", "\n[smoothing]\nmethod = \"tracking\"\n")
    } else {
        format!("{text}\n[smoothing]\nmethod = \"tracking\"\n")
    };
    let file = dir.path().join("lagging.toml");
    std::fs::write(&file, text).expect("write");
    let problem = Problem::from_file(&file).expect("valid");
    let (period, raw_period) = (problem.smoothing.output_period, problem.seam.as_ref().expect("seam").dt());
    // A smoothed CSV from an earlier run must not survive as if it were this run's.
    let out = dir.path().join("out");
    std::fs::create_dir(&out).expect("out");
    std::fs::write(out.join("pinv_smoothed.csv"), "stale").expect("stale file");

    let output = run(&["run", "lagging.toml", "--controller", "pinv", "--out", "out"], dir.path());
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stdout}{stderr}");
    // Limits this slow draw a unit-slip warning each (they look like rad/s written as deg/s),
    // then the one error line.
    let (warnings, errors): (Vec<&str>, Vec<&str>) = stderr.trim_end().lines().partition(|l| l.starts_with("warning: "));
    assert_eq!((warnings.len(), errors.len()), (3, 1), "{stderr}");
    let stderr = errors[0];
    let sample: usize = stderr
        .split("smoothing, output sample ")
        .nth(1)
        .and_then(|rest| rest.split(':').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no output sample in {stderr}"));
    assert!(
        stderr.starts_with("error: lagging.toml: pinv: smoothing, output sample ") && stderr.contains("(code -101)"),
        "{stderr}"
    );

    // The raw CSV is complete; the smoothed one is gone, stale copy included.
    let raw = Table::read(&out.join("pinv.csv"));
    assert_eq!(raw.rows.len(), 401);
    assert!(!out.join("pinv_smoothed.csv").exists());
    let line = format!("  smoothing       FAILED (t = {:.3} s): smoothing, output sample {sample}:", sample as f64 * period);
    assert!(summary_of(&stdout, "pinv").iter().any(|l| l.starts_with(&line)), "expected `{line}` in\n{stdout}");

    // Where Ruckig must fail, from the raw CSV alone: at output sample i the target is the raw
    // sample after (i - 1) · period, and reaching it from where the smoother is takes at
    // least (lag − travel) / v and at most (lag + travel) / v + v/a + a/j for the joint with the
    // largest lag, where travel = v · t bounds how far the smoother itself has moved.
    let (v, a, j) = (1e-4_f64.to_radians(), 1e-3_f64.to_radians(), 1e-2_f64.to_radians());
    let columns: Vec<Vec<f64>> = (1..=7).map(|i| raw.numbers(&format!("q{i}_rad"))).collect();
    let lag = |i: usize| {
        let target = ((i - 1) as f64 * period / raw_period + 1e-9).floor() as usize + 1;
        columns.iter().map(|q| (q[target.min(400)] - q[0]).abs()).fold(0.0, f64::max)
    };
    let travel = |i: usize| v * i as f64 * period;
    let earliest = (1..).find(|&i| (lag(i) + travel(i)) / v + v / a + a / j > 7600.0).expect("some sample");
    let latest = (1..).find(|&i| (lag(i) - travel(i)) / v > 7600.0).expect("some sample");
    assert!(earliest > 1, "the failure is mid-trajectory");
    assert!((earliest..=latest).contains(&sample), "Ruckig failed at {sample}, expected {earliest}..={latest}");
}

/// Holds the start configuration, jumps to `target` so that step `at` begins exactly there,
/// then hands over to a real controller: the way to put a run exactly on a singular
/// configuration part-way, which no seam does in floating point.
struct IntoSingularity {
    inner: Box<dyn Controller>,
    target: JointVector,
    at: usize,
    step: usize,
}

impl Controller for IntoSingularity {
    fn kind(&self) -> ControllerKind {
        self.inner.kind()
    }

    fn step(&mut self, input: &StepInput<'_>) -> StepOutput {
        let k = self.step;
        self.step += 1;
        let rate = match (k + 1).cmp(&self.at) {
            std::cmp::Ordering::Less => JointVector::zeros(),
            std::cmp::Ordering::Equal => (self.target - input.configuration.q()) / input.dt,
            std::cmp::Ordering::Greater => return self.inner.step(input),
        };
        StepOutput { rate, status: StepStatus::exact(), iterations: 0, task_residual: 0.0 }
    }
}

#[test]
fn an_exactly_singular_jacobian_mid_run_is_flagged_and_every_controller_copes() {
    // q = 0 is the paper's singular state 2 exactly (sigma_min = 0 in floating point); the
    // run starts 0.05 rad from it on every joint, is put on it at step 5, and then follows a
    // seam leaving it along -y.
    let problem = Problem::builtin_default().expect("built-in");
    let robot = &problem.robot;
    let singular = JointVector::zeros();
    let tool = Configuration::new(&robot.chain, &singular).tool_pose();
    let away = Pose { position: tool.position - Vector3::new(0.0, 2.0, 0.0), rotation: tool.rotation };
    let seam = Seam::new(&[tool, away], 0.5, 0.04, TaskMode::Pose).expect("valid seam");
    let mut start = JointVector::zeros();
    start.rows_mut(0, 7).fill(0.05);
    let at = 5;
    for kind in ControllerKind::ALL {
        let inner = build_controller(kind, robot, TaskMode::Pose, &problem.controller).expect("controller");
        let mut controller = IntoSingularity { inner, target: singular, at, step: 0 };
        let (trajectory, failure) = follow_seam(robot, &seam, &start, &mut controller, &mut |_| {});
        assert!(failure.is_none(), "runs: {failure:?}");
        let record = trajectory.records[at];
        let status = record.status.expect("a step");

        // Independently of the planner: the Jacobian at the recorded q is singular.
        let configuration = Configuration::new(&robot.chain, &record.q);
        let jacobian = DMatrix::from_fn(6, 7, |r, c| configuration.jacobian()[(r, c)]);
        let svd = jacobian.clone().svd(true, false);
        let (smallest, index) = (0..6).map(|i| (svd.singular_values[i], i)).fold((f64::INFINITY, 0), |m, x| if x.0 < m.0 { x } else { m });
        assert!(smallest <= SINGULAR_TOLERANCE * svd.singular_values.max(), "{kind}: sigma_min {smallest}");
        assert!(status.singular, "{kind}: step {at} not flagged: {status}");
        assert!(!trajectory.records[at - 1].status.expect("a step").singular, "{kind}: the start is regular");
        assert!(record.rate.iter().all(|r| r.is_finite()), "{kind}");

        // pinv and projection drop the lost direction: what they leave of the task velocity is
        // its component along the left singular vector of the zero singular value.
        let desired = seam.desired_pose(at + 1);
        let task = Task::new(TaskMode::Pose, &configuration, &desired);
        let v = DVector::from_iterator(6, (task.error / 0.04).iter().copied());
        let lost = svd.u.as_ref().expect("U").column(index).dot(&v).abs();
        match kind {
            ControllerKind::Pinv | ControllerKind::Projection => {
                assert_eq!(status.outcome, StepOutcome::Exact);
                let achieved = &jacobian * DVector::from_iterator(7, record.rate.iter().take(7).copied());
                let residual = (&v - achieved).norm();
                common::assert_close(residual, lost, 1e-7, &format!("{kind}: residual"));
                common::assert_close(record.task_residual, lost, 1e-7, &format!("{kind}: reported residual"));
            }
            ControllerKind::Qp => {
                // The damping keeps the program strictly convex: solved, within the bounds.
                assert!(matches!(status.outcome, StepOutcome::Solved | StepOutcome::AlmostSolved), "{status}");
                let bounds = JointLimitSet::new(robot, &problem.controller.qp.damper()).rate_bounds(&record.q, None, 0.04);
                for i in 0..7 {
                    assert!(record.rate[i] >= bounds.lower[i] - 1e-12 && record.rate[i] <= bounds.upper[i] + 1e-12);
                }
            }
            ControllerKind::Global => unreachable!("ControllerKind::ALL lists the step-by-step controllers"),
        }
        // The run leaves the singularity: the one singular step is the only one flagged.
        let flagged: Vec<usize> =
            trajectory.records.iter().filter(|r| r.status.is_some_and(|s| s.singular)).map(|r| r.step).collect();
        assert_eq!(flagged, vec![at], "{kind}");
    }
}

#[test]
fn a_singular_start_runs_only_when_allowed_and_the_summary_says_so() {
    // The start of `tests/bad_inputs/run_start_singular.toml`, q = 0, allowed this time.
    let dir = tempfile::tempdir().expect("temp dir");
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs/run_start_singular.toml");
    let text = std::fs::read_to_string(case).expect("read case");
    std::fs::copy(problems_dir().join("rhino_xr3_positioner.toml"), dir.path().join("rhino_xr3_positioner.toml")).expect("copy");
    let allowed = text.replace("joints = [0, 0, 0, 0, 0, 0, 0]", "joints = [0, 0, 0, 0, 0, 0, 0]\nallow_singular = true");
    assert_ne!(allowed, text);
    std::fs::write(dir.path().join("allowed.toml"), allowed).expect("write");
    let output = run(&["run", "allowed.toml", "--controller", "all", "--out", "out", "--no-smooth"], dir.path());
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    for kind in ControllerKind::ALL {
        let csv = Table::read(&dir.path().join("out").join(format!("{kind}.csv")));
        let status = &csv.rows[0][csv.column("status")];
        assert!(status.ends_with("+singular"), "{kind}: step 0 is `{status}`");
        assert!(!csv.rows[1][csv.column("status")].contains("singular"), "{kind}: the run leaves it");
        let sigma_min = csv.number(0, csv.column("sigma_min"));
        let line = format!("  singular        1 step with a singular Jacobian (sigma_min <= 1e-10 sigma_max), first at step 0 (sigma_min {sigma_min:.3e})");
        assert!(summary_of(&stdout, kind.name()).iter().any(|l| l.starts_with(&line)), "expected `{line}` in\n{stdout}");
    }
}
