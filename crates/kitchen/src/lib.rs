//! The study's kitchen as a pure library: sessions that step the robot and
//! the participant in lockstep, advice per condition, collisions, violations
//! and resets, a versioned event log with deterministic replay, and simulated
//! participants. No graphics, I/O, clock or global random generator: the
//! browser game, the server, the replay tool and CI run the same rules.
//!
//! The movement, reach and inventory rules come from the `layout` crate; the
//! robot's strategy, advice and plans from the tables of the `synthesis`
//! crate.
//!
//! ```
//! use std::sync::Arc;
//! use kitchen::{Bot, BotKind, Condition, Kitchen, Log, Options, Session, StepOutcome, replay};
//!
//! let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/sandwich-3.toml")).unwrap();
//! let scenario = layout::parse_scenario(&src).unwrap();
//! let tables = synthesis::synthesize(&scenario, &synthesis::Options::default()).unwrap().tables;
//! let kitchen = Arc::new(Kitchen::new(tables).unwrap());
//!
//! let mut session = Session::new(kitchen.clone(), Condition::LeastLimiting, 7, Options::default());
//! let mut log = Log::new(&session, 7, "123456");
//! let mut bot = Bot::new(BotKind::Compliant, 7);
//! for _ in 0..100 {
//!     let input = bot.choose(&session);
//!     if let StepOutcome::Stepped(record) = session.step(input) {
//!         log.steps.push(*record);
//!     }
//! }
//! let result = log.result();
//! assert_eq!(result.violations, 0);
//! assert!(result.robot_burgers > 0);
//! // The log is the whole truth: replaying it reproduces every step.
//! replay(&kitchen, &log).unwrap();
//! ```

mod advice;
mod bots;
mod bounded;
mod condition;
pub mod crowd;
mod events;
pub mod glyphs;
mod kitchen;
mod log;
mod record;
mod replay;
mod rng;
mod session;
pub mod signals;
mod state;
mod step;
pub mod words;

pub use advice::{Advice, AdviceMasks, Arrow};
pub use bots::{Bot, BotKind, UnknownBot};
pub use condition::{Condition, Options, UnknownCondition, ViolationRule};
pub use crowd::{Crowd, CrowdLog, CrowdOptions, CrowdSession};
pub use events::{EventCheck, EventLine, LogEnd, Pause, PauseReason};
pub use kitchen::{Kitchen, KitchenError};
pub use log::{LOG_FORMAT, LOG_VERSION, Log, LogError, LogHeader, SessionResult, build_version};
pub use record::{StepOutcome, StepRecord, View};
pub use replay::{ReplayReport, check_canonical_step_line, check_step, check_step_line, replay, replay_session};
pub use rng::{participant_ids, participant_seed, splitmix64};
pub use session::{Session, StepSummary};
pub use state::{Counters, Phase, State};
pub use words::Language;

/// Run one simulated participant for up to `steps` steps; returns its log (with an end line).
pub fn simulate(
    kitchen: &std::sync::Arc<Kitchen>,
    condition: Condition,
    bot: BotKind,
    seed: u64,
    participant_id: &str,
    steps: u32,
    options: Options,
) -> Log {
    let mut session = Session::new(std::sync::Arc::clone(kitchen), condition, seed, options);
    let mut log = Log::new(&session, seed, participant_id);
    let mut b = Bot::new(bot, seed);
    let mut idle = 0;
    while log.steps.len() < steps as usize && idle < 16 {
        match session.step(b.choose(&session)) {
            StepOutcome::Stepped(r) => {
                log.steps.push(*r);
                idle = 0;
            }
            StepOutcome::Ignored => idle += 1,
        }
    }
    let n = log.steps.len() as u32;
    log.end = Some(LogEnd::new(n as f64 * options.step_ms as f64, n));
    log
}
