//! The `[start] choose = "best_run"` rule on the paper's example 2 (tilt −45°, 8 closed-form
//! candidates × 400 steps): the whole selection per controller, as `run` does it (every
//! candidate planned on rayon's pool, smoothing only for ties), and with every candidate
//! smoothed, as `compare` does it for its "starts" table; and, as the reference measured under
//! the same load, one plan from the chosen start (what a fixed start costs).
//!
//! Log (median, `cargo bench --bench start`, which also rewrites its section of
//! `results/benchmarks.md`):
//! - 2026-12-20 10:17 UTC, shared 2-core Xeon VM under heavy load (load average 14, seven
//!   sessions compiling): best_run_example2 pinv 80.6 ms, projection 97.8 ms, qp 442 ms,
//!   qp_all_smoothed 449 ms; plan_from_one_start pinv 10.8 ms, projection 12.4 ms, qp 53.8 ms.
//!   Under that load the selection costs 7.5–8.2 single plans (8 candidates: the two threads
//!   found no free core); each figure is inflated by the load alike.

mod support;

use std::hint::black_box;
use std::path::Path;

use criterion::Criterion;
use rp_planner::controller::ControllerKind;
use rp_planner::start_rule::{CandidateSmoothing, select_start};
use rp_planner::pipeline::{RunOptions, run_controller};
use rp_planner::{Origin, Problem};

/// Example 2 with its start rule switched to `best_run`.
fn example2_best_run() -> Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper_example2.toml");
    let text = std::fs::read_to_string(&path).expect("shipped problem");
    let text = text.replace("choose = \"max_manipulability\"", "choose = \"best_run\"");
    Problem::from_text(&text, Origin::File(path)).expect("valid problem")
}

fn start(c: &mut Criterion) {
    let problem = example2_best_run().run_problem().expect("a run problem");
    let mut group = c.benchmark_group("best_run_example2");
    group.sample_size(10);
    for kind in ControllerKind::ALL {
        group.bench_function(kind.name(), |b| {
            b.iter(|| select_start(black_box(&problem), kind, CandidateSmoothing::TiesOnly).expect("selects"))
        });
    }
    group.bench_function("qp_all_smoothed", |b| {
        b.iter(|| select_start(black_box(&problem), ControllerKind::Qp, CandidateSmoothing::All).expect("selects"))
    });
    group.finish();
    // The reference under the same load: one plan from the chosen start, what a fixed start costs.
    let mut group = c.benchmark_group("plan_from_one_start");
    group.sample_size(10);
    for kind in ControllerKind::ALL {
        let fixed = select_start(&problem, kind, CandidateSmoothing::TiesOnly).expect("selects").fixed_problem(&problem);
        group.bench_function(kind.name(), |b| {
            b.iter(|| run_controller(black_box(&fixed), kind, RunOptions::RAW, &mut |_| {}).expect("plans"))
        });
    }
    group.finish();
}

const IDS: &[&str] = &[
    "best_run_example2/pinv",
    "best_run_example2/projection",
    "best_run_example2/qp",
    "best_run_example2/qp_all_smoothed",
    "plan_from_one_start/pinv",
    "plan_from_one_start/projection",
    "plan_from_one_start/qp",
];

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    start(&mut criterion);
    criterion.final_summary();
    support::record_results("start", IDS);
}
