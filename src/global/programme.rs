//! The max–min dynamic programme on one grid: layers of samples, step by step.
//!
//! `lower_k(t) = min(w_t, max over exact edges s → t of lower_{k−1}(s))` and the same for the
//! relaxed programme with `w_t + ½Δw_t` and edges widened by both samples' slacks. Only the
//! frontier (two layers) is kept, plus one back-pointer (`u32`) per sample and the rows of
//! every step, from which the best path's samples are recomputed at the end. The tilt rows of
//! step `k` are banded to those within a step (plus a grid step) of the rows reachable at
//! step `k − 1`.

use std::f64::consts::PI;
use std::time::Instant;

use rayon::prelude::*;

use super::layer::{JOINTS, Joints, Layer, Sample, Sampler, TILT, build_layer};
use crate::search::golden_section_min;
use crate::error::{Error, Result};
use crate::ik::{Branch, IkSolutions, TableRoot, wrap_angle};
use crate::kinematics::{Configuration, JointVector, Pose};
use crate::seam::Seam;

/// Where the programme may start.
#[derive(Debug, Clone, PartialEq)]
pub enum StartSamples {
    /// Exactly this configuration (rad, padded).
    Joints(JointVector),
    /// Any solution of the first pose at this tilt (rad): every branch, or every point of a
    /// degenerate family.
    Tilt(f64),
    /// Any solution of the first pose at any tilt of the grid.
    AnyTilt,
}

/// One step of the best path found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathNode {
    /// The tilt (rad).
    pub tilt: f64,
    /// The joint vector (rad), on the step's seam pose.
    pub q: Joints,
    /// Its manipulability (length³).
    pub w: f64,
    /// Its closed-form branch; `None` for a given start configuration.
    pub branch: Option<Branch>,
}

/// The outcome of the programme on one grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// The grid step (rad).
    pub grid_step: f64,
    /// The best feasible path, one node per step `0..=N`.
    pub nodes: Vec<PathNode>,
    /// Its smallest w: the lower bound (length³).
    pub lower: f64,
    /// The relaxed programme's optimum: an upper bound to first order (length³).
    pub upper_programme: f64,
    /// The worst step's best w, refined between samples: an upper bound (length³).
    pub upper_worst_step: f64,
    /// The step where the worst step's best w is attained.
    pub worst_step: usize,
    /// The step of the path's smallest w.
    pub bottleneck_step: usize,
    /// Samples over all steps.
    pub samples: usize,
    /// Bytes held for the back-pointers and rows of every step, plus the largest two layers.
    pub memory_bytes: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// The rows of one step kept for reconstructing the path: tilt, first sample, whether a family.
#[derive(Debug, Clone, Copy)]
struct KeptRow {
    tilt: f64,
    start: u32,
}

/// Values of one layer's samples in both programmes, with their maxima per row and over the
/// layer (a scan stops once no source left can improve on what it has).
#[derive(Debug, Clone, Default)]
struct Values {
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Per row: the largest lower and upper value.
    row_max: Vec<(f64, f64)>,
    /// Over the layer: the largest lower and upper value.
    layer_max: (f64, f64),
}

impl Values {
    /// The values of `layer`'s samples, with samples whose upper value is below `prune_below`
    /// dropped (set to −∞: no path through them can beat that min w), and the maxima.
    fn new(layer: &Layer, mut lower: Vec<f64>, mut upper: Vec<f64>, prune_below: f64) -> Self {
        for (l, u) in lower.iter_mut().zip(upper.iter_mut()) {
            if *u < prune_below {
                (*l, *u) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
            }
        }
        let row_max: Vec<(f64, f64)> = layer
            .rows
            .iter()
            .map(|row| {
                let range = row.start as usize..row.end as usize;
                let max = |values: &[f64]| values[range.clone()].iter().copied().fold(f64::NEG_INFINITY, f64::max);
                (max(&lower), max(&upper))
            })
            .collect();
        let layer_max = row_max.iter().fold((f64::NEG_INFINITY, f64::NEG_INFINITY), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        Self { lower, upper, row_max, layer_max }
    }
}

/// Runs the programme over `seam` with tilt samples every `grid_step` rad within `[tilt_min,
/// tilt_max]`. Samples whose relaxed value falls below `prune_below` (length³; a min w known
/// to be achievable, from a coarser grid, or −∞) are dropped: no path through them can do
/// better, and the band of tilts shrinks to the rows that still can. Fails when no path
/// exists (the seam leaves the reachable set at some step, or the start has no solution),
/// naming the step.
pub fn solve_grid(
    sampler: &Sampler,
    seam: &Seam,
    start: &StartSamples,
    grid_step: f64,
    tilt_range: (f64, f64),
    prune_below: f64,
) -> Result<GridPath> {
    let began = Instant::now();
    let space = sampler.space();
    let grid = TiltGrid::new(grid_step, tilt_range);
    let first_pose = seam.desired_pose(0);
    let start_layer = match start {
        StartSamples::Joints(q) => {
            let configuration = Configuration::new(sampler.solver().chain(), q);
            let mut joints = [0.0; JOINTS];
            joints.copy_from_slice(&q.as_slice()[..JOINTS]);
            let branch = Branch { table: TableRoot::Free, waist: crate::ik::WaistBranch::Free, elbow: crate::ik::ElbowBranch::Positive };
            let sample = Sample { q: joints, w: configuration.manipulability(), branch, slack: [0.0; JOINTS], w_slack: 0.0, peak: true, edge: false };
            Layer::single(q[TILT], sample)
        }
        StartSamples::Tilt(tilt) => build_layer(sampler, &first_pose, &[*tilt], None),
        StartSamples::AnyTilt => build_layer(sampler, &first_pose, &grid.tilts(tilt_range.0, tilt_range.1), Some(grid_step)),
    };
    if start_layer.is_empty() {
        return Err(no_path(0, "the start has no solution within the joint limits"));
    }
    let exact_start = !matches!(start, StartSamples::AnyTilt);
    let mut values = Values::new(
        &start_layer,
        start_layer.samples.iter().map(|s| s.w).collect(),
        start_layer.samples.iter().map(|s| s.w + s.w_slack).collect(),
        prune_below,
    );
    let mut worst = (worst_step_value(sampler, &first_pose, &start_layer, &values, grid_step, exact_start), 0);
    let steps = seam.step_count();
    let mut kept: Vec<(Vec<KeptRow>, Vec<u32>)> = Vec::with_capacity(steps);
    let mut samples = start_layer.len();
    let mut largest_layer = start_layer.len();
    let mut layer = start_layer.clone();
    for k in 1..=steps {
        let Some((low, high)) = reachable_tilts(&layer, &values) else {
            return Err(no_path(k - 1, "no sample of this step is reachable"));
        };
        let reach = space.step_limit[TILT] + grid_step;
        let pose = seam.desired_pose(k);
        let next = build_layer(sampler, &pose, &grid.tilts(low - reach, high + reach), Some(grid_step));
        let (next_values, back) = transition(sampler, grid_step, &layer, &values, &next, prune_below);
        let cheap = worst_step_value(sampler, &pose, &next, &next_values, grid_step, false);
        if cheap < worst.0 {
            worst = (cheap, k);
        }
        samples += next.len();
        largest_layer = largest_layer.max(next.len());
        kept.push((next.rows.iter().map(|r| KeptRow { tilt: r.tilt, start: r.start }).collect(), back));
        layer = next;
        values = next_values;
    }
    let Some((mut index, lower)) = best_index(&values.lower) else {
        return Err(no_path(steps, "no grid path reaches the end of the seam within the limits"));
    };
    let upper_programme = values.upper.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // Walk the back-pointers, then recompute each step's sample from its row.
    let mut indices = vec![0usize; steps + 1];
    for k in (1..=steps).rev() {
        indices[k] = index;
        index = kept[k - 1].1[index] as usize;
    }
    indices[0] = index;
    let mut nodes: Vec<PathNode> = (1..=steps)
        .into_par_iter()
        .map_init(IkSolutions::new, |buffer, k| {
            let (rows, _) = &kept[k - 1];
            let row = rows.partition_point(|r| r.start as usize <= indices[k]) - 1;
            let (row_samples, _) = sampler.row(&seam.desired_pose(k), rows[row].tilt, buffer);
            let sample = row_samples[indices[k] - rows[row].start as usize];
            PathNode { tilt: rows[row].tilt, q: sample.q, w: sample.w, branch: Some(sample.branch) }
        })
        .collect();
    let first = start_layer.samples[indices[0]];
    let first_tilt = start_layer.rows[start_layer.row_of(indices[0])].tilt;
    let given = matches!(start, StartSamples::Joints(_));
    nodes.insert(0, PathNode { tilt: first_tilt, q: first.q, w: first.w, branch: (!given).then_some(first.branch) });
    let bottleneck_step = nodes.iter().enumerate().min_by(|a, b| a.1.w.total_cmp(&b.1.w)).map_or(0, |(k, _)| k);
    let kept_bytes: usize = kept.iter().map(|(rows, back)| rows.len() * size_of::<KeptRow>() + back.len() * 4).sum();
    let layer_bytes = 2 * largest_layer * (size_of::<Sample>() + 2 * size_of::<f64>());
    Ok(GridPath {
        grid_step,
        nodes,
        lower,
        upper_programme,
        upper_worst_step: worst.0,
        worst_step: worst.1,
        bottleneck_step,
        samples,
        memory_bytes: kept_bytes + layer_bytes,
        seconds: began.elapsed().as_secs_f64(),
    })
}

/// The error for a seam the programme finds no path along.
fn no_path(step: usize, reason: &str) -> Error {
    Error::InvalidInput { what: format!("the global programme at step {step}"), reason: reason.to_string() }
}

/// The grid of tilts `i · step` within a range.
#[derive(Debug, Clone, Copy)]
struct TiltGrid {
    step: f64,
    min_index: i64,
    max_index: i64,
}

impl TiltGrid {
    fn new(step: f64, (min, max): (f64, f64)) -> Self {
        Self { step, min_index: (min / step).ceil() as i64, max_index: (max / step).floor() as i64 }
    }

    /// The grid tilts within `[low, high]` (rad), ascending.
    fn tilts(&self, low: f64, high: f64) -> Vec<f64> {
        let from = ((low / self.step).ceil() as i64).max(self.min_index);
        let to = ((high / self.step).floor() as i64).min(self.max_index);
        (from..=to).map(|i| i as f64 * self.step).collect()
    }
}

/// The lowest and highest tilt of a layer's rows that hold a sample reachable in the relaxed
/// programme.
fn reachable_tilts(layer: &Layer, values: &Values) -> Option<(f64, f64)> {
    let reachable = |row: &&super::layer::Row| (row.start..row.end).any(|i| values.upper[i as usize] > f64::NEG_INFINITY);
    let low = layer.rows.iter().find(reachable)?.tilt;
    let high = layer.rows.iter().rev().find(reachable)?.tilt;
    Some((low, high))
}

/// The index and value of the largest finite value.
fn best_index(values: &[f64]) -> Option<(usize, f64)> {
    let (index, &value) = values.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))?;
    (value > f64::NEG_INFINITY).then_some((index, value))
}

/// One step of both programmes from `source` to `target`: the values of `target`'s samples
/// and, per sample, the source of its best exact edge (`u32::MAX` when none).
fn transition(sampler: &Sampler, grid_step: f64, source: &Layer, values: &Values, target: &Layer, prune_below: f64) -> (Values, Vec<u32>) {
    let results: Vec<(f64, f64, u32)> = target
        .rows
        .par_iter()
        .flat_map_iter(|row| {
            (row.start..row.end).map(move |t| best_source(sampler, grid_step, source, values, row.tilt, &target.samples[t as usize]))
        })
        .collect();
    let mut lower = Vec::with_capacity(results.len());
    let mut upper = Vec::with_capacity(results.len());
    let mut back = Vec::with_capacity(results.len());
    for (l, u, from) in results {
        lower.push(l);
        upper.push(u);
        back.push(from);
    }
    (Values::new(target, lower, upper, prune_below), back)
}

/// The best exact and relaxed predecessor values of `target` (at `tilt`), scanning the source
/// rows nearest in tilt first and stopping once neither can improve.
fn best_source(sampler: &Sampler, grid_step: f64, source: &Layer, values: &Values, tilt: f64, target: &Sample) -> (f64, f64, u32) {
    let space = sampler.space();
    let room = space.step_limit[TILT] + grid_step;
    let rows = &source.rows;
    let first = rows.partition_point(|r| r.tilt < tilt - room);
    let last = rows.partition_point(|r| r.tilt <= tilt + room);
    let centre = rows.partition_point(|r| r.tilt < tilt).clamp(first, last);
    let w_upper = target.w + target.w_slack;
    // What the best source could give at most: a scan stops once it has that.
    let lower_goal = target.w.min(values.layer_max.0);
    let upper_goal = w_upper.min(values.layer_max.1);
    let (mut lower, mut upper, mut from) = (f64::NEG_INFINITY, f64::NEG_INFINITY, u32::MAX);
    let (mut up, mut down) = (centre, centre);
    while up < last || down > first {
        let index = if up < last && (down <= first || up - centre <= centre - down) {
            up += 1;
            up - 1
        } else {
            down -= 1;
            down
        };
        let row = &rows[index];
        let (row_lower, row_upper) = values.row_max[index];
        if (row_lower <= lower || lower >= target.w) && (row_upper <= upper || upper >= w_upper) {
            continue;
        }
        let mut visit = |s: usize| {
            let sample = &source.samples[s];
            if values.lower[s] > lower && lower < target.w && space.step_allowed(&sample.q, &target.q, None) {
                lower = values.lower[s];
                from = s as u32;
            }
            if values.upper[s] > upper && upper < w_upper && space.step_allowed(&sample.q, &target.q, Some((&sample.slack, &target.slack))) {
                upper = values.upper[s];
            }
        };
        if row.family {
            let half = space.step_limit[0] + target.slack[0] + row.max_table_slack;
            for range in table_window(source, row, wrap_angle(target.q[0]), half) {
                range.for_each(&mut visit);
            }
        } else {
            (row.start as usize..row.end as usize).for_each(&mut visit);
        }
        if lower >= lower_goal && upper >= upper_goal {
            break;
        }
    }
    (lower.min(target.w), upper.min(w_upper), from)
}

/// The sample ranges of a family row (sorted by wrapped table angle) whose table angle is
/// within `half` (rad) of `centre`, the nearer way round.
fn table_window(layer: &Layer, row: &super::layer::Row, centre: f64, half: f64) -> Vec<std::ops::Range<usize>> {
    let (start, end) = (row.start as usize, row.end as usize);
    if half >= PI {
        return std::iter::once(start..end).collect();
    }
    let keys = &layer.samples[start..end];
    let position = |angle: f64| start + keys.partition_point(|s| wrap_angle(s.q[0]) < angle);
    let (low, high) = (centre - half, centre + half);
    let mut ranges: Vec<std::ops::Range<usize>> =
        std::iter::once(position(low.max(-PI))..position(high.min(PI) + f64::EPSILON)).collect();
    if low < -PI {
        ranges.push(position(low + 2.0 * PI)..end);
    }
    if high > PI {
        ranges.push(start..position(high - 2.0 * PI + f64::EPSILON));
    }
    ranges
}

/// The worst-step bound's value at one step: the largest `w` over the samples reachable in
/// the relaxed programme, refined between samples near each peak (golden-section search of
/// its branch over one grid step either side; along the table angle on a family), `w + ½Δw`
/// at a branch's edge. With `exact_tilt` (a start row at a given tilt) regular samples are
/// exact and only families are refined.
fn worst_step_value(sampler: &Sampler, pose: &Pose, layer: &Layer, values: &Values, grid_step: f64, exact_tilt: bool) -> f64 {
    let mut best = f64::NEG_INFINITY;
    let mut peaks: Vec<(f64, usize, bool)> = Vec::new();
    for row in &layer.rows {
        for i in row.start as usize..row.end as usize {
            if values.upper[i] == f64::NEG_INFINITY {
                continue;
            }
            let sample = &layer.samples[i];
            let refinable = !exact_tilt || row.family;
            if sample.edge && refinable {
                best = best.max(sample.w + sample.w_slack);
            } else if sample.peak && refinable {
                peaks.push((sample.w + sample.w_slack, i, row.family));
            } else {
                best = best.max(sample.w);
            }
        }
    }
    peaks.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut buffer = IkSolutions::new();
    for (ceiling, i, family) in peaks {
        if ceiling <= best {
            break;
        }
        let sample = &layer.samples[i];
        let tilt = layer.rows[layer.row_of(i)].tilt;
        best = best.max(refine_peak(sampler, pose, tilt, sample, family, grid_step, &mut buffer));
    }
    best
}

/// Golden-section steps of a peak's refinement: they shrink two grid steps below 1e-4 of one.
const REFINE_STEPS: usize = 22;

/// The largest `w` of `sample`'s branch within one grid step of it (in tilt, or in the table
/// angle on a family), at least the sample's own.
fn refine_peak(sampler: &Sampler, pose: &Pose, tilt: f64, sample: &Sample, family: bool, grid_step: f64, buffer: &mut IkSolutions) -> f64 {
    let solver = sampler.solver();
    let mut w_at = |x: f64| -> f64 {
        let solved = if family {
            solver.solve_with_table_angle(pose, tilt, x, buffer)
        } else {
            solver.solve_into(pose, x, buffer)
        };
        if solved.is_err() {
            return f64::NEG_INFINITY;
        }
        let matches = |s: &&crate::ik::IkSolution| {
            if family { s.branch.waist == sample.branch.waist && s.branch.elbow == sample.branch.elbow } else { s.branch == sample.branch }
        };
        buffer.solutions().iter().find(matches).map_or(f64::NEG_INFINITY, |s| s.manipulability)
    };
    let centre = if family { sample.q[0] } else { tilt };
    // The largest w is the smallest −w.
    let best = golden_section_min((centre - grid_step, centre + grid_step), REFINE_STEPS, &mut w_at, |w| -w);
    sample.w.max(best)
}
