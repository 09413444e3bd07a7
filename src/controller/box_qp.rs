//! The QP controller's program: a tracking term, a diagonal quadratic and a linear term over
//! the joint rates in a box ([`TrackingQp`]), and the same written as a dense box QP
//! `min ½ xᵀHx + gᵀx, l ≤ x ≤ u` ([`BoxQp`]), which both solvers take (Clarabel with the
//! `[downhand]` row besides, see [`super::clarabel_solver`]).
//!
//! Everything is fixed-size ([`MAX_JOINTS`]), padded beyond `dof`; building and evaluating a
//! program does not touch the heap.

use nalgebra::{SMatrix, Vector6};

use crate::downhand::DownhandRow;
use crate::kinematics::{Jacobian, JointVector, MAX_JOINTS};

/// An n×n joint-space matrix, padded to [`MAX_JOINTS`]×[`MAX_JOINTS`].
pub type JointMatrix = SMatrix<f64, MAX_JOINTS, MAX_JOINTS>;

/// `min ½ xᵀHx + gᵀx` subject to `lower ≤ x ≤ upper`, over the first `dof` variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxQp {
    /// `H`, symmetric positive definite on the first `dof` rows and columns (cost per
    /// (rad/s)²); zero elsewhere.
    pub hessian: JointMatrix,
    /// `g` (cost per rad/s); zero beyond `dof`.
    pub linear: JointVector,
    /// `l` (rad/s / length unit/s); zero beyond `dof`.
    pub lower: JointVector,
    /// `u`, with `l ≤ u` (rad/s / length unit/s); zero beyond `dof`.
    pub upper: JointVector,
    /// The number of variables `n`.
    pub dof: usize,
}

impl BoxQp {
    /// An empty program of `dof` variables (all zero: to be filled).
    pub fn zeros(dof: usize) -> Self {
        Self {
            hessian: JointMatrix::zeros(),
            linear: JointVector::zeros(),
            lower: JointVector::zeros(),
            upper: JointVector::zeros(),
            dof,
        }
    }

    /// The cost `½ xᵀHx + gᵀx` at `x`.
    pub fn objective(&self, x: &JointVector) -> f64 {
        0.5 * x.dot(&(self.hessian * x)) + self.linear.dot(x)
    }

    /// The cost's gradient `Hx + g` at `x`.
    pub fn gradient(&self, x: &JointVector) -> JointVector {
        self.hessian * x + self.linear
    }

    /// `x` clamped into the box, component by component.
    pub fn clamp(&self, x: &JointVector) -> JointVector {
        let mut clamped = JointVector::zeros();
        for j in 0..self.dof {
            clamped[j] = x[j].clamp(self.lower[j], self.upper[j]);
        }
        clamped
    }

    /// The largest violation of the KKT conditions at `x`, relative to the size of the
    /// gradient terms: 0 at the exact optimum. A joint strictly inside its box must have a zero
    /// gradient, a joint at its lower bound a gradient ≥ 0, at its upper bound ≤ 0; `x` outside
    /// the box counts by how far it is outside (relative to the box width, plus 1).
    pub fn kkt_violation(&self, x: &JointVector) -> f64 {
        let gradient = self.gradient(x);
        let scale = self.gradient_scale(x);
        let mut worst: f64 = 0.0;
        for j in 0..self.dof {
            let (l, u) = (self.lower[j], self.upper[j]);
            let outside = (l - x[j]).max(x[j] - u).max(0.0) / (u - l + 1.0);
            let at_lower = x[j] <= l;
            let at_upper = x[j] >= u;
            let stationarity = match (at_lower, at_upper) {
                (true, true) => 0.0,
                (true, false) => (-gradient[j]).max(0.0),
                (false, true) => gradient[j].max(0.0),
                (false, false) => gradient[j].abs(),
            };
            worst = worst.max(outside).max(stationarity / scale);
        }
        worst
    }

    /// The size of the terms that make up the gradient at `x` (≥ 1 ulp of the cost scale), for
    /// telling a zero multiplier from round-off.
    pub fn gradient_scale(&self, x: &JointVector) -> f64 {
        let mut scale: f64 = f64::MIN_POSITIVE;
        for j in 0..self.dof {
            let mut row: f64 = self.linear[j].abs();
            for k in 0..self.dof {
                row += (self.hessian[(j, k)] * x[k]).abs();
            }
            scale = scale.max(row);
        }
        scale
    }
}

/// `min ½ w_t ‖J x − v̂‖² + ½ xᵀ diag(d) x + cᵀx` subject to `lower ≤ x ≤ upper`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingQp {
    /// `J`, the task Jacobian (rows beyond `task_dimension` zero, padded).
    pub jacobian: Jacobian,
    /// The task dimension `m`.
    pub task_dimension: usize,
    /// `w_t` (s²/length², s²/rad²).
    pub tracking_weight: f64,
    /// `v̂`, the task velocity to track (length unit/s, rad/s; zero beyond `m`).
    pub target: Vector6<f64>,
    /// `d`, positive on the first `dof` joints (s²/rad²).
    pub diagonal: JointVector,
    /// `c` (cost per rad/s).
    pub linear: JointVector,
    /// `l` (rad/s / length unit/s).
    pub lower: JointVector,
    /// `u ≥ l` (rad/s / length unit/s).
    pub upper: JointVector,
    /// The number of joints `n`.
    pub dof: usize,
    /// `[downhand]`'s row `∇θᵀ qd − σ ≤ (θ_max − θ)/dt` (with its slack `σ ≥ 0`), if any; its
    /// pull is already in `linear`. Only the Clarabel backend takes it ([`Self::box_qp`]
    /// drops it).
    pub downhand: Option<DownhandRow>,
}

impl TrackingQp {
    /// An empty program for `dof` joints and task dimension `task_dimension`.
    pub fn zeros(dof: usize, task_dimension: usize) -> Self {
        Self {
            jacobian: Jacobian::zeros(),
            task_dimension,
            tracking_weight: 0.0,
            target: Vector6::zeros(),
            diagonal: JointVector::zeros(),
            linear: JointVector::zeros(),
            lower: JointVector::zeros(),
            upper: JointVector::zeros(),
            dof,
            downhand: None,
        }
    }

    /// The same program as a dense box QP: `H = w_t JᵀJ + diag(d)`, `g = c − w_t Jᵀ v̂`.
    pub fn box_qp(&self) -> BoxQp {
        let mut hessian = self.jacobian.tr_mul(&self.jacobian) * self.tracking_weight;
        for j in 0..self.dof {
            hessian[(j, j)] += self.diagonal[j];
        }
        BoxQp {
            hessian,
            linear: self.linear - self.jacobian.tr_mul(&self.target) * self.tracking_weight,
            lower: self.lower,
            upper: self.upper,
            dof: self.dof,
        }
    }

    /// The task residual `‖J x − v̂‖` (length unit/s and rad/s mixed).
    pub fn residual(&self, x: &JointVector) -> f64 {
        (self.jacobian * x - self.target).rows(0, self.task_dimension).norm()
    }
}
