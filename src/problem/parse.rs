//! TOML text → serde spec, with one-line errors that name the file, the field and the line.

use std::io::Read;
use std::path::Path;

use serde::de::DeserializeOwned;

use crate::checks::{self, SettingFault};
use crate::error::Error;

/// Largest input file read (problem, robot, map or batch file), bytes: 64 MiB, far above any
/// real problem (a seam of a million points), far below what would exhaust memory.
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

/// The text of the input file at `path`: at most [`MAX_INPUT_BYTES`] of UTF-8. A larger file
/// (or an endless one such as `/dev/zero`) is refused after reading one byte past the limit.
pub fn read_input_file(path: &Path) -> Result<String, Error> {
    let refuse = |source| Error::Io { path: path.to_path_buf(), action: "cannot read", source };
    let file = std::fs::File::open(path).map_err(refuse)?;
    let mut bytes = Vec::new();
    file.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes).map_err(refuse)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(refuse(std::io::Error::other(format!(
            "larger than {} MiB, the limit for an input file",
            MAX_INPUT_BYTES >> 20
        ))));
    }
    String::from_utf8(bytes).map_err(|e| {
        refuse(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {} is invalid)", e.utf8_error().valid_up_to()),
        ))
    })
}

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
    let mut message = error.message().split_whitespace().collect::<Vec<_>>().join(" ");
    // toml says "duplicate key" without the key; its span covers it.
    if message.starts_with("duplicate key")
        && !message.contains('`')
        && let Some(key) = error.span().and_then(|span| text.get(span)).map(str::trim).filter(|k| !k.is_empty())
    {
        message = format!("duplicate key `{}`", key.escape_debug());
    }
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
        checks::finite(value, magnitude).map_err(|reason| self.error(field, reason))
    }

    /// `value`, if it is finite, positive, at least 1e-100 (no denormal, nothing that underflows
    /// in arithmetic) and at most `magnitude`.
    pub fn positive(&self, field: &str, value: f64, magnitude: f64) -> Result<f64, Error> {
        checks::positive(value, magnitude).map_err(|reason| self.error(field, reason))
    }

    /// The error for a setting of `section` that its own check refused.
    pub fn setting(&self, section: &str, fault: SettingFault) -> Error {
        self.error(format!("{section}.{}", fault.field), fault.reason)
    }
}

pub(crate) use crate::checks::show;
