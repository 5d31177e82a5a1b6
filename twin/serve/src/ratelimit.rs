//! The submission rate limit: a token bucket per user, on the injected
//! clock. A user starts with `burst` submissions and earns
//! `per_minute` more a minute, up to `burst`. Every submission request
//! counts, accepted or not (refusing one costs work too).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use crate::clock::{Clock, TimestampMs};

/// How long until the next submission is allowed (ms).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryAfterMs(pub i64);

impl RetryAfterMs {
    /// Whole seconds, rounded up (the `Retry-After` header's unit).
    #[must_use]
    pub fn seconds(self) -> i64 {
        (self.0 + 999) / 1000
    }
}

pub struct RateLimiter {
    clock: Arc<dyn Clock>,
    per_ms: f64,
    burst: f64,
    /// user id -> (tokens, when they were counted)
    buckets: Mutex<HashMap<i64, (f64, TimestampMs)>>,
}

impl RateLimiter {
    #[must_use]
    pub fn new(clock: Arc<dyn Clock>, per_minute: f64, burst: u32) -> Self {
        Self {
            clock,
            per_ms: per_minute / 60_000.0,
            burst: f64::from(burst),
            buckets: Mutex::new(HashMap::new()),
        }
    }

    /// Takes one submission from `user`'s bucket, or says when to retry.
    pub fn take(&self, user: i64) -> Result<(), RetryAfterMs> {
        let now = self.clock.now();
        let mut buckets = self.buckets.lock().unwrap_or_else(|p| p.into_inner());
        let (tokens, then) = buckets.entry(user).or_insert((self.burst, now));
        let earned = (now.0 - then.0).max(0) as f64 * self.per_ms;
        *tokens = (*tokens + earned).min(self.burst);
        *then = now;
        if *tokens >= 1.0 {
            *tokens -= 1.0;
            Ok(())
        } else {
            Err(RetryAfterMs(((1.0 - *tokens) / self.per_ms).ceil() as i64))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::ManualClock;

    #[test]
    fn burst_then_the_rate() {
        let clock = ManualClock::at(TimestampMs(1_000_000));
        // 6 a minute: one every 10 s; 3 at once.
        let rl = RateLimiter::new(Arc::new(clock.clone()), 6.0, 3);
        for _ in 0..3 {
            rl.take(1).unwrap();
        }
        assert_eq!(rl.take(1), Err(RetryAfterMs(10_000)));
        // Another user has their own bucket.
        rl.take(2).unwrap();
        clock.advance_ms(4_000);
        assert_eq!(rl.take(1), Err(RetryAfterMs(6_000)));
        assert_eq!(RetryAfterMs(6_000).seconds(), 6);
        clock.advance_ms(6_000);
        rl.take(1).unwrap();
        assert!(rl.take(1).is_err());
        // A long pause refills up to the burst, no more.
        clock.advance_ms(3_600_000);
        for _ in 0..3 {
            rl.take(1).unwrap();
        }
        assert!(rl.take(1).is_err());
    }
}
