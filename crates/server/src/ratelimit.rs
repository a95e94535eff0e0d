//! A per-address limit on session creation: a token bucket per client
//! address that refills `per_minute` tokens a minute (burst `per_minute`).
//! Loopback addresses are never limited (load tests, a researcher piloting
//! on the machine itself). A refused request gets 429 with `Retry-After`.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::Mutex;

/// Buckets kept before idle full ones are dropped.
const MAX_BUCKETS: usize = 100_000;

/// The limiter (0 per minute: no limit).
#[derive(Debug)]
pub struct Limiter {
    per_minute: u32,
    buckets: Mutex<HashMap<IpAddr, Bucket>>,
}

#[derive(Clone, Copy, Debug)]
struct Bucket {
    tokens: f64,
    at_ms: i64,
}

/// One instance's share of a study's `per_minute` when `instances` share
/// it behind one load balancer (each limits on its own): rounded up, and 0
/// (no limit) stays 0.
pub fn share(per_minute: u32, instances: u32) -> u32 {
    per_minute.div_ceil(instances.max(1))
}

impl Limiter {
    /// A limiter of `per_minute` creations per address (0: unlimited).
    pub fn new(per_minute: u32) -> Limiter {
        Limiter { per_minute, buckets: Mutex::new(HashMap::new()) }
    }

    /// Takes one token for `addr` at `now_ms`: `Ok` or the seconds to wait.
    pub fn take(&self, addr: IpAddr, now_ms: i64) -> Result<(), u64> {
        if self.per_minute == 0 || addr.is_loopback() || addr.to_canonical().is_loopback() {
            return Ok(());
        }
        let cap = f64::from(self.per_minute);
        let rate = cap / 60_000.0; // tokens per millisecond
        let mut map = self.buckets.lock().expect("rate limiter");
        if map.len() >= MAX_BUCKETS {
            map.retain(|_, b| b.tokens + (now_ms - b.at_ms).max(0) as f64 * rate < cap);
        }
        let b = map.entry(addr).or_insert(Bucket { tokens: cap, at_ms: now_ms });
        b.tokens = (b.tokens + (now_ms - b.at_ms).max(0) as f64 * rate).min(cap);
        b.at_ms = now_ms;
        if b.tokens >= 1.0 {
            b.tokens -= 1.0;
            Ok(())
        } else {
            Err(((1.0 - b.tokens) / rate / 1000.0).ceil().max(1.0) as u64)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(s: &str) -> IpAddr {
        s.parse().unwrap()
    }

    #[test]
    fn several_instances_share_the_rate_rounded_up() {
        assert_eq!([share(20, 1), share(20, 2), share(20, 3), share(0, 4), share(1, 5)], [20, 10, 7, 0, 1]);
    }

    #[test]
    fn a_burst_is_allowed_then_refused_until_a_token_refills() {
        let l = Limiter::new(3);
        let a = ip("203.0.113.7");
        for _ in 0..3 {
            assert_eq!(l.take(a, 0), Ok(()));
        }
        assert_eq!(l.take(a, 0), Err(20)); // one token every 20 s
        assert_eq!(l.take(a, 10_000), Err(10));
        assert_eq!(l.take(a, 20_000), Ok(()));
        // Another address has its own bucket.
        assert_eq!(l.take(ip("203.0.113.8"), 0), Ok(()));
    }

    #[test]
    fn loopback_and_a_zero_limit_are_never_limited() {
        let l = Limiter::new(1);
        for _ in 0..100 {
            assert_eq!(l.take(ip("127.0.0.1"), 0), Ok(()));
            assert_eq!(l.take(ip("::1"), 0), Ok(()));
            assert_eq!(l.take(ip("::ffff:127.0.0.1"), 0), Ok(()));
        }
        let off = Limiter::new(0);
        for _ in 0..100 {
            assert_eq!(off.take(ip("198.51.100.1"), 0), Ok(()));
        }
    }
}
