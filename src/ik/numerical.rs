//! Numerical inverse kinematics for any chain: damped least squares (Levenberg–Marquardt) on
//! the 6-D pose error, joint bounds respected by projection, several seeded starts.
//!
//! The error is `e = [w (p_target − p); rotation_vector(R_target Rᵀ)]`, the position part
//! weighted by `w = 1 / length scale` so that both halves are dimensionless. A step solves
//! `(J_w J_wᵀ + λ I) y = e`, `Δq = J_wᵀ y` (`J_w` the weighted Jacobian with the columns of fixed
//! joints zeroed), projects `q + Δq` onto the bounds, and is kept only when `|e|` decreases;
//! `λ` shrinks after a kept step and grows after a rejected one. A start whose squared error
//! has not halved within ten steps is caught in a local minimum (or creeping along a
//! singularity) and is abandoned for the next.

use std::f64::consts::PI;

use nalgebra::{Matrix6, Vector6};

use super::limits::JointBounds;
use super::wrap_angle;
use crate::kinematics::{Chain, Frames, JointKind, JointVector, Pose, forward_kinematics, jacobian, rotation_vector};

/// Settings of [`numerical_ik`], each with a default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumericalIkSettings {
    /// How many starts to try (the given start, if any, counts as one).
    pub seeds: usize,
    /// Seed of the deterministic generator of random starts.
    pub random_seed: u64,
    /// Largest number of kept steps per start.
    pub max_iterations: usize,
    /// Converged when the tool point is within this of the target (length unit).
    pub position_tolerance: f64,
    /// ... and the orientation within this angle of the target (rad).
    pub orientation_tolerance: f64,
    /// Damping `λ` of the first step (dimensionless).
    pub initial_damping: f64,
}

impl Default for NumericalIkSettings {
    fn default() -> Self {
        Self {
            seeds: 16,
            random_seed: 0x5eed,
            max_iterations: 100,
            position_tolerance: 1e-10,
            orientation_tolerance: 1e-10,
            initial_damping: 1e-1,
        }
    }
}

/// How a numerical solve ended. Not an error: an unreachable pose simply does not converge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkStatus {
    /// Within both tolerances.
    Converged,
    /// Every start used up its iterations or stopped improving.
    NotConverged,
}

/// The result of a numerical solve: the best joint vector found and its residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumericalIkOutcome {
    /// The joint vector (rad / length unit, padded), within the bounds.
    pub q: JointVector,
    /// Converged or not.
    pub status: IkStatus,
    /// Remaining distance of the tool point from the target (length unit).
    pub position_error: f64,
    /// Remaining angle between the reached and the target orientation (rad).
    pub orientation_error: f64,
    /// Kept steps, summed over the starts tried.
    pub iterations: usize,
    /// How many starts were tried.
    pub seeds_tried: usize,
}

impl NumericalIkOutcome {
    /// Whether the solve converged.
    pub fn converged(&self) -> bool {
        self.status == IkStatus::Converged
    }
}

/// Solves `pose` for `chain` within `bounds`: from `start` (when given) and then from random
/// starts, until one converges; otherwise the start that came closest.
pub fn numerical_ik(
    chain: &Chain,
    bounds: &JointBounds,
    pose: &Pose,
    start: Option<&JointVector>,
    settings: &NumericalIkSettings,
) -> NumericalIkOutcome {
    let solver = Solver::new(chain, bounds, pose, settings);
    let mut starts = Starts::new(chain, bounds, start, settings.random_seed);
    let mut best = solver.run(&starts.next_start());
    let mut iterations = best.iterations;
    while !best.converged() && starts.used < settings.seeds {
        let outcome = solver.run(&starts.next_start());
        iterations += outcome.iterations;
        if outcome.converged() || solver.residual(&outcome) < solver.residual(&best) {
            best = outcome;
        }
    }
    best.iterations = iterations;
    best.seeds_tried = starts.used;
    best
}

/// Every distinct converged solution from `settings.seeds` random starts (distinct modulo 2π
/// for revolute joints), in the order found.
pub fn numerical_ik_solutions(
    chain: &Chain,
    bounds: &JointBounds,
    pose: &Pose,
    settings: &NumericalIkSettings,
) -> Vec<NumericalIkOutcome> {
    let solver = Solver::new(chain, bounds, pose, settings);
    let mut starts = Starts::new(chain, bounds, None, settings.random_seed);
    let mut found: Vec<NumericalIkOutcome> = Vec::new();
    for _ in 0..settings.seeds.max(1) {
        let outcome = solver.run(&starts.next_start());
        if outcome.converged() && !found.iter().any(|f| same_configuration(chain, &f.q, &outcome.q)) {
            found.push(outcome);
        }
    }
    found
}

/// Whether two joint vectors agree to 1e-6 (rad / length unit), revolute angles modulo 2π.
fn same_configuration(chain: &Chain, a: &JointVector, b: &JointVector) -> bool {
    chain.joints().iter().enumerate().all(|(i, joint)| {
        let difference = a[i] - b[i];
        let difference = match joint.kind {
            JointKind::Revolute => wrap_angle(difference),
            JointKind::Prismatic => difference,
        };
        difference.abs() < 1e-6
    })
}

/// Every this many steps a start must have cut its squared error by [`STALL_RATIO`], or it is
/// abandoned.
const STALL_WINDOW: usize = 10;
const STALL_RATIO: f64 = 0.5;


/// Smallest and largest damping; beyond the largest a start has stopped improving.
const MIN_DAMPING: f64 = 1e-12;
const MAX_DAMPING: f64 = 1e8;

/// One pose, one chain, one set of bounds: runs Levenberg–Marquardt from a start.
struct Solver<'a> {
    chain: &'a Chain,
    bounds: &'a JointBounds,
    pose: &'a Pose,
    settings: &'a NumericalIkSettings,
    position_weight: f64,
}

impl<'a> Solver<'a> {
    fn new(chain: &'a Chain, bounds: &'a JointBounds, pose: &'a Pose, settings: &'a NumericalIkSettings) -> Self {
        Self { chain, bounds, pose, settings, position_weight: 1.0 / chain.length_scale() }
    }

    /// The weighted error 6-vector at `q`, and the frames it came from.
    fn error(&self, q: &JointVector) -> (Vector6<f64>, Frames) {
        let frames = forward_kinematics(self.chain, q);
        let tool = frames.tool();
        let dp = (self.pose.position - tool.translation.vector) * self.position_weight;
        let dr = rotation_vector(&(self.pose.rotation * tool.rotation.inverse()));
        (Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z), frames)
    }

    /// A scalar that orders outcomes: the weighted residual.
    fn residual(&self, outcome: &NumericalIkOutcome) -> f64 {
        (outcome.position_error * self.position_weight).hypot(outcome.orientation_error)
    }

    /// The outcome at `q`, whose weighted error is `error`.
    fn outcome(&self, q: JointVector, error: &Vector6<f64>, iterations: usize) -> NumericalIkOutcome {
        let position_error = error.fixed_rows::<3>(0).norm() / self.position_weight;
        let orientation_error = error.fixed_rows::<3>(3).norm();
        let converged = position_error <= self.settings.position_tolerance
            && orientation_error <= self.settings.orientation_tolerance;
        NumericalIkOutcome {
            q,
            status: if converged { IkStatus::Converged } else { IkStatus::NotConverged },
            position_error,
            orientation_error,
            iterations,
            seeds_tried: 1,
        }
    }

    fn run(&self, start: &JointVector) -> NumericalIkOutcome {
        let n = self.chain.dof();
        let mut q = self.bounds.clamp(start);
        let (mut error, mut frames) = self.error(&q);
        let mut damping = self.settings.initial_damping;
        let mut cost_a_window_ago = f64::INFINITY;
        for iteration in 0..self.settings.max_iterations {
            let outcome = self.outcome(q, &error, iteration);
            if outcome.converged() {
                return outcome;
            }
            if iteration % STALL_WINDOW == 0 {
                // A start caught in a local minimum creeps; another start is cheaper.
                if error.norm_squared() > STALL_RATIO * cost_a_window_ago {
                    return outcome;
                }
                cost_a_window_ago = error.norm_squared();
            }
            let mut jacobian = jacobian(self.chain, &frames);
            for row in 0..3 {
                jacobian.row_mut(row).scale_mut(self.position_weight);
            }
            for col in (0..n).filter(|&c| self.bounds.is_fixed(c)) {
                jacobian.column_mut(col).fill(0.0);
            }
            let gram: Matrix6<f64> = jacobian * jacobian.transpose();
            let cost = error.norm_squared();
            let mut improved = false;
            while damping <= MAX_DAMPING {
                let Some(cholesky) = (gram + Matrix6::identity() * damping).cholesky() else {
                    damping *= 10.0;
                    continue;
                };
                let trial = self.bounds.clamp(&(q + jacobian.transpose() * cholesky.solve(&error)));
                let (trial_error, trial_frames) = self.error(&trial);
                if trial_error.norm_squared() < cost {
                    (q, error, frames) = (trial, trial_error, trial_frames);
                    damping = (damping / 10.0).max(MIN_DAMPING);
                    improved = true;
                    break;
                }
                damping *= 5.0;
            }
            if !improved {
                return self.outcome(q, &error, iteration);
            }
        }
        self.outcome(q, &error, self.settings.max_iterations)
    }
}

/// The sequence of starts: the given one, then uniform random points within the bounds
/// (revolute joints within `[−π, π]` where the bounds allow, unbounded prismatic joints
/// within ± the length scale).
struct Starts<'a> {
    chain: &'a Chain,
    bounds: &'a JointBounds,
    given: Option<JointVector>,
    random: SplitMix64,
    used: usize,
}

impl<'a> Starts<'a> {
    fn new(chain: &'a Chain, bounds: &'a JointBounds, given: Option<&JointVector>, seed: u64) -> Self {
        Self { chain, bounds, given: given.copied(), random: SplitMix64(seed), used: 0 }
    }

    fn next_start(&mut self) -> JointVector {
        self.used += 1;
        if let Some(given) = self.given.take() {
            return given;
        }
        let scale = self.chain.length_scale();
        let mut q = JointVector::zeros();
        for (i, joint) in self.chain.joints().iter().enumerate() {
            let (lo, hi) = (self.bounds.lower[i], self.bounds.upper[i]);
            let (natural_lo, natural_hi) = match joint.kind {
                JointKind::Revolute => (-PI, PI),
                JointKind::Prismatic => (-scale, scale),
            };
            let (mut from, mut to) = (lo.max(natural_lo), hi.min(natural_hi));
            if from > to {
                (from, to) = (lo, hi);
            }
            if !(from.is_finite() && to.is_finite()) {
                (from, to) = (natural_lo, natural_hi);
            }
            q[i] = from + (to - from) * self.random.next_unit();
        }
        q
    }
}

/// SplitMix64 (Steele, Lea and Flood 2014): a tiny deterministic generator, enough for starts.
struct SplitMix64(u64);

impl SplitMix64 {
    /// A uniform number in `[0, 1)`.
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
