//! # rp-planner
//!
//! Trajectory planning for a welding robot and its workpiece positioner, modelled as one
//! redundant serial chain whose reference frame is on the positioner table (after
//! "Analysis of Singularity and Redundancy Control for Robot-Positioner System").
//!
//! ## In ten lines
//!
//! Plan the paper's example 1 with the QP, smooth it, and read the result:
//!
//! ```
//! use rp_planner::pipeline::{RunOptions, run_controller};
//! use rp_planner::{ControllerKind, Origin, Problem};
//!
//! let problem = Problem::load(Origin::Builtin("paper_example1.toml"))?.run_problem()?;
//! let outcome = run_controller(&problem, ControllerKind::Qp, RunOptions::SMOOTHED, &mut |_| {})?;
//! assert!(outcome.error.is_none(), "the QP follows the seam");
//! let records = &outcome.run.trajectory.records;
//! let min_w = records.iter().map(|r| r.manipulability).fold(f64::INFINITY, f64::min);
//! assert!(min_w > 495.0); // in³: the paper's metric, at least the projection scheme's 495.13
//! let smoothed = outcome.run.smoothed.expect("smoothed");
//! assert!(smoothed.metrics.added_duration < 2.0); // s added to the 16 s line by the jerk limits
//! # Ok::<(), rp_planner::Error>(())
//! ```
//!
//! Your own seam is a problem file (or its text): the robot, a `[start]` and a `[seam]`.
//!
//! ```
//! use rp_planner::{Origin, Problem, plan, ControllerKind};
//!
//! let text = r#"
//!     robot_file = "rhino_xr3_positioner.toml"
//!     [start]
//!     tilt = -45.0
//!     choose = "max_manipulability"
//!     [seam]
//!     points = [[4.0, 4.0, 2.0, 0.0, -45.0, 0.0], [4.0, 0.0, 2.0, 0.0, -45.0, 0.0]]
//!     speed = 0.5
//!     dt = 0.04
//! "#;
//! let problem = Problem::from_text(text, Origin::Builtin("my_seam.toml"))?;
//! let trajectory = plan(&problem, ControllerKind::Projection)?;
//! assert_eq!(trajectory.records.len(), 201); // 4 in at 0.5 in/s: 200 steps of 0.04 s, and the end
//! let mut csv = Vec::new();
//! trajectory.write_csv(&problem.robot, &mut csv)?;
//! assert!(String::from_utf8(csv).unwrap().starts_with("step,t_s,q1_rad"));
//! # Ok::<(), rp_planner::Error>(())
//! ```
//!
//! And the kinematics alone, at any `q`:
//!
//! ```
//! use rp_planner::{Configuration, Problem};
//!
//! let robot = Problem::builtin_default()?.robot;
//! let q = [2.959956816, 0.0, -0.496848139, -1.859838490, -3.019204306, 1.737450142, 0.678483977];
//! let configuration = robot.configuration(&q)?; // rad
//! let tool = configuration.tool_pose().position; // in, in the table frame
//! assert!((tool - nalgebra::Vector3::new(4.0, 4.0, 2.0)).norm() < 1e-3); // example 1's start
//! assert!((configuration.manipulability() - 649.26).abs() < 0.01); // w = sqrt(det(J Jᵀ)), in³
//! # Ok::<(), rp_planner::Error>(())
//! ```
//!
//! ## The data flow, one way
//!
//! ```text
//! problem file (TOML) ─► problem::Problem ─► run_problem::RunProblem   (validated once: robot, seam, start, settings)
//!                                               │
//!          start_rule (best_run: a run per candidate start) ─┤
//!                                               ▼
//!   pipeline::run_controller ─► planner::follow_seam: for k in 0..N: Controller::step(q_k, seam pose k+1)
//!                                               │          (global::plan_global plans the whole seam first)
//!                                               ▼
//!                         trajectory::Trajectory (raw, one record per step) ─► smoothing (Ruckig) ─► trajectory::ControllerRun
//!                                               ▼
//!                         CSV (trajectory, smoothing), ROS JSON (export), report.md / report.html (report)
//! ```
//!
//! Below them all: `error` (the error enum and its plain-data payloads), `units`,
//! `kinematics`, `robot`, `seam`, `task`, `limits`, `ik`, `downhand`, `controller`; beside
//! the run path: `map` (manipulability maps), `global` (the best possible run), `svg` (drawing).
//! No module imports one above it.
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
//!
//! ## Trajectory generation
//!
//! ```text
//! Problem ─► planner: for k in 0..N: Controller::step(q_k, seam pose k+1) ─► q_{k+1} = q_k + dt·qd_k ─► Trajectory ─► CSV
//! ```
//!
//! A [`seam`] is a sequence of tool poses joined by straight segments and circular arcs,
//! travelled at constant speed (positions on the line or on the circle, orientations by slerp
//! per segment), sampled every `dt`; `N = ceil(length / speed / dt)`.
//! Every controller steps the same way ([`task`]): with `p_d`, `R_d` the seam pose of step
//! `k + 1`, the task displacement is `dX_k = [p_d − p(q_k); rotvec(R_d R(q_k)ᵀ)]` (base frame)
//! and the task velocity `v = dX_k / dt`. The `torch_axis` task keeps the position rows and
//! replaces the three angular rows by two: the error and `J_ω` projected onto the current tool
//! frame's x and y axes, with the error the smallest rotation from the current to the desired
//! approach axis (the roll about the torch axis is free).
//!
//! The [`controller`]s:
//!
//! - `pinv`: `qd = J⁺ v`, the SVD pseudo-inverse with singular values below
//!   `pseudo_inverse_cutoff · σ_max` dropped (the paper's `dP = 0`);
//! - `projection`: the paper's eq. 31–35, `qd = J⁺ v + (I − J⁺J) k ∇w`, `k ≥ 0` the largest
//!   gain for which no joint exceeds its rate limit (0 when `J⁺ v` alone does), optionally
//!   capped; it knows no position limits;
//! - `qp`: one convex QP per step over the joint rates, with tracking in the cost so that every
//!   constraint is a per-joint box:
//!
//! ```text
//! variables   qd ∈ Rⁿ (joint rates, rad/s)
//! minimise    ½ w_t ‖J qd − v̂‖² + ½ λ ‖qd‖² + ½ μ ‖qd − p‖² − α ∇w(q)ᵀ qd
//! subject to  l_j ≤ qd_j ≤ u_j                            for every joint j
//! with        v̂ = v − ½ dt Σᵢ pᵢ (∂J/∂qᵢ) p              p = qd_prev, the previous rate
//!             u_j = min(v_max_j, c_j/dt, r(q_max_j − q_j), qd_prev_j + a_max_j dt)
//!             l_j = max(−v_max_j, −c_j/dt, −r(q_j − q_min_j), qd_prev_j − a_max_j dt)
//!             r(d) = 0                                   for d ≤ d_s
//!                  = min((d − d_s)/dt, v_max (d − d_s)/(d_i − d_s))   for d_s < d < d_i
//!                  = (d − d_s)/dt                        for d ≥ d_i
//! ```
//!
//! `w_t` (`tracking_weight`), `λ` (`damping`), `μ` (`rate_change_weight`), `α`
//! (`manipulability_gain`), the step cap `c` (`max_step_deg`), the velocity damper's influence
//! and safety distances `d_i`, `d_s`, whether the feed-forward and the acceleration terms are
//! used and the solver are the `[controller.qp]` settings ([`controller::QpSettings`]). `v̂` is
//! the task velocity corrected for the curvature of the motion over one step (second order in
//! `dt`, the previous rate standing in for this one; from rest, where `p = 0`, the QP is solved
//! once to predict the rate and again with that prediction), and `μ` is 0 from rest so that the
//! climb starts at once. The acceleration terms are dropped for a joint whose box they would
//! empty, and the step is flagged; otherwise the box contains 0, so the program is always
//! feasible, and `‖J qd − v̂‖` is reported for every step. As a dense box QP
//! `min ½ qdᵀH qd + gᵀqd`: `H = w_t JᵀJ + (λ + μ) I`, `g = −w_t Jᵀ v̂ − μ p − α ∇w`; without
//! active bounds the optimum solves `H qd = −g`. Two solvers: Clarabel (the default; given this
//! dense box QP, its cost scaled by 100, its solver built once and its data updated in place),
//! or an exact primal active-set method warm-started from the previous step's active set
//! ([`controller::active_set`]). Each solver status maps to a typed outcome
//! ([`controller::StepOutcome`]); a step whose QP fails uses the pseudo-inverse step scaled
//! into the rate and position bounds instead, flagged `fallback_<status>`.

mod checks;
pub mod controller;
pub mod downhand;
pub mod error;
pub mod export;
pub mod global;
pub mod ik;
pub mod kinematics;
pub mod limits;
pub mod map;
pub mod output;
pub mod pipeline;
pub mod planner;
pub mod problem;
pub mod report;
pub mod robot;
pub mod run_problem;
pub mod seam;
mod search;
pub mod task;
pub mod smoothing;
pub mod start_rule;
mod svg;
pub mod trajectory;
pub mod units;
pub mod urdf;

pub use checks::SettingFault;
pub use error::{Error, Result};
pub use kinematics::{Chain, Configuration, DhRow, Jacobian, JointKind, JointVector, MAX_JOINTS, Pose};
pub use problem::{Origin, Problem};
pub use robot::{Joint, JointLimits, Robot};
pub use smoothing::{SmoothedTrajectory, Smoother, SmootherSettings};
pub use units::LengthUnit;
pub use controller::{Controller, ControllerKind, ControllerSettings};
pub use pipeline::plan;
pub use run_problem::RunProblem;
pub use seam::Seam;
pub use task::TaskMode;
pub use trajectory::Trajectory;
