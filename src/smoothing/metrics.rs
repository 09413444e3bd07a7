//! What smoothing costs: how far the smoothed tool path is from the seam and from the raw path,
//! how much longer it takes, and how much of each joint limit it uses.

use nalgebra::{Rotation3, Vector3};

use super::SmoothedTrajectory;
use crate::error::{Error, Result};
use crate::kinematics::{Chain, JointVector, forward_kinematics, rotation_vector};
use crate::robot::JointLimits;

/// Peak |rate|, |acceleration| and |jerk| of each joint as fractions of its limits.
///
/// Rates and accelerations are the smoothed trajectory's own at its samples; the jerk is the
/// mean over each output period, `(q̈_i − q̈_{i−1}) / output_period`.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitUsage {
    /// Per joint, peak |q̇| / velocity limit.
    pub velocity: Vec<f64>,
    /// Per joint, peak |q̈| / acceleration limit.
    pub acceleration: Vec<f64>,
    /// Per joint, peak |q⃛| / jerk limit.
    pub jerk: Vec<f64>,
}

fn largest(values: &[f64]) -> f64 {
    values.iter().copied().fold(0.0, f64::max)
}

impl LimitUsage {
    /// The largest velocity fraction over all joints.
    pub fn peak_velocity(&self) -> f64 {
        largest(&self.velocity)
    }

    /// The largest acceleration fraction over all joints.
    pub fn peak_acceleration(&self) -> f64 {
        largest(&self.acceleration)
    }

    /// The largest jerk fraction over all joints.
    pub fn peak_jerk(&self) -> f64 {
        largest(&self.jerk)
    }
}

/// The cost of smoothing one trajectory. Lengths in the robot's length unit, angles in rad,
/// times in s.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothingMetrics {
    /// Per smoothed sample, the distance of the tool point from the seam polyline.
    pub seam_deviation: Vec<f64>,
    /// The largest of `seam_deviation`.
    pub max_seam_deviation: f64,
    /// The largest distance of a smoothed tool point from the raw tool path (the polyline
    /// through the raw samples' tool points).
    pub max_raw_path_deviation: f64,
    /// The largest distance of a smoothed tool point from the raw tool point at the same path
    /// time ([`super::SmoothedSample::path_time`], raw tool points interpolated linearly).
    pub max_path_aligned_deviation: f64,
    /// The largest distance of a smoothed tool point from the raw tool point at the same time
    /// `t` (the raw trajectory held at its end after it).
    pub max_time_aligned_deviation: f64,
    /// The largest rotation angle between the smoothed tool frame and the raw tool frame at the
    /// same path time (raw orientations interpolated along the geodesic).
    pub max_orientation_deviation: f64,
    /// Duration of the raw trajectory.
    pub raw_duration: f64,
    /// Duration of the smoothed trajectory.
    pub smoothed_duration: f64,
    /// `smoothed_duration − raw_duration`.
    pub added_duration: f64,
    /// Peak joint rate, acceleration and jerk as fractions of the limits.
    pub limit_usage: LimitUsage,
}

/// The distance from `point` to the nearest point of `segment_start → segment_end`.
fn point_segment_distance(
    point: &Vector3<f64>,
    segment_start: &Vector3<f64>,
    segment_end: &Vector3<f64>,
) -> f64 {
    let along = segment_end - segment_start;
    let length_squared = along.norm_squared();
    let fraction = if length_squared > 0.0 {
        ((point - segment_start).dot(&along) / length_squared).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (point - (segment_start + along * fraction)).norm()
}

/// The distance from `point` to the polyline through `vertices` (length unit); the distance to
/// the single vertex when there is one, infinity when there is none.
pub fn point_polyline_distance(point: &Vector3<f64>, vertices: &[Vector3<f64>]) -> f64 {
    match vertices {
        [] => f64::INFINITY,
        [only] => (point - only).norm(),
        _ => vertices
            .windows(2)
            .map(|pair| point_segment_distance(point, &pair[0], &pair[1]))
            .fold(f64::INFINITY, f64::min),
    }
}

/// Segments per bounding sphere of an [`IndexedPolyline`].
const CHUNK_SEGMENTS: usize = 16;

/// A polyline with a bounding sphere around every [`CHUNK_SEGMENTS`] consecutive segments, so
/// that the exact distance from a point need not visit every segment: a chunk whose sphere is
/// farther than the nearest segment found so far cannot hold a nearer one.
struct IndexedPolyline<'a> {
    vertices: &'a [Vector3<f64>],
    /// Per chunk: centre and radius (length unit) of a sphere holding its segments.
    spheres: Vec<(Vector3<f64>, f64)>,
}

impl<'a> IndexedPolyline<'a> {
    /// Indexes `vertices` (at least two).
    fn new(vertices: &'a [Vector3<f64>]) -> Self {
        let segments = vertices.len() - 1;
        let spheres = (0..segments.div_ceil(CHUNK_SEGMENTS))
            .map(|chunk| {
                let points = &vertices[chunk * CHUNK_SEGMENTS..=((chunk + 1) * CHUNK_SEGMENTS).min(segments)];
                let (low, high) = points.iter().fold((points[0], points[0]), |(low, high), p| (low.inf(p), high.sup(p)));
                let centre = (low + high) * 0.5;
                let radius = points.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
                (centre, radius)
            })
            .collect();
        Self { vertices, spheres }
    }

    /// The distance from `point` to segment `segment` (`vertices[segment] → vertices[segment + 1]`).
    fn segment_distance(&self, point: &Vector3<f64>, segment: usize) -> f64 {
        point_segment_distance(point, &self.vertices[segment], &self.vertices[segment + 1])
    }

    /// An upper bound of the distance from `point`: the distance to the segment `hint` and its
    /// neighbours (clamped to the polyline).
    fn distance_near(&self, point: &Vector3<f64>, hint: usize) -> f64 {
        let last = self.vertices.len() - 2;
        let hint = hint.min(last);
        (hint.saturating_sub(1)..=(hint + 1).min(last))
            .map(|segment| self.segment_distance(point, segment))
            .fold(f64::INFINITY, f64::min)
    }

    /// The exact distance from `point` to the polyline, given an upper bound of it.
    fn distance(&self, point: &Vector3<f64>, upper_bound: f64) -> f64 {
        self.nearest(point, upper_bound, 0).0
    }

    /// The exact distance from `point` to the polyline and the segment where it is reached,
    /// given an upper bound of the distance reached at segment `bound_segment`.
    fn nearest(&self, point: &Vector3<f64>, upper_bound: f64, bound_segment: usize) -> (f64, usize) {
        let segments = self.vertices.len() - 1;
        let mut best = (upper_bound, bound_segment);
        for (chunk, (centre, radius)) in self.spheres.iter().enumerate() {
            if (point - centre).norm() - radius >= best.0 {
                continue;
            }
            for segment in chunk * CHUNK_SEGMENTS..((chunk + 1) * CHUNK_SEGMENTS).min(segments) {
                let distance = self.segment_distance(point, segment);
                if distance < best.0 {
                    best = (distance, segment);
                }
            }
        }
        best
    }

    /// The exact distance from `point` to the polyline, searched first around segment `hint`
    /// (for a run of nearby points, the previous point's segment); returns the segment reached.
    fn nearest_from(&self, point: &Vector3<f64>, hint: usize) -> (f64, usize) {
        let hint = hint.min(self.vertices.len() - 2);
        self.nearest(point, self.segment_distance(point, hint), hint)
    }
}

/// The raw tool pose at time `time` (s): positions interpolated linearly, orientations along
/// the geodesic between neighbouring samples.
fn raw_pose_at(
    positions: &[Vector3<f64>],
    rotations: &[Rotation3<f64>],
    period: f64,
    time: f64,
) -> (Vector3<f64>, Rotation3<f64>) {
    let last = positions.len() - 1;
    if last == 0 {
        return (positions[0], rotations[0]);
    }
    let k = ((time / period).floor().max(0.0) as usize).min(last - 1);
    let fraction = ((time - k as f64 * period) / period).clamp(0.0, 1.0);
    let position = positions[k].lerp(&positions[k + 1], fraction);
    let step = rotation_vector(&(rotations[k].transpose() * rotations[k + 1]));
    (position, rotations[k] * Rotation3::new(step * fraction))
}

/// Measures `smoothed` against the `raw` trajectory it came from (positions, rad / length
/// unit) and the `seam` (polyline of tool positions, length unit), for the robot `chain` with
/// joint `limits`.
///
/// Fails when the chain, the limits and the trajectory disagree on the number of joints, or
/// when the raw trajectory or the seam is empty.
pub fn smoothing_metrics(
    chain: &Chain,
    limits: &[JointLimits],
    raw: &[JointVector],
    smoothed: &SmoothedTrajectory,
    seam: &[Vector3<f64>],
) -> Result<SmoothingMetrics> {
    let dof = chain.dof();
    for (what, input) in [("joint limits", limits.len()), ("smoothed trajectory", smoothed.dof)] {
        if input != dof {
            return Err(Error::SizeMismatch { what, input, required: dof });
        }
    }
    let empty = |what: &str| Error::InvalidInput { what: what.into(), reason: "has no point".into() };
    if raw.is_empty() {
        return Err(empty("raw trajectory"));
    }
    if seam.is_empty() {
        return Err(empty("seam polyline"));
    }

    let raw_tools: Vec<_> = raw.iter().map(|q| *forward_kinematics(chain, q).tool()).collect();
    let raw_positions: Vec<Vector3<f64>> = raw_tools.iter().map(|f| f.translation.vector).collect();
    let raw_rotations: Vec<Rotation3<f64>> = raw_tools.iter().map(|f| f.rotation).collect();
    let raw_duration = (raw.len() - 1) as f64 * smoothed.raw_period;
    let raw_polyline = (raw_positions.len() > 1).then(|| IndexedPolyline::new(&raw_positions));
    let seam_polyline = (seam.len() > 1).then(|| IndexedPolyline::new(seam));
    let mut seam_segment = 0;

    let mut seam_deviation = Vec::with_capacity(smoothed.samples.len());
    let (mut raw_path, mut path_aligned, mut time_aligned, mut orientation) =
        (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for sample in &smoothed.samples {
        let tool = *forward_kinematics(chain, &sample.q).tool();
        let position = tool.translation.vector;
        seam_deviation.push(match &seam_polyline {
            Some(polyline) => {
                let (distance, segment) = polyline.nearest_from(&position, seam_segment);
                seam_segment = segment;
                distance
            }
            None => point_polyline_distance(&position, seam),
        });
        raw_path = match &raw_polyline {
            // A sample nearer the raw path than the largest distance so far cannot raise it:
            // the exact distance is needed only when the distance near the sample's own path
            // time (an upper bound) exceeds it.
            Some(polyline) => {
                let hint = (sample.path_time / smoothed.raw_period).floor().max(0.0) as usize;
                let near = polyline.distance_near(&position, hint);
                if near > raw_path { raw_path.max(polyline.distance(&position, near)) } else { raw_path }
            }
            None => raw_path.max(point_polyline_distance(&position, &raw_positions)),
        };
        let (aligned_position, aligned_rotation) =
            raw_pose_at(&raw_positions, &raw_rotations, smoothed.raw_period, sample.path_time);
        path_aligned = path_aligned.max((position - aligned_position).norm());
        orientation =
            orientation.max(rotation_vector(&(tool.rotation * aligned_rotation.transpose())).norm());
        let (timed_position, _) =
            raw_pose_at(&raw_positions, &raw_rotations, smoothed.raw_period, sample.t.min(raw_duration));
        time_aligned = time_aligned.max((position - timed_position).norm());
    }

    let mut usage =
        LimitUsage { velocity: vec![0.0; dof], acceleration: vec![0.0; dof], jerk: vec![0.0; dof] };
    for (i, sample) in smoothed.samples.iter().enumerate() {
        for (j, limit) in limits.iter().enumerate() {
            usage.velocity[j] = usage.velocity[j].max(sample.qd[j].abs() / limit.velocity);
            usage.acceleration[j] = usage.acceleration[j].max(sample.qdd[j].abs() / limit.acceleration);
            if i > 0 {
                let jerk = (sample.qdd[j] - smoothed.samples[i - 1].qdd[j]) / smoothed.output_period;
                usage.jerk[j] = usage.jerk[j].max(jerk.abs() / limit.jerk);
            }
        }
    }

    let smoothed_duration = smoothed.duration();
    Ok(SmoothingMetrics {
        max_seam_deviation: seam_deviation.iter().copied().fold(0.0, f64::max),
        seam_deviation,
        max_raw_path_deviation: raw_path,
        max_path_aligned_deviation: path_aligned,
        max_time_aligned_deviation: time_aligned,
        max_orientation_deviation: orientation,
        raw_duration,
        smoothed_duration,
        added_duration: smoothed_duration - raw_duration,
        limit_usage: usage,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The indexed distance equals the brute-force one over every segment, for polylines that
    /// wander and come back near themselves, from any hint.
    #[test]
    fn indexed_distance_equals_the_brute_force_distance() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for case in 0..200 {
            let count = 2 + case % 90;
            let mut vertices = vec![Vector3::zeros()];
            for _ in 1..count {
                let step = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                vertices.push(vertices.last().unwrap() + step);
            }
            let polyline = IndexedPolyline::new(&vertices);
            for _ in 0..20 {
                let point = Vector3::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
                let hint = rng.random_range(0..count + 3);
                let near = polyline.distance_near(&point, hint);
                let brute = point_polyline_distance(&point, &vertices);
                assert!(near >= brute);
                assert_eq!(polyline.distance(&point, near), brute, "case {case}");
                let (distance, segment) = polyline.nearest_from(&point, hint);
                assert_eq!(distance, brute, "case {case}");
                assert_eq!(polyline.segment_distance(&point, segment), brute, "case {case}");
            }
        }
    }
}
