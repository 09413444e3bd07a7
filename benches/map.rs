//! Map bench: throughput of `compute_map` in grid points per second, with 1 and 2 worker
//! threads (rayon pools built explicitly), on case 5's section (`problems/maps/`: torch 5°
//! above horizontal, tilt −10°, every point regular and reachable) at 101 × 101 points, under
//! the maximum-manipulability rule and the continuity rule.
//!
//! Log (`cargo bench --bench map`, which also rewrites its section of `results/benchmarks.md`;
//! points/s = 10 201 / median). Intel Xeon (virtual machine, 2 cores, shared with other
//! engineers' builds); each figure from a run that started after two 2-s windows at least 97 %
//! idle and during which other processes used under 0.3 s of CPU in all (from `/proc/stat`):
//!
//! The first three runs measured case 5 as it then was (torch horizontal, tilt −15°).
//!
//! | when (UTC) | code | max_w 1 / 2 threads | ratio | continuous 1 / 2 threads | ratio |
//! | --- | --- | --- | --- | --- | --- |
//! | 2026-12-14 01:37 | one task per grid row | 145.9k / 261.0k points/s | 1.79× | 143.9k / 262.2k points/s | 1.82× |
//! | 2026-12-14 01:43 | chunks of 32 points, collected | 142.0k / 254.6k points/s | 1.79× | 147.0k / 274.5k points/s | 1.87× |
//! | 2026-12-14 01:47 | chunks of 32 points, written in place | 144.4k / 276.4k points/s | 1.91× | 144.5k / 214.7k points/s | 1.49× |
//! | 2026-12-14 01:53 | as 01:47; case 5 now at β = 85°, tilt −10° | 151.8k / 283.8k points/s | 1.87× | 148.4k / 253.6k points/s | 1.71× |
//! | 2026-12-14 02:14 | as 01:53 (full `cargo bench` run) | 149.2k / 271.3k points/s | 1.82× | 149.2k / 274.7k points/s | 1.84× |
//!
//! The continuity rule's 2-thread figure varies most between clean runs (its columns are
//! 101 tasks of 100 points after a serial walk of the reference row). Runs while another
//! process kept one core busy gave 2 threads no gain at all (about 140k points/s either way):
//! measure on a quiet machine.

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
