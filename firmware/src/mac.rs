//! The robot's WiFi MAC address: its identity during registration.

use core::fmt;
use core::str::FromStr;

/// A 48-bit MAC address, written on the wire as lowercase `aa:bb:cc:dd:ee:ff`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct MacAddress(pub [u8; 6]);

/// Length of the wire form `aa:bb:cc:dd:ee:ff`.
pub const MAC_TEXT_LEN: usize = 17;

/// The text was not six colon-separated hex bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MacParseError;

impl fmt::Display for MacParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("expected a MAC address like 02:47:52:00:00:01")
    }
}

impl core::error::Error for MacParseError {}

impl MacAddress {
    /// The wire form as a fixed-capacity string.
    pub fn to_text(&self) -> heapless::String<MAC_TEXT_LEN> {
        let mut s = heapless::String::new();
        // 17 characters always fit: the write cannot fail.
        let _ = fmt::write(&mut s, format_args!("{self}"));
        s
    }
}

impl fmt::Display for MacAddress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = self.0;
        write!(
            f,
            "{:02x}:{:02x}:{:02x}:{:02x}:{:02x}:{:02x}",
            b[0], b[1], b[2], b[3], b[4], b[5]
        )
    }
}

impl FromStr for MacAddress {
    type Err = MacParseError;

    /// Accepts upper or lower case hex, `:` or `-` separators.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bytes = s.as_bytes();
        if bytes.len() != MAC_TEXT_LEN {
            return Err(MacParseError);
        }
        let mut out = [0u8; 6];
        for (i, byte) in out.iter_mut().enumerate() {
            let at = i * 3;
            if i > 0 && !matches!(bytes[at - 1], b':' | b'-') {
                return Err(MacParseError);
            }
            let hi = hex_digit(bytes[at]).ok_or(MacParseError)?;
            let lo = hex_digit(bytes[at + 1]).ok_or(MacParseError)?;
            *byte = (hi << 4) | lo;
        }
        Ok(MacAddress(out))
    }
}

fn hex_digit(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trip() {
        let mac = MacAddress([0x02, 0x47, 0x52, 0x00, 0xab, 0x0f]);
        assert_eq!(mac.to_text().as_str(), "02:47:52:00:ab:0f");
        assert_eq!("02:47:52:00:AB:0F".parse::<MacAddress>(), Ok(mac));
        assert_eq!("02-47-52-00-ab-0f".parse::<MacAddress>(), Ok(mac));
    }

    #[test]
    fn rejects_bad_text() {
        for bad in [
            "",
            "02:47:52:00:ab",
            "02:47:52:00:ab:0g",
            "02:47:52:00:ab:0f:",
            "0247:52:00:ab:0f:",
        ] {
            assert_eq!(bad.parse::<MacAddress>(), Err(MacParseError), "{bad}");
        }
    }
}
