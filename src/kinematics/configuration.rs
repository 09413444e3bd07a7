//! A configuration: the kinematics already computed for one joint vector.

use super::{
    Chain, Frames, Hessian, Jacobian, JointVector, Pose, SingularValues, forward_kinematics,
    hessian, jacobian, manipulability, manipulability_and_gradient, singular_values,
};

/// The frames and Jacobian of a chain at one `q` (rad / length unit); everything else is
/// derived from them on request. Building one is a pure function of the chain and `q`.
#[derive(Debug, Clone, PartialEq)]
pub struct Configuration {
    q: JointVector,
    frames: Frames,
    jacobian: Jacobian,
}

impl Configuration {
    /// Forward kinematics and Jacobian of `chain` at `q` (padded joint vector).
    pub fn new(chain: &Chain, q: &JointVector) -> Self {
        let frames = forward_kinematics(chain, q);
        let jacobian = jacobian(chain, &frames);
        Self { q: *q, frames, jacobian }
    }

    /// The joint vector (rad / length unit, padded).
    pub fn q(&self) -> &JointVector {
        &self.q
    }

    /// The joint vector as a slice of `dof` values.
    pub fn q_slice(&self) -> &[f64] {
        &self.q.as_slice()[..self.frames.dof()]
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.frames.dof()
    }

    /// Every DH frame in the base frame.
    pub fn frames(&self) -> &Frames {
        &self.frames
    }

    /// The tool pose in the base frame.
    pub fn tool_pose(&self) -> Pose {
        Pose::from_frame(self.frames.tool())
    }

    /// The 6×n geometric Jacobian (padded).
    pub fn jacobian(&self) -> &Jacobian {
        &self.jacobian
    }

    /// The kinematic Hessian `∂J/∂q_i`.
    pub fn hessian(&self, chain: &Chain) -> Hessian {
        hessian(chain, &self.frames, &self.jacobian)
    }

    /// Yoshikawa's manipulability `sqrt(det(J Jᵀ))` (length³ for the paper's chain).
    pub fn manipulability(&self) -> f64 {
        manipulability(&self.jacobian)
    }

    /// Manipulability and its analytic gradient `∂w/∂q` (padded).
    pub fn manipulability_and_gradient(&self, chain: &Chain) -> (f64, JointVector) {
        manipulability_and_gradient(&self.jacobian, &self.hessian(chain))
    }

    /// Singular values of the Jacobian, largest first.
    pub fn singular_values(&self) -> SingularValues {
        singular_values(&self.jacobian, self.dof())
    }
}
