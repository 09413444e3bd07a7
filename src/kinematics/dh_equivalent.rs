//! The standard-DH table equivalent to any serial chain (URDF, modified DH, tool or base
//! offsets): the common normals between consecutive joint axis lines, the fixed transforms
//! before the first joint and after the last folded into a base and a tool frame.
//!
//! For a chain with joint axis lines `L_1 … L_n` (at `q = 0`), DH frame `i` (`0 ≤ i < n`) has
//! its z axis along `L_{i+1}` and, for `i ≥ 1`, its origin where the common normal of `L_i`
//! and `L_{i+1}` meets `L_{i+1}`, its x axis along that normal. Frame 0 is the chain's first
//! joint frame; frame `n` lies on `L_n` (so `a_n = α_n = 0`) at the foot of the tool point,
//! its x axis the tool's projected. Where the normal is not unique (parallel axes) the one
//! through the previous origin is taken (`d = 0`); where its direction is (intersecting
//! axes), the sign that agrees with the chain's own frame there. A joint whose axis is
//! antiparallel to the previous, parallel one has its direction reversed (its DH angle is
//! `−q`), so that parallel axes get `α = 0` rather than `±π`. Then
//!
//! `T_tool(q) = B · A_1(s_1 q_1) ⋯ A_n(s_n q_n) · E`,
//!
//! `A_i` the standard rows, `s_i = ±1` the direction signs, `B` and `E` constant. For a chain
//! built from a standard DH table with the tool at its last frame the table itself comes back
//! (`B = E = I`, every `s_i = 1`).

use nalgebra::Vector3;

use super::chain::{Chain, DhRow, JointKind, Transform};
use super::{JointVector, MAX_JOINTS, forward_kinematics};

/// Consecutive joint axes whose directions differ by less than this angle (rad) are treated
/// as parallel.
const PARALLEL_TOLERANCE: f64 = 1e-9;

/// A length below this times the chain's length scale counts as zero (coincident axes, a tool
/// x axis along the last joint axis).
const LENGTH_TOLERANCE: f64 = 1e-12;

/// The standard-DH description of a chain, see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct EquivalentDh {
    rows: [DhRow; MAX_JOINTS],
    signs: [f64; MAX_JOINTS],
    dof: usize,
    /// From the chain's base frame to DH frame 0 (length unit).
    pub base: Transform,
    /// From DH frame `n` to the chain's tool frame (length unit).
    pub tool: Transform,
}

impl EquivalentDh {
    /// The standard DH rows, base to tool (lengths in the chain's unit, angles in rad).
    pub fn rows(&self) -> &[DhRow] {
        &self.rows[..self.dof]
    }

    /// `s_i = ±1` per joint: the DH variable of joint `i` is `s_i q_i` (rad / length unit).
    pub fn signs(&self) -> &[f64] {
        &self.signs[..self.dof]
    }

    /// Whether `B` and `E` are the identity and every sign is `+1`: the rows alone are the
    /// chain.
    pub fn is_plain(&self) -> bool {
        self.base == Transform::identity() && self.tool == Transform::identity() && self.signs().iter().all(|&s| s == 1.0)
    }

    /// The tool frame at `q` (rad / length unit, padded) computed through the table:
    /// `B · A_1(s_1 q_1) ⋯ A_n(s_n q_n) · E`.
    pub fn tool_frame(&self, q: &JointVector) -> Transform {
        let mut frame = self.base;
        for (i, row) in self.rows().iter().enumerate() {
            frame *= row.transform(self.signs[i] * q[i]);
        }
        frame * self.tool
    }
}

/// The standard-DH table equivalent to `chain`, see the module documentation. Exact (to
/// rounding) for every chain whose consecutive axes are parallel either exactly or not
/// within 1e-9 rad of parallel; for axes closer than that to parallel the table is only
/// approximate, and [`EquivalentDh::tool_frame`] tells by how much.
pub fn equivalent_dh(chain: &Chain) -> EquivalentDh {
    let n = chain.dof();
    let frames = forward_kinematics(chain, &JointVector::zeros());
    let scale = chain.length_scale();
    let mut signs = [1.0; MAX_JOINTS];
    let mut rows = [DhRow { a: 0.0, alpha: 0.0, d: 0.0, theta_offset: 0.0, kind: JointKind::Revolute }; MAX_JOINTS];
    let column = |frame: &Transform, c: usize| frame.rotation.matrix().column(c).into_owned();
    // The current DH frame i: origin, x, z (base coordinates).
    let first = frames.frame(0);
    let (mut origin, mut x, mut z) = (first.translation.vector, column(first, 0), column(first, 2));
    for i in 0..n - 1 {
        let next = frames.frame(i + 1);
        let point = next.translation.vector;
        let mut axis = column(next, 2);
        let parallel = z.cross(&axis).norm() <= PARALLEL_TOLERANCE;
        if parallel && z.dot(&axis) < 0.0 {
            signs[i + 1] = -1.0;
            axis = -axis;
        }
        let hint = column(next, 0);
        let (next_origin, next_x, d) = if parallel {
            let offset = point - origin;
            let across = offset - z * offset.dot(&z);
            let direction = if across.norm() > LENGTH_TOLERANCE * scale { across.normalize() } else { perpendicular(&hint, &z, &x) };
            (origin + across, direction, 0.0)
        } else {
            // Closest points of origin + s z and point + t axis.
            let w = origin - point;
            let (b, dz, da) = (z.dot(&axis), z.dot(&w), axis.dot(&w));
            let denominator = 1.0 - b * b;
            let s = (b * da - dz) / denominator;
            let t = (da - b * dz) / denominator;
            (point + axis * t, z.cross(&axis).normalize(), s)
        };
        let next_x = if next_x.dot(&hint) < 0.0 { -next_x } else { next_x };
        let foot = origin + z * d;
        rows[i] = DhRow {
            a: (next_origin - foot).dot(&next_x),
            alpha: signed_angle(&z, &axis, &next_x),
            d,
            theta_offset: signed_angle(&x, &next_x, &z),
            kind: chain.kind(i),
        };
        (origin, x, z) = (next_origin, next_x, axis);
    }
    // Frame n: on the last axis at the foot of the tool point, x the tool's projected.
    let tool = frames.tool();
    let d = (tool.translation.vector - origin).dot(&z);
    let last_x = perpendicular(&column(tool, 0), &z, &perpendicular(&column(tool, 1), &z, &x));
    rows[n - 1] = DhRow { a: 0.0, alpha: 0.0, d, theta_offset: signed_angle(&x, &last_x, &z), kind: chain.kind(n - 1) };
    let base = *first;
    let mut last = base;
    for row in &rows[..n] {
        last *= row.transform(0.0);
    }
    let tool = last.inverse() * tool;
    EquivalentDh { rows, signs, dof: n, base, tool }
}

/// `v` projected onto the plane normal to the unit `z`, normalised; `fallback` when `v` is
/// (nearly) along `z`.
fn perpendicular(v: &Vector3<f64>, z: &Vector3<f64>, fallback: &Vector3<f64>) -> Vector3<f64> {
    let projected = v - z * v.dot(z);
    if projected.norm() > 1e-9 { projected.normalize() } else { *fallback }
}

/// The angle (rad) that turns unit `from` onto unit `to` about unit `axis` (both normal to it).
fn signed_angle(from: &Vector3<f64>, to: &Vector3<f64>, axis: &Vector3<f64>) -> f64 {
    from.cross(to).dot(axis).atan2(from.dot(to))
}
