//! Counters of what the robot received and did: every datagram lands in exactly one
//! of the classification counters, so malformed input is never silently lost.

/// Running totals since boot. All counters saturate instead of wrapping.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Datagrams taken from the radio.
    pub datagrams: u32,
    /// Valid messages acted on.
    pub accepted: u32,
    /// Longer than [`MAX_DATAGRAM_LEN`](crate::protocol::MAX_DATAGRAM_LEN).
    pub oversized: u32,
    /// Ended in the middle of a JSON value.
    pub truncated: u32,
    /// Not a flat JSON object (bad syntax, bad UTF-8, nesting, too many fields).
    pub malformed: u32,
    /// A `msgType` the firmware does not know.
    pub unknown_type: u32,
    /// A known `msgType` with a missing, mistyped or out-of-range field.
    pub bad_field: u32,
    /// Valid, but not for us: a command before registration, a command from a host
    /// other than the registered server, or another robot's registration broadcast.
    pub ignored: u32,
    /// Discarded because the robot was in deep sleep.
    pub asleep: u32,
    /// Times the 500 ms watchdog stopped the motors.
    pub watchdog_stops: u32,
    /// Times a msgType 44 (re)registered the robot.
    pub registrations: u32,
    /// Datagrams the radio refused to send.
    pub send_failures: u32,
    /// Error replies not sent because of the rate limit.
    pub errors_suppressed: u32,
}

impl Counters {
    /// All classification counters added up: equals `datagrams` at all times.
    pub fn classified(&self) -> u32 {
        self.accepted
            .saturating_add(self.oversized)
            .saturating_add(self.truncated)
            .saturating_add(self.malformed)
            .saturating_add(self.unknown_type)
            .saturating_add(self.bad_field)
            .saturating_add(self.ignored)
            .saturating_add(self.asleep)
    }

    /// Datagrams rejected as invalid (oversized, truncated, malformed, unknown type,
    /// bad field).
    pub fn rejected(&self) -> u32 {
        self.oversized
            .saturating_add(self.truncated)
            .saturating_add(self.malformed)
            .saturating_add(self.unknown_type)
            .saturating_add(self.bad_field)
    }
}

/// Adds one, saturating.
pub(crate) fn bump(counter: &mut u32) {
    *counter = counter.saturating_add(1);
}
