//! Closed-form inverse kinematics of the robot–positioner chain with the tilt fixed.
//!
//! The paper's method (§2, Table 3), re-derived because the printed formulas are garbled.
//! With the tilt `q2 = C` fixed, frame 2 (the robot base) is `Rz(θ1) · F`, `F` constant.
//!
//! 1. **Table.** The waist axis `z3` is perpendicular to `z2` (`α3 = ±90°`, `a3 = 0`), and the
//!    shoulder, elbow and wrist-pitch axes are parallel to `z3` with no offsets along it, so
//!    the tool point and the approach axis lie in a plane through the waist axis: in frame 2
//!    coordinates `(a' × p')_z = 0`, `p'` the tool point from the origin of frame 2, `a'` the
//!    approach axis. With `n = R_F e_z`, `k = t_F × n` and `m = a × p` (base frame), this reads
//!    `(Rz(θ1) n)·m − (Rz(θ1) k)·a = 0`, that is `A cos θ1 + B sin θ1 = K` with
//!    `A = n_x m_x + n_y m_y − k_x a_x − k_y a_y`, `B = n_x m_y − n_y m_x + k_y a_x − k_x a_y`,
//!    `K = k_z a_z − n_z m_z`; `θ1 = atan2(B, A) ± acos(K / √(A² + B²))`.
//! 2. **Waist.** `x3 = (cos θ3, sin θ3, 0)` in frame 2 lies along the horizontal part of `p'`
//!    (of `a'` when the tool point is on the waist axis): `θ3 = atan2(p'_y, p'_x)` (facing) or
//!    that plus π (reaching over).
//! 3. **Wrist pitch sum.** In frame 3 the approach axis is `sin α6 (sin θ456, −cos θ456, 0)`,
//!    `θ456 = θ4 + θ5 + θ6`.
//! 4. **Planar arm.** The wrist-pitch axis is at `p'' − d7 a'' − a6 (cos θ456, sin θ456)`; the
//!    law of cosines gives `cos θ5`, both signs of `θ5`, then `θ4`; `θ6 = θ456 − θ4 − θ5`.
//! 5. **Roll.** `θ7` is the angle of the target's x axis in frame 6.
//!
//! Every branch is checked by forward kinematics against [`POSITION_TOLERANCE`] and
//! [`ORIENTATION_TOLERANCE`] before it is returned.
//!
//! A chain that is not such a standard DH table (a URDF, modified DH, a base offset, a tool
//! offset off the roll axis) is solved through the standard-DH table equivalent to its joint
//! axes ([`equivalent_dh`]): `T(q) = B · A_1(s_1 q_1) ⋯ A_7(s_7 q_7) · E`. The steps above run
//! on that table for the target `B⁻¹ T E⁻¹`, and the joint values come back as `q_i = s_i θ_i`
//! (offsets removed); the check and the metrics use the chain itself.
//!
//! When `A = B = K = 0` (for the paper's chain: tilt 0 and a vertical approach axis, so the
//! table, waist and wrist-roll axes are parallel) every table angle satisfies step 1: the
//! solutions form a one-parameter family in `q1`, which is sampled at [`FAMILY_SAMPLES`]
//! table angles. Likewise, when the tool point lies on the waist axis with the approach along
//! it, the waist angle is free and is sampled.

use std::f64::consts::{PI, TAU};

use nalgebra::{IsometryMatrix3, Vector3};

use super::reach::{OutOfReach, ReachFailure};
use super::solution::{Branch, ElbowBranch, IkSolution, IkSolutions, TableRoot, WaistBranch};
use super::{ORIENTATION_TOLERANCE, POSITION_TOLERANCE, pose_error, wrap_angle};
use crate::error::{Error, Result};
use crate::kinematics::{
    Chain, Configuration, DhRow, JointKind, JointVector, Pose, Transform, equivalent_dh, manipulability, singular_values,
};

/// The joint (0-based) held at the given tilt: the positioner's tilt, joint 2 of the chain.
pub const TILT_JOINT: usize = 1;

/// How many values of the free parameter sample a degenerate family (every 5°).
pub const FAMILY_SAMPLES: usize = 72;

/// Structure tolerance: an angle (rad) or a length relative to the chain's length scale that
/// counts as zero when matching a chain against the required structure.
const STRUCTURE_TOLERANCE: f64 = 1e-12;

/// `A`, `B`, `K` (length) below this times the chain's length scale count as zero: the pose is
/// degenerate. Rounding leaves them near 1e-16 of the scale.
const DEGENERACY_TOLERANCE: f64 = 1e-12;

/// A horizontal component (length relative to the scale, or of the unit approach axis) below
/// this cannot fix the waist angle.
const DIRECTION_TOLERANCE: f64 = 1e-12;

/// Relative amount by which `|K/R|` or `|cos θ5|` may exceed 1 through rounding and still be
/// treated as the tangent case.
const TANGENT_TOLERANCE: f64 = 1e-12;

/// The closed-form solver of one chain with the structure of the paper's robot–positioner
/// chain. Building it checks the structure once; solving is allocation-free for regular poses.
///
/// The structure is checked on the chain's standard DH table when it is one, and otherwise
/// (or when that table fails only through its tool frame) on the standard-DH table
/// equivalent to its joint axes ([`equivalent_dh`]): a URDF chain, a modified-DH table, a
/// base or tool offset of any kind. The solver then works on that table, the target carried
/// into its frames (`B⁻¹ T E⁻¹`), and checks and scores every solution on the chain itself.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedForm {
    chain: Chain,
    /// The seven standard DH rows the solver works on.
    rows: [DhRow; 7],
    /// `s_i = ±1`: the DH variable of joint `i` is `s_i q_i`.
    signs: [f64; 7],
    /// `B⁻¹` and `E⁻¹` of the equivalent table, `None` when both are the identity.
    frames: Option<(Transform, Transform)>,
    /// `Tz(d1) Rx(α1)`: row 1 without its joint rotation.
    table_fixed: IsometryMatrix3<f64>,
    /// `sin α6` (±1): which way the wrist pitch turns the approach axis.
    sin_alpha6: f64,
    /// Upper-arm, forearm and wrist-pitch link lengths `a4, a5, a6` and the tool offset `d7`.
    a4: f64,
    a5: f64,
    a6: f64,
    d7: f64,
    /// The table's length scale (sum of |a| and |d|, at least 1).
    scale: f64,
    /// What each solution carries.
    metrics: Metrics,
}

/// What each returned solution carries besides its joint vector and branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Metrics {
    /// Manipulability and σ_min (the default). σ_min needs a singular value decomposition,
    /// which costs more than the rest of a branch's solution.
    #[default]
    ManipulabilityAndSigmaMin,
    /// Manipulability only (`sigma_min` is `None`): for bulk use such as manipulability maps.
    Manipulability,
}

/// Every closed-form solution of `pose` with the tilt (joint 2) at `tilt` (rad), best
/// manipulability first. See [`ClosedForm`].
pub fn closed_form_ik(chain: &Chain, pose: &Pose, tilt: f64) -> Result<IkSolutions> {
    ClosedForm::new(chain)?.solve(pose, tilt)
}

impl ClosedForm {
    /// The solver for `chain`, or [`Error::ClosedFormNotApplicable`] saying in one line why its
    /// structure differs from the required one: seven revolute joints whose standard DH table
    /// (the chain's own, or the one equivalent to its joint axes, see [`equivalent_dh`]) has,
    /// 1-based, `a1 = 0`; joint 2 (the tilt) anything; `a3 = 0`, `α3 = ±90°`; `α4 = α5 = 0`,
    /// `d4 = d5 = 0`, `a4, a5 ≠ 0`; `d6 = 0`, `α6 = ±90°`; `a7 = 0`, `α7 = 0`. Joint-angle
    /// offsets and the other lengths are free; the equivalent table has `a7 = α7 = 0` by
    /// construction, so any tool offset after the last joint is.
    pub fn new(chain: &Chain) -> Result<Self> {
        let fail = |reason: String| Error::ClosedFormNotApplicable { reason };
        if chain.dof() != 7 {
            return Err(fail(format!("it has {} joints, the structure has 7", chain.dof())));
        }
        if let Some(i) = (0..7).position(|i| chain.kind(i) != JointKind::Revolute) {
            return Err(fail(format!("joint {} is prismatic, all seven must be revolute", i + 1)));
        }
        // The chain's own table first: for it the solver is exactly today's, no frames.
        let own_reason = match chain.dh_rows() {
            Some(rows) => match check_structure(rows, chain.length_scale()) {
                Ok(()) => return Ok(Self::build(chain, rows, [1.0; 7], None, chain.length_scale())),
                Err(reason) => Some(reason),
            },
            None => None,
        };
        let equivalent = equivalent_dh(chain);
        let rows = equivalent.rows();
        let scale = table_scale(rows);
        if let Err(reason) = check_structure(rows, scale) {
            // A standard table is refused with its own row's reason, in the user's numbering.
            return Err(fail(own_reason.unwrap_or_else(|| format!("{reason}, in the standard DH table equivalent to its joint axes"))));
        }
        let misfit = table_misfit(chain, &equivalent);
        if misfit > REPRODUCTION_TOLERANCE * scale {
            return Err(fail(format!(
                "the standard DH table equivalent to its joint axes reproduces its forward kinematics only to {misfit:.1e} length units (nearly but not exactly parallel axes)"
            )));
        }
        let mut signs = [1.0; 7];
        signs.copy_from_slice(equivalent.signs());
        let identity = Transform::identity();
        let frames = (equivalent.base != identity || equivalent.tool != identity)
            .then(|| (equivalent.base.inverse(), equivalent.tool.inverse()));
        Ok(Self::build(chain, rows, signs, frames, scale))
    }

    fn build(chain: &Chain, rows: &[DhRow], signs: [f64; 7], frames: Option<(Transform, Transform)>, scale: f64) -> Self {
        let mut stored = [rows[0]; 7];
        stored.copy_from_slice(rows);
        Self {
            chain: chain.clone(),
            rows: stored,
            signs,
            frames,
            table_fixed: rows[0].transform(-rows[0].theta_offset),
            sin_alpha6: rows[5].alpha.sin().signum(),
            a4: rows[3].a,
            a5: rows[4].a,
            a6: rows[5].a,
            d7: rows[6].d,
            scale,
            metrics: Metrics::default(),
        }
    }

    /// The standard DH rows the solver works on (the chain's own or its equivalent table's).
    pub fn rows(&self) -> &[DhRow] {
        &self.rows
    }

    /// The same solver, with each solution carrying `metrics`.
    pub fn with_metrics(self, metrics: Metrics) -> Self {
        Self { metrics, ..self }
    }

    /// The chain this solver was built for.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Every solution of `pose` at `tilt` (rad), best manipulability first.
    pub fn solve(&self, pose: &Pose, tilt: f64) -> Result<IkSolutions> {
        let mut solutions = IkSolutions::new();
        self.solve_into(pose, tilt, &mut solutions)?;
        Ok(solutions)
    }

    /// As [`Self::solve`], into `out` (cleared first). For a regular pose this does not
    /// allocate; a degenerate pose fills `out`'s heap part, which is reused on the next call.
    ///
    /// Fails with [`Error::Unreachable`] when no branch reaches the pose, saying how far out
    /// of reach the closest branch is. `out` may be empty without an error only when every
    /// solved branch failed the forward-kinematics check ([`IkSolutions::rejected`]).
    pub fn solve_into(&self, pose: &Pose, tilt: f64, out: &mut IkSolutions) -> Result<()> {
        out.clear();
        let table_pose = self.in_table_frames(pose);
        let mut search = Search { pose: &table_pose, target: pose, tilt: self.signs[TILT_JOINT] * tilt, out, closest: None };
        let fixed = self.table_fixed * self.rows[TILT_JOINT].transform(search.tilt);
        let n = fixed.rotation * Vector3::z();
        let k = fixed.translation.vector.cross(&n);
        let a = table_pose.approach();
        let m = a.cross(&table_pose.position);
        let big_a = n.x * m.x + n.y * m.y - k.x * a.x - k.y * a.y;
        let big_b = n.x * m.y - n.y * m.x + k.y * a.x - k.x * a.y;
        let big_k = k.z * a.z - n.z * m.z;
        let r = big_a.hypot(big_b);
        let zero = DEGENERACY_TOLERANCE * self.scale;
        if r <= zero && big_k.abs() <= zero {
            search.out.set_free_joint(0);
            for i in 0..FAMILY_SAMPLES {
                let q1 = -PI + i as f64 * TAU / FAMILY_SAMPLES as f64;
                self.solve_table_angle(&mut search, q1, TableRoot::Free);
            }
        } else {
            let excess = big_k.abs() - r;
            if excess > TANGENT_TOLERANCE * self.scale {
                return Err(Error::Unreachable(OutOfReach {
                    failure: ReachFailure::ArmPlane,
                    distance: excess,
                    unit: None,
                }));
            }
            let phi = big_b.atan2(big_a);
            let delta = (big_k / r).clamp(-1.0, 1.0).acos();
            let offset = self.rows[0].theta_offset;
            self.solve_table_angle(&mut search, phi + delta - offset, TableRoot::Plus);
            if delta > TANGENT_TOLERANCE && PI - delta > TANGENT_TOLERANCE {
                self.solve_table_angle(&mut search, phi - delta - offset, TableRoot::Minus);
            }
        }
        search.finish()
    }

    /// Every solution of `pose` at `tilt` with the table angle `q1` given too (rad), best
    /// manipulability first: the points of a degenerate family, or the arm's own inverse
    /// kinematics. Branches that `q1` does not fit fail the forward-kinematics check and are
    /// counted in [`IkSolutions::rejected`]; fails with [`Error::Unreachable`] when the arm
    /// cannot reach at all.
    pub fn solve_with_table_angle(&self, pose: &Pose, tilt: f64, q1: f64, out: &mut IkSolutions) -> Result<()> {
        out.clear();
        let table_pose = self.in_table_frames(pose);
        let mut search = Search { pose: &table_pose, target: pose, tilt: self.signs[TILT_JOINT] * tilt, out, closest: None };
        self.solve_table_angle(&mut search, self.signs[0] * q1, TableRoot::Free);
        search.finish()
    }

    /// `pose` as the pose of the table's last frame in its frame 0: `B⁻¹ T E⁻¹`.
    fn in_table_frames(&self, pose: &Pose) -> Pose {
        match &self.frames {
            None => *pose,
            Some((base_inverse, tool_inverse)) => {
                let target = Transform::from_parts(pose.position.into(), pose.rotation);
                Pose::from_frame(&(base_inverse * target * tool_inverse))
            }
        }
    }

    /// Steps 2–5 for one table angle `q1` (rad; here and below the DH variables `s_i q_i`).
    fn solve_table_angle(&self, search: &mut Search<'_>, q1: f64, table: TableRoot) {
        let rows = &self.rows;
        let base = rows[0].transform(q1) * rows[TILT_JOINT].transform(search.tilt);
        let point = base.inverse_transform_point(&search.pose.position.into());
        let approach = base.rotation.inverse() * search.pose.approach();
        let offset = rows[2].theta_offset;
        let along_point = point.x.hypot(point.y) > DIRECTION_TOLERANCE * self.scale;
        let along_approach = approach.x.hypot(approach.y) > DIRECTION_TOLERANCE;
        if along_point || along_approach {
            let theta3 = if along_point { point.y.atan2(point.x) } else { approach.y.atan2(approach.x) };
            for (theta, waist) in [(theta3, WaistBranch::Facing), (theta3 + PI, WaistBranch::Over)] {
                self.solve_waist_angle(search, &base, [q1, theta - offset], BranchSoFar { table, waist });
            }
            return;
        }
        // The tool point is on the waist axis and the approach along it: any waist angle works.
        let samples = if search.out.free_joint() == Some(0) {
            // Already sampling the table angle; one waist angle per sample keeps the family 1-D.
            1
        } else {
            search.out.set_free_joint(2);
            FAMILY_SAMPLES
        };
        for i in 0..samples {
            let q3 = -PI + i as f64 * TAU / FAMILY_SAMPLES as f64;
            self.solve_waist_angle(search, &base, [q1, q3], BranchSoFar { table, waist: WaistBranch::Free });
        }
    }

    /// Steps 3–5 for the table and waist angles `[q1, q3]` (rad), both elbow branches; `base` is
    /// frame 2 at `q1` and the tilt.
    fn solve_waist_angle(&self, search: &mut Search<'_>, base: &IsometryMatrix3<f64>, [q1, q3]: [f64; 2], branch: BranchSoFar) {
        let rows = &self.rows;
        let pose = search.pose;
        let waist = base * rows[2].transform(q3);
        let point = waist.inverse_transform_point(&pose.position.into()).coords;
        let approach = waist.rotation.inverse() * pose.approach();
        let s = self.sin_alpha6;
        let theta456 = (approach.x * s).atan2(-approach.y * s);
        let (s456, c456) = theta456.sin_cos();
        let wrist = point - self.d7 * approach;
        let (x, y) = (wrist.x - self.a6 * c456, wrist.y - self.a6 * s456);
        let (a4, a5) = (self.a4, self.a5);
        let reach2 = x * x + y * y;
        let cos5 = (reach2 - a4 * a4 - a5 * a5) / (2.0 * a4 * a5);
        if cos5.abs() > 1.0 + TANGENT_TOLERANCE {
            let reach = reach2.sqrt();
            let (outer, inner) = (a4.abs() + a5.abs(), (a4.abs() - a5.abs()).abs());
            let miss = if reach > outer {
                OutOfReach { failure: ReachFailure::BeyondReach, distance: reach - outer, unit: None }
            } else {
                OutOfReach { failure: ReachFailure::InsideReach, distance: inner - reach, unit: None }
            };
            if search.closest.is_none_or(|c| miss.distance < c.distance) {
                search.closest = Some(miss);
            }
            return;
        }
        // The roll: the target's x axis in frame 6, with R6 = R3 Rz(θ456) Rx(α6) and cos α6 = 0.
        let x_axis = waist.rotation.inverse() * pose.rotation.matrix().column(0);
        let x_along = c456 * x_axis.x + s456 * x_axis.y;
        let theta7 = (s * x_axis.z).atan2(x_along);
        let theta5 = cos5.clamp(-1.0, 1.0).acos();
        let both = theta5 > TANGENT_TOLERANCE && PI - theta5 > TANGENT_TOLERANCE;
        let elbows = [(theta5, ElbowBranch::Positive), (-theta5, ElbowBranch::Negative)];
        for &(theta5, elbow) in &elbows[..if both { 2 } else { 1 }] {
            let (s5, c5) = theta5.sin_cos();
            let theta4 = y.atan2(x) - (a5 * s5).atan2(a4 + a5 * c5);
            let theta6 = theta456 - theta4 - theta5;
            let mut q = JointVector::zeros();
            let angles = [q1, search.tilt, q3, theta4, theta5, theta6, theta7];
            for (i, (value, row)) in angles.iter().zip(rows).enumerate() {
                // q1, the tilt and q3 are DH variables already; the rest are DH angles.
                let offset = if i < 3 { 0.0 } else { row.theta_offset };
                q[i] = wrap_angle(self.signs[i] * (value - offset));
            }
            let full = Branch { table: branch.table, waist: branch.waist, elbow };
            self.verify_and_push(search.target, q, full, search.out);
        }
    }

    /// Checks `q` by forward kinematics and adds it with its manipulability (and σ_min, when
    /// [`Metrics::ManipulabilityAndSigmaMin`]).
    fn verify_and_push(&self, pose: &Pose, q: JointVector, branch: Branch, out: &mut IkSolutions) {
        let configuration = Configuration::new(&self.chain, &q);
        let (position_error, orientation_error) = pose_error(configuration.frames().tool(), pose);
        if !(position_error <= POSITION_TOLERANCE && orientation_error <= ORIENTATION_TOLERANCE) {
            out.reject();
            return;
        }
        let jacobian = configuration.jacobian();
        let sigma_min = match self.metrics {
            Metrics::ManipulabilityAndSigmaMin => Some(singular_values(jacobian, 7).smallest()),
            Metrics::Manipulability => None,
        };
        out.push(IkSolution {
            q,
            branch,
            manipulability: manipulability(jacobian),
            sigma_min,
            position_error,
            orientation_error,
        });
    }
}

/// A chain's tool frame may differ from the table's by at most this times the table's length
/// scale (length unit; rotations as the matching fraction of a radian) for the table to stand
/// for it.
const REPRODUCTION_TOLERANCE: f64 = 1e-11;

/// Configurations (rad) at which a table is compared with its chain.
const PROBE_CONFIGURATIONS: [[f64; 7]; 3] = [
    [0.0; 7],
    [0.7, -1.1, 2.3, -0.4, 1.9, -2.8, 0.9],
    [-2.2, 0.5, -1.3, 2.9, -0.8, 1.4, -2.5],
];

/// The largest difference between `chain`'s tool frame and `table`'s over
/// [`PROBE_CONFIGURATIONS`] (length unit; rotation-matrix entries times the table's scale).
fn table_misfit(chain: &Chain, table: &crate::kinematics::EquivalentDh) -> f64 {
    let scale = table_scale(table.rows());
    PROBE_CONFIGURATIONS
        .iter()
        .map(|q| {
            let mut padded = JointVector::zeros();
            padded.as_mut_slice()[..7].copy_from_slice(q);
            let (a, b) = (Configuration::new(chain, &padded), table.tool_frame(&padded));
            let tool = a.frames().tool();
            let position = (tool.translation.vector - b.translation.vector).norm();
            let rotation = (tool.rotation.matrix() - b.rotation.matrix()).abs().max() * scale;
            position.max(rotation)
        })
        .fold(0.0, f64::max)
}

/// Sum of `|a| + |d|` over `rows`, at least 1 (length unit).
fn table_scale(rows: &[DhRow]) -> f64 {
    rows.iter().map(|r| r.a.abs() + r.d.abs()).sum::<f64>().max(1.0)
}

/// Whether seven revolute `rows` have the structure [`ClosedForm::new`] requires; the first
/// difference as one line otherwise. `scale` (length unit) sets what counts as a zero length.
fn check_structure(rows: &[DhRow], scale: f64) -> std::result::Result<(), String> {
    let zero_length = |value: f64| value.abs() <= STRUCTURE_TOLERANCE * scale;
    let zero_twist = |row: &DhRow| wrap_angle(row.alpha).abs() <= STRUCTURE_TOLERANCE;
    let right_twist = |row: &DhRow| row.alpha.cos().abs() <= STRUCTURE_TOLERANCE;
    let checks: [(bool, &str); 10] = [
        (zero_length(rows[0].a), "a1 must be 0 (the table axis carries no link length)"),
        (zero_length(rows[2].a), "a3 must be 0"),
        (right_twist(&rows[2]), "alpha3 must be +-90 deg (waist perpendicular to the robot base axis)"),
        (zero_twist(&rows[3]) && zero_twist(&rows[4]), "alpha4 and alpha5 must be 0 (parallel shoulder, elbow and wrist-pitch axes)"),
        (zero_length(rows[3].d) && zero_length(rows[4].d), "d4 and d5 must be 0 (a planar arm)"),
        (!zero_length(rows[3].a) && !zero_length(rows[4].a), "a4 and a5 must not be 0"),
        (zero_length(rows[5].d), "d6 must be 0"),
        (right_twist(&rows[5]), "alpha6 must be +-90 deg"),
        (zero_length(rows[6].a), "a7 must be 0"),
        (zero_twist(&rows[6]), "alpha7 must be 0 (approach axis along the roll axis)"),
    ];
    match checks.iter().find(|(ok, _)| !ok) {
        Some((_, reason)) => Err((*reason).to_string()),
        None => Ok(()),
    }
}

/// One solve in progress: the target, the solutions so far, and the closest miss.
struct Search<'a> {
    /// The target as the pose of the table's last frame (see [`ClosedForm::in_table_frames`]).
    pose: &'a Pose,
    /// The target tool pose of the chain.
    target: &'a Pose,
    tilt: f64,
    out: &'a mut IkSolutions,
    closest: Option<OutOfReach>,
}

impl Search<'_> {
    /// Orders the solutions; an error when no branch reached the pose.
    fn finish(self) -> Result<()> {
        self.out.sort_by_manipulability();
        match self.closest {
            Some(miss) if self.out.is_empty() && self.out.rejected() == 0 => Err(Error::Unreachable(miss)),
            _ => Ok(()),
        }
    }
}

/// The table root and waist branch chosen before the elbow.
#[derive(Debug, Clone, Copy)]
struct BranchSoFar {
    table: TableRoot,
    waist: WaistBranch,
}
