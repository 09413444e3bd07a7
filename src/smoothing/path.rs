//! The joint path that time scaling keeps: a natural cubic spline through the raw samples.
//!
//! The spline is parameterised by the raw time `s ∈ [0, T]` (s) with knots at the raw samples
//! `s_k = k·dt`, so `P(s_k) = q_k` exactly and `P'(s)` is the raw joint rate. It is C²: its
//! second derivative is continuous and its third derivative is piecewise constant, which is
//! what a bounded joint jerk needs. "Natural" means `P'' = 0` at both ends.

use crate::kinematics::JointVector;

/// The spline and its first three derivatives with respect to `s` at one point
/// (rad, rad/s, rad/s², rad/s³; length unit for prismatic joints).
#[derive(Debug, Clone, Copy)]
pub(super) struct PathPoint {
    pub position: JointVector,
    pub first: JointVector,
    pub second: JointVector,
}

/// Bounds of |P'|, |P''| and |P'''| over one knot interval, per joint.
#[derive(Debug, Clone, Copy)]
pub(super) struct IntervalBounds {
    pub first: JointVector,
    pub second: JointVector,
    pub third: JointVector,
}

/// A natural cubic spline per joint through `q_0 … q_N` at knots `k·dt`.
#[derive(Debug, Clone)]
pub(super) struct JointSpline {
    dof: usize,
    knot_spacing: f64,
    positions: Vec<JointVector>,
    /// `P''` at the knots.
    curvatures: Vec<JointVector>,
}

impl JointSpline {
    /// The spline through `positions` (at least two) spaced `knot_spacing` s apart.
    pub fn new(positions: &[JointVector], dof: usize, knot_spacing: f64) -> Self {
        let n = positions.len() - 1;
        let h2 = knot_spacing * knot_spacing;
        // M_{k-1} + 4 M_k + M_{k+1} = 6 (q_{k+1} - 2 q_k + q_{k-1}) / h², M_0 = M_N = 0,
        // solved by forward elimination and back substitution (diagonally dominant, stable).
        let mut curvatures = vec![JointVector::zeros(); n + 1];
        let mut upper = vec![0.0; n + 1];
        for k in 1..n {
            let rhs = (positions[k + 1] - positions[k] * 2.0 + positions[k - 1]) * (6.0 / h2);
            let pivot = 4.0 - upper[k - 1];
            upper[k] = 1.0 / pivot;
            curvatures[k] = (rhs - curvatures[k - 1]) / pivot;
        }
        for k in (1..n).rev() {
            let next = curvatures[k + 1];
            curvatures[k] -= next * upper[k];
        }
        Self { dof, knot_spacing, positions: positions.to_vec(), curvatures }
    }

    /// Number of knot intervals `N`.
    pub fn intervals(&self) -> usize {
        self.positions.len() - 1
    }

    /// The parameter range `T = N·dt` (s).
    pub fn duration(&self) -> f64 {
        self.intervals() as f64 * self.knot_spacing
    }

    /// The interval holding `s` and the offset into it, with `s` clamped to `[0, T]`.
    pub fn locate(&self, s: f64) -> (usize, f64) {
        let s = s.clamp(0.0, self.duration());
        let k = ((s / self.knot_spacing) as usize).min(self.intervals() - 1);
        (k, s - k as f64 * self.knot_spacing)
    }

    /// Polynomial coefficients `(b, c, d)` of interval `k`: `P = q_k + b u + c u² + d u³`.
    fn coefficients(&self, k: usize) -> (JointVector, JointVector, JointVector) {
        let h = self.knot_spacing;
        let (m0, m1) = (self.curvatures[k], self.curvatures[k + 1]);
        let b = (self.positions[k + 1] - self.positions[k]) / h - (m0 * 2.0 + m1) * (h / 6.0);
        (b, m0 * 0.5, (m1 - m0) / (6.0 * h))
    }

    /// `P`, `P'`, `P''` at `s` (clamped to `[0, T]`).
    pub fn evaluate(&self, s: f64) -> PathPoint {
        let (k, u) = self.locate(s);
        let (b, c, d) = self.coefficients(k);
        PathPoint {
            position: self.positions[k] + (b + (c + d * u) * u) * u,
            first: b + (c * 2.0 + d * (3.0 * u)) * u,
            second: c * 2.0 + d * (6.0 * u),
        }
    }

    /// Exact bounds of |P'|, |P''|, |P'''| per joint over interval `k`.
    pub fn interval_bounds(&self, k: usize) -> IntervalBounds {
        let h = self.knot_spacing;
        let (b, c, d) = self.coefficients(k);
        let mut first = JointVector::zeros();
        for j in 0..self.dof {
            // P' is a quadratic in u: its extremes are at the ends or at its vertex.
            let rate = |u: f64| (b[j] + (2.0 * c[j] + 3.0 * d[j] * u) * u).abs();
            let mut largest = rate(0.0).max(rate(h));
            if d[j] != 0.0 {
                let vertex = -c[j] / (3.0 * d[j]);
                if vertex > 0.0 && vertex < h {
                    largest = largest.max(rate(vertex));
                }
            }
            first[j] = largest;
        }
        IntervalBounds {
            first,
            second: self.curvatures[k].abs().sup(&self.curvatures[k + 1].abs()),
            third: (d * 6.0).abs(),
        }
    }
}
