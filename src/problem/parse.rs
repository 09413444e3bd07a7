//! TOML text → serde spec, with one-line errors that name the file, the field and the line.

use serde::de::DeserializeOwned;

use crate::error::Error;

/// Deserialises `text` (from `file`) into `T`, reporting the dotted path of a bad field.
pub(crate) fn parse_toml<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, Error> {
    let deserializer = toml::Deserializer::parse(text)
        .map_err(|e| toml_error(text, file, String::from("<document>"), &e))?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let field = if path.is_empty() || path == "." { String::from("<document>") } else { path };
        toml_error(text, file, field, e.inner())
    })
}

fn toml_error(text: &str, file: &str, field: String, error: &toml::de::Error) -> Error {
    let line = error.span().map(|span| text[..span.start.min(text.len())].matches('\n').count() + 1);
    let message = error.message().split_whitespace().collect::<Vec<_>>().join(" ");
    Error::Parse { file: file.to_string(), field, line, message }
}

/// Checks of parsed values, each naming the file and the field that failed.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Checker<'a> {
    /// The file name as given by the user.
    pub file: &'a str,
}

impl Checker<'_> {
    /// An [`Error::InvalidField`] for `field`.
    pub fn error(&self, field: impl Into<String>, reason: impl Into<String>) -> Error {
        Error::InvalidField { file: self.file.to_string(), field: field.into(), reason: reason.into() }
    }

    /// `value`, if it is finite and `|value| <= magnitude`.
    pub fn finite(&self, field: &str, value: f64, magnitude: f64) -> Result<f64, Error> {
        if !value.is_finite() {
            return Err(self.error(field, format!("must be a finite number, got {value}")));
        }
        if value.abs() > magnitude {
            return Err(self.error(
                field,
                format!("{} is out of range (|value| <= {})", show(value), show(magnitude)),
            ));
        }
        Ok(value)
    }

    /// `value`, if it is finite, positive and at most `magnitude`.
    pub fn positive(&self, field: &str, value: f64, magnitude: f64) -> Result<f64, Error> {
        let value = self.finite(field, value, magnitude)?;
        if value <= 0.0 {
            return Err(self.error(field, format!("must be positive, got {value}")));
        }
        Ok(value)
    }
}

/// A number as a person would write it in a message: plain for everyday magnitudes,
/// scientific for huge or tiny ones.
pub(crate) fn show(value: f64) -> String {
    if value != 0.0 && !(1e-4..1e6).contains(&value.abs()) { format!("{value:e}") } else { format!("{value}") }
}
