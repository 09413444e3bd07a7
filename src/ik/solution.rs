//! One inverse-kinematics solution, its branch, and the set of all solutions of a pose.

use std::fmt;

use crate::kinematics::JointVector;

/// The most solutions a regular (non-degenerate) fixed-tilt pose has: two table roots × two
/// waist branches × two elbow branches.
pub const MAX_REGULAR_SOLUTIONS: usize = 8;

/// Which root of `A cos θ1 + B sin θ1 = K` gave the table angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TableRoot {
    /// `θ1 = φ + acos(K/R)`.
    Plus,
    /// `θ1 = φ − acos(K/R)`.
    Minus,
    /// The table angle is the free parameter of a degenerate family (or was given).
    Free,
}

/// How the waist turns the arm's plane toward the tool point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WaistBranch {
    /// The waist's x axis points toward the tool point (seen along the waist axis).
    Facing,
    /// The waist is turned half a turn further: the arm reaches over its own base.
    Over,
    /// The waist angle is the free parameter of a degenerate family.
    Free,
}

/// The sign of the elbow's DH angle `θ5` (0 with the upper arm and forearm in line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ElbowBranch {
    /// `sin θ5 ≥ 0`.
    Positive,
    /// `sin θ5 < 0`.
    Negative,
}

/// The branch of a closed-form solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Branch {
    /// Table root.
    pub table: TableRoot,
    /// Waist branch.
    pub waist: WaistBranch,
    /// Elbow branch.
    pub elbow: ElbowBranch,
}

impl fmt::Display for Branch {
    /// `table+/facing/elbow+` and the like; `free` marks a family's parameter.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let table = match self.table {
            TableRoot::Plus => "table+",
            TableRoot::Minus => "table-",
            TableRoot::Free => "table-free",
        };
        let waist = match self.waist {
            WaistBranch::Facing => "facing",
            WaistBranch::Over => "over",
            WaistBranch::Free => "waist-free",
        };
        let elbow = match self.elbow {
            ElbowBranch::Positive => "elbow+",
            ElbowBranch::Negative => "elbow-",
        };
        write!(f, "{table}/{waist}/{elbow}")
    }
}

/// One verified inverse-kinematics solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// The joint vector (rad, padded); revolute angles wrapped into `(−π, π]`.
    pub q: JointVector,
    /// Which branch it came from.
    pub branch: Branch,
    /// Manipulability `sqrt(det(J Jᵀ))` of the whole chain (length³ for the paper's chain).
    pub manipulability: f64,
    /// Smallest singular value of the whole chain's Jacobian; `None` when the solver was asked
    /// for the manipulability only ([`super::closed_form::Metrics::Manipulability`]).
    pub sigma_min: Option<f64>,
    /// Distance of the reached tool point from the target (length unit).
    pub position_error: f64,
    /// Angle between the reached and the target orientation (rad).
    pub orientation_error: f64,
}

/// All solutions of one pose at one tilt.
///
/// A regular pose has at most [`MAX_REGULAR_SOLUTIONS`], stored inline; a degenerate pose
/// (a one-parameter family of solutions) has samples of the family, stored on the heap. Reuse
/// one value across calls of [`super::ClosedForm::solve_into`] so that neither allocates again.
#[derive(Debug, Clone)]
pub struct IkSolutions {
    regular: [IkSolution; MAX_REGULAR_SOLUTIONS],
    regular_count: usize,
    family: Vec<IkSolution>,
    free_joint: Option<usize>,
    rejected: usize,
}

impl Default for IkSolutions {
    fn default() -> Self {
        Self::new()
    }
}

impl IkSolutions {
    /// An empty set (does not allocate).
    pub fn new() -> Self {
        let empty = IkSolution {
            q: JointVector::zeros(),
            branch: Branch { table: TableRoot::Free, waist: WaistBranch::Free, elbow: ElbowBranch::Positive },
            manipulability: 0.0,
            sigma_min: None,
            position_error: 0.0,
            orientation_error: 0.0,
        };
        Self { regular: [empty; MAX_REGULAR_SOLUTIONS], regular_count: 0, family: Vec::new(), free_joint: None, rejected: 0 }
    }

    /// The solutions: every branch of a regular pose, or the samples of a degenerate family.
    pub fn solutions(&self) -> &[IkSolution] {
        if self.free_joint.is_some() { &self.family } else { &self.regular[..self.regular_count] }
    }

    /// Whether the pose is degenerate: its solutions form a continuum.
    pub fn is_degenerate(&self) -> bool {
        self.free_joint.is_some()
    }

    /// The joint (0-based) that parametrises the family of a degenerate pose.
    pub fn free_joint(&self) -> Option<usize> {
        self.free_joint
    }

    /// The solution with the highest manipulability.
    pub fn best(&self) -> Option<&IkSolution> {
        self.solutions().iter().max_by(|a, b| a.manipulability.total_cmp(&b.manipulability))
    }

    /// How many branches were solved but rejected by the forward-kinematics check (they occur
    /// only at numerically ill-conditioned poses).
    pub fn rejected(&self) -> usize {
        self.rejected
    }

    /// Whether there is no solution.
    pub fn is_empty(&self) -> bool {
        self.solutions().is_empty()
    }

    /// Orders the solutions by manipulability, highest first (in place, no allocation).
    pub fn sort_by_manipulability(&mut self) {
        let solutions = if self.free_joint.is_some() {
            &mut self.family[..]
        } else {
            &mut self.regular[..self.regular_count]
        };
        solutions.sort_unstable_by(|a, b| b.manipulability.total_cmp(&a.manipulability));
    }

    pub(super) fn clear(&mut self) {
        self.regular_count = 0;
        self.family.clear();
        self.free_joint = None;
        self.rejected = 0;
    }

    /// Marks the set degenerate in `joint`; solutions found so far move to the family.
    pub(super) fn set_free_joint(&mut self, joint: usize) {
        if self.free_joint.is_none() {
            self.family.extend_from_slice(&self.regular[..self.regular_count]);
            self.regular_count = 0;
        }
        self.free_joint = Some(joint);
    }

    pub(super) fn reject(&mut self) {
        self.rejected += 1;
    }

    /// Adds a solution. The solver's loops (two table roots × two waist branches × two elbow
    /// branches) cannot produce more than a regular set holds.
    pub(super) fn push(&mut self, solution: IkSolution) {
        if self.free_joint.is_some() {
            self.family.push(solution);
        } else {
            debug_assert!(self.regular_count < MAX_REGULAR_SOLUTIONS, "more than 8 regular branches");
            if let Some(slot) = self.regular.get_mut(self.regular_count) {
                *slot = solution;
                self.regular_count += 1;
            }
        }
    }
}
