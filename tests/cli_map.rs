//! `rp-planner map`, run as a binary in a temporary directory: the CSV against forward
//! kinematics, the SVG as XML, thread-count independence, `--all`, and bad map files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rp_planner::ik::TILT_JOINT;
use rp_planner::kinematics::{Configuration, rotation_from_euler_zyx};
use rp_planner::{JointVector, Problem};

fn robot_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems").join("rhino_xr3_positioner.toml")
}

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rp-planner")).current_dir(dir).arg("map").args(args).output().expect("the binary runs")
}

#[track_caller]
fn succeeded(output: &Output) {
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
}

/// Writes `dir/name`: a map of the paper's robot whose `[map]` table holds `map` and whose
/// `[map.section]` holds `section`.
fn write_map(dir: &Path, name: &str, map: &str, section: &str) -> PathBuf {
    let text = format!("robot_file = \"{}\"\n[map]\n{map}\n[map.section]\n{section}\n", robot_file().display());
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write map file");
    path
}

/// A vertical-torch X-Y section at tilt 0 with the family taken at q1 = 0 (the paper's case
/// 1, singular along Y = 0), over X up to 12 in so that part of it is unreachable.
fn case1_like(dir: &Path, name: &str, (columns, rows): (usize, usize)) -> PathBuf {
    let section = format!(
        "fixed = \"z\"\nat = 2.0\nx = {{ min = -8.0, max = 12.0, points = {columns} }}\n\
         y = {{ min = -6.0, max = 6.0, points = {rows} }}\norientation = [0.0, 0.0, 0.0]\ntilt = 0.0"
    );
    write_map(dir, name, "title = \"Test: singular along Y = 0\"\nfamily_table_angle = 0.0", &section)
}

/// A horizontal torch along +X and the tilt at −15° on an X-Z section over X up to 40 in, the far
/// part out of reach.
fn far_section(dir: &Path, name: &str, (columns, rows): (usize, usize)) -> PathBuf {
    let section = format!(
        "fixed = \"y\"\nat = 1.0\nx = {{ min = -8.0, max = 40.0, points = {columns} }}\n\
         z = {{ min = 0.0, max = 8.0, points = {rows} }}\norientation = [0.0, 90.0, 0.0]\ntilt = -15.0"
    );
    write_map(dir, name, "title = \"Test: X-Z section reaching out of reach\"", &section)
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).expect("map.csv");
    let header = reader.headers().expect("header").iter().map(String::from).collect();
    let rows = reader.records().map(|r| r.expect("row").iter().map(String::from).collect()).collect();
    (header, rows)
}

/// Checks every row of a section map's CSV: a reachable row's w is the manipulability of its
/// joint vector, whose tool pose lies on the section at the row's coordinates with the fixed
/// orientation and tilt; an unreachable row has no joint vector, w or σ_min.
fn check_section_csv(path: &Path, fixed: (usize, f64), axes: (usize, usize), euler_deg: [f64; 3], tilt_deg: f64) -> (usize, usize) {
    let robot = Problem::builtin_default().expect("built-in").robot;
    let (header, rows) = read_csv(path);
    let (mut reached, mut unreached) = (0, 0);
    for row in &rows {
        let number = |k: usize| row[k].parse::<f64>().unwrap_or_else(|_| panic!("`{}` in column {}", row[k], header[k]));
        match row[11].as_str() {
            "true" => {
                reached += 1;
                let mut q = JointVector::zeros();
                for k in 0..7 {
                    q[k] = number(2 + k);
                }
                let configuration = Configuration::new(&robot.chain, &q);
                assert_eq!(number(9), configuration.manipulability(), "w of row {row:?}");
                let mut position = nalgebra::Vector3::zeros();
                position[fixed.0] = fixed.1;
                position[axes.0] = number(0);
                position[axes.1] = number(1);
                let tool = configuration.frames().tool();
                assert!((tool.translation.vector - position).norm() <= 1e-9, "tool point of row {row:?}");
                let [a, b, g] = euler_deg.map(f64::to_radians);
                assert!((tool.rotation.matrix() - rotation_from_euler_zyx(a, b, g).matrix()).norm() <= 1e-9, "orientation of row {row:?}");
                assert_eq!(q[TILT_JOINT], tilt_deg.to_radians(), "tilt of row {row:?}");
                assert_eq!(row[13], "reachable");
            }
            "false" => {
                unreached += 1;
                assert!(row[2..11].iter().all(String::is_empty), "an unreachable row with numbers: {row:?}");
                assert_ne!(row[13], "reachable");
            }
            other => panic!("reachable = `{other}`"),
        }
    }
    (reached, unreached)
}

#[test]
fn the_csv_names_its_units_and_every_w_is_that_of_its_joint_vector_on_the_section() {
    let dir = tempfile::tempdir().expect("temp dir");
    let map = case1_like(dir.path(), "case1.toml", (11, 7));
    succeeded(&run(dir.path(), &[map.to_str().unwrap(), "--out", "out"]));
    let csv = dir.path().join("out/map.csv");
    let (header, _) = read_csv(&csv);
    let expected: Vec<String> = ["x_in", "y_in"]
        .into_iter()
        .map(String::from)
        .chain((1..=7).map(|k| format!("q{k}_rad")))
        .chain(["manipulability", "sigma_min", "reachable", "degenerate", "status"].map(String::from))
        .collect();
    assert_eq!(header, expected);
    let (reached, unreached) = check_section_csv(&csv, (2, 2.0), (0, 1), [0.0; 3], 0.0);
    assert!(reached >= 30 && unreached >= 10, "{reached} reached, {unreached} not");

    let far = far_section(dir.path(), "far.toml", (13, 5));
    succeeded(&run(dir.path(), &[far.to_str().unwrap(), "--out", "far"]));
    let csv = dir.path().join("far/map.csv");
    let (header, rows) = read_csv(&csv);
    assert_eq!(&header[..2], ["x_in", "z_in"]);
    let (reached, unreached) = check_section_csv(&csv, (1, 1.0), (0, 2), [0.0, 90.0, 0.0], -15.0);
    assert!(reached >= 10 && unreached >= 10, "{reached} reached, {unreached} not");
    assert!(rows.iter().any(|r| r[13] == "out_of_reach"));
}

#[test]
fn the_output_is_the_same_with_one_and_with_two_threads() {
    let dir = tempfile::tempdir().expect("temp dir");
    let map = case1_like(dir.path(), "case1.toml", (21, 13));
    let map = map.to_str().unwrap();
    succeeded(&run(dir.path(), &[map, "--out", "one", "--threads", "1"]));
    succeeded(&run(dir.path(), &[map, "--out", "two", "--threads", "2"]));
    for file in ["map.csv", "map.svg"] {
        let one = std::fs::read(dir.path().join("one").join(file)).expect("one");
        let two = std::fs::read(dir.path().join("two").join(file)).expect("two");
        assert!(one == two, "{file} differs between 1 and 2 threads");
    }
}

/// Elements with `class` among the descendants of `node`.
fn with_class<'a>(node: roxmltree::Node<'a, 'a>, class: &str) -> Vec<roxmltree::Node<'a, 'a>> {
    node.descendants().filter(|n| n.attribute("class").is_some_and(|c| c.split_whitespace().any(|c| c == class))).collect()
}

#[test]
fn the_svg_is_well_formed_with_bands_iso_lines_labels_unreachable_and_singular_regions() {
    let dir = tempfile::tempdir().expect("temp dir");
    let map = case1_like(dir.path(), "case1.toml", (41, 25));
    succeeded(&run(dir.path(), &[map.to_str().unwrap(), "--out", "out"]));
    let text = std::fs::read_to_string(dir.path().join("out/map.svg")).expect("map.svg");
    let document = roxmltree::Document::parse(&text).expect("well-formed XML");
    let root = document.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(root.tag_name().namespace(), Some("http://www.w3.org/2000/svg"));
    let by_id = |id: &str| document.descendants().find(|n| n.attribute("id") == Some(id)).unwrap_or_else(|| panic!("no #{id}"));

    let texts: Vec<String> = document.descendants().filter(|n| n.has_tag_name("text")).map(|n| n.text().unwrap_or("").to_string()).collect();
    for wanted in ["Test: singular along Y = 0", "X (in)", "Y (in)", "w (in³)"] {
        assert!(texts.iter().any(|t| t == wanted), "no text `{wanted}` in {texts:?}");
    }
    assert!(texts.iter().any(|t| t.starts_with("singular: w < 8.824 in³")), "the legend states the threshold: {texts:?}");
    assert!(texts.iter().any(|t| t.starts_with("unreachable")), "{texts:?}");

    let bands = with_class(by_id("bands"), "band");
    assert!(bands.len() >= 4, "{} bands", bands.len());
    assert!(with_class(by_id("colour-scale"), "scale-band").len() >= bands.len(), "a scale block for every band drawn");
    let unreachable = with_class(by_id("unreachable"), "unreachable");
    assert!(unreachable.iter().all(|n| n.attribute("d").is_some_and(|d| d.contains('M'))), "unreachable cells drawn");
    assert!(!with_class(by_id("singular"), "singular-region").is_empty());
    let curves = with_class(by_id("singular"), "singular-curve");
    assert!(curves.len() >= 2, "the singular band along Y = 0 has two edges, got {}", curves.len());
    let iso_lines = with_class(by_id("iso-lines"), "iso-line");
    assert!(iso_lines.len() >= 4, "{} iso-lines", iso_lines.len());

    // Labels: each names a drawn level, and no two overlap (a label's extent is at most its
    // text's width, 0.6 em per character).
    let levels: Vec<&str> = iso_lines.iter().filter_map(|n| n.attribute("data-level")).collect();
    let labels: Vec<(f64, f64, f64)> = with_class(by_id("iso-labels"), "iso-label")
        .iter()
        .map(|n| {
            assert!(levels.contains(&n.attribute("data-level").expect("data-level")), "a label of an undrawn level");
            let number = |name: &str| n.attribute(name).and_then(|v| v.parse::<f64>().ok()).expect("x, y, font-size");
            let half_width = 0.5 * 0.6 * number("font-size") * n.text().unwrap_or("").chars().count() as f64;
            (number("x"), number("y"), half_width)
        })
        .collect();
    assert!(labels.len() >= 4, "{} labels", labels.len());
    for (k, a) in labels.iter().enumerate() {
        for b in &labels[k + 1..] {
            assert!((a.0 - b.0).hypot(a.1 - b.1) >= a.2 + b.2, "labels at ({}, {}) and ({}, {}) overlap", a.0, a.1, b.0, b.1);
        }
    }
}

#[test]
fn all_computes_every_map_file_of_a_directory_into_a_subdirectory_named_after_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let maps = dir.path().join("maps");
    std::fs::create_dir(&maps).expect("maps dir");
    case1_like(&maps, "first.toml", (5, 5));
    far_section(&maps, "far.toml", (13, 5));
    std::fs::write(maps.join("notes.txt"), "not a map").expect("write");
    let output = run(dir.path(), &["--all", "maps", "--out", "results"]);
    succeeded(&output);
    for name in ["first", "far"] {
        for file in ["map.csv", "map.svg"] {
            assert!(dir.path().join("results").join(name).join(file).is_file(), "results/{name}/{file}");
        }
    }
    assert_eq!(std::fs::read_dir(dir.path().join("results")).expect("results").count(), 2);
    assert_eq!(String::from_utf8_lossy(&output.stdout).lines().count(), 2, "one line per map");
}

#[test]
fn all_validates_every_file_before_computing_any() {
    let dir = tempfile::tempdir().expect("temp dir");
    let maps = dir.path().join("maps");
    std::fs::create_dir(&maps).expect("maps dir");
    case1_like(&maps, "a_good.toml", (5, 5));
    std::fs::write(maps.join("b_bad.toml"), format!("robot_file = \"{}\"\n[map]\ntitle = \"bad\"\n", robot_file().display())).expect("write");
    let output = run(dir.path(), &["--all", "maps", "--out", "results"]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("b_bad.toml") && stderr.contains("map.section"), "{stderr}");
    assert!(!dir.path().join("results").exists(), "nothing written");
}

#[test]
fn a_long_map_draws_no_progress_bar_when_stderr_is_not_a_terminal() {
    let dir = tempfile::tempdir().expect("temp dir");
    // 161 × 131 = 21 091 points: above the size that gets a progress bar.
    let map = far_section(dir.path(), "long.toml", (161, 131));
    let output = run(dir.path(), &[map.to_str().unwrap(), "--out", "out"]);
    succeeded(&output);
    assert!(output.stderr.is_empty(), "stderr: {}", String::from_utf8_lossy(&output.stderr));
}

#[test]
fn a_map_of_the_ur10e_urdf_cell_runs_through_the_binary_numerically() {
    let dir = tempfile::tempdir().expect("temp dir");
    let problems = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let text = format!(
        "robot_file = \"{}\"\n[map]\ntitle = \"UR10e\"\n[map.section]\nfixed = \"z\"\nat = 25.0\n\
         x = {{ min = -300.0, max = 2600.0, points = 4 }}\ny = {{ min = -300.0, max = 300.0, points = 3 }}\n\
         orientation = [-90.0, 0.0, 135.0]\ntilt = 10.0\n",
        problems.join("ur10e_positioner.toml").display()
    );
    std::fs::write(dir.path().join("ur.toml"), text).expect("write");
    let output = run(dir.path(), &["ur.toml", "--out", "out"]);
    succeeded(&output);
    let robot = Problem::from_file(&problems.join("ur10e_positioner.toml")).expect("valid").robot;
    let (header, rows) = read_csv(&dir.path().join("out").join("map.csv"));
    assert_eq!(rows.len(), 12);
    let column = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{name} in {header:?}"));
    let (w, status) = (column("manipulability"), column("status"));
    let mut statuses: Vec<&str> = rows.iter().map(|r| r[status].as_str()).collect();
    for row in rows.iter().filter(|r| r[status] == "reachable") {
        let mut q = JointVector::zeros();
        for k in 0..8 {
            q[k] = row[2 + k].parse().expect("q");
        }
        let configuration = Configuration::new(&robot.chain, &q);
        assert_eq!(row[w].parse::<f64>().expect("w"), configuration.manipulability());
        let position = nalgebra::Vector3::new(row[0].parse().expect("x"), row[1].parse().expect("y"), 25.0);
        assert!((configuration.frames().tool_point() - position).norm() <= 1e-9, "{row:?}");
        assert_eq!(q[1], 10f64.to_radians(), "the tilt, joint 2 of the UR10e cell");
    }
    statuses.sort_unstable();
    statuses.dedup();
    // X = 2600 mm is out of the arm's reach (no start converges); the rest is reached.
    assert_eq!(statuses, ["not_found", "reachable"], "{rows:?}");
}
