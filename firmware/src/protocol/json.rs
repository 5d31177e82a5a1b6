//! A strict reader for flat JSON objects: `{"key": scalar, ...}`.
//!
//! Every GRITSBot message is one object whose values are numbers, strings, booleans
//! or null, so this reader accepts exactly that subset of RFC 8259 and rejects nested
//! values. It does not recurse, allocates nothing, and never panics; values stay
//! borrowed from the datagram and are converted when a field is read, so an error
//! names the field (`serde-json-core` stops at the first mistyped value without
//! saying which field it was, and recurses into nested values it ignores).

use super::fields::FieldError;
pub use super::json_str::{JsonStr, Unescape};

/// Most fields one message may carry.
pub const MAX_FIELDS: usize = 16;

/// Why a datagram is not a flat JSON object.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JsonError {
    /// The input ended in the middle of the object.
    Truncated,
    /// Bad syntax, bad UTF-8, or not an object.
    Malformed,
    /// A value is an object or an array.
    Nested,
    /// More than [`MAX_FIELDS`] fields.
    TooManyFields,
    /// The same key twice.
    DuplicateKey,
}

/// A scalar value, still in its wire form.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Value<'a> {
    /// `null`.
    Null,
    /// `true` or `false`.
    Bool(bool),
    /// A number's text, already checked against the JSON number grammar.
    Number(&'a str),
    /// A string.
    Str(JsonStr<'a>),
}

/// A parsed flat object: its fields in wire order.
#[derive(Clone, Debug, PartialEq)]
pub struct Object<'a> {
    fields: heapless::Vec<(JsonStr<'a>, Value<'a>), MAX_FIELDS>,
}

impl<'a> Object<'a> {
    /// The value of `key`, if present.
    pub fn get(&self, key: &str) -> Option<Value<'a>> {
        self.fields
            .iter()
            .find(|(k, _)| k.eq_str(key))
            .map(|(_, v)| *v)
    }

    /// The value of a key that must be present.
    pub fn require(&self, key: &'static str) -> Result<Value<'a>, FieldError> {
        self.get(key).ok_or(FieldError::missing(key))
    }

    /// Number of fields.
    pub fn len(&self) -> usize {
        self.fields.len()
    }

    /// Whether the object has no fields.
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// The fields in wire order.
    pub fn iter(&self) -> impl Iterator<Item = &(JsonStr<'a>, Value<'a>)> {
        self.fields.iter()
    }
}

/// Parses one flat JSON object (surrounding whitespace allowed, nothing else).
pub fn parse_object(input: &[u8]) -> Result<Object<'_>, JsonError> {
    let text = match core::str::from_utf8(input) {
        Ok(t) => t,
        // An incomplete sequence at the very end is a cut-off datagram.
        Err(e) if e.error_len().is_none() => return Err(JsonError::Truncated),
        Err(_) => return Err(JsonError::Malformed),
    };
    let mut cur = Cursor { s: text, i: 0 };
    cur.skip_ws();
    cur.expect(b'{')?;
    let mut fields = heapless::Vec::new();
    cur.skip_ws();
    if cur.peek() == Some(b'}') {
        cur.i += 1;
    } else {
        loop {
            cur.skip_ws();
            cur.expect(b'"')?;
            let key = cur.string()?;
            cur.skip_ws();
            cur.expect(b':')?;
            cur.skip_ws();
            let value = cur.value()?;
            if fields
                .iter()
                .any(|(k, _): &(JsonStr, Value)| k.chars().eq(key.chars()))
            {
                return Err(JsonError::DuplicateKey);
            }
            fields
                .push((key, value))
                .map_err(|_| JsonError::TooManyFields)?;
            cur.skip_ws();
            match cur.next()? {
                b',' => continue,
                b'}' => break,
                _ => return Err(JsonError::Malformed),
            }
        }
    }
    cur.skip_ws();
    if cur.i != cur.s.len() {
        return Err(JsonError::Malformed);
    }
    Ok(Object { fields })
}

struct Cursor<'a> {
    s: &'a str,
    i: usize,
}

impl<'a> Cursor<'a> {
    fn peek(&self) -> Option<u8> {
        self.s.as_bytes().get(self.i).copied()
    }

    /// The next byte; the end of input here means the datagram was cut off.
    fn next(&mut self) -> Result<u8, JsonError> {
        let b = self.peek().ok_or(JsonError::Truncated)?;
        self.i += 1;
        Ok(b)
    }

    fn expect(&mut self, want: u8) -> Result<(), JsonError> {
        if self.next()? == want {
            Ok(())
        } else {
            Err(JsonError::Malformed)
        }
    }

    fn skip_ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }

    fn value(&mut self) -> Result<Value<'a>, JsonError> {
        match self.peek().ok_or(JsonError::Truncated)? {
            b'"' => {
                self.i += 1;
                Ok(Value::Str(self.string()?))
            }
            b'{' | b'[' => Err(JsonError::Nested),
            b't' => self.literal("true").map(|_| Value::Bool(true)),
            b'f' => self.literal("false").map(|_| Value::Bool(false)),
            b'n' => self.literal("null").map(|_| Value::Null),
            b'-' | b'0'..=b'9' => self.number(),
            _ => Err(JsonError::Malformed),
        }
    }

    fn literal(&mut self, word: &str) -> Result<(), JsonError> {
        for &want in word.as_bytes() {
            self.expect(want)?;
        }
        Ok(())
    }

    fn digits(&mut self) -> Result<(), JsonError> {
        if !self.next()?.is_ascii_digit() {
            return Err(JsonError::Malformed);
        }
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.i += 1;
        }
        Ok(())
    }

    fn number(&mut self) -> Result<Value<'a>, JsonError> {
        let start = self.i;
        if self.peek() == Some(b'-') {
            self.i += 1;
        }
        match self.next()? {
            b'0' => {}
            b'1'..=b'9' => {
                while matches!(self.peek(), Some(b'0'..=b'9')) {
                    self.i += 1;
                }
            }
            _ => return Err(JsonError::Malformed),
        }
        if self.peek() == Some(b'.') {
            self.i += 1;
            self.digits()?;
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            self.i += 1;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.i += 1;
            }
            self.digits()?;
        }
        // Only ASCII bytes were consumed, so these are char boundaries.
        let text = self.s.get(start..self.i).ok_or(JsonError::Malformed)?;
        // A number whose magnitude overflows f64 (`4E998`) is not a JSON value any
        // standard reader accepts (serde_json: "number out of range"), so the
        // document is rejected rather than some field later reading it as infinite.
        // Underflow (`1e-999`) reads as zero, as it does elsewhere.
        match text.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(Value::Number(text)),
            _ => Err(JsonError::Malformed),
        }
    }

    /// The rest of a string whose opening quote was consumed.
    fn string(&mut self) -> Result<JsonStr<'a>, JsonError> {
        let start = self.i;
        loop {
            match self.next()? {
                b'"' => break,
                b'\\' => match self.next()? {
                    b'"' | b'\\' | b'/' | b'b' | b'f' | b'n' | b'r' | b't' => {}
                    b'u' => {
                        let code = self.hex4()?;
                        if (0xD800..0xDC00).contains(&code) {
                            self.expect(b'\\')?;
                            self.expect(b'u')?;
                            if !(0xDC00..0xE000).contains(&self.hex4()?) {
                                return Err(JsonError::Malformed);
                            }
                        } else if (0xDC00..0xE000).contains(&code) {
                            return Err(JsonError::Malformed);
                        }
                    }
                    _ => return Err(JsonError::Malformed),
                },
                0x00..=0x1F => return Err(JsonError::Malformed),
                _ => {}
            }
        }
        // Both ends sit next to ASCII quotes, so these are char boundaries.
        let raw = self.s.get(start..self.i - 1).ok_or(JsonError::Malformed)?;
        Ok(JsonStr { raw })
    }

    fn hex4(&mut self) -> Result<u32, JsonError> {
        let mut v = 0;
        for _ in 0..4 {
            let d = (self.next()? as char)
                .to_digit(16)
                .ok_or(JsonError::Malformed)?;
            v = (v << 4) | d;
        }
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_scalars_in_order() {
        let o =
            parse_object(br#" {"msgType": 3, "v": -0.05e0, "ok": true, "n": null, "s": "a\"b"} "#)
                .unwrap();
        assert_eq!(o.len(), 5);
        assert_eq!(o.get("msgType"), Some(Value::Number("3")));
        assert_eq!(o.get("v"), Some(Value::Number("-0.05e0")));
        assert_eq!(o.get("ok"), Some(Value::Bool(true)));
        assert_eq!(o.get("n"), Some(Value::Null));
        match o.get("s") {
            Some(Value::Str(s)) => assert!(s.eq_str("a\"b")),
            other => panic!("{other:?}"),
        }
        assert!(parse_object(b"{}").unwrap().is_empty());
        // Underflow reads as zero, as serde_json does; only overflow is rejected.
        let o = parse_object(br#"{"v": 1e-999, "w": 1.7e308}"#).unwrap();
        assert_eq!(o.get("v"), Some(Value::Number("1e-999")));
    }

    #[test]
    fn decodes_escapes_and_surrogate_pairs() {
        let o = parse_object(br#"{"k\u0065y": "\ud83d\ude00\n\u00e9\/"}"#).unwrap();
        match o.get("key") {
            Some(Value::Str(s)) => {
                let s: heapless::String<16> = s.to_string().unwrap();
                assert_eq!(s.as_str(), "\u{1F600}\n\u{e9}/");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn classifies_errors() {
        use JsonError::*;
        let cases: &[(&[u8], JsonError)] = &[
            (b"", Truncated),
            (b"{\"msgType\": 3", Truncated),
            (b"{\"msgType\": 3,", Truncated),
            (b"{\"v\": \"abc", Truncated),
            (b"{\"v\": tr", Truncated),
            (b"{\"v\": 1.", Truncated),
            (b"{\"a\": \"\xc3", Truncated),
            (b"[1, 2]", Malformed),
            (b"{\"v\": 01}", Malformed),
            (b"{\"v\": .5}", Malformed),
            (b"{\"v\": +1}", Malformed),
            (b"{\"v\": 1} x", Malformed),
            (b"{\"v\": tru}", Malformed),
            (b"{v: 1}", Malformed),
            (b"{\"v\": \"\x01\"}", Malformed),
            (b"{\"v\": \"\\x\"}", Malformed),
            (b"{\"v\": \"\\udc00\"}", Malformed),
            (b"{\"v\": 1,}", Malformed),
            (b"{\"v\": 4E998}", Malformed),
            (b"{\"v\": -1e309}", Malformed),
            (b"{\"a\": \"\xff\"}", Malformed),
            (b"{\"v\": {\"w\": 1}}", Nested),
            (b"{\"v\": [1]}", Nested),
            (b"{\"v\": 1, \"v\": 2}", DuplicateKey),
            (b"{\"v\": 1, \"\\u0076\": 2}", DuplicateKey),
        ];
        for (input, want) in cases {
            assert_eq!(
                parse_object(input).err(),
                Some(*want),
                "{}",
                core::str::from_utf8(input).unwrap_or("<bytes>")
            );
        }
    }

    #[test]
    fn caps_the_field_count() {
        let mut text: heapless::String<512> = heapless::String::new();
        text.push('{').unwrap();
        for i in 0..=MAX_FIELDS {
            if i > 0 {
                text.push(',').unwrap();
            }
            core::fmt::write(&mut text, format_args!("\"f{i}\":{i}")).unwrap();
        }
        text.push('}').unwrap();
        assert_eq!(
            parse_object(text.as_bytes()).err(),
            Some(JsonError::TooManyFields)
        );
    }
}
