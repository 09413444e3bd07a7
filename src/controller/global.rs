//! `[controller.global]`: the settings of the `global` controller, which plans the self-motion
//! over the whole seam and then follows the plan (see [`crate::global::controller`]).

/// The coarsest tilt grid the global programme starts from (deg).
pub const INITIAL_GRID_DEG: f64 = 0.5;

/// `[controller.global]`: how finely the programme plans and how the plan is smoothed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GlobalSettings {
    /// The finest tilt grid the programme refines to (deg). Default 1/16.
    pub finest_grid_deg: f64,
    /// Stop refining once the bracket is within this fraction. Default 0.005.
    pub tolerance: f64,
    /// Wall time for planning (s). Default 60.
    pub time_budget_s: f64,
    /// Half-width of the moving average that smooths the plan (steps, applied twice).
    /// Default 8.
    pub smoothing_half_window: usize,
}

impl Default for GlobalSettings {
    fn default() -> Self {
        Self { finest_grid_deg: 1.0 / 16.0, tolerance: 0.005, time_budget_s: 60.0, smoothing_half_window: 8 }
    }
}

impl GlobalSettings {
    /// The first bad field and why, if any.
    pub fn check(&self) -> Option<(&'static str, String)> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.finest_grid_deg) || self.finest_grid_deg > INITIAL_GRID_DEG {
            return Some(("controller.global.finest_grid_deg", format!("must be in (0, {}] deg", INITIAL_GRID_DEG)));
        }
        if !positive(self.tolerance) {
            return Some(("controller.global.tolerance", "must be positive".into()));
        }
        if !positive(self.time_budget_s) {
            return Some(("controller.global.time_budget_s", "must be positive".into()));
        }
        if self.smoothing_half_window > 1000 {
            return Some(("controller.global.smoothing_half_window", "must be at most 1000 steps".into()));
        }
        None
    }
}
