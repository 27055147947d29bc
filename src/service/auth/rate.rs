//! Per-token request rate: a token bucket (governor's GCRA, which is a token bucket stated
//! in arrival times) refilled at `requests_per_second` (a fraction for less than one a
//! second), holding `burst` requests.

use std::num::NonZeroU32;
use std::time::Duration;

use governor::clock::{Clock, DefaultClock};
use governor::{DefaultDirectRateLimiter, Quota, RateLimiter};

pub struct Limiter {
    bucket: DefaultDirectRateLimiter,
    clock: DefaultClock,
}

impl Limiter {
    /// None unless the rate is positive and finite and the burst at least 1.
    pub fn new(per_second: f64, burst: u32) -> Option<Limiter> {
        if !(per_second.is_finite() && per_second > 0.0) {
            return None;
        }
        // one request back every 1/rate seconds
        let period = Duration::try_from_secs_f64(1.0 / per_second).ok()?;
        let quota = Quota::with_period(period)?.allow_burst(NonZeroU32::new(burst)?);
        Some(Limiter {
            bucket: RateLimiter::direct(quota),
            clock: DefaultClock::default(),
        })
    }

    /// Takes one request from the bucket, or says how long until one is there.
    pub fn check(&self) -> Result<(), Duration> {
        self.bucket
            .check()
            .map_err(|not_until| not_until.wait_time_from(self.clock.now()))
    }
}

/// Whole seconds for `Retry-After`, rounded up and at least 1 (0 would invite a retry storm).
pub fn retry_after_seconds(wait: Duration) -> u64 {
    let whole = wait.as_secs() + u64::from(wait.subsec_nanos() > 0);
    whole.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bucket_holds_burst_requests() {
        // one request per 1000 s refills far slower than this test runs: exactly `burst` pass,
        // and the next one is due within the period
        let limiter = Limiter::new(0.001, 3).unwrap();
        let passed = (0..10).filter(|_| limiter.check().is_ok()).count();
        assert_eq!(passed, 3);
        let wait = limiter.check().unwrap_err();
        assert!(wait <= Duration::from_secs(1000) && wait > Duration::from_secs(900));
        assert!(Limiter::new(0.0, 3).is_none());
        assert!(Limiter::new(1.0, 0).is_none());
    }

    #[test]
    fn retry_after_rounds_up() {
        assert_eq!(retry_after_seconds(Duration::from_millis(1)), 1);
        assert_eq!(retry_after_seconds(Duration::from_millis(1500)), 2);
        assert_eq!(retry_after_seconds(Duration::ZERO), 1);
    }
}
