//! Map bench: throughput of `compute_map` in grid points per second, with 1 and 2 worker
//! threads (rayon pools built explicitly), on case 5's section (`problems/maps/`: torch
//! horizontal, tilt −15°, every point regular and reachable) at 101 × 101 points, under the
//! maximum-manipulability rule and the continuity rule.
//!
//! Log (`cargo bench --bench map`, which also rewrites its section of `results/benchmarks.md`;
//! points/s = 10 201 / median):
//!
//! (filled in below once measured)

mod support;

use std::path::Path;

use criterion::{Criterion, Throughput};
use rp_planner::map::{BranchRule, compute_map};
use rp_planner::problem::MapProblem;
use std::hint::black_box;

/// Grid points along each axis of the benched map.
const SIDE: usize = 101;

fn maps(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/maps/case5_xy_table_large_w.toml");
    let mut problem = MapProblem::from_file(&path).expect("shipped map file is valid");
    problem.map.horizontal.points = SIDE;
    problem.map.vertical.points = SIDE;
    let mut continuous = problem.clone();
    let reference = [SIDE / 2, SIDE / 2];
    let start = compute_map(&problem.robot, &problem.map, &|_| {}).expect("map").at(reference).reached().expect("reached").q;
    continuous.map.branch = BranchRule::Continuous { reference, q: start };

    let mut group = c.benchmark_group("map");
    group.throughput(Throughput::Elements(problem.map.len() as u64));
    group.sample_size(20);
    for (name, problem) in [("max_w", &problem), ("continuous", &continuous)] {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
            group.bench_function(format!("{name}_{threads}_thread{}", if threads == 1 { "" } else { "s" }), |b| {
                b.iter(|| pool.install(|| compute_map(&problem.robot, black_box(&problem.map), &|_| {}).expect("map")))
            });
        }
    }
    group.finish();
}

const IDS: &[&str] = &["map/max_w_1_thread", "map/max_w_2_threads", "map/continuous_1_thread", "map/continuous_2_threads"];

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    maps(&mut criterion);
    criterion.final_summary();
    support::record_results("map", IDS);
}
