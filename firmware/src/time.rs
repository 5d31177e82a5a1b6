//! Time as microsecond newtypes, read from an injected [`Clock`](crate::hal::Clock).
//!
//! The firmware never asks the platform for the time by itself: every poll reads the
//! board's clock, so host tests move time forward by hand and the watchdog, heartbeat
//! and registration timers are tested without sleeping.

use core::ops::{Add, AddAssign, Sub};

/// A point in time: microseconds since the board booted (or any fixed origin).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Instant {
    micros: u64,
}

/// A span of time in microseconds. Never negative: subtraction saturates at zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Duration {
    micros: u64,
}

impl Instant {
    /// The clock's origin.
    pub const ZERO: Instant = Instant { micros: 0 };

    /// An instant `micros` microseconds after the origin.
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// An instant `millis` milliseconds after the origin.
    pub const fn from_millis(millis: u64) -> Self {
        Self {
            micros: millis.saturating_mul(1_000),
        }
    }

    /// Microseconds since the origin.
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// Seconds since the origin, for logs and reports.
    pub fn as_secs_f64(self) -> f64 {
        self.micros as f64 * 1e-6
    }

    /// Time elapsed from `earlier` to `self`; zero if `earlier` is later.
    pub const fn saturating_since(self, earlier: Instant) -> Duration {
        Duration {
            micros: self.micros.saturating_sub(earlier.micros),
        }
    }
}

impl Duration {
    /// No time at all.
    pub const ZERO: Duration = Duration { micros: 0 };

    /// A span of `micros` microseconds.
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// A span of `millis` milliseconds.
    pub const fn from_millis(millis: u64) -> Self {
        Self {
            micros: millis.saturating_mul(1_000),
        }
    }

    /// A span of `secs` whole seconds.
    pub const fn from_secs(secs: u64) -> Self {
        Self {
            micros: secs.saturating_mul(1_000_000),
        }
    }

    /// A span of `secs` seconds, rounded to the microsecond; negative or NaN gives zero,
    /// values past `u64::MAX` microseconds saturate.
    pub fn from_secs_f32(secs: f32) -> Self {
        // `as` saturates and maps NaN to 0, so no input can panic here.
        Self {
            micros: (secs as f64 * 1e6 + 0.5) as u64,
        }
    }

    /// Whole microseconds.
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// Whole milliseconds (truncated).
    pub const fn as_millis(self) -> u64 {
        self.micros / 1_000
    }

    /// Seconds as `f32` (the firmware's float width).
    pub fn as_secs_f32(self) -> f32 {
        (self.micros as f64 * 1e-6) as f32
    }

    /// Seconds as `f64`.
    pub fn as_secs_f64(self) -> f64 {
        self.micros as f64 * 1e-6
    }
}

impl Add<Duration> for Instant {
    type Output = Instant;
    fn add(self, rhs: Duration) -> Instant {
        Instant {
            micros: self.micros.saturating_add(rhs.micros),
        }
    }
}

impl AddAssign<Duration> for Instant {
    fn add_assign(&mut self, rhs: Duration) {
        *self = *self + rhs;
    }
}

impl Sub<Instant> for Instant {
    type Output = Duration;
    fn sub(self, rhs: Instant) -> Duration {
        self.saturating_since(rhs)
    }
}

impl Add for Duration {
    type Output = Duration;
    fn add(self, rhs: Duration) -> Duration {
        Duration {
            micros: self.micros.saturating_add(rhs.micros),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_saturates_instead_of_panicking() {
        let t = Instant::from_millis(10);
        assert_eq!(Instant::ZERO - t, Duration::ZERO);
        assert_eq!(t - Instant::ZERO, Duration::from_millis(10));
        let end = Instant::from_micros(u64::MAX) + Duration::from_secs(1);
        assert_eq!(end.as_micros(), u64::MAX);
    }

    #[test]
    fn float_seconds_round_and_clamp() {
        assert_eq!(Duration::from_secs_f32(0.5).as_micros(), 500_000);
        assert_eq!(Duration::from_secs_f32(-3.0), Duration::ZERO);
        assert_eq!(Duration::from_secs_f32(f32::NAN), Duration::ZERO);
        assert_eq!(Duration::from_secs_f32(f32::INFINITY).as_micros(), u64::MAX);
        assert!((Duration::from_millis(1500).as_secs_f32() - 1.5).abs() < 1e-6);
    }
}
