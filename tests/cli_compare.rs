//! `rp-planner compare`, as a user runs it: the real binary in a temporary directory.
//!
//! Every figure of `report.md` is recomputed here from the CSVs it came from (read with the csv
//! crate; limits from the problem files), and the paragraphs' claims are checked against the
//! same CSVs. The HTML page must need nothing from outside and show the same figures and words.
//! A refused comparison (bad input, exit 1) leaves no file; a controller that loses the seam
//! is reported up to there, with what blocked it (exit 3). The committed `results/` must be what
//! `compare --all problems/` writes today, solve times aside.

mod common;

use common::{binary, repository};

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Output;

use nalgebra::{Rotation3, Vector3};
use rp_planner::Problem;

const CONTROLLERS: [&str; 3] = ["pinv", "projection", "qp"];
/// The limit tolerance the report states: 1e-9 of the limit's size (at least of 1).
const TOLERANCE: f64 = 1e-9;

fn compare(args: &[&str], dir: &Path) -> Output {
    binary().arg("compare").args(args).current_dir(dir).output().expect("binary runs")
}

#[track_caller]
fn assert_success(output: &Output) {
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(output.stderr.is_empty(), "stderr is not a terminal, so no progress: {}", String::from_utf8_lossy(&output.stderr));
}

/// A CSV file's header and rows.
struct Csv {
    header: Vec<String>,
    rows: Vec<csv::StringRecord>,
}

impl Csv {
    fn read(path: &Path) -> Self {
        let mut reader = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let header = reader.headers().expect("header").iter().map(String::from).collect();
        let rows = reader.records().map(|r| r.expect("well-formed row")).collect();
        Self { header, rows }
    }

    fn index(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"))
    }

    fn text(&self, row: usize, name: &str) -> &str {
        &self.rows[row][self.index(name)]
    }

    fn number(&self, row: usize, name: &str) -> f64 {
        let value: f64 = self.text(row, name).parse().expect("a number");
        assert!(value.is_finite());
        value
    }

    fn column(&self, name: &str) -> Vec<f64> {
        (0..self.rows.len()).map(|row| self.number(row, name)).collect()
    }

    fn joints(&self, row: usize, prefix: &str, suffix: &str, dof: usize) -> Vec<f64> {
        (1..=dof).map(|j| self.number(row, &format!("{prefix}{j}_{suffix}"))).collect()
    }
}

/// The figure table of a `report.md`: controller names and, by figure label, one cell per
/// controller (Markdown escapes and bold marks removed).
struct Table {
    controllers: Vec<String>,
    rows: BTreeMap<String, Vec<String>>,
}

fn cells(line: &str) -> Vec<String> {
    let mut cells = Vec::new();
    let mut cell = String::new();
    let mut chars = line.trim().trim_start_matches('|').chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' => cell.extend(chars.next()),
            '|' => cells.push(std::mem::take(&mut cell)),
            _ => cell.push(c),
        }
    }
    cells.into_iter().map(|c| c.trim().trim_start_matches("**").trim_end_matches("**").to_string()).collect()
}

impl Table {
    fn parse(md: &str) -> Self {
        let start = md.find("## Figures").expect("a figures section");
        let mut lines = md[start..].lines().skip_while(|l| !l.starts_with('|')).take_while(|l| l.starts_with('|'));
        let header = cells(lines.next().expect("table header"));
        assert_eq!(header[0], "figure");
        let separator = lines.next().expect("separator");
        assert!(separator.starts_with("| ---"));
        let mut rows = BTreeMap::new();
        for line in lines {
            let mut row = cells(line);
            let label = row.remove(0);
            assert_eq!(row.len(), header.len() - 1, "{line}");
            if row.iter().all(String::is_empty) {
                continue; // a section heading
            }
            assert!(rows.insert(label.clone(), row).is_none(), "label {label} twice");
        }
        Self { controllers: header[1..].to_vec(), rows }
    }

    fn cell(&self, label: &str, controller: usize) -> &str {
        &self.rows.get(label).unwrap_or_else(|| panic!("no row `{label}`"))[controller]
    }
}

/// The resolution of a printed number: one unit of its last digit.
fn resolution(token: &str) -> f64 {
    let (mantissa, exponent) = match token.split_once('e') {
        Some((m, e)) => (m, e.parse::<i32>().expect("exponent")),
        None => (token, 0),
    };
    let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    10f64.powi(exponent - decimals)
}

/// Asserts that `printed` starts with `expected` correctly rounded to the digits shown.
#[track_caller]
fn assert_printed(printed: &str, expected: f64, what: &str) {
    let token = printed.split_whitespace().next().unwrap_or_else(|| panic!("{what}: empty cell"));
    let value: f64 = token.parse().unwrap_or_else(|_| panic!("{what}: `{printed}` is not a number"));
    if token == "0" {
        assert_eq!(expected, 0.0, "{what}");
        return;
    }
    let tolerance = 0.5 * resolution(token) + 1e-6 * expected.abs();
    assert!((value - expected).abs() <= tolerance, "{what}: printed {printed}, recomputed {expected}");
}

/// The `percent`-th nearest-rank percentile of `values`.
fn percentile(values: &[f64], percent: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let rank = ((percent / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.max(1) - 1]
}

fn argmin(values: &[f64]) -> (usize, f64) {
    values.iter().copied().enumerate().fold((0, f64::INFINITY), |best, (i, v)| if v < best.1 { (i, v) } else { best })
}

fn largest(values: &[f64]) -> f64 {
    values.iter().copied().fold(0.0, f64::max)
}

/// One joint's limit excesses, recomputed from a CSV.
#[derive(Debug, Clone, Copy)]
struct JointExcess {
    steps: usize,
    worst: f64,
    worst_step: usize,
    side: &'static str,
}

/// Per joint, the records beyond the limit `excess(row, joint) -> (amount, side)` gives, and
/// the number of records with any joint beyond.
fn excesses(
    rows: usize,
    dof: usize,
    excess: impl Fn(usize, usize) -> (f64, &'static str),
    limit_size: impl Fn(usize) -> f64,
) -> (usize, BTreeMap<usize, JointExcess>) {
    let mut per_joint: BTreeMap<usize, JointExcess> = BTreeMap::new();
    let mut records = 0;
    for row in 0..rows {
        let mut any = false;
        for joint in 0..dof {
            let (amount, side) = excess(row, joint);
            if amount <= TOLERANCE * limit_size(joint).max(1.0) {
                continue;
            }
            any = true;
            let entry = per_joint.entry(joint).or_insert(JointExcess { steps: 0, worst: 0.0, worst_step: 0, side });
            entry.steps += 1;
            if amount > entry.worst {
                (entry.worst, entry.worst_step, entry.side) = (amount, row, side);
            }
        }
        records += usize::from(any);
    }
    (records, per_joint)
}

/// What one controller's CSVs say, recomputed here.
struct Recomputed {
    raw: Csv,
    smoothed: Option<Csv>,
    dof: usize,
}

impl Recomputed {
    fn position_excesses(&self, problem: &Problem) -> (usize, BTreeMap<usize, JointExcess>) {
        let joints = &problem.robot.joints;
        excesses(
            self.raw.rows.len(),
            self.dof,
            |row, j| {
                let q = self.raw.number(row, &format!("q{}_rad", j + 1));
                let limits = joints[j].limits;
                if limits.min - q > q - limits.max { (limits.min - q, "min") } else { (q - limits.max, "max") }
            },
            |j| joints[j].limits.min.abs().max(joints[j].limits.max.abs()),
        )
    }

    fn rate_excesses(&self, problem: &Problem) -> (usize, BTreeMap<usize, JointExcess>) {
        let joints = &problem.robot.joints;
        excesses(
            self.raw.rows.len(),
            self.dof,
            |row, j| {
                let qd = self.raw.number(row, &format!("qd{}_rad_s", j + 1));
                (qd.abs() - joints[j].limits.velocity, if qd < 0.0 { "min" } else { "max" })
            },
            |j| joints[j].limits.velocity,
        )
    }

    /// Records with a command of their own (every row but the final `end`).
    fn commanded(&self) -> Vec<usize> {
        (0..self.raw.rows.len()).filter(|&row| self.raw.text(row, "status") != "end").collect()
    }

    /// Per joint, the largest `|value(row, j)| / limit(j)`.
    fn peaks(rows: usize, dof: usize, value: impl Fn(usize, usize) -> f64) -> Vec<f64> {
        (0..dof).map(|j| (0..rows).map(|row| value(row, j)).fold(0.0, f64::max)).collect()
    }
}

/// Asserts a `P % (qJ name)` or `X (qJ name)` cell: the number is the peak over joints, and
/// the named joint reaches it.
#[track_caller]
fn assert_peak_cell(cell: &str, peaks: &[f64], scale: f64, problem: &Problem, what: &str) {
    let peak = largest(peaks);
    assert_printed(cell, scale * peak, what);
    let joint_text = cell.split_once('(').map(|(_, rest)| rest.trim_end_matches(')')).expect("a joint");
    let joint = (0..peaks.len())
        .find(|&j| joint_text == format!("q{} {}", j + 1, problem.robot.joints[j].name))
        .unwrap_or_else(|| panic!("{what}: no joint `{joint_text}`"));
    assert!((peaks[joint] - peak).abs() <= 1e-12 * peak, "{what}: {joint_text} does not reach the peak");
}

/// Asserts a violations cell (`none` or `N steps; worst qJ name X deg past side at step S`).
#[track_caller]
fn assert_violation_cell(cell: &str, (records, per_joint): &(usize, BTreeMap<usize, JointExcess>), problem: &Problem, what: &str) {
    if per_joint.is_empty() {
        assert_eq!(cell, "none", "{what}");
        return;
    }
    let (count, worst) = cell.split_once(" steps; worst ").unwrap_or_else(|| panic!("{what}: `{cell}`"));
    assert_eq!(count.parse::<usize>().unwrap(), *records, "{what}: steps");
    let words: Vec<&str> = worst.split_whitespace().collect();
    let (&joint, excess) = per_joint.iter().max_by(|a, b| a.1.worst.total_cmp(&b.1.worst)).unwrap();
    assert_eq!(format!("{} {}", words[0], words[1]), format!("q{} {}", joint + 1, problem.robot.joints[joint].name), "{what}");
    assert_printed(words[2], excess.worst.to_degrees(), what);
    assert_eq!((words[4], words[5], words[8]), ("past", excess.side, excess.worst_step.to_string().as_str()), "{what}");
}

/// The tool points and rotations of every row of a CSV with joint columns `q<j>_rad`.
fn tool_poses(csv: &Csv, problem: &Problem) -> Vec<(Vector3<f64>, Rotation3<f64>)> {
    let dof = problem.robot.dof();
    (0..csv.rows.len())
        .map(|row| {
            let pose = problem.robot.configuration(&csv.joints(row, "q", "rad", dof)).expect("dof").tool_pose();
            (pose.position, pose.rotation)
        })
        .collect()
}

/// The rotation vector of `r` (axis × angle), accurate for small angles (nalgebra's `angle`
/// goes through `acos`, which loses half the digits near 0). Angles here stay far below π.
fn rotation_log(r: &Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    let sine_axis = 0.5 * Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]);
    let sine = sine_axis.norm();
    let angle = sine.atan2(0.5 * (m.trace() - 1.0));
    if sine > 0.0 { sine_axis * (angle / sine) } else { sine_axis }
}

fn distance_to_polyline(point: &Vector3<f64>, vertices: &[Vector3<f64>]) -> f64 {
    vertices
        .windows(2)
        .map(|pair| {
            let along = pair[1] - pair[0];
            let f = if along.norm_squared() > 0.0 { ((point - pair[0]).dot(&along) / along.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
            (point - (pair[0] + along * f)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Checks every figure of the table against the CSVs in `dir`; returns the recomputations.
fn check_table(dir: &Path, problem: &Problem, table: &Table) -> Vec<Recomputed> {
    assert_eq!(table.controllers, CONTROLLERS);
    let dof = problem.robot.dof();
    let joints = &problem.robot.joints;
    let mut checked: BTreeSet<String> = BTreeSet::new();
    let mut recomputed = Vec::new();
    for (c, controller) in CONTROLLERS.iter().enumerate() {
        let raw = Csv::read(&dir.join(format!("{controller}.csv")));
        let smoothed_path = dir.join(format!("{controller}_smoothed.csv"));
        let smoothed = smoothed_path.exists().then(|| Csv::read(&smoothed_path));
        let r = Recomputed { raw, smoothed, dof };
        let raw = &r.raw;
        let mut cell = |label: &str| {
            checked.insert(label.to_string());
            table.cell(label, c).to_string()
        };
        let what = |label: &str| format!("{controller}: {label}");
        let t = raw.column("t_s");
        if table.rows.contains_key("outcome") {
            // Shown when some run failed: a failed run ends at its only step beyond the bound.
            let last = raw.rows.len() - 1;
            let outcome = cell("outcome");
            match beyond_bounds(raw, problem).as_slice() {
                [] => assert_eq!(outcome, "followed the seam", "{controller}"),
                [step] if *step == last => {
                    let time = outcome
                        .strip_prefix(&format!("FAILED at step {last} (t = "))
                        .and_then(|rest| rest.strip_suffix(" s): lost the seam"))
                        .unwrap_or_else(|| panic!("{controller}: {outcome}"));
                    assert_printed(time, t[last], &what("failure time"));
                }
                steps => panic!("{controller}: steps {steps:?} beyond the bound"),
            }
        }
        let commanded = r.commanded();
        assert_eq!(cell("control steps"), commanded.len().to_string());
        assert_printed(&cell("duration (s)"), t[t.len() - 1] - t[0], &what("duration"));

        let w = raw.column("manipulability");
        let (k, w_min) = argmin(&w);
        assert_printed(&cell("min w (in³)"), w_min, &what("min w"));
        assert_eq!(cell("step of min w"), k.to_string(), "{controller}");
        assert_printed(&cell("time of min w (s)"), t[k], &what("time of min w"));
        assert_printed(&cell("mean w (in³)"), w.iter().sum::<f64>() / w.len() as f64, &what("mean w"));
        assert_printed(&cell("w at start (in³)"), w[0], &what("w at start"));
        assert_printed(&cell("w at end (in³)"), w[w.len() - 1], &what("w at end"));
        let (s_step, s_min) = argmin(&raw.column("sigma_min"));
        assert_printed(&cell("min σ_min"), s_min, &what("min σ_min"));
        assert_eq!(cell("step of min σ_min"), s_step.to_string());

        assert_printed(&cell("max position error (in)"), largest(&raw.column("position_error_in")), &what("position error"));
        assert_printed(&cell("max orientation error (rad)"), largest(&raw.column("orientation_error_rad")), &what("orientation error"));
        assert_printed(&cell("max task residual ‖v − J·qd‖"), largest(&raw.column("task_residual")), &what("slack"));

        assert_violation_cell(&cell("position-limit violations"), &r.position_excesses(problem), problem, &what("position"));
        assert_violation_cell(&cell("rate-limit violations"), &r.rate_excesses(problem), problem, &what("rate"));
        let rate_peaks = Recomputed::peaks(raw.rows.len(), dof, |row, j| {
            raw.number(row, &format!("qd{}_rad_s", j + 1)).abs() / joints[j].limits.velocity
        });
        assert_peak_cell(&cell("peak rate (% of limit)"), &rate_peaks, 100.0, problem, &what("peak rate"));
        let pairs: Vec<(usize, usize)> = commanded.windows(2).filter(|p| p[1] == p[0] + 1).map(|p| (p[0], p[1])).collect();
        let change_peaks = Recomputed::peaks(pairs.len(), dof, |i, j| {
            let (a, b) = pairs[i];
            let name = format!("qd{}_rad_s", j + 1);
            (raw.number(b, &name) - raw.number(a, &name)).abs() / (t[b] - t[a]) / joints[j].limits.acceleration
        });
        assert_peak_cell(&cell("peak raw rate change (× acceleration limit)"), &change_peaks, 1.0, problem, &what("raw rate change"));

        let statuses: Vec<&str> = commanded.iter().map(|&row| raw.text(row, "status")).collect();
        let flagged = |pattern: &str| statuses.iter().filter(|s| s.contains(pattern)).count().to_string();
        assert_eq!(cell("QP fallback"), flagged("fallback_"));
        assert_eq!(cell("acceleration bound dropped"), flagged("+acceleration_relaxed"));
        assert_eq!(cell("J⁺v alone exceeds a rate limit"), flagged("+task_exceeds_rate_limit"));
        assert_eq!(cell("singular Jacobian"), flagged("+singular"));

        let solve: Vec<f64> = commanded.iter().map(|&row| raw.number(row, "solve_us")).collect();
        assert_printed(&cell("median (µs)"), percentile(&solve, 50.0), &what("median"));
        assert_printed(&cell("p99 (µs)"), percentile(&solve, 99.0), &what("p99"));
        assert_printed(&cell("max (µs)"), largest(&solve), &what("max"));

        let Some(smooth) = &r.smoothed else {
            recomputed.push(r);
            continue;
        };
        let ts = smooth.column("t_s");
        let samples = ts.len();
        assert_eq!(cell("method"), "time scaling");
        assert_eq!(cell("samples"), format!("{samples} (every {} s)", ts[1] - ts[0]));
        assert_printed(&cell("smoothed duration (s)"), ts[samples - 1], &what("smoothed duration"));
        assert_printed(&cell("added duration (s)"), ts[samples - 1] - (t[t.len() - 1] - t[0]), &what("added duration"));
        assert_printed(&cell("max deviation from seam (in)"), largest(&smooth.column("seam_deviation_in")), &what("seam deviation"));
        let raw_poses = tool_poses(raw, problem);
        let raw_points: Vec<Vector3<f64>> = raw_poses.iter().map(|(p, _)| *p).collect();
        let smooth_poses = tool_poses(smooth, problem);
        let raw_path = smooth_poses.iter().map(|(p, _)| distance_to_polyline(p, &raw_points)).fold(0.0, f64::max);
        assert_printed(&cell("max deviation from raw tool path (in)"), raw_path, &what("raw path deviation"));
        let dt = t[1] - t[0];
        let orientation = smooth_poses
            .iter()
            .zip(smooth.column("path_t_s"))
            .map(|((_, rotation), path_time)| {
                let k = ((path_time / dt).floor().max(0.0) as usize).min(raw_poses.len() - 2);
                let fraction = ((path_time - k as f64 * dt) / dt).clamp(0.0, 1.0);
                let (a, b) = (raw_poses[k].1, raw_poses[k + 1].1);
                let between = Rotation3::from_scaled_axis(rotation_log(&(a.inverse() * b)) * fraction);
                rotation_log(&(rotation * (a * between).inverse())).norm()
            })
            .fold(0.0, f64::max);
        let printed = cell("max orientation deviation from raw (rad)");
        let value: f64 = printed.parse().unwrap();
        // Angles of 1e-10 rad between nearly equal rotations carry round-off of ~1e-16 rad.
        assert!((value - orientation).abs() <= 1e-3 * orientation + 1e-15, "{controller}: orientation {printed} vs {orientation}");
        for (label, prefix, suffix, limit) in [
            ("peak velocity (% of limit)", "qd", "rad_s", (|l: &rp_planner::JointLimits| l.velocity) as fn(&rp_planner::JointLimits) -> f64),
            ("peak acceleration (% of limit)", "qdd", "rad_s2", |l| l.acceleration),
        ] {
            let peaks = Recomputed::peaks(samples, dof, |row, j| {
                smooth.number(row, &format!("{prefix}{}_{suffix}", j + 1)).abs() / limit(&joints[j].limits)
            });
            assert_peak_cell(&cell(label), &peaks, 100.0, problem, &what(label));
        }
        let jerk_peaks = Recomputed::peaks(samples - 1, dof, |i, j| {
            let name = format!("qdd{}_rad_s2", j + 1);
            (smooth.number(i + 1, &name) - smooth.number(i, &name)).abs() / (ts[i + 1] - ts[i]) / joints[j].limits.jerk
        });
        assert_peak_cell(&cell("peak jerk (% of limit)"), &jerk_peaks, 100.0, problem, &what("peak jerk"));
        recomputed.push(r);
    }
    let labels: BTreeSet<String> = table.rows.keys().cloned().collect();
    assert_eq!(labels, checked, "every figure of the table is recomputed");
    recomputed
}

/// The paragraph on `controller` in `md`.
fn paragraph<'a>(md: &'a str, controller: &str) -> &'a str {
    let start = md.find(&format!("**{controller}.** ")).unwrap_or_else(|| panic!("no paragraph on {controller}"));
    let text = &md[start..];
    &text[..text.find("\n\n").unwrap_or(text.len())]
}

/// The angles the paragraphs talk about, and how to get them from a row (deg).
fn watched(csv: &Csv, row: usize, label: &str) -> f64 {
    let q = |j: usize| csv.number(row, &format!("q{j}_rad"));
    match label {
        "q2 tilt" => q(2),
        "q3 waist" => q(3),
        "q4+q5+q6" => q(4) + q(5) + q(6),
        other => panic!("unknown angle {other}"),
    }
    .to_degrees()
}

fn number_before(text: &str, unit: &str) -> f64 {
    let end = text.find(unit).unwrap_or_else(|| panic!("no `{unit}` in `{text}`"));
    text[..end].trim().replace('−', "-").parse().unwrap_or_else(|_| panic!("not a number before `{unit}` in `{text}`"))
}

/// Checks the claims of one run's paragraph against its CSVs.
fn check_paragraph(text: &str, r: &Recomputed, problem: &Problem, what: &str) {
    let raw = &r.raw;
    let t = raw.column("t_s");
    let w = raw.column("manipulability");
    let (k, w_min) = argmin(&w);
    // "falls to W in³ at step K (t = T s)", unless the minimum is at the start or the end.
    let claim = format!(" in³ at step {k} (t = ");
    match text.find(&claim) {
        Some(at) => {
            let value = &text[text[..at].rfind("falls to ").expect("falls to") + "falls to ".len()..at];
            assert_printed(value, w_min, &format!("{what}: min w in the paragraph"));
            assert_printed(&text[at + claim.len()..], t[k], &format!("{what}: time of min w"));
        }
        None if k == 0 => assert!(text.contains("w is smallest at the start"), "{what}: {text}"),
        None => assert!(k == w.len() - 1 && text.contains(&format!("at the end (step {k},")), "{what}: min of w at step {k}: {text}"),
    }

    // Each watched angle is mentioned once: staying at a multiple of 180°, staying between two
    // values without passing one, or passing through them at given steps.
    for label in ["q2 tilt", "q3 waist", "q4+q5+q6"] {
        let values: Vec<f64> = (0..raw.rows.len()).map(|row| watched(raw, row, label)).collect();
        if let Some(at) = text.find(&format!("{label} passes ")) {
            let mut rest = &text[at + label.len() + " passes ".len()..];
            let mut count = 0;
            while let Some(item) = rest.strip_prefix("through ") {
                let end = item.find(')').expect("closing parenthesis");
                let phrase = &item[..end];
                let multiple = number_before(phrase, "°");
                let time = number_before(&phrase[phrase.find("t = ").unwrap() + 4..], " s");
                let step: usize = phrase[phrase.find("(step ").unwrap() + 6..].parse().unwrap();
                let side = |v: f64| (v - multiple).signum();
                assert_ne!(side(values[step - 1]), side(values[step]), "{what}: {label} passes {multiple}° at step {step}");
                assert!((time - t[step]).abs() < 1e-9, "{what}: {label} crossing time");
                count += 1;
                rest = &item[end + 1..];
                rest = rest.strip_prefix(", ").or_else(|| rest.strip_prefix(" and ")).unwrap_or(rest);
            }
            assert!(count > 0, "{what}: {label} passes nothing");
        } else if let Some(at) = text.find(&format!("{label} stays between ")) {
            let rest = text[at + label.len() + " stays between ".len()..].replace('−', "-");
            let (low, high) = rest.split_once("° and ").expect("two bounds");
            let (min, max) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            assert_printed(low, min, &format!("{what}: {label} low"));
            assert_printed(high.split('°').next().unwrap(), max, &format!("{what}: {label} high"));
            assert_eq!((min / 180.0).floor(), (max / 180.0).floor(), "{what}: {label} passes a multiple of 180°");
        } else if let Some(at) = text.find(&format!("{label} ranges from ")) {
            // Within 0.5° of a multiple of 180°, but not beyond it on both sides.
            let rest = text[at + label.len() + " ranges from ".len()..].replace('−', "-");
            let (low, rest) = rest.split_once("° to ").expect("two bounds");
            let (high, rest) = rest.split_once("° (it ").expect("where it comes near");
            let (min, max) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            assert_printed(low, min, &format!("{what}: {label} low"));
            assert_printed(high, max, &format!("{what}: {label} high"));
            let (place, rest) = rest.split_once(" within 0.5° of ").expect("near a multiple");
            let multiple: f64 = rest.split('°').next().unwrap().parse().unwrap();
            let near = |v: f64| (v - multiple).abs() <= 0.5;
            match place {
                "starts" => assert!(near(values[0]), "{what}: {label} starts near {multiple}°"),
                "ends" => assert!(near(values[values.len() - 1]), "{what}: {label} ends near {multiple}°"),
                _ => assert!(values.iter().any(|&v| near(v)), "{what}: {label} comes near {multiple}°"),
            }
            assert!(!values.iter().any(|&v| v > multiple + 0.5) || !values.iter().any(|&v| v < multiple - 0.5), "{what}: {label} passes {multiple}°");
        } else {
            let stays = text.find(&format!("{label} stays at ")).map(|at| at + label.len() + " stays at ".len());
            let listed = |joiner: &str| text.find(&format!("{joiner}{label} at ")).map(|at| at + joiner.len() + label.len() + " at ".len());
            let stays = stays.or_else(|| listed(" and ")).or_else(|| listed(", "));
            let at = stays.unwrap_or_else(|| panic!("{what}: nothing said about {label}: {text}"));
            let multiple = number_before(&text[at..], "°");
            assert!(text[at..].contains("(within 0.5°) throughout"));
            assert!(values.iter().all(|v| (v - multiple).abs() <= 0.5), "{what}: {label} leaves {multiple}°");
        }
    }

    // Limits: either none exceeded, or each violating joint named with its worst excess.
    let positions = r.position_excesses(problem);
    let rates = r.rate_excesses(problem);
    if positions.1.is_empty() && rates.1.is_empty() {
        assert!(text.contains("stays within every position and rate limit"), "{what}");
    }
    for (kind, (records, per_joint), unit) in [("position", &positions, "deg"), ("rate", &rates, "deg/s")] {
        let Some(at) = text.find(&format!("It exceeds {kind} limits at ")) else {
            assert!(per_joint.is_empty(), "{what}: {kind} violations not told");
            continue;
        };
        let sentence = &text[at..at + text[at..].find(").").expect("sentence end") + 1];
        assert!(sentence.contains(&format!("limits at {records} steps:")), "{what}: {sentence}");
        for (&joint, excess) in per_joint {
            let name = format!("q{} {} by up to ", joint + 1, problem.robot.joints[joint].name);
            let phrase = &sentence[sentence.find(&name).unwrap_or_else(|| panic!("{what}: {name} missing: {sentence}")) + name.len()..];
            assert_printed(phrase, excess.worst.to_degrees(), &format!("{what}: {kind} excess of joint {}", joint + 1));
            assert!(phrase.starts_with(&format!("{} {unit} past its {}", phrase.split_whitespace().next().unwrap(), excess.side)));
            assert!(phrase.contains(&format!("(at step {}, t = ", excess.worst_step)), "{what}: {phrase}");
            assert!(phrase.contains(&format!("; {} steps beyond)", excess.steps)) || (excess.steps == 1 && phrase.contains("; 1 step beyond)")));
        }
    }

    if let Some(smooth) = &r.smoothed {
        let ts = smooth.column("t_s");
        let at = text.find("Smoothing (time scaling) takes ").expect("smoothing sentence") + "Smoothing (time scaling) takes ".len();
        assert_printed(&text[at..], ts[ts.len() - 1], &format!("{what}: smoothed duration"));
    }
}

/// Runs `compare` on one problem into `out` and checks the report against the CSVs.
fn compare_and_check(problem_file: &str, work: &Path) -> (PathBuf, Vec<Recomputed>) {
    let path = repository().join("problems").join(problem_file);
    let out = work.join(problem_file.trim_end_matches(".toml"));
    let output = compare(&[path.to_str().unwrap(), "--out", out.to_str().unwrap()], work);
    assert_success(&output);
    let stdout = String::from_utf8_lossy(&output.stdout);
    for controller in CONTROLLERS {
        assert!(stdout.contains(&format!("{controller}: ")), "console summary of {controller}: {stdout}");
    }
    let problem = Problem::from_file(&path).expect("valid");
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    let recomputed = check_table(&out, &problem, &Table::parse(&md));
    for (controller, r) in CONTROLLERS.iter().zip(&recomputed) {
        check_paragraph(paragraph(&md, controller), r, &problem, &format!("{problem_file} {controller}"));
    }
    (out, recomputed)
}

#[test]
fn every_figure_and_claim_of_the_report_follows_from_the_csvs() {
    let work = tempfile::tempdir().expect("temp dir");
    let (out, _) = compare_and_check("paper_example1.toml", work.path());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    // The paper's finding (Fig. 11): under the plain pseudo-inverse the waist passes through
    // 0° while the tilt stays at 0°, i.e. into singular state 2; the others keep the waist
    // away from it.
    assert!(paragraph(&md, "pinv").contains("q3 waist passes through 0° at t = "), "{md}");
    assert!(paragraph(&md, "pinv").contains("singular state 2"));
    for controller in ["projection", "qp"] {
        assert!(!paragraph(&md, controller).contains("q3 waist passes"), "{controller}");
    }
    let mut files: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    files.sort();
    let mut expected: Vec<String> = CONTROLLERS.iter().flat_map(|c| [format!("{c}.csv"), format!("{c}_smoothed.csv")]).collect();
    expected.extend(["report.html".to_string(), "report.md".to_string()]);
    expected.sort();
    assert_eq!(files, expected, "the CSVs of run, the two reports and no temporary file");

    // Example 2: the maximisation turns the tilt toward positive angles (Figs. 12, 13).
    let (out, recomputed) = compare_and_check("paper_example2.toml", work.path());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for (controller, r) in CONTROLLERS.iter().zip(&recomputed).skip(1) {
        assert!(paragraph(&md, controller).contains("q2 tilt passes through 0°"), "{controller}");
        let w = r.raw.column("manipulability");
        assert!(w[w.len() - 1] > w[0], "{controller}: w rises along the path");
    }

    // The tight robot, where projection passes position limits: the violations cells and
    // sentences name the joints.
    let (_, recomputed) = compare_and_check("tight_example1.toml", work.path());
    assert!(!recomputed[1].position_excesses(&Problem::from_file(&repository().join("problems/tight_example1.toml")).unwrap()).1.is_empty());
}

#[test]
fn the_page_is_self_contained_and_shows_the_same_figures_and_words() {
    let work = tempfile::tempdir().expect("temp dir");
    let path = repository().join("problems").join("tight_example1.toml");
    let output = compare(&[path.to_str().unwrap(), "--out", "out"], work.path());
    assert_success(&output);
    let md = std::fs::read_to_string(work.path().join("out/report.md")).unwrap();
    let html = std::fs::read_to_string(work.path().join("out/report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    for forbidden in ["http://", "https://", "src=", "<link", "@import", "<iframe", "fetch(", "XMLHttpRequest"] {
        assert!(!html.contains(forbidden), "page contains `{forbidden}`");
    }
    let escape = |text: &str| text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\'', "&#39;");
    let table = Table::parse(&md);
    for (label, cells) in &table.rows {
        let row_start = html.find(&format!("<td>{}</td>", escape(label))).unwrap_or_else(|| panic!("row {label} not in the page"));
        let row = &html[row_start..row_start + html[row_start..].find("</tr>").unwrap()];
        for cell in cells {
            assert!(row.contains(&format!(">{}</td>", escape(cell))), "{label}: `{cell}` not in `{row}`");
        }
    }
    for controller in CONTROLLERS {
        let text = paragraph(&md, controller).trim_start_matches(&format!("**{controller}.** ")).replace("\\|", "|");
        assert!(html.contains(&escape(&text)), "the paragraph on {controller} is on the page");
    }
    // The tight problem's finding: projection passes the elbow's and the wrist roll's limits,
    // and the page marks it.
    let projection = paragraph(&md, "projection");
    assert!(projection.contains("q5 elbow by up to") && projection.contains("q7 wrist_roll by up to"), "{projection}");
    assert!(html.contains(r#"<td class="bad">"#));
    for id in ["chart-task-residual", "chart-smoothing-time", "chart-seam-deviation"] {
        assert!(html.contains(&format!(r#"id="{id}""#)), "{id}");
    }
}

#[test]
fn a_failing_comparison_writes_nothing() {
    let work = tempfile::tempdir().expect("temp dir");
    let robot = repository().join("problems").join("rhino_xr3_positioner.toml");
    let no_seam = work.path().join("no_seam.toml");
    std::fs::write(&no_seam, format!("robot_file = \"{}\"\n[start]\njoints = [0, 0, 0, 0, 0, 0, 0]\n", robot.display())).unwrap();
    let output = compare(&[no_seam.to_str().unwrap(), "--out", "out"], work.path());
    assert_eq!(output.status.code(), Some(1), "bad input refuses the comparison");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("no_seam.toml") && stderr.contains("seam"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    assert!(!work.path().join("out").exists(), "a failed compare made its output directory");

    // With --all, one bad file stops everything, even the problems that would have worked.
    let problems = work.path().join("problems");
    std::fs::create_dir(&problems).unwrap();
    let example = std::fs::read_to_string(repository().join("problems/paper_example1.toml"))
        .unwrap()
        .replace("robot_file = \"rhino_xr3_positioner.toml\"", &format!("robot_file = \"{}\"", robot.display()));
    std::fs::write(problems.join("a_good.toml"), &example).unwrap();
    std::fs::write(problems.join("b_bad.toml"), format!("{example}\n[controller.qp]\ndamping = -1.0\n")).unwrap();
    let output = compare(&["--all", "problems", "--out", "out"], work.path());
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("b_bad.toml") && stderr.contains("controller.qp.damping"), "{stderr}");
    assert!(!work.path().join("out").exists(), "nothing written for a_good.toml either");
}

/// `report.md` without its wall-clock lines: the solve-time rows and the timing paragraph.
fn without_timing_lines(md: &str) -> Vec<&str> {
    md.lines().filter(|line| !line.contains("µs")).collect()
}

/// `report.html` without its wall-clock parts: elements of class `timing`.
fn without_timing_elements(html: &str) -> String {
    let mut out = html.to_string();
    for (open, close) in [("<tr class=\"timing\">", "</tr>"), ("<p class=\"timing\">", "</p>"), ("<section id=\"solve-time\" class=\"timing\">", "</section>")] {
        while let Some(start) = out.find(open) {
            let end = start + out[start..].find(close).expect("closed") + close.len();
            out.replace_range(start..end, "");
        }
    }
    out
}

#[test]
fn the_committed_results_are_what_compare_all_writes_today() {
    let work = tempfile::tempdir().expect("temp dir");
    let output = compare(&["--all", repository().join("problems").to_str().unwrap(), "--out", "results"], work.path());
    assert_success(&output);
    let fresh = work.path().join("results");
    let committed = repository().join("results");
    let mut dirs: Vec<String> = std::fs::read_dir(&fresh).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    dirs.sort();
    assert_eq!(
        dirs,
        ["arc_rounded_corner", "downhand_flange", "paper_example1", "paper_example2", "points_file_s_curve", "tight_example1", "ur10e_fillet_weld", "ur10e_flange_downhand", "ur10e_flange_weld"],
        "every shipped problem with a seam"
    );
    let regenerate = "regenerate with `cargo run --release -- compare --all problems/ --out results/`";
    for dir in &dirs {
        let mut names: Vec<String> = std::fs::read_dir(fresh.join(dir)).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        names.sort();
        for name in names {
            let (new, old) = (fresh.join(dir).join(&name), committed.join(dir).join(&name));
            assert!(old.exists(), "results/{dir}/{name} is not committed; {regenerate}");
            let what = format!("results/{dir}/{name} is out of date; {regenerate}");
            if name.ends_with(".csv") {
                let (new, old) = (Csv::read(&new), Csv::read(&old));
                assert_eq!(new.header, old.header, "{what}");
                assert_eq!(new.rows.len(), old.rows.len(), "{what}");
                let skip = new.header.iter().position(|h| h == "solve_us");
                for (row, (a, b)) in new.rows.iter().zip(&old.rows).enumerate() {
                    let differ = a.iter().zip(b.iter()).enumerate().any(|(i, (x, y))| Some(i) != skip && x != y);
                    assert!(!differ, "{what} (row {row})");
                }
            } else if name == "report.md" {
                let (new, old) = (std::fs::read_to_string(&new).unwrap(), std::fs::read_to_string(&old).unwrap());
                assert_eq!(without_timing_lines(&new), without_timing_lines(&old), "{what}");
            } else {
                let (new, old) = (std::fs::read_to_string(&new).unwrap(), std::fs::read_to_string(&old).unwrap());
                assert!(without_timing_elements(&new) == without_timing_elements(&old), "{what}");
            }
        }
    }
}

/// The rows of a CSV whose tracking errors are beyond the seam's default bounds (1 % of the
/// paper robot's length scale, 5°).
fn beyond_bounds(csv: &Csv, problem: &Problem) -> Vec<usize> {
    let bounds = problem.seam.as_ref().expect("seam").bounds();
    (0..csv.rows.len())
        .filter(|&row| csv.number(row, "position_error_in") > bounds.position || csv.number(row, "orientation_error_rad") > bounds.orientation)
        .collect()
}

#[test]
fn a_controller_that_loses_the_seam_is_reported_up_to_there_and_exits_3() {
    // Every controller loses this seam (it turns down out of the workspace), each at its own
    // step and for its own reason.
    let work = tempfile::tempdir().expect("temp dir");
    let robot = repository().join("problems").join("rhino_xr3_positioner.toml");
    let case = std::fs::read_to_string(repository().join("tests/bad_inputs/run_seam_leaves_workspace.toml"))
        .unwrap()
        .replace("robot_file = \"rhino_xr3_positioner.toml\"", &format!("robot_file = \"{}\"", robot.display()));
    let path = work.path().join("leaves.toml");
    std::fs::write(&path, &case).unwrap();
    let output = compare(&[path.to_str().unwrap(), "--out", "out"], work.path());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("error: reports written, but 3 runs lost the seam: leaves.toml: pinv at step "), "{stderr}");

    let out = work.path().join("out");
    let problem = Problem::from_file(&path).expect("valid");
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md written");
    let html = std::fs::read_to_string(out.join("report.html")).expect("report.html written");
    let table = Table::parse(&md);
    check_table(&out, &problem, &table);
    let limit = problem.robot.joints[0].limits.velocity;
    for (c, controller) in CONTROLLERS.iter().enumerate() {
        // The run is cut at the first step beyond the bound, recomputed from its own CSV.
        let csv = Csv::read(&out.join(format!("{controller}.csv")));
        let last = csv.rows.len() - 1;
        assert_eq!(beyond_bounds(&csv, &problem), [last], "{controller}: only the last step is beyond the bound");
        assert!(!out.join(format!("{controller}_smoothed.csv")).exists(), "{controller}: a failed run is not smoothed");
        assert!(table.cell("outcome", c).starts_with("FAILED"), "{controller}: checked in check_table");
        assert!(stderr.contains(&format!("{controller} at step {last}")), "{stderr}");

        // The paragraph names what blocked it there: the joints beyond a position limit or at
        // the rate limit (from the CSV's last two commands) and sigma_min.
        let text = paragraph(&md, controller);
        assert!(text.starts_with(&format!("**{controller}.** FAILED, step {last} (t = ")), "{controller}: {text}");
        let blocked = &text[text.find(&format!("Blocked at step {last}: ")).expect("a blocking cause")..];
        assert!(blocked.contains(&format!("sigma_min = {:.3e}", csv.number(last, "sigma_min"))), "{controller}: {blocked}");
        let dof = problem.robot.dof();
        let rates: Vec<Vec<f64>> = (last - 1..=last).map(|row| csv.joints(row, "qd", "rad_s", dof)).collect();
        let q = csv.joints(last, "q", "rad", dof);
        for (j, joint) in problem.robot.joints.iter().enumerate() {
            let label = format!("q{} {}", j + 1, joint.name);
            let saturated = rates.iter().any(|r| r[j].abs() >= limit * (1.0 - 1e-6));
            let rate_part = blocked.split("at or above the rate limit: ").nth(1).map_or("", |s| s.split(';').next().unwrap());
            assert_eq!(rate_part.split(", ").any(|l| l == label), saturated, "{controller}: {label} at the rate limit? {blocked}");
            let beyond = q[j] < joint.limits.min || q[j] > joint.limits.max;
            if beyond {
                assert!(blocked.contains(&format!("{label} beyond its")), "{controller}: {label} beyond a limit: {blocked}");
            }
        }
        assert!(html.contains(&format!("{controller}: FAILED, lost the seam")), "{controller}: marked in the flag chart");
    }
    // qp keeps every limit and follows the seam to the edge of the workspace: the closed form
    // finds no solution there at any tilt (tests/run_checks.rs checks the step independently).
    let qp = paragraph(&md, "qp");
    assert!(qp.contains("is out of reach at every tilt within limits"), "{qp}");
    assert!(md.contains("Lost the seam: pinv (at step "), "the comparison says so");
}
