//! Sizes and the encoding error shared by both directions.

use core::fmt;

/// Longest datagram the firmware accepts, in bytes; longer ones are counted as
/// oversized and dropped unread. A msgType 44 with a 32-byte SSID and a 63-byte
/// passphrase, all escaped, still fits.
pub const MAX_DATAGRAM_LEN: usize = 512;

/// Buffer size for outgoing messages, in bytes: the longest report (a heartbeat with
/// every field at full float precision) is about 260.
pub const MAX_TX_LEN: usize = 384;

/// The output buffer was too small for the message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EncodeError;

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("output buffer too small for the message")
    }
}

impl core::error::Error for EncodeError {}
