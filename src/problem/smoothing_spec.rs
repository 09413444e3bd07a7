//! The `[smoothing]` section: how the raw trajectory is made jerk-limited.
//!
//! The settings type lives with the smoother ([`SmootherSettings`]); here it is checked,
//! naming the bad field.

use super::parse::{Checker, show};
use crate::error::Result;
use crate::smoothing::{MAX_SMOOTHED_SAMPLES, SmootherSettings};

/// Longest output period accepted (s).
const MAX_OUTPUT_PERIOD: f64 = 1.0;
/// Longest trajectory accepted (s): a day.
const MAX_DURATION: f64 = 86_400.0;

impl SmootherSettings {
    /// Checks every field, naming the first bad one (`smoothing.output_period`, ...).
    pub(crate) fn validate(&self, check: Checker<'_>) -> Result<()> {
        let period = check.positive("smoothing.output_period", self.output_period, MAX_OUTPUT_PERIOD)?;
        let duration = check.positive("smoothing.max_duration", self.max_duration, MAX_DURATION)?;
        let samples = duration / period;
        if samples > MAX_SMOOTHED_SAMPLES {
            return Err(check.error(
                "smoothing.output_period",
                format!(
                    "{} s gives up to {samples:.3e} samples in max_duration = {duration} s; at most {MAX_SMOOTHED_SAMPLES:e} are supported (raise output_period or lower max_duration)",
                    show(period)
                ),
            ));
        }
        Ok(())
    }
}
