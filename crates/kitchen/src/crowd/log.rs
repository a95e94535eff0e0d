//! The log of a session with several humans: JSON lines, a header (format
//! `adviser-crowd-log`), one [`CrowdRecord`] per step, an end line; its
//! replay, and the per-human results derived from it.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::index::{Crowd, CrowdOptions};
use super::record::{Controller, CrowdRecord, SeatRound};
use super::session::{CrowdOutcome, CrowdSession};
use crate::condition::Condition;
use crate::events::LogEnd;
use crate::log::{LogError, build_version};

/// Format name in the header of a log with several humans.
pub const CROWD_LOG_FORMAT: &str = "adviser-crowd-log";
/// Its version.
pub const CROWD_LOG_VERSION: u32 = 1;

/// The first line of a log with several humans.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdHeader {
    /// Always [`CROWD_LOG_FORMAT`].
    pub format: String,
    /// [`CROWD_LOG_VERSION`].
    pub version: u32,
    /// Scenario id of the tables.
    pub scenario: String,
    /// Content hash of the tables.
    pub tables_hash: String,
    /// Number of humans.
    pub humans: u32,
    /// The condition.
    pub condition: Condition,
    /// Seed of the session's random generator.
    pub seed: u64,
    /// Session options.
    pub options: CrowdOptions,
    /// The session's id (groups the humans' rows in exports).
    pub session_id: String,
    /// Per human, the participant id.
    pub participant_ids: Vec<String>,
    /// Version of the software that recorded it.
    pub build: String,
}

/// A whole log with several humans.
#[derive(Clone, Debug, PartialEq)]
pub struct CrowdLog {
    /// The header.
    pub header: CrowdHeader,
    /// One record per step.
    pub steps: Vec<CrowdRecord>,
    /// Present when the session finished.
    pub end: Option<LogEnd>,
}

/// One human's result in a session with several humans.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdResult {
    /// The session.
    pub session_id: String,
    /// The human (1-based).
    pub human: u32,
    /// Its participant id.
    pub participant_id: String,
    /// The condition.
    pub condition: Condition,
    /// Steps taken.
    pub steps: u32,
    /// Its violations.
    pub violations: u32,
    /// Its collisions with the robot.
    pub collisions: u32,
    /// Its burgers.
    pub burgers: u32,
    /// The robot's burgers (the same for every human of the session).
    pub robot_burgers: u32,
    /// Steps with advice shown to it.
    pub advice_shown: u32,
    /// Of those, followed.
    pub advice_followed: u32,
    /// Its moves another human blocked.
    pub blocked: u32,
    /// Resets of the session (any human's violation).
    pub resets: u32,
    /// In a room: steps in which the robot's model played this seat.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub bot_rounds: u32,
    /// In a room: steps in which this seat sent no move by the deadline.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub defaulted_rounds: u32,
    /// In a room: this seat's connection drops (as of its last step).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub disconnects: u32,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

impl CrowdLog {
    /// A new log for a session.
    pub fn new(session: &CrowdSession, seed: u64, session_id: &str, participant_ids: &[String]) -> CrowdLog {
        let t = session.crowd().kitchen().tables();
        CrowdLog {
            header: CrowdHeader {
                format: CROWD_LOG_FORMAT.to_string(),
                version: CROWD_LOG_VERSION,
                scenario: t.scenario.id.clone(),
                tables_hash: t.content_hash.clone(),
                humans: session.crowd().num_humans() as u32,
                condition: session.condition(),
                seed,
                options: *session.options(),
                session_id: session_id.to_string(),
                participant_ids: participant_ids.to_vec(),
                build: build_version(),
            },
            steps: Vec::new(),
            end: None,
        }
    }

    /// JSON lines: header, steps, end.
    pub fn to_jsonl(&self) -> String {
        let mut out = serde_json::to_string(&self.header).expect("header serialises");
        out.push('\n');
        for s in &self.steps {
            out.push_str(&serde_json::to_string(s).expect("record serialises"));
            out.push('\n');
        }
        if let Some(end) = &self.end {
            out.push_str(&end.to_line());
            out.push('\n');
        }
        out
    }

    /// Whether a log's first line is a header of this format.
    pub fn is_crowd_log(src: &str) -> bool {
        let first = src.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        serde_json::from_str::<serde_json::Value>(first)
            .ok()
            .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(|f| f == CROWD_LOG_FORMAT))
            .unwrap_or(false)
    }

    /// Parse JSON lines; errors name the line.
    pub fn from_jsonl(src: &str) -> Result<CrowdLog, LogError> {
        let mut lines = src.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let Some((_, first)) = lines.next() else { return Err(LogError::Empty) };
        let header: CrowdHeader =
            serde_json::from_str(first).map_err(|e| LogError::Malformed { line: 1, message: e.to_string() })?;
        if header.format != CROWD_LOG_FORMAT || header.version != CROWD_LOG_VERSION {
            return Err(LogError::Version(header.format, header.version));
        }
        if header.participant_ids.len() != header.humans as usize {
            return Err(LogError::Malformed {
                line: 1,
                message: format!("{} participant ids for {} humans", header.participant_ids.len(), header.humans),
            });
        }
        let mut steps = Vec::new();
        let mut end = None;
        for (i, line) in lines {
            if end.is_some() {
                return Err(LogError::Malformed { line: i + 1, message: "a line after the end line".into() });
            }
            if let Some(e) = LogEnd::from_line(line) {
                end = Some(e.map_err(|message| LogError::Malformed { line: i + 1, message })?);
                continue;
            }
            let r: CrowdRecord =
                serde_json::from_str(line).map_err(|e| LogError::Malformed { line: i + 1, message: e.to_string() })?;
            if r.index as usize != steps.len() {
                return Err(LogError::Malformed {
                    line: i + 1,
                    message: format!("step {} where step {} was expected", r.index, steps.len()),
                });
            }
            steps.push(r);
        }
        Ok(CrowdLog { header, steps, end })
    }

    /// Per human results, from the last step (or zeros).
    pub fn results(&self) -> Vec<CrowdResult> {
        let h = &self.header;
        let k = h.humans as usize;
        let mut out: Vec<CrowdResult> = (0..k)
            .map(|i| CrowdResult {
                session_id: h.session_id.clone(),
                human: i as u32 + 1,
                participant_id: h.participant_ids[i].clone(),
                condition: h.condition,
                steps: self.steps.len() as u32,
                violations: 0,
                collisions: 0,
                burgers: 0,
                robot_burgers: self.steps.last().map_or(0, |s| s.robot_burgers),
                advice_shown: 0,
                advice_followed: 0,
                blocked: 0,
                resets: self.steps.iter().filter(|s| s.reset).count() as u32,
                bot_rounds: 0,
                defaulted_rounds: 0,
                disconnects: 0,
            })
            .collect();
        for s in &self.steps {
            for (i, r) in out.iter_mut().enumerate() {
                r.violations += u32::from(s.violations.get(i).copied().unwrap_or(false));
                r.collisions += u32::from(s.collisions.get(i).copied().unwrap_or(false));
                r.advice_shown += u32::from(s.advice.get(i).is_some_and(|a| a.is_shown()));
                r.advice_followed += u32::from(s.followed.get(i).copied().flatten() == Some(true));
                r.blocked += u32::from(s.blocked.get(i).is_some_and(Option::is_some));
                if let Some(seat) = s.seats.get(i) {
                    r.bot_rounds += u32::from(seat.controller == Controller::Bot);
                    r.defaulted_rounds += u32::from(seat.defaulted);
                    r.disconnects = seat.disconnects;
                }
            }
        }
        if let Some(last) = self.steps.last() {
            for (i, r) in out.iter_mut().enumerate() {
                r.burgers = last.human_burgers.get(i).copied().unwrap_or(0);
            }
        }
        out
    }
}

/// Re-simulate a log with several humans and compare every field of every
/// step; the per-human results on success.
pub fn replay_crowd(crowd: &Arc<Crowd>, log: &CrowdLog) -> Result<Vec<CrowdResult>, LogError> {
    let h = &log.header;
    let given = &crowd.kitchen().tables().content_hash;
    if *given != h.tables_hash {
        return Err(LogError::TablesMismatch { logged: h.tables_hash.clone(), given: given.clone() });
    }
    let mut session = CrowdSession::new(Arc::clone(crowd), h.condition, h.seed, h.options)
        .map_err(|e| LogError::Malformed { line: 1, message: e.to_string() })?;
    let k = crowd.num_humans();
    for logged in &log.steps {
        if !logged.seats.is_empty() {
            if logged.seats.len() != k {
                return Err(LogError::Divergence {
                    step: logged.index,
                    field: "seats".into(),
                    expected: format!("{k} seats"),
                    found: format!("{} seats", logged.seats.len()),
                });
            }
            let view = session.view();
            for (h, seat) in logged.seats.iter().enumerate() {
                let wait = SeatRound::default_input(view.withdrawing[h]);
                if seat.defaulted && logged.inputs.get(h) != Some(&wait) {
                    return Err(LogError::Divergence {
                        step: logged.index,
                        field: "inputs".into(),
                        expected: format!("seat {} defaulted, so {wait:?}", h + 1),
                        found: format!("{:?}", logged.inputs.get(h)),
                    });
                }
            }
        }
        let CrowdOutcome::Stepped(mut rec) = session.step_at(&logged.inputs, logged.time_ms) else {
            return Err(LogError::Divergence {
                step: logged.index,
                field: "inputs".into(),
                expected: "a step".into(),
                found: "the inputs are ignored".into(),
            });
        };
        // Who controlled a seat is the room's record, not the kitchen's.
        rec.seats = logged.seats.clone();
        let a = serde_json::to_value(logged).expect("record serialises");
        let b = serde_json::to_value(&*rec).expect("record serialises");
        if a != b {
            let (ao, bo) = (a.as_object().expect("object"), b.as_object().expect("object"));
            let field = bo.keys().find(|k| ao.get(*k) != bo.get(*k)).cloned().unwrap_or_else(|| "?".into());
            return Err(LogError::Divergence {
                step: logged.index,
                expected: ao.get(&field).map_or("nothing".into(), |v| v.to_string()),
                found: bo.get(&field).map_or("nothing".into(), |v| v.to_string()),
                field,
            });
        }
    }
    Ok(log.results())
}
