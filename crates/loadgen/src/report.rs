//! What both load runs report: latency percentiles, and why a run failed.

use serde::Serialize;

use crate::http::ClientError;

/// Latency percentiles in milliseconds.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Latency {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
    /// Requests measured.
    pub count: usize,
}

impl Latency {
    /// The percentiles of `us` (microseconds).
    pub fn of(mut us: Vec<u32>) -> Latency {
        if us.is_empty() {
            return Latency::default();
        }
        us.sort_unstable();
        let q = |p: f64| us[((us.len() as f64 * p).ceil() as usize).clamp(1, us.len()) - 1] as f64 / 1000.0;
        Latency {
            p50: q(0.5),
            p90: q(0.9),
            p99: q(0.99),
            max: *us.last().expect("non-empty") as f64 / 1000.0,
            count: us.len(),
        }
    }
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// Talking to the server.
    #[error("{0}")]
    Client(#[from] ClientError),
    /// The server answered something unusable.
    #[error("{0}")]
    Server(String),
}
