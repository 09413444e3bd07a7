//! Forward kinematics: the pose of every DH frame.

use nalgebra::{IsometryMatrix3, Point3, Vector3};

use super::{Chain, JointVector, MAX_JOINTS};

/// A rigid transform from a DH frame to the base frame (rotation matrix and translation,
/// length unit).
pub type Frame = IsometryMatrix3<f64>;

/// The poses of frames `0..=n` in the base frame: frame 0 is the base itself, frame `n` the
/// tool.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    frames: [Frame; MAX_JOINTS + 1],
    dof: usize,
}

impl Frames {
    /// Number of joints of the chain these frames belong to.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Frame `i` (0 = base, `dof` = tool).
    ///
    /// # Panics
    /// When `i > dof`.
    pub fn frame(&self, i: usize) -> &Frame {
        assert!(i <= self.dof, "frame {i} of a {}-joint chain", self.dof);
        &self.frames[i]
    }

    /// All frames, base first.
    pub fn as_slice(&self) -> &[Frame] {
        &self.frames[..=self.dof]
    }

    /// The tool frame: origin at the tool point, z along the approach axis.
    pub fn tool(&self) -> &Frame {
        &self.frames[self.dof]
    }

    /// The tool point in the base frame (length unit).
    pub fn tool_point(&self) -> Vector3<f64> {
        self.frames[self.dof].translation.vector
    }

    /// Unit axis of joint `j` (0-based) in the base frame: the z axis of frame `j`.
    pub fn joint_axis(&self, j: usize) -> Vector3<f64> {
        self.frames[j].rotation.matrix().column(2).into_owned()
    }

    /// A point on the axis of joint `j` (0-based): the origin of frame `j` (length unit).
    pub fn joint_origin(&self, j: usize) -> Point3<f64> {
        Point3::from(self.frames[j].translation.vector)
    }
}

/// The poses of all frames at `q` (rad / length unit): `T_i = A_1(q_1) ... A_i(q_i)`.
pub fn forward_kinematics(chain: &Chain, q: &JointVector) -> Frames {
    let mut frames = [Frame::identity(); MAX_JOINTS + 1];
    for (i, row) in chain.rows().iter().enumerate() {
        frames[i + 1] = frames[i] * row.transform(q[i]);
    }
    Frames { frames, dof: chain.dof() }
}
