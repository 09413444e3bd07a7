//! The loop: state → controller → integrate → [`Trajectory`].
//!
//! Identical for every controller: at step `k` the controller sees `q_k`, the previous rate
//! and the seam pose of step `k + 1`, returns `qd_k`, and `q_{k+1} = q_k + dt · qd_k`. The
//! recorded errors compare `q_k` with the seam pose of step `k`.

use std::time::Instant;

use crate::controller::{Controller, ControllerKind, StepInput, build_controller};
use crate::error::{Error, Result};
use crate::kinematics::{Configuration, JointVector};
use crate::problem::Problem;
use crate::robot::Robot;
use crate::seam::Seam;
use crate::task::tracking_error;
use crate::trajectory::{StepRecord, Trajectory};

/// Runs controller `kind` on `problem`, which must have a `[seam]` and a `[start]`.
pub fn plan(problem: &Problem, kind: ControllerKind) -> Result<Trajectory> {
    let (seam, start) = seam_and_start(problem)?;
    let mut controller = build_controller(kind, &problem.robot, seam.task(), &problem.controller)?;
    follow_seam(&problem.robot, seam, &start, controller.as_mut())
}

/// The seam and the resolved start configuration of `problem`, or an error naming the missing
/// section.
pub fn seam_and_start(problem: &Problem) -> Result<(&Seam, JointVector)> {
    let file = problem.origin.display_name();
    let missing = |field: &str, what: &str| Error::InvalidField {
        file: file.clone(),
        field: field.to_string(),
        reason: format!("missing: `run` needs {what}"),
    };
    let seam = problem
        .seam
        .as_ref()
        .ok_or_else(|| missing("seam", "a [seam] section"))?;
    let rule = problem
        .start
        .as_ref()
        .ok_or_else(|| missing("start", "a [start] section"))?;
    let start = rule.resolve(&problem.robot, &seam.first_pose())?;
    Ok((seam, start))
}

/// Follows `seam` from `start` with `controller`; fails with [`Error::NonFinite`] at the
/// first step whose rate is not finite.
pub fn follow_seam(
    robot: &Robot,
    seam: &Seam,
    start: &JointVector,
    controller: &mut dyn Controller,
) -> Result<Trajectory> {
    let chain = &robot.chain;
    let n = robot.dof();
    let steps = seam.step_count();
    let dt = seam.dt();
    let mut records = Vec::with_capacity(steps + 1);
    let mut q = *start;
    let mut previous_rate = JointVector::zeros();
    for k in 0..=steps {
        let configuration = Configuration::new(chain, &q);
        let (position_error, orientation_error) = tracking_error(
            seam.task(),
            &configuration.tool_pose(),
            &seam.desired_pose(k),
        );
        let mut record = StepRecord {
            step: k,
            time: k as f64 * dt,
            q,
            rate: JointVector::zeros(),
            manipulability: configuration.manipulability(),
            sigma_min: configuration.singular_values().smallest(),
            position_error,
            orientation_error,
            task_residual: 0.0,
            status: None,
            iterations: 0,
            solve_us: 0.0,
        };
        if k < steps {
            let desired = seam.desired_pose(k + 1);
            let input = StepInput {
                chain,
                q: &q,
                previous_rate: &previous_rate,
                desired: &desired,
                dt,
            };
            let started = Instant::now();
            let output = controller.step(&input);
            record.solve_us = started.elapsed().as_secs_f64() * 1e6;
            if let Some(j) = (0..n).find(|&j| !output.rate[j].is_finite()) {
                return Err(Error::NonFinite {
                    step: k,
                    what: format!("the rate of joint {}", j + 1),
                });
            }
            record.rate = output.rate;
            record.task_residual = output.task_residual;
            record.status = Some(output.status);
            record.iterations = output.iterations;
            q += output.rate * dt;
            previous_rate = output.rate;
        }
        records.push(record);
    }
    Ok(Trajectory {
        controller: controller.kind(),
        records,
    })
}
