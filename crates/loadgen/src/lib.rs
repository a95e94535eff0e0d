//! The load generator behind `adviser loadtest`: simulated participants
//! ([`participants`]: sessions over HTTP, logs in batches, the
//! questionnaire) and simulated rooms ([`rooms`]: seats over the room
//! socket), against one or more instances of a running study server, with
//! what they measured ([`report`]). Loopback only, bounded in count and
//! time; it stops by itself.
//!
//! The HTTP client ([`http`]) and the room socket client ([`socket`]) are
//! also what the server's and the command line's tests drive the server
//! with. Nothing here is linked into the server.
//!
//! ```no_run
//! # async fn run() -> Result<(), loadgen::report::LoadError> {
//! let report = loadgen::participants::run(loadgen::participants::Options {
//!     urls: vec!["http://127.0.0.1:8080".into()],
//!     participants: 50,
//!     concurrency: 25,
//!     batch: 10,
//!     interval_ms: 0,
//!     max_seconds: 60,
//!     bot: kitchen::BotKind::Compliant,
//!     finish: true,
//! })
//! .await?;
//! assert_eq!(report.lines_lost, 0);
//! # Ok(()) }
//! ```

pub mod http;
pub mod participants;
pub mod report;
pub mod rooms;
pub mod socket;
