//! `[seam]` from a problem file: `points_file` (a CSV beside the problem) and `arc_via`, their
//! messages (naming the file, the row and the column), and the shipped examples.

mod common;

use common::{repository};

use std::path::{Path, PathBuf};

use common::assert_close;
use rp_planner::Problem;

/// A directory holding the paper robot, a problem with `seam_body` as its `[seam]` (speed and
/// dt added) and, when given, `seam.csv`.
fn problem_dir(seam_body: &str, csv: Option<&[u8]>) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(repository().join("problems/rhino_xr3_positioner.toml"), dir.path().join("rhino_xr3_positioner.toml")).unwrap();
    if let Some(csv) = csv {
        std::fs::write(dir.path().join("seam.csv"), csv).unwrap();
    }
    let problem = dir.path().join("problem.toml");
    let text = format!("robot_file = \"rhino_xr3_positioner.toml\"\n[seam]\n{seam_body}\nspeed = 0.5\ndt = 0.04\n");
    std::fs::write(&problem, text).unwrap();
    (dir, problem)
}

fn error_of(problem: &Path) -> String {
    let message = Problem::from_file(problem).expect_err("invalid").to_string();
    assert!(!message.contains('\n'), "one line: {message}");
    message
}

const HEADER: &str = "x,y,z,alpha,beta,gamma\n";

#[test]
fn a_points_file_gives_the_seam_of_the_same_points_inline() {
    let rows = "4, 4, 2, 0, -45, 0\n4.5,0,2.5,10,-40,5\n 4 , -4 , 2 , 0 , -45 , 0 \n";
    let (_dir, from_file) = problem_dir("points_file = \"seam.csv\"\narc_via = [1]", Some(format!("{HEADER}{rows}").as_bytes()));
    let inline = "points = [[4, 4, 2, 0, -45, 0], [4.5, 0, 2.5, 10, -40, 5], [4, -4, 2, 0, -45, 0]]\narc_via = [1]";
    let (_dir2, from_toml) = problem_dir(inline, None);
    let a = Problem::from_file(&from_file).expect("valid").seam.expect("seam");
    let b = Problem::from_file(&from_toml).expect("valid").seam.expect("seam");
    assert_eq!(a, b, "the same seam, bit for bit");
    assert_eq!(a.arcs().len(), 1);
}

#[test]
fn the_shipped_points_file_example_is_its_csv() {
    let problem = Problem::from_file(&repository().join("problems/points_file_s_curve.toml")).expect("valid");
    let seam = problem.seam.expect("seam");
    let text = std::fs::read_to_string(repository().join("problems/points_file_s_curve.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,z,alpha,beta,gamma"));
    let positions: Vec<nalgebra::Vector3<f64>> = lines
        .map(|line| {
            let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
            nalgebra::Vector3::new(v[0], v[1], v[2])
        })
        .collect();
    assert_eq!(seam.waypoint_positions(), positions);
    let polyline: f64 = positions.windows(2).map(|p| (p[1] - p[0]).norm()).sum();
    assert_close(seam.length(), polyline, 1e-14, "length of the polyline");
}

#[test]
fn the_shipped_arc_example_is_two_lines_and_a_quarter_circle() {
    let problem = Problem::from_file(&repository().join("problems/arc_rounded_corner.toml")).expect("valid");
    let seam = problem.seam.expect("seam");
    assert_close(seam.length(), 3.0 + 1.5 * std::f64::consts::PI + 4.0, 1e-14, "3 in, a quarter of radius 3 in, 4 in");
    assert_eq!(seam.step_count(), 586, "11.712 in at 0.5 in/s every 0.04 s");
    let mut on_arc = 0;
    for k in 0..=seam.step_count() {
        let p = seam.desired_pose(k).position;
        let off = if p.y >= 1.0 {
            (p.x - 4.0).abs()
        } else if p.x <= 1.0 {
            (p.y + 2.0).abs()
        } else {
            on_arc += 1;
            ((p.xy() - nalgebra::Vector2::new(1.0, 1.0)).norm() - 3.0).abs()
        };
        assert!(off < 1e-13 && (p.z - 2.0).abs() < 1e-15, "step {k}: {p:?} is {off:e} off");
    }
    assert_eq!(on_arc, 235, "steps strictly inside the 4.712 in arc");
}

#[test]
fn bad_points_files_name_the_file_the_row_and_the_column() {
    let cases: Vec<(Vec<u8>, &str, String)> = vec![
        (b"x,y,z,a,b,c\n4,4,2,0,0,0\n".to_vec(), "", "row 1: the header must be `x,y,z,alpha,beta,gamma` (lengths in the robot's unit, angles in deg), got `x,y,z,a,b,c`".into()),
        (b"4,4,2,0,0,0\n4,-4,2,0,0,0\n".to_vec(), "", "row 1: the header must be".into()),
        (Vec::new(), "", "row 1: the header must be `x,y,z,alpha,beta,gamma` (lengths in the robot's unit, angles in deg), got ``".into()),
        (format!("{HEADER}4,4,2,0,0,0\n4,-4,2,0,0\n").into_bytes(), "", "row 3: 5 values, but the header has 6".into()),
        (format!("{HEADER}4,4,2,0,abc,0\n4,-4,2,0,0,0\n").into_bytes(), "", "row 2, column beta: `abc` is not a number".into()),
        (format!("{HEADER}4,4,NaN,0,0,0\n4,-4,2,0,0,0\n").into_bytes(), "", "row 2, column z: must be a finite number, got NaN".into()),
        (format!("{HEADER}4,4,2,0,0,0\n4,-4,2,0,0,4000\n").into_bytes(), "", "row 3, column gamma: 4000 is out of range".into()),
        (format!("{HEADER}4,4,2,0,0,0\n4,4,2,10,0,0\n").into_bytes(), "", "row 3: same position as row 2: segments must have a length".into()),
        (format!("{HEADER}4,4,2,0,0,0\n").into_bytes(), "", "seam.csv: give at least two points".into()),
        (format!("{HEADER}4,4,2,0,0,0\n4,-80,2,0,0,0\n").into_bytes(), "", "row 3: out of reach: 80.1249 in from the base origin".into()),
        (format!("{HEADER}4,4,2,0,0,0\n4,4,2,0,0,0\n").into_bytes(), "", "row 3: same position as row 2".into()),
        (format!("{HEADER}0,0,2,0,0,0\n1,0,2,0,0,0\n3,0,2,0,0,0\n").into_bytes(), "arc_via = [1]", "seam.arc_via[0]: rows 2, 3 and 4 of {file} are collinear".into()),
        ([HEADER.as_bytes(), b"4,4,2,0,0,0\n4,\xff,2,0,0,0\n"].concat(), "", "row 3: not UTF-8 text".into()),
    ];
    for (csv, extra, expect) in cases {
        let (dir, problem) = problem_dir(&format!("points_file = \"seam.csv\"\n{extra}"), Some(&csv));
        let message = error_of(&problem);
        let file = dir.path().join("seam.csv").display().to_string();
        let expect = expect.replace("{file}", &file);
        assert!(message.starts_with(&format!("{}: seam.", problem.display())), "names the problem: {message}");
        assert!(message.contains(&file) && message.contains(&expect), "`{}` gave `{message}`, not `{expect}`", String::from_utf8_lossy(&csv));
    }
}

#[test]
fn points_and_points_file_are_exclusive_and_the_file_is_checked_before_it_is_read() {
    let two = "points = [[4, 4, 2, 0, 0, 0], [4, -4, 2, 0, 0, 0]]";
    let (_dir, both) = problem_dir(&format!("{two}\npoints_file = \"seam.csv\""), Some(HEADER.as_bytes()));
    assert!(error_of(&both).contains("seam.points_file: give either seam.points or seam.points_file, not both"));
    let (_dir, neither) = problem_dir("arc_via = []", None);
    assert!(error_of(&neither).contains("seam.points: missing: give seam.points or seam.points_file"));
    let (dir, missing) = problem_dir("points_file = \"nope.csv\"", None);
    let message = error_of(&missing);
    assert!(message.contains(&format!("seam.points_file: {}: cannot read:", dir.path().join("nope.csv").display())), "{message}");
    // Larger than 64 MiB: refused from its size, without reading it (the file is sparse).
    let (dir, large) = problem_dir("points_file = \"seam.csv\"", Some(HEADER.as_bytes()));
    std::fs::File::options().write(true).open(dir.path().join("seam.csv")).unwrap().set_len((64 << 20) + 1).unwrap();
    let message = error_of(&large);
    assert!(message.contains("seam.csv: 67108865 bytes; a seam file may have at most 64 MiB (67108864 bytes)"), "{message}");
}

#[test]
fn bad_arc_lists_name_the_entry() {
    let four = "points = [[4, 4, 2, 0, 0, 0], [5, 0, 2, 0, 0, 0], [4, -4, 2, 0, 0, 0], [0, -5, 2, 0, 0, 0]]";
    let cases = [
        (format!("{four}\narc_via = [0]"), "seam.arc_via[0]: 0 is not an interior point: an arc runs through point i from i - 1 to i + 1, so 1 <= i <= 2 for these 4 points"),
        (format!("{four}\narc_via = [3]"), "seam.arc_via[0]: 3 is not an interior point"),
        (format!("{four}\narc_via = [1, 2]"), "seam.arc_via[1]: 2 follows 1: the list must increase by at least 2, two arcs cannot share a segment"),
        (format!("{four}\narc_via = [-1]"), "seam.arc_via[0]"),
        (
            "points = [[4, 4, 2, 0, 0, 0], [5, 0, 2, 0, 0, 0], [4, 4, 2, 0, 0, 0]]\narc_via = [1]".to_string(),
            "seam.arc_via[0]: the arc through seam.points[1] starts and ends at the same position (seam.points[0], seam.points[1] and seam.points[2]): a full circle takes two arcs",
        ),
        (
            "points = [[0, 0, 2, 0, 0, 0], [1, 0, 2, 0, 0, 0], [2, 0, 2, 0, 0, 0]]\narc_via = [1]".to_string(),
            "seam.arc_via[0]: seam.points[0], seam.points[1] and seam.points[2] are collinear",
        ),
        // A circle of radius 35 in about (10, 0, 0): its points at -60, 30 and 60 deg are
        // 40.93, 43.96 and 40.93 in from the origin, within the 44.52 in reach, but the arc
        // through them passes (45, 0, 0).
        (
            format!(
                "points = [[27.5, {y60}, 0, 0, 0, 0], [{x30}, 17.5, 0, 0, 0, 0], [27.5, -{y60}, 0, 0, 0, 0]]\narc_via = [1]",
                y60 = 35.0 * 60f64.to_radians().sin(),
                x30 = 10.0 + 35.0 * 30f64.to_radians().cos()
            ),
            "seam.arc_via[0]: out of reach: the arc through seam.points[1] comes 45.0000 in from the base origin, 0.4800 in beyond the 44.5200 in",
        ),
    ];
    for (body, expect) in cases {
        let (_dir, problem) = problem_dir(&body, None);
        let message = error_of(&problem);
        assert!(message.contains(expect), "`{body}` gave `{message}`, not `{expect}`");
    }
}
