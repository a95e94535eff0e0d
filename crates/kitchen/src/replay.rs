//! Deterministic replay: every logged step re-simulated and compared field
//! by field, with precise divergence reports; the session after a log, so
//! that a front-end or a server can go on from where it ends.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::events::EventCheck;
use crate::kitchen::Kitchen;
use crate::log::{Log, LogError, SessionResult};
use crate::record::{STEP_FIELDS, StepOutcome, StepRecord};
use crate::session::Session;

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
    step_line(session, index, line).map(|(t, _)| t)
}

/// [`check_step_line`], and the line must also be the record's own
/// serialization, byte for byte (one line, the record's field order, no
/// other spacing): what a store of JSON lines keeps. A record that only
/// differs in form is refused as [`LogError::Malformed`].
pub fn check_canonical_step_line(session: &mut Session, index: u32, line: &str) -> Result<Option<f64>, LogError> {
    match step_line(session, index, line)? {
        (t, true) => Ok(t),
        (_, false) => Err(LogError::Malformed {
            line: index as usize + 2,
            message: "the step record is not in its canonical form (one line, as the kitchen serializes it)".into(),
        }),
    }
}

/// The check; also whether the line was byte-identical to the replay's.
fn step_line(session: &mut Session, index: u32, line: &str) -> Result<(Option<f64>, bool), LogError> {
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
        return Ok((head.time_ms, true));
    }
    let logged: StepRecord = serde_json::from_str(line)
        .map_err(|e| LogError::Malformed { line: index as usize + 2, message: format!("not a step record: {e}") })?;
    compare(&logged, &rec)?;
    Ok((head.time_ms, false))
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
    for f in STEP_FIELDS {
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
