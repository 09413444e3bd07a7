//! Singular values of the Jacobian: smallest singular value, condition number, numerical rank.

use nalgebra::Vector6;

use super::Jacobian;

/// The six singular values of a 6×n Jacobian, largest first (units of the Jacobian).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularValues {
    values: Vector6<f64>,
    dof: usize,
}

/// The singular values of `j` for a chain of `dof` joints.
pub fn singular_values(j: &Jacobian, dof: usize) -> SingularValues {
    let mut values = j.svd(false, false).singular_values;
    values.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    SingularValues { values, dof }
}

impl SingularValues {
    /// All six, largest first.
    pub fn values(&self) -> &[f64] {
        self.values.as_slice()
    }

    /// σ_max.
    pub fn largest(&self) -> f64 {
        self.values[0]
    }

    /// σ_min, the distance (in the spectral norm) to the nearest rank-deficient Jacobian.
    pub fn smallest(&self) -> f64 {
        self.values[5]
    }

    /// σ_max / σ_min; `f64::INFINITY` when σ_min is 0.
    pub fn condition_number(&self) -> f64 {
        if self.smallest() == 0.0 { f64::INFINITY } else { self.largest() / self.smallest() }
    }

    /// The default rank tolerance `max(6, n) · ε · σ_max` (the convention of LAPACK and NumPy).
    pub fn default_tolerance(&self) -> f64 {
        self.dof.max(6) as f64 * f64::EPSILON * self.largest()
    }

    /// The number of singular values above [`Self::default_tolerance`].
    pub fn rank(&self) -> usize {
        self.rank_with_tolerance(self.default_tolerance())
    }

    /// The number of singular values strictly above `tolerance` (units of the Jacobian).
    pub fn rank_with_tolerance(&self, tolerance: f64) -> usize {
        self.values.iter().filter(|&&s| s > tolerance).count()
    }
}
