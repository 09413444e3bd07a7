//! The global programme's bracket on the best achievable min w: it contains what every
//! controller measures from the same start, it narrows as the grid halves, and on a short seam
//! its lower bound equals an exhaustive enumeration of the grid paths (samples recomputed here
//! from the closed form, independently of the programme's layers).

mod common;

use common::{shipped};

use std::f64::consts::TAU;
use std::path::PathBuf;

use rp_planner::controller::ControllerKind;
use rp_planner::global::programme::{StartSamples, solve_grid};
use rp_planner::global::layer::Sampler;
use rp_planner::global::{BoundSettings, BoundStart, best_possible};
use rp_planner::ik::{ClosedForm, IkSolutions, TILT_JOINT};
use rp_planner::problem::Origin;
use rp_planner::{Problem, plan};

/// A problem from `text`, as if it were a file in `problems/` (for `robot_file`).
fn problem_from_text(text: &str) -> Problem {
    let origin = Origin::File(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/test.toml"));
    Problem::from_text(text, origin).expect("test problem is valid")
}

/// Example 2 with the seam cut to `y_end` (in) and the start rule `start`.
fn example2_with(y_end: f64, start: &str) -> Problem {
    problem_from_text(&format!(
        r#"robot_file = "rhino_xr3_positioner.toml"
[limits]
velocity = 14.32394487827058
[start]
{start}
[seam]
points = [[4.0, 4.0, 2.0, 0.0, -45.0, 0.0], [4.0, {y_end}, 2.0, 0.0, -45.0, 0.0]]
speed = 0.5
dt = 0.04
task = "pose"
"#
    ))
}

/// Settings that run exactly the grids from `coarsest` to `finest` (deg).
fn grids(coarsest: f64, finest: f64) -> BoundSettings {
    BoundSettings { initial_grid_deg: coarsest, finest_grid_deg: finest, tolerance: 1e-12, time_budget_s: 1e6, memory_budget_mb: 1e6 }
}

/// The smallest manipulability of `kind`'s run on `problem`.
fn measured_min_w(problem: &Problem, kind: ControllerKind) -> f64 {
    let trajectory = plan(problem, kind).expect("the run succeeds");
    trajectory.records.iter().map(|r| r.manipulability).fold(f64::INFINITY, f64::min)
}

/// A controller's configuration is off the seam by its tracking error (about 1e-4 in), so its
/// w may exceed the on-seam optimum by that much times |∇w|: allow 1e-5 relative.
const OFF_SEAM_ALLOWANCE: f64 = 1e-5;

#[test]
fn the_bracket_contains_every_controllers_min_w_from_the_same_start() {
    // Example 1 from its given start (the paper's pinv collapse), example 2 from its start
    // tilt (the controllers take one branch, the bound any), and example 2 from any tilt.
    let cases = [
        shipped("paper_example1.toml"),
        shipped("paper_example2.toml"),
        example2_with(-4.0, "tilt = \"any\"\nchoose = \"max_manipulability\""),
    ];
    for problem in &cases {
        let report = best_possible(&problem.run_problem().expect("run problem"), None, &grids(0.5, 0.5)).expect("bound");
        assert!(report.lower <= report.upper, "{}: lower {} above upper {}", problem.origin.display_name(), report.lower, report.upper);
        for kind in [ControllerKind::Pinv, ControllerKind::Projection, ControllerKind::Qp] {
            let measured = measured_min_w(problem, kind);
            assert!(
                measured <= report.upper * (1.0 + OFF_SEAM_ALLOWANCE),
                "{} {kind}: min w {measured} above the bound's upper {}",
                problem.origin.display_name(),
                report.upper
            );
        }
        // The bound's own path is feasible: its min w is what it says.
        let path_min = report.path.nodes.iter().map(|n| n.w).fold(f64::INFINITY, f64::min);
        assert_eq!(path_min, report.lower);
    }
}

#[test]
fn the_bracket_narrows_as_the_grid_halves() {
    // Example 2's first 2 in (100 steps) hold its bottleneck (step 31 on the whole seam).
    let problem = example2_with(2.0, "tilt = -45.0\nchoose = \"max_manipulability\"");
    let report = best_possible(&problem.run_problem().expect("run problem"), None, &grids(0.5, 0.125)).expect("bound");
    let gaps: Vec<f64> = report.grids.iter().map(|g| g.upper_programme.min(g.upper_worst_step) - g.lower).collect();
    assert_eq!(gaps.len(), 3);
    for (pair, grid) in gaps.windows(2).zip(&report.grids[1..]) {
        assert!(pair[1] < 0.75 * pair[0], "grid {} deg: gap {} did not shrink from {}", grid.grid_deg, pair[1], pair[0]);
    }
    for pair in report.grids.windows(2) {
        // A finer grid contains the coarser one's paths.
        assert!(pair[1].lower >= pair[0].lower, "lower fell from {} to {}", pair[0].lower, pair[1].lower);
    }
}

/// One grid sample recomputed for the brute force: joints (rad) and w.
#[derive(Clone, Copy)]
struct Point {
    q: [f64; 7],
    w: f64,
}

/// Every closed-form solution of step `k`'s pose at the grid tilts (every `step` rad within
/// the tilt limits, or only `fixed`), shifted into the limits of joints narrower than a turn.
fn points(problem: &Problem, k: usize, step: f64, fixed: Option<f64>) -> Vec<Point> {
    let robot = &problem.robot;
    let seam = problem.seam.as_ref().expect("seam");
    let solver = ClosedForm::new(&robot.chain).expect("paper chain");
    let limits = robot.joints[TILT_JOINT].limits;
    let tilts: Vec<f64> = match fixed {
        Some(tilt) => vec![tilt],
        None => ((limits.min / step).ceil() as i64..=(limits.max / step).floor() as i64).map(|i| i as f64 * step).collect(),
    };
    let mut buffer = IkSolutions::new();
    let mut out = Vec::new();
    for tilt in tilts {
        if solver.solve_into(&seam.desired_pose(k), tilt, &mut buffer).is_err() {
            continue;
        }
        assert!(!buffer.is_degenerate(), "example 2's poses are regular");
        'solutions: for s in buffer.solutions() {
            let mut q = [0.0; 7];
            for (j, joint) in robot.joints.iter().enumerate() {
                let (lo, hi) = (joint.limits.min, joint.limits.max);
                q[j] = s.q[j];
                if hi - lo < TAU {
                    q[j] += TAU * ((lo - q[j]) / TAU).ceil();
                    if q[j] > hi {
                        continue 'solutions;
                    }
                }
            }
            out.push(Point { q, w: s.manipulability });
        }
    }
    out
}

/// Whether one step may join `a` to `b` within the rate limits (wrapped for joints with a turn
/// or more of range).
fn joinable(problem: &Problem, a: &Point, b: &Point, dt: f64) -> bool {
    problem.robot.joints.iter().enumerate().all(|(j, joint)| {
        let mut d = b.q[j] - a.q[j];
        if joint.limits.max - joint.limits.min >= TAU {
            d -= TAU * (d / TAU).round();
        }
        d.abs() <= joint.limits.velocity * dt
    })
}

/// The best min w over every path through `layers` from `at` in layer `k`, by enumeration.
fn best_from(problem: &Problem, layers: &[Vec<Point>], k: usize, at: &Point, dt: f64, paths: &mut u64) -> f64 {
    if k + 1 == layers.len() {
        *paths += 1;
        return at.w;
    }
    let mut best = f64::NEG_INFINITY;
    for next in &layers[k + 1] {
        if joinable(problem, at, next, dt) {
            best = best.max(best_from(problem, layers, k + 1, next, dt, paths));
        }
    }
    best.min(at.w)
}

#[test]
fn the_programme_matches_an_exhaustive_enumeration_on_a_short_seam() {
    // Five poses (4 steps, 0.08 in) of example 2, tilt grid 0.25 deg (two rows per step within
    // the tilt's rate limit), start tilt -45 deg with any branch.
    let problem = example2_with(3.92, "tilt = -45.0\nchoose = \"max_manipulability\"");
    let seam = problem.seam.as_ref().expect("seam");
    assert_eq!(seam.step_count(), 4);
    let step = 0.25_f64.to_radians();
    let start = -45.0_f64.to_radians();
    let layers: Vec<Vec<Point>> =
        (0..=seam.step_count()).map(|k| points(&problem, k, step, (k == 0).then_some(start))).collect();
    let mut paths = 0;
    let brute = layers[0].iter().map(|p| best_from(&problem, &layers, 0, p, seam.dt(), &mut paths)).fold(f64::NEG_INFINITY, f64::max);
    assert!(paths > 1000, "only {paths} paths enumerated");

    let sampler = Sampler::new(&problem.robot, seam.dt(), step).expect("sampler");
    let limits = problem.robot.joints[TILT_JOINT].limits;
    let grid = solve_grid(&sampler, seam, &StartSamples::Tilt(start), step, (limits.min, limits.max), f64::NEG_INFINITY).expect("grid");
    assert!((grid.lower - brute).abs() <= 1e-9 * brute, "programme {} against enumeration {brute}", grid.lower);
    assert!(grid.upper_programme >= brute && grid.upper_worst_step >= brute);
    // The path it reports is a feasible path of the enumeration's graph.
    for pair in grid.nodes.windows(2) {
        let (a, b) = (Point { q: pair[0].q, w: pair[0].w }, Point { q: pair[1].q, w: pair[1].w });
        assert!(joinable(&problem, &a, &b, seam.dt()));
    }

    // The bound with `BoundStart` given explicitly agrees with the start rule's.
    let from_rule = best_possible(&problem.run_problem().expect("run problem"), None, &grids(0.25, 0.25)).expect("bound");
    let explicit = best_possible(&problem.run_problem().expect("run problem"), Some(BoundStart::Tilt(start)), &grids(0.25, 0.25)).expect("bound");
    assert_eq!(from_rule.lower, explicit.lower);
    assert_eq!(from_rule.lower, grid.lower);
}

#[test]
fn the_bound_command_prints_json_and_refuses_a_bad_start_tilt() {
    let dir = tempfile::tempdir().expect("temp dir");
    let robot = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/rhino_xr3_positioner.toml");
    let text = format!(
        "robot_file = {:?}\n[limits]\nvelocity = 14.32394487827058\n[start]\ntilt = -45.0\nchoose = \"max_manipulability\"\n[seam]\npoints = [[4.0, 4.0, 2.0, 0.0, -45.0, 0.0], [4.0, 3.6, 2.0, 0.0, -45.0, 0.0]]\nspeed = 0.5\ndt = 0.04\n",
        robot.display().to_string()
    );
    let file = dir.path().join("short.toml");
    std::fs::write(&file, text).expect("write problem");
    let binary = env!("CARGO_BIN_EXE_rp-planner");
    let output = std::process::Command::new(binary)
        .args(["bound", "--json", "--initial-grid", "0.5", "--finest-grid", "0.25", "--tolerance", "1e-9"])
        .arg(&file)
        .output()
        .expect("run binary");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).expect("one JSON object");
    let (lower, upper) = (json["lower"].as_f64().expect("lower"), json["upper"].as_f64().expect("upper"));
    assert!(lower <= upper && lower > 0.0);
    assert_eq!(json["start"]["tilt_deg"].as_f64(), Some(-45.0));
    assert_eq!(json["grids"].as_array().map(Vec::len), Some(2));
    let library = best_possible(&problem_from_text(&std::fs::read_to_string(&file).expect("read")).run_problem().expect("run problem"), None, &grids(0.5, 0.25)).expect("bound");
    assert_eq!(library.lower, lower);

    let bad = std::process::Command::new(binary).args(["bound", "--start-tilt", "north"]).arg(&file).output().expect("run binary");
    assert_eq!(bad.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("--start-tilt"), "{stderr}");
}
