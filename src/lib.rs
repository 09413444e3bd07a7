//! # rp-planner
//!
//! Trajectory planning for a welding robot and its workpiece positioner, modelled as one
//! redundant serial chain whose reference frame is on the positioner table (after
//! "Analysis of Singularity and Redundancy Control for Robot-Positioner System").
//!
//! The data flows one way:
//!
//! ```text
//! problem file (TOML) ─► Problem (validated) ─► kinematics of the chain at q
//! ```
//!
//! ## Units
//! Inside the library angles are in rad and lengths in the robot's declared length unit
//! (inch for the paper's system). Problem files give angles in degrees. Jacobian rows are
//! `[vx vy vz wx wy wz]` of the tool point in the base (table) frame.
//!
//! ## Kinematics
//! With `A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)` and `T = A_1 ⋯ A_n`, the geometric Jacobian, the
//! kinematic Hessian `∂J/∂q_i`, Yoshikawa's manipulability `w = sqrt(det(J Jᵀ))` and its
//! analytic gradient `∂w/∂q_i = w · tr(Jᵀ (J Jᵀ)⁻¹ ∂J/∂q_i)` are pure functions of `q`, computed
//! without heap allocation (see [`kinematics`]).

pub mod error;
pub mod ik;
pub mod kinematics;
pub mod output;
pub mod problem;
pub mod report;
pub mod robot;
pub mod smoothing;
pub mod units;

pub use error::{Error, Result};
pub use kinematics::{Chain, Configuration, DhRow, Jacobian, JointKind, JointVector, MAX_JOINTS, Pose};
pub use problem::{Origin, Problem};
pub use robot::{Joint, JointLimits, Robot};
pub use smoothing::{SmoothedTrajectory, Smoother, SmootherSettings};
pub use units::LengthUnit;
