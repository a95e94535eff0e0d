//! The session log's format (JSON lines: a header, one record per step,
//! pause and resume lines, an end line), reading and writing it, and the
//! per-participant result derived from a log.

use serde::{Deserialize, Serialize};

use crate::condition::{Condition, Options};
use crate::events::{EventCheck, EventLine, LogEnd, Pause};
use crate::record::StepRecord;
use crate::session::Session;

/// Format name in the header.
pub const LOG_FORMAT: &str = "adviser-log";
/// Current log format version.
pub const LOG_VERSION: u32 = 1;

/// The first line of a log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogHeader {
    /// Always [`LOG_FORMAT`].
    pub format: String,
    /// [`LOG_VERSION`].
    pub version: u32,
    /// Scenario id of the tables.
    pub scenario: String,
    /// Content hash of the tables.
    pub tables_hash: String,
    /// The condition.
    pub condition: Condition,
    /// Seed of the session's random generator.
    pub seed: u64,
    /// Session options.
    pub options: Options,
    /// Participant id.
    pub participant_id: String,
    /// The crowdsourcing platform's study id (`STUDY_ID`), when the session has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_id: Option<String>,
    /// The crowdsourcing platform's session id (`SESSION_ID`), when the session has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub session_id: Option<String>,
    /// Version of the software that recorded it.
    pub build: String,
}

/// A whole session log.
#[derive(Clone, Debug, PartialEq)]
pub struct Log {
    /// The header.
    pub header: LogHeader,
    /// One record per step.
    pub steps: Vec<StepRecord>,
    /// Pauses, in order (each placed after `after_steps` step lines).
    pub pauses: Vec<Pause>,
    /// Present when the session finished.
    pub end: Option<LogEnd>,
}

/// The version string of this build.
pub fn build_version() -> String {
    format!("adviser-kitchen {}", env!("CARGO_PKG_VERSION"))
}

impl Log {
    /// A new log for a session.
    pub fn new(session: &Session, seed: u64, participant_id: &str) -> Log {
        let t = session.kitchen().tables();
        Log {
            header: LogHeader {
                format: LOG_FORMAT.to_string(),
                version: LOG_VERSION,
                scenario: t.scenario.id.clone(),
                tables_hash: t.content_hash.clone(),
                condition: session.condition(),
                seed,
                options: *session.options(),
                participant_id: participant_id.to_string(),
                study_id: None,
                session_id: None,
                build: build_version(),
            },
            steps: Vec::new(),
            pauses: Vec::new(),
            end: None,
        }
    }

    /// JSON lines: header, steps, end.
    pub fn to_jsonl(&self) -> String {
        let mut out = serde_json::to_string(&self.header).expect("header serialises");
        out.push('\n');
        let mut pauses = self.pauses.iter().peekable();
        let mut put_pauses = |out: &mut String, after: u32| {
            while let Some(p) = pauses.next_if(|p| p.after_steps == after) {
                out.push_str(&EventLine::Pause { time_ms: p.time_ms, reason: p.reason }.to_line());
                out.push('\n');
                if let Some(d) = p.paused_ms {
                    out.push_str(&EventLine::Resume { time_ms: p.time_ms, paused_ms: d }.to_line());
                    out.push('\n');
                }
            }
        };
        put_pauses(&mut out, 0);
        for s in &self.steps {
            out.push_str(&serde_json::to_string(s).expect("record serialises"));
            out.push('\n');
            put_pauses(&mut out, s.index + 1);
        }
        if let Some(end) = &self.end {
            out.push_str(&end.to_line());
            out.push('\n');
        }
        out
    }

    /// Parse JSON lines; errors name the line.
    pub fn from_jsonl(src: &str) -> Result<Log, LogError> {
        let mut lines = src.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let Some((_, first)) = lines.next() else { return Err(LogError::Empty) };
        let header: LogHeader =
            serde_json::from_str(first).map_err(|e| LogError::Malformed { line: 1, message: e.to_string() })?;
        if header.format != LOG_FORMAT || header.version != LOG_VERSION {
            return Err(LogError::Version(header.format, header.version));
        }
        let mut steps: Vec<StepRecord> = Vec::new();
        let mut pauses: Vec<Pause> = Vec::new();
        let mut end = None;
        let mut check = EventCheck::default();
        for (i, line) in lines {
            let bad = |message: String| LogError::Malformed { line: i + 1, message };
            if let Some(e) = EventLine::from_line(line) {
                let e = e.map_err(bad)?;
                check.event(&e, steps.len() as u32).map_err(bad)?;
                match e {
                    EventLine::Pause { time_ms, reason } => {
                        pauses.push(Pause { after_steps: steps.len() as u32, time_ms, reason, paused_ms: None })
                    }
                    EventLine::Resume { paused_ms, .. } => {
                        pauses.last_mut().expect("checked: a pause came first").paused_ms = Some(paused_ms)
                    }
                    EventLine::End(e) => end = Some(e),
                }
                continue;
            }
            let r: StepRecord = serde_json::from_str(line).map_err(|e| bad(e.to_string()))?;
            if r.index as usize != steps.len() {
                return Err(bad(format!("step index {} where {} was expected", r.index, steps.len())));
            }
            check.step(r.time_ms).map_err(bad)?;
            steps.push(r);
        }
        Ok(Log { header, steps, pauses, end })
    }

    /// Check the order and times of steps, pauses, resumes and the end line
    /// (the rules of [`EventCheck`]); errors name the line. Returns the
    /// checker's state after the last line (to go on checking new lines).
    pub fn check_events(&self) -> Result<EventCheck, LogError> {
        let mut check = EventCheck::default();
        let mut line = 1usize;
        let mut pauses = self.pauses.iter().peekable();
        let mut after = |check: &mut EventCheck, line: &mut usize, n: u32| -> Result<(), LogError> {
            while let Some(p) = pauses.next_if(|p| p.after_steps == n) {
                *line += 1;
                let e = EventLine::Pause { time_ms: p.time_ms, reason: p.reason };
                check.event(&e, n).map_err(|message| LogError::Malformed { line: *line, message })?;
                if let Some(d) = p.paused_ms {
                    *line += 1;
                    let e = EventLine::Resume { time_ms: p.time_ms, paused_ms: d };
                    check.event(&e, n).map_err(|message| LogError::Malformed { line: *line, message })?;
                }
            }
            Ok(())
        };
        after(&mut check, &mut line, 0)?;
        for s in &self.steps {
            line += 1;
            check.step(s.time_ms).map_err(|message| LogError::Malformed { line, message })?;
            after(&mut check, &mut line, s.index + 1)?;
        }
        if pauses.peek().is_some() {
            return Err(LogError::Malformed { line, message: "a pause after more steps than the log has".into() });
        }
        if let Some(end) = &self.end {
            line += 1;
            check
                .event(&EventLine::End(end.clone()), self.steps.len() as u32)
                .map_err(|message| LogError::Malformed { line, message })?;
        }
        Ok(check)
    }

    /// The per-participant result.
    pub fn result(&self) -> SessionResult {
        let last = self.steps.last();
        let count = |f: fn(&StepRecord) -> bool| self.steps.iter().filter(|s| f(s)).count() as u32;
        SessionResult {
            participant_id: self.header.participant_id.clone(),
            condition: self.header.condition,
            steps_taken: self.steps.len() as u32,
            violations: count(|s| s.violation),
            human_burgers: last.map_or(0, |s| s.human_burgers),
            robot_burgers: last.map_or(0, |s| s.robot_burgers),
            collisions: count(|s| s.collision),
            advice_shown: count(|s| s.advice.is_shown()),
            advice_followed: count(|s| s.followed == Some(true)),
            duration_ms: self
                .end
                .as_ref()
                .map_or_else(|| self.steps.len() as f64 * self.header.options.step_ms as f64, |e| e.duration_ms),
            pauses: self.pauses.iter().filter(|p| p.paused_ms.is_some()).count() as u32,
            // A fold from +0.0: an empty float sum is -0.0, which prints as "-0.0".
            paused_ms: self.pauses.iter().filter_map(|p| p.paused_ms).fold(0.0, |a, b| a + b),
        }
    }
}

/// One participant's result, derived from the log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SessionResult {
    /// Participant id.
    pub participant_id: String,
    /// Condition.
    pub condition: Condition,
    /// Steps taken.
    pub steps_taken: u32,
    /// Violations.
    pub violations: u32,
    /// Human burgers.
    pub human_burgers: u32,
    /// Robot burgers.
    pub robot_burgers: u32,
    /// Collisions.
    pub collisions: u32,
    /// Steps with advice shown.
    pub advice_shown: u32,
    /// Steps where the shown advice was followed.
    pub advice_followed: u32,
    /// Active session length in milliseconds (paused time excluded).
    pub duration_ms: f64,
    /// Pauses (page hidden, focus lost).
    #[serde(default)]
    pub pauses: u32,
    /// Time spent paused, in milliseconds.
    #[serde(default)]
    pub paused_ms: f64,
}

/// Why a log could not be read or replayed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LogError {
    /// No lines.
    #[error("the log is empty")]
    Empty,
    /// A line that is not a valid record.
    #[error("line {line}: {message}")]
    Malformed {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Another format or version.
    #[error("unsupported log format `{0}` version {1} (expected `{LOG_FORMAT}` version {LOG_VERSION})")]
    Version(String, u32),
    /// The log was recorded with other tables.
    #[error("the log was recorded with tables {logged}, these are {given}")]
    TablesMismatch {
        /// In the log.
        logged: String,
        /// Of the tables given.
        given: String,
    },
    /// Re-simulation differs.
    #[error("step {step}: `{field}` differs: the log says {expected}, the replay gives {found}")]
    Divergence {
        /// Step index.
        step: u32,
        /// Field name.
        field: String,
        /// Logged value (JSON).
        expected: String,
        /// Re-simulated value (JSON).
        found: String,
    },
}
