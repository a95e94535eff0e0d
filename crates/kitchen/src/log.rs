//! The session log (JSON lines: a header, one record per step, an end line),
//! deterministic replay with precise divergence reports, and the
//! per-participant result derived from a log.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::condition::{Condition, Options};
use crate::session::{Kitchen, Session, StepOutcome, StepRecord};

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

/// The last line of a complete log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogEnd {
    /// Active session length in milliseconds (paused time excluded), as the
    /// front-end measured it (or steps x step time).
    pub duration_ms: f64,
    /// Steps taken.
    pub steps: u32,
    /// Pauses (the page was hidden or the game lost focus).
    #[serde(default, skip_serializing_if = "is_zero_u32")]
    pub pauses: u32,
    /// Time spent paused, in milliseconds.
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub paused_ms: f64,
}

fn is_zero_u32(v: &u32) -> bool {
    *v == 0
}

fn is_zero_f64(v: &f64) -> bool {
    *v == 0.0
}

impl LogEnd {
    /// An end line without pauses.
    pub fn new(duration_ms: f64, steps: u32) -> LogEnd {
        LogEnd { duration_ms, steps, pauses: 0, paused_ms: 0.0 }
    }
}

/// Why the game paused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PauseReason {
    /// The page was hidden (another tab, a minimised window).
    Hidden,
    /// The game's canvas lost the keyboard focus.
    Blur,
}

/// A pause of the game clock: a `{"pause":{...}}` line, then (once the
/// participant came back) a `{"resume":{...}}` line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pause {
    /// Steps taken before the pause (the pause lines follow that many step lines).
    pub after_steps: u32,
    /// Active session time at the pause, in milliseconds (the clock stops there).
    pub time_ms: f64,
    /// Why.
    pub reason: PauseReason,
    /// How long it lasted (wall clock, ms); `None` while it lasts.
    pub paused_ms: Option<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PauseBody {
    time_ms: f64,
    reason: PauseReason,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResumeBody {
    time_ms: f64,
    paused_ms: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PauseLine {
    pause: PauseBody,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResumeLine {
    resume: ResumeBody,
}

/// A log line that is not a step: pause, resume or end.
#[derive(Clone, Debug, PartialEq)]
pub enum EventLine {
    /// The clock stopped at `time_ms` (active time).
    Pause {
        /// Active time.
        time_ms: f64,
        /// Why.
        reason: PauseReason,
    },
    /// The clock runs again.
    Resume {
        /// Active time (the pause's).
        time_ms: f64,
        /// Wall-clock length of the pause.
        paused_ms: f64,
    },
    /// The session ended.
    End(LogEnd),
}

impl EventLine {
    /// The JSON line.
    pub fn to_line(&self) -> String {
        match self {
            EventLine::Pause { time_ms, reason } => {
                serde_json::to_string(&PauseLine { pause: PauseBody { time_ms: *time_ms, reason: *reason } })
            }
            EventLine::Resume { time_ms, paused_ms } => {
                serde_json::to_string(&ResumeLine { resume: ResumeBody { time_ms: *time_ms, paused_ms: *paused_ms } })
            }
            EventLine::End(e) => return e.to_line(),
        }
        .expect("event serialises")
    }

    /// Parse a pause, resume or end line; `None` if the line is none of them (a step).
    pub fn from_line(line: &str) -> Option<Result<EventLine, String>> {
        let t = line.trim_start();
        if t.starts_with("{\"pause\"") {
            return Some(
                serde_json::from_str::<PauseLine>(line)
                    .map(|p| EventLine::Pause { time_ms: p.pause.time_ms, reason: p.pause.reason })
                    .map_err(|e| e.to_string()),
            );
        }
        if t.starts_with("{\"resume\"") {
            return Some(
                serde_json::from_str::<ResumeLine>(line)
                    .map(|r| EventLine::Resume { time_ms: r.resume.time_ms, paused_ms: r.resume.paused_ms })
                    .map_err(|e| e.to_string()),
            );
        }
        LogEnd::from_line(line).map(|r| r.map(EventLine::End))
    }
}

/// The rules for pause, resume and end lines, applied line by line by
/// `Log::from_jsonl`, `replay` and the study server alike.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EventCheck {
    /// The active time at which the clock stopped, while paused.
    pub paused_at: Option<f64>,
    /// Pauses so far.
    pub pauses: u32,
    /// Paused time so far (ms).
    pub paused_ms: f64,
    /// Time of the last step or event (ms of active time).
    pub last_time: Option<f64>,
    /// The end line was seen.
    pub ended: bool,
}

impl EventCheck {
    /// Check a step at `time_ms` (taken with `steps` steps before it).
    pub fn step(&mut self, time_ms: Option<f64>) -> Result<(), String> {
        if self.ended {
            return Err("a step after the end line".into());
        }
        if self.paused_at.is_some() {
            return Err("a step while the game is paused (no resume line before it)".into());
        }
        if let Some(t) = time_ms {
            if !t.is_finite() || t < 0.0 || self.last_time.is_some_and(|l| t < l) {
                return Err(format!("time_ms {t} is before the previous line's"));
            }
            self.last_time = Some(t);
        }
        Ok(())
    }

    /// Check an event line; `steps` is the number of steps so far.
    pub fn event(&mut self, e: &EventLine, steps: u32) -> Result<(), String> {
        if self.ended {
            return Err("a line after the end line".into());
        }
        match e {
            EventLine::Pause { time_ms, .. } => {
                if self.paused_at.is_some() {
                    return Err("a pause while already paused".into());
                }
                if !time_ms.is_finite() || *time_ms < 0.0 || self.last_time.is_some_and(|l| *time_ms < l) {
                    return Err(format!("the pause's time_ms {time_ms} is before the previous line's"));
                }
                self.paused_at = Some(*time_ms);
                self.last_time = Some(*time_ms);
            }
            EventLine::Resume { time_ms, paused_ms } => {
                let Some(at) = self.paused_at else { return Err("a resume without a pause".into()) };
                if *time_ms != at {
                    return Err(format!(
                        "the resume's time_ms {time_ms} differs from the pause's {at} (the clock stops while paused)"
                    ));
                }
                if !paused_ms.is_finite() || *paused_ms < 0.0 {
                    return Err(format!("paused_ms {paused_ms} is not a duration"));
                }
                self.paused_at = None;
                self.pauses += 1;
                self.paused_ms += paused_ms;
            }
            EventLine::End(end) => {
                if end.steps != steps {
                    return Err(format!("the end line says {} steps, the log has {steps}", end.steps));
                }
                if !end.duration_ms.is_finite() || end.duration_ms < 0.0 || end.duration_ms > 86_400_000.0 {
                    return Err(format!("{} is not a session length", end.duration_ms));
                }
                // A session may end while paused only by closing the page, which writes no end line.
                if self.paused_at.is_some() {
                    return Err("the end line comes while the game is paused".into());
                }
                if end.pauses != self.pauses || (end.paused_ms - self.paused_ms).abs() > 1e-6 * self.paused_ms.max(1.0)
                {
                    return Err(format!(
                        "the end line says {} pauses of {} ms, the log has {} of {} ms",
                        end.pauses, end.paused_ms, self.pauses, self.paused_ms
                    ));
                }
                self.ended = true;
            }
        }
        Ok(())
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EndLine {
    end: LogEnd,
}

impl LogEnd {
    /// The end line of a log (`{"end":{...}}`).
    pub fn to_line(&self) -> String {
        serde_json::to_string(&EndLine { end: self.clone() }).expect("end serialises")
    }

    /// Parse an end line; `None` if the line is not one.
    pub fn from_line(line: &str) -> Option<Result<LogEnd, String>> {
        if !line.trim_start().starts_with("{\"end\"") {
            return None;
        }
        Some(serde_json::from_str::<EndLine>(line).map(|e| e.end).map_err(|e| e.to_string()))
    }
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
            paused_ms: self.pauses.iter().filter_map(|p| p.paused_ms).sum(),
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

/// What a successful replay checked.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplayReport {
    /// Steps re-simulated.
    pub steps: u32,
    /// The final state hash.
    pub final_hash: String,
    /// The result derived from the log.
    pub result: SessionResult,
}

/// Re-simulate `log` with `kitchen` and compare every field of every step.
pub fn replay(kitchen: &Arc<Kitchen>, log: &Log) -> Result<ReplayReport, LogError> {
    let (session, _) = replay_session(kitchen, log)?;
    Ok(ReplayReport {
        steps: log.steps.len() as u32,
        final_hash: log.steps.last().map_or_else(|| session.state().hash(), |s| s.state_hash.clone()),
        result: log.result(),
    })
}

/// [`replay`], handing back the session after the log's last step and the
/// event checker's state, so that a front-end or a server can go on from
/// where the log ends.
pub fn replay_session(kitchen: &Arc<Kitchen>, log: &Log) -> Result<(Session, EventCheck), LogError> {
    let h = &log.header;
    let given = &kitchen.tables().content_hash;
    if *given != h.tables_hash {
        return Err(LogError::TablesMismatch { logged: h.tables_hash.clone(), given: given.clone() });
    }
    let events = log.check_events()?;
    let mut session = Session::new(Arc::clone(kitchen), h.condition, h.seed, h.options);
    for logged in &log.steps {
        check_step(&mut session, logged)?;
    }
    Ok((session, events))
}

/// Step `session` with a logged record's input and time, and check that it
/// reproduces the record field by field (the record's index included). On
/// success the session has taken that step; on a divergence it has taken
/// the replayed step (discard it).
pub fn check_step(session: &mut Session, logged: &StepRecord) -> Result<(), LogError> {
    let StepOutcome::Stepped(rec) = session.step_at(logged.input, logged.time_ms) else {
        return Err(LogError::Divergence {
            step: logged.index,
            field: "input".into(),
            expected: "a step".into(),
            found: "the input is ignored".into(),
        });
    };
    compare(logged, &rec)
}

/// The fields of a step line that drive the step.
#[derive(Deserialize)]
struct StepHead {
    index: u32,
    #[serde(default)]
    time_ms: Option<f64>,
    input: layout::HumanInput,
}

/// [`check_step`] for one JSON line of a log, as a server receives it:
/// reads the record's index, time and input, steps `session`, and checks the
/// line against the replayed record, first by comparing it with the
/// replayed record's serialization byte for byte (the common case: the line
/// was written by the kitchen), else field by field. `index` is the step
/// index the line must have. Returns the line's time.
pub fn check_step_line(session: &mut Session, index: u32, line: &str) -> Result<Option<f64>, LogError> {
    let head: StepHead = serde_json::from_str(line)
        .map_err(|e| LogError::Malformed { line: index as usize + 2, message: format!("not a step record: {e}") })?;
    if head.index != index {
        return Err(LogError::Divergence {
            step: index,
            field: "index".into(),
            expected: head.index.to_string(),
            found: index.to_string(),
        });
    }
    let StepOutcome::Stepped(rec) = session.step_at(head.input, head.time_ms) else {
        return Err(LogError::Divergence {
            step: index,
            field: "input".into(),
            expected: "a step".into(),
            found: "the input is ignored".into(),
        });
    };
    if serde_json::to_string(&*rec).is_ok_and(|t| t == line) {
        return Ok(head.time_ms);
    }
    let logged: StepRecord = serde_json::from_str(line)
        .map_err(|e| LogError::Malformed { line: index as usize + 2, message: format!("not a step record: {e}") })?;
    compare(&logged, &rec)?;
    Ok(head.time_ms)
}

fn compare(logged: &StepRecord, replayed: &StepRecord) -> Result<(), LogError> {
    if logged == replayed {
        return Ok(());
    }
    let a = serde_json::to_value(logged).expect("record serialises");
    let b = serde_json::to_value(replayed).expect("record serialises");
    let (serde_json::Value::Object(a), serde_json::Value::Object(b)) = (a, b) else {
        unreachable!("records are objects")
    };
    // Field order of the record type (serde_json's map is sorted; use the struct's order).
    const FIELDS: [&str; 20] = [
        "index",
        "time_ms",
        "input",
        "human_move",
        "robot_move",
        "human",
        "robot",
        "robot_pose",
        "valuation",
        "dfa",
        "advice",
        "followed",
        "collision",
        "violation",
        "reset",
        "human_inventory",
        "robot_inventory",
        "human_burgers",
        "robot_burgers",
        "state_hash",
    ];
    for f in FIELDS {
        let (x, y) = (a.get(f), b.get(f));
        if x != y {
            let show = |v: Option<&serde_json::Value>| v.map_or("nothing".to_string(), |v| v.to_string());
            return Err(LogError::Divergence {
                step: logged.index,
                field: f.to_string(),
                expected: show(x),
                found: show(y),
            });
        }
    }
    Ok(())
}
