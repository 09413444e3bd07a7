//! `rp-planner bound`: the best achievable min w for a problem's start rule, as a bracket
//! from the global programme ([`rp_planner::global`]).

use std::fmt::Write as _;
use std::path::PathBuf;

use rp_planner::Problem;
use rp_planner::controller::ControllerKind;
use rp_planner::global::{BoundReport, BoundSettings, BoundStart, best_possible, bound_settings, planned_bound};
use rp_planner::ik::SolutionChoice;
use rp_planner::report::{BoundFigures, FreeStartBound};
use rp_planner::run_problem::{RunProblem, StartRule};
use serde_json::json;

/// Arguments of `rp-planner bound`.
#[derive(Debug, clap::Args)]
pub struct BoundArgs {
    /// Problem file (TOML) with [seam] and [start] (pose task).
    problem: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Override the start rule: a start tilt in degrees (any branch), or `any`.
    #[arg(long, value_name = "DEG|any", allow_hyphen_values = true)]
    start_tilt: Option<String>,
    /// The first grid's tilt step (deg).
    #[arg(long, default_value_t = BoundSettings::default().initial_grid_deg)]
    initial_grid: f64,
    /// The finest grid tried (deg).
    #[arg(long, default_value_t = BoundSettings::default().finest_grid_deg)]
    finest_grid: f64,
    /// Stop once (upper − lower) / upper is at most this.
    #[arg(long, default_value_t = BoundSettings::default().tolerance)]
    tolerance: f64,
    /// Wall-time budget for all grids (s).
    #[arg(long, default_value_t = BoundSettings::default().time_budget_s)]
    time_budget: f64,
    /// Memory budget for one grid's back-pointers and frontier (MB).
    #[arg(long, default_value_t = BoundSettings::default().memory_budget_mb)]
    memory_budget: f64,
}

/// Runs `bound`.
pub fn run(args: &BoundArgs) -> anyhow::Result<()> {
    let problem = Problem::from_file(&args.problem)?;
    let start = match args.start_tilt.as_deref() {
        None => None,
        Some("any") => Some(BoundStart::AnyTilt),
        Some(text) => {
            let degrees: f64 = text.trim().parse().map_err(|_| anyhow::anyhow!("--start-tilt: `{text}` is neither a number of degrees nor `any`"))?;
            anyhow::ensure!(degrees.is_finite(), "--start-tilt: `{text}` is not finite");
            Some(BoundStart::Tilt(degrees.to_radians()))
        }
    };
    let settings = BoundSettings {
        initial_grid_deg: args.initial_grid,
        finest_grid_deg: args.finest_grid,
        tolerance: args.tolerance,
        time_budget_s: args.time_budget,
        memory_budget_mb: args.memory_budget,
    };
    let mut problem = problem;
    if problem.start.is_none() && start.is_some() {
        // `--start-tilt` stands in for a missing [start]: the bound plans its own start.
        problem.start = Some(match start {
            Some(BoundStart::Tilt(tilt)) => StartRule::InverseKinematics { tilt, choice: SolutionChoice::MaxManipulability },
            _ => StartRule::AnyTilt { choice: SolutionChoice::MaxManipulability },
        });
    }
    let report = best_possible(&problem.run_problem()?, start, &settings)?;
    let unit = problem.robot.length_unit.symbol();
    if args.json {
        println!("{}", serde_json::to_string(&json_report(&problem, &report))?);
    } else {
        print!("{}", text_report(&problem, &report, unit));
    }
    Ok(())
}

/// The report as text.
fn text_report(problem: &Problem, report: &BoundReport, unit: &str) -> String {
    let mut out = String::new();
    let path = &report.path;
    let start = &path.nodes[0];
    let bottleneck = &path.nodes[path.bottleneck_step];
    let dt = problem.seam.as_ref().map_or(0.0, |s| s.dt());
    let _ = writeln!(out, "bound: {}, {}", problem.origin.display_name(), report.start_rule);
    let _ = writeln!(
        out,
        "  best possible min w  {:.2} - {:.2} {unit}^3 (gap {:.3} %, upper bound from the {})",
        report.lower,
        report.upper,
        100.0 * report.relative_gap(),
        if report.upper_source == "worst_step" { "worst step's best w" } else { "relaxed programme" }
    );
    let _ = writeln!(out, "  grid                 {} deg; stopped: {}", grid_text(path.grid_step.to_degrees()), report.stopped.describe());
    let _ = writeln!(
        out,
        "  start                tilt {:.4} deg, {}, w {:.2} {unit}^3, joints [{}] deg",
        start.tilt.to_degrees(),
        branch_text(start),
        start.w,
        start.q.iter().map(|v| format!("{:.3}", v.to_degrees())).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        out,
        "  bottleneck           step {} (t = {:.3} s), w {:.2} {unit}^3, tilt {:.4} deg, {}",
        path.bottleneck_step,
        path.bottleneck_step as f64 * dt,
        bottleneck.w,
        bottleneck.tilt.to_degrees(),
        branch_text(bottleneck)
    );
    let _ = writeln!(out, "  grid (deg)   lower      upper (programme)  upper (worst step)  samples     memory (MB)  time (s)");
    for g in &report.grids {
        let _ = writeln!(
            out,
            "  {:<12} {:<10.2} {:<18.2} {:<19.2} {:<11} {:<12.1} {:.2}",
            grid_text(g.grid_deg),
            g.lower,
            g.upper_programme,
            g.upper_worst_step,
            g.samples,
            g.memory_mb,
            g.seconds
        );
    }
    let _ = writeln!(out, "  time                 {:.2} s", report.seconds);
    out
}

/// A node's branch, or `given` for a given start configuration.
fn branch_text(node: &rp_planner::global::PathNode) -> String {
    node.branch.map_or_else(|| String::from("given"), |b| b.to_string())
}

/// A grid step as `1/N` when it is one.
fn grid_text(deg: f64) -> String {
    let inverse = 1.0 / deg;
    if deg < 1.0 && (inverse - inverse.round()).abs() < 1e-9 { format!("1/{}", inverse.round()) } else { format!("{deg}") }
}

/// The report as one JSON object.
fn json_report(problem: &Problem, report: &BoundReport) -> serde_json::Value {
    let path = &report.path;
    let start = &path.nodes[0];
    let dt = problem.seam.as_ref().map_or(0.0, |s| s.dt());
    json!({
        "problem": problem.origin.display_name(),
        "length_unit": problem.robot.length_unit.symbol(),
        "start_rule": report.start_rule,
        "lower": report.lower,
        "upper": report.upper,
        "upper_source": report.upper_source,
        "relative_gap": report.relative_gap(),
        "grid_deg": path.grid_step.to_degrees(),
        "stopped": report.stopped,
        "start": {
            "tilt_deg": start.tilt.to_degrees(),
            "branch": start.branch.map(|b| b.to_string()),
            "manipulability": start.w,
            "q_rad": start.q,
        },
        "bottleneck": {
            "step": path.bottleneck_step,
            "t_s": path.bottleneck_step as f64 * dt,
            "manipulability": path.nodes[path.bottleneck_step].w,
        },
        "worst_step": path.worst_step,
        "grids": report.grids,
        "seconds": report.seconds,
    })
}

/// The controllers `compare` runs: the step-by-step ones, and `global` when asked for.
pub fn compare_kinds(global: bool) -> Vec<ControllerKind> {
    let mut kinds = ControllerKind::ALL.to_vec();
    if global {
        kinds.push(ControllerKind::Global);
    }
    kinds
}

/// The brackets `compare --global` shows: the start rule's (the plan `global` followed) and a
/// free start's, unless the start is free already.
pub struct CompareBounds {
    bound: BoundReport,
    free: Option<BoundReport>,
}

/// The brackets of `problem` for `compare --global`.
pub fn compare_bounds(problem: &RunProblem) -> anyhow::Result<CompareBounds> {
    let bound = planned_bound(problem)?;
    let free = match problem.start_rule {
        StartRule::AnyTilt { .. } => None,
        _ => Some(best_possible(problem, Some(BoundStart::AnyTilt), &bound_settings(&problem.controller.global))?),
    };
    Ok(CompareBounds { bound, free })
}

/// The brackets as the report shows them.
pub fn report_figures(bounds: &CompareBounds) -> BoundFigures {
    let bound = &bounds.bound;
    BoundFigures {
        start_rule: bound.start_rule.clone(),
        lower: bound.lower,
        upper: bound.upper,
        grid_deg: bound.path.grid_step.to_degrees(),
        stopped: bound.stopped.describe().to_string(),
        free: bounds.free.as_ref().map(|free| FreeStartBound {
            lower: free.lower,
            upper: free.upper,
            start_tilt: free.path.nodes[0].tilt,
        }),
    }
}
