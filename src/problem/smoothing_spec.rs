//! The `[smoothing]` section: how the raw trajectory is made jerk-limited.
//!
//! The settings type lives with the smoother ([`SmootherSettings`]); here it is checked,
//! naming the bad field.

use super::parse::Checker;
use crate::error::Result;
use crate::smoothing::SmootherSettings;

/// Longest output period accepted (s).
const MAX_OUTPUT_PERIOD: f64 = 1.0;
/// Longest trajectory accepted (s): a day.
const MAX_DURATION: f64 = 86_400.0;

impl SmootherSettings {
    /// Checks every field, naming the first bad one (`smoothing.output_period`, ...).
    pub(crate) fn validate(&self, check: Checker<'_>) -> Result<()> {
        check.positive("smoothing.output_period", self.output_period, MAX_OUTPUT_PERIOD)?;
        check.positive("smoothing.max_duration", self.max_duration, MAX_DURATION)?;
        Ok(())
    }
}
