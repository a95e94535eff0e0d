//! The log's event lines besides steps (pause, resume, end) and
//! [`EventCheck`], the one checker of their order and times that log
//! parsing, replay, the server and the game share.

use serde::{Deserialize, Serialize};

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
