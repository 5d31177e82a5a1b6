//! Range-checked numbers for scene fields.
//!
//! Checking ranges while deserializing means an out-of-range value is
//! reported at the value itself, with its line, column and field.

use serde::Serialize;
use serde::de::{Deserialize, Deserializer, Error, Unexpected};

macro_rules! ranged {
    ($(#[$doc:meta])* $name:ident, |$v:ident| $ok:expr, $expected:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, PartialOrd, Serialize)]
        #[serde(transparent)]
        pub struct $name(pub f64);

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let $v = f64::deserialize(d)?;
                if $v.is_finite() && $ok {
                    Ok(Self($v))
                } else {
                    Err(D::Error::invalid_value(Unexpected::Float($v), &$expected))
                }
            }
        }

        impl From<$name> for f64 {
            fn from(v: $name) -> f64 {
                v.0
            }
        }
    };
}

ranged!(
    /// A finite number.
    Finite, |v| true, "a finite number"
);
ranged!(
    /// A finite number > 0.
    Positive, |v| v > 0.0, "a number greater than 0"
);
ranged!(
    /// A finite number >= 0.
    NonNegative, |v| v >= 0.0, "a number greater than or equal to 0"
);
ranged!(
    /// A number in [0, 1].
    Fraction, |v| (0.0..=1.0).contains(&v), "a number between 0 and 1"
);
ranged!(
    /// A gap coefficient: the fraction of the commanded rate the robot
    /// really achieves, in (0, 2].
    GapCoefficient, |v| v > 0.0 && v <= 2.0, "a number in (0, 2]"
);

/// A 2D point `[x_m, y_m]`.
pub type Point = [Finite; 2];

/// Converts a point of range-checked numbers into plain floats.
#[must_use]
pub fn point(p: Point) -> [f64; 2] {
    [p[0].0, p[1].0]
}
