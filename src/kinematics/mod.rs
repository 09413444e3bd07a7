//! Kinematics of a serial chain (from DH rows or a URDF) as pure functions of the joint
//! vector `q`.
//!
//! Everything here is stack-allocated: a chain holds at most [`MAX_JOINTS`] joints and every
//! joint-indexed quantity is a fixed-size array or matrix padded with zeros beyond
//! [`Chain::dof`]. Padding with zero Jacobian columns leaves `J Jᵀ`, the singular values and
//! the manipulability unchanged, so the padded and the exact quantities agree.
//!
//! Units: angles in rad, lengths in the robot's length unit (inch for the paper's system),
//! the Jacobian's rows are `[vx vy vz wx wy wz]` of the tool point in the base (table) frame.

mod chain;
mod configuration;
mod dh_equivalent;
mod forward;
mod hessian;
mod jacobian;
mod manipulability;
mod pose;
mod singular_states;
mod singular_values;

pub use chain::{Chain, ChainJoint, DhConvention, DhRow, JointKind, Transform, motion};
pub use configuration::Configuration;
pub use dh_equivalent::{EquivalentDh, equivalent_dh};
pub use forward::{Frame, Frames, forward_kinematics};
pub use hessian::{Hessian, hessian};
pub use jacobian::{Jacobian, jacobian};
pub use manipulability::{manipulability, manipulability_and_gradient};
pub use pose::{Pose, euler_zyx, rotation_from_euler_zyx, rotation_vector};
pub use singular_states::{
    NEAR_ANGLE_RAD, NEAR_DISTANCE_FRACTION, PaperSingularState, SingularStateCheck,
    paper_singular_states,
};
pub use singular_values::{SingularValues, singular_values};

/// The largest number of joints a chain may have (a 6-axis arm, a 2-axis positioner and two
/// tracks fit).
pub const MAX_JOINTS: usize = 10;

/// A joint-space vector (rad for revolute joints, length unit for prismatic ones), padded
/// with zeros beyond the chain's `dof`.
pub type JointVector = nalgebra::SVector<f64, MAX_JOINTS>;
