//! The protobuf wire format, the part the log needs: varints, fixed 64-bit
//! doubles, length-delimited fields (strings, messages, packed arrays).

/// Wire types.
pub const VARINT: u8 = 0;
pub const FIXED64: u8 = 1;
pub const LEN: u8 = 2;
pub const FIXED32: u8 = 5;

/// Writes protobuf fields into a byte buffer.
#[derive(Debug, Default)]
pub struct Encoder {
    pub buf: Vec<u8>,
}

impl Encoder {
    pub fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.buf.push((v as u8) | 0x80);
            v >>= 7;
        }
        self.buf.push(v as u8);
    }

    #[inline]
    fn key(&mut self, field: u32, wire: u8) {
        let key = (u64::from(field) << 3) | u64::from(wire);
        if key < 0x80 {
            self.buf.push(key as u8);
        } else {
            self.varint(key);
        }
    }

    /// A `uint64`/`uint32`/`bool`/enum field (omitted when 0, as proto3 does).
    #[inline]
    pub fn uint(&mut self, field: u32, v: u64) {
        if v != 0 {
            self.key(field, VARINT);
            self.varint(v);
        }
    }

    /// An `int32`/`int64` field (two's complement, omitted when 0).
    pub fn int(&mut self, field: u32, v: i64) {
        self.uint(field, v as u64);
    }

    /// A `double` field (omitted when +0.0; NaN and -0.0 are kept).
    #[inline]
    pub fn double(&mut self, field: u32, v: f64) {
        if v.to_bits() != 0 {
            if field < 16 {
                let mut b = [0u8; 9];
                b[0] = ((field as u8) << 3) | FIXED64;
                b[1..].copy_from_slice(&v.to_le_bytes());
                self.buf.extend_from_slice(&b);
            } else {
                self.key(field, FIXED64);
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
        }
    }

    /// A `string`/`bytes` field (omitted when empty).
    pub fn bytes(&mut self, field: u32, v: &[u8]) {
        if !v.is_empty() {
            self.key(field, LEN);
            self.varint(v.len() as u64);
            self.buf.extend_from_slice(v);
        }
    }

    /// A packed `repeated double` field.
    pub fn doubles(&mut self, field: u32, v: &[f64]) {
        if !v.is_empty() {
            self.key(field, LEN);
            self.varint(8 * v.len() as u64);
            let start = self.buf.len();
            self.buf.resize(start + 8 * v.len(), 0);
            for (out, x) in self.buf[start..].chunks_exact_mut(8).zip(v) {
                out.copy_from_slice(&x.to_le_bytes());
            }
        }
    }

    /// A packed `repeated bool` field.
    pub fn bools(&mut self, field: u32, v: &[bool]) {
        if !v.is_empty() {
            self.key(field, LEN);
            self.varint(v.len() as u64);
            self.buf.extend(v.iter().map(|b| u8::from(*b)));
        }
    }

    /// A packed `repeated` enum or small integer field whose values are all
    /// below 128 (one byte each).
    pub fn small_uints(&mut self, field: u32, v: impl ExactSizeIterator<Item = u8>) {
        if v.len() > 0 {
            self.key(field, LEN);
            self.varint(v.len() as u64);
            self.buf.extend(v.map(|b| b & 0x7f));
        }
    }

    /// A message field: `body` writes its fields (always written, even empty,
    /// so that repeated messages keep their count).
    pub fn message(&mut self, field: u32, body: impl FnOnce(&mut Encoder)) {
        self.key(field, LEN);
        // Reserve a one-byte length, write, then fix the length up.
        let at = self.buf.len();
        self.buf.push(0);
        body(self);
        let len = self.buf.len() - at - 1;
        if len < 0x80 {
            self.buf[at] = len as u8;
        } else {
            let mut prefix = Encoder::default();
            prefix.varint(len as u64);
            self.buf.splice(at..=at, prefix.buf);
        }
    }
}

/// Bytes of a `double` field as [`Encoder::double`] writes it.
#[must_use]
pub fn double_len(v: f64) -> usize {
    if v.to_bits() == 0 { 0 } else { 9 }
}

/// Bytes of a varint.
#[must_use]
pub fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

/// Bytes of a `uint` field with a one-byte key, as [`Encoder::uint`]
/// writes it.
#[must_use]
pub fn uint_len(v: u64) -> usize {
    if v == 0 { 0 } else { 1 + varint_len(v) }
}

impl Encoder {
    /// A message field of a known `len` (< 128 bytes) and a one-byte key:
    /// no length fix-up (the per-robot and per-contact messages).
    #[inline]
    pub fn short_message(&mut self, field: u32, len: usize, body: impl FnOnce(&mut Encoder)) {
        debug_assert!(len < 0x80 && field < 16);
        self.buf.reserve(2 + len);
        self.buf
            .extend_from_slice(&[((field as u8) << 3) | LEN, len as u8]);
        let at = self.buf.len();
        body(self);
        debug_assert_eq!(self.buf.len() - at, len, "message {field} length");
    }
}

/// One field of a message as read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    Varint(u64),
    Fixed64(u64),
    Fixed32(u32),
    Len(&'a [u8]),
}

/// A malformed protobuf message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct WireError(pub String);

fn bad(what: impl Into<String>) -> WireError {
    WireError(what.into())
}

/// Reads the fields of a message, in order.
pub struct Decoder<'a> {
    buf: &'a [u8],
}

impl<'a> Decoder<'a> {
    #[must_use]
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf }
    }

    fn varint(&mut self) -> Result<u64, WireError> {
        let mut v = 0u64;
        for (i, b) in self.buf.iter().enumerate().take(10) {
            v |= u64::from(b & 0x7f) << (7 * i);
            if b & 0x80 == 0 {
                self.buf = &self.buf[i + 1..];
                return Ok(v);
            }
        }
        Err(bad("a varint runs past the end of the message"))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], WireError> {
        if n > self.buf.len() {
            return Err(bad(format!(
                "a field of {n} bytes runs past the end of the message ({} left)",
                self.buf.len()
            )));
        }
        let (head, rest) = self.buf.split_at(n);
        self.buf = rest;
        Ok(head)
    }

    /// The next field: its number and value, or `None` at the end.
    ///
    /// # Errors
    /// The bytes are not a protobuf message.
    pub fn next_field(&mut self) -> Result<Option<(u32, Value<'a>)>, WireError> {
        if self.buf.is_empty() {
            return Ok(None);
        }
        let key = self.varint()?;
        let field = u32::try_from(key >> 3).map_err(|_| bad("field number out of range"))?;
        let value = match (key & 7) as u8 {
            VARINT => Value::Varint(self.varint()?),
            FIXED64 => Value::Fixed64(u64::from_le_bytes(
                self.take(8)?.try_into().map_err(|_| bad("short fixed64"))?,
            )),
            LEN => {
                let n = usize::try_from(self.varint()?).map_err(|_| bad("length out of range"))?;
                Value::Len(self.take(n)?)
            }
            FIXED32 => Value::Fixed32(u32::from_le_bytes(
                self.take(4)?.try_into().map_err(|_| bad("short fixed32"))?,
            )),
            w => return Err(bad(format!("unsupported wire type {w} (field {field})"))),
        };
        Ok(Some((field, value)))
    }
}

impl Value<'_> {
    /// As an unsigned integer or bool.
    ///
    /// # Errors
    /// The field is not a varint.
    pub fn uint(self) -> Result<u64, WireError> {
        match self {
            Value::Varint(v) => Ok(v),
            v => Err(bad(format!("expected a varint, found {v:?}"))),
        }
    }

    /// As a `double`.
    ///
    /// # Errors
    /// The field is not a fixed64.
    pub fn double(self) -> Result<f64, WireError> {
        match self {
            Value::Fixed64(v) => Ok(f64::from_bits(v)),
            v => Err(bad(format!("expected a double, found {v:?}"))),
        }
    }

    /// As length-delimited bytes.
    ///
    /// # Errors
    /// The field is not length-delimited.
    pub fn bytes(&self) -> Result<&[u8], WireError> {
        match self {
            Value::Len(b) => Ok(b),
            v => Err(bad(format!(
                "expected a length-delimited field, found {v:?}"
            ))),
        }
    }

    /// As a string.
    ///
    /// # Errors
    /// Not length-delimited, or not UTF-8.
    pub fn string(&self) -> Result<String, WireError> {
        String::from_utf8(self.bytes()?.to_vec()).map_err(|_| bad("a string is not UTF-8"))
    }

    /// Appends a packed (or single) `repeated double` to `out`.
    ///
    /// # Errors
    /// Malformed.
    pub fn doubles_into(&self, out: &mut Vec<f64>) -> Result<(), WireError> {
        match self {
            Value::Fixed64(v) => out.push(f64::from_bits(*v)),
            Value::Len(b) => {
                if b.len() % 8 != 0 {
                    return Err(bad("a packed double array is not a multiple of 8 bytes"));
                }
                out.extend(
                    b.chunks_exact(8)
                        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))),
                );
            }
            v => return Err(bad(format!("expected doubles, found {v:?}"))),
        }
        Ok(())
    }

    /// Appends a packed (or single) `repeated` varint (enum, integer) to `out`.
    ///
    /// # Errors
    /// Malformed.
    pub fn uints_into(&self, out: &mut Vec<u64>) -> Result<(), WireError> {
        match self {
            Value::Varint(v) => out.push(*v),
            Value::Len(b) => {
                let mut d = Decoder::new(b);
                while !d.buf.is_empty() {
                    out.push(d.varint()?);
                }
            }
            v => return Err(bad(format!("expected integers, found {v:?}"))),
        }
        Ok(())
    }

    /// Appends a packed (or single) `repeated bool` to `out`.
    ///
    /// # Errors
    /// Malformed.
    pub fn bools_into(&self, out: &mut Vec<bool>) -> Result<(), WireError> {
        match self {
            Value::Varint(v) => out.push(*v != 0),
            Value::Len(b) => {
                let mut d = Decoder::new(b);
                while !d.buf.is_empty() {
                    out.push(d.varint()? != 0);
                }
            }
            v => return Err(bad(format!("expected bools, found {v:?}"))),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_round_trip() {
        let mut e = Encoder::default();
        e.uint(1, 300);
        e.double(2, -1.5);
        e.double(3, f64::NAN);
        e.bytes(4, b"unicycle");
        e.doubles(5, &[1.0, 2.0, 3.0]);
        e.bools(6, &[true, false, true]);
        e.message(7, |m| m.bytes(1, &[b'x'; 200]));
        e.int(8, -1);
        e.short_message(9, 9 + 2, |m| {
            m.double(1, 2.5);
            m.uint(2, 7);
        });
        assert_eq!(uint_len(7) + double_len(2.5) + double_len(0.0), 11);
        assert_eq!(
            (varint_len(127), varint_len(128), varint_len(u64::MAX)),
            (1, 2, 10)
        );
        let mut d = Decoder::new(&e.buf);
        let mut next = || d.next_field().unwrap().unwrap();
        assert_eq!(next(), (1, Value::Varint(300)));
        assert_eq!(next().1.double().unwrap(), -1.5);
        assert!(next().1.double().unwrap().is_nan());
        assert_eq!(next().1.string().unwrap(), "unicycle");
        let mut v = Vec::new();
        next().1.doubles_into(&mut v).unwrap();
        assert_eq!(v, [1.0, 2.0, 3.0]);
        let mut b = Vec::new();
        next().1.bools_into(&mut b).unwrap();
        assert_eq!(b, [true, false, true]);
        let (n, m) = next();
        assert_eq!(n, 7);
        let mut inner = Decoder::new(m.bytes().unwrap());
        assert_eq!(
            inner
                .next_field()
                .unwrap()
                .unwrap()
                .1
                .bytes()
                .unwrap()
                .len(),
            200
        );
        assert_eq!(next().1.uint().unwrap() as i64, -1);
        assert_eq!(next().0, 9);
        assert!(d.next_field().unwrap().is_none());
    }

    #[test]
    fn truncated_messages_are_errors() {
        let mut e = Encoder::default();
        e.doubles(1, &[1.0, 2.0]);
        let cut = &e.buf[..e.buf.len() - 3];
        assert!(Decoder::new(cut).next_field().is_err());
        assert!(Decoder::new(&[0x80]).next_field().is_err());
    }
}
