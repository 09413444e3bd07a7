//! The `[controller]` section: the settings of every controller, each with a default.
//!
//! The settings types live with their controllers ([`ControllerSettings`], [`QpSettings`]);
//! here they are checked, naming the bad field.

use super::parse::Checker;
use crate::controller::{ControllerSettings, QpSettings};
use crate::error::Result;

impl ControllerSettings {
    /// Checks every field, naming the first bad one (`controller.qp.damping`, ...).
    pub(crate) fn validate(&self, check: Checker<'_>) -> Result<()> {
        let cutoff = check.positive(
            "controller.pseudo_inverse_cutoff",
            self.pseudo_inverse_cutoff,
            1.0,
        )?;
        if cutoff >= 1.0 {
            return Err(check.error("controller.pseudo_inverse_cutoff", "must be below 1"));
        }
        if let Some(cap) = self.projection.gain_cap {
            if !(cap.is_finite() && cap >= 0.0) {
                return Err(check.error(
                    "controller.projection.gain_cap",
                    format!("must be a finite number >= 0, got {cap}"),
                ));
            }
        }
        self.qp.validate(check)
    }
}

impl QpSettings {
    fn validate(&self, check: Checker<'_>) -> Result<()> {
        let field = |name: &str| format!("controller.qp.{name}");
        check.positive(&field("tracking_weight"), self.tracking_weight, 1e12)?;
        check.positive(&field("damping"), self.damping, 1e12)?;
        let gain = check.finite(
            &field("manipulability_gain"),
            self.manipulability_gain,
            1e12,
        )?;
        if gain < 0.0 {
            return Err(check.error(
                field("manipulability_gain"),
                format!("must be >= 0, got {gain}"),
            ));
        }
        let safety = check.finite(
            &field("safety_distance_deg"),
            self.safety_distance_deg,
            3600.0,
        )?;
        if safety < 0.0 {
            return Err(check.error(
                field("safety_distance_deg"),
                format!("must be >= 0, got {safety}"),
            ));
        }
        let influence = check.positive(
            &field("influence_distance_deg"),
            self.influence_distance_deg,
            3600.0,
        )?;
        if influence <= safety {
            return Err(check.error(
                field("influence_distance_deg"),
                format!("{influence} must be above safety_distance_deg {safety}"),
            ));
        }
        if self.max_iterations == 0 {
            return Err(check.error(field("max_iterations"), "must be at least 1"));
        }
        let tolerance = check.positive(&field("tolerance"), self.tolerance, 1.0)?;
        if tolerance >= 1.0 {
            return Err(check.error(field("tolerance"), "must be below 1"));
        }
        Ok(())
    }
}
