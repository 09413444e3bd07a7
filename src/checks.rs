//! The rules a setting's number must meet, in one place, with the words that explain a
//! failure. The settings types check themselves with these ([`crate::controller::QpSettings::check`],
//! [`crate::smoothing::SmootherSettings::check`]); the problem-file layer only adds the file and
//! the section to the field's name.

/// The smallest positive value accepted: no denormal, nothing that underflows in arithmetic.
pub(crate) const MIN_POSITIVE: f64 = 1e-100;

/// A setting that cannot be used: which field, the value, and why, on one line.
#[derive(Debug, Clone, PartialEq)]
pub struct SettingFault {
    /// The field within its section (`damping`, `output_period`).
    pub field: &'static str,
    /// The value given.
    pub value: f64,
    /// Why it cannot be used (`must be positive, got 0`).
    pub reason: String,
}

impl SettingFault {
    /// A fault of `field` = `value` for `reason`.
    pub fn new(field: &'static str, value: f64, reason: impl Into<String>) -> Self {
        Self { field, value, reason: reason.into() }
    }
}

/// A number as a person would write it in a message: plain for everyday magnitudes,
/// scientific for huge or tiny ones.
pub(crate) fn show(value: f64) -> String {
    if value != 0.0 && !(1e-4..1e6).contains(&value.abs()) { format!("{value:e}") } else { format!("{value}") }
}

/// `value`, if it is finite and `|value| <= magnitude`.
pub(crate) fn finite(value: f64, magnitude: f64) -> Result<f64, String> {
    if !value.is_finite() {
        return Err(format!("must be a finite number, got {value}"));
    }
    if value.abs() > magnitude {
        return Err(format!("{} is out of range (|value| <= {})", show(value), show(magnitude)));
    }
    Ok(value)
}

/// `value`, if it is finite, positive, at least [`MIN_POSITIVE`] and at most `magnitude`.
pub(crate) fn positive(value: f64, magnitude: f64) -> Result<f64, String> {
    let value = finite(value, magnitude)?;
    if value <= 0.0 {
        return Err(format!("must be positive, got {value}"));
    }
    if value < MIN_POSITIVE {
        return Err(format!("{} is too small to compute with (at least {MIN_POSITIVE:e})", show(value)));
    }
    Ok(value)
}

/// `value`, if it is finite, `>= 0` and at most `magnitude`.
pub(crate) fn nonnegative(value: f64, magnitude: f64) -> Result<f64, String> {
    let value = finite(value, magnitude)?;
    if value < 0.0 {
        return Err(format!("must be >= 0, got {value}"));
    }
    Ok(value)
}

/// `value`, if it is finite and strictly between 0 and 1.
pub(crate) fn fraction(value: f64) -> Result<f64, String> {
    let value = positive(value, 1.0)?;
    if value >= 1.0 {
        return Err(String::from("must be below 1"));
    }
    Ok(value)
}

/// `rule(value)` as a [`SettingFault`] of `field`.
pub(crate) fn setting(field: &'static str, value: f64, rule: impl FnOnce(f64) -> Result<f64, String>) -> Result<f64, SettingFault> {
    rule(value).map_err(|reason| SettingFault::new(field, value, reason))
}
