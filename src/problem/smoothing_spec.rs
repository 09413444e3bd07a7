//! The `[smoothing]` section: how the raw trajectory is made jerk-limited.
//!
//! The settings type lives with the smoother ([`SmootherSettings`]); here its faults get the
//! file and the section's name.

use super::parse::Checker;
use crate::error::Result;
use crate::smoothing::SmootherSettings;

impl SmootherSettings {
    /// Checks every field ([`SmootherSettings::check`]), naming the bad one
    /// (`smoothing.output_period`, ...).
    pub(crate) fn validate(&self, check: Checker<'_>) -> Result<()> {
        self.check().map_err(|fault| check.setting("smoothing", fault))
    }
}
