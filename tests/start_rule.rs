//! `[start] choose = "best_run"`: the candidates against independent solvers, the choice
//! against independent runs from each candidate, the ranking key, independence from the thread
//! count, numerical-IK chains, and what `run` and `compare` show.

use std::path::Path;
use std::process::Command;

use rp_planner::controller::ControllerKind;
use rp_planner::ik::{JointBounds, NumericalIkSettings, SolutionChoice, TILT_JOINT, choose_solution, numerical_ik_solutions, wrap_angle};
use rp_planner::kinematics::{Configuration, forward_kinematics};
use rp_planner::plan;
use rp_planner::problem::{StartRule, builtin_file};
use rp_planner::ik::start_candidates;
use rp_planner::pipeline::{RunOptions, run_controller};
use rp_planner::start_rule::{CandidateSmoothing, RunRank, StartSelection, Standing, select_start};
use rp_planner::{JointVector, Origin, Pose, Problem, Robot, Trajectory};

const EXAMPLE2: &str = "paper_example2.toml";

/// A shipped problem with its `[start]` replaced by `start`.
fn shipped_with_start(file: &str, start: &str) -> Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems").join(file);
    let text = std::fs::read_to_string(path).expect("shipped");
    let begin = text.find("[start]").expect("[start]");
    // To the next section: `[start]`'s own lines only.
    let end = begin + 1 + text[begin + 1..].find("\n[").expect("a section after [start]");
    let text = format!("{}[start]\n{start}\n{}", &text[..begin], &text[end..]);
    Problem::from_text(&text, Origin::Builtin("test.toml")).expect("valid problem")
}

fn example2(choose: &str) -> Problem {
    shipped_with_start(EXAMPLE2, &format!("tilt = -45.0\nchoose = \"{choose}\""))
}

/// Example 1's seam from tilt 0, where the first pose's solutions form a family.
fn example1_family(choose: &str) -> Problem {
    shipped_with_start("paper_example1.toml", &format!("tilt = 0.0\nchoose = \"{choose}\""))
}

fn first_pose(problem: &Problem) -> Pose {
    problem.seam.as_ref().expect("seam").first_pose()
}

fn best_run_rule(problem: &Problem) -> (f64, usize) {
    match problem.start {
        Some(StartRule::BestRun { tilt, tilt_joint }) => (tilt, tilt_joint),
        ref other => panic!("expected best_run, got {other:?}"),
    }
}

#[track_caller]
fn assert_reaches(robot: &Robot, q: &JointVector, pose: &Pose, tolerance: f64) {
    let tool = *forward_kinematics(&robot.chain, q).tool();
    assert!((tool.translation.vector - pose.position).norm() <= tolerance, "position");
    assert!((tool.rotation.matrix() - pose.rotation.matrix()).norm() <= tolerance, "orientation");
    for (i, joint) in robot.joints.iter().enumerate() {
        assert!(q[i] >= joint.limits.min && q[i] <= joint.limits.max, "joint {i} outside its limits");
    }
}

fn same_modulo_turns(a: &JointVector, b: &JointVector, dof: usize, tolerance: f64) -> bool {
    (0..dof).all(|i| wrap_angle(a[i] - b[i]).abs() <= tolerance)
}

fn min_w(trajectory: &Trajectory) -> (f64, usize) {
    let lowest = trajectory
        .records
        .iter()
        .min_by(|a, b| a.manipulability.total_cmp(&b.manipulability))
        .expect("records");
    (lowest.manipulability, lowest.step)
}

#[test]
fn example2_candidates_are_the_branches_numerical_ik_finds_too() {
    let problem = example2("best_run");
    let robot = &problem.robot;
    let pose = first_pose(&problem);
    let (tilt, tilt_joint) = best_run_rule(&problem);
    assert_eq!(tilt_joint, TILT_JOINT);
    let candidates = start_candidates(robot, &pose, tilt).expect("candidates");
    for candidate in &candidates {
        assert_reaches(robot, &candidate.q, &pose, 1e-9);
        let w = Configuration::new(&robot.chain, &candidate.q).manipulability();
        assert!((w - candidate.manipulability).abs() <= 1e-9 * w, "{}: w {w} vs {}", candidate.label, candidate.manipulability);
    }
    assert!(candidates.windows(2).all(|pair| pair[0].manipulability >= pair[1].manipulability));
    // A second method: every solution numerical IK finds (tilt fixed, within the limits) is a
    // candidate, and it finds them all.
    let bounds = JointBounds::from_robot(robot).with_fixed(tilt_joint, tilt);
    let settings = NumericalIkSettings { seeds: 200, ..NumericalIkSettings::default() };
    let found = numerical_ik_solutions(&robot.chain, &bounds, &pose, &settings);
    for outcome in &found {
        assert!(
            candidates.iter().any(|c| same_modulo_turns(&c.q, &outcome.q, robot.dof(), 1e-6)),
            "numerical solution {:?} is not a candidate",
            outcome.q
        );
    }
    assert_eq!(found.len(), candidates.len(), "numerical IK and the closed form disagree on the count");
    // The greedy candidate is what `max_manipulability` takes.
    let greedy = choose_solution(robot, &pose, tilt, &SolutionChoice::MaxManipulability).expect("greedy");
    assert_eq!(candidates[0].q, greedy);
}

#[test]
fn family_candidates_reach_the_pose_and_include_the_refined_greedy_start() {
    let problem = example1_family("best_run");
    let robot = &problem.robot;
    let pose = first_pose(&problem);
    let (tilt, _) = best_run_rule(&problem);
    let candidates = start_candidates(robot, &pose, tilt).expect("candidates");
    for candidate in &candidates {
        assert_reaches(robot, &candidate.q, &pose, 1e-9);
    }
    let greedy = choose_solution(robot, &pose, tilt, &SolutionChoice::MaxManipulability).expect("greedy");
    assert_eq!(candidates[0].q, greedy, "the refined best sample comes first");
    // Refined to a local maximum: w of its branch is no higher a little either side.
    let solver = rp_planner::ik::ClosedForm::new(&robot.chain).expect("closed form");
    let mut nearby = rp_planner::ik::IkSolutions::new();
    for step in [-1e-4, 1e-4] {
        solver.solve_with_table_angle(&pose, tilt, greedy[0] + step, &mut nearby).expect("reachable");
        let same_branch: Vec<_> =
            nearby.solutions().iter().filter(|s| same_modulo_turns(&s.q, &greedy, robot.dof(), 0.01)).collect();
        assert_eq!(same_branch.len(), 1);
        assert!(same_branch[0].manipulability <= candidates[0].manipulability, "not a local maximum at {step:+e} rad");
    }
    assert!(candidates.len() > 8, "a family has more candidates than a regular pose: {}", candidates.len());
}

/// The selection's figures against independent runs, each from one candidate as an explicit
/// start through the ordinary planner.
#[track_caller]
/// Whether `trajectory` passes a joint position or rate limit by more than 1e-9 of it (at
/// least of 1), or never brings the torch within the downhand bound (+0.01°), or lets it out
/// again after that: checked here record by record from the robot's limits and the recorded
/// gravity angles.
fn breaks_a_bound(robot: &Robot, trajectory: &Trajectory) -> bool {
    let past = |value: f64, limit: f64, above: bool| {
        let excess = if above { value - limit } else { limit - value };
        excess > 1e-9 * limit.abs().max(1.0)
    };
    if let Some(downhand) = &trajectory.downhand {
        let within: Vec<bool> = trajectory
            .records
            .iter()
            .map(|r| r.gravity_angle.expect("an angle per record") <= downhand.max_angle + 0.01f64.to_radians())
            .collect();
        match within.iter().position(|&w| w) {
            None => return true,
            Some(first) if within[first..].contains(&false) => return true,
            Some(_) => {}
        }
    }
    trajectory.records.iter().any(|record| {
        robot.joints.iter().enumerate().any(|(j, joint)| {
                let l = joint.limits;
                past(record.q[j], l.min, false)
                    || past(record.q[j], l.max, true)
                    || past(record.rate[j], -l.velocity, false)
                    || past(record.rate[j], l.velocity, true)
            })
    })
}

/// Replans every candidate independently and checks the selection's figures and standing, and
/// that the chosen start is the best: the largest min w among the runs that hold every bound
/// (among all that follow the seam when none holds).
fn assert_choice_is_best(problem: &Problem, selection: &StartSelection) {
    let mut best: Option<(bool, f64, usize)> = None;
    for (i, run) in selection.candidates.iter().enumerate() {
        let mut fixed = problem.clone();
        fixed.start = Some(StartRule::Joints(run.candidate.q));
        match (plan(&fixed, selection.controller), &run.outcome) {
            (Ok(trajectory), Ok(figures)) => {
                let (w, step) = min_w(&trajectory);
                assert_eq!((w, step), (figures.min_manipulability, figures.min_step), "{}", run.candidate.label);
                let holds = !breaks_a_bound(&problem.robot, &trajectory);
                assert_eq!(figures.standing == Standing::Holds, holds, "{}: {figures:?}", run.candidate.label);
                assert_eq!(figures.broken_bound.is_none(), holds, "{}", run.candidate.label);
                if best.is_none_or(|(h, b, _)| (holds, w) > (h, b)) {
                    best = Some((holds, w, i));
                }
            }
            (Err(_), Err(_)) => {}
            (planned, outcome) => panic!("{}: planner {:?} vs selection {outcome:?}", run.candidate.label, planned.map(|_| ())),
        }
    }
    let (_, w, i) = best.expect("some candidate follows the seam");
    assert_eq!(selection.chosen, i, "chosen {} (w {w})", selection.candidates[selection.chosen].candidate.label);
}

#[test]
fn example2_chooses_the_run_with_the_largest_min_w_for_every_controller() {
    let problem = example2("best_run");
    let greedy_problem = example2("max_manipulability");
    for kind in ControllerKind::ALL {
        let selection = select_start(&problem.run_problem().expect("run problem"), kind, CandidateSmoothing::TiesOnly).expect("selection");
        assert_choice_is_best(&problem, &selection);
        // Planning the best_run problem is planning from the chosen start.
        let chosen = plan(&problem, kind).expect("best_run plan");
        let fixed = run_controller(&selection.fixed_problem(&problem.run_problem().expect("run problem")), kind, RunOptions::RAW, &mut |_| {})
            .expect("fixed plan")
            .run
            .trajectory;
        assert_eq!(min_w(&chosen), min_w(&fixed));
        assert_eq!(chosen.records.len(), fixed.records.len());
        assert!(chosen.records.iter().zip(&fixed.records).all(|(a, b)| a.q == b.q));
        // Never worse than the greedy rule, whose run is the greedy candidate's.
        let greedy = min_w(&plan(&greedy_problem, kind).expect("greedy plan")).0;
        let gain = selection.gain_over_greedy().expect("the greedy start follows the seam");
        assert!(gain >= 0.0);
        assert_eq!(min_w(&chosen).0 - greedy, gain, "{kind}");
    }
}

#[test]
fn example2_ships_best_run_and_qp_gains_over_the_greedy_start() {
    // The shipped file's rule is the same as the test's.
    let shipped = Problem::from_text(builtin_file(EXAMPLE2).expect("shipped"), Origin::Builtin(EXAMPLE2)).expect("valid");
    assert_eq!(shipped.start, example2("best_run").start);
    let selection = select_start(&shipped.run_problem().expect("run problem"), ControllerKind::Qp, CandidateSmoothing::TiesOnly).expect("selection");
    let chosen = selection.chosen_run().outcome.as_ref().expect("follows the seam");
    assert!(chosen.min_manipulability >= 915.0, "{chosen:?}");
    assert_ne!(selection.chosen, selection.greedy);
    assert!(selection.gain_over_greedy().expect("greedy follows") > 10.0);
}

#[test]
fn projection_runs_that_pass_a_position_limit_rank_below_those_that_hold() {
    // The projection scheme knows no position limits: from example 2's second branch its run
    // has the larger min w (915.8 against 901.5) but passes the wrist's limit.
    let problem = example2("best_run");
    let selection = select_start(&problem.run_problem().expect("run problem"), ControllerKind::Projection, CandidateSmoothing::TiesOnly).expect("selection");
    assert_choice_is_best(&problem, &selection);
    let figures: Vec<_> = selection.candidates.iter().filter_map(|run| run.outcome.as_ref().ok()).collect();
    let breaking: Vec<_> = figures.iter().filter(|f| f.standing == Standing::BreaksBound).collect();
    assert!(!breaking.is_empty());
    assert!(breaking.iter().all(|f| f.broken_bound.as_ref().is_some_and(|b| b.starts_with("position limit: joint "))));
    let chosen = selection.chosen_run().outcome.as_ref().expect("follows");
    assert_eq!(chosen.standing, Standing::Holds);
    assert!(breaking.iter().any(|f| f.min_manipulability > chosen.min_manipulability));
}

#[test]
fn downhand_runs_that_break_the_bound_rank_below_those_that_hold_it() {
    let problem = shipped_with_start("downhand_flange.toml", "tilt = 0.0\nchoose = \"best_run\"");
    for kind in [ControllerKind::Qp, ControllerKind::Pinv] {
        let selection = select_start(&problem.run_problem().expect("run problem"), kind, CandidateSmoothing::TiesOnly).expect("selection");
        assert_choice_is_best(&problem, &selection);
        let standings: Vec<Standing> = selection
            .candidates
            .iter()
            .filter_map(|run| run.outcome.as_ref().ok().map(|f| f.standing))
            .collect();
        eprintln!("{kind}: {standings:?}");
        match kind {
            // The QP holds the bound from some start; pinv keeps the tilt at 0, 30° off gravity.
            ControllerKind::Qp => assert_eq!(selection.chosen_run().rank().standing, Standing::Holds),
            _ => assert!(standings.iter().all(|&s| s == Standing::BreaksBound), "{standings:?}"),
        }
    }
}

#[test]
fn the_choice_does_not_depend_on_the_thread_count() {
    let cases = [(example2("best_run"), ControllerKind::Qp), (example1_family("best_run"), ControllerKind::Pinv)];
    for (problem, kind) in &cases {
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            pool.install(|| select_start(&problem.run_problem().expect("run problem"), *kind, CandidateSmoothing::All).expect("selection"))
        };
        let (one, two) = (on(1), on(2));
        assert_eq!(one, two, "{kind}");
        // Smoothing only the ties chooses the same start.
        let ties_only = select_start(&problem.run_problem().expect("run problem"), *kind, CandidateSmoothing::TiesOnly).expect("selection");
        assert_eq!(ties_only.chosen, one.chosen, "{kind}");
        assert!(one.candidates.iter().filter_map(|c| c.outcome.as_ref().ok()).all(|f| f.smoothed_duration.is_some()));
    }
}

#[test]
fn example1_family_choice_is_the_best_of_its_runs() {
    let problem = example1_family("best_run");
    let selection = select_start(&problem.run_problem().expect("run problem"), ControllerKind::Pinv, CandidateSmoothing::TiesOnly).expect("selection");
    assert_choice_is_best(&problem, &selection);
}

#[test]
fn rank_orders_standing_then_min_w_then_smoothed_duration() {
    let rank = |standing, w, duration| RunRank { standing, min_manipulability: w, smoothed_duration: duration };
    let holds = rank(Standing::Holds, 500.0, Some(20.0));
    // A run that breaks a bound (a later downhand bound) ranks below one that holds, whatever
    // its min w; one that leaves the seam below both.
    assert!(rank(Standing::BreaksBound, 900.0, Some(10.0)) < holds);
    assert!(rank(Standing::LeavesSeam, 900.0, Some(10.0)) < rank(Standing::BreaksBound, 1.0, None));
    assert!(rank(Standing::Holds, 500.1, None) > holds);
    // Equal min w: the shorter smoothed duration wins, an unknown one loses.
    assert!(rank(Standing::Holds, 500.0, Some(19.0)) > holds);
    assert!(rank(Standing::Holds, 500.0, None) < holds);
    assert_eq!(rank(Standing::Holds, 500.0, Some(20.0)), holds);
}

/// The paper robot with a wrist bent by 1 deg (`alpha6 = -89 deg`): the closed form no longer
/// applies.
/// (An offset after the roll axis, such as `a7`, is a tool offset, which the closed form takes.)
fn numerical_problem() -> Problem {
    let robot = builtin_file("rhino_xr3_positioner.toml").expect("shipped").replacen("a = 0.35\nalpha = -90.0", "a = 0.35\nalpha = -89.0", 1);
    let seam = builtin_file(EXAMPLE2).expect("shipped");
    let seam = &seam[seam.find("[seam]").expect("[seam]")..];
    let text = format!("{robot}\n[start]\ntilt = -45.0\nchoose = \"best_run\"\n\n{seam}");
    Problem::from_text(&text, Origin::Builtin("test.toml")).expect("valid problem")
}

#[test]
fn numerical_chains_take_the_distinct_numerical_solutions() {
    let problem = numerical_problem();
    assert!(rp_planner::ik::ClosedForm::new(&problem.robot.chain).is_err());
    let pose = first_pose(&problem);
    let (tilt, tilt_joint) = best_run_rule(&problem);
    let candidates = start_candidates(&problem.robot, &pose, tilt).expect("candidates");
    assert!(candidates.len() >= 2, "{} candidates", candidates.len());
    for candidate in &candidates {
        assert!(candidate.label.starts_with("numerical #"));
        assert_eq!(candidate.q[tilt_joint], tilt);
        assert_reaches(&problem.robot, &candidate.q, &pose, 1e-8);
    }
    let selection = select_start(&problem.run_problem().expect("run problem"), ControllerKind::Projection, CandidateSmoothing::TiesOnly).expect("selection");
    assert_choice_is_best(&problem, &selection);
}

#[test]
fn best_run_with_nearest_to_is_refused() {
    let text = "robot_file = \"rhino_xr3_positioner.toml\"\n[start]\ntilt = 0.0\nchoose = \"best_run\"\nnearest_to = [0, 0, 0, 0, 0, 0, 0]\n";
    let error = Problem::from_text(text, Origin::Builtin("test.toml")).expect_err("both rules");
    assert!(error.to_string().contains("start.nearest_to: give either `choose` or `nearest_to`"), "{error}");
}

fn binary(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rp-planner")).args(args).output().expect("binary runs")
}

fn example2_best_run_file(dir: &Path) -> String {
    let text = builtin_file(EXAMPLE2).expect("shipped");
    assert!(text.contains("choose = \"best_run\""), "the shipped example 2 starts by best_run");
    for (name, contents) in [(EXAMPLE2, text), ("rhino_xr3_positioner.toml", builtin_file("rhino_xr3_positioner.toml").expect("shipped"))] {
        std::fs::write(dir.join(name), contents).expect("write");
    }
    dir.join(EXAMPLE2).display().to_string()
}

#[test]
fn run_prints_each_candidate_and_the_choice() {
    let dir = tempfile::tempdir().expect("temp dir");
    let problem = example2_best_run_file(dir.path());
    let out = dir.path().join("out").display().to_string();
    let output = binary(&["run", &problem, "--controller", "qp", "--no-smooth", "--out", &out]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let stdout = String::from_utf8(output.stdout).expect("utf-8");
    let selection = select_start(&example2("best_run").run_problem().expect("run problem"), ControllerKind::Qp, CandidateSmoothing::TiesOnly).expect("selection");
    let n = selection.candidates.len();
    assert!(stdout.contains(&format!("qp: start chosen by best_run from {n} candidates: ")), "{stdout}");
    let lines: Vec<&str> = stdout.lines().filter(|l| l.starts_with("  candidate ")).collect();
    assert_eq!(lines.len(), n, "{stdout}");
    for (line, run) in lines.iter().zip(&selection.candidates) {
        assert!(line.contains(&run.candidate.label), "{line}");
        let figures = run.outcome.as_ref().expect("every example-2 start follows the seam");
        assert!(line.contains(&format!("run min w {:.4} in^3 at step {}", figures.min_manipulability, figures.min_step)), "{line}");
    }
    assert_eq!(lines.iter().filter(|l| l.contains("<- chosen")).count(), 1);
    assert!(lines[selection.chosen].contains("<- chosen"));
    // The summary's minimum is the chosen run's.
    let chosen = selection.chosen_run().outcome.as_ref().expect("follows");
    assert!(stdout.contains(&format!("min {:.4} in^3 at step {}", chosen.min_manipulability, chosen.min_step)), "{stdout}");
}

#[test]
fn compare_adds_a_starts_table() {
    let dir = tempfile::tempdir().expect("temp dir");
    let problem = example2_best_run_file(dir.path());
    let out = dir.path().join("out");
    let output = binary(&["compare", &problem, "--out", &out.display().to_string()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    let section = &report[report.find("## Starts").expect("a Starts section")..];
    let rows: Vec<&str> = section.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| start ") && !l.starts_with("| --- ")).collect();
    let problem = example2("best_run");
    let mut chosen_rows = 0;
    let mut candidates = 0;
    for kind in ControllerKind::ALL {
        let selection = select_start(&problem.run_problem().expect("run problem"), kind, CandidateSmoothing::All).expect("selection");
        candidates += selection.candidates.len();
        for (i, run) in selection.candidates.iter().enumerate() {
            let row = rows
                .iter()
                .find(|r| r.starts_with(&format!("| {} |", run.candidate.label)) && r.contains(&format!("| {kind} |")))
                .unwrap_or_else(|| panic!("no row for {} / {kind}", run.candidate.label));
            let figures = run.outcome.as_ref().expect("follows");
            let duration = figures.smoothed_duration.expect("smoothed");
            let cells: Vec<&str> = row.split('|').map(str::trim).collect();
            let close = |cell: &str, value: f64| (cell.parse::<f64>().expect("number") - value).abs() <= 5e-4 * value.abs().max(1e-9);
            assert!(close(cells[4], figures.min_manipulability), "{row}");
            assert!(close(cells[8], duration), "{row}");
            if i == selection.chosen {
                assert!(row.contains("**chosen**"));
                chosen_rows += 1;
            }
        }
        assert!(section.contains(&format!("- {kind}: ")), "{section}");
    }
    assert_eq!(chosen_rows, 3);
    assert_eq!(rows.len(), candidates);
    // The page has the same table, inside its main column.
    let html = std::fs::read_to_string(out.join("report.html")).expect("report.html");
    let section = &html[html.find("<section id=\"starts\">").expect("a starts section")..];
    assert!(html.find("<section id=\"starts\">") < html.find("</main>"));
    let section = &section[..section.find("</section>").expect("closed")];
    assert_eq!(section.matches("<tr>").count() + section.matches("<tr class=\"chosen\">").count(), candidates + 1);
    assert_eq!(section.matches("<tr class=\"chosen\">").count(), 3);
}
