//! The HTML report's structure, checked against its input: self-contained, one series per
//! controller in every chart, embedded numbers equal to the input, embedded frames equal to
//! forward kinematics in the world frame.

mod report_support;

use report_support::{DT, paper_report, paper_robot, resampled, smooth_run};
use rp_planner::kinematics::forward_kinematics;
use rp_planner::report::{
    Bound, BoundFigures, FRAME_ROTATION_QUANTUM, FreeStartBound, ReportInput, RunSeries, RunSummary, StartChoice,
    StartOption, StartRunFigures, StepFlags, frame_length_quantum, nearest_rank_percentile, render_html,
    render_markdown, write_html,
};
use rp_planner::{Origin, Problem, Robot};
use serde_json::Value;

const CONTROLLERS: [&str; 3] = ["pinv", "projection", "qp"];

fn three_runs(robot: &Robot, steps: usize) -> Vec<rp_planner::report::RunSeries> {
    CONTROLLERS.iter().enumerate().map(|(i, name)| smooth_run(robot, name, i, steps)).collect()
}

/// The text of the `<svg>` element with `id`.
fn chart<'a>(html: &'a str, id: &str) -> &'a str {
    let start = html.find(&format!(r#"id="{id}""#)).unwrap_or_else(|| panic!("chart {id} missing"));
    let start = html[..start].rfind("<svg").expect("chart is an svg element");
    let end = start + html[start..].find("</svg>").expect("svg is closed");
    &html[start..end]
}

fn embedded_data(html: &str) -> Value {
    let open = r#"<script type="application/json" id="rp-data">"#;
    let start = html.find(open).expect("embedded data") + open.len();
    let end = start + html[start..].find("</script>").expect("data script closed");
    serde_json::from_str(&html[start..end]).expect("embedded data is JSON")
}

fn numbers(value: &Value) -> Vec<f64> {
    match value {
        Value::Array(items) => items.iter().flat_map(numbers).collect(),
        Value::Number(n) => vec![n.as_f64().expect("finite number")],
        other => panic!("not a number: {other}"),
    }
}

#[test]
fn the_page_fetches_nothing() {
    let robot = paper_robot();
    let html = render_html(&paper_report(&robot, three_runs(&robot, 120))).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    for forbidden in ["http://", "https://", "src=", "<link", "@import", "<iframe", "fetch(", "XMLHttpRequest"] {
        assert!(!html.contains(forbidden), "page contains `{forbidden}`");
    }
    // The only url() references are the charts' own clip paths.
    for (at, _) in html.match_indices("url(") {
        assert!(html[at..].starts_with("url(#"), "external url() at byte {at}");
    }
    assert_eq!(html.matches("<script").count(), 2, "one data script and one inline viewer script");
}

#[test]
fn every_chart_has_one_series_per_controller() {
    let robot = paper_robot();
    let mut runs = three_runs(&robot, 150);
    let html = render_html(&paper_report(&robot, runs.clone())).unwrap();
    let series = |id: &str| chart(&html, id).matches(r#"<path class="series""#).count();
    for id in ["chart-manipulability", "chart-tilt", "chart-tracking", "chart-task-residual", "chart-solve-time"] {
        assert_eq!(series(id), CONTROLLERS.len(), "{id}");
    }
    for j in 1..=robot.dof() {
        assert_eq!(series(&format!("chart-joint-{j}")), CONTROLLERS.len(), "joint {j}");
        assert_eq!(series(&format!("chart-rate-{j}")), CONTROLLERS.len(), "rate {j}");
    }
    for name in CONTROLLERS {
        let manipulability = chart(&html, "chart-manipulability");
        assert!(manipulability.contains(&format!(r#"data-series="{name}""#)), "{name} in the manipulability chart");
    }
    // One point per step: "M" then one "L" per further step.
    let manipulability = chart(&html, "chart-manipulability");
    let first = manipulability.find(r#"<path class="series""#).unwrap();
    let path = &manipulability[first..first + manipulability[first..].find("/>").unwrap()];
    assert_eq!(path.matches('L').count() + 1, 150);
    // The tilt chart shows the positioner joint next to the ground: q2 for the paper's chain.
    assert!(chart(&html, "chart-tilt").contains("q2 tilt"));

    // A smoothed trajectory adds one dashed series per run to the joint charts only.
    runs[1].smoothed = Some(resampled(&runs[1]));
    let html = render_html(&paper_report(&robot, runs)).unwrap();
    let joint = chart(&html, "chart-joint-3");
    assert_eq!(joint.matches(r#"<path class="series""#).count(), CONTROLLERS.len() + 1);
    assert_eq!(joint.matches(r#"data-kind="smoothed""#).count(), 1);
    assert_eq!(chart(&html, "chart-rate-3").matches(r#"data-kind="smoothed""#).count(), 1);
    assert_eq!(chart(&html, "chart-manipulability").matches(r#"<path class="series""#).count(), CONTROLLERS.len());
}

#[test]
fn embedded_numbers_equal_the_input() {
    let robot = paper_robot();
    let runs = three_runs(&robot, 200);
    let html = render_html(&paper_report(&robot, runs.clone())).unwrap();
    let data = embedded_data(&html);
    assert_eq!(data["length_unit"], "in");
    assert_eq!(numbers(&data["seam"]), [4.0, 4.0, 2.0, 4.0, -4.0, 2.0]);
    let embedded = data["runs"].as_array().unwrap();
    assert_eq!(embedded.len(), runs.len());
    for (run, json) in runs.iter().zip(embedded) {
        assert_eq!(json["controller"], run.controller.as_str());
        // Exact: the embedded JSON round-trips every f64.
        assert_eq!(numbers(&json["t_s"]), run.t_s);
        assert_eq!(numbers(&json["q"]), run.q.concat());
        assert_eq!(numbers(&json["manipulability"]), run.manipulability);
        assert_eq!(numbers(&json["position_error"]), run.position_error);
    }
    let joints = data["robot"]["joints"].as_array().unwrap();
    for (joint, json) in robot.joints.iter().zip(joints) {
        assert_eq!(json["name"], joint.name.as_str());
        assert_eq!(json["min"].as_f64().unwrap(), joint.limits.min);
        assert_eq!(json["max"].as_f64().unwrap(), joint.limits.max);
        assert_eq!(json["velocity"].as_f64().unwrap(), joint.limits.velocity);
    }
}

#[test]
fn embedded_frames_are_forward_kinematics_seen_from_the_positioner_base() {
    let robot = paper_robot();
    let runs = three_runs(&robot, 120);
    let html = render_html(&paper_report(&robot, runs.clone())).unwrap();
    let data = embedded_data(&html);
    // The chain is table → rotary → tilt → arm: the link after the two positioner joints is
    // the positioner base, frame 2.
    assert_eq!(data["world_frame"], 2);
    let length_tolerance = 0.5 * frame_length_quantum(&robot) + 1e-12;
    assert!(frame_length_quantum(&robot) <= 1e-6 * robot.length_scale());
    let rotation_tolerance = 0.5 * FRAME_ROTATION_QUANTUM + 1e-12;
    for (run, json) in runs.iter().zip(data["runs"].as_array().unwrap()) {
        let frames = json["frames"].as_array().unwrap();
        assert_eq!(frames.len(), run.len());
        for (step, (q, embedded)) in run.q.iter().zip(frames).enumerate() {
            let fk = forward_kinematics(&robot.chain, &robot.chain.joint_vector(q).unwrap());
            let world_inverse = fk.frame(2).inverse();
            let embedded = embedded.as_array().unwrap();
            assert_eq!(embedded.len(), robot.dof() + 1);
            for (i, frame) in embedded.iter().enumerate() {
                let values = numbers(frame);
                let pose = world_inverse * fk.frame(i);
                let rotation = pose.rotation.matrix();
                let expected = [
                    pose.translation.vector.x,
                    pose.translation.vector.y,
                    pose.translation.vector.z,
                    rotation[(0, 0)],
                    rotation[(1, 0)],
                    rotation[(2, 0)],
                    rotation[(0, 2)],
                    rotation[(1, 2)],
                    rotation[(2, 2)],
                ];
                for (k, (got, want)) in values.iter().zip(expected).enumerate() {
                    let tolerance = if k < 3 { length_tolerance } else { rotation_tolerance };
                    assert!((got - want).abs() <= tolerance, "step {step} frame {i} entry {k}: {got} vs {want}");
                }
            }
            // Seen from the positioner base, the robot base does not move and the waist
            // frame sits d3 = 5.04 in above it on the waist axis, whatever q is.
            let base = numbers(&embedded[2]);
            assert!(base[..3].iter().all(|v| v.abs() <= length_tolerance), "step {step}: base moved: {base:?}");
            let waist = numbers(&embedded[3]);
            assert!(waist[0].abs() <= length_tolerance && waist[1].abs() <= length_tolerance);
            assert!((waist[2] - 5.04).abs() <= length_tolerance);
            // The torch's trace is the tool point in the table frame.
            let tool = numbers(&json["tool_table"][step]);
            let want = fk.tool_point();
            for k in 0..3 {
                assert!((tool[k] - want[k]).abs() <= length_tolerance);
            }
        }
    }
}

#[test]
fn limits_near_the_data_are_drawn_and_violations_counted() {
    let tight = Problem::load(Origin::Builtin("rhino_xr3_positioner_tight.toml")).unwrap().robot;
    let mut run = smooth_run(&tight, "projection", 0, 250);
    // Push the waist past its upper limit in the middle of the run.
    let waist_max = tight.joints[2].limits.max;
    for (k, q) in run.q.iter_mut().enumerate() {
        q[2] = waist_max - 0.2 + 0.4 * (k as f64 / 249.0);
    }
    let expected_steps = run.q.iter().filter(|q| !tight.position_limit_violations(q).is_empty()).count();
    assert!(expected_steps > 0);
    let summary = RunSummary::of(&run, &tight);
    assert_eq!(summary.position_violations.steps, expected_steps);
    let worst = summary.position_violations.worst().unwrap();
    let (joint, amount) = (worst.joint, worst.worst);
    let worst_by_hand = run
        .q
        .iter()
        .flat_map(|q| q.iter().zip(&tight.joints).map(|(v, j)| (j.limits.min - v).max(v - j.limits.max)))
        .fold(0.0, f64::max);
    assert!((amount - worst_by_hand).abs() < 1e-12 && amount > 0.19);
    assert_eq!(joint, 2);

    let html = render_html(&ReportInput { title: "tight".into(), robot: &tight, seam: Vec::new(), runs: vec![run], starts: Vec::new(), bound: None }).unwrap();
    let waist = chart(&html, "chart-joint-3");
    assert!(waist.contains(r#"class="limit""#), "the violated limit is drawn");
    let max_label = format!(">{}</text>", (waist_max.to_degrees() * 1000.0).round() / 1000.0);
    assert!(waist.contains(">max</text>") && waist.contains(&max_label), "{waist}");
    assert!(html.contains(r#"class="bad""#), "the summary marks the violation");
}

/// The value of attribute `name` in the first tag of `element`.
fn attribute<'a>(element: &'a str, name: &str) -> Option<&'a str> {
    let tag = &element[..element.find('>')?];
    let start = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    Some(&tag[start..start + tag[start..].find('"')?])
}

/// Every element of `svg` that starts with `open` (up to and including its first `>`).
fn elements<'a>(svg: &'a str, open: &str) -> Vec<(usize, &'a str)> {
    svg.match_indices(open).map(|(at, _)| (at, &svg[at..at + svg[at..].find('>').unwrap() + 1])).collect()
}

#[test]
fn limit_lines_have_a_style_of_their_own_above_the_series_and_labels_outside_the_plot() {
    // The projection's rate chatters between its limits: the band of its series fills the
    // chart up to both limit lines.
    let robot = paper_robot();
    let mut runs = three_runs(&robot, 100);
    let limit = robot.joints[0].limits.velocity;
    for (k, qd) in runs[1].qd.iter_mut().enumerate() {
        qd[0] = if k % 2 == 0 { limit } else { -limit };
    }
    runs[1].smoothed = Some(resampled(&runs[1]));
    let html = render_html(&paper_report(&robot, runs)).unwrap();
    let rates = chart(&html, "chart-rate-1");
    let plot_right: f64 = attribute(rates, "data-plot-right").unwrap().parse().unwrap();
    let series = elements(rates, "<path class=\"series\"");
    let limits = elements(rates, "<g class=\"limit\">");
    assert_eq!((series.len(), limits.len()), (4, 2), "three runs, one smoothed, both limits drawn");
    let series_style: Vec<(&str, Option<&str>)> =
        series.iter().map(|(_, path)| (attribute(path, "stroke").unwrap(), attribute(path, "stroke-dasharray"))).collect();
    for &(at, _) in &limits {
        let group = &rates[at..at + rates[at..].find("</g>").unwrap()];
        assert!(series.iter().all(|&(path_at, _)| path_at < at), "a limit is drawn after (above) every series");
        let (_, line) = elements(group, "<line")[0];
        let style = (attribute(line, "stroke").unwrap(), attribute(line, "stroke-dasharray"));
        assert!(style.1.is_some(), "a limit line is dashed");
        assert!(series_style.iter().all(|s| s.0 != style.0), "a colour no series has: {style:?} vs {series_style:?}");
        assert!(series_style.iter().all(|s| s.1 != style.1), "a dash no series has: {style:?} vs {series_style:?}");
        let labels = elements(group, "<text");
        assert_eq!(labels.len(), 2, "name and value");
        for (_, text) in labels {
            let x: f64 = attribute(text, "x").unwrap().parse().unwrap();
            assert!(x > plot_right, "label at x = {x}, inside the plot (right edge {plot_right})");
        }
    }
    // The legend names the limit style.
    let legend = elements(rates, "<g class=\"legend-entry\">");
    let last = legend.last().unwrap().0;
    let entry = &rates[last..last + rates[last..].find("</g>").unwrap()];
    assert!(entry.contains(">limit</text>"), "{entry}");
    let (_, line) = elements(entry, "<line")[0];
    let (_, first_limit) = elements(&rates[limits[0].0..], "<line")[0];
    for name in ["stroke", "stroke-dasharray"] {
        assert_eq!(attribute(line, name), attribute(first_limit, name), "the legend shows the limit's {name}");
    }
}

#[test]
fn far_limits_are_named_instead_of_squashing_the_data() {
    let robot = paper_robot();
    let html = render_html(&paper_report(&robot, three_runs(&robot, 100))).unwrap();
    // The paper robot's waist may turn ±270°; the motion spans about 60°.
    let waist = chart(&html, "chart-joint-3");
    assert!(!waist.contains(r#"class="limit""#));
    assert!(waist.contains("limits ±270 deg off-chart"));
}

#[test]
fn text_is_escaped_and_cannot_close_the_data_script() {
    let robot = paper_robot();
    let mut runs = three_runs(&robot, 50);
    runs[0].controller = "a</script><b>&".to_string();
    let mut input = paper_report(&robot, runs);
    input.title = "<i>title</i>".to_string();
    let html = render_html(&input).unwrap();
    assert!(!html.contains("<i>title"));
    assert!(html.contains("&lt;i&gt;title&lt;/i&gt;"));
    assert_eq!(html.matches("</script>").count(), 2);
    assert_eq!(embedded_data(&html)["runs"][0]["controller"], "a</script><b>&");
}

#[test]
fn inconsistent_input_is_rejected_naming_run_field_and_step() {
    let robot = paper_robot();
    type Spoil = Box<dyn Fn(&mut ReportInput)>;
    let cases: Vec<(Spoil, &str)> = vec![
        (Box::new(|input| input.runs[1].q[5][3] = f64::NAN), "report run `projection` q[5]: is not finite"),
        (Box::new(|input| input.runs[0].qd[7].pop().map(|_| ()).unwrap()), "report run `pinv` qd[7]: has 6 values"),
        (Box::new(|input| input.runs[2].t_s[9] = input.runs[2].t_s[8]), "report run `qp` t_s[9]: does not increase"),
        (Box::new(|input| input.runs[0].manipulability.truncate(3)), "report run `pinv` manipulability: has 3 values for 40 steps"),
        (Box::new(|input| input.runs[0].position_error[2] = -1.0), "report run `pinv` position_error[2]: is negative"),
        (Box::new(|input| input.runs[2].controller = "pinv".into()), "report run `pinv`: appears twice"),
        (Box::new(|input| input.seam.push([0.0, f64::INFINITY, 0.0])), "report seam point 2: is not finite"),
        (Box::new(|input| input.runs.clear()), "report: has no runs"),
    ];
    for (spoil, message) in cases {
        let mut input = paper_report(&robot, three_runs(&robot, 40));
        spoil(&mut input);
        let error = render_html(&input).unwrap_err().to_string();
        assert!(error.starts_with(message), "`{error}` should start with `{message}`");
        assert!(!error.contains('\n'));
    }
}

#[test]
fn writing_is_atomic() {
    let robot = paper_robot();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("report.html");
    let mut bad = paper_report(&robot, three_runs(&robot, 30));
    bad.runs[0].solve_us[0] = f64::NAN;
    assert!(write_html(&path, &bad).is_err());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written");
    let good = paper_report(&robot, three_runs(&robot, 30));
    write_html(&path, &good).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), render_html(&good).unwrap());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary file left");
}

#[test]
fn summary_figures_match_direct_computation() {
    let robot = paper_robot();
    let mut run = smooth_run(&robot, "qp", 0, 101);
    run.manipulability = (0..101).map(|k| 10.0 + ((k as f64 - 37.0) * 0.1).powi(2)).collect();
    run.solve_us = (1..=101).rev().map(f64::from).collect();
    run.qd[60][4] = 2.0 * robot.joints[4].limits.velocity;
    let summary = RunSummary::of(&run, &robot);
    assert_eq!(summary.min_manipulability_step, 37);
    assert_eq!(summary.min_manipulability, 10.0);
    let mean = (0..101).map(|k| 10.0 + ((k as f64 - 37.0) * 0.1).powi(2)).sum::<f64>() / 101.0;
    assert!((summary.mean_manipulability - mean).abs() < 1e-12);
    assert_eq!((summary.peak_rate_usage.joint, summary.peak_rate_usage.value), (4, 2.0));
    // Nearest rank over 1..=101: the median is the 51st value, p99 the ceil(99.99) = 100th.
    assert_eq!(summary.solve_us_median, 51.0);
    assert_eq!(summary.solve_us_p99, 100.0);
    assert_eq!(summary.solve_us_max, 101.0);
    assert_eq!(summary.max_position_error, run.position_error.iter().copied().fold(0.0, f64::max));
    assert_eq!(nearest_rank_percentile(&[], 50.0), 0.0);
    assert_eq!(nearest_rank_percentile(&[3.0], 1.0), 3.0);
}

#[test]
fn a_chain_without_positioner_is_seen_from_its_own_base() {
    let mut robot = paper_robot();
    for joint in &mut robot.joints {
        joint.positioner = false;
    }
    let runs = vec![smooth_run(&robot, "pinv", 0, 60)];
    let html = render_html(&ReportInput { title: "arm only".into(), robot: &robot, seam: Vec::new(), runs: runs.clone(), starts: Vec::new(), bound: None }).unwrap();
    let data = embedded_data(&html);
    assert_eq!(data["world_frame"], 0);
    assert!(!html.contains(r#"id="chart-tilt""#));
    let tolerance = 0.5 * frame_length_quantum(&robot) + 1e-12;
    for (q, frames) in runs[0].q.iter().zip(data["runs"][0]["frames"].as_array().unwrap()) {
        let fk = forward_kinematics(&robot.chain, &robot.chain.joint_vector(q).unwrap());
        for (i, frame) in frames.as_array().unwrap().iter().enumerate() {
            let origin = fk.frame(i).translation.vector;
            let values = numbers(frame);
            for k in 0..3 {
                assert!((values[k] - origin[k]).abs() <= tolerance);
            }
        }
    }
}

#[test]
fn degenerate_runs_render_without_non_numbers() {
    let robot = paper_robot();
    // One step; constant values; zero errors and solve times (a log axis cannot show 0).
    let mut single = smooth_run(&robot, "single", 0, 1);
    single.position_error = vec![0.0];
    single.solve_us = vec![0.0];
    let mut constant = smooth_run(&robot, "constant", 1, 30);
    constant.q = vec![constant.q[0].clone(); 30];
    constant.qd = vec![vec![0.0; robot.dof()]; 30];
    constant.manipulability = vec![0.0; 30];
    constant.position_error = vec![0.0; 30];
    constant.solve_us = vec![7.0; 30];
    for runs in [vec![single.clone()], vec![constant.clone()], vec![single, constant]] {
        let html = render_html(&paper_report(&robot, runs)).unwrap();
        let markup = &html[..html.find("<script").unwrap()];
        for bad in ["NaN", "inf"] {
            assert!(!markup.contains(bad), "`{bad}` in the page");
        }
        // serde_json writes a non-finite number as null, which `numbers` refuses.
        for run in embedded_data(&html)["runs"].as_array().unwrap() {
            for field in ["t_s", "q", "manipulability", "position_error", "frames", "tool_table"] {
                assert!(numbers(&run[field]).iter().all(|v| v.is_finite()), "{field}");
            }
        }
    }
}

#[test]
fn a_run_series_is_the_planned_trajectory_and_its_smoothed_run() {
    let problem = Problem::load(Origin::Builtin("paper_example1.toml")).unwrap();
    let outcome = rp_planner::pipeline::run_controller(
        &problem.run_problem().unwrap(),
        rp_planner::ControllerKind::Qp,
        rp_planner::pipeline::RunOptions::SMOOTHED,
        &mut |_| {},
    )
    .unwrap();
    assert!(outcome.error.is_none());
    let run = outcome.run;
    let series = RunSeries::from_run(&run, &problem.robot);
    let records = &run.trajectory.records;
    assert_eq!(series.controller, "qp");
    assert_eq!(series.len(), records.len());
    for (k, record) in records.iter().enumerate() {
        assert_eq!(series.t_s[k], record.time);
        assert_eq!(series.q[k], record.q.as_slice()[..7]);
        assert_eq!(series.qd[k], record.rate.as_slice()[..7]);
        assert_eq!(
            [series.manipulability[k], series.sigma_min[k], series.position_error[k], series.orientation_error[k], series.task_residual[k], series.solve_us[k]],
            [record.manipulability, record.sigma_min, record.position_error, record.orientation_error, record.task_residual, record.solve_us]
        );
        assert_eq!(series.flags[k].is_none(), record.status.is_none(), "step {k}");
    }
    let smoothed = series.smoothed.as_ref().unwrap();
    let samples = &run.smoothed.as_ref().unwrap().trajectory.samples;
    assert_eq!(smoothed.joints.t_s, samples.iter().map(|s| s.t).collect::<Vec<_>>());
    assert_eq!(smoothed.joints.path_t_s, samples.iter().map(|s| s.path_time).collect::<Vec<_>>());
    assert_eq!(smoothed.metrics, run.smoothed.as_ref().unwrap().metrics);
    // The final record carries no command: its solve time does not count.
    assert_eq!(series.commanded_solve_us().len(), records.len() - 1);
    let summary = RunSummary::of(&series, &problem.robot);
    assert_eq!(summary.steps, 400);
    let smoothing = summary.smoothing.unwrap();
    assert_eq!(smoothing.samples, samples.len());
    assert_eq!(smoothing.max_seam_deviation, smoothed.metrics.seam_deviation.iter().copied().fold(0.0, f64::max));
}

#[test]
fn flagged_steps_are_counted_told_charted_and_listed() {
    let robot = paper_robot();
    let mut runs = three_runs(&robot, 120);
    let failed = [10, 11, 12, 13, 40];
    for &k in &failed {
        runs[2].flags[k] = Some(StepFlags { fallback: Some("max_iterations"), ..StepFlags::default() });
    }
    runs[2].flags[40] = Some(StepFlags { fallback: Some("numerical_error"), acceleration_relaxed: true, ..StepFlags::default() });
    runs[1].flags[70] = Some(StepFlags { task_exceeds_rate_limit: true, ..StepFlags::default() });
    runs[0].flags[80] = Some(StepFlags { singular: true, ..StepFlags::default() });
    runs[0].flags[81] = Some(StepFlags { singular: true, ..StepFlags::default() });
    let qp = RunSummary::of(&runs[2], &robot);
    assert_eq!(qp.fallback_steps, failed);
    assert_eq!(qp.fallback_failures, [("max_iterations", 4), ("numerical_error", 1)]);
    assert_eq!(qp.acceleration_relaxed_steps, [40]);
    assert_eq!(RunSummary::of(&runs[1], &robot).task_exceeds_rate_limit_steps, [70]);
    assert_eq!(RunSummary::of(&runs[0], &robot).singular_steps, [80, 81]);

    let input = paper_report(&robot, runs.clone());
    let html = render_html(&input).unwrap();
    let strip = chart(&html, "chart-flags");
    // One row per (run, kind) that occurs, one mark per flagged step.
    assert_eq!(strip.matches(r#"<path class="series""#).count(), 4);
    assert_eq!(strip.matches('M').count(), failed.len() + 1 + 1 + 2);
    assert!(html.contains("QP fallback: 5 steps (10–13, 40)"), "flagged steps listed as ranges");
    assert!(html.contains("singular Jacobian: 2 steps (80–81)"), "singular steps listed");
    assert!(!html.contains("No control step of any controller was flagged"));
    let md = render_markdown(&input).unwrap();
    assert!(md.contains("| QP fallback | 0 | 0 | **5** |"), "{md}");
    assert!(md.contains("The QP failed at 5 steps (max_iterations at 4 steps and numerical_error at 1 step), first at step 10"));
    assert!(md.contains("An acceleration bound had to be dropped at 1 step (first at step 40)."));
    assert!(md.contains("At 1 step the task velocity alone needed more than a joint's rate limit (first at step 70, t = 2.8 s)."));
    assert!(md.contains("| singular Jacobian | **2** | 0 | 0 |"), "{md}");
    assert!(md.contains("The Jacobian was singular at 2 steps (first at step 80, t = 3.2 s): the lost direction was dropped."), "{md}");

    // Without flags there is no strip, and the page says so.
    let html = render_html(&paper_report(&robot, three_runs(&robot, 120))).unwrap();
    assert!(!html.contains(r#"id="chart-flags""#));
    assert!(html.contains("No control step of any controller was flagged"));
}

#[test]
fn rate_violations_and_raw_rate_changes_match_direct_computation() {
    let robot = paper_robot();
    let mut run = smooth_run(&robot, "projection", 0, 80);
    let limit = robot.joints[3].limits.velocity;
    run.qd[20][3] = -1.5 * limit;
    run.qd[21][3] = 1.2 * limit;
    run.qd[50][6] = robot.joints[6].limits.velocity * (1.0 + 1e-12); // round-off, not a violation
    let summary = RunSummary::of(&run, &robot);
    let rate = &summary.rate_violations;
    assert_eq!(rate.steps, 2);
    let worst = rate.worst().unwrap();
    assert_eq!((worst.joint, worst.worst_step, worst.bound, worst.steps), (3, 20, Bound::Min, 2));
    assert!((worst.worst - 0.5 * limit).abs() < 1e-15);
    assert_eq!(rate.joints.len(), 1);
    let change = |k: usize, j: usize| (run.qd[k][j] - run.qd[k - 1][j]).abs() / DT / robot.joints[j].limits.acceleration;
    let direct = (1..80).flat_map(|k| (0..7).map(move |j| (k, j))).map(|(k, j)| change(k, j)).fold(0.0, f64::max);
    // The summary divides by the time between records, here DT up to round-off.
    assert!((summary.peak_raw_acceleration_usage.value - direct).abs() < 1e-12 * direct);
    assert_eq!(summary.peak_raw_acceleration_usage.joint, 3);
    // A step without a command of its own (the final state) is no rate change.
    run.flags[79] = None;
    run.qd[79] = vec![10.0; 7];
    assert!((RunSummary::of(&run, &robot).peak_raw_acceleration_usage.value - direct).abs() < 1e-12 * direct);
}

#[test]
fn the_paragraphs_tell_when_the_waist_passes_through_zero() {
    let robot = paper_robot();
    let mut run = smooth_run(&robot, "pinv", 0, 101);
    // The waist from −10° to +10° in 100 steps: on the positive side from step 51 on
    // (0.2° per step), with the tilt held at 0 (round-off only) and q4+q5+q6 at −180°.
    for (k, q) in run.q.iter_mut().enumerate() {
        q[2] = (-10.0 + 0.2 * k as f64 + 0.1).to_radians();
        q[1] = if k % 2 == 0 { 1e-13 } else { -1e-13 };
        (q[3], q[4], q[5]) = (-0.5, -3.0, 0.5 - std::f64::consts::PI + 3.0);
    }
    let md = render_markdown(&paper_report(&robot, vec![run.clone()])).unwrap();
    let crossing = run.q.iter().position(|q| q[2] > 0.0).unwrap();
    assert_eq!(crossing, 50);
    assert!(md.contains(&format!("q3 waist passes through 0° at t = 2 s (step {crossing})")), "{md}");
    assert!(md.contains("q2 tilt stays at 0° and q4+q5+q6 at −180° (within 0.5°) throughout"), "{md}");
    // A single run has nothing to compare with.
    assert!(!md.contains("## Comparison"));
}

#[test]
fn smoothing_rows_appear_only_with_smoothing_and_long_series_are_thinned() {
    let robot = paper_robot();
    let mut runs = three_runs(&robot, 100);
    let md = render_markdown(&paper_report(&robot, runs.clone())).unwrap();
    assert!(!md.contains("Smoothing"));
    runs[0].smoothed = Some(resampled(&runs[0]));
    let md = render_markdown(&paper_report(&robot, runs.clone())).unwrap();
    assert!(md.contains("| samples | 199 (every 0.02 s) | – | – |"), "{md}");

    // 20 000 smoothed samples on a 320-px joint chart: a few points per pixel column.
    let mut long = smooth_run(&robot, "qp", 1, 20_000);
    long.t_s.iter_mut().for_each(|t| *t *= 0.01);
    let html = render_html(&paper_report(&robot, vec![long])).unwrap();
    let joint = chart(&html, "chart-joint-3");
    let path = &joint[joint.find(" d=\"").unwrap()..];
    let points = path[..path.find("\" ").unwrap()].matches('L').count() + 1;
    assert!(points < 4 * 320 && points > 2 * 200, "{points} points");
}

/// Two candidate starts for one controller: the greedy one fails, the second is chosen.
fn start_choice(controller: &str) -> StartChoice {
    let figures = StartRunFigures {
        min_manipulability: 512.25,
        min_step: 37,
        min_time: 37.0 * DT,
        max_position_error: 1e-5,
        max_orientation_error: 2e-7,
        smoothed_duration: Some(16.5),
        smoothing_failed: false,
        broken_bound: None,
    };
    StartChoice {
        controller: controller.to_string(),
        candidates: vec![
            StartOption { label: "elbow up".into(), start_manipulability: 640.0, run: Err("leaves the seam at step 12 (t = 0.480 s)".into()) },
            StartOption { label: "elbow down".into(), start_manipulability: 600.0, run: Ok(figures) },
        ],
        chosen: 1,
        greedy: 0,
        gain_over_greedy: None,
    }
}

#[test]
fn the_starts_and_bound_sections_are_drawn_from_the_input_in_both_documents() {
    let robot = paper_robot();
    let mut input = paper_report(&robot, three_runs(&robot, 80));
    let plain_md = render_markdown(&input).unwrap();
    let plain_html = render_html(&input).unwrap();
    assert!(!plain_md.contains("## Starts") && !plain_html.contains(r#"<section id="starts">"#));
    assert!(!plain_md.contains("Best possible") && !plain_html.contains(r#"id="best-possible""#));

    input.starts = vec![start_choice("pinv"), start_choice("qp")];
    let upper = 1.25 * input.runs.iter().flat_map(|r| r.manipulability.iter().copied()).fold(0.0, f64::max);
    input.bound = Some(BoundFigures {
        start_rule: "start tilt 0.0000 deg, any branch".into(),
        lower: 0.9 * upper,
        upper,
        grid_deg: 0.25,
        stopped: "tolerance reached".into(),
        free: Some(FreeStartBound { lower: 1.1 * upper, upper: 1.2 * upper, start_tilt: 0.5 }),
    });
    let md = render_markdown(&input).unwrap();
    let html = render_html(&input).unwrap();
    // The sections come after everything the plain report has, in the main column.
    assert!(md.starts_with(plain_md.trim_end()));
    let starts = md.find("## Starts").expect("starts section");
    let bound = md.find("## Best possible min w").expect("bound section");
    assert!(starts < bound);
    // One row per candidate and controller; the chosen ones marked.
    let rows: Vec<&str> = md[starts..bound].lines().filter(|l| l.starts_with("| elbow")).collect();
    assert_eq!(rows.len(), 4, "{rows:?}");
    assert_eq!(rows.iter().filter(|r| r.ends_with("| **chosen** |")).count(), 2);
    assert!(rows.iter().all(|r| r.starts_with("| elbow up |") == r.contains("leaves the seam at step 12")), "{rows:?}");
    assert!(md[starts..bound].contains("pinv: elbow down, whose run has the largest min w (512.2500 in³) of the 1 that follow the seam; the greedy max_manipulability start elbow up does not follow the seam."));
    // What each run reaches of the bracket, recomputed from its manipulability.
    for run in &input.runs {
        let min_w = run.manipulability.iter().copied().fold(f64::INFINITY, f64::min);
        let line = format!("{} reaches {:.1} % of it", run.controller, 100.0 * min_w / upper);
        assert!(md[bound..].contains(&line) && html.contains(&line), "{line}");
    }
    // The chart draws both brackets as bands, labelled right of the plot.
    let best = chart(&html, "chart-best-possible");
    assert_eq!(best.matches(r#"<g class="band">"#).count(), 2);
    assert_eq!(best.matches(r#"<path class="series""#).count(), input.runs.len());
    let plot_right: f64 = attribute(best, "data-plot-right").unwrap().parse().unwrap();
    for (_, label) in elements(best, r#"<text class="band-label""#) {
        assert!(attribute(label, "x").unwrap().parse::<f64>().unwrap() > plot_right);
    }
    let main_end = html.find("</main>").unwrap();
    let (html_starts, html_bound) = (html.find(r#"<section id="starts">"#).unwrap(), html.find(r#"<section id="best-possible">"#).unwrap());
    assert!(html_starts < html_bound && html_bound < main_end, "both in the main column");
    assert_eq!(html[html_starts..html_bound].matches("<tr class=\"chosen\">").count(), 2);

    // A choice naming a candidate it does not have is refused, not a panic.
    input.starts[1].chosen = 2;
    let error = render_html(&input).unwrap_err().to_string();
    assert!(error.contains("qp") && error.contains("chosen"), "{error}");
    input.starts[1].chosen = 1;
    input.bound.as_mut().unwrap().lower = f64::NAN;
    assert!(render_markdown(&input).is_err());
}

#[test]
fn a_start_whose_run_breaks_a_bound_says_which_and_is_not_counted_as_holding() {
    let mut choice = start_choice("projection");
    let mut breaking = choice.candidates[1].clone();
    breaking.label = "wrist flip".into();
    if let Ok(figures) = &mut breaking.run {
        figures.min_manipulability = 900.0; // larger than the chosen run's, but it breaks a limit
        figures.broken_bound = Some("position limit: joint 6 `wrist_pitch` up to 47.8062 deg past its max (step 264)".into());
    }
    choice.candidates.push(breaking);
    let robot = paper_robot();
    let text = rp_planner::report::starts_text(&robot, &choice);
    let line = text.lines().find(|l| l.contains("wrist flip")).expect("a line per candidate");
    assert!(line.contains("run min w 900.0000 in^3 at step 37; breaks position limit: joint 6 `wrist_pitch`"), "{line}");
    assert!(text.lines().next().unwrap().contains("of the 1 of 2 following the seam that hold every limit and bound"), "{text}");
    let mut input = paper_report(&robot, three_runs(&robot, 80));
    input.starts = vec![choice];
    let markdown = render_markdown(&input).expect("renders");
    assert!(markdown.contains("| breaks position limit: joint 6"), "{markdown}");
}
