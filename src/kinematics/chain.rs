//! A serial chain of standard (distal) Denavit–Hartenberg rows.

use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3};

use super::{JointVector, MAX_JOINTS};
use crate::error::{Error, Result};

/// Whether a joint rotates about or slides along its axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Rotates about the z axis of the previous frame; its variable is an angle (rad).
    Revolute,
    /// Slides along the z axis of the previous frame; its variable is a length (length unit).
    Prismatic,
}

/// One standard DH row: `A = Rz(theta) Tz(d) Tx(a) Rx(alpha)`.
///
/// For a revolute joint `theta = q + theta_offset`; for a prismatic joint `d = q + d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    /// Link length along the new x axis (length unit).
    pub a: f64,
    /// Link twist about the new x axis (rad).
    pub alpha: f64,
    /// Link offset along the previous z axis (length unit); added to `q` for prismatic joints.
    pub d: f64,
    /// Joint angle offset about the previous z axis (rad); added to `q` for revolute joints.
    pub theta_offset: f64,
    /// Revolute or prismatic.
    pub kind: JointKind,
}

impl DhRow {
    /// The homogeneous transform of this row at joint value `q` (rad or length unit).
    pub fn transform(&self, q: f64) -> IsometryMatrix3<f64> {
        let (theta, d) = match self.kind {
            JointKind::Revolute => (q + self.theta_offset, self.d),
            JointKind::Prismatic => (self.theta_offset, self.d + q),
        };
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = self.alpha.sin_cos();
        #[rustfmt::skip]
        let rotation = Matrix3::new(
            ct, -st * ca,  st * sa,
            st,  ct * ca, -ct * sa,
            0.0,      sa,       ca,
        );
        IsometryMatrix3::from_parts(
            Translation3::new(self.a * ct, self.a * st, d),
            Rotation3::from_matrix_unchecked(rotation),
        )
    }
}

/// A serial chain of at most [`MAX_JOINTS`] DH rows, stored inline (no heap).
///
/// Frame 0 is the reference (base) frame; frame `i` is attached to link `i`; the origin of the
/// last frame is the tool point and its z axis the approach (torch) axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    rows: [DhRow; MAX_JOINTS],
    dof: usize,
}

impl Chain {
    /// Builds a chain from its rows, base to tool.
    ///
    /// Fails when there are no rows or more than [`MAX_JOINTS`].
    pub fn new(rows: &[DhRow]) -> Result<Self> {
        if rows.is_empty() || rows.len() > MAX_JOINTS {
            return Err(Error::SizeMismatch {
                what: "DH table",
                input: rows.len(),
                required: rows.len().clamp(1, MAX_JOINTS),
            });
        }
        let filler = DhRow { a: 0.0, alpha: 0.0, d: 0.0, theta_offset: 0.0, kind: JointKind::Revolute };
        let mut stored = [filler; MAX_JOINTS];
        stored[..rows.len()].copy_from_slice(rows);
        Ok(Self { rows: stored, dof: rows.len() })
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The DH rows, base to tool.
    pub fn rows(&self) -> &[DhRow] {
        &self.rows[..self.dof]
    }

    /// Copies a joint slice (rad / length unit) into a padded [`JointVector`], checking its length.
    pub fn joint_vector(&self, q: &[f64]) -> Result<JointVector> {
        if q.len() != self.dof {
            return Err(Error::SizeMismatch { what: "joint vector", input: q.len(), required: self.dof });
        }
        let mut padded = JointVector::zeros();
        padded.as_mut_slice()[..self.dof].copy_from_slice(q);
        Ok(padded)
    }
}
