//! Randomized problems: random chains (6–10 DH rows, some prismatic, random limits), random
//! seams reachable by construction, random controller and smoothing settings, each written as a
//! problem file and read back through the validator like any other.
//!
//! The seam of a problem is built from configurations: a random regular configuration within the
//! limits gives the first point (its tool pose), and each further point is the tool pose of a
//! nearby regular configuration, so every waypoint is reachable and the straight segments
//! between them stay close to reachable ones. The travel time gives every joint at least three
//! times the time its rate limit needs for the joint-space path.
//!
//! Properties, for every problem and every controller (through the library; a few problems
//! also through the binary):
//!
//! - nothing panics, and every failure is a typed error on one line naming the file;
//! - no CSV (raw or smoothed) holds NaN or inf (checked on the bytes written, parsed back);
//! - the `qp` controller never violates a position or rate limit (beyond
//!   [`LIMIT_TOLERANCE`] of the limit, at least of 1, the tolerance the summary uses);
//! - the smoothed trajectory never violates a velocity, acceleration or jerk limit, judged by
//!   finite differences of the written positions: by the mean-value theorem a difference
//!   quotient of order k is a weighted mean of the k-th derivative, so it is bounded by the
//!   limit (tolerance: 1e-6 of the limit plus the round-off `2^k · 4ε · max|q| / T^k`);
//! - every step's status is reported: one row per step, statuses from the documented
//!   vocabulary, the last row `end`;
//! - a run is reproducible bit for bit: run twice, the CSV bytes are identical except the
//!   wall-clock column `solve_us`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::table::Table;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rp_planner::kinematics::{Configuration, DhRow, JointKind, JointVector};
use rp_planner::pipeline::{RunOptions, run_controller};
use rp_planner::trajectory::{SmoothedRun, Trajectory};
use rp_planner::smoothing::write_smoothed_csv;
use rp_planner::report::LIMIT_TOLERANCE;
use rp_planner::{Chain, ControllerKind, Error, Origin, Problem};

/// Problems per test function; the two functions run in parallel.
const PROBLEMS_PER_HALF: u64 = 500;
/// Problems also run through the binary.
const BINARY_PROBLEMS: u64 = 6;

/// One joint as generated: the DH row in file units (deg, length unit) and its limits.
#[derive(Debug, Clone, Copy)]
struct JointDraw {
    kind: JointKind,
    a: f64,
    alpha_deg: f64,
    d: f64,
    theta_offset_deg: f64,
    min: f64,
    max: f64,
    velocity: f64,
    acceleration: f64,
    jerk: f64,
}

impl JointDraw {
    fn random(rng: &mut ChaCha8Rng) -> Self {
        let kind = if rng.random_bool(0.25) { JointKind::Prismatic } else { JointKind::Revolute };
        // Twists from the common right angles as often as from anywhere, so that parallel and
        // perpendicular axes (the usual industrial geometry) come up.
        let alpha_deg = if rng.random_bool(0.5) {
            [0.0, 90.0, -90.0, 180.0][rng.random_range(0..4)]
        } else {
            rng.random_range(-180.0..180.0)
        };
        let (min, max, velocity) = match kind {
            JointKind::Revolute => {
                let centre = rng.random_range(-60.0..60.0);
                let half = rng.random_range(60.0..200.0);
                (centre - half, centre + half, rng.random_range(20.0..120.0))
            }
            JointKind::Prismatic => {
                (rng.random_range(-0.6..-0.1), rng.random_range(0.1..0.6), rng.random_range(0.1..0.5))
            }
        };
        Self {
            kind,
            a: rng.random_range(-1.0..1.0),
            alpha_deg,
            d: rng.random_range(-1.0..1.0),
            theta_offset_deg: rng.random_range(-180.0..180.0),
            min,
            max,
            velocity,
            acceleration: velocity * rng.random_range(2.0..8.0),
            jerk: velocity * rng.random_range(20.0..100.0),
        }
    }

    /// Degrees to rad for revolute joints, exactly as the validator converts them.
    fn to_internal(self, value: f64) -> f64 {
        match self.kind {
            JointKind::Revolute => value.to_radians(),
            JointKind::Prismatic => value,
        }
    }

    fn row(&self) -> DhRow {
        DhRow {
            a: self.a,
            alpha: self.alpha_deg.to_radians(),
            d: self.d,
            theta_offset: self.theta_offset_deg.to_radians(),
            kind: self.kind,
        }
    }
}

/// A generated problem: its file name and text.
struct RandomProblem {
    name: String,
    text: String,
}

/// Smallest σ_min/σ_max of a configuration used for the seam: well away from singularities.
const REGULARITY: f64 = 0.02;

/// Joint values (file units) drawn inside the limits, `margin` (a fraction of the range) from
/// each end.
fn draw_within(rng: &mut ChaCha8Rng, joints: &[JointDraw], margin: f64) -> Vec<f64> {
    joints
        .iter()
        .map(|j| {
            let inset = margin * (j.max - j.min);
            rng.random_range(j.min + inset..j.max - inset)
        })
        .collect()
}

fn internal(joints: &[JointDraw], values: &[f64]) -> JointVector {
    let mut q = JointVector::zeros();
    for (i, (joint, &value)) in joints.iter().zip(values).enumerate() {
        q[i] = joint.to_internal(value);
    }
    q
}

fn regular(chain: &Chain, q: &JointVector) -> bool {
    let values = Configuration::new(chain, q).singular_values();
    values.smallest() >= REGULARITY * values.largest()
}

/// A number as TOML reads it back exactly (Rust's shortest round-trip form).
fn number(value: f64) -> String {
    let text = format!("{value:?}");
    if text.contains('.') || text.contains('e') || text.contains("inf") || text.contains("NaN") {
        text
    } else {
        format!("{text}.0")
    }
}

fn list(values: &[f64]) -> String {
    format!("[{}]", values.iter().map(|&v| number(v)).collect::<Vec<_>>().join(", "))
}

/// The problem of `seed`, or `None` when the drawn chain has no regular configuration near the
/// drawn ones (the caller then tries the next seed).
fn random_problem(seed: u64) -> Option<RandomProblem> {
    let mut rng = common::rng(seed);
    let dof = rng.random_range(6..=10);
    let joints: Vec<JointDraw> = (0..dof).map(|_| JointDraw::random(&mut rng)).collect();
    let rows: Vec<DhRow> = joints.iter().map(JointDraw::row).collect();
    let chain = Chain::new(&rows).expect("6 to 10 rows");

    let start = (0..20).map(|_| draw_within(&mut rng, &joints, 0.15)).find(|v| regular(&chain, &internal(&joints, v)))?;
    let mut configurations = vec![start];
    let waypoints = rng.random_range(2..=4);
    while configurations.len() < waypoints {
        let previous = configurations.last().expect("start").clone();
        let next = (0..20).map(|_| {
            joints
                .iter()
                .zip(&previous)
                .map(|(j, &v)| {
                    let step = match j.kind {
                        JointKind::Revolute => rng.random_range(-8.0..8.0),
                        JointKind::Prismatic => rng.random_range(-0.05..0.05),
                    };
                    let inset = 0.1 * (j.max - j.min);
                    (v + step).clamp(j.min + inset, j.max - inset)
                })
                .collect::<Vec<f64>>()
        });
        let next = next
            .into_iter()
            .find(|v| {
                let (a, b) = (internal(&joints, &previous), internal(&joints, v));
                let moved = (Configuration::new(&chain, &a).tool_pose().position
                    - Configuration::new(&chain, &b).tool_pose().position)
                    .norm();
                regular(&chain, &b) && moved > 1e-3
            })?;
        configurations.push(next);
    }
    let poses: Vec<[f64; 6]> = configurations
        .iter()
        .map(|v| {
            let pose = Configuration::new(&chain, &internal(&joints, v)).tool_pose();
            let [alpha, beta, gamma] = pose.euler_zyx();
            let p = pose.position;
            [p.x, p.y, p.z, alpha.to_degrees(), beta.to_degrees(), gamma.to_degrees()]
        })
        .collect();
    let length: f64 = poses
        .windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt())
        .sum();
    // Three times the time the joint-space path needs at the rate limits, at least 0.5 s.
    let needed = joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let travel: f64 = configurations.windows(2).map(|w| (w[1][j] - w[0][j]).abs()).sum();
            travel / joint.velocity
        })
        .fold(0.0, f64::max);
    let duration = (3.0 * needed).max(0.5);
    let steps = rng.random_range(15..=40) as f64;
    let dt = duration / steps;
    let speed = length / duration;

    let name = format!("random_{seed}.toml");
    let mut text = format!("# Random problem, seed {seed}.\n[robot]\nname = \"random {seed}\"\nlength_unit = \"m\"\n\n");
    for (i, j) in joints.iter().enumerate() {
        let kind = match j.kind {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        };
        text += &format!(
            "[[robot.joints]]\nname = \"j{}\"\nkind = \"{kind}\"\npositioner = {}\na = {}\nalpha = {}\nd = {}\ntheta_offset = {}\nlimits = {{ min = {}, max = {}, velocity = {}, acceleration = {}, jerk = {} }}\n\n",
            i + 1,
            i < 2,
            number(j.a),
            number(j.alpha_deg),
            number(j.d),
            number(j.theta_offset_deg),
            number(j.min),
            number(j.max),
            number(j.velocity),
            number(j.acceleration),
            number(j.jerk),
        );
    }
    text += &format!("[start]\njoints = {}\n\n", list(&configurations[0]));
    let points: Vec<String> = poses.iter().map(|p| list(p)).collect();
    let task = if rng.random_bool(0.2) { "torch_axis" } else { "pose" };
    text += &format!(
        "[seam]\npoints = [{}]\nspeed = {}\ndt = {}\ntask = \"{task}\"\n\n",
        points.join(", "),
        number(speed),
        number(dt)
    );
    text += &random_settings(&mut rng);
    Some(RandomProblem { name, text })
}

/// `[controller]` and `[smoothing]` with every setting drawn from its valid range.
fn random_settings(rng: &mut ChaCha8Rng) -> String {
    let log_uniform = |rng: &mut ChaCha8Rng, low: f64, high: f64| 10f64.powf(rng.random_range(low..high));
    let mut text = format!(
        "[controller]\npseudo_inverse_cutoff = {}\n\n",
        number(log_uniform(rng, -12.0, -6.0))
    );
    if rng.random_bool(0.5) {
        text += &format!("[controller.projection]\ngain_cap = {}\n\n", number(log_uniform(rng, -4.0, 0.0)));
    }
    let safety = rng.random_range(0.1..2.0);
    let manipulability_gain = if rng.random_bool(0.3) { 0.0 } else { log_uniform(rng, -7.0, -4.0) };
    text += &format!(
        "[controller.qp]\ntracking_weight = {}\nmanipulability_gain = {}\ndamping = {}\ninfluence_distance_deg = {}\nsafety_distance_deg = {}\nacceleration_limits = {}\nmax_iterations = {}\ntolerance = {}\niterative_refinement = {}\n\n",
        number(log_uniform(rng, 3.0, 5.0)),
        number(manipulability_gain),
        number(log_uniform(rng, -4.0, -2.0)),
        number(safety + rng.random_range(3.0..20.0)),
        number(safety),
        rng.random_bool(0.3),
        rng.random_range(20..=100),
        number(log_uniform(rng, -9.0, -7.0)),
        rng.random_bool(0.3),
    );
    let method = if rng.random_bool(0.5) { "time_scaling" } else { "tracking" };
    let period = [0.002, 0.004, 0.008, 0.01][rng.random_range(0..4)];
    // Drawn after the older settings, so that those keep their values for every seed.
    let solver = if rng.random_bool(0.5) { "active_set" } else { "clarabel" };
    text += &format!(
        "solver = \"{solver}\"\nrate_change_weight = {}\nfeed_forward = {}\nmax_step_deg = {}\n\n",
        number(if rng.random_bool(0.2) { 0.0 } else { log_uniform(rng, -3.0, -1.0) }),
        rng.random_bool(0.8),
        number(log_uniform(rng, -0.5, 1.0)),
    );
    text + &format!("[smoothing]\nmethod = \"{method}\"\noutput_period = {}\n", number(period))
}

/// The written CSVs of one controller's run.
struct Written {
    raw: Vec<u8>,
    smoothed: Option<Vec<u8>>,
}

/// One controller's run, smoothed: the raw trajectory and what became of smoothing it.
struct PlannedRun {
    trajectory: Trajectory,
    smoothing: SmoothingOutcome,
}

enum SmoothingOutcome {
    Smoothed(SmoothedRun),
    Failed(Error),
}

/// Plans and smooths through the pipeline's one entry point: a run that fails part-way is an
/// error, a smoothing failure an outcome beside the raw trajectory.
fn plan_and_smooth(problem: &Problem, kind: ControllerKind) -> Result<PlannedRun, Error> {
    let outcome = run_controller(&problem.run_problem()?, kind, RunOptions::SMOOTHED, &mut |_| {})?;
    let smoothing = match (outcome.run.failure, outcome.error, outcome.run.smoothed) {
        (Some(_), Some(error), _) => return Err(error),
        (_, Some(error), _) => SmoothingOutcome::Failed(error),
        (_, None, Some(smoothed)) => SmoothingOutcome::Smoothed(smoothed),
        (_, None, None) => unreachable!("a complete, smoothed run has its smoothed trajectory"),
    };
    Ok(PlannedRun { trajectory: outcome.run.trajectory, smoothing })
}

fn write(problem: &Problem, run: &PlannedRun) -> Written {
    let mut raw = Vec::new();
    run.trajectory.write_csv(&problem.robot, &mut raw).expect("a planned trajectory is finite");
    let smoothed = match &run.smoothing {
        SmoothingOutcome::Smoothed(s) => {
            let mut bytes = Vec::new();
            write_smoothed_csv(&mut bytes, &s.trajectory, &s.metrics.seam_deviation, problem.robot.length_unit)
                .expect("a smoothed trajectory is finite");
            Some(bytes)
        }
        _ => None,
    };
    Written { raw, smoothed }
}

fn is_documented_status(status: &str) -> bool {
    let mut parts = status.split('+');
    let outcome = parts.next().unwrap_or("");
    let known_outcome = ["exact", "solved", "almost_solved"].contains(&outcome)
        || outcome.strip_prefix("fallback_").is_some_and(|f| !f.is_empty() && f.chars().all(|c| c.is_ascii_lowercase() || c == '_'));
    known_outcome && parts.all(|flag| ["acceleration_relaxed", "task_exceeds_rate_limit", "singular"].contains(&flag))
}

/// The raw CSV: finite numbers, one row per step with a documented status, and for the QP no
/// limit beyond the summary's tolerance.
fn check_raw(problem: &Problem, kind: ControllerKind, csv: &Table) -> Result<(), String> {
    let robot = &problem.robot;
    let n = robot.dof();
    let status = csv.column("status");
    csv.assert_finite((1..status).chain([csv.header.len() - 1]), "raw CSV")?;
    let steps = problem.seam.as_ref().expect("seam").step_count();
    if csv.rows.len() != steps + 1 {
        return Err(format!("{} rows for {steps} steps", csv.rows.len()));
    }
    for (k, row) in csv.rows.iter().enumerate() {
        if row[0] != k.to_string() {
            return Err(format!("row {k} is step {}", row[0]));
        }
        let documented = if k == steps { row[status] == "end" } else { is_documented_status(&row[status]) };
        if !documented {
            return Err(format!("step {k}: status `{}`", row[status]));
        }
    }
    if kind == ControllerKind::Qp {
        let allowance = |limit: f64| LIMIT_TOLERANCE * limit.abs().max(1.0);
        for (j, joint) in robot.joints.iter().enumerate() {
            let l = joint.limits;
            for k in 0..csv.rows.len() {
                let q = csv.number(k, 2 + j);
                let rate = csv.number(k, 2 + n + j);
                if q < l.min - allowance(l.min) || q > l.max + allowance(l.max) {
                    return Err(format!("qp: q{} = {q} outside [{}, {}] at step {k}", j + 1, l.min, l.max));
                }
                if rate.abs() > l.velocity + allowance(l.velocity) {
                    return Err(format!("qp: qd{} = {rate} beyond {} at step {k}", j + 1, l.velocity));
                }
            }
        }
    }
    Ok(())
}

/// The smoothed CSV: finite numbers, and difference quotients of the positions within the
/// velocity, acceleration and jerk limits. Returns the largest quotient as a fraction of its
/// limit, per order.
fn check_smoothed(problem: &Problem, csv: &Table) -> Result<[f64; 3], String> {
    csv.assert_finite(0..csv.header.len(), "smoothed CSV")?;
    let period = problem.smoothing.output_period;
    let mut peaks = [0.0_f64; 3];
    for (j, joint) in problem.robot.joints.iter().enumerate() {
        let q: Vec<f64> = (0..csv.rows.len()).map(|r| csv.number(r, 1 + j)).collect();
        let largest = q.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1.0);
        let l = joint.limits;
        let mut differences = q.clone();
        for (order, limit) in [l.velocity, l.acceleration, l.jerk].into_iter().enumerate() {
            differences = differences.windows(2).map(|w| w[1] - w[0]).collect();
            let scale = period.powi(order as i32 + 1);
            let rounding = 2f64.powi(order as i32 + 1) * 4.0 * f64::EPSILON * largest / scale;
            for (i, d) in differences.iter().enumerate() {
                let quotient = d.abs() / scale;
                peaks[order] = peaks[order].max(quotient / limit);
                if quotient > limit * (1.0 + 1e-6) + rounding {
                    return Err(format!(
                        "smoothed q{}: difference quotient of order {} = {quotient} beyond {limit} at sample {i}",
                        j + 1,
                        order + 1
                    ));
                }
            }
        }
    }
    Ok(peaks)
}

/// What happened over a batch of problems.
#[derive(Debug, Default)]
struct Tally {
    problems: usize,
    skipped_seeds: usize,
    runs: usize,
    planning_errors: Vec<String>,
    peaks: [f64; 3],
    /// Largest active-set vs Clarabel rate difference over the rate limit, any step.
    worst_solver_difference: f64,
    /// QP steps compared, those where Clarabel failed at the reference tolerance, and each
    /// problem's largest difference.
    solver_steps: usize,
    reference_failed: usize,
    solver_differences: Vec<f64>,
    /// Steps beyond 1e-6 (agreeing within Clarabel's certified error), and the range of the
    /// condition numbers of the worst step of the problems that have such steps.
    steps_beyond: usize,
    worst_condition_beyond: f64,
    best_condition_beyond: f64,
}

/// An error must be one line naming the file.
fn check_error(error: &Error, name: &str) -> Result<String, String> {
    let message = error.to_string();
    if message.contains('\n') || !message.contains(name) {
        return Err(format!("badly formed error: {message:?}"));
    }
    Ok(message)
}

fn check_problem(generated: &RandomProblem, tally: &mut Tally) -> Result<(), String> {
    let origin = Origin::File(PathBuf::from(&generated.name));
    let problem = Problem::from_text(&generated.text, origin).map_err(|e| format!("invalid: {e}"))?;
    for kind in ControllerKind::ALL {
        tally.runs += 1;
        let run = match plan_and_smooth(&problem, kind) {
            Ok(run) => run,
            Err(error) => {
                // The only way a reachable seam may fail to plan: the controller could not
                // follow it within the tracking bounds (rate limits, the velocity damper, a
                // projection step too large for its linearisation), a typed error naming the step.
                let off_seam = matches!(&error, Error::Run { error, .. } if matches!(**error, Error::OffSeam(_)));
                let message = check_error(&error, &generated.name)?;
                if !off_seam {
                    return Err(format!("{kind}: {message}"));
                }
                tally.planning_errors.push(message);
                continue;
            }
        };
        if let SmoothingOutcome::Failed(error) = &run.smoothing {
            return Err(format!("{kind}: smoothing failed: {}", check_error(error, &generated.name)?));
        }
        let written = write(&problem, &run);
        let raw = Table::parse(&written.raw);
        check_raw(&problem, kind, &raw).map_err(|e| format!("{kind}: {e}"))?;
        if let Some(smoothed) = &written.smoothed {
            let peaks = check_smoothed(&problem, &Table::parse(smoothed)).map_err(|e| format!("{kind}: {e}"))?;
            for (total, peak) in tally.peaks.iter_mut().zip(peaks) {
                *total = total.max(peak);
            }
        }
        if kind == ControllerKind::Qp {
            let agreement = common::solvers::compare_solvers(&problem).map_err(|e| format!("solvers: {e}"))?;
            // The active set is exact on every step, never worse than Clarabel, and gives
            // Clarabel's rates: within 1e-6 of the rate limits, or within the error Clarabel
            // certifies where its Hessian is too ill-conditioned for that (common::solvers).
            if agreement.worst_kkt > 1e-9
                || agreement.worst_objective_excess > 1e-12
                || agreement.worst_over_allowed > 1.0
                || agreement.reference_failed > 0
            {
                return Err(format!("active set and Clarabel disagree: {agreement:?}"));
            }
            tally.worst_solver_difference = tally.worst_solver_difference.max(agreement.worst);
            tally.solver_steps += agreement.steps;
            tally.reference_failed += agreement.reference_failed;
            tally.steps_beyond += agreement.steps_beyond_1e6;
            if agreement.worst > 1e-6 {
                tally.worst_condition_beyond = tally.worst_condition_beyond.max(agreement.worst_condition);
                tally.best_condition_beyond = tally.best_condition_beyond.min(agreement.worst_condition);
            }
            tally.solver_differences.push(agreement.worst);
        }
        let again = plan_and_smooth(&problem, kind).map_err(|e| format!("{kind}: second run failed: {e}"))?;
        let again = write(&problem, &again);
        if Table::parse(&again.raw).without("solve_us") != raw.without("solve_us") || again.smoothed != written.smoothed {
            return Err(format!("{kind}: a second run wrote different CSV bytes"));
        }
    }
    tally.problems += 1;
    Ok(())
}

/// Writes a failing problem to `target/tmp/random_problems/` so that it can be rerun with the
/// binary; says where.
fn keep(generated: &RandomProblem) -> String {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("random_problems");
    let path = dir.join(&generated.name);
    match std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, &generated.text)) {
        Ok(()) => format!("kept as {}", path.display()),
        Err(error) => format!("could not keep it: {error}"),
    }
}

/// Runs problems from seeds `first..` until `count` valid ones have been checked.
fn run_batch(first: u64, count: u64) {
    let started = std::time::Instant::now();
    let mut tally = Tally { best_condition_beyond: f64::INFINITY, ..Tally::default() };
    let mut failures = Vec::new();
    let mut seed = first;
    while (tally.problems + failures.len()) < count as usize {
        let Some(generated) = random_problem(seed) else {
            tally.skipped_seeds += 1;
            seed += 1;
            continue;
        };
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check_problem(&generated, &mut tally)));
        match outcome {
            Ok(Ok(())) => {}
            Ok(Err(failure)) => failures.push(format!("seed {seed}: {failure}; {}", keep(&generated))),
            Err(_) => failures.push(format!("seed {seed}: panicked; {}", keep(&generated))),
        }
        seed += 1;
    }
    println!(
        "seeds {first}..{seed}: {} problems ({} seeds without a regular chain skipped), {} controller runs in {:.1} s; \
         {} runs off the seam; smoothed peaks of the limits: velocity {:.3}, acceleration {:.3}, jerk {:.3}; \
         QP solvers: {} steps, Clarabel failed on {}, rates differ by at most {:.1e} of the rate limits, within 1e-6 on {} of {} problems; \
         {} steps beyond 1e-6 but within Clarabel's certified error (worst-step Hessian condition {:.1e} to {:.1e})",
        tally.problems,
        tally.skipped_seeds,
        tally.runs,
        started.elapsed().as_secs_f64(),
        tally.planning_errors.len(),
        tally.peaks[0],
        tally.peaks[1],
        tally.peaks[2],
        tally.solver_steps,
        tally.reference_failed,
        tally.worst_solver_difference,
        tally.solver_differences.iter().filter(|&&d| d <= 1e-6).count(),
        tally.solver_differences.len(),
        tally.steps_beyond,
        tally.best_condition_beyond,
        tally.worst_condition_beyond,
    );
    for message in tally.planning_errors.iter().take(5) {
        println!("  {message}");
    }
    assert!(failures.is_empty(), "{} of {count} problems failed:\n{}", failures.len(), failures.join("\n"));
    // Most runs must get through, or the properties above would be checked on too few.
    assert!(
        tally.planning_errors.len() * 20 <= tally.runs,
        "{} of {} runs left the seam",
        tally.planning_errors.len(),
        tally.runs
    );
}

/// The raw and smoothed CSVs of a `run --controller all` into `out`, by controller.
fn run_binary(file: &Path, out: &Path) -> Vec<(ControllerKind, Vec<u8>, Vec<u8>)> {
    let output = Command::new(env!("CARGO_BIN_EXE_rp-planner"))
        .args(["run", file.to_str().expect("utf-8"), "--controller", "all", "--out", out.to_str().expect("utf-8")])
        .output()
        .expect("binary runs");
    assert!(output.status.success(), "{}: {}", file.display(), String::from_utf8_lossy(&output.stderr));
    let stdout = String::from_utf8_lossy(&output.stdout);
    ControllerKind::ALL
        .iter()
        .map(|&kind| {
            assert!(stdout.contains(&format!("{kind}: ")) && stdout.contains("  status  "), "{stdout}");
            let read = |name: String| std::fs::read(out.join(name)).expect("CSV written");
            (kind, read(format!("{kind}.csv")), read(format!("{kind}_smoothed.csv")))
        })
        .collect()
}

/// The same properties on a few problems run through the binary, from problem files on disk.
#[test]
fn random_problems_through_the_binary() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut checked = 0;
    for seed in 2_000_001.. {
        if checked == BINARY_PROBLEMS {
            break;
        }
        let Some(generated) = random_problem(seed) else { continue };
        let file = dir.path().join(&generated.name);
        std::fs::write(&file, &generated.text).expect("write");
        let problem = Problem::from_file(&file).expect("a generated problem is valid");
        // Keep to problems that every controller follows; the others are covered above.
        if ControllerKind::ALL.iter().any(|&kind| rp_planner::plan(&problem, kind).is_err()) {
            continue;
        }
        let first = run_binary(&file, &dir.path().join(format!("out_{seed}_a")));
        let second = run_binary(&file, &dir.path().join(format!("out_{seed}_b")));
        for ((kind, raw, smoothed), (_, raw_again, smoothed_again)) in first.iter().zip(&second) {
            let raw = Table::parse(raw);
            check_raw(&problem, *kind, &raw).unwrap_or_else(|e| panic!("seed {seed} {kind}: {e}"));
            check_smoothed(&problem, &Table::parse(smoothed)).unwrap_or_else(|e| panic!("seed {seed} {kind}: {e}"));
            assert_eq!(raw.without("solve_us"), Table::parse(raw_again).without("solve_us"), "seed {seed} {kind}");
            assert_eq!(smoothed, smoothed_again, "seed {seed} {kind}");
        }
        checked += 1;
    }
}

/// Problems the suite once failed, kept under `tests/regressions/` with every property checked.
#[test]
fn regression_problems_keep_every_property() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("regressions");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/regressions")
        .map(|entry| entry.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    assert!(!paths.is_empty());
    let mut tally = Tally::default();
    for path in &paths {
        let generated = RandomProblem {
            name: path.file_name().expect("name").to_string_lossy().into_owned(),
            text: std::fs::read_to_string(path).expect("read"),
        };
        check_problem(&generated, &mut tally).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
    assert!(tally.planning_errors.is_empty(), "{:?}", tally.planning_errors);
}

#[test]
fn random_problems_first_half() {
    run_batch(1, PROBLEMS_PER_HALF);
}

#[test]
fn random_problems_second_half() {
    run_batch(1_000_001, PROBLEMS_PER_HALF);
}
