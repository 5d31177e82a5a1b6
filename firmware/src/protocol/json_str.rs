//! JSON strings as the flat reader keeps them: still escaped, decoded on demand.

/// A JSON string's contents between the quotes, escapes checked but not yet decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JsonStr<'a> {
    pub(super) raw: &'a str,
}

impl<'a> JsonStr<'a> {
    /// The decoded characters.
    pub fn chars(&self) -> Unescape<'a> {
        Unescape {
            rest: self.raw.chars(),
        }
    }

    /// Whether the decoded string equals `s`.
    pub fn eq_str(&self, s: &str) -> bool {
        self.chars().eq(s.chars())
    }

    /// The decoded string, or `None` if it does not fit in `N` bytes.
    pub fn to_string<const N: usize>(&self) -> Option<heapless::String<N>> {
        let mut out = heapless::String::new();
        for c in self.chars() {
            out.push(c).ok()?;
        }
        Some(out)
    }
}

/// Decodes the escapes of a [`JsonStr`].
pub struct Unescape<'a> {
    rest: core::str::Chars<'a>,
}

impl Unescape<'_> {
    fn hex4(&mut self) -> Option<u32> {
        let mut v = 0;
        for _ in 0..4 {
            v = (v << 4) | self.rest.next()?.to_digit(16)?;
        }
        Some(v)
    }
}

impl Iterator for Unescape<'_> {
    type Item = char;

    fn next(&mut self) -> Option<char> {
        const BAD: char = char::REPLACEMENT_CHARACTER;
        let c = self.rest.next()?;
        if c != '\\' {
            return Some(c);
        }
        Some(match self.rest.next() {
            Some('n') => '\n',
            Some('t') => '\t',
            Some('r') => '\r',
            Some('b') => '\u{8}',
            Some('f') => '\u{c}',
            Some(c @ ('"' | '\\' | '/')) => c,
            Some('u') => match self.hex4() {
                Some(hi @ 0xD800..=0xDBFF) => {
                    let mut ahead = self.rest.clone();
                    let lo = match (ahead.next(), ahead.next()) {
                        (Some('\\'), Some('u')) => {
                            let mut tail = Unescape { rest: ahead };
                            let lo = tail.hex4();
                            ahead = tail.rest;
                            lo
                        }
                        _ => None,
                    };
                    match lo {
                        Some(lo @ 0xDC00..=0xDFFF) => {
                            self.rest = ahead;
                            char::from_u32(0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00))
                                .unwrap_or(BAD)
                        }
                        _ => BAD,
                    }
                }
                Some(code) => char::from_u32(code).unwrap_or(BAD),
                None => BAD,
            },
            _ => BAD,
        })
    }
}
