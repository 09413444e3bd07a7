//! `rp-planner run`, as a user runs it: the real binary in a temporary directory, its CSV read
//! back with the csv crate and checked against the limits of the problem file.

mod common;

use common::{binary};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rp_planner::Problem;
use rp_planner::controller::ControllerKind;
use rp_planner::trajectory::StepRecord;

fn problems_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems")
}

fn run(args: &[&str], dir: &Path) -> Output {
    binary()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("binary runs")
}

/// The CSV's header and rows as numbers (status kept as text).
struct Csv {
    header: Vec<String>,
    rows: Vec<csv::StringRecord>,
}

impl Csv {
    fn read(path: &Path) -> Self {
        let mut reader = csv::Reader::from_path(path).expect("CSV exists");
        let header = reader
            .headers()
            .expect("header")
            .iter()
            .map(String::from)
            .collect();
        let rows = reader
            .records()
            .map(|r| r.expect("well-formed row"))
            .collect();
        Self { header, rows }
    }

    fn column(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }

    fn number(&self, row: usize, name: &str) -> f64 {
        let value: f64 = self.rows[row][self.column(name)].parse().expect("a number");
        assert!(value.is_finite(), "row {row} {name} is {value}");
        value
    }
}

/// Position and rate limit excesses found in the CSV, against the limits the problem file
/// gives (tolerance: 1e-9 of the limit, for the projection scheme's exact saturation).
fn violations(csv: &Csv, problem: &Problem) -> (usize, usize) {
    let (mut position, mut rate) = (0, 0);
    for row in 0..csv.rows.len() {
        for (j, joint) in problem.robot.joints.iter().enumerate() {
            let limits = joint.limits;
            let q = csv.number(row, &format!("q{}_rad", j + 1));
            let qd = csv.number(row, &format!("qd{}_rad_s", j + 1));
            let slack = |limit: f64| 1e-9 * limit.abs().max(1.0);
            position += usize::from(
                q < limits.min - slack(limits.min) || q > limits.max + slack(limits.max),
            );
            rate += usize::from(qd.abs() > limits.velocity + slack(limits.velocity));
        }
    }
    (position, rate)
}

#[test]
fn run_writes_one_csv_per_controller_with_units_in_the_header() {
    let dir = tempfile::tempdir().expect("temp dir");
    let problem_path = problems_dir().join("paper_example1.toml");
    let output = run(
        &[
            "run",
            problem_path.to_str().expect("utf-8"),
            "--controller",
            "all",
            "--out",
            "results",
        ],
        dir.path(),
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(output.stderr.is_empty(), "stderr is not a terminal, so no progress: {}", String::from_utf8_lossy(&output.stderr));
    let stdout = String::from_utf8_lossy(&output.stdout);
    for kind in ControllerKind::ALL {
        assert!(
            stdout.contains(&format!("{kind}: 400 steps")),
            "summary of {kind}: {stdout}"
        );
        let csv = Csv::read(&dir.path().join("results").join(format!("{kind}.csv")));
        let mut expected = vec!["step".to_string(), "t_s".to_string()];
        expected.extend((1..=7).map(|i| format!("q{i}_rad")));
        expected.extend((1..=7).map(|i| format!("qd{i}_rad_s")));
        expected.extend(
            [
                "manipulability",
                "sigma_min",
                "position_error_in",
                "orientation_error_rad",
                "task_residual",
                "status",
                "iterations",
                "solve_us",
            ]
            .map(String::from),
        );
        assert_eq!(csv.header, expected);
        assert_eq!(csv.rows.len(), 401);
        for row in 0..csv.rows.len() {
            assert_eq!(csv.number(row, "step"), row as f64);
            assert!((csv.number(row, "t_s") - 0.04 * row as f64).abs() < 1e-12);
        }
        assert_eq!(&csv.rows[400][csv.column("status")], "end");
        let expected_status = if kind == ControllerKind::Qp {
            "solved"
        } else {
            "exact"
        };
        assert_eq!(&csv.rows[0][csv.column("status")], expected_status);
    }
    assert!(
        stdout.contains("manipulability  min") && stdout.contains("median"),
        "{stdout}"
    );
}

#[test]
fn written_q_is_the_integral_of_written_qd_and_the_errors_follow_from_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = problems_dir().join("paper_example2.toml");
    let output = run(
        &[
            "run",
            path.to_str().expect("utf-8"),
            "--controller",
            "projection",
            "--out",
            ".",
        ],
        dir.path(),
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let csv = Csv::read(&dir.path().join("projection.csv"));
    let problem = Problem::from_file(&path).expect("valid");
    let seam = problem.seam.as_ref().expect("seam");
    for row in 0..csv.rows.len() {
        let q: Vec<f64> = (1..=7)
            .map(|i| csv.number(row, &format!("q{i}_rad")))
            .collect();
        let configuration = problem.robot.configuration(&q).expect("7 joints");
        let error = (configuration.tool_pose().position - seam.desired_pose(row).position).norm();
        assert!(
            (error - csv.number(row, "position_error_in")).abs() < 1e-12,
            "row {row}"
        );
        assert!((configuration.manipulability() - csv.number(row, "manipulability")).abs() < 1e-9);
        if row + 1 < csv.rows.len() {
            for i in 1..=7 {
                let next = csv.number(row + 1, &format!("q{i}_rad"));
                let integrated = q[i - 1] + 0.04 * csv.number(row, &format!("qd{i}_rad_s"));
                assert!((next - integrated).abs() < 1e-12, "row {row} joint {i}");
            }
        }
    }
}

#[test]
fn qp_never_violates_a_limit_and_projection_does_on_the_tight_robot() {
    let dir = tempfile::tempdir().expect("temp dir");
    for name in [
        "paper_example1.toml",
        "paper_example2.toml",
        "tight_example1.toml",
    ] {
        let path = problems_dir().join(name);
        let out = dir.path().join(name);
        let output = run(
            &[
                "run",
                path.to_str().expect("utf-8"),
                "--controller",
                "all",
                "--out",
                out.to_str().expect("utf-8"),
            ],
            dir.path(),
        );
        assert!(
            output.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let problem = Problem::from_file(&path).expect("valid");
        let qp = Csv::read(&out.join("qp.csv"));
        assert_eq!(
            violations(&qp, &problem),
            (0, 0),
            "{name}: qp violates a limit"
        );
        let projection = Csv::read(&out.join("projection.csv"));
        let (position, rate) = violations(&projection, &problem);
        if name.starts_with("tight") {
            assert!(
                position > 0,
                "{name}: projection was expected to pass a position limit"
            );
            let max_error = (0..qp.rows.len())
                .map(|r| qp.number(r, "position_error_in"))
                .fold(0.0, f64::max);
            assert!(
                max_error <= 1e-3,
                "{name}: qp tracks within 1e-3 in, got {max_error}"
            );
        } else {
            assert_eq!(
                (position, rate),
                (0, 0),
                "{name}: projection within the wide limits"
            );
        }
        assert_eq!(
            rate, 0,
            "{name}: the gain rule keeps projection within the rate limits"
        );
    }
}

#[test]
fn run_without_a_problem_follows_the_built_in_example_1() {
    let dir = tempfile::tempdir().expect("temp dir");
    let output = run(&["run"], dir.path());
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let csv = Csv::read(&dir.path().join("out").join("qp.csv"));
    assert_eq!(csv.rows.len(), 401);
    let start = [
        2.959956816,
        0.0,
        -0.496848139,
        -1.859838490,
        -3.019204306,
        1.737450142,
        0.678483977,
    ];
    for (i, value) in start.iter().enumerate() {
        assert!((csv.number(0, &format!("q{}_rad", i + 1)) - value).abs() < 1e-12);
    }
}

#[test]
fn a_failing_run_names_the_problem_and_writes_no_csv() {
    let dir = tempfile::tempdir().expect("temp dir");
    let no_seam = dir.path().join("no_seam.toml");
    std::fs::write(
        &no_seam,
        format!(
            "robot_file = \"{}\"\n[start]\njoints = [0, 0, 0, 0, 0, 0, 0]\n",
            problems_dir().join("rhino_xr3_positioner.toml").display()
        ),
    )
    .expect("write");
    let bad_field = dir.path().join("bad.toml");
    let example =
        std::fs::read_to_string(problems_dir().join("paper_example1.toml")).expect("read");
    let robot_path = problems_dir().join("rhino_xr3_positioner.toml");
    let example = example.replace(
        "robot_file = \"rhino_xr3_positioner.toml\"",
        &format!("robot_file = \"{}\"", robot_path.display()),
    );
    std::fs::write(
        &bad_field,
        format!("{example}\n[controller.qp]\ndamping = -1.0\n"),
    )
    .expect("write");
    for (path, field) in [(&no_seam, "seam"), (&bad_field, "controller.qp.damping")] {
        let output = run(
            &["run", path.to_str().expect("utf-8"), "--out", "out"],
            dir.path(),
        );
        assert!(!output.status.success());
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            stderr.contains(field)
                && stderr.contains(path.file_name().and_then(|n| n.to_str()).expect("name")),
            "{stderr}"
        );
        assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
        assert!(
            !dir.path().join("out").join("qp.csv").exists(),
            "a failed run left a CSV"
        );
    }
}

#[test]
fn a_non_finite_value_is_an_error_naming_the_step_and_leaves_no_file() {
    let problem = Problem::from_file(&problems_dir().join("paper_example1.toml")).expect("valid");
    let mut trajectory = rp_planner::plan(&problem, ControllerKind::Pinv).expect("runs");
    let good: StepRecord = trajectory.records[3];
    trajectory.records[3] = StepRecord {
        manipulability: f64::NAN,
        ..good
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("pinv.csv");
    let error = rp_planner::output::write_atomically(&path, |out| {
        trajectory.write_csv(&problem.robot, out)
    })
    .expect_err("NaN is refused");
    assert!(
        error.to_string().contains("step 3") && error.to_string().contains("manipulability"),
        "{error}"
    );
    assert!(!path.exists(), "a partial CSV was left behind");
    assert_eq!(
        std::fs::read_dir(dir.path()).expect("dir").count(),
        0,
        "no temporary file left either"
    );
}

/// In a terminal, `run` shows its progress on stderr, counted in control steps and naming the
/// controller; the terminal is a pseudo-terminal opened by CPython's `pty` module (CPython is
/// on every machine this project supports). Without python3 the test says so and is skipped.
#[test]
fn a_terminal_gets_a_progress_bar_counted_in_steps() {
    let dir = tempfile::tempdir().expect("temp dir");
    let example = std::fs::read_to_string(problems_dir().join("paper_example1.toml")).expect("readable");
    let robot = problems_dir().join("rhino_xr3_positioner.toml");
    // 40 000 steps of 0.4 ms: long enough for several redraws.
    let long = example
        .replace("robot_file = \"rhino_xr3_positioner.toml\"", &format!("robot_file = {:?}", robot.to_str().expect("utf-8")))
        .replacen("dt = 0.04 ", "dt = 0.0004 ", 1);
    assert_ne!(long, example, "the example's dt and robot_file lines moved");
    let problem = dir.path().join("long.toml");
    std::fs::write(&problem, long).expect("writable");
    // `pty.spawn` copies what the child writes to the terminal (stdout and stderr) to stdout.
    let script = "import os, pty, sys\n\
                  status = pty.spawn(sys.argv[1:])\n\
                  sys.exit(os.waitstatus_to_exitcode(status))\n";
    let binary_path = env!("CARGO_BIN_EXE_rp-planner");
    let output = match Command::new("python3")
        .args(["-c", script, binary_path, "run", problem.to_str().expect("utf-8"), "--no-smooth", "--out", "out"])
        .current_dir(dir.path())
        .output()
    {
        Ok(output) => output,
        Err(error) => {
            eprintln!("SKIPPED: python3 is not available to open a pseudo-terminal ({error})");
            return;
        }
    };
    let terminal = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{terminal}{}", String::from_utf8_lossy(&output.stderr));
    let percents: Vec<u32> = terminal
        .split(['\r', '\n'])
        .filter(|line| line.contains(" qp"))
        .filter_map(|line| line.split('%').next()?.split_whitespace().last()?.parse().ok())
        .collect();
    assert!(percents.len() >= 2, "several progress frames naming the controller: {terminal:?}");
    assert!(percents.windows(2).all(|pair| pair[0] <= pair[1]), "progress only grows: {percents:?}");
    assert!(terminal.contains("qp: 40000 steps"), "the summary follows the bar: {terminal}");
}
