//! The `[controller]` section: the settings of every controller, each with a default.
//!
//! The settings types live with their controllers ([`ControllerSettings`],
//! [`crate::controller::QpSettings`]) and check themselves; here the faults get the file and
//! the section's name.

use super::parse::Checker;
use crate::checks::{fraction, nonnegative};
use crate::controller::ControllerSettings;
use crate::error::Result;

/// Largest projection gain cap accepted.
const MAX_GAIN: f64 = 1e12;

impl ControllerSettings {
    /// Checks every field, naming the first bad one (`controller.qp.damping`, ...).
    pub(crate) fn validate(&self, check: Checker<'_>) -> Result<()> {
        fraction(self.pseudo_inverse_cutoff).map_err(|reason| check.error("controller.pseudo_inverse_cutoff", reason))?;
        if let Some(cap) = self.projection.gain_cap {
            nonnegative(cap, MAX_GAIN).map_err(|reason| check.error("controller.projection.gain_cap", reason))?;
        }
        if let Some((field, reason)) = self.global.check() {
            return Err(check.error(field, reason));
        }
        self.qp.check().map_err(|fault| check.setting("controller.qp", fault))
    }
}
