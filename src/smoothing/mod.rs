//! Jerk-limited smoothing of a raw joint trajectory with Ruckig.
//!
//! A controller produces a *raw* trajectory: joint positions `q_0 … q_N` sampled every `dt`
//! s, which starts and stops moving abruptly (its first and last rates are usually not zero)
//! and whose rate may jump between samples. A [`Smoother`] turns it into a trajectory that a
//! robot can execute: sampled every `output_period` s, starting and ending at rest at `q_0`
//! and `q_N`, with every joint within its velocity, acceleration and jerk limits
//! ([`JointLimits`], rad/s, rad/s², rad/s³).
//!
//! ## Two methods, one trade-off
//!
//! What is welded is the tool path, so the smoothed trajectory must stay on the raw path; what
//! can give is the timing.
//!
//! - [`SmoothingMethod::TimeScaling`] (the default) keeps the path. The raw samples are joined
//!   by a natural cubic spline `P(s)` per joint (C², through every raw sample; `s` is the raw
//!   time), and only the speed along it is chosen: `q(t) = P(s(t))`, where `s(t)` comes from
//!   an online one-dimensional Ruckig profile that starts and ends at rest at `s = 0` and
//!   `s = T`. With `ṡ ≤ 1` the tool never travels faster than the controller asked; in the
//!   middle of a smooth raw trajectory `ṡ = 1` and the raw timing is reproduced exactly, only
//!   shifted. The joint derivatives are
//!
//!   ```text
//!   q̇ = P' ṡ,   q̈ = P'' ṡ² + P' s̈,   q⃛ = P''' ṡ³ + 3 P'' ṡ s̈ + P' s⃛
//!   ```
//!
//!   so every term gets a share of the limits, from exact bounds of the spline over each raw
//!   interval: a speed cap `c_k` with `|P'| c ≤ 0.95 V`, `|P''| c² ≤ 0.6 A`,
//!   `|P'''| c³ ≤ 0.4 J`; one bound `|s⃛| ≤ S_j` with `|P'| S_j ≤ 0.3 J` and one global
//!   `S_a` with `|P'| S_a ≤ 0.3 A`; and on each interval `|s̈| ≤ S_a,k`, the largest with
//!   `3 |P''| c S_a,k ≤ 0.2 J` but at least `S_a / 4` (the cap is then lowered until
//!   `|P'''| c³ + 3 |P''| c S_a,k ≤ 0.6 J`). That is at most 95 % of the velocity, 90 % of
//!   the acceleration and 90 % of the jerk limit of every joint. The profile is told each cap
//!   a braking distance ahead (planned with the smallest `s̈` bound on the way) and each `s̈`
//!   bound the distance it takes `|s̈|` to come down to it; both windows only grow, so the
//!   profile does not chatter. Where the raw trajectory asks for more than the limits allow
//!   (a corner, a burst of rate near a singularity) the profile slows down instead of leaving
//!   the path.
//!
//!   The path parameter never decreases (`ṡ ≥ 0`: the tool never moves back along the seam).
//!   Ruckig's position interface does not promise that: its speed range is `±cap`, and given a
//!   speed above the cap it brakes at full deceleration until the speed is *at* the cap, with
//!   `s̈` still at `−S_a`, so that the speed then undershoots the cap by up to `S_a²/(2 S_j)`,
//!   which is below zero where the cap is lower than that (measured before this was handled:
//!   `s` going back by up to 1.3e-2 s on 10 of 12 random seams, and on example 1 with
//!   `dt = 0.02`). So whenever the speed is headed above the cap in force (`ṡ + s̈²/(2 S_j) >
//!   cap` with `s̈ > 0`, or simply `ṡ > cap`), the profile slows down to the cap with Ruckig's
//!   *velocity* interface, which arrives at the cap with `s̈ = 0`, and returns to the position
//!   interface (target `T` at rest) from there. Should the stop at `T` no longer fit after
//!   such a slow-down, the stop comes first (it only slows down).
//!
//!   The result is checked sample by sample (limits, and that the path parameter does not
//!   decrease); should the check fail the whole budget is scaled by 0.7 and the profile
//!   recomputed (at most 5 attempts, reported in [`SmoothedTrajectory::attempts`]).
//!   Ruckig can return a plan far from time-optimal when it re-plans on its way up to a cap
//!   (the state then lies exactly on a ramp whose peak is the cap); whenever the bounds
//!   change, both the cap and the cap raised by one part in a million are planned offline and
//!   the faster is passed on (example 2 under `qp` at 250 Hz: 20.56 s before, 17.40 s after).
//!
//!   Cost: added duration, mostly the start and stop ramps (about `1/S_a + S_a/S_j` s per
//!   ramp) and the slow-downs. Deviation: only the spline's departure from the straight
//!   joint-space segments between raw samples, which is second order in `dt` (largest at a
//!   corner of the raw joint path, where the spline overshoots slightly).
//!
//! - [`SmoothingMethod::Tracking`] keeps the timing. An online n-joint Ruckig loop (Ruckig's
//!   own limit guarantee) is given, at every raw sample time, the next raw state as its target:
//!   position `q_{k+1}`, a central-difference rate and acceleration, clamped so that Ruckig
//!   accepts them and so that coasting from them stays within the limits. After the last raw
//!   sample the target is `q_N` at rest. It adds almost no duration, but it must catch up
//!   with a raw trajectory that starts moving at full rate, and it cuts corners: Ruckig
//!   synchronises the joints in time, not along the path, so the tool leaves the path while it
//!   catches up.
//!
//! Both are deterministic: the same input gives the same output, bit for bit.
//!
//! ## Ruckig
//! The community edition of the `ruckig` crate has no intermediate waypoints, so both methods
//! use the online `update` loop with state-to-state targets. Every Ruckig error code is mapped
//! to a [`RuckigFailure`] inside [`crate::Error::Smoothing`], with the output sample at which it
//! happened. Known behaviours of the wrapper: a target velocity a rounding error above
//! `max_velocity` is rejected as invalid input (targets are clamped a hair, `1e-9` relative,
//! inside the limits); offline `calculate` reports `Working` on success; a zero limit or a NaN
//! gives an error code (both are rejected before Ruckig sees them, with the joint or the raw
//! sample named).

mod csv_rows;
mod metrics;
mod path;
mod time_scaling;
mod tracking;

pub use csv_rows::{smoothed_csv_header, write_smoothed_csv};
pub use crate::error::smoothing::{
    LimitKind, RuckigFailure, RuckigProgress, SmoothingFailure, SmoothingStep, ruckig_outcome,
};
pub use metrics::{LimitUsage, SmoothingMetrics, point_polyline_distance, smoothing_metrics};
pub use tracking::{LIMIT_HAIR, admissible_target};

use ruckig::{InputParameter, OutputParameter, Ruckig};

use crate::checks::{SettingFault, positive, setting, show};
use crate::error::{Error, Result};
use crate::kinematics::{JointVector, MAX_JOINTS};
use crate::robot::JointLimits;

/// How the raw trajectory is turned into a jerk-limited one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SmoothingMethod {
    /// Keep the joint path, choose the speed along it (a 1-D Ruckig profile of the raw time).
    #[default]
    TimeScaling,
    /// Keep the timing: an n-joint Ruckig loop targets the next raw state at every raw sample.
    Tracking,
}

/// Settings of a [`Smoother`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SmootherSettings {
    /// Period of the smoothed samples (s); default 0.004 (250 Hz).
    pub output_period: f64,
    /// How to smooth; default [`SmoothingMethod::TimeScaling`].
    pub method: SmoothingMethod,
    /// Longest smoothed trajectory accepted (s); default 3600.
    pub max_duration: f64,
}

impl Default for SmootherSettings {
    fn default() -> Self {
        Self { output_period: 0.004, method: SmoothingMethod::TimeScaling, max_duration: 3600.0 }
    }
}

/// Most output samples a smoothed trajectory may have, `max_duration / output_period` (each
/// takes about 260 bytes, and all are held in memory): the defaults give 900 000.
pub const MAX_SMOOTHED_SAMPLES: f64 = 2e6;

/// Longest output period accepted (s).
pub const MAX_OUTPUT_PERIOD: f64 = 1.0;
/// Longest trajectory accepted (s): a day.
pub const MAX_DURATION: f64 = 86_400.0;

impl SmootherSettings {
    /// Checks every field, naming the first bad one (`output_period`, ...): the one check of
    /// these settings, which the problem file's `[smoothing]` and [`Smoother::new`] both apply.
    pub fn check(&self) -> std::result::Result<(), SettingFault> {
        let period = setting("output_period", self.output_period, |v| positive(v, MAX_OUTPUT_PERIOD))?;
        let duration = setting("max_duration", self.max_duration, |v| positive(v, MAX_DURATION))?;
        let samples = duration / period;
        if samples > MAX_SMOOTHED_SAMPLES {
            return Err(SettingFault::new(
                "output_period",
                period,
                format!(
                    "{} s gives up to {samples:.3e} samples in max_duration = {duration} s; at most {MAX_SMOOTHED_SAMPLES:e} are supported (raise output_period or lower max_duration)",
                    show(period)
                ),
            ));
        }
        Ok(())
    }
}

/// One smoothed sample: time, joint positions and their first two derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothedSample {
    /// Time since the start of the smoothed trajectory (s).
    pub t: f64,
    /// The raw time whose point of the path this sample is on (s, in `[0, T]`): `s(t)` for time
    /// scaling, `min(t, T)` for tracking.
    pub path_time: f64,
    /// Joint positions (rad / length unit), padded.
    pub q: JointVector,
    /// Joint rates (rad/s), padded.
    pub qd: JointVector,
    /// Joint accelerations (rad/s²), padded.
    pub qdd: JointVector,
}

/// A smoothed trajectory, sampled every `output_period` s from rest to rest.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothedTrajectory {
    /// Number of joints.
    pub dof: usize,
    /// Period of the samples (s).
    pub output_period: f64,
    /// Period of the raw trajectory it came from (s).
    pub raw_period: f64,
    /// Duration of the raw trajectory, `(N) · raw_period` for `N + 1` samples (s).
    pub raw_duration: f64,
    /// The method used.
    pub method: SmoothingMethod,
    /// How many time-scaling budgets were tried (1 unless a limit check failed; 1 for
    /// tracking).
    pub attempts: usize,
    /// The samples, `t = i · output_period`.
    pub samples: Vec<SmoothedSample>,
}

impl SmoothedTrajectory {
    /// Duration of the smoothed trajectory (s).
    pub fn duration(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t)
    }

    /// How much longer than the raw trajectory it takes (s).
    pub fn added_duration(&self) -> f64 {
        self.duration() - self.raw_duration
    }
}

/// The per-joint derivative limits as padded vectors (rad/s, rad/s², rad/s³).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DerivativeLimits {
    pub velocity: JointVector,
    pub acceleration: JointVector,
    pub jerk: JointVector,
}

/// Smooths raw joint trajectories of one robot into jerk-limited ones; see the
/// [module documentation](self) for the method and its trade-off.
#[derive(Debug, Clone, PartialEq)]
pub struct Smoother {
    dof: usize,
    limits: DerivativeLimits,
    settings: SmootherSettings,
}

fn setup_error(reason: SmoothingFailure) -> Error {
    Error::Smoothing { step: SmoothingStep::Setup, reason }
}

fn check_positive(field: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        let reason = String::from("must be positive and finite");
        Err(setup_error(SmoothingFailure::InvalidSetting { field, value, reason }))
    }
}

impl Smoother {
    /// A smoother for joints with these `limits` (one per joint, in chain order; only the
    /// velocity, acceleration and jerk limits are used).
    ///
    /// Fails when a limit is not positive and finite, or a setting is invalid.
    pub fn new(limits: &[JointLimits], settings: SmootherSettings) -> Result<Self> {
        if limits.is_empty() || limits.len() > MAX_JOINTS {
            return Err(setup_error(SmoothingFailure::JointCount { joints: limits.len(), max: MAX_JOINTS }));
        }
        settings.check().map_err(|fault| {
            setup_error(SmoothingFailure::InvalidSetting { field: fault.field, value: fault.value, reason: fault.reason })
        })?;
        // Unused padding entries get 1 so that no division by a padded limit can blow up.
        let mut padded = DerivativeLimits {
            velocity: JointVector::repeat(1.0),
            acceleration: JointVector::repeat(1.0),
            jerk: JointVector::repeat(1.0),
        };
        for (joint, limit) in limits.iter().enumerate() {
            for (kind, value, slot) in [
                (LimitKind::Velocity, limit.velocity, &mut padded.velocity[joint]),
                (LimitKind::Acceleration, limit.acceleration, &mut padded.acceleration[joint]),
                (LimitKind::Jerk, limit.jerk, &mut padded.jerk[joint]),
            ] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(setup_error(SmoothingFailure::InvalidLimit { joint, kind, value }));
                }
                *slot = value;
            }
        }
        Ok(Self { dof: limits.len(), limits: padded, settings })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The settings.
    pub fn settings(&self) -> &SmootherSettings {
        &self.settings
    }

    /// Smooths `raw` (positions sampled every `raw_period` s, rad / length unit, padded; only
    /// the first `dof` entries are read).
    ///
    /// Fails with [`Error::Smoothing`] naming the raw sample of a NaN or infinite position, or
    /// the output sample at which Ruckig failed or `max_duration` was exceeded.
    pub fn smooth(&self, raw: &[JointVector], raw_period: f64) -> Result<SmoothedTrajectory> {
        check_positive("raw_period", raw_period)?;
        let Some(first) = raw.first() else {
            return Err(setup_error(SmoothingFailure::EmptyTrajectory));
        };
        for (k, q) in raw.iter().enumerate() {
            if let Some(joint) = (0..self.dof).find(|&j| !q[j].is_finite()) {
                let reason = SmoothingFailure::NonFinitePosition { joint, value: q[joint] };
                return Err(Error::Smoothing { step: SmoothingStep::Raw(k), reason });
            }
        }
        let (samples, attempts) = if raw.len() == 1 {
            (vec![at_rest(0.0, 0.0, first, self.dof)], 1)
        } else {
            match self.settings.method {
                SmoothingMethod::TimeScaling => time_scaling::smooth(self, raw, raw_period)?,
                SmoothingMethod::Tracking => (tracking::smooth(self, raw, raw_period)?, 1),
            }
        };
        Ok(SmoothedTrajectory {
            dof: self.dof,
            output_period: self.settings.output_period,
            raw_period,
            raw_duration: (raw.len() - 1) as f64 * raw_period,
            method: self.settings.method,
            attempts,
            samples,
        })
    }

    /// One online Ruckig cycle producing output sample `i`: updates `output`, makes its state
    /// the next cycle's current state in `input`, and returns the progress and the sample's
    /// time; fails with the sample on a Ruckig error or past `max_duration`.
    fn advance(
        &self,
        ruckig: &mut Ruckig,
        input: &mut InputParameter,
        output: &mut OutputParameter,
        i: usize,
    ) -> Result<(RuckigProgress, f64)> {
        let progress = ruckig_outcome(ruckig.update(input, output)).map_err(|f| ruckig_error(i, f))?;
        let t = self.sample_time(i)?;
        input.current_position.copy_from_slice(&output.new_position);
        input.current_velocity.copy_from_slice(&output.new_velocity);
        input.current_acceleration.copy_from_slice(&output.new_acceleration);
        Ok((progress, t))
    }

    /// The time of output sample `i`, or the error for exceeding `max_duration` there.
    fn sample_time(&self, i: usize) -> Result<f64> {
        let t = i as f64 * self.settings.output_period;
        if t > self.settings.max_duration {
            let reason = SmoothingFailure::TooLong { max_duration: self.settings.max_duration };
            return Err(Error::Smoothing { step: SmoothingStep::Output(i), reason });
        }
        Ok(t)
    }
}

/// A sample at rest at `q` (only the first `dof` entries kept).
fn at_rest(t: f64, path_time: f64, q: &JointVector, dof: usize) -> SmoothedSample {
    let mut position = JointVector::zeros();
    position.as_mut_slice()[..dof].copy_from_slice(&q.as_slice()[..dof]);
    SmoothedSample { t, path_time, q: position, qd: JointVector::zeros(), qdd: JointVector::zeros() }
}

/// The error for a Ruckig failure at output sample `i`.
fn ruckig_error(i: usize, failure: RuckigFailure) -> Error {
    Error::Smoothing { step: SmoothingStep::Output(i), reason: SmoothingFailure::Ruckig(failure) }
}
