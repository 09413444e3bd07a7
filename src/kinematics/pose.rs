//! Tool poses and the ZYX Euler angles used in problem files.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use super::Frame;

/// A tool pose: position (length unit) and orientation, both in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Tool point (length unit).
    pub position: Vector3<f64>,
    /// Orientation of the tool frame.
    pub rotation: Rotation3<f64>,
}

impl Pose {
    /// A pose from a position and ZYX Euler angles `(alpha, beta, gamma)` (rad), see
    /// [`rotation_from_euler_zyx`].
    pub fn from_position_euler(position: Vector3<f64>, alpha: f64, beta: f64, gamma: f64) -> Self {
        Self { position, rotation: rotation_from_euler_zyx(alpha, beta, gamma) }
    }

    /// The pose of a frame.
    pub fn from_frame(frame: &Frame) -> Self {
        Self { position: frame.translation.vector, rotation: frame.rotation }
    }

    /// `(alpha, beta, gamma)` (rad) of this pose's rotation, see [`euler_zyx`].
    pub fn euler_zyx(&self) -> [f64; 3] {
        euler_zyx(&self.rotation)
    }

    /// The approach (torch) axis: the z axis of the tool frame.
    pub fn approach(&self) -> Vector3<f64> {
        self.rotation.matrix().column(2).into_owned()
    }
}

/// `R = Rz(alpha) Ry(beta) Rx(gamma)` (angles in rad).
pub fn rotation_from_euler_zyx(alpha: f64, beta: f64, gamma: f64) -> Rotation3<f64> {
    Rotation3::from_euler_angles(gamma, beta, alpha)
}

/// The angles `[alpha, beta, gamma]` (rad) with `R = Rz(alpha) Ry(beta) Rx(gamma)`,
/// `beta ∈ [−π/2, π/2]`. At `|beta| = π/2` (gimbal lock) `gamma` is set to 0.
pub fn euler_zyx(rotation: &Rotation3<f64>) -> [f64; 3] {
    let r = rotation.matrix();
    let cos_beta = r[(0, 0)].hypot(r[(1, 0)]);
    let beta = (-r[(2, 0)]).atan2(cos_beta);
    if cos_beta > 1e-12 {
        [r[(1, 0)].atan2(r[(0, 0)]), beta, r[(2, 1)].atan2(r[(2, 2)])]
    } else {
        [(-r[(0, 1)]).atan2(r[(1, 1)]), beta, 0.0]
    }
}

/// The rotation vector (unit axis times angle in `[0, π]`, rad) of `rotation`.
///
/// Computed as `2 atan2(|v|, w)` from the quaternion, which stays accurate for tiny angles where
/// `acos`-based formulas lose half their digits.
pub fn rotation_vector(rotation: &Rotation3<f64>) -> Vector3<f64> {
    let quaternion = UnitQuaternion::from_rotation_matrix(rotation);
    let (w, v) = if quaternion.w < 0.0 {
        (-quaternion.w, -quaternion.imag())
    } else {
        (quaternion.w, quaternion.imag())
    };
    let s = v.norm();
    if s == 0.0 {
        return Vector3::zeros();
    }
    v * (2.0 * s.atan2(w) / s)
}
