//! The smoothed CSVs that `rp-planner run` writes, checked independently of the smoother: joint
//! limits by finite differences of the written positions, rest at both ends at the raw
//! trajectory's poses, and the seam deviation column recomputed from forward kinematics.

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::Vector3;
use rp_planner::kinematics::forward_kinematics;
use rp_planner::{JointVector, Problem};

fn problems_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// Every row of a CSV as numbers, with its header.
fn read_numbers(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut reader = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let rows = reader
        .records()
        .map(|r| {
            r.unwrap()
                .iter()
                .map(|field| field.parse::<f64>().unwrap_or(f64::NAN))
                .collect::<Vec<f64>>()
        })
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"))
}

/// Distance from `p` to the polyline through `points`, written here independently of the crate.
fn distance_to_polyline(p: &Vector3<f64>, points: &[Vector3<f64>]) -> f64 {
    points
        .windows(2)
        .map(|pair| {
            let (a, b) = (pair[0], pair[1]);
            let ab = b - a;
            let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            (p - (a + ab * t)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The seam's waypoint positions, read from the problem file's text with the toml crate.
fn seam_points(problem_file: &Path) -> Vec<Vector3<f64>> {
    let table: toml::Table = std::fs::read_to_string(problem_file).unwrap().parse().unwrap();
    table["seam"]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|point| {
            let v: Vec<f64> = point.as_array().unwrap().iter().map(|x| x.as_float().unwrap()).collect();
            Vector3::new(v[0], v[1], v[2])
        })
        .collect()
}

fn check_problem(name: &str) {
    let work = tempfile::tempdir().unwrap();
    let problem_file = problems_dir().join(name);
    let output = Command::new(env!("CARGO_BIN_EXE_rp-planner"))
        .args(["run", problem_file.to_str().unwrap(), "--controller", "all", "--out", "out"])
        .current_dir(work.path())
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let stdout = String::from_utf8(output.stdout).unwrap();
    let problem = Problem::from_file(&problem_file).unwrap();
    let robot = &problem.robot;
    let n = robot.dof();
    let seam = seam_points(&problem_file);

    for controller in ["pinv", "projection", "qp"] {
        let what = format!("{name} {controller}");
        let (header, rows) = read_numbers(&work.path().join("out").join(format!("{controller}_smoothed.csv")));
        let (raw_header, raw_rows) = read_numbers(&work.path().join("out").join(format!("{controller}.csv")));
        let q_col = column(&header, "q1_rad");
        let qd_col = column(&header, "qd1_rad_s");
        let qdd_col = column(&header, "qdd1_rad_s2");
        let deviation_col = column(&header, "seam_deviation_in");
        let raw_q_col = column(&raw_header, "q1_rad");
        assert!(rows.iter().flatten().all(|v| v.is_finite()), "{what}: every value is a finite number");

        let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
        let h = t[1] - t[0];
        assert!(t.windows(2).all(|w| ((w[1] - w[0]) - h).abs() < 1e-9), "{what}: uniform sampling");

        // Finite differences of the written positions: mean velocity over one period, mean
        // acceleration and jerk over two and three. Each is bounded by the true peak, so the
        // limits hold up to rounding of the positions (~1e-15 rad, amplified by 1/h^k).
        for j in 0..n {
            let limits = robot.joints[j].limits;
            let q: Vec<f64> = rows.iter().map(|r| r[q_col + j]).collect();
            let rounding = |k: i32| 8.0 * 4e-15 / h.powi(k);
            for (k, limit, kind) in [(1, limits.velocity, "velocity"), (2, limits.acceleration, "acceleration"), (3, limits.jerk, "jerk")] {
                let mut differences = q.clone();
                for _ in 0..k {
                    differences = differences.windows(2).map(|w| (w[1] - w[0]) / h).collect();
                }
                let peak = differences.iter().fold(0.0f64, |m, d| m.max(d.abs()));
                assert!(
                    peak <= limit * (1.0 + 1e-9) + rounding(k),
                    "{what}: joint {} {kind} {peak} exceeds {limit}",
                    j + 1
                );
            }
        }

        // At rest at both ends, at the raw trajectory's first and last configurations.
        let (first, last) = (&rows[0], &rows[rows.len() - 1]);
        let (raw_first, raw_last) = (&raw_rows[0], &raw_rows[raw_rows.len() - 1]);
        for j in 0..n {
            for row in [first, last] {
                // Ruckig lands on the target state to rounding: rates of order 1e-18 rad/s.
                assert!(row[qd_col + j].abs() < 1e-12, "{what}: rate at rest {}", row[qd_col + j]);
                assert!(row[qdd_col + j].abs() < 1e-9, "{what}: acceleration at rest {}", row[qdd_col + j]);
            }
            assert!((first[q_col + j] - raw_first[raw_q_col + j]).abs() < 1e-12, "{what}: starts at the raw start");
            assert!((last[q_col + j] - raw_last[raw_q_col + j]).abs() < 1e-9, "{what}: ends at the raw end");
        }
        let tool = |row: &Vec<f64>, col: usize| {
            let mut q = JointVector::zeros();
            q.as_mut_slice()[..n].copy_from_slice(&row[col..col + n]);
            forward_kinematics(&robot.chain, &q).tool_point()
        };
        assert!((tool(first, q_col) - seam[0]).norm() < 1e-3, "{what}: starts on the seam's first point");
        assert!((tool(last, q_col) - seam[seam.len() - 1]).norm() < 1e-3, "{what}: ends on the seam's last point");

        // The deviation column, recomputed from forward kinematics of every written row.
        let mut largest: f64 = 0.0;
        for row in &rows {
            let distance = distance_to_polyline(&tool(row, q_col), &seam);
            assert!((distance - row[deviation_col]).abs() < 1e-12, "{what}: seam deviation {} vs {distance}", row[deviation_col]);
            largest = largest.max(distance);
        }
        assert!(largest < 2e-3, "{what}: the smoothed tool path stays within {largest} in of the seam");
        // The summary line names the same largest deviation.
        // The last "<controller>: " opens its summary (a best_run start prints its choice first).
        let block = stdout.rsplit(&format!("{controller}: ")).next().unwrap();
        let line = block.lines().find(|l| l.trim_start().starts_with("deviation")).unwrap();
        let printed: f64 = line.split_whitespace().nth(3).unwrap().parse().unwrap();
        assert!((printed - largest).abs() <= 5e-4 * largest, "{what}: summary {printed} vs {largest}");
    }
}

#[test]
fn smoothed_example_1_respects_every_limit_and_stays_on_the_seam() {
    check_problem("paper_example1.toml");
}

#[test]
fn smoothed_example_2_respects_every_limit_and_stays_on_the_seam() {
    check_problem("paper_example2.toml");
}

#[test]
fn smoothed_tight_limit_problem_respects_every_limit_and_stays_on_the_seam() {
    check_problem("tight_example1.toml");
}

#[test]
fn no_smooth_writes_only_the_raw_csv() {
    let work = tempfile::tempdir().unwrap();
    let problem_file = problems_dir().join("paper_example1.toml");
    let output = Command::new(env!("CARGO_BIN_EXE_rp-planner"))
        .args(["run", problem_file.to_str().unwrap(), "--controller", "qp", "--out", "out", "--no-smooth"])
        .current_dir(work.path())
        .output()
        .unwrap();
    assert!(output.status.success());
    let names: Vec<String> = std::fs::read_dir(work.path().join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["qp.csv".to_string()]);
    assert!(!String::from_utf8(output.stdout).unwrap().contains("smoothed"));
}
