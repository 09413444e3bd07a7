//! The best possible run: a dynamic programme over the self-motion of a pose task.
//!
//! For a pose task the configurations that put the tool on seam pose `k` form, for the
//! paper's 7-joint chain, a one-dimensional self-motion: parametrised by the positioner tilt
//! and the closed-form branch ([`crate::ik::ClosedForm`]), or by the table angle on a
//! degenerate family (tilt 0 with a vertical approach axis). Sampling the tilt every `h` rad
//! (and a family's table angle every `h` rad) at every step gives a layered graph; an edge
//! joins two samples of consecutive steps when every joint moves by at most its rate limit
//! times `dt` (`|Δq_j| ≤ v_j dt`) and both samples lie within the position limits. The path
//! that maximises the smallest manipulability `w` along the seam is found by a max–min
//! dynamic programme, step by step, keeping only the frontier and one back-pointer per sample.
//!
//! - The **lower bound** is that path's min w: a feasible discrete-time run (every sample is
//!   exactly on the seam, every step within the rate limits).
//! - The **upper bound** relaxes the programme by a first-order slack of half a grid step: a
//!   continuous optimum rounded to the nearest samples moves each joint by at most
//!   `½ h |∂q_j/∂τ|` and changes `w` by at most `½ h |∂w/∂τ|` (slopes from neighbouring
//!   samples of the same branch), so edges get that much more room and samples that much more
//!   `w`. The "worst step's best w" (the smallest over steps of the largest `w` reachable at
//!   that step, refined between samples) is a second upper bound; the tighter one is reported.
//!
//! Position limits: a joint whose range is narrower than a full turn has one representative
//! within its limits, which is checked; a joint with a range of a full turn or more is taken
//! as unlimited (its unwrapped value is not part of the programme's state).
//!
//! [`bound`] refines the grid by halving until the bracket is within a tolerance or a time or
//! memory budget runs out; [`schedule`] turns the best path into the reference of the
//! `global` controller ([`controller`]).
//!
//! The torch-axis task (`task = "torch_axis"`) leaves a two-dimensional self-motion (tilt and
//! the roll about the torch axis): see [`bound`] for what it would need.

pub mod bound;
pub mod controller;
pub mod layer;
pub mod programme;
pub mod schedule;

pub use controller::{GlobalController, bound_settings, follow_plan, plan_global, planned_bound};
pub use bound::{BoundReport, BoundSettings, BoundStart, GridResult, StopReason, best_possible};
pub use programme::{GridPath, PathNode};
