//! Units of measured quantities: every value in an observations file names its unit, and the
//! unit is checked against the quantity's dimension before it is converted to SI.

use std::fmt;

/// The dimension a measured quantity has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dimension {
    /// An angle (SI: radian).
    Angle,
    /// A length (SI: metre).
    Length,
    /// A mass (SI: kilogram).
    Mass,
    /// A time (SI: second).
    Time,
}

impl Dimension {
    /// The units accepted for this dimension, with their factor to SI.
    pub fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Self::Angle => &[("deg", std::f64::consts::PI / 180.0), ("rad", 1.0)],
            Self::Length => &[("m", 1.0), ("cm", 1e-2), ("mm", 1e-3)],
            Self::Mass => &[("kg", 1.0), ("g", 1e-3)],
            Self::Time => &[("s", 1.0), ("ms", 1e-3)],
        }
    }

    /// The factor that converts a value in `unit` to SI, or an error that lists the accepted
    /// units (and names the dimension `unit` belongs to, when it is a known unit of another).
    pub fn factor(self, unit: &str) -> Result<f64, String> {
        if let Some((_, f)) = self.units().iter().find(|(u, _)| *u == unit) {
            return Ok(*f);
        }
        let accepted: Vec<&str> = self.units().iter().map(|(u, _)| *u).collect();
        let other = [Self::Angle, Self::Length, Self::Mass, Self::Time]
            .into_iter()
            .find(|d| d.units().iter().any(|(u, _)| *u == unit));
        Err(match other {
            Some(d) => format!(
                "unit `{unit}` is {d}, but this quantity is {self} (use one of {})",
                accepted.join(", ")
            ),
            None => format!("unknown unit `{unit}` (use one of {})", accepted.join(", ")),
        })
    }
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Angle => "an angle",
            Self::Length => "a length",
            Self::Mass => "a mass",
            Self::Time => "a time",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_convert_and_mismatches_are_named() {
        assert_eq!(Dimension::Length.factor("mm"), Ok(1e-3));
        assert!(
            (Dimension::Angle.factor("deg").unwrap_or(0.0) - 0.017453292519943295).abs() < 1e-18
        );
        let e = Dimension::Length.factor("deg").unwrap_err();
        assert!(e.contains("an angle") && e.contains("a length"), "{e}");
        let e = Dimension::Mass.factor("lb").unwrap_err();
        assert!(e.contains("unknown unit `lb`"), "{e}");
    }
}
