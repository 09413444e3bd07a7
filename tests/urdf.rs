//! URDF robots, modified DH tables and tool offsets, checked against independent references:
//! the paper's DH table, a direct composition of URDF transforms, finite differences.

mod common;

use common::MODIFIED_DH;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{assert_close, paper_robot, random_q, rng};
use nalgebra::{Rotation3, Translation3, Unit, Vector3};
use rand::Rng;
use rp_planner::kinematics::{Configuration, Frame, JointVector, forward_kinematics};
use rp_planner::plan;
use rp_planner::problem::Origin;
use rp_planner::urdf::urdf_chain;
use rp_planner::{ControllerKind, Problem, Robot};

const TOLERANCE: f64 = 1e-9;

fn problems_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// A problem written as `text`, read as if it were the file `problems/<name>`.
fn problem_in_problems(name: &str, text: &str) -> Problem {
    Problem::from_text(text, Origin::File(problems_dir().join(name))).unwrap_or_else(|e| panic!("{e}"))
}

fn urdf_paper_robot() -> Robot {
    Problem::from_file(&problems_dir().join("rhino_xr3_positioner_urdf.toml")).expect("valid").robot
}

#[track_caller]
fn assert_frames_close(a: &Frame, b: &Frame, tolerance: f64, what: &str) {
    let (ma, mb) = (a.to_homogeneous(), b.to_homogeneous());
    for r in 0..3 {
        for c in 0..4 {
            assert_close(ma[(r, c)], mb[(r, c)], tolerance, &format!("{what}[{r},{c}]"));
        }
    }
}

/// Largest difference of FK (length unit), Jacobian, w and ∇w (both relative to their size, at
/// least 1) between two robots over random configurations.
fn largest_differences(a: &Robot, b: &Robot, seed: u64) -> [f64; 4] {
    let mut rng = rng(seed);
    let mut worst = [0.0f64; 4];
    for _ in 0..200 {
        let q = random_q(&mut rng, a.dof(), PI);
        let (ca, cb) = (Configuration::new(&a.chain, &q), Configuration::new(&b.chain, &q));
        let (ta, tb) = (ca.frames().tool().to_homogeneous(), cb.frames().tool().to_homogeneous());
        worst[0] = worst[0].max((ta - tb).abs().max());
        worst[1] = worst[1].max((ca.jacobian() - cb.jacobian()).abs().max());
        let (wa, ga) = ca.manipulability_and_gradient(&a.chain);
        let (wb, gb) = cb.manipulability_and_gradient(&b.chain);
        worst[2] = worst[2].max((wa - wb).abs() / wa.abs().max(1.0));
        worst[3] = worst[3].max((ga - gb).abs().max() / ga.abs().max().max(1.0));
    }
    worst
}

#[test]
fn the_paper_cell_as_a_two_branch_urdf_has_the_dh_tables_kinematics() {
    let (dh, urdf) = (paper_robot(), urdf_paper_robot());
    assert_eq!(urdf.dof(), 7);
    for (a, b) in dh.joints.iter().zip(&urdf.joints) {
        assert_eq!((&a.name, a.kind, a.positioner), (&b.name, b.kind, b.positioner));
        assert_close(a.limits.min, b.limits.min, 1e-15, &a.name);
        assert_close(a.limits.max, b.limits.max, 1e-15, &a.name);
        assert_close(a.limits.velocity, b.limits.velocity, 1e-15, &a.name);
        assert!(b.limits.acceleration.is_infinite() && b.limits.jerk.is_infinite(), "a URDF has none");
    }
    let [pose, jacobian, w, gradient] = largest_differences(&dh, &urdf, 1);
    println!("DH vs URDF: pose {pose:.1e} in, Jacobian {jacobian:.1e}, w {w:.1e} and grad w {gradient:.1e} relative");
    for (value, what) in [(pose, "pose"), (jacobian, "Jacobian"), (w, "w"), (gradient, "grad w")] {
        assert!(value <= TOLERANCE, "{what} differs by {value:e}");
    }
}

#[test]
fn the_urdf_cell_follows_example_1_like_the_dh_table() {
    let example = std::fs::read_to_string(problems_dir().join("paper_example1.toml")).unwrap();
    let text = example.replace("robot_file = \"rhino_xr3_positioner.toml\"", "robot_file = \"rhino_xr3_positioner_urdf.toml\"");
    assert_ne!(text, example, "the example names its robot file");
    let (dh, urdf) = (problem_in_problems("paper_example1.toml", &example), problem_in_problems("example1_urdf.toml", &text));
    for kind in [ControllerKind::Pinv, ControllerKind::Projection, ControllerKind::Qp] {
        let (a, b) = (plan(&dh, kind).unwrap(), plan(&urdf, kind).unwrap());
        assert_eq!(a.records.len(), b.records.len());
        let worst = a.records.iter().zip(&b.records).map(|(x, y)| (x.q - y.q).abs().max()).fold(0.0, f64::max);
        println!("{kind}: largest joint difference {worst:.1e} rad over {} steps", a.records.len());
        assert!(worst <= TOLERANCE, "{kind}: {worst:e} rad");
    }
}

#[test]
fn a_modified_dh_table_of_the_paper_robot_has_the_same_kinematics() {
    let modified = problem_in_problems("modified.toml", MODIFIED_DH).robot;
    let [pose, jacobian, w, gradient] = largest_differences(&paper_robot(), &modified, 2);
    println!("standard vs modified DH: pose {pose:.1e} in, Jacobian {jacobian:.1e}, w {w:.1e} and grad w {gradient:.1e} relative");
    for value in [pose, jacobian, w, gradient] {
        assert!(value <= TOLERANCE, "{value:e}");
    }
    assert!(modified.chain.dh_rows().is_none(), "a modified table is not a standard one (the closed form derives one)");
}

/// `Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll)`, built from elementary rotations.
fn tool_transform(xyz: [f64; 3], rpy_deg: [f64; 3]) -> Frame {
    let [roll, pitch, yaw] = rpy_deg.map(f64::to_radians);
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), pitch)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), roll);
    Frame::from_parts(Translation3::new(xyz[0], xyz[1], xyz[2]), rotation)
}

#[test]
fn a_tool_offset_composes_with_the_last_frame_for_dh_and_urdf_robots() {
    let (xyz, rpy) = ([0.4, -0.7, 1.9], [12.0, -35.0, 80.0]);
    let tool = format!("tool = {{ xyz = [{}, {}, {}], rpy_deg = [{}, {}, {}] }}", xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]);
    let dh_text = std::fs::read_to_string(problems_dir().join("rhino_xr3_positioner.toml")).unwrap();
    let urdf_text = std::fs::read_to_string(problems_dir().join("rhino_xr3_positioner_urdf.toml")).unwrap();
    let expected = tool_transform(xyz, rpy);
    for (plain, text) in [(paper_robot(), dh_text), (urdf_paper_robot(), urdf_text)] {
        let with_tool = text.replacen("length_unit = \"in\"", &format!("length_unit = \"in\"\n{tool}"), 1);
        let robot = problem_in_problems("tool.toml", &with_tool).robot;
        let mut rng = rng(3);
        for _ in 0..20 {
            let q = random_q(&mut rng, 7, PI);
            let flange = *forward_kinematics(&plain.chain, &q).tool();
            assert_frames_close(forward_kinematics(&robot.chain, &q).tool(), &(flange * expected), 1e-12, "tool");
        }
        // The tool rides on the last link: the closed form still applies (its solutions are
        // checked against the DH table's in tests/ik_equivalent_dh.rs).
        assert!(rp_planner::ik::ClosedForm::new(&robot.chain).is_ok(), "a tool offset keeps the closed form's structure");
    }
}

#[test]
fn a_tool_offset_along_the_roll_axis_keeps_the_closed_form() {
    let text = std::fs::read_to_string(problems_dir().join("rhino_xr3_positioner.toml")).unwrap();
    let text = text.replacen("length_unit = \"in\"", "length_unit = \"in\"\ntool = { xyz = [0, 0, 1.5], rpy_deg = [0, 0, 30] }", 1);
    let robot = problem_in_problems("tool.toml", &text).robot;
    let solver = rp_planner::ik::ClosedForm::new(&robot.chain).expect("still the paper's structure");
    let q = robot.chain.joint_vector(&[0.3, 0.2, -0.4, -1.2, -2.0, 1.1, 0.5]).unwrap();
    let pose = Configuration::new(&robot.chain, &q).tool_pose();
    let solutions = solver.solve(&pose, 0.2).unwrap();
    assert!(!solutions.solutions().is_empty());
    for solution in solutions.solutions() {
        let reached = Configuration::new(&robot.chain, &solution.q).tool_pose();
        assert!((reached.position - pose.position).norm() < 1e-9);
    }
    assert!(solutions.solutions().iter().any(|s| (s.q - q).rows(0, 7).abs().max() < 1e-9), "the configuration posed is among them");
}

/// A random URDF joint: origin, unit axis, kind.
struct RandomJoint {
    origin: Frame,
    axis: Vector3<f64>,
    kind: &'static str,
}

impl RandomJoint {
    fn new(rng: &mut rand_chacha::ChaCha8Rng, kind: &'static str) -> Self {
        let mut v = || rng.random_range(-1.0..1.0);
        let origin = Frame::from_parts(Translation3::new(v(), v(), v()), Rotation3::from_euler_angles(3.0 * v(), 1.5 * v(), 3.0 * v()));
        let axis = Unit::new_normalize(Vector3::new(v(), v(), v())).into_inner();
        Self { origin, axis, kind }
    }

    /// Parent link → child link at joint value `q` (rad / m), as the URDF specification says.
    fn transform(&self, q: f64) -> Frame {
        let motion = match self.kind {
            "revolute" | "continuous" => Frame::from_parts(Translation3::identity(), Rotation3::from_axis_angle(&Unit::new_normalize(self.axis), q)),
            "prismatic" => Frame::from_parts(Translation3::from(self.axis * q), Rotation3::identity()),
            _ => Frame::identity(),
        };
        self.origin * motion
    }

    fn xml(&self, name: &str, parent: &str, child: &str) -> String {
        let t = self.origin.translation.vector;
        let (r, p, y) = self.origin.rotation.euler_angles();
        let limit = if self.kind == "continuous" || self.kind == "fixed" { String::new() } else { r#"<limit lower="-3" upper="3" velocity="1"/>"#.into() };
        format!(
            r#"<joint name="{name}" type="{}"><parent link="{parent}"/><child link="{child}"/><origin xyz="{:e} {:e} {:e}" rpy="{:e} {:e} {:e}"/><axis xyz="{:e} {:e} {:e}"/>{limit}</joint>"#,
            self.kind, t.x, t.y, t.z, r, p, y, self.axis.x, self.axis.y, self.axis.z
        )
    }
}

#[test]
fn a_random_two_branch_urdf_matches_a_direct_composition_of_its_transforms() {
    for seed in 0..20 {
        let mut rng = rng(40 + seed);
        let kinds = ["revolute", "continuous", "prismatic", "fixed"];
        let pick = |rng: &mut rand_chacha::ChaCha8Rng| kinds[rng.random_range(0..kinds.len())];
        let up: Vec<RandomJoint> = (0..3).map(|_| { let k = pick(&mut rng); RandomJoint::new(&mut rng, k) }).collect();
        let down: Vec<RandomJoint> = (0..5).map(|_| { let k = pick(&mut rng); RandomJoint::new(&mut rng, k) }).collect();
        // root → p0 → p1 → p2 = base (the table); root → a0 → ... → a4 = tip.
        let mut xml = String::from(r#"<robot name="random"><link name="root"/>"#);
        for i in 0..3 { xml += &format!(r#"<link name="p{i}"/>"#); }
        for i in 0..5 { xml += &format!(r#"<link name="a{i}"/>"#); }
        for (i, joint) in up.iter().enumerate() {
            xml += &joint.xml(&format!("up{i}"), &if i == 0 { "root".into() } else { format!("p{}", i - 1) }, &format!("p{i}"));
        }
        for (i, joint) in down.iter().enumerate() {
            xml += &joint.xml(&format!("down{i}"), &if i == 0 { "root".into() } else { format!("a{}", i - 1) }, &format!("a{i}"));
        }
        xml += "</robot>";
        let movable = |joints: &[RandomJoint]| joints.iter().filter(|j| j.kind != "fixed").count();
        if movable(&up) + movable(&down) == 0 {
            continue;
        }
        let found = urdf_chain(&xml, "p2", "a4", 1.0, &Frame::identity()).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let chain = &found.chain;
        let positioner = found.joints.iter().filter(|j| j.positioner).count();
        assert_eq!(positioner, movable(&up));
        for _ in 0..10 {
            let q = random_q(&mut rng, chain.dof(), 2.0);
            // The table's pose in the root frame, from the joint values in URDF order.
            let mut values = q.iter().take(chain.dof()).copied();
            let mut up_values: Vec<f64> = up.iter().rev().map(|j| if j.kind == "fixed" { 0.0 } else { values.next().unwrap() }).collect();
            up_values.reverse();
            let table = up.iter().zip(&up_values).fold(Frame::identity(), |t, (j, &v)| t * j.transform(v));
            let tip = down.iter().fold(Frame::identity(), |t, j| t * j.transform(if j.kind == "fixed" { 0.0 } else { values.next().unwrap() }));
            assert_frames_close(forward_kinematics(chain, &q).tool(), &(table.inverse() * tip), 1e-12, &format!("seed {seed}"));
        }
        check_jacobian(chain, &random_q(&mut rng, chain.dof(), 2.0));
    }
}

/// Jacobian columns against central differences of the tool pose.
fn check_jacobian(chain: &rp_planner::Chain, q: &JointVector) {
    let jacobian = *Configuration::new(chain, q).jacobian();
    let step = 1e-6;
    for i in 0..chain.dof() {
        let (mut plus, mut minus) = (*q, *q);
        plus[i] += step;
        minus[i] -= step;
        let (a, b) = (forward_kinematics(chain, &plus), forward_kinematics(chain, &minus));
        let dp = (a.tool_point() - b.tool_point()) / (2.0 * step);
        let dr = rp_planner::kinematics::rotation_vector(&(a.tool().rotation * b.tool().rotation.inverse())) / (2.0 * step);
        for r in 0..3 {
            assert_close(jacobian[(r, i)], dp[r], 1e-7, &format!("Jv[{r},{i}]"));
            assert_close(jacobian[(r + 3, i)], dr[r], 1e-7, &format!("Jw[{r},{i}]"));
        }
    }
}

/// Runs `rp-planner kin` on a URDF robot whose file is `urdf`, returning (success, stderr).
fn kin_on(urdf: &str, base: &str, tip: &str, extra: &str) -> (bool, String) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cell.urdf"), urdf).unwrap();
    let problem = format!(
        "[robot]\nname = \"cell\"\nlength_unit = \"mm\"\nurdf = \"cell.urdf\"\nbase_link = \"{base}\"\ntip_link = \"{tip}\"\n{extra}"
    );
    std::fs::write(dir.path().join("cell.toml"), problem).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_rp-planner"))
        .args(["kin", "--problem", "cell.toml", "--joints", "0.1,0.2"])
        .current_dir(dir.path())
        .output()
        .expect("the binary runs");
    (output.status.success(), String::from_utf8_lossy(&output.stderr).into_owned())
}

const TWO_JOINTS: &str = r#"<robot name="r">
  <link name="floor"/><link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="floor"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="2"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0.1 0 0"/><limit lower="0" upper="0.5" velocity="0.2"/></joint>
  <joint name="j3" type="fixed"><parent link="b"/><child link="c"/></joint>
</robot>"#;

#[test]
fn a_good_urdf_robot_works_through_the_binary() {
    let (ok, stderr) = kin_on(TWO_JOINTS, "floor", "c", "");
    assert!(ok, "{stderr}");
}

#[test]
fn bad_urdf_robots_fail_through_the_binary_naming_the_joint_or_link() {
    let cases: [(String, &str, &str, &[&str]); 7] = [
        (TWO_JOINTS.into(), "floor", "torch", &["no link named `torch`", "cell.urdf", "robot.urdf"]),
        (TWO_JOINTS.replace(r#"type="prismatic">"#, r#"type="prismatic"><mimic joint="j1"/>"#), "floor", "c", &["joint `j2`", "mimic of `j1`"]),
        (TWO_JOINTS.replace(r#"type="revolute""#, r#"type="floating""#), "floor", "c", &["joint `j1`", "floating"]),
        (TWO_JOINTS.replace(r#"type="revolute""#, r#"type="planar""#), "floor", "c", &["joint `j1`", "planar"]),
        (TWO_JOINTS.replace(r#"<parent link="b"/><child link="c"/>"#, r#"<parent link="b"/><child link="a"/>"#), "floor", "b", &["link `a`", "child of both `j1` and `j3`"]),
        (TWO_JOINTS.replace(r#"<limit lower="-1" upper="1" velocity="2"/>"#, ""), "floor", "c", &["joint `j1`", "needs <limit"]),
        (TWO_JOINTS.replace("</robot>", ""), "floor", "c", &["not well-formed XML"]),
    ];
    for (urdf, base, tip, expected) in cases {
        let (ok, stderr) = kin_on(&urdf, base, tip, "");
        assert!(!ok, "{expected:?} should fail");
        assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
        for part in expected {
            assert!(stderr.contains(part), "`{part}` missing from: {stderr}");
        }
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let (ok, stderr) = kin_on(TWO_JOINTS, "floor", "c", "[[robot.joints]]\nname = \"x\"\na = 0\nalpha = 0\nd = 0\nlimits = { min = -1, max = 1, velocity = 1, acceleration = 1, jerk = 1 }\n");
    assert!(!ok && stderr.contains("either DH `joints` or `urdf`"), "{stderr}");
}

#[test]
fn a_run_on_a_urdf_robot_without_acceleration_limits_says_which_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let example = std::fs::read_to_string(problems_dir().join("paper_example1.toml")).unwrap();
    let robot = std::fs::read_to_string(problems_dir().join("rhino_xr3_positioner_urdf.toml")).unwrap();
    std::fs::copy(problems_dir().join("rhino_xr3_positioner.urdf"), dir.path().join("rhino_xr3_positioner.urdf")).unwrap();
    std::fs::write(dir.path().join("robot.toml"), robot).unwrap();
    let text = example.replace("robot_file = \"rhino_xr3_positioner.toml\"", "robot_file = \"robot.toml\"");
    let run = |text: &str| {
        std::fs::write(dir.path().join("p.toml"), text).unwrap();
        Command::new(env!("CARGO_BIN_EXE_rp-planner"))
            .args(["run", "p.toml", "--controller", "qp", "--out", "out"])
            .current_dir(dir.path())
            .output()
            .expect("the binary runs")
    };
    let output = run(&text);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(stderr.contains("joint `table_rotary` has no acceleration limit"), "{stderr}");
    let with_limits = text.replace("[limits]\n", "[limits]\nacceleration = 80.0\njerk = 400.0\n");
    let output = run(&with_limits);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
}

#[test]
fn the_ur10e_fillet_weld_starts_by_numerical_ik_and_tracks_the_seam() {
    let problem = Problem::from_file(&problems_dir().join("ur10e_fillet_weld.toml")).expect("valid");
    assert_eq!(problem.robot.dof(), 8);
    assert_eq!(problem.robot.joints.iter().filter(|j| j.positioner).count(), 2);
    let seam = problem.seam.as_ref().expect("a seam");
    let rule = problem.start.as_ref().expect("a start");
    let start = rule.resolve(&problem.robot, &seam.first_pose()).expect("reachable");
    assert_eq!(start, rule.resolve(&problem.robot, &seam.first_pose()).unwrap(), "deterministic");
    assert_eq!(start[1], 0.0, "tilt held at 0");
    let tool = forward_kinematics(&problem.robot.chain, &start);
    assert!((tool.tool_point() - seam.first_pose().position).norm() < 1e-6, "mm");
    let trajectory = plan(&problem, ControllerKind::Qp).expect("plans");
    let first = trajectory.records.first().unwrap().manipulability;
    let worst = trajectory.records.iter().map(|r| r.manipulability).fold(f64::INFINITY, f64::min);
    let last = trajectory.records.last().unwrap().manipulability;
    assert!(worst >= 0.99 * first && last > first, "w: start {first:e}, min {worst:e}, end {last:e}");
    for record in &trajectory.records {
        let reached = forward_kinematics(&problem.robot.chain, &record.q).tool_point();
        let desired = seam.desired_pose(record.step).position;
        assert!((reached - desired).norm() < 0.01, "step {}: {} mm off", record.step, (reached - desired).norm());
    }
}

/// `rp-planner ik --json` on a shipped problem file.
fn ik_json(problem: &str, pose: &str, tilt: &str) -> serde_json::Value {
    let output = Command::new(env!("CARGO_BIN_EXE_rp-planner"))
        .args(["ik", "--problem", problem, "--pose", pose, "--tilt", tilt, "--json"])
        .current_dir(problems_dir())
        .output()
        .expect("the binary runs");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).expect("JSON")
}

#[test]
fn ik_on_the_urdf_cell_uses_the_closed_form_and_gives_the_dh_tables_solutions() {
    let (pose, tilt) = ("10,3,6,20,-60,10", "15");
    let (dh, urdf) = (ik_json("rhino_xr3_positioner.toml", pose, tilt), ik_json("rhino_xr3_positioner_urdf.toml", pose, tilt));
    assert_eq!(urdf["method"], "closed_form");
    let q = |report: &serde_json::Value| -> Vec<Vec<f64>> {
        report["solutions"].as_array().expect("solutions").iter().map(|s| {
            s["q_rad"].as_array().expect("q_rad").iter().map(|v| v.as_f64().expect("number")).collect()
        }).collect()
    };
    let (a, b) = (q(&dh), q(&urdf));
    assert_eq!(a.len(), 4, "four branches");
    assert_eq!(a.len(), b.len());
    for qa in &a {
        let same = |qb: &Vec<f64>| qa.iter().zip(qb).all(|(x, y)| rp_planner::ik::wrap_angle(x - y).abs() <= 1e-9);
        assert!(b.iter().any(same), "{qa:?} not among the URDF cell's {b:?}");
    }
    // The UR10e cell: numerical, saying why on one line.
    let ur = ik_json("ur10e_positioner.toml", "100,-50,300,0,180,0", "10");
    assert_eq!(ur["method"], "numerical");
    let reason = ur["closed_form_not_applicable"].as_str().expect("a reason");
    assert!(reason.contains("8 joints") && !reason.contains('\n'), "{reason}");
}
