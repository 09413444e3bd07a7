//! Units of problem files: lengths in a declared unit, angles in degrees.

use std::fmt;

/// The length unit a problem file declares; every length, and every CSV column derived from
/// one, is in this unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum LengthUnit {
    /// Inch (the paper's unit).
    #[serde(rename = "in")]
    Inch,
    /// Millimetre.
    #[serde(rename = "mm")]
    Millimetre,
    /// Metre.
    #[serde(rename = "m")]
    Metre,
}

impl LengthUnit {
    /// The symbol used in files and CSV headers (`in`, `mm`, `m`).
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Inch => "in",
            Self::Millimetre => "mm",
            Self::Metre => "m",
        }
    }

    /// How many metres one of this unit is.
    pub fn metres(self) -> f64 {
        match self {
            Self::Inch => 0.0254,
            Self::Millimetre => 0.001,
            Self::Metre => 1.0,
        }
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}
