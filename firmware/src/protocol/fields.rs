//! Typed reads of an [`Object`]'s fields, with errors that name the field.

use core::fmt;

use super::json::{Object, Value};

/// What is wrong with a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldProblem {
    /// Not in the message.
    Missing,
    /// The wrong JSON type (a string where a number belongs, a fraction where an
    /// integer belongs, null where a value is required).
    WrongType,
    /// A number outside the allowed range, or not finite.
    OutOfRange,
    /// A string longer than the firmware stores.
    TooLong,
    /// A string that does not parse (an IP address, for instance).
    Invalid,
}

/// A field the firmware could not use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldError {
    /// The field's wire name, e.g. `"rpsMax"`.
    pub field: &'static str,
    /// What is wrong with it.
    pub problem: FieldProblem,
}

impl FieldError {
    /// `field` is missing.
    pub const fn missing(field: &'static str) -> Self {
        Self {
            field,
            problem: FieldProblem::Missing,
        }
    }

    /// `field` has a problem.
    pub const fn new(field: &'static str, problem: FieldProblem) -> Self {
        Self { field, problem }
    }
}

impl FieldProblem {
    /// Short text for error replies.
    pub fn text(&self) -> &'static str {
        match self {
            FieldProblem::Missing => "missing field",
            FieldProblem::WrongType => "wrong type",
            FieldProblem::OutOfRange => "out of range",
            FieldProblem::TooLong => "too long",
            FieldProblem::Invalid => "invalid value",
        }
    }
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "field `{}`: {}", self.field, self.problem.text())
    }
}

impl core::error::Error for FieldError {}

impl<'a> Object<'a> {
    /// A required finite number.
    pub fn f32(&self, key: &'static str) -> Result<f32, FieldError> {
        match self.require(key)? {
            Value::Number(text) => match text.parse::<f32>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(FieldError::new(key, FieldProblem::OutOfRange)),
            },
            _ => Err(FieldError::new(key, FieldProblem::WrongType)),
        }
    }

    /// A required integer in `[min, max]`. Integral values written with a fraction
    /// or exponent (`3.0`, `3e0`) are accepted, as some JSON encoders write them.
    pub fn int(&self, key: &'static str, min: i64, max: i64) -> Result<i64, FieldError> {
        let Value::Number(text) = self.require(key)? else {
            return Err(FieldError::new(key, FieldProblem::WrongType));
        };
        let value = if text.bytes().any(|b| matches!(b, b'.' | b'e' | b'E')) {
            let x = text
                .parse::<f64>()
                .map_err(|_| FieldError::new(key, FieldProblem::WrongType))?;
            if !x.is_finite() || x.abs() > 9.0e15 {
                return Err(FieldError::new(key, FieldProblem::OutOfRange));
            }
            let i = x as i64;
            if i as f64 != x {
                return Err(FieldError::new(key, FieldProblem::WrongType));
            }
            i
        } else {
            text.parse::<i64>()
                .map_err(|_| FieldError::new(key, FieldProblem::OutOfRange))?
        };
        if (min..=max).contains(&value) {
            Ok(value)
        } else {
            Err(FieldError::new(key, FieldProblem::OutOfRange))
        }
    }

    /// A required boolean.
    pub fn bool(&self, key: &'static str) -> Result<bool, FieldError> {
        match self.require(key)? {
            Value::Bool(b) => Ok(b),
            _ => Err(FieldError::new(key, FieldProblem::WrongType)),
        }
    }

    /// A required string of at most `N` bytes (decoded).
    pub fn string<const N: usize>(
        &self,
        key: &'static str,
    ) -> Result<heapless::String<N>, FieldError> {
        match self.require(key)? {
            Value::Str(s) => s
                .to_string()
                .ok_or(FieldError::new(key, FieldProblem::TooLong)),
            _ => Err(FieldError::new(key, FieldProblem::WrongType)),
        }
    }

    /// Reads an optional field: absent or `null` gives `None`, otherwise `read` must
    /// succeed.
    pub fn optional<T>(
        &self,
        key: &'static str,
        read: impl FnOnce(&Self, &'static str) -> Result<T, FieldError>,
    ) -> Result<Option<T>, FieldError> {
        match self.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(_) => read(self, key).map(Some),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::json::parse_object;
    use super::*;

    #[test]
    fn typed_reads_name_the_field() {
        let o =
            parse_object(br#"{"a": 1.5, "b": "x", "c": 3.0, "d": 1e40, "e": 70000, "f": null}"#)
                .unwrap();
        assert_eq!(o.f32("a"), Ok(1.5));
        assert_eq!(
            o.f32("b"),
            Err(FieldError::new("b", FieldProblem::WrongType))
        );
        assert_eq!(
            o.f32("d"),
            Err(FieldError::new("d", FieldProblem::OutOfRange))
        );
        assert_eq!(o.f32("zz"), Err(FieldError::missing("zz")));
        assert_eq!(o.int("c", 0, 10), Ok(3));
        assert_eq!(
            o.int("a", 0, 10),
            Err(FieldError::new("a", FieldProblem::WrongType))
        );
        assert_eq!(
            o.int("e", 0, 65535),
            Err(FieldError::new("e", FieldProblem::OutOfRange))
        );
        assert_eq!(o.string::<1>("b").unwrap().as_str(), "x");
        assert_eq!(
            o.string::<0>("b"),
            Err(FieldError::new("b", FieldProblem::TooLong))
        );
        assert_eq!(o.optional("f", Object::f32), Ok(None));
        assert_eq!(o.optional("missing", Object::f32), Ok(None));
        assert_eq!(o.optional("a", Object::f32), Ok(Some(1.5)));
        assert_eq!(
            o.f32("f"),
            Err(FieldError::new("f", FieldProblem::WrongType))
        );
    }
}
