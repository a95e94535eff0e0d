//! Several humans and one robot: the per-human index of the tables
//! ([`Crowd`]), sessions in lockstep ([`CrowdSession`]), their JSON-lines
//! log with replay ([`CrowdLog`], [`replay_crowd`]) and simulated
//! participants, one bot per human ([`simulate_crowd`]).
//!
//! One-human sessions stay [`crate::Session`], whose logs are unchanged;
//! a [`Crowd`] of one human steps exactly like it (a test compares them).

mod bots;
mod index;
mod joint;
mod log;
mod next;
mod plan;
mod record;
mod session;

pub use bots::{
    CrowdBot, SimulatedSession, players, sessions_of, simulate_central, simulate_crowd, simulate_crowd_results,
    simulated_sessions,
};
pub use index::{Crowd, CrowdOptions, Duty, Priority};
pub use log::{CROWD_LOG_FORMAT, CROWD_LOG_VERSION, CrowdHeader, CrowdLog, CrowdResult, replay_crowd};
pub use record::{Controller, CrowdRecord, CrowdState, CrowdView, HumanCounters, SeatRound};
pub use session::{CrowdError, CrowdOutcome, CrowdSession, CrowdWhy};
